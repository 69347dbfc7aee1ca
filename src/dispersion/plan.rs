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

/// A problem's landing under its own dispersions, as a sweep case reports
/// it: the plan solved with its margins, then samples `0..N` of the
/// problem's seed flown by its tracker on `jobs` threads (`N` and the seed
/// from its `dispersions` section). What keeps a case from flying (no
/// feasible plan, no tracker) is a note, not an error: the nominal verdict
/// beside it stands.
pub fn assess_case(problem: &Problem, jobs: usize) -> crate::io::results::CaseDispersions {
    use crate::io::dispersions::DEFAULT_SAMPLES;
    use crate::io::results::{CaseDispersions, Verdict};
    let t0 = std::time::Instant::now();
    let spec = problem.file.dispersions.unwrap_or_default();
    let set = spec.resolve();
    let (samples, seed) = (spec.samples.unwrap_or(DEFAULT_SAMPLES), spec.seed.unwrap_or(1));
    let mut out = CaseDispersions { seed, ..Default::default() };
    let done = |mut out: CaseDispersions, note: String| {
        out.notes.push(note);
        out.wall_time_s = t0.elapsed().as_secs_f64();
        out
    };
    let plan = match solve_plan(problem, &set) {
        Ok(p) => p,
        Err(e) => return done(out, format!("the plan could not be solved: {e}")),
    };
    out.plan = plan.verdict.unwrap_or_default();
    if out.plan != Verdict::Feasible {
        let note = format!("the plan with its margins is {}: no flight", out.plan.as_str());
        return done(out, note);
    }
    let a = match super::Assessor::new(problem, &plan, set, seed, super::AssessMode::Fly) {
        Ok(a) => a,
        Err(e) => return done(out, format!("no tracker: {e}")),
    };
    let indices: Vec<u64> = (0..samples).collect();
    let records = super::assess(&a, &indices, jobs, &|| {});
    out.samples = records.len() as u64;
    out.landed = records.iter().filter(|r| r.landed).count() as u64;
    out.failures = super::report::failure_counts(&records);
    let ci = super::stats::clopper_pearson(out.landed, out.samples, 0.95);
    out.estimate = (out.samples > 0).then(|| out.landed as f64 / out.samples as f64);
    out.interval = (out.samples > 0).then_some([ci.low, ci.high]);
    out.wall_time_s = t0.elapsed().as_secs_f64();
    out
}
