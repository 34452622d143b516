//! Biaxial shearing with rigid boundaries (Tong et al. 2013 §2.2; docs/theory.md §3.1, §4.1).
//!
//! The bottom platen moves up at v = ε̇ H0, the top platen is fixed, both are free to move
//! horizontally (a servo to zero net tangential force). The lateral walls keep σ3 by servo
//! control (target σ3 × current height). **Rigid A**: the laterals also move up at v (their
//! 10° friction drags the specimen); **Rigid B**: the laterals are free vertically (zero net
//! tangential force). Measurements (compression positive): ε1 = (H0 − H)/H0,
//! εv = (A0 − A)/A0 with A = W H the area inside the walls, σ1 = ½(F_top + F_bottom)/W,
//! σ3 = ½(F_left + F_right)/H, e = A/A_s − 1, the inertial number I = ε̇ d̄/√(p/ρ) with
//! p = ½(σ1 + σ3), and the unbalanced-force ratio. The loading rate comes from a target
//! inertial number at p = σ3 unless given: ε̇ = I √(σ3/ρ)/d̄ (GDR MiDi 2004; I < 10⁻³ is
//! quasi-static).
//!
//! **Flexible** (the membrane, docs/theory.md §3.2): the lateral walls of the consolidated
//! specimen are replaced by a [`Membrane`] that applies σ3 to the outermost particles; the
//! specimen first re-equilibrates under it (a **hold**: both platens servo-controlled to σ3 ×
//! their own edge of the membrane's polygon and fixed horizontally, as in consolidation, until the platen stresses are within the tolerance of σ3, the
//! unbalanced-force ratio and the mean speed below theirs), then the bottom platen moves up as
//! in the rigid tests. A is the area of the membrane's closed polygon, εv = (A0 − A)/A0,
//! σ1 = ½(F_top + F_bottom)/w̄, σ3 the applied pressure, and local damping acts relative to
//! v_x = (x − x̄)(dw̄/dt)/w̄ (x̄ the polygon's centroid), v_y from the platens.

use super::specimen::{set_servo_targets, solid_area};
use crate::boundary::{AxisControl, Membrane, MembraneParams};
use crate::dynamics::LocalDamping;
use crate::measure::mask::{inset_outline, point_loads, shape_polygon};
pub use crate::measure::shear::BiaxialRecord;
use crate::measure::shear::{self, ShearStatistics};
use crate::measure::{
    coordination_number, friction_angle, Mask, MaskError, MaskParams, MaskRecord, MaskShape,
    WallStresses, BOTTOM, LEFT, RIGHT, TOP,
};
use crate::{SimError, World};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// The distance between the platens H (m).
pub fn platen_distance(world: &World) -> f64 {
    world.walls[TOP].point.y - world.walls[BOTTOM].point.y
}

/// The affine velocity field of a membrane specimen: v_y from the platens at their heights,
/// v_x = (x − x̄) ẇ/w̄ (x̄ the centroid of the polygon, w̄ the averaged width, ẇ its rate).
pub fn membrane_deformation(
    world: &World,
    centre_x: f64,
    width: f64,
    width_rate: f64,
) -> crate::world::VelocityField {
    let w = &world.walls;
    let (yb, yt) = (w[BOTTOM].point.y, w[TOP].point.y);
    let (vb, vt) = (w[BOTTOM].velocity.y, w[TOP].velocity.y);
    crate::world::VelocityField {
        v0: crate::Vec2::new(0.0, vb),
        origin: crate::Vec2::new(centre_x, yb),
        gradient: [[width_rate / width, 0.0], [0.0, (vt - vb) / (yt - yb)]],
    }
}

/// The affine velocity field spanned by the four walls (bottom/top platens set v_y at their
/// heights, the laterals v_x at theirs): the frame of local damping while shearing.
pub fn mean_deformation(world: &World) -> crate::world::VelocityField {
    let w = &world.walls;
    let (yb, yt) = (w[BOTTOM].point.y, w[TOP].point.y);
    let (xl, xr) = (w[LEFT].point.x, w[RIGHT].point.x);
    let (vb, vt) = (w[BOTTOM].velocity.y, w[TOP].velocity.y);
    let (vl, vr) = (w[LEFT].velocity.x, w[RIGHT].velocity.x);
    crate::world::VelocityField {
        v0: crate::Vec2::new(vl, vb),
        origin: crate::Vec2::new(xl, yb),
        gradient: [[(vr - vl) / (xr - xl), 0.0], [0.0, (vt - vb) / (yt - yb)]],
    }
}

/// Quasi-static limit of the inertial number.
pub const QUASI_STATIC_INERTIAL_NUMBER: f64 = 1e-3;

