//! The requirement file (`touchdown.requirement/1`): for each point of a
//! grid of fixed vehicle parameters, the smallest wing area or XLD (or the
//! largest mass) with which the vehicle still lands, the verified
//! trajectory at that value and what limits it there.

use super::results::{Results, Verdict};
use super::FileError;
use crate::model::vehicle::DesignParam;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Schema tag of requirement files.
pub const REQUIREMENT_SCHEMA: &str = "touchdown.requirement/1";

/// A limit (a family of constraints or bounds) active at the requirement,
/// ranked by its multipliers.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Binding {
    /// The constraint family: a path output or a bounded state of a phase
    /// (`flare.nz`, `braking.x`), or an endpoint block.
    pub name: String,
    /// Sum of the magnitudes of its multipliers (IPOPT's, in the NLP's
    /// scaling): the objective's sensitivity to moving the whole family's
    /// bound by one scaled unit.
    pub multiplier: f64,
    /// How many of its rows or bounds are active.
    pub active: usize,
}

/// One point of a requirement curve.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RequirementPoint {
    /// The fixed vehicle parameters of this point (the grid's axes).
    pub at: BTreeMap<String, f64>,
    /// `feasible`: `value` is a verified requirement; `infeasible`: no value
    /// in the range lands (the results at the favourable end say which
    /// limits fail, and by how much); `undecided`: no verified answer.
    pub verdict: Verdict,
    /// The requirement: the parameter's optimal value (with `feasible`).
    pub value: Option<f64>,
    /// The value sits at the end of the range: the true requirement is
    /// there or beyond it, outside what was searched.
    #[serde(default)]
    pub at_range_end: bool,
    /// What limits the vehicle at `value`, strongest first.
    #[serde(default)]
    pub binding: Vec<Binding>,
    /// How the answer was reached, or why there is none.
    #[serde(default)]
    pub notes: Vec<String>,
    /// IPOPT iterations spent on this point (every solve).
    pub iterations: i64,
    /// Wall time of this point, s.
    pub wall_time_s: f64,
    /// The verified trajectory at `value` (the vehicle resolved there);
    /// with `infeasible`, the favourable end's results with its violations.
    pub results: Option<Box<Results>>,
    /// The requirement under dispersions (with `--probability`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robust: Option<RobustPoint>,
    /// What this point was computed from (its problem, the goal, the
    /// robust settings, the program's version): a resumed run keeps a point
    /// only under the same fingerprint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fingerprint: Option<String>,
}

/// How the robust requirement is searched (`--probability`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RobustSettings {
    /// The probability of landing asked for.
    pub probability: f64,
    /// The confidence level of the interval whose lower bound must reach
    /// `probability` (two-sided Clopper–Pearson).
    pub confidence: f64,
    /// Flights per trial value (the same samples at every value).
    pub samples: u64,
    /// The samples' seed.
    pub seed: u64,
    /// The bisection stops when the bracket is narrower than this fraction
    /// of the passing end.
    pub tolerance: f64,
    /// The bracketing ladder's step: each trial value this factor further
    /// toward the favourable end than the last.
    pub ratio: f64,
}

/// One trial value of the robust search: its plan, and its flights.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// The parameter's value.
    pub value: f64,
    /// The verdict of the plan (the problem at `value` solved with the
    /// plan's margins); no flight without a feasible plan.
    pub plan: Verdict,
    /// Flights flown (fewer than asked when the trial stopped early).
    pub samples: u64,
    /// Flights that landed.
    pub landed: u64,
    /// Clopper–Pearson interval of the probability at the run's confidence.
    pub interval: [f64; 2],
    /// The interval's lower bound reached the probability asked for.
    pub passed: bool,
    /// The trial stopped once more flights had failed than the asked
    /// probability allows in the full sample count: it cannot pass.
    pub stopped_early: bool,
    /// Failed flights by limit (a flight may fail several).
    pub failures: BTreeMap<String, u64>,
    /// Each flight's outcome in sample order from index 0: `1` landed,
    /// `0` did not (for the common-random-numbers comparison of trials).
    pub outcomes: String,
    /// What else to know.
    #[serde(default)]
    pub notes: Vec<String>,
    /// Wall time of the trial (plan and flights), s.
    pub wall_time_s: f64,
}

