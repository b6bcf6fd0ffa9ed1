//! The time step (docs/model.md §6): fixed from the smallest sphere with
//! [`Z_FIXED`] contacts, or from the stiffness and dashpots of every body's
//! current pairs (the default), as Yade's `GlobalStiffnessTimeStepper` does.
//!
//! # The stiffness rule
//! Per mobile body b (mass m, moment of inertia I, radius r), summed over its
//! listed pairs p with an initialised film (internal units, a = η = γ̇ = 1):
//!
//! - translation: K_b = Σ_p (k_n,p w_p + k_s,p [u_p < ε]), with
//!   k_n,p = E · 2r₁r₂/(r₁+r₂) and k_s,p = (k_s/k_n) k_n,p;
//! - rotation: R_b = Σ_p k_s,p r² [u_p < ε];
//! - shear dashpot (Eq. 7, explicit): C_b = Σ_p c_t(max(u_p, h_floor));
//! - rolling dashpot (Eq. 8, explicit): Q_b = Σ_p c_r(max(u_p, h_floor)).
//!
//! w_p is the stiffness of the implicit film law (§5) over one step, relative
//! to the surface spring: linearising the θ-step of ν/u du/dt = k_eff (U − u)
//! about u gives δF = −k_n (k_ε + c)/(k_n + k_ε + c) δu_n with c = ν/(θ u dt),
//! ν = (3/2)π η a², k_ε = keps k_n in asperity contact (u < ε) and 0 outside;
//! so w = (k_ε + c)/(k_n + k_ε + c) ≤ 1: a film much thinner than ν/(k_n dt)
//! is rigid over a step and passes the whole spring k_n, a thick one passes
//! only its dashpot (c ≪ k_n). w uses the current dt, so the rule is a fixed
//! point reached over a few updates; it never counts more than k_n per pair.
//!
//! The body's bound is min(√(m/K_b), √(I/R_b), 1/(C_b (1/m + r²/I)), I/Q_b),
//! the per-body form of [`crate::laws::dt_limits`] with the sums in place of
//! z × one pair; dt = C × min(min_b bound, cap) with C = `dt_safety`. The cap
//! is the bound of the smallest sphere with one contact
//! (`dt_limits(.., z = 1)`): a dilute body with no pair may gain one before
//! the next update, and the step must hold it (its displacement per step,
//! ≈ 1e-4 a at γ̇ = 1, also stays far below the film scale ε = 0.02 a).
//!
//! The sums are over pairs in list order (deterministic for any thread count
//! and instruction set: the film gaps are the same bits on every path) and
//! read the state only, so a checkpoint that stores dt and the step count
//! restores the same sequence of steps.

use crate::laws::{self, LawParams};
use crate::pairs::PairStore;
use crate::state::Particles;

/// Coordination number of the fixed rule's elastic bound (z ≈ 6 contacts in a
/// dense packing, 8 leaves room for denser transients).
pub const Z_FIXED: f64 = 8.0;

/// The stiffness rule recomputes dt every this many steps. The bound changes
/// with the film gaps; between updates a gap moves by ≲ UPDATE_EVERY · dt · γ̇a
/// ≈ 50 × 5e-5 = 2.5e-3 a, which changes a pair's weight w by a few per cent
/// (dw/du ≈ −k_n dt/ν ≈ −10 per a at E/(ηγ̇) = 1e6), well inside the safety
/// factor, and the pass over the pairs costs ≈ 1 % of a step when spread over
/// 50 steps (docs/benchmarks.md).
pub const UPDATE_EVERY: u64 = 50;

/// Mass, moment of inertia and radius of the smallest mobile sphere.
fn smallest(parts: &Particles, n_mobile: usize) -> (f64, f64, f64) {
    let (mut m, mut i, mut r) = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    for k in 0..n_mobile {
        m = m.min(1.0 / parts.inv_mass[k]);
        i = i.min(1.0 / parts.inv_inertia[k]);
        r = r.min(parts.radius[k]);
    }
    (m, i, r)
}

