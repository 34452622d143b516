//! The [`World`]: particle state (struct of arrays), walls, contacts, and the time step.
//!
//! [`World::step`] is the whole algorithm on one screen, in physical order (a world of discs
//! runs the same stages as one sweep, `fused.rs`, with the same results). Every parallel
//! stage writes to its own slot (a pair, a particle), and every sum is taken per particle in a
//! fixed order, so the state after N steps is **bitwise identical for any number of threads**.
//!
//! The rooms: [`particles`] (storage and its saved form), [`state`] (the saved world),
//! `contacts` (pairs, springs, records, adjacency, wall contacts), `dispatch` (which
//! narrow-phase routine for which shape pair), `checks` (non-finite, escape, runaway overlap),
//! `diagnostics` (energies, powers, time step, state hash) and `timing` (the stages' wall-clock
//! times, when asked for).

mod checks;
mod contacts;
mod diagnostics;
mod dispatch;
mod fused;
pub mod particles;
pub mod state;
mod timing;

pub use checks::{Contactee, SimError};
pub use contacts::{ContactRecord, WallForce};
pub use particles::{ParticleState, Particles};
pub use state::{StateError, WallHistory, WorldState};
pub use timing::{PhaseTimes, StageSeconds, StepStage};

use crate::boundary::Wall;
use crate::broad_phase::VerletList;
use crate::contact::law::ContactLaw;
use crate::dynamics::{local_damping_force, LocalDamping};
use crate::math::Vec2;
use crate::narrow_phase::WorldArc;
use crate::shape::Polyarc;
use contacts::{PairForce, PairGap, WallContact, WallList};
use particles::ParticleRow;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Smallest chunk a parallel stage hands to one thread: below this, splitting costs more than
/// it saves (thread wake-ups dominate small worlds). Chunking never changes results.
const MIN_CHUNK: usize = 256;

/// Global parameters of a simulation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WorldParams {
    /// Gravity (m/s²).
    pub gravity: Vec2,
    /// Time step Δt (s).
    pub dt: f64,
    /// Local damping coefficient α.
    pub local_damping: f64,
    /// When local damping acts.
    pub damping_mode: LocalDamping,
    /// Particle–particle Coulomb coefficient μ = tan φ_μ.
    pub friction: f64,
    /// Verlet skin (m).
    pub skin: f64,
    /// Stop with [`SimError::RunawayOverlap`] beyond this depth / half-width (particle–particle
    /// and particle–wall contacts).
    pub max_overlap_ratio: f64,
    /// Local damping acts on the velocity relative to this field (zero = absolute velocities).
    #[serde(default)]
    pub damping_frame: VelocityField,
    /// Stop with [`SimError::GeometryFailures`] once more contact geometries than this have
    /// failed in the world's life (each failure drops one contact's force for one step).
    #[serde(default = "default_max_geometry_failures")]
    pub max_geometry_failures: u64,
}

fn default_max_geometry_failures() -> u64 {
    100
}

/// An affine velocity field v(x) = v0 + L (x − x0) (m/s): the mean deformation of a specimen,
/// relative to which local damping acts during shearing. Damping absolute velocities would put a
/// net body force −α Σ|F| sign(v) on a specimen that moves as a whole (in a biaxial test with a
/// rising bottom platen, every particle moves up), which the platens then carry.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VelocityField {
    /// Velocity at `origin` (m/s).
    pub v0: Vec2,
    /// Reference point x0 (m).
    pub origin: Vec2,
    /// Velocity gradient L = [[∂vx/∂x, ∂vx/∂y], [∂vy/∂x, ∂vy/∂y]] (1/s).
    pub gradient: [[f64; 2]; 2],
}

impl VelocityField {
    /// v(x).
    #[inline]
    pub fn at(&self, x: Vec2) -> Vec2 {
        let d = x - self.origin;
        let l = &self.gradient;
        self.v0 + Vec2::new(l[0][0] * d.x + l[0][1] * d.y, l[1][0] * d.x + l[1][1] * d.y)
    }
}

impl Default for WorldParams {
    fn default() -> Self {
        WorldParams {
            gravity: Vec2::ZERO,
            dt: 1e-6,
            local_damping: 0.0,
            damping_mode: LocalDamping::Off,
            friction: 0.0,
            skin: 1e-4,
            max_overlap_ratio: 0.5,
            damping_frame: VelocityField::default(),
            max_geometry_failures: default_max_geometry_failures(),
        }
    }
}

