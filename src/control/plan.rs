//! A verified plan as a tracker reads it: each phase's states and controls
//! in SI at the plan's points, the dynamics there (the slopes of the
//! states' cubic interpolant), the variable that schedules the phase's
//! gains, and the model's exact Jacobians along it.

use crate::io::results::{PhaseResult, Results};
use crate::model::dynamics::{Model, PhaseKind, AIR_NX, BRAKE_NX, DEROT_NX, NU};
use crate::model::jet::Jet;
use nalgebra::DMatrix;

/// Why a results file cannot be tracked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// A phase lacks a state or control, or its samples do not fit.
    #[error("plan phase {phase}: {reason}")]
    Phase {
        /// The phase.
        phase: String,
        /// What is wrong.
        reason: String,
    },
    /// The file is no verified landing to fly.
    #[error("the plan is not flyable: {0}")]
    NotFlyable(String),
}

/// What schedules a phase's reference and gains: a variable that stays
/// meaningful when the world changes the pace (`docs/model.md`, "The
/// tracking controller").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Schedule {
    /// The CG's altitude (the glide): the plan is tracked in space, as a
    /// glide path, not in time.
    Altitude,
    /// The main gear's height above the runway (the flare).
    GearHeight,
    /// The pitch (the derotation, from touchdown to nose-gear contact).
    Pitch,
    /// The time from the phase's start, where the plan's own variable is
    /// not monotone.
    Time,
}

/// One phase of a plan.
#[derive(Debug, Clone)]
pub struct PlanPhase {
    /// Which phase.
    pub kind: PhaseKind,
    /// Times of the plan's points from the phase's start, s.
    pub t: Vec<f64>,
    /// States at those times, SI.
    pub x: Vec<Vec<f64>>,
    /// Controls (the deflection rates), rad/s.
    pub u: Vec<Vec<f64>>,
    /// The dynamics at each point (the states' slopes).
    pub xdot: Vec<Vec<f64>>,
    /// What schedules the phase.
    pub schedule: Schedule,
    /// The scheduling variable at each point (strictly monotone unless
    /// the schedule is [`Schedule::Time`]).
    pub sigma: Vec<f64>,
    /// The points are Hermite-Simpson's (node, midpoint, node, ...): the
    /// controls are the quadratics through each interval's three.
    pub hermite_simpson: bool,
}

/// A whole plan: its phases in order and what the flown world is judged
/// against.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The phases the plan has, in flight order.
    pub phases: Vec<PlanPhase>,
    /// The flare altitude above the runway at which the glide ends, m.
    pub h_flare_m: Option<f64>,
    /// The plan's touchdown downrange (the descent's x at main-gear
    /// contact), m: the planned touchdown point on the runway.
    pub touchdown_x_m: Option<f64>,
}

/// The SI values of a results phase's named series (`names` with their
/// factors from SI to the file's unit), at each sample.
fn series(
    ph: &PhaseResult,
    map: &std::collections::BTreeMap<String, Vec<f64>>,
    names: &[(&str, f64)],
) -> Result<Vec<Vec<f64>>, PlanError> {
    let n = ph.t.len();
    let cols: Vec<&Vec<f64>> = names
        .iter()
        .map(|(name, _)| {
            map.get(*name).filter(|v| v.len() == n).ok_or_else(|| PlanError::Phase {
                phase: ph.name.clone(),
                reason: format!("no series {name} of {n} samples"),
            })
        })
        .collect::<Result<_, _>>()?;
    if cols.iter().any(|c| c.iter().any(|v| !v.is_finite())) {
        return Err(PlanError::Phase { phase: ph.name.clone(), reason: "a value is not finite".into() });
    }
    Ok((0..n).map(|i| cols.iter().zip(names).map(|(c, (_, k))| c[i] / k).collect()).collect())
}

/// The dynamics of `kind` at `x`, `u` (SI), with the gear as in the plan.
pub fn dynamics(model: &Model, kind: PhaseKind, x: &[f64], u: &[f64], gear_down: bool) -> Vec<f64> {
    model.rhs(kind, x, u, gear_down).0
}

