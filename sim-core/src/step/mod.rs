//! One time step as an ordered list of named stages, each timed: the
//! [`PIPELINE`]. `Simulation::step` lends its state to the stages as a
//! [`World`] (plain data by `&mut`), [`run`] builds the step's context
//! ([`StepCtx`]) and runs the stages of the list in order with a timer each
//! (LAMMPS's `Verlet::run` with `timer->stamp`); the simulation then advances
//! the clock and the phase.
//!
//! 1. `neighbours` — rebuild the pair list when some body moved more than
//!    skin/2 ([`crate::neighbours`], merged into [`crate::pairs::PairStore`]);
//! 2. `pair_forces` — the laws on every listed pair within the cutoff, forces
//!    and torques accumulated in list order, plus the virial sums by stress
//!    part ([`crate::parts`]) on sampling steps ([`crate::pairs::pair_forces`]);
//! 3. `fluid` — with `pore_pressure = true`, the pore pressures and their
//!    forces on the spheres ([`crate::fluid`]);
//! 4. `boundary` — what the boundary reads and decides: wall tractions or the
//!    cell's pressure, servo, compression ([`crate::boundary::Boundary::control`]);
//! 5. `observe` — on sampling steps, complete the sample (stresses, φ, γ̇;
//!    [`crate::boundary::Boundary::sample`], [`crate::measure`]) and the profiles;
//! 6. `integrate` — leapfrog for the mobile spheres (Eq. 1, [`integrate`]) with
//!    the boundary's kinematics ([`crate::boundary::Boundary::drift`]).
//!
//! Forces at step n use positions x(t_n) and velocities v(t_n − dt/2).
//!
//! Adding a stage is one module here with a `run(&mut World, &mut StepCtx)`
//! and one line in [`PIPELINE`]; its timer, its name in
//! [`crate::Simulation::timings`] and its column in `sweep bench` follow. A
//! force stage (as `fluid`) goes after `pair_forces` and before `boundary`:
//! the pair stage has zeroed and filled `parts.force` and `parts.torque`, the
//! boundary reads the plate spheres' forces, and on sampling steps
//! `StepCtx::acc` takes the stage's own stress parts ([`crate::parts::Part`])
//! with [`crate::measure::VirialAcc::add_part`].

mod boundary;
mod fluid;
mod integrate;
mod neighbours;
mod observe;
mod pair_forces;

pub use integrate::integrate;
pub use neighbours::{lubrication, SORT_CELL, SORT_EVERY_BUILDS};

use crate::boundary::Boundary;
use crate::finder::Neighbours;
use crate::laws::LawParams;
use crate::measure::{Sample, Slab, VirialAcc};
use crate::neighbours::Skin;
use crate::pairs::{PairStage, PairStats, PairStore};
use crate::params::Params;
use crate::profiles::ProfileAcc;
use crate::state::{Cell, Particles};
use crate::Phase;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// A named stage of the step: `run` reads and changes the state lent by the
/// simulation ([`World`]) and the step's context.
pub struct Stage {
    /// The stage's name (timings, `sweep bench`).
    pub name: &'static str,
    run: fn(&mut World, &mut StepCtx),
}

/// The stages of one step, in the order they run.
pub const PIPELINE: &[Stage] = &[
    Stage { name: "neighbours", run: neighbours::run },
    Stage { name: "pair_forces", run: pair_forces::run },
    Stage { name: "fluid", run: fluid::run },
    Stage { name: "boundary", run: boundary::run },
    Stage { name: "observe", run: observe::run },
    Stage { name: "integrate", run: integrate::run },
];

/// Number of stages of [`PIPELINE`].
pub const N_STAGES: usize = PIPELINE.len();

/// Names of the stages, in order.
pub fn stage_names() -> impl Iterator<Item = &'static str> {
    PIPELINE.iter().map(|s| s.name)
}

/// Accumulated wall-clock time per stage.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Timers {
    /// Seconds per stage, indexed like [`PIPELINE`].
    pub seconds: [f64; N_STAGES],
}

impl Timers {
    /// Adds the time since `t0` to stage `k` and returns now.
    #[inline]
    pub fn stamp(&mut self, k: usize, t0: Instant) -> Instant {
        let now = Instant::now();
        self.seconds[k] += (now - t0).as_secs_f64();
        now
    }
}

