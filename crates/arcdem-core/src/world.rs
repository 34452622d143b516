//! The [`World`]: particle state (struct of arrays), walls, contacts, and the time step.
//!
//! [`World::step`] is the whole algorithm on one screen, in physical order. Every parallel
//! stage writes to its own slot (a pair, a particle), and every sum is taken per particle in a
//! fixed order, so the state after N steps is **bitwise identical for any number of threads**.

use crate::boundary::Wall;
use crate::broad_phase::VerletList;
use crate::contact::law::{ContactLaw, PairMotion};
use crate::dynamics::{local_damping_force, particle_time_scale, LocalDamping};
use crate::math::Vec2;
use crate::narrow_phase::{
    disc_disc, polyarc_polyarc_near, polyarc_wall, ContactGeometry, WorldArc,
};
use crate::shape::Polyarc;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// Smallest chunk a parallel stage hands to one thread: below this, splitting costs more than
/// it saves (thread wake-ups dominate small worlds). Chunking never changes results.
const MIN_CHUNK: usize = 256;

/// A run that has to stop: the message names the step and the particle or wall.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum SimError {
    /// A position, velocity or force became NaN or infinite.
    #[error("step {step}: particle {particle} has a non-finite {what}")]
    NonFinite {
        /// step index
        step: u64,
        /// particle index
        particle: usize,
        /// which quantity
        what: &'static str,
    },
    /// A particle's centroid crossed a wall.
    #[error("step {step}: particle {particle} escaped through wall {wall}")]
    Escaped {
        /// step index
        step: u64,
        /// particle index
        particle: usize,
        /// wall index
        wall: usize,
    },
    /// An overlap grew beyond the allowed fraction of the smaller particle's half-width.
    #[error("step {step}: runaway overlap {ratio:.3} × half-width at particle {particle} (time step too large or stiffness too low?)")]
    RunawayOverlap {
        /// step index
        step: u64,
        /// one particle of the contact
        particle: usize,
        /// depth / half-width
        ratio: f64,
    },
}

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
    /// Stop with [`SimError::RunawayOverlap`] beyond this depth / half-width.
    pub max_overlap_ratio: f64,
    /// Local damping acts on the velocity relative to this field (zero = absolute velocities).
    #[serde(default)]
    pub damping_frame: VelocityField,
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
        }
    }
}

/// Particle state, struct of arrays (index = particle id).
#[derive(Clone, Debug, Default)]
pub struct Particles {
    /// Centroid position (m).
    pub pos: Vec<Vec2>,
    /// Orientation of the body x axis (rad).
    pub angle: Vec<f64>,
    /// Velocity (m/s).
    pub vel: Vec<Vec2>,
    /// Angular velocity (rad/s, CCW positive).
    pub omega: Vec<f64>,
    /// Mass per unit thickness (kg/m).
    pub mass: Vec<f64>,
    /// Moment of inertia per unit thickness (kg·m).
    pub inertia: Vec<f64>,
    /// Index into the world's shape list.
    pub shape: Vec<u32>,
    /// Unbalanced force of the last step (N/m), before damping.
    pub force: Vec<Vec2>,
    /// Unbalanced torque of the last step (N·m/m), before damping.
    pub torque: Vec<f64>,
    /// Extra force applied each step (N/m), e.g. membrane pressure; cleared by nobody.
    pub external_force: Vec<Vec2>,
    /// Number of contacts (particles and walls) in the last step.
    pub contacts: Vec<u32>,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
}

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
}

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
}

/// Particle arrays of a [`WorldState`] (index = particle id; SI units).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParticleState {
    /// Shape index.
    pub shape: Vec<u32>,
    /// Centroid x (m).
    pub x: Vec<f64>,
    /// Centroid y (m).
    pub y: Vec<f64>,
    /// Long-axis angle (rad, CCW from +x).
    pub angle: Vec<f64>,
    /// Velocity x (m/s).
    pub vx: Vec<f64>,
    /// Velocity y (m/s).
    pub vy: Vec<f64>,
    /// Angular velocity (rad/s).
    pub omega: Vec<f64>,
    /// Mass per unit thickness (kg/m).
    pub mass: Vec<f64>,
    /// Moment of inertia per unit thickness (kg·m).
    pub inertia: Vec<f64>,
    /// External force x (N/m).
    pub external_fx: Vec<f64>,
    /// External force y (N/m).
    pub external_fy: Vec<f64>,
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

