//! The pore network against conservation, symmetry and the permeability of
//! packings (Kozeny–Carman; Zick & Homsy 1982).

use super::network::{Network, NetworkConfig, Walls, RESERVOIR};
use crate::delaunay::Periodic;
use crate::rng::Rng;
use crate::state::{Cell, Kind, Particles, V3};
use crate::walls::dense_packing;

pub(super) fn particles(spheres: &[(V3, f64)]) -> Particles {
    let mut p = Particles::default();
    for &(x, r) in spheres {
        p.push(x, r, 1.0, Kind::Mobile);
    }
    p
}

/// A random dense periodic packing (φ ≈ 0.60, 5 % polydispersity) in a cube of side `l`.
pub(super) fn dense(l: f64, seed: u64) -> (Particles, Cell) {
    let mut rng = Rng::new(seed);
    (particles(&dense_packing(l, l, l, 0.05, &mut rng)), Cell::lees_edwards(l, l, l))
}

pub(super) fn network(p: &Particles, cell: &Cell, config: NetworkConfig) -> Network {
    let checked = vec![true; p.len()];
    let per = Periodic::build(&p.pos, &p.radius, &checked, cell, crate::delaunay::periodic::DEFAULT_PAD).unwrap();
    Network::build(&per, p, cell, config).unwrap()
}

fn solid_fraction(p: &Particles, cell: &Cell) -> f64 {
    p.radius.iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)).sum::<f64>() / cell.volume()
}

/// The permeability k [a²] of a periodic network along x: mean superficial
/// velocity under a pressure gradient −G x̂, k = η U / G.
fn permeability(p: &Particles, cell: &Cell) -> f64 {
    let g = 1.0;
    let config = NetworkConfig { grad_p: V3::new(-g, 0.0, 0.0), ..Default::default() };
    let mut net = network(p, cell, config);
    let mut rates = vec![];
    net.rates(p, cell, &mut rates);
    let mut pr = vec![];
    net.solve(&rates, &mut pr);
    let u = net.flux_moment(&pr) / cell.volume();
    assert!(u.y.abs() < 0.2 * u.x && u.z.abs() < 0.2 * u.x, "{u:?}");
    u.x / g
}

#[test]
fn every_pore_once_the_volumes_fill_the_cell_also_with_a_lees_edwards_shift() {
    let (p, mut cell) = dense(8.0, 1);
    for offset in [0.0, 1.7, -3.1] {
        cell.shift.offset = offset;
        let net = network(&p, &cell, NetworkConfig::default());
        let total: f64 = net.volume0.iter().sum();
        assert!((total - cell.volume()).abs() < 1e-9 * cell.volume(), "δ = {offset}: {total} vs {}", cell.volume());
        assert_eq!(net.stats.unpaired_faces, 0);
        assert_eq!(net.stats.reservoir_faces, 0);
        assert!(net.stats.pinned);
        let per_sphere = net.len() as f64 / p.len() as f64;
        assert!((5.5..8.0).contains(&per_sphere), "{per_sphere} pores per sphere");
    }
}

#[test]
fn rigid_motions_and_affine_shear_give_zero_rates_pressures_and_forces() {
    let (mut p, mut cell) = dense(8.0, 2);
    cell.shift.offset = 2.3;
    let mut net = network(&p, &cell, NetworkConfig::default());
    let mut rates = vec![];
    // Translation, through the bodies' velocities.
    for v in &mut p.vel {
        *v = V3::new(0.3, -1.1, 0.7);
    }
    net.rates(&p, &cell, &mut rates);
    assert!(rates.iter().all(|r| r.abs() < 1e-12), "{:?}", rates.iter().cloned().fold(0.0, f64::max));
    let mut pr = vec![];
    net.solve(&rates, &mut pr);
    assert!(pr.iter().all(|x| x.abs() < 1e-9));
    // Rotation about an axis, as a field of the vertex positions.
    let w = V3::new(0.2, -0.5, 0.9);
    net.rates_with(&p, &cell, |x| w.cross(x), &mut rates);
    let vmax = 0.9 * 8.0 * 3.0;
    assert!(rates.iter().all(|r| r.abs() < 1e-12 * vmax), "{:?}", rates.iter().cloned().fold(0.0, f64::max));
    // Simple shear through the bodies' lab velocities and the images' U x̂:
    // isochoric, so every pore keeps its volume, also across the shifted images.
    let u = cell.gap();
    cell.shift.velocity = u;
    for (x, v) in p.pos.iter().zip(p.vel.iter_mut()) {
        *v = V3::new(x.y * u / cell.gap(), 0.0, 0.0);
    }
    net.rates(&p, &cell, &mut rates);
    let worst = rates.iter().cloned().map(f64::abs).fold(0.0, f64::max);
    assert!(worst < 1e-10, "{worst}");
    // Without the images' velocity the pores across y = 0 would see a rate.
    cell.shift.velocity = 0.0;
    net.rates(&p, &cell, &mut rates);
    assert!(rates.iter().cloned().map(f64::abs).fold(0.0, f64::max) > 1e-3);
}

