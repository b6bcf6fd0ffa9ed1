//! Normal contact and normal lubrication, coupled in the series model of the
//! docs/model.md §5 (Yade's `Law2_ScGeom_ImplicitLubricationPhys`, "resolution 0").
//!
//! # Model
//! Each pair carries a film gap `u > 0` between the deformed surfaces; the
//! geometric gap is `g = |x₂ − x₁| − r₁ − r₂` and the surface deflection `u − g`.
//! - A surface spring `k` (= k_n = E·2r₁r₂/(r₁+r₂), force/length) is in series
//!   with the lubrication dashpot `ν/u`, `ν = (3/2)π η a²` (Eq. 6, a = (r₁+r₂)/2).
//! - Below the roughness height `ε` an asperity spring `k_ε` (= keps·k_n) sits in
//!   parallel with the dashpot (Eq. 2 with the paper's `h = u_n + ε`, `u_n`
//!   measured from the asperity tips: asperity contact is `u < ε`).
//!
//! Force balance `k(u − g) = −(ν/u) u̇ + k_ε(ε − u)·[u < ε]` gives the ODE
//!
//! `du/dt = (k_eff/ν) · u · (U − u)`,
//!
//! with `k_eff = k`, `U = g` without asperity contact and `k_eff = k + k_ε`,
//! `U = (k g + k_ε ε)/k_eff` with it. Forces, repulsion positive (units of η γ̇ a²):
//! total `F = k(u − g)`, contact part `F_C = k_ε(ε − u)` if `u < ε` (else 0),
//! lubrication part `F_L = F − F_C = −(ν/u) u̇`.
//!
//! In the rigid limit `k → ∞`, `u = g` and this is the paper's Eqs. 2 and 6.
//! The law uses the sequence of geometric gaps only, never the relative normal
//! velocity, so it has no time-step limit of its own (backward Euler).
//!
//! # Discretisation (θ-method)
//! `(u₁ − u₀)/dt = θ f(u₁) + (1 − θ) u̇₀` is the quadratic `u₁² + b u₁ + c = 0`,
//! `b = ν/(θ k_eff dt) − U`, `c = −[ν u₀/(k_eff dt) + (1 − θ) ν u̇₀/k_eff]/θ`.
//! For θ = 1, `c < 0` and there is exactly one positive root.
//!
//! Simplification against Yade: when θ < 1 gives no positive root, Yade halves
//! the step up to 4 times (interpolating g) before falling back to backward
//! Euler; here the step falls back to backward Euler (θ = 1) at once.

use crate::real::Real;

/// Smallest film gap given to a new pair, relative to the pair's mean radius:
/// a pair created overlapping starts from a nearly closed film (docs/model.md §5 wants u > 0).
pub(crate) const FILM_FLOOR_REL: f64 = 1e-9;

/// Coefficients of the series film law for one pair or one lane each (internal units).
#[derive(Clone, Copy, Debug)]
pub(crate) struct FilmLaw<V> {
    /// Surface spring k = k_n (η γ̇ a).
    pub k: V,
    /// Asperity spring k_ε = keps·k_n (η γ̇ a).
    pub k_eps: V,
    /// Roughness height ε, absolute (a).
    pub eps: V,
    /// Film dashpot constant ν = (3/2)π η a² (η a²); the dashpot is ν/u.
    pub nu: V,
}

/// Film state after one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct FilmStep<V> {
    /// New film gap u (a), > 0.
    pub u: V,
    /// du/dt at the new state, from the ODE (a γ̇).
    pub udot: V,
}

/// The θ of one step, per lane: a fresh pair takes one backward-Euler step.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Theta<V: Real> {
    /// θ; 1 for the fresh lanes.
    pub theta: V,
    /// 1/θ.
    pub inv_theta: V,
    /// True where θ = 1 (fresh lanes, or every lane when the run's θ is 1).
    pub euler: V::M,
    /// Whether the run's θ is 1 (then `euler` is set everywhere).
    pub all_euler: bool,
}

impl<V: Real> FilmLaw<V> {
    /// `U` of the ODE with asperity contact, `(k g + k_ε ε)/(k + k_ε)`.
    #[inline(always)]
    fn target_contact(&self, g: V) -> V {
        self.k.mul_add(g, self.k_eps * self.eps) / (self.k + self.k_eps)
    }

    /// `(k_eff, U)` of the ODE for the asperity-contact status `contact`;
    /// `tc` caches [`Self::target_contact`] (computed when a lane needs it).
    #[inline(always)]
    fn target(&self, g: V, contact: V::M, tc: &mut Option<V>) -> (V, V) {
        if !V::any(contact) {
            return (self.k, g);
        }
        // (No closure here: a closure would not inherit the vector entry's target features.)
        let t = match *tc {
            Some(t) => t,
            None => {
                let t = self.target_contact(g);
                *tc = Some(t);
                t
            }
        };
        (V::sel(contact, self.k + self.k_eps, self.k), V::sel(contact, t, g))
    }

