//! Vector operations of the scalar laws with fused multiply–adds (one
//! rounding per `a·b + c`), in the one order the batched kernel
//! ([`super::batch`]) repeats lane by lane, so that both give the same bits
//! (since model version 6; plain products and sums before).
//!
//! `f64::mul_add` is one instruction where the code is compiled with FMA (the
//! batched kernel's AVX2 and AVX-512 paths); elsewhere it is libm's `fma`,
//! exact but a call, which only the scalar fallback lanes and the unbatched
//! test schemes pay.

use super::V3;

/// a·b = a_z b_z + (a_y b_y + a_x b_x), two fused steps.
#[inline(always)]
pub fn dot(a: &V3, b: &V3) -> f64 {
    a.z.mul_add(b.z, a.y.mul_add(b.y, a.x * b.x))
}

/// a × b, each component `a_i b_j − (a_j b_i)` with one fused step
/// (nalgebra's component order).
#[inline(always)]
pub fn cross(a: &V3, b: &V3) -> V3 {
    V3::new(a.y.mul_add(b.z, -(a.z * b.y)), a.z.mul_add(b.x, -(a.x * b.z)), a.x.mul_add(b.y, -(a.y * b.x)))
}

/// a s + c, fused per component.
#[inline(always)]
pub fn mul_add(a: &V3, s: f64, c: &V3) -> V3 {
    V3::new(a.x.mul_add(s, c.x), a.y.mul_add(s, c.y), a.z.mul_add(s, c.z))
}

/// a s − c, fused per component.
#[inline(always)]
pub fn mul_sub(a: &V3, s: f64, c: &V3) -> V3 {
    V3::new(a.x.mul_add(s, -c.x), a.y.mul_add(s, -c.y), a.z.mul_add(s, -c.z))
}

/// c − a s, fused per component.
#[inline(always)]
pub fn nmul_add(a: &V3, s: f64, c: &V3) -> V3 {
    V3::new((-a.x).mul_add(s, c.x), (-a.y).mul_add(s, c.y), (-a.z).mul_add(s, c.z))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fused forms agree with the plain ones to rounding, and round once
    /// where the plain ones round twice.
    #[test]
    fn fused_forms_are_the_plain_ones_rounded_once() {
        let (a, b, c) = (V3::new(1.5, -2.0, 0.25), V3::new(-0.5, 3.0, 8.0), V3::new(0.1, 0.2, -0.3));
        assert!((dot(&a, &b) - a.dot(&b)).abs() <= 4.0 * f64::EPSILON * 10.0);
        assert!((cross(&a, &b) - a.cross(&b)).norm() <= 1e-14);
        assert!((mul_add(&a, 0.3, &c) - (a * 0.3 + c)).norm() <= 1e-15);
        assert!((mul_sub(&a, 0.3, &c) - (a * 0.3 - c)).norm() <= 1e-15);
        assert!((nmul_add(&a, 0.3, &c) - (c - a * 0.3)).norm() <= 1e-15);
        // (1 + 2⁻³⁰)² − 1 − 2⁻²⁹ = 2⁻⁶⁰: lost by the plain product, kept by the fused one.
        let e = 2f64.powi(-30);
        let x = V3::new(1.0 + e, 0.0, 0.0);
        let one = V3::new(1.0 + 2.0 * e, 0.0, 0.0);
        assert_eq!(mul_sub(&x, 1.0 + e, &one).x, 2f64.powi(-60));
        assert_eq!((x * (1.0 + e) - one).x, 0.0);
    }
}
