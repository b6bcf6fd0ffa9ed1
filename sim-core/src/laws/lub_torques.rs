//! Rolling and twisting lubrication couples, Eqs. 8–9 of Chèvremont et al.
//! (2019), applied only for `h < a` (as Yade's `Lubrication` law; beyond it
//! `ln(a/h) < 0`).
//!
//! With `a = (r₁+r₂)/2`, `h` the film gap, `ξ = h/a` and `ω = ω₂ − ω₁` (γ̇):
//! - rolling (Eq. 8): `T_r = π η a³ (c₀ + c₁ ξ) ln(a/h) ω_r`, `ω_r = ω − (ω·n) n`;
//! - twisting (Eq. 9): `T_t = π η a² h ln(a/h) (ω·n) n`.
//!
//! Both are couples (η γ̇ a³): `+T` on particle 1, `−T` on particle 2, so they
//! dissipate `−T·ω ≤ 0` and carry no net moment.
//!
//! # Which rolling coefficient ([`crate::RollingKind`], docs/model.md §3)
//! For two equal spheres the exact near-contact torques (Jeffrey & Onishi 1984,
//! the functions Y^C₁₁ and Y^C₁₂; Townsend 2018) are, per unit of 8πηa³,
//! `Y^C₁₁ = (1/5) ln(1/ξ) + (47/250) ξ ln(1/ξ) + O(1)` and
//! `Y^C₁₂ = (1/20) ln(1/ξ) + (31/500) ξ ln(1/ξ) + O(1)`. The relative rolling
//! mode (ω₁ = −ω₂, no slip at the gap, so the shear force of Eq. 7 is zero)
//! therefore feels `8πηa³ (Y^C₁₁ − Y^C₁₂) ω₁ = 8πηa³ (3/20 + (63/500) ξ) ln(1/ξ) ω₁`,
//! i.e. with `ω = ω₂ − ω₁ = −2ω₁`:
//! `c_r = π η a³ (3/5 + (63/125) ξ) ln(a/h)` ([`RollingKind::Exact`], the default).
//! With this value the pairwise law (Eq. 7 with its lever arms + Eq. 8) also
//! reproduces the singular parts of Y^C₁₁ (one sphere turning, 8/5) and of
//! Y^C₁₁ + Y^C₁₂ (both turning alike, 2): `laws::tests::two_sphere_rotation`.
//! - [`RollingKind::Eq8`] is Eq. 8 as printed, `(3/2 + (63/500) ξ)`: 2.5× the exact value.
//! - [`RollingKind::FlowEngine`] is Yade's FlowEngine `pumpTorque`,
//!   `(3/20 + (63/500) ξ)`: Jeffrey & Onishi's dimensionless bracket with its
//!   factor 8π/2 read as π, ¼ of the exact value. The printed 3/2 is this 3/20
//!   with a digit lost (the 63/500 that follows it is Jeffrey & Onishi's).
//! - [`RollingKind::Off`]: no rolling couple; with [`TwistingKind::Off`] as well,
//!   the model the paper's data behave like (docs/validation/README.md).
//!
//! Twisting has no singular part (X^C is finite at contact); Eq. 9 is the
//! `ξ ln(1/ξ)` correction and is kept as printed, or switched off.

use crate::params::{RollingKind, TwistingKind};
use crate::real::{dot, mul_add3, nmul_add3, scale, Real, R3};

/// The coefficients of the couples: `c_r = π η a³ (lead + lin ξ) ln(a/h)` and
/// `c_t = twist · π η a² h ln(a/h)`. Plain data in [`super::LawParams`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Couples {
    /// c₀ of the rolling couple (dimensionless).
    pub lead: f64,
    /// c₁ of the rolling couple, the coefficient of ξ = h/a (dimensionless).
    pub lin: f64,
    /// 1 with the twisting couple of Eq. 9, 0 without.
    pub twist: f64,
}

impl Couples {
    /// No rolling and no twisting couple.
    pub const OFF: Couples = Couples { lead: 0.0, lin: 0.0, twist: 0.0 };

