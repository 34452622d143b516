//! What a run writes: the stage reports (`pack_summary.json`, `specimen_summary.json`, the
//! typed [`Summary`] of `summary.json`), `history.csv`, and the pictures. File names, columns
//! and keys are a public interface (docs/outputs.md): keep them stable.

use crate::config::Config;
use crate::files::SavedWorld;
use crate::output::{csv_bytes, write_atomic};
use crate::plots::{self, Colouring};
use anyhow::Result;
use arcdem_core::contact::law::LawSpec;
use arcdem_core::measure::{friction_angle, ShearStatistics, BOTTOM, LEFT, RIGHT, TOP};
use arcdem_core::protocol::biaxial::QUASI_STATIC_INERTIAL_NUMBER;
use arcdem_core::protocol::{Biaxial, ParticleMix};
use arcdem_core::{Vec2, World};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The measures of a master pack (`pack.json` info, `pack_summary.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PackInfo {
    pub particles: usize,
    pub class_counts: Vec<usize>,
    pub container_width_mm: f64,
    pub free_surface_mm: f64,
    pub void_ratio: f64,
    pub coordination_number: f64,
    pub fabric_direction_deg: f64,
    pub fabric_magnitude: f64,
    pub settled: bool,
    pub simulated_time_s: f64,
    pub time_step_s: f64,
    pub steps: u64,
    /// Contact geometries that failed while pouring (0 in a healthy run).
    #[serde(default)]
    pub geometry_failures: u64,
    pub wall_time_s: f64,
    pub seed: u64,
}

/// The measures of a consolidated specimen (`specimen.json` info, `specimen_summary.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SpecimenInfo {
    pub particles: usize,
    pub class_counts: Vec<usize>,
    pub tilt_angle_deg: f64,
    pub confining_pressure_kpa: f64,
    pub width_mm: f64,
    pub height_mm: f64,
    pub void_ratio: f64,
    pub target_void_ratio: f64,
    pub void_ratio_within_tolerance: bool,
    /// Why the void ratio missed the target, and what to change ("" when within tolerance).
    #[serde(default)]
    pub void_ratio_note: String,
    pub compaction_void_ratio: Option<f64>,
    pub compaction_time_s: Option<f64>,
    pub coordination_number: f64,
    pub fabric_direction_deg: f64,
    pub fabric_magnitude: f64,
    pub contact_fabric_anisotropy: f64,
    pub contact_fabric_direction_deg: f64,
    pub wall_stress_kpa: [f64; 4],
    pub max_wall_stress_error: f64,
    pub unbalanced_force_ratio: f64,
    pub mean_speed_mm_s: f64,
    pub converged: bool,
    pub consolidation_time_s: f64,
    pub time_step_s: f64,
    /// Contact geometries that failed while consolidating (0 in a healthy run).
    #[serde(default)]
    pub geometry_failures: u64,
    pub wall_time_s: f64,
    pub seed: u64,
}

/// Width (axial strain) of the running mean behind the smoothed peak in summary.json.
pub const SMOOTHING_WINDOW_STRAIN: f64 = 0.005;

/// `summary.json`: the result of a biaxial test (units in the names; strains as fractions,
/// compression positive). The statistics come from [`ShearStatistics`]. Written with its keys
/// in alphabetical order (as a JSON map).
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub peak_stress_ratio_wall: f64,
    pub peak_friction_angle_wall_deg: f64,
    pub axial_strain_at_peak_wall: Option<f64>,
    pub peak_stress_ratio_wall_smoothed: f64,
    pub peak_friction_angle_wall_smoothed_deg: f64,
    pub axial_strain_at_smoothed_peak_wall: Option<f64>,
    /// The smoothed peak with σ1 from one platen alone (its normal stress over σ3): the
    /// top's and the bottom's differ by the laterals' vertical friction on the specimen
    /// (under Rigid A the laterals rise with the bottom platen and their friction pushes the
    /// specimen up, so the top platen carries the bottom's load plus that drag);
    /// `peak_stress_ratio_wall_smoothed` uses their mean, as the paper defines σ1 (§2.3).
    pub peak_stress_ratio_top_smoothed: f64,
    pub peak_friction_angle_top_smoothed_deg: f64,
    pub peak_stress_ratio_bottom_smoothed: f64,
    pub peak_friction_angle_bottom_smoothed_deg: f64,
    pub smoothing_window_strain: f64,
    pub mean_damping_power_ratio: f64,
    pub residual_stress_ratio_wall: f64,
    pub max_contraction_volumetric_strain: f64,
    pub final_volumetric_strain: Option<f64>,
    pub initial_void_ratio: f64,
    pub final_void_ratio: Option<f64>,
    pub particles: usize,
    pub boundary: String,
    /// The specimen's own δ: a loaded specimen.file keeps the δ it was cut at, whatever
    /// specimen.tilt_angle_deg says.
    pub tilt_angle_deg: f64,
    pub confining_pressure_kpa: f64,
    pub initial_fabric_direction_deg: f64,
    pub initial_fabric_magnitude: f64,
    pub initial_width_mm: f64,
    pub initial_height_mm: f64,
    pub axial_strain_rate_per_s: f64,
    pub platen_speed_mm_s: f64,
    pub max_inertial_number: f64,
    pub quasi_static: bool,
    pub quasi_static_note: String,
    pub max_sigma3_servo_error: f64,
    pub max_vertical_wall_imbalance: f64,
    pub mean_vertical_wall_imbalance: f64,
    pub max_axial_strain: f64,
    pub records: usize,
    /// The world's step count at the end: the steps of the saved specimen the run started
    /// from (its pour and consolidation), the membrane's hold, and the shear.
    pub steps: u64,
    /// The steps of the shear alone (after the membrane's hold); null only when the shear has
    /// no record yet.
    pub shear_steps: Option<u64>,
    pub time_step_s: f64,
    /// Contact geometries that failed in the specimen (consolidation and shearing).
    pub geometry_failures: u64,
    /// Area A0 and averaged width A0/H0 at the start of shearing (inside the walls, or inside
    /// the membrane's polygon after the hold).
    pub initial_area_mm2: f64,
    pub initial_mean_width_mm: f64,
    /// Flexible boundary only (null otherwise): particles that left the specimen through the
    /// membrane (0 in a sound test), chain detections (of which triggered by a stretched
    /// edge), particles found beyond the chain at a detection, and the hold before shearing.
    pub escaped_particles: Option<usize>,
    pub membrane_detections: Option<u64>,
    pub membrane_stretched_detections: Option<u64>,
    pub membrane_crossings: Option<u64>,
    /// Loose grains the membrane presses back at the end (outside its chain, within reach).
    pub membrane_loose_particles: Option<usize>,
    /// The longest chain edge at any record, and the width that triggers a new detection
    /// (the smallest grain's): the chain's continuity.
    pub membrane_max_edge_mm: Option<f64>,
    pub membrane_max_gap_mm: Option<f64>,
    /// The whole mask's raw and smoothed peak σ1/σ3 and φ (null without a whole mask).
    pub peak_stress_ratio_mask: Option<f64>,
    pub peak_friction_angle_mask_deg: Option<f64>,
    pub peak_stress_ratio_mask_smoothed: Option<f64>,
    pub peak_friction_angle_mask_smoothed_deg: Option<f64>,
    /// Every mask's summary, by name.
    pub masks: std::collections::BTreeMap<String, MaskSummary>,
    /// Between up, mid and bottom, over the records past ε1 = 0.5 %: the mean of
    /// (max − min)/mean of q = σ1 − σ3, and the mean of q_mid / ½(q_up + q_bottom).
    pub mask_nonuniformity: Option<f64>,
    pub mask_mid_over_ends: Option<f64>,
    /// The same two on the stress ratio σ1/σ3, the quantity of the paper's Figures 15–16:
    /// the mean of (max − min)/mean of σ1/σ3, and of R_mid / ½(R_up + R_bottom).
    pub mask_nonuniformity_ratio: Option<f64>,
    pub mask_mid_over_ends_ratio: Option<f64>,
    /// What went wrong with a mask (a rattling vertex, a polygon that crossed itself).
    pub mask_warnings: Vec<String>,
    /// The shear band estimated from the particles' rotations at the end (null: none found).
    pub shear_band: Option<ShearBandSummary>,
    /// At the end: (A − A_s/(1 − n))/(A_s/(1 − n)), the solid fraction 1 − n inside the
    /// polygon rasterised at a quarter of the smallest half-width (0 when the polygon
    /// envelops every particle).
    pub membrane_envelope_error: Option<f64>,
    pub membrane_hold_time_s: Option<f64>,
    pub membrane_hold_steps: Option<u64>,
    pub membrane_hold_converged: Option<bool>,
    pub membrane_hold_platen_stress_error: Option<f64>,
    /// Void ratio inside the walls before the hold, and inside the membrane at its start and
    /// end.
    pub membrane_hold_void_ratio_walls: Option<f64>,
    pub membrane_hold_void_ratio_start: Option<f64>,
    pub membrane_hold_void_ratio_end: Option<f64>,
    pub membrane_hold_height_change_mm: Option<f64>,
    pub wall_time_s: f64,
    pub seed: u64,
}

