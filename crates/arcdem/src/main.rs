//! `arcdem`: the command-line front end.
#![allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x > 0.0)` also rejects NaN
mod bench;
mod compare;
mod config;
mod files;
mod output;
mod pipeline;
mod plots;
mod report;
mod si;
mod vtk;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(
    name = "arcdem",
    version,
    about = "2D polyarc DEM for biaxial tests on granular materials"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Where a job's config comes from and where it writes.
#[derive(clap::Args)]
struct JobArgs {
    /// TOML config file; omit for the embedded default (`arcdem config default`).
    config: Option<PathBuf>,
    /// Use a named preset instead of a file: `default` or `paper`.
    #[arg(long, conflicts_with = "config")]
    preset: Option<String>,
    /// Output folder (the run folder).
    #[arg(long, default_value = "runs/latest")]
    out: PathBuf,
    /// Override a config value, e.g. --set specimen.tilt_angle_deg=30 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    sets: Vec<String>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Check the config and the files it names, print what would be built (particles, sizes,
    /// stages, a rough time) and exit: no physics, no files.
    #[arg(long)]
    dry_run: bool,
    /// Write a checkpoint and stop once the simulation reaches this step (for testing resume).
    #[arg(long, hide = true)]
    stop_at_step: Option<u64>,
}

#[derive(Subcommand)]
enum Command {
    /// The whole biaxial test: master pack → specimen → consolidation → shearing → outputs.
    Run(JobArgs),
    /// Only the master pack (pluviation): pack.json, pack.png, pack_rose.png (refused when
    /// pack.file names a saved pack, as the paper preset does: add --set pack.file="").
    Pack(JobArgs),
    /// Master pack, tilt and trim, consolidation: specimen.json, pictures and fabric report.
    Specimen(JobArgs),
    /// Continue an interrupted run folder from its last checkpoint.
    Resume {
        /// The run folder.
        dir: PathBuf,
        /// Change the config from here on (e.g. --set pack.stiffness_scale=0.01 after a runaway
        /// overlap); the run is then no longer identical to an uninterrupted one.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Several finished runs side by side over the strain range they all reached: their
    /// σ1/σ3 and εv curves in one figure (PNG), and their peaks and mean levels in a table
    /// (printed, and a CSV beside the figure; with --group also a table by group).
    Compare {
        /// Run folders (each with history.csv and summary.json).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Curve labels, one per folder (default: δ, boundary, strain rate and φp from each summary).
        #[arg(long = "label")]
        labels: Vec<String>,
        /// A group name per folder (e.g. the loading rate): the table gives each group's mean and
        /// standard deviation, and its difference from the first group with a standard error.
        #[arg(long = "group")]
        groups: Vec<String>,
        /// Compare up to this axial strain (default: the smallest final strain of the runs).
        #[arg(long)]
        max_strain: Option<f64>,
        /// The mean level is the mean of σ1/σ3 from this axial strain to the end of the range.
        #[arg(long, default_value_t = 0.01)]
        mean_from: f64,
        /// Figure title.
        #[arg(long, default_value = "biaxial tests")]
        title: String,
        /// Output PNG.
        #[arg(long, default_value = "compare.png")]
        out: PathBuf,
    },
    /// The shear band of a rotation field: a run folder's rotation_E.csv (or any CSV with
    /// x_mm, y_mm and rotation_deg columns); prints summary.json's shear_band object (null when
    /// no band stands out).
    Band {
        /// The rotation field (CSV).
        file: PathBuf,
        /// The grains' mean size in mm (default: from the config.toml beside the file).
        #[arg(long)]
        mean_size_mm: Option<f64>,
    },
    /// Print a configuration preset: `default` or `paper`.
    Config {
        /// Which one.
        which: String,
    },
    /// Measure speed on a standard workload.
    Bench {
        /// disc10k, oval10k (the base packs); disc1k, oval1k (their lowest tenth settled,
        /// shipped); disc100k, disc1m (DISC10K copied 10 or 100 times in a row), oval100k,
        /// oval1m (OVAL10K copied 5 × 2 or 10 × 10 times), built in memory in seconds;
        /// disc1k-cut, oval1k-cut (the lowest tenth as cut, unsettled).
        #[arg(long, default_value = "disc10k")]
        workload: String,
        /// For oval10k, oval100k, oval1m and oval1k-cut: the dense pack to run (a specimen.json or pack.json; default: the shipped one).
        #[arg(long)]
        from: Option<PathBuf>,
        /// Worker threads.
        #[arg(long, default_value_t = 1)]
        threads: usize,
        /// Timed steps.
        #[arg(long, default_value_t = 20_000)]
        steps: u64,
        /// Untimed warm-up steps.
        #[arg(long, default_value_t = 2_000)]
        warmup: u64,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
        /// Write the final state to this file (discs: DISC10K's text format; ovals: a saved
        /// world, gzipped if the name ends in .gz, that --from reads).
        #[arg(long)]
        save: Option<PathBuf>,
    },
}

/// Stop with a message when this build assumes CPU features that the CPU lacks: the project's
/// `.cargo/config.toml` builds for x86-64-v3 (AVX, AVX2, FMA, BMI1/2, F16C, LZCNT, MOVBE, XSAVE;
/// the x86-64-v2 features under them are in every CPU that has AVX2), and
/// without the check the first such instruction would kill the process with nothing but
/// "illegal instruction". The CPU is asked directly (`cpuid`, and `xgetbv` for the OS saving the
/// AVX registers): `is_x86_feature_detected!` answers "yes" for any feature the build enables,
/// whatever the CPU. Kept out of line and free of formatting, so that as little code as
/// possible runs before it (code built for v3 may use AVX anywhere, so this is a best effort).
// on every x86-64 build: each feature is required only where the build enables it (a
// baseline build requires none and passes; a build with `+avx2` alone requires AVX2)
#[cfg(target_arch = "x86_64")]
#[inline(never)]
#[cold]
fn check_cpu() {
    use std::arch::x86_64::{__cpuid, __cpuid_count, _xgetbv};
    use std::io::Write;
    // (`cpuid` exists on every x86-64 CPU; leaves past the maximum are not read)
    let (l1, l7, e1) = {
        let max = __cpuid(0).eax;
        let ext = __cpuid(0x8000_0000).eax;
        (
            __cpuid(1).ecx,
            if max >= 7 { __cpuid_count(7, 0).ebx } else { 0 },
            if ext >= 0x8000_0001 {
                __cpuid(0x8000_0001).ecx
            } else {
                0
            },
        )
    };
    let bit = |reg: u32, k: u32| reg >> k & 1 == 1;
    // the OS must save the AVX registers: OSXSAVE set, then XCR0's SSE and AVX bits
    // SAFETY: `xgetbv` exists where OSXSAVE is set (checked first)
    let os_avx = bit(l1, 27) && unsafe { _xgetbv(0) } & 6 == 6;
    // (name, present or not needed by this build)
    let features: [(&[u8], bool); 9] = [
        (
            b" avx",
            !cfg!(target_feature = "avx") || bit(l1, 28) && os_avx,
        ),
        (
            b" avx2",
            !cfg!(target_feature = "avx2") || bit(l7, 5) && os_avx,
        ),
        (
            b" fma",
            !cfg!(target_feature = "fma") || bit(l1, 12) && os_avx,
        ),
        (
            b" f16c",
            !cfg!(target_feature = "f16c") || bit(l1, 29) && os_avx,
        ),
        (b" bmi1", !cfg!(target_feature = "bmi1") || bit(l7, 3)),
        (b" bmi2", !cfg!(target_feature = "bmi2") || bit(l7, 8)),
        (b" lzcnt", !cfg!(target_feature = "lzcnt") || bit(e1, 5)),
        (b" movbe", !cfg!(target_feature = "movbe") || bit(l1, 22)),
        (b" xsave", !cfg!(target_feature = "xsave") || bit(l1, 26)),
    ];
    if features.iter().all(|f| f.1) {
        return;
    }
    let mut err = std::io::stderr().lock();
    let _ = err.write_all(
        b"error: this arcdem was built for newer x86-64 CPUs (.cargo/config.toml: x86-64-v3); this CPU lacks:",
    );
    for (name, _) in features.iter().filter(|f| !f.1) {
        let _ = err.write_all(name);
    }
    let _ = err.write_all(
        b"\nrebuild for any x86-64 CPU (the same results, a little slower) with\n  \
          RUSTFLAGS=\"\" cargo build --release --target-dir target/baseline\n",
    );
    std::process::exit(1);
}

#[cfg(not(target_arch = "x86_64"))]
fn check_cpu() {}

fn main() {
    check_cpu();
    // The whole command runs on a worker of one pool (RAYON_NUM_THREADS threads, else one per
    // core), as `arcdem bench` does, so that the thread that steps the world takes part in
    // every parallel pass instead of handing each to the pool and sleeping until it is done
    // (a hand-over and a wake-up per pass, several per step). On this 2-core machine the
    // effect is within its noise (docs/performance.md, "Run times"). Results do not depend on
    // the threads (the state is bitwise the same for any count).
    let pool = rayon::ThreadPoolBuilder::new()
        .stack_size(16 << 20) // the main thread's 8 MB and then some, for deep parses
        .thread_name(|k| format!("arcdem-{k}"))
        .build();
    let result = match pool {
        Ok(pool) => pool.install(real_main),
        Err(e) => {
            eprintln!("warning: no thread pool could be built ({e}); using rayon's global one");
            real_main()
        }
    };
    match result {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(1);
        }
    }
}

fn load_config(job: &JobArgs) -> Result<config::Config> {
    let (text, origin) = match (&job.config, &job.preset) {
        (Some(p), _) => (
            std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?,
            p.display().to_string(),
        ),
        (None, Some(name)) => (
            config::preset(name)?.to_string(),
            format!("preset '{name}'"),
        ),
        (None, None) => (
            config::DEFAULT_CONFIG.to_string(),
            "embedded default config".to_string(),
        ),
    };
    config::Config::with_overrides(&text, &origin, &job.sets)
}

fn report(outcome: pipeline::Outcome, out: &std::path::Path) -> Result<i32> {
    match outcome {
        pipeline::Outcome::Pack(p) => {
            println!(
                "master pack: {} particles, free surface {:.1} mm, void ratio {:.3}, Z = {:.2}, fabric Δ = {:.3} at {:.1}°, {:.0} s; outputs in {}",
                p.particles, p.free_surface_mm, p.void_ratio, p.coordination_number, p.fabric_magnitude, p.fabric_direction_deg, p.wall_time_s, out.display()
            );
        }
        pipeline::Outcome::Specimen(s) => {
            println!(
                "specimen δ = {}°: {} particles, {:.1} × {:.1} mm, void ratio {:.4} (target {}{}), Z = {:.2}, fabric Δ = {:.3} at {:.1}°, {:.0} s; outputs in {}",
                s.tilt_angle_deg, s.particles, s.width_mm, s.height_mm, s.void_ratio, s.target_void_ratio,
                if s.void_ratio_within_tolerance { ", within tolerance" } else { ", OUTSIDE tolerance" },
                s.coordination_number, s.fabric_magnitude, s.fabric_direction_deg, s.wall_time_s, out.display()
            );
        }
        pipeline::Outcome::Run(summary) => {
            let v = serde_json::to_value(&summary)?;
            println!(
                "{} particles, {} δ = {}°: peak σ1/σ3 = {:.3} at ε1 = {:.2} %, φp = {:.2}°, e0 = {:.4}, {}; {:.0} s; outputs in {}",
                v["particles"], v["boundary"].as_str().unwrap_or(""), v["tilt_angle_deg"],
                v["peak_stress_ratio_wall"].as_f64().unwrap_or(f64::NAN),
                100.0 * v["axial_strain_at_peak_wall"].as_f64().unwrap_or(f64::NAN),
                v["peak_friction_angle_wall_deg"].as_f64().unwrap_or(f64::NAN),
                v["initial_void_ratio"].as_f64().unwrap_or(f64::NAN),
                v["quasi_static_note"].as_str().unwrap_or(""),
                v["wall_time_s"].as_f64().unwrap_or(0.0),
                out.display()
            );
        }
        pipeline::Outcome::Stopped(step) => {
            println!(
                "stopped at step {step} as asked; checkpoint written: arcdem resume {}",
                out.display()
            );
            return Ok(3);
        }
    }
    Ok(0)
}

fn real_main() -> Result<i32> {
    let job = |args: JobArgs, goal: pipeline::Goal| -> Result<i32> {
        let cfg = load_config(&args)?;
        let mut p = pipeline::Pipeline::new(cfg, &args.out, args.quiet, args.stop_at_step)?;
        if args.dry_run {
            print!("{}", p.plan(goal)?);
            println!("dry run: nothing simulated, nothing written");
            return Ok(0);
        }
        let outcome = p.execute(goal, false)?;
        report(outcome, &args.out)
    };
    match Cli::parse().command {
        Command::Run(args) => job(args, pipeline::Goal::Run),
        Command::Pack(args) => job(args, pipeline::Goal::Pack),
        Command::Specimen(args) => job(args, pipeline::Goal::Specimen),
        Command::Resume { dir, sets, quiet } => {
            let text = std::fs::read_to_string(dir.join("config.toml")).with_context(|| {
                format!("{} is not a run folder (no config.toml)", dir.display())
            })?;
            let origin = dir.join("config.toml").display().to_string();
            let cfg = config::Config::with_overrides(&text, &origin, &sets)?;
            let changed = if sets.is_empty() {
                Vec::new()
            } else {
                let before = config::Config::with_overrides(&text, &origin, &[])?;
                let changed = config::changed_keys(&before, &cfg)?;
                if changed.is_empty() {
                    eprintln!("resume --set: {} changes nothing", sets.join(", "));
                }
                changed
            };
            let goal: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(dir.join("job.json")).with_context(|| {
                    format!("{} is not a run folder (no job.json)", dir.display())
                })?,
            )?;
            let goal: pipeline::Goal = serde_json::from_value(goal["goal"].clone())?;
            let mut p = pipeline::Pipeline::new(cfg, &dir, quiet, None)?;
            p.changed = changed;
            let outcome = p.execute(goal, true)?;
            report(outcome, &dir)
        }
        Command::Compare {
            dirs,
            labels,
            groups,
            max_strain,
            mean_from,
            title,
            out,
        } => {
            let c = compare::compare(&dirs, &labels, &groups, max_strain, mean_from)?;
            let series: Vec<plots::Curve> = c
                .runs
                .iter()
                .map(|r| (r.label.clone(), r.curve.clone()))
                .collect();
            plots::curves(&series, &title, c.cut().map(|e| 100.0 * e), &out)?;
            let groups = compare::groups(&c);
            let tables = compare::write_tables(&c, &groups, &out)?;
            print!("{}", compare::table(&c, &groups));
            println!(
                "{} runs drawn in {}; tables in {}",
                series.len(),
                out.display(),
                tables
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            Ok(0)
        }
        Command::Band { file, mean_size_mm } => {
            let band = report::band_of_file(&file, mean_size_mm)?;
            println!("{}", serde_json::to_string_pretty(&band)?);
            Ok(0)
        }
        Command::Config { which } => {
            print!("{}", config::preset(&which)?);
            Ok(0)
        }
        Command::Bench {
            workload,
            from,
            threads,
            steps,
            warmup,
            json,
            save,
        } => {
            let r = bench::run(
                &workload,
                from.as_deref(),
                threads,
                steps,
                warmup,
                save.as_deref(),
            )?;
            if json {
                println!("{}", serde_json::to_string(&r)?);
            } else {
                let host = match (r.host_steal_fraction, r.cpu_idle_fraction) {
                    (Some(steal), Some(idle)) => format!(
                        ", CPU time stolen by the host {:.1} %, idle {:.1} %",
                        100.0 * steal,
                        100.0 * idle
                    ),
                    _ => String::new(),
                };
                println!(
                    "{}: {} particles, {} threads: {:.3e} particle-steps/s, {:.2} contacts per particle, {} rebuilds, state {}, built for {}{host}",
                    r.workload, r.particles, r.threads, r.particle_steps_per_second, r.contacts_per_particle, r.neighbour_rebuilds, r.state_hash, r.build_target
                );
                // the stages on stderr: stdout keeps its one line
                let stages = &r.phase_seconds_per_step;
                let step = stages.sum().max(1e-300);
                let parts: Vec<String> = arcdem_core::world::StepStage::ALL
                    .iter()
                    .map(|&stage| {
                        let t = stages.get(stage);
                        format!(
                            "{} {:.1} µs ({:.0} %)",
                            stage.name(),
                            1e6 * t,
                            100.0 * t / step
                        )
                    })
                    .collect();
                eprintln!("  per step: {}", parts.join(", "));
            }
            Ok(0)
        }
    }
}
