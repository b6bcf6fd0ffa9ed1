//! Four f64 lanes in an AVX register ([`F4`]). The operations are
//! `#[inline(always)]` wrappers of AVX2 intrinsics: they are only ever
//! inlined into the pair stage's AVX2 entry (`crate::pairs::kernel`), which
//! is compiled with `target_feature(enable = "avx2,fma")` and entered only on
//! CPUs with AVX2 and FMA ([`super::Isa::available`]).
use super::Real;
use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Sub};

#[derive(Clone, Copy)]
pub(crate) struct F4(__m256d);

macro_rules! binop {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl $tr for F4 {
            type Output = F4;
            #[inline(always)]
            fn $f(self, o: F4) -> F4 {
                // SAFETY: only reached from the AVX2 entry on an AVX2 CPU (module docs).
                F4(unsafe { $intr(self.0, o.0) })
            }
        }
    };
}
binop!(Add, add, _mm256_add_pd);
binop!(Sub, sub, _mm256_sub_pd);
binop!(Mul, mul, _mm256_mul_pd);
binop!(Div, div, _mm256_div_pd);

// SAFETY (every `unsafe` below): AVX2 is available (module docs); the
// slices are at least 4 long (the caller's loop bound), so unaligned
// loads and stores stay in bounds.
impl Real for F4 {
    type M = __m256d;
    const W: usize = 4;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        F4(unsafe { _mm256_set1_pd(x) })
    }
    #[inline(always)]
    fn load(s: &[f64]) -> Self {
        assert!(s.len() >= 4);
        F4(unsafe { _mm256_loadu_pd(s.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        assert!(s.len() >= 4);
        unsafe { _mm256_storeu_pd(s.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        let (a, b, c, d) = (f(0), f(1), f(2), f(3));
        F4(unsafe { _mm256_setr_pd(a, b, c, d) })
    }
    #[inline(always)]
    fn lane(self, l: usize) -> f64 {
        let mut s = [0.0; 4];
        self.store(&mut s);
        s[l]
    }
    #[inline(always)]
    fn load_mask(s: &[bool]) -> __m256d {
        let m = |b: bool| -(b as i64);
        unsafe { _mm256_castsi256_pd(_mm256_set_epi64x(m(s[3]), m(s[2]), m(s[1]), m(s[0]))) }
    }
    #[inline(always)]
    fn store_mask(m: __m256d, s: &mut [bool]) {
        let bits = unsafe { _mm256_movemask_pd(m) };
        for (l, o) in s[..4].iter_mut().enumerate() {
            *o = bits & (1 << l) != 0;
        }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F4(unsafe { _mm256_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        F4(unsafe { _mm256_fmadd_pd(self.0, b.0, c.0) })
    }
    #[inline(always)]
    fn mul_sub(self, b: Self, c: Self) -> Self {
        F4(unsafe { _mm256_fmsub_pd(self.0, b.0, c.0) })
    }
    #[inline(always)]
    fn nmul_add(self, b: Self, c: Self) -> Self {
        F4(unsafe { _mm256_fnmadd_pd(self.0, b.0, c.0) })
    }
    #[inline(always)]
    fn neg(self) -> Self {
        F4(unsafe { _mm256_xor_pd(self.0, _mm256_set1_pd(-0.0)) })
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        // maxpd returns the second operand when either is NaN: f64::max for a non-NaN `o`.
        F4(unsafe { _mm256_max_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        F4(unsafe { _mm256_andnot_pd(_mm256_set1_pd(-0.0), self.0) })
    }
    #[inline(always)]
    fn lt(self, o: Self) -> __m256d {
        unsafe { _mm256_cmp_pd::<_CMP_LT_OQ>(self.0, o.0) }
    }
    #[inline(always)]
    fn gt(self, o: Self) -> __m256d {
        unsafe { _mm256_cmp_pd::<_CMP_GT_OQ>(self.0, o.0) }
    }
    #[inline(always)]
    fn ge(self, o: Self) -> __m256d {
        unsafe { _mm256_cmp_pd::<_CMP_GE_OQ>(self.0, o.0) }
    }
    #[inline(always)]
    fn eq(self, o: Self) -> __m256d {
        unsafe { _mm256_cmp_pd::<_CMP_EQ_OQ>(self.0, o.0) }
    }
    #[inline(always)]
    fn ne(self, o: Self) -> __m256d {
        // `!=` is true for NaN, as in Rust.
        unsafe { _mm256_cmp_pd::<_CMP_NEQ_UQ>(self.0, o.0) }
    }
    #[inline(always)]
    fn and(a: __m256d, b: __m256d) -> __m256d {
        unsafe { _mm256_and_pd(a, b) }
    }
    #[inline(always)]
    fn or(a: __m256d, b: __m256d) -> __m256d {
        unsafe { _mm256_or_pd(a, b) }
    }
    #[inline(always)]
    fn not(a: __m256d) -> __m256d {
        unsafe { _mm256_xor_pd(a, _mm256_castsi256_pd(_mm256_set1_epi64x(-1))) }
    }
    #[inline(always)]
    fn xor(a: __m256d, b: __m256d) -> __m256d {
        unsafe { _mm256_xor_pd(a, b) }
    }
    #[inline(always)]
    fn sel(m: __m256d, a: Self, b: Self) -> Self {
        F4(unsafe { _mm256_blendv_pd(b.0, a.0, m) })
    }
    #[inline(always)]
    fn any(m: __m256d) -> bool {
        unsafe { _mm256_movemask_pd(m) != 0 }
    }
    #[inline(always)]
    fn reduce(self) -> (Self, Self) {
        use super::{MAGIC, MAGIC_BITS, REDUCE_OFFSET};
        unsafe {
            let bits = _mm256_castpd_si256(self.0);
            let t = _mm256_add_epi64(bits, _mm256_set1_epi64x(REDUCE_OFFSET as i64));
            let k = _mm256_sub_epi64(_mm256_srli_epi64::<52>(t), _mm256_set1_epi64x(1023));
            let m = _mm256_castsi256_pd(_mm256_sub_epi64(bits, _mm256_slli_epi64::<52>(k)));
            let kb = _mm256_add_epi64(_mm256_set1_epi64x(MAGIC_BITS as i64), k);
            let kf = _mm256_sub_pd(_mm256_castsi256_pd(kb), _mm256_set1_pd(MAGIC));
            (F4(m), F4(kf))
        }
    }
}
