//! The settling demo (the main job until the biaxial test exists): ovals of the configured mix
//! placed without overlap in a tall column above a box, lying near-horizontally, then poured
//! under gravity until the stated settling criterion holds.

use crate::config::Config;
use crate::output::{csv_bytes, write_atomic};
use anyhow::{Context, Result};
use arcdem_core::boundary::Wall;
use arcdem_core::dynamics::LocalDamping;
use arcdem_core::shape::{EndArc, Oval, Polyarc};
use arcdem_core::{Vec2, World, WorldParams};
use indicatif::{ProgressBar, ProgressStyle};
use rand::{Rng, SeedableRng};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

const G: f64 = 9.81;

/// The shapes of the size classes (SI), in config order.
pub fn shapes(cfg: &Config) -> Result<Vec<Polyarc>> {
    let p = &cfg.particles;
    p.major_axes_mm
        .iter()
        .enumerate()
        .map(|(k, &major)| {
            let a = 0.5 * major * 1e-3;
            let b = a * p.aspect_ratio;
            let s = if p.aspect_ratio >= 1.0 {
                Polyarc::disc(a)
            } else {
                Oval::new(a, b, EndArc::AreaPreserving).and_then(|o| o.polyarc())
            };
            s.with_context(|| format!("particles.major_axes_mm[{k}]"))
        })
        .collect()
}

/// Size class of each particle: exact number ratios (largest remainder), shuffled by the seed.
pub fn size_classes(cfg: &Config, rng: &mut impl Rng) -> Vec<usize> {
    let p = &cfg.particles;
    let total: f64 = p.number_ratio.iter().sum();
    let mut counts: Vec<usize> = p
        .number_ratio
        .iter()
        .map(|r| (r / total * p.count as f64).floor() as usize)
        .collect();
    let mut k = 0;
    while counts.iter().sum::<usize>() < p.count {
        let m = counts.len();
        counts[k % m] += 1;
        k += 1;
    }
    let mut classes: Vec<usize> = counts
        .iter()
        .enumerate()
        .flat_map(|(c, &n)| std::iter::repeat_n(c, n))
        .collect();
    for i in (1..classes.len()).rev() {
        classes.swap(i, rng.gen_range(0..=i));
    }
    classes
}

/// Build the world: box walls and particles placed shelf by shelf above the floor.
pub fn build_world(cfg: &Config) -> Result<World> {
    let shapes = shapes(cfg)?;
    let law = cfg
        .contact
        .law
        .build()
        .map_err(|e| anyhow::anyhow!("contact.law: {e}"))?;
    let params = WorldParams {
        gravity: Vec2::new(0.0, -G),
        dt: 1e-7,
        local_damping: cfg.run.local_damping,
        damping_mode: LocalDamping::Contacting,
        friction: cfg.contact.friction_deg.to_radians().tan(),
        skin: 0.1
            * shapes
                .iter()
                .map(|s| s.arcs().iter().map(|a| a.radius).fold(f64::MAX, f64::min))
                .fold(f64::MAX, f64::min)
                .max(1e-5),
        max_overlap_ratio: 0.5,
    };
    let mut w = World::new(shapes.clone(), law, params);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(cfg.seed);
    let classes = size_classes(cfg, &mut rng);
    let width = cfg.container.width_mm * 1e-3;
    let gap = 0.05e-3;
    let (mut x, mut y, mut row_h) = (gap, gap, 0.0f64);
    for &c in &classes {
        let s = &shapes[c];
        let th: f64 = rng.gen_range(-0.5..0.5); // near-horizontal long axes
        let left = s.support(std::f64::consts::PI - th);
        let right = s.support(-th);
        let down = s.support(-std::f64::consts::FRAC_PI_2 - th);
        let up = s.support(std::f64::consts::FRAC_PI_2 - th);
        if x + left + right + gap > width {
            x = gap;
            y += row_h + gap;
            row_h = 0.0;
        }
        let jitter = rng.gen_range(0.0..gap);
        w.add_particle(
            c,
            Vec2::new(x + left + jitter, y + down),
            th,
            cfg.particles.density_kg_m3,
        );
        x += left + right + gap + jitter;
        row_h = row_h.max(down + up);
    }
    let mu_w = cfg.contact.wall_friction_deg.to_radians().tan();
    w.add_wall(Wall::new(Vec2::new(0.0, 0.0), Vec2::new(0.0, 1.0), mu_w)); // floor
    w.add_wall(Wall::new(Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), mu_w)); // left
    w.add_wall(Wall::new(Vec2::new(width, 0.0), Vec2::new(-1.0, 0.0), mu_w)); // right
    w.params.dt = cfg.run.time_step_safety * w.critical_time_step(0.01);
    Ok(w)
}

