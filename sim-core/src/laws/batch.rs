//! The pair laws of [`super::interact_with`] over a batch of pairs held as a
//! struct of arrays, written so that the compiler vectorises the loop over
//! the pairs: every branch of the scalar laws becomes a select, the
//! logarithm is [`crate::fastmath::ln`], and the operations are the scalar
//! ones in the same order, so each lane gets the bits the scalar law would
//! give (checked by `tests::batch_matches_the_scalar_laws`).
//!
//! The batch covers the production configuration: implicit normal scheme
//! with θ = 1. Lanes the selects do not reproduce are flagged
//! [`Batch::scalar`] and the caller recomputes them with the scalar law from
//! the unchanged history: a twist angle per step ≥ 1e-3 (the scalar law then
//! calls `sin_cos`) and a film step without a negative constant term (NaN
//! state or u = 0), which never occur in a healthy run.
//!
//! Lane layout: [`LANES`] pairs; inputs filled by the caller (`push`), the
//! kernel writes the outputs and the new history, the caller scatters them.
//! Compiled three times (baseline x86-64: 1 lane; AVX2+FMA: 4 lanes;
//! AVX-512 F/DQ: 8 lanes with k-register masks), chosen at run time
//! ([`Isa::chosen`]; `SWEEP_KERNEL=avx2|portable` forces a narrower one for
//! benchmarks). Fused multiply–adds appear only where the scalar laws have
//! `f64::mul_add` ([`super::fused`], [`Lane::mul_add`]; the compiler never
//! contracts on its own), so all give the same bits (checked against the
//! portable path for every set the CPU has). The portable path is compiled
//! without FMA, so there each fused step is libm's exact `fma`, a call.

use super::{normal::FILM_FLOOR_REL, LawParams, NormalScheme, StepConsts};
use std::ops::{Add, Div, Mul, Sub};

/// Pairs per batch: 128 lanes × ~58 arrays of f64 ≈ 60 kB. Measured against
/// 64 and 32 lanes in the same process (the gather's lane cap switched
/// between rounds, LE cell, N = 1000 and 5000): 128 is 1.5–5 % faster than 64,
/// 32 is 5–8 % slower; fewer partial groups of eight and batch ends weigh more
/// than the batch spilling out of L1. At most 128: [`Batch::order`] keeps a
/// lane in 7 bits.
pub const LANES: usize = 128;
const _: () = assert!(LANES <= 128 && LANES % 8 == 0);

type Lanes = [f64; LANES];
type Lanes3 = [[f64; LANES]; 3];

/// One batch of pairs, struct of arrays (plain data, reused between batches).
#[derive(Clone)]
pub struct Batch {
    /// Lanes in use.
    pub len: usize,
    /// Index of each lane's pair in the caller's pair slice.
    pub pair: [u32; LANES],
    /// Bodies i and j of each lane (the struct-of-arrays fill writes them, for
    /// the caller's accumulation; not read by the kernel).
    pub body: [[u32; LANES]; 2],
    /// Lane of the k-th pair in pair order (a permutation of `0..len` once
    /// the gather closed the batch, `crate::gather::close`): lanes are placed
    /// so that groups of eight are homogeneous in asperity contact, results
    /// are read back in pair order.
    pub order: [u8; LANES],
    /// Near pairs the gather holds back until the batch is closed (caller's
    /// scratch, not read by the kernel).
    pub held: Held,
    // ---- inputs ----
    /// Separation x₂ − x₁ (a), periodic image included.
    pub d: Lanes3,
    /// |d|² (a²; the records path's gather fills it, the struct-of-arrays
    /// fill fills `dist` and `gap` instead).
    pub dist2: Lanes,
    /// With [`Batch::pre_gap`]: |d| = √|d|² (a), and the geometric gap in
    /// [`Batch::gap`], |d| − r₁ − r₂, filled by the caller.
    pub dist: Lanes,
    /// The caller filled `dist` and `gap` (the struct-of-arrays fill does,
    /// eight lanes at a time, which takes the square root off the kernel's
    /// dependency chain); else the kernel computes them from `dist2`.
    pub pre_gap: bool,
    /// Radii (a).
    pub r1: Lanes,
    pub r2: Lanes,
    /// Velocity of j's Lees–Edwards image relative to j in x (a γ̇; 0 with
    /// plates): scratch of the caller's gather, not read by the kernel.
    pub shift: Lanes,
    /// Pair constants ([`super::PairShape`]).
    pub a: Lanes,
    pub inv_a: Lanes,
    pub ln_a: Lanes,
    pub two_r_red: Lanes,
    /// v₂ − v₁ (a γ̇).
    pub dv: Lanes3,
    /// Angular velocities (γ̇).
    pub w1: Lanes3,
    pub w2: Lanes3,
    /// History: film gap, its rate, tangential force, previous normal, initialised flag.
    pub u: Lanes,
    pub udot: Lanes,
    pub fs: Lanes3,
    pub n_prev: Lanes3,
    pub init: [bool; LANES],
    // ---- outputs ----
    /// Unit normal d/|d|.
    pub n: Lanes3,
    /// Geometric gap (a).
    pub gap: Lanes,
    /// Within the force cutoff (else the caller resets the history).
    pub active: [bool; LANES],
    /// Recompute this lane with the scalar law (see the module docs).
    pub scalar: [bool; LANES],
    /// New film gap and its rate.
    pub u_new: Lanes,
    pub udot_new: Lanes,
    /// Normal force split, repulsion positive: total F and contact part F_C.
    pub f_tot: Lanes,
    pub f_c: Lanes,
    /// Asperity contact at the end of the step.
    pub contact: [bool; LANES],
    /// Tangential contact force (also the new history) and shear lubrication force on 1.
    pub f_ct: Lanes3,
    pub f_ls: Lanes3,
    /// Total force on 1, torques on 1 and 2.
    pub tot: Lanes3,
    pub t1: Lanes3,
    pub t2: Lanes3,
}

