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

pub use super::status::{CaseStatus, Failure, IpoptCode, Status, Stop};
use super::FileError;
use crate::model::aero::Edges;
use crate::model::vehicle::{SurfaceNames, Vehicle};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Schema tag of results files.
pub const RESULTS_SCHEMA: &str = "touchdown.results/1";

/// How a results file was produced (`method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Direct collocation with exact derivatives (the tool's method).
    #[default]
    Collocation,
    /// The thesis' single-shooting baseline.
    Shooting,
    /// A flight of the closed-loop guess law.
    Simulation,
}

impl Method {
    /// The name in files and tables.
    pub fn as_str(self) -> &'static str {
        match self {
            Method::Collocation => "collocation",
            Method::Shooting => "shooting",
            Method::Simulation => "simulation",
        }
    }
}

/// What a solve concludes about the vehicle (`verdict`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The problem's solution is verified: the vehicle lands within every
    /// limit, with the margins reported.
    Feasible,
    /// No feasible landing was found, and the verified minimum-violation
    /// solution (a local optimum) violates the limits in `violations`.
    Infeasible,
    /// Neither the problem nor its minimum-violation form verified: no
    /// conclusion (the notes say which solve failed and how).
    #[default]
    Undecided,
}

impl Verdict {
    /// The name in files.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Feasible => "feasible",
            Verdict::Infeasible => "infeasible",
            Verdict::Undecided => "undecided",
        }
    }
}

/// A limit that the nearest landing found violates.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Violation {
    /// The limit, by the name of its margin (`stop_distance_m`, ...).
    pub limit: String,
    /// By how much, in the limit's unit (positive).
    #[serde(with = "super::finite::num")]
    pub amount: f64,
    /// The unit (`m`, `deg`, `m/s`, `deg/s`, or empty).
    pub unit: String,
    /// The limit's value in the problem.
    #[serde(with = "super::finite::num")]
    pub limit_value: f64,
    /// Where the limit would have to be for this landing to meet it.
    #[serde(with = "super::finite::num")]
    pub needed: f64,
}

/// One phase's re-integration check, interval by interval.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntervalChecks {
    /// Scaled local error of each interval (worst state).
    #[serde(with = "super::finite::list")]
    pub local_error: Vec<f64>,
    /// Worst scaled dense violation of each interval (0: every sample meets
    /// every bound).
    #[serde(with = "super::finite::list")]
    pub dense: Vec<f64>,
}

/// One phase's time histories.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PhaseResult {
    /// Phase name: `glide`, `flare`, `derotation`, `braking`.
    pub name: String,
    /// Times, s.
    #[serde(with = "super::finite::list")]
    pub t: Vec<f64>,
    /// State histories by name.
    #[serde(with = "super::finite::series")]
    pub states: BTreeMap<String, Vec<f64>>,
    /// Control histories by name.
    #[serde(with = "super::finite::series")]
    pub controls: BTreeMap<String, Vec<f64>>,
    /// Derived quantities by name.
    #[serde(with = "super::finite::series")]
    pub derived: BTreeMap<String, Vec<f64>>,
}

/// Main-gear touchdown.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TouchdownResult {
    /// Time from the start, s.
    #[serde(with = "super::finite::num")]
    pub time_s: f64,
    /// Downrange of the CG, m.
    #[serde(with = "super::finite::num")]
    pub x_m: f64,
    /// Horizontal speed, m/s.
    #[serde(with = "super::finite::num")]
    pub vx_mps: f64,
    /// Vertical speed before the impact, m/s.
    #[serde(with = "super::finite::num")]
    pub vz_mps: f64,
    /// Pitch, deg.
    #[serde(with = "super::finite::num")]
    pub theta_deg: f64,
    /// Angle of attack, deg.
    #[serde(with = "super::finite::num")]
    pub alpha_deg: f64,
    /// Pitch rate before the impact, deg/s.
    #[serde(with = "super::finite::num")]
    pub q_degps: f64,
    /// Pitch rate after the impact, deg/s.
    #[serde(with = "super::finite::num")]
    pub q_after_impact_degps: f64,
    /// CG vertical speed after the impact, m/s.
    #[serde(with = "super::finite::num")]
    pub vz_after_impact_mps: f64,
}