/// The Jacobians `A = df/dx`, `B = df/du` of phase `kind` at `x`, `u`
/// (SI), from the model's jets: exact, the same code path as the NLP's.
pub fn jacobians(
    model: &Model,
    kind: PhaseKind,
    x: &[f64],
    u: &[f64],
    gear_down: bool,
) -> (DMatrix<f64>, DMatrix<f64>) {
    fn fill<const N: usize>(f: &[Jet<N>], nx: usize) -> (DMatrix<f64>, DMatrix<f64>) {
        let a = DMatrix::from_fn(nx, nx, |i, j| f[i].g[j]);
        let b = DMatrix::from_fn(nx, NU, |i, j| f[i].g[nx + j]);
        (a, b)
    }
    match kind {
        PhaseKind::Glide | PhaseKind::Flare => {
            const N: usize = AIR_NX + NU;
            let xs: [Jet<N>; AIR_NX] = std::array::from_fn(|i| Jet::variable(x[i], i));
            let us: [Jet<N>; NU] = std::array::from_fn(|j| Jet::variable(u[j], AIR_NX + j));
            fill(&model.airborne(&xs, &us, gear_down).f, AIR_NX)
        }
        PhaseKind::Derotation => {
            const N: usize = DEROT_NX + NU;
            let xs: [Jet<N>; DEROT_NX] = std::array::from_fn(|i| Jet::variable(x[i], i));
            let us: [Jet<N>; NU] = std::array::from_fn(|j| Jet::variable(u[j], DEROT_NX + j));
            fill(&model.derotation(&xs, &us).f, DEROT_NX)
        }
        PhaseKind::Braking => {
            const N: usize = BRAKE_NX + NU;
            let xs: [Jet<N>; BRAKE_NX] = std::array::from_fn(|i| Jet::variable(x[i], i));
            let us: [Jet<N>; NU] = std::array::from_fn(|j| Jet::variable(u[j], BRAKE_NX + j));
            fill(&model.braking(&xs, &us).f, BRAKE_NX)
        }
    }
}

/// The value of a phase's scheduling variable at state `x`.
pub fn sigma_of(model: &Model, schedule: Schedule, x: &[f64], t: f64) -> f64 {
    use crate::model::dynamics::{air_ix, derot_ix};
    match schedule {
        Schedule::Altitude => x[air_ix::Z],
        Schedule::GearHeight => {
            model.gear_height(Jet::<0>::constant(x[air_ix::Z]), Jet::constant(x[air_ix::THETA])).v
        }
        Schedule::Pitch => x[derot_ix::THETA],
        Schedule::Time => t,
    }
}

/// The variable a phase is scheduled on, when the plan's values of it are
/// strictly decreasing; time otherwise.
fn choose_schedule(model: &Model, kind: PhaseKind, t: &[f64], x: &[Vec<f64>]) -> (Schedule, Vec<f64>) {
    let wanted = match kind {
        PhaseKind::Glide => Schedule::Altitude,
        PhaseKind::Flare => Schedule::GearHeight,
        PhaseKind::Derotation => Schedule::Pitch,
        PhaseKind::Braking => Schedule::Time,
    };
    let values: Vec<f64> = x.iter().zip(t).map(|(x, &t)| sigma_of(model, wanted, x, t)).collect();
    if wanted == Schedule::Time || values.windows(2).all(|w| w[1] < w[0]) {
        (wanted, values)
    } else {
        (Schedule::Time, t.to_vec())
    }
}