#[derive(Clone, Copy, Debug, Default)]
struct WallContact {
    active: bool,
    force_on_particle: Vec2,
    torque_on_particle: f64,
    kn: f64,
    kt: f64,
    cn: f64,
}

/// A DEM world: particles, shapes, walls, the contact law, and the time step.
#[derive(Debug)]
pub struct World {
    /// Particle state.
    pub particles: Particles,
    /// Shapes referenced by `particles.shape`.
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
    /// Contact records aligned with `neighbours.pairs`.
    pub contacts: Vec<ContactRecord>,
    law: Box<dyn ContactLaw>,
    history: Vec<f64>,
    adjacency_start: Vec<u32>,
    adjacency: Vec<u32>,
    wall_history: Vec<f64>,
    wall_contacts: Vec<WallContact>,
    arcs: Vec<WorldArc>,
    arc_stride: usize,
    bounding: Vec<f64>,
    half_width: Vec<f64>,
    max_depth_ratio: (f64, usize),
}

impl World {
    /// An empty world with the given shapes, contact law and parameters.
    pub fn new(shapes: Vec<Polyarc>, law: Box<dyn ContactLaw>, params: WorldParams) -> Self {
        let arc_stride = shapes.iter().map(|s| s.arcs().len()).max().unwrap_or(1);
        World {
            particles: Particles::default(),
            shapes,
            walls: Vec::new(),
            neighbours: VerletList::new(params.skin),
            params,
            time: 0.0,
            step_index: 0,
            contacts: Vec::new(),
            law,
            history: Vec::new(),
            adjacency_start: Vec::new(),
            adjacency: Vec::new(),
            wall_history: Vec::new(),
            wall_contacts: Vec::new(),
            arcs: Vec::new(),
            arc_stride,
            bounding: Vec::new(),
            half_width: Vec::new(),
            max_depth_ratio: (0.0, 0),
        }
    }

    /// The contact law.
    pub fn law(&self) -> &dyn ContactLaw {
        self.law.as_ref()
    }

    /// Replace the contact law (e.g. soft contacts during pluviation, the real ones afterwards).
    /// Tangential histories are kept.
    pub fn set_law(&mut self, law: Box<dyn ContactLaw>) {
        self.law = law;
    }

