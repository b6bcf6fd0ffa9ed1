//! Development probe: runs one small simulation and prints samples as it goes.
//! `cargo run --release -p sim-core --example probe -- iv=0.1 n=300 lx=10 lz=10`
use sim_core::{Params, Phase, Simulation};

fn main() {
    let mut p = Params { n: 300, lx: 10.0, lz: 10.0, iv: Some(0.1), max_strain: 5.0, ..Params::default() };
    let mut v = serde_json::to_value(&p).unwrap();
    for a in std::env::args().skip(1) {
        let (k, val) = a.split_once('=').expect("key=value");
        let parsed: serde_json::Value = serde_json::from_str(val).unwrap_or(serde_json::Value::String(val.into()));
        v[k] = parsed;
    }
    if v.get("phi").map_or(false, |x| !x.is_null())
        && v.get("iv").is_some()
        && std::env::args().all(|a| !a.starts_with("iv="))
    {
        v["iv"] = serde_json::Value::Null;
    }
    p = serde_json::from_value(v).unwrap();
    let t0 = std::time::Instant::now();
    let mut sim = Simulation::new(p).unwrap();
    println!("dt = {:.3e}, bodies = {}", sim.dt(), sim.bodies());
    let mut last = 0;
    loop {
        let pr = sim.advance(2000);
        let s = sim.samples();
        if s.len() > last {
            let w = &s[last..];
            let m =
                |f: &dyn Fn(&sim_core::measure::Sample) -> f64| w.iter().map(|x| f(x)).sum::<f64>() / w.len() as f64;
            println!(
                "{:?} strain {:.3} steps {} phi_nom {:.3} | tau {:.3} P {:.3} Pw {:.3} mu {:.3} phi {:.3} gd {:.3} z {:.2} gap {:.2} pairs {}",
                pr.phase, pr.strain, pr.steps, sim.nominal_phi(),
                m(&|x| x.tau_total()), m(&|x| x.p_total()), m(&|x| x.p_wall), m(&|x| x.tau_total()) / m(&|x| x.p_total()),
                m(&|x| x.phi), m(&|x| x.gamma_dot), m(&|x| x.z), m(&|x| x.gap), sim.pair_count()
            );
            last = s.len();
            println!("  dt {:.3e}", sim.dt());
        } else if pr.phase == Phase::Preparing && pr.steps % 4000 == 0 {
            println!("preparing steps {} phi_nom {:.3} p_wall {:?}", pr.steps, sim.nominal_phi(), sim.wall_pressure());
        }
        if pr.phase == Phase::Done {
            break;
        }
    }
    let r = sim.result().unwrap();
    println!("{}", serde_json::to_string_pretty(r).unwrap());
    let el = t0.elapsed().as_secs_f64();
    println!(
        "wall {:.1}s, {:.3e} particle-steps/s, timings {:?}",
        el,
        (sim.bodies() as f64 * r.steps as f64) / el,
        sim.timings()
    );
}
