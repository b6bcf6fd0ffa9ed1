//! Whole trajectories on the reference path and on the production path: a
//! small dense sheared system (400 spheres at φ = 0.55, plates and
//! Lees–Edwards), prepared once, then 600 steps from the same checkpoint
//! with the plain-`f64` pair stage (`Isa::Portable`, the reference) and with
//! every other instruction set this CPU runs, serial and with two threads.
//! Every checkpoint must be the reference's byte for byte: positions,
//! velocities, spins, pair histories and the samples (the sampling steps'
//! virial included). A set the CPU lacks is named on stdout, never passed
//! silently.

use sim_core::params::BoundaryKind;
use sim_core::{Isa, Params, Phase, Simulation};
use std::io::Write;

fn dense(boundary: BoundaryKind) -> Params {
    Params {
        n: 400,
        lx: 10.0,
        lz: 10.0,
        phi: Some(0.55),
        e_over_eta_gd: 3e4,
        stokes: 0.02,
        sample_strain: 1e-3,
        seed: 3,
        boundary: Some(boundary),
        ..Params::default()
    }
}

#[test]
fn production_path_gives_the_reference_checkpoint() {
    let others: Vec<Isa> = Isa::ALL.into_iter().filter(|&i| i != Isa::Portable).collect();
    for isa in &others {
        if !isa.is_available() {
            // Straight to stderr: the harness captures print!/eprintln! of a passing test.
            let _ = writeln!(
                std::io::stderr().lock(),
                "SKIPPED: instruction set {} is not available on this CPU; its trajectory was not checked",
                isa.name()
            );
        }
    }
    for boundary in [BoundaryKind::Plates, BoundaryKind::LeesEdwards] {
        let mut sim = Simulation::new(dense(boundary)).unwrap();
        while sim.progress().phase == Phase::Preparing {
            sim.advance(200);
        }
        sim.advance(200);
        let start = sim.checkpoint();
        let run = |isa: Isa, threads: usize| {
            let mut s = Simulation::restore(&start).unwrap();
            s.set_threads(threads);
            assert_eq!(s.set_isa(isa), isa);
            s.advance(600);
            // Equal parameters in the bytes (the thread count is one of them).
            s.set_threads(1);
            (s.checkpoint(), s.samples().len(), s.pair_count())
        };
        let (reference, samples, pairs) = run(Isa::Portable, 1);
        assert!(samples > 0, "{boundary:?}: the window has no sampling step");
        let contacts = Simulation::restore(&reference).unwrap().samples().last().map_or(0.0, |s| s.z);
        assert!(contacts > 1.0, "{boundary:?}: not a dense contact network (z = {contacts})");
        for isa in std::iter::once(Isa::Portable).chain(others.iter().copied().filter(|i| i.is_available())) {
            for threads in [1, 2] {
                if (isa, threads) == (Isa::Portable, 1) {
                    continue;
                }
                let (ckpt, _, _) = run(isa, threads);
                let first = reference.iter().zip(&ckpt).position(|(a, b)| a != b);
                assert!(
                    ckpt == reference,
                    "{boundary:?}, {} with {threads} thread(s): checkpoint differs from the reference \
                     (lengths {} / {}, first byte {first:?})",
                    isa.name(),
                    ckpt.len(),
                    reference.len()
                );
                println!(
                    "{boundary:?}: {} × {threads} thread(s) = reference ({pairs} pairs, {samples} samples)",
                    isa.name()
                );
            }
        }
    }
}
