//! Tangential (asperity) contact force: incremental spring with Coulomb cap,
//! Eqs. 4–5 of Chèvremont et al. (2019), after Cundall & Strack.
//!
//! `dF_s/dt = k_s v_s + Ω^C × F_s`, `|F_s| ≤ μ_m F_C`, where
//! - `k_s = (k_s/k_n)·k_n` (η γ̇ a), `v_s` the tangential relative velocity of
//!   particle 2's surface with respect to 1's at the contact point (a γ̇),
//! - `Ω^C` the spin of the pair: the rotation of `n` plus the mean spin of the
//!   two bodies about `n` (Eq. 4),
//! - `F_C` the asperity-contact normal force only, never the lubrication force
//!   (docs/model.md §2, as in Yade).
//!
//! `F_s` is the force on particle 1 (units η γ̇ a²): 2 moving past 1 drags 1 along.

use crate::real::{cross, dot, mul_add3, nmul_add3, scale, sel3, Real, R3};

/// 1/6 and 1/12 rounded, the Taylor coefficients of the twist's sine and cosine
/// (products instead of the divisions of model versions ≤ 5).
const SIXTH: f64 = 1.0 / 6.0;
const TWELFTH: f64 = 1.0 / 12.0;

/// Twists per step below this use the Taylor terms of sine and cosine.
const SMALL_TWIST: f64 = 1e-3;

/// Rotates the stored tangential force with the pair: the exact minimal rotation
/// taking `n_prev` to `n`, then a twist by `twist` radians about `n`
/// (`twist = dt · n·(ω₁+ω₂)/2`). The result is projected onto the plane ⊥ `n`
/// and rescaled to `|f|`, so a rigid rotation never changes the magnitude.
#[inline(always)]
pub(crate) fn rotate<V: Real>(f: R3<V>, n_prev: R3<V>, n: R3<V>, twist: V) -> R3<V> {
    let zero = V::splat(0.0);
    let one = V::splat(1.0);
    let mag2 = dot(f, f);
    // Rodrigues for the rotation n_prev → n: R v = v + k×v + k×(k×v)/(1+c), k = n_prev×n.
    let k = cross(n_prev, n);
    let c = dot(n_prev, n);
    let kv = cross(k, f);
    let tilted = mul_add3(cross(k, kv), one / (one + c), crate::real::add(f, kv));
    // Normal flipped by more than 120° in one step: no meaningful rotation.
    let r = sel3(c.gt(V::splat(-0.5)), tilted, f);
    // Twist about n (r ⊥ n): r cos φ + (n × r) sin φ. Per-step twists are
    // tiny (dt·ω ~ 1e-5): Taylor terms to O(φ⁴) are exact to rounding there
    // and avoid sin_cos in the hot loop.
    let t2 = twist * twist;
    let mut s = twist * t2.mul_add(V::splat(-SIXTH), one);
    let mut co = (V::splat(-0.5) * t2).mul_add(t2.mul_add(V::splat(-TWELFTH), one), one);
    let large = V::not(twist.abs().lt(V::splat(SMALL_TWIST)));
    if V::any(large) {
        s = V::sel(large, twist.map(f64::sin), s);
        co = V::sel(large, twist.map(f64::cos), co);
    }
    let twisted = mul_add3(cross(n, r), s, scale(r, co));
    let r = sel3(twist.ne(zero), twisted, r);
    let r = nmul_add3(n, dot(n, r), r);
    let m2 = dot(r, r);
    let r = sel3(m2.gt(zero), scale(r, (mag2 / m2).sqrt()), r);
    sel3(mag2.eq(zero), f, r)
}

/// Adds the elastic increment `k_s v_s dt` to the (already rotated) force and
/// caps it at `cap = μ_m F_C`, keeping its direction (sliding).
#[inline(always)]
pub(crate) fn increment<V: Real>(f_rot: R3<V>, ks: V, v_s: R3<V>, dt: V, cap: V) -> R3<V> {
    let f = mul_add3(v_s, ks * dt, f_rot);
    let m2 = dot(f, f);
    let capped = V::and(m2.gt(cap * cap), m2.gt(V::splat(0.0)));
    sel3(capped, scale(f, cap / m2.sqrt()), f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::laws::V3;
    use crate::real::{r3, v3};

    fn rot(f: V3, n0: V3, n: V3, twist: f64) -> V3 {
        v3(rotate(r3(&f), r3(&n0), r3(&n), twist))
    }

    fn inc(f: V3, ks: f64, v: V3, dt: f64, cap: f64) -> V3 {
        v3(increment(r3(&f), ks, r3(&v), dt, cap))
    }

    #[test]
    fn rotation_follows_the_normal_and_the_twist() {
        let f = V3::new(2.0, 0.0, 0.0);
        let n0 = V3::new(0.0, 1.0, 0.0);
        // Rotate the pair by 30° about z: n0 → n, and f must follow.
        let a = std::f64::consts::FRAC_PI_6;
        let n = V3::new(-a.sin(), a.cos(), 0.0);
        let r = rot(f, n0, n, 0.0);
        assert!((r - V3::new(2.0 * a.cos(), 2.0 * a.sin(), 0.0)).norm() < 1e-14, "{r}");
        // A pure twist of 90° about y = n0 takes x to −z (right-handed about +y).
        let r = rot(f, n0, n0, std::f64::consts::FRAC_PI_2);
        assert!((r - V3::new(0.0, 0.0, -2.0)).norm() < 1e-14, "{r}");
    }

    #[test]
    fn cap_keeps_direction() {
        let f = inc(V3::new(1.0, 0.0, 0.0), 10.0, V3::new(0.0, 0.0, 1.0), 0.1, 1.0);
        assert!((f.norm() - 1.0).abs() < 1e-15);
        assert!((f.x - f.z).abs() < 1e-15);
        let f = inc(V3::new(0.1, 0.0, 0.0), 10.0, V3::new(0.0, 0.0, 1.0), 0.01, 1.0);
        assert_eq!(f, V3::new(0.1, 0.0, 0.1));
    }
}
