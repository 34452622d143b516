//! Pluviation of a master pack (docs/theory.md §6.1, Tong et al. 2013 §2.2) \[P\].
//!
//! Particles rain into a container (floor at y = 0, walls at x = 0 and x = W_c, no lid) under
//! gravity, curtain by curtain. Each **curtain** is a band of height B just above the deposit
//! surface y_s, filled with particles of the shuffled mix at random positions without overlap
//! and with random orientations θ ~ U(−s/2, s/2) (s = π: uniform), up to the curtain solid
//! fraction φ_c of the band. Every particle starts downwards at v0 = √(2gH_f), the speed of a
//! fall from the **drop height** H_f, so it lands at between √(2gH_f) (bottom of the band) and
//! √(2g(H_f + B)) (top). The next curtain goes in once the previous one has come down (no
//! particle without contacts higher than B/2 above the deposit surface y_s) and at least
//! T_b = B/√(2g max(H_f, B)) later; the new band starts above every particle, so curtains never
//! stack, and grains still bouncing off the surface (a rebound at e ≈ 0.4 rises a few mm) do
//! not hold up the rain. The deposition intensity (solid area per second and metre of width) is therefore
//! about φ_c B / (time for a curtain to land); low intensity and larger H_f give denser
//! deposits. Long axes come to rest preferentially horizontal: the bedding plane.
//!
//! Contacts during pluviation may be softer than in the test (`stiffness_scale` of the law,
//! with a larger time step): the self-weight stresses of a 0.3 m pack are ≤ 20 kPa, ten times
//! less than σ3. The pack counts as **settled** when the kinetic energy per particle is below
//! `settle_kinetic_ratio` × m̄ g d̄ and the unbalanced-force ratio below
//! `settle_unbalanced_ratio` (local damping `settle_damping` acts once all particles are in).
//!
//! **Stiffening at rest** (`stiffen_to`): a pack settled with soft contacts carries its weight
//! on overlaps 1/`stiffness_scale`^(2/3) times deeper than the test's law would need; trimmed and
//! handed to the test's law as they are, its contacts would start with about 1/`stiffness_scale`
//! times the self-weight forces (≈ 1 MPa against σ3 = 200 kPa) and the specimen would burst. So
//! once settled, the stiffness is raised geometrically, k(t) = k_test s0^(1 − t/T) over the time
//! T, with the time step following it (Δt ∝ 1/√k) and the settling damping on; the overlaps shrink
//! under constant weight, and the pack settles again at the test's stiffness. Its contacts then
//! carry stresses of the order of the self-weight (the container holds the rising pack
//! sideways: σxx/σyy = 1.2 measured), whatever the pouring stiffness was (docs/theory.md
//! §6.1). The ramp has a fixed length and `max_time` does not cut it short.

use super::mix::ParticleMix;
use super::SetupError;
use crate::boundary::Wall;
use crate::contact::law::LawSpec;
use crate::dynamics::LocalDamping;
use crate::shape::Polyarc;
use crate::{SimError, Vec2, World, WorldParams};
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// Gravity (m/s²).
pub const GRAVITY: f64 = 9.81;

/// Parameters of a pluviation (SI).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PluviationParams {
    /// Number of particles N.
    pub count: usize,
    /// Container width W_c (m).
    pub container_width: f64,
    /// Drop height H_f (m).
    pub drop_height: f64,
    /// Curtain band height B (m).
    pub curtain_height: f64,
    /// Solid fraction φ_c of a curtain.
    pub curtain_solid_fraction: f64,
    /// Spread s of the initial orientations (rad; π = uniform).
    pub orientation_spread: f64,
    /// Particle–particle friction μ.
    pub friction: f64,
    /// Particle–wall friction μ_w.
    pub wall_friction: f64,
    /// Local damping α while particles rain (applied to particles in contact only).
    pub rain_damping: f64,
    /// Local damping α while the pack settles.
    pub settle_damping: f64,
    /// Settled when KE/N < this × m̄ g d̄ …
    pub settle_kinetic_ratio: f64,
    /// … and the unbalanced-force ratio is below this.
    pub settle_unbalanced_ratio: f64,
    /// Give up (not settled) after this simulated time (s).
    pub max_time: f64,
    /// Steps between checks (insertion, settling).
    pub check_every: u64,
    /// Seed of the mix order, positions and orientations.
    pub seed: u64,
    /// Bring the settled pack to the test's stiffness at rest (None: keep the pouring law).
    #[serde(default)]
    pub stiffen_to: Option<Stiffening>,
}

