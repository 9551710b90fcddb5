//! The two sides of the contact as the time loop steps them: each [`Side`] predicts its
//! displacement at the next node ([`Prediction`]) and takes the force back; [`Sides`] pairs a
//! vehicle side with a track side, node by node ([`EveryNode`]) or with spans of idle rolling
//! ([`WithSpans`], in the spans' setting [`Idle`]).

use crate::side::{Prediction, RailAt, VehicleAt};
use crate::vehicle::{ExactStepper, GreenSum};

/// One side of the contact (the vehicle or the track) whose displacement at the next node is
/// affine in the next force: the time loop asks each side for its [`Prediction`], solves the
/// contact, and hands the force back.
pub(crate) trait Side {
    /// What the side reports at a node: [`VehicleAt`] or [`RailAt`].
    type At;
    /// The displacement at the next node, affine in the next force.
    fn predict(&mut self) -> Prediction;
    /// Takes the next node's force; returns the side's displacements there.
    fn advance(&mut self, p: f64) -> Self::At;
}

/// A side that can also step a span of m steps of idle rolling at once (the fast method's sides,
/// once enabled), the forces at the nodes in between linear from the last node's to the new one's.
pub(crate) trait SpanSide: Side {
    /// As [`Side::predict`], for the node one span ahead. Unlike `predict`, it may move the side's
    /// state on (the track's recursions take the span's steps here): call it exactly once, then
    /// `advance_span`.
    fn predict_span(&mut self) -> Prediction;
    /// As [`Side::advance`], over one span.
    fn advance_span(&mut self, p: f64) -> Self::At;
}

impl Side for GreenSum {
    type At = VehicleAt;
    fn predict(&mut self) -> Prediction {
        self.predict_wheel()
    }
    fn advance(&mut self, p: f64) -> VehicleAt {
        GreenSum::advance(self, p)
    }
}

impl Side for ExactStepper {
    type At = VehicleAt;
    fn predict(&mut self) -> Prediction {
        self.predict_wheel()
    }
    fn advance(&mut self, p: f64) -> VehicleAt {
        ExactStepper::advance(self, p)
    }
}

impl SpanSide for ExactStepper {
    fn predict_span(&mut self) -> Prediction {
        ExactStepper::predict_span(self)
    }
    fn advance_span(&mut self, p: f64) -> VehicleAt {
        ExactStepper::advance_span(self, p)
    }
}

/// The two sides as the time loop steps them: node by node ([`EveryNode`]), or with spans of idle
/// rolling too ([`WithSpans`]).
pub(crate) trait Sides {
    /// The evidence that the sides can step a span: `()` for [`WithSpans`], uninhabited for
    /// [`EveryNode`], so a span can only be asked of sides that step them.
    type Span: Copy;
    /// The spans' setting and the evidence, when the sides step spans.
    fn idle(&self) -> Option<(Idle, Self::Span)>;
    /// The vehicle's and the track's predictions for the next node.
    fn predict(&mut self) -> (Prediction, Prediction);
    /// Takes the next node's force.
    fn advance(&mut self, p: f64) -> (VehicleAt, RailAt);
    /// As `predict`, one span ahead.
    fn predict_span(&mut self, span: Self::Span) -> (Prediction, Prediction);
    /// As `advance`, over one span.
    fn advance_span(&mut self, span: Self::Span, p: f64) -> (VehicleAt, RailAt);
}

/// Sides stepped at every node (the literal method).
pub(crate) struct EveryNode<T, V> {
    pub(crate) track: T,
    pub(crate) vehicle: V,
}

impl<T: Side<At = RailAt>, V: Side<At = VehicleAt>> Sides for EveryNode<T, V> {
    type Span = std::convert::Infallible;
    fn idle(&self) -> Option<(Idle, Self::Span)> {
        None
    }
    fn predict(&mut self) -> (Prediction, Prediction) {
        (self.vehicle.predict(), self.track.predict())
    }
    fn advance(&mut self, p: f64) -> (VehicleAt, RailAt) {
        (self.vehicle.advance(p), self.track.advance(p))
    }
    fn predict_span(&mut self, span: Self::Span) -> (Prediction, Prediction) {
        match span {}
    }
    fn advance_span(&mut self, span: Self::Span, _: f64) -> (VehicleAt, RailAt) {
        match span {}
    }
}

