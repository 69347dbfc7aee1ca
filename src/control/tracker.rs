//! The tracking controller built from a plan: a time-varying LQR per
//! phase about the plan (its Jacobians from the model's jets, its
//! Riccati equation integrated backward over the phase), its gains and
//! reference read at the plan's instant where the phase's scheduling
//! variable has the flown value, and the command saturated as the
//! actuators are.
//!
//! The law: `u = u0(σ) - K(σ) (x - x0(σ))`, the rate command clipped to
//! the rate limit and to zero where the surface sits on its travel limit
//! and the command would push it further (`docs/model.md`, "The tracking
//! controller").

use super::plan::{jacobians, sigma_of, Plan, PlanPhase, Schedule};
use super::riccati::{backward, gain, Lq, RiccatiError};
use crate::model::dynamics::{Model, PhaseKind};
use crate::model::vehicle::SurfaceLimits;
use nalgebra::{DMatrix, DVector};

/// The deviation a phase's LQR weighs as one unit of cost, per state (SI:
/// m, m/s, rad, rad/s), in each phase's state order; `INFINITY` weighs a
/// state not at all. Bryson's rule: `Q = diag(1 / d_i²)`. Downrange is not
/// tracked in the air: with the phase scheduled on height, the plan's
/// downrange at that height is a range error that only the angle of
/// attack could buy back, and the angle of attack is what the plan rides
/// close to its limit (it is weighed on its own, [`alpha_deviation`]).
/// Derotation tracks its pitch tightly: the nose-gear contact rate is its
/// limit.
pub fn deviation(kind: PhaseKind) -> Vec<f64> {
    let deg = 1f64.to_radians();
    match kind {
        // x, z, vx, vz, theta, q, db, de
        PhaseKind::Glide => vec![f64::INFINITY, 30.0, 5.0, 3.0, 3.0 * deg, 2.0 * deg, 10.0 * deg, 10.0 * deg],
        PhaseKind::Flare => vec![f64::INFINITY, 10.0, 3.0, 2.0, 5.0 * deg, 3.0 * deg, 10.0 * deg, 10.0 * deg],
        // x, vx, theta, q, db, de
        PhaseKind::Derotation => {
            vec![f64::INFINITY, f64::INFINITY, 0.2 * deg, 0.1 * deg, 5.0 * deg, 5.0 * deg]
        }
        // x, vx, db, de: braking holds its surfaces.
        PhaseKind::Braking => vec![f64::INFINITY; 4],
    }
}

/// The angle-of-attack deviation an airborne phase's LQR weighs as one
/// unit, rad (`None`: not weighed).
pub fn alpha_deviation(kind: PhaseKind) -> Option<f64> {
    kind.airborne().then(|| 0.5f64.to_radians())
}

/// The weight of the angle of attack's deviation at plan state `x`:
/// `cᵀc / dα²` with `c = ∂α/∂x` (α = θ - atan2(vz, vx_air), the air
/// velocity with the nominal wind). The angle of attack is the quantity
/// the aerodynamic data and the limits bound, and the one the plan rides
/// close to its limit: a tracker that trades it for speed or height
/// leaves the data.
fn alpha_weight(model: &Model, kind: PhaseKind, x: &[f64]) -> DMatrix<f64> {
    let n = x.len();
    let Some(d) = alpha_deviation(kind) else {
        return DMatrix::zeros(n, n);
    };
    use crate::model::dynamics::air_ix as a;
    let c0 = crate::model::jet::Jet::<0>::constant;
    let vx = model.env.air_vx(c0(x[a::VX]), c0(x[a::Z])).v;
    let vz = x[a::VZ];
    let v2 = vx * vx + vz * vz;
    let mut c = DVector::zeros(n);
    c[a::VX] = vz / v2;
    c[a::VZ] = -vx / v2;
    c[a::THETA] = 1.0;
    &c * c.transpose() / (d * d)
}

/// Factor of the terminal weight on the running weight.
pub const TERMINAL_FACTOR: f64 = 10.0;

/// One phase of the tracker: the plan's phase and the gain at each of its
/// points.
#[derive(Debug, Clone)]
pub struct TrackedPhase {
    /// The plan's phase.
    pub plan: PlanPhase,
    /// `K` at each plan point (controls × states); empty where the phase
    /// has no feedback (braking).
    pub gains: Vec<DMatrix<f64>>,
}

/// A tracking controller of a whole plan.
#[derive(Debug, Clone)]
pub struct Tracker {
    /// The phases, in the plan's order.
    pub phases: Vec<TrackedPhase>,
    /// The surfaces' limits the command is saturated to.
    pub surfaces: SurfaceLimits,
}

