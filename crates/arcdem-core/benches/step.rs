//! Criterion benches: one oval–oval contact evaluation, and one step of a small oval pack.
use arcdem_core::contact::law::LawSpec;
use arcdem_core::math::Vec2;
use arcdem_core::narrow_phase::{polyarc_polyarc, polyarc_polyarc_near, WorldArc};
use arcdem_core::shape::{EndArc, Oval};
use arcdem_core::{World, WorldParams};
use criterion::{black_box, criterion_group, criterion_main, Criterion};

fn narrow_phase(c: &mut Criterion) {
    let s = Oval::new(1e-3, 0.5e-3, EndArc::AreaPreserving)
        .unwrap()
        .polyarc()
        .unwrap();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    WorldArc::place(&s, Vec2::ZERO, 1.0, 0.0, &mut a);
    let t = 0.3f64;
    WorldArc::place(&s, Vec2::new(1.45e-3, 0.3e-3), t.cos(), t.sin(), &mut b);
    c.bench_function("oval_oval_contact", |bch| {
        bch.iter(|| polyarc_polyarc(black_box(&a), black_box(&b)))
    });
    let (ca, cb, r) = (Vec2::ZERO, Vec2::new(1.45e-3, 0.3e-3), s.bounding_radius());
    c.bench_function("oval_oval_contact_near", |bch| {
        bch.iter(|| polyarc_polyarc_near(black_box(&a), ca, r, black_box(&b), cb, r))
    });
    // a contact as in a dense pack: A's end cap pressed 2 µm into B's flank (B turned 90°),
    // two crossings on one arc pair
    let mut d = Vec::new();
    let cd = Vec2::new(1.5e-3 - 2e-6, 0.02e-3);
    WorldArc::place(&s, cd, 0.0, 1.0, &mut d);
    let g = polyarc_polyarc(&a, &d);
    assert!(g.is_some_and(|g| g.crossings == 2), "{g:?}");
    c.bench_function("oval_oval_small_overlap_near", |bch| {
        bch.iter(|| polyarc_polyarc_near(black_box(&a), ca, r, black_box(&d), cd, r))
    });
}

fn world_step(c: &mut Criterion) {
    let s = Oval::new(1e-3, 0.5e-3, EndArc::AreaPreserving)
        .unwrap()
        .polyarc()
        .unwrap();
    let mut w = World::new(
        vec![s],
        LawSpec::default().build().unwrap(),
        WorldParams {
            dt: 1e-7,
            friction: 0.5,
            ..Default::default()
        },
    );
    for i in 0..40 {
        for j in 0..25 {
            w.add_particle(
                0,
                Vec2::new(1.95e-3 * i as f64, 0.98e-3 * j as f64),
                0.0,
                7800.0,
            );
        }
    }
    c.bench_function("step_1000_ovals", |bch| bch.iter(|| w.step().unwrap()));
}

criterion_group!(benches, narrow_phase, world_step);
criterion_main!(benches);