#[test]
fn a_uniform_pressure_pushes_no_sphere() {
    let (p, cell) = dense(8.0, 3);
    let net = network(&p, &cell, NetworkConfig::default());
    let pr = vec![1.0; net.len()];
    let mut fp = vec![V3::zeros(); p.len()];
    let mut fv = vec![V3::zeros(); p.len()];
    net.forces(&pr, &mut fp, &mut fv);
    // The scale of one sphere's pressure force: p × its cross-section.
    let scale = std::f64::consts::PI;
    for k in 0..p.len() {
        assert!(fp[k].norm() < 1e-10 * scale, "sphere {k}: {:?}", fp[k]);
    }
    // The drag is that of the faces' pressure differences: zero too.
    assert!(fv.iter().all(|f| f.norm() < 1e-10 * scale));
}

#[test]
fn the_system_is_symmetric_with_zero_row_sums_and_the_factor_solves_it() {
    let (p, cell) = dense(8.0, 4);
    let net = network(&p, &cell, NetworkConfig::default());
    let n = net.len();
    let mut rng = Rng::new(9);
    let x: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    let y: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    let (ax, ay) = (net.apply(&x), net.apply(&y));
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(u, v)| u * v).sum::<f64>();
    assert!((dot(&y, &ax) - dot(&x, &ay)).abs() < 1e-10 * dot(&x, &ax).abs());
    // Row sums: A 1 = 0 without a reservoir.
    let ones = net.apply(&vec![1.0; n]);
    assert!(ones.iter().all(|s| s.abs() < 1e-12 * net.stats.median_g));
    assert!(net.faces.iter().all(|f| f.j != RESERVOIR && f.g > 0.0));
    // The solve: sources of zero sum, residual A p − b at rounding.
    let mut b: Vec<f64> = (0..n).map(|_| rng.normal()).collect();
    let mean = b.iter().sum::<f64>() / n as f64;
    b.iter_mut().for_each(|v| *v -= mean);
    let rates: Vec<f64> = b.iter().map(|v| -v).collect();
    let mut pr = vec![];
    // Uniform pore volumes would make the removed mean zero; with real volumes
    // the residual is checked against the source net of the removed share.
    net.solve(&rates, &mut pr);
    let total_v: f64 = net.volume0.iter().sum();
    let s: f64 = b.iter().sum();
    let ap = net.apply(&pr);
    for i in 0..n {
        let want = b[i] - s * net.volume0[i] / total_v;
        assert!((ap[i] - want).abs() < 1e-8 * (1.0 + want.abs()), "{i}: {} vs {want}", ap[i]);
    }
}

/// Kozeny–Carman, k = d² n³ / (180 (1 − n)²), for a random dense packing
/// (n ≈ 0.40), with the Poiseuille conductance (m = 1): within 30 %.
#[test]
fn permeability_of_a_random_dense_packing_against_kozeny_carman() {
    let (p, cell) = dense(10.0, 5);
    let n = 1.0 - solid_fraction(&p, &cell);
    let d = 2.0;
    let kc = d * d * n.powi(3) / (180.0 * (1.0 - n).powi(2));
    let k = permeability(&p, &cell);
    eprintln!(
        "fluid: random dense packing, porosity {n:.3}: k = {k:.5} a², Kozeny–Carman {kc:.5} a², ratio {:.3}",
        k / kc
    );
    assert!((k / kc - 1.0).abs() < 0.3, "k = {k}, Kozeny–Carman {kc}");
}

