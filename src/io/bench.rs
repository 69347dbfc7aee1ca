//! The benchmark file (`touchdown bench --out`, `touchdown.bench/1`): one
//! row per problem and mesh, built from a results file's solver record and
//! mesh history, and (`--rates`) how many dispersion samples a core flies
//! or replans per second.

use super::results::{CpuTimes, Results};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Schema tag of benchmark files.
pub const BENCH_SCHEMA: &str = "touchdown.bench/1";

/// A benchmark run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bench {
    /// `touchdown.bench/1`.
    pub schema: String,
    /// The command as typed, with `touchdown` for the program.
    pub command: String,
    /// Cores of the machine.
    pub cores: usize,
    /// One row per problem and mesh.
    pub rows: Vec<BenchRow>,
    /// Dispersion samples per second on one core (`--rates`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rates: Vec<RateRow>,
}

/// Samples `0..samples` of a problem's dispersions (seed 1) assessed one
/// after another on one thread, about the problem's plan.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RateRow {
    /// Problem name.
    pub problem: String,
    /// `fly` (closed loop), `replan` (each world solved from the guess
    /// law) or `replan_warm` (from the plan).
    pub mode: String,
    /// Samples assessed.
    pub samples: u64,
    /// Of them landed.
    pub landed: u64,
    /// The plan (solved with its margins) and its tracker, s: paid once
    /// per assessment.
    pub plan_s: f64,
    /// The samples' wall time, s (the plan's excluded).
    pub wall_s: f64,
    /// Samples per second on the one core.
    pub per_s: f64,
}

/// A problem solved once on a scaled mesh, or refined from its own.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BenchRow {
    /// Problem name.
    pub problem: String,
    /// `x0.5`, `x1`, … or `refined`.
    pub mesh: String,
    /// Intervals per phase (of the last pass when refined).
    pub intervals: String,
    /// NLP variables (of the NLPs that make the answer).
    pub variables: usize,
    /// Set-up (transcription, guess), s.
    pub setup_s: f64,
    /// IPOPT's wall time of the NLPs that make the answer, s.
    pub solve_s: f64,
    /// Everything: every pass and its verification, s.
    pub total_s: f64,
    /// Iterations of all passes.
    pub iterations: i64,
    /// Iterations whose step needed an inertia correction.
    pub regularized_iterations: i64,
    /// Numerical factorisations of the KKT matrix.
    pub factorizations: u64,
    /// Largest MUMPS factor, in reals.
    pub factor_reals: u64,
    /// Share of IPOPT's wall time spent in our callbacks.
    pub callback_share: f64,
    /// IPOPT's CPU time split, all passes.
    #[serde(default)]
    pub cpu: CpuTimes,
    /// Iterations of each mesh pass (`stage.pass`), the warm passes after
    /// the first of a stage included.
    pub passes: Vec<(String, i64)>,
    /// Objective.
    pub objective: Option<f64>,
    /// Verified feasible.
    pub verified: bool,
}

impl BenchRow {
    /// The row of a solved problem.
    pub fn new(name: &str, mesh: &str, intervals: String, res: &Results) -> BenchRow {
        let st = res.solver.clone().unwrap_or_default();
        let h = &res.mesh_history;
        BenchRow {
            problem: name.into(),
            mesh: mesh.into(),
            intervals,
            variables: st.variables,
            setup_s: st.setup_time_s,
            solve_s: st.wall_time_s,
            total_s: res.total_time_s,
            iterations: h.iter().map(|m| m.iterations).sum(),
            regularized_iterations: h.iter().map(|m| m.regularized_iterations).sum(),
            factorizations: h.iter().filter_map(|m| m.factorizations).sum(),
            factor_reals: h.iter().filter_map(|m| m.factor_reals).max().unwrap_or(0),
            callback_share: st.eval_time_s / st.wall_time_s.max(1e-12),
            cpu: h.iter().filter_map(|m| m.cpu).fold(CpuTimes::default(), CpuTimes::plus),
            passes: h.iter().map(|m| (format!("{}.{}", m.stage.number(), m.pass), m.iterations)).collect(),
            objective: res.objective,
            verified: res.feasible,
        }
    }
}

impl Bench {
    /// Reads a benchmark file (schema checked, errors with their JSON path).
    pub fn read(path: &Path) -> Result<Bench, super::FileError> {
        super::read_schema(path, BENCH_SCHEMA)
    }
}