    /// Right-hand side `f(u) = (k_eff/ν) u (U − u)` with the status of `u` itself.
    #[inline(always)]
    pub fn rate(&self, u: V, g: V) -> V {
        self.rate_cached(u, g, &mut None)
    }

    #[inline(always)]
    fn rate_cached(&self, u: V, g: V, tc: &mut Option<V>) -> V {
        let (ke, target) = self.target(g, u.lt(self.eps), tc);
        ke / self.nu * u * (target - u)
    }

    /// One θ-step with a fixed contact status: the root and where it exists.
    /// With `q = ν/k_eff` and `r = q/dt`: `b = r/θ − U` and
    /// `c = −r u₀` (θ = 1) or `c = −(r u₀ + (1 − θ) q u̇₀)/θ`.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn solve(&self, u0: V, udot0: V, g: V, contact: V::M, th: &Theta<V>, inv_dt: V, tc: &mut Option<V>) -> (V, V::M) {
        let (ke, target) = self.target(g, contact, tc);
        let q = self.nu / ke;
        let r = q * inv_dt;
        let b = r.mul_add(th.inv_theta, target.neg());
        // Backward Euler needs no u̇₀.
        let c_euler = (r * u0).neg();
        let c = if th.all_euler {
            c_euler
        } else {
            let c_theta = (r.mul_add(u0, (V::splat(1.0) - th.theta) * q * udot0)).neg() * th.inv_theta;
            V::sel(th.euler, c_euler, c_theta)
        };
        positive_root(b, c, u0)
    }

    /// θ-step, falling back to backward Euler where θ < 1 has no positive
    /// root; NaN only where the state is already NaN.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn solve_or_euler(&self, u0: V, udot0: V, g: V, contact: V::M, th: &Theta<V>, inv_dt: V, tc: &mut Option<V>) -> V {
        let nan = V::splat(f64::NAN);
        let (u, ok) = self.solve(u0, udot0, g, contact, th, inv_dt, tc);
        let u = V::sel(ok, u, nan);
        if th.all_euler {
            return u;
        }
        let retry = V::and(V::not(ok), V::not(th.euler));
        if !V::any(retry) {
            return u;
        }
        let one = V::splat(1.0);
        let euler = Theta { theta: one, inv_theta: one, euler: V::not(V::none()), all_euler: true };
        let (ue, oke) = self.solve(u0, udot0, g, contact, &euler, inv_dt, tc);
        V::sel(retry, V::sel(oke, ue, nan), u)
    }

    /// Implicit step from `(u0, udot0)` to the geometric gap `g` of the new time.
    ///
    /// The contact status is first taken from `u0`; where the new `u` lands on
    /// the other side of ε, the step is solved once more with the other status
    /// and that result is kept ("force once": no ping-pong). For θ = 1 the
    /// second solve is always consistent, because both branches share the
    /// value of the implicit residual at u = ε.
    #[inline(always)]
    pub fn step_implicit(&self, u0: V, udot0: V, g: V, th: &Theta<V>, inv_dt: V) -> FilmStep<V> {
        let mut tc = None;
        let contact0 = u0.lt(self.eps);
        let mut u = self.solve_or_euler(u0, udot0, g, contact0, th, inv_dt, &mut tc);
        let flip = V::xor(u.lt(self.eps), contact0);
        if V::any(flip) {
            let other = self.solve_or_euler(u0, udot0, g, V::not(contact0), th, inv_dt, &mut tc);
            u = V::sel(flip, other, u);
        }
        FilmStep { u, udot: self.rate_cached(u, g, &mut tc) }
    }

    /// Explicit (forward Euler) step of the same ODE: the test oracle.
    ///
    /// Stable only for `dt < 2ν/(k_eff u)` and, coupled to the particle
    /// masses, `dt < m u/(z ν)` ([`super::DtLimits::explicit_normal`]). The new
    /// gap is floored at `u0/2` so that an unstable step stays positive.
    #[inline(always)]
    pub fn step_explicit(&self, u0: V, g: V, dt: V) -> FilmStep<V> {
        let u = (u0 + dt * self.rate(u0, g)).max(V::splat(0.5) * u0);
        FilmStep { u, udot: self.rate(u, g) }
    }

    /// `(F, F_C)`: total and asperity-contact normal force, repulsion positive.
    #[inline(always)]
    pub fn forces(&self, u: V, g: V) -> (V, V) {
        let f = self.k * (u - g);
        let fc = V::sel(u.lt(self.eps), self.k_eps * (self.eps - u), V::splat(0.0));
        (f, fc)
    }
}

