//! Two or four f64 lanes (`F2`, `F4`) and 2D vectors of them (`V2`, `V4`), for evaluating
//! independent contacts side by side (docs/performance.md, "Two lenses at a time" and "Tenth
//! round"). Every operation is the IEEE operation of its scalar counterpart on each
//! lane (add, subtract, multiply, divide, square root, comparisons, sign flips), so a lane's
//! result is the scalar code's bit for bit when the lane performs the same operations in the
//! same order. On x86-64 two lanes are one SSE2 register (part of the base instruction set: one
//! `sqrtpd` or `divpd` serves both lanes, which is the point: the contact geometry is a chain of
//! square roots and divisions that a single contact cannot overlap), and four are one AVX
//! register where the build enables AVX (the project's x86-64-v3 build); elsewhere plain f64s.
//! [`FL`], [`VL`] and [`LANES`] are the widest lanes this build has: what the lens kernel uses.

// an AVX build runs the kernel on four lanes: the two-lane types are then the baseline
// build's, kept (and tested) in this one too
#![cfg_attr(all(target_arch = "x86_64", target_feature = "avx"), allow(dead_code))]

use crate::math::Vec2;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A lane mask: bit l set when the condition holds in lane l.
pub(crate) type M2 = u8;

/// The mask of two per-lane conditions (bit 0: lane 0, bit 1: lane 1). Used by the portable
/// two lanes' comparisons and the tests; the kernel builds its masks with [`mask_of`].
#[inline(always)]
#[cfg_attr(all(target_arch = "x86_64", not(test)), allow(dead_code))]
pub(crate) fn mask(lane0: bool, lane1: bool) -> M2 {
    lane0 as u8 | (lane1 as u8) << 1
}

/// The mask of [`LANES`] per-lane conditions (bit l: lane l).
#[inline(always)]
pub(crate) fn mask_of(lanes: [bool; LANES]) -> M2 {
    let mut m = 0;
    for (l, &b) in lanes.iter().enumerate() {
        m |= (b as u8) << l;
    }
    m
}

/// Every lane of `n`.
#[inline(always)]
pub(crate) const fn all_lanes(n: usize) -> M2 {
    ((1u16 << n) - 1) as u8
}

#[cfg(target_arch = "x86_64")]
mod imp {
    use std::arch::x86_64::*;

    /// Two f64 lanes.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct F2(__m128d);

