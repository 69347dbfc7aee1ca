//! The thesis' three simulators (thesis §5.1.2-5.1.4), each a
//! black box from a few decision variables to a cost and constraints.
//!
//! - **Guidance**: point mass, `alpha` prescribed in time (`alpha1` until
//!   `T1`, linear to `alpha2` at `T2`, held), `theta = alpha + gamma`,
//!   fixed-step RK4 (`dt = 0.5 s`) until the main gear reaches the runway;
//!   cost `int_0^T1 |gamma - gamma0| dt`; touchdown constraints of the descent,
//!   and the problem's path limits as maxima over the flight (`nz`, Mach,
//!   no climb after `T1`). The thesis had only the alpha range; without
//!   these the swarm finds balloon flares (seen: a climb from 470 m to
//!   1140 m at +47 deg), which no altitude-scheduled tracker can follow.
//! - **Control**: the full 3-DOF model; a discrete PID (sample time = step)
//!   on `alpha - alpha_id(z)`, the guidance profile re-indexed by altitude;
//!   its output in `[-1, 1]` scales both surfaces (positive side by each
//!   upper limit, negative by each lower limit), reached through a
//!   first-order actuator within the rate limits; cost
//!   `int |alpha - alpha_id| dt`; no constraints.
//! - **Landing**: from the controlled touchdown through the impact map,
//!   body flap and elevon commanded by 50 + 50 knots spread over a free
//!   duration `T` (linear between knots, the last one held), reached through
//!   the same rate-limited actuator; derotation to nose-gear contact, then
//!   the braking roll with the deflections held (as in the collocation landing) to the stop
//!   speed; cost `int_0^T |q - q0| dt` (after the stop `q = 0`); the stop
//!   must come by `T` within the runway, nose contact within the pitch-rate
//!   limit, the gear loaded.
//!
//! Every stage steps with the same zero-order-hold loop ([`march`]): the
//! command is computed at the start of a step and held through it, the
//! terminal event is located inside the last step by regula falsi on exact
//! RK4 sub-steps, so costs and constraints vary continuously with the
//! decision variables (finite differences need that).

use super::fd::{Constraint, Outcome, Shot};
use crate::io::problem::{initial_velocity, Problem};
use crate::model::dynamics::{Model, AIR_NX, BRAKE_NX, DEROT_NX};
use crate::model::jet::Jet;
use crate::nlp::INF;
use crate::sim::integrate::rk4_step;
use crate::sim::SimError;

use crate::model::RAD_PER_DEG;

/// A stepped trajectory: samples, and the command held from each sample
/// over the following step (the last one repeated).
#[derive(Debug, Clone, Default)]
pub struct Marched {
    /// Times, s.
    pub t: Vec<f64>,
    /// States (with the cost integral last).
    pub y: Vec<Vec<f64>>,
    /// Held commands.
    pub held: Vec<Vec<f64>>,
    /// True when the terminal event ended the run.
    pub hit: bool,
}

/// Right-hand side with a held command: `(t, y, command, dy)`.
pub type HeldRhs<'a> = dyn Fn(f64, &[f64], &[f64], &mut [f64]) -> Result<(), SimError> + 'a;

/// The time grid of a march: from `t0` in steps of `dt` until `t_end`;
/// `breaks` are times a step must not straddle (profile corners).
#[derive(Debug, Clone, Copy)]
pub struct Clock<'a> {
    /// Start, s.
    pub t0: f64,
    /// Step, s.
    pub dt: f64,
    /// Latest end, s.
    pub t_end: f64,
    /// Times a step ends at rather than straddles, s.
    pub breaks: &'a [f64],
}

