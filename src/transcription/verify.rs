//! Verification of a collocation solution by re-integration.
//!
//! - **Local error**: every interval is integrated by adaptive
//!   Dormand-Prince (rtol 1e-10) from its own start node with the scheme's
//!   control interpolant (Hermite-Simpson: the quadratic through the node,
//!   midpoint and node controls; trapezoidal: linear), and compared with its
//!   end node, state by state, divided by the state's scale. This is the
//!   number that judges the discretisation.
//! - **Drift**: the phase integrated open loop from its first node through
//!   all intervals; the worst scaled deviation from the nodes. The vehicle
//!   is close to neutrally stable in pitch, so this grows with the horizon
//!   and is reported, not judged.
//!   It is information, not a criterion: an open-loop replay of an
//!   unstable pitch mode diverges whatever the transcription.
//! - **Dense checks**: along each interval's re-integration (the same one
//!   that gives the local error), every path constraint, state bound and
//!   control bound is evaluated at [`DENSE_SAMPLES`] equally spaced points
//!   and at every step of the integrator; the worst violation per
//!   constraint is kept with its time and interval, in the constraint's
//!   unit and in its scale. This is what a verdict claims between the nodes.
//! - **Events** ([`verify_events`]): each terminal bound, event and linkage
//!   constraint evaluated with every phase's last node replaced by the
//!   re-integrated end of its last interval.
//! - **Re-simulated violation**: the path constraints and state bounds
//!   evaluated along the open-loop trajectory at the nodes, in their scales
//!   (information, like the drift).

use super::phase::{PhaseNlp, PhaseTrajectory};
use super::trajectory::TrajectoryNlp;
use super::{Range, Scheme};
use crate::io::results::Finding;
use crate::model::unit_of;
use crate::sim::integrate::{dopri45, Tolerances};
use crate::sim::SimError;
use rayon::prelude::*;

/// The verification of one phase.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PhaseCheck {
    /// Phase name.
    pub name: String,
    /// Worst scaled local error.
    pub max_local_error: f64,
    /// Interval of the worst local error.
    pub worst_interval: usize,
    /// State of the worst local error.
    pub worst_state: String,
    /// Local error per interval (worst state).
    pub local_errors: Vec<f64>,
    /// Worst scaled open-loop drift (up to where the replay left the
    /// model's domain, if it did).
    pub drift: f64,
    /// Where the open-loop replay left the model's domain: the interval,
    /// its start time from the phase's start (s), and why.
    pub drift_escape: Option<(usize, f64, String)>,
    /// Worst scaled constraint violation along the open-loop trajectory.
    pub resimulated_violation: f64,
    /// Node and constraint of that violation.
    pub worst_resimulated: (usize, String),
    /// Worst scaled dense violation per interval (0 where every sample
    /// meets every bound).
    pub dense_errors: Vec<f64>,
    /// The worst dense violation of each constraint that is violated
    /// anywhere, worst first.
    pub dense: Vec<Finding>,
    /// The re-integrated end of the last interval (physical states): where
    /// the events are re-checked.
    pub end_state: Vec<f64>,
    /// The phase's duration, s.
    pub duration: f64,
}

impl PhaseCheck {
    /// The worst scaled dense violation of the phase.
    pub fn max_dense(&self) -> f64 {
        self.dense.first().map_or(0.0, |f| f.scaled)
    }
}

/// Samples per interval of the dense checks, besides the integrator's own
/// steps.
pub const DENSE_SAMPLES: usize = 8;

/// How far `v` lies outside `[lo, hi]` (0 inside).
fn beyond(v: f64, (lo, hi): Range) -> f64 {
    (lo - v).max(v - hi).max(0.0)
}

/// Smallest scaled violation reported: below it is the NLP's own
/// feasibility tolerance (1e-6 of a scale), not a finding.
pub const FINDING_FLOOR: f64 = 1e-6;

/// Where a constraint is checked: phase, interval and time from the
/// phase's start.
struct At<'a> {
    phase: &'a str,
    interval: usize,
    time_s: f64,
}

/// The finding of `value` against `range` (`scale` its size), if it lies
/// beyond by more than [`FINDING_FLOOR`] of the scale.
fn finding(name: &str, at: &At, value: f64, range: Range, scale: f64) -> Option<Finding> {
    let d = beyond(value, range);
    (d / scale > FINDING_FLOOR).then(|| {
        let (unit, factor) = unit_of(name);
        Finding {
            constraint: name.to_string(),
            phase: at.phase.to_string(),
            interval: at.interval,
            time_s: at.time_s,
            amount: d * factor,
            unit: unit.to_string(),
            scaled: d / scale,
        }
    })
}

/// Keeps the worst finding per constraint.
fn keep(found: &mut Vec<Finding>, f: Option<Finding>) {
    let Some(f) = f else { return };
    match found.iter_mut().find(|g| g.constraint == f.constraint) {
        Some(g) if g.scaled >= f.scaled => {}
        Some(g) => *g = f,
        None => found.push(f),
    }
}

