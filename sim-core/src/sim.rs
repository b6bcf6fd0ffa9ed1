//! The simulation driver: preparation → shear → steady-state averages.
//!
//! Phases (see [`Phase`]): `Preparing` compresses the dilute random packing
//! to the target solid fraction (§II D), without friction so that targets above
//! frictional random loose packing can be reached; `Transient` shears until the means of
//! μ and φ over successive windows agree (docs/model.md §8.1); `Averaging` accumulates
//! until the relative standard errors of μ and φ are below the target, or the
//! strain budget is spent.
//!
//! The boundary (plates or Lees–Edwards, [`crate::boundary`]) decides what
//! `Preparing` compresses (the plate gap or the whole periodic cell) and where
//! the stress is measured (bulk slab or whole cell, [`crate::measure`]).

use crate::boundary::Boundary;
use crate::finder::Neighbours;
use crate::laws::LawParams;
use crate::measure::Sample;
use crate::neighbours::Skin;
use crate::outcome::{names, FinderCounters, Outcome, RunResult};
use crate::pairs::{self, PairStage, PairStore};
use crate::profiles::{ProfileAcc, Series};
use crate::state::{Cell, Particles};
use crate::stats;
use crate::step::{self, StepCtx, StepScratch, Timers, World};
use crate::timestep;
use crate::{DtRule, Params, Phase, Progress, SimError, MODEL_VERSION};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

mod observables;
mod warm_start;
use observables::mu_phi;
pub use observables::observables;
pub use warm_start::WarmStartError;

pub use crate::step::{SORT_CELL, SORT_EVERY_BUILDS};

/// Preparation (compression) that takes longer than this (units 1/γ̇; the
/// compression itself needs ln(φ/0.19)/rate ≲ 1.2) has jammed below its target.
pub const PREPARATION_TIME_LIMIT: f64 = 20.0;

/// Wall-clock seconds spent in each named stage of the step.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct StageTimings {
    /// (stage name, seconds), in the order the stages run.
    pub stages: Vec<(String, f64)>,
}

/// Scratch that is not part of the physical state (not checkpointed).
#[derive(Default)]
struct Scratch {
    /// The stages' scratch and tuning (threads, instruction set).
    step: StepScratch,
    timers: Timers,
    /// Per-body sums of the stiffness time-step rule.
    dt_sums: timestep::Sums,
}

impl Clone for Scratch {
    fn clone(&self) -> Self {
        let step = StepScratch { stage: PairStage::new(self.step.stage.isa), ..StepScratch::default() };
        Scratch { timers: self.timers.clone(), step, ..Scratch::default() }
    }
}

impl std::fmt::Debug for Scratch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Scratch").field("timers", &self.timers).finish()
    }
}

/// One simulation: all state, plain data. Advance it with [`Simulation::advance`].
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Simulation {
    params: Params,
    parts: Particles,
    cell: Cell,
    n_mobile: usize,
    pairs: PairStore,
    skin: Skin,
    /// The neighbour finder (`neighbours` parameter); the Delaunay finder's
    /// edges and rebuild policy are state (see [`Simulation::lubrication`]).
    finder: Neighbours,
    boundary: Boundary,
    phase: Phase,
    /// Time since the start of shear (= strain, γ̇ = 1).
    strain: f64,
    /// Time since construction (1/γ̇).
    time: f64,
    steps: u64,
    /// The step, constant (`dt_rule = "fixed"`) or updated every
    /// [`timestep::UPDATE_EVERY`] steps from the pairs (docs/model.md §6).
    dt: f64,
    /// Cap of the stiffness rule (the one-contact bound of the smallest sphere).
    dt_cap: f64,
    /// The next sample is taken at the first step that starts at a strain
    /// ≥ `next_sample` × `sample_strain`.
    next_sample: u64,
    /// Samples since shear started.
    samples: Vec<Sample>,
    /// Index in `samples` where averaging started.
    average_from: Option<usize>,
    transient_strain: Option<f64>,
    rel_err: (Option<f64>, Option<f64>),
    /// Profiles across the gap over the averaging window.
    profiles: ProfileAcc,
    result: Option<RunResult>,
    #[serde(skip)]
    scratch: Scratch,
}

