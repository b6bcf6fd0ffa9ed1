//! The neighbour stage: which pairs the laws see.
//!
//! A pair (i, j) is listed when its surface gap is below `reach` =
//! lubrication cutoff + skin. The list is rebuilt only when some body has
//! moved more than skin/2 since the last build (Verlet-list criterion), so
//! every pair within the cutoff at any step between rebuilds is listed.
//!
//! Lees–Edwards cell: the y direction is periodic too (bins over [0, L_y)). A
//! bin row across the y boundary is searched around x ± δ (the image one period
//! down is shifted by −δ, one up by +δ), so no x bins beyond the usual three per
//! row are needed. The skin criterion adds the change of δ since the build
//! ([`Skin::needs_rebuild`]).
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
        let periodic = cell.le;
        let (y_min, y_max) = match periodic {
            Some(_) => (0.0, cell.gap()),
            None => p.pos.iter().fold((f64::MAX, f64::MIN), |(lo, hi), x| (lo.min(x.y), hi.max(x.y))),
        };
        let nx = ((cell.lx / side).floor() as usize).max(1);
        let nz = ((cell.lz / side).floor() as usize).max(1);
        let ny = match periodic {
            Some(_) => ((cell.gap() / side).floor() as usize).max(1),
            None => (((y_max - y_min) / side).floor() as usize + 1).max(1),
        };
        // With plates the bins are cubes of `side` in y; periodic rows fill L_y exactly (≥ side).
        let sy = if periodic.is_some() { cell.gap() / ny as f64 } else { side };
        let (sx, sz) = (cell.lx / nx as f64, cell.lz / nz as f64);
        self.head.clear();
        self.head.resize(nx * ny * nz, NONE);
        self.next.clear();
        self.next.resize(n, NONE);
        let ix_of = |x: f64| ((x / sx).floor() as isize).rem_euclid(nx as isize) as usize;
        let index = |x: &V3| -> (usize, usize, usize) {
            let iz = ((x.z / sz).floor() as isize).rem_euclid(nz as isize) as usize;
            let iy = (((x.y - y_min) / sy).floor().max(0.0) as usize).min(ny - 1);
            (ix_of(x.x), iy, iz)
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
                let mut jy = iy as isize + dy;
                let mut jx = ix;
                if let Some(le) = &periodic {
                    // Row across the boundary: its bodies' images one period
                    // down/up sit at x − δ / x + δ, so look around x ± δ.
                    if jy < 0 {
                        jy += ny as isize;
                        jx = ix_of(p.pos[k].x + le.offset);
                    } else if jy >= ny as isize {
                        jy -= ny as isize;
                        jx = ix_of(p.pos[k].x - le.offset);
                    }
                }
                if jy < 0 || jy >= ny as isize {
                    continue;
                }
                for dz in -1isize..=1 {
                    for dx in -1isize..=1 {
                        let c = (jy as usize * nz + wrap(iz as isize + dz, nz)) * nx + wrap(jx as isize + dx, nx);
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
    /// Lees–Edwards only: L_x and the shift's `travelled` at the last build.
    pub le_at_build: Option<(f64, f64)>,
}

impl Skin {
    /// True when some body moved more than `skin / 2` since the last build.
    ///
    /// Lees–Edwards cell: a pair across the y boundary also approaches by the
    /// change Δδ of the shift, and a body that crossed the boundary was shifted
    /// by δ at its crossing, not by the current δ (its displacement read through
    /// [`Cell::delta`] is off by at most Δδ); during the preparation the cell is
    /// scaled by s = L_x/L_x,build, which changes the centre distance of a listed
    /// pair by at most |1 − s| `max_centre` and moves the bodies affinely (the
    /// reference positions are scaled before comparing). So the bound is
    /// 2 (max |Δx| + Δδ) + Δδ + |1 − s| max_centre ≤ skin, with `max_centre` the
    /// largest centre distance of a listed pair (2 r_max + reach).
    pub fn needs_rebuild(&self, p: &Particles, cell: &Cell, skin: f64, max_centre: f64) -> bool {
        if self.reference.len() != p.len() {
            return true;
        }
        match (&cell.le, self.le_at_build) {
            (None, _) => {
                let lim2 = 0.25 * skin * skin;
                p.pos.iter().zip(&self.reference).any(|(x, r)| cell.delta(r, x).norm_squared() > lim2)
            }
            (Some(le), Some((lx0, travelled0))) => {
                let s = cell.lx / lx0;
                let shift = (le.travelled - travelled0).abs();
                let lim = 0.5 * (skin - 3.0 * shift - (1.0 - s).abs() * max_centre);
                if lim <= 0.0 {
                    return true;
                }
                let lim2 = lim * lim;
                p.pos.iter().zip(&self.reference).any(|(x, r)| cell.delta(&(r * s), x).norm_squared() > lim2)
            }
            (Some(_), None) => true,
        }
    }

    /// Records the state at a build: positions and, for Lees–Edwards, L_x and the shift travelled.
    pub fn record(&mut self, p: &Particles, cell: &Cell) {
        self.reference.clone_from(&p.pos);
        self.builds += 1;
        self.le_at_build = cell.le.map(|le| (cell.lx, le.travelled));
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
            let cell = Cell::plates(lx, lz, 0.0, 10.0);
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

    #[test]
    fn cell_list_finds_pairs_across_the_sheared_boundary() {
        // Several sizes (1, 2 and more bin rows in y) and offsets, including ±L_x/2.
        for (l, offset) in [(12.0, 0.0), (12.0, 3.7), (12.0, -5.99), (20.0, 9.3), (6.5, 2.1), (9.0, -1.3)] {
            let mut cell = Cell::lees_edwards(l, l * 0.9, l * 1.1);
            cell.le = Some(crate::state::LeShift { offset, velocity: 0.9 * l, travelled: 0.0 });
            let mut rng = Rng::new(5);
            let mut p = Particles::default();
            for _ in 0..400 {
                let x = V3::new(rng.uniform() * l, rng.uniform() * 0.9 * l, rng.uniform() * 1.1 * l);
                p.push(x, 0.9 + 0.2 * rng.uniform(), 1.0, Kind::Mobile);
            }
            let mut out = vec![];
            CellList::default().find(&p, &cell, 0.7, &mut out);
            let want = brute(&p, &cell, 0.7);
            assert_eq!(out, want, "L {l} δ {offset}");
            let across =
                want.iter().filter(|&&(i, j)| (p.pos[i as usize].y - p.pos[j as usize].y).abs() > 0.45 * l).count();
            assert!(across > 0, "no pair across the boundary at L {l}");
        }
    }

    #[test]
    fn skin_counts_the_change_of_the_shift() {
        let mut cell = Cell::lees_edwards(10.0, 10.0, 10.0);
        let mut p = Particles::default();
        p.push(V3::new(1.0, 1.0, 1.0), 1.0, 1.0, Kind::Mobile);
        let mut skin = Skin::default();
        skin.record(&p, &cell);
        if let Some(le) = &mut cell.le {
            le.velocity = 10.0;
        }
        assert!(!skin.needs_rebuild(&p, &cell, 0.3, 3.6));
        cell.advance_shift(0.0099); // Δδ = 0.099: 3Δδ ≈ skin
        assert!(!skin.needs_rebuild(&p, &cell, 0.3, 3.6));
        cell.advance_shift(0.0002);
        assert!(skin.needs_rebuild(&p, &cell, 0.3, 3.6));
    }
}
