//! `arcdem`: the command-line front end.
#![allow(clippy::neg_cmp_op_on_partial_ord)] // `!(x > 0.0)` also rejects NaN
mod bench;
mod config;
mod demo;
mod output;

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

#[derive(Subcommand)]
enum Command {
    /// Run the main job on CONFIG (default: the embedded settling demo).
    Run {
        /// TOML config file; omit for the embedded default (`arcdem config default`).
        config: Option<PathBuf>,
        /// Output folder.
        #[arg(long, default_value = "runs/latest")]
        out: PathBuf,
        /// Override a config value, e.g. --set particles.count=500 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Print a configuration.
    Config {
        /// Which one: `default`.
        which: String,
    },
    /// Measure speed on a standard workload.
    Bench {
        /// disc10k or oval10k.
        #[arg(long, default_value = "disc10k")]
        workload: String,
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
    },
}

fn main() {
    if let Err(e) = real_main() {
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn real_main() -> Result<()> {
    match Cli::parse().command {
        Command::Run {
            config,
            out,
            sets,
            quiet,
        } => {
            let (text, origin) = match &config {
                Some(p) => (
                    std::fs::read_to_string(p)
                        .with_context(|| format!("reading {}", p.display()))?,
                    p.display().to_string(),
                ),
                None => (
                    config::DEFAULT_CONFIG.to_string(),
                    "embedded default config".to_string(),
                ),
            };
            let cfg = config::Config::with_overrides(&text, &origin, &sets)?;
            let s = demo::run(&cfg, &out, quiet)?;
            println!(
                "{} particles, {} after {:.3} s simulated ({} steps, {:.1} s wall, {:.2e} particle-steps/s); Z = {:.2}, void ratio ≈ {:.3}; outputs in {}",
                s.particles,
                if s.settled { "settled" } else { "NOT settled (run.max_time_s reached)" },
                s.simulated_time_s,
                s.steps,
                s.wall_time_s,
                s.particle_steps_per_second,
                s.coordination_number,
                s.void_ratio,
                out.display()
            );
            Ok(())
        }
        Command::Config { which } => match which.as_str() {
            "default" => {
                print!("{}", config::DEFAULT_CONFIG);
                Ok(())
            }
            other => anyhow::bail!("unknown config '{other}' (known: default)"),
        },
        Command::Bench {
            workload,
            threads,
            steps,
            warmup,
            json,
        } => {
            let r = bench::run(&workload, threads, steps, warmup)?;
            if json {
                println!("{}", serde_json::to_string(&r)?);
            } else {
                println!(
                    "{}: {} particles, {} threads: {:.3e} particle-steps/s, {:.2} contacts per particle, {} rebuilds",
                    r.workload, r.particles, r.threads, r.particle_steps_per_second, r.contacts_per_particle, r.neighbour_rebuilds
                );
            }
            Ok(())
        }
    }
}
