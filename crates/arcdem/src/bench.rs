//! `arcdem bench`: the standard workloads of shared/bench/README.md.
//! DISC10K: 10 000 discs (sphere masses, as LAMMPS gives them in 2D), linear spring–dashpot,
//! μ = 0.5, dt = 1 µs, gravity, four walls, from the settled pack shipped in `data/`.
//! OVAL10K: a dense pack of about 10 000 ovals of the paper's mix — by default the shipped one
//! (`data/oval10k.json.gz`, the paper preset's consolidated δ = 0° specimen), or `--from` a
//! saved specimen.json or pack.json — stepped as saved: its own
//! law, time step, walls and servo controls.
use crate::files::SavedWorld;
use anyhow::{bail, Context, Result};
use arcdem_core::boundary::{AxisControl, Wall};
use arcdem_core::contact::law::{LawSpec, LinearSpringDashpot};
use arcdem_core::shape::Polyarc;
use arcdem_core::world::StageSeconds;
use arcdem_core::{Vec2, World, WorldParams};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

const DISC10K: &str = include_str!("../data/disc10k.txt");
const DISC1K: &str = include_str!("../data/disc1k.txt");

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
    /// [`World::state_hash`] after the last step, as 16 hex digits: equal for two builds or
    /// thread counts that computed the same bits (an optimisation must not change it).
    pub state_hash: String,
    /// [`World::state_hash`] of the workload as loaded, before the warm-up: which pack ran
    /// (the names of the generated packs have changed meaning before, e.g. oval1k at
    /// 976cba7). Different hashes: different packs. The law, time step and other parameters
    /// are not all in the hash, so equal hashes say the same pack, not the same run.
    pub initial_state_hash: String,
    /// The instruction set the binary was built for: `x86-64-v3` (AVX2 and FMA, the project's
    /// `.cargo/config.toml`) or `baseline` (any CPU of its architecture).
    pub build_target: &'static str,
    /// Over the timed steps, the share of the machine's CPU time (all CPUs, /proc/stat) that
    /// the hypervisor gave to others ("steal") and that was idle; null where /proc/stat is not
    /// available. A virtual machine's steal and a busy neighbour are what make rates swing
    /// from run to run: a run with a steal share of a few per cent is not a fair sample.
    pub host_steal_fraction: Option<f64>,
    pub cpu_idle_fraction: Option<f64>,
    /// The mean wall-clock time per timed step of each stage of the step (s), in the step's
    /// order ([`arcdem_core::world::StepStage`]): where the time goes, and which stages gain from a
    /// thread.
    pub phase_seconds_per_step: StageSeconds,
}

/// The machine's CPU time so far, from the `cpu` line of /proc/stat (Linux), in clock
/// ticks: (total of user … steal, idle + iowait, steal).
fn cpu_ticks() -> Option<(u64, u64, u64)> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let line = stat.lines().find(|l| l.starts_with("cpu "))?;
    let v: Vec<u64> = line
        .split_whitespace()
        .skip(1)
        .map(|t| t.parse().ok())
        .collect::<Option<_>>()?;
    // user nice system idle iowait irq softirq steal (guest time is inside user)
    let (idle, steal) = (v.get(3)? + v.get(4)?, *v.get(7)?);
    Some((v.iter().take(8).sum(), idle, steal))
}

/// (steal, idle) shares of the CPU time between two [`cpu_ticks`] readings, each in [0, 1];
/// none when no tick passed (a run shorter than a clock tick) or a counter went back (the
/// kernel lets iowait, and on some hypervisors idle and steal, decrease).
fn cpu_shares(
    a: Option<(u64, u64, u64)>,
    b: Option<(u64, u64, u64)>,
) -> (Option<f64>, Option<f64>) {
    let (Some(a), Some(b)) = (a, b) else {
        return (None, None);
    };
    match (
        b.0.checked_sub(a.0),
        b.1.checked_sub(a.1),
        b.2.checked_sub(a.2),
    ) {
        (Some(total), Some(idle), Some(steal)) if total > 0 => {
            let share = |x: u64| (x as f64 / total as f64).clamp(0.0, 1.0);
            (Some(share(steal)), Some(share(idle)))
        }
        _ => (None, None),
    }
}

/// The instruction set this binary was built for (see [`BenchResult::build_target`]).
pub fn build_target() -> &'static str {
    if cfg!(all(
        target_arch = "x86_64",
        target_feature = "avx2",
        target_feature = "fma"
    )) {
        "x86-64-v3"
    } else {
        "baseline"
    }
}

/// Peak resident set size of this process (bytes), from /proc/self/status (Linux).
fn peak_rss() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

/// DISC10K's contact law: LAMMPS `gran/hooke/history` with k_n = 10⁵ N/m, k_t = 2/7 k_n,
/// γ_n = 9.5 × 10⁴ 1/s, γ_t = γ_n / 2.
fn disc10k_law() -> LawSpec {
    LawSpec::Linear(LinearSpringDashpot {
        normal_stiffness: 1e5,
        tangential_stiffness: 2e5 / 7.0,
        normal_damping: 9.5e4,
        tangential_damping: 4.75e4,
    })
}

