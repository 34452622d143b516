//! The step of a world of discs as one sweep over the particles (docs/theory.md §2.3, "The
//! step of a world of discs as one sweep"; measured in docs/performance.md, "Thirteenth round").
//!
//! The classic step runs the pair pass over every candidate pair, then the force sums and
//! the integration over every particle: at 100 000 discs the pairs' packed forces and the
//! particles' state are written by the first pass and read again by the second from main
//! memory. Here the particles are cut into a few **stripes** (one on one thread, four per thread on more), and
//! each stripe walks its particles in **blocks**: the pairs whose first particle is in the
//! block, then the block's particles summed and integrated, while what the pairs wrote is
//! still in the cache.
//!
//! Why the results are those of the classic step, bit for bit:
//! - a pair's force reads only the state at the start of the step: the integration writes
//!   the new state to a second set of arrays (swapped in at the end), so no pair ever sees
//!   a particle already moved;
//! - a particle is summed once every pair it belongs to has its packed force: the pairs are
//!   sorted by their first particle (the lower id), so the pairs of particle i are those of
//!   blocks up to i's own, all done before i's block is integrated — unless a pair's first
//!   particle lies in an **earlier stripe**, which another thread may not have reached. Such
//!   particles are *deferred*: integrated after every stripe is done (the test is O(1): the
//!   first entry of i's adjacency is its pair with the lowest first particle);
//! - each particle's force sum runs over its pairs in slot order and then its walls, by the
//!   same operations as the classic pass ([`super::Stepper`], [`super::contacts::ForceGather`]);
//! - the pair summaries and the state scans are merged by associative and commutative rules
//!   (maxima and minima with ties to the lower index, sums of counts), so neither the
//!   stripes nor the deferral change them.
//!
//! The walls' contacts are taken before the pairs (they read only the state at the start of
//! the step, as the pairs do) and the walls moved, so that the sweep finds each particle's
//! wall contacts ready and the walls where the classic pass has them.

use super::checks::StateScan;
use super::contacts::{
    merge_summaries, ContactRecord, ForceGather, PairForce, PassSummary, NO_PAIRS,
};
use super::timing::{Laps, StepStage};
use super::{Kinematics, Loads, Stepper, World};
use crate::contact::law::ContactLaw;
use crate::math::Vec2;
use rayon::prelude::*;

/// Particles per block of a stripe's sweep: the block's pairs (≈ 3 per particle, 144 bytes
/// each with their record, spring and packed force) and its particles' state stay well inside
/// a core's L2. Never changes results.
const BLOCK: usize = 256;

/// The fewest particles of a stripe (≈ 25 µs of work: a join costs a few µs). Never changes
/// results; small enough that the tests' 600-disc pour runs as several stripes.
const MIN_STRIPE: usize = 128;

/// Stripes for `threads` worker threads: one on one thread; on more, STRIPES_PER_THREAD each,
/// so that work stealing evens out a thread slowed by the host.
fn stripes_for(threads: usize) -> usize {
    if threads <= 1 {
        1
    } else {
        STRIPES_PER_THREAD * threads
    }
}

/// See [`stripes_for`].
const STRIPES_PER_THREAD: usize = 4;

/// The second set of kinematic arrays the sweep writes the new state into (swapped with
/// the particles' own at the end of each step). Scratch: never saved, never read between steps.
#[derive(Clone, Debug, Default)]
pub(super) struct Spare {
    pos: Vec<Vec2>,
    vel: Vec<Vec2>,
    angle: Vec<f64>,
    omega: Vec<f64>,
}

/// One stripe's outputs: its particles' new kinematics, unbalanced forces and contact counts.
struct Out<'a> {
    lo: usize,
    pos: &'a mut [Vec2],
    vel: &'a mut [Vec2],
    angle: &'a mut [f64],
    omega: &'a mut [f64],
    force: &'a mut [Vec2],
    torque: &'a mut [f64],
    count: &'a mut [u32],
}