/// The fixed rule: dt = `safety` × the bound of the smallest sphere with [`Z_FIXED`] contacts.
pub fn fixed(law: &LawParams, parts: &Particles, n_mobile: usize, safety: f64) -> f64 {
    let (m, i, r) = smallest(parts, n_mobile);
    safety * laws::dt_limits(law, m, i, r, Z_FIXED).min()
}

/// The stiffness rule's cap: the bound of the smallest sphere with one contact (no safety factor).
pub fn cap(law: &LawParams, parts: &Particles, n_mobile: usize) -> f64 {
    let (m, i, r) = smallest(parts, n_mobile);
    laws::dt_limits(law, m, i, r, 1.0).min()
}

/// c_t(h) of Eq. 7 and c_r(h) of Eq. 8 (0 for h ≥ a or without the rolling
/// couple), from the laws' own coefficient functions, for a bound, not a
/// force. Units η a and η a³.
fn damping(eta: f64, a: f64, h: f64, couples: &laws::Couples) -> (f64, f64) {
    (laws::lub_shear::coefficient(eta, a, h), laws::lub_torques::coefficients(eta, a, h, couples).0)
}

/// Scratch of the per-body sums (not part of the state).
#[derive(Clone, Debug, Default)]
pub struct Sums {
    k: Vec<f64>,
    rot: Vec<f64>,
    ct: Vec<f64>,
    cr: Vec<f64>,
}