/// Fixed-step RK4 with a zero-order-hold controller and a falling terminal
/// event, on the time grid `clock`.
pub fn march(
    y0: &[f64],
    clock: Clock,
    control: &mut dyn FnMut(f64, &[f64]) -> Vec<f64>,
    rhs: &HeldRhs,
    event: &dyn Fn(f64, &[f64]) -> f64,
) -> Result<Marched, SimError> {
    let Clock { t0, dt, t_end, breaks } = clock;
    let mut out = Marched { t: vec![t0], y: vec![y0.to_vec()], ..Default::default() };
    let (mut t, mut y) = (t0, y0.to_vec());
    let mut next = vec![0.0; y.len()];
    while t < t_end - 1e-9 {
        let c = control(t, &y);
        let mut h = dt.min(t_end - t);
        if let Some(b) = breaks.iter().copied().find(|&b| b > t + 1e-9 && b < t + h - 1e-9) {
            h = b - t;
        }
        let mut f = |t: f64, y: &[f64], dy: &mut [f64]| rhs(t, y, &c, dy);
        rk4_step(&mut f, t, &y, h, &mut next)?;
        if !next.iter().all(|v| v.is_finite()) {
            return Err(SimError::Diverged { t });
        }
        out.held.push(c.clone());
        let g0 = event(t, &y);
        if g0 > 0.0 && event(t + h, &next) <= 0.0 {
            // Regula falsi (Illinois) on the step fraction.
            let (mut a, mut b, mut ga, mut gb) = (0.0, 1.0, g0, event(t + h, &next));
            let mut s = 1.0;
            let mut side = 0;
            for _ in 0..60 {
                s = (a * gb - b * ga) / (gb - ga);
                rk4_step(&mut f, t, &y, s * h, &mut next)?;
                let gs = event(t + s * h, &next);
                if gs.abs() < 1e-10 || (b - a) < 1e-13 {
                    break;
                }
                if gs > 0.0 {
                    a = s;
                    ga = gs;
                    if side == 1 {
                        gb *= 0.5;
                    }
                    side = 1;
                } else {
                    b = s;
                    gb = gs;
                    if side == -1 {
                        ga *= 0.5;
                    }
                    side = -1;
                }
            }
            out.t.push(t + s * h);
            out.y.push(next.clone());
            out.held.push(c);
            out.hit = true;
            return Ok(out);
        }
        t += h;
        y.copy_from_slice(&next);
        out.t.push(t);
        out.y.push(y.clone());
    }
    let last = out.held.last().cloned().unwrap_or_else(|| control(t, &y));
    out.held.push(last);
    Ok(out)
}

/// Actuator: rate towards the command, first order with time constant
/// `tau`, saturated at `rate`.
fn actuator(cmd: f64, now: f64, tau: f64, rate: f64) -> f64 {
    ((cmd - now) / tau).clamp(-rate, rate)
}

/// The guidance angle-of-attack profile.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AlphaProfile {
    /// Angle of attack until `t1`, rad.
    pub alpha1: f64,
    /// Angle of attack from `t2` on, rad.
    pub alpha2: f64,
    /// End of the glide, s.
    pub t1: f64,
    /// End of the pitch-up, s.
    pub t2: f64,
}

impl AlphaProfile {
    /// Angle of attack at time `t`.
    pub fn at(&self, t: f64) -> f64 {
        if t <= self.t1 {
            self.alpha1
        } else if t >= self.t2 {
            self.alpha2
        } else {
            self.alpha1 + (self.alpha2 - self.alpha1) * (t - self.t1) / (self.t2 - self.t1)
        }
    }
}

/// Settings of the three simulators, SI and radians, from a problem.
#[derive(Debug, Clone)]
pub struct Setup<'a> {
    /// The problem (model and limits).
    pub problem: &'a Problem,
    /// Descent start `[x, z, vx, vz]`.
    pub start: [f64; 4],
    /// Body-flap and elevon ranges, rad.
    pub ranges: [[f64; 2]; 2],
    /// Body-flap and elevon rate limits, rad/s.
    pub rates: [f64; 2],
    /// Actuator time constant, s.
    pub tau: f64,
    /// Steps of the three stages, s.
    pub dt: [f64; 3],
    /// Knots per surface of the landing.
    pub knots: usize,
    /// Bounds of gamma0, rad.
    pub gamma0_range: [f64; 2],
    /// Upper bounds of Kp, Ki, Kd.
    pub gains_max: [f64; 3],
    /// Bounds of the landing duration T, s.
    pub landing_time_range: [f64; 2],
}

impl<'a> Setup<'a> {
    /// The simulators of a problem.
    pub fn new(problem: &'a Problem) -> Self {
        let f = &problem.file;
        let sf = &problem.model.surfaces;
        let s = &f.shooting;
        let r = |v: [f64; 2]| [v[0] * RAD_PER_DEG, v[1] * RAD_PER_DEG];
        Setup {
            problem,
            start: initial_velocity(&f.initial),
            ranges: [r(sf.bodyflap.range_deg), r(sf.elevon.range_deg)],
            rates: [sf.bodyflap.rate_degps * RAD_PER_DEG, sf.elevon.rate_degps * RAD_PER_DEG],
            tau: s.actuator_tau_s,
            dt: [s.guidance_dt_s, s.control_dt_s, s.landing_dt_s],
            knots: s.landing_knots,
            gamma0_range: r(s.gamma0_range_deg),
            gains_max: s.gains_max,
            landing_time_range: s.landing_time_range_s,
        }
    }

