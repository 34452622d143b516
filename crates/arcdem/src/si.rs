//! Config units → the library's SI parameters, in one place. The config speaks the user's units
//! (mm, kPa, degrees, mm/s, friction as an angle); the library takes metres, pascals, radians,
//! m/s and friction coefficients μ = tan φ. Every conversion of the pipeline goes through here.

use crate::config::Config;
use anyhow::{anyhow, Result};
use arcdem_core::contact::law::LawSpec;
use arcdem_core::dynamics::LocalDamping;
use arcdem_core::measure::{MaskParams, MaskShape};
use arcdem_core::protocol::biaxial::FlexibleParams;
use arcdem_core::protocol::pluviation::Stiffening;
use arcdem_core::protocol::specimen::Trim;
use arcdem_core::protocol::{
    BiaxialParams, ConsolidationParams, ParticleMix, Pluviation, PluviationParams,
};
use arcdem_core::{Vec2, WorldParams};

/// mm → m.
pub fn mm(x: f64) -> f64 {
    x * 1e-3
}

/// kPa → Pa.
pub fn kpa(x: f64) -> f64 {
    x * 1e3
}

/// A friction angle (degrees) → the Coulomb coefficient μ = tan φ.
pub fn friction(deg: f64) -> f64 {
    deg.to_radians().tan()
}

/// The grains of `[particles]`.
pub fn mix(c: &Config) -> ParticleMix {
    let p = &c.particles;
    let axes: Vec<f64> = p.major_axes_mm.iter().map(|&a| mm(a)).collect();
    ParticleMix::ovals(&axes, p.aspect_ratio, &p.number_ratio, p.density_kg_m3)
}

/// The law while pouring: `[contact.law]` softened by `pack.stiffness_scale`, with the
/// pouring's viscous damping ratio.
pub fn pack_law(c: &Config) -> LawSpec {
    c.contact
        .law
        .scaled(c.pack.stiffness_scale, Some(c.pack.damping_ratio))
}

/// The pluviation of `[pack]` into `[container]`.
pub fn pluviation(c: &Config) -> PluviationParams {
    let k = &c.pack;
    PluviationParams {
        count: c.particles.count,
        container_width: mm(c.container.width_mm),
        drop_height: mm(k.drop_height_mm),
        curtain_height: mm(k.curtain_height_mm),
        curtain_solid_fraction: k.curtain_solid_fraction,
        orientation_spread: k.orientation_spread_deg.to_radians(),
        friction: friction(k.friction_deg.unwrap_or(c.contact.friction_deg)),
        wall_friction: friction(c.contact.wall_friction_deg),
        rain_damping: 0.0,
        settle_damping: k.settle_local_damping,
        settle_kinetic_ratio: k.settle_kinetic_ratio,
        settle_unbalanced_ratio: k.settle_unbalanced_ratio,
        max_time: k.max_time_s,
        check_every: 100,
        seed: c.seed,
        stiffen_to: stiffening(c),
    }
}

/// Raising the settled pack to `[contact.law]`'s stiffness over `pack.stiffening_time_s`
/// (None when that is 0 or the pack is poured at the test's stiffness already).
pub fn stiffening(c: &Config) -> Option<Stiffening> {
    let k = &c.pack;
    (k.stiffening_time_s > 0.0 && k.stiffness_scale < 1.0).then(|| Stiffening {
        law: c.contact.law.clone(),
        from_scale: k.stiffness_scale,
        damping_ratio: k.damping_ratio,
        duration: k.stiffening_time_s,
    })
}

/// A resumed pluviation takes the settling limits of a changed config (`arcdem resume --set`).
pub fn update_pack_limits(c: &Config, pl: &mut Pluviation) {
    let k = &c.pack;
    let p = &mut pl.params;
    pl.kinetic_limit *= k.settle_kinetic_ratio / p.settle_kinetic_ratio;
    p.max_time = k.max_time_s;
    p.settle_kinetic_ratio = k.settle_kinetic_ratio;
    p.settle_unbalanced_ratio = k.settle_unbalanced_ratio;
}

