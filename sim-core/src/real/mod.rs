//! The number type the pair laws are written over: [`Real`] is a plain
//! `f64` (one pair, the reference) or a SIMD vector of `W` pairs, one per
//! lane ([`avx2::F4`]: four lanes of AVX2 + FMA; [`avx512::F8`]: eight lanes
//! of AVX-512 F/DQ). The laws (`crate::laws`) are written once, generic over
//! `Real`; every branch of a law is a select ([`Real::sel`]) and a piece of
//! work no lane needs is skipped with [`Real::any`] (for `f64` that is the
//! branch itself). The operations are IEEE-754 operations with one rounding
//! each, fused multiply–adds only where the law writes [`Real::mul_add`], so
//! every instance gives every pair the same bits.
//!
//! [`R3`] is a 3-vector of `Real` and the functions below are its algebra,
//! in the one operation order all instances share (dot and cross products
//! with fused steps, since model version 6).
//!
//! [`Isa`] names the instance the pair stage runs; it is chosen by the
//! caller (`crate::Simulation::set_isa`), never by the environment.

use std::ops::{Add, Div, Mul, Sub};

#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2;
#[cfg(target_arch = "x86_64")]
pub(crate) mod avx512;

/// Numbers of one or several pairs. Same operations, same bits in every instance.
pub(crate) trait Real:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<Output = Self> + Div<Output = Self>
{
    /// Comparison mask, one flag per lane.
    type M: Copy;
    /// Lanes per value.
    const W: usize;
    fn splat(x: f64) -> Self;
    /// Lanes 0..W from `s[0..W]`.
    fn load(s: &[f64]) -> Self;
    /// Lanes 0..W into `s[0..W]`.
    fn store(self, s: &mut [f64]);
    /// Lane l = `f(l)` (the gathers of the pair stage).
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    /// Lane l of the value.
    fn lane(self, l: usize) -> f64;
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
    /// `!=`, true for NaN.
    fn ne(self, o: Self) -> Self::M;
    fn and(a: Self::M, b: Self::M) -> Self::M;
    fn or(a: Self::M, b: Self::M) -> Self::M;
    fn not(a: Self::M) -> Self::M;
    fn xor(a: Self::M, b: Self::M) -> Self::M;
    /// `if m { a } else { b }` per lane.
    fn sel(m: Self::M, a: Self, b: Self) -> Self;
    /// Whether any lane of the mask is set.
    fn any(m: Self::M) -> bool;
    /// `(m, k)` with self = 2ᵏ m, m ∈ [√2/2, √2), k as f64 ([`crate::fastmath::ln_positive`];
    /// positive, finite, normal lanes).
    fn reduce(self) -> (Self, Self);

    /// A mask with every lane false.
    #[inline(always)]
    fn none() -> Self::M {
        let z = Self::splat(0.0);
        z.lt(z)
    }

    /// `f` on every lane, one at a time (rare paths: the twist's sine and cosine).
    #[inline(always)]
    fn map(self, mut f: impl FnMut(f64) -> f64) -> Self {
        Self::from_fn(|l| f(self.lane(l)))
    }
}

impl Real for f64 {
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
    fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }
    #[inline(always)]
    fn lane(self, _l: usize) -> f64 {
        self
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
        reduce(self)
    }
}

// The argument reduction of the logarithm (`crate::fastmath::ln_real`), on
// the bits of an f64; every instance of `Real::reduce` does these integer steps.

/// Added to the bits of x so that the exponent field of the sum is k + 1023
/// with x = 2ᵏ m, m ∈ [√2/2, √2): 1.0's bits minus √2/2's bits.
pub(crate) const REDUCE_OFFSET: u64 = 0x3ff0_0000_0000_0000 - 0x3fe6_a09e_667f_3bcd;

/// 2⁵² + 2⁵¹: adding a small integer to the bits of this number and
/// subtracting it again converts the integer to f64 without an int→float
/// instruction (which AVX2 lacks for 64-bit lanes).
pub(crate) const MAGIC_BITS: u64 = 0x4338_0000_0000_0000;
pub(crate) const MAGIC: f64 = 6_755_399_441_055_744.0;

/// `(m, k)` with x = 2ᵏ m, m ∈ [√2/2, √2), k as f64 (integer operations on
/// the bits only; x positive, finite and normal).
#[inline(always)]
pub(crate) fn reduce(x: f64) -> (f64, f64) {
    let bits = x.to_bits();
    let k = (bits.wrapping_add(REDUCE_OFFSET) >> 52).wrapping_sub(1023);
    let m = f64::from_bits(bits.wrapping_sub(k << 52));
    let kf = f64::from_bits(MAGIC_BITS.wrapping_add(k)) - MAGIC;
    (m, kf)
}

/// A 3-vector of [`Real`] (x, y, z).
pub(crate) type R3<V> = [V; 3];

/// The nalgebra vector as an [`R3`] of f64.
#[inline(always)]
pub(crate) fn r3(v: &nalgebra::Vector3<f64>) -> R3<f64> {
    [v.x, v.y, v.z]
}

/// An [`R3`] of f64 as the nalgebra vector.
#[inline(always)]
pub(crate) fn v3(v: R3<f64>) -> nalgebra::Vector3<f64> {
    nalgebra::Vector3::new(v[0], v[1], v[2])
}

