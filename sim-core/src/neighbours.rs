//! The neighbour stage: which pairs the laws see.
//!
//! A pair (i, j) is listed when its surface gap is below `reach` =
//! lubrication cutoff + skin. The list is rebuilt only when a pair not listed
//! could have come within the cutoff (a Verlet-list criterion), so every pair
//! within the cutoff at any step between rebuilds is listed. Displacements are
//! measured relative to the mean shear since the build ([`Skin::needs_rebuild`]):
//! in the lab frame, a body near a plate or the Lees–Edwards boundary moves
//! ~L_y/2 per unit strain and the list would be rebuilt every ~10⁻² strain;
//! relative to the shear only the non-affine motion and the shear across one
//! pair's own height count.
//!
//! Lees–Edwards cell: the y direction is periodic too (bins over [0, L_y)). A
//! bin row across the y boundary is searched around x ± δ (the image one period
//! down is shifted by −δ, one up by +δ), so no x bins beyond the usual three per
//! row are needed. The skin criterion adds the change of δ since the build
//! ([`Skin::needs_rebuild`]).
//!
//! Finders sit behind the [`PairFinder`] trait: the cell list, O(N) per build,
//! and the paper's Delaunay graph (§II C, [`crate::delaunay`]), selected by the
//! `neighbours` parameter ([`crate::finder::Neighbours`]); the stepper calls either on the
//! same skin criterion (`crate::sim`).

use crate::state::{min_image, Cell, Kind, LeShift, Particles, V3};
use serde::{Deserialize, Serialize};

/// Finds candidate pairs. Implementations must return pairs with i < j,
/// sorted and unique, and never a plate–plate pair.
pub trait PairFinder {
    /// Fills `out` with all pairs whose surface gap is below `reach`.
    fn find(&mut self, p: &Particles, cell: &Cell, reach: f64, out: &mut Vec<(u32, u32)>);
}

/// Linked-cell finder: bins bodies into cubes of side ≥ 2 r_max + reach and
/// tests the 27 surrounding cubes (periodic in x and z). Its bins are scratch
/// (not serialised).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct CellList {
    #[serde(skip)]
    head: Vec<u32>,
    #[serde(skip)]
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
        let periodic = cell.periodic_y.then_some(cell.shift);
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

/// Margin (a) of the sheared-frame bound for rounding: δ and `travelled` are
/// advanced separately, and the reach test accepts gaps 10⁻¹² above the cutoff.
const SLACK: f64 = 1e-8;

/// Positions at the last build, for the skin criterion.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Skin {
    /// Positions when the list was last built.
    pub reference: Vec<V3>,
    /// Number of rebuilds so far.
    pub builds: u64,
    /// Lees–Edwards only: L_x and the shift's `travelled` at the last build.
    pub le_at_build: Option<(f64, f64)>,
    /// L_y (the plate gap, or the Lees–Edwards period) at the last build.
    pub ly_at_build: f64,
    /// With plates: one body of the bottom plate and one of the top plate,
    /// whose displacements give the mean shear since the build.
    pub plate_refs: Option<(u32, u32)>,
}

impl Skin {
    /// True when some listed pair may have come within the cutoff unlisted,
    /// i.e. when the bound below reaches `skin`. `max_centre` is the largest
    /// centre distance of a listed pair (2 r_max + cutoff + skin); a pair
    /// within the cutoff has centre distance at most `max_centre − skin`.
    ///
    /// **Relative to the mean shear** (default). Any linear field
    /// u(y) = g (y − c) x̂ may be subtracted from the displacements: with
    /// w_b = Δx_b − g (y_b − c) x̂ (y_b now), a pair's separation changes by
    /// Δd = w_j − w_i + g d_y x̂, and |d_y| ≤ 2 r_max + cutoff when the pair is
    /// within the cutoff now. So no unlisted pair can be within the cutoff while
    ///
    ///   2 max_b |w_b| + |g| (2 r_max + cutoff) + |L_y − L_y,build| < skin
    ///
    /// (the last term only in a Lees–Edwards cell).
    ///
    /// g is the strain since the build: Δ`travelled` / L_y in a Lees–Edwards
    /// cell, the plates' relative displacement over their distance with plates
    /// (any g is a valid bound; these make w the non-affine motion, ~10⁻² a per
    /// 10⁻² strain, where the lab-frame displacement of a body near a plate or
    /// the Lees–Edwards boundary is ~L_y/2 per unit strain). Lees–Edwards: the
    /// displacement of a body that crossed the y boundary is read through its
    /// image, whose x in the sheared frame is x + δ − g L_y = x + δ_build (mod
    /// L_x), so crossings cost nothing; the last term covers pairs across the
    /// boundary while the servo changes L_y. Not used while the preparation
    /// scales the cell (L_x ≠ L_x,build): then the lab-frame bound applies.
    ///
    /// **Lab frame** (while the cell is scaled; the tests compare both bounds).
    /// Lees–Edwards cell: a pair across the y boundary also approaches by the
    /// change Δδ of the shift, and a body that crossed the boundary was shifted
    /// by δ at its crossing, not by the current δ (its displacement read through
    /// [`Cell::delta`] is off by at most Δδ); during the preparation the cell is
    /// scaled by s = L_x/L_x,build, which changes the centre distance of a listed
    /// pair by at most |1 − s| `max_centre` and moves the bodies affinely (the
    /// reference positions are scaled before comparing). So the bound is
    /// 2 (max |Δx| + Δδ) + Δδ + |1 − s| max_centre ≤ skin; with plates, 2 max |Δx| ≤ skin.
    pub fn needs_rebuild(&self, p: &Particles, cell: &Cell, skin: f64, max_centre: f64) -> bool {
        self.needs_rebuild_in(p, cell, skin, max_centre, true)
    }

