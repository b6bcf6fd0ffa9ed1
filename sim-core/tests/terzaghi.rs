//! Terzaghi consolidation of a small column through the pore network
//! (`sim_core::fluid`), against the analytic degree of consolidation.
//!
//! A dense random packing (5 % polydispersity) between two plates of its own
//! spheres, periodic in x and z, 8a × 32a × 8a. The skeleton is a network of
//! linear springs along every pair closer than 0.3a (rest length the initial
//! distance), so that its oedometric modulus E_oed is a property of the packing
//! and not of a preparation. Both plates are drained (p = 0 reservoirs), the
//! bottom one fixed; at t = 0 a load σ is put on the top plate. The spheres
//! move by the same explicit coupling as the simulation's fluid stage
//! (leapfrog, fluid forces of x(tₙ), v(tₙ − dt/2), dt below the damping bound),
//! with masses small enough that the column is overdamped.
//!
//! Terzaghi's one-dimensional consolidation with drainage at both faces of a
//! layer of thickness 2H: the mean degree of consolidation (settlement over
//! final settlement) is U(T_v) = 1 − Σ_{k≥0} (2/M²) exp(−M² T_v),
//! M = (2k+1)π/2, with T_v = c_v t / H² and c_v = k E_oed / η (k: the
//! permeability [a²], E_oed: the constrained modulus). Here k is measured by a
//! permeameter on the periodic packing, E_oed = σ 2H / s_∞ with s_∞ the
//! settlement of the same column without fluid (a damped static solve), and
//! the undrained response (the fluid carries σ at t = 0⁺, Skempton's B = 1 of
//! an incompressible fluid and rigid grains) is checked too.

use sim_core::delaunay::periodic::DEFAULT_PAD;
use sim_core::delaunay::Periodic;
use sim_core::fluid::{Network, NetworkConfig, Walls, DAMPING_ITERATIONS};
use sim_core::rng::Rng;
use sim_core::state::{Cell, Kind, Particles, V3};
use sim_core::walls::dense_packing;
use std::f64::consts::PI;

const LX: f64 = 8.0;
const LY: f64 = 32.0;
/// Plate layers: centres within this distance of y = 0 and y = LY.
const WALL: f64 = 1.5;
/// Springs between pairs with a surface gap below this [a].
const REACH: f64 = 0.3;
/// Spring stiffness [η γ̇ a]; with σ below, strains are ≈ 10⁻³ (linear, one triangulation).
const K_S: f64 = 1.0;
const SIGMA: f64 = 1e-3;
/// Sphere density: masses ≈ 4·10⁴, light enough for the overdamped limit (a
/// tenth of it gives the same U(T_v) to 0.006 and the undrained pressure
/// 0.98 σ instead of 0.91 σ; ten times more delays the undrained response).
const DENSITY: f64 = 1e4;

struct Column {
    p: Particles,
    cell: Cell,
    n_mobile: usize,
    /// Sprung pairs (i, j, rest length); i is mobile.
    springs: Vec<(usize, usize, f64)>,
    top: Vec<usize>,
}

fn column(seed: u64) -> (Column, Particles) {
    let mut rng = Rng::new(seed);
    let spheres = dense_packing(LX, LY, LX, 0.05, &mut rng);
    let kind = |y: f64| {
        if y < WALL {
            Kind::Bottom
        } else if y > LY - WALL {
            Kind::Top
        } else {
            Kind::Mobile
        }
    };
    // Mobile bodies first, as in a simulation.
    let mut order: Vec<usize> = (0..spheres.len()).collect();
    order.sort_by_key(|&k| (kind(spheres[k].0.y) != Kind::Mobile, k));
    let mut p = Particles::default();
    for &k in &order {
        p.push(spheres[k].0, spheres[k].1, DENSITY, kind(spheres[k].0.y));
    }
    let mut periodic = Particles::default();
    for &(x, r) in &spheres {
        periodic.push(x, r, DENSITY, Kind::Mobile);
    }
    let cell = Cell::plates(LX, LX, 0.0, LY);
    let n_mobile = p.kind.iter().filter(|&&k| k == Kind::Mobile).count();
    let mut springs = vec![];
    for i in 0..n_mobile {
        for j in 0..p.len() {
            if j > i || j >= n_mobile {
                let d = cell.delta(&p.pos[i], &p.pos[j]).norm();
                if j != i && d < p.radius[i] + p.radius[j] + REACH {
                    springs.push((i, j, d));
                }
            }
        }
    }
    let top = (0..p.len()).filter(|&k| p.kind[k] == Kind::Top).collect();
    (Column { p, cell, n_mobile, springs, top }, periodic)
}

