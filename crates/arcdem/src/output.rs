//! Atomic file output: write to a temporary sibling, then rename, so an interrupted run never
//! leaves a half-written file.
use anyhow::{Context, Result};
use std::path::Path;

pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    std::fs::write(&tmp, bytes).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))?;
    Ok(())
}

/// CSV rows into bytes (header first).
pub fn csv_bytes(header: &[&str], rows: &[Vec<String>]) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(header)?;
    for r in rows {
        w.write_record(r)?;
    }
    w.into_inner().map_err(|e| anyhow::anyhow!("{e}"))
}

/// The curve of a finished run folder for a comparison figure: a label made from its
/// `summary.json` (δ, boundary, strain rate, φp) and the (ε1 %, σ1/σ3, εv %) points of its
/// `history.csv`.
pub fn run_curve(dir: &Path) -> Result<crate::plots::Curve> {
    let summary_path = dir.join("summary.json");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(&summary_path)
            .with_context(|| format!("{} has no finished run (no summary.json)", dir.display()))?,
    )
    .with_context(|| format!("{}: not JSON", summary_path.display()))?;
    let num = |k: &str| summary[k].as_f64().unwrap_or(f64::NAN);
    let label = format!(
        "δ = {}°, {}, ε̇ = {:.3} 1/s: φp = {:.1}°",
        num("tilt_angle_deg"),
        summary["boundary"].as_str().unwrap_or("?"),
        num("axial_strain_rate_per_s"),
        num("peak_friction_angle_wall_deg")
    );
    let history = dir.join("history.csv");
    let mut rd = csv::Reader::from_path(&history)
        .with_context(|| format!("reading {}", history.display()))?;
    let head = rd.headers()?.clone();
    let col = |name: &str| {
        head.iter()
            .position(|h| h == name)
            .with_context(|| format!("{}: no column {name}", history.display()))
    };
    let (ce, cr, cv) = (
        col("axial_strain")?,
        col("stress_ratio_wall")?,
        col("volumetric_strain")?,
    );
    let mut pts = Vec::new();
    for (k, row) in rd.records().enumerate() {
        let row = row.with_context(|| format!("{}: row {}", history.display(), k + 2))?;
        let get = |c: usize| -> Result<f64> {
            row.get(c)
                .and_then(|v| v.parse().ok())
                .with_context(|| format!("{}: row {}: not a number", history.display(), k + 2))
        };
        pts.push((100.0 * get(ce)?, get(cr)?, 100.0 * get(cv)?));
    }
    Ok((label, pts))
}