impl Summary {
    /// The summary of the finished shear `b` of the specimen `spec`.
    pub fn of(c: &Config, spec: &SpecimenInfo, b: &Biaxial, world: &World, wall: f64) -> Summary {
        let s: ShearStatistics = b.statistics(SMOOTHING_WINDOW_STRAIN);
        let (k, r) = s.peak.unwrap_or((0, f64::NAN));
        let (ks, rs) = s.smoothed_peak.unwrap_or((0, f64::NAN));
        let rec = &b.records;
        let last = rec.last();
        // the smoothed peak of one platen's stress over σ3 (records after the first)
        let tail = rec.get(1..).unwrap_or(&[]);
        let tail_strain: Vec<f64> = tail.iter().map(|x| x.axial_strain).collect();
        let platen_peak = |w: usize| {
            let ratio: Vec<f64> = tail.iter().map(|x| x.wall_stress[w] / x.sigma3).collect();
            arcdem_core::measure::curve::running_mean_peak(
                &tail_strain,
                &ratio,
                SMOOTHING_WINDOW_STRAIN,
            )
            .map_or(f64::NAN, |p| p.1)
        };
        let (top, bottom) = (platen_peak(1), platen_peak(0));
        let max_i = s.max_inertial_number;
        let quasi = max_i < QUASI_STATIC_INERTIAL_NUMBER;
        let hold = b.hold.as_ref();
        let ms = mask_stats(b);
        let whole = ms.per_mask.get("whole");
        Summary {
            peak_stress_ratio_mask: whole.map(|w| w.peak_stress_ratio),
            peak_friction_angle_mask_deg: whole.map(|w| w.peak_friction_angle_deg),
            peak_stress_ratio_mask_smoothed: whole.map(|w| w.peak_stress_ratio_smoothed),
            peak_friction_angle_mask_smoothed_deg: whole
                .map(|w| w.peak_friction_angle_smoothed_deg),
            mask_nonuniformity: ms.nonuniformity,
            mask_mid_over_ends: ms.mid_over_ends,
            mask_nonuniformity_ratio: ms.nonuniformity_ratio,
            mask_mid_over_ends_ratio: ms.mid_over_ends_ratio,
            mask_warnings: ms.warnings.clone(),
            shear_band: {
                let p = &world.particles;
                let rot: Vec<f64> = (0..p.len())
                    .map(|i| p.angle[i] - b.angle0.get(i).copied().unwrap_or(p.angle[i]))
                    .collect();
                // the boundary layer left out is the one at the start of shearing (the pos0
                // of a run resumed from an older checkpoint may be missing: then now's)
                let pos0 = if b.pos0.len() == p.len() {
                    &b.pos0
                } else {
                    &p.pos
                };
                arcdem_core::measure::fields::shear_band(&p.pos, pos0, &rot, b.params.mean_size)
                    .map(ShearBandSummary::from)
            },
            peak_stress_ratio_wall: r,
            peak_friction_angle_wall_deg: friction_angle(r).to_degrees(),
            axial_strain_at_peak_wall: rec.get(k).map(|x| x.axial_strain),
            peak_stress_ratio_wall_smoothed: rs,
            peak_friction_angle_wall_smoothed_deg: friction_angle(rs).to_degrees(),
            axial_strain_at_smoothed_peak_wall: rec.get(ks).map(|x| x.axial_strain),
            peak_stress_ratio_top_smoothed: top,
            peak_friction_angle_top_smoothed_deg: friction_angle(top).to_degrees(),
            peak_stress_ratio_bottom_smoothed: bottom,
            peak_friction_angle_bottom_smoothed_deg: friction_angle(bottom).to_degrees(),
            smoothing_window_strain: SMOOTHING_WINDOW_STRAIN,
            mean_damping_power_ratio: s.mean_damping_power_ratio,
            residual_stress_ratio_wall: s.residual_stress_ratio,
            max_contraction_volumetric_strain: s.max_contraction_volumetric_strain,
            final_volumetric_strain: last.map(|x| x.volumetric_strain),
            initial_void_ratio: spec.void_ratio,
            final_void_ratio: last.map(|x| x.void_ratio),
            particles: world.particles.len(),
            boundary: b.params.boundary.name().to_string(),
            tilt_angle_deg: spec.tilt_angle_deg,
            confining_pressure_kpa: c.test.confining_pressure_kpa,
            initial_fabric_direction_deg: spec.fabric_direction_deg,
            initial_fabric_magnitude: spec.fabric_magnitude,
            initial_width_mm: spec.width_mm,
            initial_height_mm: spec.height_mm,
            axial_strain_rate_per_s: b.params.strain_rate,
            platen_speed_mm_s: b.platen_speed * 1e3,
            max_inertial_number: max_i,
            quasi_static: quasi,
            quasi_static_note: if quasi {
                format!("the inertial number stayed below {QUASI_STATIC_INERTIAL_NUMBER} (max {max_i:.2e})")
            } else {
                format!("NOT quasi-static: the inertial number reached {max_i:.2e} > {QUASI_STATIC_INERTIAL_NUMBER}; lower test.inertial_number")
            },
            max_sigma3_servo_error: s.max_sigma3_servo_error,
            max_vertical_wall_imbalance: s.max_vertical_wall_imbalance,
            mean_vertical_wall_imbalance: s.mean_vertical_wall_imbalance,
            max_axial_strain: b.params.max_axial_strain,
            records: rec.len(),
            steps: world.step_index,
            // (a checkpoint written before `start_step` was kept: the first record is taken
            // at the shear's first step)
            shear_steps: b
                .start_step
                .or_else(|| b.records.first().map(|r| r.step.saturating_sub(1)))
                .map(|k| world.step_index - k),
            time_step_s: world.params.dt,
            geometry_failures: world.geometry_failures(),
            initial_area_mm2: b.area0 * 1e6,
            initial_mean_width_mm: b.area0 / b.h0 * 1e3,
            escaped_particles: b.membrane.as_ref().map(|m| m.escaped_now(world).len()),
            membrane_detections: b.membrane.as_ref().map(|m| m.detections),
            membrane_stretched_detections: b.membrane.as_ref().map(|m| m.stretched_detections),
            membrane_crossings: b.membrane.as_ref().map(|m| m.crossings),
            membrane_loose_particles: b.membrane.as_ref().map(|m| m.loose.len()),
            membrane_max_edge_mm: b.membrane.as_ref().map(|_| b.max_chain_edge * 1e3),
            membrane_max_gap_mm: b.membrane.as_ref().map(|m| m.params.max_gap * 1e3),
            membrane_envelope_error: b.membrane.as_ref().map(|m| {
                let smallest = world
                    .shapes
                    .iter()
                    .map(|s| s.min_half_width())
                    .fold(f64::INFINITY, f64::min);
                m.envelope_error(world, 0.25 * smallest)
            }),
            membrane_hold_time_s: hold.map(|h| h.time),
            membrane_hold_steps: hold.map(|h| h.steps),
            membrane_hold_converged: hold.map(|h| h.converged),
            membrane_hold_platen_stress_error: hold.map(|h| h.platen_stress_error),
            membrane_hold_void_ratio_walls: hold.map(|h| h.area_before / b.solid_area - 1.0),
            membrane_hold_void_ratio_start: hold.map(|h| h.area_start / b.solid_area - 1.0),
            membrane_hold_void_ratio_end: hold.map(|h| h.area_end / b.solid_area - 1.0),
            membrane_hold_height_change_mm: hold.map(|h| (h.height_after - h.height_before) * 1e3),
            masks: ms.per_mask,
            wall_time_s: wall,
            seed: c.seed,
        }
    }

