//! The plan a dispersed vehicle flies: the problem solved with each limit
//! moved inward by the dispersion set's plan margins
//! ([`crate::io::dispersions::PlanMargins`]), then judged by the problem's
//! own limits in every flight.

use crate::io::dispersions::{DispersionSet, PlanMargins};
use crate::io::problem::{InputError, Mode, Problem};
use crate::io::results::Results;
use crate::solve::{solve_problem, CollocationError, SolveOptions};

/// The plan's problem: `problem` with its limits narrowed by the set's
/// margins. A landing problem's touchdown is its given start, not a state
/// the plan chooses, so its touchdown margins are not applied there (they
/// would refuse the given touchdown that sits inside the problem's own
/// box).
pub fn plan_problem(problem: &Problem, set: &DispersionSet) -> Result<Problem, InputError> {
    let mut margins = set.plan_margins;
    if problem.file.mode == Mode::Landing {
        margins =
            PlanMargins { touchdown_vx_mps: 0.0, touchdown_vz_mps: 0.0, touchdown_theta_deg: 0.0, ..margins };
    }
    let mut file = problem.file.clone();
    file.limits = file.limits.with_margins(&margins).map_err(|(at, reason)| InputError {
        file: problem.path.display().to_string(),
        at,
        reason,
    })?;
    file.name = format!("{}_plan", problem.file.name);
    Problem::from_file(file, &problem.path)
}

/// The plan solved (one ordinary solve of [`plan_problem`]).
pub fn solve_plan(problem: &Problem, set: &DispersionSet) -> Result<Results, PlanSolveError> {
    let p = plan_problem(problem, set)?;
    Ok(solve_problem(&p, SolveOptions::default())?)
}

/// Why a plan could not be solved at all (a plan that is solved and not
/// feasible is a results file with its verdict, not an error).
#[derive(Debug, thiserror::Error)]
pub enum PlanSolveError {
    /// The margins leave no problem.
    #[error(transparent)]
    Input(#[from] InputError),
    /// The solve failed outright.
    #[error(transparent)]
    Collocation(#[from] CollocationError),
}
