//! The wheel flat: the drop z_r of the wheel centre as the flat rolls over a rigid rail.

use crate::error::{Error, Result, Shown};

/// The flat's profile family.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FlatShape {
    /// z_r = (e/2)(1 − cos(2πs/2l)) over 0 ≤ s ≤ 2l (eq. 9, as docs/model.md fixes it).
    Rounded,
    /// The two circular arcs of Fig. 2: the wheel pivots about each edge of the chord in turn.
    Fresh,
    /// A perfect wheel.
    None,
    /// The wheel's outline read from `wheel_profile_file` and rolled exactly
    /// ([`crate::excitation::Outline`]); the flat's drop here is 0.
    Profile,
}

crate::choice::choice_names! { FlatShape {
    Rounded => "rounded",
    Fresh => "fresh",
    None => "none",
    Profile => "profile",
} }

/// A flat on a wheel of radius R, first met at `first_time_s` and then once a revolution.
///
/// Invariant: 0 < 2l < 2πR and 0 < e < R (checked by [`Flat::new`] and [`crate::Case::resolve`],
/// the only ways to one: the fields are private to the crate, read by accessors of the same names).
/// For `profile`, 2l is the tread's span (up to 2πR) and e its outline's largest drop, which may
/// be 0 or below for a tread with no dip; its drop is the outline's ([`crate::Excitation`]).
///
/// ```
/// use wheelflat_core::{Flat, FlatShape};
/// let flat = Flat::new(FlatShape::Rounded, 0.072, 0.0006, 0.42, 0.1).unwrap();
/// // Mid-flat, the rounded profile reaches its full depth.
/// assert!((flat.drop_in_passage(0.036) - 0.0006).abs() < 1e-15);
/// assert_eq!(flat.drop_in_passage(0.08), 0.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Flat {
    /// The profile family.
    pub(crate) shape: FlatShape,
    /// 2l (m).
    pub(crate) length_m: f64,
    /// e (m). For a fresh flat this is R − sqrt(R² − l²).
    pub(crate) depth_m: f64,
    /// R (m).
    pub(crate) wheel_radius_m: f64,
    /// When the flat first reaches the rail (s).
    pub(crate) first_time_s: f64,
}

/// Read access to the fields (they are private: the invariants above hold for every value).
impl Flat {
    /// The profile family.
    pub fn shape(&self) -> FlatShape {
        self.shape
    }

    /// 2l (m).
    pub fn length_m(&self) -> f64 {
        self.length_m
    }

    /// e (m). For a fresh flat this is R − sqrt(R² − l²).
    pub fn depth_m(&self) -> f64 {
        self.depth_m
    }

    /// R (m).
    pub fn wheel_radius_m(&self) -> f64 {
        self.wheel_radius_m
    }

    /// When the flat first reaches the rail (s).
    pub fn first_time_s(&self) -> f64 {
        self.first_time_s
    }
}

impl Flat {
    /// A flat of length 2l = `length_m` and depth e = `depth_m` on a wheel of radius R =
    /// `wheel_radius_m`, first met at `first_time_s`. Refused (naming the case parameter, the value
    /// and the range) unless R > 0, 0 < 2l < 2πR, 0 < e < R and `first_time_s` ≥ 0, all finite.
    pub fn new(shape: FlatShape, length_m: f64, depth_m: f64, wheel_radius_m: f64, first_time_s: f64) -> Result<Flat> {
        if !(wheel_radius_m.is_finite() && wheel_radius_m > 0.0) {
            return Err(Error::invalid("wheel_radius_m", wheel_radius_m, "must be a finite number above 0"));
        }
        let circumference = 2.0 * std::f64::consts::PI * wheel_radius_m;
        if !(length_m.is_finite() && length_m > 0.0 && length_m < circumference) {
            return Err(Error::invalid(
                "flat_length_m",
                length_m,
                format!("must be above 0 and below the wheel circumference 2πR = {} m", circumference.shown()),
            ));
        }
        if !(depth_m.is_finite() && depth_m > 0.0 && depth_m < wheel_radius_m) {
            return Err(Error::invalid(
                "flat_depth_m",
                depth_m,
                format!("must be above 0 and below the wheel radius {} m", wheel_radius_m.shown()),
            ));
        }
        if !(first_time_s.is_finite() && first_time_s >= 0.0) {
            return Err(Error::invalid("first_flat_time_s", first_time_s, "must be a finite number, 0 or above"));
        }
        Ok(Flat { shape, length_m, depth_m, wheel_radius_m, first_time_s })
    }

