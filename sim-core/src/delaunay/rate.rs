//! Reference packings and the triangulation rate, for `sweep bench
//! --triangulation` and `examples/delaunay_rate.rs` (one copy of each).

use super::periodic::DEFAULT_PAD;
use super::{DelaunayError, Periodic, Regular};
use crate::neighbours::{CellList, PairFinder};
use crate::rng::Rng;
use crate::state::{Cell, Kind, Particles, V3};
use std::time::Instant;

/// N spheres with radii uniform in [0.95, 1.05] at volume fraction φ in a cubic
/// periodic (Lees–Edwards, unsheared) cell: random positions, then overlaps
/// pushed apart until the largest is below 10⁻³ a.
pub fn packing(n: usize, phi: f64, seed: u64) -> (Particles, Cell) {
    let mut rng = Rng::new(seed);
    let radii: Vec<f64> = (0..n).map(|_| 0.95 + 0.1 * rng.uniform()).collect();
    let vol: f64 = radii.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r * r * r).sum();
    let l = (vol / phi).cbrt();
    let cell = Cell::lees_edwards(l, l, l);
    let mut p = Particles::default();
    for &r in &radii {
        p.push(V3::new(rng.uniform() * l, rng.uniform() * l, rng.uniform() * l), r, 1.0, Kind::Mobile);
    }
    let mut pairs = vec![];
    let mut finder = CellList::default();
    for _ in 0..20_000 {
        finder.find(&p, &cell, 0.0, &mut pairs);
        let mut worst = 0.0f64;
        for &(i, j) in &pairs {
            let (i, j) = (i as usize, j as usize);
            let d = cell.delta(&p.pos[i], &p.pos[j]);
            let dist = d.norm();
            let o = p.radius[i] + p.radius[j] - dist;
            worst = worst.max(o);
            let push = d * (0.5 * (o + 1e-4) / dist.max(1e-12));
            p.pos[i] -= push;
            p.pos[j] += push;
        }
        for x in p.pos.iter_mut() {
            let mut v = V3::zeros();
            cell.wrap_y(x, &mut v);
            cell.wrap(x);
        }
        if worst < 1e-3 {
            break;
        }
    }
    (p, cell)
}

/// Triangulation rates of one packing, every round.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Rate {
    /// Spheres.
    pub n: usize,
    /// Plain (non-periodic) regular triangulation, points per second, per round.
    pub plain: Vec<f64>,
    /// Periodic triangulation with its ghost band (5a), real spheres per
    /// second (the ghosts are part of the work), per round.
    pub periodic: Vec<f64>,
    /// Ghost points per real sphere of the periodic triangulation.
    pub ghosts_per_sphere: f64,
    /// Periodic triangulation from the default band [`DEFAULT_PAD`] (the
    /// finder's), real spheres per second, per round.
    pub default_band: Vec<f64>,
    /// Ghost points per real sphere with the default band (images the check
    /// added beyond it included).
    pub default_ghosts_per_sphere: f64,
}

/// The median of `v` (the mean of the middle two of an even count; NaN when empty).
pub fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

#[cfg(test)]
mod median_tests {
    #[test]
    fn median_of_an_even_count_is_the_mean_of_the_middle_two() {
        assert_eq!(super::median(&[3.0, 1.0]), 2.0);
        assert_eq!(super::median(&[5.0, 1.0, 3.0]), 3.0);
        assert_eq!(super::median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(super::median(&[]).is_nan());
    }
}

/// Times `rounds` triangulations of the 5 % polydisperse packing of `n`
/// spheres at φ = 0.45 ([`packing`], seed n), plain, periodic from the 5a band
/// and periodic from the default band, alternately.
pub fn rate(n: usize, rounds: usize) -> Result<Rate, DelaunayError> {
    let (p, cell) = packing(n, 0.45, n as u64);
    let pts: Vec<[f64; 3]> = p.pos.iter().map(|x| [x.x, x.y, x.z]).collect();
    let w: Vec<f64> = p.radius.iter().map(|r| r * r).collect();
    let checked = vec![true; n];
    let mut r = Rate {
        n,
        plain: vec![],
        periodic: vec![],
        ghosts_per_sphere: 0.0,
        default_band: vec![],
        default_ghosts_per_sphere: 0.0,
    };
    for _ in 0..rounds {
        let t = Instant::now();
        let tri = Regular::new(&pts, &w, None)?;
        r.plain.push(n as f64 / t.elapsed().as_secs_f64());
        std::hint::black_box(&tri);
        let t = Instant::now();
        let pt = Periodic::build(&p.pos, &p.radius, &checked, &cell, 5.0)?;
        r.periodic.push(n as f64 / t.elapsed().as_secs_f64());
        r.ghosts_per_sphere = pt.tri.n_points() as f64 / n as f64 - 1.0;
        let t = Instant::now();
        let pt = Periodic::build(&p.pos, &p.radius, &checked, &cell, DEFAULT_PAD)?;
        r.default_band.push(n as f64 / t.elapsed().as_secs_f64());
        r.default_ghosts_per_sphere = pt.tri.n_points() as f64 / n as f64 - 1.0;
    }
    Ok(r)
}
