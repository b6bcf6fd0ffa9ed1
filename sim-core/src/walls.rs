//! Walls that grip (`walls = "slab"`, the default): each plate is a frozen slab cut from a
//! random dense packing of the same polydisperse spheres as the suspension, the
//! paper's "additional layers of spheres of the same size which play the role of
//! rough and rigid plates" (§II D).
//!
//! The parent packing fills a box that is periodic in x, y and z (L_x × L_box × L_z
//! with the cell's L_x, L_z), so that no plane of it is special: spheres are
//! placed at random at φ = [`SLAB_PHI`] and their overlaps relaxed away
//! ([`relax`]). The bottom wall takes the centres in one band of height t
//! (`wall_thickness`), the top wall those in another band of the same box; each
//! band is moved so that its face towards the suspension lies on the plate's
//! reference plane (`Cell::y_bottom`, `Cell::y_top`). A face is a cut through a
//! bulk random packing: surface spheres stand out by up to one radius and the
//! holes between them are as deep, so that the first layer of mobile spheres sits
//! in them and moves with the wall, where the lattice plate's nearly flat face
//! lets it slide.
//!
//! Wall spheres never interact with each other (the pair stage skips plate–plate
//! pairs), so the small overlaps the relaxation leaves inside a slab are harmless.

use crate::rng::Rng;
use crate::sizes::radii;
use crate::state::{self, Cell, Kind, Particles, V3};

/// Solid fraction of the parent packing: dense, random, below random close
/// packing (0.64) so that the overlap relaxation converges.
pub const SLAB_PHI: f64 = 0.60;

/// Default thickness of the band of slab centres (units of a): two diameters,
/// so that every centre within the reach of the mobile spheres' lubrication
/// (2 r + cutoff ≤ 4.5a from the face) belongs to the wall.
pub const SLAB_THICKNESS: f64 = 4.0;

pub use crate::params::SLAB_EXCLUSION;

/// Largest overlap (units of a) the relaxation leaves between two slab spheres.
pub const RELAX_TOLERANCE: f64 = 0.01;

/// Most relaxation sweeps before the packing is taken as it is.
pub const RELAX_SWEEPS: usize = 4000;

/// Adds both slab walls to `parts`: the bottom one's centres in
/// [y_bottom − t, y_bottom), the top one's in [y_top, y_top + t).
/// Radii have unit mean and relative spread `poly`, like the suspension's.
pub fn add_slabs(parts: &mut Particles, cell: &Cell, thickness: f64, poly: f64, rng: &mut Rng) {
    // Two bands of height t with a 1a spacer, in a box periodic in y.
    let ly = 2.0 * (thickness + 1.0);
    let spheres = dense_packing(cell.lx, ly, cell.lz, poly, rng);
    let top_from = thickness + 1.0;
    for (mut x, r) in spheres.iter().copied() {
        let kind = if x.y < thickness {
            x.y += cell.y_bottom - thickness;
            Kind::Bottom
        } else if x.y >= top_from && x.y < top_from + thickness {
            x.y += cell.y_top - top_from;
            Kind::Top
        } else {
            continue;
        };
        parts.push(x, r, 1.0, kind);
    }
}

/// A random packing at φ = [`SLAB_PHI`] in a box periodic in all three
/// directions with corner at the origin: (centre, radius) pairs, centres wrapped
/// into the box.
pub fn dense_packing(lx: f64, ly: f64, lz: f64, poly: f64, rng: &mut Rng) -> Vec<(V3, f64)> {
    let mean_volume = 4.0 / 3.0 * std::f64::consts::PI * (1.0 + 3.0 * poly * poly);
    let n = ((SLAB_PHI * lx * ly * lz / mean_volume).round() as usize).max(1);
    let r = radii(n, poly, rng);
    let mut x: Vec<V3> = (0..n).map(|_| V3::new(rng.uniform() * lx, rng.uniform() * ly, rng.uniform() * lz)).collect();
    relax(&mut x, &r, [lx, ly, lz]);
    x.into_iter().zip(r).collect()
}

