//! Shape-pair dispatch: for a candidate pair (or a particle and a wall), choose the narrow-phase
//! routine by the shapes (disc–disc fast path, general polyarc–polyarc, disc–wall,
//! polyarc–wall), then the relative motion at the contact point and the contact law.

use super::contacts::{ContactRecord, WallContact};
use super::World;
use crate::contact::law::{ContactLaw, PairMotion};
use crate::narrow_phase::{
    disc_disc, disc_wall, polyarc_polyarc_near_hints, polyarc_wall_checked, ArcHint,
    ContactGeometry,
};

/// What a pair carries over from the last step to save work. The result changes only in the
/// round-off case of [`crate::narrow_phase::polyarc_polyarc_near_gap`]'s `touching` (bodies
/// apart by about an ulp along the centre line).
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct PairHints {
    /// The pair touched at the last step.
    pub(super) touching: bool,
    /// The arcs of its two-crossing lens or junction contact then.
    pub(super) hint: ArcHint,
}

impl World {
    /// One pair: geometry, relative motion, law (`hints`: what the pair carried over from the
    /// last step, see [`PairHints`]). Returns (record, new history, depth ratio, a lower bound
    /// on the distance between the two bodies when they are apart, else 0, the hint for the
    /// next step: the arcs of the lens or junction contact now).
    pub(super) fn pair_contact<L: ContactLaw + ?Sized>(
        &self,
        a: usize,
        b: usize,
        hist: f64,
        law: &L,
        disc_fast: bool,
        hints: PairHints,
    ) -> (ContactRecord, f64, f64, f64, ArcHint) {
        let PairHints {
            touching,
            hint: arc_hint,
        } = hints;
        let p = &self.particles;
        let d = p.pos[b] - p.pos[a];
        let rb = self.particles.bounding[a] + self.particles.bounding[b];
        let d2 = d.norm2();
        if d2 >= rb * rb {
            // the bounding circles are apart, and the bodies (inside them) at least as far:
            // the gap bound lets the pass skip the pair until the particles have moved that
            // much (with 0 here, 3 000 of OVAL10K's 39 000 candidate pairs came back every
            // step: docs/performance.md, "Eighth round")
            return (
                ContactRecord::default(),
                0.0,
                0.0,
                d2.sqrt() - rb,
                ArcHint::None,
            );
        }
        let mut gap = 0.0;
        let mut next_hint = ArcHint::None;
        // a disc's bounding radius is its radius (`bounding` is copied from the shape); a
        // world of discs only never comes here (its pairs take `disc_pairs`)
        let both_discs = self.any_discs
            && self.shapes[p.shape[a] as usize].is_disc()
            && self.shapes[p.shape[b] as usize].is_disc();
        let geom: Option<ContactGeometry> = if both_discs {
            disc_disc(p.pos[a], p.bounding[a], p.pos[b], p.bounding[b], !disc_fast)
        } else {
            let (result, separation, arcs) = polyarc_polyarc_near_hints(
                self.arcs_of(a),
                p.pos[a],
                self.particles.bounding[a],
                self.arcs_of(b),
                p.pos[b],
                self.particles.bounding[b],
                touching,
                arc_hint,
            );
            gap = separation;
            next_hint = arcs;
            match result {
                Ok(g) => g,
                Err(_) => {
                    let lost = ContactRecord {
                        failed: true,
                        ..Default::default()
                    };
                    // no force this step; the spring is kept for the next
                    return (lost, hist, 0.0, 0.0, ArcHint::None);
                }
            }
        };
        let Some(g) = geom else {
            return (ContactRecord::default(), 0.0, 0.0, gap, ArcHint::None);
        };
        let (rec, history, ratio) = self.contact_of(a, b, &g, hist, law);
        (rec, history, ratio, 0.0, next_hint)
    }

    /// A pair's contact from its geometry: the relative motion at the contact point, the law,
    /// the record. Returns (record, new history, depth ratio).
    #[inline(always)]
    pub(super) fn contact_of<L: ContactLaw + ?Sized>(
        &self,
        a: usize,
        b: usize,
        g: &ContactGeometry,
        hist: f64,
        law: &L,
    ) -> (ContactRecord, f64, f64) {
        let p = &self.particles;
        let ra = g.point - p.pos[a];
        let rbv = g.point - p.pos[b];
        let va = p.vel[a] + ra.perp() * p.omega[a];
        let vb = p.vel[b] + rbv.perp() * p.omega[b];
        let dv = vb - va;
        let t = g.normal.perp();
        let motion = PairMotion {
            vn: dv.dot(g.normal),
            vt: dv.dot(t),
            mass: p.mass[a] * p.mass[b] / (p.mass[a] + p.mass[b]),
            friction: self.params.friction,
            dt: self.params.dt,
        };
        let f = law.force(g, &motion, hist);
        let force = g.normal * f.normal + t * f.tangential;
        let ratio = g.depth / p.half_width[a].min(p.half_width[b]);
        (
            ContactRecord {
                active: true,
                force,
                point: g.point,
                normal: g.normal,
                normal_force: f.normal,
                tangential_force: f.tangential,
                normal_stiffness: f.normal_stiffness,
                depth: g.depth,
                sliding: f.sliding,
                failed: false,
            },
            f.history,
            ratio,
        )
    }

    /// Particle `i` against wall `w`: geometry (disc or polyarc), relative motion, law.
    /// Returns (contact, new tangential history).
    pub(super) fn wall_contact(&self, i: usize, w: usize, hist: f64) -> (WallContact, f64) {
        let wall = &self.walls[w];
        let p = &self.particles;
        if wall.distance(p.pos[i]) >= self.particles.bounding[i] {
            return (WallContact::default(), 0.0);
        }
        let shape = &self.shapes[p.shape[i] as usize];
        let g = if shape.is_disc() {
            disc_wall(
                p.pos[i],
                shape.bounding_radius(),
                wall,
                self.law.needs_area(),
            )
        } else {
            match polyarc_wall_checked(self.arcs_of(i), wall.point, wall.normal) {
                Ok(g) => g,
                Err(_) => {
                    let lost = WallContact {
                        failed: true,
                        ..Default::default()
                    };
                    return (lost, hist);
                }
            }
        };
        let Some(g) = g else {
            return (WallContact::default(), 0.0);
        };
        let r = g.point - p.pos[i];
        let vp = p.vel[i] + r.perp() * p.omega[i];
        let dv = wall.velocity - vp; // B (wall) relative to A (particle)
        let t = g.normal.perp();
        let motion = PairMotion {
            vn: dv.dot(g.normal),
            vt: dv.dot(t),
            mass: p.mass[i],
            friction: wall.friction,
            dt: self.params.dt,
        };
        let f = self.law.force(&g, &motion, hist);
        let on_wall = g.normal * f.normal + t * f.tangential;
        let on_particle = -on_wall;
        (
            WallContact {
                active: true,
                force_on_particle: on_particle,
                torque_on_particle: r.cross(on_particle),
                kn: f.normal_stiffness,
                kt: f.tangential_stiffness,
                cn: f.normal_damping,
                failed: false,
                depth_ratio: g.depth / p.half_width[i],
                history: f.history,
            },
            f.history,
        )
    }
}