    /// Everything needed to continue this world bit for bit (shapes and law excepted, which the
    /// caller stores as specs): see [`WorldState`].
    pub fn state(&self) -> WorldState {
        let p = &self.particles;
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
            particles: ParticleState {
                shape: p.shape.clone(),
                x: p.pos.iter().map(|q| q.x).collect(),
                y: p.pos.iter().map(|q| q.y).collect(),
                angle: p.angle.clone(),
                vx: p.vel.iter().map(|q| q.x).collect(),
                vy: p.vel.iter().map(|q| q.y).collect(),
                omega: p.omega.clone(),
                mass: p.mass.clone(),
                inertia: p.inertia.clone(),
                external_fx: p.external_force.iter().map(|q| q.x).collect(),
                external_fy: p.external_force.iter().map(|q| q.y).collect(),
            },
            walls: self.walls.clone(),
            pairs,
            pair_history,
            wall_history,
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
    ) -> Result<World, String> {
        let s = state;
        let q = &s.particles;
        let n = q.x.len();
        for (name, len) in [
            ("shape", q.shape.len()),
            ("y", q.y.len()),
            ("angle", q.angle.len()),
            ("vx", q.vx.len()),
            ("vy", q.vy.len()),
            ("omega", q.omega.len()),
            ("mass", q.mass.len()),
            ("inertia", q.inertia.len()),
            ("external_fx", q.external_fx.len()),
            ("external_fy", q.external_fy.len()),
        ] {
            if len != n {
                return Err(format!(
                    "particles.{name} has {len} entries, particles.x has {n}"
                ));
            }
        }
        if let Some(k) = q.shape.iter().position(|&c| c as usize >= shapes.len()) {
            return Err(format!(
                "particle {k} uses shape {} but only {} shapes are defined",
                q.shape[k],
                shapes.len()
            ));
        }
        if s.pairs.len() != s.pair_history.len() {
            return Err("pairs and pair_history differ in length".into());
        }
        let mut w = World::new(shapes, law, s.params.clone());
        for i in 0..n {
            w.add_particle_with_mass(
                q.shape[i] as usize,
                Vec2::new(q.x[i], q.y[i]),
                q.angle[i],
                q.mass[i],
                q.inertia[i],
            );
            w.particles.vel[i] = Vec2::new(q.vx[i], q.vy[i]);
            w.particles.omega[i] = q.omega[i];
            w.particles.external_force[i] = Vec2::new(q.external_fx[i], q.external_fy[i]);
        }
        w.walls = s.walls.clone();
        w.time = s.time;
        w.step_index = s.step_index;
        w.neighbours = VerletList::new(s.params.skin);
        w.neighbours.pairs = s.pairs.clone();
        w.history = s.pair_history.clone();
        let nw = w.walls.len();
        w.wall_history = vec![0.0; n * nw];
        for h in &s.wall_history {
            let (i, j) = (h.particle as usize, h.wall as usize);
            if i >= n || j >= nw {
                return Err(format!(
                    "wall_history names particle {i} / wall {j}, which do not exist"
                ));
            }
            w.wall_history[i * nw + j] = h.value;
        }
        Ok(w)
    }

    /// Add a particle of shape `shape` with density ρ (kg/m³): m = ρA, I = ρJ. Returns its id.
    pub fn add_particle(&mut self, shape: usize, pos: Vec2, angle: f64, density: f64) -> usize {
        let s = &self.shapes[shape];
        let (m, i) = (density * s.area(), density * s.polar_moment());
        self.add_particle_with_mass(shape, pos, angle, m, i)
    }

    /// Add a particle with explicit mass (kg/m) and inertia (kg·m). Returns its id.
    pub fn add_particle_with_mass(
        &mut self,
        shape: usize,
        pos: Vec2,
        angle: f64,
        mass: f64,
        inertia: f64,
    ) -> usize {
        let p = &mut self.particles;
        p.pos.push(pos);
        p.angle.push(angle);
        p.vel.push(Vec2::ZERO);
        p.omega.push(0.0);
        p.mass.push(mass);
        p.inertia.push(inertia);
        p.shape.push(shape as u32);
        p.force.push(Vec2::ZERO);
        p.torque.push(0.0);
        p.external_force.push(Vec2::ZERO);
        p.contacts.push(0);
        let s = &self.shapes[shape];
        self.bounding.push(s.bounding_radius());
        self.half_width.push(s.min_half_width());
        self.neighbours = VerletList::new(self.params.skin); // force a rebuild
        p.len() - 1
    }

    /// Add a wall; returns its index.
    pub fn add_wall(&mut self, wall: Wall) -> usize {
        self.wall_history.clear(); // indexed particle × wall: the layout changes
        self.walls.push(wall);
        self.walls.len() - 1
    }

    /// Remove the particles for which `keep` is false (ids are compacted; histories reset).
    pub fn retain_particles(&mut self, keep: impl Fn(usize) -> bool) {
        let idx: Vec<usize> = (0..self.particles.len()).filter(|&i| keep(i)).collect();
        fn pick<T: Clone>(v: &[T], idx: &[usize]) -> Vec<T> {
            idx.iter().map(|&i| v[i].clone()).collect()
        }
        let p = &mut self.particles;
        p.pos = pick(&p.pos, &idx);
        p.angle = pick(&p.angle, &idx);
        p.vel = pick(&p.vel, &idx);
        p.omega = pick(&p.omega, &idx);
        p.mass = pick(&p.mass, &idx);
        p.inertia = pick(&p.inertia, &idx);
        p.shape = pick(&p.shape, &idx);
        p.force = pick(&p.force, &idx);
        p.torque = pick(&p.torque, &idx);
        p.external_force = pick(&p.external_force, &idx);
        p.contacts = pick(&p.contacts, &idx);
        self.bounding = pick(&self.bounding, &idx);
        self.half_width = pick(&self.half_width, &idx);
        self.neighbours = VerletList::new(self.params.skin);
        self.history.clear();
        self.contacts.clear();
        self.wall_history.clear();
    }