/// What a command of a surface's full rate costs, in units of the state
/// deviations' cost: a gain that reaches the rate limit for errors of the
/// size dispersions make drives the loop into rate saturation, where a
/// linear law overshoots (docs/model.md, "The tracking controller").
pub const RATE_COST: f64 = 10.0;

/// The LQR weights of a phase: `Q` from [`deviation`], `R` from the rate
/// limits and [`RATE_COST`].
fn weights(kind: PhaseKind, surfaces: &SurfaceLimits) -> (DMatrix<f64>, DMatrix<f64>) {
    let d = deviation(kind);
    let q = DMatrix::from_diagonal(&DVector::from_iterator(d.len(), d.iter().map(|v| 1.0 / (v * v))));
    let r = DMatrix::from_diagonal(&DVector::from_vec(vec![
        RATE_COST / surfaces.bodyflap.rate_radps().powi(2),
        RATE_COST / surfaces.elevon.rate_radps().powi(2),
    ]));
    (q, r)
}

impl Tracker {
    /// The tracker of `plan` for the nominal `model`, its gear down by
    /// phase as `gear_down` says.
    pub fn new(
        plan: &Plan,
        model: &Model,
        gear_down: &dyn Fn(PhaseKind) -> bool,
    ) -> Result<Tracker, RiccatiError> {
        // Backward over the phases: the glide's terminal weight is the
        // flare's cost-to-go at its start (one airborne flight, one
        // Riccati solution across the linkage); a phase after a change of
        // state (the impact, the nose-gear contact) starts from its own.
        let mut phases = Vec::new();
        let mut later: Option<(PhaseKind, DMatrix<f64>)> = None;
        for ph in plan.phases.iter().rev() {
            if ph.kind == PhaseKind::Braking {
                phases.push(TrackedPhase { plan: ph.clone(), gains: Vec::new() });
                later = None;
                continue;
            }
            let gear = gear_down(ph.kind);
            let (q, r) = weights(ph.kind, &model.surfaces);
            let qf = match &later {
                Some((PhaseKind::Flare, s)) if ph.kind == PhaseKind::Glide => s.clone(),
                _ => &q * TERMINAL_FACTOR,
            };
            let systems: Vec<Lq> =
                ph.x.iter()
                    .zip(&ph.u)
                    .map(|(x, u)| {
                        let (a, b) = jacobians(model, ph.kind, x, u, gear);
                        (a, b, &q + alpha_weight(model, ph.kind, x))
                    })
                    .collect();
            let s = backward(&ph.t, &|k| systems[k].clone(), &r, &qf, 1)?;
            let gains =
                s.iter().zip(&systems).map(|(s, (_, b, _))| gain(s, b, &r)).collect::<Result<_, _>>()?;
            later = s.first().map(|s0| (ph.kind, s0.clone()));
            phases.push(TrackedPhase { plan: ph.clone(), gains });
        }
        phases.reverse();
        Ok(Tracker { phases, surfaces: model.surfaces })
    }

    /// The phase of `kind`.
    pub fn phase(&self, kind: PhaseKind) -> Option<&TrackedPhase> {
        self.phases.iter().find(|p| p.plan.kind == kind)
    }
}

/// What the controller commands at one instant, and the plan's instant it
/// read.
#[derive(Debug, Clone)]
pub struct Command {
    /// The deflection rates, rad/s (body flap, elevon), saturated.
    pub rates: [f64; 2],
    /// The plan's time the reference was read at, s from the phase's start.
    pub plan_time: f64,
}

