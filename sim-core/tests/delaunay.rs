//! The regular triangulation, exactly: empty power spheres, topology,
//! degenerate inputs, periodic ghosts against a brute-force replicated cell,
//! and the Delaunay finder's pairs.

use sim_core::delaunay::finder::triangulation_pairs;
use sim_core::delaunay::{DelaunayConfig, DelaunayFinder, Periodic, Regular};
use sim_core::neighbours::PairFinder;
use sim_core::rng::Rng;
use sim_core::state::{Cell, Kind, LeShift, Particles, V3};
use std::collections::HashSet;

/// Every structural and exact property of a whole triangulation: positive
/// tetrahedra, mutual adjacency, every tetrahedron respecting every input
/// point (hidden ones too), V − E + F − T = 1 (a triangulated ball), the
/// volumes filling the bounding tetrahedron, hidden points not vertices.
fn check_whole(t: &Regular) {
    let n = t.n_points() as u32;
    let tets: Vec<[u32; 4]> = t.all_tets().collect();
    let mut verts = HashSet::new();
    let (mut edges, mut faces) = (HashSet::new(), HashSet::new());
    let mut vol = 0.0;
    for v in &tets {
        assert!(t.orientation(*v) > 0.0, "flat or negative tetrahedron {v:?}");
        vol += t.orientation(*v) / 6.0;
        let mut s = *v;
        s.sort_unstable();
        for a in 0..4 {
            verts.insert(s[a]);
            for b in a + 1..4 {
                edges.insert((s[a], s[b]));
                for c in b + 1..4 {
                    faces.insert((s[a], s[b], s[c]));
                }
            }
        }
        for q in 0..n {
            assert!(t.respects(*v, q), "tetrahedron {v:?} violated by point {q}");
        }
    }
    for (v, nb) in t.adjacency() {
        for (i, m) in nb.iter().enumerate() {
            if let Some(m) = m {
                let shared = v.iter().enumerate().filter(|&(k, x)| k != i && m.contains(x)).count();
                assert_eq!(shared, 3, "neighbour {m:?} of {v:?} across face {i}");
                assert!(!m.contains(&v[i]));
            }
        }
    }
    let hull: Vec<u32> = (n..n + 4).collect();
    let h = [t.point(hull[0]), t.point(hull[1]), t.point(hull[2]), t.point(hull[3])];
    let big = sim_core::delaunay::predicates::orient(h[0], h[1], h[2], h[3]).abs() / 6.0;
    assert!((vol - big).abs() < 1e-9 * big, "volumes {vol} vs bounding {big}");
    let (v, e, f, tt) = (verts.len() as i64, edges.len() as i64, faces.len() as i64, tets.len() as i64);
    assert_eq!(v - e + f - tt, 1, "Euler: V {v} E {e} F {f} T {tt}");
    for q in 0..n {
        assert_eq!(t.hidden()[q as usize], !verts.contains(&q), "point {q}: hidden flag vs vertex set");
    }
}

fn random_set(n: usize, l: f64, seed: u64) -> (Vec<[f64; 3]>, Vec<f64>) {
    let mut rng = Rng::new(seed);
    let pts = (0..n).map(|_| [rng.uniform() * l, rng.uniform() * l, rng.uniform() * l]).collect();
    let w = (0..n).map(|_| (0.95 + 0.1 * rng.uniform()).powi(2)).collect();
    (pts, w)
}

#[test]
fn random_polydisperse_sets_are_regular() {
    for (n, seed) in [(5, 1), (60, 2), (400, 3)] {
        let (p, w) = random_set(n, 8.0, seed);
        let t = Regular::new(&p, &w, None).unwrap();
        check_whole(&t);
        // Random points, radii ≈ 1 in a box of 8: a few are hidden, not most.
        let hidden = t.hidden().iter().filter(|&&h| h).count();
        assert!(hidden * 10 < n.max(10), "{hidden} of {n} hidden");
    }
}

