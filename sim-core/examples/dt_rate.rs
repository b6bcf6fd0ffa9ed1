//! Steps and wall seconds per unit strain of the two time-step rules on the
//! same system, in alternating timed rounds (docs/benchmarks.md, "Time step").
//!
//! `taskset -c 0 cargo run --release -p sim-core --example dt_rate -- n=1000,5000 rounds=3 steps=1000`
//!
//! The system is `sweep bench --boundary lees_edwards`'s (cubic periodic cell,
//! φ = 0.5, μ_m = 0.4, E/(ηγ̇) = 1e6, St = 1e-2) unless overridden by
//! `key=value` arguments (any `Params` key, JSON values; `iv=…` replaces φ).
//! Each system is prepared and sheared `warm` strain (not timed), then the
//! fixed rule (`dt_rule = "fixed"`, `dt_safety = 0.3`) and the stiffness rule
//! (`dt_safety` = its default) run `steps` steps in turn, `rounds` times.
//! Printed per round: ns per particle-step, steps per unit strain, wall
//! seconds per unit strain, the neighbour stage's ns per particle-step, and
//! the ns per particle-step outside the timed stages (the stiffness rule's
//! update of dt every 50 steps is there).

use sim_core::{DtRule, Params, Phase, Simulation};
use std::time::Instant;

fn main() {
    let mut ns = vec![1000usize, 5000];
    let (mut rounds, mut steps, mut warm) = (3u32, 1000u64, 0.5f64);
    let mut over = serde_json::Map::new();
    for a in std::env::args().skip(1) {
        let (k, v) = a.split_once('=').expect("arguments are key=value");
        match k {
            "n" => ns = v.split(',').map(|x| x.parse().expect("n=N[,N…]")).collect(),
            "rounds" => rounds = v.parse().expect("rounds=R"),
            "steps" => steps = v.parse().expect("steps=S"),
            "warm" => warm = v.parse().expect("warm=STRAIN"),
            _ => {
                let val = serde_json::from_str(v).unwrap_or(serde_json::Value::String(v.into()));
                over.insert(k.into(), val);
            }
        }
    }
    println!("N rule round ns/p-step steps/strain s/strain dt_last neighbour_ns untimed_ns");
    for &n in &ns {
        let base = |rule: Option<DtRule>, safety: f64| {
            let mut v = serde_json::to_value(Params {
                n,
                phi: Some(0.5),
                boundary: Some(sim_core::BoundaryKind::LeesEdwards),
                max_strain: 1e5,
                min_average_strain: 1e4,
                dt_rule: rule,
                dt_safety: safety,
                ..Params::default()
            })
            .unwrap();
            for (k, x) in &over {
                v[k] = x.clone();
            }
            if over.contains_key("iv") {
                v["phi"] = serde_json::Value::Null;
            }
            Params::from_json(&v).expect("valid parameters")
        };
        let default_safety = Params::default().dt_safety;
        let mut sims: Vec<(&str, Simulation)> = vec![
            ("fixed0.3", Simulation::new(base(Some(DtRule::Fixed), 0.3)).unwrap()),
            ("stiffness", Simulation::new(base(None, default_safety)).unwrap()),
        ];
        for (_, s) in &mut sims {
            while s.progress().phase == Phase::Preparing {
                s.advance(500);
            }
            while s.progress().strain < warm {
                s.advance(500);
            }
        }
        for r in 0..rounds {
            for (name, s) in &mut sims {
                let g0 = s.progress().strain;
                let st0 = s.timings().stages;
                let t0 = Instant::now();
                s.advance(steps);
                let el = t0.elapsed().as_secs_f64();
                let st1 = s.timings().stages;
                let staged: f64 = st1.iter().zip(&st0).map(|(a, b)| a.1 - b.1).sum();
                let per = |x: f64| x * 1e9 / (n as f64 * steps as f64);
                let dg = s.progress().strain - g0;
                if let Some(res) = s.result() {
                    panic!("N = {n} {name}: the run ended: {}", res.reason);
                }
                println!(
                    "{n} {name} {r} {:.1} {:.0} {:.2} {:.3e} {:.1} {:.1}",
                    per(el),
                    steps as f64 / dg,
                    el / dg,
                    s.dt(),
                    per(st1[0].1 - st0[0].1),
                    per(el - staged)
                );
            }
        }
    }
}