    /// The JSON text of `summary.json` (keys sorted, two-space indent).
    pub fn to_json(&self) -> Result<String> {
        Ok(serde_json::to_string_pretty(&serde_json::to_value(self)?)?)
    }
}

/// masks.csv: one row per record and mask; units in the column names.
pub const MASK_COLUMNS: [&str; 29] = [
    "step",
    "axial_strain",
    "mask",
    "sigma_xx_kpa",
    "sigma_yy_kpa",
    "sigma_xy_kpa",
    "sigma1_kpa",
    "sigma3_kpa",
    "principal_angle_deg",
    "stress_ratio",
    "friction_angle_deg",
    "sigma_xx_centroid_kpa",
    "sigma_yy_centroid_kpa",
    "sigma_xy_centroid_kpa",
    "strain_xx",
    "strain_yy",
    "strain_xy",
    "volumetric_strain",
    "void_ratio",
    "particles",
    "coordination_number",
    "fabric_direction_deg",
    "fabric_magnitude",
    "contact_fabric_direction_deg",
    "contact_fabric_anisotropy",
    "area_mm2",
    "rattling_vertices",
    "valid",
    "redefinitions",
];

/// Write `masks.csv` of the shear `b` so far (nothing when it has no masks).
pub fn write_masks(path: &Path, b: &Biaxial) -> Result<()> {
    if b.masks.is_empty() {
        return Ok(());
    }
    let mut rows: Vec<Vec<String>> = Vec::new();
    for rec in &b.mask_records {
        for (m, s) in b.masks.iter().zip(&rec.measures) {
            let k = |v: f64| format!("{:.4}", v * 1e-3);
            let e = |v: f64| format!("{:.6e}", v);
            rows.push(vec![
                rec.step.to_string(),
                e(rec.axial_strain),
                m.name.clone(),
                k(s.stress[0][0]),
                k(s.stress[1][1]),
                k(s.stress[0][1]),
                k(s.principal[0]),
                k(s.principal[1]),
                format!("{:.3}", s.principal[2].to_degrees()),
                format!("{:.5}", s.stress_ratio),
                format!("{:.4}", s.friction_angle.to_degrees()),
                k(s.stress_centroid[0][0]),
                k(s.stress_centroid[1][1]),
                k(s.stress_centroid[0][1]),
                e(s.strain[0][0]),
                e(s.strain[1][1]),
                e(s.strain[0][1]),
                e(s.volumetric_strain),
                format!("{:.5}", s.void_ratio),
                s.particles.to_string(),
                format!("{:.4}", s.coordination_number),
                format!("{:.3}", s.orientation.direction.to_degrees()),
                format!("{:.5}", s.orientation.magnitude),
                format!("{:.3}", s.contacts.direction.to_degrees()),
                format!("{:.5}", s.contacts.magnitude),
                format!("{:.5}", s.area * 1e6),
                s.rattling_vertices.to_string(),
                s.valid.to_string(),
                s.redefinitions.to_string(),
            ]);
        }
    }
    write_atomic(path, &csv_bytes(&MASK_COLUMNS, &rows)?)
}

