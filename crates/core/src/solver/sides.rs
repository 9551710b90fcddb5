//! The two sides of the contact as the time loop steps them: each [`Side`] predicts its
//! displacement at the next node ([`Prediction`]) and takes the force back; [`Sides`] pairs a
//! vehicle side with a track side, node by node ([`EveryNode`]) or with spans of idle rolling
//! ([`WithSpans`]).

use super::time_loop::Idle;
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
