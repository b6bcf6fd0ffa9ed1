//! Stage `pair_forces`: the laws on every listed pair ([`crate::pairs::pair_forces`]);
//! the forces and torques of the bodies start from zero here. With
//! [`StepCtx::virial`] the stress parts of the pairs are summed into [`StepCtx::acc`].

use super::{StepCtx, World};
use crate::pairs;

pub(super) fn run(w: &mut World, cx: &mut StepCtx) {
    cx.ps = pairs::pair_forces(
        w.parts,
        w.cell,
        w.pairs,
        &cx.law,
        cx.cutoff,
        w.dt,
        if cx.virial { Some((&cx.slab, &mut cx.acc)) } else { None },
        w.scratch.pool.as_ref(),
        &mut w.scratch.stage,
        w.n_mobile,
        w.boundary.reads_virial_yy(),
    );
}