#[test]
fn zero_weights_give_the_delaunay_triangulation() {
    let (p, _) = random_set(200, 1.0, 9);
    let t = Regular::new(&p, &[0.0; 200], None).unwrap();
    check_whole(&t);
    assert!(t.hidden().iter().all(|&h| !h));
    // Delaunay: about 6.5 tetrahedra per point in the bulk.
    let per = t.finite_tets().count() as f64 / 200.0;
    assert!((4.0..8.0).contains(&per), "{per} tetrahedra per point");
}

#[test]
fn hidden_points_are_not_vertices() {
    // A small sphere deep inside a big one has an empty power cell:
    // |x − c|² − R² = 0.25 − 4 < −r² = −0.01.
    let mut p = vec![[0.0, 0.0, 0.0], [0.5, 0.0, 0.0]];
    let mut w = vec![4.0, 0.01];
    let (q, qw) = random_set(40, 10.0, 4);
    for (x, y) in q.iter().zip(&qw) {
        p.push([x[0] - 5.0, x[1] - 5.0, x[2] - 5.0]);
        w.push(*y);
    }
    // Inserting the small one first, then the big one, hides it afterwards.
    for order in [[0usize, 1], [1, 0]] {
        let pp: Vec<_> = order.iter().map(|&k| p[k]).chain(p[2..].iter().cloned()).collect();
        let ww: Vec<_> = order.iter().map(|&k| w[k]).chain(w[2..].iter().cloned()).collect();
        let t = Regular::new(&pp, &ww, None).unwrap();
        check_whole(&t);
        let small = order.iter().position(|&k| k == 1).unwrap();
        assert!(t.hidden()[small]);
        assert!(!t.hidden()[1 - small]);
    }
}

#[test]
fn simple_cubic_lattice_with_duplicates() {
    let mut p = vec![];
    for i in 0..6 {
        for j in 0..6 {
            for k in 0..6 {
                p.push([i as f64, j as f64, k as f64]);
            }
        }
    }
    let n = p.len();
    // Two exact duplicates: one of each pair is hidden.
    p.push([2.0, 3.0, 4.0]);
    p.push([0.0, 0.0, 0.0]);
    let t = Regular::new(&p, &vec![0.25; p.len()], None).unwrap();
    check_whole(&t);
    assert_eq!(t.hidden().iter().filter(|&&h| h).count(), 2);
    // The finite tetrahedra tile the hull [0, 5]³ exactly.
    let vol: f64 = t.finite_tets().map(|v| t.orientation(v) / 6.0).sum();
    assert!((vol - 125.0).abs() < 1e-9, "{vol}");
    // Every lattice edge (the 3·5·6² unit edges) is an edge.
    let e: HashSet<_> = t.edges().into_iter().collect();
    let id = |i: usize, j: usize, k: usize| (36 * i + 6 * j + k) as u32;
    for i in 0..6 {
        for j in 0..6 {
            for k in 0..5 {
                for (a, b) in
                    [(id(i, j, k), id(i, j, k + 1)), (id(i, k, j), id(i, k + 1, j)), (id(k, i, j), id(k + 1, i, j))]
                {
                    assert!(e.contains(&(a.min(b), a.max(b))));
                }
            }
        }
    }
    assert!(n > 0);
}

#[test]
fn cospherical_points() {
    // All integer points with |x|² = 50 lie exactly on one sphere; add its centre
    // and a few points inside, with equal and with random weights.
    let mut p = vec![];
    for x in -8i32..=8 {
        for y in -8i32..=8 {
            for z in -8i32..=8 {
                if x * x + y * y + z * z == 50 {
                    p.push([x as f64, y as f64, z as f64]);
                }
            }
        }
    }
    assert!(p.len() > 50, "{} points on the sphere", p.len());
    p.push([0.0; 3]);
    let t = Regular::new(&p, &vec![0.0; p.len()], None).unwrap();
    check_whole(&t);
    let mut rng = Rng::new(3);
    let w: Vec<f64> = (0..p.len()).map(|_| (rng.uniform() * 4.0).floor()).collect();
    check_whole(&Regular::new(&p, &w, None).unwrap());
}

