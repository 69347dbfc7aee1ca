//! The guess law: a simple closed-loop guidance that flies the vehicle from
//! the descent's initial state to main-gear touchdown and through the
//! roll-out to a stop. It is the automatic initial guess of the collocation
//! solver (a reasonable trajectory, not an optimum).
//!
//! Airborne, the outer loop commands a flight-path angle (the glide slope
//! `gamma0`, then in the flare the angle of the exponential flare law
//! `vz_ref = -h/tau - s_td`, h the main-gear height) through a load factor
//! `nz_cmd = cos(gamma) + V k_gamma (gamma_cmd - gamma) / g` (at most
//! `nz_max`); the angle of attack that gives that lift is found by
//! inverting the CL table; the pitch attitude `gamma + alpha_cmd` is tracked
//! by a pitch-rate command, and the elevon is set by dynamic inversion of
//! the pitch acceleration, within its range and rate limits. The body flap
//! is held. On the runway the same inversion tracks the derotation rate
//! `q0`; the braking roll holds the deflections.

use super::integrate::{rk4, Direction, Event};
use super::SimError;
use crate::io::problem::{initial_velocity, Problem};
use crate::model::aero::Condition;
use crate::model::atmosphere::air;
use crate::model::dynamics::{air_ix, brake_ix, derot_ix, Model, AIR_NX, BRAKE_NX, DEROT_NX, NU};
use crate::model::jet::Jet;

/// Settings of the guess law (SI, rad).
#[derive(Debug, Clone, Copy)]
pub struct GuessLaw {
    /// Glide-slope target, rad.
    pub gamma0: f64,
    /// CG height above the runway that ends the glide, m.
    pub h_flare: f64,
    /// Flare-law time constant, s.
    pub tau: f64,
    /// Flare-law touchdown sink rate, m/s.
    pub sink: f64,
    /// Angle-of-attack range used by the law, rad.
    pub alpha_range: [f64; 2],
    /// Largest commanded load factor.
    pub nz_max: f64,
    /// Largest commanded pitch rate, rad/s.
    pub q_max: f64,
    /// Elevon range, rad.
    pub elevon_range: [f64; 2],
    /// Elevon rate limit, rad/s.
    pub elevon_rate: f64,
    /// Derotation pitch-rate target, rad/s.
    pub q0: f64,
    /// Speed that ends the braking roll, m/s.
    pub stop_speed: f64,
    /// Gear down in the flare.
    pub gear_down_in_flare: bool,
}

/// One simulated phase: times, states and controls at the accepted steps.
#[derive(Debug, Clone, Default)]
pub struct SimPhase {
    /// Phase name.
    pub name: String,
    /// Times, s.
    pub t: Vec<f64>,
    /// States.
    pub x: Vec<Vec<f64>>,
    /// Controls (deflection rates), rad/s.
    pub u: Vec<Vec<f64>>,
}

/// A flight from the initial state to the stop.
#[derive(Debug, Clone, Default)]
pub struct Flight {
    /// Glide, flare, derotation, braking (as far as flown).
    pub phases: Vec<SimPhase>,
    /// Airborne state at touchdown (before the impact map).
    pub touchdown: Option<Vec<f64>>,
    /// Derotation state right after the impact map.
    pub after_impact: Option<Vec<f64>>,
}

/// Step of the guess flight's fixed-step RK4, s. The law saturates its
/// rates (a non-smooth right-hand side that makes adaptive steppers crawl);
/// a guess needs no more accuracy than this.
const DT: f64 = 0.05;

impl GuessLaw {
    /// The law configured from a problem's limits and descent settings. The
    /// commanded angle of attack keeps 5 deg inside the alpha range (and at
    /// most 20 deg), so that the law's own overshoot stays inside the limits.
    pub fn from_problem(p: &Problem) -> GuessLaw {
        let f = &p.file;
        let l = &f.limits;
        let r = |v: [f64; 2]| [v[0].to_radians(), v[1].to_radians()];
        GuessLaw {
            gamma0: f.descent.gamma0_deg.to_radians(),
            h_flare: f.descent.h_flare_m,
            tau: f.descent.flare_tau_s,
            sink: f.descent.flare_sink_mps,
            alpha_range: [(l.alpha_deg[0] + 5.0).to_radians(), (l.alpha_deg[1] - 5.0).min(20.0).to_radians()],
            nz_max: l.nz_max,
            q_max: l.q_max_degps.to_radians(),
            elevon_range: r(p.model.surfaces.elevon.range_deg),
            elevon_rate: p.model.surfaces.elevon.rate_degps.to_radians(),
            q0: f.landing.q0_degps.to_radians(),
            stop_speed: l.stop_speed_mps,
            gear_down_in_flare: p.gear_down(crate::model::dynamics::PhaseKind::Flare),
        }
    }

