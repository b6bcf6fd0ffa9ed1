//! Pair interaction laws: geometry → pair parameters → laws (house style §4).
//!
//! One file per law:
//! - [`normal`]: asperity contact + normal lubrication, coupled in the implicit
//!   series model of the physics memo §2 (Eqs. 2, 6), plus an explicit oracle;
//! - [`tangential_contact`]: incremental spring with Coulomb cap (Eqs. 4–5);
//! - [`lub_shear`]: shear lubrication dashpot (Eq. 7);
//! - [`lub_torques`]: rolling and twisting lubrication torques (Eqs. 8–9).
//!
//! [`interact`] composes them for one pair. All quantities are in internal
//! units (a = η = γ̇ = 1, see [`crate::params`]).
//!
//! # Conventions
//! - Particle 1 and particle 2, `n` the unit vector from 1 to 2, geometric gap
//!   `g = |x₂ − x₁| − r₁ − r₂` (negative when overlapping); `a = (r₁+r₂)/2`.
//! - Every force in [`PairForces`] is the force **on particle 1**; particle 2
//!   receives minus their sum. Repulsion pushes 1 along `−n`.
//! - Forces are the plain parallel sum `F = F_C,n + F_C,s + F_L,n + F_L,s`
//!   (Eq. 10, memo end of §2), so the virial split by part is exact.
//! - Tangential forces act at the mid-gap point `x₁ + (r₁ + g/2) n`: a
//!   tangential force `F` on 1 gives the torque `(r₁ + g/2) n × F` on 1 and
//!   `(r₂ + g/2) n × F` on 2. The paper's Eq. 11 prints `F × n`; the sign here
//!   is the physical one (a sphere dragged at its top towards +x spins so that
//!   its top moves towards +x) and makes the dissipation ≤ 0.
//! - `v_s` is the exact relative velocity of the two surfaces at that point,
//!   `(v₂ − v₁) − ((r₁ + g/2) ω₁ + (r₂ + g/2) ω₂) × n`, minus its normal part.
//!   With these lever arms, linear and angular momentum balance exactly and
//!   `v_s = 0` in any rigid-body motion of the pair.
//! - Rolling/twisting torques: `+T` on 1, `−T` on 2, with `ω = ω₂ − ω₁`.
//!
//! # Pair history and swapping
//! [`PairHistory`] is stored by the caller for the pair `(i, j)` with `i < j`
//! and particle 1 = `i`. If the roles were ever swapped, `fs_contact` and
//! `n_prev` must be negated; `u` and `udot` are symmetric.

pub mod batch;
pub mod fused;
pub mod lub_shear;
pub mod lub_torques;
pub mod normal;
pub mod tangential_contact;

use serde::{Deserialize, Serialize};

/// 3-vector of the laws.
pub type V3 = nalgebra::Vector3<f64>;

/// Geometry of a pair at the current positions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairGeom {
    /// Unit vector from 1 to 2.
    pub n: V3,
    /// Geometric surface gap g = |x₂ − x₁| − r₁ − r₂ (a), negative when overlapping.
    pub gap: f64,
    /// Radius of particle 1 (a).
    pub r1: f64,
    /// Radius of particle 2 (a).
    pub r2: f64,
}

/// The unit normal n = d (1/|d|) of a separation d with |d| = `dist`: one
/// division and three products (since model version 4; three divisions
/// before), the same expression in the scalar and the batched laws.
#[inline(always)]
pub fn unit_normal(d: V3, dist: f64) -> V3 {
    d * (1.0 / dist)
}

/// Kinematics of a pair: translational and angular velocities. `v2 − v1` is
/// the relative velocity of 2 with respect to 1, periodic image shift included.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairKin {
    /// Velocity of 1 (a γ̇).
    pub v1: V3,
    /// Velocity of 2 (a γ̇).
    pub v2: V3,
    /// Angular velocity of 1 (γ̇).
    pub w1: V3,
    /// Angular velocity of 2 (γ̇).
    pub w2: V3,
}

