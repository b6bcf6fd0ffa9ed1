//! The preparation protocol of §II D: radii from a Gaussian, spheres placed at
//! random in a dilute box between two rough plates, then (in the stepper)
//! compression in y to the target solid fraction before shear starts.
//!
//! Lees–Edwards cell ([`crate::params::BoundaryKind::LeesEdwards`]): no plates;
//! the spheres are placed at random in a periodic cube at φ = [`PHI_DILUTE`],
//! and the stepper compresses the whole cube affinely to the target φ
//! ([`crate::boundary::LeesEdwards`]). The final cube has side
//! L = (V_solid/φ)^(1/3) (Yade's reference case: N = 1000, φ = 0.5, L ≈ 20.4a).

use crate::params::{Control, Params, WallKind};
use crate::rng::Rng;
use crate::state::{Cell, Kind, Particles, V3};
use crate::walls;

/// Solid fraction of the initial dilute random placement. The paper's box of
/// 30a × 120a × 30a for 5000 spheres is φ ≈ 0.19 (§II D).
pub const PHI_DILUTE: f64 = 0.19;

/// Centre spacing of the plate lattice, in units of a (mean diameter + 2.5 %).
pub const PLATE_SPACING: f64 = 2.05;
/// In-plane jitter of plate spheres (± this, units of a).
pub const PLATE_JITTER_XZ: f64 = 0.1;
/// Out-of-plane jitter of plate spheres (± this, units of a): the roughness of the plate.
pub const PLATE_JITTER_Y: f64 = 0.25;
pub use crate::params::PLATE_EXCLUSION;

pub use crate::sizes::{radii, solid_volume};

/// Plate gap H for which the mobile spheres fill the fraction φ of the cell
/// between the plates (nominal solid fraction); `exclusion` is
/// [`Params::wall_exclusion`].
pub fn gap_for_phi(solid: f64, area: f64, phi: f64, exclusion: f64) -> f64 {
    solid / (area * phi) + 2.0 * exclusion
}

/// Nominal solid fraction for plate gap H.
pub fn phi_for_gap(solid: f64, area: f64, gap: f64, exclusion: f64) -> f64 {
    solid / (area * (gap - 2.0 * exclusion))
}

/// Wall pressure at which the compression stage stops early: the target
/// pressure at imposed pressure, none at imposed volume.
pub fn compression_pressure_stop(p: &Params) -> f64 {
    match p.control() {
        Control::ImposedVolume { .. } => f64::INFINITY,
        Control::ImposedPressure { iv } => 1.0 / iv,
    }
}

/// Adds one rough plate: a triangular lattice of spheres fitted to the
/// periodic cell, with polydisperse radii and random jitter (in-plane
/// ±0.1a, out-of-plane ±0.25a) so that it is rough and no crystal is imposed.
/// The triangular holes (centre to neighbour ≈ 1.18a) are too small for a
/// mobile sphere to pass.
fn add_plate(p: &mut Particles, cell: &Cell, y0: f64, kind: Kind, poly: f64, rng: &mut Rng) {
    let nx = ((cell.lx / PLATE_SPACING).round() as usize).max(2);
    let row = PLATE_SPACING * 3f64.sqrt() / 2.0;
    let mut nz = ((cell.lz / row).round() as usize).max(2);
    if nz % 2 == 1 {
        nz += 1;
    }
    let (sx, sz) = (cell.lx / nx as f64, cell.lz / nz as f64);
    for iz in 0..nz {
        for ix in 0..nx {
            let shift = if iz % 2 == 1 { 0.5 * sx } else { 0.0 };
            let mut x = V3::new(
                ix as f64 * sx + shift + PLATE_JITTER_XZ * (2.0 * rng.uniform() - 1.0),
                y0 + PLATE_JITTER_Y * (2.0 * rng.uniform() - 1.0),
                iz as f64 * sz + PLATE_JITTER_XZ * (2.0 * rng.uniform() - 1.0),
            );
            cell.wrap(&mut x);
            let r = 1.0 + poly * rng.normal().clamp(-3.0, 3.0);
            p.push(x, r, 1.0, kind);
        }
    }
}