const TOL: Tolerances =
    Tolerances { rtol: 1e-10, atol: 1e-10, h0: 1e-3, h_max: f64::INFINITY, max_steps: 200_000 };

/// Control at local time `s` in [0, 1] of interval `k`.
fn control(method: Scheme, us: &[Vec<f64>], k: usize, s: f64) -> Vec<f64> {
    match method {
        Scheme::HermiteSimpson => {
            let (a, m, b) = (&us[2 * k], &us[2 * k + 1], &us[2 * k + 2]);
            let (la, lm, lb) = ((1.0 - s) * (1.0 - 2.0 * s), 4.0 * s * (1.0 - s), s * (2.0 * s - 1.0));
            (0..a.len()).map(|j| la * a[j] + lm * m[j] + lb * b[j]).collect()
        }
        Scheme::Trapezoidal => {
            let (a, b) = (&us[k], &us[k + 1]);
            (0..a.len()).map(|j| a[j] + s * (b[j] - a[j])).collect()
        }
    }
}

/// Integrates interval `k` from `x0` in `segments` equal pieces; returns
/// every accepted step `(t from the interval's start, state)`, the start
/// and each piece's end included.
fn integrate_interval(
    ph: &dyn PhaseNlp,
    sol: &PhaseTrajectory,
    nlp_x: &[f64],
    k: usize,
    x0: &[f64],
    segments: usize,
) -> Result<Vec<(f64, Vec<f64>)>, SimError> {
    let spec = ph.spec();
    let h = sol.duration * spec.fractions[k];
    let method = spec.method;
    let mut rhs = |t: f64, x: &[f64], dx: &mut [f64]| -> Result<(), SimError> {
        let u = control(method, &sol.u, k, (t / h).clamp(0.0, 1.0));
        let (f, _) = ph.point_eval(nlp_x, x, &u);
        dx.copy_from_slice(&f);
        if f.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(SimError::NonFinite { t })
        }
    };
    let tol = Tolerances { h0: h / 20.0, h_max: h, ..TOL };
    let mut points = vec![(0.0, x0.to_vec())];
    for j in 0..segments {
        let (a, b) = (h * j as f64 / segments as f64, h * (j + 1) as f64 / segments as f64);
        let start = points.last().map(|p| p.1.clone()).unwrap_or_default();
        let tr = dopri45(&mut rhs, a, &start, b, &tol, &spec.state_scale, &[])?;
        points.extend(tr.t.iter().zip(&tr.y).skip(1).map(|(t, y)| (*t, y.clone())));
    }
    Ok(points)
}

/// The dense checks of interval `k` along its re-integrated `points`: the
/// worst violation of each path output, state bound and control bound.
fn dense_interval(
    ph: &dyn PhaseNlp,
    sol: &PhaseTrajectory,
    nlp_x: &[f64],
    k: usize,
    points: &[(f64, Vec<f64>)],
) -> Vec<Finding> {
    let spec = ph.spec();
    let h = sol.duration * spec.fractions[k];
    let t0 = sol.duration * sol.t[ph.node_point(k)];
    let mut found = Vec::new();
    for (t, x) in points {
        let at = At { phase: &spec.name, interval: k, time_s: t0 + t };
        let u = control(spec.method, &sol.u, k, (t / h).clamp(0.0, 1.0));
        let (_, path) = ph.point_eval(nlp_x, x, &u);
        for (j, g) in path.iter().enumerate() {
            keep(&mut found, finding(&spec.path_names[j], &at, *g, spec.path_bounds[j], spec.path_scale[j]));
        }
        for (i, xi) in x.iter().enumerate() {
            keep(
                &mut found,
                finding(&spec.state_names[i], &at, *xi, spec.state_bounds[i], spec.state_scale[i]),
            );
        }
        for (j, uj) in u.iter().enumerate() {
            let (name, range, scale) =
                (&spec.control_names[j], spec.control_bounds[j], spec.control_scale[j]);
            keep(&mut found, finding(name, &at, *uj, range, scale));
        }
    }
    found
}

fn scaled_error(a: &[f64], b: &[f64], scale: &[f64]) -> (f64, usize) {
    a.iter().zip(b).zip(scale).enumerate().map(|(i, ((a, b), s))| ((a - b).abs() / s, i)).fold(
        (0.0, 0),
        |acc, e| {
            if e.0 > acc.0 {
                e
            } else {
                acc
            }
        },
    )
}

