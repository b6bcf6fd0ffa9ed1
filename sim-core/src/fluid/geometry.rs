//! Geometry of the pores and their facets (Catalano, Chareyre & Barthélémy
//! 2014; Chareyre et al. 2012): tetrahedron volumes and their gradients, solid
//! angles, and the hydraulic data of one facet. Lengths in a, areas in a²,
//! volumes in a³.

use crate::state::V3;

/// Signed volume (x₁ − x₀)·((x₂ − x₀) × (x₃ − x₀)) / 6 of a tetrahedron.
#[inline]
pub fn signed_volume(x: &[V3; 4]) -> f64 {
    (x[1] - x[0]).dot(&(x[2] - x[0]).cross(&(x[3] - x[0]))) / 6.0
}

/// ∂V/∂x_k of [`signed_volume`] for k = 0..3: ⅓ of the area vector of the face
/// opposite k, pointing towards k (for a positively oriented tetrahedron). They
/// sum to zero, and Σ x_k × ∂V/∂x_k = 0, so a rigid translation or rotation of
/// the four vertices leaves V unchanged to first order.
#[inline]
pub fn volume_gradients(x: &[V3; 4]) -> [V3; 4] {
    let (a, b, c) = (x[1] - x[0], x[2] - x[0], x[3] - x[0]);
    let g1 = b.cross(&c) / 6.0;
    let g2 = c.cross(&a) / 6.0;
    let g3 = a.cross(&b) / 6.0;
    [-(g1 + g2 + g3), g1, g2, g3]
}

/// Solid angle [sr] at `o` of the triangle (a, b, c), Van Oosterom & Strackee
/// (1983): tan(Ω/2) = |A·(B×C)| / (|A||B||C| + (A·B)|C| + (A·C)|B| + (B·C)|A|),
/// with `atan2`, so that Ω ∈ [0, 2π) also when the denominator is negative.
#[inline]
pub fn solid_angle(o: &V3, a: &V3, b: &V3, c: &V3) -> f64 {
    let (a, b, c) = (a - o, b - o, c - o);
    let (la, lb, lc) = (a.norm(), b.norm(), c.norm());
    let num = a.dot(&b.cross(&c)).abs();
    let den = la * lb * lc + a.dot(&b) * lc + a.dot(&c) * lb + b.dot(&c) * la;
    2.0 * num.atan2(den)
}

/// The hydraulic data of one facet (triangle x₀ x₁ x₂ of spheres of radii r,
/// between the pores of power centres c_i and c_j).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Facet {
    /// Area of the triangle of the centres, A_tri.
    pub area: f64,
    /// Its unit normal, oriented by (x₁ − x₀) × (x₂ − x₀).
    pub normal: V3,
    /// Fluid area A^f = |A_tri − Σ_k ½ r_k² θ_k + S₀| (S₀: the first disk segment
    /// that overshoots the opposite edge, added back).
    pub fluid_area: f64,
    /// Disk sectors ½ r_k² θ_k of the three spheres in the triangle.
    pub sectors: [f64; 3],
    /// Wetted solid area of each sphere in the bipyramid Θ (base: the
    /// triangle, apices c_i, c_j): χ_k = r_k² (Ω′_k + Ω″_k).
    pub wetted: [f64; 3],
    /// Void volume of Θ: |Θ| − Σ_k (r_k³/3)(Ω′_k + Ω″_k) (negative when the
    /// spheres overlap much; see [`Facet::conductance`]).
    pub void: f64,
    /// Distance between the pore centres, L = |c_i − c_j|.
    pub length: f64,
}

/// Interior angle at `p` of the triangle (p, q, s).
#[inline]
fn angle(p: &V3, q: &V3, s: &V3) -> f64 {
    let (u, v) = (q - p, s - p);
    u.cross(&v).norm().atan2(u.dot(&v))
}

impl Facet {
    /// The data of the facet x (radii r) between pore centres `ci` and `cj`.
    pub fn new(x: &[V3; 3], r: &[f64; 3], ci: &V3, cj: &V3) -> Facet {
        let s = (x[1] - x[0]).cross(&(x[2] - x[0]));
        let area = 0.5 * s.norm();
        let normal = if area > 0.0 { s / (2.0 * area) } else { V3::zeros() };
        let theta = [angle(&x[0], &x[1], &x[2]), angle(&x[1], &x[2], &x[0]), angle(&x[2], &x[0], &x[1])];
        let sectors: [f64; 3] = std::array::from_fn(|k| 0.5 * r[k] * r[k] * theta[k]);
        // The first disk that reaches past the opposite edge: the segment beyond
        // it was subtracted with the sector but lies outside the triangle.
        let mut overshoot = 0.0;
        for k in 0..3 {
            let (p, q) = (x[(k + 1) % 3], x[(k + 2) % 3]);
            let e = q - p;
            let l = e.norm();
            if l == 0.0 {
                continue;
            }
            let d = (x[k] - p).cross(&e).norm() / l;
            if r[k] > d {
                overshoot = r[k] * r[k] * (d / r[k]).acos() - d * (r[k] * r[k] - d * d).sqrt();
                break;
            }
        }
        let fluid_area = (area - sectors.iter().sum::<f64>() + overshoot).abs();
        let theta_vol = (s.dot(&(ci - cj)) / 6.0).abs();
        let mut void = theta_vol;
        let mut wetted = [0.0; 3];
        for k in 0..3 {
            let (k1, k2) = (x[(k + 1) % 3], x[(k + 2) % 3]);
            let omega = solid_angle(&x[k], &k1, ci, cj) + solid_angle(&x[k], &k2, ci, cj);
            wetted[k] = r[k] * r[k] * omega;
            void -= r[k].powi(3) / 3.0 * omega;
        }
        Facet { area, normal, fluid_area, sectors, wetted, void, length: (ci - cj).norm() }
    }

