//! Comparison files (`touchdown.comparison/1`): one row per case and
//! method, one total per method. "Evaluations" are each method's own unit
//! of work: NLP callbacks for collocation (each evaluates the model at every
//! collocation point), whole-trajectory simulations for shooting.

use super::results::{CaseStatus, Method, Verdict, Violation};
use super::FileError;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Schema tag of comparison files.
pub const COMPARISON_SCHEMA: &str = "touchdown.comparison/1";

/// One method on one case.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Case name.
    pub case: String,
    /// `collocation` or `shooting`.
    pub method: Method,
    /// Solver status (`failed` when the run produced no results).
    pub status: CaseStatus,
    /// Why a run produced no results.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// Verified feasible: solver success and the verification passed.
    pub feasible: bool,
    /// The verdict.
    #[serde(default)]
    pub verdict: Verdict,
    /// With `verdict: "infeasible"`: the violated limits.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub violations: Vec<Violation>,
    /// The verification alone passed (every limit met within 1e-6, local
    /// error within tolerance) and the vehicle stopped, whatever the
    /// solver's status.
    pub limits_met: bool,
    /// Objective in the method's own terms.
    pub objective: Option<f64>,
    /// Touchdown horizontal speed, m/s.
    pub touchdown_vx_mps: Option<f64>,
    /// Touchdown sink rate, m/s.
    pub touchdown_vz_mps: Option<f64>,
    /// Touchdown pitch, deg.
    pub touchdown_theta_deg: Option<f64>,
    /// Stopping distance from touchdown, m.
    pub stop_distance_m: Option<f64>,
    /// Worst scaled constraint violation of the solution (collocation: at
    /// its points; shooting: along its simulated trajectory).
    pub violation: Option<f64>,
    /// The binding limit and its margin (the smallest margin relative to
    /// its typical size, as in sweep summaries).
    pub binding: Option<(String, f64)>,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Evaluations (see the module docs).
    pub evaluations: u64,
    /// IPOPT iterations.
    pub iterations: i64,
}

/// Totals of one method.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Total {
    /// Method.
    pub method: Method,
    /// Cases run.
    pub cases: usize,
    /// Verified feasible.
    pub feasible: usize,
    /// Decided infeasible.
    #[serde(default)]
    pub infeasible: usize,
    /// Limits met.
    pub limits_met: usize,
    /// Summed wall time of the cases, s.
    pub wall_time_s: f64,
    /// Summed evaluations.
    pub evaluations: u64,
    /// Summed IPOPT iterations.
    pub iterations: i64,
}

/// A comparison file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// `touchdown.comparison/1`.
    pub schema: String,
    /// Problem or sweep name.
    pub name: String,
    /// Rows, case by case, collocation first.
    pub rows: Vec<Row>,
    /// Totals per method.
    pub totals: Vec<Total>,
    /// Notes (e.g. the optimizer the baseline had to use).
    pub notes: Vec<String>,
}

impl Comparison {
    /// Reads a comparison file (schema checked, errors with their JSON path).
    pub fn read(path: &Path) -> Result<Comparison, FileError> {
        super::read_schema(path, COMPARISON_SCHEMA)
    }
}