/// End of the landing roll.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StopResult {
    /// Distance from touchdown to the stop, m.
    #[serde(with = "super::finite::num")]
    pub distance_m: f64,
    /// Time from touchdown to the stop, s.
    #[serde(with = "super::finite::num")]
    pub time_s: f64,
    /// Derotation duration, s.
    #[serde(with = "super::finite::num")]
    pub derotation_time_s: f64,
    /// Distance covered during derotation, m.
    #[serde(with = "super::finite::num")]
    pub derotation_distance_m: f64,
    /// Pitch rate at nose-gear contact, deg/s.
    #[serde(with = "super::finite::num")]
    pub nose_contact_q_degps: f64,
}

/// Solver statistics.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SolverStats {
    /// IPOPT status (snake case).
    pub status: Status,
    /// Iterations (summed over passes).
    pub iterations: i64,
    /// Objective; `null` when the solve ended before it had one (an IPOPT
    /// exception before the first iteration), read back as NaN.
    #[serde(with = "super::finite::num")]
    pub objective: f64,
    /// Worst constraint violation of the NLP (scaled units).
    #[serde(with = "super::finite::num")]
    pub constraint_violation: f64,
    /// Problem set-up (transcription, guess), s.
    #[serde(with = "super::finite::num")]
    pub setup_time_s: f64,
    /// IPOPT wall time, s.
    #[serde(with = "super::finite::num")]
    pub wall_time_s: f64,
    /// Time in our callbacks, s.
    #[serde(with = "super::finite::num")]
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
    #[serde(with = "super::finite::num")]
    pub value: f64,
}

/// Re-simulation check of a solution: the local error that judges the
/// discretisation, the open-loop drift that is reported only, and the
/// constraint violations.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Verification {
    /// Worst local error: each interval re-integrated from its own start
    /// node, compared at its end, divided by the state's scale.
    #[serde(with = "super::finite::num")]
    pub max_local_error: f64,
    /// Where it occurred.
    pub worst_local: WorstEntry,
    /// Tolerance the local error is judged by.
    #[serde(with = "super::finite::num")]
    pub local_tolerance: f64,
    /// Worst constraint violation of the collocation solution, in the
    /// constraints' scales.
    #[serde(with = "super::finite::num")]
    pub max_constraint_violation: f64,
    /// Tolerance the violation is judged by.
    #[serde(with = "super::finite::num")]
    pub violation_tolerance: f64,
    /// Whole-horizon drift per phase: the phase re-integrated open loop
    /// from its first node, worst scaled deviation from the nodes.
    #[serde(with = "super::finite::map")]
    pub drift: BTreeMap<String, f64>,
    /// Worst constraint violation of the open-loop re-simulated
    /// trajectory, in the constraints' scales.
    #[serde(with = "super::finite::num")]
    pub resimulated_violation: f64,
    /// Where it occurred.
    pub worst_resimulated: WorstEntry,
    /// How far the solution reached outside the aerodynamic data: the
    /// largest distance of a table input beyond its grid, as a fraction of
    /// that axis' span (0 inside the data).
    #[serde(default, with = "super::finite::num")]
    pub outside_data: f64,
    /// Where it did (the quantity names the edges passed).
    #[serde(default)]
    pub worst_outside: WorstEntry,
    /// Tolerance `outside_data` is judged by.
    #[serde(default, with = "super::finite::num")]
    pub outside_tolerance: f64,
    /// Worst violation between the nodes: each interval's re-integration
    /// sampled at 8 equal steps and at every integrator step, every path
    /// constraint, state bound and control bound, in its scale.
    #[serde(default, with = "super::finite::num")]
    pub dense_violation: f64,
    /// The worst dense violation of each constraint violated anywhere,
    /// worst first (empty: none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub dense: Vec<Finding>,
    /// Worst violation of the terminal, event and linkage constraints
    /// re-evaluated at the re-integrated ends of the phases, in their scales.
    #[serde(default, with = "super::finite::num")]
    pub event_violation: f64,
    /// Each violated event constraint, worst first (empty: none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub events: Vec<Finding>,
    /// Tolerance the dense and event violations are judged by.
    #[serde(default, with = "super::finite::num")]
    pub dense_tolerance: f64,
    /// Per phase, each interval's re-integration against its end node: the
    /// scaled local error and the worst scaled dense violation, interval by
    /// interval (the re-integration check drawn along the flight).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub intervals: BTreeMap<String, IntervalChecks>,
}

