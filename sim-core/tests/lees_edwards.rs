//! The fully periodic Lees–Edwards cell: a pair across the sheared boundary
//! sees exactly what the same pair sees inside the cell, momentum is
//! conserved with an affine mean profile, the stresses are of the same order
//! as between plates, restore is bit-identical, and the pressure servo on
//! L_y holds the imposed pressure.

use sim_core::laws::LawParams;
use sim_core::outcome::names;
use sim_core::pairs::{self, PairStage, PairStore};
use sim_core::state::{Cell, Kind, LeShift, Particles, V3};
use sim_core::step;
use sim_core::{BoundaryKind, Params, Phase, Simulation};

/// A small, soft, heavy Lees–Edwards system (same groups as the plate tests'
/// `small`: E/(ηγ̇) = 3e4, St = 0.02, for a large time step).
fn small_le(n: usize, phi: f64) -> Params {
    Params {
        n,
        phi: Some(phi),
        boundary: Some(BoundaryKind::LeesEdwards),
        e_over_eta_gd: 3e4,
        stokes: 0.02,
        seed: 11,
        ..Params::default()
    }
}

/// Two spheres in a Lees–Edwards cell L_x = 12, L_y = 10, L_z = 12 with δ = 3.25, U = 10.
struct Two {
    parts: Particles,
    cell: Cell,
    pairs: PairStore,
}

impl Two {
    fn new(x1: V3, x2: V3, v1: V3, v2: V3) -> Two {
        let mut cell = Cell::lees_edwards(12.0, 10.0, 12.0);
        cell.shift = LeShift { offset: 3.25, velocity: 10.0, travelled: 0.0 };
        let mut parts = Particles::default();
        // Heavy spheres (ρ = 50) so that they keep their velocities for the test's few hundred steps.
        parts.push(x1, 0.96875, 50.0, Kind::Mobile);
        parts.push(x2, 1.03125, 50.0, Kind::Mobile);
        parts.vel[0] = v1;
        parts.vel[1] = v2;
        parts.spin[0] = V3::new(0.5, -0.25, 1.0);
        parts.spin[1] = V3::new(-0.75, 0.125, 0.25);
        let mut pairs = PairStore::default();
        pairs.rebuild(&[(0, 1)]);
        Two { parts, cell, pairs }
    }

    fn step(&mut self, law: &LawParams, dt: f64) -> (V3, V3, V3, V3) {
        let mut buf = PairStage::default();
        pairs::pair_forces(&mut self.parts, &self.cell, &mut self.pairs, law, 1.0, dt, None, None, &mut buf, 2, true);
        let out = (self.parts.force[0], self.parts.force[1], self.parts.torque[0], self.parts.torque[1]);
        self.cell.advance_shift(dt);
        step::integrate(&mut self.parts, &self.cell, 2, dt);
        out
    }
}