/// Zick & Homsy (1982), simple cubic array of touching spheres (φ = π/6):
/// K* = 42.14, k = 2a² / (9 φ K*) = 0.01008 a². Positions perturbed by 10⁻³ d
/// (the lattice is cospherical: every pore centre is shared by eight cubes'
/// tetrahedra, the floor of the length L) and radii 0.999 a.
#[test]
fn permeability_of_a_perturbed_simple_cubic_array_against_zick_and_homsy() {
    let m = 5;
    let mut rng = Rng::new(6);
    let mut s = vec![];
    for i in 0..m {
        for j in 0..m {
            for k in 0..m {
                let jitter = V3::new(rng.normal(), rng.normal(), rng.normal()) * 2e-3;
                s.push((V3::new(i as f64, j as f64, k as f64) * 2.0 + V3::new(1.0, 1.0, 1.0) + jitter, 0.999));
            }
        }
    }
    let p = particles(&s);
    let l = 2.0 * m as f64;
    let cell = Cell::lees_edwards(l, l, l);
    let phi = std::f64::consts::PI / 6.0;
    let zh = 2.0 / (9.0 * phi * 42.14);
    let k = permeability(&p, &cell);
    let net = network(&p, &cell, NetworkConfig::default());
    eprintln!(
        "fluid: simple cubic: k = {k:.5} a², Zick & Homsy {zh:.5} a², ratio {:.3}; treated facets {:.1} %",
        k / zh,
        100.0 * net.stats.treated_share()
    );
    assert!((k / zh - 1.0).abs() < 0.15, "k = {k}, Zick & Homsy {zh}");
}

/// The total fluid force on the spheres of a periodic permeameter balances the
/// imposed gradient on the whole cell: Σ F = −∇P V (buoyancy on the solid
/// volume, and the gradient on the fluid volume passed to the solids by the
/// drag). The discrete scheme holds it exactly: the sectors and the drag shares
/// of each face sum to the face's fluid and solid areas.
#[test]
fn global_force_balance_of_a_periodic_permeameter() {
    let (p, cell) = dense(8.0, 7);
    let grad = V3::new(-1.0, 0.0, 0.0);
    let mut net = network(&p, &cell, NetworkConfig { grad_p: grad, ..Default::default() });
    let mut rates = vec![];
    net.rates(&p, &cell, &mut rates);
    let mut pr = vec![];
    net.solve(&rates, &mut pr);
    let mut fp = vec![V3::zeros(); p.len()];
    let mut fv = vec![V3::zeros(); p.len()];
    net.forces(&pr, &mut fp, &mut fv);
    let total: V3 = fp.iter().chain(&fv).sum();
    let want = -grad * cell.volume();
    eprintln!("fluid: permeameter: Σ F = {total:?}, −∇P V = {want:?}");
    assert!((total - want).norm() < 1e-9 * want.norm(), "{total:?} vs {want:?}");
}

#[test]
fn drained_plates_ground_the_system() {
    // A slab of "wall" spheres below and above a dense packing, periodic in x, z.
    let (mut p, _) = dense(8.0, 8);
    for k in 0..p.len() {
        if p.pos[k].y < 1.5 {
            p.kind[k] = Kind::Bottom;
        } else if p.pos[k].y > 6.5 {
            p.kind[k] = Kind::Top;
        }
    }
    // Bodies ordered mobile first, as in a simulation.
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by_key(|&k| (p.kind[k] != Kind::Mobile, k));
    let q = particles(&order.iter().map(|&k| (p.pos[k], p.radius[k])).collect::<Vec<_>>());
    let mut q = q;
    for (n, &k) in order.iter().enumerate() {
        q.kind[n] = p.kind[k];
    }
    let cell = Cell::plates(8.0, 8.0, 0.5, 7.5);
    let checked: Vec<bool> = q.kind.iter().map(|&k| k == Kind::Mobile).collect();
    let per = Periodic::build(&q.pos, &q.radius, &checked, &cell, crate::delaunay::periodic::DEFAULT_PAD).unwrap();
    let drained =
        Network::build(&per, &q, &cell, NetworkConfig { walls: Walls::Drained, ..Default::default() }).unwrap();
    assert!(drained.stats.reservoir_faces > 0 && !drained.stats.pinned);
    assert_eq!(drained.stats.unpaired_faces, 0);
    let closed = Network::build(&per, &q, &cell, NetworkConfig::default()).unwrap();
    assert!(closed.stats.pinned && closed.stats.reservoir_faces == 0 && closed.stats.closed_faces > 0);
    // A uniform compression squeezes the fluid out through the plates: p > 0 inside.
    let mut rates: Vec<f64> = drained.volume0.iter().map(|v| -v).collect();
    let mut pr = vec![];
    drained.solve(&rates, &mut pr);
    assert!(pr.iter().all(|&x| x > 0.0));
    rates.iter_mut().for_each(|r| *r = 0.0);
    drained.solve(&rates, &mut pr);
    assert!(pr.iter().all(|&x| x.abs() < 1e-12));
}