/// One stripe's pairs: slots `first..first + recs.len()`.
struct PairPart<'a> {
    first: usize,
    recs: &'a mut [ContactRecord],
    hists: &'a mut [f64],
    pfs: &'a mut [PairForce],
}

/// Cut `v` at the (ascending) offsets `cuts` (the last one its length) into consecutive
/// mutable pieces.
fn cut<'a, T>(mut v: &'a mut [T], cuts: &[usize]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(cuts.len());
    let mut at = 0;
    for &c in cuts {
        let (head, tail) = std::mem::take(&mut v).split_at_mut(c - at);
        out.push(head);
        v = tail;
        at = c;
    }
    out
}

impl World {
    /// The pairs, walls, force sums and integration of one step of a world of discs
    /// (see the module's notes). Laps the walls (with the walls' motion), the sweep (as
    /// `pairs`) and the deferred particles (as `integrate`).
    pub(super) fn fused_disc_step(&mut self, laps: &mut Laps) -> StateScan {
        let walls = self.wall_contacts();
        self.move_walls();
        laps.lap(self, StepStage::Walls);
        let law = std::sync::Arc::clone(&self.law);
        let (scan, pairs) = if let Some(l) = law.as_linear() {
            self.sweep(l, laps)
        } else if let Some(l) = law.as_overlap_area() {
            self.sweep(l, laps)
        } else {
            self.sweep(law.as_ref(), laps)
        };
        self.set_checks(pairs, walls);
        scan
    }

