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
//! **Padding rule.** Insert the images in the padded box [−p, L + p] of
//! each periodic direction (p = `pad`, default [`DEFAULT_PAD`]) and verify
//! every tetrahedron touching the original copy of a *checked* body (mobile
//! spheres with plates, every body with Lees–Edwards): it has no dummy vertex,
//! and every image inside its orthogonal sphere grown to radius √(R² + w_max)
//! is a vertex (an image outside that ball cannot be in conflict with it, and
//! the vertices are not, the triangulation being regular). Balls inside the
//! padded box pass at once (every image in the box is a vertex); for the others
//! the images in the ball are listed from a grid of the bodies, and the missing
//! ones are inserted into the triangulation ([`Regular::extend`]: the regular
//! triangulation does not depend on the insertion order), and the check runs
//! again. When the check passes, those tetrahedra are tetrahedra of the
//! infinite periodic triangulation, and each checked body's star is complete,
//! whatever band passed (tetrahedra touching no checked original are not
//! verified). A dummy vertex in such a tetrahedron, or a ball wider than the
//! cell, shows a band far too thin: it grows by 1.5× (the new shell of images
//! inserted) up to its limit.

use super::tri::Regular;
use super::DelaunayError;
use crate::state::{Cell, V3};
use std::collections::HashSet;