/// A DEM world: particles, shapes, walls, the contact law, and the time step.
#[derive(Debug)]
pub struct World {
    /// Particle state.
    pub particles: Particles,
    /// Shapes referenced by `particles.shape`. Fixed once the world is built: what the world
    /// derives from them (the arc stride, whether all or any are discs, each particle's
    /// bounding radius) is not recomputed if they are edited in place.
    pub shapes: Vec<Polyarc>,
    /// Rigid walls.
    pub walls: Vec<Wall>,
    /// Parameters.
    pub params: WorldParams,
    /// Simulated time (s).
    pub time: f64,
    /// Steps taken.
    pub step_index: u64,
    /// Candidate pairs.
    pub neighbours: VerletList,
    /// Contact records aligned with `neighbours.pairs`, as the last step found them (a record
    /// written here by a caller may outlast the next step: the pair passes leave the records
    /// of pairs that stay apart untouched).
    pub contacts: Vec<ContactRecord>,
    /// Shared so that the pair pass can hold it beside `&mut self` (see `particle_contacts`
    /// and `fused_disc_step`).
    law: std::sync::Arc<dyn ContactLaw>,
    history: Vec<f64>,
    adjacency_start: Vec<u32>,
    adjacency: Vec<u32>,
    wall_history: Vec<f64>,
    /// Particle–wall contacts of the wall list's candidates (aligned with its slots).
    wall_contacts: Vec<WallContact>,
    wall_list: WallList,
    /// Per candidate pair found apart: the bound that lets it be skipped (aligned with the
    /// neighbour list).
    pair_gap: Vec<PairGap>,
    /// Per candidate pair: the clearance kept for its lens (docs/theory.md §1.4, "Kept
    /// clearances"), restarted with the gap bounds.
    pair_clear: Vec<crate::narrow_phase::LensClear>,
    /// Per candidate pair: its force and torques, for the force sums.
    pair_force: Vec<PairForce>,
    /// Per particle: a running upper bound on how far any point of it has moved (m), the sum
    /// of |Δx| + R |Δθ| between consecutive steps (R its bounding radius). Covers any change
    /// of a pose between steps, including one made from outside [`World::step`]. Not kept in
    /// a world of discs (`all_discs`), whose pairs never carry a gap bound.
    motion: Vec<f64>,
    /// Per particle: position and angle when `motion` was last brought up to date.
    last_pose: Vec<(Vec2, f64)>,
    /// Neighbour-list rebuilds in this world's life (unlike `neighbours.builds`, never reset
    /// when the list is replaced): what the wall list is keyed on.
    verlet_generation: u64,
    /// Evaluate every candidate pair and every particle × wall slot every step (no skipping
    /// of pairs known to be apart, no wall list): the reference the shortcuts are tested
    /// against.
    exhaustive: bool,
    arcs: Vec<WorldArc>,
    arc_stride: usize,
    /// Every shape is a disc: the world arcs are never read (disc–disc and disc–wall use the
    /// centre), so they are not placed, the motion bounds are not kept, and the step is the
    /// fused sweep (`fused.rs`; the classic step with the disc pair pass when exhaustive).
    /// Fixed with the shapes, like `arc_stride`.
    all_discs: bool,
    /// Some shape is a disc: without any, the pair pass never looks at the shapes (every
    /// pair takes the polyarc path). Fixed with the shapes.
    any_discs: bool,
    max_depth_ratio: (f64, usize),
    /// Contact geometries that failed so far (see [`World::geometry_failures`]).
    geometry_failures: u64,
    /// Failed geometries of the last step, and the first of them.
    failures_now: u64,
    first_failure_now: Option<(usize, Contactee)>,
    /// The stages' times, while timing is on ([`World::set_phase_timing`]).
    phase_times: Option<PhaseTimes>,
    /// The fused step's second set of kinematic arrays (scratch, never saved).
    spare: fused::Spare,
    /// The fused step's stripes, when a test fixes them (`None`: one on one thread, four per thread on more).
    sweep_stripes: Option<usize>,
    /// A world of discs takes the classic step (a test's reference; `exhaustive` does too).
    classic_discs: bool,
}

