//! The rough plates must not let a mobile sphere through. In the plane of a
//! plate, the largest hole is the largest empty circle among the plate
//! spheres' centres: the biggest circumcircle of their 2D Delaunay triangles
//! (with the periodic images). A mobile sphere of radius r can pass only if a
//! hole fits a disc of radius r + r_plate; we require a clear margin.
//!
//! This is where `spade` (2D Delaunay) fits: the plates are 2D point sets.

use sim_core::prepare::initial_state;
use sim_core::state::Kind;
use sim_core::Params;
use spade::{DelaunayTriangulation, Point2, Triangulation};

fn largest_hole(p: &Params, kind: Kind) -> (f64, f64) {
    let (parts, cell) = initial_state(p, 0.01);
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
        let p = Params { n: 200, lx, lz, iv: Some(0.1), seed, ..Params::default() };
        for kind in [Kind::Bottom, Kind::Top] {
            let (hole, pass) = largest_hole(&p, kind);
            // Passing needs hole ≥ r_mobile + r_plate; the plates' worst hole is far below.
            eprintln!("{lx}×{lz} {kind:?}: largest hole {hole:.3}, passage needs {pass:.3}");
            assert!(hole < 0.8 * pass, "{lx}×{lz} {kind:?}: hole {hole:.3} vs passage {pass:.3}");
        }
    }
}