/// The lateral boundary.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Boundary {
    /// Lateral walls move vertically with the bottom platen.
    RigidA,
    /// Lateral walls free to move vertically.
    RigidB,
    /// No lateral walls: a membrane applies σ3 to the outermost particles.
    Flexible,
}

impl Boundary {
    /// Parse `rigid_a` / `rigid_b`.
    pub fn parse(s: &str) -> Option<Boundary> {
        match s {
            "rigid_a" => Some(Boundary::RigidA),
            "rigid_b" => Some(Boundary::RigidB),
            "flexible" => Some(Boundary::Flexible),
            _ => None,
        }
    }
    /// The config name.
    pub fn name(&self) -> &'static str {
        match self {
            Boundary::RigidA => "rigid_a",
            Boundary::RigidB => "rigid_b",
            Boundary::Flexible => "flexible",
        }
    }
}

/// Parameters of a biaxial shear (SI).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BiaxialParams {
    /// Lateral boundary.
    pub boundary: Boundary,
    /// Confining pressure σ3 (Pa).
    pub pressure: f64,
    /// Stop at this axial strain.
    pub max_axial_strain: f64,
    /// Axial strain rate ε̇ (1/s).
    pub strain_rate: f64,
    /// The platen speeds up smoothly from rest over this much axial strain (0 = starts at
    /// full speed). A platen started at speed v sends a compression wave of stress ≈ ρ_b c v
    /// through the specimen (ρ_b bulk density, c wave speed): at v = 0.6 m/s on the 240 mm
    /// specimen that is 3.6 σ3 at the bottom platen while the top still reads σ3.
    #[serde(default)]
    pub ramp_strain: f64,
    /// Servo relaxation factor α.
    pub relaxation: f64,
    /// Local damping α_d.
    pub local_damping: f64,
    /// Record every this much axial strain.
    pub record_strain: f64,
    /// Mean particle size d̄ (m), for the inertial number.
    pub mean_size: f64,
    /// Particle density ρ (kg/m³), for the inertial number.
    pub density: f64,
    /// Interparticle friction μ.
    pub friction: f64,
    /// Particle–wall friction μ_w.
    pub wall_friction: f64,
    /// The membrane and its hold (used by [`Boundary::Flexible`] only).
    #[serde(default)]
    pub flexible: FlexibleParams,
    /// The masks (none by default).
    #[serde(default)]
    pub masks: MaskParams,
    /// Pause for a snapshot every this much axial strain, at the start and at the end
    /// ([`Biaxial::snapshot_due`]; 0 = never). The caller writes it.
    #[serde(default)]
    pub snapshot_strain: f64,
}

/// The membrane of a flexible test and the hold before shearing (SI; lengths relative to the
/// world's grains where named so).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlexibleParams {
    /// Probe radius of the chain's α-shape over the smallest half-width of the world's shapes
    /// (< 1: a gap the smallest grain fits through lets the probe in).
    pub probe_ratio: f64,
    /// Detect the chain again every this many steps (and at once when an edge grows longer
    /// than the smallest grain's width).
    pub interval: u64,
    /// Hold: platen stresses within this fraction of σ3 …
    pub hold_stress_tolerance: f64,
    /// … unbalanced-force ratio below this …
    pub hold_unbalanced_ratio: f64,
    /// … and mean particle speed below this (m/s).
    pub hold_max_mean_speed: f64,
    /// Start shearing after this simulated time (s) even if the hold has not converged (the
    /// summary says so).
    pub hold_max_time: f64,
    /// Local damping α during the hold (an equilibration, like consolidation's; shearing
    /// then uses `BiaxialParams::local_damping`).
    #[serde(default = "default_hold_damping")]
    pub hold_local_damping: f64,
    /// Speed limit of the platens' servo during the hold (m/s).
    #[serde(default = "default_hold_wall_speed")]
    pub hold_max_wall_speed: f64,
}

fn default_hold_wall_speed() -> f64 {
    0.05
}

fn default_hold_damping() -> f64 {
    0.7
}

impl Default for FlexibleParams {
    fn default() -> Self {
        FlexibleParams {
            probe_ratio: 0.8,
            interval: 500,
            hold_stress_tolerance: 0.005,
            hold_unbalanced_ratio: 5e-4,
            hold_max_mean_speed: 1e-3,
            hold_max_time: 0.05,
            hold_local_damping: default_hold_damping(),
            hold_max_wall_speed: default_hold_wall_speed(),
        }
    }
}

