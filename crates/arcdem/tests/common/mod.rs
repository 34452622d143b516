//! What the CLI tests share: the binary, the shrunk config, and checks on a finished command and
//! on the files it wrote. The tests reach the CLI only through the binary and its files.
#![allow(dead_code)] // each test binary uses its own part of this module

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub fn arcdem() -> Command {
    Command::new(env!("CARGO_BIN_EXE_arcdem"))
}

/// The shrunk pipeline: a 300-particle master pack in a 25 mm container, a 17 × 17 mm specimen
/// (its up, mid and bottom masks hold a handful of particles: the minimum is lowered).
pub const TINY: [&str; 18] = [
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
    "--set",
    "masks.min_particles=3",
];

/// `args` followed by the TINY overrides.
pub fn tiny<'a>(args: &[&'a str]) -> Vec<&'a str> {
    let mut v = args.to_vec();
    v.extend(TINY);
    v
}

/// The command succeeded (its stderr otherwise).
pub fn assert_ok(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The command was refused: it exited with the CLI's error status 1 (a panic exits with 101 and
/// a crash with a signal; neither is a refusal) and an `error: ` line. Its stderr, the message
/// that says why. (Tightened: any failure passed, a panic whose text held the word looked for
/// included.)
pub fn refused(out: &Output, what: &str) -> String {
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(
        out.status.code(),
        Some(1),
        "should be refused with status 1: {what}\n{err}"
    );
    assert!(err.contains("error: "), "{what}: no error message: {err}");
    err
}

/// `arcdem ARGS --out DIR`, which must succeed.
pub fn run_ok(args: &[&str], dir: &Path) -> Output {
    let out = arcdem().args(args).arg("--out").arg(dir).output().unwrap();
    assert!(
        out.status.success(),
        "arcdem {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The axial strain (third column) of the last of history.csv's data rows.
pub fn last_axial_strain(rows: &[&str]) -> f64 {
    rows.last()
        .expect("history.csv has rows")
        .split(',')
        .nth(2)
        .expect("an axial_strain column")
        .parse()
        .expect("a number")
}

/// `arcdem ARGS --out DIR` that must stop at its `--stop-at-step` (exit status 3).
pub fn run_stopped(args: &[&str], dir: &Path) -> Output {
    let out = arcdem().args(args).arg("--out").arg(dir).output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(3),
        "arcdem {args:?} did not stop as asked: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

pub fn json(path: PathBuf) -> serde_json::Value {
    serde_json::from_str(
        &std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display())),
    )
    .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A JSON object's keys, sorted.
pub fn keys(v: &serde_json::Value) -> Vec<String> {
    let mut k: Vec<String> = v
        .as_object()
        .unwrap_or_else(|| panic!("not an object: {v}"))
        .keys()
        .cloned()
        .collect();
    k.sort();
    k
}

/// The object has exactly these keys (in any order).
pub fn assert_keys(v: &serde_json::Value, want: &[&str], what: &str) {
    let mut want: Vec<String> = want.iter().map(|s| s.to_string()).collect();
    want.sort();
    assert_eq!(keys(v), want, "{what}: keys");
}

/// The file is a PNG image of at least 100 × 100 pixels (its signature and IHDR header); an
/// empty or truncated file is not.
pub fn assert_png(path: &Path) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n") && &b[12..16] == b"IHDR",
        "{}: not a PNG",
        path.display()
    );
    let dim = |i: usize| u32::from_be_bytes(b[i..i + 4].try_into().unwrap());
    let (w, h) = (dim(16), dim(20));
    assert!(
        w >= 100 && h >= 100,
        "{}: a {w} × {h} image",
        path.display()
    );
}

/// A fresh, empty folder for one test: `arcdem-NAME-PID` in the temp folder. Folders of the same
/// name left behind by earlier runs of the tests whose process is gone are removed.
pub fn scratch(name: &str) -> PathBuf {
    let tmp = std::env::temp_dir();
    let prefix = format!("arcdem-{name}-");
    if Path::new("/proc/self").exists() {
        for e in std::fs::read_dir(&tmp).into_iter().flatten().flatten() {
            let file = e.file_name();
            let Some(pid) = file
                .to_str()
                .and_then(|f| f.strip_prefix(&prefix))
                .and_then(|p| p.parse::<u32>().ok())
            else {
                continue;
            };
            if !Path::new(&format!("/proc/{pid}")).exists() {
                std::fs::remove_dir_all(e.path()).ok();
            }
        }
    }
    let dir = tmp.join(format!("{prefix}{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Copies the files of folder `from` (not its subfolders) into a new folder `to`.
pub fn copy_files(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        if e.file_type().unwrap().is_file() {
            std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
        }
    }
}

/// A CSV file's header and rows.
pub fn read_csv(path: &Path) -> (csv::StringRecord, Vec<csv::StringRecord>) {
    let mut rd = csv::Reader::from_path(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let head = rd.headers().unwrap().clone();
    let rows = rd.records().map(|r| r.unwrap()).collect();
    (head, rows)
}

/// The value in column `name` of a CSV row, as a number.
pub fn field(head: &csv::StringRecord, row: &csv::StringRecord, name: &str) -> f64 {
    let k = head
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    row[k]
        .parse()
        .unwrap_or_else(|e| panic!("{name} = {:?}: {e}", &row[k]))
}

/// 64-bit FNV-1a, a checksum of a file's bytes for pinning it exactly (no dependency).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}
