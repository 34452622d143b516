//! The CLI end to end, through the binary and its files only: the shrunk pipeline's outputs, a
//! stopped run resumed bit for bit, the refused resumes, `compare`; bad input failing early with
//! a message naming the key; the presets and the benchmark's JSON.
//!
//! The pipeline scenarios share one run of the shrunk pipeline (the [`OnceLock`] fixtures
//! below): a master pack, a run from it, a run from its specimen stopped before the end, and two
//! copies of the stopped folder, one resumed as it was and one extended. Each scenario copies
//! what it changes, so the scenarios can run in any order and in parallel.
//!
//! Why one file of ~1 000 lines: the fixtures are process-wide (`OnceLock`), and every
//! integration-test file is its own process, so splitting the scenarios into files would run
//! the shrunk pipeline once per file (about 20 s each on 2 cores).
mod common;

use common::*;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The folder of this test process's pipeline runs.
fn root() -> &'static Path {
    static ROOT: OnceLock<PathBuf> = OnceLock::new();
    ROOT.get_or_init(|| scratch("cli"))
}

/// `arcdem pack` on the shrunk config.
fn pack() -> &'static Path {
    static PACK: OnceLock<PathBuf> = OnceLock::new();
    PACK.get_or_init(|| {
        let dir = root().join("pack");
        run_ok(&tiny(&["pack", "--quiet"]), &dir);
        dir
    })
}

/// The uninterrupted run from the saved pack, what the other runs are measured against.
struct Full {
    dir: PathBuf,
    summary: Value,
    history: String,
    steps: u64,
}

fn full() -> &'static Full {
    static FULL: OnceLock<Full> = OnceLock::new();
    FULL.get_or_init(|| {
        let dir = root().join("full");
        let pack_file = format!("pack.file=\"{}\"", pack().join("pack.json").display());
        run_ok(&tiny(&["run", "--quiet", "--set", &pack_file]), &dir);
        let summary = json(dir.join("summary.json"));
        let history = std::fs::read_to_string(dir.join("history.csv")).unwrap();
        let steps = summary["steps"].as_u64().unwrap();
        Full {
            dir,
            summary,
            history,
            steps,
        }
    })
}

/// The step the stopped run stops at: in the middle of shearing.
fn stop_step() -> u64 {
    full().steps - 3000
}

/// `specimen.file="…"`: a gzipped copy of the full run's specimen.
fn specimen_gz() -> &'static str {
    static GZ: OnceLock<String> = OnceLock::new();
    GZ.get_or_init(|| {
        let gz = root().join("specimen.json.gz");
        let bytes = std::fs::read(full().dir.join("specimen.json")).unwrap();
        let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        std::io::Write::write_all(&mut enc, &bytes).unwrap();
        std::fs::write(&gz, enc.finish().unwrap()).unwrap();
        format!("specimen.file=\"{}\"", gz.display())
    })
}

/// The full run's test from the gzipped specimen, stopped at [`stop_step`] with a checkpoint.
/// Never changed: the scenarios resume copies of it.
fn stopped() -> &'static Path {
    static STOPPED: OnceLock<PathBuf> = OnceLock::new();
    STOPPED.get_or_init(|| {
        let dir = root().join("stopped");
        let stop = stop_step().to_string();
        let args = tiny(&[
            "run",
            "--quiet",
            "--set",
            specimen_gz(),
            "--stop-at-step",
            &stop,
        ]);
        run_stopped(&args, &dir);
        dir
    })
}

/// A copy of the stopped folder, resumed without changes.
fn resumed() -> &'static Path {
    static RESUMED: OnceLock<PathBuf> = OnceLock::new();
    RESUMED.get_or_init(|| {
        let dir = root().join("resumed");
        copy_files(stopped(), &dir);
        let out = arcdem()
            .arg("resume")
            .arg("--quiet")
            .arg(&dir)
            .output()
            .unwrap();
        assert_ok(&out);
        dir
    })
}

/// A copy of the stopped folder, resumed (without --quiet) to test.max_axial_strain = 0.03; its
/// stderr.
fn extended() -> &'static (PathBuf, String) {
    static EXTENDED: OnceLock<(PathBuf, String)> = OnceLock::new();
    EXTENDED.get_or_init(|| {
        let dir = root().join("extended");
        copy_files(stopped(), &dir);
        let out = arcdem()
            .args(["resume", "--set", "test.max_axial_strain=0.03"])
            .arg(&dir)
            .output()
            .unwrap();
        assert_ok(&out);
        (dir, String::from_utf8_lossy(&out.stderr).into_owned())
    })
}

/// Every file of a folder and its bytes.
fn snapshot(dir: &Path) -> Vec<(std::ffi::OsString, Vec<u8>)> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (e.file_name(), std::fs::read(e.path()).unwrap())
        })
        .collect();
    files.sort();
    files
}

/// `arcdem resume --quiet [--set S]... DIR` on a copy of `folder` (as `name` under the root) is
/// refused with a message holding every one of `needles`, and leaves the copy as it was, byte for
/// byte (config.toml included). The copy's config.toml. (Tightened: the refusals on the stopped
/// run were tried one after the other on one folder, and only config.toml was compared, for the
/// first by a substring; now each on a fresh copy, and every file of it.)
fn assert_resume_refused(
    folder: &Path,
    name: &str,
    sets: &[&str],
    what: &str,
    needles: &[&str],
) -> String {
    let dir = root().join(name);
    copy_files(folder, &dir);
    let before = snapshot(&dir);
    let mut cmd = arcdem();
    cmd.args(["resume", "--quiet"]);
    for s in sets {
        cmd.args(["--set", s]);
    }
    let out = cmd.arg(&dir).output().unwrap();
    let err = refused(&out, what);
    for n in needles {
        assert!(err.contains(n), "{what}: no {n:?} in {err}");
    }
    assert!(
        snapshot(&dir) == before,
        "{what}: a refused resume must leave the folder as it was"
    );
    std::fs::read_to_string(dir.join("config.toml")).unwrap()
}

/// The history.csv columns, in order (docs/outputs.md). (Tightened: eight of them were looked
/// for in the header.)
const HISTORY_COLUMNS: &str = "step,time_s,axial_strain,volumetric_strain,sigma1_wall_kpa,\
sigma3_wall_kpa,stress_ratio_wall,void_ratio,coordination_number,inertial_number,\
unbalanced_force_ratio,width_mm,height_mm,sigma_bottom_kpa,sigma_top_kpa,sigma_left_kpa,\
sigma_right_kpa,shear_bottom_n_per_m,shear_top_n_per_m,shear_left_n_per_m,shear_right_n_per_m,\
damping_power_ratio,area_mm2,mean_width_mm";

/// The masks.csv columns, in order (docs/outputs.md).
const MASK_COLUMNS: &str = "step,axial_strain,mask,sigma_xx_kpa,sigma_yy_kpa,sigma_xy_kpa,\
sigma1_kpa,sigma3_kpa,principal_angle_deg,stress_ratio,friction_angle_deg,sigma_xx_centroid_kpa,\
sigma_yy_centroid_kpa,sigma_xy_centroid_kpa,strain_xx,strain_yy,strain_xy,volumetric_strain,\
void_ratio,particles,coordination_number,fabric_direction_deg,fabric_magnitude,\
contact_fabric_direction_deg,contact_fabric_anisotropy,area_mm2,rattling_vertices,valid,\
redefinitions";