/// The membrane hold before shearing: how long it took and what changed.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MembraneHold {
    /// Simulated time of the hold (s).
    pub time: f64,
    /// Steps of the hold.
    pub steps: u64,
    /// Reached the equilibrium criteria (else it ran out of `hold_max_time`).
    pub converged: bool,
    /// Area inside the walls before (m²).
    pub area_before: f64,
    /// Area of the membrane polygon at the start of the hold and at its end (m²).
    pub area_start: f64,
    /// … at the end (m²).
    pub area_end: f64,
    /// Platen distance before and after (m).
    pub height_before: f64,
    /// … after (m).
    pub height_after: f64,
    /// Largest |σ_platen − σ3|/σ3 at the end.
    pub platen_stress_error: f64,
    /// Unbalanced-force ratio at the end.
    pub unbalanced_ratio: f64,
}

impl BiaxialParams {
    /// ε̇ = I √(σ3/ρ) / d̄.
    pub fn strain_rate_for(inertial_number: f64, pressure: f64, density: f64, size: f64) -> f64 {
        inertial_number * (pressure / density).sqrt() / size
    }
}

/// A biaxial shear in progress (with the world, a checkpoint).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Biaxial {
    /// Parameters.
    pub params: BiaxialParams,
    /// Initial height H0 (m).
    pub h0: f64,
    /// Initial area A0 (m²).
    pub area0: f64,
    /// Solid area A_s (m²).
    pub solid_area: f64,
    /// Platen speed v = ε̇ H0 (m/s), reached after the ramp.
    pub platen_speed: f64,
    /// Duration of the speed ramp t_r = 2 ε_r H0 / v (s); the smoothstep ramp covers ε_r.
    #[serde(default)]
    pub ramp_time: f64,
    /// Simulated time at the start (s).
    pub start_time: f64,
    /// The world's step index at the start of shearing (after the membrane's hold); `None`
    /// while holding, and in a checkpoint written before it was kept.
    #[serde(default)]
    pub start_step: Option<u64>,
    /// Records so far.
    pub records: Vec<BiaxialRecord>,
    /// Strain of the next record.
    pub next_record: f64,
    /// Reached `max_axial_strain`.
    pub done: bool,
    /// The membrane (flexible boundary only).
    #[serde(default)]
    pub membrane: Option<Membrane>,
    /// Still holding under the membrane before shearing (flexible boundary only).
    #[serde(default)]
    pub holding: bool,
    /// The hold: its start (while holding) and its result.
    #[serde(default)]
    pub hold: Option<MembraneHold>,
    /// Averaged width at the last step and its smoothed rate (m, m/s): the damping frame.
    #[serde(default)]
    pub width_track: (f64, f64),
    /// The membrane's closed polygon at the start of shearing (m; flexible boundary only).
    #[serde(default)]
    pub outline0: Vec<crate::Vec2>,
    /// The longest chain edge seen at a record (m; flexible boundary only).
    #[serde(default)]
    pub max_chain_edge: f64,
    /// The masks, set up at the start of shearing.
    #[serde(default)]
    pub masks: Vec<Mask>,
    /// Their measures at every record.
    #[serde(default)]
    pub mask_records: Vec<MaskRecord>,
    /// Axial strain of the whole mask's next redefinition (flexible boundary).
    #[serde(default)]
    pub next_redefinition: f64,
    /// The masks have been attached (at the first record of the shear).
    #[serde(default)]
    pub masks_set_up: bool,
    /// What went wrong setting up or redefining a mask (left out, kept its vertices).
    #[serde(default)]
    pub mask_notes: Vec<String>,
    /// Every particle's angle at the start of shearing (rad): rotations are measured from it.
    #[serde(default)]
    pub angle0: Vec<f64>,
    /// Every particle's centroid at the start of shearing (m): the localisation grid's frame.
    #[serde(default)]
    pub pos0: Vec<crate::Vec2>,
    /// A snapshot is due now: `advance` stopped for it (the caller writes it and clears this).
    #[serde(default)]
    pub snapshot_due: bool,
    /// The axial strain of every snapshot so far.
    #[serde(default)]
    pub snapshot_strains: Vec<f64>,
    /// Axial strain of the next snapshot.
    #[serde(default)]
    pub next_snapshot: f64,
}

impl super::Stage for Biaxial {
    fn advance(&mut self, world: &mut World, steps: u64) -> Result<(), super::StageError> {
        Ok(Biaxial::advance(self, world, steps)?)
    }

    fn is_done(&self) -> bool {
        self.done
    }

    fn report(&self, world: &World) -> super::Progress {
        if self.holding {
            let (err, ubf, speed) = self.hold_state(world);
            return super::Progress {
                fraction: 0.0,
                message: format!(
                    "membrane hold: platens {:.2} % off σ3, ubf {ubf:.1e}, mean speed {:.2e} mm/s",
                    100.0 * err,
                    speed * 1e3
                ),
            };
        }
        super::Progress {
            fraction: self.progress(world),
            message: match self.records.last() {
                Some(r) => format!(
                    "ε1 = {:.2} %, σ1/σ3 = {:.3}, εv = {:.2} %",
                    100.0 * self.axial_strain(world),
                    r.stress_ratio,
                    100.0 * r.volumetric_strain
                ),
                None => String::new(),
            },
        }
    }
}

