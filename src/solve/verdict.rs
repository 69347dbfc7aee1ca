//! The verdict of a solve (`docs/results.md`, "Verdicts"): `feasible` when
//! the problem's solution verifies; otherwise the minimum-violation problem
//! of each part that did not verify, `infeasible` when it verifies with a
//! slack beyond its tolerance (the violations are the answer), the problem
//! solved again from it when every slack is within tolerance, and
//! `undecided` when no solve verifies.

use super::attempt::Solved;
use super::modes::ITERATE_VIOLATION_MAX;
use super::{CollocationError, Request, Solve};
use crate::io::problem::{Mode, Problem};
use crate::io::results::{Part, Results, Stage, Status, Stop, Verdict};
use crate::model::dynamics::PhaseKind;
use crate::ocp::{build, sim_to_guess, Formulation, LandingStart, Statics};
use crate::report::{DENSE_TOLERANCE, LOCAL_TOLERANCE, VIOLATION_TOLERANCE};

/// The landing start of a solved landing NLP (its first derotation state
/// as a fixed start), or `Linked` for a merged one.
fn landing_start(s: &Solved) -> Option<LandingStart> {
    let kinds = &s.transcribed.kinds;
    if kinds.first() == Some(&PhaseKind::Derotation) {
        let tr = s.trajectories();
        let x = tr.first().and_then(|t| t.x.first()).cloned().unwrap_or_default();
        Some(LandingStart::Fixed(std::array::from_fn(|i| x.get(i).copied().unwrap_or(0.0))))
    } else if kinds.contains(&PhaseKind::Derotation) {
        Some(LandingStart::Linked)
    } else {
        None
    }
}

/// The part of the answer at index `i` (0: the problem, or a sequential
/// solve's descent; 1: a sequential solve's landing).
fn part(i: usize) -> Part {
    if i == 0 {
        Part::First
    } else {
        Part::Landing
    }
}