#[derive(Serialize)]
pub struct Summary {
    pub particles: usize,
    pub settled: bool,
    pub simulated_time_s: f64,
    pub steps: u64,
    pub time_step_s: f64,
    pub kinetic_energy_j_per_m: f64,
    pub unbalanced_force_ratio: f64,
    pub coordination_number: f64,
    pub pack_height_mm: f64,
    pub void_ratio: f64,
    pub floor_force_over_weight: f64,
    pub wall_time_s: f64,
    pub particle_steps_per_second: f64,
    pub seed: u64,
}

fn coordination(w: &World) -> f64 {
    2.0 * w.active_contacts() as f64 / w.particles.len() as f64
}

/// Run the demo into `out`; returns the summary.
pub fn run(cfg: &Config, out: &Path, quiet: bool) -> Result<Summary> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    write_atomic(
        &out.join("config.toml"),
        toml::to_string_pretty(cfg)?.as_bytes(),
    )?;
    let mut w = build_world(cfg)?;
    let n = w.particles.len();
    let mean_mass = w.particles.mass.iter().sum::<f64>() / n as f64;
    let mean_size = cfg
        .particles
        .major_axes_mm
        .iter()
        .zip(&cfg.particles.number_ratio)
        .map(|(a, r)| a * r)
        .sum::<f64>()
        / cfg.particles.number_ratio.iter().sum::<f64>()
        * 1e-3;
    let ke_limit = cfg.run.settle_kinetic_ratio * mean_mass * G * mean_size * n as f64;
    let max_steps = (cfg.run.max_time_s / w.params.dt).ceil() as u64;
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(max_steps)
    };
    bar.set_style(
        ProgressStyle::with_template("{spinner} settling [{bar:30}] {percent}% t={msg} eta {eta}")
            .unwrap()
            .progress_chars("=> "),
    );
    let header = [
        "time_s",
        "kinetic_energy_j_per_m",
        "contacts",
        "coordination_number",
        "unbalanced_force_ratio",
        "floor_force_n_per_m",
    ];
    let mut rows = Vec::new();
    let start = Instant::now();
    let mut settled = false;
    let min_steps = (0.05 / w.params.dt) as u64;
    while w.step_index < max_steps {
        w.step()
            .map_err(|e| anyhow::anyhow!("simulation stopped: {e}"))?;
        if w.step_index % cfg.run.record_every == 0 {
            let ke = w.kinetic_energy();
            let ubf = w.unbalanced_force_ratio();
            rows.push(vec![
                format!("{:.6e}", w.time),
                format!("{ke:.6e}"),
                w.active_contacts().to_string(),
                format!("{:.4}", coordination(&w)),
                format!("{ubf:.4e}"),
                format!("{:.6e}", w.walls[0].normal_force()),
            ]);
            bar.set_position(w.step_index);
            bar.set_message(format!("{:.3} s KE={ke:.2e} ubf={ubf:.1e}", w.time));
            if w.step_index > min_steps && ke < ke_limit && ubf < cfg.run.settle_unbalanced_ratio {
                settled = true;
                break;
            }
        }
    }
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    write_atomic(&out.join("history.csv"), &csv_bytes(&header, &rows)?)?;
    let p = &w.particles;
    let prow: Vec<Vec<String>> = (0..n)
        .map(|i| {
            vec![
                i.to_string(),
                p.shape[i].to_string(),
                format!("{:.9e}", p.pos[i].x),
                format!("{:.9e}", p.pos[i].y),
                format!("{:.9e}", p.angle[i]),
                format!("{:.6e}", p.vel[i].x),
                format!("{:.6e}", p.vel[i].y),
                format!("{:.6e}", p.omega[i]),
            ]
        })
        .collect();
    write_atomic(
        &out.join("particles.csv"),
        &csv_bytes(
            &[
                "id",
                "size_class",
                "x_m",
                "y_m",
                "angle_rad",
                "vx_m_s",
                "vy_m_s",
                "omega_rad_s",
            ],
            &prow,
        )?,
    )?;
    // pack height: the top of the highest particle; void ratio of the box below it
    let top = (0..n)
        .map(|i| p.pos[i].y + w.bounding_radius(i))
        .fold(0.0, f64::max);
    let width = cfg.container.width_mm * 1e-3;
    // use the mean top of the upper surface layer: the 95th percentile of centroid heights
    let mut ys: Vec<f64> = p.pos.iter().map(|q| q.y).collect();
    ys.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let h95 = ys[(0.95 * (n - 1) as f64) as usize];
    let weight: f64 = p.mass.iter().sum::<f64>() * G;
    let s = Summary {
        particles: n,
        settled,
        simulated_time_s: w.time,
        steps: w.step_index,
        time_step_s: w.params.dt,
        kinetic_energy_j_per_m: w.kinetic_energy(),
        unbalanced_force_ratio: w.unbalanced_force_ratio(),
        coordination_number: coordination(&w),
        pack_height_mm: top * 1e3,
        void_ratio: {
            let below: f64 = (0..n)
                .filter(|&i| p.pos[i].y <= h95)
                .map(|i| w.shapes[p.shape[i] as usize].area())
                .sum();
            width * h95 / below - 1.0
        },
        floor_force_over_weight: w.walls[0].normal_force() / weight,
        wall_time_s: wall,
        particle_steps_per_second: n as f64 * w.step_index as f64 / wall,
        seed: cfg.seed,
    };
    write_atomic(
        &out.join("summary.json"),
        serde_json::to_string_pretty(&s)?.as_bytes(),
    )?;
    draw_pack(&w, width, top.max(1e-3), &out.join("pack.png"))?;
    Ok(s)
}

