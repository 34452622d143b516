//! Tilt and trim (docs/theory.md §6.2) \[P\]: the specimen is cut out of a settled master pack.
//!
//! The pack is rotated **counter-clockwise by the tilting angle δ** about the centre c of its
//! usable region (positions p′ = c + R(δ)(p − c), orientations θ′ = θ + δ), and the particles
//! whose centroids fall inside the W0 × H0 rectangle centred on c are kept. The usable region
//! stays `margin` away from the container walls and floor and below the lowest point of the
//! free surface (the minimum over columns of the deposit top), so the rotated rectangle must
//! fit inside it: that is checked first and a request that does not fit fails with the sizes.
//! The specimen's frame has its bottom-left corner at the origin; four rigid walls (order
//! [`crate::measure::BOTTOM`], `TOP`, `LEFT`, `RIGHT`) are put at the particles' outer extents,
//! so nothing overlaps a wall at the start. Velocities are zero. Gravity is off in the
//! specimen (the paper's biaxial test is planar; self-weight would add ≈ 15 kPa over 240 mm of
//! steel, against σ3 = 200 kPa).

use super::SetupError;
use crate::boundary::Wall;
use crate::contact::law::ContactLaw;
use crate::{Vec2, World, WorldParams};
use serde::{Deserialize, Serialize};

/// An axis-aligned rectangle (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rect {
    /// Left edge.
    pub x0: f64,
    /// Bottom edge.
    pub y0: f64,
    /// Right edge.
    pub x1: f64,
    /// Top edge.
    pub y1: f64,
}

impl Rect {
    /// Centre.
    pub fn centre(&self) -> Vec2 {
        Vec2::new(0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1))
    }
    /// Does it contain `p`?
    pub fn contains(&self, p: Vec2) -> bool {
        p.x >= self.x0 && p.x <= self.x1 && p.y >= self.y0 && p.y <= self.y1
    }
}

/// The free surface of a pack in a container of width `width`, column by column: each column
/// (two largest particle sizes wide) has the highest particle top in it (m).
#[derive(Clone, Debug, PartialEq)]
pub struct FreeSurface {
    /// Container width (m).
    pub width: f64,
    /// Highest particle top of each column (m), left to right.
    pub tops: Vec<f64>,
}

impl FreeSurface {
    /// The free surface of `pack`.
    pub fn of(pack: &World, width: f64) -> FreeSurface {
        let dmax = (0..pack.particles.len())
            .map(|i| 2.0 * pack.bounding_radius(i))
            .fold(0.0, f64::max);
        let col = (2.0 * dmax).max(1e-9);
        let ncol = ((width / col).floor() as usize).max(1);
        let mut tops = vec![0.0f64; ncol];
        for (i, q) in pack.particles.pos.iter().enumerate() {
            let k = ((q.x / width * ncol as f64).floor().max(0.0) as usize).min(ncol - 1);
            tops[k] = tops[k].max(q.y + pack.bounding_radius(i));
        }
        FreeSurface { width, tops }
    }

    /// A flat surface at `height` (for estimates before a pack exists).
    pub fn flat(width: f64, height: f64) -> FreeSurface {
        FreeSurface {
            width,
            tops: vec![height],
        }
    }

    /// The lowest point of the surface (m).
    pub fn lowest(&self) -> f64 {
        self.tops.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// The local height of the surface at `x` (m): the lowest top of the column holding `x`
    /// and its two neighbours, so a grain sticking out of one column does not count.
    pub fn height_at(&self, x: f64) -> f64 {
        let n = self.tops.len();
        let k = ((x / self.width * n as f64).floor().max(0.0) as usize).min(n - 1);
        self.tops[k.saturating_sub(1)..(k + 2).min(n)]
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
    }
}

/// The lowest point of the free surface of a pack in a container of width `width`: the
/// minimum over columns (two largest particle sizes wide) of the highest particle top (m).
pub fn free_surface(pack: &World, width: f64) -> f64 {
    FreeSurface::of(pack, width).lowest()
}

/// Where to cut the W0 × H0 rectangle tilted by δ (`trim`) out of a pack with free surface
/// `surface` (in the pack's frame, m): horizontally at the container's centre, vertically in the
/// middle of the heights at which every point of the rotated rectangle stays `margin` inside
/// the walls and the floor and below the **local** height of the free surface
/// ([`FreeSurface::height_at`]). A rectangle that cannot fit is refused with what is missing.
pub fn place(surface: &FreeSurface, margin: f64, trim: &Trim) -> Result<Vec2, SetupError> {
    let (w0, h0, tilt) = (trim.width, trim.height, trim.tilt);
    // the rectangle's outline, relative to its centre, in the pack's frame
    let k = 64;
    let corners = [
        Vec2::new(-0.5 * w0, -0.5 * h0),
        Vec2::new(0.5 * w0, -0.5 * h0),
        Vec2::new(0.5 * w0, 0.5 * h0),
        Vec2::new(-0.5 * w0, 0.5 * h0),
    ];
    let outline: Vec<Vec2> = (0..4)
        .flat_map(|e| {
            let (a, b) = (corners[e], corners[(e + 1) % 4]);
            (0..k).map(move |j| (a + (b - a) * (j as f64 / k as f64)).rotate(-tilt))
        })
        .collect();
    let (lo_x, hi_x) = outline
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), q| {
            (l.min(q.x), h.max(q.x))
        });
    let (lo_y, hi_y) = outline
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), q| {
            (l.min(q.y), h.max(q.y))
        });
    let cx = 0.5 * surface.width;
    let (need_w, need_h) = (hi_x - lo_x, hi_y - lo_y);
    let have_w = surface.width - 2.0 * margin;
    // lowest centre: the rectangle's bottom `margin` above the floor; highest: every outline
    // point `margin` below the local surface
    let y_min = margin - lo_y;
    let y_max = outline
        .iter()
        .map(|q| surface.height_at(cx + q.x) - margin - q.y)
        .fold(f64::INFINITY, f64::min);
    if need_w > have_w || y_max < y_min {
        return Err(SetupError::DoesNotFitSurface {
            width: w0,
            height: h0,
            tilt,
            need: [need_w, need_h],
            have_width: have_w,
            short: (y_min - y_max).max(0.0),
        });
    }
    Ok(Vec2::new(cx, 0.5 * (y_min + y_max)))
}