    /// Advance one time step. The algorithm, in physical order.
    pub fn step(&mut self) -> Result<(), SimError> {
        self.place_arcs(); // body frame → world frame
        self.update_neighbours(); // Verlet list, rebuilt when a particle moved > skin/2
        self.particle_contacts(); // narrow phase + contact law, per pair, in parallel
        self.wall_contacts(); // narrow phase + contact law, per particle and wall
        self.sum_forces(); // contacts + walls + gravity + external loads, per particle
        self.integrate(); // local damping, then central differences
        self.move_walls(); // servo control and prescribed wall motion
        self.time += self.params.dt;
        self.step_index += 1;
        self.check_state()
    }

    fn place_arcs(&mut self) {
        let stride = self.arc_stride;
        let n = self.particles.len();
        self.arcs.resize(n * stride, WorldArc::default());
        let (p, shapes) = (&self.particles, &self.shapes);
        self.arcs
            .par_chunks_mut(stride)
            .with_min_len(MIN_CHUNK)
            .enumerate()
            .for_each(|(i, out)| {
                let (s, c) = p.angle[i].sin_cos();
                let shape = &shapes[p.shape[i] as usize];
                for (slot, arc) in out.iter_mut().zip(WorldArc::placed(shape, p.pos[i], c, s)) {
                    *slot = arc;
                }
            });
    }

    fn arcs_of(&self, i: usize) -> &[WorldArc] {
        let k = self.shapes[self.particles.shape[i] as usize].arcs().len();
        &self.arcs[i * self.arc_stride..i * self.arc_stride + k]
    }