    fn model(&self) -> &Model {
        &self.problem.model
    }

    /// Main-gear height of an airborne state `[x, z, vx, vz, theta, ..]`.
    fn gear_height(&self, z: f64, theta: f64) -> f64 {
        self.model().gear_height(Jet::<0>::constant(z), Jet::constant(theta)).v
    }

    /// Airborne right-hand side at plain numbers: `(f, alpha, gamma)`.
    fn air(&self, x: &[f64], rates: [f64; 2], gear_down: bool) -> ([f64; AIR_NX], f64, f64) {
        let xj: [Jet<0>; AIR_NX] = std::array::from_fn(|i| Jet::constant(x[i]));
        let r = self.model().airborne(&xj, &[Jet::constant(rates[0]), Jet::constant(rates[1])], gear_down);
        (std::array::from_fn(|i| r.f[i].v), r.derived.alpha.v, r.derived.gamma.v)
    }

    /// Initial pitch of the controlled descent: the problem's, or
    /// `gamma + alpha1` as the guidance starts.
    pub fn theta0(&self, alpha1: f64) -> f64 {
        let s = self.start;
        self.problem.file.initial.theta_deg.map_or(s[3].atan2(s[2]) + alpha1, |t| t * RAD_PER_DEG)
    }
}

/// The guidance flight: states `[x, z, vx, vz, J]`, and `alpha` per sample.
#[derive(Debug, Clone)]
pub struct GuidanceFlight {
    /// The stepped trajectory.
    pub run: Marched,
    /// Angle of attack per sample, rad.
    pub alpha: Vec<f64>,
    /// Pitch per sample, rad.
    pub theta: Vec<f64>,
    /// Largest load factor normal to the path.
    pub max_nz: f64,
    /// Largest Mach number.
    pub max_mach: f64,
    /// Largest vertical speed after `T1` (the flare), m/s.
    pub max_flare_vz: f64,
}

/// Longest flight of any stage, s.
const T_MAX: f64 = 1500.0;

impl Setup<'_> {
    /// Flies the guidance profile with glide target `gamma0`.
    pub fn fly_guidance(&self, prof: &AlphaProfile, gamma0: f64) -> Result<GuidanceFlight, SimError> {
        let s = self.start;
        let t1 = prof.t1;
        let rhs = |t: f64, y: &[f64], _c: &[f64], dy: &mut [f64]| -> Result<(), SimError> {
            let gamma = y[3].atan2(y[2]);
            let theta = prof.at(t) + gamma;
            let x = [y[0], y[1], y[2], y[3], theta, 0.0, 0.0, 0.0];
            let (f, _, _) = self.air(&x, [0.0, 0.0], false);
            dy[..4].copy_from_slice(&f[..4]);
            dy[4] = if t < t1 { (gamma - gamma0).abs() } else { 0.0 };
            Ok(())
        };
        let event = |t: f64, y: &[f64]| self.gear_height(y[1], prof.at(t) + y[3].atan2(y[2]));
        let y0 = [s[0], s[1], s[2], s[3], 0.0];
        let breaks = [prof.t1, prof.t2];
        let run = march(
            &y0,
            Clock { t0: 0.0, dt: self.dt[0], t_end: T_MAX, breaks: &breaks },
            &mut |_, _| Vec::new(),
            &rhs,
            &event,
        )?;
        let alpha: Vec<f64> = run.t.iter().map(|&t| prof.at(t)).collect();
        let theta: Vec<f64> = run.y.iter().zip(&alpha).map(|(y, a)| a + y[3].atan2(y[2])).collect();
        let (mut max_nz, mut max_mach, mut max_flare_vz) = (f64::NEG_INFINITY, 0.0_f64, f64::NEG_INFINITY);
        for ((t, y), th) in run.t.iter().zip(&run.y).zip(&theta) {
            let xj: [Jet<0>; AIR_NX] =
                std::array::from_fn(|i| Jet::constant([y[0], y[1], y[2], y[3], *th, 0.0, 0.0, 0.0][i]));
            let d = self.model().airborne(&xj, &[Jet::constant(0.0); 2], false).derived;
            max_nz = max_nz.max(d.nz.v);
            max_mach = max_mach.max(d.mach.v);
            if *t > prof.t1 {
                max_flare_vz = max_flare_vz.max(y[3]);
            }
        }
        Ok(GuidanceFlight { run, alpha, theta, max_nz, max_mach, max_flare_vz })
    }
}

