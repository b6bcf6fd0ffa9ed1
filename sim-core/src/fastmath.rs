//! Elementary functions the pair kernel needs in a form the compiler can
//! vectorise: branch-free, no library call, the same bits in scalar and in
//! SIMD code (fused multiply–adds at fixed places, fixed operation order).
//!
//! Only `ln` is needed: the lubrication laws (Eqs. 7–9) take two logarithms
//! per pair, and a libm call per lane would keep the pair loop scalar.

use crate::real::Real;

/// ln 2 split for an exact `k · LN2_HI`: LN2_HI is ln 2 rounded to f64 with its
/// 21 low mantissa bits cleared (so k · LN2_HI is exact for |k| < 2²¹), LN2_LO
/// the rest, ln 2 − LN2_HI, rounded (computed in 60-digit decimal arithmetic).
pub(crate) const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
pub(crate) const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;

/// Coefficients, constant term first, of 2P(z) in [`ln`], P(z) ≈ Q(z)/z with
/// Q(z) = artanh(√z)/√z − 1 = Σ_{j≥1} z^j/(2j+1), for z = s² ∈ [0, (3 − 2√2)²].
///
/// Own derivation (model version 6, `docs/derivations/ln_poly.py`): the series
/// Q(z)/z = Σ_{j≥0} z^j/(2j+3) truncated at 16 terms, economised in exact
/// rational arithmetic with the shifted Chebyshev polynomials of
/// [0, 0.029437] down to degree 6, each coefficient then doubled (exact) and
/// rounded to f64. |ΔQ| ≤ 4.7·10⁻¹⁸ on the interval (0.04 ulp of ln m), against
/// 1.4·10⁻²⁰ for the 10-term Taylor sum of model versions ≤ 5, with 3 fewer
/// terms.
pub(crate) const LN_POLY2: [f64; 7] = [
    f64::from_bits(0x3fe5_5555_5555_5558), // 2 × 0.3333333333333335
    f64::from_bits(0x3fd9_9999_9999_5288), // 2 × 0.19999999999949503
    f64::from_bits(0x3fd2_4924_92df_9f99), // 2 × 0.14285714313086542
    f64::from_bits(0x3fcc_71c6_2dba_5f9e), // 2 × 0.1111110555306127
    f64::from_bits(0x3fc7_462b_7312_fff6), // 2 × 0.09091445502690462
    f64::from_bits(0x3fc3_9fe1_424b_8937), // 2 × 0.07665832394153403
    f64::from_bits(0x3fc2_b5ba_aa01_e3aa), // 2 × 0.07308546686716846
];

/// Natural logarithm of a positive, finite, normal `x`, without the special
/// values of [`ln`] (the batched kernel's form: its arguments are gaps floored
/// at 0.1 ε and 2a + h). Same bits as [`ln`] for such `x`.
///
/// Method (own derivation): x = 2ᵏ m with m ∈ [√2/2, √2), f = m − 1,
/// s = f/(2 + f) ∈ [−0.1716, 0.1716], and ln m = 2 artanh s = 2s + 2s·Q(s²)
/// with 2Q(z) = z·2P(z), 2P of [`LN_POLY2`] by Horner's rule in fused
/// multiply–adds. Since 2s = f − s f, ln m = f − s (f − 2Q), which keeps the
/// leading term f exact; then ln x = k·LN2_HI + (ln m + k·LN2_LO) (k·LN2_HI is
/// exact, so both fused steps round once). Accuracy: within 2 ulp of libm on
/// the test grid (`tests::matches_libm`). The batched pair kernel evaluates
/// the same operations on SIMD lanes.
#[inline(always)]
pub fn ln_positive(x: f64) -> f64 {
    ln_real(x)
}

/// [`ln_positive`] on every lane of a [`Real`] (the one copy of the method).
#[inline(always)]
pub(crate) fn ln_real<V: Real>(x: V) -> V {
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

/// Natural logarithm: [`ln_positive`] for positive, finite, normal `x`; NaN
/// for NaN or negative input, −∞ for 0, +∞ for +∞ (as libm). Subnormal
/// inputs are not reduced correctly (the laws never pass one: their gaps are
/// floored at 0.1 ε ≫ 1e-308).
#[inline(always)]
pub fn ln(x: f64) -> f64 {
    let r = ln_positive(x);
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

    /// The bit patterns of [`LN_POLY2`] are twice the decimal coefficients
    /// printed by `docs/derivations/ln_poly.py` (a typo in a hex digit shows here,
    /// not as a few ulp in `matches_libm`).
    #[test]
    fn poly_bits_are_the_derived_coefficients() {
        let derived = [
            0.3333333333333335,
            0.19999999999949503,
            0.14285714313086542,
            0.1111110555306127,
            0.09091445502690462,
            0.07665832394153403,
            0.07308546686716846,
        ];
        for (c, d) in LN_POLY2.iter().zip(derived) {
            assert_eq!(*c, 2.0 * d);
        }
        // The leading coefficients tend to the Taylor ones, 2/(2j + 3).
        assert!((LN_POLY2[0] - 2.0 / 3.0).abs() < 1e-15 && (LN_POLY2[1] - 0.4).abs() < 1e-11);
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