/// Normal time integration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum NormalScheme {
    /// θ-method on the film ODE (memo §2, Yade resolution 0): the production scheme.
    Implicit,
    /// Forward Euler on the same ODE: test oracle only (tiny time steps, see
    /// [`DtLimits::explicit_normal`]).
    Explicit,
}

/// Material and law parameters, built once per simulation (internal units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawParams {
    /// Fluid viscosity η (1 in internal units).
    pub eta: f64,
    /// Elastic modulus E (η γ̇); per pair k_n = E · 2r₁r₂/(r₁+r₂) (memo §1).
    pub e_modulus: f64,
    /// k_s/k_n (Yade's "poisson", memo §1).
    pub ks_over_kn: f64,
    /// k_ε/k_n, the asperity spring (Yade's `keps`, memo §2).
    pub keps: f64,
    /// Absolute roughness height ε = ϵ·a (a): asperity contact when the film gap u < ε.
    pub eps: f64,
    /// Contact friction coefficient μ_m (Eq. 5).
    pub mu_m: f64,
    /// θ of the implicit normal scheme, in [0.5, 1].
    pub theta: f64,
    /// Normal integration scheme.
    pub normal: NormalScheme,
    /// Whether the rolling and twisting lubrication torques (Eqs. 8–9) are
    /// applied. The torques of the tangential forces (lever arms) always are.
    pub torques: bool,
}

impl LawParams {
    /// Law parameters of a simulation: η = 1, E = k_n/a = [`crate::Params::stiffness`],
    /// ε = ϵ·a with a = 1, the implicit scheme and all torques.
    pub fn from_params(p: &crate::Params) -> Self {
        LawParams {
            eta: 1.0,
            e_modulus: p.stiffness(),
            ks_over_kn: p.ks_over_kn,
            keps: p.keps,
            eps: p.roughness,
            mu_m: p.mu_m,
            theta: p.theta,
            normal: NormalScheme::Implicit,
            torques: true,
        }
    }
}

/// Per-pair history, plain data. `repr(C)`: the first eight f64 (u, u̇,
/// the spring, the previous normal) are contiguous, so that the pair stage
/// writes them back with one 64-byte store per pair (`crate::scatter`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[repr(C)]
pub struct PairHistory {
    /// Film gap u of the implicit normal law (a), > 0 once initialised.
    pub u: f64,
    /// du/dt at the last step (a γ̇), used by θ < 1.
    pub udot: f64,
    /// Tangential contact force on 1 (η γ̇ a²), ⊥ `n_prev`; zero out of contact.
    pub fs_contact: V3,
    /// Normal at the last step, to rotate `fs_contact` with the pair.
    pub n_prev: V3,
    /// False for a fresh pair: the next call sets u = max(g, 1e-9·a), then
    /// takes one backward-Euler step (memo §2).
    pub initialised: bool,
}

impl PairHistory {
    /// History of a fresh pair.
    pub fn new() -> Self {
        PairHistory { u: 0.0, udot: 0.0, fs_contact: V3::zeros(), n_prev: V3::zeros(), initialised: false }
    }

    /// The history of the same pair with 1 and 2 exchanged: the force on 1 and
    /// the normal from 1 to 2 change sign; the film gap is symmetric.
    pub fn swap(&mut self) {
        self.fs_contact = -self.fs_contact;
        self.n_prev = -self.n_prev;
    }
}

impl Default for PairHistory {
    fn default() -> Self {
        Self::new()
    }
}