/// A random polydisperse periodic set by sequential placement (gaps ≥ 0).
fn packing(cell: &Cell, n: usize, seed: u64, walls: bool) -> Particles {
    let mut rng = Rng::new(seed);
    let mut p = Particles::default();
    let (lx, ly, lz) = (cell.lx, cell.gap(), cell.lz);
    if walls {
        // Triangular lattices of spheres of radius 1 in the planes y = 0 and y = L_y.
        for (y, kind) in [(cell.y_bottom, Kind::Bottom), (cell.y_top, Kind::Top)] {
            let (nx, nz) = ((lx / 2.0).round() as usize, (lz / 3f64.sqrt()).round() as usize);
            let (dx, dz) = (lx / nx as f64, lz / nz as f64);
            for b in 0..nz {
                for a in 0..nx {
                    let x = (a as f64 + 0.5 * (b % 2) as f64) * dx;
                    p.push(V3::new(x, y, b as f64 * dz), 1.0, 1.0, kind);
                }
            }
        }
    }
    let mut tries = 0;
    while p.kind.iter().filter(|&&k| k == Kind::Mobile).count() < n {
        tries += 1;
        assert!(tries < 200_000, "placement failed");
        let r = 0.95 + 0.1 * rng.uniform();
        let y = if walls { cell.y_bottom + 2.0 + rng.uniform() * (ly - 4.0) } else { rng.uniform() * ly };
        let x = V3::new(rng.uniform() * lx, y, rng.uniform() * lz);
        if (0..p.len()).all(|k| cell.delta(&x, &p.pos[k]).norm() >= r + p.radius[k]) {
            p.push(x, r, 1.0, Kind::Mobile);
        }
    }
    p
}

