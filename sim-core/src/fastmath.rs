//! Elementary functions the pair kernel needs in a form the compiler can
//! vectorise: branch-free, no library call, the same bits in scalar and in
//! SIMD code (no fused multiply–add, fixed operation order).
//!
//! Only `ln` is needed: the lubrication laws (Eqs. 7–9) take two logarithms
//! per pair, and a libm call per lane would keep the pair loop scalar.

/// ln 2 split for an exact `k · LN2_HI`: LN2_HI is ln 2 rounded to f64 with its
/// 21 low mantissa bits cleared (so k · LN2_HI is exact for |k| < 2²¹), LN2_LO
/// the rest, ln 2 − LN2_HI, rounded (computed in 60-digit decimal arithmetic).
pub(crate) const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
pub(crate) const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;

/// Added to the bits of x so that the exponent field of the sum is k + 1023
/// with x = 2ᵏ m, m ∈ [√2/2, √2): 1.0's bits minus √2/2's bits.
pub(crate) const REDUCE_OFFSET: u64 = 0x3ff0_0000_0000_0000 - 0x3fe6_a09e_667f_3bcd;

/// 2⁵² + 2⁵¹: adding a small integer to the bits of this number and
/// subtracting it again converts the integer to f64 without an int→float
/// instruction (which AVX2 lacks for 64-bit lanes).
pub(crate) const MAGIC_BITS: u64 = 0x4338_0000_0000_0000;
pub(crate) const MAGIC: f64 = 6_755_399_441_055_744.0;

/// Coefficients 1/(2j+1), j = 1..10, of Q(z) in [`ln`].
pub(crate) const LN_POLY: [f64; 10] = [
    1.0 / 3.0,
    1.0 / 5.0,
    1.0 / 7.0,
    1.0 / 9.0,
    1.0 / 11.0,
    1.0 / 13.0,
    1.0 / 15.0,
    1.0 / 17.0,
    1.0 / 19.0,
    1.0 / 21.0,
];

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

/// Natural logarithm of a positive, finite, normal `x`; NaN for NaN or
/// negative input, −∞ for 0, +∞ for +∞ (as libm). Subnormal inputs are not
/// reduced correctly (the laws never pass one: their gaps are floored at
/// 0.1 ε ≫ 1e-308).
///
/// Method (own derivation): x = 2ᵏ m with m ∈ [√2/2, √2), f = m − 1,
/// s = f/(2 + f) ∈ [−0.1716, 0.1716], and ln m = 2 artanh s
/// = 2s + 2s·Q(s²) with Q(z) = Σ_{j=1..10} z^j/(2j+1) (the next term is
/// below 2·10⁻²⁰ relative). Since 2s = f − s f, ln m = f − s (f − 2Q), which
/// keeps the leading term f exact; then ln x = k·LN2_HI + (ln m + k·LN2_LO).
/// Accuracy: within 2 ulp of libm on the test grid (`tests::matches_libm`).
/// The batched pair kernel evaluates the same operations on SIMD lanes.
#[inline(always)]
pub fn ln(x: f64) -> f64 {
    let (m, kf) = reduce(x);
    let f = m - 1.0;
    let s = f / (2.0 + f);
    let z = s * s;
    let mut q = LN_POLY[LN_POLY.len() - 1];
    for &c in LN_POLY[..LN_POLY.len() - 1].iter().rev() {
        q = c + z * q;
    }
    let q = z * q;
    let ln_m = f - s * (f - 2.0 * q);
    let r = kf * LN2_HI + (ln_m + kf * LN2_LO);
    // Special values (selects): the reduction is only meaningful for positive finite x.
    let r = if x == f64::INFINITY { f64::INFINITY } else { r };
    let r = if x == 0.0 { f64::NEG_INFINITY } else { r };
    if x >= 0.0 {
        r
    } else {
        f64::NAN
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place between two finite f64 of the same sign.
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn matches_libm() {
        // Log-uniform grid over 1e-12 … 1e12 plus points near 1 and near the
        // reduction boundaries √2/2 · 2^k, where cancellation is worst.
        let mut xs: Vec<f64> = (0..200_001).map(|i| 10f64.powf(-12.0 + 24.0 * i as f64 / 200_000.0)).collect();
        for i in 1..2000 {
            let d = i as f64 * 1e-7;
            xs.extend([
                1.0 + d,
                1.0 - d,
                std::f64::consts::FRAC_1_SQRT_2 * (1.0 + d),
                std::f64::consts::SQRT_2 * (1.0 - d),
            ]);
        }
        let mut worst = 0;
        for &x in &xs {
            let (got, want) = (ln(x), x.ln());
            let e = if want == 0.0 { (got != 0.0) as u64 * u64::MAX } else { ulps(got, want) };
            // Near x = 1 the result is tiny; compare absolutely there.
            if (x - 1.0).abs() < 1e-3 {
                assert!((got - want).abs() <= 4.0 * f64::EPSILON * want.abs(), "ln({x}) = {got}, libm {want}");
            } else {
                worst = worst.max(e);
            }
        }
        assert!(worst <= 2, "worst error {worst} ulp");
    }

    #[test]
    fn exact_and_special_values() {
        assert_eq!(ln(1.0), 0.0);
        assert_eq!(ln(2.0), std::f64::consts::LN_2);
        assert_eq!(ln(f64::INFINITY), f64::INFINITY);
        assert_eq!(ln(0.0), f64::NEG_INFINITY);
        assert!(ln(-1.0).is_nan());
        assert!(ln(f64::NAN).is_nan());
        assert!((ln(std::f64::consts::E) - 1.0).abs() <= f64::EPSILON);
    }
}