/// Builds the initial state: mobile spheres at random without overlap in a
/// dilute box (φ = [`PHI_DILUTE`]) between two rough plates. Returns the
/// particles and the cell. `density` is ρ in internal units (= St).
pub fn initial_state_plates(p: &Params, density: f64) -> (Particles, Cell) {
    let mut rng = Rng::new(p.seed);
    let r = radii(p.n, p.polydispersity, &mut rng);
    let area = p.lx * p.lz;
    let solid = solid_volume(&r);
    let r_max = r.iter().cloned().fold(0.0, f64::max);
    // Dilute box, but never thinner than a few diameters (tiny test systems).
    let gap = gap_for_phi(solid, area, PHI_DILUTE, p.wall_exclusion()).max(8.0 * r_max + 2.0);
    let cell = Cell::plates(p.lx, p.lz, 0.0, gap);
    let mut parts = Particles::default();
    // Mobile centres stay 2.6a from the plate planes: clear of plate spheres
    // of radius ≤ 1.15a lifted by ≤ 0.25a (lattice) or centred behind the face (slab).
    let (lo, hi) = (2.6, gap - 2.6);
    let grid = PlacementGrid::new(&cell, lo, hi, 2.0 * r_max, false);
    let mut grid = grid;
    for &ri in &r {
        // Dart throwing; at φ ≈ 0.19 acceptance is high.
        let mut attempts = 0u32;
        loop {
            attempts += 1;
            let x = V3::new(rng.uniform() * p.lx, lo + rng.uniform() * (hi - lo), rng.uniform() * p.lz);
            if grid.free(&cell, &parts, &x, ri) || attempts > 100_000 {
                grid.insert(&x, parts.len());
                parts.push(x, ri, density, Kind::Mobile);
                break;
            }
        }
    }
    match p.wall_kind() {
        WallKind::Lattice => {
            add_plate(&mut parts, &cell, 0.0, Kind::Bottom, p.polydispersity, &mut rng);
            add_plate(&mut parts, &cell, gap, Kind::Top, p.polydispersity, &mut rng);
        }
        WallKind::Slab => {
            let t = p.wall_thickness.unwrap_or(walls::SLAB_THICKNESS);
            walls::add_slabs(&mut parts, &cell, t, p.polydispersity, &mut rng);
        }
    }
    (parts, cell)
}

/// Side of the cubic Lees–Edwards cell in which `solid` fills the fraction φ.
pub fn side_for_phi(solid: f64, phi: f64) -> f64 {
    (solid / phi).cbrt()
}

/// Lees–Edwards initial state: all `n` spheres mobile, placed at random without
/// overlap (0.05a clearance) in a periodic cube at φ = [`PHI_DILUTE`]. Returns
/// the particles and the (unsheared) cell.
pub fn initial_state_periodic(p: &Params, density: f64) -> (Particles, Cell) {
    let mut rng = Rng::new(p.seed);
    let r = radii(p.n, p.polydispersity, &mut rng);
    let l = side_for_phi(solid_volume(&r), PHI_DILUTE);
    let cell = Cell::lees_edwards(l, l, l);
    let r_max = r.iter().cloned().fold(0.0, f64::max);
    let mut grid = PlacementGrid::new(&cell, 0.0, l, 2.0 * r_max, true);
    let mut parts = Particles::default();
    for &ri in &r {
        let mut attempts = 0u32;
        loop {
            attempts += 1;
            let x = V3::new(rng.uniform() * l, rng.uniform() * l, rng.uniform() * l);
            if grid.free(&cell, &parts, &x, ri) || attempts > 100_000 {
                grid.insert(&x, parts.len());
                parts.push(x, ri, density, Kind::Mobile);
                break;
            }
        }
    }
    (parts, cell)
}

/// Uniform grid of already-placed spheres for overlap checks during placement.
struct PlacementGrid {
    n: [usize; 3],
    side: [f64; 3],
    lo: f64,
    /// Periodic in y too (Lees–Edwards cell, unsheared while placing).
    periodic_y: bool,
    cells: Vec<Vec<usize>>,
}

impl PlacementGrid {
    fn new(cell: &Cell, lo: f64, hi: f64, min_side: f64, periodic_y: bool) -> Self {
        let n = [
            ((cell.lx / min_side).floor() as usize).max(1),
            (((hi - lo) / min_side).floor() as usize).max(1),
            ((cell.lz / min_side).floor() as usize).max(1),
        ];
        let side = [cell.lx / n[0] as f64, (hi - lo).max(1e-9) / n[1] as f64, cell.lz / n[2] as f64];
        PlacementGrid { n, side, lo, periodic_y, cells: vec![Vec::new(); n[0] * n[1] * n[2]] }
    }