pub fn disc10k() -> Result<World> {
    disc_pack(DISC10K, "disc10k.txt")
}

/// DISC1K: 1 000 discs settled under gravity, shipped in `data/disc1k.txt` (made by
/// `scripts/make_small_packs.sh`: DISC10K's lowest tenth, `disc1k-cut`, stepped until still).
pub fn disc1k() -> Result<World> {
    disc_pack(DISC1K, "disc1k.txt")
}

/// A disc pack in DISC10K's text format: a header `# … box x0 x1 y0 y1` (the four walls, m),
/// then one row per disc `id x y diameter vx vy` (SI), steel discs with sphere masses, at rest
/// in angle and spin, no springs; DISC10K's law, time step, gravity, friction and skin.
fn disc_pack(text: &str, origin: &str) -> Result<World> {
    let law = disc10k_law();
    let params = WorldParams {
        gravity: Vec2::new(0.0, -9.81),
        dt: 1e-6,
        friction: 0.5,
        skin: 1e-4,
        ..Default::default()
    };
    let mut rows = Vec::new();
    let mut walls = None;
    for (ln, line) in text.lines().enumerate() {
        if let Some(head) = line.strip_prefix('#') {
            let mut words = head.split_whitespace();
            if words.any(|w| w == "box") {
                let v: Vec<f64> = words
                    .map(|t| t.parse::<f64>())
                    .collect::<std::result::Result<_, _>>()
                    .with_context(|| format!("{origin} line {}: box x0 x1 y0 y1", ln + 1))?;
                if v.len() != 4 || v[1] <= v[0] || v[3] <= v[2] {
                    bail!("{origin} line {}: expected box x0 x1 y0 y1", ln + 1);
                }
                walls = Some([v[0], v[1], v[2], v[3]]);
            }
            continue;
        }
        if line.trim().is_empty() {
            continue;
        }
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|t| t.parse::<f64>())
            .collect::<std::result::Result<_, _>>()
            .with_context(|| format!("{origin} line {}", ln + 1))?;
        if v.len() != 6 {
            bail!("{origin} line {}: expected 6 columns", ln + 1);
        }
        rows.push(v);
    }
    let [x0, x1, y0, y1] =
        walls.with_context(|| format!("{origin}: no `box x0 x1 y0 y1` header"))?;
    if rows.is_empty() {
        bail!("{origin}: no discs");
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
        ((x0, y0), (0.0, 1.0)),
        ((x0, y1), (0.0, -1.0)),
        ((x0, y0), (1.0, 0.0)),
        ((x1, y0), (-1.0, 0.0)),
    ] {
        w.add_wall(Wall::new(Vec2::new(p.0, p.1), Vec2::new(n.0, n.1), 0.5));
    }
    Ok(w)
}

/// The box of `world`'s walls whose normals are +x, −x, +y, −y: [x0, x1, y0, y1] (m);
/// `what` names the caller in the error for a missing wall.
fn wall_box(world: &World, what: &str) -> Result<[f64; 4]> {
    let find = |n: Vec2| {
        world
            .walls
            .iter()
            .find(|w| (w.normal - n).norm() < 1e-9)
            .map(|w| w.point)
            .with_context(|| format!("{what} needs a wall with normal ({}, {})", n.x, n.y))
    };
    let (x0, x1) = (find(Vec2::new(1.0, 0.0))?.x, find(Vec2::new(-1.0, 0.0))?.x);
    let (y0, y1) = (find(Vec2::new(0.0, 1.0))?.y, find(Vec2::new(0.0, -1.0))?.y);
    Ok([x0, x1, y0, y1])
}

/// `world` (all discs, four walls ±x, ±y) in [`disc_pack`]'s text format, positions and
/// velocities to the last bit (angles, spins and springs are not kept).
fn disc_pack_text(world: &World, name: &str) -> Result<String> {
    let [x0, x1, y0, y1] = wall_box(world, "a disc pack")?;
    let p = &world.particles;
    let mut out =
        format!("# {name}: id x y diameter vx vy (SI). box {x0:e} {x1:e} {y0:e} {y1:e}\n");
    for i in 0..p.len() {
        let shape = &world.shapes[p.shape[i] as usize];
        if !shape.is_disc() {
            bail!("particle {i} is not a disc: a disc pack holds discs only");
        }
        let d = 2.0 * shape.arcs()[0].radius;
        let (x, v) = (p.pos[i], p.vel[i]);
        out.push_str(&format!(
            "{} {:e} {:e} {:e} {:e} {:e}\n",
            i + 1,
            x.x,
            x.y,
            d,
            v.x,
            v.y
        ));
    }
    Ok(out)
}

/// The OVAL10K pack shipped with arcdem: the consolidated δ = 0° specimen of the paper preset
/// (11 456 ovals of the paper's mix at σ3 = 200 kPa, default stiffness, gzipped).
const OVAL10K_GZ: &[u8] = include_bytes!("../data/oval10k.json.gz");

/// OVAL1K, shipped: OVAL10K's lowest tenth (`oval1k-cut`, 1 146 ovals) stepped until its lid
/// carries its 200 kPa again (made by `scripts/make_small_packs.sh`, gzipped).
const OVAL1K_GZ: &[u8] = include_bytes!("../data/oval1k.json.gz");