impl Simulation {
    /// Validates the parameters and builds the initial dilute random packing.
    pub fn new(params: Params) -> Result<Self, SimError> {
        params.validate()?;
        let density = params.stokes; // ρ = St in units a = η = γ̇ = 1
        let (parts, cell, boundary) = Boundary::prepare(&params, density);
        let n_mobile = params.n;
        let law = LawParams::from_params(&params);
        let dt_cap = timestep::cap(&law, &parts, n_mobile);
        // The stiffness rule starts from its cap (no pairs yet) and is updated
        // after the first pair stage.
        let dt = match params.dt_rule() {
            DtRule::Fixed => timestep::fixed(&law, &parts, n_mobile, params.dt_safety),
            DtRule::Stiffness => params.dt_safety * dt_cap,
        };
        let finder = Neighbours::of(params.neighbour_kind());
        let mut sim = Simulation {
            params,
            parts,
            cell,
            n_mobile,
            pairs: PairStore::default(),
            skin: Skin::default(),
            finder,
            boundary,
            phase: Phase::Preparing,
            strain: 0.0,
            time: 0.0,
            steps: 0,
            dt,
            dt_cap,
            next_sample: 0,
            samples: Vec::new(),
            average_from: None,
            transient_strain: None,
            rel_err: (None, None),
            profiles: ProfileAcc::default(),
            result: None,
            scratch: Scratch::default(),
        };
        sim.make_pool();
        Ok(sim)
    }

    fn make_pool(&mut self) {
        if self.params.threads > 1 && self.scratch.step.pool.is_none() {
            self.scratch.step.pool = rayon::ThreadPoolBuilder::new().num_threads(self.params.threads).build().ok();
        }
    }

    /// Changes the number of threads of the pair stage. Results do not depend on it.
    pub fn set_threads(&mut self, threads: usize) {
        self.params.threads = threads.max(1);
        self.scratch.step.pool = None;
        self.make_pool();
    }

    /// The parameters this run was built from.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Number of mobile spheres plus plate spheres.
    pub fn bodies(&self) -> usize {
        self.parts.len()
    }

    /// The fluid stage's network, pressures and counters (`pore_pressure = true`).
    pub fn fluid(&self) -> &crate::fluid::FluidState {
        &self.scratch.step.fluid
    }

    /// Number of pairs currently listed.
    pub fn pair_count(&self) -> usize {
        self.pairs.len()
    }

    /// The instruction set of the pair stage: the widest this CPU runs unless
    /// set by [`Simulation::set_isa`]. A tuning value, not a parameter: the
    /// results do not depend on it, it is not checkpointed, and a clone keeps it.
    pub fn isa(&self) -> crate::Isa {
        self.scratch.step.stage.isa
    }

    /// Runs the pair stage with the instruction set `isa` from now on (the
    /// widest one this CPU runs if it lacks `isa`; returns the one in use).
    /// [`crate::Isa::Portable`] is the plain-`f64` reference path.
    pub fn set_isa(&mut self, isa: crate::Isa) -> crate::Isa {
        self.scratch.step.stage.isa = isa.or_widest();
        self.scratch.step.stage.isa
    }

    /// Runs at most `max_steps` time steps (fewer if the run finishes) and returns the progress.
    /// Chunking does not change the result: `advance(a); advance(b)` ≡ `advance(a + b)`.
    pub fn advance(&mut self, max_steps: u64) -> Progress {
        for _ in 0..max_steps {
            if self.phase == Phase::Done {
                break;
            }
            self.step();
        }
        self.progress()
    }

    /// One time step: the stages of [`crate::step::PIPELINE`] in order, then
    /// the clock, the time step, the phase and the stopping rules.
    fn step(&mut self) {
        let mut w = World {
            params: &self.params,
            parts: &mut self.parts,
            cell: &mut self.cell,
            n_mobile: self.n_mobile,
            pairs: &mut self.pairs,
            skin: &mut self.skin,
            finder: &mut self.finder,
            boundary: &mut self.boundary,
            phase: self.phase,
            strain: self.strain,
            next_sample: self.next_sample,
            dt: self.dt,
            samples: &mut self.samples,
            profiles: &mut self.profiles,
            scratch: &mut self.scratch.step,
        };
        let cx = step::run(&mut w, &mut self.scratch.timers);
        self.end_step(cx);
    }