impl Plan {
    /// The plan of a verified results file, read against the nominal
    /// `model` of its problem (whose gear the phases fly with, by phase).
    pub fn from_results(
        res: &Results,
        model: &Model,
        gear_down: &dyn Fn(PhaseKind) -> bool,
    ) -> Result<Plan, PlanError> {
        let mut phases = Vec::new();
        for ph in &res.phases {
            let kind = [PhaseKind::Glide, PhaseKind::Flare, PhaseKind::Derotation, PhaseKind::Braking]
                .into_iter()
                .find(|k| k.name() == ph.name)
                .ok_or_else(|| PlanError::Phase {
                    phase: ph.name.clone(),
                    reason: "an unknown phase".into(),
                })?;
            if ph.t.len() < 2 {
                return Err(PlanError::Phase {
                    phase: ph.name.clone(),
                    reason: "fewer than two samples".into(),
                });
            }
            let x = series(ph, &ph.states, kind.states())?;
            let u = series(ph, &ph.controls, kind.controls())?;
            let t0 = ph.t[0];
            let t: Vec<f64> = ph.t.iter().map(|v| v - t0).collect();
            if t.windows(2).any(|w| w[1] < w[0]) {
                return Err(PlanError::Phase { phase: ph.name.clone(), reason: "times out of order".into() });
            }
            let gear = gear_down(kind);
            let xdot = x.iter().zip(&u).map(|(x, u)| dynamics(model, kind, x, u, gear)).collect();
            let (schedule, sigma) = choose_schedule(model, kind, &t, &x);
            let hermite_simpson = t.len() % 2 == 1
                && (0..t.len() / 2).all(|k| {
                    let (a, m, b) = (t[2 * k], t[2 * k + 1], t[2 * k + 2]);
                    (m - 0.5 * (a + b)).abs() <= 1e-9 * (1.0 + b.abs())
                });
            phases.push(PlanPhase { kind, t, x, u, xdot, schedule, sigma, hermite_simpson });
        }
        if phases.is_empty() {
            return Err(PlanError::NotFlyable("no phases".into()));
        }
        let h_flare_m = res.parameters.get("h_flare_m").copied();
        let touchdown_x_m = res.touchdown.as_ref().map(|t| t.x_m);
        Ok(Plan { phases, h_flare_m, touchdown_x_m })
    }

    /// The phase of `kind`, if the plan has it.
    pub fn phase(&self, kind: PhaseKind) -> Option<&PlanPhase> {
        self.phases.iter().find(|p| p.kind == kind)
    }
}

/// The most states a phase has.
const MAX_NX: usize = 8;

impl PlanPhase {
    /// The interval `[i, i + 1]` of the plan's points holding time `t`, and
    /// the fraction of the way through it (clamped to the plan).
    pub fn at_time(&self, t: f64) -> (usize, f64) {
        let n = self.t.len();
        if t <= self.t[0] {
            return (0, 0.0);
        }
        if t >= self.t[n - 1] {
            return (n - 2, 1.0);
        }
        let i = self.t.partition_point(|&v| v <= t).clamp(1, n - 1) - 1;
        let h = self.t[i + 1] - self.t[i];
        (i, if h > 0.0 { (t - self.t[i]) / h } else { 0.0 })
    }

    /// The states at time `t` from the phase's start: on each interval of
    /// the plan's points the cubic through its ends with the dynamics as
    /// slopes (the collocation's own state interpolant).
    pub fn state_at(&self, t: f64) -> Vec<f64> {
        let (i, s) = self.at_time(t);
        let mut x = [0.0; MAX_NX];
        let n = self.state_in(i, s, &mut x);
        x[..n].to_vec()
    }

    /// The states a fraction `s` through interval `i`, into `out`; returns
    /// their number.
    fn state_in(&self, i: usize, s: f64, out: &mut [f64; MAX_NX]) -> usize {
        let h = self.t[i + 1] - self.t[i];
        let (h00, h10, h01, h11) = (
            2.0 * s * s * s - 3.0 * s * s + 1.0,
            s * s * s - 2.0 * s * s + s,
            -2.0 * s * s * s + 3.0 * s * s,
            s * s * s - s * s,
        );
        let n = self.x[i].len().min(MAX_NX);
        for (k, o) in out.iter_mut().enumerate().take(n) {
            *o = h00 * self.x[i][k]
                + h10 * h * self.xdot[i][k]
                + h01 * self.x[i + 1][k]
                + h11 * h * self.xdot[i + 1][k];
        }
        n
    }

