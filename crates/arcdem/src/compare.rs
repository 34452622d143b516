//! `arcdem compare`: several finished runs side by side, over the strain range they all reached.
//!
//! A peak taken over a longer record is never lower, so runs are compared only on the common
//! range ε1 ≤ ε_c (the smallest final axial strain, or `--max-strain`). For each run: the raw
//! peak of σ1/σ3, the peak of its running mean over the summary's smoothing window, and the mean
//! level over `--mean-from` ≤ ε1 ≤ ε_c, each also as φ = asin((R − 1)/(R + 1)). The first record
//! (taken after the first step of shearing) is left out, as in `summary.json`.
//!
//! Runs given a `--group` (e.g. the loading rate) are also summarised by group: the mean and
//! sample standard deviation of each φ, and each group's difference from the first group with
//! its standard error s_p √(1/n_g + 1/n_1), s_p the pooled within-group standard deviation
//! (replicas that differ only by chaos tell how far one run's φ scatters).

use crate::output::{csv_bytes, run_curve, write_atomic};
use crate::pipeline::SMOOTHING_WINDOW_STRAIN;
use anyhow::{bail, Result};
use arcdem_core::measure::curve::{mean_over, running_mean_peak};
use arcdem_core::measure::friction_angle;
use std::path::{Path, PathBuf};

/// Records this far past the end of the range still count: a run stops at the first step past
/// `test.max_axial_strain` (≈ 10⁻⁸ of strain per step), so two runs to 4 % end at 0.04000002 and
/// 0.04000006 and both reached 4 %.
const RANGE_TOLERANCE: f64 = 1e-6;

/// One run's numbers over the common range.
#[derive(Clone, Debug)]
pub struct RunStats {
    pub label: String,
    pub dir: PathBuf,
    pub group: String,
    /// The last axial strain this run reached.
    pub reached: f64,
    pub peak: (f64, f64),
    pub smoothed: (f64, f64),
    pub mean: f64,
    /// The whole curve for the figure: (ε1 %, σ1/σ3, εv %).
    pub curve: Vec<(f64, f64, f64)>,
}

fn deg(r: f64) -> f64 {
    friction_angle(r).to_degrees()
}

/// The three φ statistics of a run (deg): raw peak, smoothed peak, mean level.
fn phis(s: &RunStats) -> [f64; 3] {
    [deg(s.peak.1), deg(s.smoothed.1), deg(s.mean)]
}

const STAT_NAMES: [&str; 3] = [
    "peak_friction_angle_deg",
    "smoothed_peak_friction_angle_deg",
    "mean_friction_angle_deg",
];

/// A comparison: the common range and each run's numbers.
pub struct Comparison {
    pub max_strain: f64,
    pub mean_from: f64,
    pub runs: Vec<RunStats>,
}

