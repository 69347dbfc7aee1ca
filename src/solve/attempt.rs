//! One NLP attempt: the request built into an NLP, solved by IPOPT under
//! the guard (warm from the previous pass when there is one, cold
//! otherwise, and once more with the adaptive barrier update when the
//! monotone one fails), then verified by re-integration. The verdict of
//! the verification is computed here, once, when the [`Solved`] is built.

use super::guard::{Budget, Guard, Trip, WARM_START_INF_DU};
use super::{CollocationError, Iterations, Request, Solve};
use crate::io::problem::Problem;
use crate::io::results::{Finding, IpoptCode, Status, Stop};
use crate::ipopt::{IterationSink, MuStrategy, OptionValue, Options, SolveReport, Solver, WarmStart};
use crate::model::dynamics::{PhaseKind, AIR_NX, DEROT_NX};
use crate::ocp::{build, Formulation, Mesh, Statics, Transcribed};
use crate::report::{self, Samples};
use crate::sim::SimError;
use crate::transcription::phase::PhaseTrajectory;
use crate::transcription::trajectory::{Multipliers, Proximal, TrajectoryNlp};
use crate::transcription::verify::{verify_events, verify_phase, PhaseCheck, FINDING_FLOOR};
use std::time::Instant;

/// The worst interval of a pass (refinement's measure: its local error or
/// its violation between the nodes) below which the next warm pass of the
/// problem itself counts as starting close, and starts at
/// `solver.fine_mu_init` (docs/model.md, "Warm passes").
pub const FINE_START_ERROR: f64 = 1e-2;

/// The floor of the carried bound multipliers in a warm pass
/// (`warm_start_mult_bound_push`; IPOPT's own default).
pub const WARM_MULT_FLOOR: f64 = 1e-3;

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
    /// Verified feasible ([`report::verified`]), judged when it was built.
    pub verified: bool,
}

impl Solved {
    /// A solved NLP, verified: its re-integration checks `checks` and
    /// `events` and the aerodynamic data of `problem` judge it.
    pub fn new(
        problem: &Problem,
        transcribed: Transcribed,
        report: SolveReport,
        setup_s: f64,
        checks: Vec<PhaseCheck>,
        events: Vec<Finding>,
    ) -> Self {
        let mut s = Solved { transcribed, report, setup_s, checks, events, verified: false };
        let local = s.max_local_error();
        let traj = s.trajectories();
        let samples: Vec<Samples> = traj
            .iter()
            .zip(&s.transcribed.kinds)
            .map(|(tr, &kind)| Samples { kind, t: &tr.t, x: &tr.x, u: &tr.u })
            .collect();
        let (outside, _) = report::outside_data(problem, &samples);
        s.verified =
            report::verified(&s.report.status, s.report.constraint_violation, local, s.dense(), outside);
        s
    }

    /// The solved trajectory of every phase.
    pub fn trajectories(&self) -> Vec<PhaseTrajectory> {
        self.transcribed.nlp.phases.iter().map(|ph| ph.extract(&self.report.x)).collect()
    }

    /// The mesh (interval fractions per phase) this NLP was solved on.
    pub fn mesh(&self) -> Mesh {
        self.transcribed.nlp.phases.iter().map(|ph| ph.spec().fractions.clone()).collect()
    }

    /// In the minimum-violation form.
    pub fn elastic(&self) -> bool {
        self.transcribed.formulation == Formulation::Elastic
    }

