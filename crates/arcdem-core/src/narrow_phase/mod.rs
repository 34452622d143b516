//! Narrow phase: exact contact geometry of two polyarcs, or of a polyarc and a wall.
//!
//! **Frame and signs** (stated once): particle A is the first body, B the second (a wall is
//! always B). The normal **n** points from A to B and is perpendicular to the chord joining the
//! boundary intersection points; the overlap area is positive when the bodies touch; the contact
//! point is the centroid of the overlap region; the depth is the overlap region's extent along
//! **n**. Forces on B are `+F`, forces on A are `−F`.
//!
//! The overlap of two convex bodies is convex and its boundary alternates between pieces of ∂A
//! lying inside B and pieces of ∂B lying inside A; the pieces meet at the crossing points of the
//! two outlines. The area and centroid are the sum of the polygon through the crossing points and
//! arc junctions plus one circular segment per arc piece (docs/theory.md §1.4, exact across arc
//! junctions). The normal comes from the area gradient: translating B by d**x** changes the
//! overlap area by −ℓ **n**·d**x** with ℓ**n** = Σ_A-pieces rperp(exit − entry), which for the
//! common two-crossing case is the chord rule (**n** ⟂ P1P2, ℓ = |P2 − P1|).

mod disc_wall;
mod lanes;
mod lens_lanes;
mod polyarc_polyarc;
mod polyarc_wall;
mod region;

pub use disc_wall::disc_wall;
pub(crate) use lanes::LANES;
pub(crate) use lens_lanes::{certified_lens_lanes, LensClear, LensLane};
pub use polyarc_polyarc::{
    disc_disc, polyarc_polyarc, polyarc_polyarc_near, polyarc_polyarc_near_checked,
    polyarc_polyarc_near_gap, polyarc_polyarc_near_hinted, polyarc_polyarc_near_hints, ArcHint,
    LensArcs,
};
pub use polyarc_wall::{polyarc_wall, polyarc_wall_checked};
pub use region::{support, WorldArc};

use crate::math::Vec2;

/// Why the geometry of an overlap that exists could not be built: the contact is lost for that
/// step (no force). The world counts these and stops when they exceed its bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
pub enum GeometryFailure {
    /// More outline crossings than the routine holds.
    #[error("too many outline crossings")]
    TooManyCrossings,
    /// An odd number of crossings, or entries and exits that do not alternate.
    #[error("crossings that do not pair into entries and exits")]
    UnpairedCrossings,
    /// The overlap region had more vertices than the routine holds.
    #[error("an overlap region with too many vertices")]
    RegionOverflow,
}

/// The geometry of one contact, in world coordinates (SI).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactGeometry {
    /// Overlap area A (m², per unit thickness it is m³/m).
    pub area: f64,
    /// Effective chord length ℓ = |Σ rperp(exit − entry)| (m); |P2 − P1| for a simple overlap.
    pub chord: f64,
    /// Unit normal from A to B, perpendicular to the chord.
    pub normal: Vec2,
    /// Contact point: the centroid of the overlap region (m).
    pub point: Vec2,
    /// Extent of the overlap region along the normal (m); r_i + r_j − D for a lens.
    pub depth: f64,
    /// First chord end (where ∂A enters B, going counter-clockwise along A).
    pub p1: Vec2,
    /// Second chord end (where ∂A leaves B).
    pub p2: Vec2,
    /// Number of outline crossings (2 for an ordinary contact).
    pub crossings: u8,
}

impl ContactGeometry {
    /// Equivalent depth A/ℓ (m); → 2δ/3 for two circles at small overlap.
    pub fn equivalent_depth(&self) -> f64 {
        if self.chord > 0.0 {
            self.area / self.chord
        } else {
            0.0
        }
    }
}
