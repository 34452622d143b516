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
pub use pluviation::{Pluviation, PluviationParams, PluviationPhase};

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
