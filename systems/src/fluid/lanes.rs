//! Two f64 lanes, for the momentum loop's arithmetic on two pairs at once: SSE2 on x86_64 (part
//! of the baseline, so no run-time detection), plain scalar code elsewhere. Each operation is
//! the same IEEE operation lane by lane in both (min, max and selects are defined as the SSE2
//! instructions define them), so a run gives the same bits on any machine.

#[cfg(target_arch = "x86_64")]
mod sse {
    use std::arch::x86_64::*;

    /// SSE2 intrinsics are `unsafe` to call because they need the CPU feature; SSE2 is part of
    /// the x86_64 baseline, so every x86_64 CPU has it (and the build enables it).
    macro_rules! sse {
        ($e:expr) => {
            // SAFETY: SSE2 is always present on x86_64 (see above).
            unsafe { $e }
        };
    }

    #[derive(Clone, Copy, Debug)]
    pub struct L2(__m128d);

    impl L2 {
        #[inline(always)]
        pub fn new(lane0: f64, lane1: f64) -> Self {
            L2(sse!(_mm_set_pd(lane1, lane0)))
        }
        #[inline(always)]
        pub fn splat(v: f64) -> Self {
            L2(sse!(_mm_set1_pd(v)))
        }
        #[inline(always)]
        pub fn lanes(self) -> [f64; 2] {
            let mut out = [0.0; 2];
            // SAFETY: `out` holds two f64, the 16 bytes written.
            unsafe { _mm_storeu_pd(out.as_mut_ptr(), self.0) };
            out
        }
        #[inline(always)]
        pub fn add(self, o: Self) -> Self {
            L2(sse!(_mm_add_pd(self.0, o.0)))
        }
        #[inline(always)]
        pub fn sub(self, o: Self) -> Self {
            L2(sse!(_mm_sub_pd(self.0, o.0)))
        }
        #[inline(always)]
        pub fn mul(self, o: Self) -> Self {
            L2(sse!(_mm_mul_pd(self.0, o.0)))
        }
        #[inline(always)]
        pub fn div(self, o: Self) -> Self {
            L2(sse!(_mm_div_pd(self.0, o.0)))
        }
        #[inline(always)]
        pub fn sqrt(self) -> Self {
            L2(sse!(_mm_sqrt_pd(self.0)))
        }
        /// minpd: self < o ? self : o.
        #[inline(always)]
        pub fn min(self, o: Self) -> Self {
            L2(sse!(_mm_min_pd(self.0, o.0)))
        }
        /// maxpd: self > o ? self : o.
        #[inline(always)]
        pub fn max(self, o: Self) -> Self {
            L2(sse!(_mm_max_pd(self.0, o.0)))
        }
        /// The sign bit cleared.
        #[inline(always)]
        pub fn abs(self) -> Self {
            L2(sse!(_mm_andnot_pd(_mm_set1_pd(-0.0), self.0)))
        }
        /// The sign bit flipped.
        #[inline(always)]
        pub fn neg(self) -> Self {
            L2(sse!(_mm_xor_pd(_mm_set1_pd(-0.0), self.0)))
        }
        /// Lane by lane: self where `mask` is set, else zero.
        #[inline(always)]
        pub fn and(self, mask: Mask) -> Self {
            L2(sse!(_mm_and_pd(self.0, mask.0)))
        }
        /// Lane by lane: `a` where `mask` is set, else `b`.
        #[inline(always)]
        pub fn select(mask: Mask, a: Self, b: Self) -> Self {
            L2(sse!(_mm_or_pd(
                _mm_and_pd(mask.0, a.0),
                _mm_andnot_pd(mask.0, b.0),
            )))
        }
        /// self != o (true for NaN).
        #[inline(always)]
        pub fn ne(self, o: Self) -> Mask {
            Mask(sse!(_mm_cmpneq_pd(self.0, o.0)))
        }
    }

    #[derive(Clone, Copy, Debug)]
    pub struct Mask(__m128d);

    impl Mask {
        #[inline(always)]
        pub fn new(lane0: bool, lane1: bool) -> Self {
            Mask(sse!(_mm_set_pd(
                super::mask_bits(lane1),
                super::mask_bits(lane0)
            )))
        }
        /// Lanes holding [`super::mask_bits`] values.
        #[inline(always)]
        pub fn from_bits(v: L2) -> Self {
            Mask(v.0)
        }
        #[inline(always)]
        pub fn and(self, o: Self) -> Self {
            Mask(sse!(_mm_and_pd(self.0, o.0)))
        }
    }
}