/// Draw the particles as their true outlines, coloured by size class.
pub fn draw_pack(w: &World, width: f64, height: f64, path: &Path) -> Result<()> {
    use plotters::prelude::*;
    let px_w = 900u32;
    let scale = px_w as f64 / width;
    let px_h = ((height * scale) as u32).clamp(50, 4000);
    let tmp = path.with_file_name("pack.tmp.png");
    {
        let root = BitMapBackend::new(&tmp, (px_w, px_h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| anyhow::anyhow!("{e}"))?;
        let colours = [
            RGBColor(31, 119, 180),
            RGBColor(255, 127, 14),
            RGBColor(44, 160, 44),
            RGBColor(214, 39, 40),
        ];
        let p = &w.particles;
        for i in 0..p.len() {
            let s = &w.shapes[p.shape[i] as usize];
            let pts: Vec<(i32, i32)> = s
                .polygon(24)
                .into_iter()
                .map(|q| {
                    let g = p.pos[i] + q.rotate(p.angle[i]);
                    ((g.x * scale) as i32, px_h as i32 - (g.y * scale) as i32)
                })
                .collect();
            let c = colours[p.shape[i] as usize % colours.len()];
            root.draw(&Polygon::new(pts.clone(), c.filled()))
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            let mut closed = pts;
            closed.push(closed[0]);
            root.draw(&PathElement::new(closed, BLACK.stroke_width(1)))
                .map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        root.present().map_err(|e| anyhow::anyhow!("{e}"))?;
    }
    std::fs::rename(&tmp, path)?;
    Ok(())
}
