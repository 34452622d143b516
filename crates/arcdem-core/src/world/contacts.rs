//! The contact set of a [`World`]: the candidate pairs (Verlet list) with their tangential
//! springs and [`ContactRecord`]s, the per-particle adjacency (CSR), the particle–wall contacts,
//! and the passes that fill them each step and sum them per particle.
//!
//! Every parallel pass writes to its own slot (a pair, a particle × wall) and every sum is
//! taken per particle in a fixed order, so results do not depend on the thread count.

use super::World;
use crate::contact::law::ContactLaw;
use crate::math::Vec2;
use crate::narrow_phase::{
    certified_lens_lanes, disc_disc, ArcHint, ContactGeometry, LensClear, LensLane, LANES,
};
use arrayvec::ArrayVec;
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
    /// The tangential spring after the step (copied to the particle × wall history).
    pub(crate) history: f64,
}

/// A candidate pair found apart: a lower bound on the distance between the two bodies (m,
/// shrunk by a relative 10⁻⁶ and 10⁻⁹ of the bounding radii against round-off) and the sum of
/// the two particles' motion bounds then ([`World::motion`]). While the sum has grown by less
/// than the bound, no point of either body can have closed the gap, so the pair is known to
/// be apart without evaluating its geometry: it gets the record and spring an evaluation would
/// give (none, zero), and the results are bitwise those of evaluating it (docs/theory.md §1.4, item 1).
/// The bounds restart at every neighbour-list rebuild. Poses changed between steps are seen;
/// a particle's shape changed in place is not (no code does that).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct PairGap {
    pub(crate) bound: f64,
    pub(crate) motion: f64,
}

/// What the force sums need of a pair after a step, packed (a quarter of a
/// [`ContactRecord`]'s bytes): the force on B and each particle's torque about its own centre,
/// `torque` = [(x_c − x_A) × (−F), (x_c − x_B) × F], computed as the sums used to compute
/// them. An inactive pair's force and torques are +0.0, so that the force sums can add every
/// pair without a branch: a sum that starts at +0.0 is never −0.0, and adding ±0.0 to it
/// changes no bit.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct PairForce {
    pub(crate) active: bool,
    /// The arcs of the contact's two-crossing lens or junction contact, if it is one: the
    /// first guess of the next step (temporal coherence,
    /// [`crate::narrow_phase::polyarc_polyarc_near_hints`]).
    pub(crate) hint: crate::narrow_phase::ArcHint,
    pub(crate) force: Vec2,
    pub(crate) torque: [f64; 2],
}

/// Per-wall sums of one step.
#[derive(Clone, Copy, Debug, Default)]
struct WallSum {
    force: Vec2,
    kn: f64,
    kt: f64,
    cn: f64,
    count: usize,
    deepest: (f64, usize),
    failures: u64,
    first_failure: Option<usize>,
}

/// What the state checks take from each wall after its sums, in wall order: the deepest
/// overlap (depth ratio, particle), the failed geometries and the first particle that failed.
#[derive(Clone, Debug, Default)]
pub(super) struct WallChecks {
    walls: Vec<((f64, usize), u64, Option<usize>)>,
}

/// The particle–wall candidates: the slots i·nw + w (sorted) whose wall was within the
/// particle's bounding radius plus the skin s at the positions of the last neighbour-list build.
///
/// **Validity** (docs/theory.md §1.4, item 1): while no particle has moved more than s/2 since that
/// build (the neighbour list's own rule) and no wall has moved more than s/2 along its normal
/// since this list was built, a particle that is not a candidate stays farther from the wall
/// than its bounding radius, so it cannot touch it. The list is rebuilt when the neighbour list
/// is, when a wall moved more than s/2 along its normal or turned, and when walls or particles
/// are added or removed.
#[derive(Clone, Debug, Default)]
pub(crate) struct WallList {
    /// Candidate slots i·nw + w, sorted.
    pub(crate) slots: Vec<u32>,
    /// CSR by particle: the candidates of particle i are slots[start[i]..start[i + 1]].
    pub(crate) start: Vec<u32>,
    /// Each wall's point and normal when the list was built.
    walls: Vec<(Vec2, Vec2)>,
    /// The neighbour-list build the candidates were taken from ([`World`]'s count of
    /// rebuilds, which never goes back).
    verlet_build: u64,
    /// The particle count then.
    particles: usize,
}

impl WallList {
    fn is_stale(
        &self,
        walls: &[super::Wall],
        verlet_build: u64,
        particles: usize,
        skin: f64,
    ) -> bool {
        self.verlet_build != verlet_build
            || self.particles != particles
            || self.walls.len() != walls.len()
            || self.walls.iter().zip(walls).any(|(&(p, nrm), w)| {
                nrm != w.normal || ((w.point - p).dot(nrm)).abs() > 0.5 * skin
            })
    }
}

