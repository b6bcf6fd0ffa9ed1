//! Exact predicates: orientation (from the `robust` crate, Shewchuk's adaptive
//! orient3d) and the power test (ours: a floating-point filter with an exact
//! expansion-arithmetic fallback and symbolic perturbation of the lifts).
//!
//! Conventions. `orient(a, b, c, d)` is Shewchuk's
//! det[a − d; b − d; c − d] = det[[x, y, z, 1]] of the rows a, b, c, d; a
//! tetrahedron is *positive* when it is > 0. The power test of q against the
//! positive tetrahedron (a, b, c, d) is the sign of the 5 × 5 determinant
//! D = det[[x, y, z, h, 1]] of the rows a, b, c, d, q with the lift
//! h = |x|² − w (w the weight, r² here). Translating by q gives the 4 × 4 form
//! D = det[p_i − q, |p_i − q|² − w_i + w_q] (i = a, b, c, d), which for w = 0 is
//! Shewchuk's insphere. D > 0: the lifted q lies below the hyperplane of the
//! lifted tetrahedron, i.e. q's power distance to the tetrahedron's orthogonal
//! sphere is negative: q is *in conflict* and the tetrahedron is not regular.
//!
//! Filter: each entry is computed with an absolute error ≤ 4u of its
//! magnitude bound (|p_i − q| per coordinate, |p_i − q|² + |w_i| + |w_q| for the
//! lift; u = 2⁻⁵³), so the computed determinant is within ~30u of the
//! permanent P of those bounds (the sum of the 24 products' magnitudes, the
//! form of Shewchuk's insphere bound, 16u P); the filter accepts
//! |D̃| > 24 · 10⁻¹³ min(Π_k max_i b_ik, Π_i max_k b_ik) ≥ 10⁻¹³ P (≈ 450u P;
//! b_ik the bound of entry (i, k): each of the 24 products takes one entry
//! per row and per column, so it is at most the product of the columns'
//! largest bounds, and of the rows') and otherwise evaluates D exactly with non-overlapping
//! expansions (Shewchuk 1997: two-sum, two-product by fused multiply-add,
//! zero-eliminating sum and scale).
//!
//! Symbolic perturbation (simulation of simplicity): the lift of point k is
//! h_k + ε^(f(key_k)) with f decreasing in the key, so the point with the
//! largest key is perturbed most. When D = 0 exactly, the sign is that of
//! ∂D/∂h_k = (−1)^(k+4) orient(the other four, in order) for the largest key k
//! with a non-zero cofactor (1-based rows). The cofactor of q is
//! −orient(a, b, c, d) ≠ 0, so the cascade always ends. The result is the exact
//! power test of a perturbed weighted set in general position: never zero.

use robust::Coord3D;

/// Point type of the predicates.
pub type P3 = [f64; 3];

#[inline]
fn c3(p: &P3) -> Coord3D<f64> {
    Coord3D { x: p[0], y: p[1], z: p[2] }
}

/// Exact sign-correct orientation det[a − d; b − d; c − d] (Shewchuk's orient3d).
#[inline]
pub fn orient(a: &P3, b: &P3, c: &P3, d: &P3) -> f64 {
    robust::orient3d(c3(a), c3(b), c3(c), c3(d))
}

/// Floating-point value of the power determinant and its error bound.
#[inline]
pub(crate) fn power_filter(p: [&P3; 4], w: [f64; 4], q: &P3, wq: f64) -> (f64, f64) {
    let pp: [[f64; 4]; 4] = std::array::from_fn(|i| [p[i][0], p[i][1], p[i][2], w[i]]);
    power_filter_packed(std::array::from_fn(|i| &pp[i]), &[q[0], q[1], q[2], wq])
}