/// Sides that step spans of idle rolling where `idle` allows (the fast method); every node when
/// `idle` is `None`.
pub(crate) struct WithSpans<T, V> {
    pub(crate) track: T,
    pub(crate) vehicle: V,
    pub(crate) idle: Option<Idle>,
}

impl<T: SpanSide<At = RailAt>, V: SpanSide<At = VehicleAt>> Sides for WithSpans<T, V> {
    type Span = ();
    fn idle(&self) -> Option<(Idle, ())> {
        self.idle.map(|idle| (idle, ()))
    }
    fn predict(&mut self) -> (Prediction, Prediction) {
        (self.vehicle.predict(), self.track.predict())
    }
    fn advance(&mut self, p: f64) -> (VehicleAt, RailAt) {
        (self.vehicle.advance(p), self.track.advance(p))
    }
    fn predict_span(&mut self, _: ()) -> (Prediction, Prediction) {
        (self.vehicle.predict_span(), self.track.predict_span())
    }
    fn advance_span(&mut self, _: (), p: f64) -> (VehicleAt, RailAt) {
        (self.vehicle.advance_span(p), self.track.advance_span(p))
    }
}

/// How the fast method steps idle rolling: in spans of m steps, the contact solved at the span's
/// end only and the forces in between taken linear. Both sides convolve such forces exactly, so the
/// error made is that of the linear interpolation of P inside each span, carried forward by the
/// two sides' responses.
///
/// A span is taken only when no flat reaches the contact in it or in the span after, when P is
/// above P0/2, and when P is so smooth that the local estimate of the interpolation error,
/// h²|P''|/8 over the span h = mΔt, is at most `tolerance`·P0: from the last 2m steps' second
/// differences before the first span, from the last three span nodes after. So the impact and its
/// ringing are stepped at every Δt, and the spans start once the response has settled. The
/// estimate is local, not a bound on the carried error: measured over whole histories, P moves by
/// about 1-4 times the tolerance during idle rolling, and the summary, whose extremes fall in the
/// impacts, by far less (the `track_fast` tests).
///
/// A plain setting (public fields), checked where it is used: a span longer than the fast track's
/// head is not enabled ([`super::track_fast::FastTrack::enable_span`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Idle {
    /// m, the steps in a span (at most the fast track's head, H).
    pub span_steps: usize,
    /// The largest estimated interpolation error of P over a span, relative to P0.
    pub tolerance: f64,
}

impl Idle {
    /// The fast method's setting: spans of 8 steps (320 µs at the default Δt), 10⁻⁵·P0.
    pub const DEFAULT: Idle = Idle { span_steps: 8, tolerance: 1.0e-5 };

    /// Whether an estimated interpolation error (N) is within the tolerance for a load of
    /// `static_load_n` (false for NaN).
    pub(crate) fn within(&self, estimate_n: f64, static_load_n: f64) -> bool {
        estimate_n <= self.tolerance * static_load_n
    }
}

/// A side's displacement at the contact, as [`Corrected`] reads and corrects it.
pub(crate) trait AtContact: Copy {
    /// The displacement at the contact (m).
    fn contact_m(&self) -> f64;
    /// The same with the displacement at the contact replaced.
    fn with_contact_m(self, contact_m: f64) -> Self;
}

impl AtContact for RailAt {
    fn contact_m(&self) -> f64 {
        self.rail_m
    }
    fn with_contact_m(self, rail_m: f64) -> RailAt {
        RailAt { rail_m }
    }
}

impl AtContact for VehicleAt {
    fn contact_m(&self) -> f64 {
        self.wheel_m
    }
    fn with_contact_m(self, wheel_m: f64) -> VehicleAt {
        VehicleAt { wheel_m, ..self }
    }
}

