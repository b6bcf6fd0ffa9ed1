//! Periodic regular triangulation by ghost copies.
//!
//! Every body's images (x + a L_x + b δ, y + b L_y, z + c L_z) that fall in the
//! padded box [−p, L + p] of each periodic direction are inserted (b = 0 with
//! plates, which are not periodic in y; δ = 0 unless Lees–Edwards). The image
//! lattice is indexed by integer (a, b, c), and the perturbation key of an image
//! is (body id, a, b, c) in lexicographic order: the order is invariant under
//! the lattice's translations, so the symbolic perturbation, and therefore the
//! triangulation of degenerate (lattice) inputs, is the same around a body and
//! around each of its images.
//!
//! **Padding rule.** Start from p = `pad` (default [`DEFAULT_PAD`]) and verify:
//! every tetrahedron touching the original copy of a *checked* body (mobile
//! spheres with plates, every body with Lees–Edwards) has no dummy vertex and its
//! orthogonal sphere, grown to radius √(R² + w_max), inside the padded box in
//! the periodic directions. A missing image lies outside the padded box in some
//! periodic direction, so outside that ball, and cannot be in conflict: those
//! tetrahedra are tetrahedra of the infinite periodic triangulation, and each
//! checked body's star is complete. Otherwise p grows by 1.5× and the whole
//! triangulation is rebuilt.

use super::tri::Regular;
use super::DelaunayError;
use crate::state::{Cell, V3};

/// Initial ghost band, in units of a (§9: ~5a dense, ~7a dilute).
pub const DEFAULT_PAD: f64 = 5.0;

/// Largest |a|, |b|, |c| of an image (keeps the key in 11³ slots per body).
const MAX_IMAGE: i32 = 5;

/// A periodic regular triangulation: the triangulation of the bodies and their
/// ghost images, and for each vertex its body and image.
#[derive(Clone, Debug)]
pub struct Periodic {
    /// The triangulation of bodies and images.
    pub tri: Regular,
    /// Body id of each vertex.
    pub body: Vec<u32>,
    /// Image (a, b, c) of each vertex; (0, 0, 0) is the original.
    pub image: Vec<[i8; 3]>,
    /// The ghost band that passed the check.
    pub pad: f64,
    /// Builds it took (1 + the number of times the band grew).
    pub attempts: u32,
}

impl Periodic {
    /// Triangulates bodies at `pos` with weights r² in `cell`; `checked[i]`
    /// says whose star must be complete (see the module docs).
    pub fn build(
        pos: &[V3],
        radius: &[f64],
        checked: &[bool],
        cell: &Cell,
        pad: f64,
    ) -> Result<Periodic, DelaunayError> {
        let n = pos.len();
        if radius.len() != n || checked.len() != n {
            return Err(DelaunayError::Length { points: n, other: radius.len().min(checked.len()) });
        }
        let mut pad = pad.max(1e-3);
        let lmax = cell.lx.max(cell.lz).max(cell.gap());
        let mut attempts = 0;
        loop {
            attempts += 1;
            if pad > (MAX_IMAGE - 2) as f64 * lmax {
                return Err(DelaunayError::Padding { pad, limit: (MAX_IMAGE - 2) as f64 * lmax });
            }
            let (pts, w, key, body, image) = ghosts(pos, radius, cell, pad)?;
            let tri = Regular::new(&pts, &w, Some(&key))?;
            let per = Periodic { tri, body, image, pad, attempts };
            if per.band_is_enough(checked, cell) {
                return Ok(per);
            }
            pad *= 1.5;
        }
    }

    /// Whether vertex v is the original of a checked body.
    fn is_checked(&self, v: u32, checked: &[bool]) -> bool {
        !self.tri.is_dummy(v) && self.image[v as usize] == [0; 3] && checked[self.body[v as usize] as usize]
    }

