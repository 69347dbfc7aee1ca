//! The results file (`touchdown.results/1`), one per solve or simulation.
//!
//! Units are in the field names. Per phase: `t` (s from the start of the
//! trajectory), `states`, `controls` and `derived`, each a map from a
//! named quantity to its samples at the times `t`:
//! - states: `x_m`, `z_m`, `vx_mps`, `vz_mps`, `theta_deg`, `q_degps`,
//!   `bodyflap_deg`, `elevon_deg` (ground phases carry their subset);
//! - controls: `bodyflap_rate_degps`, `elevon_rate_degps`;
//! - derived: `alpha_deg`, `gamma_deg`, `mach`, `qbar_pa`, `nz`, `nz_body`,
//!   `lift_over_drag`, `lift_over_weight`, `gear_height_m`,
//!   `normal_load_n`.
//!
//! `touchdown` is the state at main-gear contact before the impact map
//! (with the post-impact pitch rate and sink rate beside it); `stop` the
//! end of the braking roll, distances from the touchdown point.

use crate::model::aero::Edges;
use crate::model::vehicle::Vehicle;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Schema tag of results files.
pub const RESULTS_SCHEMA: &str = "touchdown.results/1";

/// One phase's time histories.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PhaseResult {
    /// Phase name: `glide`, `flare`, `derotation`, `braking`.
    pub name: String,
    /// Times, s.
    pub t: Vec<f64>,
    /// State histories by name.
    pub states: BTreeMap<String, Vec<f64>>,
    /// Control histories by name.
    pub controls: BTreeMap<String, Vec<f64>>,
    /// Derived quantities by name.
    pub derived: BTreeMap<String, Vec<f64>>,
}

/// Main-gear touchdown.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TouchdownResult {
    /// Time from the start, s.
    pub time_s: f64,
    /// Downrange of the CG, m.
    pub x_m: f64,
    /// Horizontal speed, m/s.
    pub vx_mps: f64,
    /// Vertical speed before the impact, m/s.
    pub vz_mps: f64,
    /// Pitch, deg.
    pub theta_deg: f64,
    /// Angle of attack, deg.
    pub alpha_deg: f64,
    /// Pitch rate before the impact, deg/s.
    pub q_degps: f64,
    /// Pitch rate after the impact, deg/s.
    pub q_after_impact_degps: f64,
    /// CG vertical speed after the impact, m/s.
    pub vz_after_impact_mps: f64,
}

/// End of the landing roll.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StopResult {
    /// Distance from touchdown to the stop, m.
    pub distance_m: f64,
    /// Time from touchdown to the stop, s.
    pub time_s: f64,
    /// Derotation duration, s.
    pub derotation_time_s: f64,
    /// Distance covered during derotation, m.
    pub derotation_distance_m: f64,
    /// Pitch rate at nose-gear contact, deg/s.
    pub nose_contact_q_degps: f64,
}

/// Solver statistics.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SolverStats {
    /// IPOPT status (snake case).
    pub status: String,
    /// Iterations (summed over passes).
    pub iterations: i64,
    /// Objective.
    pub objective: f64,
    /// Worst constraint violation of the NLP (scaled units).
    pub constraint_violation: f64,
    /// Problem set-up (transcription, guess), s.
    pub setup_time_s: f64,
    /// IPOPT wall time, s.
    pub wall_time_s: f64,
    /// Time in our callbacks, s.
    pub eval_time_s: f64,
    /// Number of variables.
    pub variables: usize,
    /// Number of constraints.
    pub constraints: usize,
    /// Callback evaluations by kind.
    pub evaluations: BTreeMap<String, u64>,
}

/// The worst entry of a verification.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WorstEntry {
    /// Phase.
    pub phase: String,
    /// Interval (or sample) index.
    pub index: usize,
    /// Quantity.
    pub quantity: String,
    /// Value (scaled error or violation).
    pub value: f64,
}

/// Re-simulation check of a solution (SPEC §4).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Verification {
    /// Worst local error: each interval re-integrated from its own start
    /// node, compared at its end, divided by the state's scale.
    pub max_local_error: f64,
    /// Where it occurred.
    pub worst_local: WorstEntry,
    /// Tolerance the local error is judged by.
    pub local_tolerance: f64,
    /// Worst constraint violation of the collocation solution, in the
    /// constraints' scales.
    pub max_constraint_violation: f64,
    /// Tolerance the violation is judged by.
    pub violation_tolerance: f64,
    /// Whole-horizon drift per phase: the phase re-integrated open loop
    /// from its first node, worst scaled deviation from the nodes.
    pub drift: BTreeMap<String, f64>,
    /// Worst constraint violation of the open-loop re-simulated
    /// trajectory, in the constraints' scales.
    pub resimulated_violation: f64,
    /// Where it occurred.
    pub worst_resimulated: WorstEntry,
}

/// One pass of the mesh refinement.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshPass {
    /// Which NLP of the solve (0; 1 for the landing of a sequential solve).
    pub stage: usize,
    /// Pass number from 1.
    pub pass: usize,
    /// Intervals per phase.
    pub intervals: BTreeMap<String, usize>,
    /// Worst scaled local error.
    pub max_local_error: f64,
    /// IPOPT status.
    pub status: String,
    /// IPOPT iterations.
    pub iterations: i64,
    /// Wall time of the pass (set-up, solve, verification), s.
    pub wall_time_s: f64,
    /// Verified feasible after this pass.
    pub feasible: bool,
}

/// A results file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// `touchdown.results/1`.
    pub schema: String,
    /// `collocation`, `simulation` or `shooting`.
    pub method: String,
    /// Outcome: `simulated`, or the solver status.
    pub status: String,
    /// Verified feasible (SPEC §3.4); false for simulations.
    pub feasible: bool,
    /// Objective in the problem's own terms (absent for simulations).
    pub objective: Option<f64>,
    /// Problem name.
    pub name: String,
    /// The problem file, defaults filled in.
    pub problem: serde_json::Value,
    /// The resolved vehicle.
    pub vehicle: Option<Vehicle>,
    /// Solver statistics.
    pub solver: Option<SolverStats>,
    /// Static parameters (e.g. `gamma0_deg`, `h_flare_m`).
    pub parameters: BTreeMap<String, f64>,
    /// Phases in order.
    pub phases: Vec<PhaseResult>,
    /// Touchdown, when the descent was flown.
    pub touchdown: Option<TouchdownResult>,
    /// Stop, when the landing was flown.
    pub stop: Option<StopResult>,
    /// Verification, for solutions.
    pub verification: Option<Verification>,
    /// Signed margins to every limit, in the limit's own units (positive:
    /// inside).
    pub margins: BTreeMap<String, f64>,
    /// Aerodynamic table edges touched by the trajectory.
    pub edges: Edges,
    /// Notes for the reader (e.g. which edge was touched and where).
    pub notes: Vec<String>,
    /// The mesh refinement, pass by pass (one entry without refinement).
    pub mesh_history: Vec<MeshPass>,
    /// Wall time of the whole solve (guess, every pass, verification), s.
    pub total_time_s: f64,
    /// The shooting baseline's stages and guidance profile
    /// (`method: "shooting"` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shooting: Option<crate::shooting::ShootingReport>,
}
