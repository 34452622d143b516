//! Particle shapes: the general convex polyarc, the 4-arc oval and the disc.
//!
//! Body frame: the origin is the centroid; for the oval the long axis is the body x axis,
//! so a particle's orientation angle is the direction of its long axis (rad, CCW from +x).

mod oval;
mod polyarc;

pub use oval::{EndArc, Oval};
pub use polyarc::{Arc, Polyarc};

use serde::{Deserialize, Serialize};

/// A shape that failed validation.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum ShapeError {
    /// The geometry is not a valid convex G1 polyarc; the message says which arc and why.
    #[error("invalid shape: {0}")]
    Invalid(String),
}

/// A shape description as a user writes it (SI units inside the library).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ShapeSpec {
    /// A disc of the given radius (m).
    Disc {
        /// radius (m)
        radius: f64,
    },
    /// A 4-arc oval with semi-axes a > b (m).
    Oval {
        /// semi-major axis a (m)
        a: f64,
        /// semi-minor axis b (m)
        b: f64,
        /// end-arc radius rule
        #[serde(default)]
        end_arc: EndArc,
    },
    /// A general convex polyarc given arc by arc (body frame, m and rad).
    Polyarc {
        /// the arcs, counter-clockwise
        arcs: Vec<Arc>,
    },
}

impl ShapeSpec {
    /// Build and validate the polyarc.
    pub fn build(&self) -> Result<Polyarc, ShapeError> {
        match self {
            ShapeSpec::Disc { radius } => Polyarc::disc(*radius),
            ShapeSpec::Oval { a, b, end_arc } => Oval::new(*a, *b, *end_arc)?.polyarc(),
            ShapeSpec::Polyarc { arcs } => Polyarc::new(arcs.clone()),
        }
    }
}
