//! The robust requirement: the smallest wing area or lift factor (the
//! largest mass) with which the vehicle lands with probability at least
//! `P` under the problem's dispersions, "at least" meaning the lower bound
//! of the Clopper–Pearson interval at the run's confidence.
//!
//! Each trial value is a plan (the problem at that value solved with the
//! plan's margins), its tracker, and up to N flights of samples 0..N of
//! one seed: the same worlds at every value (common random numbers), so
//! that the estimate moves with the parameter and not with the draws.
//!
//! **Bracketing.** The first trial is the nominal requirement itself
//! (below it no plan lands). Each next trial is `ratio` times further
//! toward the favourable end of the range (the larger wing, the smaller
//! mass), the last one at that end; the first that passes closes the
//! bracket with the last that did not. When none passes up to the end,
//! the point is `not_reached` and the best trial is reported.
//!
//! **Stop rule.** The bracket is bisected (at its midpoint) until its
//! width is below `tolerance` times its passing end; the answer is the
//! passing end. A trial stops flying once more flights have failed than
//! the probability allows in all N: it cannot pass, and what it flew is
//! kept (its interval is over the flights it flew).
//!
//! **Monotonicity.** Bisection assumes one crossing. After the search the
//! trials are ordered toward the favourable end and compared on their
//! common samples; a pair whose landings fall, or a passing trial nearer
//! the nominal than a failing one, makes the point `monotone: false` with
//! a note naming the values.

use super::{Goal, RequirementError};
use crate::dispersion::report::{failure_counts, SampleRecord};
use crate::dispersion::stats::clopper_pearson;
use crate::dispersion::{assess, solve_plan, AssessMode, Assessor};
use crate::io::dispersions::DispersionSet;
use crate::io::problem::Problem;
use crate::io::requirement::{RobustPoint, RobustSettings, RobustVerdict, Trial};
use crate::io::results::Verdict;
use std::time::Instant;

/// The most flights a trial may ask for: the early-stop rule's bound is
/// computed for every count up to it.
pub const MAX_SAMPLES: u64 = 100_000;

/// Flights between two looks at the early-stop rule. Fixed, so that where
/// a trial stops depends on the samples alone, not on `--jobs`.
const CHUNK: usize = 50;

/// The most bisection steps: a bracket halves each step, so 60 reach any
/// tolerance a double can tell.
const MAX_BISECTIONS: usize = 60;

/// The most failures in `n` flights that still leave the Clopper–Pearson
/// lower bound at `confidence` at or above `p`; `None` when even `n`
/// landings of `n` do not.
pub fn max_failures(n: u64, p: f64, confidence: f64) -> Option<u64> {
    let passes = |f: u64| clopper_pearson(n - f, n, confidence).low >= p;
    if n == 0 || !passes(0) {
        return None;
    }
    // The lower bound falls as failures rise: the last passing count, by
    // bisection on [0, n].
    let (mut ok, mut bad) = (0u64, n + 1);
    while bad - ok > 1 {
        let mid = ok + (bad - ok) / 2;
        if mid <= n && passes(mid) {
            ok = mid;
        } else {
            bad = mid;
        }
    }
    Some(ok)
}

/// The fewest flights that can show `p` at `confidence` (all landing):
/// the two-sided Clopper–Pearson lower bound of `n` of `n` is
/// `(α/2)^(1/n)`.
pub fn samples_needed(p: f64, confidence: f64) -> u64 {
    let alpha = 1.0 - confidence;
    let n = ((alpha / 2.0).ln() / p.ln()).ceil();
    if n.is_finite() && n >= 1.0 {
        n as u64
    } else {
        1
    }
}

/// What a trial needs besides its value.
pub struct TrialContext<'a> {
    /// The point's ordinary problem.
    pub problem: &'a Problem,
    /// The goal (which parameter).
    pub goal: &'a Goal,
    /// The search's settings.
    pub settings: &'a RobustSettings,
    /// The problem's dispersions, resolved.
    pub set: DispersionSet,
    /// Threads for the flights.
    pub jobs: usize,
    /// The early-stop bound (failures allowed in all N).
    pub allowed: u64,
}