    /// The controls at time `t`: Hermite-Simpson's quadratic through an
    /// interval's node, midpoint and node (the control the verification
    /// flies), or linear between the plan's points of another scheme.
    pub fn control_at(&self, t: f64) -> Vec<f64> {
        let (i, s) = self.at_time(t);
        if !self.hermite_simpson {
            return (0..self.u[i].len())
                .map(|k| self.u[i][k] + s * (self.u[i + 1][k] - self.u[i][k]))
                .collect();
        }
        let a = i - i % 2;
        let (t0, t2) = (self.t[a], self.t[a + 2]);
        let r = if t2 > t0 { ((t - t0) / (t2 - t0)).clamp(0.0, 1.0) } else { 0.0 };
        let (la, lm, lb) = ((1.0 - r) * (1.0 - 2.0 * r), 4.0 * r * (1.0 - r), r * (2.0 * r - 1.0));
        (0..self.u[a].len())
            .map(|k| la * self.u[a][k] + lm * self.u[a + 1][k] + lb * self.u[a + 2][k])
            .collect()
    }

    /// The time of the plan at which its scheduling variable takes the
    /// value `sigma` (clamped to the plan's range): the inverse of the
    /// variable's interpolant, by bisection within its interval.
    pub fn time_of(&self, model: &Model, sigma: f64) -> f64 {
        if self.schedule == Schedule::Time {
            return sigma.clamp(self.t[0], self.t[self.t.len() - 1]);
        }
        // Decreasing: the first point at or below sigma.
        let n = self.sigma.len();
        if sigma >= self.sigma[0] {
            return self.t[0];
        }
        if sigma <= self.sigma[n - 1] {
            return self.t[n - 1];
        }
        let j = self.sigma.partition_point(|&v| v > sigma).clamp(1, n - 1);
        let (t0, t1) = (self.t[j - 1], self.t[j]);
        let mut x = [0.0; MAX_NX];
        // Within the interval `j - 1`: no search, no allocation.
        let mut f = |t: f64| {
            let n = self.state_in(j - 1, if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 }, &mut x);
            sigma_of(model, self.schedule, &x[..n], t) - sigma
        };
        // Regula falsi, Illinois' variant, on the bracket (f falls from
        // positive to not positive): superlinear where the cubic is
        // smooth, never leaving the bracket.
        let (mut lo, mut hi) = (t0, t1);
        let (mut f_lo, mut f_hi) = (self.sigma[j - 1] - sigma, self.sigma[j] - sigma);
        let mut side = 0i8;
        for _ in 0..100 {
            if hi - lo <= 1e-12 * (1.0 + hi.abs()) {
                break;
            }
            let mut m = if f_lo != f_hi { hi - f_hi * (hi - lo) / (f_hi - f_lo) } else { 0.5 * (lo + hi) };
            if !(m > lo && m < hi) {
                m = 0.5 * (lo + hi);
            }
            let fm = f(m);
            if fm == 0.0 {
                return m;
            }
            if fm > 0.0 {
                lo = m;
                f_lo = fm;
                if side == 1 {
                    f_hi *= 0.5;
                }
                side = 1;
            } else {
                hi = m;
                f_hi = fm;
                if side == -1 {
                    f_lo *= 0.5;
                }
                side = -1;
            }
            if fm.abs() <= 1e-12 * (1.0 + sigma.abs()) {
                return m;
            }
        }
        0.5 * (lo + hi)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::dynamics::tests::shuttle;

    /// A state of each phase inside the data, and its rates.
    fn points() -> Vec<(PhaseKind, Vec<f64>, Vec<f64>, bool)> {
        let d = 1f64.to_radians();
        vec![
            (
                PhaseKind::Glide,
                vec![100.0, 8000.0, 180.0, -60.0, -12.0 * d, 0.01, 2.0 * d, -3.0 * d],
                vec![0.01, -0.02],
                false,
            ),
            (
                PhaseKind::Flare,
                vec![3.9e4, 120.0, 120.0, -6.0, 6.0 * d, 0.02, 5.0 * d, 1.0 * d],
                vec![-0.01, 0.03],
                true,
            ),
            (
                PhaseKind::Derotation,
                vec![5.0, 95.0, 10.0 * d, -0.02, 3.0 * d, 2.0 * d],
                vec![0.0, 0.01],
                true,
            ),
            (PhaseKind::Braking, vec![300.0, 60.0, 3.0 * d, 2.0 * d], vec![0.0, 0.0], true),
        ]
    }