#[cfg(any(not(target_arch = "x86_64"), test))]
#[cfg_attr(target_arch = "x86_64", allow(dead_code))] // on x86_64 only the tests use it
mod soft {
    #[derive(Clone, Copy, Debug)]
    pub struct L2([f64; 2]);

    #[inline(always)]
    fn map2(a: L2, b: L2, f: impl Fn(f64, f64) -> f64) -> L2 {
        L2([f(a.0[0], b.0[0]), f(a.0[1], b.0[1])])
    }

    impl L2 {
        #[inline(always)]
        pub fn new(lane0: f64, lane1: f64) -> Self {
            L2([lane0, lane1])
        }
        #[inline(always)]
        pub fn splat(v: f64) -> Self {
            L2([v, v])
        }
        #[inline(always)]
        pub fn lanes(self) -> [f64; 2] {
            self.0
        }
        #[inline(always)]
        pub fn add(self, o: Self) -> Self {
            map2(self, o, |a, b| a + b)
        }
        #[inline(always)]
        pub fn sub(self, o: Self) -> Self {
            map2(self, o, |a, b| a - b)
        }
        #[inline(always)]
        pub fn mul(self, o: Self) -> Self {
            map2(self, o, |a, b| a * b)
        }
        #[inline(always)]
        pub fn div(self, o: Self) -> Self {
            map2(self, o, |a, b| a / b)
        }
        #[inline(always)]
        pub fn sqrt(self) -> Self {
            L2([self.0[0].sqrt(), self.0[1].sqrt()])
        }
        #[inline(always)]
        pub fn min(self, o: Self) -> Self {
            map2(self, o, |a, b| if a < b { a } else { b })
        }
        #[inline(always)]
        pub fn max(self, o: Self) -> Self {
            map2(self, o, |a, b| if a > b { a } else { b })
        }
        #[inline(always)]
        pub fn abs(self) -> Self {
            L2([self.0[0].abs(), self.0[1].abs()])
        }
        #[inline(always)]
        pub fn neg(self) -> Self {
            L2([-self.0[0], -self.0[1]])
        }
        #[inline(always)]
        pub fn and(self, mask: Mask) -> Self {
            L2([
                if mask.0[0] { self.0[0] } else { 0.0 },
                if mask.0[1] { self.0[1] } else { 0.0 },
            ])
        }
        #[inline(always)]
        pub fn select(mask: Mask, a: Self, b: Self) -> Self {
            L2([
                if mask.0[0] { a.0[0] } else { b.0[0] },
                if mask.0[1] { a.0[1] } else { b.0[1] },
            ])
        }
        #[inline(always)]
        pub fn ne(self, o: Self) -> Mask {
            Mask([self.0[0] != o.0[0], self.0[1] != o.0[1]])
        }
    }

    #[derive(Clone, Copy, Debug)]
    pub struct Mask([bool; 2]);

    impl Mask {
        #[inline(always)]
        pub fn new(lane0: bool, lane1: bool) -> Self {
            Mask([lane0, lane1])
        }
        #[inline(always)]
        pub fn from_bits(v: L2) -> Self {
            Mask([v.0[0].to_bits() != 0, v.0[1].to_bits() != 0])
        }
        #[inline(always)]
        pub fn and(self, o: Self) -> Self {
            Mask([self.0[0] && o.0[0], self.0[1] && o.0[1]])
        }
    }
}

/// A flag as an f64 whose bits are all ones (true) or all zeros (false), for
/// [`Mask::from_bits`]: a mask loaded with the data, without a branch.
#[inline(always)]
pub(crate) fn mask_bits(b: bool) -> f64 {
    f64::from_bits(if b { u64::MAX } else { 0 })
}

#[cfg(not(target_arch = "x86_64"))]
pub(crate) use soft::{Mask, L2};
#[cfg(target_arch = "x86_64")]
pub(crate) use sse::{Mask, L2};

#[cfg(test)]
mod tests {
    use super::*;