/// The estimated shear band in `summary.json` (docs/theory.md §5.4).
#[derive(Clone, Debug, Serialize)]
pub struct ShearBandSummary {
    pub angle_deg: f64,
    pub thickness_mm: f64,
    pub contrast: f64,
    pub kind: String,
    pub second_angle_deg: Option<f64>,
    pub other_slope_contrast: f64,
    pub other_slope_angle_deg: Option<f64>,
}

impl From<arcdem_core::measure::fields::ShearBand> for ShearBandSummary {
    fn from(s: arcdem_core::measure::fields::ShearBand) -> Self {
        ShearBandSummary {
            angle_deg: s.angle_deg,
            thickness_mm: s.thickness * 1e3,
            contrast: s.contrast,
            kind: s.kind,
            second_angle_deg: s.second_angle_deg,
            other_slope_contrast: s.other_slope_contrast,
            other_slope_angle_deg: s.other_slope_angle_deg,
        }
    }
}

/// `arcdem band`: the shear band of a rotation field saved as `rotation_E.csv` (or any CSV
/// with the columns `x_mm`, `y_mm` and `rotation_deg`), for grains of mean size `mean_size_mm`
/// (default: from the `config.toml` beside the file, as in a run folder). None: no band
/// stands out.
pub fn band_of_file(file: &Path, mean_size_mm: Option<f64>) -> Result<Option<ShearBandSummary>> {
    use anyhow::{anyhow, bail, Context};
    let size = match mean_size_mm {
        Some(d) if d > 0.0 && d.is_finite() => d * 1e-3,
        Some(d) => bail!("--mean-size-mm must be a positive size in mm, got {d}"),
        None => {
            let cfg_path = file
                .parent()
                .unwrap_or_else(|| Path::new("."))
                .join("config.toml");
            if !cfg_path.exists() {
                bail!(
                    "no config.toml beside {} to take the grains' mean size from: give --mean-size-mm",
                    file.display()
                );
            }
            let text = std::fs::read_to_string(&cfg_path)
                .with_context(|| format!("reading {}", cfg_path.display()))?;
            let origin = cfg_path.display().to_string();
            let cfg = Config::with_overrides(&text, &origin, &[])?;
            crate::si::mix(&cfg)
                .mean_size()
                .map_err(|e| anyhow!("{origin}: {e}"))?
        }
    };
    let text =
        std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    if text.trim().is_empty() {
        bail!(
            "{} is empty: a rotation field needs a header and a row per particle",
            file.display()
        );
    }
    let mut rd = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_reader(text.as_bytes());
    let head = rd
        .headers()
        .with_context(|| format!("{}: reading the header", file.display()))?
        .clone();
    let col = |name: &str| {
        head.iter().position(|h| h == name).ok_or_else(|| {
            anyhow!(
                "{}: no column {name} (the header has {}; a rotation field needs x_mm, y_mm and rotation_deg)",
                file.display(),
                head.iter().collect::<Vec<_>>().join(", ")
            )
        })
    };
    let (cx, cy, cr) = (col("x_mm")?, col("y_mm")?, col("rotation_deg")?);
    // the centroids at the start of shearing, when the file has them (rotation_E.csv does):
    // the boundary layer left out is the one at the start
    let start = match (col("x0_mm"), col("y0_mm")) {
        (Ok(a), Ok(b)) => Some((a, b)),
        _ => None,
    };
    let (mut pos, mut pos0, mut rot) = (Vec::new(), Vec::new(), Vec::new());
    for (k, r) in rd.records().enumerate() {
        let line = k + 2;
        let r = r.with_context(|| format!("{}: line {line}", file.display()))?;
        let num = |c: usize| -> Result<f64> {
            let cell = r.get(c).unwrap_or("");
            let v: f64 = cell.parse().map_err(|_| {
                anyhow!(
                    "{}: line {line}, column {}: {cell:?} is not a number",
                    file.display(),
                    &head[c]
                )
            })?;
            if !v.is_finite() {
                bail!(
                    "{}: line {line}, column {}: {cell} is not finite",
                    file.display(),
                    &head[c]
                );
            }
            Ok(v)
        };
        let now = Vec2::new(num(cx)? * 1e-3, num(cy)? * 1e-3);
        pos.push(now);
        pos0.push(match start {
            Some((a, b)) => Vec2::new(num(a)? * 1e-3, num(b)? * 1e-3),
            None => now,
        });
        rot.push(num(cr)?.to_radians());
    }
    if pos.len() < 10 {
        bail!(
            "{}: {} particles, too few for a band (at least 10)",
            file.display(),
            pos.len()
        );
    }
    Ok(
        arcdem_core::measure::fields::shear_band(&pos, &pos0, &rot, size)
            .map(ShearBandSummary::from),
    )
}