/// Initial ghost band, in units of a. The check adds the few images beyond it
/// that some tetrahedron's ball reaches (§9 estimated the band that needs no
/// additions at ~5a dense, ~7a dilute; at φ = 0.45 the largest need measured
/// is 4.6–5.0a, while 3a leaves 0.008–0.017 images per sphere to add, and
/// 0.35–1.11 ghosts per sphere instead of 0.61–2.20 from N = 20 000 down to
/// 1000: `examples/delaunay_rate.rs -- phases`).
pub const DEFAULT_PAD: f64 = 3.0;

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
    /// The ghost band (the images in the padded box; see the module docs for
    /// the images beyond it that the check adds).
    pub pad: f64,
    /// Triangulation passes it took (1 + the number of times images were added).
    pub attempts: u32,
    /// Images beyond the band that the check added.
    pub extra: usize,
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
        let limit = (MAX_IMAGE - 2) as f64 * lmax;
        if pad > limit {
            return Err(DelaunayError::Padding { pad, limit });
        }
        let lat = Lattice::new(pos, radius, cell)?;
        let (pts, w, key, body, image) = lat.ghosts(pad, None)?;
        let tri = Regular::new(&pts, &w, Some(&key))?;
        let mut per = Periodic { tri, body, image, pad, attempts: 1, extra: 0 };
        let mut extra: HashSet<u64> = HashSet::new();
        let mut grid: Option<Grid> = None;
        // After images beyond the band are added, only the tetrahedra touched by
        // their insertion need the check again (the others passed, or had all
        // their missing images added); after the band grows, all of them.
        let mut since: Option<u32> = None;
        loop {
            let missing = match per.missing_images(checked, &lat, &extra, &mut grid, since) {
                Some(m) => m,
                None => {
                    // A dummy touches a checked star: the band is far too thin.
                    // Grow it and insert the new shell of images.
                    if pad >= limit {
                        return Err(DelaunayError::Padding { pad: 1.5 * pad, limit });
                    }
                    let grown = (1.5 * pad).min(limit);
                    let (pts, w, key, body, image) = lat.ghosts(grown, Some(pad))?;
                    let (pts, w, key, body, image) = drop_extra((pts, w, key, body, image), &mut extra);
                    per.tri.extend(&pts, &w, Some(&key))?;
                    per.body.extend(body);
                    per.image.extend(image);
                    pad = grown;
                    per.pad = pad;
                    per.extra = extra.len();
                    per.attempts += 1;
                    since = None;
                    continue;
                }
            };
            if missing.is_empty() {
                per.extra = extra.len();
                return Ok(per);
            }
            let mut add: Ghosts = (vec![], vec![], vec![], vec![], vec![]);
            for (i, img) in missing {
                if img.iter().any(|k| k.abs() > MAX_IMAGE) {
                    return Err(DelaunayError::Padding { pad, limit: 0.0 });
                }
                extra.insert(image_key(i, img));
                lat.push(&mut add, i, img);
            }
            since = Some(per.tri.insertions());
            per.tri.extend(&add.0, &add.1, Some(&add.2))?;
            per.body.extend(add.3);
            per.image.extend(add.4);
            per.attempts += 1;
        }
    }

    /// Whether vertex v is the original of a checked body.
    fn is_checked(&self, v: u32, checked: &[bool]) -> bool {
        !self.tri.is_dummy(v) && self.image[v as usize] == [0; 3] && checked[self.body[v as usize] as usize]
    }

    /// The check of the module docs: the images (body, image) that lie in the
    /// grown orthogonal ball of a tetrahedron touching a checked original and
    /// are not vertices (sorted, unique), or `None` if such a tetrahedron has a
    /// dummy vertex.
    fn missing_images(
        &self,
        checked: &[bool],
        lat: &Lattice,
        extra: &HashSet<u64>,
        grid: &mut Option<Grid>,
        since: Option<u32>,
    ) -> Option<Vec<(u32, [i32; 3])>> {
        let wmax = (0..self.tri.n_points() as u32).map(|v| self.tri.weight(v)).fold(0.0, f64::max);
        let len = [lat.lx, lat.ly, lat.lz];
        let lo = [0.0, if lat.periodic_y { 0.0 } else { f64::NEG_INFINITY }, 0.0];
        let mut missing = vec![];
        let tets: Box<dyn Iterator<Item = [u32; 4]>> = match since {
            Some(mark) => Box::new(self.tri.tets_visited_since(mark)),
            None => Box::new(self.tri.all_tets()),
        };
        for v in tets {
            if !v.iter().any(|&x| self.is_checked(x, checked)) {
                continue;
            }
            if v.iter().any(|&x| self.tri.is_dummy(x)) {
                return None;
            }
            let (c, r2) = self.tri.power_sphere(v);
            let rad = (r2 + wmax).max(0.0).sqrt() * (1.0 + 1e-9) + 1e-9 * len[0];
            if !rad.is_finite() || !c.iter().all(|x| x.is_finite()) {
                return None;
            }
            // A ball reaching images beyond the keys' range (a sliver at the edge
            // of a band far too thin, or a very sparse cell): grow the band.
            let reach = (MAX_IMAGE - 1) as f64;
            if (0..3).any(|k| {
                (k != 1 || lat.periodic_y) && (c[k] - rad < -reach * len[k] || c[k] + rad > (reach + 1.0) * len[k])
            }) {
                return None;
            }
            let inside = (0..3).all(|k| {
                (k == 1 && !lat.periodic_y) || (c[k] - rad >= lo[k] - self.pad && c[k] + rad <= len[k] + self.pad)
            });
            if inside {
                continue;
            }
            let g = grid.get_or_insert_with(|| Grid::new(lat));
            g.images_in_ball(lat, c, rad, |i, img| {
                if !lat.in_band(i, img, self.pad) && !extra.contains(&image_key(i, img)) {
                    missing.push((i, img));
                }
            });
        }
        missing.sort_unstable();
        missing.dedup();
        Some(missing)
    }

    /// Edges (vertex ids) touching the original of a checked body.
    pub fn checked_edges<'a>(&'a self, checked: &'a [bool]) -> impl Iterator<Item = (u32, u32)> + 'a {
        self.checked_edge_list(checked).into_iter()
    }

    /// [`Periodic::checked_edges`] as a sorted list (from the tetrahedra
    /// touching a checked original only: those hold every such edge).
    pub fn checked_edge_list(&self, checked: &[bool]) -> Vec<(u32, u32)> {
        let mut e = Vec::with_capacity(16 * checked.len());
        for v in self.tri.all_tets() {
            let c = v.map(|x| self.is_checked(x, checked));
            if !c.iter().any(|&x| x) {
                continue;
            }
            for a in 0..4 {
                for b in a + 1..4 {
                    let (x, y) = (v[a], v[b]);
                    if (c[a] || c[b]) && !self.tri.is_dummy(x) && !self.tri.is_dummy(y) {
                        e.push((x.min(y), x.max(y)));
                    }
                }
            }
        }
        e.sort_unstable();
        e.dedup();
        e
    }

    /// Pairs (i, j), i < j, of bodies joined by an edge touching the original
    /// of a checked body (self-image edges dropped), sorted and unique.
    pub fn body_pairs(&self, checked: &[bool]) -> Vec<(u32, u32)> {
        self.body_pairs_of(&self.checked_edge_list(checked))
    }

    /// The body pairs of a list of vertex edges (as [`Periodic::body_pairs`]).
    pub fn body_pairs_of(&self, edges: &[(u32, u32)]) -> Vec<(u32, u32)> {
        let mut out: Vec<(u32, u32)> = edges
            .iter()
            .map(|&(u, v)| {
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

/// The perturbation key of image (a, b, c) of body i (also its identity).
fn image_key(i: u32, img: [i32; 3]) -> u64 {
    let slot = ((img[0] + MAX_IMAGE) * 121 + (img[1] + MAX_IMAGE) * 11 + (img[2] + MAX_IMAGE)) as u64;
    i as u64 * 1331 + slot
}

/// Removes from a shell of images those already added beyond the old band.
fn drop_extra(g: Ghosts, extra: &mut HashSet<u64>) -> Ghosts {
    let mut out: Ghosts = (vec![], vec![], vec![], vec![], vec![]);
    for k in 0..g.0.len() {
        if extra.remove(&g.2[k]) {
            continue;
        }
        out.0.push(g.0[k]);
        out.1.push(g.1[k]);
        out.2.push(g.2[k]);
        out.3.push(g.3[k]);
        out.4.push(g.4[k]);
    }
    out
}

/// The bodies wrapped into the cell, and the positions of their images.
struct Lattice {
    /// Wrapped position and radius of each body.
    base: Vec<([f64; 3], f64)>,
    lx: f64,
    ly: f64,
    lz: f64,
    delta: f64,
    periodic_y: bool,
}

impl Lattice {
    fn new(pos: &[V3], radius: &[f64], cell: &Cell) -> Result<Lattice, DelaunayError> {
        let (lx, ly, lz) = (cell.lx, cell.gap(), cell.lz);
        let delta = if cell.periodic_y() { cell.shift.offset } else { 0.0 };
        let periodic_y = cell.periodic_y();
        let mut base = Vec::with_capacity(pos.len());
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
            base.push(([p.x, p.y, p.z], r));
        }
        Ok(Lattice { base, lx, ly, lz, delta, periodic_y })
    }

    /// Position of image (a, b, c) of body i.
    #[inline]
    fn image(&self, i: u32, img: [i32; 3]) -> [f64; 3] {
        let p = self.base[i as usize].0;
        let xb = p[0] + img[1] as f64 * self.delta;
        [xb + img[0] as f64 * self.lx, p[1] + img[1] as f64 * self.ly, p[2] + img[2] as f64 * self.lz]
    }

    /// Image indices k with x + k l in [−pad, l + pad].
    #[inline]
    fn range(pad: f64, x: f64, l: f64) -> (i32, i32) {
        (((-pad - x) / l).ceil() as i32, ((l + pad - x) / l).floor() as i32)
    }

    /// Whether image (a, b, c) of body i is in the box padded by `pad`.
    fn in_band(&self, i: u32, img: [i32; 3], pad: f64) -> bool {
        let p = self.base[i as usize].0;
        let within = |k: i32, (lo, hi): (i32, i32)| lo <= k && k <= hi;
        let yb = if self.periodic_y { within(img[1], Self::range(pad, p[1], self.ly)) } else { img[1] == 0 };
        yb && within(img[0], Self::range(pad, p[0] + img[1] as f64 * self.delta, self.lx))
            && within(img[2], Self::range(pad, p[2], self.lz))
    }

    fn push(&self, out: &mut Ghosts, i: u32, img: [i32; 3]) {
        let r = self.base[i as usize].1;
        out.0.push(self.image(i, img));
        out.1.push(r * r);
        out.2.push(image_key(i, img));
        out.3.push(i);
        out.4.push([img[0] as i8, img[1] as i8, img[2] as i8]);
    }

    /// The bodies and their images within the box padded by `pad` (only those
    /// outside the box padded by `inner`, when given).
    fn ghosts(&self, pad: f64, inner: Option<f64>) -> Result<Ghosts, DelaunayError> {
        let mut out: Ghosts = (vec![], vec![], vec![], vec![], vec![]);
        for (i, &(p, _)) in self.base.iter().enumerate() {
            let (b0, b1) = if self.periodic_y { Self::range(pad, p[1], self.ly) } else { (0, 0) };
            for b in b0..=b1 {
                let xb = p[0] + b as f64 * self.delta;
                let (a0, a1) = Self::range(pad, xb, self.lx);
                let (c0, c1) = Self::range(pad, p[2], self.lz);
                for a in a0..=a1 {
                    for c in c0..=c1 {
                        if a.abs().max(b.abs()).max(c.abs()) > MAX_IMAGE {
                            return Err(DelaunayError::Padding { pad, limit: 0.0 });
                        }
                        if inner.is_some_and(|q| self.in_band(i as u32, [a, b, c], q)) {
                            continue;
                        }
                        self.push(&mut out, i as u32, [a, b, c]);
                    }
                }
            }
        }
        Ok(out)
    }
}

/// A uniform grid of the wrapped bodies, to find the images in a ball.
struct Grid {
    h: f64,
    dims: [usize; 3],
    lo_y: f64,
    ext_y: f64,
    start: Vec<u32>,
    items: Vec<u32>,
}

impl Grid {
    fn new(lat: &Lattice) -> Grid {
        let n = lat.base.len().max(1);
        let (lo_y, hi_y) = if lat.periodic_y {
            (0.0, lat.ly)
        } else {
            lat.base.iter().fold((f64::MAX, f64::MIN), |(a, b), &(p, _)| (a.min(p[1]), b.max(p[1])))
        };
        let ext_y = (hi_y - lo_y).max(1e-9);
        // About two bodies per bin.
        let h = (lat.lx * ext_y * lat.lz / n as f64 * 2.0).cbrt().max(1e-9);
        let dims = [lat.lx, ext_y, lat.lz].map(|l| ((l / h).floor() as usize).clamp(1, 1024));
        let bin = |p: &[f64; 3]| -> usize {
            let ix = ((p[0] / h) as usize).min(dims[0] - 1);
            let iy = (((p[1] - lo_y) / h).max(0.0) as usize).min(dims[1] - 1);
            let iz = ((p[2] / h) as usize).min(dims[2] - 1);
            (ix * dims[1] + iy) * dims[2] + iz
        };
        let mut count = vec![0u32; dims[0] * dims[1] * dims[2] + 1];
        for (p, _) in &lat.base {
            count[bin(p) + 1] += 1;
        }
        for k in 1..count.len() {
            count[k] += count[k - 1];
        }
        let mut fill = count.clone();
        let mut items = vec![0u32; lat.base.len()];
        for (i, (p, _)) in lat.base.iter().enumerate() {
            let b = bin(p);
            items[fill[b] as usize] = i as u32;
            fill[b] += 1;
        }
        Grid { h, dims, lo_y, ext_y, start: count, items }
    }

    /// Calls `f(body, image)` for every image whose position is within
    /// distance `rad` of `c` (and maybe a few slightly beyond).
    fn images_in_ball(&self, lat: &Lattice, c: [f64; 3], rad: f64, mut f: impl FnMut(u32, [i32; 3])) {
        // Margins for rounding (positions of the wrapped bodies in [0, l]).
        let rq = rad * (1.0 + 1e-6) + 1e-6 * self.h;
        let r2 = rad * rad * (1.0 + 1e-9);
        let span = |x: f64, l: f64| (((x - rq) / l).floor() as i32 - 1, ((x + rq) / l).floor() as i32 + 1);
        let (b0, b1) = if lat.periodic_y { span(c[1], lat.ly) } else { (0, 0) };
        for b in b0..=b1 {
            let xs = c[0] - b as f64 * lat.delta;
            let (a0, a1) = span(xs, lat.lx);
            let (c0, c1) = span(c[2], lat.lz);
            for a in a0..=a1 {
                for cc in c0..=c1 {
                    // The ball's centre in the frame of the base cell.
                    let q = [xs - a as f64 * lat.lx, c[1] - b as f64 * lat.ly - self.lo_y, c[2] - cc as f64 * lat.lz];
                    let l = [lat.lx, self.ext_y, lat.lz];
                    if (0..3).any(|k| q[k] + rq < -1e-9 * l[k] || q[k] - rq > l[k] * (1.0 + 1e-9)) {
                        continue;
                    }
                    let bin = |k: usize, x: f64| ((x / self.h).floor().max(0.0) as usize).min(self.dims[k] - 1);
                    let (x0, x1) = (bin(0, q[0] - rq), bin(0, q[0] + rq));
                    let (y0, y1) = (bin(1, q[1] - rq), bin(1, q[1] + rq));
                    let (z0, z1) = (bin(2, q[2] - rq), bin(2, q[2] + rq));
                    for ix in x0..=x1 {
                        for iy in y0..=y1 {
                            let row = (ix * self.dims[1] + iy) * self.dims[2];
                            let (s, e) = (self.start[row + z0] as usize, self.start[row + z1 + 1] as usize);
                            for &i in &self.items[s..e] {
                                let img = [a, b, cc];
                                let p = lat.image(i, img);
                                let d2 = (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2);
                                if d2 <= r2 {
                                    f(i, img);
                                }
                            }
                        }
                    }
                }
            }
        }
    }
}