/// The stiffness rule: `safety` × min(smallest per-body bound, `cap`), the
/// film weights taken at the current step `dt` (see the module doc).
#[allow(clippy::too_many_arguments)]
pub fn stiffness(
    law: &LawParams,
    parts: &Particles,
    n_mobile: usize,
    pairs: &PairStore,
    dt: f64,
    cap: f64,
    safety: f64,
    sums: &mut Sums,
) -> f64 {
    for v in [&mut sums.k, &mut sums.rot, &mut sums.ct, &mut sums.cr] {
        v.clear();
        v.resize(n_mobile, 0.0);
    }
    // The laws' own constants of the step (ν = (3/2)π η a², Eq. 6; the floor of Eqs. 7–9).
    let sc = laws::StepConsts::new(law, dt);
    let (h_floor, nu_per_a2) = (sc.h_floor, sc.nu_per_a2);
    let inv_theta_dt = 1.0 / (law.theta * dt);
    pairs.for_each_film(|i, j, u, initialised| {
        if !initialised {
            // Beyond the cutoff (no force) or listed since the last pair stage.
            return;
        }
        let (i, j) = (i as usize, j as usize);
        let (r1, r2) = (parts.radius[i], parts.radius[j]);
        let a = 0.5 * (r1 + r2);
        // k_n = E · 2r₁r₂/(r₁+r₂) in this association (the pair law's
        // E · PairShape::two_r_red rounds differently and would change dt's bits).
        let kn = law.e_modulus * 2.0 * r1 * r2 / (r1 + r2);
        let contact = !(u >= law.eps);
        let (k_eps, ks) = if contact { (law.keps * kn, law.ks_over_kn * kn) } else { (0.0, 0.0) };
        // w = (k_ε + c)/(k_n + k_ε + c) written so that it cannot overflow: under
        // load the film gap falls to ~1e-300 a, where c = ν/(θ u dt) overflows
        // (c = ∞ gives w = 1, the whole spring; so does a film gap that is not > 0).
        let w = if u > 0.0 { 1.0 / (1.0 + kn / (k_eps + nu_per_a2 * a * a * inv_theta_dt / u)) } else { 1.0 };
        let k = kn * w + ks;
        let (ct, cr) = damping(law.eta, a, u.max(h_floor), &law.couples);
        for (b, r) in [(i, r1), (j, r2)] {
            if b < n_mobile {
                sums.k[b] += k;
                sums.rot[b] += ks * r * r;
                sums.ct[b] += ct;
                sums.cr[b] += cr;
            }
        }
    });
    let mut bound = cap;
    for b in 0..n_mobile {
        let (m, i, r) = (1.0 / parts.inv_mass[b], 1.0 / parts.inv_inertia[b], parts.radius[b]);
        // A zero sum gives an infinite bound (x / 0 = ∞ for x > 0).
        let elastic = (m / sums.k[b]).sqrt();
        let rotational = (i / sums.rot[b]).sqrt();
        let shear = 1.0 / (sums.ct[b] * (1.0 / m + r * r / i));
        let rolling = i / sums.cr[b];
        bound = bound.min(elastic).min(rotational).min(shear).min(rolling);
    }
    safety * bound
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::laws::{lub_shear, lub_torques, PairHistory};
    use crate::state::V3;

    /// Two equal spheres of radius 1 (mass m, inertia 0.4 m).
    fn two(st: f64) -> Particles {
        let mut p = Particles::default();
        for x in [0.0, 2.0] {
            p.push(V3::new(x, 0.0, 0.0), 1.0, st, crate::state::Kind::Mobile);
        }
        p
    }

    /// The laws at the defaults (E = 1e6, St = 1e-2) and imposed `iv`, two spheres, their mass.
    fn setup(iv: f64) -> (LawParams, Particles, f64) {
        let params = crate::Params { iv: Some(iv), ..crate::Params::default() };
        let parts = two(params.stokes);
        let m = 1.0 / parts.inv_mass[0];
        (LawParams::from_params(&params), parts, m)
    }

    fn store(u: f64) -> PairStore {
        let mut s = PairStore::default();
        s.rebuild(&[(0, 1)]);
        let h = &mut s.records()[0].hist;
        *h = PairHistory { u, initialised: true, ..PairHistory::new() };
        s
    }

    /// One pair in asperity contact with a thin film: the film is rigid over a
    /// step (c ≫ k_n), so K = k_n (k_ε + c)/(k_n + k_ε + c) + k_s → k_n + k_s,
    /// and the elastic bound √(m/(k_n + k_s)) is `dt_limits` at z = 1 for the
    /// same sphere, which binds at the defaults (E = 1e6, St = 1e-2).
    #[test]
    fn one_contact_is_the_single_contact_bound() {
        let (law, parts, m) = setup(1e-2);
        let one = laws::dt_limits(&law, m, 0.4 * m, 1.0, 1.0);
        let mut sums = Sums::default();
        let u = 1e-6; // c = ν/(u dt) ≈ 1e11 ≫ k_n = 1e6
        let dt = stiffness(&law, &parts, 2, &store(u), 1e-4, f64::INFINITY, 1.0, &mut sums);
        let kn = law.e_modulus;
        let c = 1.5 * std::f64::consts::PI / (u * 1e-4);
        let k = kn * (kn + c) / (2.0 * kn + c) + 0.3 * kn;
        assert!((dt / (m / k).sqrt() - 1.0).abs() < 1e-12, "{dt} vs {}", (m / k).sqrt());
        assert!((dt / one.elastic - 1.0).abs() < 1e-4, "{dt} vs {one:?}");
        // The safety factor scales it; the cap bounds it.
        let d2 = stiffness(&law, &parts, 2, &store(u), 1e-4, f64::INFINITY, 0.5, &mut sums);
        assert_eq!(d2, 0.5 * dt);
        assert_eq!(stiffness(&law, &parts, 2, &store(u), 1e-4, 0.5 * dt, 1.0, &mut sums), 0.5 * dt);
    }

    /// A thick film (u = 0.5 a, no contact) passes only its dashpot over a
    /// step: w = c/(k_n + c) with c = ν/(u dt), so the elastic bound is far
    /// above the contact's and the shear dashpot c_t(0.5) may bind instead.
    #[test]
    fn a_thick_film_is_soft_over_a_step() {
        let (law, parts, m) = setup(1e-2);
        let (u, dt) = (0.5, 5e-5);
        let c = 1.5 * std::f64::consts::PI / (u * dt);
        let k = law.e_modulus * c / (law.e_modulus + c);
        let ct = lub_shear::coefficient(1.0, 1.0, u);
        let (cr, _) = lub_torques::coefficients(1.0, 1.0, u, &law.couples);
        let i = 0.4 * m;
        let want = (m / k).sqrt().min(1.0 / (ct * (1.0 / m + 1.0 / i))).min(i / cr);
        let got = stiffness(&law, &parts, 2, &store(u), dt, f64::INFINITY, 1.0, &mut Sums::default());
        assert!((got / want - 1.0).abs() < 1e-9, "{got} vs {want}");
        assert!(got > 2.0 * laws::dt_limits(&law, m, i, 1.0, 1.0).elastic);
    }

    /// The rolling dashpot of the bound is the reading's own c_r. A film of
    /// 0.03a (no contact) over a long step is soft, so a dashpot binds: with
    /// Eq. 8 as printed (≈ 2.5× the exact couple) the rolling one, I/c_r; with the
    /// exact, the FlowEngine or no couple, the shear one, 1/(c_t (1/m + a²/I)).
    #[test]
    fn the_bound_follows_the_rolling_reading() {
        use crate::{RollingKind, TwistingKind};
        let (mut law, parts, m) = setup(1e-2);
        let (u, dt, i) = (0.03, 1.0, 0.4 * m);
        let mut got = Vec::new();
        for r in [RollingKind::Eq8, RollingKind::Exact, RollingKind::FlowEngine, RollingKind::Off] {
            law.couples = laws::Couples::of(r, TwistingKind::Eq9);
            let (ct, cr) = damping(1.0, 1.0, u, &law.couples);
            assert_eq!(ct, lub_shear::coefficient(1.0, 1.0, u));
            assert_eq!(cr, lub_torques::coefficients(1.0, 1.0, u, &law.couples).0);
            got.push((stiffness(&law, &parts, 2, &store(u), dt, f64::INFINITY, 1.0, &mut Sums::default()), cr));
        }
        let (eq8, exact, off) = (got[0], got[1], got[3]);
        let ratio = (1.5 + 0.126 * u) / (0.6 + 0.504 * u);
        assert!((eq8.1 / exact.1 / ratio - 1.0).abs() < 1e-12 && off.1 == 0.0, "{got:?}");
        assert!((eq8.0 * eq8.1 / i - 1.0).abs() < 1e-12, "Eq. 8's rolling dashpot binds: {got:?}");
        let shear = 1.0 / (lub_shear::coefficient(1.0, 1.0, u) * (1.0 / m + 1.0 / i));
        for (b, _) in &got[1..] {
            assert!((b / shear - 1.0).abs() < 1e-12, "the shear dashpot binds: {got:?}");
        }
        assert!(exact.0 > 1.1 * eq8.0, "{got:?}");
    }

    /// A collapsed film (u ≈ 1e-307 a: c = ν/(u dt) overflows) and a film gap
    /// that is not positive count the whole spring, k_n + k_s: the bound is
    /// the single-contact one, never 0 or NaN (regression: a 400-sphere run at
    /// I_v = 1e-3 got dt = 0 and a non-finite force from the overflow).
    #[test]
    fn a_collapsed_film_is_the_whole_spring() {
        let (law, parts, m) = setup(1e-3);
        let want = (m / (1.3 * law.e_modulus)).sqrt();
        for u in [3.7e-307, 5e-324, 0.0, -1e-3, f64::NAN] {
            let dt = stiffness(&law, &parts, 2, &store(u), 4.7e-5, f64::INFINITY, 1.0, &mut Sums::default());
            assert!((dt / want - 1.0).abs() < 1e-12, "u = {u}: {dt} vs {want}");
        }
    }

    /// No initialised pair: the cap.
    #[test]
    fn no_pairs_gives_the_cap() {
        let (law, parts, _) = setup(1e-2);
        let mut s = store(0.01);
        s.records()[0].hist.initialised = false;
        assert_eq!(stiffness(&law, &parts, 2, &s, 1e-4, 3e-4, 0.5, &mut Sums::default()), 1.5e-4);
        assert_eq!(
            cap(&law, &parts, 2),
            laws::dt_limits(&law, 1.0 / parts.inv_mass[0], 0.4 / parts.inv_mass[0], 1.0, 1.0).min()
        );
    }
}
