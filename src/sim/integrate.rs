//! ODE integrators: fixed-step classical RK4 and adaptive Dormand-Prince
//! 5(4) with event location. Used by the initial-guess simulation, the
//! re-simulation check of every solution, and the shooting baseline.
//!
//! Events are located on the step's cubic Hermite interpolant (built from
//! the states and slopes at both ends) by bisection to `1e-12` of the step,
//! and the state at the event is then computed by one more integrator step
//! from the start of the step, so it carries the integrator's own accuracy.

use super::SimError;

/// A right-hand side `dy = f(t, y)`; an `Err` aborts the integration.
pub trait Rhs {
    /// Evaluates the derivative into `dy`.
    fn eval(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SimError>;
}

impl<F: FnMut(f64, &[f64], &mut [f64]) -> Result<(), SimError>> Rhs for F {
    fn eval(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SimError> {
        self(t, y, dy)
    }
}

/// Which zero crossings of an event function count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// From positive to negative.
    Falling,
    /// From negative to positive.
    Rising,
    /// Either.
    Any,
}

/// An event function `g(t, y)`.
pub type EventFn<'a> = Box<dyn Fn(f64, &[f64]) -> f64 + 'a>;

/// A terminal event: the integration stops where `g(t, y)` crosses zero.
pub struct Event<'a> {
    /// Event function.
    pub g: EventFn<'a>,
    /// Counted crossings.
    pub direction: Direction,
}

/// Where and which event stopped an integration.
#[derive(Debug, Clone, PartialEq)]
pub struct EventHit {
    /// Index into the event list.
    pub index: usize,
    /// Time of the event.
    pub t: f64,
    /// State at the event.
    pub y: Vec<f64>,
}

/// An integrated trajectory.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trajectory {
    /// Times of the accepted steps (first is t0).
    pub t: Vec<f64>,
    /// States at those times.
    pub y: Vec<Vec<f64>>,
    /// The event that ended the integration, if any.
    pub event: Option<EventHit>,
    /// Right-hand side evaluations.
    pub evaluations: usize,
}

impl Trajectory {
    /// Ends the trajectory at event `index`, time `t`, state `y`.
    fn stop_at(&mut self, index: usize, t: f64, y: Vec<f64>) {
        self.t.push(t);
        self.y.push(y.clone());
        self.event = Some(EventHit { index, t, y });
    }

    /// Final state.
    pub fn last(&self) -> &[f64] {
        self.y.last().map_or(&[], Vec::as_slice)
    }
}

/// Tolerances of the adaptive integrator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance per component (scaled by `scale`).
    pub atol: f64,
    /// Initial step.
    pub h0: f64,
    /// Largest step.
    pub h_max: f64,
    /// Step budget.
    pub max_steps: usize,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances { rtol: 1e-9, atol: 1e-9, h0: 1e-3, h_max: f64::INFINITY, max_steps: 1_000_000 }
    }
}

fn crossed(direction: Direction, a: f64, b: f64) -> bool {
    match direction {
        Direction::Falling => a > 0.0 && b <= 0.0,
        Direction::Rising => a < 0.0 && b >= 0.0,
        Direction::Any => (a > 0.0 && b <= 0.0) || (a < 0.0 && b >= 0.0),
    }
}

fn hermite(y0: &[f64], f0: &[f64], y1: &[f64], f1: &[f64], h: f64, s: f64) -> Vec<f64> {
    let (h00, h10, h01, h11) = (
        2.0 * s.powi(3) - 3.0 * s * s + 1.0,
        s.powi(3) - 2.0 * s * s + s,
        -2.0 * s.powi(3) + 3.0 * s * s,
        s.powi(3) - s * s,
    );
    (0..y0.len()).map(|i| h00 * y0[i] + h10 * h * f0[i] + h01 * y1[i] + h11 * h * f1[i]).collect()
}