    /// A wheel profile's flat: its span (the length R·Δθ of the arc holding every deviation,
    /// which the summary's passages wait for) and its largest drop, both from the outline.
    pub(crate) fn profile(span_m: f64, max_drop_m: f64, wheel_radius_m: f64, first_time_s: f64) -> Flat {
        Flat { shape: FlatShape::Profile, length_m: span_m, depth_m: max_drop_m, wheel_radius_m, first_time_s }
    }

    /// The depth of a fresh flat of length 2l on a wheel of radius R: R − sqrt(R² − l²).
    pub fn fresh_depth(radius_m: f64, length_m: f64) -> f64 {
        let l = 0.5 * length_m;
        // Written as l²/(R + sqrt(R² − l²)) to avoid cancellation for short flats.
        l * l / (radius_m + (radius_m * radius_m - l * l).max(0.0).sqrt())
    }

    /// The drop z_r (m) at distance `s` (m) rolled from the start of a passage.
    pub fn drop_in_passage(&self, s: f64) -> f64 {
        if !(0.0..=self.length_m).contains(&s) {
            return 0.0;
        }
        match self.shape {
            FlatShape::None | FlatShape::Profile => 0.0,
            FlatShape::Rounded => 0.5 * self.depth_m * (1.0 - (2.0 * std::f64::consts::PI * s / self.length_m).cos()),
            FlatShape::Fresh => {
                // Pivot about the leading edge, then about the trailing edge.
                let u = if s <= 0.5 * self.length_m { s } else { self.length_m - s };
                let r = self.wheel_radius_m;
                u * u / (r + (r * r - u * u).max(0.0).sqrt())
            }
        }
    }

    /// Whether z_r is zero all through [`t0_s`, `t1_s`]: no passage of the flat meets it.
    ///
    /// ```
    /// use wheelflat_core::{Flat, FlatShape};
    /// let flat = Flat::new(FlatShape::Rounded, 0.072, 0.0006, 0.42, 0.1).unwrap();
    /// assert!(flat.clear_between(0.0, 0.099, 15.0));
    /// assert!(!flat.clear_between(0.09, 0.101, 15.0));
    /// // The passage ends 4.8 ms later; the next begins one revolution (175.9 ms) after the first.
    /// assert!(flat.clear_between(0.105, 0.27, 15.0));
    /// assert!(!flat.clear_between(0.105, 0.28, 15.0));
    /// ```
    pub fn clear_between(&self, t0_s: f64, t1_s: f64, speed_m_s: f64) -> bool {
        if matches!(self.shape, FlatShape::None | FlatShape::Profile) {
            return true;
        }
        let (s0, s1) = (speed_m_s * (t0_s - self.first_time_s), speed_m_s * (t1_s - self.first_time_s));
        if s1 < 0.0 {
            return true;
        }
        let circumference = 2.0 * std::f64::consts::PI * self.wheel_radius_m;
        if s1 - s0 >= circumference {
            return false;
        }
        // Only the passage at or before s0 and the next one, [kC, kC + 2l], can meet the interval.
        let k = (s0 / circumference).floor().max(0.0);
        let meets = |k: f64| s1 >= k * circumference && s0 <= k * circumference + self.length_m;
        !(meets(k) || meets(k + 1.0))
    }

    /// The drop z_r (m) at time `t_s` for a wheel rolling at `speed_m_s`: passage k starts at
    /// `first_time_s + k·2πR/V`.
    pub fn drop_at(&self, t_s: f64, speed_m_s: f64) -> f64 {
        if matches!(self.shape, FlatShape::None | FlatShape::Profile) {
            return 0.0;
        }
        let rolled = speed_m_s * (t_s - self.first_time_s);
        if rolled < 0.0 {
            return 0.0;
        }
        let circumference = 2.0 * std::f64::consts::PI * self.wheel_radius_m;
        let k = (rolled / circumference).floor();
        self.drop_in_passage(rolled - k * circumference)
    }
}
