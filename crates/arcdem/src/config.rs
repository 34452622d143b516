//! The run configuration: versioned TOML, unknown keys rejected, validated before any physics.
//! Units at this edge are the user's: mm, kPa, degrees; everything is converted to SI inside.

use anyhow::{bail, Context, Result};
use arcdem_core::contact::law::LawSpec;
use arcdem_core::param::{fraction, non_negative, positive};
use arcdem_core::protocol::Boundary;
use serde::{Deserialize, Serialize};

/// The embedded default configuration: a small biaxial test that runs in minutes.
pub const DEFAULT_CONFIG: &str = include_str!("../configs/default.toml");
/// The paper's full size (Tong et al. 2013): 30 000-particle master pack, 240 × 120 mm.
pub const PAPER_CONFIG: &str = include_str!("../configs/paper.toml");

/// The named presets (`arcdem config NAME`, `arcdem run --preset NAME`).
pub fn preset(name: &str) -> Result<&'static str> {
    match name {
        "default" => Ok(DEFAULT_CONFIG),
        "paper" => Ok(PAPER_CONFIG),
        other => bail!("unknown preset '{other}' (known: default, paper)"),
    }
}

/// Keys that a config file may leave out (they have a default); `--set` may add them.
pub const OPTIONAL_KEYS: [&str; 9] = [
    "run.vtk_interval_strain",
    "pack.friction_deg",
    "pack.stiffening_time_s",
    "test.ramp_strain",
    "test.local_damping",
    "test.time_step_safety",
    "test.membrane_probe_ratio",
    "test.membrane_interval_steps",
    "test.membrane_hold_max_time_s",
];

/// Keys that say only where a test stops, how often it records and how often it checkpoints:
/// `arcdem resume DIR --set` may change them whatever stage the run stopped in, and the physics
/// of the resumed run is that of an uninterrupted one. (Which other keys a resume may change
/// depends on the stage: `pipeline::resumable`.)
pub const BOOKKEEPING_KEYS: [&str; 3] = [
    "test.max_axial_strain",
    "test.record_strain",
    "run.checkpoint_interval_s",
];

/// The dotted keys (`section.key`) whose values differ between two configs, sorted.
pub fn changed_keys(a: &Config, b: &Config) -> Result<Vec<String>> {
    fn flatten(
        prefix: &str,
        v: &toml::Value,
        out: &mut std::collections::BTreeMap<String, String>,
    ) {
        match v {
            toml::Value::Table(t) => {
                for (k, x) in t {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    flatten(&key, x, out);
                }
            }
            other => {
                out.insert(prefix.to_string(), other.to_string());
            }
        }
    }
    let (mut fa, mut fb) = (Default::default(), Default::default());
    flatten("", &toml::Value::try_from(a)?, &mut fa);
    flatten("", &toml::Value::try_from(b)?, &mut fb);
    let keys: std::collections::BTreeSet<&String> = fa
        .keys()
        .chain(fb.keys())
        .filter(|k| fa.get(*k) != fb.get(*k))
        .collect();
    Ok(keys.into_iter().cloned().collect())
}

/// Current config format version.
pub const VERSION: u32 = 1;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub version: u32,
    /// Seed of every random choice (mix order, positions, orientations).
    pub seed: u64,
    pub particles: ParticlesConfig,
    pub contact: ContactConfig,
    pub container: ContainerConfig,
    pub pack: PackConfig,
    pub specimen: SpecimenConfig,
    pub test: TestConfig,
    pub run: RunConfig,
    /// Masks measured inside the specimen while shearing (omitted: the four presets).
    #[serde(default)]
    pub masks: MasksConfig,
    /// Localisation pictures while shearing (omitted: at 15 %).
    #[serde(default)]
    pub localisation: LocalisationConfig,
}

