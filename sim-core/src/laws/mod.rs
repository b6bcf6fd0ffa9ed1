//! Pair interaction laws: geometry → pair parameters → laws (the house style: one file per law).
//!
//! One file per law:
//! - [`normal`]: asperity contact + normal lubrication, coupled in the implicit
//!   series model of docs/model.md §5 (Eqs. 2, 6), plus an explicit oracle;
//! - [`tangential_contact`]: incremental spring with Coulomb cap (Eqs. 4–5);
//! - [`lub_shear`]: shear lubrication dashpot (Eq. 7);
//! - [`lub_torques`]: rolling and twisting lubrication torques (Eqs. 8–9).
//!
//! [`pair_law`] composes them: geometry → pair parameters → laws. Every law
//! is written once, generic over the number type ([`crate::real::Real`]):
//! [`interact`] runs them on one pair in plain `f64` (the reference), the
//! pair stage (`crate::pairs`) on four or eight pairs at a time in SIMD
//! lanes, with the same bits. All quantities are in internal units
//! (a = η = γ̇ = 1, see [`crate::params`]).
//!
//! # Conventions
//! - Particle 1 and particle 2, `n` the unit vector from 1 to 2, geometric gap
//!   `g = |x₂ − x₁| − r₁ − r₂` (negative when overlapping); `a = (r₁+r₂)/2`.
//! - Every force in [`PairForces`] is the force **on particle 1**; particle 2
//!   receives minus their sum. Repulsion pushes 1 along `−n`.
//! - Forces are the plain parallel sum `F = F_C,n + F_C,s + F_L,n + F_L,s`
//!   (Eq. 10, docs/model.md §5), so the virial split by part is exact.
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

pub(crate) mod lub_shear;
pub mod lub_torques;
pub use lub_torques::Couples;
pub(crate) mod normal;
pub(crate) mod tangential_contact;

use crate::real::{add, cross, dot, mul_add3, mul_sub3, nmul_add3, r3, scale, sel3, sub, v3, zero3, Real, R3};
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
/// before).
#[inline(always)]
pub fn unit_normal(d: V3, dist: f64) -> V3 {
    v3(unit_normal_of(r3(&d), dist))
}

/// [`unit_normal`] on any [`Real`] (the pair stage's lanes).
#[inline(always)]
pub(crate) fn unit_normal_of<V: Real>(d: R3<V>, dist: V) -> R3<V> {
    scale(d, V::splat(1.0) / dist)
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
    /// θ-method on the film ODE (docs/model.md §5, Yade resolution 0): the production scheme.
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
    /// Elastic modulus E (η γ̇); per pair k_n = E · 2r₁r₂/(r₁+r₂) (docs/model.md §2).
    pub e_modulus: f64,
    /// k_s/k_n (Yade's "poisson", docs/model.md §2).
    pub ks_over_kn: f64,
    /// k_ε/k_n, the asperity spring (Yade's `keps`, docs/model.md §5).
    pub keps: f64,
    /// Absolute roughness height ε = ϵ·a (a): asperity contact when the film gap u < ε.
    pub eps: f64,
    /// Contact friction coefficient μ_m (Eq. 5).
    pub mu_m: f64,
    /// θ of the implicit normal scheme, in [0.5, 1].
    pub theta: f64,
    /// Normal integration scheme.
    pub normal: NormalScheme,
    /// The rolling and twisting lubrication couples (Eqs. 8–9, the `rolling`
    /// and `twisting` parameters). The torques of the tangential forces (lever
    /// arms) always apply.
    pub couples: Couples,
    /// Whether Eq. 7 acts on a sticking contact (the `stick_lubrication` parameter).
    pub stick_lubrication: bool,
}

impl LawParams {
    /// Law parameters of a simulation: η = 1, E = k_n/a = [`crate::Params::stiffness`],
    /// ε = ϵ·a with a = 1, the implicit scheme and the couples of `rolling` and `twisting`.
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
            couples: Couples::of(
                p.rolling.unwrap_or(crate::RollingKind::Exact),
                p.twisting.unwrap_or(crate::TwistingKind::Eq9),
            ),
            stick_lubrication: p.stick_lubrication != Some(crate::StickLubrication::Off),
        }
    }
}

