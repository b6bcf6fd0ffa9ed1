//! Textbook copies of the laws, in plain `f64` with libm and without fused
//! operations, written from the paper's equations and docs/model.md only
//! for these tests: each law of this folder must agree with its textbook
//! copy to a stated tolerance over a grid of arguments (the law files hold
//! the only production copy of every formula).

use super::normal::{FilmLaw, Theta};
use super::{lub_shear, lub_torques, tangential_contact, V3};
use crate::real::{r3, v3};
use std::f64::consts::PI;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// Eq. 7: c_t = (π η / 2) [(2a + h) ln((2a + h)/h) − 2a].
fn eq7(eta: f64, a: f64, h: f64) -> f64 {
    PI * eta / 2.0 * ((2.0 * a + h) * ((2.0 * a + h) / h).ln() - 2.0 * a)
}

/// Eqs. 8–9: c_r = π η a³ (c₀ + c₁ h/a) ln(a/h), c_t = π η a² h ln(a/h), zero for h ≥ a,
/// with (c₀, c₁) = (3/2, 63/500) as printed, (3/5, 63/125) exact (Jeffrey & Onishi),
/// (3/20, 63/500) Yade's FlowEngine, (0, 0) off.
fn eq8_9(eta: f64, a: f64, h: f64, rolling: crate::RollingKind, twist: bool) -> (f64, f64) {
    if h >= a {
        return (0.0, 0.0);
    }
    let (c0, c1) = match rolling {
        crate::RollingKind::Eq8 => (3.0 / 2.0, 63.0 / 500.0),
        crate::RollingKind::Exact => (3.0 / 5.0, 63.0 / 125.0),
        crate::RollingKind::FlowEngine => (3.0 / 20.0, 63.0 / 500.0),
        crate::RollingKind::Off => (0.0, 0.0),
    };
    let l = (a / h).ln();
    let t = if twist { PI * eta * a * a * h * l } else { 0.0 };
    (PI * eta * a.powi(3) * (c0 + c1 * h / a) * l, t)
}

/// Rotation of `v` by `angle` about the unit `axis` (Rodrigues, with sine and cosine).
fn rotated(v: V3, axis: V3, angle: f64) -> V3 {
    v * angle.cos() + axis.cross(&v) * angle.sin() + axis * (axis.dot(&v) * (1.0 - angle.cos()))
}

/// Eqs. 4–5 rotation: the minimal rotation n_prev → n, the twist about n,
/// projection onto the plane ⊥ n, magnitude kept.
fn rotate(f: V3, n_prev: V3, n: V3, twist: f64) -> V3 {
    let k = n_prev.cross(&n);
    let mut r = if k.norm() > 0.0 { rotated(f, k / k.norm(), n_prev.dot(&n).clamp(-1.0, 1.0).acos()) } else { f };
    r = rotated(r, n, twist);
    r -= n * n.dot(&r);
    r * (f.norm() / r.norm())
}

/// The film step of docs/model.md §5 with θ = 1: u₁ solves u₁ = u₀ + dt (k_eff/ν) u₁ (U − u₁),
/// the positive root of the quadratic by the school formula.
fn film_step(k: f64, k_eps: f64, eps: f64, nu: f64, u0: f64, g: f64, dt: f64, contact: bool) -> f64 {
    let (ke, target) = if contact { (k + k_eps, (k * g + k_eps * eps) / (k + k_eps)) } else { (k, g) };
    // dt ke/ν u² + (1 − dt ke U/ν) u − u₀ = 0
    let (qa, qb, qc) = (dt * ke / nu, 1.0 - dt * ke * target / nu, -u0);
    (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa)
}

#[test]
fn shear_lubrication_is_eq_7() {
    for &a in &[0.8, 1.0, 1.3] {
        for e in 0..60 {
            let h = 10f64.powf(-4.0 + 5.0 * e as f64 / 59.0);
            let r = rel(lub_shear::coefficient(1.0, a, h), eq7(1.0, a, h));
            // ln(2a/h + 1) ≫ 1 at small h: cancellation-free in both; 1e-12 covers the fast ln.
            assert!(r < 1e-12, "a = {a}, h = {h}: {r:e}");
        }
    }
}