/// Overlap relaxation: every sweep moves each sphere of an overlapping pair
/// half the overlap apart along the pair's normal (all pairs from the positions
/// at the start of the sweep), until the largest overlap is below
/// [`RELAX_TOLERANCE`] or after [`RELAX_SWEEPS`] sweeps. Returns the largest
/// overlap left (units of a).
pub fn relax(x: &mut [V3], r: &[f64], side: [f64; 3]) -> f64 {
    let r_max = r.iter().copied().fold(0.0, f64::max);
    let grid = Grid::new(side, 2.0 * r_max);
    let mut moves = vec![V3::zeros(); x.len()];
    let mut worst = f64::INFINITY;
    for _ in 0..RELAX_SWEEPS {
        let cells = grid.bin(x);
        worst = 0.0;
        moves.iter_mut().for_each(|m| *m = V3::zeros());
        for (i, xi) in x.iter().enumerate() {
            for &c in &grid.around(xi) {
                for &j in &cells[c] {
                    if j <= i {
                        continue;
                    }
                    let d = min_image(x[j] - xi, side);
                    let dist = d.norm();
                    let overlap = r[i] + r[j] - dist;
                    if overlap > 0.0 && dist > 0.0 {
                        worst = f64::max(worst, overlap);
                        let push = d * (0.5 * overlap / dist);
                        moves[i] -= push;
                        moves[j] += push;
                    }
                }
            }
        }
        if worst < RELAX_TOLERANCE {
            break;
        }
        for (xi, m) in x.iter_mut().zip(&moves) {
            *xi += m;
            *xi = wrap(*xi, side);
        }
    }
    worst
}

fn wrap(mut x: V3, side: [f64; 3]) -> V3 {
    for k in 0..3 {
        x[k] = x[k].rem_euclid(side[k]);
        if x[k] >= side[k] {
            x[k] = 0.0;
        }
    }
    x
}

/// Minimum image of a separation of two wrapped centres ([`crate::state::min_image`] per axis).
fn min_image(d: V3, side: [f64; 3]) -> V3 {
    V3::new(state::min_image(d.x, side[0]), state::min_image(d.y, side[1]), state::min_image(d.z, side[2]))
}

/// Uniform periodic cell list of the relaxation (cells at least `min_side` wide).
struct Grid {
    n: [usize; 3],
    side: [f64; 3],
}

impl Grid {
    fn new(side: [f64; 3], min_side: f64) -> Grid {
        let n = side.map(|s| ((s / min_side).floor() as usize).max(1));
        Grid { n, side }
    }

    fn index(&self, x: &V3) -> [usize; 3] {
        [0, 1, 2].map(|k| (((x[k] / self.side[k]) * self.n[k] as f64) as usize).min(self.n[k] - 1))
    }

    fn flat(&self, c: [usize; 3]) -> usize {
        (c[0] * self.n[1] + c[1]) * self.n[2] + c[2]
    }

    fn bin(&self, x: &[V3]) -> Vec<Vec<usize>> {
        let mut cells = vec![Vec::new(); self.n.iter().product()];
        for (i, xi) in x.iter().enumerate() {
            cells[self.flat(self.index(xi))].push(i);
        }
        cells
    }