impl TrialContext<'_> {
    /// One trial: the plan at `v`, and its flights.
    pub fn trial(&self, v: f64) -> Result<Trial, RequirementError> {
        let t0 = Instant::now();
        let s = self.settings;
        let at = self.problem.at_design(self.goal.param, v)?;
        let mut t = Trial { value: v, interval: [0.0, 1.0], ..Default::default() };
        let plan = solve_plan(&at, &self.set)?;
        t.plan = plan.verdict.unwrap_or_default();
        if t.plan != Verdict::Feasible {
            t.notes.push(format!("the plan with its margins is {}: no flight", t.plan.as_str()));
            t.wall_time_s = t0.elapsed().as_secs_f64();
            return Ok(t);
        }
        let a = match Assessor::new(&at, &plan, self.set, s.seed, AssessMode::Fly) {
            Ok(a) => a,
            Err(e) => {
                // A plan the tracker cannot be built on lands no flight.
                t.plan = Verdict::Undecided;
                t.notes.push(format!("no tracker: {e}"));
                t.wall_time_s = t0.elapsed().as_secs_f64();
                return Ok(t);
            }
        };
        let indices: Vec<u64> = (0..s.samples).collect();
        let mut records: Vec<SampleRecord> = Vec::with_capacity(indices.len());
        for chunk in indices.chunks(CHUNK) {
            records.extend(assess(&a, chunk, self.jobs, &|| {}));
            let failed = records.iter().filter(|r| !r.landed).count() as u64;
            if failed > self.allowed {
                t.stopped_early = records.len() < indices.len();
                break;
            }
        }
        t.samples = records.len() as u64;
        t.landed = records.iter().filter(|r| r.landed).count() as u64;
        t.outcomes = records.iter().map(|r| if r.landed { '1' } else { '0' }).collect();
        t.failures = failure_counts(&records);
        for r in &records {
            if r.incomplete.is_some() && r.failures.is_empty() {
                *t.failures.entry("incomplete".into()).or_default() += 1;
            }
        }
        let ci = clopper_pearson(t.landed, t.samples, s.confidence);
        t.interval = [ci.low, ci.high];
        t.passed = !t.stopped_early && t.samples == s.samples && ci.low >= s.probability;
        t.wall_time_s = t0.elapsed().as_secs_f64();
        Ok(t)
    }
}

/// The robust requirement of one point from its nominal requirement
/// `nominal`; `on_trial` sees each trial as it ends.
pub fn robust_point(
    cx: &TrialContext,
    nominal: f64,
    on_trial: &mut dyn FnMut(&Trial),
) -> Result<RobustPoint, RequirementError> {
    let t0 = Instant::now();
    let s = cx.settings;
    let fav = cx.goal.favourable_end();
    let up = fav >= nominal;
    let toward = |v: f64| if up { (v * s.ratio).min(fav) } else { (v / s.ratio).max(fav) };
    let mut trials: Vec<Trial> = Vec::new();
    let mut eval = |v: f64, trials: &mut Vec<Trial>| -> Result<bool, RequirementError> {
        let t = cx.trial(v)?;
        on_trial(&t);
        let passed = t.passed;
        trials.push(t);
        Ok(passed)
    };
    let mut out = RobustPoint::default();
    // The ladder from the nominal requirement toward the favourable end.
    let (mut lo, mut hi) = (None, None);
    let mut v = nominal;
    loop {
        if eval(v, &mut trials)? {
            hi = Some(v);
            break;
        }
        lo = Some(v);
        if v == fav {
            break;
        }
        v = toward(v);
    }
    if let (Some(mut l), Some(mut h)) = (lo, hi) {
        let mut steps = 0;
        while (h - l).abs() > s.tolerance * h.abs() && steps < MAX_BISECTIONS {
            let m = 0.5 * (l + h);
            if eval(m, &mut trials)? {
                h = m;
            } else {
                l = m;
            }
            steps += 1;
        }
        (lo, hi) = (Some(l), Some(h));
        out.notes.push(format!(
            "bracketed by the ladder from the nominal {nominal} (step x{}), bisected {steps} times to {} of the \
             passing end",
            s.ratio, s.tolerance
        ));
    }
    let at = |v: Option<f64>| v.and_then(|v| trials.iter().find(|t| t.value == v));
    match at(hi) {
        Some(t) => {
            out.verdict = RobustVerdict::Reached;
            out.value = Some(t.value);
            out.margin = Some(t.value - nominal);
            set_probability(&mut out, t);
            if hi == Some(nominal) {
                out.notes.push("the nominal requirement itself reaches the probability".into());
            }
        }
        None => {
            out.verdict = RobustVerdict::NotReached;
            let best = trials
                .iter()
                .filter(|t| t.samples > 0)
                .max_by(|a, b| frac(a).total_cmp(&frac(b)).then(b.value.total_cmp(&a.value)));
            if let Some(b) = best {
                out.best_value = Some(b.value);
                set_probability(&mut out, b);
            }
            out.notes.push(format!(
                "no trial from the nominal {nominal} to the range's end {fav} reached P >= {} at {} confidence \
                 with {} flights",
                s.probability, s.confidence, s.samples
            ));
        }
    }
    // The limits that fail most at the bracket's failing end (or, when
    // nothing passed, at the best trial).
    let failing = match out.verdict {
        RobustVerdict::Reached => at(lo),
        _ => at(out.best_value),
    };
    if let Some(t) = failing {
        out.below = (out.verdict == RobustVerdict::Reached).then_some(t.value);
        let mut f: Vec<(String, u64)> = t.failures.iter().map(|(k, v)| (k.clone(), *v)).collect();
        f.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        f.truncate(5);
        out.failing_below = f;
    }
    let (monotone, notes) = monotonicity(&trials, up);
    out.monotone = monotone;
    out.notes.extend(notes);
    out.flights = trials.iter().map(|t| t.samples).sum();
    out.trials = trials;
    out.wall_time_s = t0.elapsed().as_secs_f64();
    Ok(out)
}

