//! # arcdem-core
//!
//! The physics library of **arcdem**, a 2D discrete element simulator for biaxial tests on
//! polyarc particles (Tong, Zhang & Zhou 2013). Everything inside is SI, f64, **per unit
//! thickness** (forces in N/m, masses in kg/m), angles in radians counter-clockwise from +x;
//! stresses are **compression positive**. Degrees and kPa appear only at the config edge.
//!
//! Layers (data flows one way): [`shape`] → [`broad_phase`] → [`narrow_phase`] →
//! [`contact::law`] → [`boundary`] → [`dynamics`] → [`world::World::step`]; the test
//! [`protocol`]s drive the world, and [`measure`] reads it.
#![warn(missing_docs)]
// `!(x > 0.0)` is deliberate throughout: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod boundary;
pub mod broad_phase;
pub mod contact;
pub mod dynamics;
pub mod math;
pub mod measure;
pub mod narrow_phase;
pub mod param;
pub mod protocol;
pub mod shape;
pub mod world;
/// The theory behind the code: equations, units, sign conventions and sources (docs/theory.md).
#[doc = include_str!("../../../docs/theory.md")]
pub mod theory {}

pub use math::Vec2;
pub use world::{SimError, World, WorldParams};