/// What to cut out of the master pack.
pub fn trim(c: &Config) -> Trim {
    let s = &c.specimen;
    Trim {
        tilt: s.tilt_angle_deg.to_radians(),
        width: mm(s.width_mm),
        height: mm(s.height_mm),
        wall_friction: friction(c.contact.wall_friction_deg),
    }
}

/// The world parameters of the specimen (no gravity, the consolidation's damping) with time
/// step `dt`.
pub fn specimen_world(c: &Config, mix: &ParticleMix, dt: f64) -> Result<WorldParams> {
    Ok(WorldParams {
        gravity: Vec2::ZERO,
        dt,
        local_damping: c.run.local_damping,
        damping_mode: LocalDamping::All,
        friction: friction(c.contact.friction_deg),
        skin: mix.skin().map_err(|e| anyhow!("particles: {e}"))?,
        max_overlap_ratio: 0.5,
        damping_frame: Default::default(),
        ..WorldParams::default()
    })
}

/// The isotropic consolidation of `[specimen]` at σ3 = `test.confining_pressure_kpa`.
pub fn consolidation(c: &Config) -> ConsolidationParams {
    let s = &c.specimen;
    ConsolidationParams {
        pressure: kpa(c.test.confining_pressure_kpa),
        target_void_ratio: s.target_void_ratio,
        void_ratio_tolerance: s.void_ratio_tolerance,
        compaction_friction: friction(s.compaction_friction_deg),
        friction: friction(c.contact.friction_deg),
        wall_friction: friction(c.contact.wall_friction_deg),
        stress_tolerance: s.stress_tolerance,
        unbalanced_ratio: s.unbalanced_ratio,
        max_mean_speed: mm(s.max_mean_speed_mm_s),
        max_wall_speed: mm(s.max_wall_speed_mm_s),
        relaxation: c.test.servo_relaxation,
        local_damping: c.run.local_damping,
        max_time: s.max_time_s,
        check_every: 100,
    }
}

/// A resumed consolidation takes the limits and criteria of a changed config.
pub fn update_consolidation_limits(c: &Config, p: &mut ConsolidationParams) {
    let s = &c.specimen;
    p.max_time = s.max_time_s;
    p.stress_tolerance = s.stress_tolerance;
    p.unbalanced_ratio = s.unbalanced_ratio;
    p.max_mean_speed = mm(s.max_mean_speed_mm_s);
}

/// The biaxial shear of `[test]`: the strain rate is `test.axial_strain_rate` if > 0, else the
/// one of the target inertial number I = ε̇ d̄/√(σ3/ρ) (d̄ the mix's number-weighted mean size).
pub fn biaxial(c: &Config, mix: &ParticleMix) -> Result<BiaxialParams> {
    let t = &c.test;
    let pressure = kpa(t.confining_pressure_kpa);
    let size = mix.mean_size().map_err(|e| anyhow!("{e}"))?;
    let rate = if t.axial_strain_rate > 0.0 {
        t.axial_strain_rate
    } else {
        BiaxialParams::strain_rate_for(t.inertial_number, pressure, mix.density, size)
    };
    Ok(BiaxialParams {
        boundary: t.boundary,
        pressure,
        max_axial_strain: t.max_axial_strain,
        strain_rate: rate,
        ramp_strain: t.ramp_strain,
        relaxation: t.servo_relaxation,
        local_damping: t.local_damping.unwrap_or(c.run.local_damping),
        record_strain: t.record_strain,
        mean_size: size,
        density: mix.density,
        friction: friction(c.contact.friction_deg),
        wall_friction: friction(c.contact.wall_friction_deg),
        flexible: FlexibleParams {
            probe_ratio: t.membrane_probe_ratio,
            interval: t.membrane_interval_steps,
            hold_stress_tolerance: c.specimen.stress_tolerance,
            hold_unbalanced_ratio: c.specimen.unbalanced_ratio,
            hold_max_mean_speed: mm(c.specimen.max_mean_speed_mm_s),
            hold_max_time: t.membrane_hold_max_time_s,
            hold_local_damping: c.run.local_damping,
            hold_max_wall_speed: mm(c.specimen.max_wall_speed_mm_s),
        },
        masks: masks(c, mix)?,
        snapshot_strain: c.run.vtk_interval_strain,
    })
}

