//! The four modes of a problem file as requests of a [`Solve`]: the
//! descent or the landing alone, the sequential solve (the descent, then
//! the landing from its touchdown), and the merged NLP, which starts from
//! the sequential solution on its first mesh and falls back on it.

use super::attempt::Solved;
use super::warm::{descent_params, warm_guesses, warm_mesh};
use super::{CollocationError, Passes, PhaseMeshes, Request, Solve};
use crate::io::problem::Mode;
use crate::io::results::{Part, Results, Stage, Status, Verdict};
use crate::model::dynamics::PhaseKind;
use crate::ocp::{default_mesh, sim_to_guess, uniform_mesh, Formulation, LandingStart, Mesh, Statics};
use crate::transcription::phase::PhaseTrajectory;
use std::time::Instant;

/// Where a solve starts, beyond the problem file.
#[derive(Default)]
pub struct Start<'a> {
    /// A results file whose phases, mesh and parameters start the solve.
    pub warm: Option<&'a Results>,
    /// With refinement on, begin a warm start on the problem's own first
    /// mesh instead of the warm file's.
    pub warm_on_start_mesh: bool,
    /// Meshes of phases, instead of the problem's.
    pub mesh: Option<PhaseMeshes>,
}

/// Largest constraint violation of a failed solve whose last iterate
/// still starts a further solve (beyond it, the guess law's flight does).
pub(crate) const ITERATE_VIOLATION_MAX: f64 = 1e-2;

