//! Measurements: pure functions of a [`crate::World`] (fabric, coordination, wall stresses,
//! friction angle) and of a test's records (peaks and the other statistics of
//! [`shear`]). Stresses are compression positive; angles in radians, CCW from +x.

pub mod curve;
pub(crate) mod fabric;
pub mod fields;
pub mod mask;
pub mod shear;
mod stress;
mod walls;

pub use fabric::{axial_fabric, contact_fabric, coordination_number, orientation_fabric, Fabric};
pub use mask::{Mask, MaskError, MaskMeasure, MaskParams, MaskRecord, MaskShape};
pub use shear::{BiaxialRecord, ShearStatistics};
pub use stress::{contact_stress, mean_stress};
pub use walls::{friction_angle, WallStresses, BOTTOM, LEFT, RIGHT, TOP};