/// Per-pair history, plain data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
    /// takes one backward-Euler step (docs/model.md §5).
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
/// ([`crate::pairs::Pair::shape`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairShape {
    /// Mean radius a = (r₁+r₂)/2 (a); 0 marks an unfilled cache entry.
    pub a: f64,
    /// 1/a (1/a).
    pub inv_a: f64,
    /// ln a, so that ln(a/h) = ln a − ln h shares ln h with Eq. 7.
    pub ln_a: f64,
    /// 2r₁r₂/(r₁+r₂) (a): k_n = E times this (docs/model.md §2).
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
/// (of `geom.r1`, `geom.r2`) precomputed: [`pair_law`] on one pair in `f64`.
#[inline]
pub fn interact_with(
    geom: &PairGeom,
    kin: &PairKin,
    hist: &mut PairHistory,
    p: &LawParams,
    s: &StepConsts,
    shape: &PairShape,
) -> PairForces {
    let n = r3(&geom.n);
    let x = LawIn {
        n,
        gap: geom.gap,
        r1: geom.r1,
        r2: geom.r2,
        dv: r3(&(kin.v2 - kin.v1)),
        w1: r3(&kin.w1),
        w2: r3(&kin.w2),
        a: shape.a,
        inv_a: shape.inv_a,
        ln_a: shape.ln_a,
        two_r_red: shape.two_r_red,
        u: hist.u,
        udot: hist.udot,
        fs: r3(&hist.fs_contact),
        n_prev: r3(&hist.n_prev),
        fresh: !hist.initialised,
    };
    let o = pair_law(&x, p, s);
    *hist = PairHistory { u: o.u, udot: o.udot, fs_contact: v3(o.f_ct), n_prev: geom.n, initialised: true };
    let n = geom.n;
    PairForces {
        f_cn: n * o.f_cn,
        f_ct: v3(o.f_ct),
        f_ln: n * o.f_ln,
        f_ls: v3(o.f_ls),
        t1: v3(o.t1),
        t2: v3(o.t2),
        tot: v3(o.tot),
        in_contact: o.contact,
    }
}

/// What the laws read of one pair (`V = f64`) or of one pair per lane:
/// geometry, kinematics, the radius-only constants ([`PairShape`]) and the
/// history ([`PairHistory`]).
#[derive(Clone, Copy)]
pub(crate) struct LawIn<V: Real> {
    /// Unit normal from 1 to 2.
    pub n: R3<V>,
    /// Geometric gap g (a).
    pub gap: V,
    pub r1: V,
    pub r2: V,
    /// v₂ − v₁, periodic image included (a γ̇).
    pub dv: R3<V>,
    pub w1: R3<V>,
    pub w2: R3<V>,
    /// [`PairShape`]'s fields.
    pub a: V,
    pub inv_a: V,
    pub ln_a: V,
    pub two_r_red: V,
    /// [`PairHistory`]'s fields; `fresh` = not initialised.
    pub u: V,
    pub udot: V,
    pub fs: R3<V>,
    pub n_prev: R3<V>,
    pub fresh: V::M,
}

/// What the laws give: the new history (film gap, its rate, the spring
/// `f_ct`; the new previous normal is `n`), the normal parts, the
/// tangential forces on 1, the total force on 1 and the torques.
#[derive(Clone, Copy)]
pub(crate) struct LawOut<V: Real> {
    pub u: V,
    pub udot: V,
    /// The normal parts of the force on 1 along n (`crate::parts::Part`): contact
    /// −F_C, lubrication −F_L = F_C − F (the film law's dashpot: F_L = F − F_C, §5).
    pub f_cn: V,
    pub f_ln: V,
    /// Asperity contact at the end of the step (u < ε).
    pub contact: V::M,
    pub f_ct: R3<V>,
    pub f_ls: R3<V>,
    /// (F_C,s + F_L,s) − F n.
    pub tot: R3<V>,
    pub t1: R3<V>,
    pub t2: R3<V>,
}

