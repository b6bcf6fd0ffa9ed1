//! Stage `fluid`: the pore-pressure coupling ([`crate::fluid`]) of
//! `pore_pressure = true`, from the start of shear. At every triangulation of the Delaunay finder the
//! pore network is rebuilt from it (conductances, force cache, factor); every
//! step the pore volumes' rates follow from x(t_n) and v(t_n − dt/2), one
//! substitution gives the pressures, and their forces are added to the bodies
//! (plate spheres included: the boundary stage reads them). On sampling steps
//! the forces' virial about each pore's centre is the stress's fluid parts.

use super::{StepCtx, World};
use crate::delaunay::Periodic;
use crate::finder::Neighbours;
use crate::fluid::{FluidSample, Network, NetworkConfig, Walls};
use crate::parts::Part;
use crate::state::Kind;

pub(super) fn run(w: &mut World, cx: &mut StepCtx) {
    // The preparation runs without the pore fluid, so that the coupled and the
    // uncoupled run of a point start shear from the same packing.
    if !w.params.pore_pressure() || !cx.shear {
        return;
    }
    // `Params::validate` asks for the Delaunay finder.
    let Neighbours::Delaunay(finder) = &mut *w.finder else { return };
    finder.keep = true;
    let st = &mut w.scratch.fluid;
    let builds = finder.counters.builds;
    if st.net.is_none() || st.builds != builds {
        let t0 = std::time::Instant::now();
        let config = NetworkConfig {
            eta: cx.law.eta,
            permeability_factor: w.params.permeability_factor.unwrap_or(1.0),
            walls: if w.params.iv.is_some() { Walls::Drained } else { Walls::Impervious },
            ..Default::default()
        };
        let (parts, cell) = (&*w.parts, &*w.cell);
        let built = match finder.triangulation() {
            Some(per) => Network::build(per, parts, cell, config).map_err(|e| e.to_string()),
            // After a restore, or before the finder's first build with `keep`.
            None => {
                let checked: Vec<bool> = parts.kind.iter().map(|&k| cell.periodic_y() || k == Kind::Mobile).collect();
                Periodic::build(&parts.pos, &parts.radius, &checked, cell, finder.config.pad)
                    .map_err(|e| e.to_string())
                    .and_then(|per| Network::build(&per, parts, cell, config).map_err(|e| e.to_string()))
            }
        };
        st.builds = builds;
        st.rebuilds += 1;
        // The last step's pressures belong to the old pores: no warm start.
        st.pressure.clear();
        st.build_seconds += t0.elapsed().as_secs_f64();
        match built {
            Ok(mut net) => {
                let lambda = net.damping_rate(w.parts, w.cell, w.n_mobile, crate::fluid::DAMPING_ITERATIONS);
                st.dt_bound = (lambda > 0.0).then(|| 1.0 / lambda);
                st.net = Some(net);
                st.last_error = None;
            }
            Err(e) => {
                st.net = None;
                st.dt_bound = None;
                st.last_error = Some(e);
            }
        }
    }
    let Some(net) = st.net.as_mut() else { return };
    net.rates(w.parts, w.cell, &mut st.rates);
    net.solve(&st.rates, &mut st.pressure);
    for i in 0..net.len() {
        // The pore's centre is needed only for the virial.
        let c = cx.virial.then(|| net.current_centre(i));
        for k in 0..4 {
            let (fp, fd) = net.pore_force(i, k, st.pressure[i]);
            w.parts.force[net.body(i, k)] += fp + fd;
            if let Some(c) = c {
                let x = net.vertex(i, k);
                let weight = cx.slab.fraction(c.y, x.y);
                // The pore is body 1 of the "pair": the force on it is −F.
                cx.acc.add_part(Part::FluidPressure, &-fp, &(x - c), weight);
                cx.acc.add_part(Part::FluidDrag, &-fd, &(x - c), weight);
            }
        }
    }
    if cx.sampling {
        let mobile = &w.parts.radius[..w.n_mobile];
        let radius = mobile.iter().sum::<f64>() / mobile.len().max(1) as f64;
        cx.fluid = FluidSample::of(net, &st.pressure, radius);
    }
}