/// The summary of one mask in `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct MaskSummary {
    pub peak_stress_ratio: f64,
    pub peak_friction_angle_deg: f64,
    pub axial_strain_at_peak: Option<f64>,
    pub peak_stress_ratio_smoothed: f64,
    pub peak_friction_angle_smoothed_deg: f64,
    pub initial_particles: usize,
    pub initial_void_ratio: f64,
    pub final_void_ratio: f64,
    pub final_volumetric_strain: f64,
    pub redefinitions: u32,
    pub max_rattling_vertices: usize,
    pub always_valid: bool,
}

/// The masks' part of summary.json: per mask, the whole mask's peak, the non-uniformity
/// between up, mid and bottom (docs/outputs.md), and what went wrong.
struct MaskStats {
    per_mask: std::collections::BTreeMap<String, MaskSummary>,
    nonuniformity: Option<f64>,
    mid_over_ends: Option<f64>,
    nonuniformity_ratio: Option<f64>,
    mid_over_ends_ratio: Option<f64>,
    warnings: Vec<String>,
}

fn mask_stats(b: &Biaxial) -> MaskStats {
    use arcdem_core::measure::curve::running_mean_peak;
    let recs = &b.mask_records;
    let mut per_mask = std::collections::BTreeMap::new();
    let mut warnings = b.mask_notes.clone();
    let strain: Vec<f64> = recs.iter().map(|r| r.axial_strain).collect();
    for (k, m) in b.masks.iter().enumerate() {
        let ratio: Vec<f64> = recs.iter().map(|r| r.measures[k].stress_ratio).collect();
        // the peak after the first record (the start of shearing), as by wall
        let peak =
            ratio
                .iter()
                .enumerate()
                .skip(1)
                .fold(None, |best: Option<(usize, f64)>, (i, &r)| match best {
                    Some((_, b)) if b >= r => best,
                    _ => Some((i, r)),
                });
        // the running mean over the finite ratios after the first record
        let (es, rs): (Vec<f64>, Vec<f64>) = strain
            .iter()
            .zip(&ratio)
            .skip(1)
            .filter(|(_, r)| r.is_finite())
            .map(|(&e, &r)| (e, r))
            .unzip();
        let smooth = running_mean_peak(&es, &rs, SMOOTHING_WINDOW_STRAIN);
        let (pk, pr) = peak.unwrap_or((0, f64::NAN));
        let sr = smooth.map(|s| s.1).unwrap_or(f64::NAN);
        let first = recs.first().map(|r| &r.measures[k]);
        let last = recs.last().map(|r| &r.measures[k]);
        let rattling = recs
            .iter()
            .map(|r| r.measures[k].rattling_vertices)
            .max()
            .unwrap_or(0);
        let valid = recs.iter().all(|r| r.measures[k].valid);
        if rattling > 0 {
            warnings.push(format!(
                "mask {}: up to {rattling} vertex particles had fewer than two contacts at a record (the vertex rattles; its strain is less trustworthy)",
                m.name
            ));
        }
        if let Some(r) = recs.iter().find(|r| !r.measures[k].valid) {
            warnings.push(format!(
                "mask {}: its polygon crossed itself at ε1 = {:.2} % (its numbers from there on are not trustworthy)",
                m.name,
                100.0 * r.axial_strain
            ));
        }
        per_mask.insert(
            m.name.clone(),
            MaskSummary {
                peak_stress_ratio: pr,
                peak_friction_angle_deg: friction_angle(pr).to_degrees(),
                axial_strain_at_peak: recs.get(pk).map(|r| r.axial_strain),
                peak_stress_ratio_smoothed: sr,
                peak_friction_angle_smoothed_deg: friction_angle(sr).to_degrees(),
                initial_particles: first.map_or(0, |s| s.particles),
                initial_void_ratio: first.map_or(f64::NAN, |s| s.void_ratio),
                final_void_ratio: last.map_or(f64::NAN, |s| s.void_ratio),
                final_volumetric_strain: last.map_or(f64::NAN, |s| s.volumetric_strain),
                redefinitions: m.redefinitions,
                max_rattling_vertices: rattling,
                always_valid: valid,
            },
        );
    }
    // q = σ1 − σ3 and σ1/σ3 in up, mid and bottom over the records past 0.5 % of axial strain
    // (the ratio where the three are finite)
    let idx = |n: &str| b.masks.iter().position(|m| m.name == n);
    let (mut nonuni, mut mid_ends) = (None, None);
    let (mut nonuni_r, mut mid_ends_r) = (None, None);
    if let (Some(u), Some(mi), Some(bo)) = (idx("up"), idx("mid"), idx("bottom")) {
        let late = || recs.iter().filter(|r| r.axial_strain >= 0.005);
        let q = |r: &arcdem_core::measure::mask::MaskRecord, k: usize| {
            r.measures[k].principal[0] - r.measures[k].principal[1]
        };
        let ratio =
            |r: &arcdem_core::measure::mask::MaskRecord, k: usize| r.measures[k].stress_ratio;
        (nonuni, mid_ends) =
            spread_and_mid_over_ends(late().map(|r| [q(r, u), q(r, mi), q(r, bo)]));
        (nonuni_r, mid_ends_r) = spread_and_mid_over_ends(
            late()
                .map(|r| [ratio(r, u), ratio(r, mi), ratio(r, bo)])
                .filter(|v| v.iter().all(|x| x.is_finite())),
        );
    }
    MaskStats {
        per_mask,
        nonuniformity: nonuni,
        mid_over_ends: mid_ends,
        nonuniformity_ratio: nonuni_r,
        mid_over_ends_ratio: mid_ends_r,
        warnings,
    }
}