/// The drained plates' network does not depend on the verified ghost band: the
/// pores, volumes and conductances of the default band (3a) and of 4a and 5a
/// are those of an 8a band, the reservoir facets near the x and z edges
/// included (their wall side is read from the all-wall facet's central copy,
/// not from the unchecked tetrahedron beside the pore).
#[test]
fn the_drained_network_does_not_depend_on_the_ghost_band() {
    for seed in [12, 8, 5] {
        let (mut p0, _) = dense(8.0, seed);
        for k in 0..p0.len() {
            p0.kind[k] = if p0.pos[k].y < 1.5 {
                Kind::Bottom
            } else if p0.pos[k].y > 6.5 {
                Kind::Top
            } else {
                Kind::Mobile
            };
        }
        let mut order: Vec<usize> = (0..p0.len()).collect();
        order.sort_by_key(|&k| (p0.kind[k] != Kind::Mobile, k));
        let mut p = particles(&order.iter().map(|&k| (p0.pos[k], p0.radius[k])).collect::<Vec<_>>());
        for (n, &k) in order.iter().enumerate() {
            p.kind[n] = p0.kind[k];
        }
        let cell = Cell::plates(8.0, 8.0, 0.5, 7.5);
        let checked: Vec<bool> = p.kind.iter().map(|&k| k == Kind::Mobile).collect();
        let build = |pad: f64| {
            let per = Periodic::build(&p.pos, &p.radius, &checked, &cell, pad).unwrap();
            Network::build(&per, &p, &cell, NetworkConfig { walls: Walls::Drained, ..Default::default() }).unwrap()
        };
        let b = build(8.0);
        assert!(b.stats.reservoir_faces > 0 && b.stats.closed_faces == 0 && b.stats.unpaired_faces == 0);
        for pad in [crate::delaunay::periodic::DEFAULT_PAD, 4.0, 5.0] {
            let a = build(pad);
            assert_eq!((a.len(), a.faces.len()), (b.len(), b.faces.len()), "seed {seed}, band {pad}");
            assert_eq!(
                (a.stats.reservoir_faces, a.stats.closed_faces, a.stats.unpaired_faces),
                (b.stats.reservoir_faces, 0, 0),
                "seed {seed}, band {pad}"
            );
            for i in 0..a.len() {
                assert!((a.volume0[i] - b.volume0[i]).abs() < 1e-9, "band {pad}, pore {i}");
            }
            let sorted = |n: &Network| {
                let mut f: Vec<_> = n.faces.iter().map(|f| ((f.i, f.j), f.g)).collect();
                f.sort_by(|x, y| x.0.cmp(&y.0).then(x.1.total_cmp(&y.1)));
                f
            };
            let bad = sorted(&a)
                .iter()
                .zip(&sorted(&b))
                .filter(|(x, y)| x.0 != y.0 || (x.1 - y.1).abs() > 1e-9 * x.1.abs())
                .count();
            // One facet in a thousand may differ: a tie between two valid
            // triangulations (five spheres on one power sphere) near the plates.
            assert!(bad <= b.faces.len() / 500, "seed {seed}, band {pad}: {bad} of {} facets differ", b.faces.len());
        }
    }
}

