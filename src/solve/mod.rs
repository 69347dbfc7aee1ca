//! Collocation solves of a problem file, as one object: a [`Solve`] owns
//! the problem, the observer, the iteration budget, the history of mesh
//! passes and the refinement settings, and each policy rule is a method of
//! it with a name a reader can find.
//!
//! The rooms (files of this folder), in the order a solve meets them:
//! - `warm`: starts read from a results file (guesses, mesh, parameters);
//! - `attempt`: one NLP built, solved by IPOPT and verified
//!   ([`Solve::attempt`], giving a [`Solved`] whose verdict is computed
//!   once);
//! - `refine`: mesh refinement of one NLP until it verifies
//!   ([`Solve::refined`]), with the polish and the pass records;
//! - `modes`: the four modes (descent, landing, sequential, merged) and
//!   the merged NLP's sequential start ([`Solve::run`]);
//! - `verdict`: feasible, infeasible or undecided, with the
//!   minimum-violation solves a verdict needs;
//! - `results`: the results file of solved NLPs ([`results()`]);
//! - `guard`: the rules that stop an IPOPT attempt early.
//!
//! Each NLP is asked for by a [`Request`] value; which NLP of the solve it
//! is, and why it runs, is its [`Stage`].

mod attempt;
pub(crate) mod guard;
mod modes;
mod refine;
mod results;
mod verdict;
mod warm;

pub use crate::io::results::{Part, Stage};
pub use attempt::{Solved, FINE_START_ERROR, WARM_MULT_FLOOR};
pub use modes::Start;
pub use refine::POLISH_ITERATIONS;
pub use refine::{refine_from, solve_again, split_mesh, Progress, NEAR_FEASIBLE_STALL, STALLED_PASSES};
pub use results::{attach_history, results};
pub use verdict::{original_objective, why};
pub use warm::{descent_params, result_to_guess, warm_guesses, warm_mesh};

use crate::io::problem::{Problem, RefineSpec};
use crate::io::results::{MeshPass, Results};
use crate::ipopt::{Flow, Iteration, IterationSink, Quiet};
use crate::model::dynamics::PhaseKind;
use crate::ocp::{Formulation, LandingStart, Mesh, OcpError, Statics};
use crate::sim::guess::GuessLaw;
use crate::sim::SimError;
use crate::transcription::phase::PhaseTrajectory;
use guard::Budget;
use std::collections::BTreeMap;

/// Why a collocation solve could not produce a results file.
#[derive(Debug, thiserror::Error)]
pub enum CollocationError {
    /// The problem could not be built into an NLP.
    #[error(transparent)]
    Ocp(#[from] OcpError),
    /// IPOPT could not be run.
    #[error(transparent)]
    Ipopt(#[from] crate::ipopt::SolveError),
    /// The guess law failed to fly.
    #[error(transparent)]
    Guess(SimError),
    /// The re-integration of a solution failed.
    #[error("verification: {0}")]
    Verify(SimError),
    /// The warm-start file does not fit the problem.
    #[error("warm start: {0}")]
    WarmStart(String),
    /// The problem's cost could not be evaluated at a solution.
    #[error("objective at the solution: {0}")]
    Objective(#[from] crate::nlp::EvalError),
}

/// What a solve reports as it goes: IPOPT's iterations and each mesh pass
/// (for a log header and a progress line). Each method ignores its event
/// unless overridden.
pub trait Observer {
    /// One IPOPT iteration; [`Flow::Stop`] ends the solve.
    fn iteration(&mut self, _it: &Iteration) -> Flow {
        Flow::Continue
    }
    /// A mesh pass is about to be built and solved.
    fn pass_begins(&mut self, _pass: &PassStart) {}
    /// A mesh pass was solved and verified (as recorded in the results'
    /// `mesh_history`).
    fn pass_ends(&mut self, _pass: &MeshPass) {}
}

/// A closure over the iteration log observes only that.
impl<F: FnMut(&Iteration) -> Flow> Observer for F {
    fn iteration(&mut self, it: &Iteration) -> Flow {
        self(it)
    }
}

impl Observer for Quiet {}

/// A mesh pass about to start.
#[derive(Debug, Clone)]
pub struct PassStart<'a> {
    /// Which NLP of the solve.
    pub stage: Stage,
    /// Pass number from 1.
    pub pass: usize,
    /// Intervals per phase.
    pub intervals: &'a BTreeMap<String, usize>,
    /// The minimum-violation (elastic) problem.
    pub elastic: bool,
}

/// IPOPT's side of an [`Observer`].
struct Iterations<'a>(&'a mut dyn Observer);

impl IterationSink for Iterations<'_> {
    fn iteration(&mut self, it: &Iteration) -> Flow {
        self.0.iteration(it)
    }
}

/// Interval fractions for some phases, by phase: a caller's mesh, used for
/// every NLP whose phases it all names.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PhaseMeshes(pub Vec<(PhaseKind, Vec<f64>)>);

impl PhaseMeshes {
    /// The mesh of `kinds`, when every one of them has fractions here.
    pub fn of(&self, kinds: &[PhaseKind]) -> Option<Mesh> {
        kinds.iter().map(|k| self.0.iter().find(|(p, _)| p == k).map(|(_, f)| f.clone())).collect()
    }
}

