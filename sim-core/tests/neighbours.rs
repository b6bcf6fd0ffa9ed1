//! The two neighbour finders through the step: pairs beyond the cutoff are
//! lubricated under `neighbours = "delaunay"` at the force of Eq. 6 and not
//! under `"cutoff"` (two and three spheres, the finder, the pair store and the
//! pair stage as the step runs them); whole runs under delaunay reach steady
//! state, report their lubrication graph and restore bit for bit.

use sim_core::finder::Neighbours;
use sim_core::laws::{interact, LawParams, PairGeom, PairHistory, PairKin};
use sim_core::neighbours::PairFinder;
use sim_core::outcome::names;
use sim_core::pairs::{self, PairStage, PairStore};
use sim_core::state::{Cell, Kind, Particles, V3};
use sim_core::{BoundaryKind, NeighbourKind, Outcome, Params, Phase, Simulation};

const DT: f64 = 1e-4;
const SKIN: f64 = 0.1;

/// Moves sphere positions by `vel` dt (no integration: the velocities stay
/// fixed, so the pair forces are those of a steady approach).
fn drift(p: &mut Particles, dt: f64) {
    for k in 0..p.len() {
        let v = p.vel[k];
        p.pos[k] += v * dt;
    }
}

/// The neighbour stage and the pair stage of one step as `Simulation` runs
/// them under `kind` (reach and cutoff of `Simulation::lubrication`).
struct Stage {
    finder: Neighbours,
    store: PairStore,
    keys: Vec<(u32, u32)>,
    reach: f64,
    cutoff: f64,
    buf: PairStage,
}

impl Stage {
    fn new(kind: NeighbourKind, lub_cutoff: f64) -> Stage {
        let finder = Neighbours::of(kind);
        let (reach, cutoff) = match &finder {
            Neighbours::Delaunay(d) => (d.config.sure_gap + SKIN, f64::INFINITY),
            Neighbours::CellList(_) => (lub_cutoff + SKIN, lub_cutoff),
        };
        Stage { finder, store: PairStore::default(), keys: vec![], reach, cutoff, buf: PairStage::default() }
    }

    fn step(&mut self, p: &mut Particles, cell: &Cell, law: &LawParams) {
        self.finder.find(p, cell, self.reach, &mut self.keys);
        self.store.rebuild(&self.keys);
        self.buf.pairs_changed();
        let n = p.len();
        pairs::pair_forces(p, cell, &mut self.store, law, self.cutoff, DT, None, None, &mut self.buf, n, false);
    }
}

fn law() -> LawParams {
    LawParams::from_params(&Params { iv: Some(0.1), e_over_eta_gd: 1e6, ..Params::default() })
}

/// The forces on every body from `interact` on each pair of `pairs` (minimum
/// image), with the histories in `hist`.
fn reference(
    p: &Particles,
    cell: &Cell,
    law: &LawParams,
    pairs: &[(usize, usize)],
    hist: &mut [PairHistory],
) -> Vec<V3> {
    let mut f = vec![V3::zeros(); p.len()];
    for (&(i, j), h) in pairs.iter().zip(hist.iter_mut()) {
        let d = cell.delta(&p.pos[i], &p.pos[j]);
        let geom =
            PairGeom { n: d / d.norm(), gap: d.norm() - p.radius[i] - p.radius[j], r1: p.radius[i], r2: p.radius[j] };
        let kin = PairKin { v1: p.vel[i], v2: p.vel[j], w1: p.spin[i], w2: p.spin[j] };
        let out = interact(&geom, &kin, h, law, DT);
        f[i] += out.total();
        f[j] -= out.total();
    }
    f
}