/// Over (up, mid, bottom) triples of one quantity: the mean of (max − min)/mean and the mean of
/// mid / ½(up + bottom); None for no triple.
fn spread_and_mid_over_ends(triples: impl Iterator<Item = [f64; 3]>) -> (Option<f64>, Option<f64>) {
    let (mut a, mut c, mut n) = (0.0, 0.0, 0usize);
    for [u, m, b] in triples {
        let mean = (u + m + b) / 3.0;
        a += (u.max(m).max(b) - u.min(m).min(b)) / mean;
        c += m / (0.5 * (u + b));
        n += 1;
    }
    if n > 0 {
        (Some(a / n as f64), Some(c / n as f64))
    } else {
        (None, None)
    }
}

/// history.csv: one row per record; units in the column names.
pub const HISTORY_COLUMNS: [&str; 24] = [
    "step",
    "time_s",
    "axial_strain",
    "volumetric_strain",
    "sigma1_wall_kpa",
    "sigma3_wall_kpa",
    "stress_ratio_wall",
    "void_ratio",
    "coordination_number",
    "inertial_number",
    "unbalanced_force_ratio",
    "width_mm",
    "height_mm",
    "sigma_bottom_kpa",
    "sigma_top_kpa",
    "sigma_left_kpa",
    "sigma_right_kpa",
    "shear_bottom_n_per_m",
    "shear_top_n_per_m",
    "shear_left_n_per_m",
    "shear_right_n_per_m",
    "damping_power_ratio",
    "area_mm2",
    "mean_width_mm",
];

/// Write `history.csv` of the shear `b` so far.
pub fn write_history(path: &Path, b: &Biaxial) -> Result<()> {
    let rows: Vec<Vec<String>> = b
        .records
        .iter()
        .map(|r| {
            vec![
                r.step.to_string(),
                format!("{:.6e}", r.time),
                format!("{:.6e}", r.axial_strain),
                format!("{:.6e}", r.volumetric_strain),
                format!("{:.4}", r.sigma1 * 1e-3),
                format!("{:.4}", r.sigma3 * 1e-3),
                format!("{:.5}", r.stress_ratio),
                format!("{:.5}", r.void_ratio),
                format!("{:.4}", r.coordination_number),
                format!("{:.4e}", r.inertial_number),
                format!("{:.4e}", r.unbalanced_ratio),
                format!("{:.5}", r.width * 1e3),
                format!("{:.5}", r.height * 1e3),
                format!("{:.4}", r.wall_stress[0] * 1e-3),
                format!("{:.4}", r.wall_stress[1] * 1e-3),
                format!("{:.4}", r.wall_stress[2] * 1e-3),
                format!("{:.4}", r.wall_stress[3] * 1e-3),
                format!("{:.4e}", r.wall_shear[0]),
                format!("{:.4e}", r.wall_shear[1]),
                format!("{:.4e}", r.wall_shear[2]),
                format!("{:.4e}", r.wall_shear[3]),
                format!("{:.4e}", r.damping_power_ratio),
                format!("{:.5}", r.area * 1e6),
                format!("{:.5}", r.area / r.height * 1e3),
            ]
        })
        .collect();
    write_atomic(path, &csv_bytes(&HISTORY_COLUMNS, &rows)?)
}