#[test]
fn rolling_and_twisting_are_eqs_8_9() {
    use crate::{RollingKind as R, TwistingKind as T};
    let readings = [R::Exact, R::Eq8, R::FlowEngine, R::Off].into_iter().flat_map(|r| [(r, T::Eq9), (r, T::Off)]);
    for ((rolling, twisting), a) in readings.flat_map(|r| [(r, 0.8), (r, 1.0), (r, 1.3)]) {
        let k = lub_torques::Couples::of(rolling, twisting);
        for e in 0..60 {
            let h = 10f64.powf(-4.0 + 4.2 * e as f64 / 59.0);
            let (cr, ct) = lub_torques::coefficients(1.0, a, h, &k);
            let (wr, wt) = eq8_9(1.0, a, h, rolling, twisting == T::Eq9);
            if wr == 0.0 && wt == 0.0 {
                assert_eq!((cr, ct), (0.0, 0.0), "a = {a}, h = {h}");
                continue;
            }
            // Near h = a, ln(a/h) → 0 and the relative error grows as ulp/ln(a/h).
            let tol = 1e-13 / (a / h).ln().min(1.0);
            assert!(rel(cr, wr) < tol && rel(ct, wt) < tol, "a = {a}, h = {h}: {cr} {wr} {ct} {wt}");
        }
    }
}

#[test]
fn tangential_spring_rotates_as_eqs_4_5() {
    let mut rng = crate::rng::Rng::new(3);
    let mut unit = |s: f64| V3::new(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5) * s;
    for _ in 0..500 {
        let n_prev = unit(2.0).normalize();
        let n = (n_prev + unit(0.2)).normalize();
        let f0 = unit(4.0);
        let f = f0 - n_prev * n_prev.dot(&f0);
        for twist in [0.0, 3e-4, -8e-4, 0.02] {
            let got = v3(tangential_contact::rotate(r3(&f), r3(&n_prev), r3(&n), twist));
            let want = rotate(f, n_prev, n, twist);
            assert!((got - want).norm() < 1e-12 * f.norm(), "twist {twist}: {got} vs {want}");
        }
        // Increment and Coulomb cap: f + k_s v_s dt, scaled back to μ F_C if longer.
        let v = unit(1.0);
        let cap = 2.0;
        let got = v3(tangential_contact::increment(r3(&f), 50.0, r3(&v), 1e-2, cap));
        let raw = f + v * (50.0 * 1e-2);
        let want = if raw.norm() > cap { raw * (cap / raw.norm()) } else { raw };
        assert!((got - want).norm() < 1e-13 * want.norm().max(1.0));
    }
}

#[test]
fn implicit_film_step_is_the_memo_quadratic() {
    let (k, k_eps, eps, nu) = (1e4, 1e4, 0.02, 1.5 * PI);
    let law = FilmLaw { k, k_eps, eps, nu };
    let th = Theta { theta: 1.0, inv_theta: 1.0, euler: true, all_euler: true };
    for &(u0, g) in &[(0.05, 0.04), (0.03, 0.01), (0.015, 0.0), (0.01, -0.02), (0.021, -0.05), (0.5, 0.6)] {
        for &dt in &[1e-5, 1e-3, 1e-2] {
            let got = law.step_implicit(u0, 0.0, g, &th, 1.0 / dt).u;
            // The status the law settles on (force once): that of u₀, or the other one if the root crosses ε.
            let first = film_step(k, k_eps, eps, nu, u0, g, dt, u0 < eps);
            let want =
                if (first < eps) != (u0 < eps) { film_step(k, k_eps, eps, nu, u0, g, dt, u0 >= eps) } else { first };
            // The school formula loses digits to cancellation when 4 qa u₀ ≪ qb²: 1e-7 relative.
            assert!(rel(got, want) < 1e-7, "u0 {u0}, g {g}, dt {dt}: {got} vs {want}");
        }
    }
}