/// A constraint violated on the re-integrated trajectory.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Finding {
    /// The constraint.
    pub constraint: String,
    /// Phase.
    pub phase: String,
    /// Interval.
    pub interval: usize,
    /// Time from the phase's start, s.
    #[serde(with = "super::finite::num")]
    pub time_s: f64,
    /// How far beyond its bound, in `unit`.
    #[serde(with = "super::finite::num")]
    pub amount: f64,
    /// Unit of `amount`.
    pub unit: String,
    /// `amount` in the constraint's scale.
    #[serde(with = "super::finite::num")]
    pub scaled: f64,
}

/// The typical size of a margin (or of a limit's violation) of this name,
/// by its unit, so that margins of different units can be compared: 10 for
/// degrees, deg/s and m/s, 1000 m for the stop distance, 1e5 N for the
/// normal load, 1 for the dimensionless ones (Mach, load factor) and for
/// metres of gear clearance.
pub fn margin_scale(name: &str) -> f64 {
    if name.ends_with("_deg") || name.ends_with("_degps") || name.ends_with("_mps") {
        10.0
    } else if name == "stop_distance_m" {
        1000.0
    } else if name == "normal_load_n" {
        1e5
    } else {
        1.0
    }
}

/// Whether a margin is the limit itself (an active constraint): within the
/// NLP's feasibility tolerance, a millionth of the limit's
/// [`margin_scale`]. Such a margin is stated as "on the limit", not as a
/// number to read; one below minus that is a limit missed.
pub fn on_the_limit(name: &str, margin: f64) -> bool {
    margin.abs() < 1e-6 * margin_scale(name)
}

/// The binding margin: the one smallest relative to its [`margin_scale`],
/// with its value in its own unit. Every table, summary and map uses this
/// rule.
pub fn binding(margins: &BTreeMap<String, f64>) -> Option<(String, f64)> {
    margins
        .iter()
        .min_by(|a, b| (a.1 / margin_scale(a.0)).total_cmp(&(b.1 / margin_scale(b.0))))
        .map(|(k, v)| (k.clone(), *v))
}

/// The unit of a margin, from its name's suffix.
pub fn margin_unit(name: &str) -> &'static str {
    if name.ends_with("_degps") {
        "deg/s"
    } else if name.ends_with("_deg") {
        "deg"
    } else if name.ends_with("_mps") {
        "m/s"
    } else if name.ends_with("_n") {
        "N"
    } else if name.ends_with("_m") {
        "m"
    } else {
        ""
    }
}

/// Where IPOPT's CPU time went, from its own timing statistics
/// (`print_timing_statistics`): the whole algorithm, the search direction
/// (the KKT system: MUMPS' factorisations and solves, and IPOPT's
/// assembly around them) and our function evaluations. The rest is IPOPT's
/// own bookkeeping.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CpuTimes {
    /// `OverallAlgorithm`, CPU s.
    pub total_s: f64,
    /// `ComputeSearchDirection`, CPU s.
    pub search_direction_s: f64,
    /// `Function Evaluations`, CPU s.
    pub evaluations_s: f64,
}

impl CpuTimes {
    /// The sum of two solves' times.
    pub fn plus(self, o: CpuTimes) -> CpuTimes {
        CpuTimes {
            total_s: self.total_s + o.total_s,
            search_direction_s: self.search_direction_s + o.search_direction_s,
            evaluations_s: self.evaluations_s + o.evaluations_s,
        }
    }

    /// What is neither the search direction nor our evaluations.
    pub fn ipopt_s(&self) -> f64 {
        (self.total_s - self.search_direction_s - self.evaluations_s).max(0.0)
    }
}

/// A part of a solve's answer: the problem's one NLP (or a sequential
/// solve's descent), or a sequential solve's landing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Part {
    /// The problem's NLP, or the descent of a sequential solve.
    #[default]
    First,
    /// The landing of a sequential solve.
    Landing,
}

/// Which NLP of a solve a mesh pass belongs to, and why the solve ran it
/// (`docs/results.md`). Written in files as the number of each variant's
/// docs, so that files of every build read alike.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(try_from = "u64", into = "u64")]
pub enum Stage {
    /// 0: the problem's NLP (the descent of a sequential solve, or of a
    /// merged solve's sequential start).
    #[default]
    Problem,
    /// 1: the landing of a sequential solve or of a merged solve's
    /// sequential start, from the descent's touchdown.
    Landing,
    /// 2: the merged NLP, from its sequential start.
    Merged,
    /// 3 (first part) and 4 (landing): the minimum-violation form of a
    /// part that did not verify.
    MinimumViolation(Part),
    /// 6: a sequential landing solved again from the touchdown of its
    /// descent's minimum-violation solution.
    MovedTouchdown,
    /// 7 (first part) and 8 (landing): the problem solved again from its
    /// minimum-violation solution, every limit of which was met.
    FromMinimumViolation(Part),
}

