//! Small 2D vector algebra used everywhere (SI units, f64).
//!
//! Conventions: angles are in radians, measured counter-clockwise from the +x axis.
//! `perp(v) = (-v.y, v.x)` is the counter-clockwise quarter turn; in 2D the cross product
//! `a × b = a.x b.y − a.y b.x` is a scalar, and `ω × r = ω perp(r)`.

use serde::{Deserialize, Serialize};
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// A 2D vector (or point) in metres, metres per second, newtons per metre … as the field says.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Vec2 {
    /// x component
    pub x: f64,
    /// y component
    pub y: f64,
}

impl Vec2 {
    /// The zero vector.
    pub const ZERO: Vec2 = Vec2 { x: 0.0, y: 0.0 };
    /// Build from components.
    #[inline]
    pub const fn new(x: f64, y: f64) -> Self {
        Vec2 { x, y }
    }
    /// Unit vector at angle `phi` (radians, CCW from +x).
    #[inline]
    pub fn from_angle(phi: f64) -> Self {
        let (s, c) = phi.sin_cos();
        Vec2 { x: c, y: s }
    }
    /// Dot product.
    #[inline]
    pub fn dot(self, o: Vec2) -> f64 {
        self.x * o.x + self.y * o.y
    }
    /// Scalar 2D cross product `self × o`.
    #[inline]
    pub fn cross(self, o: Vec2) -> f64 {
        self.x * o.y - self.y * o.x
    }
    /// Counter-clockwise quarter turn `(-y, x)`.
    #[inline]
    pub fn perp(self) -> Vec2 {
        Vec2::new(-self.y, self.x)
    }
    /// Clockwise quarter turn `(y, -x)`.
    #[inline]
    pub fn rperp(self) -> Vec2 {
        Vec2::new(self.y, -self.x)
    }
    /// Euclidean length, √(x² + y²) (not `hypot`: libm's overflow-safe hypot cost 9 % of a
    /// pluviation, and DEM lengths are nowhere near overflow).
    #[inline]
    pub fn norm(self) -> f64 {
        self.norm2().sqrt()
    }
    /// Squared length.
    #[inline]
    pub fn norm2(self) -> f64 {
        self.dot(self)
    }
    /// Unit vector in the same direction (NaN for the zero vector).
    #[inline]
    pub fn normalized(self) -> Vec2 {
        self / self.norm()
    }
    /// Angle of the vector in (−π, π].
    #[inline]
    pub fn angle(self) -> f64 {
        self.y.atan2(self.x)
    }
    /// Rotate by an angle given as its cosine and sine.
    #[inline]
    pub fn rotate_cs(self, c: f64, s: f64) -> Vec2 {
        Vec2::new(c * self.x - s * self.y, s * self.x + c * self.y)
    }
    /// Rotate counter-clockwise by `phi` radians.
    #[inline]
    pub fn rotate(self, phi: f64) -> Vec2 {
        let (s, c) = phi.sin_cos();
        self.rotate_cs(c, s)
    }
    /// True if both components are finite.
    #[inline]
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

impl Add for Vec2 {
    type Output = Vec2;
    #[inline]
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}
impl Sub for Vec2 {
    type Output = Vec2;
    #[inline]
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}
impl Mul<f64> for Vec2 {
    type Output = Vec2;
    #[inline]
    fn mul(self, s: f64) -> Vec2 {
        Vec2::new(self.x * s, self.y * s)
    }
}
impl Mul<Vec2> for f64 {
    type Output = Vec2;
    #[inline]
    fn mul(self, v: Vec2) -> Vec2 {
        Vec2::new(self * v.x, self * v.y)
    }
}
impl Div<f64> for Vec2 {
    type Output = Vec2;
    #[inline]
    fn div(self, s: f64) -> Vec2 {
        Vec2::new(self.x / s, self.y / s)
    }
}
impl Neg for Vec2 {
    type Output = Vec2;
    #[inline]
    fn neg(self) -> Vec2 {
        Vec2::new(-self.x, -self.y)
    }
}
impl AddAssign for Vec2 {
    #[inline]
    fn add_assign(&mut self, o: Vec2) {
        self.x += o.x;
        self.y += o.y;
    }
}
impl SubAssign for Vec2 {
    #[inline]
    fn sub_assign(&mut self, o: Vec2) {
        self.x -= o.x;
        self.y -= o.y;
    }
}

/// Wrap an angle into [0, 2π).
#[inline]
pub fn wrap_2pi(phi: f64) -> f64 {
    let t = phi.rem_euclid(std::f64::consts::TAU);
    if t >= std::f64::consts::TAU {
        0.0
    } else {
        t
    }
}

/// `θ − sin θ` without cancellation for small θ: its Taylor series below 0.65 rad
/// (θ³/6 (1 − θ²/20 (1 − θ²/42 (…)))), the truncation under 10⁻¹⁹ relative there (the next
/// factor is θ²/342), and no call of `sin` for the arc pieces of ordinary contacts.
#[inline]
pub fn theta_minus_sin(t: f64) -> f64 {
    if t.abs() < 0.65 {
        let t2 = t * t;
        let f = |den: f64, rest: f64| 1.0 - t2 * (1.0 / den) * rest;
        let series = f(
            20.0,
            f(42.0, f(72.0, f(110.0, f(156.0, f(210.0, f(272.0, 1.0)))))),
        );
        t * t2 * (1.0 / 6.0) * series
    } else {
        t - t.sin()
    }
}

/// (θ − sin θ) / (2 s³) as a function of s² for an arc piece of angle θ, s = sin(θ/2) < 0.3
/// (θ < 35°): with θ = 2 asin s and sin θ = 2 s √(1 − s²),
/// θ − sin θ = 2 (asin s − s √(1 − s²)) = 2 Σ_{k≥1} d_k s^{2k+1},
/// d_k = C(2k, k) 4^{−k} · 4k / (4k² − 1) = 2/3, 1/5, 3/28, …, summed to k = 15 (the next term is
/// under 10⁻¹⁷ of the first for s < 0.3), in Estrin's order (short dependency chains). The
/// segment's area ½ r² (θ − sin θ) = r² s³ P and its centroid distance 4 r s³ / (3 (θ − sin θ))
/// = 2 r / (3 P) then need neither θ nor a trigonometric call (docs/theory.md §1.4).
#[inline]
pub fn segment_series(x: f64) -> f64 {
    segment_series_of(x, |c| c)
}

/// [`segment_series`] for any number type with `+` and `×` (`lift` makes a coefficient one):
/// f64, or the narrow phase's lanes, which then sum it in the same order, so each lane
/// gets the scalar bits.
#[inline(always)]
pub(crate) fn segment_series_of<T>(x: T, lift: impl Fn(f64) -> T) -> T
where
    T: Copy + std::ops::Add<Output = T> + std::ops::Mul<Output = T>,
{
    let d = |k: usize| lift(SEGMENT_SERIES[k]);
    let (x2, x4) = (x * x, x * x * (x * x));
    let x8 = x4 * x4;
    let e = |k: usize| d(k) + d(k + 1) * x;
    let f0 = e(0) + e(2) * x2;
    let f1 = e(4) + e(6) * x2;
    let f2 = e(8) + e(10) * x2;
    let f3 = e(12) + d(14) * x2;
    (f0 + f1 * x4) + (f2 + f3 * x4) * x8
}

/// The coefficients d_k of [`segment_series`].
const SEGMENT_SERIES: [f64; 15] = [
    2.0 / 3.0,
    1.0 / 5.0,
    3.0 / 28.0,
    5.0 / 72.0,
    35.0 / 704.0,
    63.0 / 1664.0,
    77.0 / 2560.0,
    429.0 / 17408.0,
    6435.0 / 311296.0,
    12155.0 / 688128.0,
    46189.0 / 3014656.0,
    88179.0 / 6553600.0,
    676039.0 / 56623104.0,
    1300075.0 / 121634816.0,
    5014575.0 / 520093696.0,
];

#[cfg(test)]
mod series_tests {
    use super::{segment_series, theta_minus_sin};

