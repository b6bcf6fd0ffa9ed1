//! Rolling and twisting lubrication torques, Eqs. 8–9 of Chèvremont et al.
//! (2019) (Jeffrey & Onishi; Marzougui et al. 2015), applied only for `h < a`
//! (as Yade's `Lubrication` law; beyond it `ln(a/h) < 0`).
//!
//! With `a = (r₁+r₂)/2`, `h` the film gap and `ω = ω₂ − ω₁` (γ̇):
//! - rolling (Eq. 8): `T_r = π η a³ (3/2 + (63/500) h/a) ln(a/h) ω_r`,
//!   `ω_r = ω − (ω·n) n`;
//! - twisting (Eq. 9): `T_t = π η a² h ln(a/h) (ω·n) n`.
//!
//! Both are couples (η γ̇ a³): `+T` on particle 1, `−T` on particle 2, so they
//! dissipate `−T·ω ≤ 0` and carry no net moment.
//!
//! Eq. 8 uses 3/2 as in the seed paper and Yade's `Lubrication` law; Yade's
//! older FlowEngine uses 3/20 (docs/model.md §3, flagged for a sensitivity check).

use crate::real::{dot, mul_add3, nmul_add3, scale, Real, R3};

/// `(c_r, c_t)`: rolling (Eq. 8) and twisting (Eq. 9) coefficients, units η a³,
/// or `(0, 0)` when `h ≥ a`.
#[inline]
pub(crate) fn coefficients(eta: f64, a: f64, h: f64) -> (f64, f64) {
    if h >= a {
        return (0.0, 0.0);
    }
    coefficients_ln(eta, a, 1.0 / a, h, crate::fastmath::ln(a / h))
}

/// `(c_r, c_t)` for `h < a` from `inv_a = 1/a` and `log = ln(a/h)` (the caller
/// shares ln h with Eq. 7). `log` is floored at 0: computed as ln a − ln h it
/// may round to a tiny negative value just below h = a, where both torques
/// vanish. The one copy of Eqs. 8–9's coefficients.
#[inline(always)]
pub(crate) fn coefficients_ln<V: Real>(eta: f64, a: V, inv_a: V, h: V, log: V) -> (V, V) {
    let log = log.max(V::splat(0.0));
    let pa2 = V::splat(std::f64::consts::PI * eta) * a * a;
    (pa2 * a * (V::splat(0.126) * h).mul_add(inv_a, V::splat(1.5)) * log, pa2 * h * log)
}

/// Torque on particle 1 from the coefficients `(cr, ct)` of [`coefficients`],
/// `ω = ω₂ − ω₁`: `c_r (ω − (ω·n) n) + c_t (ω·n) n`.
#[inline(always)]
pub(crate) fn torque_from<V: Real>(cr: V, ct: V, n: R3<V>, omega: R3<V>) -> R3<V> {
    let wn = dot(omega, n);
    mul_add3(nmul_add3(n, wn, omega), cr, scale(n, wn * ct))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::laws::V3;
    use crate::real::{r3, v3};

    /// Torque on particle 1 (particle 2 gets its opposite), `ω = ω₂ − ω₁`.
    fn torque(eta: f64, a: f64, h: f64, n: V3, omega: V3) -> V3 {
        let (cr, ct) = coefficients(eta, a, h);
        v3(torque_from(cr, ct, r3(&n), r3(&omega)))
    }

    #[test]
    fn hand_values_and_cutoff() {
        // π (3/2 + 0.126·0.02) ln 50 = 18.465944858282; twisting π·0.02·ln 50.
        let (cr, ct) = coefficients(1.0, 1.0, 0.02);
        assert!((cr - 18.465_944_858_282).abs() < 1e-10, "{cr}");
        assert!((ct - std::f64::consts::PI * 0.02 * 50f64.ln()).abs() < 1e-14);
        assert_eq!(coefficients(1.0, 1.0, 1.0), (0.0, 0.0));
        let n = V3::new(0.0, 0.0, 1.0);
        let t = torque(1.0, 1.0, 0.02, n, V3::new(1.0, 0.0, 2.0));
        assert!((t - V3::new(cr, 0.0, 2.0 * ct)).norm() < 1e-12);
    }
}
