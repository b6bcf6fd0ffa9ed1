//! Normal contact and normal lubrication, coupled in the series model of the
//! physics memo §2 (Yade's `Law2_ScGeom_ImplicitLubricationPhys`, "resolution 0").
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

/// Smallest film gap given to a new pair, relative to the pair's mean radius:
/// a pair created overlapping starts from a nearly closed film (memo §2 wants u > 0).
pub(crate) const FILM_FLOOR_REL: f64 = 1e-9;

/// Coefficients of the series film law for one pair (internal units).
#[derive(Clone, Copy, Debug)]
pub(crate) struct FilmLaw {
    /// Surface spring k = k_n (η γ̇ a).
    pub k: f64,
    /// Asperity spring k_ε = keps·k_n (η γ̇ a).
    pub k_eps: f64,
    /// Roughness height ε, absolute (a).
    pub eps: f64,
    /// Film dashpot constant ν = (3/2)π η a² (η a²); the dashpot is ν/u.
    pub nu: f64,
}

/// Film state after one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct FilmStep {
    /// New film gap u (a), > 0.
    pub u: f64,
    /// du/dt at the new state, from the ODE (a γ̇).
    pub udot: f64,
}

impl FilmLaw {
    /// `(k_eff, U)` of the ODE for a given asperity-contact status.
    #[inline]
    fn target(&self, g: f64, contact: bool) -> (f64, f64) {
        if contact {
            let ke = self.k + self.k_eps;
            (ke, self.k.mul_add(g, self.k_eps * self.eps) / ke)
        } else {
            (self.k, g)
        }
    }

    /// Right-hand side `f(u) = (k_eff/ν) u (U − u)` with the status of `u` itself.
    #[inline]
    pub fn rate(&self, u: f64, g: f64) -> f64 {
        let (ke, target) = self.target(g, u < self.eps);
        ke / self.nu * u * (target - u)
    }

    /// One θ-step with a fixed contact status, or `None` if no positive root exists.
    #[cfg(test)]
    fn solve(&self, u0: f64, udot0: f64, g: f64, contact: bool, theta: f64, dt: f64) -> Option<f64> {
        self.solve_inv(u0, udot0, g, contact, theta, 1.0 / theta, 1.0 / dt)
    }

    /// [`Self::solve`] with `inv_theta = 1/θ` and `inv_dt = 1/dt` given: with
    /// `q = ν/k_eff`, `b = q/(θ dt) − U` and `c = −q (u₀/dt + (1 − θ) u̇₀)/θ`.
    #[inline(always)]
    fn solve_inv(
        &self,
        u0: f64,
        udot0: f64,
        g: f64,
        contact: bool,
        theta: f64,
        inv_theta: f64,
        inv_dt: f64,
    ) -> Option<f64> {
        let (ke, target) = self.target(g, contact);
        let q = self.nu / ke;
        let r = q * inv_dt;
        let b = r.mul_add(inv_theta, -target);
        // Backward Euler needs no u̇₀ (the batched kernel's form).
        let c = if theta == 1.0 { -(r * u0) } else { -(r.mul_add(u0, (1.0 - theta) * q * udot0)) * inv_theta };
        positive_root(b, c, u0)
    }

    /// θ-step, falling back to backward Euler when θ < 1 has no positive root.
    /// NaN only if the state is already NaN (backward Euler always has a root).
    #[inline(always)]
    fn solve_or_euler(
        &self,
        u0: f64,
        udot0: f64,
        g: f64,
        contact: bool,
        theta: f64,
        inv_theta: f64,
        inv_dt: f64,
    ) -> f64 {
        match self.solve_inv(u0, udot0, g, contact, theta, inv_theta, inv_dt) {
            Some(u) => u,
            None if theta < 1.0 => self.solve_inv(u0, udot0, g, contact, 1.0, 1.0, inv_dt).unwrap_or(f64::NAN),
            None => f64::NAN,
        }
    }

    /// Implicit step from `(u0, udot0)` to the geometric gap `g` of the new time.
    ///
    /// The contact status is first taken from `u0`; if the new `u` lands on the
    /// other side of ε, the step is solved once more with the other status and
    /// that result is kept ("force once": no ping-pong). For θ = 1 the second
    /// solve is always consistent, because both branches share the value of the
    /// implicit residual at u = ε.
    #[cfg(test)]
    pub fn step_implicit(&self, u0: f64, udot0: f64, g: f64, theta: f64, dt: f64) -> FilmStep {
        self.step_implicit_inv(u0, udot0, g, theta, 1.0 / theta, 1.0 / dt)
    }

    /// [`Self::step_implicit`] with `inv_theta = 1/θ` and `inv_dt = 1/dt` given
    /// (loop invariants of the pair stage).
    #[inline(always)]
    pub fn step_implicit_inv(&self, u0: f64, udot0: f64, g: f64, theta: f64, inv_theta: f64, inv_dt: f64) -> FilmStep {
        let contact0 = u0 < self.eps;
        let mut u = self.solve_or_euler(u0, udot0, g, contact0, theta, inv_theta, inv_dt);
        if (u < self.eps) != contact0 {
            u = self.solve_or_euler(u0, udot0, g, !contact0, theta, inv_theta, inv_dt);
        }
        FilmStep { u, udot: self.rate(u, g) }
    }