#[test]
fn pack_writes_its_files_and_a_settled_pack() {
    let dir = pack();
    for f in ["config.toml", "job.json", "pack.json", "pack_summary.json"] {
        assert!(dir.join(f).is_file(), "pack: missing {f}");
    }
    // tightened: the pictures were only checked to exist
    for f in ["pack.png", "pack_rose.png"] {
        assert_png(&dir.join(f));
    }
    let p = json(dir.join("pack_summary.json"));
    // tightened: the keys were not checked
    assert_keys(
        &p,
        &[
            "particles",
            "class_counts",
            "container_width_mm",
            "free_surface_mm",
            "void_ratio",
            "coordination_number",
            "fabric_direction_deg",
            "fabric_magnitude",
            "settled",
            "simulated_time_s",
            "time_step_s",
            "steps",
            "geometry_failures",
            "wall_time_s",
            "seed",
        ],
        "pack_summary.json",
    );
    assert_eq!(p["particles"], 300);
    assert_eq!(p["settled"], true);
    assert_eq!(p["container_width_mm"], 25.0);
    // the classes add up to the pack
    let counts: u64 = p["class_counts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_u64().unwrap())
        .sum();
    assert_eq!(counts, 300);
    assert_eq!(json(dir.join("job.json"))["goal"], "pack");
    assert!(!dir.join("checkpoint.json").exists());
}

#[test]
fn run_writes_every_output_with_its_columns_and_keys() {
    let Full {
        dir,
        summary: s,
        history,
        ..
    } = full();
    for f in [
        "config.toml",
        "job.json",
        "specimen.json",
        "specimen_summary.json",
        "history.csv",
        "summary.json",
        "masks.csv",
        "particles.pvd",
        "contacts.pvd",
        "boundary.pvd",
        "vtk/particles_0000.vtu",
        "vtk/contacts_0000.vtu",
        "vtk/boundary_0000.vtu",
    ] {
        assert!(dir.join(f).is_file(), "run: missing {f}");
    }
    // masks.csv: its columns, a row per record and mask (the four presets)
    let masks = std::fs::read_to_string(dir.join("masks.csv")).unwrap();
    let mut ml = masks.lines();
    assert_eq!(ml.next().unwrap(), MASK_COLUMNS, "masks.csv header");
    assert_eq!(
        ml.count() as u64,
        4 * s["records"].as_u64().unwrap(),
        "a masks.csv row per record and mask"
    );
    // the non-uniformity keys recomputed from masks.csv (docs/outputs.md): on q = σ1 − σ3
    // and on σ1/σ3, over the records past ε1 = 0.5 %
    {
        let col = |name: &str| MASK_COLUMNS.split(',').position(|c| c == name).unwrap();
        let (cs, ce, cm, c1, c3, cr) = (
            col("step"),
            col("axial_strain"),
            col("mask"),
            col("sigma1_kpa"),
            col("sigma3_kpa"),
            col("stress_ratio"),
        );
        let mut at: std::collections::BTreeMap<String, [Option<(f64, f64)>; 3]> =
            Default::default();
        for line in masks.lines().skip(1) {
            let v: Vec<&str> = line.split(',').collect();
            let k = match v[cm] {
                "up" => 0,
                "mid" => 1,
                "bottom" => 2,
                _ => continue,
            };
            let f = |c: usize| v[c].parse::<f64>().unwrap();
            if f(ce) >= 0.005 {
                let slot = &mut at.entry(v[cs].to_string()).or_default()[k];
                assert!(
                    slot.is_none(),
                    "masks.csv: two rows of mask {} at step {}",
                    v[cm],
                    v[cs]
                );
                *slot = Some((f(c1) - f(c3), f(cr)));
            }
        }
        let (mut q, mut r, mut qm, mut rm, mut nr) = (0.0, 0.0, 0.0, 0.0, 0usize);
        for m in at.values() {
            let [u, mi, b] = m.map(|x| x.unwrap());
            let spread =
                |a: f64, b: f64, c: f64| (a.max(b).max(c) - a.min(b).min(c)) / ((a + b + c) / 3.0);
            q += spread(u.0, mi.0, b.0);
            qm += mi.0 / (0.5 * (u.0 + b.0));
            // the ratio measures leave out records with a ratio that is not finite
            if u.1.is_finite() && mi.1.is_finite() && b.1.is_finite() {
                r += spread(u.1, mi.1, b.1);
                rm += mi.1 / (0.5 * (u.1 + b.1));
                nr += 1;
            }
        }
        let n = at.len() as f64;
        assert!(n > 0.0 && nr > 0, "no mask records past 0.5 %");
        let nr = nr as f64;
        // masks.csv rounds σ to 0.1 Pa and σ1/σ3 to 1e-5: the means agree to about 1e-5
        for (key, value) in [
            ("mask_nonuniformity", q / n),
            ("mask_nonuniformity_ratio", r / nr),
            ("mask_mid_over_ends", qm / n),
            ("mask_mid_over_ends_ratio", rm / nr),
        ] {
            let got = s[key].as_f64().unwrap();
            assert!(
                (got - value).abs() < 1e-4 * value.abs().max(1.0),
                "{key}: {got} against {value} from masks.csv"
            );
        }
    }
    for f in [
        "specimen.png",
        "specimen_sizes.png",
        "specimen_rose.png",
        "curves.png",
        "final.png",
        "masks.png",
        "grid_15.0.png",
        "rotation_15.0.png",
    ] {
        assert_png(&dir.join(f));
    }
    // the rotation field beside its picture, a row per particle; `arcdem band` on it finds
    // the band summary.json reports (the file rounds to 1 nm and 1e-6°)
    let (head, rows) = read_csv(&dir.join("rotation_15.0.csv"));
    assert_eq!(
        head.iter().collect::<Vec<_>>().join(","),
        "id,x_mm,y_mm,x0_mm,y0_mm,rotation_deg"
    );
    assert_eq!(rows.len() as u64, s["particles"].as_u64().unwrap());
    let band = arcdem()
        .args(["band", dir.join("rotation_15.0.csv").to_str().unwrap()])
        .output()
        .unwrap();
    assert_ok(&band);
    let band: Value = serde_json::from_slice(&band.stdout).unwrap();
    let want = &s["shear_band"];
    assert_eq!(band.is_null(), want.is_null(), "{band} vs {want}");
    if !want.is_null() {
        assert_eq!(band["kind"], want["kind"], "{band} vs {want}");
        let d = band["angle_deg"].as_f64().unwrap() - want["angle_deg"].as_f64().unwrap();
        assert!(d.abs() <= 1.0, "{band} vs {want}");
    }
    assert!(
        !dir.join("checkpoint.json").exists(),
        "a finished run keeps no checkpoint"
    );
    assert_eq!(json(dir.join("job.json"))["goal"], "run");
    // no contact lost to a failed geometry, neither in the specimen nor in the pack
    assert_eq!(s["geometry_failures"], 0, "lost contacts in the specimen");
    assert_eq!(
        json(dir.join("specimen_summary.json"))["geometry_failures"],
        0
    );
    // tightened: docs/outputs.md's keys, exactly (twelve of them were looked for)
    assert_keys(
        s,
        &[
            "peak_stress_ratio_wall",
            "peak_friction_angle_wall_deg",
            "axial_strain_at_peak_wall",
            "peak_stress_ratio_wall_smoothed",
            "peak_friction_angle_wall_smoothed_deg",
            "axial_strain_at_smoothed_peak_wall",
            "peak_stress_ratio_top_smoothed",
            "peak_friction_angle_top_smoothed_deg",
            "peak_stress_ratio_bottom_smoothed",
            "peak_friction_angle_bottom_smoothed_deg",
            "smoothing_window_strain",
            "mean_damping_power_ratio",
            "residual_stress_ratio_wall",
            "max_contraction_volumetric_strain",
            "final_volumetric_strain",
            "initial_void_ratio",
            "final_void_ratio",
            "particles",
            "boundary",
            "tilt_angle_deg",
            "confining_pressure_kpa",
            "initial_fabric_direction_deg",
            "initial_fabric_magnitude",
            "initial_width_mm",
            "initial_height_mm",
            "axial_strain_rate_per_s",
            "platen_speed_mm_s",
            "max_inertial_number",
            "quasi_static",
            "quasi_static_note",
            "max_sigma3_servo_error",
            "max_vertical_wall_imbalance",
            "mean_vertical_wall_imbalance",
            "max_axial_strain",
            "records",
            "steps",
            "shear_steps",
            "time_step_s",
            "geometry_failures",
            "initial_area_mm2",
            "initial_mean_width_mm",
            "escaped_particles",
            "membrane_detections",
            "membrane_stretched_detections",
            "membrane_crossings",
            "membrane_loose_particles",
            "membrane_max_edge_mm",
            "membrane_max_gap_mm",
            "membrane_envelope_error",
            "membrane_hold_time_s",
            "membrane_hold_steps",
            "membrane_hold_converged",
            "membrane_hold_platen_stress_error",
            "membrane_hold_void_ratio_walls",
            "membrane_hold_void_ratio_start",
            "membrane_hold_void_ratio_end",
            "membrane_hold_height_change_mm",
            "peak_stress_ratio_mask",
            "peak_friction_angle_mask_deg",
            "peak_stress_ratio_mask_smoothed",
            "peak_friction_angle_mask_smoothed_deg",
            "masks",
            "mask_nonuniformity",
            "mask_mid_over_ends",
            "mask_nonuniformity_ratio",
            "mask_mid_over_ends_ratio",
            "mask_warnings",
            "shear_band",
            "wall_time_s",
            "seed",
        ],
        "summary.json",
    );
    // rigid walls: the membrane's keys are null; the whole mask has a peak
    assert!(s["escaped_particles"].is_null() && s["membrane_detections"].is_null());
    assert!(s["peak_friction_angle_mask_deg"].as_f64().unwrap() > 0.0);
    // φ = asin((R − 1)/(R + 1)), for the raw and (tightened: added) the smoothed peak
    for (ratio, angle) in [
        ("peak_stress_ratio_wall", "peak_friction_angle_wall_deg"),
        (
            "peak_stress_ratio_wall_smoothed",
            "peak_friction_angle_wall_smoothed_deg",
        ),
    ] {
        let r = s[ratio].as_f64().unwrap();
        let phi = s[angle].as_f64().unwrap().to_radians();
        assert!((phi.sin() - (r - 1.0) / (r + 1.0)).abs() < 1e-9, "{angle}");
    }
    // a running mean never exceeds the largest record
    assert!(
        s["peak_stress_ratio_wall_smoothed"].as_f64().unwrap()
            <= s["peak_stress_ratio_wall"].as_f64().unwrap()
    );
    assert_eq!(s["boundary"], "rigid_a");
    // one platen at a time: under Rigid A the laterals rise with the bottom platen and their
    // friction carries part of the axial load up to the top one, so the top reads more; the
    // running mean of the two platens' mean peaks below the mean of their peaks
    let f = |k: &str| s[k].as_f64().unwrap();
    assert!(
        f("peak_stress_ratio_top_smoothed") > f("peak_stress_ratio_bottom_smoothed"),
        "Rigid A: the top platen reads less than the bottom"
    );
    assert!(
        f("peak_stress_ratio_wall_smoothed")
            <= 0.5 * (f("peak_stress_ratio_top_smoothed") + f("peak_stress_ratio_bottom_smoothed"))
                + 1e-12
    );
    for (ratio, angle) in [
        (
            "peak_stress_ratio_top_smoothed",
            "peak_friction_angle_top_smoothed_deg",
        ),
        (
            "peak_stress_ratio_bottom_smoothed",
            "peak_friction_angle_bottom_smoothed_deg",
        ),
    ] {
        let phi = f(angle).to_radians();
        assert!(
            (phi.sin() - (f(ratio) - 1.0) / (f(ratio) + 1.0)).abs() < 1e-9,
            "{angle}"
        );
    }
    // the platen peaks recomputed from history.csv: each platen's stress over the measured σ3,
    // records after the first, the largest mean over a window of smoothing_window_strain
    // centred on a record (docs/outputs.md)
    {
        let mut lines = history.lines();
        let head: Vec<&str> = lines.next().unwrap().split(',').collect();
        let col = |n: &str| head.iter().position(|c| *c == n).unwrap();
        let (ce, ct, cb, c3) = (
            col("axial_strain"),
            col("sigma_top_kpa"),
            col("sigma_bottom_kpa"),
            col("sigma3_wall_kpa"),
        );
        let rows: Vec<Vec<f64>> = lines
            .skip(1)
            .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
            .collect();
        let half = 0.5 * f("smoothing_window_strain") + 1e-12;
        let peak = |c: usize| {
            rows.iter()
                .map(|k| {
                    let w: Vec<f64> = rows
                        .iter()
                        .filter(|j| (j[ce] - k[ce]).abs() <= half)
                        .map(|j| j[c] / j[c3])
                        .collect();
                    w.iter().sum::<f64>() / w.len() as f64
                })
                .fold(f64::MIN, f64::max)
        };
        for (key, c) in [
            ("peak_stress_ratio_top_smoothed", ct),
            ("peak_stress_ratio_bottom_smoothed", cb),
        ] {
            let want = peak(c);
            // history.csv rounds the stresses to 0.1 Pa
            assert!(
                (f(key) - want).abs() < 1e-5 * want,
                "{key}: {} against {want} from history.csv",
                f(key)
            );
        }
    }
    assert_eq!(s["max_axial_strain"], 0.02);
    assert!(s["quasi_static"].is_boolean());
    assert_keys(
        &json(dir.join("specimen_summary.json")),
        &[
            "particles",
            "class_counts",
            "tilt_angle_deg",
            "confining_pressure_kpa",
            "width_mm",
            "height_mm",
            "void_ratio",
            "target_void_ratio",
            "void_ratio_within_tolerance",
            "void_ratio_note",
            "compaction_void_ratio",
            "compaction_time_s",
            "coordination_number",
            "fabric_direction_deg",
            "fabric_magnitude",
            "contact_fabric_anisotropy",
            "contact_fabric_direction_deg",
            "wall_stress_kpa",
            "max_wall_stress_error",
            "unbalanced_force_ratio",
            "mean_speed_mm_s",
            "converged",
            "consolidation_time_s",
            "time_step_s",
            "geometry_failures",
            "wall_time_s",
            "seed",
        ],
        "specimen_summary.json",
    );
    // history.csv: the columns in their order, a row per record (0.1 % of strain to 2 %), each
    // with a value in every column
    let mut lines = history.lines();
    assert_eq!(lines.next().unwrap(), HISTORY_COLUMNS, "history.csv header");
    let rows: Vec<&str> = lines.collect();
    // tightened: "more than 15 lines" alone passed with a record missing
    assert!(rows.len() > 15);
    assert_eq!(rows.len() as u64, s["records"].as_u64().unwrap());
    let columns = HISTORY_COLUMNS.split(',').count();
    for row in &rows {
        let v: Vec<f64> = row.split(',').map(|x| x.parse().unwrap()).collect();
        assert_eq!(v.len(), columns, "{row}");
        assert!(v.iter().all(|x| x.is_finite()), "{row}");
    }
    let last = last_axial_strain(&rows);
    assert!(last >= 0.02 - 1e-9, "the run ends at ε1 = {last}");
}

/// A rotation field of 60 × 120 grains at a 2 mm pitch (a 120 × 240 mm specimen) with a
/// 10 mm band rising at 55° whose grains turn counter-clockwise by 5°, over a reproducible
/// noise of ±1°.
fn band_field() -> String {
    let mut x: u64 = 12345;
    let mut text = String::from("id,x_mm,y_mm,x0_mm,y0_mm,rotation_deg\n");
    let t = 55f64.to_radians();
    for j in 0..120 {
        for i in 0..60 {
            x = x
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let noise = 2.0 * ((x >> 11) as f64 / (1u64 << 53) as f64) - 1.0;
            let (px, py) = (1.0 + 2.0 * i as f64, 1.0 + 2.0 * j as f64);
            let across = -(px - 60.0) * t.sin() + (py - 120.0) * t.cos();
            let turn = if across.abs() < 5.0 { 5.0 } else { 0.0 } + noise;
            text += &format!("{},{px},{py},{px},{py},{turn}\n", j * 60 + i);
        }
    }
    text
}

#[test]
fn band_estimates_a_saved_field_and_refuses_a_bad_one() {
    let dir = root().join("band");
    std::fs::create_dir_all(&dir).unwrap();
    let field = dir.join("rotation_15.0.csv");
    std::fs::write(&field, band_field()).unwrap();
    let band = |file: &Path, extra: &[&str]| {
        let mut c = arcdem();
        c.arg("band").arg(file).args(extra);
        c.output().unwrap()
    };
    // the grains' size from the config beside the field (a run folder's)
    let without = band(&field, &[]);
    assert!(
        refused(&without, "band without a size").contains("--mean-size-mm"),
        "no config.toml beside it, no size"
    );
    let out = arcdem().args(["config", "default"]).output().unwrap();
    assert_ok(&out);
    std::fs::write(dir.join("config.toml"), &out.stdout).unwrap();
    for extra in [&[][..], &["--mean-size-mm", "1.5"][..]] {
        let out = band(&field, extra);
        assert_ok(&out);
        let b: Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(b["kind"], "b", "{b}");
        assert!(
            (b["angle_deg"].as_f64().unwrap() - 55.0).abs() <= 4.0,
            "{b}"
        );
        let th = b["thickness_mm"].as_f64().unwrap();
        assert!((4.0..=16.0).contains(&th), "{b}");
        // the object summary.json holds as shear_band (docs/outputs.md), key for key
        assert_keys(
            &b,
            &[
                "angle_deg",
                "thickness_mm",
                "contrast",
                "kind",
                "second_angle_deg",
                "other_slope_contrast",
                "other_slope_angle_deg",
            ],
            "arcdem band",
        );
        // a "b" has no second band, and its other slope's candidate is short of an X
        assert!(b["second_angle_deg"].is_null(), "{b}");
        let (c, o) = (
            b["contrast"].as_f64().unwrap(),
            b["other_slope_contrast"].as_f64().unwrap(),
        );
        assert!(o < 0.7 * c || o < 1.25, "{b}");
        assert_eq!(b["other_slope_angle_deg"].is_null(), o == 0.0, "{b}");
    }
    // bad files and sizes, each refused with a message that says what is wrong
    let bad = |name: &str, text: &str, extra: &[&str], says: &str| {
        let f = dir.join(name);
        std::fs::write(&f, text).unwrap();
        let err = refused(&band(&f, extra), name);
        assert!(err.contains(says), "{name}: {err}");
    };
    bad("empty.csv", "", &[], "is empty");
    bad(
        "nocol.csv",
        "id,x_mm,y_mm\n0,1,2\n",
        &[],
        "no column rotation_deg",
    );
    let mut text = band_field();
    text += "7200,1.0,abc,1.0,1.0,0.0\n";
    bad(
        "word.csv",
        &text,
        &[],
        "column y_mm: \"abc\" is not a number",
    );
    bad("few.csv", "x_mm,y_mm,rotation_deg\n1,2,3\n", &[], "too few");
    bad(
        "size.csv",
        &band_field(),
        &["--mean-size-mm", "0"],
        "positive size",
    );
    // a byte-order mark and padded headers are read
    let f = dir.join("bom.csv");
    std::fs::write(
        &f,
        format!("\u{feff}{}", band_field().replacen("x_mm", " x_mm ", 1)),
    )
    .unwrap();
    assert_ok(&band(&f, &[]));
}

#[test]
fn a_stopped_run_keeps_a_checkpoint_and_no_summary() {
    let dir = stopped();
    assert!(dir.join("checkpoint.json").is_file());
    assert!(
        !dir.join("summary.json").exists(),
        "a stopped run is not finished"
    );
}

/// Stopped in the middle of shearing and resumed, the run from a gzipped copy of the specimen is
/// the uninterrupted run: its history.csv, summary.json (but the wall time) and pictures are the
/// same to the byte.
#[test]
fn resume_after_a_stop_equals_the_uninterrupted_run() {
    let (full, dir) = (full(), resumed());
    assert_eq!(
        std::fs::read_to_string(dir.join("history.csv")).unwrap(),
        full.history,
        "the resumed run differs from the uninterrupted one"
    );
    let s2 = json(dir.join("summary.json"));
    // tightened: a key the resumed summary had in addition went unseen
    assert_eq!(keys(&s2), keys(&full.summary));
    for (k, v) in full.summary.as_object().unwrap() {
        if k != "wall_time_s" {
            assert_eq!(&s2[k], v, "summary.json {k}");
        }
    }
    // added: the pictures are drawn from the same state
    for f in ["curves.png", "final.png"] {
        assert!(
            std::fs::read(dir.join(f)).unwrap() == std::fs::read(full.dir.join(f)).unwrap(),
            "{f} differs from the uninterrupted run's"
        );
    }
    assert!(!dir.join("checkpoint.json").exists());
}

/// A checkpoint written before arcdem kept the shear's first step (`start_step`, added with
/// `shear_steps`) resumes to the same `shear_steps`: it is then taken from the first record.
#[test]
fn a_checkpoint_without_start_step_gives_the_same_shear_steps() {
    let dir = root().join("no-start-step");
    copy_files(stopped(), &dir);
    let path = dir.join("checkpoint.json");
    let mut ckpt = json(path.clone());
    fn drop_key(v: &mut Value, key: &str) -> usize {
        match v {
            Value::Object(m) => {
                let here = m.remove(key).is_some() as usize;
                here + m.values_mut().map(|x| drop_key(x, key)).sum::<usize>()
            }
            Value::Array(a) => a.iter_mut().map(|x| drop_key(x, key)).sum(),
            _ => 0,
        }
    }
    assert_eq!(
        drop_key(&mut ckpt, "start_step"),
        1,
        "the checkpoint kept start_step"
    );
    std::fs::write(&path, serde_json::to_vec(&ckpt).unwrap()).unwrap();
    let out = arcdem()
        .arg("resume")
        .arg("--quiet")
        .arg(&dir)
        .output()
        .unwrap();
    assert_ok(&out);
    let s = json(dir.join("summary.json"));
    assert_eq!(s["shear_steps"], full().summary["shear_steps"]);
    assert!(s["shear_steps"].as_u64().unwrap() > 0);
}

#[test]
fn resume_refuses_a_finished_run() {
    assert_resume_refused(
        resumed(),
        "refused-finished",
        &[],
        "resuming a finished run",
        &["nothing to resume"],
    );
}

#[test]
fn resume_refuses_a_limit_below_the_current_strain() {
    let kept = assert_resume_refused(
        stopped(),
        "refused-limit",
        &["test.max_axial_strain=0.0001"],
        "a limit below the current strain",
        &["test.max_axial_strain"],
    );
    assert!(
        kept.contains("max_axial_strain = 0.02"),
        "a refused change must leave config.toml as it was:\n{kept}"
    );
}

/// The loading of a shear under way is the checkpoint's: a new rate is refused, not written into
/// config.toml and ignored.
#[test]
fn resume_refuses_a_new_loading_rate_in_a_shear_under_way() {
    assert_resume_refused(
        stopped(),
        "refused-rate",
        &["test.inertial_number=0.0001"],
        "a new loading rate in a shear under way",
        &["test.inertial_number", "shearing"],
    );
}

/// A run stopped after saving its specimen but before shearing's first checkpoint goes on from
/// specimen.json, which fixes the grains, the pack and the consolidation.
#[test]
fn resume_refuses_a_new_void_ratio_for_a_saved_specimen() {
    let cut = root().join("cut");
    std::fs::create_dir_all(&cut).unwrap();
    for f in ["config.toml", "job.json", "specimen.json"] {
        std::fs::copy(full().dir.join(f), cut.join(f)).unwrap();
    }
    let kept = assert_resume_refused(
        &cut,
        "refused-void-ratio",
        &["specimen.target_void_ratio=0.2"],
        "a new void ratio for a saved specimen",
        &["specimen.target_void_ratio", "specimen.json"],
    );
    assert_eq!(
        kept,
        std::fs::read_to_string(full().dir.join("config.toml")).unwrap()
    );
}

/// A saved specimen is sheared at the config's time step (run.time_step_safety × the law's
/// critical step), not the one it was consolidated with: the safety was ignored before.
#[test]
fn a_saved_specimen_is_sheared_at_the_configs_time_step() {
    // a tiny run sheared to 0.2 % into `name`, with `set` added
    let short_run = |name: &str, start: &[&str], set: &str| {
        let dir = root().join(name);
        let mut args = vec!["run", "--quiet"];
        args.extend(start);
        let out = arcdem()
            .args(tiny(&args))
            .args([
                "--set",
                set,
                "--set",
                "test.max_axial_strain=0.002",
                "--set",
                "test.ramp_strain=0.001",
                "--set",
                "localisation.strains=[0.002]",
                "--out",
            ])
            .arg(&dir)
            .output()
            .unwrap();
        assert_ok(&out);
        dir
    };
    let dir = short_run(
        "other-safety",
        &["--set", specimen_gz()],
        "run.time_step_safety=0.125",
    );
    let s = json(dir.join("summary.json"));
    let (dt, dt_full) = (
        s["time_step_s"].as_f64().unwrap(),
        full().summary["time_step_s"].as_f64().unwrap(),
    );
    // the full run's specimen stage stepped at the config's safety (the preset's 0.25)
    let safety = |d: &std::path::Path| {
        let cfg: toml::Value =
            toml::from_str(&std::fs::read_to_string(d.join("config.toml")).unwrap()).unwrap();
        cfg["run"]["time_step_safety"].as_float().unwrap()
    };
    let (b, b_full) = (safety(&dir), safety(&full().dir));
    assert_eq!(b, 0.125);
    assert!(
        (dt / dt_full - b / b_full).abs() < 1e-12,
        "Δt {dt} at safety {b} against {dt_full} at {b_full}"
    );
    // test.time_step_safety sets the shear's step alone: a whole tiny pipeline whose pack and
    // specimen step at run.time_step_safety and whose shear steps at 0.4
    let dir = short_run("test-safety", &[], "test.time_step_safety=0.4");
    let shear = json(dir.join("summary.json"))["time_step_s"]
        .as_f64()
        .unwrap();
    let spec = json(dir.join("specimen_summary.json"))["time_step_s"]
        .as_f64()
        .unwrap();
    assert!(
        (shear / spec - 0.4 / b_full).abs() < 1e-12,
        "shear Δt {shear} against the specimen's {spec}"
    );
    assert!(
        (spec - dt_full).abs() <= 1e-15 * dt_full,
        "the specimen stage's step moved: {spec} against {dt_full}"
    );
}

/// A specimen consolidated at one σ3 is not sheared under another.
#[test]
fn a_saved_specimen_is_not_sheared_under_another_pressure() {
    let out = arcdem()
        .args(tiny(&["run", "--quiet", "--set", specimen_gz()]))
        .args(["--set", "test.confining_pressure_kpa=100", "--out"])
        .arg(root().join("other-pressure"))
        .output()
        .unwrap();
    let err = refused(&out, "a specimen sheared under another σ3");
    assert!(err.contains("test.confining_pressure_kpa"), "{err}");
    assert!(!root().join("other-pressure/history.csv").exists());
}

/// A stopped run extended on resuming: the records before the stop are the uninterrupted run's,
/// and the test goes on to the new test.max_axial_strain.
#[test]
fn resume_extends_a_stopped_run_to_a_new_limit() {
    let (dir, stderr) = extended();
    let full = full();
    assert!(
        stderr.contains("the physics is unchanged"),
        "resume --set test.max_axial_strain: {stderr}"
    );
    let longer = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    let before: Vec<&str> = full
        .history
        .lines()
        .filter(|l| {
            l.split(',')
                .next()
                .and_then(|x| x.parse::<u64>().ok())
                .is_some_and(|step| step < stop_step())
        })
        .collect();
    assert!(before.len() > 5);
    let mut lines = longer.lines();
    assert_eq!(lines.next().unwrap(), HISTORY_COLUMNS);
    let rows: Vec<&str> = lines.collect();
    assert_eq!(&rows[..before.len()], &before[..]);
    let last = last_axial_strain(&rows);
    assert!(last >= 0.03 - 1e-9, "extended run ends at ε1 = {last}");
    let s = json(dir.join("summary.json"));
    assert_eq!(s["max_axial_strain"], 0.03);
    assert_eq!(s["records"].as_u64().unwrap(), rows.len() as u64);
    assert!(!dir.join("checkpoint.json").exists());
}

/// Both finished runs in one figure and a table; a folder without a finished run is refused.
#[test]
fn compare_draws_the_runs_and_refuses_a_folder_without_a_run() {
    let fig = root().join("compare.png");
    let out = arcdem()
        .arg("compare")
        .arg(&full().dir)
        .arg(resumed())
        .args(["--label", "uninterrupted", "--label", "resumed", "--out"])
        .arg(&fig)
        .output()
        .unwrap();
    assert_ok(&out);
    // tightened: the figure was checked to exceed 1000 bytes, and the table not at all
    assert_png(&fig);
    // the table: a row per run with its label; the two runs are the same, so are their numbers
    let (head, rows) = read_csv(&root().join("compare.csv"));
    assert_eq!(rows.len(), 2);
    assert_eq!((&rows[0][0], &rows[1][0]), ("uninterrupted", "resumed"));
    let label = |h: &str| ["label", "run_dir"].contains(&h);
    for (k, h) in head.iter().enumerate() {
        if !label(h) {
            assert_eq!(&rows[0][k], &rows[1][k], "compare.csv {h}");
        }
    }
    let bad = root().join("compare-refused.png");
    let out = arcdem()
        .arg("compare")
        .arg(&full().dir)
        .arg(pack())
        .arg("--out")
        .arg(&bad)
        .output()
        .unwrap();
    assert!(refused(&out, "a folder without a finished run").contains("summary.json"));
    assert!(!bad.exists(), "a refused compare drew a figure");
}

/// Compared over the range both reached, the extended run has the shorter run's peaks (its
/// records to 2 % are the same; the table is read from history.csv, so to its precision), and a
/// group of two identical runs has sd 0.
#[test]
fn compare_over_the_common_range_and_by_group() {
    let s = &full().summary;
    let fig = root().join("cmp.png");
    let out = arcdem()
        .arg("compare")
        .arg(&full().dir)
        .arg(&extended().0)
        .arg(resumed())
        .args(["--group", "a", "--group", "b", "--group", "b", "--out"])
        .arg(&fig)
        .output()
        .unwrap();
    assert_ok(&out);
    assert_png(&fig);
    let (head, rows) = read_csv(&root().join("cmp.csv"));
    // added: docs/outputs.md's columns, in order
    let want: Vec<&str> = vec![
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
    assert_eq!(head.iter().collect::<Vec<_>>(), want, "cmp.csv header");
    let get = |row: &csv::StringRecord, name: &str| field(&head, row, name);
    assert_eq!(rows.len(), 3);
    for (row, group) in rows.iter().zip(["a", "b", "b"]) {
        assert_eq!(&row[2], group);
        assert!((get(row, "max_axial_strain") - 0.02).abs() < 1e-6);
        for (col, key) in [
            ("peak_stress_ratio", "peak_stress_ratio_wall"),
            ("peak_friction_angle_deg", "peak_friction_angle_wall_deg"),
            (
                "smoothed_peak_stress_ratio",
                "peak_stress_ratio_wall_smoothed",
            ),
            (
                "smoothed_peak_friction_angle_deg",
                "peak_friction_angle_wall_smoothed_deg",
            ),
            ("axial_strain_at_peak", "axial_strain_at_peak_wall"),
        ] {
            // history.csv holds the ratio to 6 significant digits
            let want = s[key].as_f64().unwrap();
            assert!((get(row, col) - want).abs() <= 1e-5 * want, "{col}");
        }
        let r = get(row, "mean_stress_ratio");
        assert!(r > 1.0 && r <= get(row, "peak_stress_ratio"));
        assert_eq!(get(row, "mean_from_strain"), 0.01);
    }
    assert!(get(&rows[1], "axial_strain_reached") >= 0.03 - 1e-9);
    for k in [0, 2] {
        assert!((get(&rows[k], "axial_strain_reached") - 0.02).abs() < 1e-6);
    }
    let (head, rows) = read_csv(&root().join("cmp_groups.csv"));
    assert_eq!(rows.len(), 2);
    assert_eq!((&rows[0][0], &rows[0][1], &rows[1][1]), ("a", "1", "2"));
    assert_eq!(&rows[1][0], "b");
    let col = |name: String| {
        head.iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("cmp_groups.csv: no {name}"))
    };
    for stat in ["peak", "smoothed_peak", "mean"] {
        for part in ["sd", "diff", "diff_se"] {
            let k = col(format!("{stat}_friction_angle_deg_{part}"));
            assert_eq!(&rows[1][k], "0", "{stat} {part}");
        }
        // added: one run has no sd, and the first group no difference from itself to speak of
        let k = |part: &str| col(format!("{stat}_friction_angle_deg_{part}"));
        assert_eq!(&rows[0][k("sd")], "", "{stat} sd of one run");
        assert_eq!(&rows[0][k("diff")], "0", "{stat} diff of the first group");
        assert_eq!(
            &rows[0][k("diff_se")],
            "",
            "{stat} diff_se of the first group"
        );
        // both groups' means are the runs' common value
        assert_eq!(&rows[0][k("mean")], &rows[1][k("mean")], "{stat} mean");
    }
}

/// A range beyond the shorter run, or a group per folder missing, is refused.
#[test]
fn compare_refuses_a_range_beyond_a_run_or_too_few_groups() {
    let fig = root().join("cmp-refused.png");
    for (bad, what, flag) in [
        (
            ["--max-strain", "0.025"],
            "a range beyond a run",
            "--max-strain",
        ),
        (["--group", "a"], "one group for two runs", "--group"),
    ] {
        let out = arcdem()
            .arg("compare")
            .arg(&full().dir)
            .arg(&extended().0)
            .args(bad)
            .arg("--out")
            .arg(&fig)
            .output()
            .unwrap();
        assert!(refused(&out, what).contains(flag));
        assert!(!fig.exists(), "{what}: a refused compare drew a figure");
    }
}

/// Bug, reported and not fixed here (the CLI source is being refactored): a new `arcdem run` in
/// a folder that holds a finished run removes its checkpoint.json, pack.json and specimen.json
/// but leaves its summary.json, history.csv and pictures. Stopped (or failed), the new run's
/// folder has the old results beside the new config.toml, and `arcdem compare` takes it for a
/// finished run of that config.
#[test]
fn a_new_run_in_a_finished_folder_leaves_none_of_the_old_results() {
    let dir = root().join("rerun");
    copy_files(&full().dir, &dir);
    run_stopped(&tiny(&["run", "--quiet", "--stop-at-step", "100"]), &dir);
    for f in ["summary.json", "history.csv", "final.png", "curves.png"] {
        assert!(
            !dir.join(f).exists(),
            "the earlier run's {f} is still there"
        );
    }
}

/// Regression (issue 15): a `run` refused for its saved specimen (another σ3, law or grains)
/// used to have replaced the --out folder's config.toml and job.json and removed its
/// checkpoint.json already, so a stopped run there could not be resumed any more.
#[test]
fn a_refused_run_leaves_its_folder_as_it_was() {
    let dir = root().join("refused-run");
    copy_files(stopped(), &dir);
    let before = snapshot(&dir);
    let out = arcdem()
        .args(tiny(&["run", "--quiet", "--set", specimen_gz()]))
        .args(["--set", "test.confining_pressure_kpa=100", "--out"])
        .arg(&dir)
        .output()
        .unwrap();
    refused(&out, "a specimen sheared under another σ3");
    assert!(
        snapshot(&dir) == before,
        "the refused run changed the folder of the stopped run"
    );
}

#[test]
fn impossible_requests_fail_before_any_physics() {
    let dir = scratch("impossible");
    for (sets, needle) in [
        (
            vec!["specimen.width_mm=400"],
            "does not fit the master pack",
        ),
        (
            vec!["specimen.tilt_angle_deg=45", "particles.count=1500"],
            "does not fit the master pack",
        ),
        (
            vec!["test.confining_pressure_kpa=-200"],
            "test.confining_pressure_kpa",
        ),
        (vec!["masks.presets=[\"whole\", \"left\"]"], "masks.presets"),
        (
            vec!["masks.polygons=[{name=\"bow\", points_mm=[[2,2],[8,8],[8,2],[2,8]]}]"],
            "self-intersecting",
        ),
        (
            vec!["test.membrane_probe_ratio=1.5"],
            "test.membrane_probe_ratio",
        ),
        (vec!["test.boundary=\"rigid_c\""], "test.boundary"),
        (
            vec!["specimen.target_void_ratio=0.05"],
            "specimen.target_void_ratio",
        ),
        (
            vec!["particles.major_axes_mm=[4.0, 0.0, 1.0]"],
            "particles.major_axes_mm[1]",
        ),
    ] {
        let mut args = vec!["run", "--quiet"];
        for s in &sets {
            args.push("--set");
            args.push(s);
        }
        let t = std::time::Instant::now();
        let out = arcdem()
            .args(&args)
            .arg("--out")
            .arg(&dir)
            .output()
            .unwrap();
        let err = refused(&out, &format!("{sets:?}"));
        assert!(err.contains(needle), "{sets:?}: {err}");
        assert!(
            t.elapsed().as_secs_f64() < 5.0,
            "{sets:?}: the error came late"
        );
        assert!(
            !dir.join("pack.json").exists(),
            "{sets:?}: left a pack behind"
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// Each bad value is refused with a message naming the key and saying what is wrong with it
/// (tightened: the message must also say "unknown key" or "invalid value", and the run folder
/// must not have been made; before, only the key's name was looked for).
#[test]
fn bad_input_names_the_key() {
    let never = Path::new("/nonexistent/never");
    let unknown = ["specimen.nonsense=1", "particles.colour=3"];
    for (set, needle) in [
        ("particles.count=0", "particles.count"),
        ("test.max_axial_strain=0.9", "test.max_axial_strain"),
        ("test.ramp_strain=0.5", "test.ramp_strain"),
        ("test.local_damping=1.2", "test.local_damping"),
        ("test.time_step_safety=1.5", "test.time_step_safety"),
        ("test.time_step_safety=0", "test.time_step_safety"),
        ("specimen.nonsense=1", "specimen.nonsense"),
        ("particles.colour=3", "particles.colour"),
        ("contact.friction_deg=95", "contact.friction_deg"),
        ("pack.friction_deg=-1", "pack.friction_deg"),
        ("particles.aspect_ratio=-1", "particles.aspect_ratio"),
        (
            "contact.law.area_stiffness=-5",
            "contact.law.area_stiffness",
        ),
    ] {
        let why = if unknown.contains(&set) {
            "unknown key"
        } else {
            "invalid value"
        };
        let out = arcdem()
            .args(["run", "--quiet", "--out"])
            .arg(never)
            .args(["--set", set])
            .output()
            .unwrap();
        let err = refused(&out, &format!("--set {set}"));
        assert!(
            err.contains(needle) && err.contains(why),
            "--set {set}: {err}"
        );
        assert!(!never.exists(), "--set {set}: made the run folder");
    }
    let dir = scratch("bad");
    let cfg = dir.join("bad.toml");
    std::fs::write(&cfg, "version = 1\nseed = 1\nsurprise = true\n").unwrap();
    let out = arcdem()
        .args(["run", "--quiet"])
        .arg(&cfg)
        .arg("--out")
        .arg(dir.join("run"))
        .output()
        .unwrap();
    assert!(refused(&out, "an unknown key").contains("surprise"));
    assert!(!dir.join("run").exists());
    std::fs::remove_dir_all(&dir).ok();
}

/// A saved specimen keeps the law it was consolidated with and its grains: a config whose
/// [contact.law] or [particles] differs is refused (it would be ignored or half used), naming
/// the file and both.
#[test]
fn saved_specimen_with_another_law_or_other_grains_is_refused() {
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/data/oval10k.json.gz");
    let dir = scratch("law");
    for (set, names) in [
        (
            "contact.law.area_stiffness=1e12",
            ["[contact.law]", "1000000000000"],
        ),
        ("particles.density_kg_m3=2650", ["[particles]", "2650"]),
    ] {
        let out = arcdem()
            .args(["run", "--quiet", "--preset", "paper", "--out"])
            .arg(&dir)
            .args(["--set", &format!("specimen.file={spec}")])
            .args(["--set", set])
            .output()
            .unwrap();
        let err = refused(&out, set);
        assert!(
            err.contains("oval10k.json.gz") && names.iter().all(|n| err.contains(n)),
            "--set {set}: {err}"
        );
        assert!(!dir.join("history.csv").exists());
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn presets_print_as_configs() {
    let preset = |name: &str| -> toml::Value {
        let out = arcdem().args(["config", name]).output().unwrap();
        assert_ok(&out);
        toml::from_str(&String::from_utf8_lossy(&out.stdout)).unwrap()
    };
    for name in ["default", "paper"] {
        let v = preset(name);
        assert_eq!(v["version"].as_integer(), Some(1));
        for (section, key) in [
            ("specimen", "tilt_angle_deg"),
            ("test", "boundary"),
            ("test", "confining_pressure_kpa"),
            ("test", "max_axial_strain"),
        ] {
            assert!(v[section].get(key).is_some(), "{name}: no {section}.{key}");
        }
    }
    // was a search for the text "count = 30000" and "height_mm = 240.0" anywhere in the file;
    // now the keys themselves
    let paper = preset("paper");
    // the square master pack of issue 15: at least the paper's 30 000, in a 285 mm container
    assert_eq!(paper["particles"]["count"].as_integer(), Some(34_000));
    assert_eq!(paper["container"]["width_mm"].as_float(), Some(285.0));
    assert_eq!(paper["specimen"]["height_mm"].as_float(), Some(240.0));
    let out = arcdem().args(["config", "nonsense"]).output().unwrap();
    assert!(refused(&out, "an unknown preset").contains("nonsense"));
}

/// `arcdem bench --json` on a workload, its JSON answer, with every key and the steps asked for
/// (tightened: six of the keys were checked to be there, none of their values).
/// `arcdem bench --workload W --steps S --warmup U`, for more flags or `.output()`.
fn bench_cmd(workload: &str, steps: u64, warmup: u64) -> std::process::Command {
    let mut cmd = arcdem();
    cmd.args(["bench", "--workload", workload])
        .args(["--steps", &steps.to_string()])
        .args(["--warmup", &warmup.to_string()]);
    cmd
}

fn bench_json(workload: &str, steps: u64, warmup: u64) -> Value {
    let out = bench_cmd(workload, steps, warmup)
        .arg("--json")
        .output()
        .unwrap();
    assert_ok(&out);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_keys(
        &v,
        &[
            "workload",
            "particles",
            "steps",
            "warmup_steps",
            "threads",
            "particle_steps_per_second",
            "contacts_per_particle",
            "wall_time_s",
            "neighbour_rebuilds",
            "peak_memory_bytes_per_particle",
            "state_hash",
            "initial_state_hash",
            "build_target",
            "host_steal_fraction",
            "cpu_idle_fraction",
            "phase_seconds_per_step",
        ],
        workload,
    );
    // the step's stages, in its order, each a time ≥ 0 that together are at most the run's
    let stages = v["phase_seconds_per_step"].as_object().unwrap();
    let names: Vec<&str> = arcdem_core::world::StepStage::ALL
        .iter()
        .map(|s| s.name())
        .collect();
    assert_eq!(stages.len(), names.len(), "{workload}: {stages:?}");
    assert!(names.iter().all(|n| stages.contains_key(*n)), "{stages:?}");
    // (serde_json's map sorts its keys: the order is read off the text, after the key)
    let text = String::from_utf8_lossy(&out.stdout);
    let from = text.find("\"phase_seconds_per_step\":").unwrap();
    let at: Vec<usize> = names
        .iter()
        .map(|n| from + text[from..].find(&format!("\"{n}\":")).unwrap())
        .collect();
    assert!(
        at.windows(2).all(|w| w[0] < w[1]),
        "{workload}: stages out of step order"
    );
    let per_step: f64 = stages.values().map(|t| t.as_f64().unwrap()).sum();
    assert!(stages.values().all(|t| t.as_f64().unwrap() >= 0.0));
    let wall = v["wall_time_s"].as_f64().unwrap() / v["steps"].as_f64().unwrap();
    assert!(
        per_step > 0.0 && per_step <= wall * (1.0 + 1e-9),
        "{workload}: stages {per_step} s a step against {wall} s"
    );
    for key in ["host_steal_fraction", "cpu_idle_fraction"] {
        // null where /proc/stat cannot be read or the run was shorter than a clock tick
        if let Some(f) = v[key].as_f64() {
            assert!((0.0..=1.0).contains(&f), "{key} {f}");
        }
    }
    assert!(["x86-64-v3", "baseline"].contains(&v["build_target"].as_str().unwrap()));
    assert_eq!(v["workload"], workload);
    assert_eq!(v["steps"], steps);
    assert_eq!(v["warmup_steps"], warmup);
    assert_eq!(v["threads"], 1);
    assert!(v["particle_steps_per_second"].as_f64().unwrap() > 0.0);
    v
}

/// Without `--json`, the summary is stdout's one line (scripts read it) and the stages'
/// times go to stderr.
#[test]
fn bench_prints_one_line_and_the_stages_on_stderr() {
    let out = bench_cmd("disc1k", 2, 0).output().unwrap();
    assert_ok(&out);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(stdout.lines().count(), 1, "{stdout}");
    assert!(stdout.contains("particle-steps/s"), "{stdout}");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("per step: place_arcs") && stderr.contains("checks"),
        "{stderr}"
    );
}

#[test]
fn bench_prints_json() {
    let v = bench_json("disc10k", 20, 5);
    assert_eq!(v["particles"], 10_000);
    let z = v["contacts_per_particle"].as_f64().unwrap();
    assert!(
        (2.5..3.6).contains(&z),
        "contacts per particle {z} (LAMMPS: 3.27 after warm-up)"
    );
    // the shipped OVAL10K pack: the paper-size specimen, dense
    let o = bench_json("oval10k", 5, 1);
    assert!(o["particles"].as_u64().unwrap() > 10_000);
    let zo = o["contacts_per_particle"].as_f64().unwrap();
    assert!((2.0..4.0).contains(&zo), "oval contacts per particle {zo}");
    // the final state's hash, pinned: OVAL10K after 1 + 5 steps (the lens and junction hints,
    // which a saved state does not carry, are found at the first step and used from the
    // second, so the lane lens kernel has run), as the code of e427041 (before that kernel)
    // gave it;
    // and the same on two threads
    let hash = o["state_hash"].as_str().unwrap();
    assert_eq!(
        hash, "d3536d83d63fc92a",
        "OVAL10K after 6 steps changed bits"
    );
    let out = arcdem()
        .args(["bench", "--workload", "oval10k", "--json", "--threads", "2"])
        .args(["--steps", "5", "--warmup", "1"])
        .output()
        .unwrap();
    assert_ok(&out);
    let two: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(two["threads"], 2);
    assert_eq!(two["state_hash"].as_str(), Some(hash), "1 and 2 threads");
    // the pack as loaded is named by its own hash, pinned (the shipped OVAL10K), taken before
    // the warm-up: the same for both runs and for a run without warm-up, not the final one
    let initial = o["initial_state_hash"].as_str().unwrap();
    assert_eq!(initial, "3c37b1735358f1d8", "the shipped OVAL10K as loaded");
    assert_eq!(two["initial_state_hash"].as_str(), Some(initial));
    assert_ne!(initial, hash, "six steps moved the pack");
    let cold = bench_json("oval10k", 1, 0);
    assert_eq!(
        cold["initial_state_hash"].as_str(),
        Some(initial),
        "no warm-up"
    );
}

/// `bench --save` writes a pack that `--from` runs again: the shipped OVAL1K stepped and
/// saved gzipped, then run as `oval10k --from` it (its 1 146 ovals); a disc pack saved as text
/// with its box header; and the refusals (no timed step, `--from` with a disc workload).
#[test]
fn bench_saves_a_pack_that_from_reads() {
    let dir = scratch("bench-save");
    let oval = dir.join("oval1k.json.gz");
    let out = bench_cmd("oval1k", 3, 0)
        .arg("--save")
        .arg(&oval)
        .output()
        .unwrap();
    assert_ok(&out);
    let said = String::from_utf8_lossy(&out.stderr);
    assert!(
        said.contains("saved: 1146 particles") && said.contains("carries"),
        "{said}"
    );
    let out = bench_cmd("oval10k", 2, 0)
        .arg("--json")
        .arg("--from")
        .arg(&oval)
        .output()
        .unwrap();
    assert_ok(&out);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["particles"], 1146);
    // saved after 3 steps and run 2 more: the bits of 5 steps straight through (the saved
    // world carries its springs, walls and servos; the lens and junction hints it does not
    // carry change no bit)
    let straight = bench_json("oval1k", 5, 0);
    assert_eq!(
        v["state_hash"], straight["state_hash"],
        "save and --from continue the run"
    );
    let disc = dir.join("disc1k.txt");
    let out = bench_cmd("disc1k", 3, 0)
        .arg("--save")
        .arg(&disc)
        .output()
        .unwrap();
    assert_ok(&out);
    let text = std::fs::read_to_string(&disc).unwrap();
    assert!(text.starts_with("# DISC1K") && text.lines().next().unwrap().contains("box"));
    assert_eq!(text.lines().count(), 1001);
    // `arcdem bench --workload W --steps S [FLAG PATH]`, refused: its message
    let refusal = |workload: &str, steps: &str, file: Option<(&str, &Path)>, what: &str| {
        let mut cmd = arcdem();
        cmd.args(["bench", "--workload", workload, "--steps", steps]);
        if let Some((flag, path)) = file {
            cmd.arg(flag).arg(path);
        }
        refused(&cmd.output().unwrap(), what)
    };
    assert!(refusal("disc1k", "0", None, "no timed step").contains("--steps 0"));
    let from = Some(("--from", oval.as_path()));
    assert!(refusal("disc10k", "1", from, "--from with discs").contains("--from applies to"));
    assert!(
        refusal("oval1k", "1", from, "--from with the shipped oval1k")
            .contains("oval1k-cut --from")
    );
    let gz = dir.join("disc1k.txt.gz");
    let save = Some(("--save", gz.as_path()));
    assert!(refusal("disc1k", "1", save, "a gzipped disc pack").contains("written as text"));
}

/// `--dry-run` checks what a run would check and writes nothing: the paper preset's specimen
/// fits the master pack it would pour (34 000 particles in 285 mm; `pack.file = ""` asks for a
/// new pour instead of the shipped pack) at every δ of the paper's Series 1 by the estimate, the
/// plan names its stages, and a file that cannot be read is refused naming its key, with no run
/// folder left behind.
#[test]
fn dry_run_plans_every_delta_of_the_paper_series_and_writes_nothing() {
    let dir = scratch("dry-run").join("run");
    for delta in ["0", "15", "30", "45", "60", "75", "90"] {
        let out = arcdem()
            .args(["run", "--preset", "paper", "--dry-run"])
            .args(["--set", "pack.file=\"\""])
            .arg("--set")
            .arg(format!("specimen.tilt_angle_deg={delta}"))
            .arg("--out")
            .arg(&dir)
            .output()
            .unwrap();
        assert_ok(&out);
        let plan = String::from_utf8_lossy(&out.stdout);
        for stage in [
            "master pack: pour 34000",
            "specimen: tilt",
            "shear: rigid_a",
            "nothing written",
        ] {
            assert!(plan.contains(stage), "δ = {delta}: {plan}");
        }
        assert!(!dir.exists(), "a dry run wrote {}", dir.display());
    }
    let out = arcdem()
        .args([
            "run",
            "--quiet",
            "--set",
            "pack.file=\"no/such/pack.json\"",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(refused(&out, "a missing pack file").contains("pack.file"));
    assert!(!dir.exists(), "a refused run left {}", dir.display());
    // test.time_step_safety changes the shear's Δt alone: the consolidation's stays at the
    // run's safety (the presets' 0.25)
    let dts = |extra: &[&str]| -> Vec<f64> {
        let out = arcdem()
            .args(["run", "--preset", "paper", "--dry-run"])
            .args(extra)
            .arg("--out")
            .arg(&dir)
            .output()
            .unwrap();
        assert_ok(&out);
        let plan = String::from_utf8_lossy(&out.stdout).into_owned();
        plan.split("Δt = ")
            .skip(1)
            .map(|t| t.split_whitespace().next().unwrap().parse::<f64>().unwrap())
            .collect()
    };
    let (base, faster) = (dts(&[]), dts(&["--set", "test.time_step_safety=0.4"]));
    assert_eq!(base.len(), 2, "a consolidation and a shear line: {base:?}");
    assert_eq!(faster.len(), 2, "{faster:?}");
    assert_eq!(faster[0], base[0], "the consolidation's Δt moved");
    // the paper preset shears at β = 0.33 (docs/experiments/2026-12-20-time-step.md)
    assert!(
        (base[1] / base[0] - 0.33 / 0.25).abs() < 1e-3,
        "the preset's shear Δt: {base:?}"
    );
    assert!(
        (faster[1] / base[0] - 0.4 / 0.25).abs() < 1e-3,
        "the shear's Δt: {faster:?} against {base:?}"
    );
}

/// A pack stopped in the middle of its stiffening at rest (issue 15) resumes to the same pack
/// bit for bit: the checkpoint keeps the law and time step of the ramp at that point.
#[test]
fn a_pack_stopped_while_stiffening_resumes_bit_for_bit() {
    let dir = scratch("stiffening").join("pack");
    run_stopped(&tiny(&["pack", "--quiet", "--stop-at-step", "50000"]), &dir);
    let ckpt = json(dir.join("checkpoint.json"));
    let pl = &ckpt["info"]["stage"]["pluviation"];
    // measured: step 50 000 of this pour is at 7 % of the test's stiffness (the ramp runs from
    // about step 47 000 to 57 000); if the pour changes, move the stop into the ramp
    assert_eq!(
        pl["phase"], "stiffening",
        "step 50000 is not in the ramp any more: {pl}"
    );
    let scale = pl["stiffness_scale"].as_f64().unwrap();
    assert!(scale > 0.01 && scale < 1.0, "scale {scale}");
    let ok = arcdem()
        .args(["resume", "--quiet"])
        .arg(&dir)
        .output()
        .unwrap();
    assert_ok(&ok);
    let (a, b) = (json(pack().join("pack.json")), json(dir.join("pack.json")));
    assert_eq!(a["state"], b["state"], "the resumed pack differs");
    assert_eq!(a["law"], b["law"]);
}

/// The paper preset starts from the shipped square master pack, found by its repository path
/// from any working directory; the pre-physics check fits the 240 × 120 mm specimen under the
/// pack's own (local) free surface at every δ of the paper's Series 1; the pack is at rest
/// under the preset's [contact.law] (no stiffness warning), and a run under another stiffness
/// is warned about.
#[test]
fn the_shipped_square_pack_fits_every_delta_from_anywhere() {
    let cwd = scratch("elsewhere");
    std::fs::create_dir_all(&cwd).unwrap();
    let plan = |extra: &[&str]| {
        arcdem()
            .current_dir(&cwd)
            .args(["run", "--preset", "paper", "--dry-run"])
            .args(extra)
            .output()
            .unwrap()
    };
    for delta in [0, 15, 30, 45, 60, 75, 90] {
        let set = format!("specimen.tilt_angle_deg={delta}");
        let ok = plan(&["--set", &set]);
        assert_ok(&ok);
        let (out, err) = (
            String::from_utf8_lossy(&ok.stdout),
            String::from_utf8_lossy(&ok.stderr),
        );
        assert!(
            out.contains("34000 particles in a 285 mm container"),
            "δ = {delta}: {out}"
        );
        assert!(!err.contains("warning"), "δ = {delta}: {err}");
    }
    // `arcdem pack` pours: on the paper preset it asks for pack.file = "" rather than
    // silently loading the shipped pack and writing nothing
    let pack = arcdem()
        .current_dir(&cwd)
        .args(["pack", "--preset", "paper", "--dry-run"])
        .output()
        .unwrap();
    assert!(refused(&pack, "arcdem pack on a named pack").contains("pack.file=\"\""));
    let soft = plan(&["--set", "contact.law.area_stiffness=1e12"]);
    assert_ok(&soft);
    assert!(
        String::from_utf8_lossy(&soft.stderr).contains("warning"),
        "no stiffness warning"
    );
}

/// The flexible boundary from the full run's specimen: its outputs (the membrane's summary
/// keys, area and mean width in history.csv, the picture), and the run stopped in the hold
/// under the membrane and, separately, in the middle of shearing, each resumed to the same
/// history.csv and summary.json as the uninterrupted run.
#[test]
fn a_flexible_run_writes_the_membrane_outputs_and_resumes_bit_for_bit() {
    let flex = "test.boundary=\"flexible\"";
    // the whole mask redefined at 1 % (and its strain composed) within the resumed span too
    let redefine = "masks.redefine_strain=0.01";
    let dir = root().join("flex-full");
    run_ok(
        &tiny(&[
            "run",
            "--quiet",
            "--set",
            specimen_gz(),
            "--set",
            flex,
            "--set",
            redefine,
        ]),
        &dir,
    );
    let s = json(dir.join("summary.json"));
    assert_eq!(s["boundary"], "flexible");
    assert_eq!(s["escaped_particles"], 0);
    assert_eq!(s["membrane_hold_converged"], true);
    assert!(s["membrane_detections"].as_u64().unwrap() >= 2);
    assert!(s["membrane_hold_platen_stress_error"].as_f64().unwrap() <= 0.005);
    let history = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    let header: Vec<&str> = history.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (a, w, h, ev) = (
        col("area_mm2"),
        col("mean_width_mm"),
        col("height_mm"),
        col("volumetric_strain"),
    );
    let (sl, sr) = (col("sigma_left_kpa"), col("sigma_right_kpa"));
    let a0 = s["initial_area_mm2"].as_f64().unwrap();
    let rows: Vec<Vec<f64>> = history
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    for r in &rows {
        // the columns agree with each other and with the summary's A0; the membrane's
        // resultants give σ3 on each side
        assert!((r[a] / r[h] - r[w]).abs() < 1e-4 * r[w]);
        assert!(
            ((a0 - r[a]) / a0 - r[ev]).abs() < 1e-6,
            "{} {}",
            r[a],
            r[ev]
        );
        assert!((r[sl] - 200.0).abs() < 1e-3 && (r[sr] - 200.0).abs() < 1e-3);
    }
    assert!(dir.join("final.png").is_file());
    // the resumed runs
    let first = rows[0][0] as u64;
    let hold = s["membrane_hold_steps"].as_u64().unwrap();
    let last = s["steps"].as_u64().unwrap();
    // the shear's own steps: from the first record (the end of the hold) to the end
    let shear = s["shear_steps"].as_u64().unwrap();
    assert_eq!(shear, last - first + 1, "shear_steps");
    for (name, stop) in [
        ("flex-hold", first - hold / 2),
        ("flex-shear", (first + last) / 2),
    ] {
        let d = root().join(name);
        let stop = stop.to_string();
        run_stopped(
            &tiny(&[
                "run",
                "--quiet",
                "--set",
                specimen_gz(),
                "--set",
                flex,
                "--set",
                redefine,
                "--stop-at-step",
                &stop,
            ]),
            &d,
        );
        let out = arcdem()
            .arg("resume")
            .arg("--quiet")
            .arg(&d)
            .output()
            .unwrap();
        assert_ok(&out);
        assert_eq!(
            std::fs::read_to_string(d.join("history.csv")).unwrap(),
            history,
            "{name}: the resumed run differs from the uninterrupted one"
        );
        let s2 = json(d.join("summary.json"));
        for (k, v) in s.as_object().unwrap() {
            if k != "wall_time_s" {
                assert_eq!(&s2[k], v, "{name}: summary.json {k}");
            }
        }
        assert_eq!(
            std::fs::read_to_string(d.join("masks.csv")).unwrap(),
            std::fs::read_to_string(dir.join("masks.csv")).unwrap(),
            "{name}: masks.csv differs"
        );
    }
    // the whole mask was redefined once (at 1 %) and its strain carried on
    assert_eq!(s["masks"]["whole"]["redefinitions"], 1);
}
