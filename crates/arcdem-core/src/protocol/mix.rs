//! The particle mix: size classes, their shapes and number ratios, and the density.
//!
//! The paper's mix (Tong et al. 2013 §2.1) is 4-arc ovals of aspect ratio 1:2 with major axes
//! 4, 2 and 1 mm (full lengths) in the number ratio 1:1:2, steel (7 800 kg/m³):
//! [`ParticleMix::paper`].

use super::SetupError;
use crate::contact::law::LawSpec;
use crate::shape::{EndArc, Polyarc, ShapeError, ShapeSpec};
use crate::{Vec2, World, WorldParams};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// One size class of a mix.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SizeClass {
    /// The shape (SI).
    pub shape: ShapeSpec,
    /// Relative number of particles of this class.
    pub number_ratio: f64,
}

/// A particle mix.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParticleMix {
    /// Size classes; a particle's shape index is its class index.
    pub classes: Vec<SizeClass>,
    /// Density ρ (kg/m³); mass per unit thickness m′ = ρ A.
    pub density: f64,
}

impl ParticleMix {
    /// Ovals (discs when `aspect_ratio` = 1) of the given major axes (full lengths, m),
    /// minor/major `aspect_ratio` and number ratios, with the area-preserving end arcs.
    pub fn ovals(
        major_axes: &[f64],
        aspect_ratio: f64,
        number_ratio: &[f64],
        density: f64,
    ) -> ParticleMix {
        let classes = major_axes
            .iter()
            .zip(number_ratio)
            .map(|(&l, &r)| SizeClass {
                shape: if aspect_ratio >= 1.0 {
                    ShapeSpec::Disc { radius: 0.5 * l }
                } else {
                    ShapeSpec::Oval {
                        a: 0.5 * l,
                        b: 0.5 * l * aspect_ratio,
                        end_arc: EndArc::AreaPreserving,
                    }
                },
                number_ratio: r,
            })
            .collect();
        ParticleMix { classes, density }
    }

    /// The paper's mix: ovals 1:2, major axes 4/2/1 mm, numbers 1:1:2, steel.
    pub fn paper() -> ParticleMix {
        Self::ovals(&[4e-3, 2e-3, 1e-3], 0.5, &[1.0, 1.0, 2.0], 7800.0)
    }

    /// A one-line description in the config's terms (mm, kg/m³), for messages: e.g.
    /// "oval 4×2, oval 2×1, oval 1×0.5 mm in the number ratio 1:1:2, 7800 kg/m³" (full axes).
    pub fn describe(&self) -> String {
        let mm = |x: f64| format!("{}", (x * 1e6).round() / 1e3);
        let sizes: Vec<String> = self
            .classes
            .iter()
            .map(|c| match &c.shape {
                ShapeSpec::Disc { radius } => format!("disc {}", mm(2.0 * radius)),
                ShapeSpec::Oval { a, b, .. } => format!("oval {}×{}", mm(2.0 * a), mm(2.0 * b)),
                ShapeSpec::Polyarc { arcs } => format!("{}-arc polyarc", arcs.len()),
            })
            .collect();
        let ratio: Vec<String> = self
            .classes
            .iter()
            .map(|c| format!("{}", c.number_ratio))
            .collect();
        format!(
            "{} mm in the number ratio {}, {} kg/m³",
            sizes.join(", "),
            ratio.join(":"),
            self.density
        )
    }

    /// The shape specs, in class order.
    pub fn shape_specs(&self) -> Vec<ShapeSpec> {
        self.classes.iter().map(|c| c.shape.clone()).collect()
    }

    /// Build and validate the shapes; the error names the class.
    pub fn shapes(&self) -> Result<Vec<Polyarc>, ShapeError> {
        self.classes
            .iter()
            .enumerate()
            .map(|(k, c)| {
                c.shape
                    .build()
                    .map_err(|e| ShapeError::Invalid(format!("size class {k}: {e}")))
            })
            .collect()
    }

    /// Exact class counts for `n` particles: largest-remainder rounding of the number ratios.
    pub fn counts(&self, n: usize) -> Vec<usize> {
        let total: f64 = self.classes.iter().map(|c| c.number_ratio).sum();
        let exact: Vec<f64> = self
            .classes
            .iter()
            .map(|c| c.number_ratio / total * n as f64)
            .collect();
        let mut counts: Vec<usize> = exact.iter().map(|x| x.floor() as usize).collect();
        let mut order: Vec<usize> = (0..counts.len()).collect();
        order.sort_by(|&i, &j| {
            let (ri, rj) = (exact[i] - exact[i].floor(), exact[j] - exact[j].floor());
            // total_cmp: ratios that are NaN or all zero (refused by the config, possible
            // through the library) order somewhere instead of panicking
            rj.total_cmp(&ri).then(i.cmp(&j))
        });
        if counts.is_empty() {
            return counts;
        }
        let mut k = 0;
        while counts.iter().sum::<usize>() < n {
            counts[order[k % order.len()]] += 1;
            k += 1;
        }
        counts
    }

    /// The class of each of `n` particles in insertion order: exact counts, shuffled.
    pub fn sequence(&self, n: usize, rng: &mut impl Rng) -> Vec<u32> {
        let mut seq: Vec<u32> = self
            .counts(n)
            .iter()
            .enumerate()
            .flat_map(|(c, &m)| std::iter::repeat_n(c as u32, m))
            .collect();
        for i in (1..seq.len()).rev() {
            seq.swap(i, rng.gen_range(0..=i));
        }
        seq
    }

    /// Number-weighted mean particle size d̄ (m): the mean of 2 × bounding radius, i.e. of the
    /// major axes for ovals (2 mm for the paper's mix). Used in the inertial number.
    pub fn mean_size(&self) -> Result<f64, ShapeError> {
        self.number_mean(|s| 2.0 * s.bounding_radius())
    }

    /// Number-weighted mean particle area (m²).
    pub fn mean_area(&self) -> Result<f64, ShapeError> {
        self.number_mean(Polyarc::area)
    }

    /// Verlet skin for this mix: a fifth of its smallest bounding radius (m). The list is
    /// rebuilt when a particle has moved half the skin, so the skin trades rebuilds (falling
    /// grains cross a small skin in a few steps) against extra candidates (which the
    /// bounding-circle test rejects cheaply); any skin gives the same contacts.
    pub fn skin(&self) -> Result<f64, ShapeError> {
        let smallest = self
            .shapes()?
            .iter()
            .map(Polyarc::bounding_radius)
            .fold(f64::MAX, f64::min);
        Ok(0.2 * smallest.max(1e-6))
    }

    /// Critical time step (s) of the densest case, one particle of each class under `law`
    /// ([`World::critical_time_step`] at a 1 % reference overlap); multiply by β.
    pub fn critical_time_step(&self, law: &LawSpec) -> Result<f64, SetupError> {
        let shapes = self.shapes()?;
        let n = shapes.len();
        let mut probe = World::new(shapes, law.build()?, WorldParams::default());
        for k in 0..n {
            probe.add_particle(k, Vec2::new(k as f64, 0.0), 0.0, self.density);
        }
        Ok(probe.critical_time_step(0.01))
    }

    /// Σ ratio_k f(shape_k) / Σ ratio_k.
    fn number_mean(&self, f: impl Fn(&Polyarc) -> f64) -> Result<f64, ShapeError> {
        let shapes = self.shapes()?;
        let total: f64 = self.classes.iter().map(|c| c.number_ratio).sum();
        Ok(shapes
            .iter()
            .zip(&self.classes)
            .map(|(s, c)| f(s) * c.number_ratio)
            .sum::<f64>()
            / total)
    }
}
