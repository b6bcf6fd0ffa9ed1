//! Stage `observe`: on sampling steps, the sample of this step
//! ([`crate::boundary::Boundary::sample`]) and, while averaging, the profiles
//! across the gap ([`crate::profiles::ProfileAcc`]).

use super::{StepCtx, World};
use crate::Phase;

pub(super) fn run(w: &mut World, cx: &mut StepCtx) {
    if !cx.sampling {
        return;
    }
    let mut s = w.boundary.sample(&cx.acc, w.parts, w.cell, &cx.slab, w.n_mobile);
    s.fluid = cx.fluid;
    w.samples.push(s);
    if w.phase == Phase::Averaging {
        let n = w.n_mobile;
        let p = &*w.parts;
        w.profiles.add(
            p.pos[..n].iter().map(|x| x.y),
            p.vel[..n].iter().map(|v| v.x),
            &p.radius[..n],
            w.cell.y_bottom,
            w.cell.gap(),
            w.cell.area(),
            w.boundary.image_velocity(w.cell),
        );
    }
}