impl Biaxial {
    /// Set the walls for shearing (with the flexible boundary: replace the lateral walls by
    /// the membrane and hold). The first record is taken after the first step of shearing, so
    /// that a specimen loaded from a file (whose last-step wall forces are not saved) records
    /// exactly what the one still in memory would. Errors when the membrane cannot be built.
    pub fn start(params: BiaxialParams, world: &mut World) -> Result<Biaxial, SimError> {
        let ws = WallStresses::of(world);
        for wall in world.walls.iter_mut() {
            wall.friction = params.wall_friction;
        }
        world.params.friction = params.friction;
        world.params.local_damping = params.local_damping;
        world.params.damping_mode = LocalDamping::All;
        world.params.gravity = crate::Vec2::ZERO;
        let mut b = Biaxial {
            h0: ws.height,
            area0: ws.area(),
            solid_area: solid_area(world),
            platen_speed: 0.0,
            ramp_time: 0.0,
            start_time: world.time,
            start_step: None,
            records: Vec::new(),
            next_record: 0.0,
            done: false,
            membrane: None,
            holding: false,
            hold: None,
            width_track: (ws.width, 0.0),
            outline0: Vec::new(),
            max_chain_edge: 0.0,
            masks: Vec::new(),
            mask_records: Vec::new(),
            next_redefinition: 0.0,
            masks_set_up: false,
            mask_notes: Vec::new(),
            angle0: Vec::new(),
            pos0: Vec::new(),
            snapshot_due: false,
            snapshot_strains: Vec::new(),
            next_snapshot: 0.0,
            params,
        };
        if b.params.boundary == Boundary::Flexible {
            b.start_hold(world)?;
        } else {
            set_servo_targets(world, b.params.pressure);
            b.start_shear(world)?;
        }
        Ok(b)
    }

    /// Replace the lateral walls by the membrane; both platens servo to σ3 × their polygon edge.
    fn start_hold(&mut self, world: &mut World) -> Result<(), SimError> {
        let f = &self.params.flexible;
        let smallest = world
            .shapes
            .iter()
            .map(|s| s.min_half_width())
            .fold(f64::INFINITY, f64::min);
        let largest = world.largest_bounding_radius();
        let mp = MembraneParams {
            pressure: self.params.pressure,
            probe_radius: f.probe_ratio * smallest,
            interval: f.interval,
            max_gap: 2.0 * smallest,
            band: 4.0 * largest,
        };
        let membrane = Membrane::build(mp, world)?;
        world.params.local_damping = f.hold_local_damping;
        let ws = WallStresses::of(world);
        world.truncate_walls(2);
        // the platens as in consolidation: servo-controlled along their normal, fixed along
        // their tangent (free platens let the whole specimen drift sideways: a neutral mode,
        // measured at 50 mm/s on the paper-size specimen)
        let servo = AxisControl::Servo {
            target: 0.0,
            relaxation: self.params.relaxation,
            max_speed: f.hold_max_wall_speed,
            memory: 0.0,
        };
        for k in [BOTTOM, TOP] {
            world.walls[k].normal_control = servo;
            world.walls[k].tangential_control = AxisControl::Velocity { speed: 0.0 };
        }
        let (area, _) = membrane.area_centroid(world);
        self.hold = Some(MembraneHold {
            area_before: ws.area(),
            area_start: area,
            height_before: ws.height,
            steps: world.step_index, // the first step's index until the hold ends
            ..MembraneHold::default()
        });
        self.width_track = (area / ws.height, 0.0);
        self.membrane = Some(membrane);
        self.holding = true;
        self.start_time = world.time;
        Ok(())
    }

    /// The hold's equilibrium: (largest platen stress error (each platen's force over its edge
    /// of the polygon), unbalanced ratio, mean speed of
    /// the particles with two contacts or more).
    fn hold_state(&self, world: &World) -> (f64, f64, f64) {
        let widths = match &self.membrane {
            Some(m) => m.platen_widths(world),
            None => [self.width_track.0; 2],
        };
        let s = self.params.pressure;
        let err = [BOTTOM, TOP]
            .into_iter()
            .zip(widths)
            .map(|(k, w)| (world.walls[k].normal_force() / w - s).abs() / s)
            .fold(0.0, f64::max);
        (
            err,
            world.unbalanced_force_ratio(),
            super::consolidation::mean_contact_speed(world),
        )
    }