/// `alpha_id(z)`: the guidance profile re-indexed by altitude (the samples
/// where the altitude falls below all earlier ones, so that it is a
/// function), linear between samples, held beyond.
#[derive(Debug, Clone)]
pub struct AltitudeSchedule {
    z: Vec<f64>,
    alpha: Vec<f64>,
}

impl AltitudeSchedule {
    /// The schedule of a guidance flight.
    pub fn new(g: &GuidanceFlight) -> Self {
        let (mut z, mut alpha) = (Vec::new(), Vec::new());
        for (y, a) in g.run.y.iter().zip(&g.alpha) {
            if z.last().is_none_or(|&l: &f64| y[1] < l) {
                z.push(y[1]);
                alpha.push(*a);
            }
        }
        AltitudeSchedule { z, alpha }
    }

    /// Commanded angle of attack at altitude `z`, rad.
    pub fn at(&self, z: f64) -> f64 {
        let n = self.z.len();
        if n == 0 {
            return 0.0;
        }
        if z >= self.z[0] {
            return self.alpha[0];
        }
        if z <= self.z[n - 1] {
            return self.alpha[n - 1];
        }
        // z is decreasing: find k with z[k] >= z > z[k+1].
        let k = self.z.partition_point(|&v| v >= z) - 1;
        let s = (self.z[k] - z) / (self.z[k] - self.z[k + 1]);
        self.alpha[k] + s * (self.alpha[k + 1] - self.alpha[k])
    }
}

/// PID gains on the angle-of-attack error (per rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gains {
    /// Proportional.
    pub kp: f64,
    /// Integral, 1/s.
    pub ki: f64,
    /// Derivative, s.
    pub kd: f64,
}

impl Setup<'_> {
    /// Surface commands of a PID output `u in [-1, 1]`.
    fn surfaces(&self, u: f64) -> [f64; 2] {
        std::array::from_fn(|i| if u >= 0.0 { u * self.ranges[i][1] } else { -u * self.ranges[i][0] })
    }

    /// Actuator rates towards the commands `c` from the deflections `d`.
    pub fn actuator_rates(&self, c: &[f64], d: [f64; 2]) -> [f64; 2] {
        std::array::from_fn(|i| actuator(c[i], d[i], self.tau, self.rates[i]))
    }

    /// Right-hand side of the controlled descent with the command held.
    pub fn control_rhs<'s>(
        &'s self,
        schedule: &'s AltitudeSchedule,
        z_flare: f64,
    ) -> impl Fn(f64, &[f64], &[f64], &mut [f64]) -> Result<(), SimError> + 's {
        let gear_flare = self.problem.gear_down(crate::model::dynamics::PhaseKind::Flare);
        move |_t: f64, y: &[f64], c: &[f64], dy: &mut [f64]| -> Result<(), SimError> {
            let rates = self.actuator_rates(c, [y[6], y[7]]);
            let (f, alpha, _) = self.air(&y[..AIR_NX], rates, gear_flare && y[1] < z_flare);
            dy[..AIR_NX].copy_from_slice(&f);
            dy[AIR_NX] = (alpha - schedule.at(y[1])).abs();
            Ok(())
        }
    }

    /// Flies the controlled descent: states `[x, z, vx, vz, theta, q, db,
    /// de, J]`, commands `[db_cmd, de_cmd]`. `z_flare` is the CG altitude
    /// where the glide ends (gear down below it when the problem says so).
    pub fn fly_control(
        &self,
        schedule: &AltitudeSchedule,
        gains: Gains,
        theta0: f64,
        z_flare: f64,
    ) -> Result<Marched, SimError> {
        let s = self.start;
        let dt = self.dt[1];
        let alpha_of = |y: &[f64]| y[4] - y[3].atan2(y[2]);
        let (mut integral, mut previous): (f64, Option<f64>) = (0.0, None);
        let mut control = |_t: f64, y: &[f64]| -> Vec<f64> {
            let e = alpha_of(y) - schedule.at(y[1]);
            integral += e * dt;
            let de = previous.map_or(0.0, |p| (e - p) / dt);
            previous = Some(e);
            let u = (gains.kp * e + gains.ki * integral + gains.kd * de).clamp(-1.0, 1.0);
            self.surfaces(u).to_vec()
        };
        let rhs = self.control_rhs(schedule, z_flare);
        // The surfaces start at the first command.
        let mut y0 = vec![s[0], s[1], s[2], s[3], theta0, 0.0, 0.0, 0.0, 0.0];
        let e0 = alpha_of(&y0) - schedule.at(y0[1]);
        let c0 = self.surfaces((gains.kp * e0).clamp(-1.0, 1.0));
        y0[6] = c0[0];
        y0[7] = c0[1];
        let event = |_t: f64, y: &[f64]| {
            // Tumbling or a climb to space is no landing: end the run there.
            if y[4].abs() > 1.4 || y[1] > 40_000.0 {
                -1.0
            } else {
                self.gear_height(y[1], y[4])
            }
        };
        let run = march(&y0, Clock { t0: 0.0, dt, t_end: T_MAX, breaks: &[] }, &mut control, &rhs, &event)?;
        let last = run.y.last().map_or(0.0, |y| y[4]);
        if !run.hit || last.abs() > 1.4 {
            return Err(SimError::Incomplete("the controlled vehicle did not reach the runway"));
        }
        Ok(run)
    }
}