    /// Explicit (forward Euler) step of the same ODE: the test oracle.
    ///
    /// Stable only for `dt < 2ν/(k_eff u)` and, coupled to the particle
    /// masses, `dt < m u/(z ν)` ([`super::DtLimits::explicit_normal`]). The new
    /// gap is floored at `u0/2` so that an unstable step stays positive.
    #[inline]
    pub fn step_explicit(&self, u0: f64, g: f64, dt: f64) -> FilmStep {
        let u = (u0 + dt * self.rate(u0, g)).max(0.5 * u0);
        FilmStep { u, udot: self.rate(u, g) }
    }

    /// `(F, F_C)`: total and asperity-contact normal force, repulsion positive.
    #[inline]
    pub fn forces(&self, u: f64, g: f64) -> (f64, f64) {
        let f = self.k * (u - g);
        let fc = if u < self.eps { self.k_eps * (self.eps - u) } else { 0.0 };
        (f, fc)
    }
}

/// Positive root of `x² + b x + c = 0` nearest `x_near`, or `None`.
///
/// Uses the cancellation-free pair `q = −(b + sign(b)√D)/2`, roots `q` and `c/q`;
/// for `c < 0, b > 0` the positive root is `−2c/(b + √D)`, which tends to the
/// memo's `−c/b` when `|c| ≪ b²` without its truncation error.
#[inline]
pub(crate) fn positive_root(b: f64, c: f64, x_near: f64) -> Option<f64> {
    let d = b.mul_add(b, -4.0 * c);
    if d.is_nan() || d < 0.0 {
        return None;
    }
    let s = d.sqrt();
    if c < 0.0 {
        // Roots of opposite signs: exactly one positive.
        Some(if b >= 0.0 { -2.0 * c / (b + s) } else { 0.5 * (s - b) })
    } else if b < 0.0 {
        // c ≥ 0 and b < 0: both roots ≥ 0; the larger is (s − b)/2 > 0.
        let big = 0.5 * (s - b);
        let small = c / big;
        if small > 0.0 && (small - x_near).abs() < (big - x_near).abs() {
            Some(small)
        } else {
            Some(big)
        }
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn law() -> FilmLaw {
        FilmLaw { k: 1e4, k_eps: 1e4, eps: 0.02, nu: 1.5 * std::f64::consts::PI }
    }

    #[test]
    fn root_is_accurate_when_c_is_tiny() {
        // x² + 1e8 x − 1e-8: positive root ≈ 1e-16 (the naive formula gives 0).
        let x = positive_root(1e8, -1e-8, 0.0).unwrap();
        assert!((x - 1e-16).abs() < 1e-30, "{x}");
        let x = positive_root(-3.0, 2.0, 0.9).unwrap();
        assert_eq!(x, 1.0);
        let x = positive_root(-3.0, 2.0, 1.8).unwrap();
        assert_eq!(x, 2.0);
        assert_eq!(positive_root(1.0, 2.0, 1.0), None);
        assert_eq!(positive_root(-1.0, 2.0, 1.0), None);
    }

    #[test]
    fn step_is_a_root_of_the_theta_equation() {
        let l = law();
        for &(u0, udot0, g, theta) in &[(0.1, -0.3, 0.05, 1.0), (0.03, -1.0, 0.0, 0.5), (0.01, 0.2, 0.015, 0.55)] {
            let dt = 1e-3;
            let s = l.step_implicit(u0, udot0, g, theta, dt);
            let res = (s.u - u0) / dt - theta * l.rate(s.u, g) - (1.0 - theta) * udot0;
            assert!(res.abs() < 1e-9 * (1.0 + udot0.abs()), "residual {res}");
            assert!(s.u > 0.0);
        }
    }

    #[test]
    fn theta_half_falls_back_to_backward_euler_without_a_positive_root() {
        let l = law();
        // A fast closing rate extrapolated over dt would make u negative: c > 0, no root for θ = 0.5.
        let (u0, udot0, g, dt) = (0.05, -1e3, 0.05, 1e-3);
        assert!(l.solve(u0, udot0, g, false, 0.5, dt).is_none());
        let s = l.step_implicit(u0, udot0, g, 0.5, dt);
        let euler = l.step_implicit(u0, 0.0, g, 1.0, dt);
        assert_eq!(s, euler);
    }

    #[test]
    fn crossing_eps_resolves_with_the_contact_branch() {
        let l = law();
        // Start just above ε, squeezed hard: ends in contact, and the step
        // satisfies the contact-branch equation.
        let (u0, g, dt) = (0.021, -0.05, 1e-2);
        let s = l.step_implicit(u0, 0.0, g, 1.0, dt);
        assert!(s.u < l.eps);
        let res = (s.u - u0) / dt - l.rate(s.u, g);
        assert!(res.abs() < 1e-9, "{res}");
    }
}