/// (a) A pair straddling the sheared y boundary (sphere 2's nearest image is one
/// period down, at x − δ, moving at v − U) gets exactly the forces of the same
/// relative configuration and relative velocity in the interior, through a
/// few hundred steps during which sphere 1 crosses the boundary (seen: the
/// same bits at the first step, relative differences ≤ 2e-11 after it, from
/// rounding at different absolute positions).
#[test]
fn pair_across_the_sheared_boundary_matches_the_interior_pair() {
    let p = Params { phi: Some(0.5), mu_m: 0.4, e_over_eta_gd: 1e5, ..Params::default() };
    let law = LawParams::from_params(&p);
    let dt = 1e-3;
    // Separation d = (1.25, −1.5, 0.375), |d| = 1.988, gap ≈ −0.012 (in asperity contact).
    let (v1, v2) = (V3::new(0.25, -0.5, 0.5), V3::new(0.5, -0.375, -0.25));
    let mut across = Two::new(
        V3::new(2.0, 0.0625, 5.0),
        // 2 + 1.25 + δ, 0.0625 − 1.5 + L_y, 5.375; its velocity +U in x in the lab frame.
        V3::new(6.5, 8.5625, 5.375),
        v1,
        v2 + V3::new(10.0, 0.0, 0.0),
    );
    let mut inside = Two::new(V3::new(4.0, 4.5, 5.0), V3::new(5.25, 3.0, 5.375), v1, v2);
    let mut crossed = false;
    for k in 0..300 {
        let a = across.step(&law, dt);
        let b = inside.step(&law, dt);
        let scale = b.0.norm().max(1e-3);
        let err = [(a.0 - b.0).norm(), (a.1 - b.1).norm(), (a.2 - b.2).norm(), (a.3 - b.3).norm()];
        if k == 0 {
            // Exactly representable positions and velocities: the same bits.
            assert_eq!(a, b, "first step");
            assert!(b.0.norm() > 1.0, "the pair interacts: {}", b.0);
        }
        assert!(err.iter().all(|e| *e <= 1e-10 * scale), "step {k}: errors {err:?} at force {scale}");
        crossed |= across.parts.pos[0].y > 5.0;
        let (d_a, dv) = across.cell.delta_shift(&across.parts.pos[0], &across.parts.pos[1]);
        let d_b = inside.cell.delta(&inside.parts.pos[0], &inside.parts.pos[1]);
        assert!((d_a - d_b).norm() < 1e-9, "step {k}: separation {d_a} vs {d_b}");
        let w_a = across.parts.vel[1] + V3::new(dv, 0.0, 0.0) - across.parts.vel[0];
        let w_b = inside.parts.vel[1] - inside.parts.vel[0];
        assert!((w_a - w_b).norm() < 1e-9, "step {k}: relative velocity {w_a} vs {w_b}");
    }
    assert!(crossed, "sphere 1 should have crossed the bottom of the cell");
}

fn shear_until(sim: &mut Simulation, strain: f64) {
    while sim.progress().phase == Phase::Preparing {
        sim.advance(500);
    }
    while sim.progress().strain < strain && sim.progress().phase != Phase::Done {
        sim.advance(200);
    }
}

/// Σ m (v_x − γ̇ (y − L_y/2)), Σ m v_y, Σ m v_z and Σ m |v'| (for scale).
fn peculiar_momentum(sim: &Simulation) -> (V3, f64) {
    let (p, c) = (sim.particles(), sim.cell());
    let (mut sum, mut abs) = (V3::zeros(), 0.0);
    for k in 0..sim.n_mobile() {
        let m = 1.0 / p.inv_mass[k];
        let v = p.vel[k] - V3::new(p.pos[k].y - 0.5 * c.gap(), 0.0, 0.0);
        sum += m * v;
        abs += m * v.norm();
    }
    (sum, abs)
}

/// (b) Peculiar momentum stays at its initial ~0 through shear with many
/// boundary crossings, and the mean velocity profile is affine with slope γ̇ = 1.
#[test]
fn shear_conserves_peculiar_momentum_and_gives_an_affine_profile() {
    let mut sim = Simulation::new(small_le(300, 0.45)).unwrap();
    assert_eq!(sim.bodies(), 300, "no plate spheres");
    while sim.progress().phase == Phase::Preparing {
        sim.advance(500);
    }
    let phi = sim.nominal_phi();
    assert!((phi - 0.45).abs() < 1e-6, "prepared φ {phi}");
    let (slope_sum, mut snapshots) = (std::cell::Cell::new(0.0), 0);
    let mut worst = 0.0f64;
    for target in [0.5, 1.0, 1.5, 2.0] {
        shear_until(&mut sim, target);
        let (sum, abs) = peculiar_momentum(&sim);
        worst = worst.max(sum.norm() / abs);
        // Least-squares slope of v_x(y).
        let (p, n) = (sim.particles(), sim.n_mobile() as f64);
        let my = p.pos[..300].iter().map(|x| x.y).sum::<f64>() / n;
        let mv = p.vel[..300].iter().map(|v| v.x).sum::<f64>() / n;
        let (mut sxy, mut sxx) = (0.0, 0.0);
        for k in 0..300 {
            sxy += (p.pos[k].y - my) * (p.vel[k].x - mv);
            sxx += (p.pos[k].y - my).powi(2);
        }
        slope_sum.set(slope_sum.get() + sxy / sxx);
        snapshots += 1;
    }
    assert!(worst < 1e-9, "relative peculiar momentum {worst}");
    let slope = slope_sum.get() / snapshots as f64;
    assert!((slope - 1.0).abs() < 0.05, "mean slope of v_x(y) = {slope}");
    let s = sim.samples().last().unwrap();
    assert_eq!(s.gamma_dot, 1.0);
    assert!((s.phi - 0.45).abs() < 1e-6);
}