    fn sweep<L: ContactLaw + ?Sized>(
        &mut self,
        law: &L,
        laps: &mut Laps,
    ) -> (StateScan, PassSummary) {
        let n = self.particles.len();
        let npairs = self.neighbours.pairs.len();
        let mut contacts = std::mem::take(&mut self.contacts);
        let mut history = std::mem::take(&mut self.history);
        let mut forces = std::mem::take(&mut self.pair_force);
        contacts.resize(npairs, ContactRecord::default());
        history.resize(npairs, 0.0);
        forces.resize(npairs, PairForce::default());
        let mut spare = std::mem::take(&mut self.spare);
        spare.pos.resize(n, Vec2::ZERO);
        spare.vel.resize(n, Vec2::ZERO);
        spare.angle.resize(n, 0.0);
        spare.omega.resize(n, 0.0);
        let mut force = std::mem::take(&mut self.particles.force);
        let mut torque = std::mem::take(&mut self.particles.torque);
        let mut count = std::mem::take(&mut self.particles.contacts);
        force.resize(n, Vec2::ZERO);
        torque.resize(n, 0.0);
        count.resize(n, 0);

        // the stripes: particle ranges [bounds[s], bounds[s + 1]) and their first pair slots
        let stripes = self.sweep_stripes.unwrap_or_else(|| {
            (n / MIN_STRIPE).clamp(1, stripes_for(rayon::current_num_threads()))
        });
        let bounds: Vec<usize> = (0..=stripes).map(|s| s * n / stripes).collect();
        let pairs = &self.neighbours.pairs;
        // the deferral test and the blocks' runs of slots rely on this order
        debug_assert!(pairs.windows(2).all(|w| w[0] < w[1]) && pairs.iter().all(|p| p[0] < p[1]));
        let pair_bounds: Vec<usize> = bounds
            .iter()
            .map(|&lo| pairs.partition_point(|pr| (pr[0] as usize) < lo))
            .collect();
        let this = &*self;
        let stepper = Stepper::of(&this.params, &this.walls);
        let mut outs: Vec<Out> = {
            let c = &bounds[1..];
            let (pos, vel) = (cut(&mut spare.pos, c), cut(&mut spare.vel, c));
            let (angle, omega) = (cut(&mut spare.angle, c), cut(&mut spare.omega, c));
            let (f, t, k) = (cut(&mut force, c), cut(&mut torque, c), cut(&mut count, c));
            pos.into_iter()
                .zip(vel)
                .zip(angle.into_iter().zip(omega))
                .zip(f.into_iter().zip(t).zip(k))
                .enumerate()
                .map(
                    |(s, (((pos, vel), (angle, omega)), ((force, torque), count)))| Out {
                        lo: bounds[s],
                        pos,
                        vel,
                        angle,
                        omega,
                        force,
                        torque,
                        count,
                    },
                )
                .collect()
        };
        let parts: Vec<PairPart> = {
            let c = &pair_bounds[1..];
            cut(&mut contacts, c)
                .into_iter()
                .zip(cut(&mut history, c))
                .zip(cut(&mut forces, c))
                .enumerate()
                .map(|(s, ((recs, hists), pfs))| PairPart {
                    first: pair_bounds[s],
                    recs,
                    hists,
                    pfs,
                })
                .collect()
        };
        // first pass: each stripe's sweep; the deferred particles are listed
        let swept: Vec<(PassSummary, StateScan, Vec<u32>)> = outs
            .par_iter_mut()
            .zip(parts)
            .map(|(out, part)| this.sweep_stripe(law, &stepper, out, part))
            .collect();
        let swept_time = laps.split();
        let mut summary = NO_PAIRS;
        let mut scan = StateScan::default();
        let mut deferred = Vec::with_capacity(swept.len());
        for (s, sc, d) in swept {
            summary = merge_summaries(summary, s);
            scan = StateScan::merge(scan, sc);
            deferred.push(d);
        }
        // second pass: the deferred particles, every packed force now written
        let gather = this.gather(&forces, 0);
        let late = outs
            .par_iter_mut()
            .zip(deferred)
            .map(|(out, list)| {
                let mut scan = StateScan::default();
                for i in list {
                    scan = StateScan::merge(
                        scan,
                        this.advance_into(&stepper, &gather, out, i as usize),
                    );
                }
                scan
            })
            .reduce(StateScan::default, StateScan::merge);
        drop(outs);
        let scan = StateScan::merge(scan, late);
        let p = &mut self.particles;
        std::mem::swap(&mut p.pos, &mut spare.pos);
        std::mem::swap(&mut p.vel, &mut spare.vel);
        std::mem::swap(&mut p.angle, &mut spare.angle);
        std::mem::swap(&mut p.omega, &mut spare.omega);
        p.force = force;
        p.torque = torque;
        p.contacts = count;
        self.spare = spare;
        self.contacts = contacts;
        self.history = history;
        self.pair_force = forces;
        Laps::add(self, StepStage::Pairs, swept_time);
        laps.lap(self, StepStage::Integrate);
        (scan, summary)
    }

    /// One stripe's sweep: block by block, its pairs, then its particles that are not
    /// deferred. Returns its pairs' summary, its particles' scan and its deferred particles.
    fn sweep_stripe<L: ContactLaw + ?Sized>(
        &self,
        law: &L,
        stepper: &Stepper,
        out: &mut Out,
        part: PairPart,
    ) -> (PassSummary, StateScan, Vec<u32>) {
        let pairs = &self.neighbours.pairs;
        let (lo, hi) = (out.lo, out.lo + out.pos.len());
        let PairPart {
            first,
            recs,
            hists,
            pfs,
        } = part;
        let (mut summary, mut scan, mut deferred) = (NO_PAIRS, StateScan::default(), Vec::new());
        let mut done = first; // the pairs before this slot have their packed forces
        let mut b0 = lo;
        while b0 < hi {
            let b1 = (b0 + BLOCK).min(hi);
            let end =
                done + pairs[done..first + pfs.len()].partition_point(|pr| (pr[0] as usize) < b1);
            let run = (
                &mut recs[done - first..end - first],
                &mut hists[done - first..end - first],
                &mut pfs[done - first..end - first],
            );
            summary = merge_summaries(summary, self.disc_pair_run(law, done, run));
            done = end;
            let gather = self.gather(&pfs[..done - first], first);
            for i in b0..b1 {
                if self.first_partner(i).is_some_and(|a| a < lo) {
                    deferred.push(i as u32);
                } else {
                    scan = StateScan::merge(scan, self.advance_into(stepper, &gather, out, i));
                }
            }
            b0 = b1;
        }
        (summary, scan, deferred)
    }

