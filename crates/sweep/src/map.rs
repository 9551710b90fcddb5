//! Peak-force maps (to come).