impl Stage {
    /// The number in files.
    pub fn number(self) -> u64 {
        let part = |p: Part| u64::from(p == Part::Landing);
        match self {
            Stage::Problem => 0,
            Stage::Landing => 1,
            Stage::Merged => 2,
            Stage::MinimumViolation(p) => 3 + part(p),
            Stage::MovedTouchdown => 6,
            Stage::FromMinimumViolation(p) => 7 + part(p),
        }
    }

    /// Why the solve ran an NLP of this stage, as a suffix of its name
    /// (empty for the problem's own NLPs).
    pub fn why(self) -> &'static str {
        match self {
            Stage::MinimumViolation(_) => " (minimum violation)",
            Stage::MovedTouchdown => " (from the moved touchdown)",
            Stage::FromMinimumViolation(_) => " (re-solved from the minimum-violation solution)",
            Stage::Problem | Stage::Landing | Stage::Merged => "",
        }
    }
}

impl From<Stage> for u64 {
    fn from(s: Stage) -> u64 {
        s.number()
    }
}

impl TryFrom<u64> for Stage {
    type Error = String;
    fn try_from(n: u64) -> Result<Stage, String> {
        Ok(match n {
            0 => Stage::Problem,
            1 => Stage::Landing,
            2 => Stage::Merged,
            3 => Stage::MinimumViolation(Part::First),
            4 => Stage::MinimumViolation(Part::Landing),
            6 => Stage::MovedTouchdown,
            7 => Stage::FromMinimumViolation(Part::First),
            8 => Stage::FromMinimumViolation(Part::Landing),
            _ => return Err(format!("stage {n} is none of 0 to 4 and 6 to 8")),
        })
    }
}

/// One pass of the mesh refinement.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct MeshPass {
    /// Which NLP of the solve, and why it ran ([`Stage`]).
    pub stage: Stage,
    /// Pass number from 1.
    pub pass: usize,
    /// Intervals per phase.
    pub intervals: BTreeMap<String, usize>,
    /// Worst scaled local error.
    #[serde(with = "super::finite::num")]
    pub max_local_error: f64,
    /// Worst scaled violation between the nodes or at the re-checked events.
    #[serde(default, with = "super::finite::num")]
    pub dense_violation: f64,
    /// IPOPT status.
    pub status: Status,
    /// IPOPT iterations.
    pub iterations: i64,
    /// Iterations whose step needed a Hessian regularisation (inertia
    /// correction).
    #[serde(default)]
    pub regularized_iterations: i64,
    /// Numerical factorisations of the KKT matrix (`touchdown bench` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub factorizations: Option<u64>,
    /// Largest MUMPS factor of the pass, in reals (`touchdown bench` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub factor_reals: Option<u64>,
    /// IPOPT's CPU time split of the pass (`touchdown bench` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpu: Option<CpuTimes>,
    /// Wall time of the pass (set-up, solve, verification), s.
    #[serde(with = "super::finite::num")]
    pub wall_time_s: f64,
    /// Verified feasible after this pass.
    pub feasible: bool,
    /// A pass of the minimum-violation (elastic) problem.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub elastic: bool,
    /// A second solve of the verified pass before it, on its mesh, without
    /// the proximal term (`solver.proximal`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub polish: bool,
    /// Where the pass missed verification worst, e.g. `flare interval 7
    /// (t 3.10 s): pitch between the nodes`: what the next pass refines.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub worst: Option<String>,
}

impl MeshPass {
    /// The part of the flight the pass solved, from its phases: `merged`
    /// (glide to braking), `descent` or `landing`.
    pub fn flight(intervals: &BTreeMap<String, usize>) -> &'static str {
        match (intervals.contains_key("glide"), intervals.contains_key("braking")) {
            (true, true) => "merged",
            (true, false) => "descent",
            _ => "landing",
        }
    }

    /// The pass's NLP in words: its part of the flight and why it ran
    /// (`merged`, `landing (minimum violation)`, ...).
    pub fn name(stage: Stage, intervals: &BTreeMap<String, usize>, elastic: bool) -> String {
        let why = if elastic { Stage::MinimumViolation(Part::First).why() } else { stage.why() };
        format!("{}{why}", MeshPass::flight(intervals))
    }
}

