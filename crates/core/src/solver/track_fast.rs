//! The rail's displacement for the fast method.

pub use super::track_literal::LiteralTrack as FastTrack;