/// [`power_filter`] of points packed as (x, y, z, w).
#[inline]
pub(crate) fn power_filter_packed(p: [&[f64; 4]; 4], q: &[f64; 4]) -> (f64, f64) {
    let (w, wq): ([f64; 4], f64) = (std::array::from_fn(|i| p[i][3]), q[3]);
    let mut m = [[0.0; 4]; 4];
    let mut col = [0.0f64; 4];
    let mut row = 1.0f64;
    let wq_abs = wq.abs();
    for i in 0..4 {
        let dx = p[i][0] - q[0];
        let dy = p[i][1] - q[1];
        let dz = p[i][2] - q[2];
        let s = dx * dx + dy * dy + dz * dz;
        m[i] = [dx, dy, dz, s - (w[i] - wq)];
        let h = s + w[i].abs() + wq_abs;
        col[0] = col[0].max(dx.abs());
        col[1] = col[1].max(dy.abs());
        col[2] = col[2].max(dz.abs());
        col[3] = col[3].max(h);
        row *= dx.abs().max(dy.abs()).max(dz.abs()).max(h);
    }
    // Each of the 24 products of the permanent P of the entries' bounds takes
    // one entry per row and per column, so it is at most the product of the
    // columns' largest bounds and at most the product of the rows' largest
    // (the latter is tight when one point is far, e.g. a bounding dummy).
    (det4(&m), 24e-13 * (col[0] * col[1] * col[2] * col[3]).min(row))
}

#[inline]
fn det3(a: &[f64; 4], b: &[f64; 4], c: &[f64; 4]) -> f64 {
    a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])
}

/// det of the 4 × 4 matrix, expanded along the last column.
#[inline]
fn det4(m: &[[f64; 4]; 4]) -> f64 {
    -m[0][3] * det3(&m[1], &m[2], &m[3]) + m[1][3] * det3(&m[0], &m[2], &m[3]) - m[2][3] * det3(&m[0], &m[1], &m[3])
        + m[3][3] * det3(&m[0], &m[1], &m[2])
}

/// Sign (−1, 0, 1) of the exact power determinant D, without perturbation.
pub fn power_exact_sign(p: [&P3; 4], w: [f64; 4], q: &P3, wq: f64) -> i32 {
    let mut rows: Vec<[Vec<f64>; 4]> = Vec::with_capacity(4);
    for i in 0..4 {
        let d: [Vec<f64>; 3] = std::array::from_fn(|k| {
            let (x, y) = two_sum(p[i][k], -q[k]);
            zeroelim(vec![y, x])
        });
        let mut h = vec![];
        for dk in &d {
            h = sum(&h, &mul(dk, dk));
        }
        let (s, e) = two_sum(wq, -w[i]);
        h = sum(&h, &zeroelim(vec![e, s]));
        let [dx, dy, dz] = d;
        rows.push([dx, dy, dz, h]);
    }
    let minor = |a: usize, b: usize, c: usize| -> Vec<f64> {
        let (ra, rb, rc) = (&rows[a], &rows[b], &rows[c]);
        let t1 = mul(&ra[0], &sum(&mul(&rb[1], &rc[2]), &neg(&mul(&rb[2], &rc[1]))));
        let t2 = mul(&ra[1], &sum(&mul(&rb[0], &rc[2]), &neg(&mul(&rb[2], &rc[0]))));
        let t3 = mul(&ra[2], &sum(&mul(&rb[0], &rc[1]), &neg(&mul(&rb[1], &rc[0]))));
        sum(&sum(&t1, &neg(&t2)), &t3)
    };
    let d0 = neg(&mul(&rows[0][3], &minor(1, 2, 3)));
    let d1 = mul(&rows[1][3], &minor(0, 2, 3));
    let d2 = neg(&mul(&rows[2][3], &minor(0, 1, 3)));
    let d3 = mul(&rows[3][3], &minor(0, 1, 2));
    let total = sum(&sum(&d0, &d1), &sum(&d2, &d3));
    match total.last() {
        Some(&x) if x > 0.0 => 1,
        Some(&x) if x < 0.0 => -1,
        _ => 0,
    }
}

/// Power test with symbolic perturbation: `true` when q is in conflict with the
/// positive tetrahedron (a, b, c, d) (see the module docs). `keys` order the
/// perturbations: keys of a, b, c, d and then q; they must be distinct.
#[inline]
pub fn in_conflict(p: [&P3; 4], w: [f64; 4], q: &P3, wq: f64, keys: [u64; 5]) -> bool {
    in_conflict_with(p, w, q, wq, || keys)
}