/// One particle–wall contact of the last step, for measurements.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallForce {
    /// Particle id.
    pub particle: usize,
    /// Wall index.
    pub wall: usize,
    /// Contact point (m): where the force's line of action meets the wall line (the overlap
    /// lies within its depth, micrometres, of it).
    pub point: Vec2,
    /// Force of the wall on the particle (N/m).
    pub force: Vec2,
}

/// How many evaluated pairs (or queued lenses) ahead the pair pass asks for the second
/// particle's world arcs and per-particle arrays (the first few of each chunk go without).
const PREFETCH_AHEAD: usize = 4;

/// Pairs per work item of the pair pass (a plain loop each; never changes results).
const PAIR_CHUNK: usize = 512;
// a pair's offset in its chunk fits the u16 of [`World::certified_lenses`]
const _: () = assert!(PAIR_CHUNK <= 1 << 16);

/// The smallest run of wall-list slots one thread takes (never changes results: the walls'
/// sums are taken afterwards, in slot order). A polyarc–wall contact costs a few hundred ns,
/// so 32 slots are ≈ 10 µs of work; with the particles' 256, a box of OVAL10K's few hundred
/// slots ran on one thread (docs/performance.md, "Eighth round").
const WALL_CHUNK: usize = 32;

/// What the pair pass reports: the worst depth ratio and its pair slot, the failed
/// geometries and the first failed slot (`usize::MAX` for none).
pub(super) type PassSummary = (f64, usize, u64, usize);

/// The summary of no pairs.
pub(super) const NO_PAIRS: PassSummary = (0.0, usize::MAX, 0, usize::MAX);

/// Two summaries as one: the larger ratio (ties to the lower slot), the failures summed, the
/// lower first failure. Associative and commutative (for ratios that are not NaN; a NaN
/// ratio is never taken over a number, and a NaN depth stops the step anyway), so the result
/// does not depend on how the pairs were split between threads.
#[inline]
pub(super) fn merge_summaries(x: PassSummary, y: PassSummary) -> PassSummary {
    let worst = if y.0 > x.0 || (y.0 == x.0 && y.1 < x.1) {
        (y.0, y.1)
    } else {
        (x.0, x.1)
    };
    (worst.0, worst.1, x.2 + y.2, x.3.min(y.3))
}

/// Ask the cache for the 64-byte line holding `p` (a hint: no effect on any result).
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn prefetch_line(p: *const i8) {
    // SAFETY: a prefetch never faults, whatever the address
    unsafe { std::arch::x86_64::_mm_prefetch(p, std::arch::x86_64::_MM_HINT_T0) };
}

/// How many candidate pairs ahead the scan of [`World::certified_lenses`] asks for the lines
/// of the pair arrays it reads (docs/performance.md, "Twelfth round").
const SCAN_AHEAD: usize = 16;

/// Ask the cache for slot `k`'s gap bound, packed force and kept clearance (a hint: no effect
/// on any result; no bounds checks, as in [`World::prefetch_arcs`]: a slot past the end is a
/// harmless address).
#[inline(always)]
fn prefetch_pair_arrays(k: usize, (gaps, pfs, clears): (&[PairGap], &[PairForce], &[LensClear])) {
    #[cfg(target_arch = "x86_64")]
    {
        prefetch_line(gaps.as_ptr().wrapping_add(k) as *const i8);
        prefetch_line(pfs.as_ptr().wrapping_add(k) as *const i8);
        prefetch_line(clears.as_ptr().wrapping_add(k) as *const i8);
    }
    let _ = (k, gaps, pfs, clears);
}

/// Ask the cache for every 64-byte line of the `bytes` bytes from `p` (a hint; `p` need not
/// start a line, and no byte is read).
#[inline(always)]
fn prefetch_bytes(p: *const i8, bytes: usize) {
    #[cfg(target_arch = "x86_64")]
    {
        let skew = p as usize & 63;
        let (first, end) = (p.wrapping_sub(skew), skew + bytes);
        let mut off = 0;
        while off < end {
            prefetch_line(first.wrapping_add(off));
            off += 64;
        }
    }
    let _ = (p, bytes);
}

/// Ask the cache for one world arc's lines (a hint, as [`prefetch_bytes`]).
#[inline(always)]
fn prefetch_arc_at(p: *const crate::narrow_phase::WorldArc) {
    prefetch_bytes(
        p as *const i8,
        std::mem::size_of::<crate::narrow_phase::WorldArc>(),
    );
}

/// Ask the cache for the lines that the pair pass writes of slot `k` of a chunk: its record
/// (88 bytes: two lines or three) and its spring (a hint, as [`prefetch_pair_arrays`]).
#[inline(always)]
fn prefetch_record((recs, hists): (*const ContactRecord, *const f64), k: usize) {
    prefetch_bytes(
        recs.wrapping_add(k) as *const i8,
        std::mem::size_of::<ContactRecord>(),
    );
    #[cfg(target_arch = "x86_64")]
    prefetch_line(hists.wrapping_add(k) as *const i8);
    let _ = (hists, k);
}