    /// After the stages: the clock, the next sample, the time step, the
    /// start of shear, the instability and stopping tests.
    fn end_step(&mut self, cx: StepCtx) {
        let StepCtx { law, shear, sampling, compressed, ps, .. } = cx;
        self.steps += 1;
        self.time += self.dt;
        if shear {
            self.strain += self.dt;
        }
        if sampling {
            // One sample per multiple of sample_strain crossed (dt ≪ sample_strain).
            while self.next_sample as f64 * self.params.sample_strain <= self.strain {
                self.next_sample += 1;
            }
        }
        if self.params.dt_rule() == DtRule::Stiffness && self.steps % timestep::UPDATE_EVERY == 1 {
            // Just after a pair stage (the first at step 0), so fresh films are initialised.
            self.dt = timestep::stiffness(
                &law,
                &self.parts,
                self.n_mobile,
                &self.pairs,
                self.dt,
                self.dt_cap,
                self.params.dt_safety,
                &mut self.scratch.dt_sums,
            );
        }
        if let Some(b) = self.scratch.step.fluid.dt_bound {
            // The explicit pore-fluid coupling's bound (crate::fluid, "Time step").
            self.dt = self.dt.min(self.params.dt_safety * b);
        }
        if compressed {
            self.boundary.start_shear(&self.params, &mut self.parts, &mut self.cell);
            self.phase = Phase::Transient;
        }
        if let Some(why) = self.instability(ps) {
            self.finish(Outcome::Unstable, why);
            return;
        }
        if sampling {
            self.check_progress();
        }
    }

    /// The neighbour reach (surface gap below which the finder lists every
    /// pair) and the cutoff of the pair stage (gap beyond which a listed pair
    /// is not lubricated), both in a.
    ///
    /// - `cutoff`: reach = `lub_cutoff` + `skin`, cutoff = `lub_cutoff`; on the
    ///   skin criterion ([`Skin::needs_rebuild`]) every pair within the cutoff
    ///   is listed at every step.
    /// - `delaunay`: reach = `sure_gap` + `skin`, cutoff = ∞: every listed pair
    ///   is lubricated at its own gap, so the lubricated pairs are the edges
    ///   of the last triangulation ∪ the pairs with a gap below the reach at the
    ///   last call. The finder is called on the same skin criterion with that
    ///   reach: a pair not listed at a call had a gap ≥ `sure_gap` + skin and,
    ///   by the bound of [`Skin::needs_rebuild`], cannot come below `sure_gap`
    ///   before the next call, so every pair with a gap below `sure_gap` (which
    ///   for equal spheres is always an edge, [`crate::delaunay::finder`]) is
    ///   lubricated at every step. Whether the finder re-triangulates at a call
    ///   is its own policy (its tolerance and `max_calls`).
    pub fn lubrication(&self) -> (f64, f64) {
        step::lubrication(&self.finder, &self.params)
    }

    /// The Delaunay finder (its counters), when `neighbours = "delaunay"`.
    pub fn delaunay(&self) -> Option<&crate::delaunay::DelaunayFinder> {
        self.finder.delaunay()
    }

    fn instability(&self, ps: pairs::PairStats) -> Option<String> {
        if self.phase == Phase::Preparing && self.time > PREPARATION_TIME_LIMIT {
            return Some(format!(
                "jammed during preparation: the packing stalled at nominal φ {:.3} below the target {:.3}",
                self.nominal_phi(),
                self.params.compression_target()
            ));
        }
        if ps.non_finite {
            return Some(format!("non-finite force at step {}", self.steps));
        }
        if ps.min_gap < -0.2 {
            let (i, j) = ps.min_pair;
            let kind = |k: u32| format!("{:?}", self.parts.kind[k as usize]).to_lowercase();
            return Some(format!(
                "runaway overlap {:.3}a between spheres {i} ({}) and {j} ({}) at step {}, {:?} phase, nominal φ {:.3} (stiffness too low for the load?)",
                -ps.min_gap,
                kind(i),
                kind(j),
                self.steps,
                self.phase,
                self.nominal_phi()
            ));
        }
        if self.steps % 64 == 0 {
            let (lo, hi) = (self.cell.y_bottom - 1.0, self.cell.y_top + 1.0);
            if let Some(k) = (0..self.n_mobile).find(|&k| {
                let x = &self.parts.pos[k];
                !(x.y > lo && x.y < hi) || !x.iter().all(|c| c.is_finite())
            }) {
                return Some(format!("particle {k} left the cell through a plate at step {}", self.steps));
            }
            if self.cell.gap() < 4.0 || !self.cell.gap().is_finite() {
                return Some(format!("plate gap collapsed to {:.3}a", self.cell.gap()));
            }
        }
        None
    }

    /// Samples per window of `transient_window` strain.
    fn window(&self) -> usize {
        ((self.params.transient_window / self.params.sample_strain).round() as usize).max(8)
    }

