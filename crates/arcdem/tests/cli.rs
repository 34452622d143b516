//! The CLI end to end: the default config parses and runs (shrunk), bad input fails early with
//! a message naming the key, and the benchmark prints its JSON keys.
use std::process::Command;

fn arcdem() -> Command {
    Command::new(env!("CARGO_BIN_EXE_arcdem"))
}

#[test]
fn small_demo_writes_every_output() {
    let dir = std::env::temp_dir().join(format!("arcdem-cli-{}", std::process::id()));
    let out = arcdem()
        .args(["run", "--quiet", "--out"])
        .arg(&dir)
        .args([
            "--set",
            "particles.count=60",
            "--set",
            "container.width_mm=16",
            "--set",
            "run.max_time_s=0.03",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "config.toml",
        "history.csv",
        "particles.csv",
        "summary.json",
        "pack.png",
    ] {
        assert!(dir.join(f).is_file(), "missing {f}");
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["particles"], 60);
    assert!(s["simulated_time_s"].as_f64().unwrap() > 0.0);
    let rows = std::fs::read_to_string(dir.join("particles.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows, 61);
    // the resolved config is itself a valid config that runs
    let again = arcdem()
        .args(["run", "--quiet", "--out"])
        .arg(dir.join("again"))
        .arg(dir.join("config.toml"))
        .args(["--set", "run.max_time_s=0.001"])
        .output()
        .unwrap();
    assert!(
        again.status.success(),
        "{}",
        String::from_utf8_lossy(&again.stderr)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_input_names_the_key() {
    for (set, needle) in [
        ("particles.count=0", "particles.count"),
        ("particles.colour=3", "particles.colour"),
        ("contact.friction_deg=95", "contact.friction_deg"),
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
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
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
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("surprise"));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn config_default_round_trips_and_bench_prints_json() {
    let out = arcdem().args(["config", "default"]).output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("version = 1"));
    let out = arcdem()
        .args([
            "bench",
            "--workload",
            "disc10k",
            "--steps",
            "20",
            "--warmup",
            "5",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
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
    assert_eq!(v["particles"], 10_000);
    let z = v["contacts_per_particle"].as_f64().unwrap();
    assert!(
        (2.5..3.6).contains(&z),
        "contacts per particle {z} (LAMMPS: 3.27 after warm-up)"
    );
}
