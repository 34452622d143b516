//! The run configuration: versioned TOML, unknown keys rejected, validated before any physics.
//! Units at this edge are the user's: mm, kPa, degrees; everything is converted to SI inside.

use anyhow::{bail, Context, Result};
use arcdem_core::contact::law::LawSpec;
use serde::{Deserialize, Serialize};

/// The embedded default configuration (the settling demo).
pub const DEFAULT_CONFIG: &str = include_str!("../configs/default.toml");

/// Current config format version.
pub const VERSION: u32 = 1;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    pub version: u32,
    /// Seed of every random choice (positions, orientations, sizes).
    pub seed: u64,
    pub particles: ParticlesConfig,
    pub contact: ContactConfig,
    pub container: ContainerConfig,
    pub run: RunConfig,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParticlesConfig {
    /// Number of particles.
    pub count: usize,
    /// Major axes (full lengths) of the size classes (mm).
    pub major_axes_mm: Vec<f64>,
    /// Number ratio of the size classes.
    pub number_ratio: Vec<f64>,
    /// Minor/major axis ratio, 0 < r < 1 (1:2 = 0.5).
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
    /// Inside width of the box (mm).
    pub width_mm: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunConfig {
    /// Time step as a fraction β of the critical time step.
    pub time_step_safety: f64,
    /// Local damping α once a particle touches something (free fall stays undamped).
    pub local_damping: f64,
    /// Simulated time limit (s).
    pub max_time_s: f64,
    /// Settled when kinetic energy per particle < this × m̄ g d̄ …
    pub settle_kinetic_ratio: f64,
    /// … and the unbalanced-force ratio is below this.
    pub settle_unbalanced_ratio: f64,
    /// Record every this many steps.
    pub record_every: u64,
}

impl Config {
    /// Parse TOML text (errors name the key and line).
    pub fn parse(text: &str, origin: &str) -> Result<Config> {
        let value: toml::Value =
            toml::from_str(text).with_context(|| format!("{origin}: not valid TOML"))?;
        Self::from_value(value, origin)
    }

    fn from_value(value: toml::Value, origin: &str) -> Result<Config> {
        let cfg: Config = value
            .try_into()
            .map_err(|e: toml::de::Error| anyhow::anyhow!("{origin}: {}", e.message()))?;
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
                    if !table.contains_key(*p) {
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
        if !(p.aspect_ratio > 0.0 && p.aspect_ratio <= 1.0) {
            bail!(
                "particles.aspect_ratio must lie in (0, 1] (minor/major), got {}",
                p.aspect_ratio
            );
        }
        if !(p.density_kg_m3.is_finite() && p.density_kg_m3 > 0.0) {
            bail!(
                "particles.density_kg_m3 must be > 0, got {}",
                p.density_kg_m3
            );
        }
        self.contact
            .law
            .build()
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        for (k, v) in [
            ("contact.friction_deg", self.contact.friction_deg),
            ("contact.wall_friction_deg", self.contact.wall_friction_deg),
        ] {
            if !(0.0..90.0).contains(&v) {
                bail!("{k} must lie in [0, 90) degrees, got {v}");
            }
        }
        let amax = p.major_axes_mm.iter().copied().fold(0.0, f64::max);
        if !(self.container.width_mm > 2.0 * amax) {
            bail!(
                "container.width_mm must exceed two major axes ({} mm), got {}",
                2.0 * amax,
                self.container.width_mm
            );
        }
        let r = &self.run;
        if !(r.time_step_safety > 0.0 && r.time_step_safety <= 1.0) {
            bail!(
                "run.time_step_safety must lie in (0, 1], got {}",
                r.time_step_safety
            );
        }
        if !(0.0..1.0).contains(&r.local_damping) {
            bail!(
                "run.local_damping must lie in [0, 1), got {}",
                r.local_damping
            );
        }
        if !(r.max_time_s > 0.0) {
            bail!("run.max_time_s must be > 0, got {}", r.max_time_s);
        }
        if r.record_every == 0 {
            bail!("run.record_every must be ≥ 1");
        }
        Ok(())
    }
}
