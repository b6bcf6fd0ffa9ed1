//! The rough plates must not let a mobile sphere through.
//!
//! Lattice plates (`walls = "lattice"`): in the plane of a plate, the largest hole is the largest empty circle among the plate
//! spheres' centres: the biggest circumcircle of their 2D Delaunay triangles
//! (with the periodic images). A mobile sphere of radius r can pass only if a
//! hole fits a disc of radius r + r_plate; we require a clear margin.
//!
//! This is where `spade` (2D Delaunay) fits: the plates are 2D point sets.
//!
//! Slab walls (the default) are 3D: a flood fill of the positions where the
//! centre of the smallest mobile sphere fits among the slab's spheres, from the
//! open side of the face inwards, must stop within the slab's first layer.

use sim_core::prepare::initial_state_plates;
use sim_core::state::Kind;
use sim_core::{Params, WallKind};
use spade::{DelaunayTriangulation, Point2, Triangulation};

fn largest_hole(p: &Params, kind: Kind) -> (f64, f64) {
    let (parts, cell) = initial_state_plates(p, 0.01);
    let mut tri: DelaunayTriangulation<Point2<f64>> = DelaunayTriangulation::new();
    let mut r_plate_min = f64::INFINITY;
    for k in 0..parts.len() {
        if parts.kind[k] != kind {
            continue;
        }
        r_plate_min = r_plate_min.min(parts.radius[k]);
        for ix in -1..=1 {
            for iz in -1..=1 {
                let x = parts.pos[k].x + ix as f64 * cell.lx;
                let z = parts.pos[k].z + iz as f64 * cell.lz;
                tri.insert(Point2::new(x, z)).unwrap();
            }
        }
    }
    // Circumradii of the triangles whose circumcentre lies in the primary cell.
    let mut worst: f64 = 0.0;
    for f in tri.inner_faces() {
        let a = *f.vertices()[0].data();
        let c0 = f.circumcenter();
        if c0.x < 0.0 || c0.x >= cell.lx || c0.y < 0.0 || c0.y >= cell.lz {
            continue;
        }
        let r = ((a.x - c0.x).powi(2) + (a.y - c0.y).powi(2)).sqrt();
        worst = worst.max(r);
    }
    let r_mobile_min = parts.radius[..p.n].iter().cloned().fold(f64::INFINITY, f64::min);
    (worst, r_mobile_min + r_plate_min)
}

#[test]
fn no_plate_hole_lets_a_mobile_sphere_through() {
    for (lx, lz, seed) in [(30.0, 30.0, 1), (10.0, 10.0, 2), (14.0, 17.5, 3)] {
        let p = Params { n: 200, lx, lz, iv: Some(0.1), seed, walls: Some(WallKind::Lattice), ..Params::default() };
        for kind in [Kind::Bottom, Kind::Top] {
            let (hole, pass) = largest_hole(&p, kind);
            // Passing needs hole ≥ r_mobile + r_plate; the plates' worst hole is far below.
            eprintln!("{lx}×{lz} {kind:?}: largest hole {hole:.3}, passage needs {pass:.3}");
            assert!(hole < 0.8 * pass, "{lx}×{lz} {kind:?}: hole {hole:.3} vs passage {pass:.3}");
        }
    }
}

/// Deepest reach (below the face, units of a) of the smallest mobile sphere's
/// centre into a slab wall: a flood fill on a 0.1a grid (periodic in x and z,
/// 6-connected) of the points where that sphere overlaps no wall sphere, from
/// the open side of the face. `None` when the fill crosses the whole slab.
fn slab_reach(p: &Params, kind: Kind) -> Option<f64> {
    let (parts, cell) = initial_state_plates(p, 0.01);
    let r = parts.radius[..p.n].iter().cloned().fold(f64::INFINITY, f64::min);
    let t = p.wall_thickness.unwrap_or(sim_core::walls::SLAB_THICKNESS);
    // Depth coordinate d: 0 at the face, growing into the wall.
    let (face, sign) = match kind {
        Kind::Bottom => (cell.y_bottom, -1.0),
        _ => (cell.y_top, 1.0),
    };
    let wall: Vec<(f64, f64, f64, f64)> = (0..parts.len())
        .filter(|&k| parts.kind[k] == kind)
        .map(|k| (parts.pos[k].x, sign * (parts.pos[k].y - face), parts.pos[k].z, parts.radius[k]))
        .collect();
    let h = 0.1;
    let (nx, nz) = ((cell.lx / h).round() as usize, (cell.lz / h).round() as usize);
    let (hx, hz) = (cell.lx / nx as f64, cell.lz / nz as f64);
    let d0 = -2.0; // start 2a on the open side of the face
    let nd = ((t + 2.0 - d0) / h) as usize;
    let free = |ix: usize, id: usize, iz: usize| -> bool {
        let (x, d, z) = (ix as f64 * hx, d0 + id as f64 * h, iz as f64 * hz);
        wall.iter().all(|&(wx, wd, wz, wr)| {
            let dx = (x - wx) - cell.lx * ((x - wx) / cell.lx).round();
            let dz = (z - wz) - cell.lz * ((z - wz) / cell.lz).round();
            let dd = d - wd;
            dx * dx + dd * dd + dz * dz >= (r + wr) * (r + wr)
        })
    };
    let idx = |ix: usize, id: usize, iz: usize| (id * nx + ix) * nz + iz;
    let mut seen = vec![false; nx * nz * nd];
    let mut stack = Vec::new();
    for ix in 0..nx {
        for iz in 0..nz {
            assert!(free(ix, 0, iz), "the start plane 2a in front of the face must be free");
            seen[idx(ix, 0, iz)] = true;
            stack.push((ix, 0usize, iz));
        }
    }
    let mut deepest = d0;
    while let Some((ix, id, iz)) = stack.pop() {
        deepest = deepest.max(d0 + id as f64 * h);
        if id + 1 == nd {
            return None;
        }
        let next = [
            ((ix + 1) % nx, id, iz),
            ((ix + nx - 1) % nx, id, iz),
            (ix, id, (iz + 1) % nz),
            (ix, id, (iz + nz - 1) % nz),
            (ix, id + 1, iz),
            (ix, id.saturating_sub(1), iz),
        ];
        for (jx, jd, jz) in next {
            let k = idx(jx, jd, jz);
            if !seen[k] && free(jx, jd, jz) {
                seen[k] = true;
                stack.push((jx, jd, jz));
            }
        }
    }
    Some(deepest)
}

#[test]
fn no_slab_pore_lets_a_mobile_sphere_into_the_wall() {
    for (lx, lz, seed, t) in [(10.0, 10.0, 1, None), (14.0, 12.0, 2, None), (10.0, 10.0, 3, Some(2.0))] {
        let p = Params { n: 200, lx, lz, iv: Some(0.1), seed, wall_thickness: t, ..Params::default() };
        for kind in [Kind::Bottom, Kind::Top] {
            let reach = slab_reach(&p, kind);
            eprintln!("{lx}×{lz} t = {t:?} {kind:?}: deepest centre {reach:?} a behind the face");
            let reach = reach.unwrap_or_else(|| panic!("{lx}×{lz} {kind:?}: a mobile sphere passes through the slab"));
            // A mobile sphere sits in the holes of the cut face, never deeper
            // than about one radius behind it.
            assert!(reach < 1.2, "{lx}×{lz} {kind:?}: a mobile centre fits {reach:.2}a behind the face");
            assert!(reach > -0.5, "{lx}×{lz} {kind:?}: the face has no holes ({reach:.2})");
        }
    }
}