    /// [`Skin::needs_rebuild`] relative to the mean shear (`affine`) or in the lab frame.
    fn needs_rebuild_in(&self, p: &Particles, cell: &Cell, skin: f64, max_centre: f64, affine: bool) -> bool {
        if self.reference.len() != p.len() {
            return true;
        }
        let within = max_centre - skin;
        match (cell.periodic_y.then_some(&cell.shift), self.le_at_build) {
            (None, _) if affine => self.sheared_plates(p, cell, skin, within),
            (None, _) => {
                let lim2 = 0.25 * skin * skin;
                p.pos.iter().zip(&self.reference).any(|(x, r)| cell.delta(r, x).norm_squared() > lim2)
            }
            (Some(le), Some((lx0, travelled0))) if affine && cell.lx == lx0 => {
                self.sheared_le(p, cell, le, travelled0, skin, within)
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

    /// The bound relative to the mean shear in a Lees–Edwards cell of
    /// unchanged L_x (see [`Skin::needs_rebuild`]).
    fn sheared_le(&self, p: &Particles, cell: &Cell, le: &LeShift, travelled0: f64, skin: f64, within: f64) -> bool {
        let (lx, lz, ly) = (cell.lx, cell.lz, cell.gap());
        let moved = le.travelled - travelled0;
        let g = moved / ly;
        let extra = g.abs() * within + (ly - self.ly_at_build).abs();
        // The second test keeps |Δx| < 2 L_x below, where one image correction suffices.
        if !(extra < skin && g.abs() * ly < lx) {
            return true;
        }
        // x of the image one period up in the sheared frame: δ − g L_y = δ_build (mod L_x).
        let mut up = le.offset - moved;
        up -= lx * (up / lx).round();
        let c = 0.5 * ly;
        let Some(lim2) = margin2(skin, extra) else {
            return true;
        };
        p.pos.iter().zip(&self.reference).any(|(x, r)| {
            let mut d = x - r;
            d.x -= g * (x.y - c);
            if d.y > 0.5 * ly {
                d.y -= ly;
                d.x -= up;
            } else if d.y < -0.5 * ly {
                d.y += ly;
                d.x += up;
            }
            beyond(d, lx, lz, lim2)
        })
    }

    /// The bound relative to the mean shear between plates (see
    /// [`Skin::needs_rebuild`]); g = 0 when the plates are not known.
    fn sheared_plates(&self, p: &Particles, cell: &Cell, skin: f64, within: f64) -> bool {
        let (lx, lz) = (cell.lx, cell.lz);
        let (mut g, mut x0, mut c, mut span) = (0.0, 0.0, 0.0, 0.0);
        if let Some((ib, it)) = self.plate_refs {
            let (ib, it) = (ib as usize, it as usize);
            if it >= p.len() || ib >= p.len() {
                return true;
            }
            let db = min_image(p.pos[ib].x - self.reference[ib].x, lx);
            let dt = min_image(p.pos[it].x - self.reference[it].x, lx);
            let h = p.pos[it].y - p.pos[ib].y;
            if h > 0.0 {
                (g, x0, c, span) = ((dt - db) / h, db, p.pos[ib].y, 2.0 * h);
            }
        }
        // No L_y term: without periodic images in y the plates' motion is in w.
        let extra = g.abs() * within;
        // The second test keeps |Δx| < 2 L_x below (bodies lie within 2h of the bottom plate).
        if !(extra < skin && g.abs() * span < 0.5 * lx) {
            return true;
        }
        let Some(lim2) = margin2(skin, extra) else {
            return true;
        };
        p.pos.iter().zip(&self.reference).any(|(x, r)| {
            let mut d = x - r;
            if x.y - c > span || c - x.y > span {
                return true;
            }
            d.x -= x0 + g * (x.y - c);
            beyond(d, lx, lz, lim2)
        })
    }

    /// Records the state at a build: positions, L_y, the plates' reference
    /// bodies and, for Lees–Edwards, L_x and the shift travelled.
    pub fn record(&mut self, p: &Particles, cell: &Cell) {
        self.reference.clone_from(&p.pos);
        self.builds += 1;
        self.le_at_build = cell.periodic_y.then_some((cell.lx, cell.shift.travelled));
        self.ly_at_build = cell.gap();
        let first = |k: Kind| p.kind.iter().position(|&q| q == k).map(|i| i as u32);
        self.plate_refs = match (cell.periodic_y, first(Kind::Bottom), first(Kind::Top)) {
            (false, Some(b), Some(t)) => Some((b, t)),
            _ => None,
        };
    }
}

/// The square of the largest displacement the sheared-frame bound allows,
/// ((skin − extra)/2 − [`SLACK`])², or `None` when that margin is used up.
#[inline]
fn margin2(skin: f64, extra: f64) -> Option<f64> {
    let lim = 0.5 * (skin - extra) - SLACK;
    (lim > 0.0).then_some(lim * lim)
}

/// Whether the sheared-frame displacement `d` (x and z not yet wrapped,
/// |d.x| < 2 L_x) lies beyond √`lim2`; a NaN counts as beyond.
#[inline(always)]
#[allow(clippy::neg_cmp_op_on_partial_ord)]
fn beyond(mut d: V3, lx: f64, lz: f64, lim2: f64) -> bool {
    d.x = min_image(d.x, lx);
    d.z = min_image(d.z, lz);
    !(d.norm_squared() <= lim2)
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
            cell.shift = crate::state::LeShift { offset, velocity: 0.9 * l, travelled: 0.0 };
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

    /// Sheared random bodies (affine shear at γ̇ = 1 plus a random non-affine
    /// velocity of 0.4 a γ̇ that changes every 50 steps; Lees–Edwards: y
    /// wraps, and L_y breathing by ±0.2 % as under the servo; plates: walls at
    /// ±γ̇h/2), `steps` steps of dt = 0.002. Rebuilds whenever the criterion
    /// asks (never if `rebuild` is false) and checks at every other step that
    /// every pair within the cutoff is listed. Returns (rebuilds, misses).
    fn sheared_run(le: bool, affine: bool, rebuild: bool, steps: usize) -> (usize, usize) {
        let (l, cutoff, skin, dt) = (12.0, 0.5, 0.3, 0.002);
        let mut cell = if le { Cell::lees_edwards(l, l, l) } else { Cell::plates(l, l, 0.0, l) };
        let mut rng = Rng::new(11);
        let mut p = Particles::default();
        if !le {
            for (y, kind) in [(0.0, Kind::Bottom), (l, Kind::Top)] {
                for a in 0..6 {
                    for b in 0..6 {
                        p.push(V3::new(2.0 * a as f64 + 1.0, y, 2.0 * b as f64 + 1.0), 1.0, 1.0, kind);
                    }
                }
            }
        }
        for _ in 0..300 {
            let y = if le { rng.uniform() * l } else { 1.5 + rng.uniform() * (l - 3.0) };
            p.push(V3::new(rng.uniform() * l, y, rng.uniform() * l), 0.9 + 0.2 * rng.uniform(), 1.0, Kind::Mobile);
        }
        let n = p.len();
        let mut noise = vec![V3::zeros(); n];
        let max_centre = 2.0 * 1.1 + cutoff + skin;
        let (mut finder, mut listed, mut skin_state) = (CellList::default(), vec![], Skin::default());
        finder.find(&p, &cell, cutoff + skin, &mut listed);
        skin_state.record(&p, &cell);
        let (mut builds, mut misses) = (0, 0);
        for step in 0..steps {
            if step % 50 == 0 {
                for w in noise.iter_mut() {
                    *w = V3::new(rng.normal(), rng.normal(), rng.normal()) * (0.4 / 3f64.sqrt());
                }
            }
            let h = cell.gap();
            for k in 0..n {
                let v = match p.kind[k] {
                    Kind::Bottom => V3::new(-0.5 * h, 0.0, 0.0),
                    Kind::Top => V3::new(0.5 * h, 0.0, 0.0),
                    Kind::Mobile => {
                        let y = p.pos[k].y;
                        if !le && (y < 1.2 && noise[k].y < 0.0 || y > l - 1.2 && noise[k].y > 0.0) {
                            noise[k].y = -noise[k].y;
                        }
                        V3::new(y - 0.5 * h, 0.0, 0.0) + noise[k]
                    }
                };
                p.vel[k] = v;
                p.pos[k] += v * dt;
                let (mut x, mut v) = (p.pos[k], p.vel[k]);
                cell.wrap_y(&mut x, &mut v);
                cell.wrap(&mut x);
                p.pos[k] = x;
            }
            if cell.periodic_y {
                cell.shift.velocity = cell.y_top;
                // The servo's affine breathing of L_y (x unchanged).
                let w = 2.0 * std::f64::consts::PI / 400.0;
                let s = 1.0 + 0.002 * w * (w * step as f64).cos();
                cell.y_top *= s;
                for x in p.pos.iter_mut() {
                    x.y *= s;
                }
            }
            cell.advance_shift(dt);
            if rebuild && skin_state.needs_rebuild_in(&p, &cell, skin, max_centre, affine) {
                finder.find(&p, &cell, cutoff + skin, &mut listed);
                skin_state.record(&p, &cell);
                builds += 1;
            } else {
                misses += brute(&p, &cell, cutoff).iter().filter(|q| listed.binary_search(q).is_err()).count();
            }
        }
        (builds, misses)
    }

    #[test]
    fn no_pair_enters_the_cutoff_unlisted_under_shear() {
        for le in [true, false] {
            let (lab, lab_miss) = sheared_run(le, false, true, 1500);
            let (aff, aff_miss) = sheared_run(le, true, true, 1500);
            assert_eq!((lab_miss, aff_miss), (0, 0), "le {le}: rebuilds lab {lab} / sheared {aff}");
            // The sheared-frame bound sees only the non-affine motion: fewer rebuilds
            // (377 → 42 with Lees–Edwards, 115 → 41 between these close plates).
            assert!(aff > 0 && 2 * aff < lab, "le {le}: rebuilds lab {lab} / sheared {aff}");
            // The check can fail: without rebuilds pairs do enter unlisted.
            let (_, never) = sheared_run(le, true, false, 1500);
            assert!(never > 0, "le {le}");
        }
    }

    #[test]
    fn skin_counts_the_change_of_the_shift() {
        let mut cell = Cell::lees_edwards(10.0, 10.0, 10.0);
        let mut p = Particles::default();
        p.push(V3::new(1.0, 1.0, 1.0), 1.0, 1.0, Kind::Mobile);
        let mut skin = Skin::default();
        skin.record(&p, &cell);
        cell.shift.velocity = 10.0;
        // Lab frame: 3Δδ ≤ skin.
        assert!(!skin.needs_rebuild_in(&p, &cell, 0.3, 3.6, false));
        cell.advance_shift(0.0099); // Δδ = 0.099: 3Δδ ≈ skin
        assert!(!skin.needs_rebuild_in(&p, &cell, 0.3, 3.6, false));
        cell.advance_shift(0.0002);
        assert!(skin.needs_rebuild_in(&p, &cell, 0.3, 3.6, false));
        // Sheared frame: the strain g = Δδ/L_y times the centre distance of a
        // pair within the cutoff (3.6 − 0.3) ≤ skin, i.e. Δδ ≤ 0.909, for a
        // body on the mid-plane, which the mean shear does not move...
        p.pos[0].y = 5.0;
        skin.record(&p, &cell);
        assert!(!skin.needs_rebuild_in(&p, &cell, 0.3, 3.6, true));
        cell.advance_shift(0.0898); // Δδ = 0.898
        assert!(!skin.needs_rebuild_in(&p, &cell, 0.3, 3.6, true));
        cell.advance_shift(0.0020); // Δδ = 0.918
        assert!(skin.needs_rebuild_in(&p, &cell, 0.3, 3.6, true));
        // ... while a body at rest in the lab off the mid-plane moves relative to it.
        p.pos[0].y = 1.0;
        skin.record(&p, &cell);
        cell.advance_shift(0.0100); // g = 0.01: |w| = 4g, 2|w| + 3.3 g = 0.113
        assert!(!skin.needs_rebuild_in(&p, &cell, 0.3, 3.6, true));
        cell.advance_shift(0.0170); // g = 0.027: 0.305
        assert!(skin.needs_rebuild_in(&p, &cell, 0.3, 3.6, true));
    }
}