    #[test]
    fn the_jacobians_are_the_central_differences_of_the_dynamics() {
        let mut m = shuttle();
        // In a sheared wind, so that the wind's height derivative is in A.
        m.env.wind.headwind_mps = 8.0;
        m.env.wind.shear = Some(crate::model::dynamics::Shear {
            profile: crate::model::dynamics::ShearProfile::Log,
            reference_height_m: 10.0,
            roughness_m: 0.03,
            exponent: 1.0 / 7.0,
        });
        for (kind, x, u, gear) in points() {
            let (a, b) = jacobians(&m, kind, &x, &u, gear);
            let fd = |v: &[f64], w: &[f64], j: usize, on_x: bool| {
                let h = 1e-6 * (1.0 + if on_x { v[j].abs() } else { w[j].abs() });
                let (mut vp, mut vm, mut wp, mut wm) = (v.to_vec(), v.to_vec(), w.to_vec(), w.to_vec());
                if on_x {
                    vp[j] += h;
                    vm[j] -= h;
                } else {
                    wp[j] += h;
                    wm[j] -= h;
                }
                let (fp, fm) = (dynamics(&m, kind, &vp, &wp, gear), dynamics(&m, kind, &vm, &wm, gear));
                fp.iter().zip(&fm).map(|(p, q)| (p - q) / (2.0 * h)).collect::<Vec<_>>()
            };
            for j in 0..x.len() {
                let col = fd(&x, &u, j, true);
                for (i, c) in col.iter().enumerate() {
                    assert!(
                        (a[(i, j)] - c).abs() <= 1e-5 * (1.0 + c.abs()),
                        "{kind:?} A[{i},{j}] {} vs {c}",
                        a[(i, j)]
                    );
                }
            }
            for j in 0..u.len() {
                let col = fd(&x, &u, j, false);
                for (i, c) in col.iter().enumerate() {
                    assert!(
                        (b[(i, j)] - c).abs() <= 1e-5 * (1.0 + c.abs()),
                        "{kind:?} B[{i},{j}] {} vs {c}",
                        b[(i, j)]
                    );
                }
            }
        }
    }

    /// A plan phase of a known cubic: the interpolant reproduces it, and
    /// the scheduling variable's inverse is the inverse.
    #[test]
    fn the_interpolant_is_the_cubic_and_time_of_inverts_the_schedule() {
        let m = shuttle();
        // z(t) = 1000 - 20 t - 0.5 t², vz = z'; the other states constant.
        let z = |t: f64| 1000.0 - 20.0 * t - 0.5 * t * t;
        let t: Vec<f64> = (0..11).map(|k| 2.0 * f64::from(k)).collect();
        let x: Vec<Vec<f64>> =
            t.iter().map(|&t| vec![0.0, z(t), 100.0, -20.0 - t, 0.1, 0.0, 0.0, 0.0]).collect();
        let xdot: Vec<Vec<f64>> =
            t.iter().map(|&t| vec![100.0, -20.0 - t, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0]).collect();
        let (schedule, sigma) = choose_schedule(&m, PhaseKind::Glide, &t, &x);
        assert_eq!(schedule, Schedule::Altitude);
        let p = PlanPhase {
            kind: PhaseKind::Glide,
            t,
            x,
            u: vec![vec![0.0, 0.0]; 11],
            xdot,
            schedule,
            sigma,
            hermite_simpson: false,
        };
        for tq in [0.0, 0.7, 3.3, 9.99, 13.0, 20.0] {
            // A cubic Hermite interpolant with exact slopes is exact for a
            // quadratic.
            assert!((p.state_at(tq)[crate::model::dynamics::air_ix::Z] - z(tq)).abs() < 1e-9, "{tq}");
            let back = p.time_of(&m, z(tq));
            assert!((back - tq).abs() < 1e-9, "{tq}: {back}");
        }
        // Beyond the plan's range: its ends.
        assert_eq!(p.time_of(&m, 2000.0), 0.0);
        assert_eq!(p.time_of(&m, -1e6), 20.0);
    }
}