/// The laws of one step for one pair or one pair per lane: pair parameters,
/// the normal film step (`normal`), the relative surface velocity at the
/// mid-gap point, the tangential spring (`tangential_contact`), shear
/// lubrication (`lub_shear`, Eq. 7), lever arms and the rolling and twisting
/// couples (`lub_torques`, Eqs. 8–9). Branches are selects; a piece no lane
/// needs is skipped (the spring without any contact, the couples beyond a).
#[inline(always)]
pub(crate) fn pair_law<V: Real>(x: &LawIn<V>, p: &LawParams, s: &StepConsts) -> LawOut<V> {
    let c = V::splat;
    let zero = c(0.0);
    let (n, g) = (x.n, x.gap);

    // Pair parameters.
    let a = x.a;
    let kn = c(p.e_modulus) * x.two_r_red;
    let eps = c(p.eps);
    let film = normal::FilmLaw { k: kn, k_eps: c(p.keps) * kn, eps, nu: c(s.nu_per_a2) * a * a };

    // History; a fresh pair starts from u = max(g, floor·a) with one backward-Euler step.
    let fresh = x.fresh;
    let u0 = V::sel(fresh, g.max(c(normal::FILM_FLOOR_REL) * a), x.u);
    let fs0 = sel3(fresh, zero3(), x.fs);
    let n_prev = sel3(fresh, n, x.n_prev);

    // Normal: film gap, then the split of the normal force.
    let step = match p.normal {
        NormalScheme::Implicit => {
            let udot0 = V::sel(fresh, zero, x.udot);
            let all_euler = p.theta == 1.0;
            let one = c(1.0);
            let th = normal::Theta {
                theta: V::sel(fresh, one, c(p.theta)),
                inv_theta: V::sel(fresh, one, c(s.inv_theta)),
                euler: if all_euler { V::not(V::none()) } else { fresh },
                all_euler,
            };
            film.step_implicit(u0, udot0, g, &th, c(s.inv_dt))
        }
        NormalScheme::Explicit => film.step_explicit(u0, g, c(s.dt)),
    };
    let h = step.u;
    let (f_tot, f_c) = film.forces(h, g);
    let contact = h.lt(eps);

    // Relative surface velocity at the mid-gap point.
    let l1 = c(0.5).mul_add(g, x.r1);
    let l2 = c(0.5).mul_add(g, x.r2);
    let dv = sub(x.dv, cross(mul_add3(x.w2, l2, scale(x.w1, l1)), n));
    let v_s = nmul_add3(n, dot(n, dv), dv);

    // Tangential contact: only pairs in asperity contact keep a spring.
    let f_ct = if V::any(contact) {
        let dt = c(s.dt);
        let twist = c(0.5) * dt * dot(n, add(x.w1, x.w2));
        let rotated = tangential_contact::rotate(fs0, n_prev, n, twist);
        let ks = c(p.ks_over_kn) * kn;
        sel3(contact, tangential_contact::increment(rotated, ks, v_s, dt, c(p.mu_m) * f_c), zero3())
    } else {
        zero3()
    };

    // Shear lubrication. The tangential dashpots see the film gap floored at
    // TANGENTIAL_GAP_FLOOR·ε: under loads above k_ε ε the film collapses
    // towards 0 and ln(1/h) would make these explicit dashpots unstable (see
    // `dt_limits`). Eqs. 7–9 share ln h: ln((2a+h)/h) = ln(2a+h) − ln h,
    // ln(a/h) = ln a − ln h.
    let h_t = h.max(c(s.h_floor));
    let ln_h = crate::fastmath::ln_real(h_t);
    let f_ls = scale(v_s, lub_shear::coefficient_ln(c(s.shear_pref), a, h_t, ln_h));
    // `stick_lubrication = "off"`: no Eq. 7 force on a contact whose spring is below
    // the Coulomb cap (a sliding one sits on the cap; a frictionless one always slides).
    let f_ls = if p.stick_lubrication || !V::any(contact) {
        f_ls
    } else {
        let cap = c(p.mu_m) * f_c;
        let sticks = V::and(contact, dot(f_ct, f_ct).lt(cap * cap * c(1.0 - 1e-12)));
        sel3(sticks, zero3(), f_ls)
    };

    // Torques: lever arms of the tangential forces, then the couples (h < a).
    let f_s = add(f_ct, f_ls);
    let nxf = cross(n, f_s);
    let (mut t1, mut t2) = (scale(nxf, l1), scale(nxf, l2));
    if p.couples.any() {
        let couples = h_t.lt(a);
        if V::any(couples) {
            let (cr, ct) = lub_torques::coefficients_ln(p.eta, a, x.inv_a, h_t, x.ln_a - ln_h, &p.couples);
            let tr = lub_torques::torque_from(cr, ct, n, sub(x.w2, x.w1));
            t1 = sel3(couples, mul_add3(nxf, l1, tr), t1);
            t2 = sel3(couples, mul_sub3(nxf, l2, tr), t2);
        }
    }

    let (f_cn, f_ln) = (f_c.neg(), f_c - f_tot);
    LawOut { u: h, udot: step.udot, f_cn, f_ln, contact, f_ct, f_ls, tot: nmul_add3(n, f_tot, f_s), t1, t2 }
}