/// (c) Stress sanity: at φ = 0.45 (N = 200, 3 strain units, soft and heavy
/// spheres) the Lees–Edwards cell and the plates (9a × 9a, bulk slab) give
/// η_r and μ of the same order. The bound is loose, a factor 2, because the
/// two set-ups differ in more than the boundary: the plate run's bulk φ is
/// not its nominal φ (layering and the excluded layer at the walls), its
/// γ̇ is the measured one, and 3 strain units of 200 spheres leave errors of
/// 10–20 %. (Seen: η_r 14.4 against 20.3 and μ 1.05 against 0.88, plate
/// bulk φ 0.459; with N = 300 over 5 strain units 14.3/21.6 and 1.07/0.94.)
#[test]
fn stresses_are_of_the_order_of_the_plate_run_at_the_same_fraction() {
    // Averages over the second half of 3 strain units, whatever the transient test says.
    let second_half = |p: Params| {
        let mut sim = Simulation::new(Params { max_strain: 10.0, ..p }).unwrap();
        shear_until(&mut sim, 3.0);
        let w = sim.samples();
        sim_core::sim::observables(&w[w.len() / 2..])
    };
    let a = &second_half(small_le(200, 0.45));
    let b = &second_half(Params { boundary: None, lx: 9.0, lz: 9.0, ..small_le(200, 0.45) });
    for k in [names::ETA_R, names::MU] {
        let (x, y) = (a[k].mean, b[k].mean);
        eprintln!("{k}: Lees–Edwards {x:.4} ± {:.4}, plates {y:.4} ± {:.4}", a[k].sem, b[k].sem);
        assert!(x > 0.0 && y > 0.0 && x / y < 2.0 && y / x < 2.0, "{k}: Lees–Edwards {x} vs plates {y}");
    }
    eprintln!("φ: Lees–Edwards {:.4}, plates bulk {:.4}", a[names::PHI].mean, b[names::PHI].mean);
    assert!((a[names::PHI].mean - 0.45).abs() < 1e-6);
    assert_eq!(a[names::GAMMA_DOT].mean, 1.0);
    let parts = a[names::MU_C].mean + a[names::MU_L].mean;
    assert!((parts / a[names::MU].mean - 1.0).abs() < 1e-9);
}

/// Checkpoint → restore → continue is bit-identical through the preparation,
/// the start of shear and boundary crossings, and so is a run on two threads.
#[test]
fn lees_edwards_checkpoint_and_threads_are_bit_identical() {
    let p = small_le(150, 0.4);
    let mut straight = Simulation::new(p.clone()).unwrap();
    let mut prep = 0;
    while straight.progress().phase == Phase::Preparing {
        straight.advance(100);
        prep += 100;
    }
    straight.advance(2000);
    let mut first = Simulation::new(p.clone()).unwrap();
    first.advance(prep - 50); // stop before the end of the compression
    let mut resumed = Simulation::restore(&first.checkpoint()).unwrap();
    resumed.advance(1000);
    let mut resumed = Simulation::restore(&resumed.checkpoint()).unwrap();
    resumed.advance(1050);
    assert!(!straight.samples().is_empty());
    assert!(straight.cell().shift.travelled > 0.0);
    assert_eq!(straight.checkpoint(), resumed.checkpoint());
    let mut two = Simulation::new(Params { threads: 2, ..p }).unwrap();
    two.advance(prep + 2000);
    assert_eq!(straight.particles(), two.particles());
    assert_eq!(straight.samples(), two.samples());
}