/// A saved oval pack: `--from`'s, or the shipped OVAL10K.
fn oval_saved(from: Option<&Path>) -> Result<SavedWorld<serde_json::Value>> {
    match from {
        Some(path) => {
            SavedWorld::parse_any(&crate::files::read_text(path)?, &path.display().to_string())
        }
        None => SavedWorld::parse_any(
            &crate::files::gunzip_text(OVAL10K_GZ).context("the shipped OVAL10K pack")?,
            "the shipped OVAL10K pack",
        ),
    }
}

/// The standard workloads: the two base packs, their small settled packs and their tiled
/// copies; `disc1k-cut` and `oval1k-cut` are the raw lowest tenths the small packs were made
/// from.
pub const WORKLOADS: &str =
    "disc1k, disc10k, disc100k, disc1m, oval1k, oval10k, oval100k, oval1m, disc1k-cut, oval1k-cut";

/// A workload and, for ovals, the saved pack it came from (its mix and law, for `--save`).
struct Workload {
    world: World,
    saved: Option<SavedWorld<serde_json::Value>>,
}

/// A workload by name: `disc10k`/`oval10k`, the shipped small packs (`disc1k`, `oval1k`),
/// the raw lowest tenth of a base (`disc1k-cut`, `oval1k-cut`, see [`lowest_tenth`]), or a
/// base tiled into 10 or 100 copies (`disc100k`, `disc1m`: DISC10K in a row, its gravity kept;
/// `oval100k`, `oval1m`: OVAL10K in 5 × 2 and 10 × 10; see [`tiled`]).
fn load(name: &str, from: Option<&Path>) -> Result<Workload> {
    let disc = |world| Workload { world, saved: None };
    if from.is_some() && !matches!(name, "oval10k" | "oval100k" | "oval1m" | "oval1k-cut") {
        bail!(
            "--from applies to oval10k, oval100k, oval1m and oval1k-cut (the pack they are \
             made of), not to --workload {name}{}",
            if name == "oval1k" {
                " (oval1k is the shipped settled pack; the lowest tenth of a pack of yours is \
                 oval1k-cut --from)"
            } else {
                ""
            }
        );
    }
    let oval = |make: &dyn Fn(World, &LawSpec) -> Result<World>| -> Result<Workload> {
        let saved = oval_saved(from)?;
        let world = make(saved.world()?, &saved.law)?;
        Ok(Workload {
            world,
            saved: Some(saved),
        })
    };
    Ok(match name {
        "disc1k" => disc(disc1k()?),
        "disc10k" => disc(disc10k()?),
        "disc100k" => disc(tiled(&disc10k()?, &disc10k_law(), 10, 1)?),
        "disc1m" => disc(tiled(&disc10k()?, &disc10k_law(), 100, 1)?),
        "disc1k-cut" => disc(lowest_tenth(&disc10k()?, &disc10k_law())?),
        "oval1k" => {
            let saved = SavedWorld::parse_any(
                &crate::files::gunzip_text(OVAL1K_GZ).context("the shipped OVAL1K pack")?,
                "the shipped OVAL1K pack",
            )?;
            Workload {
                world: saved.world()?,
                saved: Some(saved),
            }
        }
        "oval10k" => oval(&|w, _| Ok(w))?,
        "oval100k" => oval(&|w, law| tiled(&w, law, 5, 2))?,
        "oval1m" => oval(&|w, law| tiled(&w, law, 10, 10))?,
        "oval1k-cut" => oval(&|w, law| lowest_tenth(&w, law))?,
        other => bail!("--workload {other}: unknown (known: {WORKLOADS})"),
    })
}