impl TrackedPhase {
    /// The command at state `x` (SI), `t` seconds into the phase, with the
    /// nominal `model` reading the scheduling variable; the deflections'
    /// indices in the state are `surfaces_at` (body flap, elevon).
    /// `air_error` is what the air data measure of the along-runway air
    /// velocity beyond the nominal model's at this state (m/s): airborne,
    /// the speed error fed back is the airspeed's, not the ground
    /// speed's, so that a wind the plan did not know moves the ground
    /// track, not the angle of attack.
    pub fn command(
        &self,
        model: &Model,
        x: &[f64],
        t: f64,
        air_error: f64,
        surfaces_at: [usize; 2],
        limits: &SurfaceLimits,
    ) -> Command {
        let p = &self.plan;
        let tp = match p.schedule {
            Schedule::Time => t.clamp(p.t[0], p.t[p.t.len() - 1]),
            s => p.time_of(model, sigma_of(model, s, x, t)),
        };
        let u0 = p.control_at(tp);
        let mut rates = [u0[0], u0[1]];
        if !self.gains.is_empty() {
            let x0 = p.state_at(tp);
            let (i, s) = p.at_time(tp);
            let (k0, k1) = (&self.gains[i], &self.gains[i + 1]);
            let vx = crate::model::dynamics::air_ix::VX;
            // `du = K e`, the gain linear between the plan's points.
            let mut du = [0.0; 2];
            for (c, x) in x.iter().enumerate() {
                let mut e = x - x0[c];
                if p.kind.airborne() && c == vx {
                    e += air_error;
                }
                for (j, d) in du.iter_mut().enumerate() {
                    *d += ((1.0 - s) * k0[(j, c)] + s * k1[(j, c)]) * e;
                }
            }
            rates = [u0[0] - du[0], u0[1] - du[1]];
        }
        for (j, surface) in [limits.bodyflap, limits.elevon].iter().enumerate() {
            let max = surface.rate_radps();
            let mut r = rates[j].clamp(-max, max);
            let (lo, hi) = surface.range_rad();
            let d = x[surfaces_at[j]];
            if (d >= hi && r > 0.0) || (d <= lo && r < 0.0) {
                r = 0.0;
            }
            rates[j] = r;
        }
        Command { rates, plan_time: tp }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::dynamics::tests::shuttle;

    /// The angle-of-attack weight is `cᵀc/dα²` with `c` the gradient of
    /// the model's own angle of attack (in wind): against central
    /// differences of the alpha the dynamics derive.
    #[test]
    fn the_alpha_weight_is_the_gradient_of_the_models_alpha() {
        let mut m = shuttle();
        m.env.wind.headwind_mps = 6.0;
        let d = 1f64.to_radians();
        let x = vec![2000.0, 3000.0, 150.0, -40.0, -5.0 * d, 0.01, 3.0 * d, -2.0 * d];
        let alpha = |y: &[f64]| m.rhs(PhaseKind::Glide, y, &[0.0, 0.0], false).1.alpha.v;
        let w = alpha_weight(&m, PhaseKind::Glide, &x);
        let da = alpha_deviation(PhaseKind::Glide).unwrap();
        let mut c = vec![0.0; x.len()];
        for (j, cj) in c.iter_mut().enumerate() {
            let h = 1e-6 * (1.0 + x[j].abs());
            let (mut p, mut q) = (x.clone(), x.clone());
            p[j] += h;
            q[j] -= h;
            *cj = (alpha(&p) - alpha(&q)) / (2.0 * h);
        }
        for i in 0..x.len() {
            for j in 0..x.len() {
                let want = c[i] * c[j] / (da * da);
                // The weight leaves the wind's height derivative out (no
                // shear here, so it is exact).
                assert!(
                    (w[(i, j)] - want).abs() <= 1e-6 * (1.0 + want.abs()),
                    "[{i},{j}] {} vs {want}",
                    w[(i, j)]
                );
            }
        }
    }

    /// The command saturates as the actuator does: at the rate limit, and
    /// to zero against a travel stop.
    #[test]
    fn the_command_is_saturated_by_rate_and_travel() {
        let m = shuttle();
        let t: Vec<f64> = vec![0.0, 1.0, 2.0];
        let x0 = vec![0.0, 1000.0, 150.0, -40.0, -0.1, 0.0, 0.0, 0.0];
        let plan = PlanPhase {
            kind: PhaseKind::Glide,
            t: t.clone(),
            x: vec![x0.clone(); 3],
            u: vec![vec![0.0, 0.0]; 3],
            xdot: vec![vec![0.0; 8]; 3],
            schedule: Schedule::Time,
            sigma: t,
            hermite_simpson: false,
        };
        // A gain that turns a pitch error into a huge rate command.
        let mut k = DMatrix::zeros(2, 8);
        k[(0, 4)] = -1e3;
        k[(1, 4)] = 1e3;
        let tp = TrackedPhase { plan, gains: vec![k; 3] };
        let lim = m.surfaces;
        let mut x = x0.clone();
        x[4] += 0.01;
        let c = tp.command(&m, &x, 0.5, 0.0, [6, 7], &lim);
        assert_eq!(c.rates, [lim.bodyflap.rate_radps(), -lim.elevon.rate_radps()]);
        // On the body flap's upper stop and the elevon's lower one, the
        // same command pushes neither further.
        x[6] = lim.bodyflap.range_rad().1;
        x[7] = lim.elevon.range_rad().0;
        let c = tp.command(&m, &x, 0.5, 0.0, [6, 7], &lim);
        assert_eq!(c.rates, [0.0, 0.0]);
    }
}