impl Solve<'_> {
    /// The verdict on the solved parts of the answer (`solved`, in
    /// order), with the further solves it needs; `skipped` says why a
    /// solve of the problem itself was not run.
    pub(crate) fn decide(
        &mut self,
        solved: Vec<Solved>,
        mode: Mode,
        skipped: Vec<String>,
    ) -> Result<Results, CollocationError> {
        let problem = self.problem;
        let mut original = super::results(problem, &solved);
        if solved.iter().all(|s| !s.elastic() && s.verified) {
            original.verdict = Some(Verdict::Feasible);
            return Ok(original);
        }
        original.feasible = false;
        original.verdict = Some(Verdict::Undecided);
        let why_original: Vec<String> = skipped
            .into_iter()
            .chain(solved.iter().filter(|s| !s.elastic() && !s.verified).map(why))
            .collect();
        let parts = self.minimum_violation_parts(solved, mode)?;
        if let Some(failed) = parts.iter().find(|p| !p.verified) {
            original.notes.push(format!(
                "undecided: the problem did not verify ({}), and neither did its minimum-violation form ({}); {}",
                why_original.join("; "),
                why(failed),
                self.what_to_try(failed)
            ));
            return Ok(original);
        }
        let limits = &problem.file.limits;
        let violated: Vec<_> = parts
            .iter()
            .flat_map(|p| p.transcribed.slack_values(&p.report.x))
            .filter(|&(l, v)| l.violated(v))
            .collect();
        let violations: Vec<_> = violated.iter().map(|&(l, v)| l.violation(v, limits)).collect();
        if violations.is_empty() {
            return self.every_limit_met(parts);
        }
        let mut res = super::results(problem, &parts);
        res.feasible = false;
        res.verdict = Some(Verdict::Infeasible);
        let list: Vec<String> = violated
            .iter()
            .zip(&violations)
            .map(|(&(l, v), x)| {
                let text = crate::report::violation_text(x);
                l.consequence(v).map_or(text.clone(), |c| format!("{text}: {c}"))
            })
            .collect();
        res.notes.push(format!(
            "no feasible landing found; the nearest found violates: {} (a local optimum of the minimum-violation \
             problem, not a proof that no landing exists; the problem itself did not verify: {})",
            list.join("; "),
            why_original.join("; ")
        ));
        res.violations = violations;
        Ok(res)
    }

    /// Each part of the answer as it stands when it verified, else in its
    /// minimum-violation form; a sequential landing after a
    /// minimum-violation descent is solved first from the descent's new
    /// touchdown.
    fn minimum_violation_parts(
        &mut self,
        solved: Vec<Solved>,
        mode: Mode,
    ) -> Result<Vec<Solved>, CollocationError> {
        let problem = self.problem;
        let mut parts: Vec<Solved> = Vec::new();
        let mut moved = false;
        for (i, mut s) in solved.into_iter().enumerate() {
            let mut start = landing_start(&s);
            if mode == Mode::Sequential && i == 1 && moved {
                start = Some(LandingStart::Fixed(parts[0].after_touchdown(problem)));
                s = self.resolve(&s, start, Formulation::Original, Stage::MovedTouchdown)?;
            }
            if !s.elastic() && s.verified {
                parts.push(s);
                continue;
            }
            // A part solved in its minimum-violation form already is its own.
            let el = if s.elastic() {
                s
            } else {
                self.resolve(&s, start, Formulation::Elastic, Stage::MinimumViolation(part(i)))?
            };
            moved = true;
            parts.push(el);
        }
        Ok(parts)
    }

    /// Every limit can be met: the problem itself, started from the
    /// minimum-violation optimum, gives the verdict; else the verified
    /// minimum-violation solution, which meets every limit within the
    /// constraints' tolerance, is a landing this vehicle can fly (the rule
    /// of a feasible verdict), though not the problem's optimum.
    fn every_limit_met(&mut self, parts: Vec<Solved>) -> Result<Results, CollocationError> {
        let problem = self.problem;
        let mut again: Vec<Option<Solved>> = Vec::with_capacity(parts.len());
        for (i, p) in parts.iter().enumerate() {
            again.push(if p.elastic() {
                let stage = Stage::FromMinimumViolation(part(i));
                Some(self.resolve(p, landing_start(p), Formulation::Original, stage)?)
            } else {
                None
            });
        }
        if again.iter().zip(&parts).all(|(a, p)| a.as_ref().unwrap_or(p).verified) {
            let list: Vec<Solved> = again.into_iter().zip(parts).map(|(a, p)| a.unwrap_or(p)).collect();
            let mut res = super::results(problem, &list);
            res.verdict = Some(Verdict::Feasible);
            res.notes.push("feasible when started from the minimum-violation solution".into());
            return Ok(res);
        }
        let w: Vec<String> = again.iter().flatten().filter(|s| !s.verified).map(why).collect();
        // Its objective is the problem's own cost there.
        let mut cost = 0.0;
        for p in &parts {
            cost += original_objective(problem, p)?;
        }
        let mut res = super::results(problem, &parts);
        res.objective = Some(cost);
        if let Some(s) = res.solver.as_mut() {
            s.objective = cost;
        }
        res.verdict = Some(Verdict::Feasible);
        res.notes.push(format!(
            "feasible: the minimum-violation solution meets every limit and verifies; the problem started \
             from it did not verify ({}), so the objective is this landing's cost, not the problem's optimum",
            w.join("; ")
        ));
        Ok(res)
    }

    /// Solves `from`'s NLP in `formulation` as `stage`: from its last
    /// iterate first, unless that is far from meeting the dynamics (then
    /// from the guess law's flight, which meets them). A minimum-violation
    /// solve that does not converge from one start is tried from the
    /// other: each of the two can run away where the other converges.
    pub(crate) fn resolve(
        &mut self,
        from: &Solved,
        start: Option<LandingStart>,
        formulation: Formulation,
        stage: Stage,
    ) -> Result<Solved, CollocationError> {
        let iterate_first = from.report.constraint_violation <= ITERATE_VIOLATION_MAX;
        let req = |s: &Self, use_iterate| {
            s.start_from(from, start, use_iterate).map(|r| r.formulation(formulation).stage(stage))
        };
        let mut best = self.refined(req(self, iterate_first)?)?;
        if formulation == Formulation::Elastic
            && !best.report.status.is_converged()
            && self.budget.remaining > 0
        {
            let other = self.refined(req(self, !iterate_first)?)?;
            if other.report.status.is_converged()
                || other.report.constraint_violation < best.report.constraint_violation
            {
                best = other;
            }
        }
        Ok(best)
    }

    /// A start for a further solve of `from`'s NLP, on its mesh: its last
    /// iterate, or the guess law's flight.
    pub(crate) fn start_from(
        &self,
        from: &Solved,
        start: Option<LandingStart>,
        use_iterate: bool,
    ) -> Result<Request, CollocationError> {
        let kinds = &from.transcribed.kinds;
        if use_iterate {
            return Ok(Request::new(kinds, from.mesh(), start, from.trajectories()).params(from.params()));
        }
        let phases = match start {
            Some(LandingStart::Fixed(x_d)) => {
                self.law.fly_landing(&self.problem.model, 0.0, &x_d).map_err(CollocationError::Guess)?
            }
            _ => self.law.fly_problem(self.problem).map_err(CollocationError::Guess)?.phases,
        };
        // A landing NLP takes the landing phases of a whole flight.
        let whole = phases.len() == PhaseKind::ALL.len();
        let skip = if kinds[0] == PhaseKind::Derotation && whole { PhaseKind::DESCENT.len() } else { 0 };
        let guesses = phases.iter().skip(skip).take(kinds.len()).map(sim_to_guess).collect();
        let params = Statics { descent: None, design: from.params().design };
        Ok(Request::new(kinds, from.mesh(), start, guesses).params(params))
    }
}