/// The body pairs of the original copies in a brute-force replicated cell
/// (images a, c ∈ −2..2, b ∈ −1..1 with Lees–Edwards), keyed like the ghosts.
fn brute_pairs(p: &Particles, cell: &Cell, checked: &[bool]) -> Vec<(u32, u32)> {
    let (mut pts, mut w, mut key, mut body, mut orig) = (vec![], vec![], vec![], vec![], vec![]);
    let delta = if cell.periodic_y() { cell.shift.offset } else { 0.0 };
    let bs = if cell.periodic_y() { -1..=1 } else { 0..=0 };
    for i in 0..p.len() {
        for b in bs.clone() {
            for a in -2i32..=2 {
                for c in -2i32..=2 {
                    let x = p.pos[i];
                    pts.push([
                        x.x + a as f64 * cell.lx + b as f64 * delta,
                        x.y + b as f64 * cell.gap(),
                        x.z + c as f64 * cell.lz,
                    ]);
                    w.push(p.radius[i] * p.radius[i]);
                    key.push(i as u64 * 1331 + ((a + 5) * 121 + (b + 5) * 11 + (c + 5)) as u64);
                    body.push(i as u32);
                    orig.push(a == 0 && b == 0 && c == 0);
                }
            }
        }
    }
    let t = Regular::new(&pts, &w, Some(&key)).unwrap();
    let mut out: Vec<(u32, u32)> = t
        .edges()
        .into_iter()
        .filter(|&(u, v)| {
            let ok = |x: u32| orig[x as usize] && checked[body[x as usize] as usize];
            ok(u) || ok(v)
        })
        .map(|(u, v)| (body[u as usize].min(body[v as usize]), body[u as usize].max(body[v as usize])))
        .filter(|&(i, j)| i != j)
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// Exact regularity of the periodic triangulation around the originals, the
/// padding check's claim, and equality with the brute-force replicated cell.
fn check_periodic(p: &Particles, cell: &Cell) -> Periodic {
    let checked: Vec<bool> = p.kind.iter().map(|&k| cell.periodic_y() || k == Kind::Mobile).collect();
    let per = Periodic::build(&p.pos, &p.radius, &checked, cell, 2.0).unwrap();
    let t = &per.tri;
    let nv = t.n_points() as u32;
    let mut touching = 0;
    for v in t.all_tets() {
        let orig = v
            .iter()
            .any(|&x| !t.is_dummy(x) && per.image[x as usize] == [0; 3] && checked[per.body[x as usize] as usize]);
        if !orig {
            continue;
        }
        touching += 1;
        assert!(v.iter().all(|&x| !t.is_dummy(x)));
        for q in 0..nv {
            assert!(t.respects(v, q));
        }
    }
    assert!(touching > 4 * checked.iter().filter(|&&c| c).count());
    let pairs = per.body_pairs(&checked);
    assert_eq!(pairs, brute_pairs(p, cell, &checked), "periodic edges vs the replicated cell");
    per
}

#[test]
fn periodic_lees_edwards_and_plates_match_the_replicated_cell() {
    // Fully periodic, then sheared images (δ = 3.7 and −L_x/2), then plates.
    let mut cell = Cell::lees_edwards(9.0, 8.0, 10.0);
    let p = packing(&cell, 60, 1, false);
    let per = check_periodic(&p, &cell);
    let e = per.body_pairs(&vec![true; p.len()]).len() as f64;
    assert!((5.0..10.0).contains(&(e / p.len() as f64)), "{e} edges for {}", p.len());
    for offset in [3.7, -4.5] {
        cell.shift = LeShift { offset, velocity: 1.0, travelled: offset };
        let p = packing(&cell, 60, 2, false);
        check_periodic(&p, &cell);
    }
    let cell = Cell::plates(10.0, 3f64.sqrt() * 6.0, 0.0, 9.0);
    let p = packing(&cell, 50, 3, true);
    check_periodic(&p, &cell);
}

#[test]
fn periodic_cubic_lattice_is_consistent_across_images() {
    // A degenerate periodic set: the keys' order is invariant under the image
    // lattice, so the edges seen from every copy agree with the replicated cell.
    let cell = Cell::lees_edwards(5.0, 5.0, 5.0);
    let mut p = Particles::default();
    for i in 0..5 {
        for j in 0..5 {
            for k in 0..5 {
                p.push(V3::new(i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5), 0.5, 1.0, Kind::Mobile);
            }
        }
    }
    let per = check_periodic(&p, &cell);
    // Every lattice neighbour is an edge; each cube is split by its diagonals the same way.
    let pairs = per.body_pairs(&vec![true; p.len()]);
    assert!(pairs.len() >= 3 * 125);
}

#[test]
fn finder_pairs_are_the_edges_after_a_rebuild() {
    for le in [true, false] {
        let cell = if le { Cell::lees_edwards(9.0, 9.0, 9.0) } else { Cell::plates(10.0, 3f64.sqrt() * 6.0, 0.0, 9.0) };
        let p = packing(&cell, 50, 5, !le);
        let mut f = DelaunayFinder::new(DelaunayConfig::default());
        let mut out = vec![];
        f.find(&p, &cell, 1.0, &mut out);
        assert_eq!(f.counters.builds, 1);
        assert_eq!(f.counters.not_minimum_image, 0);
        let (edges, _) = triangulation_pairs(&p, &cell, 5.0).unwrap();
        assert_eq!(f.edges(), &edges[..]);
        // The output is the edges ∪ the pairs below the sure gap, and in these
        // non-overlapping packings every such pair is already an edge.
        assert_eq!(out, edges, "le {le}");
        assert!(out.windows(2).all(|w| w[0] < w[1]));
        assert!(out
            .iter()
            .all(|&(i, j)| i < j && (p.kind[i as usize] == Kind::Mobile || p.kind[j as usize] == Kind::Mobile)));
        assert_eq!(f.stale(&p, &cell, &out).unwrap().missing, 0);
        // Moved bodies: the next call within the tolerance keeps the old edges.
        let mut q = p.clone();
        let mut rng = Rng::new(8);
        for k in 0..q.len() {
            if q.kind[k] == Kind::Mobile {
                q.pos[k] += V3::new(rng.normal(), rng.normal(), rng.normal()) * 0.01;
            }
        }
        f.find(&q, &cell, 1.0, &mut out);
        assert_eq!(f.counters.builds, 1);
        // Far beyond it: a rebuild, and the pairs are the new edges.
        for k in 0..q.len() {
            if q.kind[k] == Kind::Mobile {
                q.pos[k] += V3::new(rng.normal(), rng.normal(), rng.normal()) * 0.3;
            }
        }
        let stale = f.stale(&q, &cell, f.edges()).unwrap();
        assert!(stale.missing > 0 && stale.share_of_a_over_h > 0.0, "{stale:?}");
        f.find(&q, &cell, 1.0, &mut out);
        assert_eq!(f.counters.builds, 2);
        let (edges, _) = triangulation_pairs(&q, &cell, 5.0).unwrap();
        assert_eq!(f.edges(), &edges[..]);
    }
}

#[test]
fn two_and_three_spheres_through_the_finder() {
    // Two spheres with a gap of 1.5a (beyond the 1.0a cutoff, still an edge)
    // and a third far from both in a Lees–Edwards cell: the finder lists
    // the Delaunay neighbours, whatever their gap, and no self-image pair.
    let cell = Cell::lees_edwards(12.0, 12.0, 12.0);
    let mut p = Particles::default();
    p.push(V3::new(3.0, 6.0, 6.0), 1.0, 1.0, Kind::Mobile);
    p.push(V3::new(6.5, 6.0, 6.0), 1.0, 1.0, Kind::Mobile);
    let mut f = DelaunayFinder::new(DelaunayConfig::default());
    let mut out = vec![];
    f.find(&p, &cell, 1.1, &mut out);
    assert_eq!(out, vec![(0, 1)]);
    p.push(V3::new(4.75, 9.0, 6.0), 1.0, 1.0, Kind::Mobile);
    let mut f = DelaunayFinder::new(DelaunayConfig::default());
    f.find(&p, &cell, 1.1, &mut out);
    assert_eq!(out, vec![(0, 1), (0, 2), (1, 2)]);
    assert!((f.counters.edges_per_sphere - 2.0).abs() < 1e-12);
    // Three spheres in a 12a cell: the periodic triangulation also joins each
    // sphere to far images of the others (beyond the minimum image the laws
    // use), and the counter says so; dense packings have none (test above).
    assert!(f.counters.not_minimum_image > 0);
}

/// After a renumbering of the bodies (the simulation's spatial sort), the
/// finder's edges are the triangulation's edges of the renumbered bodies, and
/// its rebuild policy sees no motion (the recorded positions were permuted
/// alike), so the next call does not re-triangulate.
#[test]
fn finder_follows_a_renumbering() {
    let cell = Cell::lees_edwards(9.0, 9.0, 9.0);
    let mut p = packing(&cell, 50, 9, false);
    let mut f = DelaunayFinder::new(DelaunayConfig::default());
    let sure = f.config.sure_gap;
    let mut out = vec![];
    f.find(&p, &cell, sure, &mut out);
    assert_eq!(f.counters.builds, 1);
    let n = p.len();
    let mut order: Vec<usize> = (0..n).collect();
    let mut rng = Rng::new(4);
    for k in (1..n).rev() {
        order.swap(k, (rng.uniform() * (k + 1) as f64) as usize % (k + 1));
    }
    let mut new_of_old = vec![0u32; n];
    for (k, &o) in order.iter().enumerate() {
        new_of_old[o] = k as u32;
    }
    p.permute_prefix(&order);
    f.renumber(&new_of_old);
    let (edges, _) = triangulation_pairs(&p, &cell, 5.0).unwrap();
    assert_eq!(f.edges(), &edges[..]);
    f.find(&p, &cell, sure, &mut out);
    assert_eq!(f.counters.builds, 1, "no motion, no new triangulation");
    assert_eq!(out, edges);
}

/// The stars of the checked originals as (body, image relative to the
/// smallest vertex) tuples, sorted: comparable across ghost bands.
fn stars(per: &Periodic, checked: &[bool]) -> Vec<Vec<(u32, [i8; 3])>> {
    let t = &per.tri;
    let mut out: Vec<Vec<(u32, [i8; 3])>> = t
        .all_tets()
        .filter(|v| {
            v.iter()
                .any(|&x| !t.is_dummy(x) && per.image[x as usize] == [0; 3] && checked[per.body[x as usize] as usize])
        })
        .map(|v| {
            let tags: Vec<(u32, [i8; 3])> = v.iter().map(|&x| (per.body[x as usize], per.image[x as usize])).collect();
            let rep = *tags.iter().min().unwrap();
            let mut k: Vec<(u32, [i8; 3])> =
                tags.iter().map(|&(b, i)| (b, [i[0] - rep.1[0], i[1] - rep.1[1], i[2] - rep.1[2]])).collect();
            k.sort_unstable();
            k
        })
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

#[test]
fn thin_bands_give_the_stars_of_the_wide_band() {
    // Random periodic sets (Lees–Edwards unsheared, then the same spheres
    // after the offset has moved, and a fresh set at δ = −L_x/2) and plates:
    // every initial band, down to far too thin (1a, which grows), gives the
    // same stars and edges as the 6a band, and the images the check adds are
    // few from 3a on.
    let mut cell = Cell::lees_edwards(15.0, 14.0, 15.0);
    let p = packing(&cell, 220, 11, false);
    let mut cases = vec![(p.clone(), cell.clone())];
    for offset in [2.3, 9.1] {
        cell.shift = LeShift { offset, velocity: 1.0, travelled: offset };
        cases.push((p.clone(), cell.clone()));
    }
    cell.shift = LeShift { offset: -7.0, velocity: 1.0, travelled: -7.0 };
    cases.push((packing(&cell, 220, 12, false), cell.clone()));
    let plates = Cell::plates(14.0, 3f64.sqrt() * 8.0, 0.0, 14.0);
    cases.push((packing(&plates, 110, 13, true), plates));
    for (p, cell) in &cases {
        let checked: Vec<bool> = p.kind.iter().map(|&k| cell.periodic_y() || k == Kind::Mobile).collect();
        let wide = Periodic::build(&p.pos, &p.radius, &checked, cell, 6.0).unwrap();
        let (want_stars, want_pairs) = (stars(&wide, &checked), wide.body_pairs(&checked));
        assert!(want_pairs.len() > 5 * p.len() / 2);
        for pad in [1.0, 2.0, 3.0, 4.0] {
            let per = Periodic::build(&p.pos, &p.radius, &checked, cell, pad).unwrap();
            assert_eq!(stars(&per, &checked), want_stars, "stars with band {pad}");
            assert_eq!(per.body_pairs(&checked), want_pairs, "edges with band {pad}");
            if pad >= 3.0 {
                assert!(per.extra < p.len() / 5, "{} images added to band {pad}", per.extra);
            }
        }
    }
}

#[test]
fn extending_a_triangulation_equals_triangulating_all_points() {
    let (p, w) = random_set(400, 10.0, 21);
    // The first part holds the extreme points and the largest weight, so that
    // the dummies are the same.
    let mut first: Vec<usize> = (0..3)
        .flat_map(|k| {
            let lo = (0..p.len()).min_by(|&a, &b| p[a][k].total_cmp(&p[b][k])).unwrap();
            let hi = (0..p.len()).max_by(|&a, &b| p[a][k].total_cmp(&p[b][k])).unwrap();
            [lo, hi]
        })
        .collect();
    first.push((0..p.len()).max_by(|&a, &b| w[a].total_cmp(&w[b])).unwrap());
    first.extend(0..150);
    first.sort_unstable();
    first.dedup();
    let rest: Vec<usize> = (0..p.len()).filter(|i| first.binary_search(i).is_err()).collect();
    let order: Vec<usize> = first.iter().chain(&rest).cloned().collect();
    let pts: Vec<[f64; 3]> = order.iter().map(|&i| p[i]).collect();
    let ws: Vec<f64> = order.iter().map(|&i| w[i]).collect();
    let whole = Regular::new(&pts, &ws, None).unwrap();
    let k = first.len();
    let mut part = Regular::new(&pts[..k], &ws[..k], None).unwrap();
    part.extend(&pts[k..], &ws[k..], Some(&(k as u64..pts.len() as u64).collect::<Vec<_>>())).unwrap();
    check_whole(&part);
    let sorted = |t: &Regular| {
        let mut v: Vec<[u32; 4]> = t
            .all_tets()
            .map(|mut x| {
                x.sort_unstable();
                x
            })
            .collect();
        v.sort_unstable();
        v
    };
    assert_eq!(sorted(&part), sorted(&whole));
    assert_eq!(part.hidden(), whole.hidden());
    assert_eq!(part.edges(), whole.edges());
}