    /// Start shearing from the present state: H0, A0, the platen speed and its ramp, the
    /// masks.
    fn start_shear(&mut self, world: &mut World) -> Result<(), SimError> {
        let h = platen_distance(world);
        let area = self.area(world);
        let v = self.params.strain_rate * h;
        self.h0 = h;
        self.area0 = area;
        self.platen_speed = v;
        self.ramp_time = if v > 0.0 {
            2.0 * self.params.ramp_strain * h / v
        } else {
            0.0
        };
        self.start_time = world.time;
        self.start_step = Some(world.step_index);
        self.holding = false;
        world.params.local_damping = self.params.local_damping;
        if let Some(m) = &self.membrane {
            self.outline0 = m.polygon(world);
        }
        let params = &self.params;
        // free to move: zero net tangential force, learning the speed that takes
        let free = |max_speed: f64| AxisControl::Servo {
            target: 0.0,
            relaxation: params.relaxation,
            max_speed,
            memory: 1e-3,
        };
        // the laterals follow the specimen's dilation: learn that speed (no steady lag)
        let lateral = AxisControl::Servo {
            target: 0.0,
            relaxation: params.relaxation,
            max_speed: 2.0 * v,
            memory: 1e-3,
        };
        // the bottom platen's speed, and in Rigid A the laterals' vertical one, come from the
        // ramp (`set_platen_speed` below)
        let w = &mut world.walls;
        w[TOP].normal_control = AxisControl::Velocity { speed: 0.0 };
        w[BOTTOM].tangential_control = free(v);
        w[TOP].tangential_control = free(v);
        if params.boundary != Boundary::Flexible {
            for k in [LEFT, RIGHT] {
                w[k].normal_control = lateral;
                if params.boundary == Boundary::RigidB {
                    // free laterals may move faster than the platen, so that the speed limit
                    // never holds a shear force on them
                    w[k].tangential_control = free(4.0 * v);
                }
            }
        }
        self.set_platen_speed(world);
        self.angle0 = world.particles.angle.clone();
        self.pos0 = world.particles.pos.clone();
        self.next_snapshot = 0.0;
        self.snapshot_strains.clear();
        // the masks are attached at the first record, after a step has counted the contacts
        self.masks.clear();
        self.masks_set_up = false;
        self.next_redefinition = self.params.masks.redefine_strain;
        Ok(())
    }

    /// The specimen's outline now (the walls' rectangle, or the membrane's polygon) and its
    /// bounding box.
    fn outline(&self, world: &World) -> (Vec<crate::Vec2>, [f64; 4]) {
        let poly = match &self.membrane {
            Some(m) => m.polygon(world),
            None => {
                let w = &world.walls;
                let (x0, x1) = (w[LEFT].point.x, w[RIGHT].point.x);
                let (y0, y1) = (w[BOTTOM].point.y, w[TOP].point.y);
                vec![
                    crate::Vec2::new(x0, y0),
                    crate::Vec2::new(x1, y0),
                    crate::Vec2::new(x1, y1),
                    crate::Vec2::new(x0, y1),
                ]
            }
        };
        let mut b = [f64::MAX, f64::MAX, f64::MIN, f64::MIN];
        for q in &poly {
            b = [b[0].min(q.x), b[1].min(q.y), b[2].max(q.x), b[3].max(q.y)];
        }
        (poly, b)
    }

    /// The polygon of a mask shape now. Under the flexible boundary the whole mask follows
    /// the membrane's outline one largest grain inside it (the specimen bulges: a rectangle in
    /// its bounding box would leave it near the platens); otherwise the preset's rectangle in
    /// the specimen's bounding box, or the config's polygon.
    fn mask_polygon(
        &self,
        shape: &MaskShape,
        outline: &[crate::Vec2],
        bounds: [f64; 4],
        grain: f64,
        per_side: usize,
    ) -> Option<Vec<crate::Vec2>> {
        if self.membrane.is_some() && shape.name() == "whole" {
            if let MaskShape::Preset { .. } = shape {
                return Some(inset_outline(outline, grain, 4 * per_side.max(1)));
            }
        }
        shape_polygon(shape, bounds, grain, per_side)
    }

    /// Attach `shape` through `attach` (its polygon and the specimen's outline), with
    /// `vertices_per_side` vertices a side, halved down to one while `retry` accepts the
    /// error (two vertices on one particle make a mask cross itself on a small specimen).
    /// The outer error: the shape names no preset.
    fn attach_halving(
        &self,
        world: &World,
        shape: &MaskShape,
        retry: impl Fn(&MaskError) -> bool,
        attach: impl Fn(&[crate::Vec2], &[crate::Vec2]) -> Result<Mask, MaskError>,
    ) -> Result<Result<Mask, MaskError>, SimError> {
        let (outline, bounds) = self.outline(world);
        let grain = 2.0 * world.largest_bounding_radius();
        let mut per_side = self.params.masks.vertices_per_side.max(1);
        loop {
            let poly = self
                .mask_polygon(shape, &outline, bounds, grain, per_side)
                .ok_or_else(|| SimError::Mask {
                    step: world.step_index,
                    why: format!("mask \"{}\": no such preset", shape.name()),
                })?;
            match attach(&poly, &outline) {
                Ok(m) => return Ok(Ok(m)),
                Err(e) if per_side > 1 && retry(&e) => per_side /= 2,
                Err(e) => return Ok(Err(e)),
            }
        }
    }

