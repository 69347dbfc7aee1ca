//! The guard between IPOPT and the caller's iteration log: it passes every
//! iteration on and stops a solve that can no longer succeed, with the
//! reason as the solve's status.
//!
//! - **Cycle**: the iterate alternates between a few points. Seen at kinks
//!   of the model: two points whose objectives differ by 1e-6 relative
//!   recur to 1e-10 every second iteration, the dual infeasibility
//!   alternating with them, for thousands of iterations. Detected when, for
//!   a period `p` of 2 to 4, every objective of the last `CYCLE_RUN`
//!   iterations repeats the one `p` before it to `1e-9` relative while
//!   differing from the one just before it by a thousand times more, and
//!   the dual infeasibility repeats to 5 %. Status `cycled`.
//! - **Stall**: the optimality error (the largest of the primal and dual
//!   infeasibilities and the barrier parameter) has not improved by 1 % in
//!   `STALL_ITERATIONS` iterations. Status `stalled`.
//! - **Divergence**: the barrier parameter exceeds `MU_DIVERGED` (1e6).
//!   The monotone update never raises it above its start (0.1); the
//!   adaptive one can, after a failed attempt, and there MUMPS' delayed
//!   pivots make single iterations take minutes. Status `diverged`. The
//!   primal infeasibility is not judged: sound minimum-violation solves
//!   pass through transients of many times their start.
//! - **Budget**: the iterations of every attempt and pass of one solve
//!   share a budget (`solver.iteration_budget`); when it is spent the solve
//!   stops. Status `iteration_budget_exhausted`.
//!
//! - **Bad warm start**: with [`Guard::start_limit`] set (a pass started
//!   from the previous pass's point and multipliers), a dual infeasibility
//!   above it at iteration 0 stops the attempt before it spends an
//!   iteration, for a cold start from the same point: multipliers carried
//!   from a coarse mesh can start a pass so far from dual feasibility that
//!   a cold start is cheaper (docs/model.md, "Warm passes").
//!
//! All of them count iterations, never seconds, so the same input stops at
//! the same iterate on an idle or a loaded machine.

use crate::io::results::Stop;
use crate::ipopt::{Flow, Iteration, IterationSink};

/// Iterations without 1 % progress that make a stall.
pub const STALL_ITERATIONS: usize = 300;
/// A barrier parameter above this means the iterate is lost.
pub const MU_DIVERGED: f64 = 1e6;
/// The largest dual infeasibility of a warm start (see the module docs).
pub const WARM_START_INF_DU: f64 = 1e6;
/// Consecutive iterations that must repeat an earlier one to make a cycle.
pub const CYCLE_RUN: usize = 30;

/// The iterations a solve may still spend, shared by its attempts and
/// passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Budget {
    /// Iterations left.
    pub remaining: usize,
}

/// Why the guard stopped an attempt.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trip {
    /// One of the rules of the module docs; the attempt ends with it as
    /// its status.
    Stop(Stop),
    /// A warm start beyond [`Guard::start_limit`]; the caller starts cold.
    BadStart,
}

/// Guards one attempt (see the module docs).
pub struct Guard<'a> {
    inner: &'a mut dyn IterationSink,
    budget: &'a mut Budget,
    best: f64,
    since: usize,
    recent: Vec<(f64, f64)>,
    repeating: usize,
    /// Why it stopped the attempt, if it did.
    pub stopped: Option<Trip>,
    /// Largest dual infeasibility a start may have (iteration 0).
    pub start_limit: Option<f64>,
}

impl<'a> Guard<'a> {
    /// A guard passing the log on to `inner` and spending `budget`.
    pub fn new(inner: &'a mut dyn IterationSink, budget: &'a mut Budget) -> Self {
        Guard {
            inner,
            budget,
            best: f64::INFINITY,
            since: 0,
            recent: Vec::new(),
            repeating: 0,
            stopped: None,
            start_limit: None,
        }
    }

    fn cycling(&mut self, it: &Iteration) -> bool {
        self.recent.push((it.objective, it.inf_du));
        if self.recent.len() > 5 {
            self.recent.remove(0);
        }
        let n = self.recent.len();
        let (f, du) = self.recent[n - 1];
        let repeats = (2..=4).filter(|&p| p < n).any(|p| {
            let (fp, dup) = self.recent[n - 1 - p];
            let step = (f - self.recent[n - 2].0).abs();
            let back = (f - fp).abs();
            back <= 1e-9 * f.abs().max(1.0) && step >= 1e3 * back && (du - dup).abs() <= 0.05 * du
        });
        self.repeating = if repeats { self.repeating + 1 } else { 0 };
        self.repeating >= CYCLE_RUN
    }
}