/// A results file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// `touchdown.results/1`.
    pub schema: String,
    /// `collocation`, `simulation` or `shooting`.
    pub method: Method,
    /// Outcome: `simulated`, or the solver status.
    pub status: Status,
    /// Verified feasible: solver success, every constraint within 1e-6 of
    /// its scale and every local re-integration error within 1e-3 of its
    /// state's scale; false for simulations.
    pub feasible: bool,
    /// The verdict (absent for simulations).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub verdict: Option<Verdict>,
    /// With `verdict: "infeasible"`: every limit the nearest landing found
    /// violates, and by how much.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub violations: Vec<Violation>,
    /// Objective in the problem's own terms (absent for simulations).
    pub objective: Option<f64>,
    /// In a sweep: the cases whose verified trajectories this case was
    /// solved again from, in order, after its cold start ended undecided
    /// (the last is this solve's start; every attempt's passes are in
    /// `mesh_history`, oldest first).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub retried_from: Vec<usize>,
    /// Problem name.
    pub name: String,
    /// The problem file, defaults filled in; its `aero` path is relative to
    /// the results file.
    pub problem: serde_json::Value,
    /// The resolved vehicle.
    pub vehicle: Option<Vehicle>,
    /// The surfaces' names on this vehicle, when its database gives them
    /// (absent: the Shuttle's elevon and body flap).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surfaces: Option<SurfaceNames>,
    /// Solver statistics.
    pub solver: Option<SolverStats>,
    /// Static parameters (e.g. `gamma0_deg`, `h_flare_m`).
    #[serde(with = "super::finite::map")]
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
    #[serde(with = "super::finite::map")]
    pub margins: BTreeMap<String, f64>,
    /// Aerodynamic table edges touched by the trajectory.
    pub edges: Edges,
    /// Notes for the reader (e.g. which edge was touched and where).
    pub notes: Vec<String>,
    /// The mesh refinement, pass by pass (one entry without refinement).
    pub mesh_history: Vec<MeshPass>,
    /// Wall time of the whole solve (guess, every pass, verification), s.
    #[serde(with = "super::finite::num")]
    pub total_time_s: f64,
    /// The shooting baseline's stages and guidance profile
    /// (`method: "shooting"` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shooting: Option<ShootingReport>,
    /// A sweep case's fingerprint (its problem, method and program
    /// version): a resumed sweep reuses the file only under the same one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fingerprint: Option<String>,
    /// A sweep case's probability of landing under its problem's
    /// dispersions (a case whose problem has a `dispersions` section).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dispersions: Option<CaseDispersions>,
}

/// A sweep case's landing under dispersions: its plan (the case solved
/// with the plan's margins) flown by its tracker through samples
/// `0..samples` of `seed` (`fly` mode).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CaseDispersions {
    /// The plan's verdict; no flight without a feasible plan.
    pub plan: Verdict,
    /// The samples' seed.
    pub seed: u64,
    /// Flights flown.
    pub samples: u64,
    /// Flights that landed.
    pub landed: u64,
    /// `landed / samples` (null without flights).
    pub estimate: Option<f64>,
    /// Two-sided 95 % Clopper–Pearson interval (null without flights).
    pub interval: Option<[f64; 2]>,
    /// Failed flights by limit (a flight may fail several).
    pub failures: BTreeMap<String, u64>,
    /// What else to know (why there was no flight).
    #[serde(default)]
    pub notes: Vec<String>,
    /// Wall time of the plan and the flights, s.
    pub wall_time_s: f64,
}

impl Results {
    /// Reads a results file: checks the schema and names the file, the JSON
    /// path and the reason of any error.
    pub fn read(path: &Path) -> Result<Results, FileError> {
        let r: Results = super::read_schema(path, RESULTS_SCHEMA)?;
        // Every time history of a phase has a sample per time: a series
        // of another length would be drawn or read against the wrong times.
        for (i, ph) in r.phases.iter().enumerate() {
            for (part, map) in [("states", &ph.states), ("controls", &ph.controls), ("derived", &ph.derived)]
            {
                if let Some((k, v)) = map.iter().find(|(_, v)| v.len() != ph.t.len()) {
                    return Err(FileError::format(
                        path,
                        &format!("$.phases[{i}].{part}.{k}"),
                        format!("{} samples where t has {}", v.len(), ph.t.len()),
                    ));
                }
            }
        }
        Ok(r)
    }

