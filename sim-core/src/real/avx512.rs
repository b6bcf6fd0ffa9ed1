//! Eight f64 lanes in an AVX-512 register ([`F8`]), masks in k registers.
//! As [`super::avx2`]: wrappers of intrinsics, only inlined into the pair
//! stage's AVX-512 entry (`crate::pairs::kernel`), entered only on CPUs with
//! AVX-512 F/DQ/VL.
use super::Real;
use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Sub};

#[derive(Clone, Copy)]
pub(crate) struct F8(__m512d);

macro_rules! binop {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl $tr for F8 {
            type Output = F8;
            #[inline(always)]
            fn $f(self, o: F8) -> F8 {
                // SAFETY: only reached from the AVX-512 entry on an AVX-512 CPU (module docs).
                F8(unsafe { $intr(self.0, o.0) })
            }
        }
    };
}
binop!(Add, add, _mm512_add_pd);
binop!(Sub, sub, _mm512_sub_pd);
binop!(Mul, mul, _mm512_mul_pd);
binop!(Div, div, _mm512_div_pd);

// SAFETY (every `unsafe` below): AVX-512 F/DQ are available (module
// docs); slices are at least 8 long (asserted), so unaligned accesses stay in bounds.
impl Real for F8 {
    type M = __mmask8;
    const W: usize = 8;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        F8(unsafe { _mm512_set1_pd(x) })
    }
    #[inline(always)]
    fn load(s: &[f64]) -> Self {
        assert!(s.len() >= 8);
        F8(unsafe { _mm512_loadu_pd(s.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        assert!(s.len() >= 8);
        unsafe { _mm512_storeu_pd(s.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        let v: [f64; 8] = std::array::from_fn(|l| f(l));
        F8(unsafe { _mm512_loadu_pd(v.as_ptr()) })
    }
    #[inline(always)]
    fn lane(self, l: usize) -> f64 {
        let mut s = [0.0; 8];
        self.store(&mut s);
        s[l]
    }
    #[inline(always)]
    fn load_mask(s: &[bool]) -> __mmask8 {
        super::bools_to_bits(s)
    }
    #[inline(always)]
    fn store_mask(m: __mmask8, s: &mut [bool]) {
        super::bits_to_bools(m, s)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F8(unsafe { _mm512_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        F8(unsafe { _mm512_fmadd_pd(self.0, b.0, c.0) })
    }
    #[inline(always)]
    fn mul_sub(self, b: Self, c: Self) -> Self {
        F8(unsafe { _mm512_fmsub_pd(self.0, b.0, c.0) })
    }
    #[inline(always)]
    fn nmul_add(self, b: Self, c: Self) -> Self {
        F8(unsafe { _mm512_fnmadd_pd(self.0, b.0, c.0) })
    }
    #[inline(always)]
    fn neg(self) -> Self {
        F8(unsafe { _mm512_xor_pd(self.0, _mm512_set1_pd(-0.0)) })
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        // As maxpd: the second operand when either is NaN.
        F8(unsafe { _mm512_max_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        F8(unsafe { _mm512_andnot_pd(_mm512_set1_pd(-0.0), self.0) })
    }
    #[inline(always)]
    fn lt(self, o: Self) -> __mmask8 {
        unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, o.0) }
    }
    #[inline(always)]
    fn gt(self, o: Self) -> __mmask8 {
        unsafe { _mm512_cmp_pd_mask::<_CMP_GT_OQ>(self.0, o.0) }
    }
    #[inline(always)]
    fn ge(self, o: Self) -> __mmask8 {
        unsafe { _mm512_cmp_pd_mask::<_CMP_GE_OQ>(self.0, o.0) }
    }
    #[inline(always)]
    fn eq(self, o: Self) -> __mmask8 {
        unsafe { _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(self.0, o.0) }
    }
    #[inline(always)]
    fn ne(self, o: Self) -> __mmask8 {
        // `!=` is true for NaN, as in Rust.
        unsafe { _mm512_cmp_pd_mask::<_CMP_NEQ_UQ>(self.0, o.0) }
    }
    #[inline(always)]
    fn and(a: __mmask8, b: __mmask8) -> __mmask8 {
        a & b
    }
    #[inline(always)]
    fn or(a: __mmask8, b: __mmask8) -> __mmask8 {
        a | b
    }
    #[inline(always)]
    fn not(a: __mmask8) -> __mmask8 {
        !a
    }
    #[inline(always)]
    fn xor(a: __mmask8, b: __mmask8) -> __mmask8 {
        a ^ b
    }
    #[inline(always)]
    fn sel(m: __mmask8, a: Self, b: Self) -> Self {
        // blend takes the second source where the mask bit is set.
        F8(unsafe { _mm512_mask_blend_pd(m, b.0, a.0) })
    }
    #[inline(always)]
    fn any(m: __mmask8) -> bool {
        m != 0
    }
    #[inline(always)]
    fn reduce(self) -> (Self, Self) {
        use super::{MAGIC, MAGIC_BITS, REDUCE_OFFSET};
        unsafe {
            let bits = _mm512_castpd_si512(self.0);
            let t = _mm512_add_epi64(bits, _mm512_set1_epi64(REDUCE_OFFSET as i64));
            let k = _mm512_sub_epi64(_mm512_srli_epi64::<52>(t), _mm512_set1_epi64(1023));
            let m = _mm512_castsi512_pd(_mm512_sub_epi64(bits, _mm512_slli_epi64::<52>(k)));
            let kb = _mm512_add_epi64(_mm512_set1_epi64(MAGIC_BITS as i64), k);
            let kf = _mm512_sub_pd(_mm512_castsi512_pd(kb), _mm512_set1_pd(MAGIC));
            (F8(m), F8(kf))
        }
    }
}