/// The outcome of the robust search at one point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RobustVerdict {
    /// `value` is the robust requirement.
    Reached,
    /// No trial value up to the favourable end of the range reached the
    /// probability: the best trial is reported.
    NotReached,
    /// No nominal requirement to search from (the point's nominal verdict
    /// is not `feasible`).
    #[default]
    NoNominal,
}

impl RobustVerdict {
    /// The word the file uses.
    pub fn as_str(self) -> &'static str {
        match self {
            RobustVerdict::Reached => "reached",
            RobustVerdict::NotReached => "not_reached",
            RobustVerdict::NoNominal => "no_nominal",
        }
    }
}

/// The robust requirement of one point.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RobustPoint {
    /// Reached, not reached, or no nominal to start from.
    pub verdict: RobustVerdict,
    /// The robust requirement (with `reached`).
    pub value: Option<f64>,
    /// Robust minus nominal value, in the parameter's unit (with `reached`).
    pub margin: Option<f64>,
    /// Landed flights at `value` (or at the best trial when not reached).
    pub landed: u64,
    /// Flights at that value.
    pub samples: u64,
    /// `landed / samples`.
    pub estimate: f64,
    /// Its Clopper–Pearson interval at the run's confidence.
    pub interval: [f64; 2],
    /// The value of the best trial when not reached (the largest estimate).
    pub best_value: Option<f64>,
    /// The bracket's failing end: the nearest value to `value` that did
    /// not reach the probability.
    pub below: Option<f64>,
    /// The limits that failed most often there (limit, flights), most first.
    pub failing_below: Vec<(String, u64)>,
    /// The estimates rise monotonically toward the favourable end over
    /// the trials (compared on their common samples); when not, `notes`
    /// names the pair.
    pub monotone: bool,
    /// Every trial, in the order evaluated.
    pub trials: Vec<Trial>,
    /// Flights flown at this point.
    pub flights: u64,
    /// How the search went.
    pub notes: Vec<String>,
    /// Wall time of the robust search, s.
    pub wall_time_s: f64,
}

/// A requirement file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RequirementFile {
    /// `touchdown.requirement/1`.
    pub schema: String,
    /// Name (from the input file).
    pub name: String,
    /// The free parameter.
    pub param: Option<DesignParam>,
    /// Maximised (mass) rather than minimised.
    pub maximize: bool,
    /// The searched range.
    pub range: [f64; 2],
    /// Weight of the parameter term in the objective.
    pub weight: f64,
    /// The robust search's settings (with `--probability`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robust: Option<RobustSettings>,
    /// The shard of the grid's curves this file holds (`K/N`), when split.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<String>,
    /// Every point, in grid order.
    pub points: Vec<RequirementPoint>,
    /// Wall time of the run, s.
    pub wall_time_s: f64,
}

impl RequirementFile {
    /// Reads a requirement file (schema checked, errors with their JSON path).
    pub fn read(path: &Path) -> Result<RequirementFile, FileError> {
        super::read_schema(path, REQUIREMENT_SCHEMA)
    }

    /// Reads a requirement file whose points will be written into another
    /// file (a resume, a merge of shards): each point's `$.problem.aero`
    /// made absolute, so that the writer can make it relative to its own
    /// directory.
    pub fn read_to_rewrite(path: &Path) -> Result<RequirementFile, FileError> {
        let mut f = Self::read(path)?;
        for r in f.points.iter_mut().filter_map(|p| p.results.as_mut()) {
            r.absolute_aero(path);
        }
        Ok(f)
    }

    /// Writes the file atomically, each point's `$.problem.aero` made
    /// relative to the file's directory (no absolute path of this machine
    /// is written).
    pub fn write(&self, path: &Path) -> Result<(), FileError> {
        let mut out = self.clone();
        for r in out.points.iter_mut().filter_map(|p| p.results.as_mut()) {
            r.relative_aero(path)?;
        }
        super::write_json_atomic(path, &out)
    }
}