impl PairForce {
    /// The packed force of a pair's record (`hint` its lens or junction arcs for the next
    /// step), zero when inactive.
    #[inline]
    fn of(r: &ContactRecord, pa: Vec2, pb: Vec2, hint: crate::narrow_phase::ArcHint) -> Self {
        if r.active {
            PairForce {
                active: true,
                hint,
                force: r.force,
                torque: [
                    (r.point - pa).cross(-r.force),
                    (r.point - pb).cross(r.force),
                ],
            }
        } else {
            PairForce::default()
        }
    }
}

impl World {
    /// Ask the cache for particle `i`'s world arcs (a hint: no effect on any result). The
    /// arcs of the pairs' second particles are read out of order (the arcs of OVAL10K's
    /// 11 456 ovals, 4.4 MB, do not fit a core's 1 MB L2), and since the instructions per
    /// step have fallen the step waits on such reads (docs/performance.md, "Twelfth round":
    /// the loads of the pair arrays and the first particles' lens arcs, now asked for too,
    /// were a third of the lens scan's time). Called for the pairs the pass evaluates whose
    /// arcs the lens kernel has not read (and for the kernel's own lanes a few ahead): the
    /// addresses are computed without bounds checks (a prefetch of any address is harmless,
    /// and `wrapping_add` computes one without touching memory).
    #[inline]
    fn prefetch_arcs(&self, i: usize) {
        self.prefetch_arc_range(i * self.arc_stride, self.arc_stride);
    }

    /// Every 64-byte line of the world arcs `first..first + count` (the block need not start
    /// on a line).
    #[inline]
    fn prefetch_arc_range(&self, first: usize, count: usize) {
        // a world of discs places no arcs (and never comes here: `disc_pairs`)
        prefetch_bytes(
            self.arcs.as_ptr().wrapping_add(first) as *const i8,
            count * std::mem::size_of::<crate::narrow_phase::WorldArc>(),
        );
    }

    /// Ask the cache for what the pair pass reads of particle `i` (a hint: no effect on any
    /// result): its motion bound, position, velocity, spin, mass, bounding radius and
    /// half-width, one line of each array. The second particles of the pairs sit a few hundred
    /// ids ahead of the first, in arrays that the streams of records and arcs push out of the
    /// core's caches between two uses. No bounds checks, as in `prefetch_arcs`.
    #[inline]
    fn prefetch_particle(&self, i: usize) {
        // the scan's three lines, then the four the pair's law reads
        self.prefetch_scan(i);
        #[cfg(target_arch = "x86_64")]
        {
            let p = &self.particles;
            let lines = [
                p.vel.as_ptr().wrapping_add(i) as *const i8,
                p.omega.as_ptr().wrapping_add(i) as *const i8,
                p.mass.as_ptr().wrapping_add(i) as *const i8,
                p.half_width.as_ptr().wrapping_add(i) as *const i8,
            ];
            lines.into_iter().for_each(prefetch_line);
        }
    }

    /// Ask the cache for what the scan of [`World::certified_lenses`] reads of a pair's second
    /// particle `i`: its motion bound, bounding radius and position (a hint, as
    /// [`World::prefetch_particle`]).
    #[inline(always)]
    fn prefetch_scan(&self, i: usize) {
        #[cfg(target_arch = "x86_64")]
        {
            let p = &self.particles;
            prefetch_line(self.motion.as_ptr().wrapping_add(i) as *const i8);
            prefetch_line(p.bounding.as_ptr().wrapping_add(i) as *const i8);
            prefetch_line(p.pos.as_ptr().wrapping_add(i) as *const i8);
        }
        let _ = i;
    }

    /// The active particle–wall contacts of the last step (particle order, then wall order),
    /// with the contact point recovered from the force and torque on the particle: the point
    /// of the wall line where (x_c − x_i) × F equals the torque.
    pub fn wall_forces(&self) -> Vec<WallForce> {
        let nw = self.walls.len();
        let mut out = Vec::new();
        if nw == 0 {
            return out;
        }
        for (k, &slot) in self.wall_list.slots.iter().enumerate() {
            let Some(wc) = self.wall_contacts.get(k) else {
                break;
            };
            if !wc.active {
                continue;
            }
            let (i, w) = (slot as usize / nw, slot as usize % nw);
            let wall = &self.walls[w];
            let (f, t) = (wc.force_on_particle, wc.torque_on_particle);
            let x = self.particles.pos[i];
            let tan = wall.tangent();
            // the foot of x on the wall line, then along the tangent to match the moment
            let foot = x - wall.normal * wall.distance(x);
            let denom = tan.cross(f);
            let s = if denom.abs() > 1e-300 {
                (t - (foot - x).cross(f)) / denom
            } else {
                0.0
            };
            out.push(WallForce {
                particle: i,
                wall: w,
                point: foot + tan * s,
                force: f,
            });
        }
        out
    }