impl IterationSink for Guard<'_> {
    fn iteration(&mut self, it: &Iteration) -> Flow {
        if it.iter == 0 && self.start_limit.is_some_and(|limit| it.inf_du.is_nan() || it.inf_du > limit) {
            self.stopped = Some(Trip::BadStart);
            return Flow::Stop;
        }
        if self.budget.remaining == 0 {
            self.stopped = Some(Trip::Stop(Stop::IterationBudgetExhausted));
            return Flow::Stop;
        }
        self.budget.remaining -= 1;
        if it.mu > MU_DIVERGED {
            self.stopped = Some(Trip::Stop(Stop::Diverged));
            return Flow::Stop;
        }
        if self.cycling(it) {
            self.stopped = Some(Trip::Stop(Stop::Cycled));
            return Flow::Stop;
        }
        let err = it.inf_pr.max(it.inf_du).max(it.mu);
        if err < 0.99 * self.best {
            self.best = err;
            self.since = 0;
        } else {
            self.since += 1;
        }
        if self.since >= STALL_ITERATIONS {
            self.stopped = Some(Trip::Stop(Stop::Stalled));
            return Flow::Stop;
        }
        self.inner.iteration(it)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ipopt::Quiet;

    fn it(iter: i32, objective: f64, inf_pr: f64, inf_du: f64) -> Iteration {
        Iteration {
            iter,
            restoration: false,
            objective,
            inf_pr,
            inf_du,
            mu: 1.8e-6,
            d_norm: 0.0,
            regularization: 0.0,
            alpha_du: 1.0,
            alpha_pr: 1.0,
            ls_trials: 1,
        }
    }

    /// Feeds iterations until the guard stops; returns where and why.
    fn run(mut next: impl FnMut(i32) -> Iteration, budget: usize) -> (i32, Option<Trip>) {
        let mut quiet = Quiet;
        let mut b = Budget { remaining: budget };
        let mut g = Guard::new(&mut quiet, &mut b);
        for k in 0..100_000 {
            if g.iteration(&next(k)) == Flow::Stop {
                return (k, g.stopped);
            }
        }
        (100_000, None)
    }

    #[test]
    fn the_two_point_cycle_of_a_kink_is_stopped_at_once() {
        // The signature seen in the thesis sweep: two objectives 1.3e-6
        // apart drifting by 1e-9 per cycle, the dual infeasibility
        // alternating between 0.138 and 0.124.
        let (k, why) = run(
            |k| {
                let drift = 1e-9 * f64::from(k / 2);
                if k % 2 == 0 {
                    it(k, 8.5253539406 + drift, 1.96e-6, 0.138)
                } else {
                    it(k, 8.5253558747 + drift, 1.97e-6, 0.124)
                }
            },
            10_000,
        );
        assert_eq!(why, Some(Trip::Stop(Stop::Cycled)));
        assert!(k < 40, "stopped after {k} iterations");
    }

    #[test]
    fn a_warm_start_beyond_the_limit_stops_before_spending_an_iteration() {
        for (inf_du, stops) in [(1e8, true), (f64::NAN, true), (5e5, false)] {
            let mut quiet = Quiet;
            let mut b = Budget { remaining: 10 };
            let mut g = Guard::new(&mut quiet, &mut b);
            g.start_limit = Some(WARM_START_INF_DU);
            let flow = g.iteration(&it(0, 1.0, 0.8, inf_du));
            assert_eq!(flow == Flow::Stop, stops, "inf_du {inf_du}");
            assert_eq!(g.stopped == Some(Trip::BadStart), stops);
            // A later iteration is never judged by the start's rule.
            if !stops {
                assert_eq!(g.iteration(&it(1, 1.0, 0.8, 1e9)), Flow::Continue);
            }
            drop(g);
            assert_eq!(b.remaining, if stops { 10 } else { 8 }, "the stopped start spent nothing");
        }
        // Without the limit (a cold start) the same iterate goes on.
        let (k, why) = run(|k| it(k, 1.0, 0.8, if k == 0 { 1e8 } else { 1e-3 }), 5);
        assert_eq!((k, why), (5, Some(Trip::Stop(Stop::IterationBudgetExhausted))));
    }

    #[test]
    fn a_slow_but_steady_convergence_is_neither_a_cycle_nor_a_stall() {
        // Linear convergence at a rate of 0.985 per iteration.
        let (k, why) = run(|k| it(k, 1.0 + 0.985f64.powi(k), 1e-8, 0.985f64.powi(k)), 600);
        assert_eq!(
            (k, why),
            (600, Some(Trip::Stop(Stop::IterationBudgetExhausted))),
            "ran out of budget, not of patience"
        );
    }

    #[test]
    fn a_runaway_barrier_parameter_stops_the_solve() {
        // The adaptive retry's barrier parameter on the thesis grid: 1, then
        // 7.9e6 at the next iteration.
        let (k, why) =
            run(|k| Iteration { mu: if k == 0 { 1.0 } else { 7.9e6 }, ..it(k, 26.4, 1.55, 1.5e4) }, 10_000);
        assert_eq!((k, why), (1, Some(Trip::Stop(Stop::Diverged))));
    }

    #[test]
    fn a_transient_primal_infeasibility_is_not_a_divergence() {
        // From 1e-8 up to 20 within a few iterations, then converging: a
        // sound minimum-violation solve of the baseline descent does so.
        let pr = |k: i32| {
            if k < 3 {
                1e-8
            } else if k < 10 {
                20.0
            } else {
                20.0 * 0.5f64.powi(k - 9)
            }
        };
        let (k, why) = run(|k| it(k, 1.0 + 0.5f64.powi(k), pr(k), 0.5f64.powi(k)), 200);
        assert_eq!((k, why), (200, Some(Trip::Stop(Stop::IterationBudgetExhausted))));
    }

    #[test]
    fn no_progress_is_a_stall() {
        // A noisy plateau: neither a cycle nor progress.
        let (k, why) = run(
            |k| it(k, 2.0 + 1e-3 * f64::from((k * 7919) % 13), 1e-9, 0.1 + 1e-3 * f64::from(k % 5)),
            10_000,
        );
        assert_eq!(why, Some(Trip::Stop(Stop::Stalled)));
        assert_eq!(k as usize, STALL_ITERATIONS);
    }
}