    /// The coefficients of a reading of Eqs. 8–9.
    pub fn of(rolling: RollingKind, twisting: TwistingKind) -> Self {
        let (lead, lin) = match rolling {
            RollingKind::Exact => (0.6, 63.0 / 125.0),
            RollingKind::Eq8 => (1.5, 63.0 / 500.0),
            RollingKind::FlowEngine => (0.15, 63.0 / 500.0),
            RollingKind::Off => (0.0, 0.0),
        };
        let twist = match twisting {
            TwistingKind::Eq9 => 1.0,
            TwistingKind::Off => 0.0,
        };
        Couples { lead, lin, twist }
    }

    /// Whether any couple is applied.
    pub fn any(&self) -> bool {
        self.lead != 0.0 || self.lin != 0.0 || self.twist != 0.0
    }
}

/// `(c_r, c_t)`: rolling (Eq. 8) and twisting (Eq. 9) coefficients, units η a³,
/// or `(0, 0)` when `h ≥ a`.
#[inline]
pub(crate) fn coefficients(eta: f64, a: f64, h: f64, k: &Couples) -> (f64, f64) {
    if h >= a {
        return (0.0, 0.0);
    }
    coefficients_ln(eta, a, 1.0 / a, h, crate::fastmath::ln(a / h), k)
}

/// `(c_r, c_t)` for `h < a` from `inv_a = 1/a` and `log = ln(a/h)` (the caller
/// shares ln h with Eq. 7). `log` is floored at 0: computed as ln a − ln h it
/// may round to a tiny negative value just below h = a, where both torques
/// vanish. The one copy of Eqs. 8–9's coefficients.
#[inline(always)]
pub(crate) fn coefficients_ln<V: Real>(eta: f64, a: V, inv_a: V, h: V, log: V, k: &Couples) -> (V, V) {
    let log = log.max(V::splat(0.0));
    let pa2 = V::splat(std::f64::consts::PI * eta) * a * a;
    let rolling = pa2 * a * (V::splat(k.lin) * h).mul_add(inv_a, V::splat(k.lead)) * log;
    (rolling, V::splat(k.twist) * pa2 * h * log)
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

    const EQ8: Couples = Couples { lead: 1.5, lin: 0.126, twist: 1.0 };

    /// Torque on particle 1 (particle 2 gets its opposite), `ω = ω₂ − ω₁`.
    fn torque(eta: f64, a: f64, h: f64, n: V3, omega: V3) -> V3 {
        let (cr, ct) = coefficients(eta, a, h, &EQ8);
        v3(torque_from(cr, ct, r3(&n), r3(&omega)))
    }

    #[test]
    fn hand_values_and_cutoff() {
        // π (3/2 + 0.126·0.02) ln 50 = 18.465944858282; twisting π·0.02·ln 50.
        let (cr, ct) = coefficients(1.0, 1.0, 0.02, &EQ8);
        assert!((cr - 18.465_944_858_282).abs() < 1e-10, "{cr}");
        assert!((ct - std::f64::consts::PI * 0.02 * 50f64.ln()).abs() < 1e-14);
        assert_eq!(coefficients(1.0, 1.0, 1.0, &EQ8), (0.0, 0.0));
        let n = V3::new(0.0, 0.0, 1.0);
        let t = torque(1.0, 1.0, 0.02, n, V3::new(1.0, 0.0, 2.0));
        assert!((t - V3::new(cr, 0.0, 2.0 * ct)).norm() < 1e-12);
    }

    #[test]
    fn the_readings() {
        assert_eq!(Couples::of(RollingKind::Eq8, TwistingKind::Eq9), EQ8);
        // The exact value is 4× the FlowEngine's and 0.4× Eq. 8 as printed, at every gap.
        let ex = Couples::of(RollingKind::Exact, TwistingKind::Eq9);
        let fe = Couples::of(RollingKind::FlowEngine, TwistingKind::Off);
        for h in [1e-3, 0.02, 0.3] {
            let (e, te) = coefficients(1.0, 1.0, h, &ex);
            let (f, tf) = coefficients(1.0, 1.0, h, &fe);
            assert!((e / f - 4.0).abs() < 1e-12, "{e} {f}");
            assert!(te > 0.0 && tf == 0.0);
        }
        let off = Couples::of(RollingKind::Off, TwistingKind::Off);
        assert!(!off.any() && off == Couples::OFF);
        assert_eq!(coefficients(1.0, 1.0, 0.01, &off), (0.0, 0.0));
        assert!(Couples::of(RollingKind::Off, TwistingKind::Eq9).any());
    }
}
