//! The **4-arc oval** ("ellipse" of polyarcs), docs/theory.md §1.2.
//!
//! Semi-axes a ≥ b along the body x and y axes. Two end arcs of radius r1 centred at (±k, 0),
//! k = a − r1, and two side arcs of radius r2 centred at (0, ∓h), h = r2 − b (the top arc's
//! centre lies *below* the origin). Tangency |C_end − C_side| = r2 − r1 gives
//!
//! r2 = (a² + b² − 2 a r1) / (2 (b − r1)),  junction normal angle θ0 = atan2(h, k).
//!
//! Normal ranges: right end [−θ0, θ0], top [θ0, π − θ0], left end [π − θ0, π + θ0],
//! bottom [π + θ0, 2π − θ0]. Any 0 < r1 < b is a valid shape; four arcs cannot match both vertex
//! curvatures of the ellipse, so r1 is a choice. The default is **area-preserving**: r1 is
//! chosen so that A = π a b exactly (r1 = 0.6581 b, r2 = 3.4625 b for a = 2b), which makes
//! void ratio and mass exact. The alternative [`EndArc::Osculating`] matches the curvature at the
//! major vertex, r1 = b²/a.
//!
//! Closed forms (sectors minus the kite of the four centres; parallel-axis theorem):
//!
//! A = 2 θ0 r1² + (π − 2θ0) r2² − 2 k h
//!
//! J = 2[θ0 r1⁴/2 + θ0 r1²((k + d1)² − d1²)] + 2[α2 r2⁴/2 + α2 r2²((d2 − h)² − d2²)]
//!     − 2kh(k² + h²)/6,
//! with α2 = π/2 − θ0, d1 = 2 r1 sin θ0/(3θ0), d2 = 2 r2 sin α2/(3α2).

use crate::math::Vec2;
use crate::shape::{Arc, Polyarc, ShapeError};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How the end-arc radius r1 of a 4-arc oval is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum EndArc {
    /// r1 such that the oval's area equals the ellipse's, π a b (default).
    #[default]
    AreaPreserving,
    /// r1 = b²/a, the ellipse's curvature radius at the major vertex.
    Osculating,
    /// r1 = the given fraction of b, 0 < f < 1.
    FractionOfMinor(f64),
}

/// The parameters of a 4-arc oval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Oval {
    /// Semi-major axis a (m).
    pub a: f64,
    /// Semi-minor axis b (m).
    pub b: f64,
    /// End-arc radius r1 (m).
    pub r1: f64,
    /// Side-arc radius r2 (m).
    pub r2: f64,
    /// Junction normal angle θ0 (rad).
    pub theta0: f64,
}

impl Oval {
    /// An oval with semi-axes a > b > 0 and the chosen end arc.
    pub fn new(a: f64, b: f64, end_arc: EndArc) -> Result<Self, ShapeError> {
        if !(a.is_finite() && b.is_finite() && b > 0.0 && a > b) {
            return Err(ShapeError::Invalid(format!(
                "oval semi-axes must satisfy a > b > 0 (got a = {a}, b = {b}); use a disc for a = b"
            )));
        }
        let r1 = match end_arc {
            EndArc::Osculating => b * b / a,
            EndArc::FractionOfMinor(f) => {
                if !(f > 0.0 && f < 1.0) {
                    return Err(ShapeError::Invalid(format!(
                        "end-arc fraction of b must lie in (0, 1), got {f}"
                    )));
                }
                f * b
            }
            EndArc::AreaPreserving => {
                let target = PI * a * b;
                let (mut lo, mut hi) = (1e-6 * b, b * (1.0 - 1e-9));
                // A(r1) grows with r1 from below πab (small r1) to the stadium's area (r1 → b).
                for _ in 0..200 {
                    let mid = 0.5 * (lo + hi);
                    if Self::from_r1(a, b, mid).area() < target {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                0.5 * (lo + hi)
            }
        };
        Ok(Self::from_r1(a, b, r1))
    }

    fn from_r1(a: f64, b: f64, r1: f64) -> Self {
        let r2 = (a * a + b * b - 2.0 * a * r1) / (2.0 * (b - r1));
        let theta0 = (r2 - b).atan2(a - r1);
        Oval {
            a,
            b,
            r1,
            r2,
            theta0,
        }
    }

    /// k = a − r1, the end-arc centre offset.
    pub fn k(&self) -> f64 {
        self.a - self.r1
    }
    /// h = r2 − b, the side-arc centre offset.
    pub fn h(&self) -> f64 {
        self.r2 - self.b
    }

    /// Closed-form area (m²).
    pub fn area(&self) -> f64 {
        let (t0, r1, r2) = (self.theta0, self.r1, self.r2);
        2.0 * t0 * r1 * r1 + (PI - 2.0 * t0) * r2 * r2 - 2.0 * self.k() * self.h()
    }

    /// Closed-form polar second moment of area about the centre (m⁴).
    pub fn polar_moment(&self) -> f64 {
        let (t0, r1, r2, k, h) = (self.theta0, self.r1, self.r2, self.k(), self.h());
        let a2 = PI / 2.0 - t0;
        let d1 = 2.0 * r1 * t0.sin() / (3.0 * t0);
        let d2 = 2.0 * r2 * a2.sin() / (3.0 * a2);
        2.0 * (t0 * r1.powi(4) / 2.0 + t0 * r1 * r1 * ((k + d1).powi(2) - d1 * d1))
            + 2.0 * (a2 * r2.powi(4) / 2.0 + a2 * r2 * r2 * ((d2 - h).powi(2) - d2 * d2))
            - 2.0 * k * h * (k * k + h * h) / 6.0
    }

    /// The four arcs, counter-clockwise from the right end arc.
    pub fn arcs(&self) -> Vec<Arc> {
        let (t0, k, h) = (self.theta0, self.k(), self.h());
        vec![
            Arc {
                centre: Vec2::new(k, 0.0),
                radius: self.r1,
                start: -t0,
                end: t0,
            },
            Arc {
                centre: Vec2::new(0.0, -h),
                radius: self.r2,
                start: t0,
                end: PI - t0,
            },
            Arc {
                centre: Vec2::new(-k, 0.0),
                radius: self.r1,
                start: PI - t0,
                end: PI + t0,
            },
            Arc {
                centre: Vec2::new(0.0, h),
                radius: self.r2,
                start: PI + t0,
                end: 2.0 * PI - t0,
            },
        ]
    }

    /// The oval as a validated polyarc.
    pub fn polyarc(&self) -> Result<Polyarc, ShapeError> {
        Polyarc::new(self.arcs())
    }
}