/// (d) Imposed pressure: the servo on L_y holds the virial pressure at
/// P* = ηγ̇/I_v (measured I_v within 15 % of the imposed one over the second
/// half of 9 strain units; seen 0.0443 ± 0.0021 for 0.05, and 0.0494 ± 0.0015
/// over the averaging window of the same run to 12 strain: 200 spheres give
/// slow pressure swings the servo follows with a lag), ends its transient, changes only L_y (L_x, L_z keep their prepared
/// values, so φ follows from L_y), keeps U = γ̇ L_y and the peculiar momentum;
/// checkpoints taken under the servo and a 2-thread run give the same bits.
#[test]
fn lees_edwards_pressure_servo_holds_the_imposed_pressure() {
    let iv = 0.05;
    let p = Params { phi: None, iv: Some(iv), max_strain: 20.0, ..small_le(200, 0.45) };
    let mut sim = Simulation::new(p.clone()).unwrap();
    while sim.progress().phase == Phase::Preparing {
        sim.advance(500);
    }
    let (lx, lz, ly0) = (sim.cell().lx, sim.cell().lz, sim.cell().gap());
    let steps_at_shear = sim.progress().steps;
    // The end-of-transient test reads the cell pressure (regression: it read
    // the wall traction, 0 here, and every point ended not steady). Seen:
    // the transient ends at 7.0 strain units.
    shear_until(&mut sim, 9.0);
    let ended = sim.progress().phase != Phase::Transient;
    assert!(ended, "the transient did not end in 9 strain units: {:?}", sim.progress().phase);
    let c = sim.cell();
    assert_eq!((c.lx, c.lz), (lx, lz), "the servo must move L_y only");
    assert!((c.gap() / ly0 - 1.0).abs() > 1e-4, "L_y did not move: {} → {}", ly0, c.gap());
    assert_eq!(c.shift.velocity, c.gap(), "U = γ̇ L_y");
    let (sum, abs) = peculiar_momentum(&sim);
    assert!(sum.norm() / abs < 1e-9, "relative peculiar momentum {}", sum.norm() / abs);
    let w = sim.samples();
    let o = sim_core::sim::observables(&w[w.len() / 2..]);
    let (iv_m, phi) = (o[names::IV].mean, o[names::PHI].mean);
    eprintln!("I_v {iv_m:.4} ± {:.4} (imposed {iv}), φ {phi:.4}, L_y {ly0:.3} → {:.3}", o[names::IV].sem, c.gap());
    assert!((iv_m / iv - 1.0).abs() < 0.15, "measured I_v {iv_m} vs imposed {iv}");
    let solid: f64 = sim.particles().radius[..200].iter().map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3)).sum();
    assert!((w.last().unwrap().phi / (solid / c.volume()) - 1.0).abs() < 1e-3);

    // Checkpoint under the servo, restore, continue: same bits; 2 threads too.
    let mut a = Simulation::new(p.clone()).unwrap();
    a.advance(steps_at_shear + 1500);
    let mut b = Simulation::restore(&a.checkpoint()).unwrap();
    a.advance(1500);
    b.advance(1500);
    assert_eq!(a.checkpoint(), b.checkpoint());
    let mut t = Simulation::new(Params { threads: 2, ..p }).unwrap();
    t.advance(steps_at_shear + 3000);
    assert_eq!(a.particles(), t.particles());
    assert_eq!(a.cell(), t.cell());
}