/// A renumbering of the bodies (the spatial sort) leaves every sphere's fluid force as it was.
#[test]
fn renumbered_bodies_keep_their_forces() {
    let (mut p, cell) = dense(8.0, 10);
    let mut rng = Rng::new(11);
    for v in &mut p.vel {
        *v = V3::new(rng.normal(), rng.normal(), rng.normal());
    }
    let mut net = network(&p, &cell, NetworkConfig::default());
    let force = |net: &mut Network, p: &Particles| {
        let (mut rates, mut pr) = (vec![], vec![]);
        net.rates(p, &cell, &mut rates);
        net.solve(&rates, &mut pr);
        let mut fp = vec![V3::zeros(); p.len()];
        let mut fv = vec![V3::zeros(); p.len()];
        net.forces(&pr, &mut fp, &mut fv);
        fp.iter().zip(&fv).map(|(a, b)| a + b).collect::<Vec<V3>>()
    };
    let before = force(&mut net, &p);
    assert!(before.iter().any(|f| f.norm() > 1e-3));
    let n = p.len();
    let order: Vec<usize> = (0..n).rev().collect();
    let mut new_of_old = vec![0u32; n];
    for (k, &o) in order.iter().enumerate() {
        new_of_old[o] = k as u32;
    }
    p.permute_prefix(&order);
    net.renumber(&new_of_old);
    let after = force(&mut net, &p);
    for k in 0..n {
        assert!((after[new_of_old[k] as usize] - before[k]).norm() < 1e-9 * (1.0 + before[k].norm()), "{k}");
    }
}

/// The periodic (and Lees–Edwards) network against a non-periodic reference:
/// the plain regular triangulation of the 27 copies of the cell (the copies one
/// period up shifted by δ), whose pores with their smallest (body, copy) vertex
/// in the central copy are the cell's pores. Same pores, same volumes, same
/// conductances (each facet seen from both sides).
#[test]
fn periodic_and_lees_edwards_pores_match_a_non_periodic_reference() {
    use super::geometry::{signed_volume, Facet};
    use crate::delaunay::Regular;
    let (p, mut cell) = dense(8.0, 12);
    for offset in [0.0, 2.3] {
        cell.shift.offset = offset;
        let checked = vec![true; p.len()];
        let per = Periodic::build(&p.pos, &p.radius, &checked, &cell, crate::delaunay::periodic::DEFAULT_PAD).unwrap();
        let net = Network::build(&per, &p, &cell, NetworkConfig::default()).unwrap();
        // The reference: 27 copies, triangulated without any periodic logic.
        let (mut pts, mut w, mut tags) = (vec![], vec![], vec![]);
        for a in -1i8..=1 {
            for b in -1i8..=1 {
                for c in -1i8..=1 {
                    let t = V3::new(a as f64 * cell.lx + b as f64 * offset, b as f64 * cell.gap(), c as f64 * cell.lz);
                    for k in 0..p.len() {
                        let x = p.pos[k] + t;
                        pts.push([x.x, x.y, x.z]);
                        w.push(p.radius[k] * p.radius[k]);
                        tags.push((k as u32, [a, b, c]));
                    }
                }
            }
        }
        let tri = Regular::new(&pts, &w, None).unwrap();
        let pt = |v: u32| V3::new(tri.point(v)[0], tri.point(v)[1], tri.point(v)[2]);
        let centre = |v: [u32; 4]| {
            let (c, _) = tri.power_sphere(v);
            V3::new(c[0], c[1], c[2])
        };
        let key = |v: [u32; 4]| {
            let t = v.map(|x| tags[x as usize]);
            let rep = *t.iter().min().unwrap();
            let mut k = t.map(|(b, i)| (b, [i[0] - rep.1[0], i[1] - rep.1[1], i[2] - rep.1[2]]));
            k.sort_unstable();
            (k, rep.1)
        };
        let mut want: Vec<([(u32, [i8; 3]); 4], f64)> = vec![];
        let mut g_want: Vec<f64> = vec![];
        for (v, nb) in tri.adjacency() {
            if v.iter().any(|&x| tri.is_dummy(x)) {
                continue;
            }
            let (k, rep) = key(v);
            if rep != [0; 3] {
                continue;
            }
            want.push((k, signed_volume(&v.map(pt)).abs()));
            for l in 0..4 {
                let f = [v[(l + 1) % 4], v[(l + 2) % 4], v[(l + 3) % 4]];
                let other = nb[l].expect("an inner pore has four neighbours");
                let facet = Facet::new(
                    &f.map(pt),
                    &f.map(|x| p.radius[tags[x as usize].0 as usize]),
                    &centre(v),
                    &centre(other),
                );
                g_want.push(facet.conductance(1.0, 1.0, 1e-6 * 2.0).0);
            }
        }
        want.sort_by(|a, b| a.0.cmp(&b.0));
        let mut got: Vec<([(u32, [i8; 3]); 4], f64)> = net
            .pores
            .iter()
            .zip(&net.volume0)
            .map(|(v, &vol)| {
                let t = v.map(|x| (per.body[x as usize], per.image[x as usize]));
                let rep = *t.iter().min().unwrap();
                let mut k = t.map(|(b, i)| (b, [i[0] - rep.1[0], i[1] - rep.1[1], i[2] - rep.1[2]]));
                k.sort_unstable();
                (k, vol)
            })
            .collect();
        got.sort_by(|a, b| a.0.cmp(&b.0));
        assert_eq!(got.len(), want.len(), "δ = {offset}: pores");
        for (g, w) in got.iter().zip(&want) {
            assert_eq!(g.0, w.0, "δ = {offset}");
            assert!((g.1 - w.1).abs() < 1e-9 * w.1, "δ = {offset}: volume {} vs {}", g.1, w.1);
        }
        // Conductances: the reference clamped by the same rule (the window around the
        // median of the positive ones: with δ ≠ 0 the images overlap across y, and
        // facets with no positive void have g = 0), each facet twice.
        let mut sorted: Vec<f64> = g_want.iter().copied().filter(|g| *g > 0.0).collect();
        sorted.sort_unstable_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        assert!(
            (net.stats.median_g - median).abs() < 1e-12 * median,
            "δ = {offset}: median {} vs {median}",
            net.stats.median_g
        );
        let mut g_want: Vec<f64> = g_want.iter().map(|g| g.clamp(1e-4 * median, 1e2 * median)).collect();
        g_want.sort_unstable_by(f64::total_cmp);
        let mut g_got: Vec<f64> = net.faces.iter().flat_map(|f| [f.g, f.g]).collect();
        g_got.sort_unstable_by(f64::total_cmp);
        assert_eq!(g_got.len(), g_want.len(), "δ = {offset}: facets");
        for (a, b) in g_got.iter().zip(&g_want) {
            assert!((a - b).abs() <= 1e-9 * b.abs().max(1e-300), "δ = {offset}: g {a} vs {b}");
        }
    }
}

