//! Solving a problem file by collocation: initial guess (guess law or warm
//! start), the NLP of each mode (descent, landing, sequential, merged),
//! IPOPT, verification by re-integration, mesh refinement, and the results
//! file.

pub mod guard;

use crate::io::problem::RefineSpec;
use crate::io::problem::{Mode, Problem};
use crate::io::results::{Finding, MeshPass, Method, PhaseResult, Results, SolverStats, Verdict, WorstEntry};
use crate::ipopt::{Flow, Iteration, IterationSink, MuStrategy, Quiet, SolveReport, Solver, Status};
use crate::model::dynamics::{PhaseKind, AIR_NX};
use crate::ocp::{
    build, default_mesh, sim_to_guess, uniform_mesh, Formulation, LandingStart, Mesh, OcpError, Statics,
    Transcribed, GAMMA0, H_FLARE,
};
use crate::report::{self, Samples};
use crate::sim::guess::GuessLaw;
use crate::sim::SimError;
use crate::transcription::phase::PhaseTrajectory;
use crate::transcription::trajectory::Multipliers;
use crate::transcription::verify::{verify_events, verify_phase, PhaseCheck};
use crate::transcription::Scheme;
use guard::{Budget, Guard, Stop, WARM_START_INF_DU};
use std::collections::BTreeMap;
use std::time::Instant;

const DESCENT: [PhaseKind; 2] = [PhaseKind::Glide, PhaseKind::Flare];
const LANDING: [PhaseKind; 2] = [PhaseKind::Derotation, PhaseKind::Braking];
const MERGED: [PhaseKind; 4] =
    [PhaseKind::Glide, PhaseKind::Flare, PhaseKind::Derotation, PhaseKind::Braking];

/// Why a collocation solve could not produce a results file.
#[derive(Debug, thiserror::Error)]
pub enum CollocationError {
    /// The problem could not be built into an NLP.
    #[error(transparent)]
    Ocp(#[from] OcpError),
    /// IPOPT could not be run.
    #[error("IPOPT: {0}")]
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
    /// Which NLP of the solve ([`MeshPass::stage`]).
    pub stage: usize,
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

/// Options of a solve beyond the problem file.
#[derive(Default)]
pub struct SolveOptions<'a> {
    /// Start from this results file instead of the guess law.
    pub warm_start: Option<&'a Results>,
    /// With refinement on, begin a warm start on the problem's own first
    /// mesh instead of the warm file's (a sweep's continuation: along a
    /// chain of neighbours the inherited meshes would only grow).
    pub warm_on_start_mesh: bool,
    /// Mesh (interval fractions per phase) instead of the problem's uniform one.
    pub mesh: Option<Mesh>,
    /// Receives IPOPT's iteration log and the mesh passes.
    pub observer: Option<&'a mut dyn Observer>,
    /// Turn the mesh refinement off (solve once on the problem's mesh).
    pub no_refine: bool,
    /// Report the solved NLPs as they are, without the further solves a
    /// verdict may need (benchmarks of one NLP on a given mesh).
    pub no_verdict: bool,
}

/// One solved NLP with its verification.
pub struct Solved {
    /// The transcription (phases, kinds).
    pub transcribed: Transcribed,
    /// IPOPT's report.
    pub report: SolveReport,
    /// Set-up time (guess, transcription), s.
    pub setup_s: f64,
    /// Verification of each phase.
    pub checks: Vec<PhaseCheck>,
    /// Event, terminal and linkage constraints violated at the
    /// re-integrated phase ends, worst first.
    pub events: Vec<Finding>,
}

impl Solved {
    /// The solved trajectory of every phase.
    pub fn trajectories(&self) -> Vec<PhaseTrajectory> {
        self.transcribed.nlp.phases.iter().map(|ph| ph.extract(&self.report.x)).collect()
    }

    /// The mesh (interval fractions per phase) this NLP was solved on.
    pub fn mesh(&self) -> Mesh {
        self.transcribed.nlp.phases.iter().map(|ph| ph.spec().fractions.clone()).collect()
    }

    /// Verified feasible ([`report::verified`]).
    pub fn feasible(&self, problem: &Problem) -> bool {
        let local = self.checks.iter().map(|c| c.max_local_error).fold(0.0, f64::max);
        let traj = self.trajectories();
        let samples: Vec<Samples> = traj
            .iter()
            .zip(&self.transcribed.kinds)
            .map(|(tr, &kind)| Samples { kind, t: &tr.t, x: &tr.x, u: &tr.u })
            .collect();
        let (outside, _) = report::outside_data(problem, &samples);
        report::verified(&self.report.status, self.report.constraint_violation, local, self.dense(), outside)
    }

    /// The worst scaled violation between the nodes or at the re-checked
    /// events.
    pub fn dense(&self) -> f64 {
        let events = self.events.first().map_or(0.0, |f| f.scaled);
        self.checks.iter().map(PhaseCheck::max_dense).fold(events, f64::max)
    }

    /// Per phase and interval, what refinement judges: the worse of the
    /// local error and the dense violation, with each violated event
    /// charged to the last interval of its phase.
    pub fn interval_errors(&self) -> Vec<Vec<f64>> {
        let mut errors: Vec<Vec<f64>> = self
            .checks
            .iter()
            .map(|c| c.local_errors.iter().zip(&c.dense_errors).map(|(a, b)| a.max(*b)).collect())
            .collect();
        for f in &self.events {
            let phase = self.checks.iter().position(|c| c.name == f.phase);
            if let Some(e) = phase.and_then(|p| errors.get_mut(p)).and_then(|e| e.last_mut()) {
                *e = e.max(f.scaled);
            }
        }
        errors
    }

    /// Where refinement's measure (`errors`, from
    /// [`Solved::interval_errors`]) is worst, in words, if anywhere above
    /// the floor of the findings.
    pub fn worst_place(&self, errors: &[Vec<f64>]) -> Option<String> {
        let (p, k, e) = errors
            .iter()
            .enumerate()
            .flat_map(|(p, es)| es.iter().enumerate().map(move |(k, &e)| (p, k, e)))
            .max_by(|a, b| a.2.total_cmp(&b.2))?;
        let c = self.checks.get(p)?;
        if e <= 1e-6 {
            return None;
        }
        // The start of interval k; max(0) keeps a rounding -0 out of the text.
        let t = (self.transcribed.nlp.phases.get(p)?.spec().fractions.iter().take(k).sum::<f64>()
            * c.duration)
            .max(0.0);
        let what = if c.local_errors.get(k).is_some_and(|&l| l >= e) {
            if k == c.worst_interval {
                format!("local error of {}", c.worst_state)
            } else {
                "local error".to_string()
            }
        } else if let Some(f) = c.dense.iter().find(|f| f.interval == k) {
            format!("{} between the nodes", f.constraint)
        } else if let Some(f) = self.events.iter().find(|f| f.phase == c.name) {
            format!("{} at the phase's end", f.constraint)
        } else {
            "between the nodes".to_string()
        };
        Some(format!("{} interval {k} (t {t:.2} s): {what}, {e:.2e}", c.name))
    }