/// The one way a finished stage is written: the world with its report (`NAME.json`, format
/// `arcdem-NAME`) and the report alone (`NAME_summary.json`).
pub fn save_stage<I: Serialize + serde::de::DeserializeOwned + Clone>(
    out: &Path,
    name: &str,
    world: &World,
    mix: &ParticleMix,
    law: &LawSpec,
    info: &I,
) -> Result<()> {
    SavedWorld::capture(&format!("arcdem-{name}"), world, mix, law, info.clone())
        .save(&out.join(format!("{name}.json")))?;
    write_atomic(
        &out.join(format!("{name}_summary.json")),
        serde_json::to_string_pretty(info)?.as_bytes(),
    )
}

/// `pack.png` and `pack_rose.png`.
/// `width` is the container's (m).
pub fn pack_pictures(out: &Path, world: &World, width: f64, info: &PackInfo) -> Result<()> {
    let top = (0..world.particles.len())
        .map(|i| world.particles.pos[i].y + world.bounding_radius(i))
        .fold(0.0, f64::max);
    plots::draw_world(
        world,
        [0.0, 0.0, width, top],
        Colouring::Size,
        &format!(
            "master pack: {} particles, Δ = {:.3}, θ̄ = {:.1}°",
            info.particles, info.fabric_magnitude, info.fabric_direction_deg
        ),
        &out.join("pack.png"),
        &[],
    )?;
    plots::rose(
        &world.particles.angle,
        12,
        &format!(
            "master pack long axes: Δ = {:.3}, θ̄ = {:.1}°",
            info.fabric_magnitude, info.fabric_direction_deg
        ),
        &out.join("pack_rose.png"),
    )
}

/// `specimen.png`, `specimen_sizes.png` and `specimen_rose.png`.
pub fn specimen_pictures(out: &Path, world: &World, info: &SpecimenInfo) -> Result<()> {
    let bounds = wall_box(world);
    plots::draw_world(
        world,
        bounds,
        Colouring::Orientation,
        &format!(
            "specimen δ = {}°: {} particles, e = {:.3}, Δ = {:.3}, θ̄ = {:.1}° (colour = long-axis angle)",
            info.tilt_angle_deg, info.particles, info.void_ratio, info.fabric_magnitude, info.fabric_direction_deg
        ),
        &out.join("specimen.png"),
        &[],
    )?;
    plots::draw_world(
        world,
        bounds,
        Colouring::Size,
        &format!("specimen δ = {}°: size classes", info.tilt_angle_deg),
        &out.join("specimen_sizes.png"),
        &[],
    )?;
    plots::rose(
        &world.particles.angle,
        12,
        &format!(
            "specimen δ = {}°: long axes, Δ = {:.3}, θ̄ = {:.1}°",
            info.tilt_angle_deg, info.fabric_magnitude, info.fabric_direction_deg
        ),
        &out.join("specimen_rose.png"),
    )
}

/// `curves.png` (σ1/σ3 and εv against ε1) and `final.png` (the specimen after shearing).
pub fn shear_pictures(
    out: &Path,
    world: &World,
    b: &Biaxial,
    spec: &SpecimenInfo,
    summary: &Summary,
) -> Result<()> {
    let pts: Vec<(f64, f64, f64)> = b
        .records
        .iter()
        .map(|r| {
            (
                100.0 * r.axial_strain,
                r.stress_ratio,
                100.0 * r.volumetric_strain,
            )
        })
        .collect();
    plots::curves(
        &[(
            format!("δ = {}°, {}", spec.tilt_angle_deg, summary.boundary),
            pts.clone(),
        )],
        &format!(
            "biaxial test, σ3 = {} kPa, e0 = {:.3}, φp = {:.1}°",
            summary.confining_pressure_kpa, spec.void_ratio, summary.peak_friction_angle_wall_deg
        ),
        None,
        &out.join("curves.png"),
    )?;
    if !b.masks.is_empty() {
        let mut series = vec![(format!("by wall ({})", summary.boundary), pts)];
        for (k, m) in b.masks.iter().enumerate() {
            series.push((
                format!("mask {}", m.name),
                b.mask_records
                    .iter()
                    .map(|r| {
                        (
                            100.0 * r.axial_strain,
                            r.measures[k].stress_ratio,
                            100.0 * r.measures[k].volumetric_strain,
                        )
                    })
                    .collect(),
            ));
        }
        plots::curves(
            &series,
            &format!(
                "by wall and by mask, δ = {}°, σ3 = {} kPa",
                spec.tilt_angle_deg, summary.confining_pressure_kpa
            ),
            None,
            &out.join("masks.png"),
        )?;
    }
    let (bounds, overlay, what) = match &b.membrane {
        None => (wall_box(world), Vec::new(), String::new()),
        Some(m) => {
            // the particles' extent, the platens, the membrane now (red) and at the start of
            // shearing (grey)
            let p = &world.particles;
            let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
            for i in 0..p.len() {
                x0 = x0.min(p.pos[i].x - world.bounding_radius(i));
                x1 = x1.max(p.pos[i].x + world.bounding_radius(i));
            }
            let (yb, yt) = (world.walls[BOTTOM].point.y, world.walls[TOP].point.y);
            let pad = 0.02 * (x1 - x0);
            let platen = |y: f64| plots::Overlay {
                points: vec![Vec2::new(x0 - pad, y), Vec2::new(x1 + pad, y)],
                colour: (0, 0, 0),
                width: 3.0,
            };
            let mut o = vec![platen(yb), platen(yt)];
            if !b.outline0.is_empty() {
                let mut start = b.outline0.clone();
                start.push(start[0]);
                o.push(plots::Overlay {
                    points: start,
                    colour: (120, 120, 120),
                    width: 1.5,
                });
            }
            for side in m.sides(world) {
                o.push(plots::Overlay {
                    points: side,
                    colour: (220, 0, 0),
                    width: 2.0,
                });
            }
            let (a, _) = m.area_centroid(world);
            (
                [x0 - pad, yb, x1 + pad, yt],
                o,
                format!(
                    ", membrane in red (grey: at the start of shearing), w̄ = {:.2} mm",
                    a / (yt - yb) * 1e3
                ),
            )
        }
    };
    plots::draw_world(
        world,
        bounds,
        Colouring::Orientation,
        &format!(
            "after shearing to ε1 = {:.1} %{what}",
            100.0 * b.axial_strain(world)
        ),
        &out.join("final.png"),
        &overlay,
    )
}

