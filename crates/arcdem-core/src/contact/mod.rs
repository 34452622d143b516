//! Contact laws: from contact geometry and relative motion to a force.
pub mod law;