    /// The airborne state the law starts from: the problem's initial state,
    /// with the pitch and elevon the law would choose where the problem
    /// leaves them free.
    pub fn initial_state(&self, p: &Problem) -> [f64; AIR_NX] {
        let init = &p.file.initial;
        let s = initial_velocity(init);
        let (theta, de) = self.initial_attitude(&p.model, s);
        [
            s[0],
            s[1],
            s[2],
            s[3],
            init.theta_deg.map_or(theta, f64::to_radians),
            init.q_degps.to_radians(),
            init.bodyflap_deg.unwrap_or(0.0).to_radians(),
            init.elevon_deg.map_or(de, f64::to_radians),
        ]
    }

    /// Angle of attack whose lift coefficient is `cl_req` (clamped to the
    /// law's alpha range).
    fn alpha_for_cl(&self, model: &Model, mach: f64, db: f64, de: f64, cl_req: f64) -> f64 {
        let cl = |a: f64| {
            model.aero.lift(&Condition {
                mach: Jet::<1>::constant(mach),
                alpha: Jet::variable(a, 0),
                elevon: Jet::constant(de),
                bodyflap: Jet::constant(db),
                h_over_b: None,
                gear_down: false,
            })
        };
        let [lo, hi] = self.alpha_range;
        let (clo, chi) = (cl(lo).v, cl(hi).v);
        if cl_req <= clo {
            return lo;
        }
        if cl_req >= chi {
            return hi;
        }
        let (mut a, mut b) = (lo, hi);
        let mut x = 0.5 * (lo + hi);
        for _ in 0..40 {
            let c = cl(x);
            let r = c.v - cl_req;
            if r.abs() < 1e-10 {
                break;
            }
            if r < 0.0 {
                a = x;
            } else {
                b = x;
            }
            let n = x - r / c.g[0];
            x = if c.g[0] > 0.0 && n > a && n < b { n } else { 0.5 * (a + b) };
        }
        x
    }

    /// Elevon rate that drives the pitch acceleration `qd` (computed by
    /// `pitch_accel` as a jet in the elevon) towards `qd_cmd`.
    fn elevon_rate(&self, de: f64, qd: Jet<1>, qd_cmd: f64) -> f64 {
        let slope = qd.g[0];
        let target = if slope.abs() > 1e-9 { de + (qd_cmd - qd.v) / slope } else { de };
        let [lo, hi] = self.elevon_range;
        let target = target.clamp(lo, hi);
        (8.0 * (target - de)).clamp(-self.elevon_rate, self.elevon_rate)
    }

    /// Airborne controls `[ddb, dde]` at state `x` (`flare` selects the
    /// flare law).
    pub fn airborne_controls(&self, model: &Model, x: &[f64], flare: bool) -> [f64; NU] {
        let veh = &model.vehicle;
        let (z, vx, vz, theta, q, db, de) = (x[1], x[2], x[3], x[4], x[5], x[6], x[7]);
        let v = (vx * vx + vz * vz).sqrt();
        let gamma = vz.atan2(vx);
        // The lift and the angle of attack follow the air-relative velocity
        // (in a 30 m/s tailwind the ground speed overstates the airspeed
        // so much that a law reading it never reached the flare).
        let vxa = model.env.air_vx(Jet::<0>::constant(vx), Jet::constant(z)).v;
        let va = (vxa * vxa + vz * vz).sqrt();
        let gamma_air = vz.atan2(vxa);
        let atm = air(Jet::<0>::constant(z));
        let qbar = 0.5 * atm.rho.v * va * va;
        let mach = va / atm.sound_speed.v;
        let g = crate::model::atmosphere::G0;
        let (gamma_cmd, k_gamma) = if flare {
            let h = model.gear_height(Jet::<0>::constant(z), Jet::constant(theta)).v.max(0.0);
            let vz_ref = -h / self.tau - self.sink;
            ((vz_ref / v).clamp(-0.9, 0.9).asin(), 1.5)
        } else {
            (self.gamma0, 0.25)
        };
        let nz_cmd = (gamma.cos() + v * k_gamma * (gamma_cmd - gamma) / g).clamp(0.0, self.nz_max);
        let cl_req = nz_cmd * veh.mass_kg * g / (veh.xld * qbar * veh.wing_area_m2);
        let alpha_cmd = self.alpha_for_cl(model, mach, db, de, cl_req);
        let q_cmd = (1.0 * (gamma_air + alpha_cmd - theta)).clamp(-0.8 * self.q_max, 0.8 * self.q_max);
        let qd_cmd = 2.0 * (q_cmd - q);
        let mut xj: [Jet<1>; AIR_NX] = std::array::from_fn(|i| Jet::constant(x[i]));
        xj[air_ix::DE] = Jet::variable(de, 0);
        let gear = flare && self.gear_down_in_flare;
        let qd = model.airborne(&xj, &[Jet::constant(0.0); NU], gear).f[air_ix::Q];
        [0.0, self.elevon_rate(de, qd, qd_cmd)]
    }

