//! How the rail is supported (issue 14): on the paper's continuous foundation, or on discrete
//! sleepers at x_j = `sleeper_offset_m` + j·`sleeper_spacing_m`, the wheel at x = 0 at t = 0.

/// The rail's support.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Support {
    /// The paper's continuous two-layer foundation.
    Continuous,
    /// One sleeper every `sleeper_spacing_m`: a mass ms·d on a pad (kr·d, cr·d) under the rail and
    /// on ballast (kb·d, cb·d) to ground, and no other support.
    Discrete(Sleepers),
}

/// Where the sleepers of a discretely supported track are.
///
/// Invariant: the spacing is finite and above 0, the offset in [0, spacing) (checked by
/// [`crate::Case::resolve`] and [`super::discrete::DiscreteTrack::new`]). Plain data with public
/// fields, unlike [`super::Track`]: a value built by hand is checked where a track is made from it,
/// and inside a `Track` it is always valid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sleepers {
    /// d (m).
    pub sleeper_spacing_m: f64,
    /// The position of sleeper 0 (m): the sleepers are at offset + j·d.
    pub sleeper_offset_m: f64,
}

/// The case file's choice of support (`support`); [`Support`] carries its data.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SupportModel {
    /// `"continuous"`, the paper's foundation.
    Continuous,
    /// `"discrete"`, sleepers.
    Discrete,
}

crate::choice::choice_names! { SupportModel {
    Continuous => "continuous",
    Discrete => "discrete",
} }
