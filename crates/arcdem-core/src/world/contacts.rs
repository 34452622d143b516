//! The contact set of a [`World`]: the candidate pairs (Verlet list) with their tangential
//! springs and [`ContactRecord`]s, the per-particle adjacency (CSR), the particle–wall contacts,
//! and the passes that fill them each step and sum them per particle.
//!
//! Every parallel pass writes to its own slot (a pair, a particle × wall) and every sum is
//! taken per particle in a fixed order, so results do not depend on the thread count.

use super::{World, MIN_CHUNK};
use crate::math::Vec2;
use rayon::prelude::*;

/// The state of one particle–particle contact after a step (aligned with the pair list).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactRecord {
    /// True when the pair overlaps.
    pub active: bool,
    /// Force on the second particle B (N/m); A gets the opposite.
    pub force: Vec2,
    /// Contact point (overlap centroid, m).
    pub point: Vec2,
    /// Unit normal from A to B.
    pub normal: Vec2,
    /// Normal force (N/m).
    pub normal_force: f64,
    /// Tangential force along perp(normal) (N/m).
    pub tangential_force: f64,
    /// Normal tangent stiffness (N/m²).
    pub normal_stiffness: f64,
    /// Overlap depth (m).
    pub depth: f64,
    /// Coulomb limit reached.
    pub sliding: bool,
    /// The pair overlapped but its geometry could not be built
    /// ([`crate::narrow_phase::GeometryFailure`]): no force this step.
    pub failed: bool,
}

/// The state of one particle–wall contact after a step (indexed particle × wall).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct WallContact {
    pub(crate) failed: bool,
    /// Penetration depth over the particle's smallest half-width (the runaway check).
    pub(crate) depth_ratio: f64,
    pub(crate) active: bool,
    pub(crate) force_on_particle: Vec2,
    pub(crate) torque_on_particle: f64,
    pub(crate) kn: f64,
    pub(crate) kt: f64,
    pub(crate) cn: f64,
}