/// The landing's decision variables.
#[derive(Debug, Clone, PartialEq)]
pub struct LandingControls {
    /// Knot span, s.
    pub duration: f64,
    /// Body-flap knots, rad.
    pub bodyflap: Vec<f64>,
    /// Elevon knots, rad.
    pub elevon: Vec<f64>,
}

impl LandingControls {
    /// Commanded `[db, de]` at time `t` after touchdown.
    pub fn at(&self, t: f64) -> [f64; 2] {
        let n = self.bodyflap.len();
        let lerp = |v: &[f64]| {
            if n < 2 {
                return v.first().copied().unwrap_or(0.0);
            }
            let s = (t / self.duration).clamp(0.0, 1.0) * (n - 1) as f64;
            let k = (s.floor() as usize).min(n - 2);
            let f = s - k as f64;
            v[k] + f * (v[k + 1] - v[k])
        };
        [lerp(&self.bodyflap), lerp(&self.elevon)]
    }
}

/// The landing run: derotation `[x, vx, theta, q, db, de, J]` then braking
/// `[x, vx, db, de, J]`.
#[derive(Debug, Clone)]
pub struct LandingRun {
    /// Derotation.
    pub derotation: Marched,
    /// Braking roll.
    pub braking: Marched,
    /// Thesis cost `int_0^T |q - q0| dt`, rad.
    pub cost: f64,
}