/// `base` copied `nx` × `ny` times side by side, seam to seam, inside four fixed walls around
/// the whole (the base's box: its walls whose normals are ±x and ±y). Every other copy is the
/// base's mirror image (across x in odd columns, across y in odd rows), so a seam meets the
/// mirror image of the wall face it replaces: particles that touched the wall touch their own
/// twins there, by twice the wall penetration, and nothing slides into the gaps of an unlike
/// face (plain copies side by side let a settled gravity pack rearrange at every seam and lose
/// a fifth of its contacts within 1 000 steps). Springs between particles are copied (their
/// sign turned with the tangent in mirrored copies); wall springs start at zero. The mirror
/// maps angles as shapes symmetric about their body axes need (discs, the ovals of the mix).
/// Built in about a second for a million particles, never shipped.
pub fn tiled(base: &World, law: &LawSpec, nx: usize, ny: usize) -> Result<World> {
    let st = base.state();
    let [x0, x1, y0, y1] = wall_box(base, "tiling")?;
    let (w, h) = (x1 - x0, y1 - y0);
    let n = st.particles.x.len();
    let mut out = st.clone();
    let p = &mut out.particles;
    for v in [
        &mut p.x,
        &mut p.y,
        &mut p.angle,
        &mut p.vx,
        &mut p.vy,
        &mut p.omega,
        &mut p.mass,
        &mut p.inertia,
        &mut p.external_fx,
        &mut p.external_fy,
        &mut p.external_torque,
    ] {
        v.clear();
    }
    p.shape.clear();
    out.pairs.clear();
    out.pair_history.clear();
    out.wall_history.clear();
    let q = &st.particles;
    for cy in 0..ny {
        for cx in 0..nx {
            let k = ((cy * nx + cx) * n) as u32;
            // copy (cx, cy) is the base mirrored across x for odd cx and across y for odd cy,
            // so that each seam meets the mirror image of the wall face it replaces
            let (fx, fy) = (cx % 2 == 1, cy % 2 == 1);
            let (ox, oy) = (x0 + cx as f64 * w, y0 + cy as f64 * h);
            let sx = |x: f64| if fx { ox + (x1 - x) } else { ox + (x - x0) };
            let sy = |y: f64| if fy { oy + (y1 - y) } else { oy + (y - y0) };
            // a mirror reverses the sense of rotation and of every tangent
            let turn = if fx != fy { -1.0 } else { 1.0 };
            p.shape.extend(&q.shape);
            p.x.extend(q.x.iter().map(|&x| sx(x)));
            p.y.extend(q.y.iter().map(|&y| sy(y)));
            p.angle.extend(q.angle.iter().map(|&a| match (fx, fy) {
                (false, false) => a,
                (true, false) => std::f64::consts::PI - a,
                (false, true) => -a,
                (true, true) => a + std::f64::consts::PI,
            }));
            p.vx.extend(q.vx.iter().map(|&v| if fx { -v } else { v }));
            p.vy.extend(q.vy.iter().map(|&v| if fy { -v } else { v }));
            p.omega.extend(q.omega.iter().map(|&o| turn * o));
            p.mass.extend(&q.mass);
            p.inertia.extend(&q.inertia);
            p.external_fx
                .extend(q.external_fx.iter().map(|&f| if fx { -f } else { f }));
            p.external_fy
                .extend(q.external_fy.iter().map(|&f| if fy { -f } else { f }));
            p.external_torque
                .extend(q.external_torque.iter().map(|&t| turn * t));
            out.pairs
                .extend(st.pairs.iter().map(|&[a, b]| [a + k, b + k]));
            out.pair_history
                .extend(st.pair_history.iter().map(|&hst| turn * hst));
        }
    }
    let friction = base.walls.first().map_or(0.0, |w| w.friction);
    out.walls = vec![
        Wall::new(Vec2::new(x0, y0), Vec2::new(0.0, 1.0), friction),
        Wall::new(
            Vec2::new(x0, y0 + ny as f64 * h),
            Vec2::new(0.0, -1.0),
            friction,
        ),
        Wall::new(Vec2::new(x0, y0), Vec2::new(1.0, 0.0), friction),
        Wall::new(
            Vec2::new(x0 + nx as f64 * w, y0),
            Vec2::new(-1.0, 0.0),
            friction,
        ),
    ];
    World::from_state(
        base.shapes.clone(),
        law.build().map_err(|e| anyhow::anyhow!(e))?,
        &out,
    )
    .map_err(|e| anyhow::anyhow!("tiled state: {e}"))
}

