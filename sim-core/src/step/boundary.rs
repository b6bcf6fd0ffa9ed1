//! Stage `boundary`: the boundary reads this step's forces (wall tractions,
//! or the cell's virial pressure) and sets its drive for the integration
//! ([`crate::boundary::Boundary::control`]).

use super::{StepCtx, World};

pub(super) fn run(w: &mut World, cx: &mut StepCtx) {
    cx.compressed = w.boundary.control(w.params, w.parts, w.cell, w.n_mobile, w.dt, cx.shear, &cx.acc, &cx.ps);
}