/// Forces on particle 1 by part (particle 2 gets minus their sum), and the
/// torques on each body (η γ̇ a² and η γ̇ a³).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairForces {
    /// Normal asperity-contact force, `−F_C n`.
    pub f_cn: V3,
    /// Tangential contact force (Coulomb-capped).
    pub f_ct: V3,
    /// Normal lubrication force, `−F_L n`.
    pub f_ln: V3,
    /// Shear lubrication force `c_t v_s`.
    pub f_ls: V3,
    /// Torque on 1 about its centre.
    pub t1: V3,
    /// Torque on 2 about its centre.
    pub t2: V3,
    /// Total force on 1, `(F_C,s + F_L,s) − F n` with F the total normal
    /// force (the sum of the parts to rounding; since model version 6 the one
    /// the bodies receive, so that the force needs no sum of four vectors).
    pub tot: V3,
    /// Asperity contact at the end of the step (u < ε).
    pub in_contact: bool,
}

impl PairForces {
    /// Total force on particle 1 ([`PairForces::tot`]).
    #[inline]
    pub fn total(&self) -> V3 {
        self.tot
    }
}

/// Constants of one pair that depend on the radii only (never on the law
/// parameters or the step), so the pair store can cache them
/// ([`crate::state::Pair::shape`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairShape {
    /// Mean radius a = (r₁+r₂)/2 (a); 0 marks an unfilled cache entry.
    pub a: f64,
    /// 1/a (1/a).
    pub inv_a: f64,
    /// ln a, so that ln(a/h) = ln a − ln h shares ln h with Eq. 7.
    pub ln_a: f64,
    /// 2r₁r₂/(r₁+r₂) (a): k_n = E times this (memo §1).
    pub two_r_red: f64,
}

impl PairShape {
    /// The unfilled cache entry (a = 0).
    pub const UNSET: PairShape = PairShape { a: 0.0, inv_a: 0.0, ln_a: 0.0, two_r_red: 0.0 };

    /// Constants of the pair of radii `r1`, `r2`.
    #[inline]
    pub fn new(r1: f64, r2: f64) -> Self {
        let a = 0.5 * (r1 + r2);
        PairShape { a, inv_a: 1.0 / a, ln_a: crate::fastmath::ln(a), two_r_red: 2.0 * r1 * r2 / (r1 + r2) }
    }

    /// True when filled.
    #[inline(always)]
    pub fn is_set(&self) -> bool {
        self.a != 0.0
    }
}

impl Default for PairShape {
    fn default() -> Self {
        Self::UNSET
    }
}

/// Loop invariants of one step (law parameters and dt only), computed once
/// per step instead of once per pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepConsts {
    /// Time step (1/γ̇).
    pub dt: f64,
    /// 1/dt.
    pub inv_dt: f64,
    /// 1/θ of the implicit scheme.
    pub inv_theta: f64,
    /// (3/2)π η: the film dashpot constant is ν = this · a² (Eq. 6).
    pub nu_per_a2: f64,
    /// (π/2) η, the prefactor of Eq. 7.
    pub shear_pref: f64,
    /// Floor of the tangential lubrication gap, [`TANGENTIAL_GAP_FLOOR`] · ε (a).
    pub h_floor: f64,
}

impl StepConsts {
    /// Invariants of a step of length `dt` with the laws `p`.
    #[inline]
    pub fn new(p: &LawParams, dt: f64) -> Self {
        StepConsts {
            dt,
            inv_dt: 1.0 / dt,
            inv_theta: 1.0 / p.theta,
            nu_per_a2: 1.5 * std::f64::consts::PI * p.eta,
            shear_pref: 0.5 * std::f64::consts::PI * p.eta,
            h_floor: TANGENTIAL_GAP_FLOOR * p.eps,
        }
    }
}

/// Interaction of one pair over one step of length `dt`: updates `hist` and
/// returns the forces on 1 and the torques. A pure function of its arguments
/// and `hist` (safe to call from several threads on disjoint pairs).
#[inline]
pub fn interact(geom: &PairGeom, kin: &PairKin, hist: &mut PairHistory, p: &LawParams, dt: f64) -> PairForces {
    interact_with(geom, kin, hist, p, &StepConsts::new(p, dt), &PairShape::new(geom.r1, geom.r2))
}