    /// Attach the masks of `params.masks` (or only the one named `only`) to the particles. A
    /// preset whose polygon cannot be attached with `vertices_per_side` vertices a side is
    /// tried with half as many, down to one (not when it holds too few particles); one that
    /// still fails is left out with a warning. A mask of the config that fails stops the test
    /// with the reason, naming the mask.
    fn set_up_masks(&mut self, world: &World, only: Option<&str>) -> Result<Vec<Mask>, SimError> {
        let mp = self.params.masks.clone();
        let mut out = Vec::new();
        for shape in &mp.shapes {
            if only.is_some_and(|n| n != shape.name()) {
                continue;
            }
            let preset = matches!(shape, MaskShape::Preset { .. });
            let attached = self.attach_halving(
                world,
                shape,
                |e| preset && !matches!(e, MaskError::TooFewParticles { .. }),
                |poly, outline| Mask::attach(shape.name(), poly, world, outline, mp.min_particles),
            )?;
            match attached {
                Ok(m) => out.push(m),
                Err(e) if preset => self.mask_notes.push(format!(
                    "{e}: left out (set up at step {})",
                    world.step_index
                )),
                Err(e) => {
                    return Err(SimError::Mask {
                        step: world.step_index,
                        why: e.to_string(),
                    })
                }
            }
        }
        Ok(out)
    }

    /// Measure every mask now (and under the flexible boundary redefine the whole mask when
    /// due, carrying its strain).
    fn record_masks(&mut self, world: &World, axial_strain: f64) -> Result<(), SimError> {
        if !self.masks_set_up {
            self.masks = self.set_up_masks(world, None)?;
            self.masks_set_up = true;
        }
        if self.masks.is_empty() {
            return Ok(());
        }
        let r = self.params.masks.redefine_strain;
        let last = axial_strain >= self.params.max_axial_strain - 1e-12;
        if self.membrane.is_some()
            && r > 0.0
            && !last
            && axial_strain >= self.next_redefinition - 1e-12
        {
            self.next_redefinition += r;
            let k = self.masks.iter().position(|m| m.name == "whole");
            let shape = self
                .params
                .masks
                .shapes
                .iter()
                .find(|s| s.name() == "whole")
                .cloned();
            if let (Some(k), Some(shape)) = (k, shape) {
                let min = self.params.masks.min_particles;
                let old = &self.masks[k];
                let redone = self.attach_halving(
                    world,
                    &shape,
                    |_| true,
                    |poly, outline| old.redefine(poly, world, outline, min),
                )?;
                match redone {
                    Ok(m) => self.masks[k] = m,
                    // keep measuring the old one
                    Err(e) => self.mask_notes.push(format!(
                        "redefining at ε1 = {:.2} %: {e}; the mask kept its former vertices",
                        100.0 * axial_strain
                    )),
                }
            }
        }
        let loads = self.point_loads(world);
        let pitch = self.params.masks.pitch;
        // the masks in parallel (each measured alone, in mask order: the same numbers)
        let measures = self
            .masks
            .par_iter()
            .map(|m| m.measure(world, &loads, pitch))
            .collect();
        self.mask_records.push(MaskRecord {
            step: world.step_index,
            axial_strain,
            measures,
        });
        Ok(())
    }

    /// Every force on every particle with its point of application (see
    /// [`point_loads`]), the membrane's loads included: what the masks' and the particles'
    /// stresses are summed from.
    pub fn point_loads(&self, world: &World) -> Vec<(usize, crate::Vec2, crate::Vec2)> {
        let extra = match &self.membrane {
            Some(m) => m.point_loads(world),
            None => Vec::new(),
        };
        point_loads(world, &extra)
    }

    /// Fraction of the full platen speed now: the smoothstep s(x) = x²(3 − 2x) of
    /// x = (t − t0)/t_r, so that speed and acceleration start from zero without a jump in the
    /// speed; ∫₀¹ s = ½, so the ramp covers ε_r of axial strain.
    pub fn speed_fraction(&self, world: &World) -> f64 {
        if self.holding {
            return 0.0;
        }
        if self.ramp_time <= 0.0 {
            return 1.0;
        }
        let x = ((world.time - self.start_time) / self.ramp_time).clamp(0.0, 1.0);
        x * x * (3.0 - 2.0 * x)
    }