    /// End-of-transient and stopping tests, at every completed window.
    fn check_progress(&mut self) {
        let w = self.window();
        let n = self.samples.len();
        if n % w != 0 {
            if self.strain >= self.params.max_strain {
                self.finish_budget();
            }
            return;
        }
        match self.phase {
            Phase::Transient if n >= 2 * w => {
                let mu: Vec<f64> = self.samples.iter().map(|s| s.tau_total() / s.p_total()).collect();
                let phi: Vec<f64> = self.samples.iter().map(|s| s.phi).collect();
                let tol = self.params.transient_tol;
                let flat = stats::windows_agree(&mu[w..], w, tol) && stats::windows_agree(&phi[w..], w, tol);
                // At imposed pressure the controlled pressure of the last window
                // must be on target: within 5 %, or within twice its standard
                // error. It is the wall traction with plates, the cell's pair
                // pressure P_p with Lees–Edwards (whose samples have no wall).
                // At imposed pressure the controlled pressure of the last
                // window must be on target ([`Boundary::servo_on_target`]).
                let servo_ok = match self.params.iv {
                    Some(iv) => self.boundary.servo_on_target(&self.samples, w, iv),
                    None => true,
                };
                if flat && servo_ok {
                    self.phase = Phase::Averaging;
                    self.average_from = Some(n);
                    self.transient_strain = Some(self.strain);
                }
            }
            Phase::Averaging => {
                let from = self.average_from.unwrap_or(0);
                let window = &self.samples[from..];
                let (mu, phi) = mu_phi(window);
                self.rel_err = (Some(mu.rel_err()), Some(phi.rel_err()));
                let averaged = self.strain - self.transient_strain.unwrap_or(0.0);
                if averaged >= self.params.min_average_strain
                    && mu.rel_err() < self.params.target_rel_err
                    && phi.rel_err() < self.params.target_rel_err
                {
                    self.finish(
                        Outcome::Steady,
                        format!(
                            "relative errors μ {:.3} φ {:.3} after {averaged:.2} strain of averaging",
                            mu.rel_err(),
                            phi.rel_err()
                        ),
                    );
                    return;
                }
            }
            _ => {}
        }
        if self.strain >= self.params.max_strain {
            self.finish_budget();
        }
    }

    fn finish_budget(&mut self) {
        let why = match self.phase {
            Phase::Transient => {
                format!("strain budget {} spent before the end of the transient", self.params.max_strain)
            }
            _ => {
                let (e_mu, e_phi) = self.rel_err;
                format!(
                    "strain budget {} spent with relative errors μ {:.3} φ {:.3} (target {})",
                    self.params.max_strain,
                    e_mu.unwrap_or(f64::NAN),
                    e_phi.unwrap_or(f64::NAN),
                    self.params.target_rel_err
                )
            }
        };
        self.finish(Outcome::NotSteady, why);
    }

    fn finish(&mut self, outcome: Outcome, reason: String) {
        // Averages over the averaging window, or the second half of the run
        // when the transient never ended (flagged by the outcome).
        let from = self.average_from.unwrap_or(self.samples.len() / 2);
        let window = &self.samples[from.min(self.samples.len())..];
        let mut observables = if window.len() >= 8 { observables(window) } else { BTreeMap::new() };
        let bulk = self.boundary.bulk_region(&self.cell, &self.params);
        if let Some(e) = self.profiles.bulk_shear_rate(bulk) {
            observables.insert(names::SHEAR_RATE_RATIO.to_string(), e);
        }
        self.result = Some(RunResult {
            model_version: MODEL_VERSION.into(),
            outcome,
            reason,
            strain: self.strain,
            transient_strain: self.transient_strain,
            steps: self.steps,
            dt: self.dt,
            samples: window.len() as u64,
            observables,
            series: Some(Series::of(
                &self.samples,
                self.params.sample_strain,
                self.strain,
                self.average_from.zip(self.transient_strain),
            )),
            profiles: self.profiles.profiles(bulk),
            finder: self.finder.delaunay().map(|d| FinderCounters {
                calls: d.counters.calls,
                builds: d.counters.builds,
                failures: d.counters.failures,
                not_minimum_image: d.counters.not_minimum_image as u64,
                edges_per_sphere: d.counters.edges_per_sphere,
                largest_edge_gap: d.counters.largest_gap,
                last_error: d.last_error.as_ref().map(|e| e.to_string()),
            }),
        });
        self.phase = Phase::Done;
    }

    /// Where the run is.
    pub fn progress(&self) -> Progress {
        Progress {
            phase: self.phase,
            strain: self.strain,
            max_strain: self.params.max_strain,
            steps: self.steps,
            rel_err_mu: self.rel_err.0,
            rel_err_phi: self.rel_err.1,
        }
    }