impl Setup<'_> {
    /// Right-hand side of the derotation, `[x, vx, theta, q, db, de, J]`,
    /// the deflections commanded by the knots.
    pub fn derotation_rhs<'s>(
        &'s self,
        ctl: &'s LandingControls,
    ) -> impl Fn(f64, &[f64], &[f64], &mut [f64]) -> Result<(), SimError> + 's {
        let q0 = self.problem.file.landing.q0_degps * RAD_PER_DEG;
        move |t: f64, y: &[f64], _c: &[f64], dy: &mut [f64]| -> Result<(), SimError> {
            let rates = self.actuator_rates(&ctl.at(t), [y[4], y[5]]);
            let xj: [Jet<0>; DEROT_NX] = std::array::from_fn(|i| Jet::constant(y[i]));
            let r = self.model().derotation(&xj, &[Jet::constant(rates[0]), Jet::constant(rates[1])]);
            for i in 0..DEROT_NX {
                dy[i] = r.f[i].v;
            }
            dy[DEROT_NX] = (y[3] - q0).abs();
            Ok(())
        }
    }

    /// Right-hand side of the braking roll, `[x, vx, db, de, J]`, the
    /// deflections held.
    pub fn braking_rhs(&self) -> impl Fn(f64, &[f64], &[f64], &mut [f64]) -> Result<(), SimError> + '_ {
        let q0 = self.problem.file.landing.q0_degps * RAD_PER_DEG;
        move |_t: f64, y: &[f64], _c: &[f64], dy: &mut [f64]| -> Result<(), SimError> {
            let xj: [Jet<0>; BRAKE_NX] = std::array::from_fn(|i| Jet::constant(y[i]));
            let r = self.model().braking(&xj, &[Jet::constant(0.0); 2]);
            for i in 0..BRAKE_NX {
                dy[i] = r.f[i].v;
            }
            dy[BRAKE_NX] = q0.abs();
            Ok(())
        }
    }

    /// Flies the landing from the post-impact derotation state `x_d`.
    pub fn fly_landing(&self, x_d: &[f64; DEROT_NX], ctl: &LandingControls) -> Result<LandingRun, SimError> {
        let q0 = self.problem.file.landing.q0_degps * RAD_PER_DEG;
        let stop_speed = self.problem.file.limits.stop_speed_mps;
        let dt = self.dt[2];
        let rhs_d = self.derotation_rhs(ctl);
        let mut y0 = x_d.to_vec();
        y0.push(0.0);
        let mut none = |_: f64, _: &[f64]| Vec::new();
        let derotation =
            march(&y0, Clock { t0: 0.0, dt, t_end: 300.0, breaks: &[] }, &mut none, &rhs_d, &|_, y| y[2])?;
        if !derotation.hit {
            return Err(SimError::Incomplete("the nose gear did not come down within 300 s"));
        }
        let (t_c, yc) =
            (*derotation.t.last().unwrap_or(&0.0), derotation.y.last().cloned().unwrap_or_default());
        let rhs_b = self.braking_rhs();
        let yb = vec![yc[0], yc[1], yc[4], yc[5], yc[6]];
        let braking = march(
            &yb,
            Clock { t0: t_c, dt, t_end: t_c + 600.0, breaks: &[] },
            &mut none,
            &rhs_b,
            &|_, y| y[1] - stop_speed,
        )?;
        if !braking.hit {
            return Err(SimError::Incomplete("the braking roll did not stop within 600 s"));
        }
        let (t_s, j) = (*braking.t.last().unwrap_or(&0.0), braking.y.last().map_or(0.0, |y| y[BRAKE_NX]));
        Ok(LandingRun { derotation, braking, cost: j + q0.abs() * (ctl.duration - t_s).max(0.0) })
    }

    /// Normal load over weight, smallest along a landing run.
    pub fn min_load_factor(&self, run: &LandingRun) -> f64 {
        let m = self.model();
        let w = m.vehicle.mass_kg * crate::model::atmosphere::G0;
        let d = run.derotation.y.iter().map(|y| {
            let xj: [Jet<0>; DEROT_NX] = std::array::from_fn(|i| Jet::constant(y[i]));
            m.derotation(&xj, &[Jet::constant(0.0); 2]).derived.normal_load.v
        });
        let b = run.braking.y.iter().map(|y| {
            let xj: [Jet<0>; BRAKE_NX] = std::array::from_fn(|i| Jet::constant(y[i]));
            m.braking(&xj, &[Jet::constant(0.0); 2]).derived.normal_load.v
        });
        d.chain(b).fold(f64::INFINITY, f64::min) / w
    }
}

/// Stage 1 as a [`Shot`]: `[alpha1, alpha2, T1, T2, gamma0]`.
pub struct GuidanceShot<'a>(pub &'a Setup<'a>);

impl GuidanceShot<'_> {
    /// Profile and gamma0 of a decision vector.
    pub fn unpack(x: &[f64]) -> (AlphaProfile, f64) {
        (AlphaProfile { alpha1: x[0], alpha2: x[1], t1: x[2], t2: x[3].max(x[2] + 1e-6) }, x[4])
    }
}