    /// Set the prescribed wall speeds for the coming step (bottom platen, and the laterals'
    /// vertical motion in Rigid A: the tangent of the left wall is +y, of the right wall −y)
    /// from the ramp.
    fn set_platen_speed(&self, world: &mut World) {
        let v = self.platen_speed * self.speed_fraction(world);
        let w = &mut world.walls;
        w[BOTTOM].normal_control = AxisControl::Velocity { speed: v };
        if self.params.boundary == Boundary::RigidA {
            w[LEFT].tangential_control = AxisControl::Velocity { speed: v };
            w[RIGHT].tangential_control = AxisControl::Velocity { speed: -v };
        }
    }

    /// Axial strain now (0 while holding).
    pub fn axial_strain(&self, world: &World) -> f64 {
        if self.holding {
            return 0.0;
        }
        (self.h0 - platen_distance(world)) / self.h0
    }

    /// The specimen's area now (m²): inside the walls, or inside the membrane's polygon.
    pub fn area(&self, world: &World) -> f64 {
        match &self.membrane {
            Some(m) => m.area_centroid(world).0,
            None => WallStresses::of(world).area(),
        }
    }

    /// The stresses and dimensions now: from the four walls, or (flexible) from the platens
    /// and the membrane (width = w̄, σ3 = the pressure, the lateral "wall" stresses are the
    /// membrane's horizontal resultants over H, σ3 to round-off).
    pub fn stresses(&self, world: &World) -> WallStresses {
        let Some(m) = &self.membrane else {
            return WallStresses::of(world);
        };
        let h = platen_distance(world);
        let w = m.area_centroid(world).0 / h;
        let [l, r] = m.resultants(world);
        let wall = [
            world.walls[BOTTOM].normal_force() / w,
            world.walls[TOP].normal_force() / w,
            l.x / h,
            -r.x / h,
        ];
        WallStresses {
            width: w,
            height: h,
            wall,
            sigma1: 0.5 * (wall[0] + wall[1]),
            sigma3: self.params.pressure,
        }
    }

    /// Fraction done.
    pub fn progress(&self, world: &World) -> f64 {
        (self.axial_strain(world) / self.params.max_axial_strain).clamp(0.0, 1.0)
    }

    fn record(&mut self, world: &World) -> Result<(), SimError> {
        let ws = self.stresses(world);
        let area = self.area(world);
        let p = 0.5 * (ws.sigma1 + ws.sigma3);
        let rate = self.params.strain_rate * self.speed_fraction(world);
        let inertial = if p > 0.0 {
            rate * self.params.mean_size / (p / self.params.density).sqrt()
        } else {
            f64::INFINITY
        };
        let w = &world.walls;
        if let Some(m) = &self.membrane {
            self.max_chain_edge = self.max_chain_edge.max(m.longest_edge(world));
        }
        let lateral_shear = match &self.membrane {
            // the membrane's vertical push on the particles, as the walls' T_left = −F_y,
            // T_right = +F_y (see `BiaxialRecord::vertical_imbalance`)
            Some(m) => {
                let [l, r] = m.resultants(world);
                [-l.y, r.y]
            }
            None => [w[LEFT].tangential_force(), w[RIGHT].tangential_force()],
        };
        self.records.push(BiaxialRecord {
            step: world.step_index,
            time: world.time - self.start_time,
            axial_strain: (self.h0 - ws.height) / self.h0,
            volumetric_strain: (self.area0 - area) / self.area0,
            sigma1: ws.sigma1,
            sigma3: ws.sigma3,
            stress_ratio: ws.sigma1 / ws.sigma3,
            void_ratio: area / self.solid_area - 1.0,
            coordination_number: coordination_number(world),
            inertial_number: inertial,
            unbalanced_ratio: world.unbalanced_force_ratio(),
            damping_power_ratio: {
                // the membrane's work counts with the walls'
                let input =
                    world.wall_power() + self.membrane.as_ref().map_or(0.0, |m| m.power(world));
                if input > 0.0 {
                    world.local_damping_power() / input
                } else {
                    0.0
                }
            },
            width: ws.width,
            height: ws.height,
            area,
            wall_stress: ws.wall,
            wall_shear: [
                w[BOTTOM].tangential_force(),
                w[TOP].tangential_force(),
                lateral_shear[0],
                lateral_shear[1],
            ],
        });
        self.next_record += self.params.record_strain;
        self.record_masks(world, (self.h0 - ws.height) / self.h0)
    }