/// [`interact`] with the step invariants `s` and the pair constants `shape`
/// (of `geom.r1`, `geom.r2`) precomputed: the hot-loop entry point.
#[inline(always)]
pub fn interact_with(
    geom: &PairGeom,
    kin: &PairKin,
    hist: &mut PairHistory,
    p: &LawParams,
    s: &StepConsts,
    shape: &PairShape,
) -> PairForces {
    let n = geom.n;
    let g = geom.gap;
    let (r1, r2) = (geom.r1, geom.r2);
    let dt = s.dt;

    // Pair parameters.
    let a = shape.a;
    let kn = p.e_modulus * shape.two_r_red;
    let film = normal::FilmLaw { k: kn, k_eps: p.keps * kn, eps: p.eps, nu: s.nu_per_a2 * a * a };

    // Normal: film gap, then the split of the normal force.
    let (mut theta, mut inv_theta) = (p.theta, s.inv_theta);
    if !hist.initialised {
        hist.u = g.max(normal::FILM_FLOOR_REL * a);
        hist.udot = 0.0;
        hist.fs_contact = V3::zeros();
        hist.n_prev = n;
        hist.initialised = true;
        theta = 1.0;
        inv_theta = 1.0;
    }
    let step = match p.normal {
        NormalScheme::Implicit => film.step_implicit_inv(hist.u, hist.udot, g, theta, inv_theta, s.inv_dt),
        NormalScheme::Explicit => film.step_explicit(hist.u, g, dt),
    };
    hist.u = step.u;
    hist.udot = step.udot;
    let h = step.u;
    let (f_tot, f_c) = film.forces(h, g);
    let in_contact = h < p.eps;

    // Relative surface velocity at the mid-gap point.
    let l1 = 0.5f64.mul_add(g, r1);
    let l2 = 0.5f64.mul_add(g, r2);
    let dv = (kin.v2 - kin.v1) - fused::cross(&fused::mul_add(&kin.w2, l2, &(kin.w1 * l1)), &n);
    let v_s = fused::nmul_add(&n, fused::dot(&n, &dv), &dv);

    // Tangential contact.
    let f_ct = if in_contact {
        let twist = 0.5 * dt * fused::dot(&n, &(kin.w1 + kin.w2));
        let rotated = tangential_contact::rotate(hist.fs_contact, hist.n_prev, n, twist);
        tangential_contact::increment(rotated, p.ks_over_kn * kn, v_s, dt, p.mu_m * f_c)
    } else {
        V3::zeros()
    };
    hist.fs_contact = f_ct;
    hist.n_prev = n;

    // Shear lubrication.
    // Tangential dashpots see the film gap floored at TANGENTIAL_GAP_FLOOR·ε:
    // under loads above k_ε ε the film collapses towards 0 and ln(1/h) would
    // make these explicit dashpots unstable (see `dt_limits`).
    // Eqs. 7–9 share ln h: ln((2a+h)/h) = ln(2a+h) − ln h, ln(a/h) = ln a − ln h.
    let h_t = h.max(s.h_floor);
    let ln_h = crate::fastmath::ln(h_t);
    let f_ls = v_s * lub_shear::coefficient_ln(s.shear_pref, a, h_t, ln_h);

    // Torques: lever arms of the tangential forces, then the couples.
    let f_s = f_ct + f_ls;
    let nxf = fused::cross(&n, &f_s);
    let (t1, t2) = if p.torques && h_t < a {
        let (cr, ct) = lub_torques::coefficients_ln(p.eta, a, shape.inv_a, h_t, shape.ln_a - ln_h);
        let tr = lub_torques::torque_from(cr, ct, n, kin.w2 - kin.w1);
        (fused::mul_add(&nxf, l1, &tr), fused::mul_sub(&nxf, l2, &tr))
    } else {
        (nxf * l1, nxf * l2)
    };

    PairForces {
        f_cn: n * (-f_c),
        f_ct,
        f_ln: n * (f_c - f_tot),
        f_ls,
        t1,
        t2,
        tot: fused::nmul_add(&n, f_tot, &f_s),
        in_contact,
    }
}

