//! The neighbour stage: which pairs the laws see.
//!
//! A pair (i, j) is listed when its surface gap is below `reach` =
//! lubrication cutoff + skin. The list is rebuilt only when some body has
//! moved more than skin/2 since the last build (Verlet-list criterion), so
//! every pair within the cutoff at any step between rebuilds is listed.
//!
//! Finders sit behind the [`PairFinder`] trait so the paper's Delaunay graph
//! (§II C) can replace the cell list without touching the stepper. `spade`,
//! the triangulation crate named for this project, is 2D only and cannot
//! build that 3D graph (see `crates.md`); the cell list is O(N) per build.

use crate::state::{Cell, Kind, Particles, V3};
use serde::{Deserialize, Serialize};

/// Finds candidate pairs. Implementations must return pairs with i < j,
/// sorted and unique, and never a plate–plate pair.
pub trait PairFinder {
    /// Fills `out` with all pairs whose surface gap is below `reach`.
    fn find(&mut self, p: &Particles, cell: &Cell, reach: f64, out: &mut Vec<(u32, u32)>);
}

/// Linked-cell finder: bins bodies into cubes of side ≥ 2 r_max + reach and
/// tests the 27 surrounding cubes (periodic in x and z).
#[derive(Clone, Debug, Default)]
pub struct CellList {
    head: Vec<u32>,
    next: Vec<u32>,
}

const NONE: u32 = u32::MAX;

impl PairFinder for CellList {
    fn find(&mut self, p: &Particles, cell: &Cell, reach: f64, out: &mut Vec<(u32, u32)>) {
        out.clear();
        let n = p.len();
        if n == 0 {
            return;
        }
        let r_max = p.radius.iter().cloned().fold(0.0, f64::max);
        let side = 2.0 * r_max + reach;
        let (y_min, y_max) = p.pos.iter().fold((f64::MAX, f64::MIN), |(lo, hi), x| (lo.min(x.y), hi.max(x.y)));
        let nx = ((cell.lx / side).floor() as usize).max(1);
        let nz = ((cell.lz / side).floor() as usize).max(1);
        let ny = (((y_max - y_min) / side).floor() as usize + 1).max(1);
        let (sx, sz) = (cell.lx / nx as f64, cell.lz / nz as f64);
        self.head.clear();
        self.head.resize(nx * ny * nz, NONE);
        self.next.clear();
        self.next.resize(n, NONE);
        let index = |x: &V3| -> (usize, usize, usize) {
            let ix = ((x.x / sx).floor() as isize).rem_euclid(nx as isize) as usize;
            let iz = ((x.z / sz).floor() as isize).rem_euclid(nz as isize) as usize;
            let iy = (((x.y - y_min) / side).floor() as usize).min(ny - 1);
            (ix, iy, iz)
        };
        for k in 0..n {
            let (ix, iy, iz) = index(&p.pos[k]);
            let c = (iy * nz + iz) * nx + ix;
            self.next[k] = self.head[c];
            self.head[c] = k as u32;
        }
        let wrap = |i: isize, m: usize| i.rem_euclid(m as isize) as usize;
        let mut cand: Vec<usize> = Vec::with_capacity(27);
        for k in 0..n {
            let (ix, iy, iz) = index(&p.pos[k]);
            cand.clear();
            for dy in -1isize..=1 {
                let jy = iy as isize + dy;
                if jy < 0 || jy >= ny as isize {
                    continue;
                }
                for dz in -1isize..=1 {
                    for dx in -1isize..=1 {
                        let c = (jy as usize * nz + wrap(iz as isize + dz, nz)) * nx + wrap(ix as isize + dx, nx);
                        if !cand.contains(&c) {
                            cand.push(c);
                        }
                    }
                }
            }
            let xk = p.pos[k];
            let rk = p.radius[k];
            let k_plate = p.kind[k] != Kind::Mobile;
            for &c in &cand {
                let mut m = self.head[c];
                while m != NONE {
                    let mu = m as usize;
                    if mu > k && !(k_plate && p.kind[mu] != Kind::Mobile) {
                        let d = cell.delta(&xk, &p.pos[mu]);
                        let gap = d.norm() - rk - p.radius[mu];
                        if gap < reach {
                            out.push((k as u32, m));
                        }
                    }
                    m = self.next[mu];
                }
            }
        }
        out.sort_unstable();
        out.dedup();
    }
}

/// The swappable neighbour method (enum dispatch).
#[derive(Clone, Debug)]
pub enum Neighbours {
    /// Linked cells rebuilt on the skin criterion.
    CellList(CellList),
}

impl Default for Neighbours {
    fn default() -> Self {
        Neighbours::CellList(CellList::default())
    }
}

impl PairFinder for Neighbours {
    fn find(&mut self, p: &Particles, cell: &Cell, reach: f64, out: &mut Vec<(u32, u32)>) {
        match self {
            Neighbours::CellList(c) => c.find(p, cell, reach, out),
        }
    }
}

/// Positions at the last build, for the skin criterion.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Skin {
    /// Positions when the list was last built.
    pub reference: Vec<V3>,
    /// Number of rebuilds so far.
    pub builds: u64,
}

impl Skin {
    /// True when some body moved more than `skin / 2` since the last build.
    pub fn needs_rebuild(&self, p: &Particles, cell: &Cell, skin: f64) -> bool {
        if self.reference.len() != p.len() {
            return true;
        }
        let lim2 = 0.25 * skin * skin;
        p.pos.iter().zip(&self.reference).any(|(x, r)| cell.delta(r, x).norm_squared() > lim2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn brute(p: &Particles, cell: &Cell, reach: f64) -> Vec<(u32, u32)> {
        let mut v = vec![];
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                if p.kind[i] != Kind::Mobile && p.kind[j] != Kind::Mobile {
                    continue;
                }
                let g = cell.delta(&p.pos[i], &p.pos[j]).norm() - p.radius[i] - p.radius[j];
                if g < reach {
                    v.push((i as u32, j as u32));
                }
            }
        }
        v
    }

    #[test]
    fn cell_list_matches_brute_force() {
        for (lx, lz) in [(12.0, 9.0), (5.0, 20.0)] {
            let cell = Cell { lx, lz, y_bottom: 0.0, y_top: 10.0 };
            let mut rng = Rng::new(3);
            let mut p = Particles::default();
            for k in 0..300 {
                let x = V3::new(rng.uniform() * lx, rng.uniform() * 10.0, rng.uniform() * lz);
                let kind = if k % 10 == 0 { Kind::Bottom } else { Kind::Mobile };
                p.push(x, 0.9 + 0.2 * rng.uniform(), 1.0, kind);
            }
            let mut out = vec![];
            CellList::default().find(&p, &cell, 0.7, &mut out);
            assert_eq!(out, brute(&p, &cell, 0.7));
        }
    }
}