/// A trial's estimate (0 without flights).
fn frac(t: &Trial) -> f64 {
    if t.samples == 0 {
        0.0
    } else {
        t.landed as f64 / t.samples as f64
    }
}

/// The point's probability fields from trial `t`.
fn set_probability(out: &mut RobustPoint, t: &Trial) {
    out.landed = t.landed;
    out.samples = t.samples;
    out.estimate = frac(t);
    out.interval = t.interval;
}

/// Whether the trials' outcomes rise toward the favourable end (`up`:
/// toward larger values): consecutive trials compared on their common
/// samples, and no pass nearer the nominal than a failure. The notes name
/// each pair that does not.
pub fn monotonicity(trials: &[Trial], up: bool) -> (bool, Vec<String>) {
    let mut order: Vec<&Trial> = trials.iter().collect();
    order.sort_by(|a, b| if up { a.value.total_cmp(&b.value) } else { b.value.total_cmp(&a.value) });
    let landed_in = |t: &Trial, n: usize| t.outcomes.bytes().take(n).filter(|&c| c == b'1').count();
    let mut notes = Vec::new();
    for w in order.windows(2) {
        let (a, b) = (w[0], w[1]);
        let n = a.outcomes.len().min(b.outcomes.len());
        if n > 0 && landed_in(b, n) < landed_in(a, n) {
            notes.push(format!(
                "not monotone: {} of the first {n} samples land at {} but {} at {}",
                landed_in(a, n),
                a.value,
                landed_in(b, n),
                b.value
            ));
        }
        if a.samples > 0 && b.plan != Verdict::Feasible {
            notes.push(format!(
                "not monotone: the plan at {} is {} though the plan at {} flew",
                b.value,
                b.plan.as_str(),
                a.value
            ));
        }
    }
    if let Some(first_pass) = order.iter().position(|t| t.passed) {
        for t in order[first_pass..].iter().filter(|t| !t.passed) {
            notes.push(format!(
                "not monotone: {} does not reach the probability though {} nearer the nominal does",
                t.value, order[first_pass].value
            ));
        }
    }
    (notes.is_empty(), notes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_failures_allowed_match_the_bound_they_come_from() {
        // 0 failures in n: the lower bound is (alpha/2)^(1/n) by hand.
        let n = samples_needed(0.99, 0.95);
        assert_eq!(n, (0.025f64.ln() / 0.99f64.ln()).ceil() as u64);
        assert!(max_failures(n, 0.99, 0.95).is_some());
        assert!(max_failures(n - 1, 0.99, 0.95).is_none());
        // At P = 0.5 with 100 flights the bound passes at 39 failures
        // (61/100: lower 0.5072) and not at 40 (60/100: 0.4972).
        assert_eq!(max_failures(100, 0.5, 0.95), Some(39));
    }

    fn trial(value: f64, outcomes: &str, passed: bool) -> Trial {
        Trial {
            value,
            plan: Verdict::Feasible,
            samples: outcomes.len() as u64,
            landed: outcomes.bytes().filter(|&c| c == b'1').count() as u64,
            outcomes: outcomes.into(),
            passed,
            ..Default::default()
        }
    }

    #[test]
    fn a_fall_on_common_samples_is_named() {
        let rising = [trial(1.0, "0101", false), trial(2.0, "1101", false), trial(3.0, "1111", true)];
        assert_eq!(monotonicity(&rising, true), (true, vec![]));
        let falling = [trial(1.0, "1101", false), trial(2.0, "0101", false), trial(3.0, "1111", true)];
        let (ok, notes) = monotonicity(&falling, true);
        assert!(!ok);
        assert!(notes[0].contains("land at 1") && notes[0].contains("at 2"), "{notes:?}");
        // Toward smaller values (a mass), the same outcomes read backwards.
        assert!(!monotonicity(&rising, false).0);
        // A pass nearer the nominal than a failure.
        let skip = [trial(1.0, "1111", true), trial(2.0, "1111", false)];
        assert!(!monotonicity(&skip, true).0);
    }
}
