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