    fn idx(&self, x: &V3) -> [isize; 3] {
        [
            (x.x / self.side[0]).floor() as isize,
            ((x.y - self.lo) / self.side[1]).floor() as isize,
            (x.z / self.side[2]).floor() as isize,
        ]
    }

    fn insert(&mut self, x: &V3, k: usize) {
        let i = self.idx(x);
        let c = self.flat(i[0], i[1].clamp(0, self.n[1] as isize - 1), i[2]);
        self.cells[c].push(k);
    }

    fn flat(&self, ix: isize, iy: isize, iz: isize) -> usize {
        let x = ix.rem_euclid(self.n[0] as isize) as usize;
        let z = iz.rem_euclid(self.n[2] as isize) as usize;
        (iy as usize * self.n[2] + z) * self.n[0] + x
    }

    fn free(&self, cell: &Cell, parts: &Particles, x: &V3, r: f64) -> bool {
        let i = self.idx(x);
        for dy in -1..=1 {
            let mut iy = i[1] + dy;
            if self.periodic_y {
                iy = iy.rem_euclid(self.n[1] as isize);
            }
            if iy < 0 || iy >= self.n[1] as isize {
                continue;
            }
            for dz in -1..=1 {
                for dx in -1..=1 {
                    for &k in &self.cells[self.flat(i[0] + dx, iy, i[2] + dz)] {
                        // A small clearance (0.05a) so that no pair starts in asperity contact.
                        if cell.delta(x, &parts.pos[k]).norm() < r + parts.radius[k] + 0.05 {
                            return false;
                        }
                    }
                }
            }
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::BoundaryKind;

    #[test]
    fn radii_have_unit_mean_and_requested_spread() {
        let mut rng = Rng::new(1);
        let r = radii(20000, 0.05, &mut rng);
        let m = r.iter().sum::<f64>() / r.len() as f64;
        let sd = (r.iter().map(|x| (x - m).powi(2)).sum::<f64>() / r.len() as f64).sqrt();
        assert!((m - 1.0).abs() < 1e-12);
        assert!((sd - 0.05).abs() < 0.002, "{sd}");
    }

    #[test]
    fn initial_packing_has_no_overlaps_and_is_dilute() {
        let p = Params { n: 500, lx: 12.0, lz: 12.0, iv: Some(0.1), ..Params::default() };
        let (parts, cell) = initial_state_plates(&p, 0.01);
        let mobile: Vec<usize> = (0..parts.len()).filter(|&k| parts.kind[k] == Kind::Mobile).collect();
        assert_eq!(mobile.len(), 500);
        for &i in &mobile {
            for k in 0..parts.len() {
                if k != i {
                    let d = cell.delta(&parts.pos[i], &parts.pos[k]).norm();
                    assert!(d > parts.radius[i] + parts.radius[k], "overlap {i} {k}");
                }
            }
        }
        let phi = phi_for_gap(solid_volume(&parts.radius[..500]), cell.area(), cell.gap(), p.wall_exclusion());
        assert!((phi - PHI_DILUTE).abs() < 1e-9, "{phi}");
    }

    #[test]
    fn periodic_initial_packing_has_no_overlaps_across_any_face() {
        let p = Params { n: 400, phi: Some(0.5), boundary: Some(BoundaryKind::LeesEdwards), ..Params::default() };
        let (parts, cell) = initial_state_periodic(&p, 0.01);
        assert_eq!(parts.len(), 400);
        assert!(parts.kind.iter().all(|k| *k == Kind::Mobile));
        assert!(cell.periodic_y() && cell.lx == cell.gap() && cell.lz == cell.lx);
        for i in 0..400 {
            assert!(parts.pos[i].iter().all(|&c| (0.0..cell.lx).contains(&c)));
            for k in i + 1..400 {
                let d = cell.delta(&parts.pos[i], &parts.pos[k]).norm();
                assert!(d > parts.radius[i] + parts.radius[k], "overlap {i} {k}");
            }
        }
        let phi = solid_volume(&parts.radius) / cell.volume();
        assert!((phi - PHI_DILUTE).abs() < 1e-12, "{phi}");
    }
}