    /// The SSE2 lanes and the scalar fallback give the same bits for every operation, on
    /// ordinary values, signed zeros, infinities and NaN (what makes a run the same on an
    /// x86_64 machine and on any other).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn sse2_and_the_fallback_agree_bit_for_bit() {
        use super::soft;
        let values = [
            0.0,
            -0.0,
            1.5,
            -2.25,
            1e-310,
            3.0e300,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            0.1,
            -7.0,
        ];
        let bits = |v: [f64; 2]| v.map(f64::to_bits);
        for &a0 in &values {
            for &b0 in &values {
                let (a1, b1) = (b0 * 0.5 - 1.0, a0 + 3.0);
                let (x, y) = (L2::new(a0, a1), L2::new(b0, b1));
                let (sx, sy) = (soft::L2::new(a0, a1), soft::L2::new(b0, b1));
                assert_eq!(bits(x.add(y).lanes()), bits(sx.add(sy).lanes()));
                assert_eq!(bits(x.sub(y).lanes()), bits(sx.sub(sy).lanes()));
                assert_eq!(bits(x.mul(y).lanes()), bits(sx.mul(sy).lanes()));
                assert_eq!(bits(x.div(y).lanes()), bits(sx.div(sy).lanes()));
                assert_eq!(
                    bits(x.min(y).lanes()),
                    bits(sx.min(sy).lanes()),
                    "min {a0} {b0}"
                );
                assert_eq!(
                    bits(x.max(y).lanes()),
                    bits(sx.max(sy).lanes()),
                    "max {a0} {b0}"
                );
                assert_eq!(bits(x.abs().lanes()), bits(sx.abs().lanes()));
                assert_eq!(bits(x.sqrt().lanes()), bits(sx.sqrt().lanes()));
                assert_eq!(bits(x.neg().lanes()), bits(sx.neg().lanes()));
                let (m, sm) = (x.ne(y), sx.ne(sy));
                let f = L2::new(mask_bits(a0 > 0.0), mask_bits(b0 > 0.0));
                let sf = soft::L2::new(mask_bits(a0 > 0.0), mask_bits(b0 > 0.0));
                let (m2, sm2) = (m.and(Mask::from_bits(f)), sm.and(soft::Mask::from_bits(sf)));
                assert_eq!(bits(x.and(m2).lanes()), bits(sx.and(sm2).lanes()));
                assert_eq!(bits(x.and(m).lanes()), bits(sx.and(sm).lanes()));
                assert_eq!(
                    bits(L2::select(m, x, y).lanes()),
                    bits(soft::L2::select(sm, sx, sy).lanes())
                );
            }
        }
    }

    /// The operations as the scalar definitions give them, lane by lane (the fallback's
    /// definitions), including min / max / select on signed zeros and NaN.
    #[test]
    fn lanes_are_the_scalar_operations() {
        let (a, b) = (L2::new(1.5, -0.0), L2::new(-2.25, 0.0));
        assert_eq!(a.add(b).lanes(), [1.5 + -2.25, -0.0 + 0.0]);
        assert_eq!(a.sub(b).lanes(), [1.5 - -2.25, -0.0 - 0.0]);
        assert_eq!(a.mul(b).lanes(), [1.5 * -2.25, -0.0 * 0.0]);
        assert_eq!(a.div(L2::splat(3.0)).lanes(), [0.5, -0.0]);
        // minpd/maxpd return the second operand when the lanes compare equal or either is NaN.
        let m = a.min(b).lanes();
        assert_eq!(m[0], -2.25);
        assert_eq!(m[1].to_bits(), 0.0f64.to_bits());
        let n = L2::new(f64::NAN, 1.0).max(L2::new(2.0, f64::NAN)).lanes();
        assert_eq!(n[0], 2.0);
        assert!(n[1].is_nan());
        assert_eq!(L2::new(-3.0, 4.0).abs().lanes(), [3.0, 4.0]);
        assert_eq!(
            L2::new(0.0, 4.0).neg().lanes()[0].to_bits(),
            (-0.0f64).to_bits()
        );
        let mask = L2::new(0.0, 2.0).ne(L2::splat(0.0));
        assert_eq!(a.and(mask).lanes()[0].to_bits(), 0.0f64.to_bits());
        assert_eq!(
            L2::select(mask, a, b).lanes()[1].to_bits(),
            (-0.0f64).to_bits()
        );
        assert_eq!(L2::select(Mask::new(true, false), a, b).lanes()[0], 1.5);
    }
}