/// Read the runs and compute their numbers. `labels` and `groups` are empty or one per folder.
pub fn compare(
    dirs: &[PathBuf],
    labels: &[String],
    groups: &[String],
    max_strain: Option<f64>,
    mean_from: f64,
) -> Result<Comparison> {
    for (flag, n) in [("--label", labels.len()), ("--group", groups.len())] {
        if n != 0 && n != dirs.len() {
            bail!("{flag} given {n} times for {} run folders", dirs.len());
        }
    }
    let mut curves = Vec::new();
    for dir in dirs {
        let (label, curve) = run_curve(dir)?;
        // (ε1, R) without the first record
        let pts: Vec<(f64, f64)> = curve.iter().skip(1).map(|p| (p.0 / 100.0, p.1)).collect();
        if pts.is_empty() {
            bail!(
                "{}: history.csv has no records after the first",
                dir.display()
            );
        }
        curves.push((label, pts, curve));
    }
    let (shortest, common) = curves
        .iter()
        .enumerate()
        .map(|(k, (_, p, _))| (k, p.last().map_or(0.0, |x| x.0)))
        .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
    let max_strain = match max_strain {
        Some(e) if !(e > 0.0) => bail!("--max-strain must be positive, got {e}"),
        Some(e) if e > common + RANGE_TOLERANCE => bail!(
            "--max-strain {e} lies beyond {}, which reached only ε1 = {common}",
            dirs[shortest].display()
        ),
        Some(e) => e,
        None => common,
    };
    if !(mean_from >= 0.0 && mean_from < max_strain) {
        bail!("--mean-from must lie in [0, {max_strain}) (the common range), got {mean_from}");
    }
    let mut runs = Vec::new();
    for (k, (label, pts, curve)) in curves.into_iter().enumerate() {
        let reached = pts.last().map_or(0.0, |x| x.0);
        let (strain, ratio): (Vec<f64>, Vec<f64>) = pts
            .into_iter()
            .filter(|p| p.0 <= max_strain + RANGE_TOLERANCE)
            .unzip();
        let at = |(i, r): (usize, f64)| (strain[i], r);
        let (Some(peak), Some(smoothed), Some(mean)) = (
            running_mean_peak(&strain, &ratio, 0.0).map(at),
            running_mean_peak(&strain, &ratio, SMOOTHING_WINDOW_STRAIN).map(at),
            mean_over(&strain, &ratio, mean_from, max_strain + RANGE_TOLERANCE),
        ) else {
            bail!(
                "{}: no records in {mean_from} ≤ ε1 ≤ {max_strain}",
                dirs[k].display()
            );
        };
        runs.push(RunStats {
            label: labels.get(k).cloned().unwrap_or(label),
            dir: dirs[k].clone(),
            group: groups.get(k).cloned().unwrap_or_default(),
            reached,
            peak,
            smoothed,
            mean,
            curve,
        });
    }
    Ok(Comparison {
        max_strain,
        mean_from,
        runs,
    })
}

impl Comparison {
    /// The end of the range if it cuts some run short (for the figure's dashed line).
    pub fn cut(&self) -> Option<f64> {
        self.runs
            .iter()
            .any(|r| r.reached > self.max_strain + RANGE_TOLERANCE)
            .then_some(self.max_strain)
    }
}

/// One group's summary: name, runs, and per statistic (mean, sd, difference from the first
/// group, its standard error); sd needs two runs, the standard error a pooled sd and a group
/// after the first.
pub struct GroupStats {
    pub name: String,
    pub runs: usize,
    pub stats: [(f64, Option<f64>, f64, Option<f64>); 3],
}

/// Groups in order of first appearance (runs without a group are left out).
pub fn groups(c: &Comparison) -> Vec<GroupStats> {
    let mut names: Vec<&str> = Vec::new();
    for r in &c.runs {
        if !r.group.is_empty() && !names.contains(&r.group.as_str()) {
            names.push(&r.group);
        }
    }
    let members: Vec<Vec<[f64; 3]>> = names
        .iter()
        .map(|g| c.runs.iter().filter(|r| r.group == *g).map(phis).collect())
        .collect();
    let mean = |v: &[[f64; 3]], s: usize| v.iter().map(|x| x[s]).sum::<f64>() / v.len() as f64;
    let ss = |v: &[[f64; 3]], s: usize| {
        let m = mean(v, s);
        v.iter().map(|x| (x[s] - m).powi(2)).sum::<f64>()
    };
    let dof: usize = members.iter().map(|v| v.len() - 1).sum();
    let pooled = |s: usize| {
        (dof > 0).then(|| (members.iter().map(|v| ss(v, s)).sum::<f64>() / dof as f64).sqrt())
    };
    names
        .iter()
        .zip(&members)
        .enumerate()
        .map(|(k, (name, v))| GroupStats {
            name: name.to_string(),
            runs: v.len(),
            stats: std::array::from_fn(|s| {
                let m = mean(v, s);
                let sd = (v.len() > 1).then(|| (ss(v, s) / (v.len() - 1) as f64).sqrt());
                let first = &members[0];
                let se = pooled(s)
                    .filter(|_| k > 0)
                    .map(|p| p * (1.0 / v.len() as f64 + 1.0 / first.len() as f64).sqrt());
                (m, sd, m - mean(first, s), se)
            }),
        })
        .collect()
}