    fn update_neighbours(&mut self) {
        if !self.neighbours.needs_rebuild(&self.particles.pos) {
            return;
        }
        let old_pairs = std::mem::take(&mut self.neighbours.pairs);
        let old_hist = std::mem::take(&mut self.history);
        self.neighbours.build(&self.particles.pos, &self.bounding);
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

    fn particle_contacts(&mut self) {
        let mut contacts = std::mem::take(&mut self.contacts);
        let mut history = std::mem::take(&mut self.history);
        let this = &*self;
        let pairs = &this.neighbours.pairs;
        let law = this.law.as_ref();
        let disc_fast = !law.needs_area();
        // each pair writes its own record and history slot; the worst depth ratio is a max,
        // which does not depend on the order of reduction (ties go to the lower pair slot)
        let worst = contacts
            .par_iter_mut()
            .zip(history.par_iter_mut())
            .zip(pairs.par_iter())
            .with_min_len(MIN_CHUNK)
            .enumerate()
            .map(|(k, ((rec, hist), pr))| {
                let (r, h, ratio) =
                    this.pair_contact(pr[0] as usize, pr[1] as usize, *hist, law, disc_fast);
                *rec = r;
                *hist = h;
                (ratio, k)
            })
            .reduce(
                || (0.0, usize::MAX),
                |x, y| {
                    if y.0 > x.0 || (y.0 == x.0 && y.1 < x.1) {
                        y
                    } else {
                        x
                    }
                },
            );
        self.contacts = contacts;
        self.history = history;
        self.max_depth_ratio = if worst.1 == usize::MAX || worst.0 <= 0.0 {
            (0.0, 0)
        } else {
            (worst.0, self.neighbours.pairs[worst.1][0] as usize)
        };
    }

    /// One pair: geometry, relative motion, law. Returns (record, new history, depth ratio).
    fn pair_contact(
        &self,
        a: usize,
        b: usize,
        hist: f64,
        law: &dyn ContactLaw,
        disc_fast: bool,
    ) -> (ContactRecord, f64, f64) {
        let p = &self.particles;
        let d = p.pos[b] - p.pos[a];
        let rb = self.bounding[a] + self.bounding[b];
        if d.norm2() >= rb * rb {
            return (ContactRecord::default(), 0.0, 0.0);
        }
        let (sa, sb) = (
            &self.shapes[p.shape[a] as usize],
            &self.shapes[p.shape[b] as usize],
        );
        let geom: Option<ContactGeometry> = if sa.is_disc() && sb.is_disc() {
            disc_disc(
                p.pos[a],
                sa.bounding_radius(),
                p.pos[b],
                sb.bounding_radius(),
                !disc_fast,
            )
        } else {
            polyarc_polyarc_near(
                self.arcs_of(a),
                p.pos[a],
                self.bounding[a],
                self.arcs_of(b),
                p.pos[b],
                self.bounding[b],
            )
        };
        let Some(g) = geom else {
            return (ContactRecord::default(), 0.0, 0.0);
        };
        let ra = g.point - p.pos[a];
        let rbv = g.point - p.pos[b];
        let va = p.vel[a] + ra.perp() * p.omega[a];
        let vb = p.vel[b] + rbv.perp() * p.omega[b];
        let dv = vb - va;
        let t = g.normal.perp();
        let motion = PairMotion {
            vn: dv.dot(g.normal),
            vt: dv.dot(t),
            mass: p.mass[a] * p.mass[b] / (p.mass[a] + p.mass[b]),
            friction: self.params.friction,
            dt: self.params.dt,
        };
        let f = law.force(&g, &motion, hist);
        let force = g.normal * f.normal + t * f.tangential;
        let ratio = g.depth / self.half_width[a].min(self.half_width[b]);
        (
            ContactRecord {
                active: true,
                force,
                point: g.point,
                normal: g.normal,
                normal_force: f.normal,
                tangential_force: f.tangential,
                normal_stiffness: f.normal_stiffness,
                depth: g.depth,
                sliding: f.sliding,
            },
            f.history,
            ratio,
        )
    }

    fn wall_contacts(&mut self) {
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
        // resultant and stiffness sums per wall, summed in particle order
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

    fn wall_contact(&self, i: usize, w: usize, hist: f64) -> (WallContact, f64) {
        let wall = &self.walls[w];
        let p = &self.particles;
        if wall.distance(p.pos[i]) >= self.bounding[i] {
            return (WallContact::default(), 0.0);
        }
        let shape = &self.shapes[p.shape[i] as usize];
        let g = if shape.is_disc() {
            disc_wall(
                p.pos[i],
                shape.bounding_radius(),
                wall,
                self.law.needs_area(),
            )
        } else {
            polyarc_wall(self.arcs_of(i), wall.point, wall.normal)
        };
        let Some(g) = g else {
            return (WallContact::default(), 0.0);
        };
        let r = g.point - p.pos[i];
        let vp = p.vel[i] + r.perp() * p.omega[i];
        let dv = wall.velocity - vp; // B (wall) relative to A (particle)
        let t = g.normal.perp();
        let motion = PairMotion {
            vn: dv.dot(g.normal),
            vt: dv.dot(t),
            mass: p.mass[i],
            friction: wall.friction,
            dt: self.params.dt,
        };
        let f = self.law.force(&g, &motion, hist);
        let on_wall = g.normal * f.normal + t * f.tangential;
        let on_particle = -on_wall;
        (
            WallContact {
                active: true,
                force_on_particle: on_particle,
                torque_on_particle: r.cross(on_particle),
                kn: f.normal_stiffness,
                kt: f.tangential_stiffness,
                cn: f.normal_damping,
            },
            f.history,
        )
    }

    fn sum_forces(&mut self) {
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

    fn integrate(&mut self) {
        let dt = self.params.dt;
        let alpha = self.params.local_damping;
        let mode = self.params.damping_mode;
        let frame = self.params.damping_frame;
        let p = &mut self.particles;
        let (force, torque, mass, inertia, contacts) =
            (&p.force, &p.torque, &p.mass, &p.inertia, &p.contacts);
        p.pos
            .par_iter_mut()
            .zip(p.vel.par_iter_mut())
            .zip(p.angle.par_iter_mut().zip(p.omega.par_iter_mut()))
            .with_min_len(MIN_CHUNK)
            .enumerate()
            .for_each(|(i, ((x, v), (th, w)))| {
                let damp = alpha > 0.0 && mode.applies(contacts[i]);
                let mut f = force[i];
                let mut m = torque[i];
                if damp {
                    let u = *v - frame.at(*x);
                    f.x += local_damping_force(alpha, f.x, u.x);
                    f.y += local_damping_force(alpha, f.y, u.y);
                    m += local_damping_force(alpha, m, *w);
                }
                *v += f * (dt / mass[i]);
                *x += *v * dt;
                *w += m * dt / inertia[i];
                *th += *w * dt;
            });
    }

    fn move_walls(&mut self) {
        let dt = self.params.dt;
        for w in &mut self.walls {
            w.update_velocity(dt);
            w.advance(dt);
        }
    }

    fn check_state(&self) -> Result<(), SimError> {
        let p = &self.particles;
        let step = self.step_index;
        if let Some(i) = (0..p.len())
            .into_par_iter()
            .with_min_len(MIN_CHUNK)
            .position_first(|i| {
                !(p.pos[i].is_finite()
                    && p.vel[i].is_finite()
                    && p.omega[i].is_finite()
                    && p.angle[i].is_finite())
            })
        {
            let what = if !p.force[i].is_finite() {
                "force"
            } else if !p.vel[i].is_finite() {
                "velocity"
            } else {
                "position"
            };
            return Err(SimError::NonFinite {
                step,
                particle: i,
                what,
            });
        }
        let walls = &self.walls;
        if let Some(i) = p
            .pos
            .par_iter()
            .with_min_len(MIN_CHUNK)
            .position_first(|x| walls.iter().any(|w| w.distance(*x) < 0.0))
        {
            let w = walls
                .iter()
                .position(|w| w.distance(p.pos[i]) < 0.0)
                .unwrap_or(0);
            return Err(SimError::Escaped {
                step,
                particle: i,
                wall: w,
            });
        }
        if self.max_depth_ratio.0 > self.params.max_overlap_ratio {
            return Err(SimError::RunawayOverlap {
                step,
                particle: self.max_depth_ratio.1,
                ratio: self.max_depth_ratio.0,
            });
        }
        Ok(())
    }

    /// Critical time step Δt_c = min over particles of min(√(m/k), √(I/(k R_b²))), with k the
    /// law's tangent stiffness between the particle's two flattest arcs overlapping by
    /// `reference_overlap` × its half-width (physics.md §2.3). Multiply by a safety factor β.
    pub fn critical_time_step(&self, reference_overlap: f64) -> f64 {
        let p = &self.particles;
        (0..p.len())
            .map(|i| {
                let s = &self.shapes[p.shape[i] as usize];
                let rmax = s.arcs().iter().map(|a| a.radius).fold(0.0, f64::max);
                let k = self
                    .law
                    .stiffness_at(reference_overlap * self.half_width[i], rmax, rmax);
                particle_time_scale(p.mass[i], p.inertia[i], self.bounding[i], k)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// Kinetic energy, translational + rotational (J/m).
    pub fn kinetic_energy(&self) -> f64 {
        let p = &self.particles;
        (0..p.len())
            .map(|i| {
                0.5 * p.mass[i] * p.vel[i].norm2() + 0.5 * p.inertia[i] * p.omega[i] * p.omega[i]
            })
            .sum()
    }

    /// Number of active particle–particle contacts.
    pub fn active_contacts(&self) -> usize {
        self.contacts.iter().filter(|c| c.active).count()
    }

    /// Mean unbalanced-force ratio Σ|F_unbalanced| / Σ|F_contact| over particles (0 with no
    /// contacts): the standard equilibrium measure.
    pub fn unbalanced_force_ratio(&self) -> f64 {
        let p = &self.particles;
        let unbal: f64 = p.force.iter().map(|f| f.norm()).sum();
        let contact: f64 = self
            .contacts
            .iter()
            .filter(|c| c.active)
            .map(|c| 2.0 * c.force.norm())
            .sum::<f64>()
            + self
                .wall_contacts
                .iter()
                .filter(|c| c.active)
                .map(|c| c.force_on_particle.norm())
                .sum::<f64>();
        if contact > 0.0 {
            unbal / contact
        } else {
            0.0
        }
    }

    /// Power dissipated by local damping now (W/m, ≥ 0): α Σ (|F_x||u_x| + |F_y||u_y| + |M||ω|)
    /// over the damped particles, with F, M the unbalanced force and torque of the last step and
    /// u the velocity relative to the damping frame. In a quasi-static test it is a small fraction
    /// of the power the walls put in; a large fraction means the damping carries load (a drag on
    /// the specimen's non-affine motion) and the measured strength depends on α and the rate.
    pub fn local_damping_power(&self) -> f64 {
        let alpha = self.params.local_damping;
        if alpha <= 0.0 {
            return 0.0;
        }
        let p = &self.particles;
        let (mode, frame) = (self.params.damping_mode, self.params.damping_frame);
        (0..p.len())
            .filter(|&i| mode.applies(p.contacts[i]))
            .map(|i| {
                let u = p.vel[i] - frame.at(p.pos[i]);
                let f = p.force[i];
                f.x.abs() * u.x.abs() + f.y.abs() * u.y.abs() + p.torque[i].abs() * p.omega[i].abs()
            })
            .sum::<f64>()
            * alpha
    }

    /// Power the walls put into the particles now (W/m): Σ −F_w · v_w, F_w the force of the
    /// particles on wall w.
    pub fn wall_power(&self) -> f64 {
        self.walls.iter().map(|w| -w.force.dot(w.velocity)).sum()
    }

    /// A hash of the full dynamic state (positions, angles, velocities, spins, wall positions),
    /// bit for bit: equal hashes mean identical states.
    pub fn state_hash(&self) -> u64 {
        let mut h: u64 = 0xcbf29ce484222325;
        let mut eat = |x: f64| {
            for b in x.to_bits().to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x100000001b3);
            }
        };
        let p = &self.particles;
        for i in 0..p.len() {
            eat(p.pos[i].x);
            eat(p.pos[i].y);
            eat(p.angle[i]);
            eat(p.vel[i].x);
            eat(p.vel[i].y);
            eat(p.omega[i]);
        }
        for w in &self.walls {
            eat(w.point.x);
            eat(w.point.y);
        }
        h
    }

    /// Bounding radius of particle i (m).
    pub fn bounding_radius(&self, i: usize) -> f64 {
        self.bounding[i]
    }
}

/// Disc–wall contact, with the circular segment when the law needs the area.
fn disc_wall(c: Vec2, r: f64, wall: &Wall, with_area: bool) -> Option<ContactGeometry> {
    let d = wall.distance(c);
    if d >= r {
        return None;
    }
    let normal = -wall.normal;
    let depth = r - d;
    let foot = c - wall.normal * d;
    let mut g = ContactGeometry {
        area: 0.0,
        chord: 0.0,
        normal,
        point: c + normal * (r - 0.5 * depth),
        depth,
        p1: foot,
        p2: foot,
        crossings: 2,
    };
    if with_area {
        let hc = ((r - d) * (r + d)).max(0.0).sqrt();
        let theta = 2.0 * hc.atan2(d);
        let tms = crate::math::theta_minus_sin(theta);
        g.area = 0.5 * r * r * tms;
        g.chord = 2.0 * hc;
        if tms > 0.0 {
            g.point = c + normal * (4.0 * r * (0.5 * theta).sin().powi(3) / (3.0 * tms));
        }
        let t = wall.tangent();
        g.p1 = foot - t * hc;
        g.p2 = foot + t * hc;
    }
    Some(g)
}
