//! Test protocols: each stage is a serialisable state machine that advances a [`crate::World`]
//! by a number of steps, so that a driver can show progress and checkpoint between calls and a
//! resumed run repeats an uninterrupted one bit for bit.
//! Data flows one way: [`mix`] → [`pluviation`] (master pack) → [`specimen`] (tilt and trim)
//! → [`consolidation`] → [`biaxial`] (shearing).

pub mod biaxial;
pub mod consolidation;
pub mod mix;
pub mod pluviation;
pub mod specimen;

pub use biaxial::{Biaxial, BiaxialParams, BiaxialRecord, Boundary};
pub use consolidation::{Consolidation, ConsolidationParams, ConsolidationPhase, Equilibrium};
pub use mix::{ParticleMix, SizeClass};
pub use pluviation::{Pluviation, PluviationParams, PluviationPhase, Pouring};

use crate::World;

/// How far a stage has come, for a progress display.
#[derive(Clone, Debug, PartialEq)]
pub struct Progress {
    /// Fraction done, 0 to 1.
    pub fraction: f64,
    /// One line on the state (void ratio, stress ratio, …).
    pub message: String,
}

/// A stage of a test (pouring, consolidation, shearing): a serialisable state machine that
/// advances a [`World`] in chunks of steps, so a driver can show progress and checkpoint between
/// calls (the stage's own value, cloned with the world, is its snapshot: advancing the clone
/// repeats the original bit for bit).
pub trait Stage {
    /// Advance by up to `steps` steps (fewer when the stage ends).
    fn advance(&mut self, world: &mut World, steps: u64) -> Result<(), StageError>;
    /// True when the stage has ended (converged, or given up at its time limit).
    fn is_done(&self) -> bool;
    /// Progress, for display.
    fn report(&self, world: &World) -> Progress;
}

/// A stage that cannot be set up: the message names what is wrong, with the sizes.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum SetupError {
    /// A shape of the mix is invalid.
    #[error(transparent)]
    Shape(#[from] crate::shape::ShapeError),
    /// A parameter (of the contact law, say) is out of range.
    #[error(transparent)]
    Parameter(#[from] crate::param::InvalidParameter),
    /// The pluviation container is too narrow for the grains.
    #[error("container width {width} m must exceed four particle sizes ({need} m)")]
    ContainerTooNarrow {
        /// container width (m)
        width: f64,
        /// four largest particle sizes (m)
        need: f64,
    },
    /// The curtain band is lower than the largest grain.
    #[error("curtain height {height} m must be at least the largest particle size {need} m")]
    CurtainTooLow {
        /// curtain height (m)
        height: f64,
        /// largest particle size (m)
        need: f64,
    },
    /// The curtain's solid fraction is out of range.
    #[error("curtain solid fraction must lie in (0, 0.6], got {0}")]
    CurtainSolidFraction(f64),
    /// The tilted specimen rectangle does not fit the pack's usable region.
    #[error(
        "a {:.1} × {:.1} mm specimen tilted by {:.1}° needs a {:.1} × {:.1} mm region of the master pack, but its usable region is {:.1} × {:.1} mm (more particles, a wider container or a smaller margin would help)",
        .width * 1e3, .height * 1e3, .tilt.to_degrees(), .need[0] * 1e3, .need[1] * 1e3, .have[0] * 1e3, .have[1] * 1e3
    )]
    DoesNotFit {
        /// specimen width W0 (m)
        width: f64,
        /// specimen height H0 (m)
        height: f64,
        /// tilting angle δ (rad)
        tilt: f64,
        /// width and height of the region the rotated rectangle needs (m)
        need: [f64; 2],
        /// width and height of the usable region (m)
        have: [f64; 2],
    },
    /// The tilted specimen rectangle does not fit under the pack's local free surface.
    #[error(
        "a {:.1} × {:.1} mm specimen tilted by {:.1}° spans {:.1} × {:.1} mm of the master pack{}{}; more particles, a wider container or a smaller margin would help",
        .width * 1e3, .height * 1e3, .tilt.to_degrees(), .need[0] * 1e3, .need[1] * 1e3,
        if .need[0] > *.have_width { format!(", wider than the {:.1} mm between the walls' margins", .have_width * 1e3) } else { String::new() },
        if *.short > 0.0 { format!(", and the free surface is {:.1} mm too low for it (margins included)", .short * 1e3) } else { String::new() }
    )]
    DoesNotFitSurface {
        /// specimen width W0 (m)
        width: f64,
        /// specimen height H0 (m)
        height: f64,
        /// tilting angle δ (rad)
        tilt: f64,
        /// width and height the rotated rectangle spans (m)
        need: [f64; 2],
        /// width between the walls' margins (m)
        have_width: f64,
        /// how much higher the surface would have to be (m; 0 if only the width is short)
        short: f64,
    },
    /// Nothing was left inside the trimmed rectangle.
    #[error("the trimmed region holds no particles")]
    EmptyTrim,
}

/// A stage that had to stop.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum StageError {
    /// The simulation itself failed.
    #[error(transparent)]
    Sim(#[from] crate::SimError),
    /// The requested state cannot be reached; the message says why.
    #[error("{0}")]
    Unreachable(String),
}