/// A linear pressure field p = G·c (the images carrying G's jump) has the
/// gradient G in every pore whose faces span space: `FluidSample::grad` = |G| ā.
#[test]
fn the_mean_gradient_of_a_linear_field_is_its_slope() {
    let (p, cell) = dense(8.0, 3);
    let g = V3::new(0.3, -1.2, 0.5);
    let net = network(&p, &cell, NetworkConfig { grad_p: g, ..Default::default() });
    let pr: Vec<f64> = net.centre.iter().map(|c| g.dot(c)).collect();
    let s = super::FluidSample::of(&net, &pr, 1.5);
    assert!((s.grad - 1.5 * g.norm()).abs() < 1e-9 * g.norm(), "{} vs {}", s.grad, 1.5 * g.norm());
    // A uniform field (no jumps) has none.
    let net = network(&p, &cell, NetworkConfig::default());
    let s = super::FluidSample::of(&net, &vec![2.0; net.len()], 1.0);
    assert!(s.grad.abs() < 1e-12, "{}", s.grad);
}

/// m × the conductances (Yade's `permeabilityFactor`) divides the pressures of
/// the same rates by m (the clamp window follows the median).
#[test]
fn the_permeability_factor_scales_the_pressures() {
    let (mut p, cell) = dense(8.0, 4);
    let mut rng = Rng::new(9);
    for v in &mut p.vel {
        *v = V3::new(rng.normal(), rng.normal(), rng.normal());
    }
    let mut pressures = vec![];
    for m in [1.0, 10.0] {
        let mut net = network(&p, &cell, NetworkConfig { permeability_factor: m, ..Default::default() });
        let (mut rates, mut pr) = (vec![], vec![]);
        net.rates(&p, &cell, &mut rates);
        net.solve(&rates, &mut pr);
        pressures.push(pr);
    }
    let scale = pressures[0].iter().map(|x| x.abs()).fold(0.0, f64::max);
    assert!(scale > 0.0);
    for (a, b) in pressures[0].iter().zip(&pressures[1]) {
        assert!((a - 10.0 * b).abs() < 1e-9 * scale, "{a} {b}");
    }
}
