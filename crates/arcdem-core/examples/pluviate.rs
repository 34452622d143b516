//! Pluviate a small master pack and print its fabric: `cargo run --release --example pluviate -- N WIDTH_MM`.
#[path = "../tests/common/mod.rs"]
mod common;
use arcdem_core::contact::law::LawSpec;
use arcdem_core::measure::{coordination_number, orientation_fabric};
use arcdem_core::protocol::{ParticleMix, Pluviation, PluviationPhase};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let n: usize = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(1000);
    let width: f64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(40.0) * 1e-3;
    let scale: f64 = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(0.01);
    let mix = ParticleMix::paper();
    // the parameters the protocol tests pluviate with (tests/common/mod.rs), 5 s at most, seed 1
    let params = common::pluviation_params(n, width);
    let law = LawSpec::default().scaled(scale, Some(0.3));
    let (mut pl, mut w) =
        Pluviation::start(params, &mix, mix.shapes().unwrap(), &law, 0.25).unwrap();
    println!("dt = {:.3e}", w.params.dt);
    let t0 = Instant::now();
    let mut ps = 0.0;
    while pl.phase != PluviationPhase::Done {
        let n0 = w.particles.len();
        pl.advance(&mut w, mix.density, 5000).unwrap();
        ps += n0 as f64 * 5000.0;
        println!(
            "t={:.3} inserted={} phase={:?} KE={:.2e} ubf={:.2e} Z={:.2} wall={:.1}s rate={:.2e}",
            w.time,
            pl.inserted,
            pl.phase,
            w.kinetic_energy(),
            w.unbalanced_force_ratio(),
            coordination_number(&w),
            t0.elapsed().as_secs_f64(),
            ps / t0.elapsed().as_secs_f64()
        );
    }
    let all: Vec<usize> = (0..w.particles.len()).collect();
    let f = orientation_fabric(&w, &all);
    println!(
        "settled={} surface={:.1} mm fabric Δ={:.3} θ̄={:.1}°",
        pl.settled,
        Pluviation::surface(&w) * 1e3,
        f.magnitude,
        f.direction.to_degrees()
    );
}