    /// The derotation's start after a descent NLP's touchdown: the flare's
    /// last state through the impact map.
    pub fn after_touchdown(&self, problem: &Problem) -> [f64; crate::model::dynamics::DEROT_NX] {
        let traj = self.trajectories();
        let last = traj.get(1).and_then(|t| t.x.last()).cloned().unwrap_or_default();
        let td: [f64; AIR_NX] = std::array::from_fn(|i| last.get(i).copied().unwrap_or(0.0));
        problem.model.after_impact(&td)
    }

    /// The static parameters' values: gamma0 (rad) and h_flare (m) if the
    /// NLP has a glide, the design variable if it has one.
    pub fn params(&self) -> Statics {
        let nlp = &self.transcribed.nlp;
        let v = |k: usize| self.report.x[nlp.param_index(k)] * nlp.params[k].scale;
        // Only a glide has gamma0 and h_flare; a minimum-violation NLP's slacks follow.
        let descent = self.transcribed.kinds.contains(&PhaseKind::Glide).then(|| [v(GAMMA0), v(H_FLARE)]);
        let design = nlp.params.iter().position(|p| p.name.starts_with("design.")).map(v);
        Statics { descent, design }
    }
}

/// A results phase as a guess (units converted back to SI).
pub fn result_to_guess(kind: PhaseKind, ph: &PhaseResult) -> Result<PhaseTrajectory, CollocationError> {
    let n = ph.t.len();
    let bad = |m: String| CollocationError::WarmStart(m);
    if n < 2 {
        return Err(bad(format!("phase {} has {n} samples", ph.name)));
    }
    let col = |map: &BTreeMap<String, Vec<f64>>, name: &str, k: f64| -> Result<Vec<f64>, CollocationError> {
        let v = map.get(name).ok_or_else(|| bad(format!("phase {} lacks {name}", ph.name)))?;
        if v.len() != n {
            return Err(bad(format!("phase {}: {name} has {} samples, t has {n}", ph.name, v.len())));
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(bad(format!("phase {}: {name} is not finite", ph.name)));
        }
        Ok(v.iter().map(|x| x / k).collect())
    };
    let xs: Vec<Vec<f64>> =
        kind.states().iter().map(|(name, k)| col(&ph.states, name, *k)).collect::<Result<_, _>>()?;
    let us: Vec<Vec<f64>> =
        kind.controls().iter().map(|(name, k)| col(&ph.controls, name, *k)).collect::<Result<_, _>>()?;
    let (t0, t1) = (ph.t[0], ph.t[n - 1]);
    let dur = (t1 - t0).max(1e-6);
    Ok(PhaseTrajectory {
        duration: dur,
        t: ph.t.iter().map(|t| (t - t0) / dur).collect(),
        x: (0..n).map(|i| xs.iter().map(|c| c[i]).collect()).collect(),
        u: (0..n).map(|i| us.iter().map(|c| c[i]).collect()).collect(),
    })
}

/// The mesh of a results file's phases (interval fractions from the node
/// times), for continuation: a neighbour's refined mesh is a good start.
pub fn warm_mesh(warm: &Results, kinds: &[PhaseKind], method: Scheme) -> Option<Mesh> {
    kinds
        .iter()
        .map(|k| {
            let ph = warm.phases.iter().find(|p| p.name == k.name())?;
            let (t0, t1) = (*ph.t.first()?, *ph.t.last()?);
            let step = match method {
                Scheme::HermiteSimpson if ph.t.len() % 2 == 1 => 2,
                Scheme::Trapezoidal => 1,
                _ => return None,
            };
            let nodes: Vec<f64> = ph.t.iter().step_by(step).map(|t| (t - t0) / (t1 - t0)).collect();
            let fr: Vec<f64> = nodes.windows(2).map(|w| w[1] - w[0]).collect();
            (fr.len() >= 2 && fr.iter().all(|f| *f > 0.0)).then_some(fr)
        })
        .collect()
}

/// A results file's `gamma0` (rad) and `h_flare` (m), when it has them.
pub fn descent_params(r: &Results) -> Option<[f64; 2]> {
    Some([r.parameters.get("gamma0_deg")?.to_radians(), *r.parameters.get("h_flare_m")?])
}

/// A results file's phases of `kinds` as guesses.
pub fn warm_guesses(warm: &Results, kinds: &[PhaseKind]) -> Result<Vec<PhaseTrajectory>, CollocationError> {
    kinds
        .iter()
        .map(|&k| {
            let ph = warm.phases.iter().find(|p| p.name == k.name()).ok_or_else(|| {
                CollocationError::WarmStart(format!("the warm-start file has no phase {}", k.name()))
            })?;
            result_to_guess(k, ph)
        })
        .collect()
}

/// The worst interval of a pass (refinement's measure: its local error or
/// its violation between the nodes) below which the next warm pass of the
/// problem itself starts at `solver.fine_mu_init`: ten times the default
/// refinement tolerance (docs/problem-file.md has the measurement).
pub const FINE_START_ERROR: f64 = 1e-2;

/// The floor of the carried bound multipliers in a warm pass
/// (`warm_start_mult_bound_push`, IPOPT's default; see [`solve_nlp`]).
pub const WARM_MULT_FLOOR: f64 = 1e-3;

/// Solves one NLP and verifies it, spending iterations from `budget`.
#[allow(clippy::too_many_arguments)]
pub fn solve_nlp(
    problem: &Problem,
    kinds: &[PhaseKind],
    mesh: &Mesh,
    start: Option<LandingStart>,
    guesses: &[PhaseTrajectory],
    params: Statics,
    sink: &mut dyn IterationSink,
    budget: &mut Budget,
    formulation: Formulation,
    warm: Option<&Solved>,
    proximal: bool,
) -> Result<Solved, CollocationError> {
    let t0 = Instant::now();
    let mut transcribed = build(problem, kinds, mesh, start, guesses, params, formulation)?;
    // A proximal term centred on the pass's start (a pass after the first
    // starts from the last one's solution) gives the directions in which
    // the objective is flat a curvature of their own (docs/problem-file.md).
    let w = match formulation {
        Formulation::Elastic => problem.file.solver.elastic_proximal,
        Formulation::Original => problem.file.solver.proximal,
    };
    if proximal && w > 0.0 {
        let slack_vars: Vec<usize> =
            transcribed.slacks.iter().map(|&(_, k)| transcribed.nlp.param_index(k)).collect();
        let n = transcribed.nlp.x0.len();
        transcribed.nlp.proximal = Some(crate::transcription::trajectory::Proximal {
            weight: w,
            center: transcribed.nlp.x0.clone(),
            vars: (0..n).filter(|v| !slack_vars.contains(v)).collect(),
        });
    }
    let setup_s = t0.elapsed().as_secs_f64();
    let options = problem.file.solver.clone();
    // A pass that starts from the previous pass's solution also starts from
    // its multipliers, carried onto the new mesh, with a small barrier
    // parameter and no push off the bounds (unless the file says otherwise).
    // The bound multipliers keep IPOPT's own floor of 1e-3: a variable or
    // slack that sits on its bound at the new mesh's start with a carried
    // multiplier near zero (a new point, a limit inactive before) asks the
    // first Newton step for a move of about mu / z off that bound, so with
    // a floor of 1e-9 the fraction to the boundary cut the first step to
    // 1e-7 or less and sent the pass to restoration (docs/problem-file.md
    // has the measurement).
    let warm_start = warm.map(|prev| {
        let old = Multipliers {
            lambda: prev.report.lambda.clone(),
            z_lower: prev.report.z_lower.clone(),
            z_upper: prev.report.z_upper.clone(),
        };
        let m = transcribed.nlp.carry_multipliers(&prev.transcribed.nlp, &old);
        crate::ipopt::WarmStart { lambda: m.lambda, z_lower: m.z_lower, z_upper: m.z_upper }
    });
    let mut warm_options = options.clone();
    // A pass of the problem itself whose start was already close (the last
    // pass's worst interval within ten times the tolerance) restarts where
    // a converged pass ends; one after a coarse pass, whose point moves
    // far, restarts higher (docs/problem-file.md).
    let close = warm.is_some_and(|prev| {
        formulation == Formulation::Original
            && prev.interval_errors().iter().flatten().all(|&e| e <= FINE_START_ERROR)
    });
    let warm_mu = if close { options.fine_mu_init } else { options.warm_mu_init };
    for (k, v) in [
        ("mu_init", warm_mu),
        ("warm_start_bound_push", 1e-9),
        ("warm_start_bound_frac", 1e-9),
        ("warm_start_slack_bound_push", 1e-9),
        ("warm_start_slack_bound_frac", 1e-9),
        ("warm_start_mult_bound_push", WARM_MULT_FLOOR),
    ] {
        warm_options.raw.entry(k.into()).or_insert(crate::ipopt::OptionValue::Num(v));
    }
    let attempt = |options: crate::ipopt::Options,
                   nlp: &mut crate::transcription::trajectory::TrajectoryNlp,
                   sink: &mut dyn IterationSink,
                   budget: &mut Budget,
                   warm: Option<&crate::ipopt::WarmStart>|
     -> Result<(SolveReport, Option<Stop>), CollocationError> {
        let mut guard = Guard::new(sink, budget);
        guard.start_limit = warm.map(|_| WARM_START_INF_DU);
        let mut report = Solver::new(options).solve_warm(nlp, &mut guard, warm)?;
        if let Some(stop) = guard.stopped {
            report.status = stop.status();
        }
        Ok((report, guard.stopped))
    };
    // A minimum-violation solve starts feasible in everything but the
    // dynamics (each slack at its guess's violation); its barrier start is
    // a setting of its own (docs/problem-file.md has what it changes).
    let mut cold_options = options.clone();
    if formulation == Formulation::Elastic {
        cold_options
            .raw
            .entry("mu_init".into())
            .or_insert(crate::ipopt::OptionValue::Num(options.elastic_mu_init));
    }
    let mut report = match &warm_start {
        Some(w) => match attempt(warm_options, &mut transcribed.nlp, sink, budget, Some(w))? {
            // The carried multipliers do not fit the new mesh: start cold
            // from the same point.
            (_, Some(Stop::BadStart)) => {
                attempt(cold_options.clone(), &mut transcribed.nlp, sink, budget, None)?.0
            }
            (report, _) => report,
        },
        None => attempt(cold_options.clone(), &mut transcribed.nlp, sink, budget, None)?.0,
    };
    // The monotone barrier update is the default (adaptive took 2-4x more
    // iterations); when it fails, one retry from the same guess with the
    // adaptive update, guarded the same way, usually converges.
    // Local infeasibility is IPOPT's own certificate that the limits
    // cannot be met from here: the minimum-violation form answers that
    // case, not a second barrier strategy.
    let hopeless = matches!(
        report.status,
        Status::UserRequestedStop
            | Status::MaximumWallTimeExceeded
            | Status::IterationBudgetExhausted
            | Status::InfeasibleProblemDetected
    );
    if !report.status.is_success() && !hopeless && options.mu_strategy == MuStrategy::Monotone {
        let options = crate::ipopt::Options { mu_strategy: MuStrategy::Adaptive, ..cold_options };
        let (second, _) = attempt(options, &mut transcribed.nlp, sink, budget, None)?;
        let first_stopped = matches!(report.status, Status::Cycled | Status::Stalled);
        if second.status.is_success()
            || (first_stopped && second.status != Status::Diverged)
            || second.constraint_violation < report.constraint_violation
        {
            let first = std::mem::replace(&mut report, second);
            report.add_work(&first);
        } else {
            report.add_work(&second);
        }
    }
    let checks = transcribed
        .nlp
        .phases
        .iter()
        .map(|ph| verify_phase(ph.as_ref(), &report.x))
        .collect::<Result<Vec<_>, SimError>>()
        .map_err(CollocationError::Verify)?;
    let events = verify_events(&transcribed.nlp, &report.x, &checks);
    Ok(Solved { transcribed, report, setup_s, checks, events })
}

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

/// The stage of the merged NLP started from the sequential solution.
const MERGED_STAGE: usize = 2;

/// The stage of the first part's minimum-violation solve (the second
/// part's is the next).
const ELASTIC_STAGE: usize = 3;

/// Largest constraint violation of a failed solve whose last iterate
/// still starts a further solve (beyond it, the guess law's flight does).
const ITERATE_VIOLATION_MAX: f64 = 1e-2;

/// Passes of each part of the sequential start of a merged solve (see
/// [`solve_problem`]).
const START_MESH_PASSES: usize = 1;

/// Passes in a row that may fail to improve on the best pass's worst
/// interval before refinement gives up.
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
/// mesh would not help and the point is close. On the thesis grid such
/// elastic passes were all that stood between a case and its verdict
/// (100 t / 100 m² / XLD 2: local error 7.2e-4, between the nodes 3.4e-4,
/// IPOPT acceptable).
pub fn solve_again(status: &Status, errors: &[Vec<f64>], tol: f64) -> bool {
    matches!(status, Status::SolvedToAcceptableLevel | Status::Stalled)
        && errors.iter().flatten().all(|&e| e <= tol)
}

/// Largest constraint violation of a stalled minimum-violation pass that is
/// still refined like a converged one.
pub const NEAR_FEASIBLE_STALL: f64 = 1e-2;

/// Whether a pass's solution is worth refining: IPOPT converged (to its
/// tolerance or the acceptable one), or a minimum-violation pass stalled
/// nearly feasible. The elastic NLP always has a feasible point, so its
/// stall is slow progress, not a missing answer; on a coarse mesh that is
/// what discretisation error does (77.5 t / 100 m² / XLD 1.5 stalled on its
/// first mesh from both starts with constraint violation 1.3e-4 and local
/// error 8.9e-2, and converged on the refined one). The verdict still rests
/// on the last pass's verification, so this only chooses where to look.
pub fn refine_from(formulation: Formulation, status: &Status, constraint_violation: f64) -> bool {
    converged(status)
        || (formulation == Formulation::Elastic
            && *status == Status::Stalled
            && constraint_violation <= NEAR_FEASIBLE_STALL)
}

/// Solves one NLP, refining its mesh until every interval meets the
/// tolerance (or a cap is reached); records every pass in `history`.
/// With `first`, that pass is taken as the first one, already solved on
/// `mesh` and recorded, and refinement goes on from it.
#[allow(clippy::too_many_arguments)]
pub fn solve_refined(
    problem: &Problem,
    kinds: &[PhaseKind],
    mesh: Mesh,
    start: Option<LandingStart>,
    guesses: Vec<PhaseTrajectory>,
    params: Statics,
    observer: &mut dyn Observer,
    refine: Option<&RefineSpec>,
    stage: usize,
    history: &mut Vec<MeshPass>,
    budget: &mut Budget,
    formulation: Formulation,
    give_up_stalled: bool,
    mut first: Option<Solved>,
) -> Result<Solved, CollocationError> {
    let (mut mesh, mut guesses, mut params) = (mesh, guesses, params);
    let passes = refine.map_or(1, |r| r.max_passes);
    let mut pass = 0;
    let mut prev: Option<Solved> = None;
    let mut progress = Progress::default();
    // Set when the next pass solves the last one's mesh again.
    let mut again = false;
    // Set while the pass solves a verified first minimum-violation pass's
    // mesh again, centred on its solution.
    let mut recentring = false;
    loop {
        pass += 1;
        let t0 = Instant::now();
        // Carry the multipliers only from a pass that converged, or into a
        // second solve of the same mesh (they are the best estimate there).
        let warm = prev
            .as_ref()
            .filter(|p| problem.file.solver.warm_passes && (again || p.report.status.is_success()));
        let intervals = intervals_of(kinds, &mesh);
        let elastic = formulation == Formulation::Elastic;
        let solved = match first.take() {
            // A first pass solved (and recorded) by the caller.
            Some(done) => done,
            None => {
                observer.pass_begins(&PassStart { stage, pass, intervals: &intervals, elastic });
                let mut sink = Iterations(&mut *observer);
                let solved = solve_nlp(
                    problem,
                    kinds,
                    &mesh,
                    start,
                    &guesses,
                    params,
                    &mut sink,
                    budget,
                    formulation,
                    warm,
                    pass > 1 || elastic,
                )?;
                let errors = solved.interval_errors();
                record(
                    history,
                    observer,
                    stage,
                    pass,
                    intervals.clone(),
                    &solved,
                    problem,
                    &errors,
                    t0,
                    false,
                );
                solved
            }
        };
        let errors = solved.interval_errors();
        let verified = solved.feasible(problem);
        if std::mem::take(&mut recentring) && !verified {
            // The first pass verified; it stays the answer.
            return Ok(prev.take().unwrap_or(solved));
        }
        // A verified first minimum-violation pass carries the pull of a
        // proximal term centred on its start (the sequential solution or
        // the guess law's flight, far from the optimum). Solved once more
        // on its mesh, centred on its own solution, the answer carries only
        // the pull of that last short step, as after any refinement pass.
        if formulation == Formulation::Elastic
            && pass == 1
            && solved.transcribed.nlp.proximal.is_some()
            && budget.remaining > 0
            && verified
        {
            recentring = true;
            again = true;
            guesses = solved.trajectories();
            params = solved.params();
            prev = Some(solved);
            continue;
        }
        if verified && formulation == Formulation::Original && solved.transcribed.nlp.proximal.is_some() {
            return polish(problem, kinds, &mesh, start, solved, observer, stage, pass + 1, history, budget);
        }
        let Some(r) = refine else { return Ok(solved) };
        if verified || pass >= passes || budget.remaining == 0 {
            return Ok(solved);
        }
        if !again && solve_again(&solved.report.status, &errors, r.tolerance) {
            again = true;
            guesses = solved.trajectories();
            params = solved.params();
            prev = Some(solved);
            continue;
        }
        again = false;
        // A finer mesh cures discretisation error, not a solve that did not
        // converge: that one goes to the verdict as it is.
        if !refine_from(formulation, &solved.report.status, solved.report.constraint_violation) {
            return Ok(solved);
        }
        // A finer mesh that twice in a row leaves the worst interval no
        // better than the best pass so far is chasing a solution that moves
        // with the mesh (on the baseline's merged NLP the worst interval
        // wandered over the whole glide for seven passes). Where a verified
        // answer already exists, more passes of the same only cost time;
        // elsewhere they go on: on the thesis grid such passes did verify
        // later (55 t / 100 m² / XLD 1 at the 16th pass).
        if progress.stalled(errors.iter().flatten().fold(0.0, |a: f64, &e| a.max(e))) && give_up_stalled {
            return Ok(solved);
        }
        let scheme = solved.transcribed.nlp.phases[0].spec().method;
        let Some(next) = split_mesh(&mesh, &errors, r.tolerance, scheme) else {
            // Every interval meets the tolerance: what is left is the NLP's own outcome.
            return Ok(solved);
        };
        if next.iter().map(Vec::len).sum::<usize>() > r.max_intervals {
            return Ok(solved);
        }
        guesses = solved.trajectories();
        params = solved.params();
        mesh = next;
        prev = Some(solved);
    }
}

/// The number of intervals of each phase, by phase name.
fn intervals_of(kinds: &[PhaseKind], mesh: &Mesh) -> BTreeMap<String, usize> {
    kinds.iter().zip(mesh).map(|(k, m)| (k.name().to_string(), m.len())).collect()
}

/// Records a solved pass in `history` and tells the observer.
#[allow(clippy::too_many_arguments)]
fn record(
    history: &mut Vec<MeshPass>,
    observer: &mut dyn Observer,
    stage: usize,
    pass: usize,
    intervals: BTreeMap<String, usize>,
    solved: &Solved,
    problem: &Problem,
    errors: &[Vec<f64>],
    t0: Instant,
    polish: bool,
) {
    history.push(MeshPass {
        stage,
        pass,
        intervals,
        max_local_error: solved.checks.iter().map(|c| c.max_local_error).fold(0.0, f64::max),
        dense_violation: solved.dense(),
        status: solved.report.status.clone(),
        iterations: solved.report.iterations as i64,
        regularized_iterations: solved.report.regularized_iterations as i64,
        factorizations: solved.report.linear.map(|l| l.factorizations),
        factor_reals: solved.report.linear.map(|l| l.factor_reals),
        cpu: solved.report.linear.map(|l| l.cpu),
        wall_time_s: t0.elapsed().as_secs_f64(),
        feasible: solved.feasible(problem),
        elastic: solved.transcribed.formulation == Formulation::Elastic,
        polish,
        worst: solved.worst_place(errors),
    });
    if let Some(last) = history.last() {
        observer.pass_ends(last);
    }
}

/// Iterations the solve without the proximal term may take.
pub const POLISH_ITERATIONS: usize = 30;

/// A verified pass of the problem itself that carried a proximal term is
/// solved once more on its mesh without it, from its point and
/// multipliers: the term pulls the optimum towards the pass's start (on
/// the baseline landing by 3e-5 of the objective), and the answer is the
/// problem's own optimum. When that solve does not verify within
/// [`POLISH_ITERATIONS`], the verified pass stands.
#[allow(clippy::too_many_arguments)]
fn polish(
    problem: &Problem,
    kinds: &[PhaseKind],
    mesh: &Mesh,
    start: Option<LandingStart>,
    solved: Solved,
    observer: &mut dyn Observer,
    stage: usize,
    pass: usize,
    history: &mut Vec<MeshPass>,
    budget: &mut Budget,
) -> Result<Solved, CollocationError> {
    if budget.remaining == 0 {
        return Ok(solved);
    }
    let t0 = Instant::now();
    let intervals = intervals_of(kinds, mesh);
    observer.pass_begins(&PassStart { stage, pass, intervals: &intervals, elastic: false });
    let mut sink = Iterations(&mut *observer);
    // Near the optimum this takes 10 to 20 iterations; one that needs more
    // is following a flat valley away from the verified point (on the
    // thesis grid such solves took 40 to 100 iterations and did not verify).
    let cap = budget.remaining.min(POLISH_ITERATIONS);
    let mut short = Budget { remaining: cap };
    let polished = solve_nlp(
        problem,
        kinds,
        mesh,
        start,
        &solved.trajectories(),
        solved.params(),
        &mut sink,
        &mut short,
        Formulation::Original,
        Some(&solved),
        false,
    )?;
    budget.remaining -= cap - short.remaining;
    let errors = polished.interval_errors();
    record(history, observer, stage, pass, intervals, &polished, problem, &errors, t0, true);
    Ok(if polished.feasible(problem) { polished } else { solved })
}

/// Solves the problem in its mode and returns the results file.
pub fn solve_problem(problem: &Problem, opts: SolveOptions) -> Result<Results, CollocationError> {
    let mut quiet = Quiet;
    let observer: &mut dyn Observer = match opts.observer {
        Some(s) => s,
        None => &mut quiet,
    };
    let t_setup = Instant::now();
    let mut budget = Budget { remaining: problem.file.solver.iteration_budget };
    let params_warm = Statics { descent: opts.warm_start.and_then(descent_params), design: None };
    let mode = problem.file.mode;
    let kinds: &[PhaseKind] = match mode {
        Mode::Descent | Mode::Sequential => &DESCENT,
        Mode::Landing => &LANDING,
        Mode::Merged => &MERGED,
    };
    let refine_spec = &problem.file.transcription.refine;
    let refine = (refine_spec.enabled && !opts.no_refine).then_some(refine_spec);
    let scheme = problem.file.transcription.method;
    let mesh_for = |ks: &[PhaseKind]| -> Mesh {
        match &opts.mesh {
            Some(m) if m.len() == ks.len() => m.clone(),
            Some(m) if ks == LANDING && m.len() == 4 => m[2..].to_vec(),
            Some(m) if m.len() == 4 => m[..2].to_vec(),
            _ => match refine {
                // Refining from a warm start begins on the warm file's mesh,
                // unless the caller asks for the problem's own.
                Some(r) => opts
                    .warm_start
                    .filter(|_| !opts.warm_on_start_mesh)
                    .and_then(|w| warm_mesh(w, ks, scheme))
                    .unwrap_or_else(|| uniform_mesh(&r.start_intervals, ks)),
                None => default_mesh(problem, ks),
            },
        }
    };
    let mut history = Vec::new();
    let start_fixed = || problem.model.after_impact(&problem.file.landing.touchdown.airborne_state());
    let law = GuessLaw::from_problem(problem);
    // Guesses for the first NLP.
    // A merged problem without a warm start is started from the sequential
    // solution (descent, then landing from its touchdown): the joint NLP
    // then begins at a point that already satisfies most of its constraints.
    let via_sequential = mode == Mode::Merged && opts.warm_start.is_none();
    // That start is solved on the first mesh only, and the merged NLP
    // refines the mesh itself; the sequential solution is refined to its
    // own verdict only when the merged one does not verify, as the answer
    // to fall back on ([`refine_sequential`]). Refining the start first
    // cost a third of the thesis sweep's iterations, and the merged NLP
    // then began on a mesh placed for a trajectory it did not keep
    // (77.5 t / 200 m² / XLD 1: nine merged passes, 718 iterations in all;
    // from the first mesh two passes, 180).
    let start_refine = refine.map(|r| RefineSpec { max_passes: START_MESH_PASSES, ..r.clone() });
    let mut ctx = Ctx {
        problem,
        observer,
        refine: if via_sequential { start_refine.as_ref() } else { refine },
        history: &mut history,
        budget: &mut budget,
        law: &law,
    };
    let first_kinds: &[PhaseKind] = if via_sequential { &DESCENT } else { kinds };
    let guesses: Vec<PhaseTrajectory> = match (opts.warm_start, mode) {
        (Some(w), _) => warm_guesses(w, kinds)?,
        (None, Mode::Landing) => {
            let phases =
                law.fly_landing(&problem.model, 0.0, &start_fixed()).map_err(CollocationError::Guess)?;
            phases.iter().map(sim_to_guess).collect()
        }
        (None, _) => {
            let flight = law.fly_problem(problem).map_err(CollocationError::Guess)?;
            flight.phases.iter().take(first_kinds.len()).map(sim_to_guess).collect()
        }
    };
    let guess_s = t_setup.elapsed().as_secs_f64();
    let start = match mode {
        Mode::Landing => Some(LandingStart::Fixed(start_fixed())),
        Mode::Merged if !via_sequential => Some(LandingStart::Linked),
        _ => None,
    };
    let mut first = ctx.refined(
        first_kinds,
        mesh_for(first_kinds),
        start,
        guesses,
        params_warm,
        0,
        Formulation::Original,
        false,
    )?;
    first.setup_s += guess_s;
    let mut solved = vec![first];
    if mode == Mode::Sequential || via_sequential {
        let x_d = solved[0].after_touchdown(problem);
        let guesses: Vec<PhaseTrajectory> = match opts.warm_start.map(|w| warm_guesses(w, &LANDING)) {
            Some(Ok(g)) => g,
            _ => {
                let phases = law.fly_landing(&problem.model, 0.0, &x_d).map_err(CollocationError::Guess)?;
                phases.iter().map(sim_to_guess).collect()
            }
        };
        let start = Some(LandingStart::Fixed(x_d));
        let second = ctx.refined(
            &LANDING,
            mesh_for(&LANDING),
            start,
            guesses,
            Statics::default(),
            1,
            Formulation::Original,
            false,
        )?;
        solved.push(second);
    }
    let mut fallback = None;
    let mut skipped = Vec::new();
    ctx.refine = refine;
    if via_sequential {
        let (guesses, mesh, params) = merged_start(&solved);
        // From the start on its first mesh, refinement gives up on
        // stalled passes: what follows is the solve as it was without it.
        let first = ctx.refined_merged(mesh, guesses, params, MERGED_STAGE, Formulation::Original, true)?;
        let (merged, sequential_verified) = if first.feasible(problem) || refine.is_none() {
            let verified = solved.iter().all(|s| s.feasible(problem));
            (first, verified)
        } else {
            // The sequential solution refined to its own verdict (`solved`
            // holds the descent, then the landing), and the merged NLP from
            // it; refinement may give up on stalled passes only while a
            // verified answer exists to fall back on.
            solved = ctx.refine_sequential(solved.swap_remove(0), mesh_for(&LANDING))?;
            let (guesses, mesh, params) = merged_start(&solved);
            let verified = solved.iter().all(|s| s.feasible(problem));
            if first.report.status == Status::InfeasibleProblemDetected && !verified {
                // IPOPT certified the merged NLP locally infeasible from the
                // first mesh's start: its minimum-violation form answers, from
                // the refined sequential solution, without the same
                // certificate sought again on the refined mesh (on the thesis
                // grid that cost 155 to 330 iterations and always came back
                // infeasible). All slacks at zero would send the verdict back
                // to the problem itself, started from that optimum.
                // It starts on the first mesh, not the refined descent's:
                // its optimum moves far from the sequential solution, and its
                // first pass cost 64 to 253 iterations at the refined size
                // (thesis sweep, 100 t / 100 m² / XLD 2: 121 iterations,
                // 17.7 s; on the first mesh 79 iterations, 2.3 s, and three
                // refinement passes 4.6 s, to a nose-contact rate within
                // 0.1 % of the other answer).
                skipped.push(format!(
                    "{}, so it was solved in its minimum-violation form from the refined sequential solution",
                    why(&first, problem)
                ));
                // The landing from its last iterate, or from the guess law
                // at the descent's touchdown when that iterate is far from
                // the dynamics.
                let landing = &solved[1];
                let use_iterate = landing.report.constraint_violation <= ITERATE_VIOLATION_MAX;
                let start = Some(LandingStart::Fixed(solved[0].after_touchdown(problem)));
                let (landing, _, _) = ctx.start_from(landing, start, use_iterate)?;
                let guesses = solved[0].trajectories().into_iter().chain(landing).collect();
                let el = ctx.refined_merged(
                    first.mesh(),
                    guesses,
                    params,
                    ELASTIC_STAGE,
                    Formulation::Elastic,
                    false,
                )?;
                let el = if converged(&el.report.status) {
                    el
                } else {
                    ctx.resolve(&el, Some(LandingStart::Linked), Formulation::Elastic, ELASTIC_STAGE)?
                };
                (el, false)
            } else {
                let merged =
                    ctx.refined_merged(mesh, guesses, params, MERGED_STAGE, Formulation::Original, verified)?;
                (merged, verified)
            }
        };
        // The sequential solution satisfies every constraint of the merged
        // problem; when the joint NLP does not verify, it is the answer to
        // "can it land?", reported with a note.
        if merged.feasible(problem) || !sequential_verified {
            solved = vec![merged];
        } else {
            fallback = Some(merged.report.status.clone());
        }
    }
    let merged_note = fallback.map(|status| {
        format!(
            "the merged NLP ended with {status} without verifying; reported is the sequential solution \
             (descent, then landing from its touchdown), which satisfies every constraint of the merged problem"
        )
    });
    let mut res = if opts.no_verdict {
        let mut res = results(problem, &solved);
        res.verdict = Some(if res.feasible { Verdict::Feasible } else { Verdict::Undecided });
        res
    } else {
        decide(&mut ctx, solved, mode, skipped)?
    };
    res.notes.extend(merged_note);
    attach_history(&mut res, history);
    res.total_time_s = t_setup.elapsed().as_secs_f64();
    Ok(res)
}

/// The merged NLP's start from a sequential solution: its trajectories,
/// meshes and descent parameters, phase after phase.
fn merged_start(solved: &[Solved]) -> (Vec<PhaseTrajectory>, Mesh, Statics) {
    let guesses = solved.iter().flat_map(Solved::trajectories).collect();
    let mesh = solved.iter().flat_map(Solved::mesh).collect();
    (guesses, mesh, solved[0].params())
}

/// Puts a solve's mesh passes into its results file, with
/// `solver.iterations` their sum: every pass of every NLP the answer took
/// (docs/results.md), where [`results`] sees only the NLPs reported.
pub fn attach_history(res: &mut Results, history: Vec<MeshPass>) {
    if let Some(st) = res.solver.as_mut() {
        st.iterations = history.iter().map(|m| m.iterations).sum();
    }
    res.mesh_history = history;
}

/// What the verdict's further solves need.
struct Ctx<'a, 'b> {
    problem: &'a Problem,
    observer: &'b mut dyn Observer,
    refine: Option<&'a RefineSpec>,
    history: &'b mut Vec<MeshPass>,
    budget: &'b mut Budget,
    law: &'a GuessLaw,
}

impl Ctx<'_, '_> {
    /// Solves the NLP of `kinds` in `formulation` from trajectories (or,
    /// when they are too far from the dynamics, from the guess law).
    fn resolve(
        &mut self,
        from: &Solved,
        start: Option<LandingStart>,
        formulation: Formulation,
        stage: usize,
    ) -> Result<Solved, CollocationError> {
        // The failing solve's last iterate first, unless it is far from
        // meeting the dynamics: then the guess law's flight, which meets
        // them. A minimum-violation solve that does not converge from one
        // start is tried from the other: on the thesis grid each of the two
        // ran away where the other converged.
        let iterate_first = from.report.constraint_violation <= ITERATE_VIOLATION_MAX;
        let mut best = self.solve_from(from, start, formulation, stage, iterate_first)?;
        if formulation == Formulation::Elastic && !converged(&best.report.status) && self.budget.remaining > 0
        {
            let other = self.solve_from(from, start, formulation, stage, !iterate_first)?;
            if converged(&other.report.status)
                || other.report.constraint_violation < best.report.constraint_violation
            {
                best = other;
            }
        }
        Ok(best)
    }