impl World {
    /// An empty world with the given shapes, contact law and parameters.
    pub fn new(shapes: Vec<Polyarc>, law: Box<dyn ContactLaw>, params: WorldParams) -> Self {
        let arc_stride = shapes.iter().map(|s| s.arcs().len()).max().unwrap_or(1);
        let all_discs = shapes.iter().all(Polyarc::is_disc);
        let any_discs = shapes.iter().any(Polyarc::is_disc);
        World {
            particles: Particles::default(),
            shapes,
            walls: Vec::new(),
            neighbours: VerletList::new(params.skin),
            params,
            time: 0.0,
            step_index: 0,
            contacts: Vec::new(),
            law: law.into(),
            history: Vec::new(),
            adjacency_start: Vec::new(),
            adjacency: Vec::new(),
            wall_history: Vec::new(),
            wall_contacts: Vec::new(),
            wall_list: WallList::default(),
            pair_gap: Vec::new(),
            pair_clear: Vec::new(),
            pair_force: Vec::new(),
            motion: Vec::new(),
            last_pose: Vec::new(),
            verlet_generation: 0,
            exhaustive: false,
            arcs: Vec::new(),
            arc_stride,
            all_discs,
            any_discs,
            max_depth_ratio: (0.0, 0),
            geometry_failures: 0,
            failures_now: 0,
            first_failure_now: None,
            phase_times: None,
            spare: fused::Spare::default(),
            sweep_stripes: None,
            classic_discs: false,
        }
    }

    /// The largest bounding radius over the world's shapes (m; 0 without shapes).
    pub fn largest_bounding_radius(&self) -> f64 {
        self.shapes
            .iter()
            .map(|s| s.bounding_radius())
            .fold(0.0, f64::max)
    }

    /// The contact law.
    pub fn law(&self) -> &dyn ContactLaw {
        self.law.as_ref()
    }

    /// Replace the contact law (e.g. soft contacts during pluviation, the real ones afterwards).
    /// Tangential histories are kept.
    pub fn set_law(&mut self, law: Box<dyn ContactLaw>) {
        self.law = law.into();
    }

    /// With `true`, every step evaluates every candidate pair and every particle × wall slot:
    /// no pair is skipped for being provably apart and no particle for being provably far
    /// from the walls. The results are the same bit for bit (that is what the shortcuts
    /// promise, and what the tests check with this switch); only slower. A world of discs
    /// then also takes the classic step (pair pass, walls, integration as separate passes)
    /// instead of the fused sweep: the reference the sweep is tested against.
    pub fn set_exhaustive(&mut self, on: bool) {
        self.exhaustive = on;
    }

    /// Add a particle of shape `shape` with density ρ (kg/m³): m = ρA, I = ρJ. Returns its id.
    pub fn add_particle(&mut self, shape: usize, pos: Vec2, angle: f64, density: f64) -> usize {
        let s = &self.shapes[shape];
        let (m, i) = (density * s.area(), density * s.polar_moment());
        self.add_particle_with_mass(shape, pos, angle, m, i)
    }

    /// Add a particle with explicit mass (kg/m) and inertia (kg·m), at rest. Returns its id.
    pub fn add_particle_with_mass(
        &mut self,
        shape: usize,
        pos: Vec2,
        angle: f64,
        mass: f64,
        inertia: f64,
    ) -> usize {
        self.push_particle(ParticleRow {
            pos,
            angle,
            mass,
            inertia,
            shape: shape as u32,
            ..ParticleRow::at_rest()
        })
    }

    /// Append a particle row, filling in its shape's cached data. Returns its id.
    fn push_particle(&mut self, mut row: ParticleRow) -> usize {
        let s = &self.shapes[row.shape as usize];
        row.bounding = s.bounding_radius();
        row.half_width = s.min_half_width();
        self.particles.push(row);
        self.wall_list = WallList::default(); // rebuilt at the next step
                                              // The neighbour list is rebuilt at the next step (it was built for fewer particles);
                                              // its pairs and their tangential springs are kept, so the rebuild carries the springs
                                              // of the pairs that persist (the list used to be replaced here, which wiped the static
                                              // friction of a whole deposit at every curtain of a pluviation).
        self.particles.len() - 1
    }

    /// Add a wall; returns its index.
    pub fn add_wall(&mut self, wall: Wall) -> usize {
        self.wall_history.clear(); // indexed particle × wall: the layout changes
        self.wall_list = WallList::default();
        self.walls.push(wall);
        self.walls.len() - 1
    }

    /// Remove every wall from index `n` on (the flexible boundary takes the lateral walls
    /// away). The tangential springs of the walls kept stay with them.
    pub fn truncate_walls(&mut self, n: usize) {
        let nw = self.walls.len();
        if n >= nw {
            return;
        }
        if !self.wall_history.is_empty() {
            let old = std::mem::take(&mut self.wall_history);
            self.wall_history = (0..self.particles.len())
                .flat_map(|i| (0..n).map(move |w| (i, w)))
                .map(|(i, w)| old.get(i * nw + w).copied().unwrap_or(0.0))
                .collect();
        }
        self.wall_list = WallList::default();
        self.walls.truncate(n);
    }

