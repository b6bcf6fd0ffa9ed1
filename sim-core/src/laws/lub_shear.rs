//! Tangential (shear) lubrication force, Eq. 7 of Chèvremont et al. (2019)
//! (Frankel & Acrivos; Marzougui et al. 2015).
//!
//! `F_s^L = c_t(h) v_s`, `c_t(h) = (π η / 2) [(2a + h) ln((2a + h)/h) − 2a]`,
//!
//! with `a = (r₁+r₂)/2`, `h` the lubrication gap (the film gap `u` of the normal
//! law), `v_s` the tangential relative velocity of 2's surface with respect to
//! 1's at the contact point. `F_s^L` is the force on particle 1 (η γ̇ a²);
//! `c_t` is in units of η a. An explicit dashpot in parallel with the contact
//! (docs/model.md §5, plain parallel sum), so its time-step bound is
//! [`super::DtLimits::shear_damping`].

use crate::real::Real;

/// `c_t(h)` of Eq. 7 (units η a), for `h > 0`.
#[inline]
pub(crate) fn coefficient(eta: f64, a: f64, h: f64) -> f64 {
    coefficient_ln(0.5 * std::f64::consts::PI * eta, a, h, crate::fastmath::ln(h))
}

/// `c_t(h)` of Eq. 7 from the prefactor `pref = π η / 2` and `ln_h = ln h`
/// (shared with the torques of Eqs. 8–9): `ln((2a+h)/h) = ln(2a+h) − ln h`.
/// The one copy of Eq. 7: the scalar laws and the batched pair stage call it.
#[inline(always)]
pub(crate) fn coefficient_ln<V: Real>(pref: V, a: V, h: V, ln_h: V) -> V {
    let two_a = V::splat(2.0) * a;
    let s = two_a + h;
    pref * s.mul_sub(crate::fastmath::ln_real(s) - ln_h, two_a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_hand_value_and_asymptotes() {
        // (π/2)(2.02 ln 101 − 2) = 11.502224344661640.
        assert!((coefficient(1.0, 1.0, 0.02) - 11.502_224_344_661_64).abs() < 1e-12);
        // Small gaps: c_t → π η a ln(2a/h) + O(1).
        let h: f64 = 1e-8;
        let lead = std::f64::consts::PI * (2.0 / h).ln();
        assert!((coefficient(1.0, 1.0, h) - lead).abs() < 2.0 * std::f64::consts::PI);
        // Large gaps: c_t → π η a² / h (decays as 1/h), positive everywhere.
        let h = 1e3;
        assert!((coefficient(1.0, 1.0, h) * h / std::f64::consts::PI - 1.0).abs() < 1e-2);
    }
}