    /// Derotation controls at state `x`.
    pub fn derotation_controls(&self, model: &Model, x: &[f64]) -> [f64; NU] {
        use derot_ix as d;
        let mut xj: [Jet<1>; DEROT_NX] = std::array::from_fn(|i| Jet::constant(x[i]));
        xj[d::DE] = Jet::variable(x[d::DE], 0);
        let qd = model.derotation(&xj, &[Jet::constant(0.0); NU]).f[d::Q];
        [0.0, self.elevon_rate(x[d::DE], qd, 2.0 * (self.q0 - x[d::Q]))]
    }

    /// Initial pitch attitude and elevon the law would choose at the
    /// initial state `[x, z, vx, vz]` (theta, de).
    pub fn initial_attitude(&self, model: &Model, s: [f64; 4]) -> (f64, f64) {
        let veh = &model.vehicle;
        let vxa = model.env.air_vx(Jet::<0>::constant(s[2]), Jet::constant(s[1])).v;
        let v = (vxa * vxa + s[3] * s[3]).sqrt();
        let gamma = s[3].atan2(vxa);
        let atm = air(Jet::<0>::constant(s[1]));
        let qbar = 0.5 * atm.rho.v * v * v;
        let mach = v / atm.sound_speed.v;
        let nz = self.nz_max.min(1.5);
        let cl_req = nz * veh.mass_kg * crate::model::atmosphere::G0 / (veh.xld * qbar * veh.wing_area_m2);
        let alpha = self.alpha_for_cl(model, mach, 0.0, 0.0, cl_req);
        let [lo, hi] = self.elevon_range;
        let de = model.trim_elevon(mach.min(0.98), alpha, 0.0, s[1], lo, hi).unwrap_or(0.0);
        (gamma + alpha, de)
    }

    /// Flies the whole sequence from the airborne state `x0`.
    pub fn fly(&self, model: &Model, x0: &[f64; AIR_NX]) -> Result<Flight, SimError> {
        let runway = model.env.runway_elevation_m;
        let mut flight = Flight::default();

        // Glide, until the CG is h_flare above the runway.
        let rhs_air = |flare: bool| {
            move |t: f64, x: &[f64], dx: &mut [f64]| -> Result<(), SimError> {
                let u = self.airborne_controls(model, x, flare);
                let xj: [Jet<0>; AIR_NX] = std::array::from_fn(|i| Jet::constant(x[i]));
                let uj = [Jet::constant(u[0]), Jet::constant(u[1])];
                let r = model.airborne(&xj, &uj, flare && self.gear_down_in_flare);
                for i in 0..AIR_NX {
                    dx[i] = r.f[i].v;
                }
                if dx.iter().all(|v| v.is_finite()) {
                    Ok(())
                } else {
                    Err(SimError::NonFinite { t })
                }
            }
        };
        let h_flare = self.h_flare;
        let glide_end = [Event {
            g: Box::new(move |_t, x: &[f64]| x[air_ix::Z] - runway - h_flare),
            direction: Direction::Falling,
        }];
        let mut f = rhs_air(false);
        let glide = rk4(&mut f, 0.0, x0, DT, 900.0, &glide_end)?;
        let Some(hit) = glide.event.clone() else {
            return Err(SimError::NoEvent { what: "reach the flare altitude", limit_s: 900.0 });
        };
        flight.phases.push(self.sample_air(model, "glide", &glide.t, &glide.y, false));

        // Flare, until the main gear touches.
        let m = model.clone();
        let td = [Event {
            g: Box::new(move |_t, x: &[f64]| {
                m.gear_height(Jet::<0>::constant(x[air_ix::Z]), Jet::constant(x[air_ix::THETA])).v
            }),
            direction: Direction::Falling,
        }];
        let mut f = rhs_air(true);
        let flare = rk4(&mut f, hit.t, &hit.y, DT, hit.t + 300.0, &td)?;
        let Some(hit) = flare.event.clone() else {
            return Err(SimError::NoEvent { what: "touch down", limit_s: 300.0 });
        };
        flight.phases.push(self.sample_air(model, "flare", &flare.t, &flare.y, true));
        flight.touchdown = Some(hit.y.clone());

        // Impact map, then the landing roll.
        let td: [f64; AIR_NX] = std::array::from_fn(|i| hit.y[i]);
        let x_d = model.after_impact(&td);
        flight.after_impact = Some(x_d.to_vec());
        let landing = self.fly_landing(model, hit.t, &x_d)?;
        flight.phases.extend(landing);
        Ok(flight)
    }