/// Permeability along y [a²] of the periodic packing: k = η U / G under −G ŷ.
fn permeability(p: &Particles) -> f64 {
    let cell = Cell::lees_edwards(LX, LY, LX);
    let per = Periodic::build(&p.pos, &p.radius, &vec![true; p.len()], &cell, DEFAULT_PAD).unwrap();
    let config = NetworkConfig { grad_p: V3::new(0.0, -1.0, 0.0), ..Default::default() };
    let mut net = Network::build(&per, p, &cell, config).unwrap();
    let (mut rates, mut pr) = (vec![], vec![]);
    net.rates(p, &cell, &mut rates);
    net.solve(&rates, &mut pr);
    (net.flux_moment(&pr) / cell.volume()).y
}

/// Spring forces into `p.force` (zeroed first).
fn spring_forces(c: &mut Column) {
    let p = &mut c.p;
    p.force.iter_mut().for_each(|f| *f = V3::zeros());
    for &(i, j, l0) in &c.springs {
        let d = c.cell.delta(&p.pos[i], &p.pos[j]);
        let l = d.norm();
        let f = d * (K_S * (l - l0) / l);
        p.force[i] += f;
        p.force[j] -= f;
    }
}

/// Mean y of the top plate's spheres.
fn top_y(c: &Column) -> f64 {
    c.top.iter().map(|&k| c.p.pos[k].y).sum::<f64>() / c.top.len() as f64
}

/// One leapfrog step: mobile spheres by their forces, the top plate as one
/// body moving in y under its spheres' forces and the load, the bottom fixed.
fn advance(c: &mut Column, dt: f64, plate_mass: f64) {
    let load = SIGMA * c.cell.area();
    let fy: f64 = c.top.iter().map(|&k| c.p.force[k].y).sum::<f64>() - load;
    let p = &mut c.p;
    for k in 0..c.n_mobile {
        p.vel[k] += p.force[k] * (p.inv_mass[k] * dt);
    }
    let vy = p.vel[c.top[0]].y + fy / plate_mass * dt;
    for &k in &c.top {
        p.vel[k] = V3::new(0.0, vy, 0.0);
    }
    for k in 0..p.len() {
        let v = p.vel[k];
        p.pos[k] += v * dt;
    }
}

/// Terzaghi's mean degree of consolidation at time factor `tv`.
fn degree(tv: f64) -> f64 {
    1.0 - (0..200)
        .map(|k| {
            let m = (2 * k + 1) as f64 * PI / 2.0;
            2.0 / (m * m) * (-m * m * tv).exp()
        })
        .sum::<f64>()
}