    /// Makes `$.problem.aero` relative to the directory of `path`, where
    /// the file that holds these results is written (and creates it).
    pub fn relative_aero(&mut self, path: &Path) -> Result<(), FileError> {
        if let Some(a) = self.problem.get_mut("aero") {
            if let Some(s) = a.as_str().filter(|s| Path::new(s).is_absolute()) {
                let dir = super::parent_dir(path);
                super::create_dir(dir)?;
                *a = super::relative_to(Path::new(s), dir).display().to_string().into();
            }
        }
        Ok(())
    }

    /// Makes a relative `$.problem.aero` absolute, read as relative to
    /// the directory of `path` (the file these results were read from):
    /// before they are written into another directory.
    pub fn absolute_aero(&mut self, path: &Path) {
        if let Some(a) = self.problem.get_mut("aero") {
            if let Some(s) = a.as_str().filter(|s| !Path::new(s).is_absolute()) {
                let p = super::parent_dir(path).join(s);
                *a = std::fs::canonicalize(&p).unwrap_or(p).display().to_string().into();
            }
        }
    }

    /// Writes the file atomically, with `$.problem.aero` made relative to
    /// the file's directory so that no absolute path of this machine is
    /// written.
    pub fn write(&self, path: &Path) -> Result<(), FileError> {
        let mut out = self.clone();
        out.relative_aero(path)?;
        out.account_for_non_finite();
        // Every number the writer meets is finite or written as null, which
        // the reader takes back as NaN; a file that still does not read
        // back is refused here, naming the place, rather than written and
        // found unreadable later.
        let text = serde_json::to_string(&out).map_err(|e| FileError::format(path, "$", e.to_string()))?;
        super::parse_json::<Results>(&text, path)?;
        super::write_json_atomic(path, &out)
    }

    /// The JSON paths of the numbers that are not finite, and whether the
    /// verdict rests on each (the verification's judged numbers and the
    /// violations' amounts).
    pub fn non_finite(&self) -> Vec<(String, bool)> {
        let mut judged = super::finite::Scan::new();
        let mut info = super::finite::Scan::new();
        if let Some(v) = &self.verification {
            judged.num("$.verification.max_local_error", v.max_local_error);
            judged.num("$.verification.max_constraint_violation", v.max_constraint_violation);
            judged.num("$.verification.dense_violation", v.dense_violation);
            judged.num("$.verification.event_violation", v.event_violation);
            judged.num("$.verification.outside_data", v.outside_data);
            info.map("$.verification.drift", &v.drift);
            info.num("$.verification.resimulated_violation", v.resimulated_violation);
            info.num("$.verification.worst_resimulated.value", v.worst_resimulated.value);
            info.num("$.verification.worst_local.value", v.worst_local.value);
        }
        for (i, x) in self.violations.iter().enumerate() {
            judged.num(&format!("$.violations[{i}].amount"), x.amount);
            judged.num(&format!("$.violations[{i}].needed"), x.needed);
        }
        info.num("$.objective", self.objective.unwrap_or(0.0));
        info.map("$.margins", &self.margins);
        info.map("$.parameters", &self.parameters);
        for (i, ph) in self.phases.iter().enumerate() {
            info.list(&format!("$.phases[{i}].t"), &ph.t);
            info.series(&format!("$.phases[{i}].states"), &ph.states);
            info.series(&format!("$.phases[{i}].controls"), &ph.controls);
            info.series(&format!("$.phases[{i}].derived"), &ph.derived);
        }
        if let Some(t) = &self.touchdown {
            for (k, v) in [
                ("vx_mps", t.vx_mps),
                ("vz_mps", t.vz_mps),
                ("theta_deg", t.theta_deg),
                ("alpha_deg", t.alpha_deg),
                ("q_after_impact_degps", t.q_after_impact_degps),
            ] {
                info.num(&format!("$.touchdown.{k}"), v);
            }
        }
        if let Some(s) = &self.stop {
            info.num("$.stop.distance_m", s.distance_m);
            info.num("$.stop.nose_contact_q_degps", s.nose_contact_q_degps);
        }
        let judged = judged.paths.into_iter().map(|p| (p, true));
        judged.chain(info.paths.into_iter().map(|p| (p, false))).collect()
    }

