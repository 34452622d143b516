//! Every key of the default config against hostile values (issue 15, "bad input"): each
//! `arcdem run --dry-run --set KEY=VALUE` is either accepted, or refused with exit status 1 and
//! a message naming the key — never a panic, never a message that leaves the user guessing
//! which key was wrong. `--dry-run` checks the config as a run would and writes nothing.
use std::process::Command;

const HOSTILE: [&str; 14] = [
    "-1",
    "0",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "1e-320",
    "\"\"",
    "\"abc\"",
    "[1, 2]",
    "{ a = 1 }",
    "true",
    "12345678901234567890",
];

/// The dotted keys of a TOML table (arrays and scalars are leaves).
fn keys(t: &toml::Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => keys(t, &key, out),
            _ => out.push(key),
        }
    }
}

#[test]
fn every_key_against_hostile_values_is_accepted_or_refused_by_name() {
    let text = Command::new(env!("CARGO_BIN_EXE_arcdem"))
        .args(["config", "default"])
        .output()
        .unwrap();
    let table: toml::Table = toml::from_str(&String::from_utf8_lossy(&text.stdout)).unwrap();
    let mut all = Vec::new();
    keys(&table, "", &mut all);
    assert!(all.len() > 40, "{} keys", all.len());
    let out = std::env::temp_dir().join(format!("arcdem-hostile-{}", std::process::id()));
    let (mut refused, mut accepted) = (0, 0);
    let mut bad = Vec::new();
    for key in &all {
        for v in HOSTILE {
            let r = Command::new(env!("CARGO_BIN_EXE_arcdem"))
                .args(["run", "--dry-run", "--quiet", "--set"])
                .arg(format!("{key}={v}"))
                .arg("--out")
                .arg(&out)
                .output()
                .unwrap();
            let err = String::from_utf8_lossy(&r.stderr);
            match r.status.code() {
                Some(0) => accepted += 1,
                Some(1) if err.contains(key.as_str()) => refused += 1,
                code => bad.push(format!("--set {key}={v}: exit {code:?}: {}", err.trim())),
            }
        }
    }
    assert!(
        !out.exists(),
        "a dry run must not leave a folder ({})",
        out.display()
    );
    assert!(
        bad.is_empty(),
        "{} of {} cases neither accepted nor refused by name:\n{}",
        bad.len(),
        all.len() * HOSTILE.len(),
        bad.join("\n")
    );
    assert!(refused > accepted, "{refused} refused, {accepted} accepted");
}
