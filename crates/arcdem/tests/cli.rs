//! The CLI end to end: the default config parses and runs (shrunk), bad input fails early with
//! a message naming the key, and the benchmark prints its JSON keys.
use std::process::Command;

fn arcdem() -> Command {
    Command::new(env!("CARGO_BIN_EXE_arcdem"))
}

/// The shrunk pipeline: a 300-particle master pack in a 25 mm container, a 17 × 17 mm specimen.
const TINY: [&str; 16] = [
    "--set",
    "particles.count=300",
    "--set",
    "container.width_mm=25",
    "--set",
    "specimen.width_mm=17",
    "--set",
    "specimen.height_mm=17",
    "--set",
    "specimen.margin_mm=2",
    "--set",
    "specimen.void_ratio_tolerance=0.05",
    "--set",
    "test.max_axial_strain=0.02",
    "--set",
    "run.checkpoint_interval_s=0.5",
];

/// The command succeeded (its stderr otherwise).
fn assert_ok(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The command failed; its stderr (the message that says why).
fn refused(out: &std::process::Output, what: &str) -> String {
    assert!(!out.status.success(), "ran, but should be refused: {what}");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn run_ok(args: &[&str], dir: &std::path::Path) -> std::process::Output {
    let out = arcdem().args(args).arg("--out").arg(dir).output().unwrap();
    assert!(
        out.status.success(),
        "arcdem {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `arcdem bench --json` on a workload, its JSON answer.
fn bench_json(workload: &str, steps: &str, warmup: &str) -> serde_json::Value {
    let out = arcdem()
        .args([
            "bench",
            "--workload",
            workload,
            "--steps",
            steps,
            "--warmup",
            warmup,
            "--json",
        ])
        .output()
        .unwrap();
    assert_ok(&out);
    serde_json::from_slice(&out.stdout).unwrap()
}

fn json(path: std::path::PathBuf) -> serde_json::Value {
    serde_json::from_str(
        &std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    )
    .unwrap()
}

#[test]
fn pipeline_writes_every_output_and_resumes_exactly() {
    let root = std::env::temp_dir().join(format!("arcdem-cli-{}", std::process::id()));
    let pack_dir = root.join("pack");
    let mut args = vec!["pack", "--quiet"];
    args.extend(TINY);
    run_ok(&args, &pack_dir);
    for f in [
        "config.toml",
        "pack.json",
        "pack.png",
        "pack_rose.png",
        "pack_summary.json",
    ] {
        assert!(pack_dir.join(f).is_file(), "pack: missing {f}");
    }
    let p = json(pack_dir.join("pack_summary.json"));
    assert_eq!(p["particles"], 300);
    assert_eq!(p["settled"], true);
    let pack_file = format!("pack.file=\"{}\"", pack_dir.join("pack.json").display());
    // the whole test from the saved pack, uninterrupted …
    let full = root.join("full");
    let mut args = vec!["run", "--quiet", "--set", &pack_file];
    args.extend(TINY);
    run_ok(&args, &full);
    for f in [
        "config.toml",
        "specimen.json",
        "specimen.png",
        "specimen_rose.png",
        "specimen_summary.json",
        "history.csv",
        "summary.json",
        "curves.png",
        "final.png",
    ] {
        assert!(full.join(f).is_file(), "run: missing {f}");
    }
    assert!(
        !full.join("checkpoint.json").exists(),
        "a finished run keeps no checkpoint"
    );
    let s = json(full.join("summary.json"));
    for k in [
        "peak_stress_ratio_wall",
        "peak_friction_angle_wall_deg",
        "axial_strain_at_peak_wall",
        "initial_void_ratio",
        "particles",
        "boundary",
        "tilt_angle_deg",
        "confining_pressure_kpa",
        "initial_fabric_direction_deg",
        "initial_fabric_magnitude",
        "wall_time_s",
        "quasi_static",
    ] {
        assert!(s.get(k).is_some(), "summary.json lacks {k}");
    }
    let r = s["peak_stress_ratio_wall"].as_f64().unwrap();
    let phi = s["peak_friction_angle_wall_deg"]
        .as_f64()
        .unwrap()
        .to_radians();
    assert!((phi.sin() - (r - 1.0) / (r + 1.0)).abs() < 1e-9);
    assert_eq!(s["boundary"], "rigid_a");
    let history = std::fs::read_to_string(full.join("history.csv")).unwrap();
    let header = history.lines().next().unwrap();
    for k in [
        "axial_strain",
        "volumetric_strain",
        "sigma1_wall_kpa",
        "sigma3_wall_kpa",
        "stress_ratio_wall",
        "void_ratio",
        "coordination_number",
        "inertial_number",
    ] {
        assert!(header.split(',').any(|c| c == k), "history.csv lacks {k}");
    }
    assert!(history.lines().count() > 15);
    // … and the same run from a gzipped copy of its specimen, stopped in the middle of
    // shearing, then resumed
    let gz = root.join("specimen.json.gz");
    let bytes = std::fs::read(full.join("specimen.json")).unwrap();
    let mut enc = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    std::io::Write::write_all(&mut enc, &bytes).unwrap();
    std::fs::write(&gz, enc.finish().unwrap()).unwrap();
    let spec_file = format!("specimen.file=\"{}\"", gz.display());
    let steps = s["steps"].as_u64().unwrap();
    let stop = format!("{}", steps - 3000);
    let part = root.join("part");
    let mut args = vec![
        "run",
        "--quiet",
        "--set",
        &spec_file,
        "--stop-at-step",
        &stop,
    ];
    args.extend(TINY);
    let out = arcdem()
        .args(&args)
        .arg("--out")
        .arg(&part)
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(part.join("checkpoint.json").is_file());
    let out = arcdem()
        .arg("resume")
        .arg("--quiet")
        .arg(&part)
        .output()
        .unwrap();
    assert_ok(&out);
    assert_eq!(
        std::fs::read_to_string(part.join("history.csv")).unwrap(),
        history,
        "the resumed run differs from the uninterrupted one"
    );
    let s2 = json(part.join("summary.json"));
    for (k, v) in s.as_object().unwrap() {
        if k != "wall_time_s" {
            assert_eq!(&s2[k], v, "summary.json {k}");
        }
    }
    // both finished runs in one comparison figure
    let fig = root.join("compare.png");
    let out = arcdem()
        .arg("compare")
        .arg(&full)
        .arg(&part)
        .args(["--label", "uninterrupted", "--label", "resumed", "--out"])
        .arg(&fig)
        .output()
        .unwrap();
    assert_ok(&out);
    assert!(std::fs::metadata(&fig).unwrap().len() > 1000);
    let out = arcdem()
        .arg("compare")
        .arg(&full)
        .arg(&pack_dir)
        .arg("--out")
        .arg(&fig)
        .output()
        .unwrap();
    assert!(refused(&out, "a folder without a finished run").contains("summary.json"));
    // a stopped run extended on resuming: the records before the stop are the uninterrupted
    // run's, and the test goes on to the new test.max_axial_strain
    let ext = root.join("ext");
    let out = arcdem()
        .args(&args)
        .arg("--out")
        .arg(&ext)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    let out = arcdem()
        .args(["resume", "--quiet", "--set", "test.max_axial_strain=0.0001"])
        .arg(&ext)
        .output()
        .unwrap();
    assert!(refused(&out, "a limit below the current strain").contains("test.max_axial_strain"));
    let kept = std::fs::read_to_string(ext.join("config.toml")).unwrap();
    assert!(
        kept.contains("max_axial_strain = 0.02"),
        "a refused change must leave config.toml as it was:\n{kept}"
    );
    // the loading of a shear under way is the checkpoint's: a new rate is refused, not
    // written into config.toml and ignored
    let out = arcdem()
        .args(["resume", "--quiet", "--set", "test.inertial_number=0.0001"])
        .arg(&ext)
        .output()
        .unwrap();
    let err = refused(&out, "a new loading rate in a shear under way");
    assert!(
        err.contains("test.inertial_number") && err.contains("shearing"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(ext.join("config.toml")).unwrap(),
        kept
    );
    // a specimen consolidated at one σ3 is not sheared under another
    let mut other = vec!["run", "--quiet", "--set", &spec_file];
    other.extend(TINY);
    let out = arcdem()
        .args(&other)
        .args(["--set", "test.confining_pressure_kpa=100", "--out"])
        .arg(root.join("other-pressure"))
        .output()
        .unwrap();
    let err = refused(&out, "a specimen sheared under another σ3");
    assert!(err.contains("test.confining_pressure_kpa"), "{err}");
    let out = arcdem()
        .args(["resume", "--set", "test.max_axial_strain=0.03"])
        .arg(&ext)
        .output()
        .unwrap();
    assert_ok(&out);
    assert!(String::from_utf8_lossy(&out.stderr).contains("the physics is unchanged"));
    let longer = std::fs::read_to_string(ext.join("history.csv")).unwrap();
    let before: Vec<&str> = history
        .lines()
        .filter(|l| {
            l.split(',')
                .next()
                .and_then(|x| x.parse::<u64>().ok())
                .is_some_and(|step| step < steps - 3000)
        })
        .collect();
    assert!(before.len() > 5);
    let rows: Vec<&str> = longer.lines().skip(1).collect();
    assert_eq!(&rows[..before.len()], &before[..]);
    let last: f64 = rows
        .last()
        .unwrap()
        .split(',')
        .nth(2)
        .unwrap()
        .parse()
        .unwrap();
    assert!(last >= 0.03 - 1e-9, "extended run ends at ε1 = {last}");
    assert_eq!(json(ext.join("summary.json"))["max_axial_strain"], 0.03);
    // compared over the range both reached, the extended run has the shorter run's peaks (its
    // records to 2 % are the same; the table is read from history.csv, so to its precision), and
    // a group of two identical runs has sd 0
    let fig = root.join("cmp.png");
    let out = arcdem()
        .arg("compare")
        .arg(&full)
        .arg(&ext)
        .arg(&part)
        .args(["--group", "a", "--group", "b", "--group", "b", "--out"])
        .arg(&fig)
        .output()
        .unwrap();
    assert_ok(&out);
    let table = std::fs::read_to_string(root.join("cmp.csv")).unwrap();
    let mut rd = csv::Reader::from_reader(table.as_bytes());
    let head = rd.headers().unwrap().clone();
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    let get = |row: &csv::StringRecord, name: &str| -> f64 {
        let k = head.iter().position(|h| h == name).expect(name);
        row[k].parse().unwrap()
    };
    assert_eq!(rows.len(), 3);
    for row in &rows {
        assert!((get(row, "max_axial_strain") - 0.02).abs() < 1e-6);
        for (col, key) in [
            ("peak_stress_ratio", "peak_stress_ratio_wall"),
            ("peak_friction_angle_deg", "peak_friction_angle_wall_deg"),
            (
                "smoothed_peak_stress_ratio",
                "peak_stress_ratio_wall_smoothed",
            ),
            ("axial_strain_at_peak", "axial_strain_at_peak_wall"),
        ] {
            // history.csv holds the ratio to 6 significant digits
            let want = s[key].as_f64().unwrap();
            assert!((get(row, col) - want).abs() <= 1e-5 * want, "{col}");
        }
        let r = get(row, "mean_stress_ratio");
        assert!(r > 1.0 && r <= get(row, "peak_stress_ratio"));
    }
    assert!(get(&rows[1], "axial_strain_reached") >= 0.03 - 1e-9);
    let groups = std::fs::read_to_string(root.join("cmp_groups.csv")).unwrap();
    let mut rd = csv::Reader::from_reader(groups.as_bytes());
    let head = rd.headers().unwrap().clone();
    let rows: Vec<csv::StringRecord> = rd.records().map(|r| r.unwrap()).collect();
    assert_eq!(rows.len(), 2);
    assert_eq!((&rows[0][0], &rows[0][1], &rows[1][1]), ("a", "1", "2"));
    for stat in ["peak", "smoothed_peak", "mean"] {
        for part in ["sd", "diff", "diff_se"] {
            let k = head
                .iter()
                .position(|h| h == format!("{stat}_friction_angle_deg_{part}"))
                .unwrap();
            assert_eq!(&rows[1][k], "0", "{stat} {part}");
        }
    }
    // a range beyond the shorter run, or a group per folder missing, is refused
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
            .arg(&full)
            .arg(&ext)
            .args(bad)
            .arg("--out")
            .arg(&fig)
            .output()
            .unwrap();
        assert!(refused(&out, what).contains(flag));
    }
    // a run stopped after saving its specimen but before shearing's first checkpoint goes on
    // from specimen.json, which fixes the grains, the pack and the consolidation
    let cut = root.join("cut");
    std::fs::create_dir_all(&cut).unwrap();
    for f in ["config.toml", "job.json", "specimen.json"] {
        std::fs::copy(full.join(f), cut.join(f)).unwrap();
    }
    let out = arcdem()
        .args([
            "resume",
            "--quiet",
            "--set",
            "specimen.target_void_ratio=0.2",
        ])
        .arg(&cut)
        .output()
        .unwrap();
    let err = refused(&out, "a new void ratio for a saved specimen");
    assert!(
        err.contains("specimen.target_void_ratio") && err.contains("specimen.json"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(cut.join("config.toml")).unwrap(),
        std::fs::read(full.join("config.toml")).unwrap()
    );
    // a finished folder has nothing to resume
    let out = arcdem()
        .arg("resume")
        .arg("--quiet")
        .arg(&part)
        .output()
        .unwrap();
    assert!(refused(&out, "resuming a finished run").contains("nothing to resume"));
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn impossible_requests_fail_before_any_physics() {
    let dir = std::env::temp_dir().join(format!("arcdem-impossible-{}", std::process::id()));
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
        (vec!["test.boundary=\"flexible\""], "not implemented yet"),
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

#[test]
fn bad_input_names_the_key() {
    for (set, needle) in [
        ("particles.count=0", "particles.count"),
        ("test.max_axial_strain=0.9", "test.max_axial_strain"),
        ("test.ramp_strain=0.5", "test.ramp_strain"),
        ("test.local_damping=1.2", "test.local_damping"),
        ("specimen.nonsense=1", "specimen.nonsense"),
        ("particles.colour=3", "particles.colour"),
        ("contact.friction_deg=95", "contact.friction_deg"),
        ("pack.friction_deg=-1", "pack.friction_deg"),
        ("particles.aspect_ratio=-1", "particles.aspect_ratio"),
        ("contact.law.area_stiffness=-5", "contact.area_stiffness"),
    ] {
        let out = arcdem()
            .args([
                "run",
                "--quiet",
                "--out",
                "/nonexistent/never",
                "--set",
                set,
            ])
            .output()
            .unwrap();
        let err = refused(&out, &format!("--set {set}"));
        assert!(err.contains(needle), "--set {set}: {err}");
    }
    let dir = std::env::temp_dir().join(format!("arcdem-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("bad.toml");
    std::fs::write(&cfg, "version = 1\nseed = 1\nsurprise = true\n").unwrap();
    let out = arcdem()
        .args(["run", "--quiet"])
        .arg(&cfg)
        .output()
        .unwrap();
    assert!(refused(&out, "an unknown key").contains("surprise"));
    std::fs::remove_dir_all(&dir).ok();
}

/// A saved specimen keeps the law it was consolidated with and its grains: a config whose
/// [contact.law] or [particles] differs is refused (it would be ignored or half used), naming
/// the file and both.
#[test]
fn saved_specimen_with_another_law_or_other_grains_is_refused() {
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/data/oval10k.json.gz");
    let dir = std::env::temp_dir().join(format!("arcdem-law-{}", std::process::id()));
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
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn presets_print_and_bench_prints_json() {
    for preset in ["default", "paper"] {
        let out = arcdem().args(["config", preset]).output().unwrap();
        assert!(out.status.success());
        let v: toml::Value = toml::from_str(&String::from_utf8_lossy(&out.stdout)).unwrap();
        assert_eq!(v["version"].as_integer(), Some(1));
        for (section, key) in [
            ("specimen", "tilt_angle_deg"),
            ("test", "boundary"),
            ("test", "confining_pressure_kpa"),
            ("test", "max_axial_strain"),
        ] {
            assert!(
                v[section].get(key).is_some(),
                "{preset}: no {section}.{key}"
            );
        }
    }
    let paper =
        String::from_utf8_lossy(&arcdem().args(["config", "paper"]).output().unwrap().stdout)
            .to_string();
    assert!(paper.contains("count = 30000") && paper.contains("height_mm = 240.0"));
    let v = bench_json("disc10k", "20", "5");
    for k in [
        "workload",
        "particles",
        "steps",
        "threads",
        "particle_steps_per_second",
        "contacts_per_particle",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    // the shipped OVAL10K pack: the paper-size specimen, dense
    let o = bench_json("oval10k", "5", "1");
    assert_eq!(o["workload"], "oval10k");
    assert!(o["particles"].as_u64().unwrap() > 10_000);
    let zo = o["contacts_per_particle"].as_f64().unwrap();
    assert!((2.0..4.0).contains(&zo), "oval contacts per particle {zo}");
    assert_eq!(v["particles"], 10_000);
    let z = v["contacts_per_particle"].as_f64().unwrap();
    assert!(
        (2.5..3.6).contains(&z),
        "contacts per particle {z} (LAMMPS: 3.27 after warm-up)"
    );
}
