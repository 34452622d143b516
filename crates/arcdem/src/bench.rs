//! `arcdem bench`: the standard workloads of shared/bench/README.md.
//! DISC10K: 10 000 discs (sphere masses, as LAMMPS gives them in 2D), linear spring–dashpot,
//! μ = 0.5, dt = 1 µs, gravity, four walls, from the settled pack shipped in `data/`.
//! OVAL10K: a dense pack of about 10 000 ovals of the paper's mix — by default the shipped one
//! (`data/oval10k.json.gz`, the paper preset's consolidated δ = 0° specimen), or `--from` a
//! saved specimen.json or pack.json — stepped as saved: its own
//! law, time step, walls and servo controls.
use crate::files::SavedWorld;
use anyhow::{bail, Context, Result};
use arcdem_core::boundary::Wall;
use arcdem_core::contact::law::{LawSpec, LinearSpringDashpot};
use arcdem_core::shape::Polyarc;
use arcdem_core::{Vec2, World, WorldParams};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

const DISC10K: &str = include_str!("../data/disc10k.txt");

#[derive(Serialize)]
pub struct BenchResult {
    pub workload: String,
    pub particles: usize,
    pub steps: u64,
    pub warmup_steps: u64,
    pub threads: usize,
    pub particle_steps_per_second: f64,
    pub contacts_per_particle: f64,
    pub wall_time_s: f64,
    pub neighbour_rebuilds: u64,
    /// Peak resident memory of the process (VmHWM, Linux) divided by the particle count (bytes);
    /// null where /proc is not available. Includes the program and the loaded input file.
    pub peak_memory_bytes_per_particle: Option<f64>,
}

/// Peak resident set size of this process (bytes), from /proc/self/status (Linux).
fn peak_rss() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

pub fn disc10k() -> Result<World> {
    let law = LawSpec::Linear(LinearSpringDashpot {
        normal_stiffness: 1e5,
        tangential_stiffness: 2e5 / 7.0,
        normal_damping: 9.5e4,
        tangential_damping: 4.75e4,
    });
    let params = WorldParams {
        gravity: Vec2::new(0.0, -9.81),
        dt: 1e-6,
        friction: 0.5,
        skin: 1e-4,
        ..Default::default()
    };
    let mut rows = Vec::new();
    for (ln, line) in DISC10K.lines().enumerate() {
        if line.starts_with('#') || line.trim().is_empty() {
            continue;
        }
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|t| t.parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .with_context(|| format!("disc10k.txt line {}", ln + 1))?;
        if v.len() != 6 {
            bail!("disc10k.txt line {}: expected 6 columns", ln + 1);
        }
        rows.push(v);
    }
    let shapes: Vec<Polyarc> = rows
        .iter()
        .map(|r| Polyarc::disc(0.5 * r[3]))
        .collect::<std::result::Result<_, _>>()?;
    let mut w = World::new(shapes, law.build().map_err(|e| anyhow::anyhow!(e))?, params);
    for (k, r) in rows.iter().enumerate() {
        let (d, rho) = (r[3], 7800.0);
        let m = rho * std::f64::consts::PI * d * d * d / 6.0;
        let i = w.add_particle_with_mass(k, Vec2::new(r[1], r[2]), 0.0, m, 0.4 * m * 0.25 * d * d);
        w.particles.vel[i] = Vec2::new(r[4], r[5]);
    }
    for (p, n) in [
        ((0.0, 0.0), (0.0, 1.0)),
        ((0.0, 0.24), (0.0, -1.0)),
        ((0.0, 0.0), (1.0, 0.0)),
        ((0.12, 0.0), (-1.0, 0.0)),
    ] {
        w.add_wall(Wall::new(Vec2::new(p.0, p.1), Vec2::new(n.0, n.1), 0.5));
    }
    Ok(w)
}

/// The OVAL10K pack shipped with arcdem: the consolidated δ = 0° specimen of the paper preset
/// (11 456 ovals of the paper's mix at σ3 = 200 kPa, default stiffness, gzipped).
const OVAL10K_GZ: &[u8] = include_bytes!("../data/oval10k.json.gz");

/// OVAL10K: a saved dense pack (`--from` a specimen.json or pack.json, gzipped or not), or the
/// shipped one.
pub fn oval10k(from: Option<&Path>) -> Result<World> {
    let (text, origin) = match from {
        Some(path) => (crate::files::read_text(path)?, path.display().to_string()),
        None => (
            crate::files::gunzip_text(OVAL10K_GZ).context("the shipped OVAL10K pack")?,
            "the shipped OVAL10K pack".to_string(),
        ),
    };
    let saved: SavedWorld<serde_json::Value> = SavedWorld::parse_any(&text, &origin)?;
    saved.world()
}

pub fn run(
    workload: &str,
    from: Option<&Path>,
    threads: usize,
    steps: u64,
    warmup: u64,
) -> Result<BenchResult> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    pool.install(|| {
        let mut w = match workload {
            "disc10k" => disc10k()?,
            "oval10k" => oval10k(from)?,
            other => bail!("--workload {other}: unknown (known: disc10k, oval10k)"),
        };
        for _ in 0..warmup {
            w.step().map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        let builds0 = w.neighbours.builds;
        let t = Instant::now();
        for _ in 0..steps {
            w.step().map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        let wall = t.elapsed().as_secs_f64();
        let contacts: usize = w
            .particles
            .contacts
            .iter()
            .map(|&c| c as usize)
            .sum::<usize>();
        let n = w.particles.len();
        Ok(BenchResult {
            workload: workload.to_string(),
            particles: n,
            steps,
            warmup_steps: warmup,
            threads,
            particle_steps_per_second: n as f64 * steps as f64 / wall,
            contacts_per_particle: contacts as f64 / n as f64,
            wall_time_s: wall,
            neighbour_rebuilds: w.neighbours.builds - builds0,
            peak_memory_bytes_per_particle: peak_rss().map(|b| b / n as f64),
        })
    })
}