    /// The distinct cells around the one holding `x` (fewer than 27 when a
    /// direction has fewer than three cells).
    fn around(&self, x: &V3) -> Vec<usize> {
        let c = self.index(x);
        let mut out = Vec::with_capacity(27);
        for dx in -1..=1isize {
            for dy in -1..=1isize {
                for dz in -1..=1isize {
                    let at = [dx, dy, dz];
                    let cc = [0, 1, 2].map(|k| (c[k] as isize + at[k]).rem_euclid(self.n[k] as isize) as usize);
                    out.push(self.flat(cc));
                }
            }
        }
        out.sort_unstable();
        out.dedup();
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn overlaps(x: &[V3], r: &[f64], side: [f64; 3]) -> f64 {
        let mut worst = 0.0f64;
        for i in 0..x.len() {
            for j in i + 1..x.len() {
                let d = min_image(x[j] - x[i], side).norm();
                worst = worst.max(r[i] + r[j] - d);
            }
        }
        worst
    }

    /// The parent packing is at the requested density and its overlaps are
    /// relaxed below the tolerance, checked by brute force over all pairs and
    /// periodic images.
    #[test]
    fn parent_packing_is_dense_and_nearly_overlap_free() {
        let side = [12.0, 10.0, 12.0];
        let mut rng = Rng::new(7);
        let p = dense_packing(side[0], side[1], side[2], 0.05, &mut rng);
        let (x, r): (Vec<V3>, Vec<f64>) = p.into_iter().unzip();
        let solid: f64 = r.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)).sum();
        let phi = solid / (side[0] * side[1] * side[2]);
        assert!((phi - SLAB_PHI).abs() < 0.02, "φ = {phi}");
        let worst = overlaps(&x, &r, side);
        assert!(worst < RELAX_TOLERANCE, "largest overlap {worst}");
        assert!(x.iter().all(|x| (0..3).all(|k| x[k] >= 0.0 && x[k] < side[k])));
    }

    /// The relaxation really separates spheres: two spheres placed at the same
    /// point of a small box end apart by their contact distance (one move of
    /// half the overlap each, along the x axis they are offset on).
    #[test]
    fn relaxation_separates_an_overlapping_pair() {
        let side = [10.0, 10.0, 10.0];
        let mut x = vec![V3::new(5.0, 5.0, 5.0), V3::new(5.5, 5.0, 5.0)];
        let r = [1.0, 1.0];
        let worst = relax(&mut x, &r, side);
        assert!(worst < RELAX_TOLERANCE);
        assert!(((x[1] - x[0]).norm() - 2.0).abs() < 1e-12, "{:?}", x);
        assert!((x[0].y - 5.0).abs() < 1e-12 && (x[1].z - 5.0).abs() < 1e-12);
    }

    /// Both slabs sit on their side of the reference planes with the requested
    /// thickness, and their faces are rough at the sphere scale: the highest
    /// centres of the bottom slab are spread over about a radius below the face,
    /// not on one plane like the lattice.
    #[test]
    fn slabs_sit_behind_their_faces() {
        let cell = Cell::plates(14.0, 14.0, 0.0, 40.0);
        let mut parts = Particles::default();
        add_slabs(&mut parts, &cell, SLAB_THICKNESS, 0.05, &mut Rng::new(3));
        let (mut bottom, mut top) = (Vec::new(), Vec::new());
        for (x, k) in parts.pos.iter().zip(&parts.kind) {
            match k {
                Kind::Bottom => bottom.push(x.y),
                Kind::Top => top.push(x.y),
                Kind::Mobile => panic!("no mobile sphere expected"),
            }
        }
        assert!(bottom.iter().all(|&y| (-SLAB_THICKNESS..0.0).contains(&y)));
        assert!(top.iter().all(|&y| (40.0..40.0 + SLAB_THICKNESS).contains(&y)));
        // Number of centres per band ≈ φ t A / ⟨v⟩ (within 15 %).
        let expect = SLAB_PHI * SLAB_THICKNESS * 14.0 * 14.0 / (4.0 / 3.0 * std::f64::consts::PI);
        for band in [&bottom, &top] {
            let n = band.len() as f64;
            assert!((n / expect - 1.0).abs() < 0.15, "{n} centres, expected ≈ {expect}");
        }
        // Surface: the centres within one diameter of the face are spread
        // (standard deviation > 0.4a; uniform over 2a gives 0.58a).
        let near: Vec<f64> = bottom.iter().copied().filter(|&y| y > -2.0).collect();
        let m = near.iter().sum::<f64>() / near.len() as f64;
        let sd = (near.iter().map(|y| (y - m).powi(2)).sum::<f64>() / near.len() as f64).sqrt();
        assert!(sd > 0.4, "surface centres spread {sd}");
    }
}