impl Shot for GuidanceShot<'_> {
    fn names(&self) -> Vec<String> {
        ["alpha1", "alpha2", "T1", "T2", "gamma0"].map(String::from).to_vec()
    }
    fn lower(&self) -> Vec<f64> {
        let a = self.0.problem.file.limits.alpha_deg[0] * RAD_PER_DEG;
        vec![a, a, 1.0, 1.0, self.0.gamma0_range[0]]
    }
    fn upper(&self) -> Vec<f64> {
        let a = self.0.problem.file.limits.alpha_deg[1] * RAD_PER_DEG;
        vec![a, a, 600.0, 800.0, self.0.gamma0_range[1]]
    }
    fn constraints(&self) -> Vec<Constraint> {
        let l = &self.0.problem.file.limits;
        let t = &l.touchdown;
        vec![
            Constraint::new("touchdown_alpha", t.alpha_min_deg * RAD_PER_DEG, INF, RAD_PER_DEG),
            Constraint::new(
                "touchdown_theta",
                t.theta_range_deg[0] * RAD_PER_DEG,
                t.theta_range_deg[1] * RAD_PER_DEG,
                RAD_PER_DEG,
            ),
            Constraint::new("touchdown_vx", -INF, t.vx_max_mps, 1.0),
            Constraint::new("touchdown_vz", t.vz_range_mps[0], t.vz_range_mps[1], 1.0),
            Constraint::new("T2_after_T1", 0.0, INF, 1.0),
            Constraint::new("max_nz", -INF, l.nz_max, 0.1),
            Constraint::new("max_mach", -INF, l.mach_max, 0.01),
            Constraint::new("max_flare_vz", -INF, if l.flare_no_climb { 0.0 } else { INF }, 1.0),
        ]
    }
    fn evaluate(&self, x: &[f64]) -> Result<Outcome, SimError> {
        let (prof, gamma0) = Self::unpack(x);
        let g = self.0.fly_guidance(&prof, gamma0)?;
        if !g.run.hit {
            return Err(SimError::Incomplete("the guidance flight did not reach the runway"));
        }
        let y = g.run.y.last().cloned().unwrap_or_default();
        let (alpha, theta) = (*g.alpha.last().unwrap_or(&0.0), *g.theta.last().unwrap_or(&0.0));
        Ok(Outcome {
            cost: y[4],
            g: vec![alpha, theta, y[2], y[3], x[3] - x[2], g.max_nz, g.max_mach, g.max_flare_vz],
        })
    }
}

/// Stage 2 as a [`Shot`]: `[Kp, Ki, Kd]`.
pub struct ControlShot<'a> {
    /// Simulators.
    pub setup: &'a Setup<'a>,
    /// The guidance profile by altitude.
    pub schedule: AltitudeSchedule,
    /// Initial pitch, rad.
    pub theta0: f64,
    /// End of the glide (CG altitude), m.
    pub z_flare: f64,
}

impl Shot for ControlShot<'_> {
    fn names(&self) -> Vec<String> {
        ["Kp", "Ki", "Kd"].map(String::from).to_vec()
    }
    fn lower(&self) -> Vec<f64> {
        vec![0.0; 3]
    }
    fn upper(&self) -> Vec<f64> {
        self.setup.gains_max.to_vec()
    }
    fn constraints(&self) -> Vec<Constraint> {
        Vec::new()
    }
    fn evaluate(&self, x: &[f64]) -> Result<Outcome, SimError> {
        let gains = Gains { kp: x[0], ki: x[1], kd: x[2] };
        let run = self.setup.fly_control(&self.schedule, gains, self.theta0, self.z_flare)?;
        Ok(Outcome { cost: run.y.last().map_or(f64::INFINITY, |y| y[AIR_NX]), g: Vec::new() })
    }
}

/// Stage 3 as a [`Shot`]: `[T, B_1..B_N, E_1..E_N]`.
pub struct LandingShot<'a> {
    /// Simulators.
    pub setup: &'a Setup<'a>,
    /// Post-impact derotation state.
    pub start: [f64; DEROT_NX],
}

impl LandingShot<'_> {
    /// The controls of a decision vector.
    pub fn unpack(&self, x: &[f64]) -> LandingControls {
        let n = self.setup.knots;
        LandingControls {
            duration: x[0],
            bodyflap: x[1..1 + n].to_vec(),
            elevon: x[1 + n..1 + 2 * n].to_vec(),
        }
    }
}