/// Raising a settled pack's contact stiffness to the test's at rest (see the module doc).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Stiffening {
    /// The test's law (full stiffness).
    pub law: LawSpec,
    /// Stiffness of the pouring law relative to `law` (s0 < 1).
    pub from_scale: f64,
    /// Viscous damping ratio ζ kept while stiffening and settling again (the pouring's).
    pub damping_ratio: f64,
    /// Duration T of the geometric ramp (s).
    pub duration: f64,
}

/// Where a pluviation is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PluviationPhase {
    /// Particles are still being inserted.
    Raining,
    /// All particles are in; waiting for the settling criterion.
    Settling,
    /// Settled; the contact stiffness is being raised to the test's (then settling again).
    Stiffening,
    /// Settled (or gave up at `max_time`: see `settled`).
    Done,
}

/// A pluviation in progress: the stage state that, with the world, makes a checkpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pluviation {
    /// Parameters.
    pub params: PluviationParams,
    /// Size class of every particle, in insertion order.
    pub sequence: Vec<u32>,
    /// Next particle of `sequence` to insert.
    pub inserted: usize,
    /// Blocks inserted so far.
    pub blocks: u64,
    /// Simulated time of the next block (s).
    pub next_block_time: f64,
    /// Time the last particle went in (s).
    pub last_insert_time: f64,
    /// Phase.
    pub phase: PluviationPhase,
    /// True when the settling criterion held at the end.
    pub settled: bool,
    /// Kinetic-energy limit of the settling criterion (J/m).
    pub kinetic_limit: f64,
    /// Start of the stiffening ramp (s), once it has begun.
    #[serde(default)]
    pub stiffening_start: Option<f64>,
    /// Stiffness scale of the law the world runs with now, relative to the test's law (set at
    /// each check of the stiffening; 1 once stiffened).
    #[serde(default)]
    pub stiffness_scale: Option<f64>,
    /// Time step at the test's stiffness (s): β × the critical one.
    #[serde(default)]
    pub stiff_time_step: f64,
}

/// A [`Pluviation`] with the density (kg/m³) of the grains it pours: its [`super::Stage`].
#[derive(Clone, Debug)]
pub struct Pouring {
    /// The pluviation.
    pub pluviation: Pluviation,
    /// Grain density (kg/m³).
    pub density: f64,
}

impl super::Stage for Pouring {
    fn advance(&mut self, world: &mut World, steps: u64) -> Result<(), super::StageError> {
        Ok(self.pluviation.advance(world, self.density, steps)?)
    }

    fn is_done(&self) -> bool {
        self.pluviation.phase == PluviationPhase::Done
    }

    fn report(&self, world: &World) -> super::Progress {
        let p = &self.pluviation;
        let settling = if p.phase == PluviationPhase::Raining {
            0.0
        } else {
            0.05
        };
        let stiffening = match (p.phase, p.stiffness_scale) {
            (PluviationPhase::Stiffening, Some(s)) => format!(", stiffening: k = {s:.3} k_test"),
            _ => String::new(),
        };
        super::Progress {
            fraction: 0.95 * p.progress() + settling,
            message: format!(
                "{} / {} in, t = {:.3} s, KE = {:.1e} J/m{stiffening}",
                p.inserted,
                p.params.count,
                world.time,
                world.kinetic_energy()
            ),
        }
    }
}

