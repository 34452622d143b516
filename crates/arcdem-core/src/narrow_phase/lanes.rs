//! Two f64 lanes (`F2`) and 2D vectors of them (`V2`), for evaluating two independent contacts
//! side by side (docs/performance.md, "Two lenses at a time"). Every operation is the IEEE
//! operation of its scalar counterpart on each lane (add, subtract, multiply, divide, square
//! root, comparisons, sign flips), so a lane's result is the scalar code's bit for bit when the
//! lane performs the same operations in the same order. On x86-64 the lanes are one SSE2
//! register (part of the base instruction set: one `sqrtpd` or `divpd` serves both lanes, which
//! is the point: the contact geometry is a chain of square roots and divisions that a single
//! contact cannot overlap); elsewhere two plain f64.

use crate::math::Vec2;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A lane mask: bit l set when the condition holds in lane l.
pub(crate) type M2 = u8;

/// Both lanes.
pub(crate) const BOTH: M2 = 0b11;

/// The mask of two per-lane conditions (bit 0: lane 0, bit 1: lane 1).
#[inline(always)]
pub(crate) fn mask(lane0: bool, lane1: bool) -> M2 {
    lane0 as u8 | (lane1 as u8) << 1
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
    /// `f64::max` on each lane (its NaN and signed-zero rules, not `maxpd`'s).
    #[inline(always)]
    pub(crate) fn max(self, o: F2) -> F2 {
        let (a, b) = (self.lanes(), o.lanes());
        F2::new(a[0].max(b[0]), a[1].max(b[1]))
    }
    /// `f64::min` on each lane.
    #[inline(always)]
    pub(crate) fn min(self, o: F2) -> F2 {
        let (a, b) = (self.lanes(), o.lanes());
        F2::new(a[0].min(b[0]), a[1].min(b[1]))
    }
}

macro_rules! binop {
    ($tr:ident, $f:ident) => {
        impl $tr for F2 {
            type Output = F2;
            #[inline(always)]
            fn $f(self, o: F2) -> F2 {
                F2::$f(self, o)
            }
        }
    };
}
binop!(Add, add);
binop!(Sub, sub);
binop!(Mul, mul);
binop!(Div, div);

impl Neg for F2 {
    type Output = F2;
    #[inline(always)]
    fn neg(self) -> F2 {
        F2::neg(self)
    }
}

/// Two 2D vectors, one per lane, with [`Vec2`]'s operations in its operation order.
#[derive(Clone, Copy, Debug)]
pub(crate) struct V2 {
    pub x: F2,
    pub y: F2,
}

impl V2 {
    #[inline(always)]
    pub(crate) fn new(a: Vec2, b: Vec2) -> V2 {
        V2 {
            x: F2::new(a.x, b.x),
            y: F2::new(a.y, b.y),
        }
    }
    #[inline(always)]
    pub(crate) fn splat(v: Vec2) -> V2 {
        V2 {
            x: F2::splat(v.x),
            y: F2::splat(v.y),
        }
    }
    /// The two lanes' vectors.
    #[inline(always)]
    pub(crate) fn lanes(self) -> [Vec2; 2] {
        let (x, y) = (self.x.lanes(), self.y.lanes());
        [Vec2::new(x[0], y[0]), Vec2::new(x[1], y[1])]
    }
    /// x·x + y·y, as [`Vec2::dot`].
    #[inline(always)]
    pub(crate) fn dot(self, o: V2) -> F2 {
        self.x * o.x + self.y * o.y
    }
    /// x·o.y − y·o.x, as [`Vec2::cross`].
    #[inline(always)]
    pub(crate) fn cross(self, o: V2) -> F2 {
        self.x * o.y - self.y * o.x
    }
    #[inline(always)]
    pub(crate) fn norm2(self) -> F2 {
        self.dot(self)
    }
    #[inline(always)]
    pub(crate) fn norm(self) -> F2 {
        self.norm2().sqrt()
    }
    /// (−y, x), as [`Vec2::perp`].
    #[inline(always)]
    pub(crate) fn perp(self) -> V2 {
        V2 {
            x: -self.y,
            y: self.x,
        }
    }
    /// (y, −x), as [`Vec2::rperp`].
    #[inline(always)]
    pub(crate) fn rperp(self) -> V2 {
        V2 {
            x: self.y,
            y: -self.x,
        }
    }
    #[inline(always)]
    pub(crate) fn scale(self, s: F2) -> V2 {
        V2 {
            x: self.x * s,
            y: self.y * s,
        }
    }
    #[inline(always)]
    pub(crate) fn over(self, s: F2) -> V2 {
        V2 {
            x: self.x / s,
            y: self.y / s,
        }
    }
    /// Lane l from `a` where bit l of `m` is set, else from `b`.
    #[inline(always)]
    pub(crate) fn select(m: M2, a: V2, b: V2) -> V2 {
        V2 {
            x: F2::select(m, a.x, b.x),
            y: F2::select(m, a.y, b.y),
        }
    }
}

impl Add for V2 {
    type Output = V2;
    #[inline(always)]
    fn add(self, o: V2) -> V2 {
        V2 {
            x: self.x + o.x,
            y: self.y + o.y,
        }
    }
}

impl Sub for V2 {
    type Output = V2;
    #[inline(always)]
    fn sub(self, o: V2) -> V2 {
        V2 {
            x: self.x - o.x,
            y: self.y - o.y,
        }
    }
}

impl Neg for V2 {
    type Output = V2;
    #[inline(always)]
    fn neg(self) -> V2 {
        V2 {
            x: -self.x,
            y: -self.y,
        }
    }
}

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
}