    /// Before a membrane step: detect/apply the membrane, track w̄ and its rate, set the
    /// damping frame (and, while holding, the platens' targets σ3 × w̄).
    fn membrane_step(&mut self, world: &mut World) -> Result<(), SimError> {
        let m = self
            .membrane
            .as_mut()
            .expect("a flexible test has a membrane");
        let detections = m.detections;
        m.apply(world)?;
        let redetected = m.detections != detections;
        let (area, centre) = m.area_centroid(world);
        let h = platen_distance(world);
        let w = area / h;
        let (w_last, rate) = self.width_track;
        // a detection moves the polygon at once: no rate from that step
        let raw = if redetected {
            rate
        } else {
            (w - w_last) / world.params.dt
        };
        let rate = rate + 1e-3 * (raw - rate);
        self.width_track = (w, rate);
        // while holding, absolute velocities are damped as in consolidation: a frame that
        // follows the platens leaves the whole specimen free to drift with them (measured:
        // 40 mm/s down on the paper-size specimen)
        world.params.damping_frame = if self.holding {
            Default::default()
        } else {
            membrane_deformation(world, centre.x, w, rate)
        };
        if self.holding {
            // hydrostatic: each platen carries σ3 × its own edge of the polygon
            let widths = m.platen_widths(world);
            for (k, width) in [BOTTOM, TOP].into_iter().zip(widths) {
                if let AxisControl::Servo { target, .. } = &mut world.walls[k].normal_control {
                    *target = self.params.pressure * width;
                }
            }
        }
        Ok(())
    }

    /// Advance by up to `steps` steps (stops early when done).
    pub fn advance(&mut self, world: &mut World, steps: u64) -> Result<(), SimError> {
        for _ in 0..steps {
            if self.done {
                return Ok(());
            }
            if self.membrane.is_some() {
                self.membrane_step(world)?;
            } else {
                set_servo_targets(world, self.params.pressure);
                world.params.damping_frame = mean_deformation(world);
            }
            if self.ramp_time > 0.0 && !self.holding {
                self.set_platen_speed(world);
            }
            world.step()?;
            if self.holding {
                self.check_hold(world)?;
                continue;
            }
            let eps = self.axial_strain(world);
            if eps >= self.next_record - 1e-12 || eps >= self.params.max_axial_strain {
                self.record(world)?;
                if eps >= self.params.max_axial_strain {
                    self.done = true;
                }
            }
            let every = self.params.snapshot_strain;
            if every > 0.0 && (eps >= self.next_snapshot - 1e-12 || self.done) {
                self.snapshot_due = true;
                self.snapshot_strains.push(eps);
                self.next_snapshot = ((eps / every + 1e-9).floor() + 1.0) * every;
                return Ok(());
            }
        }
        Ok(())
    }

    /// While holding, every 100 steps: end the hold (and start shearing) at equilibrium or
    /// after `hold_max_time`.
    fn check_hold(&mut self, world: &mut World) -> Result<(), SimError> {
        let steps = world.step_index;
        if !steps.is_multiple_of(100) {
            return Ok(());
        }
        let f = &self.params.flexible;
        let (err, ubf, speed) = self.hold_state(world);
        let converged = err <= f.hold_stress_tolerance
            && ubf <= f.hold_unbalanced_ratio
            && speed <= f.hold_max_mean_speed;
        let elapsed = world.time - self.start_time;
        if !(converged || elapsed >= f.hold_max_time) {
            return Ok(());
        }
        let area = self.area(world);
        let h = platen_distance(world);
        if let Some(hold) = self.hold.as_mut() {
            hold.time = elapsed;
            hold.steps = steps - hold.steps; // held the first step's index until now
            hold.converged = converged;
            hold.area_end = area;
            hold.height_after = h;
            hold.platen_stress_error = err;
            hold.unbalanced_ratio = ubf;
        }
        self.start_shear(world)
    }

    /// The peak of σ1/σ3 (after the first record): (index, ratio); see [`shear::peak`].
    pub fn peak(&self) -> Option<(usize, f64)> {
        shear::peak(&self.records)
    }

    /// The peak of the running mean of σ1/σ3 over `window` of axial strain (after the first
    /// record): (index, mean ratio); see [`shear::smoothed_peak`]. A window of 0 gives the raw
    /// peak.
    pub fn smoothed_peak(&self, window: f64) -> Option<(usize, f64)> {
        shear::smoothed_peak(&self.records, window)
    }

    /// The statistics of the records so far (peaks, residual, contraction, servo error, wall
    /// imbalance, damping), with the smoothed peak over `window` of axial strain.
    pub fn statistics(&self, window: f64) -> ShearStatistics {
        ShearStatistics::of(
            &self.records,
            self.params.pressure,
            self.params.max_axial_strain,
            window,
        )
    }

    /// Peak friction angle φp = asin((R − 1)/(R + 1)) (rad).
    pub fn peak_friction_angle(&self) -> Option<f64> {
        self.peak().map(|(_, r)| friction_angle(r))
    }
}
