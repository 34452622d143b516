//! Diagnostics of a [`World`]: critical time step, energies and powers, the unbalanced-force
//! ratio, and the state hash that pins a run bit for bit.

use super::World;
use crate::dynamics::particle_time_scale;

impl World {
    /// Critical time step Δt_c = min over particles of min(√(m/k), √(I/(k R_b²))), with k the
    /// law's tangent stiffness between the particle's two flattest arcs overlapping by
    /// `reference_overlap` × its half-width (docs/theory.md §2.3). Multiply by a safety factor β.
    /// Wall contacts are √2 stiffer at the same depth but act on the full mass instead of the
    /// pair's reduced one, so their ω Δt is below a pair's (0.30 against 0.35 at β = 0.25):
    /// the pair estimate covers them (derived in docs/theory.md §2.3).
    pub fn critical_time_step(&self, reference_overlap: f64) -> f64 {
        let p = &self.particles;
        (0..p.len())
            .map(|i| {
                let s = &self.shapes[p.shape[i] as usize];
                let rmax = s.arcs().iter().map(|a| a.radius).fold(0.0, f64::max);
                let k = self.law.stiffness_at(
                    reference_overlap * self.particles.half_width[i],
                    rmax,
                    rmax,
                );
                particle_time_scale(p.mass[i], p.inertia[i], self.particles.bounding[i], k)
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// Kinetic energy, translational + rotational (J/m).
    pub fn kinetic_energy(&self) -> f64 {
        let p = &self.particles;
        (0..p.len())
            .map(|i| {
                0.5 * p.mass[i] * p.vel[i].norm2() + 0.5 * p.inertia[i] * p.omega[i] * p.omega[i]
            })
            .sum()
    }

    /// Number of active particle–particle contacts.
    pub fn active_contacts(&self) -> usize {
        self.contacts.iter().filter(|c| c.active).count()
    }

    /// Mean unbalanced-force ratio Σ|F_unbalanced| / Σ|F_contact| over particles (0 with no
    /// contacts): the standard equilibrium measure.
    pub fn unbalanced_force_ratio(&self) -> f64 {
        let p = &self.particles;
        let unbal: f64 = p.force.iter().map(|f| f.norm()).sum();
        let contact: f64 = self
            .contacts
            .iter()
            .filter(|c| c.active)
            .map(|c| 2.0 * c.force.norm())
            .sum::<f64>()
            + self
                .wall_contacts
                .iter()
                .filter(|c| c.active)
                .map(|c| c.force_on_particle.norm())
                .sum::<f64>();
        if contact > 0.0 {
            unbal / contact
        } else {
            0.0
        }
    }

    /// Power dissipated by local damping now (W/m, ≥ 0): α Σ (|F_x||u_x| + |F_y||u_y| + |M||ω|)
    /// over the damped particles, with F, M the unbalanced force and torque of the last step and
    /// u the velocity relative to the damping frame. In a quasi-static test it is a small fraction
    /// of the power the walls put in; a large fraction means the damping carries load (a drag on
    /// the specimen's non-affine motion) and the measured strength depends on α and the rate.
    pub fn local_damping_power(&self) -> f64 {
        let alpha = self.params.local_damping;
        if alpha <= 0.0 {
            return 0.0;
        }
        let p = &self.particles;
        let (mode, frame) = (self.params.damping_mode, self.params.damping_frame);
        (0..p.len())
            .filter(|&i| mode.applies(p.contacts[i]))
            .map(|i| {
                let u = p.vel[i] - frame.at(p.pos[i]);
                let f = p.force[i];
                f.x.abs() * u.x.abs() + f.y.abs() * u.y.abs() + p.torque[i].abs() * p.omega[i].abs()
            })
            .sum::<f64>()
            * alpha
    }

    /// Power the walls put into the particles now (W/m): Σ −F_w · v_w, F_w the force of the
    /// particles on wall w.
    pub fn wall_power(&self) -> f64 {
        self.walls.iter().map(|w| -w.force.dot(w.velocity)).sum()
    }

    /// A hash of the full continuation state, bit for bit: positions, angles, velocities and
    /// spins of the particles; the tangential springs of the particle pairs (in pair order) and
    /// of the particle–wall contacts; the walls' positions, velocities and the servos' learned
    /// feed-forward speeds; time, step and the failed-geometry count. Equal hashes mean equal
    /// dynamic states; the law, the time step and the other parameters (which a saved state
    /// carries beside it) are not hashed.
    pub fn state_hash(&self) -> u64 {
        let mut h: u64 = 0xcbf29ce484222325;
        let mut eat = |x: u64| {
            for b in x.to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x100000001b3);
            }
        };
        let p = &self.particles;
        for i in 0..p.len() {
            for x in [
                p.pos[i].x, p.pos[i].y, p.angle[i], p.vel[i].x, p.vel[i].y, p.omega[i],
            ] {
                eat(x.to_bits());
            }
        }
        for (pr, &s) in self.neighbours.pairs.iter().zip(&self.history) {
            if s != 0.0 {
                eat(((pr[0] as u64) << 32) | pr[1] as u64);
                eat(s.to_bits());
            }
        }
        for (k, &s) in self.wall_history.iter().enumerate() {
            if s != 0.0 {
                eat(k as u64);
                eat(s.to_bits());
            }
        }
        for w in &self.walls {
            for x in [
                w.point.x,
                w.point.y,
                w.velocity.x,
                w.velocity.y,
                w.normal_feed_forward,
                w.tangential_feed_forward,
            ] {
                eat(x.to_bits());
            }
        }
        eat(self.time.to_bits());
        eat(self.step_index);
        eat(self.geometry_failures);
        h
    }

    /// Contact geometries that failed in this world's life (an overlap whose outline crossings
    /// could not be paired or held: that contact carried no force for that step). Zero in a
    /// healthy run; a saved state keeps the count.
    pub fn geometry_failures(&self) -> u64 {
        self.geometry_failures
    }

    /// Bounding radius of particle i (m).
    pub fn bounding_radius(&self, i: usize) -> f64 {
        self.particles.bounding[i]
    }
}