    impl F2 {
        /// Lane 0 is `a`, lane 1 is `b`.
        #[inline(always)]
        pub(crate) fn new(a: f64, b: f64) -> F2 {
            // SAFETY: SSE2 is in the x86-64 baseline (every such CPU has it)
            unsafe { F2(_mm_set_pd(b, a)) }
        }
        #[inline(always)]
        pub(crate) fn from_lanes(v: [f64; 2]) -> F2 {
            F2::new(v[0], v[1])
        }
        #[inline(always)]
        pub(crate) fn splat(v: f64) -> F2 {
            // SAFETY: SSE2 is in the x86-64 baseline (every such CPU has it)
            unsafe { F2(_mm_set1_pd(v)) }
        }
        #[inline(always)]
        pub(crate) fn lanes(self) -> [f64; 2] {
            // SAFETY: SSE2 is in the x86-64 baseline (every such CPU has it)
            unsafe {
                [
                    _mm_cvtsd_f64(self.0),
                    _mm_cvtsd_f64(_mm_unpackhi_pd(self.0, self.0)),
                ]
            }
        }
        #[inline(always)]
        pub(crate) fn sqrt(self) -> F2 {
            // SAFETY: SSE2 is in the x86-64 baseline (every such CPU has it)
            unsafe { F2(_mm_sqrt_pd(self.0)) }
        }
        /// |x| (the sign bit cleared, as `f64::abs`).
        #[inline(always)]
        pub(crate) fn abs(self) -> F2 {
            // SAFETY: SSE2 is in the x86-64 baseline (every such CPU has it)
            unsafe { F2(_mm_andnot_pd(_mm_set1_pd(-0.0), self.0)) }
        }
        #[inline(always)]
        pub(crate) fn ge(self, o: F2) -> u8 {
            // SAFETY: SSE2 is in the x86-64 baseline (every such CPU has it)
            unsafe { _mm_movemask_pd(_mm_cmpge_pd(self.0, o.0)) as u8 }
        }
        #[inline(always)]
        pub(crate) fn gt(self, o: F2) -> u8 {
            // SAFETY: SSE2 is in the x86-64 baseline (every such CPU has it)
            unsafe { _mm_movemask_pd(_mm_cmpgt_pd(self.0, o.0)) as u8 }
        }
        #[inline(always)]
        pub(crate) fn le(self, o: F2) -> u8 {
            // SAFETY: SSE2 is in the x86-64 baseline (every such CPU has it)
            unsafe { _mm_movemask_pd(_mm_cmple_pd(self.0, o.0)) as u8 }
        }
        #[inline(always)]
        pub(crate) fn lt(self, o: F2) -> u8 {
            // SAFETY: SSE2 is in the x86-64 baseline (every such CPU has it)
            unsafe { _mm_movemask_pd(_mm_cmplt_pd(self.0, o.0)) as u8 }
        }
        #[inline(always)]
        pub(crate) fn add(self, o: F2) -> F2 {
            // SAFETY: SSE2 is in the x86-64 baseline (every such CPU has it)
            unsafe { F2(_mm_add_pd(self.0, o.0)) }
        }
        #[inline(always)]
        pub(crate) fn sub(self, o: F2) -> F2 {
            // SAFETY: SSE2 is in the x86-64 baseline (every such CPU has it)
            unsafe { F2(_mm_sub_pd(self.0, o.0)) }
        }
        #[inline(always)]
        pub(crate) fn mul(self, o: F2) -> F2 {
            // SAFETY: SSE2 is in the x86-64 baseline (every such CPU has it)
            unsafe { F2(_mm_mul_pd(self.0, o.0)) }
        }
        #[inline(always)]
        pub(crate) fn div(self, o: F2) -> F2 {
            // SAFETY: SSE2 is in the x86-64 baseline (every such CPU has it)
            unsafe { F2(_mm_div_pd(self.0, o.0)) }
        }
        /// −x (the sign bit flipped, as unary minus on f64).
        #[inline(always)]
        pub(crate) fn neg(self) -> F2 {
            // SAFETY: SSE2 is in the x86-64 baseline (every such CPU has it)
            unsafe { F2(_mm_xor_pd(self.0, _mm_set1_pd(-0.0))) }
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod imp {
    /// Two f64 lanes.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct F2([f64; 2]);

    impl F2 {
        #[inline(always)]
        fn map(self, f: impl Fn(f64) -> f64) -> F2 {
            F2([f(self.0[0]), f(self.0[1])])
        }
        #[inline(always)]
        fn zip(self, o: F2, f: impl Fn(f64, f64) -> f64) -> F2 {
            F2([f(self.0[0], o.0[0]), f(self.0[1], o.0[1])])
        }
        #[inline(always)]
        fn test(self, o: F2, f: impl Fn(f64, f64) -> bool) -> u8 {
            super::mask(f(self.0[0], o.0[0]), f(self.0[1], o.0[1]))
        }
        pub(crate) fn new(a: f64, b: f64) -> F2 {
            F2([a, b])
        }
        pub(crate) fn from_lanes(v: [f64; 2]) -> F2 {
            F2(v)
        }
        pub(crate) fn splat(v: f64) -> F2 {
            F2([v, v])
        }
        pub(crate) fn lanes(self) -> [f64; 2] {
            self.0
        }
        pub(crate) fn sqrt(self) -> F2 {
            self.map(f64::sqrt)
        }
        pub(crate) fn abs(self) -> F2 {
            self.map(f64::abs)
        }
        pub(crate) fn ge(self, o: F2) -> u8 {
            self.test(o, |a, b| a >= b)
        }
        pub(crate) fn gt(self, o: F2) -> u8 {
            self.test(o, |a, b| a > b)
        }
        pub(crate) fn le(self, o: F2) -> u8 {
            self.test(o, |a, b| a <= b)
        }
        pub(crate) fn lt(self, o: F2) -> u8 {
            self.test(o, |a, b| a < b)
        }
        pub(crate) fn add(self, o: F2) -> F2 {
            self.zip(o, |a, b| a + b)
        }
        pub(crate) fn sub(self, o: F2) -> F2 {
            self.zip(o, |a, b| a - b)
        }
        pub(crate) fn mul(self, o: F2) -> F2 {
            self.zip(o, |a, b| a * b)
        }
        pub(crate) fn div(self, o: F2) -> F2 {
            self.zip(o, |a, b| a / b)
        }
        pub(crate) fn neg(self) -> F2 {
            self.map(|a| -a)
        }
    }
}

pub(crate) use imp::F2;

impl F2 {
    /// Lane l from `a` where bit l of `m` is set, else from `b` (moves only).
    #[inline(always)]
    pub(crate) fn select(m: M2, a: F2, b: F2) -> F2 {
        let (a, b) = (a.lanes(), b.lanes());
        F2::new(
            if m & 1 != 0 { a[0] } else { b[0] },
            if m & 2 != 0 { a[1] } else { b[1] },
        )
    }
}

/// Four f64 lanes in one AVX register (builds that enable AVX).
#[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
mod imp4 {
    use std::arch::x86_64::*;

    /// Four f64 lanes.
    #[derive(Clone, Copy, Debug)]
    pub(crate) struct F4(__m256d);

    // SAFETY (every block below): this module is compiled only where the build enables AVX
    // (`target_feature = "avx"`), which already lets the compiler emit AVX anywhere in the
    // crate: a binary of such a build needs an AVX CPU whether or not these intrinsics are
    // used (`check_cpu`, arcdem's main, refuses to start on a CPU without it)
    impl F4 {
        /// (built in registers: four scalar stores then one wide load would stall the load
        /// on store forwarding)
        #[inline(always)]
        pub(crate) fn from_lanes(v: [f64; 4]) -> F4 {
            unsafe { F4(_mm256_set_pd(v[3], v[2], v[1], v[0])) }
        }
        /// Lane l from `a` where bit l of `m` is set, else from `b` (moves only: a blend on
        /// each lane's sign bit of a mask of all-ones or zero lanes).
        #[inline(always)]
        pub(crate) fn select(m: u8, a: F4, b: F4) -> F4 {
            let bit = |l: u8| -(((m >> l) & 1) as i64);
            unsafe {
                let mv = _mm256_castsi256_pd(_mm256_set_epi64x(bit(3), bit(2), bit(1), bit(0)));
                F4(_mm256_blendv_pd(b.0, a.0, mv))
            }
        }
        #[inline(always)]
        pub(crate) fn splat(v: f64) -> F4 {
            unsafe { F4(_mm256_set1_pd(v)) }
        }
        #[inline(always)]
        pub(crate) fn lanes(self) -> [f64; 4] {
            let mut out = [0.0; 4];
            unsafe { _mm256_storeu_pd(out.as_mut_ptr(), self.0) };
            out
        }
        #[inline(always)]
        pub(crate) fn sqrt(self) -> F4 {
            unsafe { F4(_mm256_sqrt_pd(self.0)) }
        }
        /// |x| (the sign bit cleared, as `f64::abs`).
        #[inline(always)]
        pub(crate) fn abs(self) -> F4 {
            unsafe { F4(_mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0)) }
        }
        // the ordered predicates: false where either side is NaN, as f64's comparisons
        #[inline(always)]
        pub(crate) fn ge(self, o: F4) -> u8 {
            unsafe { _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_GE_OQ>(self.0, o.0)) as u8 }
        }
        #[inline(always)]
        pub(crate) fn gt(self, o: F4) -> u8 {
            unsafe { _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(self.0, o.0)) as u8 }
        }
        #[inline(always)]
        pub(crate) fn le(self, o: F4) -> u8 {
            unsafe { _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LE_OQ>(self.0, o.0)) as u8 }
        }
        #[inline(always)]
        pub(crate) fn lt(self, o: F4) -> u8 {
            unsafe { _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0)) as u8 }
        }
        #[inline(always)]
        pub(crate) fn add(self, o: F4) -> F4 {
            unsafe { F4(_mm256_add_pd(self.0, o.0)) }
        }
        #[inline(always)]
        pub(crate) fn sub(self, o: F4) -> F4 {
            unsafe { F4(_mm256_sub_pd(self.0, o.0)) }
        }
        #[inline(always)]
        pub(crate) fn mul(self, o: F4) -> F4 {
            unsafe { F4(_mm256_mul_pd(self.0, o.0)) }
        }
        #[inline(always)]
        pub(crate) fn div(self, o: F4) -> F4 {
            unsafe { F4(_mm256_div_pd(self.0, o.0)) }
        }
        /// −x (the sign bit flipped, as unary minus on f64).
        #[inline(always)]
        pub(crate) fn neg(self) -> F4 {
            unsafe { F4(_mm256_xor_pd(self.0, _mm256_set1_pd(-0.0))) }
        }
    }
}