/// A side whose displacement at the contact is corrected for the linear interpolation of the
/// force between the nodes (the exact quadrature's second part), by its [`Correction`].
///
/// Both sides convolve P taken linear in each step. Where P is smooth, P_lin − P =
/// (Δt²/2)·u(1 − u)·P'' in a step (u its fraction), whose mean over the step is Δt²·P''/12, so a
/// side's computed displacement is ũ = u + (Δt²/12)·(K∗P'') + O(Δt³) = u + (Δt²/12)·ü + O(Δt³)
/// (K its impulse response; the derivatives of K∗P fall on P, which starts at rest). The
/// correction subtracts that, with Δt²·ü_n from the side's own last four values by the
/// second-order backward difference 2ũ_n − 5ũ_{n−1} + 4ũ_{n−2} − ũ_{n−3}:
/// u*_n = (5/6)·ũ_n + (5ũ_{n−1} − 4ũ_{n−2} + ũ_{n−3})/12, still affine in P_n (its compliance
/// times 5/6). What is left is of higher order, and the kinks of P where the contact is lost or
/// regained.
///
/// The correction needs three nodes one step apart before the new one: after a span of idle
/// rolling (where P is so smooth that ü·Δt²/12 is far below the span's own tolerance) it is off
/// for the next three nodes.
pub(crate) struct Corrected<S> {
    pub(crate) side: S,
    correction: Correction,
}

impl<S> Corrected<S> {
    /// The side, corrected from its fourth node on.
    pub(crate) fn new(side: S) -> Corrected<S> {
        Corrected { side, correction: Correction::new() }
    }
}

/// The state of one displacement's interpolation correction (see [`Corrected`]): ũ_{n−3},
/// ũ_{n−2}, ũ_{n−1}, the uncorrected displacements at the last three nodes one step apart, the
/// newest last, and how many of them are known. [`Corrected`] holds one for its side; a vehicle
/// with N contacts (the bogie's) one per contact.
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Correction {
    history: [f64; 3],
    known: usize,
}

impl Correction {
    /// Nothing known yet: the correction starts at the fourth node.
    pub(crate) fn new() -> Correction {
        Correction::default()
    }

    /// The corrected displacement u* = scale·ũ + offset as (scale, offset) = (5/6,
    /// (5ũ_{n−1} − 4ũ_{n−2} + ũ_{n−3})/12), when the three nodes before are known; `None` (no
    /// correction) otherwise.
    pub(crate) fn affine(&self) -> Option<(f64, f64)> {
        let [a, b, c] = self.history;
        (self.known == 3).then(|| (OWN_WEIGHT, (5.0 * c - 4.0 * b + a) / 12.0))
    }

    /// A prediction of ũ corrected into one of u*.
    pub(crate) fn predict(&self, p: Prediction) -> Prediction {
        match self.affine() {
            Some((w, k)) => {
                Prediction { at_zero_force_m: w * p.at_zero_force_m + k, compliance_m_n: w * p.compliance_m_n }
            }
            None => p,
        }
    }

    /// Takes the new node's uncorrected displacement ũ_n; returns u*_n.
    pub(crate) fn correct(&mut self, u: f64) -> f64 {
        let out = match self.affine() {
            Some((w, k)) => w * u + k,
            None => u,
        };
        self.push(u);
        out
    }

    /// Takes the displacement at the end of a span (uncorrected): the nodes before it are not one
    /// step apart, so the correction starts again.
    pub(crate) fn restart(&mut self, u: f64) {
        self.known = 0;
        self.push(u);
    }

    fn push(&mut self, u: f64) {
        self.history = [self.history[1], self.history[2], u];
        self.known = (self.known + 1).min(3);
    }
}

/// 5/6, the weight of the new node's own displacement in [`Corrected`].
const OWN_WEIGHT: f64 = 5.0 / 6.0;

impl<S: Side> Side for Corrected<S>
where
    S::At: AtContact,
{
    type At = S::At;
    fn predict(&mut self) -> Prediction {
        let p = self.side.predict();
        self.correction.predict(p)
    }
    fn advance(&mut self, p: f64) -> S::At {
        let at = self.side.advance(p);
        at.with_contact_m(self.correction.correct(at.contact_m()))
    }
}

impl<S: SpanSide> SpanSide for Corrected<S>
where
    S::At: AtContact,
{
    fn predict_span(&mut self) -> Prediction {
        self.side.predict_span()
    }
    fn advance_span(&mut self, p: f64) -> S::At {
        let at = self.side.advance_span(p);
        self.correction.restart(at.contact_m());
        at
    }
}