    /// The result, once [`Phase::Done`].
    pub fn result(&self) -> Option<&RunResult> {
        self.result.as_ref()
    }

    /// Runs to the end, calling `progress` every `chunk` steps.
    pub fn run(&mut self, chunk: u64, mut progress: impl FnMut(&Progress)) -> RunResult {
        while self.phase != Phase::Done {
            let p = self.advance(chunk);
            progress(&p);
        }
        self.result.clone().expect("a finished run has a result")
    }

    /// The spheres and the pair network with their forces at this instant (for pictures:
    /// `sweep snapshot`, `sweep run --vtk`); the simulation is not advanced.
    pub fn snapshot(&self) -> crate::snapshot::Snapshot {
        let mut law = LawParams::from_params(&self.params);
        if self.phase == Phase::Preparing {
            law.mu_m = 0.0;
        }
        let mut pairs = self.pairs.clone();
        let mut snap = crate::snapshot::take(
            &self.parts,
            &self.cell,
            pairs.records(),
            &law,
            self.dt,
            self.lubrication().1,
            self.strain,
            self.steps,
        );
        let fluid = &self.scratch.step.fluid;
        if let Some(net) = fluid.net.as_ref().filter(|n| fluid.pressure.len() == n.len()) {
            snap.pores.tets = (0..net.len())
                .map(|i| std::array::from_fn(|k| net.vertex(i, k).into()))
                .collect::<Vec<[[f64; 3]; 4]>>();
            snap.pores.pressure = fluid.pressure.clone();
        }
        snap
    }

    /// Full state as bytes (model version, particles, pair histories, servo, statistics).
    pub fn checkpoint(&self) -> Vec<u8> {
        let mut out = MODEL_VERSION.as_bytes().to_vec();
        out.push(0);
        out.extend(postcard::to_stdvec(self).expect("serialising plain data cannot fail"));
        out
    }

    /// Rebuilds a simulation from [`Simulation::checkpoint`]; continuing it is bit-identical
    /// to never having stopped.
    pub fn restore(bytes: &[u8]) -> Result<Self, SimError> {
        let nul = bytes.iter().position(|&b| b == 0).ok_or_else(|| SimError::Checkpoint("no version header".into()))?;
        let found = String::from_utf8_lossy(&bytes[..nul]).to_string();
        if found != MODEL_VERSION {
            return Err(SimError::CheckpointVersion { found, expected: MODEL_VERSION.into() });
        }
        let mut sim: Simulation =
            postcard::from_bytes(&bytes[nul + 1..]).map_err(|e| SimError::Checkpoint(e.to_string()))?;
        sim.make_pool();
        Ok(sim)
    }

    /// The current time step, in units of 1/γ̇ (it changes with the pairs
    /// under `dt_rule = "stiffness"`; [`Simulation::steps`] and
    /// [`Simulation::time`] give its mean).
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Steps run since construction.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Time since construction (1/γ̇; the strain since shear started is [`Progress::strain`]).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Per-stage wall-clock timings since construction (or restore).
    pub fn timings(&self) -> StageTimings {
        StageTimings {
            stages: step::stage_names().zip(self.scratch.timers.seconds).map(|(n, s)| (n.to_string(), s)).collect(),
        }
    }

    /// Instantaneous and filtered wall pressure (units η γ̇); for a Lees–Edwards
    /// cell the virial pressure −σ_yy the preparation reads (0 once shearing).
    pub fn wall_pressure(&self) -> (f64, f64) {
        self.boundary.pressures()
    }

    /// The boundary state (plates or Lees–Edwards).
    pub fn boundary(&self) -> &Boundary {
        &self.boundary
    }

    /// Number of neighbour-list builds so far.
    pub fn neighbour_builds(&self) -> u64 {
        self.skin.builds
    }

    /// The samples recorded since shear started (for diagnostics and plots).
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// Current nominal solid fraction between the plates (for Lees–Edwards the exact V_solid/V).
    pub fn nominal_phi(&self) -> f64 {
        self.boundary.nominal_phi(&self.parts, self.n_mobile, &self.cell, &self.params)
    }

    /// Read access to the particle state (positions, velocities …).
    pub fn particles(&self) -> &Particles {
        &self.parts
    }

    /// Read access to the cell.
    pub fn cell(&self) -> &Cell {
        &self.cell
    }

    /// Mobile sphere count (they are the first `n_mobile` bodies).
    pub fn n_mobile(&self) -> usize {
        self.n_mobile
    }
}