impl Solve<'_> {
    /// Solves the problem in its mode, with the verdict unless
    /// `no_verdict`, and returns the results file.
    pub fn run(mut self, from: &Start, no_verdict: bool) -> Result<Results, CollocationError> {
        let t_setup = Instant::now();
        let problem = self.problem;
        let mode = problem.file.mode;
        let kinds: &[PhaseKind] = match mode {
            Mode::Descent | Mode::Sequential => &PhaseKind::DESCENT,
            Mode::Landing => &PhaseKind::LANDING,
            Mode::Merged => &PhaseKind::ALL,
        };
        // A merged problem without a warm start is started from the
        // sequential solution (descent, then landing from its touchdown):
        // the joint NLP then begins at a point that already satisfies most
        // of its constraints. That start is solved on the first mesh only,
        // and the merged NLP refines the mesh itself; the sequential
        // solution is refined to its own verdict only when the merged one
        // does not verify, as the answer to fall back on
        // (docs/model.md, "A merged solve").
        let via_sequential = mode == Mode::Merged && from.warm.is_none();
        let first_kinds: &[PhaseKind] = if via_sequential { &PhaseKind::DESCENT } else { kinds };
        let start_fixed = || problem.model.after_impact(&problem.file.landing.touchdown.airborne_state());
        let guesses: Vec<PhaseTrajectory> = match (from.warm, mode) {
            (Some(w), _) => warm_guesses(w, kinds)?,
            (None, Mode::Landing) => {
                let phases = self
                    .law
                    .fly_landing(&problem.model, 0.0, &start_fixed())
                    .map_err(CollocationError::Guess)?;
                phases.iter().map(sim_to_guess).collect()
            }
            (None, _) => {
                let flight = self.law.fly_problem(problem).map_err(CollocationError::Guess)?;
                flight.phases.iter().take(first_kinds.len()).map(sim_to_guess).collect()
            }
        };
        let guess_s = t_setup.elapsed().as_secs_f64();
        let start = match mode {
            Mode::Landing => Some(LandingStart::Fixed(start_fixed())),
            Mode::Merged if !via_sequential => Some(LandingStart::Linked),
            _ => None,
        };
        let passes = if via_sequential { Passes::FirstMesh } else { Passes::Refine };
        let params = Statics { descent: from.warm.and_then(descent_params), design: None };
        let req = Request::new(first_kinds, self.mesh_for(from, first_kinds), start, guesses).params(params);
        let mut first = self.refined(req.passes(passes))?;
        first.setup_s += guess_s;
        let mut solved = vec![first];
        if mode == Mode::Sequential || via_sequential {
            let x_d = solved[0].after_touchdown(problem);
            let guesses: Vec<PhaseTrajectory> = match from.warm.map(|w| warm_guesses(w, &PhaseKind::LANDING))
            {
                Some(Ok(g)) => g,
                _ => self.fly_landing(&x_d)?,
            };
            let start = Some(LandingStart::Fixed(x_d));
            let req =
                Request::new(&PhaseKind::LANDING, self.mesh_for(from, &PhaseKind::LANDING), start, guesses);
            solved.push(self.refined(req.stage(Stage::Landing).passes(passes))?);
        }
        let mut merged_note = None;
        let mut skipped = Vec::new();
        if via_sequential {
            let landing_mesh = self.mesh_for(from, &PhaseKind::LANDING);
            let (answer, note) = self.merged(solved, landing_mesh, &mut skipped)?;
            solved = answer;
            merged_note = note;
        }
        let mut res = if no_verdict {
            let mut res = super::results(problem, &solved);
            res.verdict = Some(if res.feasible { Verdict::Feasible } else { Verdict::Undecided });
            res
        } else {
            self.decide(solved, mode, skipped)?
        };
        res.notes.extend(merged_note);
        super::attach_history(&mut res, std::mem::take(&mut self.history));
        res.total_time_s = t_setup.elapsed().as_secs_f64();
        res.account_for_non_finite();
        Ok(res)
    }

    /// The first mesh of the NLP of `kinds`: the caller's, else with
    /// refinement a warm start's (unless the problem's own first mesh is
    /// asked for) or the refinement's start mesh, else the problem's mesh.
    fn mesh_for(&self, from: &Start, kinds: &[PhaseKind]) -> Mesh {
        if let Some(m) = from.mesh.as_ref().and_then(|m| m.of(kinds)) {
            return m;
        }
        let problem = self.problem;
        match &self.refine {
            Some(r) => from
                .warm
                .filter(|_| !from.warm_on_start_mesh)
                .and_then(|w| warm_mesh(w, kinds, problem.file.transcription.method))
                .unwrap_or_else(|| uniform_mesh(&r.start_intervals, kinds)),
            None => default_mesh(problem, kinds),
        }
    }

    /// The guess law's landing from the post-impact state `x_d`.
    pub(crate) fn fly_landing(&self, x_d: &[f64; 6]) -> Result<Vec<PhaseTrajectory>, CollocationError> {
        let phases = self.law.fly_landing(&self.problem.model, 0.0, x_d).map_err(CollocationError::Guess)?;
        Ok(phases.iter().map(sim_to_guess).collect())
    }

    /// The merged NLP from the sequential start `start` (descent, then
    /// landing, each on its first mesh): the merged solution when it
    /// verifies, the refined sequential solution when only that verifies
    /// (with a note), or the minimum-violation merged NLP when IPOPT
    /// certified the merged NLP locally infeasible and the sequential
    /// solution does not verify either (the reason goes to `skipped`).
    fn merged(
        &mut self,
        mut start: Vec<Solved>,
        landing_mesh: Mesh,
        skipped: &mut Vec<String>,
    ) -> Result<(Vec<Solved>, Option<String>), CollocationError> {
        let refining = self.refine.is_some();
        // From the start on its first mesh, refinement gives up on stalled
        // passes: what follows is the solve as it was without it.
        let first = self.refined(merged_request(&start).passes(Passes::RefineUnlessStalled))?;
        let (merged, sequential_verified) = if first.verified || !refining {
            let verified = start.iter().all(|s| s.verified);
            (first, verified)
        } else {
            // The sequential solution refined to its own verdict, and the
            // merged NLP from it; refinement may give up on stalled passes
            // only while a verified answer exists to fall back on.
            start = self.refine_sequential(start.swap_remove(0), landing_mesh)?;
            let verified = start.iter().all(|s| s.verified);
            if first.report.status == Status::LOCALLY_INFEASIBLE && !verified {
                // IPOPT certified the merged NLP locally infeasible from the
                // first mesh's start: its minimum-violation form answers,
                // from the refined sequential solution, without the same
                // certificate sought again on the refined mesh. It starts on
                // the first mesh, not the refined descent's: its optimum
                // moves far from the sequential solution (docs/model.md,
                // "A merged solve").
                skipped.push(format!(
                    "{}, so it was solved in its minimum-violation form from the refined sequential solution",
                    super::why(&first)
                ));
                (self.merged_minimum_violation(&start, first.mesh())?, false)
            } else {
                let passes = if verified { Passes::RefineUnlessStalled } else { Passes::Refine };
                (self.refined(merged_request(&start).passes(passes))?, verified)
            }
        };
        // The sequential solution satisfies every constraint of the merged
        // problem; when the joint NLP does not verify, it is the answer to
        // "can it land?", reported with a note.
        if merged.verified || !sequential_verified {
            return Ok((vec![merged], None));
        }
        let note = format!(
            "the merged NLP ended with {} without verifying; reported is the sequential solution \
             (descent, then landing from its touchdown), which satisfies every constraint of the merged problem",
            merged.report.status
        );
        Ok((start, Some(note)))
    }

    /// The minimum-violation merged NLP on `mesh`, from the refined
    /// sequential solution `sequential`: its descent, and its landing from
    /// its last iterate, or from the guess law at the descent's touchdown
    /// when that iterate is far from the dynamics.
    fn merged_minimum_violation(
        &mut self,
        sequential: &[Solved],
        mesh: Mesh,
    ) -> Result<Solved, CollocationError> {
        let landing = &sequential[1];
        let use_iterate = landing.report.constraint_violation <= ITERATE_VIOLATION_MAX;
        let start = Some(LandingStart::Fixed(sequential[0].after_touchdown(self.problem)));
        let from = self.start_from(landing, start, use_iterate)?;
        let guesses = sequential[0].trajectories().into_iter().chain(from.guesses).collect();
        let stage = Stage::MinimumViolation(Part::First);
        let req = Request::new(&PhaseKind::ALL, mesh, Some(LandingStart::Linked), guesses)
            .params(sequential[0].params())
            .formulation(Formulation::Elastic)
            .stage(stage);
        let el = self.refined(req)?;
        if el.report.status.is_converged() {
            return Ok(el);
        }
        self.resolve(&el, Some(LandingStart::Linked), Formulation::Elastic, stage)
    }

    /// Refines a sequential solution solved on its first mesh only to its
    /// own verdict: the descent on from that pass (as if it had not
    /// stopped), then the landing from its touchdown.
    fn refine_sequential(
        &mut self,
        first: Solved,
        landing_mesh: Mesh,
    ) -> Result<Vec<Solved>, CollocationError> {
        let req = Request::new(&PhaseKind::DESCENT, first.mesh(), None, first.trajectories())
            .params(first.params());
        let descent = self.refined_from(req, first)?;
        let x_d = descent.after_touchdown(self.problem);
        let guesses = self.fly_landing(&x_d)?;
        let req = Request::new(&PhaseKind::LANDING, landing_mesh, Some(LandingStart::Fixed(x_d)), guesses);
        let landing = self.refined(req.stage(Stage::Landing))?;
        Ok(vec![descent, landing])
    }
}

/// The merged NLP's request from a sequential solution: its trajectories,
/// meshes and descent parameters, phase after phase.
fn merged_request(solved: &[Solved]) -> Request {
    let guesses = solved.iter().flat_map(Solved::trajectories).collect();
    let mesh = solved.iter().flat_map(Solved::mesh).collect();
    Request::new(&PhaseKind::ALL, mesh, Some(LandingStart::Linked), guesses)
        .params(solved[0].params())
        .stage(Stage::Merged)
}