impl Pluviation {
    /// Start a pluviation; returns the stage and an empty container world. `law` is the law of
    /// the pluviation (already softened if wanted); Δt = `time_step_safety` × critical.
    pub fn start(
        params: PluviationParams,
        mix: &ParticleMix,
        shapes: Vec<Polyarc>,
        law: &LawSpec,
        time_step_safety: f64,
    ) -> Result<(Pluviation, World), SetupError> {
        let p = &params;
        let dmax = shapes
            .iter()
            .map(|s| 2.0 * s.bounding_radius())
            .fold(0.0, f64::max);
        if !(p.container_width > 4.0 * dmax) {
            return Err(SetupError::ContainerTooNarrow {
                width: p.container_width,
                need: 4.0 * dmax,
            });
        }
        if !(p.curtain_height >= dmax) {
            return Err(SetupError::CurtainTooLow {
                height: p.curtain_height,
                need: dmax,
            });
        }
        if !(p.curtain_solid_fraction > 0.0 && p.curtain_solid_fraction <= 0.6) {
            return Err(SetupError::CurtainSolidFraction(p.curtain_solid_fraction));
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(p.seed);
        let sequence = mix.sequence(p.count, &mut rng);
        let skin = mix.skin()?;
        let wp = WorldParams {
            gravity: Vec2::new(0.0, -GRAVITY),
            dt: 1.0,
            local_damping: p.rain_damping,
            damping_mode: LocalDamping::Contacting,
            friction: p.friction,
            skin,
            max_overlap_ratio: 0.5,
            damping_frame: Default::default(),
            ..WorldParams::default()
        };
        let mean_mass = mix.mean_area()? * mix.density;
        let mean_size = mix.mean_size()?;
        let mut world = World::new(shapes, law.build()?, wp);
        world.add_wall(Wall::new(Vec2::ZERO, Vec2::new(0.0, 1.0), p.wall_friction));
        world.add_wall(Wall::new(Vec2::ZERO, Vec2::new(1.0, 0.0), p.wall_friction));
        world.add_wall(Wall::new(
            Vec2::new(p.container_width, 0.0),
            Vec2::new(-1.0, 0.0),
            p.wall_friction,
        ));
        world.params.dt = time_step_safety * mix.critical_time_step(law)?;
        let stiff_time_step = match &p.stiffen_to {
            Some(st) => {
                if !(st.from_scale > 0.0 && st.from_scale <= 1.0) {
                    return Err(SetupError::Parameter(crate::param::InvalidParameter {
                        name: "pack.stiffness_scale".into(),
                        rule: "in (0, 1]",
                        value: st.from_scale,
                    }));
                }
                crate::param::positive("pack.stiffening_time_s", st.duration)?;
                crate::param::non_negative("pack.damping_ratio", st.damping_ratio)?;
                time_step_safety * mix.critical_time_step(&st.law)?
            }
            None => 0.0,
        };
        let kinetic_limit = p.settle_kinetic_ratio * mean_mass * GRAVITY * mean_size;
        Ok((
            Pluviation {
                params,
                sequence,
                inserted: 0,
                blocks: 0,
                next_block_time: 0.0,
                last_insert_time: 0.0,
                phase: PluviationPhase::Raining,
                settled: false,
                kinetic_limit,
                stiffening_start: None,
                stiffness_scale: None,
                stiff_time_step,
            },
            world,
        ))
    }

    /// Fraction done, for progress bars: inserted particles during the rain, then 1.
    pub fn progress(&self) -> f64 {
        match self.phase {
            PluviationPhase::Raining => self.inserted as f64 / self.params.count.max(1) as f64,
            _ => 1.0,
        }
    }

    /// Advance by up to `steps` steps (stops early when done).
    pub fn advance(&mut self, world: &mut World, density: f64, steps: u64) -> Result<(), SimError> {
        let every = self.params.check_every.max(1);
        for _ in 0..steps {
            if self.phase == PluviationPhase::Done {
                return Ok(());
            }
            if world.step_index.is_multiple_of(every) {
                self.check(world, density);
                if self.phase == PluviationPhase::Done {
                    return Ok(());
                }
            }
            world.step()?;
        }
        Ok(())
    }

    fn check(&mut self, world: &mut World, density: f64) {
        match self.phase {
            PluviationPhase::Raining => {
                if world.time + 1e-12 >= self.next_block_time && self.band_clear(world) {
                    self.insert_block(world, density);
                    if self.inserted == self.sequence.len() {
                        self.phase = PluviationPhase::Settling;
                        self.last_insert_time = world.time;
                        world.params.local_damping = self.params.settle_damping;
                    }
                }
            }
            PluviationPhase::Settling => {
                let n = world.particles.len().max(1) as f64;
                let fall = 2.0 * self.block_interval();
                if world.time > self.last_insert_time + fall
                    && world.kinetic_energy() < self.kinetic_limit * n
                    && world.unbalanced_force_ratio() < self.params.settle_unbalanced_ratio
                {
                    if self.params.stiffen_to.is_some() && self.stiffening_start.is_none() {
                        self.phase = PluviationPhase::Stiffening;
                        self.stiffening_start = Some(world.time);
                        self.stiffen(world);
                    } else {
                        self.settled = true;
                        self.phase = PluviationPhase::Done;
                    }
                } else if world.time > self.params.max_time {
                    self.phase = PluviationPhase::Done;
                }
            }
            // a ramp of fixed length: `max_time` is not applied until it has ended (a pack cut
            // short half-stiffened would be saved pre-stressed)
            PluviationPhase::Stiffening => {
                if self.stiffen(world) {
                    self.phase = PluviationPhase::Settling;
                }
            }
            PluviationPhase::Done => {}
        }
        if self.phase == PluviationPhase::Raining && world.time > self.params.max_time {
            self.phase = PluviationPhase::Done;
        }
    }

    /// One step of the stiffening ramp: set the law and time step of the time now. True once
    /// the test's stiffness is reached.
    fn stiffen(&mut self, world: &mut World) -> bool {
        let (Some(st), Some(t0)) = (&self.params.stiffen_to, self.stiffening_start) else {
            return true;
        };
        let f = ((world.time - t0) / st.duration).clamp(0.0, 1.0);
        let scale = if f >= 1.0 {
            1.0
        } else {
            st.from_scale.powf(1.0 - f)
        };
        let law = st.law.scaled(scale, Some(st.damping_ratio));
        world.set_law(law.build().expect("checked at the start"));
        world.params.dt = self.stiff_time_step / scale.sqrt();
        self.stiffness_scale = Some(scale);
        f >= 1.0
    }

    /// Set (or clear) the stiffening of a pluviation whose ramp has not begun, with the time
    /// step `time_step` (s) at the target law's stiffness (β × its critical step): for a resumed
    /// pour whose settings changed. Refused once the ramp has begun (its law is fixed then).
    pub fn set_stiffening(
        &mut self,
        stiffen_to: Option<Stiffening>,
        time_step: f64,
    ) -> Result<(), SetupError> {
        if self.stiffening_start.is_some() {
            return Err(SetupError::Parameter(crate::param::InvalidParameter {
                name: "pack.stiffening_time_s".into(),
                rule: "unchanged once the stiffening has begun",
                value: stiffen_to.as_ref().map_or(0.0, |s| s.duration),
            }));
        }
        if stiffen_to.is_some() {
            crate::param::positive("stiffening time step", time_step)?;
        }
        self.params.stiffen_to = stiffen_to;
        self.stiff_time_step = time_step;
        Ok(())
    }

    /// True while a stiffening ramp has begun but not reached the target law.
    pub fn stiffening_unfinished(&self) -> bool {
        self.stiffening_start.is_some() && self.stiffness_scale.is_some_and(|s| s < 1.0)
    }

    /// The law the world runs with now: the pouring law, or the stiffening's at its present
    /// scale (`None` before any stiffening: the caller's pouring law).
    pub fn law_now(&self) -> Option<LawSpec> {
        let st = self.params.stiffen_to.as_ref()?;
        let scale = self.stiffness_scale?;
        Some(st.law.scaled(scale, Some(st.damping_ratio)))
    }

    fn block_interval(&self) -> f64 {
        let p = &self.params;
        p.curtain_height / (2.0 * GRAVITY * p.drop_height.max(p.curtain_height)).sqrt()
    }

    /// True when the previous curtain has come down: no particle without contacts has its top
    /// more than half a band height above the deposit surface.
    fn band_clear(&self, world: &World) -> bool {
        let surface = Self::surface(world);
        let p = &world.particles;
        let gap = 0.5 * self.params.curtain_height;
        (0..p.len())
            .filter(|&i| p.contacts[i] == 0)
            .all(|i| p.pos[i].y + world.bounding_radius(i) <= surface + gap)
    }

    /// Top of the deposit: the highest point of a particle in contact (0 = the floor).
    pub fn surface(world: &World) -> f64 {
        let p = &world.particles;
        (0..p.len())
            .filter(|&i| p.contacts[i] > 0)
            .map(|i| p.pos[i].y + world.bounding_radius(i))
            .fold(0.0, f64::max)
    }

    fn insert_block(&mut self, world: &mut World, density: f64) {
        let p = self.params.clone();
        let surface = Self::surface(world);
        let n0 = world.particles.len();
        let top_all = (0..n0)
            .map(|i| world.particles.pos[i].y + world.bounding_radius(i))
            .fold(0.0, f64::max);
        let dmin = world
            .shapes
            .iter()
            .map(|s| 2.0 * s.bounding_radius())
            .fold(f64::MAX, f64::min);
        let gap = 0.1 * dmin;
        // the band starts just above the deposit (never on top of particles still in the air)
        let y0 = (surface + gap).max(top_all + gap);
        let y1 = y0 + p.curtain_height;
        let target = p.curtain_solid_fraction * p.container_width * p.curtain_height;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
            p.seed ^ (self.blocks + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        );
        // placed bodies of this block: (position, angle, shape)
        let shapes = world.shapes.clone();
        let mut placed: Vec<(Vec2, f64, usize)> = Vec::new();
        // a cell grid over the band (cell ≥ largest bounding diameter + gap) for the overlap test
        let cell = 2.0
            * shapes
                .iter()
                .map(|s| s.bounding_radius())
                .fold(0.0, f64::max)
            + gap;
        let ncx = ((p.container_width / cell).ceil() as usize).max(1);
        let ncy = ((p.curtain_height / cell).ceil() as usize).max(1);
        let mut grid: Vec<Vec<usize>> = vec![Vec::new(); ncx * ncy];
        let cell_of = |x: Vec2| {
            let cx = ((x.x / cell) as usize).min(ncx - 1);
            let cy = (((x.y - y0) / cell).max(0.0) as usize).min(ncy - 1);
            (cx, cy)
        };
        let mut area = 0.0;
        while self.inserted < self.sequence.len() && area < target {
            let c = self.sequence[self.inserted] as usize;
            let shape = &shapes[c];
            let mut ok = None;
            for _ in 0..200 {
                let th = rng.gen_range(-0.5..0.5) * p.orientation_spread;
                let left = shape.support(std::f64::consts::PI - th);
                let right = shape.support(-th);
                let down = shape.support(-std::f64::consts::FRAC_PI_2 - th);
                let up = shape.support(std::f64::consts::FRAC_PI_2 - th);
                let (xa, xb) = (left + gap, p.container_width - right - gap);
                let (ya, yb) = (y0 + down, y1 - up);
                if !(xb > xa && yb > ya) {
                    continue;
                }
                let x = Vec2::new(rng.gen_range(xa..xb), rng.gen_range(ya..yb));
                let (cx, cy) = cell_of(x);
                let free = (cy.saturating_sub(1)..(cy + 2).min(ncy)).all(|gy| {
                    (cx.saturating_sub(1)..(cx + 2).min(ncx)).all(|gx| {
                        grid[gy * ncx + gx].iter().all(|&k| {
                            let (q, tq, cq) = placed[k];
                            separated(shape, x, th, &shapes[cq], q, tq, gap)
                        })
                    })
                });
                if free {
                    ok = Some((x, th));
                    break;
                }
            }
            let Some((x, th)) = ok else { break };
            let v = (2.0 * GRAVITY * p.drop_height).sqrt();
            let id = world.add_particle(c, x, th, density);
            world.particles.vel[id] = Vec2::new(0.0, -v);
            let (cx, cy) = cell_of(x);
            grid[cy * ncx + cx].push(placed.len());
            placed.push((x, th, c));
            area += shape.area();
            self.inserted += 1;
        }
        self.blocks += 1;
        self.next_block_time = world.time + self.block_interval();
    }
}

/// True when two convex bodies are at least `gap` apart along some direction (a conservative
/// separating-axis test on the support functions: the centre line and 48 fixed directions).
fn separated(a: &Polyarc, pa: Vec2, ta: f64, b: &Polyarc, pb: Vec2, tb: f64, gap: f64) -> bool {
    let d = pb - pa;
    let dist = d.norm();
    if dist > a.bounding_radius() + b.bounding_radius() + gap {
        return true;
    }
    let test = |phi: f64| {
        let u = Vec2::from_angle(phi);
        a.support(phi - ta) + b.support(phi + std::f64::consts::PI - tb) + gap < d.dot(u)
    };
    if dist > 0.0 && test(d.angle()) {
        return true;
    }
    (0..48).any(|k| test(k as f64 * std::f64::consts::TAU / 48.0))
}