#[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
pub(crate) use imp4::F4;

/// The widest lanes of this build, which the lens kernel runs on: four (AVX) or two.
#[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
pub(crate) use self::{F4 as FL, V4 as VL};
#[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
pub(crate) const LANES: usize = 4;
#[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
pub(crate) use self::{F2 as FL, V2 as VL};
#[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
pub(crate) const LANES: usize = 2;

/// The operator trait `$tr` of lane type `$F` as its lane operation `$f`.
macro_rules! binop {
    ($F:ident, $tr:ident, $f:ident) => {
        impl $tr for $F {
            type Output = $F;
            #[inline(always)]
            fn $f(self, o: $F) -> $F {
                $F::$f(self, o)
            }
        }
    };
}

/// What every lane type has beyond its register operations: selection, `f64::max`/`min`,
/// the operators, and its 2D vector type with [`Vec2`]'s operations in their operation order.
macro_rules! lanes_common {
    ($F:ident, $V:ident, $n:expr) => {
        impl $F {
            /// `f64::max` on each lane (its NaN and signed-zero rules, not `maxpd`'s).
            #[inline(always)]
            pub(crate) fn max(self, o: $F) -> $F {
                let (a, b) = (self.lanes(), o.lanes());
                $F::from_lanes(std::array::from_fn(|l| a[l].max(b[l])))
            }
            /// `f64::min` on each lane.
            #[inline(always)]
            pub(crate) fn min(self, o: $F) -> $F {
                let (a, b) = (self.lanes(), o.lanes());
                $F::from_lanes(std::array::from_fn(|l| a[l].min(b[l])))
            }
        }

        binop!($F, Add, add);
        binop!($F, Sub, sub);
        binop!($F, Mul, mul);
        binop!($F, Div, div);
        impl Neg for $F {
            type Output = $F;
            #[inline(always)]
            fn neg(self) -> $F {
                $F::neg(self)
            }
        }

        /// 2D vectors, one per lane, with [`Vec2`]'s operations in its operation order.
        #[derive(Clone, Copy, Debug)]
        pub(crate) struct $V {
            pub x: $F,
            pub y: $F,
        }

        #[allow(dead_code)]
        impl $V {
            /// Lane l is `v[l]`.
            #[inline(always)]
            pub(crate) fn from_lanes(v: [Vec2; $n]) -> $V {
                $V {
                    x: $F::from_lanes(std::array::from_fn(|l| v[l].x)),
                    y: $F::from_lanes(std::array::from_fn(|l| v[l].y)),
                }
            }
            #[inline(always)]
            pub(crate) fn splat(v: Vec2) -> $V {
                $V {
                    x: $F::splat(v.x),
                    y: $F::splat(v.y),
                }
            }
            /// The lanes' vectors.
            #[inline(always)]
            pub(crate) fn lanes(self) -> [Vec2; $n] {
                let (x, y) = (self.x.lanes(), self.y.lanes());
                std::array::from_fn(|l| Vec2::new(x[l], y[l]))
            }
            /// x·x + y·y, as [`Vec2::dot`].
            #[inline(always)]
            pub(crate) fn dot(self, o: $V) -> $F {
                self.x * o.x + self.y * o.y
            }
            /// x·o.y − y·o.x, as [`Vec2::cross`].
            #[inline(always)]
            pub(crate) fn cross(self, o: $V) -> $F {
                self.x * o.y - self.y * o.x
            }
            #[inline(always)]
            pub(crate) fn norm2(self) -> $F {
                self.dot(self)
            }
            #[inline(always)]
            pub(crate) fn norm(self) -> $F {
                self.norm2().sqrt()
            }
            /// (−y, x), as [`Vec2::perp`].
            #[inline(always)]
            pub(crate) fn perp(self) -> $V {
                $V {
                    x: -self.y,
                    y: self.x,
                }
            }
            /// (y, −x), as [`Vec2::rperp`].
            #[inline(always)]
            pub(crate) fn rperp(self) -> $V {
                $V {
                    x: self.y,
                    y: -self.x,
                }
            }
            #[inline(always)]
            pub(crate) fn scale(self, s: $F) -> $V {
                $V {
                    x: self.x * s,
                    y: self.y * s,
                }
            }
            #[inline(always)]
            pub(crate) fn over(self, s: $F) -> $V {
                $V {
                    x: self.x / s,
                    y: self.y / s,
                }
            }
            /// Lane l from `a` where bit l of `m` is set, else from `b`.
            #[inline(always)]
            pub(crate) fn select(m: M2, a: $V, b: $V) -> $V {
                $V {
                    x: $F::select(m, a.x, b.x),
                    y: $F::select(m, a.y, b.y),
                }
            }
        }

        impl Add for $V {
            type Output = $V;
            #[inline(always)]
            fn add(self, o: $V) -> $V {
                $V {
                    x: self.x + o.x,
                    y: self.y + o.y,
                }
            }
        }
        impl Sub for $V {
            type Output = $V;
            #[inline(always)]
            fn sub(self, o: $V) -> $V {
                $V {
                    x: self.x - o.x,
                    y: self.y - o.y,
                }
            }
        }
        impl Neg for $V {
            type Output = $V;
            #[inline(always)]
            fn neg(self) -> $V {
                $V {
                    x: -self.x,
                    y: -self.y,
                }
            }
        }
    };
}