    /// Remove the particles for which `keep` is false (ids are compacted; histories reset).
    pub fn retain_particles(&mut self, keep: impl Fn(usize) -> bool) {
        let idx: Vec<usize> = (0..self.particles.len()).filter(|&i| keep(i)).collect();
        self.particles.retain_indices(&idx);
        self.neighbours = VerletList::new(self.params.skin);
        self.history.clear();
        self.contacts.clear();
        self.pair_gap.clear();
        self.pair_clear.clear();
        self.pair_force.clear();
        self.wall_history.clear();
        self.wall_list = WallList::default();
    }

    /// Advance one time step. The algorithm, in physical order.
    pub fn step(&mut self) -> Result<(), SimError> {
        let mut laps = timing::Laps::start(self); // stage times, when asked for
        self.place_arcs(); // body frame → world frame
        laps.lap(self, StepStage::PlaceArcs);
        self.update_neighbours(); // Verlet list, rebuilt when a particle moved > skin/2
        laps.lap(self, StepStage::Neighbours);
        let scan = if self.all_discs && !self.exhaustive && !self.classic_discs {
            // a world of discs: the same stages fused into one sweep over the particles
            // (walls first, then pairs, force sums and integration block by block: fused.rs)
            self.fused_disc_step(&mut laps)
        } else {
            let pairs = self.particle_contacts(); // narrow phase + contact law, per pair, in parallel
            laps.lap(self, StepStage::Pairs);
            let walls = self.wall_contacts(); // narrow phase + contact law, per particle and wall
            self.set_checks(pairs, walls);
            laps.lap(self, StepStage::Walls);
            self.move_walls(); // servo control and prescribed wall motion

            // per particle, in one parallel pass: contacts + walls + gravity + external loads,
            // then local damping and central differences, and the scan for the state checks
            let scan = self.sum_forces_and_integrate();
            laps.lap(self, StepStage::Integrate);
            scan
        };
        self.geometry_failures += self.failures_now; // overlaps whose geometry failed
        self.time += self.params.dt;
        self.step_index += 1;
        let checked = self.check_scanned(scan); // non-finite, escaped, failed geometries, runaway overlaps
        laps.lap(self, StepStage::Checks);
        if let Some(t) = self.phase_times.as_mut() {
            t.steps += 1;
        }
        checked
    }

    /// The world arcs of every particle, and the motion bounds brought up to date. A world
    /// of discs needs neither: disc–disc and disc–wall contacts use the centres, and the disc
    /// pair pass keeps no gap bounds nor lens clearances (the only readers of the motion
    /// bounds).
    fn place_arcs(&mut self) {
        if self.all_discs {
            return;
        }
        let stride = self.arc_stride;
        let n = self.particles.len();
        self.arcs.resize(n * stride, WorldArc::default());
        let p = &self.particles;
        // particles added since the last step start with their own pose; after a removal the
        // ids shift, but the neighbour list (and with it every pair bound) is rebuilt
        self.last_pose.truncate(n);
        self.motion.resize(n, 0.0);
        for i in self.last_pose.len()..n {
            self.last_pose.push((p.pos[i], p.angle[i]));
        }
        let shapes = &self.shapes;
        self.arcs
            .par_chunks_mut(stride)
            .zip(
                self.last_pose
                    .par_iter_mut()
                    .zip(self.motion.par_iter_mut()),
            )
            .with_min_len(MIN_CHUNK)
            .enumerate()
            .for_each(|(i, (out, (last, moved)))| {
                let (x, th) = (p.pos[i], p.angle[i]);
                *moved += (x - last.0).norm() + p.bounding[i] * (th - last.1).abs();
                *last = (x, th);
                let (s, c) = th.sin_cos();
                let shape = &shapes[p.shape[i] as usize];
                for (slot, arc) in out.iter_mut().zip(WorldArc::placed(shape, p.pos[i], c, s)) {
                    *slot = arc;
                }
            });
    }

    pub(super) fn arcs_of(&self, i: usize) -> &[WorldArc] {
        let k = self.shapes[self.particles.shape[i] as usize].arcs().len();
        &self.arcs[i * self.arc_stride..i * self.arc_stride + k]
    }