    /// One further solve of `from`'s NLP from one of the two starts.
    fn solve_from(
        &mut self,
        from: &Solved,
        start: Option<LandingStart>,
        formulation: Formulation,
        stage: usize,
        use_iterate: bool,
    ) -> Result<Solved, CollocationError> {
        let (guesses, mesh, params) = self.start_from(from, start, use_iterate)?;
        self.refined(&from.transcribed.kinds, mesh, start, guesses, params, stage, formulation, false)
    }

    /// [`solve_refined`] with this solve's problem, log, refinement,
    /// history and budget, giving up on stalled passes when
    /// `give_up_stalled`.
    #[allow(clippy::too_many_arguments)]
    fn refined(
        &mut self,
        kinds: &[PhaseKind],
        mesh: Mesh,
        start: Option<LandingStart>,
        guesses: Vec<PhaseTrajectory>,
        params: Statics,
        stage: usize,
        formulation: Formulation,
        give_up_stalled: bool,
    ) -> Result<Solved, CollocationError> {
        solve_refined(
            self.problem,
            kinds,
            mesh,
            start,
            guesses,
            params,
            self.observer,
            self.refine,
            stage,
            self.history,
            self.budget,
            formulation,
            give_up_stalled,
            None,
        )
    }

    /// [`Ctx::refined`] on the merged NLP, its landing linked to the
    /// descent's touchdown.
    fn refined_merged(
        &mut self,
        mesh: Mesh,
        guesses: Vec<PhaseTrajectory>,
        params: Statics,
        stage: usize,
        formulation: Formulation,
        give_up_stalled: bool,
    ) -> Result<Solved, CollocationError> {
        let start = Some(LandingStart::Linked);
        self.refined(&MERGED, mesh, start, guesses, params, stage, formulation, give_up_stalled)
    }