/// The lowest tenth of `base` (the ⌈n/10⌉ particles whose centres are lowest, ties by index,
/// in their order), with their springs (between them and with the walls), in the base's box:
/// the base's bottom layer, its contacts as they were, its floor and side walls where they
/// were. A servo lid (OVAL10K's) is lowered onto the layer's highest point and pushes with its
/// old target plus the weight of the particles left out, and a lateral wall's servo target is
/// scaled with the height between the lid and the floor (the same stress). A lid without a
/// servo far above a free surface (DISC10K's) stays fixed at a tenth of its height above the
/// floor, where it is still clear of the layer: the layer is then a pack under gravity alone;
/// any other lid without a servo (a platen that held the pack, as in a checkpoint of the
/// shear) is refused: what it carried is not saved.
/// The layer is not settled when it is built: cut loose from the load above it springs back
/// and rearranges for tens of thousands of steps. The workloads `disc1k-cut`/`oval1k-cut`;
/// the shipped `disc1k`/`oval1k` are these layers stepped until still
/// (`scripts/make_small_packs.sh`, docs/performance.md, "Benchmark workloads").
pub fn lowest_tenth(base: &World, law: &LawSpec) -> Result<World> {
    let st = base.state();
    let n = st.particles.x.len();
    let keep = n.div_ceil(10);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| {
        st.particles.y[a]
            .total_cmp(&st.particles.y[b])
            .then(a.cmp(&b))
    });
    let mut kept = order[..keep].to_vec();
    kept.sort_unstable();
    // old index → new index (u32::MAX: left out)
    let mut new_id = vec![u32::MAX; n];
    for (k, &i) in kept.iter().enumerate() {
        new_id[i] = k as u32;
    }
    let mut out = st.clone();
    let (p, q) = (&mut out.particles, &st.particles);
    let pick = |v: &[f64]| kept.iter().map(|&i| v[i]).collect::<Vec<f64>>();
    p.x = pick(&q.x);
    p.y = pick(&q.y);
    p.angle = pick(&q.angle);
    p.vx = pick(&q.vx);
    p.vy = pick(&q.vy);
    p.omega = pick(&q.omega);
    p.mass = pick(&q.mass);
    p.inertia = pick(&q.inertia);
    p.external_fx = pick(&q.external_fx);
    p.external_fy = pick(&q.external_fy);
    p.external_torque = pick(&q.external_torque);
    p.shape = kept.iter().map(|&i| q.shape[i]).collect();
    out.pairs.clear();
    out.pair_history.clear();
    for (&[a, b], &h) in st.pairs.iter().zip(&st.pair_history) {
        let (a, b) = (new_id[a as usize], new_id[b as usize]);
        if a != u32::MAX && b != u32::MAX {
            out.pairs.push([a, b]);
            out.pair_history.push(h);
        }
    }
    out.wall_history.retain_mut(|h| {
        h.particle = new_id[h.particle as usize];
        h.particle != u32::MAX
    });
    // the highest point of the layer: y + h(π/2 − θ), h the shape's support function
    let top = kept
        .iter()
        .map(|&i| {
            let shape = &base.shapes[q.shape[i] as usize];
            q.y[i] + shape.support(std::f64::consts::FRAC_PI_2 - q.angle[i])
        })
        .fold(f64::NEG_INFINITY, f64::max);
    let left_out_weight: f64 = (0..n)
        .filter(|&i| new_id[i] == u32::MAX)
        .map(|i| -q.mass[i] * st.params.gravity.y)
        .sum();
    let along = |n: Vec2| move |w: &Wall| (w.normal - n).norm() < 1e-9;
    let floor = (out.walls.iter().find(|w| along(Vec2::new(0.0, 1.0))(w)))
        .context("the lowest tenth needs a floor (normal (0, 1))")?
        .point
        .y;
    let lid = (out
        .walls
        .iter_mut()
        .find(|w| along(Vec2::new(0.0, -1.0))(w)))
    .context("the lowest tenth needs a top wall (normal (0, −1))")?;
    let largest = base.largest_bounding_radius();
    let height_ratio = (top - floor) / (lid.point.y - floor);
    match lid.normal_control {
        AxisControl::Servo {
            target,
            relaxation,
            max_speed,
            memory,
        } => {
            lid.point.y = top;
            lid.velocity = Vec2::ZERO;
            lid.normal_feed_forward = 0.0;
            lid.normal_control = AxisControl::Servo {
                target: target + left_out_weight,
                relaxation,
                max_speed,
                memory,
            };
        }
        AxisControl::Velocity { .. } => {
            let tenth = floor + (lid.point.y - floor) * keep as f64 / n as f64;
            lid.velocity = Vec2::ZERO;
            lid.normal_feed_forward = 0.0;
            if tenth > top + 2.0 * largest {
                // a lid far above a free surface (DISC10K's) stays so: fixed, at the same
                // share of the height above the floor (a tenth); the layer becomes a pack
                // under gravity alone with its own free surface
                lid.point.y = tenth;
                lid.normal_control = AxisControl::Velocity { speed: 0.0 };
            } else {
                // a prescribed lid that held the pack (a sheared checkpoint's platen): what it
                // carried is not saved, so no servo target would bring the layer back under
                // its load (with none, the released layer flies apart)
                bail!(
                    "the lowest tenth needs a top wall that is a servo wall or fixed far above \
                     the pack; this one is velocity-controlled and within reach of it (a specimen \
                     or pack file has a servo lid, a checkpoint of the shear does not)"
                );
            }
        }
    }
    for w in out.walls.iter_mut().filter(|w| w.normal.x.abs() > 0.5) {
        if let AxisControl::Servo { target, .. } = &mut w.normal_control {
            *target *= height_ratio;
        }
    }
    World::from_state(
        base.shapes.clone(),
        law.build().map_err(|e| anyhow::anyhow!(e))?,
        &out,
    )
    .map_err(|e| anyhow::anyhow!("lowest tenth: {e}"))
}

/// The coordination number Z: each particle's contact count (walls included), averaged.
fn contacts_per_particle(w: &World) -> f64 {
    let c: usize = w.particles.contacts.iter().map(|&c| c as usize).sum();
    c as f64 / w.particles.len() as f64
}

