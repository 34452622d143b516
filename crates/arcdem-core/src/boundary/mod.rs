//! Boundaries: rigid straight walls with prescribed motion or servo control.
//! (The flexible membrane of later issues applies forces through `World::external_force`.)
mod wall;
pub use wall::{AxisControl, Wall};