/// Verifies one phase of a solution `nlp_x`.
pub fn verify_phase(ph: &dyn PhaseNlp, nlp_x: &[f64]) -> Result<PhaseCheck, SimError> {
    let spec = ph.spec();
    let sol = ph.extract(nlp_x);
    let n = spec.intervals();
    let node = |k: usize| ph.node_point(k);
    // Per interval: (local error, its state), the dense findings, the end.
    type Interval = ((f64, usize), Vec<Finding>, Vec<f64>);
    let per_interval: Vec<Interval> = (0..n)
        .into_par_iter()
        .map(|k| {
            let points = integrate_interval(ph, &sol, nlp_x, k, &sol.x[node(k)], DENSE_SAMPLES)?;
            let end = points.last().map(|p| p.1.clone()).unwrap_or_default();
            let dense = dense_interval(ph, &sol, nlp_x, k, &points);
            Ok((scaled_error(&end, &sol.x[node(k + 1)], &spec.state_scale), dense, end))
        })
        .collect::<Result<_, SimError>>()?;
    let local: Vec<(f64, usize)> = per_interval.iter().map(|p| p.0).collect();
    let mut dense = Vec::new();
    for f in per_interval.iter().flat_map(|p| p.1.iter()) {
        keep(&mut dense, Some(f.clone()));
    }
    dense.sort_by(|a, b| b.scaled.total_cmp(&a.scaled));
    let dense_errors =
        per_interval.iter().map(|p| p.1.iter().map(|f| f.scaled).fold(0.0, f64::max)).collect();
    let end_state = per_interval.last().map(|p| p.2.clone()).unwrap_or_else(|| sol.x[node(0)].clone());
    let (worst_interval, &(max_local_error, worst_i)) =
        local.iter().enumerate().max_by(|a, b| a.1 .0.total_cmp(&b.1 .0)).unwrap_or((0, &(0.0, 0)));
    let mut check = PhaseCheck {
        name: spec.name.clone(),
        max_local_error,
        worst_interval,
        worst_state: spec.state_names.get(worst_i).cloned().unwrap_or_default(),
        local_errors: local.iter().map(|e| e.0).collect(),
        dense_errors,
        dense,
        end_state,
        duration: sol.duration,
        ..Default::default()
    };
    // Open loop through the whole phase.
    let mut x = sol.x[0].clone();
    let viol = |p: usize, x: &[f64], check: &mut PhaseCheck| {
        let (_, path) = ph.point_eval(nlp_x, x, &sol.u[p]);
        for (j, g) in path.iter().enumerate() {
            let (lo, hi) = spec.path_bounds[j];
            let v = (lo - g).max(g - hi).max(0.0) / spec.path_scale[j];
            if v > check.resimulated_violation {
                check.resimulated_violation = v;
                check.worst_resimulated = (p, spec.path_names[j].clone());
            }
        }
        for (i, xi) in x.iter().enumerate() {
            let (lo, hi) = spec.state_bounds[i];
            let v = (lo - xi).max(xi - hi).max(0.0) / spec.state_scale[i];
            if v > check.resimulated_violation {
                check.resimulated_violation = v;
                check.worst_resimulated = (p, spec.state_names[i].clone());
            }
        }
    };
    viol(0, &x, &mut check);
    for k in 0..n {
        match integrate_interval(ph, &sol, nlp_x, k, &x, 1) {
            Ok(points) => x = points.last().map(|p| p.1.clone()).unwrap_or_default(),
            Err(e) => {
                // The open-loop replay of an unstable pitch mode can leave
                // the model's domain (pitch far beyond any bound, the
                // integrator out of steps): the drift is what it was before,
                // and where it left is said beside it.
                let t = sol.duration * spec.fractions.iter().take(k).sum::<f64>();
                check.drift_escape = Some((k, t, e.to_string()));
                break;
            }
        }
        let (d, _) = scaled_error(&x, &sol.x[node(k + 1)], &spec.state_scale);
        check.drift = check.drift.max(d);
        viol(node(k + 1), &x, &mut check);
    }
    Ok(check)
}

/// Re-checks every terminal bound and every event and linkage constraint
/// of `nlp` at the re-integrated ends of the phases (`checks`, from
/// [`verify_phase`] of the same point `x`): each phase's last node is
/// replaced by the end of its last interval integrated from the node
/// before, and each violated constraint is reported in its unit and scale,
/// worst first. Constraints on a phase's first node need no check: the
/// re-integration starts there.
pub fn verify_events(nlp: &TrajectoryNlp, x: &[f64], checks: &[PhaseCheck]) -> Vec<Finding> {
    let mut moved = x.to_vec();
    let mut found = Vec::new();
    // Events sit at the end of a phase's last interval.
    fn end_of(c: &PhaseCheck) -> At<'_> {
        At { phase: &c.name, interval: c.local_errors.len().saturating_sub(1), time_s: c.duration }
    }
    for (ph, c) in nlp.phases.iter().zip(checks) {
        let spec = ph.spec();
        let last = ph.node_point(spec.intervals());
        for (i, v) in c.end_state.iter().enumerate() {
            moved[ph.state_var(last, i)] = v / spec.state_scale[i];
            let name = format!("{}.final.{}", spec.name, spec.state_names[i]);
            keep(&mut found, finding(&name, &end_of(c), *v, spec.final_bounds[i], spec.state_scale[i]));
        }
    }
    for super::trajectory::EventRow { name, value, range, scale, phase } in nlp.event_rows(&moved) {
        let at = phase.and_then(|p| checks.get(p)).map_or(At { phase: "", interval: 0, time_s: 0.0 }, end_of);
        keep(&mut found, finding(&name, &at, value, range, scale));
    }
    found.sort_by(|a, b| b.scaled.total_cmp(&a.scaled));
    found
}
