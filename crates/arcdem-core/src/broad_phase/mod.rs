//! Broad phase: candidate pairs from bounding circles, with a Verlet skin.
//!
//! A pair (i, j), i < j, is a candidate when |x_i − x_j| < R_i + R_j + s, with R the bounding
//! radius (rotation-invariant, so rotations never invalidate the list) and s the skin.
//! **Rebuild rule**: the list stays valid while no particle has moved more than s/2 since the
//! last build (two particles then closed the gap by at most s); [`VerletList::needs_rebuild`]
//! checks exactly that every step. Lists are sorted (i, then j), so results do not depend on the
//! thread count, and tangential histories are carried across rebuilds by a merge of sorted lists.

mod all_pairs;
mod cell_grid;

pub use all_pairs::all_pairs;
pub use cell_grid::cell_grid_pairs;

use crate::math::Vec2;
use rayon::prelude::*;

/// A Verlet neighbour list built by the cell grid.
#[derive(Clone, Debug, Default)]
pub struct VerletList {
    /// Candidate pairs (i < j), sorted.
    pub pairs: Vec<[u32; 2]>,
    /// Positions at the last build.
    reference: Vec<Vec2>,
    /// Skin s (m).
    pub skin: f64,
    /// Number of builds so far.
    pub builds: u64,
}

impl VerletList {
    /// An empty list with skin `skin` (m).
    pub fn new(skin: f64) -> Self {
        VerletList {
            skin,
            ..Default::default()
        }
    }

    /// True when some particle moved more than s/2 since the last build (or never built).
    pub fn needs_rebuild(&self, pos: &[Vec2]) -> bool {
        if self.reference.len() != pos.len() {
            return true;
        }
        let lim = 0.25 * self.skin * self.skin;
        pos.par_iter()
            .zip(&self.reference)
            .with_min_len(256)
            .any(|(p, r)| (*p - *r).norm2() > lim)
    }

    /// Positions at the last build (empty before the first).
    pub fn reference(&self) -> &[Vec2] {
        &self.reference
    }

    /// Rebuild from the cell grid.
    pub fn build(&mut self, pos: &[Vec2], radius: &[f64]) {
        self.pairs = cell_grid_pairs(pos, radius, self.skin);
        self.reference = pos.to_vec();
        self.builds += 1;
    }
}