/// Two equal spheres at a surface gap of 1.5a (beyond the 1.0a cutoff, an edge
/// of the triangulation) approaching at v: under delaunay the pair is
/// lubricated and the force is Eq. 6, F = (3/2) π η a² v / h (a = 1, rigid
/// limit: k h / ν ≫ 1/dt is not needed, the film follows the gap to 10⁻⁶ a),
/// the same as `laws::interact` on the pair; under cutoff there is no force.
#[test]
fn two_spheres_beyond_the_cutoff_are_lubricated_under_delaunay_only() {
    let cell = Cell::lees_edwards(12.0, 12.0, 12.0);
    let v = 0.2;
    for kind in [NeighbourKind::Delaunay, NeighbourKind::Cutoff] {
        let mut p = Particles::default();
        p.push(V3::new(3.0, 6.0, 6.0), 1.0, 1.0, Kind::Mobile);
        p.push(V3::new(6.5, 6.0, 6.0), 1.0, 1.0, Kind::Mobile);
        p.vel[0] = V3::new(0.5 * v, 0.0, 0.0);
        p.vel[1] = V3::new(-0.5 * v, 0.0, 0.0);
        let law = law();
        let mut st = Stage::new(kind, 1.0);
        let mut hist = [PairHistory::new()];
        for step in 0..20 {
            st.step(&mut p, &cell, &law);
            let want = reference(&p, &cell, &law, &[(0, 1)], &mut hist);
            let h = (p.pos[1].x - p.pos[0].x) - 2.0;
            match kind {
                NeighbourKind::Delaunay => {
                    assert_eq!(st.keys, vec![(0, 1)]);
                    assert!((p.force[0] - want[0]).norm() <= 1e-12 * want[0].norm().max(1e-300), "step {step}");
                    assert_eq!(p.force[1], -p.force[0]);
                    if step > 2 {
                        // Repulsion: sphere 0 is pushed along −x. The first step is the
                        // fresh film (no force); later steps see the film's rate −v.
                        let eq6 = 1.5 * std::f64::consts::PI * v / h;
                        assert!(
                            (-p.force[0].x / eq6 - 1.0).abs() < 1e-3,
                            "step {step}: {} vs Eq. 6 {eq6}",
                            -p.force[0].x
                        );
                        assert!(p.force[0].y.abs() + p.force[0].z.abs() < 1e-12 * eq6);
                    }
                }
                NeighbourKind::Cutoff => {
                    assert!(st.keys.is_empty());
                    assert_eq!(p.force[0], V3::zeros());
                }
            }
            drift(&mut p, DT);
        }
    }
}

/// Three spheres, all pairs at gaps 1.45–1.5a (all three are edges, none
/// within the cutoff), the third approaching the other two: under delaunay
/// each body's force is the sum of the three pair laws and the forces sum to
/// zero; under cutoff no pair is listed.
#[test]
fn three_spheres_beyond_the_cutoff() {
    let cell = Cell::lees_edwards(12.0, 12.0, 12.0);
    for kind in [NeighbourKind::Delaunay, NeighbourKind::Cutoff] {
        let mut p = Particles::default();
        p.push(V3::new(3.0, 6.0, 6.0), 1.0, 1.0, Kind::Mobile);
        p.push(V3::new(6.5, 6.0, 6.0), 1.05, 1.0, Kind::Mobile);
        p.push(V3::new(4.75, 9.0, 6.0), 0.95, 1.0, Kind::Mobile);
        p.vel[2] = V3::new(0.05, -0.3, 0.02);
        p.spin[0] = V3::new(0.0, 0.0, 0.4);
        let law = law();
        let mut st = Stage::new(kind, 1.0);
        let mut hist: [PairHistory; 3] = std::array::from_fn(|_| PairHistory::new());
        for step in 0..20 {
            st.step(&mut p, &cell, &law);
            let want = reference(&p, &cell, &law, &[(0, 1), (0, 2), (1, 2)], &mut hist);
            match kind {
                NeighbourKind::Delaunay => {
                    assert_eq!(st.keys, vec![(0, 1), (0, 2), (1, 2)]);
                    let scale = want.iter().map(|f| f.norm()).fold(0.0, f64::max);
                    for (k, w) in want.iter().enumerate() {
                        assert!((p.force[k] - w).norm() <= 1e-12 * scale, "step {step} body {k}");
                    }
                    let sum = p.force[0] + p.force[1] + p.force[2];
                    assert!(sum.norm() <= 1e-14 * scale.max(1e-300), "step {step}: Σ F = {sum:?}");
                    if step > 2 {
                        assert!(p.force[2].y > 0.0, "the approaching sphere is pushed back");
                    }
                }
                NeighbourKind::Cutoff => {
                    assert!(st.keys.is_empty());
                    assert!(p.force.iter().all(|f| *f == V3::zeros()));
                }
            }
            drift(&mut p, DT);
        }
    }
}

/// A small Lees–Edwards system at imposed pressure (same groups as the other
/// tests' small systems: soft, heavy, for a large time step).
fn small_le(kind: NeighbourKind) -> Params {
    Params {
        n: 200,
        iv: Some(0.1),
        boundary: Some(BoundaryKind::LeesEdwards),
        neighbours: (kind == NeighbourKind::Delaunay).then_some(kind),
        e_over_eta_gd: 3e4,
        stokes: 0.02,
        target_rel_err: 0.05,
        transient_tol: 0.02,
        min_average_strain: 3.0,
        max_strain: 20.0,
        seed: 13,
        ..Params::default()
    }
}