#[test]
fn terzaghi_consolidation_of_a_drained_column() {
    let (mut c, periodic) = column(11);
    let k = permeability(&periodic);
    let mass = 1.0 / c.p.inv_mass[0];
    // The plate weighs a quarter of its spheres, so that it follows the load
    // within the first few steps (its inertia would delay the undrained response).
    let plate_mass = mass * c.top.len() as f64 / 4.0;
    let y0 = top_y(&c);

    // The dry column: the same springs, a uniform drag that damps the slowest
    // mode about critically, run to rest.
    let mut dry = Column {
        p: c.p.clone(),
        cell: c.cell.clone(),
        n_mobile: c.n_mobile,
        springs: c.springs.clone(),
        top: c.top.clone(),
    };
    let z = 2.0 * c.springs.len() as f64 / c.n_mobile as f64;
    let dt_spring = 0.2 * (mass / (K_S * z)).sqrt();
    let drag = 2e-3 * mass;
    let mut last = 0.0;
    for step in 0.. {
        spring_forces(&mut dry);
        for kb in 0..dry.n_mobile {
            let v = dry.p.vel[kb];
            dry.p.force[kb] -= v * drag;
        }
        for &kb in &dry.top {
            let v = dry.p.vel[kb];
            dry.p.force[kb] -= v * drag;
        }
        advance(&mut dry, dt_spring, plate_mass);
        if step % 2000 == 1999 {
            let s = y0 - top_y(&dry);
            if (s - last).abs() < 1e-5 * s {
                break;
            }
            last = s;
            assert!(step < 200_000, "the dry column does not come to rest");
        }
    }
    let s_inf = y0 - top_y(&dry);
    let bottom = c.p.pos.iter().zip(&c.p.kind).filter(|(_, &k)| k == Kind::Bottom).map(|(x, _)| x.y).sum::<f64>()
        / c.p.kind.iter().filter(|&&k| k == Kind::Bottom).count() as f64;
    // The drained layer: between the plates' inner faces (the mobile spheres' extent).
    let (lo, hi) =
        c.p.pos[..c.n_mobile].iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| (lo.min(x.y), hi.max(x.y)));
    let thickness = hi - lo + 2.0;
    let e_oed = SIGMA * thickness / s_inf;
    let h = thickness / 2.0;
    let c_v = k * e_oed;
    eprintln!(
        "terzaghi: N = {} ({} mobile), z = {z:.2}, k = {k:.3e} a², s_∞ = {s_inf:.4e}, 2H = {thickness:.2} \
(plates {bottom:.2}…{y0:.2}), E_oed = {e_oed:.3}, c_v = {c_v:.3e}",
        c.p.len(),
        c.n_mobile
    );

    // The coupled column.
    let per = Periodic::build(
        &c.p.pos,
        &c.p.radius,
        &c.p.kind.iter().map(|&k| k == Kind::Mobile).collect::<Vec<_>>(),
        &c.cell,
        DEFAULT_PAD,
    )
    .unwrap();
    let mut net =
        Network::build(&per, &c.p, &c.cell, NetworkConfig { walls: Walls::Drained, ..Default::default() }).unwrap();
    assert!(net.stats.reservoir_faces > 0 && !net.stats.pinned);
    let lambda = net.damping_rate(&c.p, &c.cell, c.n_mobile, DAMPING_ITERATIONS);
    let dt = (0.5 / lambda).min(dt_spring);
    let t_end = 2.0 * h * h / c_v;
    let steps = (t_end / dt).ceil() as usize;
    eprintln!("terzaghi: λ = {lambda:.3e}, dt = {dt:.3e} (springs {dt_spring:.3e}), {steps} steps to T_v = 2");
    assert!(steps < 100_000, "{steps} steps");
    let (mut rates, mut pr) = (vec![], vec![]);
    let (mut fp, mut fv) = (vec![V3::zeros(); c.p.len()], vec![V3::zeros(); c.p.len()]);
    let checks = [0.02, 0.05, 0.1, 0.2, 0.4, 0.7, 1.0, 1.5, 2.0];
    let mut next = 0;
    let mut worst: f64 = 0.0;
    let mut undrained = None;
    for step in 1..=steps {
        spring_forces(&mut c);
        net.rates(&c.p, &c.cell, &mut rates);
        net.solve(&rates, &mut pr);
        fp.iter_mut().chain(fv.iter_mut()).for_each(|f| *f = V3::zeros());
        net.forces(&pr, &mut fp, &mut fv);
        for kb in 0..c.p.len() {
            c.p.force[kb] += fp[kb] + fv[kb];
        }
        let tv = c_v * step as f64 * dt / (h * h);
        if undrained.is_none() && tv >= 0.01 {
            // The load is on the fluid: the pressure in the middle third of the
            // column, which the drainage has not reached yet (√(c_v t) = 0.1 H).
            let mid: Vec<f64> = (0..net.len())
                .filter(|&i| (net.centre[i].y - LY / 2.0).abs() < thickness / 6.0)
                .map(|i| pr[i])
                .collect();
            undrained = Some(mid.iter().sum::<f64>() / mid.len() as f64);
        }
        advance(&mut c, dt, plate_mass);
        if next < checks.len() && tv >= checks[next] {
            let u = (y0 - top_y(&c)) / s_inf;
            let want = degree(tv);
            eprintln!("terzaghi: T_v = {tv:.3}: U = {u:.4}, Terzaghi {want:.4}");
            worst = worst.max((u - want).abs());
            next += 1;
        }
    }
    let p0 = undrained.unwrap();
    eprintln!("terzaghi: undrained mid-column pressure {p0:.4e} against σ = {SIGMA:.1e}; worst |U − U_T| = {worst:.3}");
    assert!((p0 / SIGMA - 1.0).abs() < 0.15, "undrained pressure {p0} against {SIGMA}");
    assert!(worst < 0.05, "worst |U − U_T| = {worst}");
    // The fluid carries nothing at the end: the settlement is the dry one.
    let u_end = (y0 - top_y(&c)) / s_inf;
    assert!((u_end - degree(2.0)).abs() < 0.01, "final U {u_end}");
}