    /// Sum every particle's forces (contacts in pair-slot order, walls, gravity, external
    /// load) and integrate it (local damping, central differences), in one parallel pass, and
    /// scan the new state for the checks (the walls have moved already: the escape check is
    /// against their new positions).
    fn sum_forces_and_integrate(&mut self) -> checks::StateScan {
        let stepper = Stepper::of(&self.params, &self.walls);
        // (spelled out, not `World::gather`: the particles are borrowed mutably beside it)
        let gather = contacts::ForceGather {
            pairs: &self.pair_force,
            first_pair: 0,
            adjacency: &self.adjacency,
            start: &self.adjacency_start,
            walls: &self.wall_contacts,
            wall_start: &self.wall_list.start,
        };
        let p = &mut self.particles;
        let (mass, inertia) = (&p.mass, &p.inertia);
        let (ext, ext_torque) = (&p.external_force, &p.external_torque);
        p.force
            .par_iter_mut()
            .zip(p.torque.par_iter_mut().zip(p.contacts.par_iter_mut()))
            .zip(
                p.pos
                    .par_iter_mut()
                    .zip(p.vel.par_iter_mut())
                    .zip(p.angle.par_iter_mut().zip(p.omega.par_iter_mut())),
            )
            .with_min_len(MIN_CHUNK)
            .enumerate()
            .map(|(i, ((force, (torque, nc)), ((x, v), (th, w))))| {
                let loads = Loads {
                    mass: mass[i],
                    inertia: inertia[i],
                    force: ext[i],
                    torque: ext_torque[i],
                };
                let old = Kinematics {
                    x: *x,
                    v: *v,
                    th: *th,
                    w: *w,
                };
                let (new, sums, scan) = stepper.advance(i, gather.at(i), loads, old);
                (*x, *v, *th, *w) = (new.x, new.v, new.th, new.w);
                (*force, *torque, *nc) = sums;
                scan
            })
            .reduce(checks::StateScan::default, checks::StateScan::merge)
    }

    fn move_walls(&mut self) {
        let dt = self.params.dt;
        for w in &mut self.walls {
            w.update_velocity(dt);
            w.advance(dt);
        }
    }
}

/// A particle's pose and velocities (m, m/s, rad, rad/s).
#[derive(Clone, Copy, Debug)]
struct Kinematics {
    x: Vec2,
    v: Vec2,
    th: f64,
    w: f64,
}

/// A particle's mass, inertia and external loads.
#[derive(Clone, Copy, Debug)]
struct Loads {
    mass: f64,
    inertia: f64,
    force: Vec2,
    torque: f64,
}

/// One particle's force sum and time step, as every integration pass takes it (the classic
/// pass and the fused step of a world of discs: the same operations, the same bits).
#[derive(Clone, Copy)]
struct Stepper<'a> {
    dt: f64,
    gravity: Vec2,
    alpha: f64,
    mode: LocalDamping,
    frame: VelocityField,
    walls: &'a [Wall],
}

impl<'a> Stepper<'a> {
    fn of(params: &WorldParams, walls: &'a [Wall]) -> Self {
        Stepper {
            dt: params.dt,
            gravity: params.gravity,
            alpha: params.local_damping,
            mode: params.damping_mode,
            frame: params.damping_frame,
            walls,
        }
    }

    /// Particle `i` with its contact sums `(fs, ms, count)`: the new kinematics (local
    /// damping, then central differences), its unbalanced force and torque (before damping)
    /// and contact count, and the scan of its new state.
    #[inline(always)]
    fn advance(
        &self,
        i: usize,
        (fs, ms, count): (Vec2, f64, u32),
        loads: Loads,
        old: Kinematics,
    ) -> (Kinematics, (Vec2, f64, u32), checks::StateScan) {
        let Kinematics {
            mut x,
            mut v,
            mut th,
            mut w,
        } = old;
        let force = fs + self.gravity * loads.mass + loads.force;
        let ms = ms + loads.torque;
        let (mut f, mut m) = (force, ms);
        if self.alpha > 0.0 && self.mode.applies(count) {
            let u = v - self.frame.at(x);
            f.x += local_damping_force(self.alpha, f.x, u.x);
            f.y += local_damping_force(self.alpha, f.y, u.y);
            m += local_damping_force(self.alpha, m, w);
        }
        let dt = self.dt;
        v += f * (dt / loads.mass);
        x += v * dt;
        w += m * dt / loads.inertia;
        th += w * dt;
        let scan = checks::StateScan::of(i, x, v, w, th, self.walls);
        (Kinematics { x, v, th, w }, (force, ms, count), scan)
    }
}