    /// Says where a number is not finite (it is written as null): a note
    /// for each, and where the verdict rests on one, the verdict becomes
    /// `undecided` with that reason. Calling it again adds nothing.
    pub fn account_for_non_finite(&mut self) {
        for (path, judged) in self.non_finite() {
            let note = if judged {
                format!("{path} is not finite (NaN or infinite), and the verdict rests on it: undecided")
            } else {
                format!("{path} is not finite (NaN or infinite); written as null (the verdict does not rest on it)")
            };
            if judged && self.verdict.is_some() {
                self.verdict = Some(Verdict::Undecided);
                self.feasible = false;
            }
            if !self.notes.contains(&note) {
                self.notes.push(note);
            }
        }
    }
}

/// One stage of the shooting pipeline, as run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct StageReport {
    /// `guidance`, `control` or `landing`.
    pub name: String,
    /// Decision variables by name (SI, rad).
    #[serde(with = "super::finite::map")]
    pub variables: BTreeMap<String, f64>,
    /// Cost of the kept point, in the thesis' terms.
    #[serde(with = "super::finite::num")]
    pub cost: f64,
    /// Worst scaled constraint violation of the kept point.
    #[serde(with = "super::finite::num")]
    pub max_violation: f64,
    /// Constraint values of the kept point by name.
    #[serde(with = "super::finite::map")]
    pub constraints: BTreeMap<String, f64>,
    /// Best penalised fitness of the swarm.
    #[serde(with = "super::finite::num")]
    pub swarm_fitness: f64,
    /// Simulations of the swarm.
    pub swarm_simulations: usize,
    /// Wall time of the swarm, s.
    #[serde(with = "super::finite::num")]
    pub swarm_time_s: f64,
    /// IPOPT status of the refinement.
    pub local_status: Status,
    /// IPOPT iterations.
    pub local_iterations: i64,
    /// Simulations of the refinement (finite differences included).
    pub local_simulations: usize,
    /// Wall time of the refinement, s.
    #[serde(with = "super::finite::num")]
    pub local_time_s: f64,
    /// Which point was kept.
    pub kept: Kept,
}

/// Which point a shooting stage kept.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kept {
    /// The IPOPT refinement's point.
    #[default]
    Ipopt,
    /// The swarm's best, because the refinement ended worse than it started.
    Swarm,
}

/// The guidance profile, for plots of the tracking.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GuidanceHistory {
    /// Times, s.
    #[serde(with = "super::finite::list")]
    pub t: Vec<f64>,
    /// Prescribed angle of attack, deg.
    #[serde(with = "super::finite::list")]
    pub alpha_deg: Vec<f64>,
    /// CG altitude, m.
    #[serde(with = "super::finite::list")]
    pub z_m: Vec<f64>,
    /// Flight-path angle, deg.
    #[serde(with = "super::finite::list")]
    pub gamma_deg: Vec<f64>,
}

/// The shooting part of a results file (`method: "shooting"`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ShootingReport {
    /// The optimizer used.
    pub optimizer: String,
    /// The stages in order.
    pub stages: Vec<StageReport>,
    /// The guidance flight (point mass).
    pub guidance: GuidanceHistory,
    /// The commanded angle of attack `alpha_id(z)` along the controlled
    /// descent (glide then flare samples), deg.
    #[serde(with = "super::finite::list")]
    pub alpha_command_deg: Vec<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_undecided_result_without_an_objective_is_written_and_read_back() {
        // An IPOPT exception before the first iteration leaves no objective.
        let r = Results {
            schema: RESULTS_SCHEMA.into(),
            solver: Some(SolverStats { objective: f64::NAN, ..Default::default() }),
            verdict: Some(Verdict::Undecided),
            ..Default::default()
        };
        let dir = std::env::temp_dir().join(format!("touchdown-null-objective-{}", std::process::id()));
        let path = dir.join("r.json");
        r.write(&path).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert!(text.contains("\"objective\": null"), "{text}");
        let back = Results::read(&path).unwrap();
        assert!(back.solver.unwrap().objective.is_nan());
        assert_eq!(back.verdict, Some(Verdict::Undecided));
        std::fs::remove_dir_all(&dir).unwrap();
        // A finite objective is written as the number it is.
        let stats = SolverStats { objective: 1.25, ..Default::default() };
        assert_eq!(serde_json::to_value(&stats).unwrap()["objective"], 1.25);
    }
}
