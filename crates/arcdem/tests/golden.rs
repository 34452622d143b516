//! Golden regression: one small fixed-seed biaxial test through the binary, pinned.
//!
//! The run is the embedded default config shrunk by `--set` ([`GOLDEN`]): a 500-particle master
//! pack in a 17 mm container, a 13 × 13 mm specimen of about 240 grains, Rigid A at σ3 = 200 kPa,
//! sheared to 5 % axial strain, seed 42 (about 30 s of CPU in release). The grains are the
//! paper's 1:2 ovals in a narrower size range (major axes 1.5, 1.25 and 1 mm instead of 4, 2 and
//! 1 mm): with the paper's sizes a specimen this small holds only a few dozen of the large grains
//! that carry the load, and its replicas scatter by an sd of 9.3° in φp (seeds 42, 1–5: 51.28,
//! 39.35, 47.59, 53.88, 28.73, 40.61°), too much to pin anything.
//!
//! Two kinds of pins:
//!
//! * **Exact** ([`exact_values_are_unchanged`]): the pack's steps and void ratio, the specimen's
//!   grains and void ratio, the shear's `steps` and `records`, the raw `peak_stress_ratio_wall`
//!   to the digits summary.json gives, checksums of history.csv and of summary.json but its wall time (FNV-1a, 64 bit). The
//!   simulation is deterministic (the same bits for any thread count), so a change of any of
//!   these means the physics or the output changed. Update them only with the reason stated in
//!   the commit that does (the test prints the new values). A refactor that promises the same
//!   outputs must leave them as they are.
//! * **Within the scatter** ([`smoothed_peak_friction_angle_within_replica_scatter`]): the
//!   smoothed peak friction angle (`peak_friction_angle_wall_smoothed_deg`) at this seed within
//!   three replica sds of the replicas' mean. A change of the physics that is meant (a better contact
//!   law, another integrator) changes the exact values but should stay within this; one outside it
//!   changed the material's strength by more than the noise of another seed.
//!
//! The replicas behind the tolerance, measured on 2026-12-15 on the code with the issue-15
//! preparation fixes (the pins were re-taken once then, for the reasons given in
//! docs/experiments/golden-run.md), [`GOLDEN`] with `--set seed=N`, smoothed φp in degrees
//! (grains in the specimen, e0):
//!
//! | seed | 42 | 1 | 2 | 3 | 4 | 5 | 6 | 7 |
//! |---|---|---|---|---|---|---|---|---|
//! | φp smoothed | 39.267 | 49.123 | 43.534 | 43.595 | 44.363 | 39.877 | 40.478 | 41.510 |
//! | grains | 245 | 241 | 248 | 242 | 241 | 231 | 238 | 234 |
//! | e0 | 0.2146 | 0.2031 | 0.2146 | 0.2150 | 0.2059 | 0.2132 | 0.2122 | 0.2128 |
//!
//! mean 42.72°, sample sd 3.20° (8 runs), so the tolerance is 3 sd = 9.6°. Same record in
//! docs/experiments/golden-run.md. The results are those of x86-64 Linux; another platform's libm
//! may round a last bit differently and fail the exact pins while passing the scatter one.
mod common;

use common::*;
use serde_json::Value;
use std::path::PathBuf;
use std::sync::OnceLock;

/// The shrunk default config of the golden run (seed 42 is the default's).
const GOLDEN: [&str; 18] = [
    "--set",
    "seed=42",
    "--set",
    "particles.count=500",
    "--set",
    "particles.major_axes_mm=[1.5, 1.25, 1.0]",
    "--set",
    "container.width_mm=17",
    "--set",
    "specimen.width_mm=13",
    "--set",
    "specimen.height_mm=13",
    "--set",
    "specimen.margin_mm=1.5",
    "--set",
    "specimen.void_ratio_tolerance=0.05",
    "--set",
    "test.max_axial_strain=0.05",
];

/// The replica mean of the smoothed peak friction angle (degrees), and the tolerance for one
/// run, 3 replica sds (seed 42 itself gives 39.267°).
const SMOOTHED_PEAK_DEG: f64 = 42.72;
const SMOOTHED_PEAK_TOLERANCE_DEG: f64 = 9.6;

/// The golden run, once for both tests: its folder.
fn golden() -> &'static PathBuf {
    static RUN: OnceLock<PathBuf> = OnceLock::new();
    RUN.get_or_init(|| {
        let dir = scratch("golden").join("run");
        let mut args = vec!["run", "--quiet"];
        args.extend(GOLDEN);
        run_ok(&args, &dir);
        dir
    })
}

#[test]
fn smoothed_peak_friction_angle_within_replica_scatter() {
    let s = json(golden().join("summary.json"));
    let phi = s["peak_friction_angle_wall_smoothed_deg"].as_f64().unwrap();
    assert!(
        (phi - SMOOTHED_PEAK_DEG).abs() <= SMOOTHED_PEAK_TOLERANCE_DEG,
        "smoothed φp = {phi:.3}°, outside {SMOOTHED_PEAK_DEG} ± {SMOOTHED_PEAK_TOLERANCE_DEG}° \
         (3 sds of the seed-to-seed scatter): the physics changed the material's strength"
    );
}

#[test]
fn exact_values_are_unchanged() {
    let dir = golden();
    let pack = json(dir.join("pack_summary.json"));
    let specimen = json(dir.join("specimen_summary.json"));
    let s = json(dir.join("summary.json"));
    let history = std::fs::read(dir.join("history.csv")).unwrap();
    // summary.json as written (keys, their order, every value) but its wall time
    let summary_text: String = std::fs::read_to_string(dir.join("summary.json"))
        .unwrap()
        .lines()
        .filter(|l| !l.contains("\"wall_time_s\""))
        .collect::<Vec<_>>()
        .join("\n");
    // (what, pinned, now): numbers as summary.json writes them (the shortest digits that read
    // back as the same double), in the order the run computes them
    let text = |v: &Value| v.to_string();
    let checks = [
        ("pack steps", "53200", text(&pack["steps"])),
        (
            "pack void_ratio",
            "0.2647010718532634",
            text(&pack["void_ratio"]),
        ),
        ("specimen particles", "238", text(&specimen["particles"])),
        (
            "specimen void_ratio",
            "0.20710835996375954",
            text(&specimen["void_ratio"]),
        ),
        ("steps", "123183", text(&s["steps"])),
        // the shear alone (the rest is the pour and the consolidation)
        ("shear_steps", "57383", text(&s["shear_steps"])),
        ("records", "51", text(&s["records"])),
        (
            "peak_stress_ratio_wall",
            "4.870601634812931",
            text(&s["peak_stress_ratio_wall"]),
        ),
        (
            "history.csv FNV-1a",
            "0xe9f5941c8d19dc03",
            format!("{:#018x}", fnv1a64(&history)),
        ),
        (
            // was 0x155979bd658ee6be before the key shear_steps was added (the text without
            // that line still hashes to it)
            "summary.json FNV-1a (but wall_time_s)",
            "0x00b353391ee924c3",
            format!("{:#018x}", fnv1a64(summary_text.as_bytes())),
        ),
    ];
    let changed: Vec<String> = checks
        .iter()
        .filter(|(_, pinned, now)| pinned != now)
        .map(|(what, pinned, now)| format!("{what}: pinned {pinned}, now {now}"))
        .collect();
    assert!(
        changed.is_empty(),
        "the golden run changed (the physics or the output did; update the pins only with the \
         reason in the commit; the run is in {}):\n{}",
        dir.display(),
        changed.join("\n")
    );
}
