//! Mesh refinement of one NLP: solve, verify, split the intervals that
//! miss the tolerance, and solve again from the last solution, until the
//! NLP verifies or a cap is reached; the polish of a verified pass that
//! carried a proximal term; and the record of every pass in the solve's
//! history.
//!
//! After each pass [`Solve::next_step`] decides, by these rules in order:
//! 1. a pass solved again centred on a verified first minimum-violation
//!    pass that does not verify leaves that first pass the answer;
//! 2. a verified first minimum-violation pass carrying a proximal term is
//!    solved once more on its mesh, centred on its own solution;
//! 3. a verified pass of the problem that carried a proximal term is
//!    polished ([`Solve::polish`]) and ends the refinement;
//! 4. without refinement, or when the pass verified, the pass cap or the
//!    budget is reached, the pass is the answer;
//! 5. a pass that stopped short of IPOPT's tolerance on a mesh that already
//!    meets the refinement tolerance is solved again on it ([`solve_again`]);
//! 6. a pass not worth refining ([`refine_from`]) is the answer;
//! 7. with [`Passes::RefineUnlessStalled`], a stall ([`Progress`]) ends it;
//! 8. the intervals over the tolerance are split ([`split_mesh`]), unless
//!    none is over it or the mesh would exceed its cap.

use super::attempt::Solved;
use super::guard::Budget;
use super::{CollocationError, PassStart, Passes, Request, Solve};
use crate::io::results::{MeshPass, Status, Stop};
use crate::ocp::{Formulation, Mesh};
use crate::transcription::Scheme;
use std::time::Instant;

/// Splits every interval whose local error exceeds `tol` into
/// `ceil(1.5 (e / tol)^(1/q))` equal parts (2 to 20), where `q` is the
/// order of the local error in the interval length (Hermite-Simpson 5,
/// trapezoidal 3): Betts-style, never coarsening. Returns `None` when no
/// interval exceeds the tolerance.
pub fn split_mesh(mesh: &Mesh, errors: &[Vec<f64>], tol: f64, scheme: Scheme) -> Option<Mesh> {
    let q = match scheme {
        Scheme::HermiteSimpson => 5.0,
        Scheme::Trapezoidal => 3.0,
    };
    let mut changed = false;
    let out = mesh
        .iter()
        .zip(errors)
        .map(|(fr, err)| {
            let mut new = Vec::with_capacity(fr.len());
            for (&f, &e) in fr.iter().zip(err) {
                if e > tol {
                    changed = true;
                    let m = (1.5 * (e / tol).powf(1.0 / q)).ceil().clamp(2.0, 20.0) as usize;
                    new.extend(std::iter::repeat_n(f / m as f64, m));
                } else {
                    new.push(f);
                }
            }
            new
        })
        .collect();
    changed.then_some(out)
}

/// Passes in a row that may fail to improve on the best pass's worst
/// interval before refinement with [`Passes::RefineUnlessStalled`] gives
/// up.
pub const STALLED_PASSES: usize = 2;

/// Refinement's record: the best pass's worst interval so far, and how
/// many passes in a row have not improved on it.
#[derive(Debug, Clone, Copy)]
pub struct Progress {
    best: f64,
    worse: usize,
}

impl Default for Progress {
    fn default() -> Self {
        Progress { best: f64::INFINITY, worse: 0 }
    }
}

impl Progress {
    /// Records a pass's worst interval; true once [`STALLED_PASSES`]
    /// passes in a row have not improved on the best.
    pub fn stalled(&mut self, measure: f64) -> bool {
        if measure < self.best {
            (self.best, self.worse) = (measure, 0);
        } else {
            self.worse += 1;
        }
        self.worse >= STALLED_PASSES
    }
}

/// Whether a pass is solved once more on its own mesh, from its point and
/// multipliers: it stopped short of IPOPT's tolerance (acceptable, or
/// stalled) on a mesh where every interval already meets `tol`, so a finer
/// mesh would not help and the point is close.
pub fn solve_again(status: &Status, errors: &[Vec<f64>], tol: f64) -> bool {
    matches!(status, &Status::ACCEPTABLE | Status::Stopped(Stop::Stalled))
        && errors.iter().flatten().all(|&e| e <= tol)
}

/// Largest constraint violation of a stalled minimum-violation pass that is
/// still refined like a converged one.
pub const NEAR_FEASIBLE_STALL: f64 = 1e-2;