    /// The padding check of the module docs.
    fn band_is_enough(&self, checked: &[bool], cell: &Cell) -> bool {
        let wmax = (0..self.tri.n_points() as u32).map(|v| self.tri.weight(v)).fold(0.0, f64::max);
        let periodic_y = cell.periodic_y();
        let len = [cell.lx, cell.gap(), cell.lz];
        let lo = [0.0, if periodic_y { 0.0 } else { f64::NEG_INFINITY }, 0.0];
        for v in self.tri.all_tets() {
            if !v.iter().any(|&x| self.is_checked(x, checked)) {
                continue;
            }
            if v.iter().any(|&x| self.tri.is_dummy(x)) {
                return false;
            }
            let (c, r2) = self.tri.power_sphere(v);
            let rad = (r2 + wmax).max(0.0).sqrt() * (1.0 + 1e-9) + 1e-9 * len[0];
            if !rad.is_finite() {
                return false;
            }
            for k in 0..3 {
                if k == 1 && !periodic_y {
                    continue;
                }
                if c[k] - rad < lo[k] - self.pad || c[k] + rad > len[k] + self.pad {
                    return false;
                }
            }
        }
        true
    }

    /// Edges (vertex ids) touching the original of a checked body.
    pub fn checked_edges<'a>(&'a self, checked: &'a [bool]) -> impl Iterator<Item = (u32, u32)> + 'a {
        self.tri.edges().into_iter().filter(move |&(u, v)| self.is_checked(u, checked) || self.is_checked(v, checked))
    }

    /// Pairs (i, j), i < j, of bodies joined by an edge touching the original
    /// of a checked body (self-image edges dropped), sorted and unique.
    pub fn body_pairs(&self, checked: &[bool]) -> Vec<(u32, u32)> {
        let mut out: Vec<(u32, u32)> = self
            .checked_edges(checked)
            .map(|(u, v)| {
                let (i, j) = (self.body[u as usize], self.body[v as usize]);
                (i.min(j), i.max(j))
            })
            .filter(|&(i, j)| i != j)
            .collect();
        out.sort_unstable();
        out.dedup();
        out
    }
}

type Ghosts = (Vec<[f64; 3]>, Vec<f64>, Vec<u64>, Vec<u32>, Vec<[i8; 3]>);

/// The bodies (wrapped into the cell) and their images within the padded box.
fn ghosts(pos: &[V3], radius: &[f64], cell: &Cell, pad: f64) -> Result<Ghosts, DelaunayError> {
    let (lx, ly, lz) = (cell.lx, cell.gap(), cell.lz);
    let delta = if cell.periodic_y() { cell.shift.offset } else { 0.0 };
    let periodic_y = cell.periodic_y();
    let mut out: Ghosts = (vec![], vec![], vec![], vec![], vec![]);
    let range = |x: f64, l: f64| -> (i32, i32) { (((-pad - x) / l).ceil() as i32, ((l + pad - x) / l).floor() as i32) };
    for (i, (x, &r)) in pos.iter().zip(radius).enumerate() {
        if !(x.iter().all(|c| c.is_finite()) && r.is_finite()) {
            return Err(DelaunayError::NotFinite(i));
        }
        let mut p = *x;
        if periodic_y {
            let b = (p.y / ly).floor();
            p.y -= b * ly;
            p.x -= b * delta;
        }
        p.x = p.x.rem_euclid(lx);
        p.z = p.z.rem_euclid(lz);
        let (b0, b1) = if periodic_y { range(p.y, ly) } else { (0, 0) };
        for b in b0..=b1 {
            let y = p.y + b as f64 * ly;
            let xb = p.x + b as f64 * delta;
            let (a0, a1) = range(xb, lx);
            let (c0, c1) = range(p.z, lz);
            for a in a0..=a1 {
                for c in c0..=c1 {
                    if a.abs().max(b.abs()).max(c.abs()) > MAX_IMAGE {
                        return Err(DelaunayError::Padding { pad, limit: 0.0 });
                    }
                    let q = [xb + a as f64 * lx, y, p.z + c as f64 * lz];
                    let slot = ((a + MAX_IMAGE) * 121 + (b + MAX_IMAGE) * 11 + (c + MAX_IMAGE)) as u64;
                    out.0.push(q);
                    out.1.push(r * r);
                    out.2.push(i as u64 * 1331 + slot);
                    out.3.push(i as u32);
                    out.4.push([a as i8, b as i8, c as i8]);
                }
            }
        }
    }
    Ok(out)
}