/// The pair constants and histories of a batch's lanes as slices starting
/// at lane 0 (what [`HistIn`] hands the kernel).
#[derive(Clone, Copy)]
pub struct HistRef<'a> {
    pub a: &'a [f64],
    pub inv_a: &'a [f64],
    pub ln_a: &'a [f64],
    pub two_r_red: &'a [f64],
    pub u: &'a [f64],
    pub udot: &'a [f64],
    pub fs: [&'a [f64]; 3],
    pub n_prev: [&'a [f64]; 3],
    /// True for a fresh pair.
    pub init: &'a [bool],
}

/// Where the kernel reads the pair constants and histories of its lanes:
/// the batch's own arrays ([`InBatch`]) or a pair store's arrays in place
/// (`crate::soa`), so that those need no copy into the batch. The kernel
/// borrows them through the batch it writes, hence the `b` argument.
pub trait HistIn {
    fn refs<'s>(&'s self, b: &'s Batch) -> HistRef<'s>;
}

/// The batch's own history arrays.
pub struct InBatch;

impl HistIn for InBatch {
    #[inline(always)]
    fn refs<'s>(&'s self, b: &'s Batch) -> HistRef<'s> {
        HistRef {
            a: &b.a,
            inv_a: &b.inv_a,
            ln_a: &b.ln_a,
            two_r_red: &b.two_r_red,
            u: &b.u,
            udot: &b.udot,
            fs: [&b.fs[0], &b.fs[1], &b.fs[2]],
            n_prev: [&b.n_prev[0], &b.n_prev[1], &b.n_prev[2]],
            init: &b.init,
        }
    }
}

/// Slices read in place (lane 0 = the first element of each).
impl HistIn for HistRef<'_> {
    #[inline(always)]
    fn refs<'s>(&'s self, _b: &'s Batch) -> HistRef<'s> {
        *self
    }
}

/// Lanes held back by the gather (`crate::gather::reach`): near pairs
/// predicted free of asperity contact, which `crate::gather::close` puts after
/// the predicted contacts. The reach outputs of [`Batch`], same meaning.
#[derive(Clone)]
pub struct Held {
    /// Lanes in use.
    pub len: usize,
    pub pair: [u32; LANES],
    pub d: Lanes3,
    pub dist2: Lanes,
    pub r1: Lanes,
    pub r2: Lanes,
    pub shift: Lanes,
}

impl Default for Held {
    fn default() -> Self {
        let z = [0.0; LANES];
        Held { len: 0, pair: [0; LANES], d: [z; 3], dist2: z, r1: z, r2: z, shift: z }
    }
}

impl Default for Batch {
    fn default() -> Self {
        let z = [0.0; LANES];
        let z3 = [z; 3];
        Batch {
            len: 0,
            pair: [0; LANES],
            body: [[0; LANES]; 2],
            order: [0; LANES],
            held: Held::default(),
            d: z3,
            dist2: z,
            dist: z,
            pre_gap: false,
            r1: z,
            r2: z,
            shift: z,
            a: z,
            inv_a: z,
            ln_a: z,
            two_r_red: z,
            dv: z3,
            w1: z3,
            w2: z3,
            u: z,
            udot: z,
            fs: z3,
            n_prev: z3,
            init: [false; LANES],
            n: z3,
            gap: z,
            active: [false; LANES],
            scalar: [false; LANES],
            u_new: z,
            udot_new: z,
            f_tot: z,
            f_c: z,
            contact: [false; LANES],
            f_ct: z3,
            f_ls: z3,
            tot: z3,
            t1: z3,
            t2: z3,
        }
    }
}

/// The first eight flags of `s` as bits (flag l in bit l): one load and one
/// multiply. A bool is one byte, 0 or 1; the product places byte l's bit at
/// bit 56 + l, and no two partial products share a bit, so nothing carries.
#[inline(always)]
pub fn bools_to_bits(s: &[bool]) -> u8 {
    let s: &[bool; 8] = s[..8].try_into().expect("eight flags");
    // SAFETY: [bool; 8] has the size of u64 and every byte is initialised.
    let x = u64::from_le(unsafe { std::ptr::read_unaligned(s.as_ptr() as *const u64) });
    (x.wrapping_mul(0x0102_0408_1020_4080) >> 56) as u8
}

/// Bits 0..8 of `m` as the first eight flags of `s` ([`bools_to_bits`]'s inverse; one table load, one store).
#[inline(always)]
pub fn bits_to_bools(m: u8, s: &mut [bool]) {
    const fn spread() -> [u64; 256] {
        let mut t = [0u64; 256];
        let mut b = 0;
        while b < 256 {
            let mut l = 0;
            while l < 8 {
                if b & (1 << l) != 0 {
                    t[b] |= 1 << (8 * l);
                }
                l += 1;
            }
            b += 1;
        }
        t
    }
    static SPREAD: [u64; 256] = spread();
    let s: &mut [bool; 8] = (&mut s[..8]).try_into().expect("eight flags");
    // SAFETY: every byte written is 0 or 1, a valid bool.
    unsafe { std::ptr::write_unaligned(s.as_mut_ptr() as *mut u64, SPREAD[m as usize].to_le()) };
}

/// Whether the batch reproduces the scalar laws for these parameters.
pub fn supported(p: &LawParams) -> bool {
    p.normal == NormalScheme::Implicit && p.theta == 1.0
}