/// The masks of `[masks]` (SI).
pub fn masks(c: &Config, _mix: &ParticleMix) -> Result<MaskParams> {
    let m = &c.masks;
    let mut shapes: Vec<MaskShape> = m
        .presets
        .iter()
        .map(|n| MaskShape::Preset { name: n.clone() })
        .collect();
    shapes.extend(m.polygons.iter().map(|p| {
        MaskShape::Polygon {
            name: p.name.clone(),
            points: p
                .points_mm
                .iter()
                .map(|q| Vec2::new(mm(q[0]), mm(q[1])))
                .collect(),
        }
    }));
    Ok(MaskParams {
        shapes,
        min_particles: m.min_particles,
        vertices_per_side: m.vertices_per_side,
        redefine_strain: m.redefine_strain,
        pitch: mm(m.void_ratio_pitch_mm),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Config, DEFAULT_CONFIG};
    use arcdem_core::protocol::Boundary;

    fn default_with(sets: &[&str]) -> Config {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        Config::with_overrides(DEFAULT_CONFIG, "default", &sets).unwrap()
    }

    #[test]
    fn units_become_si() {
        assert_eq!(mm(240.0), 0.24);
        assert_eq!(kpa(200.0), 2e5);
        assert!((friction(45.0) - 1.0).abs() < 1e-15);
        assert!((friction(30.0) - 3f64.sqrt() / 3.0).abs() < 1e-15);
    }

    #[test]
    fn each_stage_gets_the_config_in_si() {
        let c = default_with(&[
            "container.width_mm=50",
            "specimen.width_mm=30",
            "specimen.height_mm=60",
            "specimen.tilt_angle_deg=90",
            "test.confining_pressure_kpa=150",
            "contact.friction_deg=45",
            "contact.wall_friction_deg=0",
            "pack.friction_deg=60",
            "specimen.max_mean_speed_mm_s=2",
            "test.boundary=\"rigid_b\"",
            "test.axial_strain_rate=0.5",
        ]);
        let pl = pluviation(&c);
        assert_eq!(pl.container_width, 0.05);
        assert!(
            (pl.friction - 3f64.sqrt()).abs() < 1e-12,
            "pouring friction 60°"
        );
        assert_eq!(pl.wall_friction, 0.0);
        let t = trim(&c);
        assert_eq!((t.width, t.height), (0.03, 0.06));
        assert!((t.tilt - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        let k = consolidation(&c);
        assert_eq!(k.pressure, 1.5e5);
        assert!((k.friction - 1.0).abs() < 1e-15);
        assert_eq!(k.max_mean_speed, 0.002);
        let m = mix(&c);
        let b = biaxial(&c, &m).unwrap();
        assert_eq!(b.boundary, Boundary::RigidB);
        assert_eq!(b.pressure, 1.5e5);
        assert_eq!(
            b.strain_rate, 0.5,
            "a given rate wins over the inertial number"
        );
        // the mix: major axes in m, the number-weighted mean size of 4/2/1 mm at 1:1:2 is 2 mm
        let d = m.mean_size().unwrap();
        assert!((d - 0.002).abs() < 1e-12, "mean size {d}");
    }

    #[test]
    fn the_rate_follows_the_inertial_number() {
        let c = default_with(&["test.axial_strain_rate=0", "test.inertial_number=1e-4"]);
        let m = mix(&c);
        let b = biaxial(&c, &m).unwrap();
        // ε̇ = I √(σ3/ρ) / d̄ with σ3 = 200 kPa, ρ = 7800 kg/m³ and the mix's d̄ = 2 mm (the
        // number-weighted mean major axis of 4/2/1 mm at 1:1:2), independently of `biaxial`
        let expected = 1e-4 * (2e5f64 / 7800.0).sqrt() / 2e-3;
        assert!(
            (b.strain_rate - expected).abs() < 1e-12 * expected,
            "ε̇ = {} /s, expected {expected}",
            b.strain_rate
        );
    }
}