/// [`in_conflict`] with the keys asked for only when the filter abstains.
#[inline]
pub fn in_conflict_with(p: [&P3; 4], w: [f64; 4], q: &P3, wq: f64, keys: impl FnOnce() -> [u64; 5]) -> bool {
    let (d, bound) = power_filter(p, w, q, wq);
    if d > bound {
        return true;
    }
    if d < -bound {
        return false;
    }
    exact_conflict(p, w, q, wq, keys())
}

/// The exact path of [`in_conflict`] (kept out of line: it is rare).
#[inline(never)]
pub(crate) fn exact_conflict(p: [&P3; 4], w: [f64; 4], q: &P3, wq: f64, keys: [u64; 5]) -> bool {
    match power_exact_sign(p, w, q, wq) {
        1 => true,
        -1 => false,
        _ => perturbed_sign(p, q, keys) > 0,
    }
}

/// Sign of D for the perturbed lifts when D = 0 (module docs).
fn perturbed_sign(p: [&P3; 4], q: &P3, keys: [u64; 5]) -> i32 {
    let rows: [&P3; 5] = [p[0], p[1], p[2], p[3], q];
    let mut order = [0usize, 1, 2, 3, 4];
    order.sort_unstable_by(|&x, &y| keys[y].cmp(&keys[x]));
    for &k in &order {
        let rest: Vec<&P3> = (0..5).filter(|&i| i != k).map(|i| rows[i]).collect();
        let o = orient(rest[0], rest[1], rest[2], rest[3]);
        if o != 0.0 {
            // (−1)^(k+4) with 1-based k = k0 + 1: (−1)^(k0+5) = −(−1)^k0.
            let s = if k % 2 == 0 { -1.0 } else { 1.0 };
            return if s * o > 0.0 { 1 } else { -1 };
        }
    }
    unreachable!("the tetrahedron (a, b, c, d) is not flat, so q's cofactor is non-zero")
}

// ---- expansion arithmetic (Shewchuk 1997), components in increasing magnitude ----

#[inline]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let x = a + b;
    let bv = x - a;
    let av = x - bv;
    (x, (a - av) + (b - bv))
}

#[inline]
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let x = a * b;
    (x, a.mul_add(b, -x))
}

fn zeroelim(e: Vec<f64>) -> Vec<f64> {
    e.into_iter().filter(|&x| x != 0.0).collect()
}

/// e + f (fast-expansion-sum with zero elimination, Shewchuk's Theorem 13:
/// merge by magnitude, then one two-sum chain).
fn sum(e: &[f64], f: &[f64]) -> Vec<f64> {
    let mut g = Vec::with_capacity(e.len() + f.len());
    let (mut i, mut j) = (0, 0);
    while i < e.len() && j < f.len() {
        if e[i].abs() <= f[j].abs() {
            g.push(e[i]);
            i += 1;
        } else {
            g.push(f[j]);
            j += 1;
        }
    }
    g.extend_from_slice(&e[i..]);
    g.extend_from_slice(&f[j..]);
    if g.len() < 2 {
        g.retain(|&x| x != 0.0);
        return g;
    }
    let mut h = Vec::with_capacity(g.len());
    let mut q = g[0];
    for &x in &g[1..] {
        let (s, err) = two_sum(q, x);
        if err != 0.0 {
            h.push(err);
        }
        q = s;
    }
    if q != 0.0 {
        h.push(q);
    }
    h
}

/// e · b (scale-expansion with zero elimination).
fn scale(e: &[f64], b: f64) -> Vec<f64> {
    let mut h = Vec::with_capacity(2 * e.len());
    if e.is_empty() || b == 0.0 {
        return h;
    }
    let (mut q, hh) = two_prod(e[0], b);
    if hh != 0.0 {
        h.push(hh);
    }
    for &x in &e[1..] {
        let (p1, p0) = two_prod(x, b);
        let (s, hh) = two_sum(q, p0);
        if hh != 0.0 {
            h.push(hh);
        }
        // Fast two-sum: |p1| ≥ |s|.
        let nq = p1 + s;
        let hh = s - (nq - p1);
        if hh != 0.0 {
            h.push(hh);
        }
        q = nq;
    }
    if q != 0.0 {
        h.push(q);
    }
    h
}

/// e · f.
fn mul(e: &[f64], f: &[f64]) -> Vec<f64> {
    let mut h = vec![];
    for &x in f {
        h = sum(&h, &scale(e, x));
    }
    h
}