/// `[localisation]`: the grid painted at the start of shearing and the particles' rotations,
/// drawn at these axial strains (docs/theory.md §5.4).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LocalisationConfig {
    /// Axial strains of the pictures (beyond test.max_axial_strain: at the end).
    #[serde(default = "default_localisation_strains")]
    pub strains: Vec<f64>,
    /// Grid cells across the specimen's height (square cells).
    #[serde(default = "default_grid_cells")]
    pub grid_cells: usize,
}

impl Default for LocalisationConfig {
    fn default() -> Self {
        LocalisationConfig {
            strains: default_localisation_strains(),
            grid_cells: default_grid_cells(),
        }
    }
}

fn default_localisation_strains() -> Vec<f64> {
    vec![0.15]
}
fn default_grid_cells() -> usize {
    24
}

/// `[masks]`: polygons attached to particles, measured at every record (docs/theory.md §5).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MasksConfig {
    /// Preset masks: `whole`, `up`, `mid`, `bottom` ([] = none).
    #[serde(default = "default_mask_presets")]
    pub presets: Vec<String>,
    /// Masks of your own: `[[masks.polygons]]` with `name` and `points_mm`.
    #[serde(default)]
    pub polygons: Vec<MaskPolygonConfig>,
    /// Fewest particles a mask may hold at set-up.
    #[serde(default = "default_mask_min_particles")]
    pub min_particles: usize,
    /// Vertices per side of a preset's rectangle.
    #[serde(default = "default_mask_vertices_per_side")]
    pub vertices_per_side: usize,
    /// Flexible boundary: the whole mask is redefined every this much axial strain (0 = never).
    #[serde(default = "default_mask_redefine_strain")]
    pub redefine_strain: f64,
    /// Pitch of the raster that measures a mask's void ratio (mm).
    #[serde(default = "default_mask_pitch_mm")]
    pub void_ratio_pitch_mm: f64,
}

/// One mask of the config: its name and vertices (mm, relative to the specimen's bottom-left
/// corner at the start of shearing).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaskPolygonConfig {
    pub name: String,
    pub points_mm: Vec<[f64; 2]>,
}

impl Default for MasksConfig {
    fn default() -> Self {
        MasksConfig {
            presets: default_mask_presets(),
            polygons: Vec::new(),
            min_particles: default_mask_min_particles(),
            vertices_per_side: default_mask_vertices_per_side(),
            redefine_strain: default_mask_redefine_strain(),
            void_ratio_pitch_mm: default_mask_pitch_mm(),
        }
    }
}