    /// Flies the derotation (tracking `q0`) from the post-impact state
    /// `x_d` at time `t0`, then the braking roll with the deflections held.
    pub fn fly_landing(
        &self,
        model: &Model,
        t0: f64,
        x_d: &[f64; DEROT_NX],
    ) -> Result<Vec<SimPhase>, SimError> {
        let mut f_d = |_t: f64, x: &[f64], dx: &mut [f64]| -> Result<(), SimError> {
            let u = self.derotation_controls(model, x);
            let xj: [Jet<0>; DEROT_NX] = std::array::from_fn(|i| Jet::constant(x[i]));
            let r = model.derotation(&xj, &[Jet::constant(u[0]), Jet::constant(u[1])]);
            for i in 0..DEROT_NX {
                dx[i] = r.f[i].v;
            }
            Ok(())
        };
        let nose = [Event { g: Box::new(|_t, x: &[f64]| x[derot_ix::THETA]), direction: Direction::Falling }];
        let derot = rk4(&mut f_d, t0, x_d, DT, t0 + 200.0, &nose)?;
        let Some(hit) = derot.event.clone() else {
            return Err(SimError::NoEvent { what: "bring the nose gear down", limit_s: 200.0 });
        };
        let mut ph =
            SimPhase { name: "derotation".into(), t: derot.t.clone(), x: derot.y.clone(), u: Vec::new() };
        ph.u = derot.y.iter().map(|x| self.derotation_controls(model, x).to_vec()).collect();
        let mut out = vec![ph];

        // Braking roll with the deflections held.
        use derot_ix as d;
        let x_b = vec![hit.y[d::X], hit.y[d::VX], hit.y[d::DB], hit.y[d::DE]];
        let mut f_b = |_t: f64, x: &[f64], dx: &mut [f64]| -> Result<(), SimError> {
            let xj: [Jet<0>; BRAKE_NX] = std::array::from_fn(|i| Jet::constant(x[i]));
            let r = model.braking(&xj, &[Jet::constant(0.0); NU]);
            for i in 0..BRAKE_NX {
                dx[i] = r.f[i].v;
            }
            Ok(())
        };
        let stop_speed = self.stop_speed;
        let stop = [Event {
            g: Box::new(move |_t, x: &[f64]| x[brake_ix::VX] - stop_speed),
            direction: Direction::Falling,
        }];
        let brake = rk4(&mut f_b, hit.t, &x_b, DT, hit.t + 600.0, &stop)?;
        if brake.event.is_none() {
            return Err(SimError::NoEvent { what: "stop the braking roll", limit_s: 600.0 });
        }
        let u = vec![vec![0.0; NU]; brake.t.len()];
        out.push(SimPhase { name: "braking".into(), t: brake.t, x: brake.y, u });
        Ok(out)
    }

    /// Flies the problem's whole sequence from its initial state.
    pub fn fly_problem(&self, p: &Problem) -> Result<Flight, SimError> {
        self.fly(&p.model, &self.initial_state(p))
    }

    fn sample_air(&self, model: &Model, name: &str, t: &[f64], y: &[Vec<f64>], flare: bool) -> SimPhase {
        let u = y.iter().map(|x| self.airborne_controls(model, x, flare).to_vec()).collect();
        SimPhase { name: name.into(), t: t.to_vec(), x: y.to_vec(), u }
    }
}