    /// The worst local re-integration error of any phase, in the states'
    /// scales.
    pub fn max_local_error(&self) -> f64 {
        self.checks.iter().map(|c| c.max_local_error).fold(0.0, f64::max)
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
        if e <= FINDING_FLOOR {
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
    pub fn after_touchdown(&self, problem: &Problem) -> [f64; DEROT_NX] {
        let traj = self.trajectories();
        let flare = self.transcribed.kinds.iter().position(|&k| k == PhaseKind::Flare);
        let last = flare.and_then(|i| traj.get(i)).and_then(|t| t.x.last()).cloned().unwrap_or_default();
        let td: [f64; AIR_NX] = std::array::from_fn(|i| last.get(i).copied().unwrap_or(0.0));
        problem.model.after_impact(&td)
    }

    /// The static parameters' values: gamma0 (rad) and h_flare (m) if the
    /// NLP has a glide, the design variable if it has one.
    pub fn params(&self) -> Statics {
        let nlp = &self.transcribed.nlp;
        let v = |k: usize| self.report.x[nlp.param_index(k)] * nlp.params[k].scale;
        let p = &self.transcribed.params;
        let descent = p.gamma0.zip(p.h_flare).map(|(g, h)| [v(g), v(h)]);
        Statics { descent, design: p.design.map(v) }
    }
}

/// IPOPT's options for a warm pass: a small barrier parameter, no push off
/// the bounds (unless the file says otherwise), and IPOPT's own floor on
/// the carried bound multipliers. A variable or slack that sits on its
/// bound at the new mesh's start with a carried multiplier near zero (a
/// new point, a limit inactive before) asks the first Newton step for a
/// move of about mu / z off that bound; a lower floor lets the fraction to
/// the boundary cut that step to nothing (docs/problem-file.md, "The
/// multipliers' floor").
fn warm_options(options: &Options, mu_init: f64) -> Options {
    let mut warm = options.clone();
    for (k, v) in [
        ("mu_init", mu_init),
        ("warm_start_bound_push", 1e-9),
        ("warm_start_bound_frac", 1e-9),
        ("warm_start_slack_bound_push", 1e-9),
        ("warm_start_slack_bound_frac", 1e-9),
        ("warm_start_mult_bound_push", WARM_MULT_FLOOR),
    ] {
        warm.raw.entry(k.into()).or_insert(OptionValue::Num(v));
    }
    warm
}

/// One IPOPT run under a fresh guard spending `budget`; the guard's stop,
/// if any, becomes the status, and whether it refused the warm start is
/// returned beside.
fn run_ipopt(
    options: Options,
    nlp: &mut TrajectoryNlp,
    sink: &mut dyn IterationSink,
    budget: &mut Budget,
    warm: Option<&WarmStart>,
) -> Result<(SolveReport, bool), CollocationError> {
    let mut guard = Guard::new(sink, budget);
    guard.start_limit = warm.map(|_| WARM_START_INF_DU);
    let mut report = Solver::new(options).solve_warm(nlp, &mut guard, warm)?;
    let bad_start = match guard.stopped {
        Some(Trip::Stop(stop)) => {
            report.status = Status::Stopped(stop);
            false
        }
        Some(Trip::BadStart) => true,
        None => false,
    };
    Ok((report, bad_start))
}

impl Solve<'_> {
    /// Builds the NLP of `req`, solves it and verifies it, spending
    /// iterations from the solve's budget. `warm` is the previous pass,
    /// whose point and multipliers start this one; `proximal` adds the
    /// proximal term centred on the start.
    pub fn attempt(
        &mut self,
        req: &Request,
        warm: Option<&Solved>,
        proximal: bool,
    ) -> Result<Solved, CollocationError> {
        let problem = self.problem;
        let t0 = Instant::now();
        let mut transcribed =
            build(problem, &req.kinds, &req.mesh, req.start, &req.guesses, req.params, req.formulation)?;
        // A proximal term centred on the pass's start (a pass after the
        // first starts from the last one's solution) gives the directions
        // in which the objective is flat a curvature of their own
        // (docs/problem-file.md, "The proximal terms").
        let w = match req.formulation {
            Formulation::Elastic => problem.file.solver.elastic_proximal,
            Formulation::Original => problem.file.solver.proximal,
        };
        if proximal && w > 0.0 {
            let slack_vars: Vec<usize> =
                transcribed.params.slacks.iter().map(|&(_, k)| transcribed.nlp.param_index(k)).collect();
            let n = transcribed.nlp.x0.len();
            transcribed.nlp.proximal = Some(Proximal {
                weight: w,
                center: transcribed.nlp.x0.clone(),
                vars: (0..n).filter(|v| !slack_vars.contains(v)).collect(),
            });
        }
        let setup_s = t0.elapsed().as_secs_f64();
        let options = problem.file.solver.clone();
        // A pass that starts from the previous pass's solution also starts
        // from its multipliers, carried onto the new mesh.
        let warm_start = warm.map(|prev| {
            let old = Multipliers {
                lambda: prev.report.lambda.clone(),
                z_lower: prev.report.z_lower.clone(),
                z_upper: prev.report.z_upper.clone(),
            };
            let m = transcribed.nlp.carry_multipliers(&prev.transcribed.nlp, &old);
            WarmStart { lambda: m.lambda, z_lower: m.z_lower, z_upper: m.z_upper }
        });
        // A pass of the problem itself whose start was already close
        // restarts where a converged pass ends; one after a coarse pass,
        // whose point moves far, restarts higher.
        let close = warm.is_some_and(|prev| {
            req.formulation == Formulation::Original
                && prev.interval_errors().iter().flatten().all(|&e| e <= FINE_START_ERROR)
        });
        let warm_opts =
            warm_options(&options, if close { options.fine_mu_init } else { options.warm_mu_init });
        // A minimum-violation solve starts feasible in everything but the
        // dynamics (each slack at its guess's violation); its barrier start
        // is a setting of its own.
        let mut cold = options.clone();
        if req.formulation == Formulation::Elastic {
            cold.raw.entry("mu_init".into()).or_insert(OptionValue::Num(options.elastic_mu_init));
        }
        let mut sink = Iterations(&mut *self.observer);
        let budget = &mut self.budget;
        let nlp = &mut transcribed.nlp;
        let mut report = match &warm_start {
            Some(w) => match run_ipopt(warm_opts, nlp, &mut sink, budget, Some(w))? {
                // The carried multipliers do not fit the new mesh: start
                // cold from the same point.
                (_, true) => run_ipopt(cold.clone(), nlp, &mut sink, budget, None)?.0,
                (report, false) => report,
            },
            None => run_ipopt(cold.clone(), nlp, &mut sink, budget, None)?.0,
        };
        // The monotone barrier update is the default; when it fails, one
        // retry from the same guess with the adaptive update, guarded the
        // same way. Local infeasibility is IPOPT's own certificate that the
        // limits cannot be met from here: the minimum-violation form
        // answers that case, not a second barrier strategy.
        let hopeless = matches!(
            report.status,
            Status::Ipopt(IpoptCode::UserRequestedStop | IpoptCode::InfeasibleProblemDetected)
                | Status::Stopped(Stop::MaximumWallTimeExceeded | Stop::IterationBudgetExhausted)
        );
        if !report.status.is_success() && !hopeless && options.mu_strategy == MuStrategy::Monotone {
            let adaptive = Options { mu_strategy: MuStrategy::Adaptive, ..cold };
            let (second, _) = run_ipopt(adaptive, nlp, &mut sink, budget, None)?;
            let first_stopped = matches!(report.status, Status::Stopped(Stop::Cycled | Stop::Stalled));
            if second.status.is_success()
                || (first_stopped && second.status != Status::Stopped(Stop::Diverged))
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
        Ok(Solved::new(problem, transcribed, report, setup_s, checks, events))
    }
}