    pub(super) fn update_neighbours(&mut self) {
        if !self.neighbours.needs_rebuild(&self.particles.pos) {
            return;
        }
        let old_pairs = std::mem::take(&mut self.neighbours.pairs);
        let old_hist = std::mem::take(&mut self.history);
        self.neighbours
            .build(&self.particles.pos, &self.particles.bounding);
        self.verlet_generation += 1;
        // the motion bounds restart with the pair bounds (kept small, so that round-off in
        // their running sums stays far below the bounds' margins)
        self.motion.iter_mut().for_each(|m| *m = 0.0);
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
        self.pair_gap = vec![PairGap::default(); pairs.len()];
        // (a kept lens clearance holds within one list: the motion bounds restart)
        self.pair_clear = vec![LensClear::default(); pairs.len()];
        self.pair_force = vec![PairForce::default(); pairs.len()];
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

    /// The narrow phase and the law for every candidate pair. The pass is compiled once per
    /// law the code ships with a fast path for (the law's type known, its force inlined) and
    /// once for any other law behind the trait object: the same operations, the same bits.
    /// Returns the pass's part of the state checks, for [`World::set_checks`].
    pub(super) fn particle_contacts(&mut self) -> PassSummary {
        let law = std::sync::Arc::clone(&self.law);
        if let Some(l) = law.as_linear() {
            self.pair_pass(l)
        } else if let Some(l) = law.as_overlap_area() {
            self.pair_pass(l)
        } else {
            self.pair_pass(law.as_ref())
        }
    }

    fn pair_pass<L: ContactLaw + ?Sized>(&mut self, law: &L) -> PassSummary {
        let mut contacts = std::mem::take(&mut self.contacts);
        let mut history = std::mem::take(&mut self.history);
        let mut gaps = std::mem::take(&mut self.pair_gap);
        gaps.resize(contacts.len(), PairGap::default());
        let mut forces = std::mem::take(&mut self.pair_force);
        forces.resize(contacts.len(), PairForce::default());
        let summary = if self.all_discs {
            self.disc_pairs(law, &mut contacts, &mut history, &mut forces)
        } else {
            let mut clears = std::mem::take(&mut self.pair_clear);
            clears.resize(contacts.len(), LensClear::default());
            let s = self.polyarc_pairs(
                law,
                &mut contacts,
                &mut history,
                (&mut gaps, &mut clears),
                &mut forces,
            );
            self.pair_clear = clears;
            s
        };
        self.contacts = contacts;
        self.history = history;
        self.pair_gap = gaps;
        self.pair_force = forces;
        summary
    }

    /// What the state checks take from the contacts of a step: the pairs' failed geometries,
    /// the first of them and the deepest overlap, then the walls', in wall order: a wall takes
    /// the deepest overlap only when strictly deeper, its failures are added, and the first
    /// failure is the pairs' if any, else the first wall's.
    pub(super) fn set_checks(&mut self, summary: PassSummary, walls: WallChecks) {
        let (worst_ratio, worst_slot, failed, first_failed) = summary;
        self.failures_now = failed;
        self.first_failure_now = (first_failed != usize::MAX).then(|| {
            let [a, b] = self.neighbours.pairs[first_failed];
            (a as usize, super::checks::Contactee::Particle(b as usize))
        });
        self.max_depth_ratio = if worst_slot == usize::MAX || worst_ratio <= 0.0 {
            (0.0, 0)
        } else {
            (worst_ratio, self.neighbours.pairs[worst_slot][0] as usize)
        };
        for (w, (deepest, failures, first_failure)) in walls.walls.into_iter().enumerate() {
            if deepest.0 > self.max_depth_ratio.0 {
                self.max_depth_ratio = deepest;
            }
            self.failures_now += failures;
            if let (None, Some(i)) = (self.first_failure_now, first_failure) {
                self.first_failure_now = Some((i, super::checks::Contactee::Wall(w)));
            }
        }
    }

    /// The pair pass of a world of discs in the classic step (exhaustive; the fused sweep runs
    /// the same loop, [`World::disc_pair_run`], block by block): disc–disc geometry straight from the centres and
    /// radii, the law, the records, in one loop per chunk. What [`World::pair_contact`] does
    /// for two discs, by the same operations: the same bits. This pass keeps no gap bounds
    /// (in the general pass a disc pair may carry one, from its bounding circles) nor lenses,
    /// and a disc pair's geometry cannot fail.
    fn disc_pairs<L: ContactLaw + ?Sized>(
        &self,
        law: &L,
        contacts: &mut [ContactRecord],
        history: &mut [f64],
        forces: &mut [PairForce],
    ) -> PassSummary {
        contacts
            .par_chunks_mut(PAIR_CHUNK)
            .zip(history.par_chunks_mut(PAIR_CHUNK))
            .zip(forces.par_chunks_mut(PAIR_CHUNK))
            .enumerate()
            .map(|(c, ((recs, hists), pfs))| {
                self.disc_pair_run(law, c * PAIR_CHUNK, (recs, hists, pfs))
            })
            .reduce(|| NO_PAIRS, merge_summaries)
    }

    /// The disc pairs of slots `first..first + recs.len()`, in slot order: their records,
    /// springs and packed forces, and their summary. Shared by the disc pair pass and the
    /// fused step of a world of discs ([`World::fused_disc_step`]): the same operations.
    #[inline]
    pub(super) fn disc_pair_run<L: ContactLaw + ?Sized>(
        &self,
        law: &L,
        first: usize,
        (recs, hists, pfs): (&mut [ContactRecord], &mut [f64], &mut [PairForce]),
    ) -> PassSummary {
        let pairs = &self.neighbours.pairs;
        let p = &self.particles;
        let with_area = law.needs_area();
        let mut acc = NO_PAIRS;
        let chunk = recs.iter_mut().zip(hists.iter_mut()).zip(pfs.iter_mut());
        for (off, ((rec, hist), pf)) in chunk.enumerate() {
            let k = first + off;
            let (a, b) = (pairs[k][0] as usize, pairs[k][1] as usize);
            let (xa, xb) = (p.pos[a], p.pos[b]);
            let Some(g) = disc_disc(xa, p.bounding[a], xb, p.bounding[b], with_area) else {
                // apart: no record, no spring, no force. A pair apart at the last step
                // too has them already (in this pass an inactive packed force goes with
                // a cleared record: a disc pair's geometry cannot fail; the list's
                // rebuild clears both, carrying only springs over), and its record's
                // lines are left untouched (docs/performance.md, "Twelfth round")
                // (the spring's bits: a −0.0 spring is cleared to +0.0, as before)
                if pf.active || hist.to_bits() != 0 {
                    *rec = ContactRecord::default();
                    *hist = 0.0;
                    *pf = PairForce::default();
                }
                debug_assert_eq!(*rec, ContactRecord::default());
                continue;
            };
            let (r, h, ratio) = self.contact_of(a, b, &g, *hist, law);
            *pf = PairForce::of(&r, xa, xb, ArcHint::None);
            *rec = r;
            *hist = h;
            acc = merge_summaries(acc, (ratio, k, 0, usize::MAX));
        }
        acc
    }

    /// The pair pass of a world with polyarcs: skips the pairs still provably apart
    /// ([`PairGap`]), hands each pair its hints from the last step, and records its gap bound
    /// and its lens or junction hint for the next.
    fn polyarc_pairs<L: ContactLaw + ?Sized>(
        &self,
        law: &L,
        contacts: &mut [ContactRecord],
        history: &mut [f64],
        (gaps, clears): (&mut [PairGap], &mut [LensClear]),
        forces: &mut [PairForce],
    ) -> PassSummary {
        let motion = &self.motion;
        let exhaustive = self.exhaustive;
        let pairs = &self.neighbours.pairs;
        let disc_fast = !law.needs_area();
        contacts
            .par_chunks_mut(PAIR_CHUNK)
            .zip(history.par_chunks_mut(PAIR_CHUNK))
            .zip(
                gaps.par_chunks_mut(PAIR_CHUNK)
                    .zip(forces.par_chunks_mut(PAIR_CHUNK))
                    .zip(clears.par_chunks_mut(PAIR_CHUNK)),
            )
            .enumerate()
            .map(|(c, ((recs, hists), ((gaps, pfs), clears)))| {
                let mut acc = NO_PAIRS;
                let (mut evaluate, mut lenses) = (ArrayVec::new(), ArrayVec::new());
                let first = c * PAIR_CHUNK;
                self.certified_lenses(first, (gaps, clears), pfs, &mut evaluate, &mut lenses);
                let mut lenses = lenses.iter().peekable();
                let n = recs.len();
                let (hists, gaps, pfs) = (&mut hists[..n], &mut gaps[..n], &mut pfs[..n]);
                let written = (recs.as_ptr(), hists.as_ptr());
                for (e, &off) in evaluate.iter().enumerate() {
                    let off = off as usize;
                    let k = c * PAIR_CHUNK + off;
                    let (a, b) = (pairs[k][0] as usize, pairs[k][1] as usize);
                    // what the pair evaluated a few places ahead will read of its second
                    // particle: its arcs only when it has not been through the lens kernel (a
                    // touching pair with a lens hint went through it, which read arc j of B,
                    // and all B's arcs unless a kept clearance held: a lane turned down after a
                    // kept clearance goes on with B's other arcs not asked for, which costs
                    // time only; when exhaustive none went through, and such a pair's arcs go
                    // without: a checking mode, where testing `exhaustive` here cost 0.2 M
                    // instructions a step elsewhere)
                    if let Some(&ahead) = evaluate.get(e + PREFETCH_AHEAD) {
                        let ahead = ahead as usize;
                        let next = pairs[c * PAIR_CHUNK + ahead][1] as usize;
                        let f = &pfs[ahead];
                        if !(f.active && matches!(f.hint, ArcHint::Lens(..))) {
                            self.prefetch_arcs(next);
                        }
                        self.prefetch_particle(next);
                        prefetch_record(written, ahead);
                    }
                    let (rec, hist) = (&mut recs[off], &mut hists[off]);
                    let (gap, pf) = (&mut gaps[off], &mut pfs[off]);
                    let moved = motion[a] + motion[b];
                    // the lens certified in lanes, if this pair's was: what
                    // `pair_contact` would find (see `certified_lenses`)
                    let certified = lenses.next_if(|l| l.0 as usize == off).map(|l| l.1);
                    // the hint is read only with `touching` (polyarc_polyarc_near_hints)
                    let hints = super::dispatch::PairHints {
                        touching: pf.active && !exhaustive,
                        hint: pf.hint,
                    };
                    let (r, h, ratio, apart, next_hint) = match certified {
                        Some(g) => {
                            let (r, h, ratio) = self.contact_of(a, b, &g, *hist, law);
                            (r, h, ratio, 0.0, pf.hint)
                        }
                        None => {
                            // a clearance holds for the lens arcs it was found with only
                            clears[off] = LensClear::default();
                            self.pair_contact(a, b, *hist, law, disc_fast, hints)
                        }
                    };
                    // apart ≤ 0 (touching, or round-off below the circles' gap) or NaN would
                    // give no bound (bound ≤ −margin or NaN): none, without the arithmetic
                    *gap = if apart > 0.0 {
                        let p = &self.particles;
                        let margin = 1e-9 * (p.bounding[a] + p.bounding[b]);
                        let bound = apart * (1.0 - 1e-6) - margin;
                        if bound > 0.0 && bound.is_finite() {
                            PairGap {
                                bound,
                                motion: moved,
                            }
                        } else {
                            PairGap::default()
                        }
                    } else {
                        PairGap::default()
                    };
                    let failed = r.failed;
                    let pos = &self.particles.pos;
                    *pf = PairForce::of(&r, pos[a], pos[b], next_hint);
                    *rec = r;
                    *hist = h;
                    // `merge_summaries(acc, (ratio, k, failed, k or none))`, spelt out
                    if ratio > acc.0 || (ratio == acc.0 && k < acc.1) {
                        (acc.0, acc.1) = (ratio, k);
                    }
                    if failed {
                        acc.2 += 1;
                        acc.3 = acc.3.min(k);
                    }
                }
                acc
            })
            .reduce(|| NO_PAIRS, merge_summaries)
    }

    /// The pairs of a chunk (slot `first` onwards, with their gap bounds and last packed
    /// forces) that the pair pass evaluates (`evaluate`: offsets in the chunk, in slot order):
    /// those not still provably apart by their gap bound ([`PairGap`]; the others keep the
    /// record, spring and packed force cleared when the gap was found: no contact, no spring).
    /// And of those, the lenses that the lane kernel certifies
    /// ([`crate::narrow_phase::certified_lens_lanes`], docs/performance.md "Two lenses at a
    /// time" and "Tenth round"): (offset, geometry), in slot order. A pair is tried when the pair pass would hand
    /// it to [`crate::narrow_phase::polyarc_polyarc_near_hints`] with `touching` and a lens
    /// hint — bounding circles overlapping, touching at the last step, a hint, not exhaustive —
    /// where that function's result (the full path's) is exactly this geometry; the pairs not
    /// listed take the scalar path as before. Each pair's kept clearance (`clears`) is handed
    /// to the kernel and replaced by the new one it returns.
    fn certified_lenses(
        &self,
        first: usize,
        (gaps, clears): (&[PairGap], &mut [LensClear]),
        pfs: &[PairForce],
        evaluate: &mut ArrayVec<u16, PAIR_CHUNK>,
        out: &mut ArrayVec<(u16, ContactGeometry), PAIR_CHUNK>,
    ) {
        let (pairs, p, motion) = (&self.neighbours.pairs, &self.particles, &self.motion);
        let exhaustive = self.exhaustive;
        // the lenses to try (their offsets beside them), contiguous so that a full group of
        // lanes goes to the kernel by reference
        let (mut todo, mut todo_off): (ArrayVec<LensLane, PAIR_CHUNK>, ArrayVec<u16, PAIR_CHUNK>) =
            (ArrayVec::new(), ArrayVec::new());
        for (off, (gap, pf)) in gaps.iter().zip(pfs).enumerate() {
            prefetch_pair_arrays(off + SCAN_AHEAD, (gaps, pfs, clears));
            if let Some(&[_, b]) = pairs.get(first + off + SCAN_AHEAD) {
                self.prefetch_scan(b as usize);
            }
            let [a, b] = pairs[first + off];
            let (a, b) = (a as usize, b as usize);
            let moved = motion[a] + motion[b];
            if !exhaustive && gap.bound > 0.0 && moved - gap.motion < gap.bound {
                // still provably apart (the record, spring and packed force are cleared)
                debug_assert!(!pf.active);
                continue;
            }
            evaluate.push(off as u16);
            if exhaustive {
                continue;
            }
            let ArcHint::Lens(i, j) = pf.hint else {
                continue;
            };
            // the test of `pair_contact` before the narrow phase
            let rb = p.bounding[a] + p.bounding[b];
            if !pf.active || (p.pos[b] - p.pos[a]).norm2() >= rb * rb {
                continue;
            }
            // two discs never carry a lens (`disc_disc` gives none), so `pair_contact`'s
            // disc branch is never bypassed
            debug_assert!(
                !(self.shapes[p.shape[a] as usize].is_disc()
                    && self.shapes[p.shape[b] as usize].is_disc())
            );
            let (la, lb) = (
                self.shapes[p.shape[a] as usize].largest_arc_radius(),
                self.shapes[p.shape[b] as usize].largest_arc_radius(),
            );
            let lane = LensLane {
                a: self.arcs_of(a),
                b: self.arcs_of(b),
                i: i as usize,
                j: j as usize,
                // the larger of the two (a select, as `largest_radius` folds them)
                scale: if lb > la { lb } else { la },
                moved,
                clear: clears[off],
            };
            todo.push(lane);
            todo_off.push(off as u16);
        }
        for (k, (group, offs)) in todo.chunks(LANES).zip(todo_off.chunks(LANES)).enumerate() {
            // both bodies' lens arcs a few lenses ahead (the other arcs are read only when a
            // kept clearance no longer holds); a hint out of range asks for a harmless address
            let ahead = (LANES * k + PREFETCH_AHEAD).min(todo.len());
            for x in todo[ahead..].iter().take(LANES) {
                prefetch_arc_at(x.a.as_ptr().wrapping_add(x.i));
                prefetch_arc_at(x.b.as_ptr().wrapping_add(x.j));
            }
            // a short last group repeats its last lane (whose answer is not used twice)
            let padded: [LensLane; LANES];
            let lanes: &[LensLane; LANES] = match group.try_into() {
                Ok(full) => full,
                Err(_) => {
                    padded = std::array::from_fn(|l| group[l.min(group.len() - 1)]);
                    &padded
                }
            };
            let (got, new_clears) = certified_lens_lanes(lanes);
            for (&off, c) in offs.iter().zip(new_clears) {
                if let Some(c) = c {
                    clears[off as usize] = c;
                }
            }
            for ((x, &off), g) in group.iter().zip(offs).zip(got) {
                // (debug builds) each lane's geometry is what the scalar path finds
                debug_assert!(g.is_none_or(|g| {
                    let hint = Some((x.i as u8, x.j as u8));
                    // the centres and radii are not read on the certified branch (and with
                    // zero radii the full path, which a lane certified on a kept clearance may
                    // take, tests every arc pair)
                    let scalar = crate::narrow_phase::polyarc_polyarc_near_hinted(
                        x.a,
                        Vec2::ZERO,
                        0.0,
                        x.b,
                        Vec2::ZERO,
                        0.0,
                        true,
                        hint,
                    );
                    scalar.0 == Ok(Some(g))
                }));
                if let Some(g) = g {
                    out.push((off, g));
                }
            }
        }
    }

    /// The particle–wall contacts of the candidates (in parallel, one slot each), then each
    /// wall's resultant force, stiffness sums and contact count, summed in particle order.
    ///
    /// Only the candidates of the wall list are evaluated ([`WallList`]): a particle that is
    /// not a candidate is provably farther from every wall than its bounding radius, where
    /// [`World::wall_contact`] would return no contact and a zero spring, so the results are
    /// those of evaluating every particle × wall slot.
    ///
    /// Returns what the state checks take from the walls (the deepest wall overlap, the failed
    /// wall geometries), for [`World::set_checks`].
    pub(super) fn wall_contacts(&mut self) -> WallChecks {
        let n = self.particles.len();
        let nw = self.walls.len();
        self.wall_history.resize(n * nw, 0.0);
        if nw == 0 {
            self.wall_contacts.clear();
            self.wall_list = WallList::default();
            return WallChecks::default();
        }
        if self.exhaustive
            || self
                .wall_list
                .is_stale(&self.walls, self.verlet_generation, n, self.neighbours.skin)
        {
            self.rebuild_wall_list();
        }
        let mut wall_contacts = std::mem::take(&mut self.wall_contacts);
        let this = &*self;
        let slots = &this.wall_list.slots;
        wall_contacts
            .par_iter_mut()
            .zip(slots.par_iter())
            .with_min_len(WALL_CHUNK)
            .for_each(|(wc, &slot)| {
                let (i, w) = (slot as usize / nw, slot as usize % nw);
                let (c, h) = this.wall_contact(i, w, this.wall_history[slot as usize]);
                *wc = WallContact { history: h, ..c };
            });
        self.wall_contacts = wall_contacts;
        // resultant and stiffness sums per wall, in particle order; the deepest wall overlap
        // for the runaway check (per wall in particle order, then over the walls in
        // `set_checks`: the same tie-breaking as a wall-by-wall scan), and the failed wall
        // geometries for the failure count
        let mut acc = vec![WallSum::default(); nw];
        for (k, &slot) in self.wall_list.slots.iter().enumerate() {
            let (i, w) = (slot as usize / nw, slot as usize % nw);
            let wc = &self.wall_contacts[k];
            self.wall_history[slot as usize] = wc.history;
            let a = &mut acc[w];
            if wc.active {
                a.force -= wc.force_on_particle;
                a.kn += wc.kn;
                a.kt += wc.kt;
                a.cn += wc.cn;
                a.count += 1;
                if wc.depth_ratio > a.deepest.0 {
                    a.deepest = (wc.depth_ratio, i);
                }
            } else if wc.failed {
                a.failures += 1;
                a.first_failure.get_or_insert(i);
            }
        }
        let mut checks = WallChecks::default();
        for (w, a) in acc.iter().enumerate() {
            checks.walls.push((a.deepest, a.failures, a.first_failure));
            let wall = &mut self.walls[w];
            wall.force = a.force;
            wall.normal_stiffness_sum = a.kn;
            wall.tangential_stiffness_sum = a.kt;
            wall.normal_damping_sum = a.cn;
            wall.contacts = a.count;
        }
        checks
    }

    /// The wall candidates from the positions of the last neighbour-list build: slot i·nw + w
    /// when wall w is closer to particle i than its bounding radius plus the skin. The springs
    /// of the slots that are not candidates are zero (they cannot touch), as a full scan would
    /// leave them.
    fn rebuild_wall_list(&mut self) {
        let n = self.particles.len();
        let nw = self.walls.len();
        let skin = self.neighbours.skin; // the rule the reference positions obey
        let reference = self.neighbours.reference();
        let mut slots = Vec::new();
        let mut start = Vec::with_capacity(n + 1);
        start.push(0u32);
        for i in 0..n {
            // reference positions exist for every particle: the neighbour list was just
            // brought up to date for this particle count
            let x = reference.get(i).copied().unwrap_or(self.particles.pos[i]);
            let reach = if self.exhaustive {
                f64::INFINITY
            } else {
                self.particles.bounding[i] + skin * (1.0 + 1e-6)
            };
            for (w, wall) in self.walls.iter().enumerate() {
                let slot = i * nw + w;
                if wall.distance(x) < reach {
                    slots.push(slot as u32);
                } else {
                    self.wall_history[slot] = 0.0;
                }
            }
            start.push(slots.len() as u32);
        }
        self.wall_contacts = vec![WallContact::default(); slots.len()];
        self.wall_list = WallList {
            slots,
            start,
            walls: self.walls.iter().map(|w| (w.point, w.normal)).collect(),
            verlet_build: self.verlet_generation,
            particles: n,
        };
    }
}

/// What a particle's force sum reads: the packed pair forces through the adjacency, and the
/// wall contacts of the wall list. Borrowed beside the particles, whose pass sums and
/// integrates each particle at once.
pub(super) struct ForceGather<'a> {
    /// The packed forces of slots `first_pair..first_pair + pairs.len()`.
    pub(super) pairs: &'a [PairForce],
    pub(super) first_pair: usize,
    pub(super) adjacency: &'a [u32],
    pub(super) start: &'a [u32],
    pub(super) walls: &'a [WallContact],
    pub(super) wall_start: &'a [u32],
}