/// Floor of the gap seen by the shear-lubrication force and the rolling and
/// twisting torques, relative to ε. The film of the normal law may collapse
/// towards zero when a pair carries more than k_ε ε (docs/model.md §5); Eqs. 7–9 then
/// grow like ln(1/h) and would break the explicit stability bound. With the
/// paper's rigid contacts h stays near ε, so the floor changes nothing there.
pub const TANGENTIAL_GAP_FLOOR: f64 = 0.1;

/// Stable time-step bounds for one particle, without the safety factor C
/// (docs/model.md §6). Internal units (1/γ̇).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DtLimits {
    /// `√(m / (z (k_n + k_s)))`: translational elastic bound, with k_n = E a the
    /// surface spring (the stiffest the particle can feel).
    pub elastic: f64,
    /// `√(I / (z k_s a²))`: rotational elastic bound.
    pub rotational_elastic: f64,
    /// `1 / (z c_t(ε) (1/m + a²/I))`: explicit shear-lubrication dashpot, whose
    /// surface velocity couples translation and rotation (Eq. 7 at h = ε; the
    /// alternating-neighbour mode, as m/Σc for the normal dashpot).
    pub shear_damping: f64,
    /// `I / (z c_r(ε))`: explicit rolling torque (Eq. 8 at h = ε, the
    /// coefficient of the `rolling` reading), infinite when the rolling couple is off. Alternating-neighbour mode: half of 2I/Σc_r.
    pub rolling_damping: f64,
    /// Explicit oracle only: `min(m ε/(z ν), 2ν/(k_n max(a, (1+keps) ε)))`: the
    /// the mass–dashpot bound (ν/ε the stiffest dashpot) and the forward-Euler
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
/// and radius `a` with `z` neighbours of the same radius (docs/model.md §6).
pub fn dt_limits(p: &LawParams, m: f64, i: f64, a: f64, z: f64) -> DtLimits {
    let kn = p.e_modulus * a;
    let ks = p.ks_over_kn * kn;
    let nu = 1.5 * std::f64::consts::PI * p.eta * a * a;
    let h_min = TANGENTIAL_GAP_FLOOR * p.eps;
    let ct = lub_shear::coefficient(p.eta, a, h_min);
    let (cr, _) = lub_torques::coefficients(p.eta, a, h_min, &p.couples);
    let rolling_damping = if cr > 0.0 { i / (z * cr) } else { f64::INFINITY };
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
pub(crate) mod tests;
#[cfg(test)]
mod textbook;