impl Solve<'_> {
    /// What a user can try when `s`, the last solve of an undecided
    /// verdict, did not verify: the setting that stopped it, or the
    /// finding that refinement would have met.
    fn what_to_try(&self, s: &Solved) -> String {
        let tol = |e: f64, t: f64| format!("{:.0} %", 100.0 * (e / t - 1.0));
        let local = s.max_local_error();
        let status = &s.report.status;
        let refine = self.refine.as_ref();
        let worst_mesh = self.history.last().map_or(0, |m| m.intervals.values().sum::<usize>());
        if *status == Status::Stopped(Stop::IterationBudgetExhausted) {
            return format!(
                "try: raise solver.iteration_budget (now {}; every pass and attempt shares it)",
                self.problem.file.solver.iteration_budget
            );
        }
        if *status == Status::Stopped(Stop::MaximumWallTimeExceeded) {
            return "try: raise or remove solver.max_wall_time_s (a wall-clock limit makes the verdict depend on the \
                    machine's load)"
                .into();
        }
        let meets = s.report.status.is_success() && s.report.constraint_violation <= VIOLATION_TOLERANCE;
        let discretisation = local > LOCAL_TOLERANCE || s.dense() > DENSE_TOLERANCE;
        match refine {
            None if meets && discretisation => {
                let (e, t) = if local > LOCAL_TOLERANCE {
                    (local, LOCAL_TOLERANCE)
                } else {
                    (s.dense(), DENSE_TOLERANCE)
                };
                format!(
                    "try: allow refinement (transcription.refine.enabled, or drop --no-refine): the fixed mesh misses \
                     the check by {} of its tolerance",
                    tol(e, t)
                )
            }
            Some(r) if meets && discretisation && worst_mesh * 3 > r.max_intervals * 2 => format!(
                "try: raise transcription.refine.max_intervals (now {}; the last mesh had {worst_mesh})",
                r.max_intervals
            ),
            Some(r) if meets && discretisation => format!(
                "try: raise transcription.refine.max_passes (now {}), or start from a finer mesh \
                 (transcription.refine.start_intervals)",
                r.max_passes
            ),
            _ if meets => {
                "try: narrow limits.alpha_deg or limits.mach_max to the aerodynamic data, or extend the \
                           database: the solution leaves its tables"
                    .into()
            }
            _ => "try: a start from a nearby verified answer (--warm-start, or a sweep's continuation), or \
                  solver.mu_strategy \"adaptive\""
                .into(),
        }
    }
}

/// The problem's own objective (the original formulation's cost) at a
/// solved NLP's trajectory, on its mesh.
pub fn original_objective(problem: &Problem, s: &Solved) -> Result<f64, CollocationError> {
    if !s.elastic() {
        return Ok(s.report.objective / s.transcribed.nlp.objective_scale);
    }
    let kinds = &s.transcribed.kinds;
    let mut t = build(
        problem,
        kinds,
        &s.mesh(),
        landing_start(s),
        &s.trajectories(),
        s.params(),
        Formulation::Original,
    )?;
    let x0 = t.nlp.x0.clone();
    let f = crate::nlp::Nlp::objective(&mut t.nlp, &x0, true)?;
    Ok(f / t.nlp.objective_scale)
}

/// Why a solve did not verify, in a few words.
pub fn why(s: &Solved) -> String {
    let local = s.max_local_error();
    let what = if s.elastic() { "minimum-violation" } else { "problem" };
    let mut reasons = Vec::new();
    if s.report.status == Status::Stopped(Stop::MaximumWallTimeExceeded) {
        reasons.push("stopped by the opt-in wall-clock limit solver.max_wall_time_s".into());
    } else if !s.report.status.is_success() {
        reasons.push(format!("IPOPT {}", s.report.status));
    }
    if s.report.constraint_violation > VIOLATION_TOLERANCE {
        reasons.push(format!("constraint violation {:.1e}", s.report.constraint_violation));
    }
    if local > LOCAL_TOLERANCE {
        reasons.push(format!("local error {local:.1e}"));
    }
    let dense = s.checks.iter().flat_map(|c| c.dense.first()).chain(s.events.first());
    if let Some(f) = dense.max_by(|a, b| a.scaled.total_cmp(&b.scaled)) {
        if f.scaled > DENSE_TOLERANCE {
            reasons.push(format!(
                "{} exceeded by {:.3e} {} between the nodes or at its event ({} interval {}, t = {:.2} s)",
                f.constraint, f.amount, f.unit, f.phase, f.interval, f.time_s
            ));
        }
    }
    if reasons.is_empty() && !s.verified {
        reasons.push("outside the aerodynamic data".into());
    }
    format!(
        "{what} {}: {}",
        s.transcribed.kinds.iter().map(|k| k.name()).collect::<Vec<_>>().join("+"),
        reasons.join(", ")
    )
}
