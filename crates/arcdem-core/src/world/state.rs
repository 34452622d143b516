//! The saved form of a [`World`]: [`WorldState`] (continuation state, plain arrays a Python
//! user can load) and the checks that a loaded state is consistent ([`StateError`]).

use super::particles::ParticleState;
use super::{World, WorldParams};
use crate::boundary::Wall;
use crate::broad_phase::VerletList;
use crate::contact::law::ContactLaw;
use crate::shape::Polyarc;
use serde::{Deserialize, Serialize};

/// The continuation state of a [`World`]: particles (struct of arrays, SI), walls, time, and
/// the tangential-spring histories of the touching pairs. Shapes and the contact law are kept
/// by the owner as specs. Serialises to plain arrays a Python user can load.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldState {
    /// Parameters (time step, gravity, damping, friction, skin).
    pub params: WorldParams,
    /// Simulated time (s).
    pub time: f64,
    /// Steps taken.
    pub step_index: u64,
    /// Particle state.
    pub particles: ParticleState,
    /// Walls (position, normal, velocity, controls, friction).
    pub walls: Vec<Wall>,
    /// Touching pairs with a non-zero tangential spring, sorted.
    pub pairs: Vec<[u32; 2]>,
    /// Their tangential spring forces (N/m), aligned with `pairs`.
    pub pair_history: Vec<f64>,
    /// Non-zero particle–wall tangential springs.
    pub wall_history: Vec<WallHistory>,
    /// Contact geometries that failed so far ([`World::geometry_failures`]).
    #[serde(default)]
    pub geometry_failures: u64,
}

/// One particle–wall tangential spring of a [`WorldState`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WallHistory {
    /// Particle id.
    pub particle: u32,
    /// Wall index.
    pub wall: u32,
    /// Tangential spring force (N/m).
    pub value: f64,
}

/// Why a [`WorldState`] cannot be loaded.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum StateError {
    /// A particle array is shorter or longer than `particles.x`.
    #[error("particles.{field} has {len} entries, particles.x has {expected}")]
    LengthMismatch {
        /// the array's name
        field: &'static str,
        /// its length
        len: usize,
        /// the number of particles (length of `particles.x`)
        expected: usize,
    },
    /// A particle refers to a shape that does not exist.
    #[error("particle {particle} uses shape {shape} but only {shapes} shapes are defined")]
    UnknownShape {
        /// particle id
        particle: usize,
        /// its shape index
        shape: u32,
        /// number of shapes defined
        shapes: usize,
    },
    /// `pairs` and `pair_history` are not aligned.
    #[error("pairs and pair_history differ in length")]
    PairHistoryMismatch,
    /// A pair names a particle that does not exist.
    #[error("pairs names particle {particle}, which does not exist")]
    UnknownPairParticle {
        /// particle id
        particle: usize,
    },
    /// A wall spring names a particle or wall that does not exist.
    #[error("wall_history names particle {particle} / wall {wall}, which do not exist")]
    UnknownWallContact {
        /// particle id
        particle: usize,
        /// wall index
        wall: usize,
    },
}

impl World {
    /// Everything needed to continue this world bit for bit (shapes and law excepted, which the
    /// caller stores as specs): see [`WorldState`].
    pub fn state(&self) -> WorldState {
        let nw = self.walls.len();
        let mut pairs = Vec::new();
        let mut pair_history = Vec::new();
        for (pr, &h) in self.neighbours.pairs.iter().zip(&self.history) {
            if h != 0.0 {
                pairs.push(*pr);
                pair_history.push(h);
            }
        }
        let wall_history = self
            .wall_history
            .iter()
            .enumerate()
            .filter(|(_, &h)| h != 0.0)
            .map(|(k, &h)| WallHistory {
                particle: (k / nw) as u32,
                wall: (k % nw) as u32,
                value: h,
            })
            .collect();
        WorldState {
            params: self.params.clone(),
            time: self.time,
            step_index: self.step_index,
            particles: self.particles.saved(),
            walls: self.walls.clone(),
            pairs,
            pair_history,
            wall_history,
            geometry_failures: self.geometry_failures,
        }
    }

    /// Rebuild a world from its shapes, law and a [`WorldState`]; stepping it continues the
    /// saved run bit for bit (the neighbour list is rebuilt on the first step; only touching
    /// pairs carry history, and forces are summed in pair order, so the extra or missing
    /// non-touching candidates change nothing).
    pub fn from_state(
        shapes: Vec<Polyarc>,
        law: Box<dyn ContactLaw>,
        state: &WorldState,
    ) -> Result<World, StateError> {
        let s = state;
        let q = &s.particles;
        let n = q.x.len();
        if let Some(&(field, len)) = q.lengths().iter().find(|&&(_, len)| len != n) {
            return Err(StateError::LengthMismatch {
                field,
                len,
                expected: n,
            });
        }
        if let Some(k) = q.shape.iter().position(|&c| c as usize >= shapes.len()) {
            return Err(StateError::UnknownShape {
                particle: k,
                shape: q.shape[k],
                shapes: shapes.len(),
            });
        }
        if s.pairs.len() != s.pair_history.len() {
            return Err(StateError::PairHistoryMismatch);
        }
        if let Some(&i) = s.pairs.iter().flatten().find(|&&i| i as usize >= n) {
            return Err(StateError::UnknownPairParticle {
                particle: i as usize,
            });
        }
        let mut w = World::new(shapes, law, s.params.clone());
        for i in 0..n {
            w.push_particle(q.row(i));
        }
        w.walls = s.walls.clone();
        w.time = s.time;
        w.step_index = s.step_index;
        w.neighbours = VerletList::new(s.params.skin);
        w.neighbours.pairs = s.pairs.clone();
        w.history = s.pair_history.clone();
        w.geometry_failures = s.geometry_failures;
        let nw = w.walls.len();
        w.wall_history = vec![0.0; n * nw];
        for h in &s.wall_history {
            let (i, j) = (h.particle as usize, h.wall as usize);
            if i >= n || j >= nw {
                return Err(StateError::UnknownWallContact {
                    particle: i,
                    wall: j,
                });
            }
            w.wall_history[i * nw + j] = h.value;
        }
        Ok(w)
    }
}
