//! [`Simulation::warm_start`]: a run that starts from the sheared state of a
//! neighbouring point instead of a dilute random cloud.

use super::{Simulation, Skin};
use crate::laws::LawParams;
use crate::timestep;
use crate::{Control, DtRule, Params, Phase, SimError};

impl Simulation {
    /// Starts a run of `params` from the sheared state of `from` (a finished or
    /// running simulation of a neighbouring point) instead of a dilute random
    /// cloud: the spheres (positions, velocities, spins, radii, masses), the
    /// cell, the boundary state and the pair histories are taken over; the new
    /// point's parameters apply from the first step (friction, stiffness
    /// E/(ηγ̇) — the stored tangential forces are kept and grow with the new
    /// k_s —, lubrication, servo gains, stopping rules); the servo target
    /// becomes P* = 1/I_v of `params` (docs/model.md §7) with its integral
    /// reset; strain, steps, samples, profiles and the result start from zero;
    /// the phase is `Transient` (no preparation), so the servo brings the
    /// packing to its own pressure and the usual end-of-transient test
    /// (docs/model.md §8.1, the servo on target included) decides when averaging
    /// starts. The sampling interval is the one [`Simulation::new`] gives for
    /// `params`; with `dt_rule = "stiffness"` the step is that of the packing
    /// taken over from the first step on (not the dilute cloud's cap).
    ///
    /// The result depends on the bits of `from` and on `params` only (the seed of
    /// `params` is not used: the radii are the predecessor's). Refused with
    /// [`WarmStartError`] when the states are incompatible: a different number
    /// of spheres, polydispersity, density (St), boundary, walls or cell shape (plates:
    /// `lx`, `lz`), a source that has not sheared yet, or an imposed-volume
    /// point on either side (its φ would need an affine rescale of a jammed
    /// packing, which can create overlaps of order the roughness: such points
    /// start cold).
    pub fn warm_start(from: &Simulation, params: Params) -> Result<Simulation, SimError> {
        let refuse = |what: &'static str, from_v: String, to_v: String| {
            Err(SimError::WarmStart(WarmStartError::Incompatible { what, from: from_v, to: to_v }))
        };
        let f = &from.params;
        for (p, side) in [(f, "source"), (&params, "target")] {
            if let Control::ImposedVolume { phi } = p.control() {
                return Err(SimError::WarmStart(WarmStartError::ImposedVolume { side, phi }));
            }
        }
        if from.phase == Phase::Preparing {
            return Err(SimError::WarmStart(WarmStartError::NotSheared));
        }
        if f.n != params.n {
            return refuse("n", f.n.to_string(), params.n.to_string());
        }
        if f.boundary_kind() != params.boundary_kind() {
            return refuse("boundary", format!("{:?}", f.boundary_kind()), format!("{:?}", params.boundary_kind()));
        }
        if f.polydispersity != params.polydispersity {
            return refuse("polydispersity", f.polydispersity.to_string(), params.polydispersity.to_string());
        }
        if f.stokes != params.stokes {
            return refuse("stokes", f.stokes.to_string(), params.stokes.to_string());
        }
        if (f.wall_kind(), f.wall_thickness) != (params.wall_kind(), params.wall_thickness) {
            return refuse(
                "walls, wall_thickness",
                format!("{:?} {:?}", f.wall_kind(), f.wall_thickness),
                format!("{:?} {:?}", params.wall_kind(), params.wall_thickness),
            );
        }
        if from.boundary.has_plates() && (f.lx != params.lx || f.lz != params.lz) {
            return refuse("lx, lz", format!("{} × {}", f.lx, f.lz), format!("{} × {}", params.lx, params.lz));
        }
        // dt, sampling and the scratch exactly as a cold start of these parameters.
        let mut sim = Simulation::new(params)?;
        let Control::ImposedPressure { iv } = sim.params.control() else { unreachable!("checked above") };
        let p_target = 1.0 / iv;
        let mut boundary = from.boundary.clone();
        boundary.warm(p_target);
        sim.parts = from.parts.clone();
        sim.cell = from.cell.clone();
        sim.n_mobile = from.n_mobile;
        sim.pairs = from.pairs.clone();
        // A fresh skin: the list is rebuilt (with this point's reach) at the first step.
        sim.skin = Skin::default();
        sim.boundary = boundary;
        sim.phase = Phase::Transient;
        if sim.params.dt_rule() == DtRule::Stiffness {
            // The step of the packing taken over from its first step on, not the
            // dilute cloud's cap that `new` starts from.
            let law = LawParams::from_params(&sim.params);
            let sc = &mut sim.scratch.dt_sums;
            sim.dt = timestep::stiffness(
                &law,
                &sim.parts,
                sim.n_mobile,
                &sim.pairs,
                from.dt,
                sim.dt_cap,
                sim.params.dt_safety,
                sc,
            );
        }
        Ok(sim)
    }
}

/// Why [`Simulation::warm_start`] refused a source state.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WarmStartError {
    /// A quantity that fixes the packing or the cell differs.
    #[error("warm start needs the same {what}: the source has {from}, this point {to}")]
    Incompatible { what: &'static str, from: String, to: String },
    /// One side is an imposed-volume run.
    #[error(
        "warm start is for imposed-pressure points: the {side} imposes φ = {phi} (imposed-volume points start cold)"
    )]
    ImposedVolume { side: &'static str, phi: f64 },
    /// The source is still in its preparation (no sheared state to take over).
    #[error("warm start needs a sheared source state: the source is still preparing")]
    NotSheared,
}