/// a·b = a_z b_z + (a_y b_y + a_x b_x), two fused steps.
#[inline(always)]
pub(crate) fn dot<V: Real>(a: R3<V>, b: R3<V>) -> V {
    a[2].mul_add(b[2], a[1].mul_add(b[1], a[0] * b[0]))
}

/// a × b, each component `a_i b_j − (a_j b_i)` with one fused step (nalgebra's component order).
#[inline(always)]
pub(crate) fn cross<V: Real>(a: R3<V>, b: R3<V>) -> R3<V> {
    [a[1].mul_sub(b[2], a[2] * b[1]), a[2].mul_sub(b[0], a[0] * b[2]), a[0].mul_sub(b[1], a[1] * b[0])]
}

/// a s + c, fused per component.
#[inline(always)]
pub(crate) fn mul_add3<V: Real>(a: R3<V>, s: V, c: R3<V>) -> R3<V> {
    [a[0].mul_add(s, c[0]), a[1].mul_add(s, c[1]), a[2].mul_add(s, c[2])]
}

/// a s − c, fused per component.
#[inline(always)]
pub(crate) fn mul_sub3<V: Real>(a: R3<V>, s: V, c: R3<V>) -> R3<V> {
    [a[0].mul_sub(s, c[0]), a[1].mul_sub(s, c[1]), a[2].mul_sub(s, c[2])]
}

/// c − a s, fused per component.
#[inline(always)]
pub(crate) fn nmul_add3<V: Real>(a: R3<V>, s: V, c: R3<V>) -> R3<V> {
    [a[0].nmul_add(s, c[0]), a[1].nmul_add(s, c[1]), a[2].nmul_add(s, c[2])]
}

/// a s.
#[inline(always)]
pub(crate) fn scale<V: Real>(a: R3<V>, s: V) -> R3<V> {
    [a[0] * s, a[1] * s, a[2] * s]
}

#[inline(always)]
pub(crate) fn add<V: Real>(a: R3<V>, b: R3<V>) -> R3<V> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
pub(crate) fn sub<V: Real>(a: R3<V>, b: R3<V>) -> R3<V> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The zero vector.
#[inline(always)]
pub(crate) fn zero3<V: Real>() -> R3<V> {
    [V::splat(0.0); 3]
}

/// `if m { a } else { b }` per lane.
#[inline(always)]
pub(crate) fn sel3<V: Real>(m: V::M, a: R3<V>, b: R3<V>) -> R3<V> {
    [V::sel(m, a[0], b[0]), V::sel(m, a[1], b[1]), V::sel(m, a[2], b[2])]
}

/// The instance of [`Real`] the pair stage runs: 1 lane (portable, any CPU),
/// 4 lanes (AVX2 + FMA) or 8 lanes (AVX-512 F/DQ/VL). All give the same bits;
/// a set the CPU lacks falls back to the widest one it has.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Isa {
    /// Plain `f64`, one pair at a time: the reference.
    Portable,
    /// Four lanes of AVX2 with FMA.
    Avx2,
    /// Eight lanes of AVX-512 F/DQ (masks in k registers).
    Avx512,
}

impl Isa {
    /// Every set, narrowest first.
    pub const ALL: [Isa; 3] = [Isa::Portable, Isa::Avx2, Isa::Avx512];

    /// The sets this CPU can run, narrowest first (detected once).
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

    /// The widest set this CPU runs (the default of a simulation).
    pub fn widest() -> Isa {
        *Isa::available().last().expect("portable is always available")
    }

    /// This set if the CPU runs it, else the widest one it runs.
    pub fn or_widest(self) -> Isa {
        if Isa::available().contains(&self) {
            self
        } else {
            Isa::widest()
        }
    }

    /// Whether this CPU runs the set.
    pub fn is_available(self) -> bool {
        Isa::available().contains(&self)
    }

    /// The name used on command lines (`portable`, `avx2`, `avx512`).
    pub fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            Isa::Avx2 => "avx2",
            Isa::Avx512 => "avx512",
        }
    }
}

impl std::str::FromStr for Isa {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Isa::ALL
            .into_iter()
            .find(|i| i.name() == s)
            .ok_or_else(|| format!("`{s}` is not an instruction set (allowed: portable, avx2, avx512)"))
    }
}

/// The first eight flags of `s` as bits (flag l in bit l): one load and one
/// multiply. A bool is one byte, 0 or 1; the product places byte l's bit at
/// bit 56 + l, and no two partial products share a bit, so nothing carries.
#[inline(always)]
pub(crate) fn bools_to_bits(s: &[bool]) -> u8 {
    let s: &[bool; 8] = s[..8].try_into().expect("eight flags");
    // SAFETY: [bool; 8] has the size of u64 and every byte is initialised.
    let x = u64::from_le(unsafe { std::ptr::read_unaligned(s.as_ptr() as *const u64) });
    (x.wrapping_mul(0x0102_0408_1020_4080) >> 56) as u8
}

/// Bits 0..8 of `m` as the first eight flags of `s` ([`bools_to_bits`]'s inverse; one table load, one store).
#[inline(always)]
pub(crate) fn bits_to_bools(m: u8, s: &mut [bool]) {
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

#[cfg(test)]
mod tests {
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
    fn isa_names_round_trip() {
        for isa in super::Isa::ALL {
            assert_eq!(isa.name().parse::<super::Isa>(), Ok(isa));
        }
        assert!("sse2".parse::<super::Isa>().unwrap_err().contains("allowed: portable, avx2, avx512"));
    }
}
