//! Times the batched pair kernel alone (no gather or scatter) on one batch of
//! random pairs within the cutoff, for every instruction set this CPU has:
//! `cargo run --release -p sim-core --example kernel`. Prints ns per pair and
//! the ratio to the portable path measured in the same run.
use sim_core::laws::batch::{self, Batch, Isa, LANES};
use sim_core::laws::{LawParams, PairShape, StepConsts};
use sim_core::rng::Rng;
use std::time::Instant;

fn main() {
    let p = LawParams {
        eta: 1.0,
        e_modulus: 1e6,
        ks_over_kn: 0.5,
        keps: 1.0,
        eps: 0.02,
        mu_m: 0.4,
        theta: 1.0,
        normal: sim_core::laws::NormalScheme::Implicit,
        torques: true,
    };
    let sc = StepConsts::new(&p, 1e-5);
    let mut rng = Rng::new(3);
    let mut b = Batch::default();
    for k in 0..LANES {
        let (r1, r2) = (0.9 + 0.2 * rng.uniform(), 0.9 + 0.2 * rng.uniform());
        let g = 0.3 * rng.uniform() - 0.01;
        let n = nalgebra::Vector3::new(rng.uniform() - 0.5, rng.uniform() - 0.5, rng.uniform() - 0.5).normalize();
        let d = n * (r1 + r2 + g);
        for c in 0..3 {
            b.d[c][k] = d[c];
            b.dv[c][k] = rng.uniform() - 0.5;
            b.w1[c][k] = rng.uniform() - 0.5;
            b.w2[c][k] = rng.uniform() - 0.5;
            b.n_prev[c][k] = n[c];
            b.fs[c][k] = 0.0;
        }
        b.dist2[k] = d.norm_squared();
        b.r1[k] = r1;
        b.r2[k] = r2;
        let s = PairShape::new(r1, r2);
        (b.a[k], b.inv_a[k], b.ln_a[k], b.two_r_red[k]) = (s.a, s.inv_a, s.ln_a, s.two_r_red);
        b.u[k] = g.max(1e-3);
        b.init[k] = false;
    }
    b.len = LANES;
    let reps = 100_000;
    let mut base = None;
    for &isa in Isa::available() {
        // Best of three: the least disturbed repeat.
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let t = Instant::now();
            for _ in 0..reps {
                batch::run_isa(isa, std::hint::black_box(&mut b), &p, &sc, 0.5);
            }
            best = best.min(t.elapsed().as_secs_f64() * 1e9 / (reps * LANES) as f64);
        }
        let base = *base.get_or_insert(best);
        println!("{isa:?}: {best:.2} ns per pair ({:.2}x the portable path)", base / best);
    }
}
