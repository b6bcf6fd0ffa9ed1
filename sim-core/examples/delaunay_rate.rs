//! Speed and facts of the regular triangulation (`sim_core::delaunay`).
//!
//! `cargo run --release -p sim-core --example delaunay_rate -- 1000 5000 20000`
//! prints, per N, the insertion rate (points/s, median of 5) of a plain
//! triangulation of a random 5 % polydisperse packing at φ = 0.45, and of the
//! periodic one (per real sphere, ghosts included in the work).
//! `-- facts` prints edges per sphere and the largest / 99th-percentile edge
//! gap at φ = 0.30, 0.45, 0.55 (`-- facts [N [band]]`, N = 4000, initial band 5a), with the pairs a 1.0a cutoff misses.
//! `-- phases [N…]` splits the periodic build (ghosts, triangulation, band check) and prints the walk and power-test counts per point.
//! `-- lattice [m]` times the m³ simple cubic lattice (degenerate input).
//! `-- policy [N [tolerance [max_calls]]]` shears a packing (affine shear plus a random non-affine
//! velocity 0.4 a γ̇, as in the neighbour-list tests) and compares the time
//! spent finding pairs per step, cell list against the Delaunay finder, each
//! called when the cell list's skin criterion asks (lub cutoff 1.0, skin 0.1),
//! alternating rounds, per unit strain and per step at the runs' dt = 1.589·10⁻⁵
//! strain (the calls per strain do not depend on dt); it also samples the
//! stale edges at each call, before the finder updates its pairs.

use sim_core::delaunay::finder::{not_minimum_image, triangulation_pairs};
use sim_core::delaunay::rate::{self, packing};
use sim_core::delaunay::{DelaunayConfig, DelaunayFinder, Periodic, Regular};
use sim_core::neighbours::{CellList, PairFinder, Skin};
use sim_core::rng::Rng;
use sim_core::state::{Cell, Particles, V3};
use std::time::Instant;

fn median(v: Vec<f64>) -> f64 {
    rate::median(&v)
}

fn rates(ns: &[usize]) {
    println!("N       plain points/s (median of 5; rounds)        periodic real spheres/s (median; ghosts per sphere)        default band (median; ghosts)");
    for &n in ns {
        let r = rate::rate(n, 5).unwrap();
        let fmt = |v: &[f64]| v.iter().map(|x| format!("{:.0}", x)).collect::<Vec<_>>().join(" ");
        println!(
            "{n:<7} {:>8.0} ({})   {:>8.0} ({}; {:.2})   {:>8.0} ({}; {:.2})",
            rate::median(&r.plain),
            fmt(&r.plain),
            rate::median(&r.periodic),
            fmt(&r.periodic),
            r.ghosts_per_sphere,
            rate::median(&r.default_band),
            fmt(&r.default_band),
            r.default_ghosts_per_sphere
        );
    }
}

