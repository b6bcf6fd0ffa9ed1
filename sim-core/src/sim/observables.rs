//! The steady-state estimates of a window of samples: μ and φ for the stopping
//! rules, every named observable for the result.

use crate::measure::Sample;
use crate::outcome::{names, Estimate};
use crate::parts::{Family, Part};
use crate::stats;
use std::collections::BTreeMap;

fn series(w: &[Sample], f: impl Fn(&Sample) -> f64) -> Vec<f64> {
    w.iter().map(f).collect()
}

pub(super) fn mu_phi(w: &[Sample]) -> (Estimate, Estimate) {
    let tau = series(w, Sample::tau_total);
    let p = series(w, Sample::p_total);
    (stats::ratio(&tau, &p), stats::estimate(&series(w, |s| s.phi)))
}

/// The steady-state observables of a window of samples (names in [`names`]):
/// μ by stress part and by family from the list of parts ([`Part`], [`Family`]).
pub fn observables(w: &[Sample]) -> BTreeMap<String, Estimate> {
    let by_part: Vec<Vec<f64>> = Part::ALL.iter().map(|p| series(w, |s| s.tau[p.index()])).collect();
    let part = |p: Part| &by_part[p.index()];
    let tau = series(w, Sample::tau_total);
    let p = series(w, Sample::p_total);
    let gd = series(w, |s| s.gamma_dot);
    let mut o = BTreeMap::new();
    let mut put = |k: &str, e: Estimate| {
        o.insert(k.to_string(), e);
    };
    put(names::MU, stats::ratio(&tau, &p));
    // The fluid's observables only for runs with the pore fluid.
    let fluid = w.iter().any(|s| s.fluid != Default::default());
    for f in Family::ALL.into_iter().filter(|&f| fluid || f != Family::Fluid) {
        let parts: Vec<&[f64]> = f.parts().map(|q| part(q).as_slice()).collect();
        put(f.observable(), stats::ratio_of_sums(&parts, &p));
    }
    for q in Part::ALL.into_iter().filter(|q| fluid || q.family() != Family::Fluid) {
        put(q.observable(), stats::ratio(part(q), &p));
    }
    if fluid {
        put(names::P_PORE, stats::estimate(&series(w, |s| s.fluid.mean)));
        put(names::P_PORE_RMS, stats::estimate(&series(w, |s| s.fluid.rms)));
        put(names::FLUID_TREATED_SHARE, stats::estimate(&series(w, |s| s.fluid.treated_share)));
        put(names::P_PORE_GRAD, stats::estimate(&series(w, |s| s.fluid.grad)));
    }
    put(names::PHI, stats::estimate(&series(w, |s| s.phi)));
    put(names::IV, stats::ratio(&gd, &p));
    put(names::ETA_R, stats::ratio(&tau, &gd));
    put(names::P_P, stats::estimate(&p));
    put(names::TAU, stats::estimate(&tau));
    put(names::TAU_YX, stats::estimate(&series(w, |s| s.tau_yx)));
    put(names::GAMMA_DOT, stats::estimate(&gd));
    let kin = series(w, |s| s.tau_kin);
    let frac = stats::ratio(&kin, &tau);
    put(names::INERTIAL_FRAC, Estimate { mean: frac.mean.abs(), sem: frac.sem });
    put(names::P_WALL, stats::estimate(&series(w, |s| s.p_wall)));
    put(names::TAU_WALL, stats::estimate(&series(w, |s| s.tau_wall)));
    let (ln, ls) = (part(Part::LubNormal), part(Part::LubShear));
    let lub: Vec<f64> = ln.iter().zip(ls).map(|(a, b)| a + b).collect();
    put(names::LUB_SHEAR_SHARE, stats::ratio(ls, &lub));
    put(names::Z_CONTACT, stats::estimate(&series(w, |s| s.z)));
    put(names::GAP, stats::estimate(&series(w, |s| s.gap)));
    put(names::Z_LUB, stats::estimate(&series(w, |s| s.z_lub)));
    put(names::LUB_GAP_MAX, stats::estimate(&series(w, |s| s.lub_gap_max)));
    o
}
