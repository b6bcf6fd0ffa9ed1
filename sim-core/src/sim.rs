//! The simulation driver: preparation → shear → steady-state averages.
//! TEMPORARY PLACEHOLDER BODY: the API is final, the physics is being written.

use crate::outcome::{Outcome, RunResult};
use crate::{Params, Phase, Progress, SimError, MODEL_VERSION};
use serde::{Deserialize, Serialize};

/// Wall-clock seconds spent in each named stage of the step.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct StageTimings {
    /// (stage name, seconds), in the order the stages run.
    pub stages: Vec<(String, f64)>,
}

/// One simulation: all state, plain data. Advance it with [`Simulation::advance`].
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Simulation {
    params: Params,
    strain: f64,
    steps: u64,
    dt: f64,
    phase: Phase,
    result: Option<RunResult>,
    #[serde(skip)]
    timings: StageTimings,
}

impl Simulation {
    /// Validates the parameters and builds the initial dilute random packing.
    pub fn new(params: Params) -> Result<Self, SimError> {
        params.validate()?;
        Ok(Simulation { params, strain: 0.0, steps: 0, dt: 1e-3, phase: Phase::Transient, result: None, timings: StageTimings::default() })
    }

    /// The parameters this run was built from.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Runs at most `max_steps` time steps (fewer if the run finishes) and returns the progress.
    /// Chunking does not change the result: `advance(a); advance(b)` ≡ `advance(a + b)`.
    pub fn advance(&mut self, max_steps: u64) -> Progress {
        for _ in 0..max_steps {
            if self.phase == Phase::Done {
                break;
            }
            self.steps += 1;
            self.strain += self.dt;
            if self.strain >= self.params.max_strain {
                self.phase = Phase::Done;
                self.result = Some(RunResult {
                    model_version: MODEL_VERSION.into(),
                    outcome: Outcome::NotSteady,
                    reason: "placeholder".into(),
                    strain: self.strain,
                    transient_strain: None,
                    steps: self.steps,
                    dt: self.dt,
                    samples: 0,
                    observables: Default::default(),
                });
            }
        }
        self.progress()
    }

    /// Where the run is.
    pub fn progress(&self) -> Progress {
        Progress { phase: self.phase, strain: self.strain, max_strain: self.params.max_strain, steps: self.steps, rel_err_mu: None, rel_err_phi: None }
    }

    /// The result, once [`Phase::Done`].
    pub fn result(&self) -> Option<&RunResult> {
        self.result.as_ref()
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
        postcard::from_bytes(&bytes[nul + 1..]).map_err(|e| SimError::Checkpoint(e.to_string()))
    }

    /// Time step, in units of 1/γ̇.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Per-stage wall-clock timings since construction (or restore).
    pub fn timings(&self) -> &StageTimings {
        &self.timings
    }
}