/// The lane type of the kernel: `f64` (one lane, the portable path),
/// [`avx::F4`] (four lanes of AVX2) or [`avx512::F8`] (eight lanes of
/// AVX-512). Same operations, same bits.
trait Lane: Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self> {
    /// Comparison mask.
    type M: Copy;
    /// Lanes per value.
    const W: usize;
    fn splat(x: f64) -> Self;
    fn load(s: &[f64]) -> Self;
    fn store(self, s: &mut [f64]);
    fn load_mask(s: &[bool]) -> Self::M;
    fn store_mask(m: Self::M, s: &mut [bool]);
    fn sqrt(self) -> Self;
    /// self·b + c, rounded once (`f64::mul_add`).
    fn mul_add(self, b: Self, c: Self) -> Self;
    /// self·b − c, rounded once.
    fn mul_sub(self, b: Self, c: Self) -> Self;
    /// c − self·b, rounded once.
    fn nmul_add(self, b: Self, c: Self) -> Self;
    /// −self (sign flip, also of zeros).
    fn neg(self) -> Self;
    /// `f64::max` for a non-NaN second argument.
    fn max(self, o: Self) -> Self;
    fn abs(self) -> Self;
    fn lt(self, o: Self) -> Self::M;
    fn gt(self, o: Self) -> Self::M;
    fn ge(self, o: Self) -> Self::M;
    fn eq(self, o: Self) -> Self::M;
    fn ne(self, o: Self) -> Self::M;
    fn and(a: Self::M, b: Self::M) -> Self::M;
    fn or(a: Self::M, b: Self::M) -> Self::M;
    fn not(a: Self::M) -> Self::M;
    fn xor(a: Self::M, b: Self::M) -> Self::M;
    /// `if m { a } else { b }` per lane.
    fn sel(m: Self::M, a: Self, b: Self) -> Self;
    /// Whether any lane of the mask is set.
    fn any(m: Self::M) -> bool;
    /// `(m, k)` with self = 2ᵏ m, m ∈ [√2/2, √2), k as f64 ([`crate::fastmath::ln`]).
    fn reduce(self) -> (Self, Self);
}