fn opt(x: Option<f64>) -> String {
    x.map_or(String::new(), |v| format!("{v}"))
}

/// Write `<stem>.csv` (a row per run) and, with groups (from [`groups`]), `<stem>_groups.csv`
/// beside the figure; returns the paths written.
pub fn write_tables(c: &Comparison, g: &[GroupStats], figure: &Path) -> Result<Vec<PathBuf>> {
    let runs_csv = figure.with_extension("csv");
    let header = [
        "label",
        "run_dir",
        "group",
        "axial_strain_reached",
        "max_axial_strain",
        "peak_stress_ratio",
        "peak_friction_angle_deg",
        "axial_strain_at_peak",
        "smoothed_peak_stress_ratio",
        "smoothed_peak_friction_angle_deg",
        "axial_strain_at_smoothed_peak",
        "mean_stress_ratio",
        "mean_friction_angle_deg",
        "mean_from_strain",
    ];
    let rows: Vec<Vec<String>> = c
        .runs
        .iter()
        .map(|r| {
            let p = phis(r);
            vec![
                r.label.clone(),
                r.dir.display().to_string(),
                r.group.clone(),
                format!("{}", r.reached),
                format!("{}", c.max_strain),
                format!("{}", r.peak.1),
                format!("{}", p[0]),
                format!("{}", r.peak.0),
                format!("{}", r.smoothed.1),
                format!("{}", p[1]),
                format!("{}", r.smoothed.0),
                format!("{}", r.mean),
                format!("{}", p[2]),
                format!("{}", c.mean_from),
            ]
        })
        .collect();
    write_atomic(&runs_csv, &csv_bytes(&header, &rows)?)?;
    let mut written = vec![runs_csv];
    if !g.is_empty() {
        let stem = figure
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("compare");
        let path = figure.with_file_name(format!("{stem}_groups.csv"));
        let mut header = vec!["group".to_string(), "runs".to_string()];
        for s in STAT_NAMES {
            for part in ["mean", "sd", "diff", "diff_se"] {
                header.push(format!("{s}_{part}"));
            }
        }
        let rows: Vec<Vec<String>> = g
            .iter()
            .map(|x| {
                let mut row = vec![x.name.clone(), x.runs.to_string()];
                for (m, sd, d, se) in x.stats {
                    row.extend([format!("{m}"), opt(sd), format!("{d}"), opt(se)]);
                }
                row
            })
            .collect();
        let header: Vec<&str> = header.iter().map(|s| s.as_str()).collect();
        write_atomic(&path, &csv_bytes(&header, &rows)?)?;
        written.push(path);
    }
    Ok(written)
}

/// A plain-text table for the terminal.
pub fn table(c: &Comparison, groups: &[GroupStats]) -> String {
    let mut s = format!(
        "over ε1 ≤ {:.3} % (mean level from {:.3} %), φ in degrees:\n",
        100.0 * c.max_strain,
        100.0 * c.mean_from
    );
    for r in &c.runs {
        let p = phis(r);
        s += &format!(
            "  {}{}: peak {:.2} at {:.2} %, smoothed peak {:.2} at {:.2} %, mean {:.2}\n",
            r.label,
            if r.group.is_empty() {
                String::new()
            } else {
                format!(" [{}]", r.group)
            },
            p[0],
            100.0 * r.peak.0,
            p[1],
            100.0 * r.smoothed.0,
            p[2]
        );
    }
    for (k, g) in groups.iter().enumerate() {
        let plural = if g.runs == 1 { "" } else { "s" };
        s += &format!("  group {} ({} run{plural}):", g.name, g.runs);
        for (name, (m, sd, d, se)) in ["peak", "smoothed", "mean"].iter().zip(g.stats) {
            s += &format!(" {name} {m:.2}");
            if let Some(sd) = sd {
                s += &format!(" (sd {sd:.2})");
            }
            if k > 0 {
                s += &format!(", {d:+.2}");
                if let Some(se) = se {
                    s += &format!(" ± {se:.2}");
                }
            }
            s += ";";
        }
        s.pop();
        s += "\n";
    }
    s
}