    /// Refines a sequential solution solved on its first mesh only to
    /// its own verdict: the descent on from that pass (as if it had not
    /// stopped), then the landing from its touchdown.
    fn refine_sequential(
        &mut self,
        first: Solved,
        landing_mesh: Mesh,
    ) -> Result<Vec<Solved>, CollocationError> {
        let (mesh, guesses, params) = (first.mesh(), first.trajectories(), first.params());
        let descent = solve_refined(
            self.problem,
            &DESCENT,
            mesh,
            None,
            guesses,
            params,
            self.observer,
            self.refine,
            0,
            self.history,
            self.budget,
            Formulation::Original,
            false,
            Some(first),
        )?;
        let x_d = descent.after_touchdown(self.problem);
        let phases = self.law.fly_landing(&self.problem.model, 0.0, &x_d).map_err(CollocationError::Guess)?;
        let landing = self.refined(
            &LANDING,
            landing_mesh,
            Some(LandingStart::Fixed(x_d)),
            phases.iter().map(sim_to_guess).collect(),
            Statics::default(),
            1,
            Formulation::Original,
            false,
        )?;
        Ok(vec![descent, landing])
    }

    /// A start for a further solve of `from`'s NLP: its last iterate, or
    /// the guess law's flight on its mesh.
    #[allow(clippy::type_complexity)]
    fn start_from(
        &self,
        from: &Solved,
        start: Option<LandingStart>,
        use_iterate: bool,
    ) -> Result<(Vec<PhaseTrajectory>, Mesh, Statics), CollocationError> {
        if use_iterate {
            return Ok((from.trajectories(), from.mesh(), from.params()));
        }
        let kinds = &from.transcribed.kinds;
        let phases = match start {
            Some(LandingStart::Fixed(x_d)) => {
                self.law.fly_landing(&self.problem.model, 0.0, &x_d).map_err(CollocationError::Guess)?
            }
            _ => self.law.fly_problem(self.problem).map_err(CollocationError::Guess)?.phases,
        };
        let skip = if kinds[0] == PhaseKind::Derotation && phases.len() == 4 { 2 } else { 0 };
        let g: Vec<PhaseTrajectory> = phases.iter().skip(skip).take(kinds.len()).map(sim_to_guess).collect();
        Ok((g, from.mesh(), Statics { descent: None, design: from.params().design }))
    }
}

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

/// The verdict: `feasible` when the problem's solution verifies; otherwise
/// the minimum-violation problem of each unverified part, `infeasible` when
/// it verifies with a slack beyond its tolerance (the violations are the
/// answer), the original re-solved from it when every slack is within
/// tolerance, and `undecided` when no solve verifies.
fn decide(
    ctx: &mut Ctx,
    solved: Vec<Solved>,
    mode: Mode,
    skipped: Vec<String>,
) -> Result<Results, CollocationError> {
    let problem = ctx.problem;
    let mut original = results(problem, &solved);
    let elastic = |s: &Solved| s.transcribed.formulation == Formulation::Elastic;
    if solved.iter().all(|s| !elastic(s) && s.feasible(problem)) {
        original.verdict = Some(Verdict::Feasible);
        return Ok(original);
    }
    original.feasible = false;
    original.verdict = Some(Verdict::Undecided);
    let why_original: Vec<String> = skipped
        .into_iter()
        .chain(solved.iter().filter(|s| !elastic(s) && !s.feasible(problem)).map(|s| why(s, problem)))
        .collect();
    // The minimum-violation problem of every part that did not verify; a
    // sequential landing after an elastic descent starts from its touchdown.
    let mut parts: Vec<Solved> = Vec::new();
    let mut elastic_failed: Option<String> = None;
    let mut moved = false;
    for (i, s) in solved.into_iter().enumerate() {
        let mut start = landing_start(&s);
        let mut s = s;
        if mode == Mode::Sequential && i == 1 && moved {
            start = Some(LandingStart::Fixed(parts[0].after_touchdown(problem)));
            s = ctx.resolve(&s, start, Formulation::Original, 5 + i)?;
        }
        if !elastic(&s) && s.feasible(problem) {
            parts.push(s);
            continue;
        }
        // A part solved in its minimum-violation form already is its own.
        let el =
            if elastic(&s) { s } else { ctx.resolve(&s, start, Formulation::Elastic, ELASTIC_STAGE + i)? };
        if !el.feasible(problem) {
            elastic_failed.get_or_insert_with(|| why(&el, problem));
        }
        moved = true;
        parts.push(el);
    }
    if let Some(e) = elastic_failed {
        original.notes.push(format!(
            "undecided: the problem did not verify ({}), and neither did its minimum-violation form ({e})",
            why_original.join("; ")
        ));
        return Ok(original);
    }
    let limits = &problem.file.limits;
    let violations: Vec<_> = parts
        .iter()
        .flat_map(|p| p.transcribed.slack_values(&p.report.x))
        .filter(|&(l, v)| l.violated(v))
        .map(|(l, v)| l.violation(v, limits))
        .collect();
    if violations.is_empty() {
        // Every limit can be met: the problem itself, started from the
        // minimum-violation optimum, gives the verdict.
        let mut again: Vec<Option<Solved>> = Vec::with_capacity(parts.len());
        for p in &parts {
            again.push(if p.transcribed.formulation == Formulation::Elastic {
                Some(ctx.resolve(p, landing_start(p), Formulation::Original, 7 + again.len())?)
            } else {
                None
            });
        }
        if again.iter().zip(&parts).all(|(a, p)| a.as_ref().unwrap_or(p).feasible(problem)) {
            let list: Vec<Solved> = again.into_iter().zip(parts).map(|(a, p)| a.unwrap_or(p)).collect();
            let mut res = results(problem, &list);
            res.verdict = Some(Verdict::Feasible);
            res.notes.push("feasible when started from the minimum-violation solution".into());
            return Ok(res);
        }
        // The minimum-violation solution itself verified and meets every
        // limit within the constraints' tolerance: it is a landing this
        // vehicle can fly (the rule of a feasible verdict), though not the
        // problem's optimum. Its objective is the problem's own cost there.
        let w: Vec<String> =
            again.iter().flatten().filter(|s| !s.feasible(problem)).map(|s| why(s, problem)).collect();
        let mut cost = 0.0;
        for p in &parts {
            cost += original_objective(problem, p)?;
        }
        let mut res = results(problem, &parts);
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
        return Ok(res);
    }
    let mut res = results(problem, &parts);
    res.feasible = false;
    res.verdict = Some(Verdict::Infeasible);
    let list: Vec<String> = violations.iter().map(crate::report::violation_text).collect();
    res.notes.push(format!(
        "no feasible landing found; the nearest found violates: {} (a local optimum of the minimum-violation \
         problem, not a proof that no landing exists; the problem itself did not verify: {})",
        list.join("; "),
        why_original.join("; ")
    ));
    res.violations = violations;
    Ok(res)
}

/// The problem's own objective (the original formulation's cost) at a
/// solved NLP's trajectory, on its mesh.
pub fn original_objective(problem: &Problem, s: &Solved) -> Result<f64, CollocationError> {
    if s.transcribed.formulation == Formulation::Original {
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
pub fn why(s: &Solved, problem: &Problem) -> String {
    let local = s.checks.iter().map(|c| c.max_local_error).fold(0.0, f64::max);
    let what =
        if s.transcribed.formulation == Formulation::Elastic { "minimum-violation" } else { "problem" };
    let mut reasons = Vec::new();
    if s.report.status == Status::MaximumWallTimeExceeded {
        reasons.push("stopped by the opt-in wall-clock limit solver.max_wall_time_s".into());
    } else if !s.report.status.is_success() {
        reasons.push(format!("IPOPT {}", s.report.status));
    }
    if s.report.constraint_violation > crate::report::VIOLATION_TOLERANCE {
        reasons.push(format!("constraint violation {:.1e}", s.report.constraint_violation));
    }
    if local > crate::report::LOCAL_TOLERANCE {
        reasons.push(format!("local error {local:.1e}"));
    }
    let dense = s.checks.iter().flat_map(|c| c.dense.first()).chain(s.events.first());
    if let Some(f) = dense.max_by(|a, b| a.scaled.total_cmp(&b.scaled)) {
        if f.scaled > crate::report::DENSE_TOLERANCE {
            reasons.push(format!(
                "{} exceeded by {:.3e} {} between the nodes or at its event ({} interval {}, t = {:.2} s)",
                f.constraint, f.amount, f.unit, f.phase, f.interval, f.time_s
            ));
        }
    }
    if reasons.is_empty() && !s.feasible(problem) {
        reasons.push("outside the aerodynamic data".into());
    }
    format!(
        "{what} {}: {}",
        s.transcribed.kinds.iter().map(|k| k.name()).collect::<Vec<_>>().join("+"),
        reasons.join(", ")
    )
}

/// A status after which a finer mesh can help: the solve converged, if
/// only to IPOPT's acceptable tolerances.
fn converged(status: &Status) -> bool {
    status.is_success() || *status == Status::SolvedToAcceptableLevel
}

fn worst(name: &str, index: usize, quantity: &str, value: f64) -> WorstEntry {
    WorstEntry { phase: name.into(), index, quantity: quantity.into(), value }
}

/// Assembles the results file of one or more solved NLPs (in order).
pub fn results(problem: &Problem, solved: &[Solved]) -> Results {
    let mut stats = SolverStats::default();
    let mut statuses = Vec::new();
    let mut objective = 0.0;
    let mut t_offset = 0.0;
    let mut parameters = BTreeMap::new();
    let mut trajectories: Vec<(PhaseKind, Vec<f64>, PhaseTrajectory)> = Vec::new();
    for s in solved {
        let r = &s.report;
        statuses.push(r.status.clone());
        stats.iterations += r.iterations as i64;
        stats.wall_time_s += r.wall_time_s;
        stats.eval_time_s += r.eval_time_s;
        stats.setup_time_s += s.setup_s;
        stats.constraint_violation = stats.constraint_violation.max(r.constraint_violation);
        stats.variables += r.x.len();
        stats.constraints += r.g.len();
        for (k, v) in [
            ("objective", r.counts.objective),
            ("gradient", r.counts.gradient),
            ("constraints", r.counts.constraints),
            ("jacobian", r.counts.jacobian),
            ("hessian", r.counts.hessian),
            ("failed", r.counts.failed),
        ] {
            *stats.evaluations.entry(k.into()).or_insert(0) += v;
        }
        objective += r.objective / s.transcribed.nlp.objective_scale;
        if let Some([g0, hf]) = s.params().descent {
            parameters.insert("gamma0_deg".to_string(), g0.to_degrees());
            parameters.insert("h_flare_m".to_string(), hf);
        }
        if let (Some(v), Some(g)) = (s.params().design, &problem.design) {
            parameters.insert(g.design.param.field().to_string(), v);
        }
        for (traj, kind) in s.trajectories().into_iter().zip(&s.transcribed.kinds) {
            let t: Vec<f64> = traj.t.iter().map(|x| t_offset + x * traj.duration).collect();
            t_offset += traj.duration;
            trajectories.push((*kind, t, traj));
        }
    }
    let samples: Vec<Samples> =
        trajectories.iter().map(|(k, t, tr)| Samples { kind: *k, t, x: &tr.x, u: &tr.u }).collect();
    let mut res = report::results(problem, Method::Collocation, &samples);
    // The builder judged the data excursion; the re-integration adds the rest.
    let mut ver = res.verification.take().unwrap_or_default();
    for c in solved.iter().flat_map(|s| &s.checks) {
        if c.max_local_error >= ver.max_local_error {
            ver.max_local_error = c.max_local_error;
            ver.worst_local = worst(&c.name, c.worst_interval, &c.worst_state, c.max_local_error);
        }
        ver.drift.insert(c.name.clone(), c.drift);
        ver.dense.extend(c.dense.iter().cloned());
        if c.resimulated_violation >= ver.resimulated_violation {
            ver.resimulated_violation = c.resimulated_violation;
            ver.worst_resimulated =
                worst(&c.name, c.worst_resimulated.0, &c.worst_resimulated.1, c.resimulated_violation);
        }
    }
    ver.events = solved.iter().flat_map(|s| s.events.iter().cloned()).collect();
    ver.dense.sort_by(|a, b| b.scaled.total_cmp(&a.scaled));
    ver.events.sort_by(|a, b| b.scaled.total_cmp(&a.scaled));
    ver.dense_violation = ver.dense.first().map_or(0.0, |f| f.scaled);
    ver.event_violation = ver.events.first().map_or(0.0, |f| f.scaled);
    ver.dense_tolerance = report::DENSE_TOLERANCE;
    ver.max_constraint_violation = stats.constraint_violation;
    stats.objective = objective;
    stats.status = statuses.into_iter().find(|s| !s.is_success()).unwrap_or(Status::SolveSucceeded);
    res.status = stats.status.clone();
    res.objective = Some(objective);
    res.feasible = solved.iter().all(|s| s.feasible(problem));
    res.parameters = parameters;
    res.solver = Some(stats);
    res.verification = Some(ver);
    res
}