impl Lane for f64 {
    type M = bool;
    const W: usize = 1;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn load(s: &[f64]) -> Self {
        s[0]
    }
    #[inline(always)]
    fn store(self, s: &mut [f64]) {
        s[0] = self;
    }
    #[inline(always)]
    fn load_mask(s: &[bool]) -> bool {
        s[0]
    }
    #[inline(always)]
    fn store_mask(m: bool, s: &mut [bool]) {
        s[0] = m;
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        f64::mul_add(self, b, c)
    }
    #[inline(always)]
    fn mul_sub(self, b: Self, c: Self) -> Self {
        f64::mul_add(self, b, -c)
    }
    #[inline(always)]
    fn nmul_add(self, b: Self, c: Self) -> Self {
        f64::mul_add(-self, b, c)
    }
    #[inline(always)]
    fn neg(self) -> Self {
        -self
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        f64::max(self, o)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn ge(self, o: Self) -> bool {
        self >= o
    }
    #[inline(always)]
    fn eq(self, o: Self) -> bool {
        self == o
    }
    #[inline(always)]
    fn ne(self, o: Self) -> bool {
        self != o
    }
    #[inline(always)]
    fn and(a: bool, b: bool) -> bool {
        a & b
    }
    #[inline(always)]
    fn or(a: bool, b: bool) -> bool {
        a | b
    }
    #[inline(always)]
    fn not(a: bool) -> bool {
        !a
    }
    #[inline(always)]
    fn xor(a: bool, b: bool) -> bool {
        a ^ b
    }
    #[inline(always)]
    fn sel(m: bool, a: Self, b: Self) -> Self {
        if m {
            a
        } else {
            b
        }
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn reduce(self) -> (Self, Self) {
        crate::fastmath::reduce(self)
    }
}

#[cfg(target_arch = "x86_64")]
mod avx {
    //! Four f64 lanes in an AVX register. The operator impls are
    //! `#[inline(always)]` wrappers of AVX2 intrinsics: they are only ever
    //! inlined into [`super::run_avx2`], which is compiled for and entered only
    //! on CPUs with AVX2 and FMA (checked at run time).
    use super::Lane;
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Sub};

    #[derive(Clone, Copy)]
    pub struct F4(__m256d);

    macro_rules! binop {
        ($tr:ident, $f:ident, $intr:ident) => {
            impl $tr for F4 {
                type Output = F4;
                #[inline(always)]
                fn $f(self, o: F4) -> F4 {
                    // SAFETY: only reached from `run_avx2` on an AVX2 CPU (module docs).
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
    impl Lane for F4 {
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
            use crate::fastmath::{MAGIC, MAGIC_BITS, REDUCE_OFFSET};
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
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    //! Eight f64 lanes in an AVX-512 register, masks in k registers. As
    //! [`super::avx`]: wrappers of intrinsics, only inlined into
    //! [`super::run_avx512`], entered only on CPUs with AVX-512 F/DQ.
    use super::Lane;
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Sub};

    #[derive(Clone, Copy)]
    pub struct F8(__m512d);

    macro_rules! binop {
        ($tr:ident, $f:ident, $intr:ident) => {
            impl $tr for F8 {
                type Output = F8;
                #[inline(always)]
                fn $f(self, o: F8) -> F8 {
                    // SAFETY: only reached from `run_avx512` on an AVX-512 CPU (module docs).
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
    impl Lane for F8 {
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
            use crate::fastmath::{MAGIC, MAGIC_BITS, REDUCE_OFFSET};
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
}

/// [`crate::fastmath::ln_positive`] on lanes (positive, finite, normal `x`:
/// the kernel's gaps are floored at 0.1 ε and a NaN film gap floors to it, so
/// the special values of [`crate::fastmath::ln`] are not needed).
#[inline(always)]
fn ln<V: Lane>(x: V) -> V {
    use crate::fastmath::{LN2_HI, LN2_LO, LN_POLY2};
    let (m, kf) = x.reduce();
    let f = m - V::splat(1.0);
    let s = f / (V::splat(2.0) + f);
    let z = s * s;
    let mut p = V::splat(LN_POLY2[LN_POLY2.len() - 1]);
    for &c in LN_POLY2[..LN_POLY2.len() - 1].iter().rev() {
        p = p.mul_add(z, V::splat(c));
    }
    let q2 = z * p;
    let ln_m = s.nmul_add(f - q2, f);
    kf.mul_add(V::splat(LN2_HI), kf.mul_add(V::splat(LN2_LO), ln_m))
}

type L3<V> = [V; 3];

/// [`super::fused::cross`] on lanes.
#[inline(always)]
fn cross<V: Lane>(a: L3<V>, b: L3<V>) -> L3<V> {
    [a[1].mul_sub(b[2], a[2] * b[1]), a[2].mul_sub(b[0], a[0] * b[2]), a[0].mul_sub(b[1], a[1] * b[0])]
}

/// [`super::fused::dot`] on lanes.
#[inline(always)]
fn dot<V: Lane>(a: L3<V>, b: L3<V>) -> V {
    a[2].mul_add(b[2], a[1].mul_add(b[1], a[0] * b[0]))
}

/// [`super::fused::mul_add`] on lanes: a s + c.
#[inline(always)]
fn mul_add3<V: Lane>(a: L3<V>, s: V, c: L3<V>) -> L3<V> {
    [a[0].mul_add(s, c[0]), a[1].mul_add(s, c[1]), a[2].mul_add(s, c[2])]
}

/// [`super::fused::mul_sub`] on lanes: a s − c.
#[inline(always)]
fn mul_sub3<V: Lane>(a: L3<V>, s: V, c: L3<V>) -> L3<V> {
    [a[0].mul_sub(s, c[0]), a[1].mul_sub(s, c[1]), a[2].mul_sub(s, c[2])]
}

/// [`super::fused::nmul_add`] on lanes: c − a s.
#[inline(always)]
fn nmul_add3<V: Lane>(a: L3<V>, s: V, c: L3<V>) -> L3<V> {
    [a[0].nmul_add(s, c[0]), a[1].nmul_add(s, c[1]), a[2].nmul_add(s, c[2])]
}

#[inline(always)]
fn scale<V: Lane>(a: L3<V>, s: V) -> L3<V> {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline(always)]
fn add<V: Lane>(a: L3<V>, b: L3<V>) -> L3<V> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
fn sub<V: Lane>(a: L3<V>, b: L3<V>) -> L3<V> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline(always)]
fn sel3<V: Lane>(m: V::M, a: L3<V>, b: L3<V>) -> L3<V> {
    [V::sel(m, a[0], b[0]), V::sel(m, a[1], b[1]), V::sel(m, a[2], b[2])]
}

#[inline(always)]
fn get<V: Lane>(v: &Lanes3, k: usize) -> L3<V> {
    [V::load(&v[0][k..]), V::load(&v[1][k..]), V::load(&v[2][k..])]
}

#[inline(always)]
fn get_s<V: Lane>(v: &[&[f64]; 3], k: usize) -> L3<V> {
    [V::load(&v[0][k..]), V::load(&v[1][k..]), V::load(&v[2][k..])]
}

#[inline(always)]
fn put<V: Lane>(v: &mut Lanes3, k: usize, x: L3<V>) {
    x[0].store(&mut v[0][k..]);
    x[1].store(&mut v[1][k..]);
    x[2].store(&mut v[2][k..]);
}

/// Positive root of x² + b x + c = 0 for c < 0 ([`super::normal::positive_root`]'s first branch).
#[inline(always)]
fn root_neg_c<V: Lane>(b: V, c: V) -> V {
    let d = b.mul_add(b, V::splat(-4.0) * c);
    let s = d.sqrt();
    V::sel(b.ge(V::splat(0.0)), V::splat(-2.0) * c / (b + s), V::splat(0.5) * (s - b))
}

/// Instruction set of the kernel: 8 lanes (AVX-512 F/DQ/VL), 4 lanes (AVX2 +
/// FMA) or 1 lane (portable). All give the same bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    Portable,
    Avx2,
    Avx512,
}

impl Isa {
    /// The instruction sets this CPU can run, narrowest first (detected once).
    pub fn available() -> &'static [Isa] {
        static AVAIL: std::sync::OnceLock<Vec<Isa>> = std::sync::OnceLock::new();
        AVAIL.get_or_init(Isa::detect)
    }

    fn detect() -> Vec<Isa> {
        let mut v = vec![Isa::Portable];
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                v.push(Isa::Avx2);
                // VL: the reach test's 256-bit compress-stores (`crate::gather::reach`).
                if std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx512dq")
                    && std::arch::is_x86_feature_detected!("avx512vl")
                {
                    v.push(Isa::Avx512);
                }
            }
        }
        v
    }

    /// The widest available set, or a narrower one named by the environment
    /// variable `SWEEP_KERNEL` (`portable`, `avx2`, `avx512`; for benchmarks —
    /// the results do not depend on it). Read once.
    pub fn chosen() -> Isa {
        static CHOSEN: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
        *CHOSEN.get_or_init(|| {
            let avail = Isa::available();
            let widest = *avail.last().expect("portable is always available");
            let wanted = match std::env::var("SWEEP_KERNEL").as_deref() {
                Ok("portable") => Isa::Portable,
                Ok("avx2") => Isa::Avx2,
                _ => widest,
            };
            if avail.contains(&wanted) {
                wanted
            } else {
                widest
            }
        })
    }
}

/// The laws on every lane of `b` (requires [`supported`]`(p)`), with
/// [`Isa::chosen`].
#[inline]
pub fn run(b: &mut Batch, p: &LawParams, s: &StepConsts, cutoff: f64) {
    run_isa(Isa::chosen(), b, p, s, cutoff);
}

/// [`run`] with the pair constants and histories read from `h` (in place in
/// a pair store) instead of the batch's own arrays.
#[inline]
pub fn run_in<H: HistIn>(b: &mut Batch, h: &H, p: &LawParams, s: &StepConsts, cutoff: f64) {
    run_isa_in(Isa::chosen(), b, h, p, s, cutoff);
}

/// The laws on every lane of `b` with the instruction set `isa`, which must
/// be one of [`Isa::available`] (else the portable path runs).
pub fn run_isa(isa: Isa, b: &mut Batch, p: &LawParams, s: &StepConsts, cutoff: f64) {
    run_isa_in(isa, b, &InBatch, p, s, cutoff)
}

/// [`run_isa`] with the constants and histories read from `h`.
pub fn run_isa_in<H: HistIn>(isa: Isa, b: &mut Batch, h: &H, p: &LawParams, s: &StepConsts, cutoff: f64) {
    debug_assert!(supported(p));
    #[cfg(target_arch = "x86_64")]
    {
        let avail = Isa::available();
        if isa == Isa::Avx512 && avail.contains(&Isa::Avx512) {
            // SAFETY: the CPU supports the features the function is compiled for.
            unsafe { run_avx512(b, h, p, s, cutoff) };
            return;
        }
        if isa == Isa::Avx2 && avail.contains(&Isa::Avx2) {
            // SAFETY: as above.
            unsafe { run_avx2(b, h, p, s, cutoff) };
            return;
        }
    }
    run_portable_in(b, h, p, s, cutoff);
}

/// The portable path: one lane at a time.
pub fn run_portable(b: &mut Batch, p: &LawParams, s: &StepConsts, cutoff: f64) {
    run_portable_in(b, &InBatch, p, s, cutoff)
}

fn run_portable_in<H: HistIn>(b: &mut Batch, h: &H, p: &LawParams, s: &StepConsts, cutoff: f64) {
    let len = b.len.min(LANES);
    lanes_from::<f64, H>(b, h, 0, len, p, s, cutoff);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx2,fma")]
unsafe fn run_avx512<H: HistIn>(b: &mut Batch, h: &H, p: &LawParams, s: &StepConsts, cutoff: f64) {
    let len = b.len.min(LANES);
    let k = lanes_from::<avx512::F8, H>(b, h, 0, len, p, s, cutoff);
    let k = lanes_from::<avx::F4, H>(b, h, k, len, p, s, cutoff);
    lanes_from::<f64, H>(b, h, k, len, p, s, cutoff);
}

/// [`lanes`] from lane `k` in steps of `V::W` while a whole step fits below
/// `len`; returns the first lane not done.
#[inline(always)]
fn lanes_from<V: Lane, H: HistIn>(
    b: &mut Batch,
    h: &H,
    mut k: usize,
    len: usize,
    p: &LawParams,
    s: &StepConsts,
    cutoff: f64,
) -> usize {
    while k + V::W <= len {
        lanes::<V, H>(b, h, k, p, s, cutoff);
        k += V::W;
    }
    k
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn run_avx2<H: HistIn>(b: &mut Batch, h: &H, p: &LawParams, s: &StepConsts, cutoff: f64) {
    let len = b.len.min(LANES);
    let k = lanes_from::<avx::F4, H>(b, h, 0, len, p, s, cutoff);
    lanes_from::<f64, H>(b, h, k, len, p, s, cutoff);
}

/// Lanes `k .. k + V::W`: [`super::interact_with`] with selects for branches.
#[inline(always)]
fn lanes<V: Lane, H: HistIn>(b: &mut Batch, h: &H, k: usize, p: &LawParams, sc: &StepConsts, cutoff: f64) {
    let c = V::splat;
    let zero = c(0.0);
    let dt = c(sc.dt);
    let inv_dt = c(sc.inv_dt);
    let eps = c(p.eps);

    // Geometry (step.rs `one_pair`).
    let d: L3<V> = get(&b.d, k);
    let (r1, r2) = (V::load(&b.r1[k..]), V::load(&b.r2[k..]));
    let (dist, g) = if b.pre_gap {
        (V::load(&b.dist[k..]), V::load(&b.gap[k..]))
    } else {
        let dist = V::load(&b.dist2[k..]).sqrt();
        (dist, dist - r1 - r2)
    };
    let active = V::not(g.gt(c(cutoff)));
    if !V::any(active) {
        // No lane within the cutoff: nothing else of the group is read.
        V::store_mask(active, &mut b.active[k..]);
        return;
    }
    // n = d (1/|d|), as `super::unit_normal`.
    let inv_dist = c(1.0) / dist;
    let n = [d[0] * inv_dist, d[1] * inv_dist, d[2] * inv_dist];

    // Pair parameters.
    let hr = h.refs(b);
    let a = V::load(&hr.a[k..]);
    let kn = c(p.e_modulus) * V::load(&hr.two_r_red[k..]);
    let k_eps = c(p.keps) * kn;
    let nu = c(sc.nu_per_a2) * a * a;

    // History (a fresh pair starts from u = max(g, floor·a); θ = 1 anyway).
    let init = V::load_mask(&hr.init[k..]);
    let u0 = V::sel(init, g.max(c(FILM_FLOOR_REL) * a), V::load(&hr.u[k..]));
    let fs0 = sel3(init, [zero; 3], get_s(&hr.fs, k));
    let np = sel3(init, n, get_s(&hr.n_prev, k));

    // Normal film step, θ = 1, as the scalar law: the status of u₀ first,
    // the other status only for lanes whose root lands across ε. Pieces no
    // lane of the group needs are skipped (same bits: skipped values are
    // never selected); `target_c` is computed at most once.
    let ke_c = kn + k_eps;
    let target_c_of = || kn.mul_add(g, k_eps * eps) / ke_c;
    let contact0 = u0.lt(eps);
    let mut target_c = if V::any(contact0) { Some(target_c_of()) } else { None };
    let (ke0, tg0) = (V::sel(contact0, ke_c, kn), V::sel(contact0, target_c.unwrap_or(g), g));
    // θ = 1: b = r − U, c = −r u₀ with r = ν/(k_eff dt), as the scalar law.
    let q0 = nu / ke0;
    let rr0 = q0 * inv_dt;
    let c0 = (rr0 * u0).neg();
    let ua = root_neg_c(rr0 - tg0, c0);
    let flip = V::xor(ua.lt(eps), contact0);
    let (h, healthy) = if V::any(flip) {
        let tc = *target_c.get_or_insert_with(target_c_of);
        let (ke1, tg1) = (V::sel(contact0, kn, ke_c), V::sel(contact0, g, tc));
        let q1 = nu / ke1;
        let rr1 = q1 * inv_dt;
        let c1 = (rr1 * u0).neg();
        let ub = root_neg_c(rr1 - tg1, c1);
        (V::sel(flip, ub, ua), V::and(c0.lt(zero), c1.lt(zero)))
    } else {
        (ua, c0.lt(zero))
    };
    let in_contact = h.lt(eps);
    let any_contact = V::any(in_contact);
    let tg_in = if any_contact { *target_c.get_or_insert_with(target_c_of) } else { g };
    let (ke_h, tg_h) = (V::sel(in_contact, ke_c, kn), V::sel(in_contact, tg_in, g));
    let udot = ke_h / nu * h * (tg_h - h);
    let f_tot = kn * (h - g);
    let f_c = V::sel(in_contact, k_eps * (eps - h), zero);

    // Relative surface velocity at the mid-gap point.
    let l1 = c(0.5).mul_add(g, r1);
    let l2 = c(0.5).mul_add(g, r2);
    let (w1, w2): (L3<V>, L3<V>) = (get(&b.w1, k), get(&b.w2, k));
    let wl = mul_add3(w2, l2, scale(w1, l1));
    let dv = sub(get(&b.dv, k), cross(wl, n));
    let v_s = nmul_add3(n, dot(n, dv), dv);

    // Tangential contact (only lanes in asperity contact keep a spring):
    // rotate the spring with the pair, increment, cap. A group without a
    // contact skips it: its springs are all zero.
    let (f_ct, odd_twist) = if any_contact {
        let twist = c(0.5) * dt * dot(n, add(w1, w2));
        let small_twist = twist.abs().lt(c(1e-3));
        let mag2 = dot(fs0, fs0);
        let kx = cross(np, n);
        let cth = dot(np, n);
        let kv = cross(kx, fs0);
        let r_tilt = mul_add3(cross(kx, kv), c(1.0) / (c(1.0) + cth), add(fs0, kv));
        let r = sel3(cth.gt(c(-0.5)), r_tilt, fs0);
        let t2w = twist * twist;
        let one = c(1.0);
        let sn = twist * t2w.mul_add(c(-super::tangential_contact::SIXTH), one);
        let co = (c(-0.5) * t2w).mul_add(t2w.mul_add(c(-super::tangential_contact::TWELFTH), one), one);
        let r_tw = mul_add3(cross(n, r), sn, scale(r, co));
        let r = sel3(twist.ne(zero), r_tw, r);
        let r = nmul_add3(n, dot(n, r), r);
        let m2 = dot(r, r);
        let r = sel3(m2.gt(zero), scale(r, (mag2 / m2).sqrt()), r);
        let rotated = sel3(mag2.eq(zero), fs0, r);
        let ks = c(p.ks_over_kn) * kn;
        let f_inc = mul_add3(v_s, ks * dt, rotated);
        let cap = c(p.mu_m) * f_c;
        let fm2 = dot(f_inc, f_inc);
        let capped = V::and(fm2.gt(cap * cap), fm2.gt(zero));
        let f_capped = sel3(capped, scale(f_inc, cap / fm2.sqrt()), f_inc);
        let odd_twist = V::and(V::and(in_contact, mag2.ne(zero)), V::not(small_twist));
        (sel3(in_contact, f_capped, [zero; 3]), odd_twist)
    } else {
        ([zero; 3], V::lt(zero, zero))
    };

    // Shear lubrication (Eq. 7) on the floored gap; Eqs. 7–9 share ln h.
    let h_t = h.max(c(sc.h_floor));
    let ln_h = ln(h_t);
    let two_a = c(2.0) * a;
    let s_sum = two_a + h_t;
    let c_t = c(sc.shear_pref) * s_sum.mul_sub(ln(s_sum) - ln_h, two_a);
    let f_ls = scale(v_s, c_t);

    // Torques: lever arms, then rolling and twisting couples (Eqs. 8–9).
    let f_s = add(f_ct, f_ls);
    let nxf = cross(n, f_s);
    let log = (V::load(&hr.ln_a[k..]) - ln_h).max(zero);
    let pa2 = c(std::f64::consts::PI * p.eta) * a * a;
    let cr = pa2 * a * (c(0.126) * h_t).mul_add(V::load(&hr.inv_a[k..]), c(1.5)) * log;
    let ct = pa2 * h_t * log;
    let omega = sub(w2, w1);
    let wn = dot(omega, n);
    let tr = mul_add3(nmul_add3(n, wn, omega), cr, scale(n, wn * ct));
    let (t1, t2) = if !p.torques {
        (scale(nxf, l1), scale(nxf, l2))
    } else {
        let couples = h_t.lt(a);
        (sel3(couples, mul_add3(nxf, l1, tr), scale(nxf, l1)), sel3(couples, mul_sub3(nxf, l2, tr), scale(nxf, l2)))
    };

    // Outputs: the total force on 1, (F_C,s + F_L,s) − F n.
    let tot = nmul_add3(n, f_tot, f_s);
    put(&mut b.n, k, n);
    g.store(&mut b.gap[k..]);
    V::store_mask(active, &mut b.active[k..]);
    V::store_mask(V::or(V::not(healthy), odd_twist), &mut b.scalar[k..]);
    h.store(&mut b.u_new[k..]);
    udot.store(&mut b.udot_new[k..]);
    f_tot.store(&mut b.f_tot[k..]);
    f_c.store(&mut b.f_c[k..]);
    V::store_mask(in_contact, &mut b.contact[k..]);
    put(&mut b.f_ct, k, f_ct);
    put(&mut b.f_ls, k, f_ls);
    put(&mut b.tot, k, tot);
    put(&mut b.t1, k, t1);
    put(&mut b.t2, k, t2);
}

#[cfg(test)]
mod tests {
    use super::super::{interact_with, PairGeom, PairHistory, PairKin, PairShape, StepConsts, V3};
    use super::*;
    use crate::rng::Rng;

    fn law() -> LawParams {
        super::super::tests::params(1e4)
    }

    fn v3(rng: &mut Rng, s: f64) -> V3 {
        V3::new(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5) * (2.0 * s)
    }

    /// Random pairs over every branch of the laws (fresh and old pairs, in and
    /// out of asperity contact, films crossing ε, Coulomb-capped springs,
    /// gaps beyond the torque range and beyond the cutoff): each lane of the
    /// batch must give the scalar law's bits, history included.
    #[test]
    fn batch_matches_the_scalar_laws() {
        let p = law();
        let dt = 1e-3;
        let sc = StepConsts::new(&p, dt);
        let cutoff = 1.0;
        let mut rng = Rng::new(11);
        let mut b = Batch::default();
        let mut cases = Vec::new();
        let mut checked = [0usize; 4];
        for round in 0..200 {
            b.len = 0;
            cases.clear();
            for k in 0..LANES {
                let (r1, r2) = (0.9 + 0.2 * rng.uniform(), 0.9 + 0.2 * rng.uniform());
                // Every third round, groups of 8 lanes share a kind of gap, so
                // that whole groups are contact-free (the kernel skips the
                // spring and the second root there) or all in contact.
                let kind = if round % 3 == 1 { (k / 8) % 4 } else { k % 4 };
                let g = match kind {
                    0 => -0.05 + 0.1 * rng.uniform(),
                    1 => 0.03 * rng.uniform(),
                    2 => 1.2 * rng.uniform(),
                    _ => 0.0195 + 0.001 * rng.uniform(),
                };
                let n = v3(&mut rng, 1.0).normalize();
                let d = n * (r1 + r2 + g);
                let mut h = PairHistory::new();
                if round % 5 != 0 {
                    h.initialised = true;
                    h.u = (g + 0.02 * (rng.uniform() - 0.3)).max(1e-4);
                    h.udot = rng.uniform() - 0.5;
                    h.n_prev = (n + v3(&mut rng, 0.05)).normalize();
                    let f = v3(&mut rng, 5.0);
                    h.fs_contact = f - h.n_prev * h.n_prev.dot(&f);
                }
                let kin = PairKin {
                    v1: v3(&mut rng, 1.0),
                    v2: v3(&mut rng, 1.0),
                    w1: v3(&mut rng, 0.5),
                    w2: v3(&mut rng, 0.5),
                };
                let shape = PairShape::new(r1, r2);
                b.pair[k] = k as u32;
                let dv = kin.v2 - kin.v1;
                for c in 0..3 {
                    b.d[c][k] = d[c];
                    b.dv[c][k] = dv[c];
                    b.w1[c][k] = kin.w1[c];
                    b.w2[c][k] = kin.w2[c];
                    b.fs[c][k] = h.fs_contact[c];
                    b.n_prev[c][k] = h.n_prev[c];
                }
                b.dist2[k] = d.norm_squared();
                (b.r1[k], b.r2[k]) = (r1, r2);
                (b.a[k], b.inv_a[k], b.ln_a[k], b.two_r_red[k]) = (shape.a, shape.inv_a, shape.ln_a, shape.two_r_red);
                (b.u[k], b.udot[k], b.init[k]) = (h.u, h.udot, !h.initialised);
                b.len += 1;
                cases.push((d, r1, r2, kin, h, shape));
            }
            let mut portable = b.clone();
            run_portable(&mut portable, &p, &sc, cutoff);
            // Every instruction set of this CPU gives the portable path's bits;
            // `b` ends with the widest one's results.
            let inputs = b.clone();
            for &isa in Isa::available() {
                b = inputs.clone();
                run_isa(isa, &mut b, &p, &sc, cutoff);
                for k in 0..LANES {
                    // Beyond the cutoff only `active` is defined (a group with
                    // no lane within the cutoff computes nothing else).
                    assert_eq!(b.active[k], portable.active[k]);
                    if !b.active[k] {
                        continue;
                    }
                    for (x, y) in
                        [(&b.u_new, &portable.u_new), (&b.udot_new, &portable.udot_new), (&b.gap, &portable.gap)]
                    {
                        assert_eq!(x[k].to_bits(), y[k].to_bits());
                    }
                    for (x, y) in [
                        (&b.tot, &portable.tot),
                        (&b.t1, &portable.t1),
                        (&b.t2, &portable.t2),
                        (&b.f_ct, &portable.f_ct),
                    ] {
                        assert_eq!(
                            [x[0][k], x[1][k], x[2][k]].map(f64::to_bits),
                            [y[0][k], y[1][k], y[2][k]].map(f64::to_bits)
                        );
                    }
                    assert_eq!(
                        (b.active[k], b.scalar[k], b.contact[k]),
                        (portable.active[k], portable.scalar[k], portable.contact[k])
                    );
                }
            }
            for (k, (d, r1, r2, kin, h0, shape)) in cases.iter().enumerate() {
                let dist = d.norm_squared().sqrt();
                let gap = dist - r1 - r2;
                assert_eq!(b.active[k], gap <= cutoff);
                if !b.active[k] {
                    continue;
                }
                assert!(!b.scalar[k], "lane {k} of round {round} needs the scalar law");
                let geom = PairGeom { n: crate::laws::unit_normal(*d, dist), gap, r1: *r1, r2: *r2 };
                let mut h = h0.clone();
                let f = interact_with(&geom, kin, &mut h, &p, &sc, shape);
                let bits = |v: V3| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
                let lane = |v: &Lanes3| V3::new(v[0][k], v[1][k], v[2][k]);
                assert_eq!(bits(lane(&b.n)), bits(geom.n));
                assert_eq!(b.gap[k].to_bits(), gap.to_bits());
                assert_eq!(b.u_new[k].to_bits(), h.u.to_bits(), "u, lane {k}");
                assert_eq!(b.udot_new[k].to_bits(), h.udot.to_bits(), "udot, lane {k}");
                assert_eq!(bits(lane(&b.f_ct)), bits(f.f_ct), "f_ct, lane {k}");
                assert_eq!(bits(lane(&b.f_ct)), bits(h.fs_contact));
                assert_eq!(bits(lane(&b.f_ls)), bits(f.f_ls), "f_ls, lane {k}");
                assert_eq!(bits(lane(&b.t1)), bits(f.t1), "t1, lane {k}");
                assert_eq!(bits(lane(&b.t2)), bits(f.t2), "t2, lane {k}");
                assert_eq!(bits(lane(&b.tot)), bits(f.total()), "total, lane {k}");
                assert_eq!(bits(geom.n * (-b.f_c[k])), bits(f.f_cn));
                assert_eq!(bits(geom.n * (b.f_c[k] - b.f_tot[k])), bits(f.f_ln));
                assert_eq!(b.contact[k], f.in_contact);
                checked[0] += 1;
                checked[1] += f.in_contact as usize;
                checked[2] += (f.in_contact && f.f_ct.norm() >= 0.999_999 * p.mu_m * b.f_c[k]) as usize;
                checked[3] += !h0.initialised as usize;
            }
        }
        // Every branch was exercised.
        assert!(checked.iter().all(|&c| c > 100), "{checked:?}");
    }

    #[test]
    fn flags_to_bits_and_back() {
        for m in 0..=255u8 {
            let mut s = [true; 9];
            super::bits_to_bools(m, &mut s);
            assert!(s[8], "the ninth flag is not written");
            let want: Vec<bool> = (0..8).map(|l| m & (1 << l) != 0).collect();
            assert_eq!(&s[..8], &want[..], "{m:08b}");
            assert_eq!(super::bools_to_bits(&s), m);
        }
    }

    #[test]
    fn large_twist_goes_to_the_scalar_law() {
        let p = law();
        let sc = StepConsts::new(&p, 1e-3);
        let mut b = Batch::default();
        let shape = PairShape::new(1.0, 1.0);
        b.len = 1;
        b.d[1][0] = 1.99;
        b.dist2[0] = 1.99 * 1.99;
        (b.r1[0], b.r2[0]) = (1.0, 1.0);
        (b.a[0], b.inv_a[0], b.ln_a[0], b.two_r_red[0]) = (shape.a, shape.inv_a, shape.ln_a, shape.two_r_red);
        (b.u[0], b.udot[0]) = (0.005, 0.0);
        b.fs[0][0] = 1.0;
        b.n_prev[1][0] = 1.0;
        // Spin about the normal: twist = (dt/2) n·(ω₁ + ω₂) = 2e-3, clear of
        // the 1e-3 edge (with ω = 1 it sat exactly on it, n being 1 only up
        // to rounding).
        b.w1[1][0] = 2.0;
        b.w2[1][0] = 2.0;
        run(&mut b, &p, &sc, 1.0);
        assert!(b.active[0] && b.contact[0] && b.scalar[0]);
        b.w1[1][0] = 0.1;
        b.w2[1][0] = 0.1;
        run(&mut b, &p, &sc, 1.0);
        assert!(!b.scalar[0]);
    }
}