impl Shot for LandingShot<'_> {
    fn names(&self) -> Vec<String> {
        let n = self.setup.knots;
        std::iter::once("T".to_string())
            .chain((1..=n).map(|i| format!("B{i}")))
            .chain((1..=n).map(|i| format!("E{i}")))
            .collect()
    }
    fn lower(&self) -> Vec<f64> {
        let (n, r) = (self.setup.knots, self.setup.ranges);
        [vec![self.setup.landing_time_range[0]], vec![r[0][0]; n], vec![r[1][0]; n]].concat()
    }
    fn upper(&self) -> Vec<f64> {
        let (n, r) = (self.setup.knots, self.setup.ranges);
        [vec![self.setup.landing_time_range[1]], vec![r[0][1]; n], vec![r[1][1]; n]].concat()
    }
    fn constraints(&self) -> Vec<Constraint> {
        let l = &self.setup.problem.file.limits;
        let nq = l.nose_contact_q_max_degps * RAD_PER_DEG;
        vec![
            Constraint::new("stop_distance", -INF, l.stop_distance_max_m, 10.0),
            Constraint::new("stopped_by_T", -INF, 0.0, 1.0),
            Constraint::new("nose_contact_q", -nq, nq, RAD_PER_DEG),
            Constraint::new("normal_load_over_weight", 0.0, INF, 0.01),
        ]
    }
    fn evaluate(&self, x: &[f64]) -> Result<Outcome, SimError> {
        let ctl = self.unpack(x);
        let run = self.setup.fly_landing(&self.start, &ctl)?;
        let yb = run.braking.y.last().cloned().unwrap_or_default();
        let t_stop = *run.braking.t.last().unwrap_or(&0.0);
        let q_c = run.derotation.y.last().map_or(0.0, |y| y[3]);
        Ok(Outcome {
            cost: run.cost,
            g: vec![yb[0] - self.start[0], t_stop - ctl.duration, q_c, self.setup.min_load_factor(&run)],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn march_holds_the_command_and_lands_the_event_inside_the_step() {
        // y' = c with the command c = -1 held: y = 1 - t reaches 0 at t = 1,
        // which a 0.3 s step straddles.
        let rhs = |_t: f64, _y: &[f64], c: &[f64], dy: &mut [f64]| -> Result<(), SimError> {
            dy[0] = c[0];
            Ok(())
        };
        let mut calls = 0;
        let mut ctl = |_t: f64, _y: &[f64]| {
            calls += 1;
            vec![-1.0]
        };
        let m =
            march(&[1.0], Clock { t0: 0.0, dt: 0.3, t_end: 10.0, breaks: &[] }, &mut ctl, &rhs, &|_, y| y[0])
                .unwrap();
        assert!(m.hit);
        assert!((m.t.last().unwrap() - 1.0).abs() < 1e-10, "{:?}", m.t);
        assert!(m.y.last().unwrap()[0].abs() < 1e-10);
        assert_eq!(m.held.len(), m.t.len());
        assert_eq!(calls, 4);
        // A break point splits a step.
        let m = march(
            &[5.0],
            Clock { t0: 0.0, dt: 0.3, t_end: 1.0, breaks: &[0.45] },
            &mut |_, _| vec![-1.0],
            &rhs,
            &|_, y| y[0],
        )
        .unwrap();
        assert!(!m.hit);
        assert!(m.t.iter().any(|t| (t - 0.45).abs() < 1e-12), "{:?}", m.t);
    }

    #[test]
    fn the_alpha_profile_and_its_altitude_schedule() {
        let p = AlphaProfile { alpha1: 0.1, alpha2: 0.3, t1: 10.0, t2: 20.0 };
        assert_eq!(p.at(5.0), 0.1);
        assert!((p.at(15.0) - 0.2).abs() < 1e-15);
        assert_eq!(p.at(25.0), 0.3);
        // Altitudes 100, 80, 90 (a climb, skipped), 60.
        let run = Marched {
            t: vec![0.0, 1.0, 2.0, 3.0],
            y: vec![vec![0.0, 100.0], vec![0.0, 80.0], vec![0.0, 90.0], vec![0.0, 60.0]],
            held: Vec::new(),
            hit: true,
        };
        let g = GuidanceFlight {
            run,
            alpha: vec![1.0, 2.0, 9.0, 4.0],
            theta: vec![0.0; 4],
            max_nz: 1.0,
            max_mach: 0.5,
            max_flare_vz: 0.0,
        };
        let s = AltitudeSchedule::new(&g);
        assert_eq!(s.at(120.0), 1.0);
        assert!((s.at(90.0) - 1.5).abs() < 1e-12);
        assert!((s.at(70.0) - 3.0).abs() < 1e-12);
        assert_eq!(s.at(10.0), 4.0);
    }

    #[test]
    fn landing_knots_interpolate_and_hold() {
        let c =
            LandingControls { duration: 10.0, bodyflap: vec![0.0, 1.0, 3.0], elevon: vec![2.0, 2.0, 2.0] };
        assert_eq!(c.at(0.0), [0.0, 2.0]);
        assert!((c.at(2.5)[0] - 0.5).abs() < 1e-12);
        assert!((c.at(7.5)[0] - 2.0).abs() < 1e-12);
        assert_eq!(c.at(50.0), [3.0, 2.0]);
    }
}