/// Whether a pass's solution is worth refining: IPOPT converged (to its
/// tolerance or the acceptable one), or a minimum-violation pass stalled
/// nearly feasible. The elastic NLP always has a feasible point, so its
/// stall is slow progress, not a missing answer; on a coarse mesh that is
/// what discretisation error does. The verdict still rests on the last
/// pass's verification, so this only chooses where to look.
pub fn refine_from(formulation: Formulation, status: &Status, constraint_violation: f64) -> bool {
    status.is_converged()
        || (formulation == Formulation::Elastic
            && *status == Status::Stopped(Stop::Stalled)
            && constraint_violation <= NEAR_FEASIBLE_STALL)
}

/// Iterations the solve without the proximal term may take: near the
/// optimum it takes a handful, and one that needs more is following a
/// flat valley away from the verified point (docs/model.md, "What the
/// other rules of a solve rest on").
pub const POLISH_ITERATIONS: usize = 30;

/// How the coming pass relates to the last one.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Next {
    /// A new mesh (or the first pass).
    NewMesh,
    /// The last pass's mesh again, from its point and multipliers.
    Again,
    /// The mesh of a verified first minimum-violation pass again, centred
    /// on its solution (also a solve of the same mesh).
    Recentre,
}

/// What [`Solve::next_step`] decided after a pass.
enum Step {
    /// The refinement ends with this solution.
    Done(Solved),
    /// The refinement ends with this verified pass polished.
    Polish(Solved),
    /// Another pass from this solution, on `mesh` (or on its own).
    Continue { from: Solved, mesh: Option<Mesh>, next: Next },
}