/// The scratch of the stages, reused between steps (not part of the
/// physical state, not checkpointed), and their tuning.
#[derive(Default)]
pub struct StepScratch {
    /// The finder's pairs of the last rebuild.
    pub(crate) keys: Vec<(u32, u32)>,
    /// The pair stage's scratch and instruction set.
    pub(crate) stage: PairStage,
    /// The pair stage's threads (none: serial).
    pub(crate) pool: Option<rayon::ThreadPool>,
    /// Largest radius (the neighbour reach of the skin criterion), computed on first use.
    pub(crate) r_max: Option<f64>,
    /// The fluid stage's network and pressures (`pore_pressure = true`).
    pub(crate) fluid: crate::fluid::FluidState,
}

/// The state of a simulation as the stages see it: lent by
/// `Simulation::step` for one step (plain data by `&mut`).
pub struct World<'a> {
    pub params: &'a Params,
    pub parts: &'a mut Particles,
    pub cell: &'a mut Cell,
    /// The mobile spheres are the bodies `0..n_mobile`.
    pub n_mobile: usize,
    pub pairs: &'a mut PairStore,
    pub skin: &'a mut Skin,
    pub finder: &'a mut Neighbours,
    pub boundary: &'a mut Boundary,
    pub phase: Phase,
    /// Strain since shear started.
    pub strain: f64,
    /// The next sample is due at strain `next_sample` × `sample_strain`.
    pub next_sample: u64,
    /// This step's length (1/γ̇).
    pub dt: f64,
    pub samples: &'a mut Vec<Sample>,
    pub profiles: &'a mut ProfileAcc,
    pub scratch: &'a mut StepScratch,
}

/// What the stages of one step share: decided before the first stage, or
/// written by one stage for the later ones (plain data, not checkpointed).
pub struct StepCtx {
    /// The laws of this step (friction off while preparing).
    pub law: LawParams,
    /// Shearing (not `Preparing`).
    pub shear: bool,
    /// A sample is taken at this step.
    pub sampling: bool,
    /// The pair stage accumulates the virial sums by part (sampling steps, and
    /// every step when the boundary reads the cell's virial).
    pub virial: bool,
    /// Neighbour reach and pair cutoff ([`lubrication`]).
    pub reach: f64,
    pub cutoff: f64,
    /// Largest radius (neighbour reach of the skin criterion).
    pub r_max: f64,
    /// Where the stress is measured ([`Boundary::slab`]).
    pub slab: Slab,
    /// The virial sums of this step by stress part (pair stage; a later force
    /// stage adds its own part).
    pub acc: VirialAcc,
    /// The pair stage's diagnostics.
    pub ps: PairStats,
    /// The boundary stage found the preparation done.
    pub compressed: bool,
    /// The fluid stage's statistics of this step (sampling steps).
    pub fluid: crate::fluid::FluidSample,
}

impl StepCtx {
    fn new(w: &mut World) -> Self {
        let shear = w.phase != Phase::Preparing;
        let mut law = LawParams::from_params(w.params);
        if !shear {
            // Frictionless compression: a frictional packing jams statically
            // near random loose packing (φ ≈ 0.55 for μ_m = 0.4), below many
            // targets that steady shear reaches; friction is switched on with shear.
            law.mu_m = 0.0;
        }
        let sampling = shear && w.strain >= w.next_sample as f64 * w.params.sample_strain;
        let virial = sampling || w.boundary.reads_cell_virial(shear);
        let (reach, cutoff) = lubrication(w.finder, w.params);
        let parts = &*w.parts;
        let r_max = *w.scratch.r_max.get_or_insert_with(|| parts.radius.iter().cloned().fold(0.0, f64::max));
        let slab = w.boundary.slab(w.cell, w.params);
        StepCtx {
            law,
            shear,
            sampling,
            virial,
            reach,
            cutoff,
            r_max,
            slab,
            acc: VirialAcc::default(),
            ps: PairStats::default(),
            compressed: false,
            fluid: Default::default(),
        }
    }
}

/// One time step of `w`: the stages of [`PIPELINE`] in order, each timed
/// into `timers`. Returns the step's context (what the stages found).
pub fn run(w: &mut World, timers: &mut Timers) -> StepCtx {
    let mut cx = StepCtx::new(w);
    let mut t = Instant::now();
    for (k, stage) in PIPELINE.iter().enumerate() {
        (stage.run)(w, &mut cx);
        t = timers.stamp(k, t);
    }
    cx
}