/// Step `workload` `warmup` steps untimed, then `steps` timed; with `save`, write its final
/// state there ([`save_pack`]).
pub fn run(
    workload: &str,
    from: Option<&Path>,
    threads: usize,
    steps: u64,
    warmup: u64,
    save: Option<&Path>,
) -> Result<BenchResult> {
    if steps == 0 {
        bail!("--steps 0: at least one timed step is needed for a rate");
    }
    if let Some(path) = save.filter(|p| p.extension().is_some_and(|e| e == "gz")) {
        if workload.starts_with("disc") {
            bail!(
                "--save {}: a disc pack is written as text (disc10k.txt's format); give a \
                 name that does not end in .gz",
                path.display()
            );
        }
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()?;
    pool.install(|| {
        let mut wl = load(workload, from)?;
        let w = &mut wl.world;
        let initial_state_hash = format!("{:016x}", w.state_hash());
        for _ in 0..warmup {
            w.step().map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        let builds0 = w.neighbours.builds;
        w.set_phase_timing(true);
        let ticks0 = cpu_ticks();
        let t = Instant::now();
        for _ in 0..steps {
            w.step().map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        let wall = t.elapsed().as_secs_f64();
        let (steal, idle) = cpu_shares(ticks0, cpu_ticks());
        let n = w.particles.len();
        let result = BenchResult {
            workload: workload.to_string(),
            particles: n,
            steps,
            warmup_steps: warmup,
            threads,
            particle_steps_per_second: n as f64 * steps as f64 / wall,
            contacts_per_particle: contacts_per_particle(w),
            wall_time_s: wall,
            neighbour_rebuilds: w.neighbours.builds - builds0,
            peak_memory_bytes_per_particle: peak_rss().map(|b| b / n as f64),
            state_hash: format!("{:016x}", w.state_hash()),
            initial_state_hash,
            build_target: build_target(),
            host_steal_fraction: steal,
            cpu_idle_fraction: idle,
            phase_seconds_per_step: w.phase_times().copied().unwrap_or_default().per_step(),
        };
        if let Some(path) = save {
            save_pack(workload, &wl, warmup + steps, path)?;
            eprintln!("{}", stillness(&wl.world));
        }
        Ok(result)
    })
}

/// Write a workload's state to `path`: the disc workloads in DISC10K's text format
/// ([`disc_pack`]: positions and velocities; angles, spins and springs are dropped), the
/// ovals as a saved world (format `arcdem-bench-pack`, its springs, walls and servo controls kept,
/// gzipped when the name ends in `.gz`), which `--from` and the shipped `oval1k` read.
fn save_pack(name: &str, wl: &Workload, stepped: u64, path: &Path) -> Result<()> {
    let made_by = format!("arcdem bench --workload {name}, {stepped} steps");
    match &wl.saved {
        None => {
            // (a .gz name was refused by `run` before the first step)
            let label = name.trim_end_matches("-cut").to_uppercase();
            let text = disc_pack_text(&wl.world, &format!("{label} ({made_by})"))?;
            crate::output::write_atomic(path, text.as_bytes())
        }
        Some(saved) => SavedWorld::capture(
            "arcdem-bench-pack",
            &wl.world,
            &saved.mix,
            &saved.law,
            serde_json::json!({ "made_by": made_by }),
        )
        .save(path),
    }
    .with_context(|| format!("--save {}", path.display()))
}

/// The speed of the fastest particle (m/s).
fn max_speed(w: &World) -> f64 {
    w.particles.vel.iter().map(|v| v.norm()).fold(0.0, f64::max)
}

/// How still a pack is: its fastest particle, its kinetic energy, and what each servo wall
/// carries against its target.
fn stillness(w: &World) -> String {
    let vmax = max_speed(w);
    let mut s = format!(
        "saved: {} particles, fastest {vmax:.3e} m/s, kinetic energy {:.3e} (J/m; J for the \
         disc packs' sphere masses)",
        w.particles.len(),
        w.kinetic_energy()
    );
    for wall in &w.walls {
        if let AxisControl::Servo { target, .. } = wall.normal_control {
            s.push_str(&format!(
                "; wall ({:+.0}, {:+.0}) carries {:.4e} N/m of {target:.4e}",
                wall.normal.x,
                wall.normal.y,
                wall.normal_force()
            ));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn workload(name: &str, from: Option<&Path>) -> Result<World> {
        Ok(load(name, from)?.world)
    }

    /// One copy is the base itself, bit for bit.
    #[test]
    fn a_single_tile_is_the_base() {
        let mut base = disc10k().unwrap();
        let mut one = tiled(&base, &disc10k_law(), 1, 1).unwrap();
        for _ in 0..200 {
            base.step().unwrap();
            one.step().unwrap();
        }
        assert_eq!(base.state_hash(), one.state_hash());
    }

    /// A mirrored copy is the base's mirror image: particle k of the copy beside the base sits
    /// at the base particle's mirror position, and after some steps it still does (to
    /// round-off: the sums run in another order).
    #[test]
    fn the_copy_beside_the_base_is_its_mirror_image() {
        let base = disc10k().unwrap();
        let mut two = tiled(&base, &disc10k_law(), 2, 1).unwrap();
        let n = base.particles.len();
        for _ in 0..200 {
            two.step().unwrap();
        }
        let worst = (0..n)
            .map(|i| {
                let (a, b) = (two.particles.pos[i], two.particles.pos[n + i]);
                ((0.24 - b.x) - a.x).abs().max((b.y - a.y).abs())
            })
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "mirror symmetry broken by {worst} m");
    }

    /// Copies side by side are nearly as quiet as the base: the seams add no deep overlaps (the
    /// runaway check would stop the run) and the coordination number stays that of the base.
    #[test]
    fn tiled_copies_of_disc10k_behave_like_the_base() {
        let mut base = disc10k().unwrap();
        let mut copies = tiled(&base, &disc10k_law(), 3, 1).unwrap();
        assert_eq!(copies.particles.len(), 3 * base.particles.len());
        assert_eq!(copies.walls.len(), 4);
        assert!(
            (copies.walls[3].point.x - 0.36).abs() < 1e-12,
            "the right wall closes the third copy"
        );
        for _ in 0..50 {
            base.step().unwrap();
            copies.step().unwrap();
        }
        let (zb, zc) = (contacts_per_particle(&base), contacts_per_particle(&copies));
        assert!(
            (zc - zb).abs() < 0.05 * zb,
            "Z: base {zb:.3}, copies {zc:.3}"
        );
        let (vmax, vbase) = (max_speed(&copies), max_speed(&base));
        // the seams' overlaps kick a few particles (measured: 19 mm/s against the base's
        // 6.3 mm/s after 50 steps), far from a rebuild every step (skin 0.1 mm in 50 µs)
        assert!(
            vmax <= 4.0 * vbase,
            "the copies stay quiet: max speed {vmax} m/s, base {vbase} m/s"
        );
    }

    /// The lowest tenth is the base's bottom layer: a tenth of the particles (rounded up),
    /// none above any left out, their springs kept; OVAL10K's servo lid lowered onto its
    /// highest point (checked against the outlines) carrying the weight left out plus its old
    /// target (the side walls' targets scaled with the height, the floor's kept); DISC10K's
    /// fixed lid kept fixed at a tenth of its height. Stepped (20 000 steps of discs, 5 000 of
    /// ovals, for time), the layer does not run away and the discs get back most of their
    /// contacts.
    #[test]
    fn the_lowest_tenth_is_the_bottom_layer_of_the_base() {
        let wall = |w: &World, ny: f64| w.walls.iter().find(|w| w.normal.y == ny).unwrap().clone();
        let side = |w: &World| w.walls.iter().find(|w| w.normal.x > 0.5).unwrap().clone();
        let target = |w: &Wall| match w.normal_control {
            AxisControl::Servo { target, .. } => Some(target),
            AxisControl::Velocity { .. } => None,
        };
        for (name, steps) in [("disc1k-cut", 20_000), ("oval1k-cut", 5_000)] {
            let base = workload(&name.replace("1k-cut", "10k"), None).unwrap();
            let law = if name == "disc1k-cut" {
                disc10k_law()
            } else {
                oval_saved(None).unwrap().law
            };
            let mut layer = workload(name, None).unwrap();
            let (n, m) = (base.particles.len(), layer.particles.len());
            assert_eq!(m, n.div_ceil(10));
            let highest = layer
                .particles
                .pos
                .iter()
                .map(|x| x.y)
                .fold(f64::MIN, f64::max);
            let below = base.particles.pos.iter().filter(|x| x.y <= highest).count();
            assert_eq!(
                below, m,
                "every particle up to the layer's highest centre is kept"
            );
            let springs = |w: &World| w.state().pairs.len();
            assert!(
                springs(&layer) * 20 >= springs(&base),
                "the springs come along"
            );
            assert_eq!(
                springs(&lowest_tenth(&base, &law).unwrap()),
                springs(&layer),
                "the workload is the function's"
            );
            // the lid on the highest point of the outlines (rotated into the world)
            let (lid, old_lid) = (wall(&layer, -1.0), wall(&base, -1.0));
            let outline_top = (0..m)
                .map(|i| {
                    let p = &layer.particles;
                    let (s, c) = p.angle[i].sin_cos();
                    let shape = &layer.shapes[p.shape[i] as usize];
                    let spacing = 1e-3 * shape.bounding_radius();
                    (shape.outline_samples(spacing).iter())
                        .map(|q| p.pos[i].y + s * q.x + c * q.y)
                        .fold(f64::MIN, f64::max)
                })
                .fold(f64::MIN, f64::max);
            let size = layer.largest_bounding_radius();
            let floor_y = wall(&base, 1.0).point.y;
            if let Some(old) = target(&old_lid) {
                assert!(
                    (lid.point.y - outline_top).abs() < 1e-5 * size,
                    "lid at {} m, the outlines reach {outline_top} m",
                    lid.point.y
                );
                let weight = -base.params.gravity.y
                    * (base.particles.mass.iter().sum::<f64>()
                        - layer.particles.mass.iter().sum::<f64>());
                let pushed = target(&lid).expect("the lid stays a servo wall");
                let expected = old + weight;
                assert!((pushed - expected).abs() <= 1e-9 * expected.abs().max(1.0));
            } else {
                assert_eq!(target(&lid), None, "a fixed lid stays fixed");
                let tenth = floor_y + (old_lid.point.y - floor_y) * m as f64 / n as f64;
                assert!(
                    (lid.point.y - tenth).abs() < 1e-12,
                    "lid at {}",
                    lid.point.y
                );
                assert!(
                    lid.point.y > outline_top + size,
                    "a free surface under the lid"
                );
            }
            let floor = wall(&layer, 1.0);
            assert_eq!(
                target(&floor),
                target(&wall(&base, 1.0)),
                "the floor is kept"
            );
            let ratio = (lid.point.y - floor.point.y) / (old_lid.point.y - floor.point.y);
            match (target(&side(&layer)), target(&side(&base))) {
                (Some(new), Some(old)) => assert!((new - old * ratio).abs() <= 1e-9 * old),
                (new, old) => assert_eq!(new, old, "a side wall without a servo stays so"),
            }
            let zb = contacts_per_particle(&{
                let mut b = base;
                b.step().unwrap();
                b
            });
            for _ in 0..steps {
                layer.step().unwrap();
            }
            // (OVAL10K's lid comes down slowly: after these steps it carries a few per cent of
            // its target or less, so nothing is asserted about its load; the shipped oval1k is
            // this layer stepped until it does, see the test below)
            let zl = contacts_per_particle(&layer);
            if name == "disc1k-cut" {
                assert!(zl > 0.75 * zb, "Z: base {zb:.3}, layer {zl:.3}");
            }
        }
    }

    /// The shipped small packs are the cut layers settled: 1 000 discs and 1 146 ovals, far
    /// stiller than the raw cut stepped as long (a hundredth of its kinetic energy or less),
    /// as still as their 10k bases (fastest particle, kinetic energy per particle), with no
    /// more neighbour-list rebuilds, OVAL1K's four servo walls carrying their targets, and
    /// about the bases' coordination numbers (a thin layer has more of its particles on the
    /// walls).
    #[test]
    fn the_shipped_small_packs_are_settled() {
        for (small, base, steps) in [("disc1k", "disc10k", 4_000), ("oval1k", "oval10k", 1_000)] {
            let (mut a, mut b) = (
                workload(small, None).unwrap(),
                workload(base, None).unwrap(),
            );
            let mut cut = workload(&format!("{small}-cut"), None).unwrap();
            assert_eq!(a.particles.len(), b.particles.len().div_ceil(10));
            assert_eq!(a.particles.len(), cut.particles.len());
            let (ra, rb) = (a.neighbours.builds, b.neighbours.builds);
            for _ in 0..steps {
                a.step().unwrap();
                b.step().unwrap();
                cut.step().unwrap();
            }
            let (ka, kc) = (a.kinetic_energy(), cut.kinetic_energy());
            assert!(
                ka <= 0.01 * kc,
                "{small}: {ka} against the fresh cut's {kc}"
            );
            let per = |w: &World| w.kinetic_energy() / w.particles.len() as f64;
            assert!(
                max_speed(&a) <= max_speed(&b) && per(&a) <= per(&b),
                "{small}: fastest {} m/s, {} J/m per particle; {base}: {} m/s, {} J/m",
                max_speed(&a),
                per(&a),
                max_speed(&b),
                per(&b)
            );
            assert!(a.neighbours.builds - ra <= (b.neighbours.builds - rb).max(1));
            let (za, zb) = (contacts_per_particle(&a), contacts_per_particle(&b));
            assert!(
                (za - zb).abs() < 0.1 * zb,
                "Z: {small} {za:.3}, {base} {zb:.3}"
            );
            for wall in &a.walls {
                if let AxisControl::Servo { target, .. } = wall.normal_control {
                    let carried = wall.normal_force();
                    assert!(
                        (carried - target).abs() < 0.02 * target,
                        "{small}: a wall carries {carried} N/m of {target}"
                    );
                }
            }
        }
    }

    /// A disc pack written by `--save` reads back to the same bits.
    #[test]
    fn a_saved_disc_pack_reads_back_exactly() {
        let mut w = workload("disc1k", None).unwrap();
        for _ in 0..10 {
            w.step().unwrap();
        }
        let back = disc_pack(&disc_pack_text(&w, "test").unwrap(), "test").unwrap();
        assert_eq!(back.particles.pos, w.particles.pos);
        assert_eq!(back.particles.vel, w.particles.vel);
        assert_eq!(back.particles.mass, w.particles.mass);
        let place = |w: &World| {
            w.walls
                .iter()
                .map(|w| (w.point, w.normal))
                .collect::<Vec<_>>()
        };
        assert_eq!(place(&back), place(&w));
        let e = format!(
            "{:#}",
            load("disc1k", Some(Path::new("x.json"))).err().unwrap()
        );
        assert!(e.contains("--from") && e.contains("disc1k"), "{e}");
    }

    /// The CPU-time shares: a plain interval, no tick passed, a counter gone back.
    #[test]
    fn cpu_shares_are_shares_or_none() {
        let (steal, idle) = cpu_shares(Some((1000, 400, 10)), Some((1200, 450, 14)));
        assert_eq!((steal, idle), (Some(0.02), Some(0.25)));
        let same = Some((1000, 400, 10));
        assert_eq!(cpu_shares(same, same), (None, None));
        assert_eq!(cpu_shares(same, Some((1200, 390, 14))), (None, None));
        assert_eq!(cpu_shares(None, Some((1200, 450, 14))), (None, None));
        if let Some(t) = cpu_ticks() {
            assert!(t.0 >= t.1 + t.2, "{t:?}");
        }
    }

    /// A velocity-controlled lid within reach of the layer (a platen that held the pack, as in
    /// a checkpoint of the shear) is refused: what it carried is not saved.
    #[test]
    fn a_lid_on_the_pack_without_a_servo_is_refused() {
        let mut base = disc10k().unwrap();
        let lid = base.walls.iter_mut().find(|w| w.normal.y < -0.5).unwrap();
        // DISC10K's free surface is at 0.084 m: a platen resting on it
        lid.point.y = 0.0842;
        let e = format!("{:#}", lowest_tenth(&base, &disc10k_law()).err().unwrap());
        assert!(e.contains("velocity-controlled"), "{e}");
    }
}