/// Positive root of `x² + b x + c = 0` nearest `x_near`, and where one exists.
///
/// Uses the cancellation-free pair `q = −(b + sign(b)√D)/2`, roots `q` and `c/q`;
/// for `c < 0, b > 0` the positive root is `−2c/(b + √D)`, which tends to the
/// the usual `−c/b` when `|c| ≪ b²` without its truncation error. For `c < 0`
/// the roots have opposite signs (exactly one positive); for `c ≥ 0, b < 0`
/// both are ≥ 0 and the one nearer `x_near` is taken; otherwise there is none.
#[inline(always)]
pub(crate) fn positive_root<V: Real>(b: V, c: V, x_near: V) -> (V, V::M) {
    let zero = V::splat(0.0);
    let d = b.mul_add(b, V::splat(-4.0) * c);
    let real = d.ge(zero);
    let s = d.sqrt();
    let neg_c = c.lt(zero);
    let big = V::splat(0.5) * (s - b);
    let opposite = V::sel(b.ge(zero), V::splat(-2.0) * c / (b + s), big);
    if !V::any(V::not(neg_c)) {
        return (opposite, real);
    }
    let small = c / big;
    let pick_small = V::and(small.gt(zero), (small - x_near).abs().lt((big - x_near).abs()));
    let both = V::sel(pick_small, small, big);
    let exists = V::and(real, V::or(neg_c, b.lt(zero)));
    (V::sel(neg_c, opposite, both), exists)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> FilmLaw<f64> {
        FilmLaw { k: 1e4, k_eps: 1e4, eps: 0.02, nu: 1.5 * std::f64::consts::PI }
    }

    fn theta(t: f64) -> Theta<f64> {
        Theta { theta: t, inv_theta: 1.0 / t, euler: t == 1.0, all_euler: t == 1.0 }
    }

    fn root(b: f64, c: f64, x: f64) -> Option<f64> {
        let (r, ok) = positive_root(b, c, x);
        ok.then_some(r)
    }

    impl FilmLaw<f64> {
        fn step(&self, u0: f64, udot0: f64, g: f64, t: f64, dt: f64) -> FilmStep<f64> {
            self.step_implicit(u0, udot0, g, &theta(t), 1.0 / dt)
        }
    }

    #[test]
    fn root_is_accurate_when_c_is_tiny() {
        // x² + 1e8 x − 1e-8: positive root ≈ 1e-16 (the naive formula gives 0).
        let x = root(1e8, -1e-8, 0.0).unwrap();
        assert!((x - 1e-16).abs() < 1e-30, "{x}");
        let x = root(-3.0, 2.0, 0.9).unwrap();
        assert_eq!(x, 1.0);
        let x = root(-3.0, 2.0, 1.8).unwrap();
        assert_eq!(x, 2.0);
        assert_eq!(root(1.0, 2.0, 1.0), None);
        assert_eq!(root(-1.0, 2.0, 1.0), None);
    }

    #[test]
    fn step_is_a_root_of_the_theta_equation() {
        let l = law();
        for &(u0, udot0, g, theta) in &[(0.1, -0.3, 0.05, 1.0), (0.03, -1.0, 0.0, 0.5), (0.01, 0.2, 0.015, 0.55)] {
            let dt = 1e-3;
            let s = l.step(u0, udot0, g, theta, dt);
            let res = (s.u - u0) / dt - theta * l.rate(s.u, g) - (1.0 - theta) * udot0;
            assert!(res.abs() < 1e-9 * (1.0 + udot0.abs()), "residual {res}");
            assert!(s.u > 0.0);
        }
    }

    #[test]
    fn theta_half_falls_back_to_backward_euler_without_a_root() {
        let l = law();
        // A fast closing rate extrapolated over dt would make u negative: c > 0, no root for θ = 0.5.
        let (u0, udot0, g, dt) = (0.05, -1e3, 0.05, 1e-3);
        assert!(!l.solve(u0, udot0, g, false, &theta(0.5), 1.0 / dt, &mut None).1);
        let s = l.step(u0, udot0, g, 0.5, dt);
        let euler = l.step(u0, 0.0, g, 1.0, dt);
        assert_eq!(s, euler);
    }

    #[test]
    fn crossing_eps_resolves_with_the_contact_branch() {
        let l = law();
        // Start just above ε, squeezed hard: ends in contact, and the step
        // satisfies the contact-branch equation.
        let (u0, g, dt) = (0.021, -0.05, 1e-2);
        let s = l.step(u0, 0.0, g, 1.0, dt);
        assert!(s.u < l.eps);
        let res = (s.u - u0) / dt - l.rate(s.u, g);
        assert!(res.abs() < 1e-9, "{res}");
    }
}