impl World {
    pub(super) fn update_neighbours(&mut self) {
        if !self.neighbours.needs_rebuild(&self.particles.pos) {
            return;
        }
        let old_pairs = std::mem::take(&mut self.neighbours.pairs);
        let old_hist = std::mem::take(&mut self.history);
        self.neighbours
            .build(&self.particles.pos, &self.particles.bounding);
        let pairs = &self.neighbours.pairs;
        // carry tangential histories over by merging the two sorted lists
        let mut hist = vec![0.0; pairs.len()];
        let mut k = 0;
        for (new_idx, pr) in pairs.iter().enumerate() {
            while k < old_pairs.len() && old_pairs[k] < *pr {
                k += 1;
            }
            if k < old_pairs.len() && old_pairs[k] == *pr && k < old_hist.len() {
                hist[new_idx] = old_hist[k];
            }
        }
        self.history = hist;
        self.contacts = vec![ContactRecord::default(); pairs.len()];
        // CSR adjacency: for each particle, its pair slots (slot << 1 | is_b), in slot order
        let n = self.particles.len();
        let mut start = vec![0u32; n + 1];
        for pr in pairs {
            start[pr[0] as usize + 1] += 1;
            start[pr[1] as usize + 1] += 1;
        }
        for i in 0..n {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut adj = vec![0u32; 2 * pairs.len()];
        for (k, pr) in pairs.iter().enumerate() {
            for (side, &p) in pr.iter().enumerate() {
                adj[fill[p as usize] as usize] = ((k as u32) << 1) | side as u32;
                fill[p as usize] += 1;
            }
        }
        self.adjacency_start = start;
        self.adjacency = adj;
    }

    pub(super) fn particle_contacts(&mut self) {
        let mut contacts = std::mem::take(&mut self.contacts);
        let mut history = std::mem::take(&mut self.history);
        let this = &*self;
        let pairs = &this.neighbours.pairs;
        let law = this.law.as_ref();
        let disc_fast = !law.needs_area();
        // each pair writes its own record and history slot; the worst depth ratio is a max,
        // which does not depend on the order of reduction (ties go to the lower pair slot)
        // (worst ratio, its slot, failed geometries, the first failed slot)
        let (worst_ratio, worst_slot, failed, first_failed) = contacts
            .par_iter_mut()
            .zip(history.par_iter_mut())
            .zip(pairs.par_iter())
            .with_min_len(MIN_CHUNK)
            .enumerate()
            .map(|(k, ((rec, hist), pr))| {
                let (r, h, ratio) =
                    this.pair_contact(pr[0] as usize, pr[1] as usize, *hist, law, disc_fast);
                let failed = r.failed;
                *rec = r;
                *hist = h;
                (ratio, k, failed as u64, if failed { k } else { usize::MAX })
            })
            .reduce(
                || (0.0, usize::MAX, 0, usize::MAX),
                |x, y| {
                    let worst = if y.0 > x.0 || (y.0 == x.0 && y.1 < x.1) {
                        (y.0, y.1)
                    } else {
                        (x.0, x.1)
                    };
                    (worst.0, worst.1, x.2 + y.2, x.3.min(y.3))
                },
            );
        let worst = (worst_ratio, worst_slot);
        self.contacts = contacts;
        self.history = history;
        self.failures_now = failed;
        self.first_failure_now = (first_failed != usize::MAX).then(|| {
            let [a, b] = self.neighbours.pairs[first_failed];
            (a as usize, super::checks::Contactee::Particle(b as usize))
        });
        self.max_depth_ratio = if worst.1 == usize::MAX || worst.0 <= 0.0 {
            (0.0, 0)
        } else {
            (worst.0, self.neighbours.pairs[worst.1][0] as usize)
        };
    }

    /// Every particle × wall contact (in parallel, one slot each), then each wall's resultant
    /// force, stiffness sums and contact count, summed in particle order.
    pub(super) fn wall_contacts(&mut self) {
        let n = self.particles.len();
        let nw = self.walls.len();
        self.wall_history.resize(n * nw, 0.0);
        self.wall_contacts.resize(n * nw, WallContact::default());
        if nw == 0 {
            return;
        }
        let mut wall_contacts = std::mem::take(&mut self.wall_contacts);
        let mut wall_history = std::mem::take(&mut self.wall_history);
        let this = &*self;
        wall_contacts
            .par_chunks_mut(nw)
            .zip(wall_history.par_chunks_mut(nw))
            .with_min_len(MIN_CHUNK / nw.max(1))
            .enumerate()
            .for_each(|(i, (wcs, hs))| {
                for (w, (wc, h)) in wcs.iter_mut().zip(hs.iter_mut()).enumerate() {
                    (*wc, *h) = this.wall_contact(i, w, *h);
                }
            });
        self.wall_contacts = wall_contacts;
        self.wall_history = wall_history;
        // resultant and stiffness sums per wall, summed in particle order; the deepest wall
        // overlap joins the runaway check, and failed wall geometries the failure count
        for w in 0..nw {
            let (mut f, mut kn, mut kt, mut cn, mut c) = (Vec2::ZERO, 0.0, 0.0, 0.0, 0);
            for i in 0..n {
                let wc = &self.wall_contacts[i * nw + w];
                if wc.active {
                    f -= wc.force_on_particle;
                    kn += wc.kn;
                    kt += wc.kt;
                    cn += wc.cn;
                    c += 1;
                    if wc.depth_ratio > self.max_depth_ratio.0 {
                        self.max_depth_ratio = (wc.depth_ratio, i);
                    }
                } else if wc.failed {
                    self.failures_now += 1;
                    if self.first_failure_now.is_none() {
                        self.first_failure_now = Some((i, super::checks::Contactee::Wall(w)));
                    }
                }
            }
            let wall = &mut self.walls[w];
            wall.force = f;
            wall.normal_stiffness_sum = kn;
            wall.tangential_stiffness_sum = kt;
            wall.normal_damping_sum = cn;
            wall.contacts = c;
        }
    }

    pub(super) fn sum_forces(&mut self) {
        let nw = self.walls.len();
        let g = self.params.gravity;
        let (contacts, adj, start, wc) = (
            &self.contacts,
            &self.adjacency,
            &self.adjacency_start,
            &self.wall_contacts,
        );
        let p = &mut self.particles;
        let (pos, mass, ext) = (&p.pos, &p.mass, &p.external_force);
        p.force
            .par_iter_mut()
            .zip(p.torque.par_iter_mut())
            .zip(p.contacts.par_iter_mut())
            .with_min_len(MIN_CHUNK)
            .enumerate()
            .for_each(|(i, ((f, m), nc))| {
                let (mut fs, mut ms, mut count) = (Vec2::ZERO, 0.0, 0u32);
                if i + 1 < start.len() {
                    for &e in &adj[start[i] as usize..start[i + 1] as usize] {
                        let c = &contacts[(e >> 1) as usize];
                        if !c.active {
                            continue;
                        }
                        let fi = if e & 1 == 1 { c.force } else { -c.force };
                        fs += fi;
                        ms += (c.point - pos[i]).cross(fi);
                        count += 1;
                    }
                }
                for w in 0..nw {
                    let c = &wc[i * nw + w];
                    if c.active {
                        fs += c.force_on_particle;
                        ms += c.torque_on_particle;
                        count += 1;
                    }
                }
                *f = fs + g * mass[i] + ext[i];
                *m = ms;
                *nc = count;
            });
    }
}
