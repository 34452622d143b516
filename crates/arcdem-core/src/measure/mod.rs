//! Measurements: pure functions of a [`crate::World`] (fabric, coordination, wall stresses,
//! friction angle). Stresses are compression positive; angles in radians, CCW from +x.

pub mod curve;
mod fabric;
mod walls;

pub use fabric::{contact_fabric, coordination_number, orientation_fabric, Fabric};
pub use walls::{friction_angle, WallStresses, BOTTOM, LEFT, RIGHT, TOP};