/// The usable region of a pack: `margin` inside the walls and floor, below the free surface.
pub fn usable_region(pack: &World, container_width: f64, margin: f64) -> Rect {
    Rect {
        x0: margin,
        y0: margin,
        x1: container_width - margin,
        y1: free_surface(pack, container_width) - margin,
    }
}

/// Check that the W0 × H0 rectangle, rotated by −δ into the pack's frame, fits the region.
pub fn check_fits(region: &Rect, tilt: f64, width: f64, height: f64) -> Result<(), SetupError> {
    let (s, c) = tilt.abs().sin_cos();
    let (s, c) = (s.abs(), c.abs());
    let need_w = width * c + height * s;
    let need_h = width * s + height * c;
    let (have_w, have_h) = (region.x1 - region.x0, region.y1 - region.y0);
    if need_w > have_w || need_h > have_h {
        return Err(SetupError::DoesNotFit {
            width,
            height,
            tilt,
            need: [need_w, need_h],
            have: [have_w, have_h],
        });
    }
    Ok(())
}

/// What to cut out of a master pack (SI).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trim {
    /// Tilting angle δ (rad, counter-clockwise).
    pub tilt: f64,
    /// Specimen width W0 (m).
    pub width: f64,
    /// Specimen height H0 (m).
    pub height: f64,
    /// Friction of the four walls.
    pub wall_friction: f64,
}

/// Tilt the pack by δ about `centre` (from [`place`]) and trim the W0 × H0 specimen centred
/// there, into a new world with the given law and parameters and four fixed walls.
pub fn tilt_and_trim(
    pack: &World,
    centre: Vec2,
    trim: &Trim,
    law: Box<dyn ContactLaw>,
    params: WorldParams,
) -> Result<World, SetupError> {
    let Trim {
        tilt,
        width,
        height,
        wall_friction,
    } = *trim;
    let c = centre;
    let half = Vec2::new(0.5 * width, 0.5 * height);
    let mut w = World::new(pack.shapes.clone(), law, params);
    let p = &pack.particles;
    for i in 0..p.len() {
        let q = (p.pos[i] - c).rotate(tilt);
        if q.x.abs() <= half.x && q.y.abs() <= half.y {
            w.add_particle_with_mass(
                p.shape[i] as usize,
                q + half,
                p.angle[i] + tilt,
                p.mass[i],
                p.inertia[i],
            );
        }
    }
    if w.particles.is_empty() {
        return Err(SetupError::EmptyTrim);
    }
    let extent = |phi: f64| {
        let u = Vec2::from_angle(phi);
        (0..w.particles.len())
            .map(|i| {
                let s = &w.shapes[w.particles.shape[i] as usize];
                w.particles.pos[i].dot(u) + s.support(phi - w.particles.angle[i])
            })
            .fold(f64::NEG_INFINITY, f64::max)
    };
    let gap = 1e-7;
    let (right, top) = (extent(0.0) + gap, extent(std::f64::consts::FRAC_PI_2) + gap);
    let (left, bottom) = (
        -extent(std::f64::consts::PI) - gap,
        -extent(-std::f64::consts::FRAC_PI_2) - gap,
    );
    w.add_wall(Wall::new(
        Vec2::new(0.0, bottom),
        Vec2::new(0.0, 1.0),
        wall_friction,
    ));
    w.add_wall(Wall::new(
        Vec2::new(0.0, top),
        Vec2::new(0.0, -1.0),
        wall_friction,
    ));
    w.add_wall(Wall::new(
        Vec2::new(left, 0.0),
        Vec2::new(1.0, 0.0),
        wall_friction,
    ));
    w.add_wall(Wall::new(
        Vec2::new(right, 0.0),
        Vec2::new(-1.0, 0.0),
        wall_friction,
    ));
    Ok(w)
}

/// Total solid area of the particles (m² per unit thickness; overlaps not subtracted).
pub fn solid_area(world: &World) -> f64 {
    world
        .particles
        .shape
        .iter()
        .map(|&s| world.shapes[s as usize].area())
        .sum()
}

/// Void ratio e = (A_walls − A_s)/A_s of a four-wall specimen.
pub fn void_ratio(world: &World, solid: f64) -> f64 {
    crate::measure::WallStresses::of(world).area() / solid - 1.0
}

/// Set the normal-servo targets of the walls that are servo-controlled to σ × their current
/// side length (the top and bottom walls span the width, the laterals the height).
pub fn set_servo_targets(world: &mut World, sigma: f64) {
    use crate::boundary::AxisControl;
    use crate::measure::{BOTTOM, LEFT, RIGHT, TOP};
    let ws = crate::measure::WallStresses::of(world);
    for (k, len) in [
        (BOTTOM, ws.width),
        (TOP, ws.width),
        (LEFT, ws.height),
        (RIGHT, ws.height),
    ] {
        if let AxisControl::Servo { target, .. } = &mut world.walls[k].normal_control {
            *target = sigma * len;
        }
    }
}