    /// θ − sin θ by its series summed to convergence in f64 from the small end (accurate to
    /// round-off for θ ≤ 1, where the terms fall by θ²/(2k(2k+1)) each).
    fn tms_reference(t: f64) -> f64 {
        let (mut term, mut sum, mut k) = (t * t * t / 6.0, 0.0, 1.0f64);
        let mut terms = Vec::new();
        while term.abs() > 1e-40 {
            terms.push(term);
            term *= -t * t / ((2.0 * k + 2.0) * (2.0 * k + 3.0));
            k += 1.0;
        }
        for x in terms.iter().rev() {
            sum += x;
        }
        sum
    }

    #[test]
    fn theta_minus_sin_matches_its_series_and_sin_across_the_switch() {
        for i in 1..=2000 {
            let t = 1e-4 * f64::powf(1e4, i as f64 / 2000.0); // 1e-4 … 1
            let (got, want) = (theta_minus_sin(t), tms_reference(t));
            // a few ulp for the series; t − sin t above 0.65 loses up to ~3e-15 to cancellation
            let tol = if t < 0.65 { 1e-15 } else { 5e-15 };
            assert!(
                ((got - want) / want).abs() < tol,
                "θ = {t}: {got} vs {want}"
            );
            assert_eq!(theta_minus_sin(-t), -got, "odd");
        }
        // continuous at the switch to t − sin t (which cancels a little there)
        let (a, b) = (theta_minus_sin(0.65 - 1e-12), theta_minus_sin(0.65 + 1e-12));
        assert!(((b - a) / a).abs() < 1e-10);
    }

    #[test]
    fn segment_series_gives_theta_minus_sin_from_the_half_angle_sine() {
        for i in 1..=3000 {
            let sh = 0.3 * i as f64 / 3000.0 - 1e-12;
            let theta = 2.0 * sh.asin();
            let (got, want) = (
                2.0 * sh.powi(3) * segment_series(sh * sh),
                tms_reference(theta),
            );
            assert!(
                ((got - want) / want).abs() < 2e-15,
                "s = {sh}: {got} vs {want}"
            );
        }
        assert_eq!(segment_series(0.0), 2.0 / 3.0);
    }
}