/// `-- phases [N…]`: the periodic build from several initial bands (time,
/// points, passes, images added beyond the band), the triangulation alone on
/// the 5a build's points and its work counters; median of 5 rounds.
fn phases(ns: &[usize]) {
    let ns = if ns.is_empty() { vec![1000, 5000, 20000] } else { ns.to_vec() };
    for n in ns {
        let (p, cell) = packing(n, 0.45, n as u64);
        let checked = vec![true; n];
        println!("N = {n}: band  build ms  points/sphere  passes  added");
        let mut reference = None;
        for pad in [5.0, 4.0, 3.5, 3.0, 2.5, 2.0, 1.5] {
            let mut tb = vec![];
            let mut last = None;
            for _ in 0..5 {
                let t = Instant::now();
                let per = Periodic::build(&p.pos, &p.radius, &checked, &cell, pad).unwrap();
                tb.push(t.elapsed().as_secs_f64() * 1e3);
                last = Some(per);
            }
            let per = last.unwrap();
            let pairs = per.body_pairs(&checked);
            let same = reference.get_or_insert_with(|| pairs.clone()) == &pairs;
            println!(
                "        {pad:.1}a  {:>8.2}  {:>13.2}  {:>6}  {:>5}{}",
                median(tb),
                per.tri.n_points() as f64 / n as f64,
                per.attempts,
                per.extra,
                if same { "" } else { "  EDGES DIFFER" }
            );
        }
        let (mut tf, mut tp) = (vec![], vec![]);
        for _ in 0..5 {
            let mut f = DelaunayFinder::new(DelaunayConfig::default());
            let t = Instant::now();
            f.rebuild(&p, &cell).unwrap();
            tf.push(t.elapsed().as_secs_f64() * 1e3);
            let t = Instant::now();
            std::hint::black_box(Periodic::build(&p.pos, &p.radius, &checked, &cell, f.config.pad).unwrap());
            tp.push(t.elapsed().as_secs_f64() * 1e3);
        }
        println!(
            "  finder rebuild {:.2} ms, of which the periodic build (default band) {:.2} ms",
            median(tf),
            median(tp)
        );
        let per = Periodic::build(&p.pos, &p.radius, &checked, &cell, 5.0).unwrap();
        let m = per.tri.n_points();
        let pts: Vec<[f64; 3]> = (0..m as u32).map(|v| *per.tri.point(v)).collect();
        let w: Vec<f64> = (0..m as u32).map(|v| per.tri.weight(v)).collect();
        let k: Vec<u64> = (0..m as u32).map(|v| per.tri.key(v)).collect();
        let mut tt = vec![];
        let mut tri = None;
        for _ in 0..5 {
            let t = Instant::now();
            tri = Some(Regular::new(&pts, &w, Some(&k)).unwrap());
            tt.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let tri = tri.unwrap();
        let m = m as f64;
        println!(
            "  triangulation of the 5a points: {:.2} ms ({:.0} points/s); walk orients/point {:.2}, power tests/point {:.2}, exact/point {:.4}",
            median(tt.clone()),
            m / median(tt) * 1e3,
            tri.stats.walk_orients as f64 / m,
            tri.stats.power_tests as f64 / m,
            tri.stats.exact_tests as f64 / m
        );
    }
}

fn gaps(p: &Particles, cell: &Cell, pairs: &[(u32, u32)]) -> Vec<f64> {
    let mut g: Vec<f64> = pairs
        .iter()
        .map(|&(i, j)| {
            let (i, j) = (i as usize, j as usize);
            cell.delta(&p.pos[i], &p.pos[j]).norm() - p.radius[i] - p.radius[j]
        })
        .collect();
    g.sort_by(|a, b| a.partial_cmp(b).unwrap());
    g
}

fn facts(n: usize, pad: f64) {
    println!("phi   edges/sphere  largest gap  99th pct  within 1.0a/sphere  edges 1.0a misses (share of sum a/h)  smallest non-edge gap  non-edges among 2.5a pairs  band (builds, s)  non-minimum-image edges");
    for phi in [0.30, 0.45, 0.55] {
        let (p, cell) = packing(n, phi, 7);
        let t = Instant::now();
        let (edges, per) = triangulation_pairs(&p, &cell, pad).unwrap();
        let secs = t.elapsed().as_secs_f64();
        let g = gaps(&p, &cell, &edges);
        let mut near = vec![];
        CellList::default().find(&p, &cell, 1.0, &mut near);
        let w = |gap: f64| 1.0 / gap.max(0.1);
        let (mut miss, mut miss_w, mut all_w) = (0, 0.0, 0.0);
        for (k, e) in edges.iter().enumerate() {
            all_w += w(g_of(&p, &cell, *e));
            if near.binary_search(e).is_err() {
                miss += 1;
                miss_w += w(g_of(&p, &cell, *e));
            }
            let _ = k;
        }
        let mut far = vec![];
        CellList::default().find(&p, &cell, 2.5, &mut far);
        let non_edges: Vec<_> = far.iter().filter(|q| edges.binary_search(q).is_err()).cloned().collect();
        let smallest = gaps(&p, &cell, &non_edges).first().cloned().unwrap_or(f64::NAN);
        println!(
            "{phi:.2}  {:>12.2}  {:>10.2}a  {:>7.2}a  {:>18.2}  {:>14.1} % ({:.1} %)  {:>20.2}a  {:>24.1} %  {:.1}a ({}, {:.3} s)  {}",
            2.0 * edges.len() as f64 / n as f64,
            g[g.len() - 1],
            g[(0.99 * g.len() as f64) as usize],
            2.0 * near.len() as f64 / n as f64,
            100.0 * miss as f64 / edges.len() as f64,
            100.0 * miss_w / all_w,
            smallest,
            100.0 * non_edges.len() as f64 / far.len() as f64,
            per.pad,
            per.attempts,
            secs,
            not_minimum_image(&p, &cell, &per)
        );
    }
}

fn g_of(p: &Particles, cell: &Cell, (i, j): (u32, u32)) -> f64 {
    let (i, j) = (i as usize, j as usize);
    cell.delta(&p.pos[i], &p.pos[j]).norm() - p.radius[i] - p.radius[j]
}

/// Seconds in the finder, finder calls, (triangulations, with band growth), stale samples.
type Run = (f64, u64, (u64, u64), Vec<(f64, f64)>);

/// Sheared run of `steps` steps (dt = 10⁻³ strain); returns (seconds in the
/// finder, finder calls, Delaunay triangulations, stale samples).
fn sheared(
    p0: &Particles,
    cell0: &Cell,
    delaunay: bool,
    steps: usize,
    sample_stale: bool,
    config: DelaunayConfig,
) -> Run {
    let (mut p, mut cell) = (p0.clone(), cell0.clone());
    let (cutoff, skin, dt) = (1.0, 0.1, 1e-3);
    let reach = cutoff + skin;
    let mut rng = Rng::new(11);
    let n = p.len();
    let mut noise = vec![V3::zeros(); n];
    let r_max = p.radius.iter().cloned().fold(0.0, f64::max);
    let mut skin_state = Skin::default();
    let mut cells = CellList::default();
    let mut del = DelaunayFinder::new(config);
    let mut out = vec![];
    let (mut secs, mut calls) = (0.0, 0u64);
    let mut stale = vec![];
    for step in 0..steps {
        if step % 50 == 0 {
            for w in noise.iter_mut() {
                *w = V3::new(rng.normal(), rng.normal(), rng.normal()) * (0.4 / 3f64.sqrt());
            }
        }
        let h = cell.gap();
        for (k, w) in noise.iter().enumerate() {
            let v = V3::new(p.pos[k].y - 0.5 * h, 0.0, 0.0) + w;
            p.vel[k] = v;
            p.pos[k] += v * dt;
            let (mut x, mut v) = (p.pos[k], p.vel[k]);
            cell.wrap_y(&mut x, &mut v);
            cell.wrap(&mut x);
            p.pos[k] = x;
        }
        if cell.periodic_y() {
            cell.shift.velocity = h;
        }
        cell.advance_shift(dt);
        if skin_state.needs_rebuild(&p, &cell, skin, 2.0 * r_max + reach) {
            if delaunay && sample_stale && calls > 0 {
                let before = del.counters.builds;
                // Would this call rebuild? Sample the staleness of the pairs listed now.
                let s = del.stale(&p, &cell, &out).unwrap();
                stale.push((s.missing as f64 / s.fresh as f64, s.share_of_a_over_h));
                let _ = before;
            }
            let t = Instant::now();
            if delaunay {
                del.find(&p, &cell, reach, &mut out);
            } else {
                cells.find(&p, &cell, reach, &mut out);
            }
            secs += t.elapsed().as_secs_f64();
            calls += 1;
            skin_state.record(&p, &cell);
        }
    }
    (secs, calls, (del.counters.builds, del.counters.attempts), stale)
}

fn policy(n: usize, config: DelaunayConfig) {
    let (p, cell) = packing(n, 0.45, 3);
    let steps = 2000;
    println!("N = {n}, φ = 0.45, {steps} steps of 10⁻³ strain, {config:?}; finder seconds per unit strain, alternating rounds:");
    let mut ratios = vec![];
    for round in 0..3 {
        let (tc, cc, _, _) = sheared(&p, &cell, false, steps, false, config);
        let (td, cd, bd, _) = sheared(&p, &cell, true, steps, false, config);
        let strain = steps as f64 * 1e-3;
        println!(
            "round {round}: cell list {:.3} s/strain ({cc} calls), delaunay {:.3} s/strain ({cd} calls, {} triangulations, {} with band growth), \
             ratio {:.2}; at dt = 1.589e-5 strain/step: {:.4} vs {:.4} ms/step",
            tc / strain,
            td / strain,
            bd.0,
            bd.1,
            td / tc,
            1e3 * tc / strain * 1.589e-5,
            1e3 * td / strain * 1.589e-5
        );
        ratios.push(td / tc);
    }
    println!("median ratio {:.2}", median(ratios));
    let (_, _, _, stale) = sheared(&p, &cell, true, steps, true, config);
    let worst = stale.iter().fold((0.0f64, 0.0f64), |a, s| (a.0.max(s.0), a.1.max(s.1)));
    let mean = stale.iter().fold((0.0, 0.0), |a, s| (a.0 + s.0, a.1 + s.1));
    let k = stale.len().max(1) as f64;
    println!(
        "stale edges at the finder's calls ({} samples): mean {:.2} % (Σ a/h {:.3} %), worst {:.2} % (Σ a/h {:.3} %)",
        stale.len(),
        100.0 * mean.0 / k,
        100.0 * mean.1 / k,
        100.0 * worst.0,
        100.0 * worst.1
    );
}

/// Rate on a degenerate input: the simple cubic lattice of m³ points, equal
/// weights (every cube's eight corners cospherical: the exact path and the
/// symbolic perturbation decide).
fn lattice(m: usize) {
    let mut pts = vec![];
    for i in 0..m {
        for j in 0..m {
            for k in 0..m {
                pts.push([i as f64 * 2.0, j as f64 * 2.0, k as f64 * 2.0]);
            }
        }
    }
    let w = vec![1.0; pts.len()];
    let mut r = vec![];
    for _ in 0..5 {
        let t = Instant::now();
        let tri = Regular::new(&pts, &w, None).unwrap();
        r.push(pts.len() as f64 / t.elapsed().as_secs_f64());
        std::hint::black_box(&tri);
    }
    println!(
        "cubic lattice {} points: {:.0} points/s (median of 5; {:?})",
        pts.len(),
        median(r.clone()),
        r.iter().map(|x| x.round()).collect::<Vec<_>>()
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("phases") => phases(&args[1..].iter().filter_map(|s| s.parse().ok()).collect::<Vec<usize>>()),
        Some("lattice") => lattice(args.get(1).and_then(|s| s.parse().ok()).unwrap_or(17)),
        Some("facts") => facts(
            args.get(1).and_then(|s| s.parse().ok()).unwrap_or(4000),
            args.get(2).and_then(|s| s.parse().ok()).unwrap_or(5.0),
        ),
        Some("policy") => {
            let arg = |k: usize, d: f64| args.get(k).and_then(|s| s.parse().ok()).unwrap_or(d);
            let d = DelaunayConfig::default();
            let config =
                DelaunayConfig { tolerance: arg(2, d.tolerance), max_calls: arg(3, d.max_calls as f64) as u32, ..d };
            policy(arg(1, 5000.0) as usize, config)
        }
        _ => {
            let ns: Vec<usize> = args.iter().filter_map(|s| s.parse().ok()).collect();
            rates(if ns.is_empty() { &[1000, 5000, 20000] } else { &ns });
        }
    }
}