/// Floor of the gap seen by the shear-lubrication force and the rolling and
/// twisting torques, relative to ε. The film of the normal law may collapse
/// towards zero when a pair carries more than k_ε ε (memo §2); Eqs. 7–9 then
/// grow like ln(1/h) and would break the explicit stability bound. With the
/// paper's rigid contacts h stays near ε, so the floor changes nothing there.
pub const TANGENTIAL_GAP_FLOOR: f64 = 0.1;

/// Stable time-step bounds for one particle, without the safety factor C
/// (memo §3). Internal units (1/γ̇).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DtLimits {
    /// `√(m / (z (k_n + k_s)))`: translational elastic bound, with k_n = E a the
    /// surface spring (the stiffest the particle can feel).
    pub elastic: f64,
    /// `√(I / (z k_s a²))`: rotational elastic bound.
    pub rotational_elastic: f64,
    /// `1 / (z c_t(ε) (1/m + a²/I))`: explicit shear-lubrication dashpot, whose
    /// surface velocity couples translation and rotation (Eq. 7 at h = ε; the
    /// alternating-neighbour mode, as the memo's m/Σc for the normal dashpot).
    pub shear_damping: f64,
    /// `I / (z c_r(ε))`: explicit rolling torque (Eq. 8 at h = ε), infinite when
    /// the torques are off. Alternating-neighbour mode: half the memo's 2I/Σc_r.
    pub rolling_damping: f64,
    /// Explicit oracle only: `min(m ε/(z ν), 2ν/(k_n max(a, (1+keps) ε)))`: the
    /// memo's mass–dashpot bound (ν/ε the stiffest dashpot) and the forward-Euler
    /// bound of the film relaxation for film gaps up to a (the default cutoff).
    pub explicit_normal: Option<f64>,
}

impl DtLimits {
    /// The binding (smallest) bound.
    pub fn min(&self) -> f64 {
        let m = self.elastic.min(self.rotational_elastic).min(self.shear_damping).min(self.rolling_damping);
        self.explicit_normal.map_or(m, |e| m.min(e))
    }
}

/// Stable time-step bounds for a particle of mass `m`, moment of inertia `i`
/// and radius `a` with `z` neighbours of the same radius (memo §3).
pub fn dt_limits(p: &LawParams, m: f64, i: f64, a: f64, z: f64) -> DtLimits {
    let kn = p.e_modulus * a;
    let ks = p.ks_over_kn * kn;
    let nu = 1.5 * std::f64::consts::PI * p.eta * a * a;
    let h_min = TANGENTIAL_GAP_FLOOR * p.eps;
    let ct = lub_shear::coefficient(p.eta, a, h_min);
    let (cr, _) = lub_torques::coefficients(p.eta, a, h_min);
    let rolling_damping = if p.torques && cr > 0.0 { i / (z * cr) } else { f64::INFINITY };
    let explicit_normal = match p.normal {
        NormalScheme::Implicit => None,
        NormalScheme::Explicit => {
            let inertial = m * p.eps / (z * nu);
            let relax = 2.0 * nu / (kn * a.max((1.0 + p.keps) * p.eps));
            Some(inertial.min(relax))
        }
    };
    DtLimits {
        elastic: (m / (z * (kn + ks))).sqrt(),
        rotational_elastic: (i / (z * ks * a * a)).sqrt(),
        shear_damping: 1.0 / (z * ct * (1.0 / m + a * a / i)),
        rolling_damping,
        explicit_normal,
    }
}

#[cfg(test)]
mod tests;