fn default_mask_presets() -> Vec<String> {
    ["whole", "up", "mid", "bottom"].map(String::from).to_vec()
}
fn default_mask_min_particles() -> usize {
    20
}
fn default_mask_vertices_per_side() -> usize {
    6
}
fn default_mask_redefine_strain() -> f64 {
    0.04
}
fn default_mask_pitch_mm() -> f64 {
    0.1
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticlesConfig {
    /// Number of particles of the master pack.
    pub count: usize,
    /// Major axes (full lengths) of the size classes (mm).
    pub major_axes_mm: Vec<f64>,
    /// Number ratio of the size classes.
    pub number_ratio: Vec<f64>,
    /// Minor/major axis ratio, 0 < r ≤ 1 (1:2 = 0.5; 1 = discs).
    pub aspect_ratio: f64,
    /// Density (kg/m³).
    pub density_kg_m3: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactConfig {
    /// The contact law and its parameters (`kind = "overlap_area" | "equivalent_depth" | "linear"`).
    pub law: LawSpec,
    /// Interparticle friction angle (degrees).
    pub friction_deg: f64,
    /// Particle–wall friction angle (degrees).
    pub wall_friction_deg: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContainerConfig {
    /// Inside width of the pluviation container (mm).
    pub width_mm: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PackConfig {
    /// Reuse this saved master pack (path to a pack.json) instead of pluviating; "" = make one.
    pub file: String,
    /// Drop height H_f (mm): particles land at √(2 g H_f).
    pub drop_height_mm: f64,
    /// Height of one curtain of falling particles (mm).
    pub curtain_height_mm: f64,
    /// Solid fraction of a curtain (the deposition intensity is ≈ this × √(2 g H_f)).
    pub curtain_solid_fraction: f64,
    /// Spread of the initial orientations (degrees; 180 = uniform).
    pub orientation_spread_deg: f64,
    /// Interparticle friction angle while pouring (degrees; omitted = `contact.friction_deg`):
    /// higher friction gives a looser deposit. The specimen is tested at `contact.friction_deg`.
    #[serde(default)]
    pub friction_deg: Option<f64>,
    /// Once settled, the contacts are stiffened to `[contact.law]` over this simulated time (s)
    /// and the pack settles again, so that a specimen trimmed from it starts with the forces the
    /// pack carries, not 1/`stiffness_scale` times them (0 = keep the pouring stiffness, which
    /// pre-stresses every specimen; omitted = 0.02 s).
    #[serde(default = "default_stiffening_time")]
    pub stiffening_time_s: f64,
    /// Contact stiffness during pluviation as a fraction of the test's (larger time step).
    pub stiffness_scale: f64,
    /// Viscous normal damping ratio ζ of the contacts during pluviation.
    pub damping_ratio: f64,
    /// Local damping α once all particles are in.
    pub settle_local_damping: f64,
    /// Settled when KE per particle < ratio × m̄ g d̄ …
    pub settle_kinetic_ratio: f64,
    /// … and the unbalanced-force ratio is below this.
    pub settle_unbalanced_ratio: f64,
    /// Simulated time limit of the pluviation (s).
    pub max_time_s: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpecimenConfig {
    /// Reuse this saved consolidated specimen (path to a specimen.json); "" = make one.
    pub file: String,
    /// Tilting angle δ (degrees, counter-clockwise): bedding plane vs the σ1 plane.
    pub tilt_angle_deg: f64,
    /// Trimmed width W0 (mm).
    pub width_mm: f64,
    /// Trimmed height H0 (mm).
    pub height_mm: f64,
    /// Keep the trimmed region this far from the container walls, floor and free surface (mm).
    pub margin_mm: f64,
    /// Target void ratio after consolidation.
    pub target_void_ratio: f64,
    /// Accepted deviation from the target void ratio.
    pub void_ratio_tolerance: f64,
    /// Lowest interparticle friction of the staged compaction (degrees); restored afterwards.
    pub compaction_friction_deg: f64,
    /// Equilibrium: every wall within this relative error of σ3 …
    pub stress_tolerance: f64,
    /// … the unbalanced-force ratio below this …
    pub unbalanced_ratio: f64,
    /// … and the mean particle speed below this (mm/s).
    pub max_mean_speed_mm_s: f64,
    /// Wall speed limit of the consolidation servo (mm/s).
    pub max_wall_speed_mm_s: f64,
    /// Simulated time limit of the consolidation (s).
    pub max_time_s: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TestConfig {
    /// `rigid_a` (laterals move up with the bottom platen), `rigid_b` (laterals free
    /// vertically) or `flexible` (no laterals: a membrane applies σ3 to the outermost particles).
    #[serde(deserialize_with = "boundary_from_name")]
    pub boundary: Boundary,
    /// Confining pressure σ3 (kPa), also the consolidation pressure.
    pub confining_pressure_kpa: f64,
    /// Stop shearing at this axial strain.
    pub max_axial_strain: f64,
    /// Target inertial number I = ε̇ d̄ / √(σ3/ρ) that sets the loading rate …
    pub inertial_number: f64,
    /// … unless this axial strain rate (1/s) is > 0.
    pub axial_strain_rate: f64,
    /// The platen speeds up smoothly from rest over this much axial strain (0 = no ramp; an
    /// abrupt start sends a compression wave of ≈ ρ c v through the specimen).
    #[serde(default)]
    pub ramp_strain: f64,
    /// Servo relaxation factor α of the lateral walls.
    pub servo_relaxation: f64,
    /// Record every this much axial strain.
    pub record_strain: f64,
    /// Local damping α while shearing (omitted: `run.local_damping`). Local damping opposes
    /// every particle's motion relative to the mean deformation with α |F|, F its unbalanced
    /// force: in a shear band that is a drag on the blocks' sliding, so a large α adds a
    /// rate-dependent overstress to the measured strength
    /// (docs/experiments/2026-12-14-shear-damping.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub local_damping: Option<f64>,
    /// Time-step safety β while shearing, Δt = β Δt_crit (omitted: `run.time_step_safety`,
    /// which the pack and the specimen stages use; docs/experiments/2026-12-20-time-step.md).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_step_safety: Option<f64>,
    /// Flexible boundary: the probe radius of the membrane's α-shape over the smallest grain's
    /// half-width (in (0, 1): a gap the smallest grain fits through lets the probe in).
    #[serde(default = "default_membrane_probe_ratio")]
    pub membrane_probe_ratio: f64,
    /// Flexible boundary: detect the membrane chain again every this many steps (and at once
    /// when a chain edge grows wider than the smallest grain).
    #[serde(default = "default_membrane_interval_steps")]
    pub membrane_interval_steps: u64,
    /// Flexible boundary: the hold under the membrane before shearing ends at the
    /// consolidation's equilibrium criteria (specimen.stress_tolerance on the platens,
    /// specimen.unbalanced_ratio, specimen.max_mean_speed_mm_s) or after this simulated time (s).
    #[serde(default = "default_membrane_hold_max_time_s")]
    pub membrane_hold_max_time_s: f64,
}

fn default_membrane_probe_ratio() -> f64 {
    0.8
}
fn default_membrane_interval_steps() -> u64 {
    500
}
fn default_membrane_hold_max_time_s() -> f64 {
    0.05
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Time step as a fraction β of the critical time step.
    pub time_step_safety: f64,
    /// Local damping α during consolidation, and during shearing unless `test.local_damping` is given.
    pub local_damping: f64,
    /// Write a checkpoint every this many seconds of wall time.
    pub checkpoint_interval_s: f64,
    /// ParaView snapshots (vtk/, *.pvd) every this much axial strain while shearing, and at
    /// its start and end; 0 = none.
    #[serde(default = "default_vtk_interval")]
    pub vtk_interval_strain: f64,
}

fn default_vtk_interval() -> f64 {
    0.01
}

impl Config {
    fn from_value(value: toml::Value, origin: &str) -> Result<Config> {
        // no quantity of a config may be NaN or infinite: refused here with its key, before a
        // check downstream compares it with something (an infinite width passes `w > 4 a`)
        if let Some((key, v)) = non_finite(&value, "") {
            bail!("{origin}: invalid value: {key} must be a finite number, got {v}");
        }
        // the law is an internally tagged enum, whose type errors do not say which field: every
        // field of [contact.law] but `kind` is a number
        if let Some(law) = value
            .get("contact")
            .and_then(|c| c.get("law"))
            .and_then(|l| l.as_table())
        {
            for (k, v) in law {
                if k != "kind" && !(v.is_float() || v.is_integer()) {
                    bail!(
                        "{origin}: invalid value for contact.law.{k}: expected a number, got {v}"
                    );
                }
            }
        }
        // the path of the value that failed (`test.confining_pressure_kpa`), for the message
        let cfg: Config = serde_path_to_error::deserialize(value).map_err(|e| {
            let key = e.path().to_string();
            let why = e.into_inner().message().to_string();
            if key.is_empty() || key == "." || why.contains(&key) {
                anyhow::anyhow!("{origin}: {why}")
            } else {
                anyhow::anyhow!("{origin}: invalid value for {key}: {why}")
            }
        })?;
        cfg.validate()
            .with_context(|| format!("{origin}: invalid value"))?;
        Ok(cfg)
    }

    /// Apply `--set section.key=value` overrides (value parsed as TOML, else as a string).
    pub fn with_overrides(text: &str, origin: &str, sets: &[String]) -> Result<Config> {
        let mut value: toml::Value =
            toml::from_str(text).with_context(|| format!("{origin}: not valid TOML"))?;
        for s in sets {
            let (key, raw) = s
                .split_once('=')
                .with_context(|| format!("--set {s}: expected KEY=VALUE"))?;
            let parsed: toml::Value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
                .ok()
                .and_then(|t| t.get("v").cloned())
                .unwrap_or_else(|| toml::Value::String(raw.to_string()));
            let mut cur = &mut value;
            let parts: Vec<&str> = key.split('.').collect();
            for (i, p) in parts.iter().enumerate() {
                let table = cur.as_table_mut().with_context(|| {
                    format!("--set {key}: '{}' is not a section", parts[..i].join("."))
                })?;
                if i + 1 == parts.len() {
                    if !table.contains_key(*p) && !OPTIONAL_KEYS.contains(&key) {
                        bail!("--set {key}: unknown key '{key}'");
                    }
                    table.insert(p.to_string(), parsed.clone());
                    break;
                }
                cur = table.get_mut(*p).with_context(|| {
                    format!("--set {key}: unknown section '{}'", parts[..=i].join("."))
                })?;
            }
        }
        Self::from_value(value, origin)
    }

    /// The time-step safety β of the shear: `test.time_step_safety`, else `run.time_step_safety`
    /// (the pack's and the specimen's).
    pub fn shear_time_step_safety(&self) -> f64 {
        self.test
            .time_step_safety
            .unwrap_or(self.run.time_step_safety)
    }

    pub fn validate(&self) -> Result<()> {
        if self.version != VERSION {
            bail!(
                "version: this arcdem reads config version {VERSION}, the file says {}",
                self.version
            );
        }
        let p = &self.particles;
        if p.count == 0 {
            bail!("particles.count must be at least 1");
        }
        if p.major_axes_mm.is_empty() || p.major_axes_mm.len() != p.number_ratio.len() {
            bail!("particles.major_axes_mm and particles.number_ratio must be non-empty and of equal length");
        }
        for (k, &a) in p.major_axes_mm.iter().enumerate() {
            if !(a.is_finite() && a > 0.0) {
                bail!("particles.major_axes_mm[{k}] must be > 0, got {a}");
            }
        }
        for (k, &r) in p.number_ratio.iter().enumerate() {
            if !(r.is_finite() && r >= 0.0) {
                bail!("particles.number_ratio[{k}] must be ≥ 0, got {r}");
            }
        }
        if p.number_ratio.iter().sum::<f64>() <= 0.0 {
            bail!("particles.number_ratio must not be all zero");
        }
        if !(p.aspect_ratio >= 0.05 && p.aspect_ratio <= 1.0) {
            bail!(
                "particles.aspect_ratio must lie in [0.05, 1] (minor/major), got {}",
                p.aspect_ratio
            );
        }
        positive("particles.density_kg_m3", p.density_kg_m3)?;
        self.contact
            .law
            .build()
            .map_err(|e| anyhow::anyhow!("contact.law: {e}"))?;
        for (k, v) in [
            ("contact.friction_deg", self.contact.friction_deg),
            ("contact.wall_friction_deg", self.contact.wall_friction_deg),
            (
                "specimen.compaction_friction_deg",
                self.specimen.compaction_friction_deg,
            ),
            (
                "pack.friction_deg",
                self.pack.friction_deg.unwrap_or(self.contact.friction_deg),
            ),
        ] {
            if !(0.0..90.0).contains(&v) {
                bail!("{k} must lie in [0, 90) degrees, got {v}");
            }
        }
        if let Some(avail) = available_memory() {
            let need = p.count as f64 * BYTES_PER_PARTICLE;
            if need > avail {
                bail!(
                    "particles.count = {} would need about {:.1} GB ({} KB a particle), more than the {:.1} GB this machine has available",
                    p.count,
                    need / 1e9,
                    BYTES_PER_PARTICLE / 1024.0,
                    avail / 1e9
                );
            }
        }
        let amax = p.major_axes_mm.iter().copied().fold(0.0, f64::max);
        let amin = p
            .major_axes_mm
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        if !(amax <= 1000.0 * amin && amax <= 1e4) {
            bail!(
                "particles.major_axes_mm must lie within a factor 1000 of each other and below 10 m, got {:?}",
                p.major_axes_mm
            );
        }
        if !(self.container.width_mm <= 1e4 * amax) {
            bail!(
                "container.width_mm must be at most 10⁴ major axes ({} mm): a container that wide holds more particles than a run can hold, got {}",
                1e4 * amax,
                self.container.width_mm
            );
        }
        if !(self.container.width_mm > 4.0 * amax) {
            bail!(
                "container.width_mm must exceed four major axes ({} mm), got {}",
                4.0 * amax,
                self.container.width_mm
            );
        }
        let k = &self.pack;
        non_negative("pack.drop_height_mm", k.drop_height_mm)?;
        if !(k.curtain_height_mm >= amax && k.curtain_height_mm <= 1e3 * amax) {
            bail!(
                "pack.curtain_height_mm must be at least the largest major axis ({amax} mm) and at most 1000 of them, got {}",
                k.curtain_height_mm
            );
        }
        if !(k.curtain_solid_fraction > 0.0 && k.curtain_solid_fraction <= 0.6) {
            bail!(
                "pack.curtain_solid_fraction must lie in (0, 0.6], got {}",
                k.curtain_solid_fraction
            );
        }
        if !(k.orientation_spread_deg >= 0.0 && k.orientation_spread_deg <= 180.0) {
            bail!(
                "pack.orientation_spread_deg must lie in [0, 180], got {}",
                k.orientation_spread_deg
            );
        }
        if !(k.stiffness_scale > 0.0 && k.stiffness_scale <= 1.0) {
            bail!(
                "pack.stiffness_scale must lie in (0, 1], got {}",
                k.stiffness_scale
            );
        }
        non_negative("pack.damping_ratio", k.damping_ratio)?;
        non_negative("pack.stiffening_time_s", k.stiffening_time_s)?;
        fraction("pack.settle_local_damping", k.settle_local_damping)?;
        positive("pack.settle_kinetic_ratio", k.settle_kinetic_ratio)?;
        positive("pack.settle_unbalanced_ratio", k.settle_unbalanced_ratio)?;
        positive("pack.max_time_s", k.max_time_s)?;
        let s = &self.specimen;
        if !(-180.0..=180.0).contains(&s.tilt_angle_deg) {
            bail!(
                "specimen.tilt_angle_deg must lie in [-180, 180], got {}",
                s.tilt_angle_deg
            );
        }
        for (name, v) in [
            ("specimen.width_mm", s.width_mm),
            ("specimen.height_mm", s.height_mm),
        ] {
            if !(v > 4.0 * amax) {
                bail!(
                    "{name} must exceed four major axes ({} mm), got {v}",
                    4.0 * amax
                );
            }
        }
        non_negative("specimen.margin_mm", s.margin_mm)?;
        positive("specimen.target_void_ratio", s.target_void_ratio)?;
        if !(s.target_void_ratio > 0.1) {
            bail!(
                "specimen.target_void_ratio {} is below what a packing of convex grains can reach (about 0.1 even for wide size ranges)",
                s.target_void_ratio
            );
        }
        positive("specimen.void_ratio_tolerance", s.void_ratio_tolerance)?;
        positive("specimen.stress_tolerance", s.stress_tolerance)?;
        positive("specimen.unbalanced_ratio", s.unbalanced_ratio)?;
        positive("specimen.max_mean_speed_mm_s", s.max_mean_speed_mm_s)?;
        positive("specimen.max_wall_speed_mm_s", s.max_wall_speed_mm_s)?;
        positive("specimen.max_time_s", s.max_time_s)?;
        let t = &self.test;
        positive("test.confining_pressure_kpa", t.confining_pressure_kpa)?;
        if !(t.max_axial_strain > 0.0 && t.max_axial_strain < 0.5) {
            bail!(
                "test.max_axial_strain must lie in (0, 0.5), got {}",
                t.max_axial_strain
            );
        }
        non_negative("test.axial_strain_rate", t.axial_strain_rate)?;
        if !(t.ramp_strain >= 0.0 && t.ramp_strain < t.max_axial_strain) {
            bail!(
                "test.ramp_strain must lie in [0, test.max_axial_strain), got {}",
                t.ramp_strain
            );
        }
        if t.axial_strain_rate == 0.0 {
            positive("test.inertial_number", t.inertial_number)?;
        }
        if !(t.servo_relaxation > 0.0 && t.servo_relaxation <= 1.0) {
            bail!(
                "test.servo_relaxation must lie in (0, 1], got {}",
                t.servo_relaxation
            );
        }
        if !(t.record_strain > 0.0 && t.record_strain < t.max_axial_strain) {
            bail!(
                "test.record_strain must lie in (0, test.max_axial_strain), got {}",
                t.record_strain
            );
        }
        if let Some(a) = t.local_damping {
            fraction("test.local_damping", a)?;
        }
        if let Some(b) = t.time_step_safety {
            if !(b > 0.0 && b <= 1.0) {
                bail!("test.time_step_safety must lie in (0, 1], got {b}");
            }
        }
        if !(t.membrane_probe_ratio > 0.0 && t.membrane_probe_ratio < 1.0) {
            bail!(
                "test.membrane_probe_ratio must lie in (0, 1) (the probe must pass a gap the smallest grain fits through), got {}",
                t.membrane_probe_ratio
            );
        }
        if t.membrane_interval_steps == 0 {
            bail!("test.membrane_interval_steps must be at least 1, got 0");
        }
        positive("test.membrane_hold_max_time_s", t.membrane_hold_max_time_s)?;
        let r = &self.run;
        if !(r.time_step_safety > 0.0 && r.time_step_safety <= 1.0) {
            bail!(
                "run.time_step_safety must lie in (0, 1], got {}",
                r.time_step_safety
            );
        }
        fraction("run.local_damping", r.local_damping)?;
        positive("run.checkpoint_interval_s", r.checkpoint_interval_s)?;
        if !(r.vtk_interval_strain == 0.0 || r.vtk_interval_strain >= 1e-4) {
            bail!(
                "run.vtk_interval_strain must be 0 (no snapshots) or at least 1e-4, got {}",
                r.vtk_interval_strain
            );
        }
        for (k, e) in self.localisation.strains.iter().enumerate() {
            if !(*e > 0.0 && *e < 0.5) {
                bail!("localisation.strains[{k}] must lie in (0, 0.5), got {e}");
            }
            let named = |x: f64| format!("{:.1}", 100.0 * x);
            if self.localisation.strains[..k]
                .iter()
                .any(|&o| named(o) == named(*e))
            {
                bail!("localisation.strains[{k}] = {e} names the same pictures as an earlier strain (they are named by ε1 in % to 0.1)");
            }
        }
        if !(2..=400).contains(&self.localisation.grid_cells) {
            bail!(
                "localisation.grid_cells must lie in [2, 400], got {}",
                self.localisation.grid_cells
            );
        }
        self.validate_masks()
    }

    fn validate_masks(&self) -> Result<()> {
        use arcdem_core::measure::mask::{crossing_edges, PRESETS};
        let m = &self.masks;
        let mut names: Vec<&str> = Vec::new();
        for p in &m.presets {
            if !PRESETS.contains(&p.as_str()) {
                bail!("masks.presets: unknown preset \"{p}\" (known: whole, up, mid, bottom)");
            }
            if names.contains(&p.as_str()) {
                bail!("masks.presets: \"{p}\" is listed twice");
            }
            names.push(p);
        }
        let (w, h) = (self.specimen.width_mm, self.specimen.height_mm);
        for (k, poly) in m.polygons.iter().enumerate() {
            let key = format!("masks.polygons[{k}] (\"{}\")", poly.name);
            if poly.name.is_empty() || names.contains(&poly.name.as_str()) {
                bail!(
                    "{key}: a mask needs a name of its own, not empty and not used by another mask"
                );
            }
            names.push(&poly.name);
            if poly.points_mm.len() < 3 {
                bail!(
                    "{key}: points_mm has {} points, a mask needs at least 3",
                    poly.points_mm.len()
                );
            }
            for (j, q) in poly.points_mm.iter().enumerate() {
                if !(q[0] > 0.0 && q[0] < w && q[1] > 0.0 && q[1] < h) {
                    bail!("{key}: point {j} ({}, {}) mm leaves the specimen (0, {w}) × (0, {h}) mm (points are relative to its bottom-left corner)", q[0], q[1]);
                }
            }
            let pts: Vec<arcdem_core::Vec2> = poly
                .points_mm
                .iter()
                .map(|q| arcdem_core::Vec2::new(q[0], q[1]))
                .collect();
            if let Some((a, b)) = crossing_edges(&pts) {
                bail!("{key}: the polygon is self-intersecting (edges {a} and {b} cross)");
            }
        }
        if m.min_particles < 3 {
            bail!(
                "masks.min_particles must be at least 3, got {}",
                m.min_particles
            );
        }
        if m.vertices_per_side == 0 {
            bail!("masks.vertices_per_side must be at least 1, got 0");
        }
        non_negative("masks.redefine_strain", m.redefine_strain)?;
        positive("masks.void_ratio_pitch_mm", m.void_ratio_pitch_mm)?;
        Ok(())
    }
}

fn default_stiffening_time() -> f64 {
    0.02
}

/// The first float of `value` (a table, walked in key order) that is NaN or infinite, with its
/// dotted key.
fn non_finite(value: &toml::Value, key: &str) -> Option<(String, f64)> {
    match value {
        toml::Value::Float(x) if !x.is_finite() => Some((key.to_string(), *x)),
        toml::Value::Table(t) => t.iter().find_map(|(k, v)| {
            let key = if key.is_empty() {
                k.clone()
            } else {
                format!("{key}.{k}")
            };
            non_finite(v, &key)
        }),
        toml::Value::Array(a) => a
            .iter()
            .enumerate()
            .find_map(|(i, v)| non_finite(v, &format!("{key}[{i}]"))),
        _ => None,
    }
}

/// Bytes a particle takes at the peak of a run (measured: 1.8 KB per particle for OVAL10K,
/// docs/performance.md), with a margin.
pub const BYTES_PER_PARTICLE: f64 = 4096.0;

/// The memory this machine has available (bytes), where it can be read (Linux).
fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// The lateral boundary from its config name, refused with a message naming the key.
fn boundary_from_name<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Boundary, D::Error> {
    use serde::de::Error;
    let name = String::deserialize(d)?;
    Boundary::parse(&name).ok_or_else(|| {
        D::Error::custom(format!(
            "invalid value: test.boundary must be \"rigid_a\", \"rigid_b\" or \"flexible\", got \"{name}\""
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn changed_keys_names_exactly_what_an_override_changed() {
        let base = Config::with_overrides(DEFAULT_CONFIG, "default", &[]).unwrap();
        let same = Config::with_overrides(DEFAULT_CONFIG, "default", &[]).unwrap();
        assert!(changed_keys(&base, &same).unwrap().is_empty());
        let sets = [
            "test.max_axial_strain=0.07".to_string(),
            "contact.law.tangential_ratio=0.4".to_string(),
        ];
        let other = Config::with_overrides(DEFAULT_CONFIG, "default", &sets).unwrap();
        assert_eq!(
            changed_keys(&base, &other).unwrap(),
            ["contact.law.tangential_ratio", "test.max_axial_strain"]
        );
        // an override that repeats the file's value changes nothing
        let v = base.test.max_axial_strain;
        let again = Config::with_overrides(
            DEFAULT_CONFIG,
            "default",
            &[format!("test.max_axial_strain={v}")],
        )
        .unwrap();
        assert!(changed_keys(&base, &again).unwrap().is_empty());
    }
}