/// One classical RK4 step.
pub fn rk4_step<R: Rhs + ?Sized>(
    f: &mut R,
    t: f64,
    y: &[f64],
    h: f64,
    out: &mut [f64],
) -> Result<(), SimError> {
    let n = y.len();
    let (mut k1, mut k2, mut k3, mut k4) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut tmp = vec![0.0; n];
    f.eval(t, y, &mut k1)?;
    for i in 0..n {
        tmp[i] = y[i] + 0.5 * h * k1[i];
    }
    f.eval(t + 0.5 * h, &tmp, &mut k2)?;
    for i in 0..n {
        tmp[i] = y[i] + 0.5 * h * k2[i];
    }
    f.eval(t + 0.5 * h, &tmp, &mut k3)?;
    for i in 0..n {
        tmp[i] = y[i] + h * k3[i];
    }
    f.eval(t + h, &tmp, &mut k4)?;
    for i in 0..n {
        out[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    Ok(())
}

/// Fixed-step RK4 from `t0` to `t_end` (or the first event).
pub fn rk4<R: Rhs + ?Sized>(
    f: &mut R,
    t0: f64,
    y0: &[f64],
    dt: f64,
    t_end: f64,
    events: &[Event],
) -> Result<Trajectory, SimError> {
    let n = y0.len();
    let mut traj = Trajectory { t: vec![t0], y: vec![y0.to_vec()], event: None, evaluations: 0 };
    let (mut t, mut y) = (t0, y0.to_vec());
    let mut next = vec![0.0; n];
    let (mut f0, mut f1) = (vec![0.0; n], vec![0.0; n]);
    while t < t_end - 1e-12 {
        let h = dt.min(t_end - t);
        rk4_step(f, t, &y, h, &mut next)?;
        traj.evaluations += 4;
        if let Some((index, s)) = first_event(
            events,
            Step { t, y0: &y, y1: &next, h },
            f,
            (&mut f0, &mut f1),
            &mut traj.evaluations,
        )? {
            let mut ye = vec![0.0; n];
            rk4_step(f, t, &y, s * h, &mut ye)?;
            traj.evaluations += 4;
            traj.stop_at(index, t + s * h, ye);
            return Ok(traj);
        }
        t += h;
        y.copy_from_slice(&next);
        traj.t.push(t);
        traj.y.push(y.clone());
    }
    Ok(traj)
}

/// One step of an integration: from `y0` at `t` to `y1` at `t + h`.
#[derive(Clone, Copy)]
struct Step<'a> {
    t: f64,
    y0: &'a [f64],
    y1: &'a [f64],
    h: f64,
}

/// Checks the events over a step; returns the first crossing as (event
/// index, fraction of the step). The slopes at the step's ends go to
/// `f0` and `f1` when an event needs them, and their evaluations are
/// counted in `evals`.
fn first_event<R: Rhs + ?Sized>(
    events: &[Event],
    step: Step,
    f: &mut R,
    (f0, f1): (&mut [f64], &mut [f64]),
    evals: &mut usize,
) -> Result<Option<(usize, f64)>, SimError> {
    let Step { t, y0, y1, h } = step;
    let hits: Vec<usize> = (0..events.len())
        .filter(|&k| crossed(events[k].direction, (events[k].g)(t, y0), (events[k].g)(t + h, y1)))
        .collect();
    if hits.is_empty() {
        return Ok(None);
    }
    f.eval(t, y0, f0)?;
    f.eval(t + h, y1, f1)?;
    *evals += 2;
    let mut best: Option<(usize, f64)> = None;
    for k in hits {
        let g = |s: f64| (events[k].g)(t + s * h, &hermite(y0, f0, y1, f1, h, s));
        let (mut a, mut b) = (0.0, 1.0);
        let ga = g(0.0);
        // Bisection on the interpolant; the bracket comes from the step ends.
        for _ in 0..60 {
            let mid = 0.5 * (a + b);
            let gm = g(mid);
            if (gm > 0.0) == (ga > 0.0) && gm != 0.0 {
                a = mid;
            } else {
                b = mid;
            }
            if b - a < 1e-12 {
                break;
            }
        }
        if best.is_none_or(|(_, s)| b < s) {
            best = Some((k, b));
        }
    }
    Ok(best)
}

// Dormand-Prince 5(4) tableau.
const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
    [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
    [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
];
const B5: [f64; 7] = [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0];
const B4: [f64; 7] =
    [5179.0 / 57600.0, 0.0, 7571.0 / 16695.0, 393.0 / 640.0, -92097.0 / 339200.0, 187.0 / 2100.0, 1.0 / 40.0];

/// One Dormand-Prince step: the 5th-order solution and the error estimate.
fn dp_step<R: Rhs + ?Sized>(
    f: &mut R,
    t: f64,
    y: &[f64],
    h: f64,
    out: &mut [f64],
    err: &mut [f64],
) -> Result<(), SimError> {
    let n = y.len();
    let mut k = [(); 7].map(|_| vec![0.0; n]);
    let mut tmp = vec![0.0; n];
    for s in 0..7 {
        for i in 0..n {
            tmp[i] = y[i] + h * (0..s).map(|j| A[s][j] * k[j][i]).sum::<f64>();
        }
        f.eval(t + C[s] * h, &tmp, &mut k[s])?;
    }
    for i in 0..n {
        out[i] = y[i] + h * (0..7).map(|s| B5[s] * k[s][i]).sum::<f64>();
        err[i] = h * (0..7).map(|s| (B5[s] - B4[s]) * k[s][i]).sum::<f64>();
    }
    Ok(())
}

/// Adaptive Dormand-Prince 5(4) from `t0` to `t_end` (or the first event).
/// `scale` gives each component's magnitude for the absolute tolerance
/// (empty: all ones).
pub fn dopri45<R: Rhs + ?Sized>(
    f: &mut R,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    tol: &Tolerances,
    scale: &[f64],
    events: &[Event],
) -> Result<Trajectory, SimError> {
    let n = y0.len();
    let mut traj = Trajectory { t: vec![t0], y: vec![y0.to_vec()], event: None, evaluations: 0 };
    let (mut t, mut y) = (t0, y0.to_vec());
    let mut h = tol.h0.min(tol.h_max).min((t_end - t0).abs().max(1e-12));
    let (mut next, mut err) = (vec![0.0; n], vec![0.0; n]);
    let (mut f0, mut f1) = (vec![0.0; n], vec![0.0; n]);
    let mut steps = 0;
    while t < t_end - 1e-14 * t_end.abs().max(1.0) {
        steps += 1;
        if steps > tol.max_steps {
            return Err(SimError::StepBudget { budget: tol.max_steps, t });
        }
        h = h.min(t_end - t);
        dp_step(f, t, &y, h, &mut next, &mut err)?;
        traj.evaluations += 7;
        let mut e2 = 0.0;
        for i in 0..n {
            let sc =
                tol.atol * scale.get(i).copied().unwrap_or(1.0) + tol.rtol * y[i].abs().max(next[i].abs());
            e2 += (err[i] / sc).powi(2);
        }
        let e = (e2 / n as f64).sqrt();
        if !e.is_finite() {
            h *= 0.25;
            if h < 1e-14 {
                return Err(SimError::Diverged { t });
            }
            continue;
        }
        if e <= 1.0 {
            if let Some((index, s)) = first_event(
                events,
                Step { t, y0: &y, y1: &next, h },
                f,
                (&mut f0, &mut f1),
                &mut traj.evaluations,
            )? {
                let mut ye = vec![0.0; n];
                dp_step(f, t, &y, s * h, &mut ye, &mut err)?;
                traj.evaluations += 7;
                traj.stop_at(index, t + s * h, ye);
                return Ok(traj);
            }
            t += h;
            y.copy_from_slice(&next);
            traj.t.push(t);
            traj.y.push(y.clone());
        }
        let factor = if e == 0.0 { 5.0 } else { (0.9 * e.powf(-0.2)).clamp(0.2, 5.0) };
        h = (h * factor).min(tol.h_max);
        if h < 1e-14 {
            return Err(SimError::StepUnderflow { t });
        }
    }
    Ok(traj)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn oscillator(_t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SimError> {
        dy[0] = y[1];
        dy[1] = -y[0];
        Ok(())
    }

    #[test]
    fn rk4_is_fourth_order() {
        let err = |dt: f64| {
            let tr = rk4(&mut oscillator, 0.0, &[1.0, 0.0], dt, 2.0, &[]).unwrap();
            (tr.last()[0] - 2f64.cos()).abs()
        };
        let ratio = err(0.1) / err(0.05);
        assert!((ratio - 16.0).abs() < 1.5, "ratio {ratio}");
    }

    #[test]
    fn dopri_meets_its_tolerance() {
        let tol = Tolerances { rtol: 1e-10, atol: 1e-10, ..Default::default() };
        let tr = dopri45(&mut oscillator, 0.0, &[1.0, 0.0], 10.0, &tol, &[], &[]).unwrap();
        assert!((tr.last()[0] - 10f64.cos()).abs() < 1e-8);
        assert!((tr.last()[1] + 10f64.sin()).abs() < 1e-8);
    }

    #[test]
    fn events_are_located_precisely() {
        // y0 = cos t falls through zero at pi/2.
        let ev = [Event { g: Box::new(|_t, y: &[f64]| y[0]), direction: Direction::Falling }];
        let tol = Tolerances { rtol: 1e-10, atol: 1e-10, ..Default::default() };
        let tr = dopri45(&mut oscillator, 0.0, &[1.0, 0.0], 10.0, &tol, &[], &ev).unwrap();
        let hit = tr.event.unwrap();
        assert!((hit.t - std::f64::consts::FRAC_PI_2).abs() < 1e-9, "{}", hit.t);
        let tr = rk4(&mut oscillator, 0.0, &[1.0, 0.0], 0.01, 10.0, &ev).unwrap();
        assert!((tr.event.unwrap().t - std::f64::consts::FRAC_PI_2).abs() < 1e-8);
        // A rising-only event ignores the first (falling) crossing.
        let ev = [Event { g: Box::new(|_t, y: &[f64]| y[0]), direction: Direction::Rising }];
        let tr = dopri45(&mut oscillator, 0.0, &[1.0, 0.0], 10.0, &tol, &[], &ev).unwrap();
        assert!((tr.event.unwrap().t - 1.5 * std::f64::consts::PI).abs() < 1e-9);
    }
}
