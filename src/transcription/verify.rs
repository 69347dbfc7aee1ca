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
//! - **Re-simulated violation**: the path constraints and state bounds
//!   evaluated along that open-loop trajectory at the nodes, in their scales.

use super::phase::{PhaseNlp, PhaseTrajectory};
use super::Scheme;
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
    /// Worst scaled open-loop drift.
    pub drift: f64,
    /// Worst scaled constraint violation along the open-loop trajectory.
    pub resimulated_violation: f64,
    /// Node and constraint of that violation.
    pub worst_resimulated: (usize, String),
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

/// Integrates interval `k` from `x0`; returns the end state.
fn integrate_interval(
    ph: &dyn PhaseNlp,
    sol: &PhaseTrajectory,
    nlp_x: &[f64],
    k: usize,
    x0: &[f64],
) -> Result<Vec<f64>, SimError> {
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
    let tr = dopri45(&mut rhs, 0.0, x0, h, &tol, &spec.state_scale, &[])?;
    Ok(tr.last().to_vec())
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
    let local: Vec<(f64, usize)> = (0..n)
        .into_par_iter()
        .map(|k| {
            let end = integrate_interval(ph, &sol, nlp_x, k, &sol.x[node(k)])?;
            Ok(scaled_error(&end, &sol.x[node(k + 1)], &spec.state_scale))
        })
        .collect::<Result<_, SimError>>()?;
    let (worst_interval, &(max_local_error, worst_i)) =
        local.iter().enumerate().max_by(|a, b| a.1 .0.total_cmp(&b.1 .0)).unwrap_or((0, &(0.0, 0)));
    let mut check = PhaseCheck {
        name: spec.name.clone(),
        max_local_error,
        worst_interval,
        worst_state: spec.state_names.get(worst_i).cloned().unwrap_or_default(),
        local_errors: local.iter().map(|e| e.0).collect(),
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
        match integrate_interval(ph, &sol, nlp_x, k, &x) {
            Ok(end) => x = end,
            Err(_) => {
                // The open-loop trajectory left the model's domain.
                check.drift = f64::INFINITY;
                break;
            }
        }
        let (d, _) = scaled_error(&x, &sol.x[node(k + 1)], &spec.state_scale);
        check.drift = check.drift.max(d);
        viol(node(k + 1), &x, &mut check);
    }
    Ok(check)
}
