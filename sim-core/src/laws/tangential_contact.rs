//! Tangential (asperity) contact force: incremental spring with Coulomb cap,
//! Eqs. 4–5 of Chèvremont et al. (2019), after Cundall & Strack.
//!
//! `dF_s/dt = k_s v_s + Ω^C × F_s`, `|F_s| ≤ μ_m F_C`, where
//! - `k_s = (k_s/k_n)·k_n` (η γ̇ a), `v_s` the tangential relative velocity of
//!   particle 2's surface with respect to 1's at the contact point (a γ̇),
//! - `Ω^C` the spin of the pair: the rotation of `n` plus the mean spin of the
//!   two bodies about `n` (Eq. 4),
//! - `F_C` the asperity-contact normal force only, never the lubrication force
//!   (memo §1, as in Yade).
//!
//! `F_s` is the force on particle 1 (units η γ̇ a²): 2 moving past 1 drags 1 along.

use super::{fused, V3};

/// 1/6 and 1/12 rounded, the Taylor coefficients of the twist's sine and cosine
/// (products instead of the divisions of model versions ≤ 5).
pub(crate) const SIXTH: f64 = 1.0 / 6.0;
pub(crate) const TWELFTH: f64 = 1.0 / 12.0;

/// Rotates the stored tangential force with the pair: the exact minimal rotation
/// taking `n_prev` to `n`, then a twist by `twist` radians about `n`
/// (`twist = dt · n·(ω₁+ω₂)/2`). The result is projected onto the plane ⊥ `n`
/// and rescaled to `|f|`, so a rigid rotation never changes the magnitude.
#[inline(always)]
pub(crate) fn rotate(f: V3, n_prev: V3, n: V3, twist: f64) -> V3 {
    let mag2 = fused::dot(&f, &f);
    if mag2 == 0.0 {
        return f;
    }
    // Rodrigues for the rotation n_prev → n: R v = v + k×v + k×(k×v)/(1+c), k = n_prev×n.
    let k = fused::cross(&n_prev, &n);
    let c = fused::dot(&n_prev, &n);
    let mut r = if c > -0.5 {
        let kv = fused::cross(&k, &f);
        fused::mul_add(&fused::cross(&k, &kv), 1.0 / (1.0 + c), &(f + kv))
    } else {
        // Normal flipped by more than 120° in one step: no meaningful rotation.
        f
    };
    // Twist about n (r ⊥ n): r cos φ + (n × r) sin φ.
    if twist != 0.0 {
        // Per-step twists are tiny (dt·ω ~ 1e-5): Taylor terms to O(φ⁴) are exact
        // to rounding there and avoid sin_cos in the hot loop.
        let (s, co) = if twist.abs() < 1e-3 {
            let t2 = twist * twist;
            (twist * t2.mul_add(-SIXTH, 1.0), (-0.5 * t2).mul_add(t2.mul_add(-TWELFTH, 1.0), 1.0))
        } else {
            twist.sin_cos()
        };
        r = fused::mul_add(&fused::cross(&n, &r), s, &(r * co));
    }
    r = fused::nmul_add(&n, fused::dot(&n, &r), &r);
    let m2 = fused::dot(&r, &r);
    if m2 > 0.0 {
        r * (mag2 / m2).sqrt()
    } else {
        r
    }
}

/// Adds the elastic increment `k_s v_s dt` to the (already rotated) force and
/// caps it at `cap = μ_m F_C`, keeping its direction (sliding).
#[inline(always)]
pub(crate) fn increment(f_rot: V3, ks: f64, v_s: V3, dt: f64, cap: f64) -> V3 {
    let f = fused::mul_add(&v_s, ks * dt, &f_rot);
    let m2 = fused::dot(&f, &f);
    if m2 > cap * cap {
        if m2 > 0.0 {
            f * (cap / m2.sqrt())
        } else {
            f
        }
    } else {
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_follows_the_normal_and_the_twist() {
        let f = V3::new(2.0, 0.0, 0.0);
        let n0 = V3::new(0.0, 1.0, 0.0);
        // Rotate the pair by 30° about z: n0 → n, and f must follow.
        let a = std::f64::consts::FRAC_PI_6;
        let n = V3::new(-a.sin(), a.cos(), 0.0);
        let r = rotate(f, n0, n, 0.0);
        assert!((r - V3::new(2.0 * a.cos(), 2.0 * a.sin(), 0.0)).norm() < 1e-14, "{r}");
        // A pure twist of 90° about y = n0 takes x to −z (right-handed about +y).
        let r = rotate(f, n0, n0, std::f64::consts::FRAC_PI_2);
        assert!((r - V3::new(0.0, 0.0, -2.0)).norm() < 1e-14, "{r}");
    }

    #[test]
    fn cap_keeps_direction() {
        let f = increment(V3::new(1.0, 0.0, 0.0), 10.0, V3::new(0.0, 0.0, 1.0), 0.1, 1.0);
        assert!((f.norm() - 1.0).abs() < 1e-15);
        assert!((f.x - f.z).abs() < 1e-15);
        let f = increment(V3::new(0.1, 0.0, 0.0), 10.0, V3::new(0.0, 0.0, 1.0), 0.01, 1.0);
        assert_eq!(f, V3::new(0.1, 0.0, 0.1));
    }
}