lanes_common!(F2, V2, 2);
#[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
lanes_common!(F4, V4, 4);

#[cfg(test)]
mod tests {
    use super::*;

    /// Each lane operation is the scalar operation's bits, signed zeros, infinities and NaN
    /// included.
    #[test]
    fn lane_operations_are_the_scalar_operations_bit_for_bit() {
        let vals = [
            0.0,
            -0.0,
            1.0,
            -2.5,
            1e-300,
            -3e-310,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            0.1,
            7.3e12,
        ];
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        for &x in &vals {
            for &y in &vals {
                let (p, q) = (F2::new(x, y), F2::new(y, x));
                let ops: [(F2, [f64; 2]); 7] = [
                    (p + q, [x + y, y + x]),
                    (p - q, [x - y, y - x]),
                    (p * q, [x * y, y * x]),
                    (p / q, [x / y, y / x]),
                    (p.sqrt(), [x.sqrt(), y.sqrt()]),
                    (-p, [-x, -y]),
                    (p.abs(), [x.abs(), y.abs()]),
                ];
                for (k, (got, want)) in ops.iter().enumerate() {
                    let g = got.lanes();
                    assert!(
                        same(g[0], want[0]) && same(g[1], want[1]),
                        "op {k} on {x}, {y}"
                    );
                }
                let m = mask;
                assert_eq!(p.ge(q), m(x >= y, y >= x));
                assert_eq!(p.gt(q), m(x > y, y > x));
                assert_eq!(p.le(q), m(x <= y, y <= x));
                assert_eq!(p.lt(q), m(x < y, y < x));
                for m in 0..4u8 {
                    let g = F2::select(m, p, q).lanes();
                    let want = [
                        if m & 1 != 0 { x } else { y },
                        if m & 2 != 0 { y } else { x },
                    ];
                    // the bits moved, NaN payloads and zero signs included
                    assert_eq!(g[0].to_bits(), want[0].to_bits(), "select {m}");
                    assert_eq!(g[1].to_bits(), want[1].to_bits(), "select {m}");
                }
            }
        }
    }