    /// Hydraulic radius R_h = void / Σχ (0 when the void is not positive).
    pub fn hydraulic_radius(&self) -> f64 {
        let chi: f64 = self.wetted.iter().sum();
        if chi > 0.0 && self.void > 0.0 {
            self.void / chi
        } else {
            0.0
        }
    }

    /// Poiseuille conductance g = m A^f R_h² / (2 η L) [a³/(η γ̇ · 1/γ̇) = a³ per
    /// (ηγ̇ · 1/γ̇)], with L floored at `l_min` (Yade's `minPermLength`: coincident
    /// pore centres of cospherical vertices); returns (g, whether it needed the floor
    /// or had no positive void).
    pub fn conductance(&self, eta: f64, m: f64, l_min: f64) -> (f64, bool) {
        let r = self.hydraulic_radius();
        let degenerate = self.length < l_min || r == 0.0 || !self.length.is_finite();
        let l = if self.length.is_finite() { self.length.max(l_min) } else { f64::INFINITY };
        (m * self.fluid_area * r * r / (2.0 * eta * l), degenerate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn solid_angles_of_an_octant_and_a_half_space() {
        let o = V3::zeros();
        let (x, y, z) = (V3::x(), V3::y(), V3::z());
        assert!((solid_angle(&o, &x, &y, &z) - PI / 2.0).abs() < 1e-12);
        // A large triangle around the apex, nearly flat: close to 2π.
        let t = solid_angle(
            &V3::new(0.0, 0.0, 1e-6),
            &V3::new(1e3, 0.0, 0.0),
            &V3::new(-5e2, 8.7e2, 0.0),
            &V3::new(-5e2, -8.7e2, 0.0),
        );
        assert!((t - 2.0 * PI).abs() < 1e-3, "{t}");
    }

    #[test]
    fn volume_gradients_match_finite_differences_and_are_rigid_invariant() {
        let x = [V3::new(0.1, 0.2, -0.3), V3::new(2.0, 0.1, 0.2), V3::new(0.3, 1.9, 0.1), V3::new(0.2, 0.4, 2.2)];
        let g = volume_gradients(&x);
        let h = 1e-6;
        for k in 0..4 {
            for d in 0..3 {
                let (mut p, mut m) = (x, x);
                p[k][d] += h;
                m[k][d] -= h;
                let fd = (signed_volume(&p) - signed_volume(&m)) / (2.0 * h);
                assert!((fd - g[k][d]).abs() < 1e-8, "{k} {d}");
            }
        }
        let sum: V3 = g.iter().sum();
        let torque: V3 = (0..4).map(|k| x[k].cross(&g[k])).sum();
        assert!(sum.norm() < 1e-14 && torque.norm() < 1e-14);
    }

    /// Three equal touching spheres: A^f = A_tri − πr²/2 (the memo's hand case),
    /// and the bipyramid's void and wetted area against a direct count.
    #[test]
    fn facet_of_three_touching_spheres_by_hand() {
        let r = 1.0;
        let x = [V3::new(0.0, 0.0, 0.0), V3::new(2.0, 0.0, 0.0), V3::new(1.0, 3f64.sqrt(), 0.0)];
        let c = V3::new(1.0, 1.0 / 3f64.sqrt(), 0.0);
        let h = 0.8;
        let (ci, cj) = (c + V3::z() * h, c - V3::z() * h);
        let f = Facet::new(&x, &[r; 3], &ci, &cj);
        let a_tri = 3f64.sqrt() * r * r;
        assert!((f.area - a_tri).abs() < 1e-12);
        assert!((f.fluid_area - (a_tri - PI * r * r / 2.0)).abs() < 1e-12);
        assert!((f.length - 2.0 * h).abs() < 1e-12);
        // |Θ| = 2 · A_tri h / 3; each sphere's solid angle in Θ by symmetry is the
        // same, and the three together with the void fill Θ.
        let theta = 2.0 * a_tri * h / 3.0;
        let omega: f64 = f.wetted[0] / (r * r);
        assert!((f.wetted[0] - f.wetted[1]).abs() < 1e-12 && (f.wetted[1] - f.wetted[2]).abs() < 1e-12);
        assert!((f.void - (theta - 3.0 * omega * r.powi(3) / 3.0)).abs() < 1e-12);
        // The bipyramid's opening at a vertex is at most the 60° wedge of the
        // triangle's angle: 4π · 60°/360°.
        assert!(omega > 0.0 && omega < 4.0 * PI / 6.0 + 1e-12, "{omega}");
        let (g, degenerate) = f.conductance(1.0, 1.0, 1e-6);
        let rh = f.void / (3.0 * omega * r * r);
        assert!(!degenerate);
        assert!((g - f.fluid_area * rh * rh / (2.0 * 2.0 * h)).abs() < 1e-14);
    }

    /// Small spheres: the void tends to |Θ| and the fluid area to A_tri.
    #[test]
    fn point_like_spheres_leave_the_whole_bipyramid_to_the_fluid() {
        let x = [V3::new(0.0, 0.0, 0.0), V3::new(2.0, 0.0, 0.0), V3::new(0.5, 1.7, 0.0)];
        let (ci, cj) = (V3::new(0.8, 0.6, 0.7), V3::new(0.9, 0.5, -0.9));
        let f = Facet::new(&x, &[1e-4; 3], &ci, &cj);
        let theta = (x[1] - x[0]).cross(&(x[2] - x[0])).dot(&(ci - cj)).abs() / 6.0;
        assert!((f.void - theta).abs() < 1e-9 * theta);
        assert!((f.fluid_area - f.area).abs() < 1e-7);
    }
}