/// Options of a solve beyond the problem file.
#[derive(Default)]
pub struct SolveOptions<'a> {
    /// Start from this results file instead of the guess law.
    pub warm_start: Option<&'a Results>,
    /// With refinement on, begin a warm start on the problem's own first
    /// mesh instead of the warm file's (a sweep's continuation: along a
    /// chain of neighbours the inherited meshes would only grow).
    pub warm_on_start_mesh: bool,
    /// Meshes (interval fractions) of phases, instead of the problem's.
    pub mesh: Option<PhaseMeshes>,
    /// Receives IPOPT's iteration log and the mesh passes.
    pub observer: Option<&'a mut dyn Observer>,
    /// Turn the mesh refinement off (solve once on the problem's mesh).
    pub no_refine: bool,
    /// Report the solved NLPs as they are, without the further solves a
    /// verdict may need (benchmarks of one NLP on a given mesh).
    pub no_verdict: bool,
}

/// How far an NLP of a solve is refined.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Passes {
    /// Solved on its first mesh only (a start for another NLP).
    FirstMesh,
    /// Refined until it verifies or a cap is reached.
    Refine,
    /// Refined the same way, but given up once [`STALLED_PASSES`] passes
    /// in a row leave the worst interval no better than the best pass:
    /// only where a verified answer exists to fall back on.
    RefineUnlessStalled,
}

/// One NLP a solve asks for: its phases, mesh, landing start, guesses,
/// static parameters and form, which NLP of the solve it is, and how far
/// it is refined.
#[derive(Clone)]
pub struct Request {
    /// The phases, in order.
    pub kinds: Vec<PhaseKind>,
    /// Interval fractions per phase.
    pub mesh: Mesh,
    /// Where the landing starts, if the NLP has one.
    pub start: Option<LandingStart>,
    /// A guess per phase.
    pub guesses: Vec<PhaseTrajectory>,
    /// The static parameters' start.
    pub params: Statics,
    /// The problem itself or its minimum-violation form.
    pub formulation: Formulation,
    /// Which NLP of the solve this is.
    pub stage: Stage,
    /// How far it is refined.
    pub passes: Passes,
}

impl Request {
    /// The NLP of `kinds` in the problem's own form, refined until it
    /// verifies.
    pub fn new(
        kinds: &[PhaseKind],
        mesh: Mesh,
        start: Option<LandingStart>,
        guesses: Vec<PhaseTrajectory>,
    ) -> Self {
        Request {
            kinds: kinds.to_vec(),
            mesh,
            start,
            guesses,
            params: Statics::default(),
            formulation: Formulation::Original,
            stage: Stage::Problem,
            passes: Passes::Refine,
        }
    }

    /// This request with the static parameters' start `params`.
    pub fn params(self, params: Statics) -> Self {
        Request { params, ..self }
    }

    /// This request as NLP `stage` of the solve.
    pub fn stage(self, stage: Stage) -> Self {
        Request { stage, ..self }
    }

    /// This request in `formulation`.
    pub fn formulation(self, formulation: Formulation) -> Self {
        Request { formulation, ..self }
    }

    /// This request refined as `passes` says.
    pub fn passes(self, passes: Passes) -> Self {
        Request { passes, ..self }
    }

    /// The number of intervals of each phase, by phase name.
    pub fn intervals(&self) -> BTreeMap<String, usize> {
        self.kinds.iter().zip(&self.mesh).map(|(k, m)| (k.name().to_string(), m.len())).collect()
    }
}

/// A collocation solve of one problem (see the module docs).
pub struct Solve<'a> {
    problem: &'a Problem,
    observer: &'a mut dyn Observer,
    budget: Budget,
    history: Vec<MeshPass>,
    refine: Option<RefineSpec>,
    law: GuessLaw,
}

impl<'a> Solve<'a> {
    /// A solve of `problem` with its own iteration budget and refinement
    /// settings, reporting to `observer`.
    pub fn new(problem: &'a Problem, observer: &'a mut dyn Observer) -> Self {
        let spec = &problem.file.transcription.refine;
        Solve {
            problem,
            observer,
            budget: Budget { remaining: problem.file.solver.iteration_budget },
            history: Vec::new(),
            refine: spec.enabled.then(|| spec.clone()),
            law: GuessLaw::from_problem(problem),
        }
    }

    /// This solve without mesh refinement: every NLP is solved once, on
    /// the mesh it is asked for.
    pub fn without_refinement(mut self) -> Self {
        self.refine = None;
        self
    }

    /// This solve with an iteration budget of `iterations`.
    pub fn with_budget(mut self, iterations: usize) -> Self {
        self.budget = Budget { remaining: iterations };
        self
    }

    /// The problem solved.
    pub fn problem(&self) -> &'a Problem {
        self.problem
    }

    /// The mesh passes solved so far, oldest first.
    pub fn history(&self) -> &[MeshPass] {
        &self.history
    }

    /// The mesh passes solved, oldest first.
    pub fn into_history(self) -> Vec<MeshPass> {
        self.history
    }
}

/// Solves the problem in its mode and returns the results file.
pub fn solve_problem(problem: &Problem, opts: SolveOptions) -> Result<Results, CollocationError> {
    let mut quiet = Quiet;
    let SolveOptions { warm_start, warm_on_start_mesh, mesh, observer, no_refine, no_verdict } = opts;
    let observer: &mut dyn Observer = match observer {
        Some(s) => s,
        None => &mut quiet,
    };
    let mut solve = Solve::new(problem, observer);
    if no_refine {
        solve = solve.without_refinement();
    }
    solve.run(&modes::Start { warm: warm_start, warm_on_start_mesh, mesh }, no_verdict)
}