impl ForceGather<'_> {
    /// Particle `i`'s contact force, torque and contact count: its pairs in slot order, then
    /// its walls in wall order.
    #[inline(always)] // (a call per particle cost the oval step 0.49 M instructions, 1.8 %)
    pub(super) fn at(&self, i: usize) -> (Vec2, f64, u32) {
        let (mut fs, mut ms, mut count) = (Vec2::ZERO, 0.0, 0u32);
        if i + 1 < self.start.len() {
            // every pair, active or not (an inactive one adds ±0.0: see [`PairForce`]), the
            // side chosen by index and sign: no data-dependent branch
            for &e in &self.adjacency[self.start[i] as usize..self.start[i + 1] as usize] {
                let c = &self.pairs[(e >> 1) as usize - self.first_pair];
                let side = (e & 1) as usize;
                // ×(−1) negates exactly, as −F does (but for a NaN's sign bit: such a step
                // stops at the non-finite check anyway)
                let sign = [-1.0, 1.0][side];
                fs += c.force * sign;
                ms += c.torque[side];
                count += c.active as u32;
            }
        }
        if i + 1 < self.wall_start.len() {
            let range = self.wall_start[i] as usize..self.wall_start[i + 1] as usize;
            for c in &self.walls[range] {
                if c.active {
                    fs += c.force_on_particle;
                    ms += c.torque_on_particle;
                    count += 1;
                }
            }
        }
        (fs, ms, count)
    }
}