fn neg(e: &[f64]) -> Vec<f64> {
    e.iter().map(|x| -x).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uniform deviates in [0, 1) (xorshift64).
    fn uniform(mut s: u64) -> impl FnMut() -> f64 {
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn exact_sign_matches_insphere_for_zero_weights() {
        let mut r = uniform(12345);
        for _ in 0..2000 {
            let mut p: Vec<P3> = (0..5).map(|_| [r(), r(), r()]).collect();
            if orient(&p[0], &p[1], &p[2], &p[3]) < 0.0 {
                p.swap(0, 1);
            }
            let want = robust::insphere(c3(&p[0]), c3(&p[1]), c3(&p[2]), c3(&p[3]), c3(&p[4]));
            let got = power_exact_sign([&p[0], &p[1], &p[2], &p[3]], [0.0; 4], &p[4], 0.0);
            assert_eq!(got, want.signum() as i32);
            let (f, b) = power_filter([&p[0], &p[1], &p[2], &p[3]], [0.0; 4], &p[4], 0.0);
            assert!(f.abs() <= b || f.signum() as i32 == got);
        }
    }

    #[test]
    fn cospherical_point_is_decided_by_its_key() {
        // Unit cube corners: the fifth corner lies on the sphere of the first four.
        let p: [P3; 5] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 1.0]];
        let (a, b, c, d) = if orient(&p[0], &p[1], &p[2], &p[3]) > 0.0 { (0, 1, 2, 3) } else { (1, 0, 2, 3) };
        let t = [&p[a], &p[b], &p[c], &p[d]];
        assert_eq!(power_exact_sign(t, [0.0; 4], &p[4], 0.0), 0);
        // q perturbed most (largest key): its lift goes up, so it is not in conflict.
        assert!(!in_conflict(t, [0.0; 4], &p[4], 0.0, [0, 1, 2, 3, 9]));
        // A weight tips it either way, exactly.
        assert!(in_conflict(t, [0.0; 4], &p[4], 1e-300, [0, 1, 2, 3, 9]));
        assert!(!in_conflict(t, [0.0; 4], &p[4], -1e-300, [0, 1, 2, 3, 9]));
    }

    #[test]
    fn filter_never_contradicts_the_exact_sign_near_degeneracy() {
        // Near-cospherical points (on a sphere in floating point, large offset)
        // and weights that nearly cancel the lift: the filter must either
        // abstain or agree with the exact sign.
        let mut r = uniform(99);
        let (mut abstained, mut zero) = (0, 0);
        for k in 0..20000 {
            let c = [1e3 * r(), -7e2 * r(), 3.0];
            let mut pt = || {
                let (t, f) = (std::f64::consts::TAU * r(), (2.0 * r() - 1.0).acos());
                [c[0] + 2.0 * f.sin() * t.cos(), c[1] + 2.0 * f.sin() * t.sin(), c[2] + 2.0 * f.cos()]
            };
            let mut p: Vec<P3> = (0..5).map(|_| pt()).collect();
            if k % 2 == 0 {
                p[4] = [c[0] + 0.5 * (r() - 0.5), c[1], c[2]];
            }
            if orient(&p[0], &p[1], &p[2], &p[3]) < 0.0 {
                p.swap(0, 1);
            }
            let mut w = [0.0; 4];
            let mut wq = 0.0;
            if k % 2 == 0 {
                // q near the centre: lift |q − c|² − 4 ≈ −4, so weight q by ≈ −4.
                let dq = [p[4][0] - c[0], p[4][1] - c[1], p[4][2] - c[2]];
                wq = dq[0] * dq[0] + dq[1] * dq[1] + dq[2] * dq[2] - 4.0;
                w = [1e-3 * r(), 0.0, 0.0, 0.0];
            }
            let t = [&p[0], &p[1], &p[2], &p[3]];
            let exact = power_exact_sign(t, w, &p[4], wq);
            let (f, b) = power_filter(t, w, &p[4], wq);
            if f.abs() <= b {
                abstained += 1;
            } else {
                assert_eq!(f.signum() as i32, exact, "case {k}");
            }
            zero += (exact == 0) as usize;
        }
        assert!(abstained > 0, "the cases never reached the exact path");
        assert!(zero < 20000);
    }
}