    /// The lowest particle id particle `i` shares a candidate pair with as its second
    /// particle, if any: the first entry of its adjacency (slot order is pair order, and the
    /// pairs are sorted by their first particle).
    #[inline]
    fn first_partner(&self, i: usize) -> Option<usize> {
        let (s, t) = (
            *self.adjacency_start.get(i)?,
            *self.adjacency_start.get(i + 1)?,
        );
        if s == t {
            return None; // no pairs
        }
        let e = self.adjacency[s as usize];
        (e & 1 == 1).then(|| self.neighbours.pairs[(e >> 1) as usize][0] as usize)
    }

    /// What a force sum reads, with the packed forces of slots `first..first + pfs.len()`.
    pub(super) fn gather<'a>(&'a self, pfs: &'a [PairForce], first: usize) -> ForceGather<'a> {
        ForceGather {
            pairs: pfs,
            first_pair: first,
            adjacency: &self.adjacency,
            start: &self.adjacency_start,
            walls: &self.wall_contacts,
            wall_start: &self.wall_list.start,
        }
    }

    /// Particle `i` summed and integrated into its stripe's outputs.
    #[inline(always)]
    fn advance_into(
        &self,
        stepper: &Stepper,
        gather: &ForceGather,
        out: &mut Out,
        i: usize,
    ) -> StateScan {
        let p = &self.particles;
        let loads = Loads {
            mass: p.mass[i],
            inertia: p.inertia[i],
            force: p.external_force[i],
            torque: p.external_torque[i],
        };
        let old = Kinematics {
            x: p.pos[i],
            v: p.vel[i],
            th: p.angle[i],
            w: p.omega[i],
        };
        let (new, (f, t, k), scan) = stepper.advance(i, gather.at(i), loads, old);
        let j = i - out.lo;
        out.pos[j] = new.x;
        out.vel[j] = new.v;
        out.angle[j] = new.th;
        out.omega[j] = new.w;
        out.force[j] = f;
        out.torque[j] = t;
        out.count[j] = k;
        scan
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boundary::{AxisControl, Wall};
    use crate::contact::law::LawSpec;
    use crate::dynamics::LocalDamping;
    use crate::shape::Polyarc;
    use crate::WorldParams;

    /// `n` discs of radii 2 and 1.9 mm on a touching checkerboard of rows of 20, with random
    /// velocities and spins, in a box whose lid is a servo pushing down on them.
    fn box_of_discs(n: usize, seed: u64) -> World {
        use rand::{Rng, SeedableRng};
        let shapes = [2e-3, 1.9e-3].map(|r| Polyarc::disc(r).unwrap()).to_vec();
        let params = WorldParams {
            gravity: Vec2::new(0.0, -9.81),
            dt: 2e-7,
            friction: 0.5774,
            local_damping: 0.7,
            damping_mode: LocalDamping::Contacting,
            ..Default::default()
        };
        let mut w = World::new(shapes, LawSpec::default().build().unwrap(), params);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        for k in 0..n {
            let (r, c) = (k / 20, k % 20);
            let x = Vec2::new(3.9e-3 * (c as f64 + 0.6), 3.9e-3 * (r as f64 + 0.6));
            let i = w.add_particle((r + c) % 2, x, 0.0, 7800.0);
            w.particles.vel[i] = Vec2::new(rng.gen_range(-0.2..0.2), rng.gen_range(-0.2..0.2));
            w.particles.omega[i] = rng.gen_range(-20.0..20.0);
        }
        let top = 3.9e-3 * (n.div_ceil(20) as f64 + 0.1);
        w.add_wall(Wall::new(Vec2::ZERO, Vec2::new(0.0, 1.0), 0.176));
        w.add_wall(Wall::new(Vec2::ZERO, Vec2::new(1.0, 0.0), 0.176));
        w.add_wall(Wall::new(
            Vec2::new(0.0795, 0.0),
            Vec2::new(-1.0, 0.0),
            0.176,
        ));
        let mut lid = Wall::new(Vec2::new(0.0, top), Vec2::new(0.0, -1.0), 0.176);
        lid.normal_control = AxisControl::Servo {
            target: 2e3,
            relaxation: 0.3,
            max_speed: 0.05,
            memory: 0.0,
        };
        w.add_wall(lid);
        w
    }

    /// Every output of a step, bit for bit: the state hash (poses, velocities, springs, walls)
    /// and what it leaves out — the unbalanced forces and torques, the contact counts, the
    /// walls' resultants and stiffness sums, the contact records, the checks' deepest overlap.
    fn fingerprint(w: &World) -> Vec<u64> {
        let p = &w.particles;
        let mut v = vec![
            w.state_hash(),
            w.max_depth_ratio.0.to_bits(),
            w.max_depth_ratio.1 as u64,
        ];
        v.extend(p.force.iter().flat_map(|f| [f.x.to_bits(), f.y.to_bits()]));
        v.extend(p.torque.iter().map(|t| t.to_bits()));
        v.extend(p.contacts.iter().map(|&c| c as u64));
        for wall in &w.walls {
            v.extend([wall.force.x, wall.force.y, wall.normal_stiffness_sum].map(f64::to_bits));
            v.push(wall.contacts as u64);
        }
        let records: String = w.contacts.iter().map(|c| format!("{c:?}")).collect();
        v.push(records.len() as u64);
        v.extend(records.bytes().map(|b| b as u64));
        v
    }

    /// The sweep gives the classic step's every output, bit for bit, for any number of stripes
    /// (1 to 8, on one thread and on three), with particles deferred at the stripes' edges,
    /// stripes shorter than a block and longer, a servo lid, a particle added mid-run, and
    /// worlds of 1, 129 and 690 discs.
    #[test]
    fn the_sweep_is_the_classic_step_for_any_stripes() {
        for n in [1, 129, 690] {
            let run = |stripes: Option<usize>, threads: usize| {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                pool.install(|| {
                    let mut w = box_of_discs(n, 5);
                    w.classic_discs = stripes.is_none();
                    w.sweep_stripes = stripes;
                    let mut prints = Vec::new();
                    let mut deferred = false;
                    for k in 0..1_500 {
                        if k == 700 {
                            // a particle added from outside: every array grows by one
                            // (into the last row's gap: n % 20 < 15 for the sizes below)
                            let r = (n / 20) as f64;
                            let x = Vec2::new(3.9e-3 * 15.6, 3.9e-3 * (r + 0.6));
                            w.add_particle(1, x, 0.0, 7800.0);
                        }
                        w.step().unwrap();
                        if let Some(s) = stripes {
                            // some particle has a pair in an earlier stripe (the sweep's bounds)
                            let n = w.particles.len();
                            deferred |= (1..s).map(|k| k * n / s).any(|lo| {
                                (lo..n).any(|i| w.first_partner(i).is_some_and(|a| a < lo))
                            });
                        }
                        if k % 100 == 99 {
                            prints.push(fingerprint(&w));
                        }
                    }
                    assert!(
                        w.active_contacts() > 0 || n == 1,
                        "contacts must be exercised"
                    );
                    (prints, deferred)
                })
            };
            let (classic, _) = run(None, 1);
            for threads in [1, 3] {
                for stripes in 1..=8 {
                    let (swept, deferred) = run(Some(stripes), threads);
                    if n >= 129 && stripes > 1 {
                        assert!(deferred, "{n} discs, {stripes} stripes: none deferred");
                    }
                    assert!(
                        swept == classic,
                        "{n} discs, {stripes} stripes on {threads} threads: not the classic step"
                    );
                }
            }
        }
    }
}