impl Solve<'_> {
    /// Solves the NLP of `req`, refining its mesh until every interval
    /// meets the tolerance (or a cap is reached), and records every pass
    /// in the solve's history (the rules in the module docs).
    pub fn refined(&mut self, req: Request) -> Result<Solved, CollocationError> {
        self.refine_on(req, None)
    }

    /// Refinement going on from `first`, the NLP of `req` already solved
    /// on `req.mesh` and recorded, as if it had not stopped there.
    pub fn refined_from(&mut self, req: Request, first: Solved) -> Result<Solved, CollocationError> {
        self.refine_on(req, Some(first))
    }

    fn refine_on(&mut self, mut req: Request, mut first: Option<Solved>) -> Result<Solved, CollocationError> {
        let mut pass = 0;
        let mut prev: Option<Solved> = None;
        let mut progress = Progress::default();
        let mut next = Next::NewMesh;
        loop {
            pass += 1;
            let solved = match first.take() {
                Some(done) => done,
                None => self.pass(&req, pass, prev.as_ref(), next)?,
            };
            match self.next_step(&req, solved, &mut prev, pass, next, &mut progress) {
                Step::Done(s) => return Ok(s),
                Step::Polish(s) => return self.polish(&req, s, pass + 1),
                Step::Continue { from, mesh, next: n } => {
                    req.guesses = from.trajectories();
                    req.params = from.params();
                    if let Some(m) = mesh {
                        req.mesh = m;
                    }
                    prev = Some(from);
                    next = n;
                }
            }
        }
    }

    /// Solves and records pass `pass` of `req`, from `prev` when the pass
    /// may carry its multipliers: it converged, or this pass solves its
    /// mesh again (they are the best estimate there).
    fn pass(
        &mut self,
        req: &Request,
        pass: usize,
        prev: Option<&Solved>,
        next: Next,
    ) -> Result<Solved, CollocationError> {
        let t0 = Instant::now();
        let warm = prev.filter(|p| {
            self.problem.file.solver.warm_passes && (next != Next::NewMesh || p.report.status.is_success())
        });
        let intervals = req.intervals();
        let elastic = req.formulation == Formulation::Elastic;
        self.observer.pass_begins(&PassStart { stage: req.stage, pass, intervals: &intervals, elastic });
        let solved = self.attempt(req, warm, pass > 1 || elastic)?;
        self.record(req, pass, &solved, t0, false);
        Ok(solved)
    }

    /// The rule that applies after a pass (the module docs, in order).
    fn next_step(
        &mut self,
        req: &Request,
        solved: Solved,
        prev: &mut Option<Solved>,
        pass: usize,
        next: Next,
        progress: &mut Progress,
    ) -> Step {
        let errors = solved.interval_errors();
        let verified = solved.verified;
        let proximal = solved.transcribed.nlp.proximal.is_some();
        let elastic = req.formulation == Formulation::Elastic;
        // 1. The first pass verified; it stays the answer.
        if next == Next::Recentre && !verified {
            return Step::Done(prev.take().unwrap_or(solved));
        }
        // 2. A verified first minimum-violation pass carries the pull of a
        // proximal term centred on its start (the sequential solution or
        // the guess law's flight, far from the optimum). Solved once more
        // on its mesh, centred on its own solution, the answer carries
        // only the pull of that last short step, as after any refinement
        // pass.
        if elastic && pass == 1 && proximal && self.budget.remaining > 0 && verified {
            return Step::Continue { from: solved, mesh: None, next: Next::Recentre };
        }
        // 3.
        if verified && !elastic && proximal {
            return Step::Polish(solved);
        }
        // 4.
        let Some(r) = self.refine.as_ref().filter(|_| req.passes != Passes::FirstMesh) else {
            return Step::Done(solved);
        };
        if verified || pass >= r.max_passes || self.budget.remaining == 0 {
            return Step::Done(solved);
        }
        // 5.
        if next == Next::NewMesh && solve_again(&solved.report.status, &errors, r.tolerance) {
            return Step::Continue { from: solved, mesh: None, next: Next::Again };
        }
        // 6. A finer mesh cures discretisation error, not a solve that did
        // not converge: that one goes to the verdict as it is.
        if !refine_from(req.formulation, &solved.report.status, solved.report.constraint_violation) {
            return Step::Done(solved);
        }
        // 7. A finer mesh that twice in a row leaves the worst interval no
        // better than the best pass so far is chasing a solution that
        // moves with the mesh. Where a verified answer already exists, more
        // passes of the same only cost time; elsewhere they go on, since
        // such passes can still verify later (docs/model.md, "Scales and
        // the verification rule").
        let worst = errors.iter().flatten().fold(0.0, |a: f64, &e| a.max(e));
        if progress.stalled(worst) && req.passes == Passes::RefineUnlessStalled {
            return Step::Done(solved);
        }
        // 8.
        let scheme = solved.transcribed.nlp.phases[0].spec().method;
        let Some(mesh) = split_mesh(&req.mesh, &errors, r.tolerance, scheme) else {
            // Every interval meets the tolerance: what is left is the NLP's
            // own outcome.
            return Step::Done(solved);
        };
        if mesh.iter().map(Vec::len).sum::<usize>() > r.max_intervals {
            return Step::Done(solved);
        }
        Step::Continue { from: solved, mesh: Some(mesh), next: Next::NewMesh }
    }

    /// Records a solved pass in the history and tells the observer.
    fn record(&mut self, req: &Request, pass: usize, solved: &Solved, t0: Instant, polish: bool) {
        let errors = solved.interval_errors();
        self.history.push(MeshPass {
            stage: req.stage,
            pass,
            intervals: req.intervals(),
            max_local_error: solved.max_local_error(),
            dense_violation: solved.dense(),
            status: solved.report.status.clone(),
            iterations: solved.report.iterations as i64,
            regularized_iterations: solved.report.regularized_iterations as i64,
            factorizations: solved.report.linear.map(|l| l.factorizations),
            factor_reals: solved.report.linear.map(|l| l.factor_reals),
            cpu: solved.report.linear.map(|l| l.cpu),
            wall_time_s: t0.elapsed().as_secs_f64(),
            feasible: solved.verified,
            elastic: solved.elastic(),
            polish,
            worst: solved.worst_place(&errors),
        });
        if let Some(last) = self.history.last() {
            self.observer.pass_ends(last);
        }
    }

    /// A verified pass of the problem itself that carried a proximal term
    /// is solved once more on its mesh without it, from its point and
    /// multipliers: the term pulls the optimum towards the pass's start,
    /// and the answer is the problem's own optimum. When that solve does
    /// not verify within [`POLISH_ITERATIONS`], the verified pass stands.
    fn polish(&mut self, req: &Request, solved: Solved, pass: usize) -> Result<Solved, CollocationError> {
        if self.budget.remaining == 0 {
            return Ok(solved);
        }
        let t0 = Instant::now();
        let intervals = req.intervals();
        self.observer.pass_begins(&PassStart {
            stage: req.stage,
            pass,
            intervals: &intervals,
            elastic: false,
        });
        let cap = self.budget.remaining.min(POLISH_ITERATIONS);
        let outer = std::mem::replace(&mut self.budget, Budget { remaining: cap });
        let again = Request {
            guesses: solved.trajectories(),
            params: solved.params(),
            formulation: Formulation::Original,
            ..req.clone()
        };
        let polished = self.attempt(&again, Some(&solved), false);
        let spent = cap - self.budget.remaining;
        self.budget = Budget { remaining: outer.remaining - spent };
        let polished = polished?;
        self.record(req, pass, &polished, t0, true);
        Ok(if polished.verified { polished } else { solved })
    }
}