/// Whole runs, both finders, same seed: the delaunay run reaches steady state;
/// its lubrication graph has ≈ 15 pairs per sphere (docs/model.md §3.1, as
/// measured on such packings; the cutoff at 1.0a lists fewer) and lubricated
/// gaps beyond the cutoff (the largest edge gaps are 2.7–4.6a); the finder
/// triangulated without failure and with minimum images only; the cutoff run's largest
/// lubricated gap is within its cutoff.
#[test]
fn delaunay_run_reaches_steady_state_with_its_lubrication_graph() {
    let mut out = vec![];
    for kind in [NeighbourKind::Delaunay, NeighbourKind::Cutoff] {
        let mut sim = Simulation::new(small_le(kind)).unwrap();
        let r = sim.run(5000, |_| {});
        let z = r.observables[names::Z_LUB].mean;
        let gmax = r.observables[names::LUB_GAP_MAX].mean;
        println!("{kind:?}: {:?} {} z_lub {z:.2} lub_gap_max {gmax:.2} finder {:?}", r.outcome, r.reason, r.finder);
        assert_eq!(r.outcome, Outcome::Steady, "{kind:?}: {}", r.reason);
        match kind {
            NeighbourKind::Delaunay => {
                let f = r.finder.clone().expect("delaunay runs report the finder");
                assert!(f.builds > 0 && f.builds <= f.calls, "{f:?}");
                assert_eq!((f.failures, f.not_minimum_image), (0, 0), "{f:?}");
                assert!((12.0..18.0).contains(&f.edges_per_sphere), "{f:?}");
                assert!(gmax > 1.5, "lub_gap_max {gmax}");
                assert!((12.0..20.0).contains(&z), "z_lub {z}");
            }
            NeighbourKind::Cutoff => {
                assert!(r.finder.is_none());
                assert!(gmax <= 1.0, "lub_gap_max {gmax}");
            }
        }
        out.push(z);
    }
    assert!(out[0] > out[1], "delaunay lists more lubricated pairs than the 1.0a cutoff: {out:?}");
}

fn state_bits(sim: &Simulation) -> Vec<u64> {
    let p = sim.particles();
    p.pos.iter().chain(&p.vel).chain(&p.spin).flat_map(|v| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>()).collect()
}

/// Checkpoint → restore → continue under delaunay is bit-identical to an
/// uninterrupted run (Lees–Edwards and plates), with the checkpoints taken
/// between two triangulations and across the spatial sorts: the finder's
/// edges, rebuild state and counters are part of the checkpoint.
#[test]
fn delaunay_checkpoint_restore_is_bit_identical() {
    let plates = Params {
        n: 150,
        lx: 8.0,
        lz: 8.0,
        iv: Some(0.3),
        neighbours: Some(NeighbourKind::Delaunay),
        e_over_eta_gd: 3e4,
        stokes: 0.02,
        seed: 7,
        ..Params::default()
    };
    let le = Params { n: 150, iv: Some(0.3), max_strain: 30.0, ..small_le(NeighbourKind::Delaunay) };
    for p in [le, plates] {
        let mut straight = Simulation::new(p.clone()).unwrap();
        let mut prep = 0;
        while straight.progress().phase == Phase::Preparing {
            straight.advance(100);
            prep += 100;
        }
        straight.advance(3000);
        let mut first = Simulation::new(p.clone()).unwrap();
        first.advance(prep - 50);
        let mut resumed = Simulation::restore(&first.checkpoint()).unwrap();
        resumed.advance(1234);
        let mut resumed = Simulation::restore(&resumed.checkpoint()).unwrap();
        resumed.advance(3000 + 50 - 1234);
        let d = straight.delaunay().expect("delaunay finder");
        assert!(d.counters.builds >= 3 && d.counters.calls > d.counters.builds, "{:?}", d.counters);
        assert_eq!(d.counters, resumed.delaunay().unwrap().counters);
        assert!(straight.neighbour_builds() > 10, "the spatial sort ran: {}", straight.neighbour_builds());
        assert_eq!(state_bits(&straight), state_bits(&resumed));
        assert_eq!(straight.checkpoint(), resumed.checkpoint());
    }
}