/// The box [x0, y0, x1, y1] (m) enclosed by a specimen's four walls, for pictures.
fn wall_box(world: &World) -> [f64; 4] {
    let w = &world.walls;
    [
        w[LEFT].point.x,
        w[BOTTOM].point.y,
        w[RIGHT].point.x,
        w[TOP].point.y,
    ]
}

/// Why a consolidated specimen's void ratio `e` missed `target` ± `tol`, and what to change.
pub fn void_ratio_note(e: f64, target: f64, tol: f64, compaction: Option<f64>) -> String {
    if (e - target).abs() <= tol {
        String::new()
    } else if e < target {
        format!(
            "the consolidated specimen's void ratio {e:.4} is below the target {target} − {tol}{}: the trimmed specimen was denser than the target under σ3 already at the full friction, and consolidation can only compact. Pluviate a looser master pack (a higher pack.friction_deg, a larger pack.curtain_solid_fraction, a smaller pack.drop_height_mm) or change specimen.target_void_ratio",
            compaction.map(|c| format!(" (friction restored at {c:.4})")).unwrap_or_default()
        )
    } else {
        format!(
            "the consolidated specimen's void ratio {e:.4} is above the target {target} + {tol}: lower specimen.compaction_friction_deg"
        )
    }
}

/// The columns of `rotation_E.csv`: particle id, centroid now and at the start of shearing
/// (mm, the frame of the snapshots), rotation since then (degrees, counter-clockwise positive).
pub const ROTATION_CSV_HEADER: &[&str] = &["id", "x_mm", "y_mm", "x0_mm", "y0_mm", "rotation_deg"];

/// `grid_E.png` and `rotation_E.png` at axial strain E (%): the grid painted at the start of
/// shearing carried by the particles, and each particle's rotation since then (blue
/// clockwise, red counter-clockwise), like the paper's Figures 12 and 13; `rotation_E.csv`
/// holds the field itself (a row per particle: its centroid now and at the start of shearing,
/// its rotation).
pub fn localisation_pictures(
    out: &Path,
    world: &World,
    b: &Biaxial,
    cells: usize,
    requested: f64,
) -> Result<()> {
    use arcdem_core::measure::fields::PaintedGrid;
    if b.pos0.len() != world.particles.len() {
        return Ok(());
    }
    let eps = 100.0 * b.axial_strain(world);
    let p = &world.particles;
    let bounds = |pts: &[Vec2]| {
        let mut r = [f64::MAX, f64::MAX, f64::MIN, f64::MIN];
        for q in pts {
            r = [r[0].min(q.x), r[1].min(q.y), r[2].max(q.x), r[3].max(q.y)];
        }
        r
    };
    let grid = PaintedGrid::paint(&b.pos0, bounds(&b.pos0), cells);
    let overlay: Vec<plots::Overlay> = grid
        .lines(&p.pos)
        .into_iter()
        .map(|points| plots::Overlay {
            points,
            colour: (0, 0, 0),
            width: 1.5,
        })
        .collect();
    let reach = world.largest_bounding_radius();
    let [x0, y0, x1, y1] = bounds(&p.pos);
    let view = [x0 - reach, y0 - reach, x1 + reach, y1 + reach];
    // named by the requested strain (the title says where it was drawn)
    let name = format!("{:.1}", 100.0 * requested);
    plots::draw_world(
        world,
        view,
        Colouring::Size,
        &format!("grid painted at the start of shearing, at ε1 = {eps:.1} %"),
        &out.join(format!("grid_{name}.png")),
        &overlay,
    )?;
    let rot: Vec<f64> = (0..p.len())
        .map(|i| (p.angle[i] - b.angle0[i]).to_degrees())
        .collect();
    let rows: Vec<Vec<String>> = (0..p.len())
        .map(|i| {
            vec![
                i.to_string(),
                format!("{:.6}", p.pos[i].x * 1e3),
                format!("{:.6}", p.pos[i].y * 1e3),
                format!("{:.6}", b.pos0[i].x * 1e3),
                format!("{:.6}", b.pos0[i].y * 1e3),
                format!("{:.6}", rot[i]),
            ]
        })
        .collect();
    write_atomic(
        &out.join(format!("rotation_{name}.csv")),
        &csv_bytes(ROTATION_CSV_HEADER, &rows)?,
    )?;
    let mut mags: Vec<f64> = rot.iter().map(|r| r.abs()).collect();
    mags.sort_by(f64::total_cmp);
    let limit = mags[(0.95 * (mags.len() - 1) as f64) as usize].max(1e-6);
    plots::draw_world(
        world,
        view,
        Colouring::Diverging {
            values: rot,
            limit,
        },
        &format!(
            "rotation since the start of shearing at ε1 = {eps:.1} %: blue −{limit:.0}° (clockwise) … white 0 … red +{limit:.0}°"
        ),
        &out.join(format!("rotation_{name}.png")),
        &[],
    )
}