    /// The same for four lanes (the AVX build): each lane's operation is the scalar
    /// operation's bits, comparisons and selection lane by lane.
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    #[test]
    fn four_lane_operations_are_the_scalar_operations_bit_for_bit() {
        let vals = [
            0.0,
            -0.0,
            1.0,
            -2.5,
            1e-300,
            -3e-310,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            0.1,
            7.3e12,
        ];
        let same = |a: f64, b: f64| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        let n = vals.len();
        for i in 0..n {
            for j in 0..n {
                let xs = [vals[i], vals[j], vals[(i + 3) % n], vals[(j + 5) % n]];
                let ys = [
                    vals[j],
                    vals[(i + 1) % n],
                    vals[(i * 7) % n],
                    vals[(j + i) % n],
                ];
                let (p, q) = (F4::from_lanes(xs), F4::from_lanes(ys));
                let want = |f: fn(f64, f64) -> f64| -> [f64; 4] {
                    std::array::from_fn(|l| f(xs[l], ys[l]))
                };
                let ops: [(F4, [f64; 4]); 9] = [
                    (p + q, want(|a, b| a + b)),
                    (p - q, want(|a, b| a - b)),
                    (p * q, want(|a, b| a * b)),
                    (p / q, want(|a, b| a / b)),
                    (p.sqrt(), want(|a, _| a.sqrt())),
                    (-p, want(|a, _| -a)),
                    (p.abs(), want(|a, _| a.abs())),
                    (p.max(q), want(f64::max)),
                    (p.min(q), want(f64::min)),
                ];
                for (k, (got, w)) in ops.iter().enumerate() {
                    let g = got.lanes();
                    for l in 0..4 {
                        assert!(same(g[l], w[l]), "op {k} lane {l} on {xs:?}, {ys:?}");
                    }
                }
                let m = |f: fn(f64, f64) -> bool| mask_of(std::array::from_fn(|l| f(xs[l], ys[l])));
                assert_eq!(p.ge(q), m(|a, b| a >= b));
                assert_eq!(p.gt(q), m(|a, b| a > b));
                assert_eq!(p.le(q), m(|a, b| a <= b));
                assert_eq!(p.lt(q), m(|a, b| a < b));
                for m in 0..16u8 {
                    let g = F4::select(m, p, q).lanes();
                    for l in 0..4 {
                        let w = if m >> l & 1 != 0 { xs[l] } else { ys[l] };
                        assert_eq!(g[l].to_bits(), w.to_bits(), "select {m} lane {l}");
                    }
                }
            }
        }
    }
}
