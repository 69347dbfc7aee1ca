//! The flown assessment of one world: the plan flown in closed loop by
//! its tracking controller through a world the controller does not know
//! (another model: dispersed aerodynamics, vehicle, wind and air; a gust
//! source for the turbulence), from the world's own start to a stop, and
//! judged by the limits a verified solution is judged by, in the same
//! words (`crate::ocp::elastic::Limit`'s names), with the tolerance of the
//! verification between the nodes: 1e-3 of each constraint's scale in the
//! NLP.
//!
//! The flight: the glide until the CG is the plan's flare altitude above
//! the runway, the flare until main-gear contact, the impact map, the
//! derotation until nose-gear contact, and the braking roll, its surfaces
//! held, until the stop speed. Fixed-step RK4, the gust held over each
//! step and the feedback law evaluated at each stage; each phase's end
//! found within its step by bisection.

use crate::control::Tracker;
use crate::io::problem::Problem;
use crate::model::dynamics::{air_ix, brake_ix, derot_ix, Gust, Model, PhaseKind, AIR_NX, DEROT_NX};
use crate::model::jet::Jet;
use crate::ocp::elastic::Limit;
use crate::ocp::phase_spec;
use crate::report::DENSE_TOLERANCE;
use crate::transcription::PhaseSpec;
use std::collections::BTreeMap;

/// The turbulence a flight meets: the gust at each step.
pub trait GustSource {
    /// The gust over the step of length `dt` that starts at `t` (s from
    /// the flight's start), at height `h` above the runway (m) and
    /// airspeed `v` (m/s), on the ground when `on_ground`.
    fn gust(&mut self, t: f64, h: f64, v: f64, dt: f64, on_ground: bool) -> Gust;
}

/// No turbulence.
pub struct Calm;

impl GustSource for Calm {
    fn gust(&mut self, _t: f64, _h: f64, _v: f64, _dt: f64, _on_ground: bool) -> Gust {
        Gust::CALM
    }
}

/// The steps of a flight, s, by phase: short where the plan is short and
/// its gains change fast.
pub fn step_of(kind: PhaseKind) -> f64 {
    match kind {
        PhaseKind::Glide => 0.05,
        PhaseKind::Flare => 0.02,
        PhaseKind::Derotation => 0.02,
        PhaseKind::Braking => 0.05,
    }
}

/// The longest a flown phase may last, as a multiple of the plan's
/// duration of it, plus a minute: a flight that does not reach the phase's
/// end by then did not land.
pub const TIME_FACTOR: f64 = 3.0;

/// Where a flight starts: the world's state at the plan's first phase.
#[derive(Debug, Clone, PartialEq)]
pub enum Start {
    /// At the glide's start: `[x, z, vx, vz, theta, q, db, de]`.
    Glide([f64; AIR_NX]),
    /// At the derotation's start, after the impact.
    Derotation([f64; DEROT_NX]),
}

/// One flown phase's samples (every [`SAMPLE_EVERY`] s and at its ends),
/// SI, time from the flight's start.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FlownPhase {
    /// Which phase.
    pub kind: Option<PhaseKind>,
    /// Times, s.
    pub t: Vec<f64>,
    /// States.
    pub x: Vec<Vec<f64>>,
    /// The commanded rates.
    pub u: Vec<Vec<f64>>,
}

/// How often a flown phase is sampled for its record, s.
pub const SAMPLE_EVERY: f64 = 0.5;

/// The main-gear contact of a flight.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Touchdown {
    /// Time from the flight's start, s.
    pub time_s: f64,
    /// The CG's downrange, m.
    pub x_m: f64,
    /// Along the runway from the plan's touchdown point, m (positive: long).
    pub along_runway_m: f64,
    /// Ground speed, m/s.
    pub vx_mps: f64,
    /// Sink rate (vz), m/s.
    pub vz_mps: f64,
    /// Pitch, rad.
    pub theta: f64,
    /// Angle of attack, rad.
    pub alpha: f64,
}

/// A limit's worst margin in a flight, and where it was.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Margin {
    /// The margin in the limit's unit (positive: inside).
    pub value: f64,
    /// The margin relative to the limit's scale where it was seen (the
    /// verification's tolerance is 1e-3 of it).
    pub relative: f64,
    /// The phase it was in.
    pub phase: String,
    /// Its time from the flight's start, s.
    pub t_s: f64,
}

/// What a flight came to.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Flight {
    /// The flown phases.
    pub phases: Vec<FlownPhase>,
    /// Main-gear contact, if the flight reached it.
    pub touchdown: Option<Touchdown>,
    /// Pitch rate at nose-gear contact, rad/s.
    pub nose_contact_q: Option<f64>,
    /// The stop's distance from the plan's touchdown point, m.
    pub stop_m: Option<f64>,
    /// Each limit's worst margin, by the limit's name.
    pub margins: BTreeMap<String, Margin>,
    /// Each limit beyond its tolerance, and by how much (its unit).
    pub failures: Vec<(Limit, f64)>,
    /// Why the flight ended before its stop, if it did.
    pub incomplete: Option<String>,
}

impl Flight {
    /// Landed: the flight reached its stop within every limit.
    pub fn landed(&self) -> bool {
        self.incomplete.is_none() && self.failures.is_empty()
    }
}

/// The judge of a flight: each limit's worst margin, relative to the
/// scale of the point it was seen at (a limit's scale differs by phase),
/// and that margin in SI.
struct Judge<'a> {
    problem: &'a Problem,
    specs: BTreeMap<&'static str, PhaseSpec>,
    worst: BTreeMap<Limit, Worst>,
    /// Where the flight is: its phase and time, s.
    now: (PhaseKind, f64),
}

/// A limit's worst point of a flight.
#[derive(Debug, Clone, Copy)]
struct Worst {
    relative: f64,
    margin: f64,
    at: (PhaseKind, f64),
}

impl<'a> Judge<'a> {
    fn new(problem: &'a Problem) -> Self {
        let specs =
            PhaseKind::ALL.iter().map(|&k| (k.name(), phase_spec(problem, k, vec![1.0], None))).collect();
        Judge { problem, specs, worst: BTreeMap::new(), now: (PhaseKind::Glide, 0.0) }
    }

    /// Records `margin` (SI, positive inside) of `limit`, judged to the
    /// verification's tolerance of `scale` (its NLP scale, SI).
    fn see(&mut self, limit: Limit, margin: f64, scale: f64) {
        let relative = margin / scale;
        let w = self.worst.entry(limit).or_insert(Worst { relative: f64::INFINITY, margin, at: self.now });
        if relative < w.relative || relative.is_nan() {
            *w = Worst { relative, margin, at: self.now };
        }
    }

    fn path_scale(&self, kind: PhaseKind, name: &str) -> f64 {
        let s = &self.specs[kind.name()];
        s.path_names.iter().position(|n| n == name).map_or(1.0, |k| s.path_scale[k])
    }

    fn state_scale(&self, kind: PhaseKind, i: usize) -> f64 {
        self.specs[kind.name()].state_scale[i]
    }

    /// The path limits at one airborne point.
    fn airborne(&mut self, kind: PhaseKind, x: &[f64], d: &crate::model::dynamics::Derived<0>) {
        let l = &self.problem.file.limits;
        let a = self.path_scale(kind, "alpha");
        self.see(Limit::AlphaMax, l.alpha_deg[1].to_radians() - d.alpha.v, a);
        self.see(Limit::AlphaMin, d.alpha.v - l.alpha_deg[0].to_radians(), a);
        let m = self.path_scale(kind, "mach");
        self.see(Limit::MachMax, l.mach_max - d.mach.v, m);
        let n = self.path_scale(kind, "nz");
        self.see(Limit::NzMax, l.nz_max - d.nz.v, n);
        let q = self.state_scale(kind, air_ix::Q);
        self.see(Limit::QMax, l.q_max_degps.to_radians() - x[air_ix::Q].abs(), q);
    }

    /// The gear on the runway at one ground point.
    fn ground(&mut self, kind: PhaseKind, d: &crate::model::dynamics::Derived<0>) {
        let n = self.path_scale(kind, "normal_load");
        self.see(Limit::NormalLoad, d.normal_load.v, n);
    }

    /// The touchdown box.
    fn touchdown(&mut self, td: &Touchdown) {
        let t = &self.problem.file.limits.touchdown;
        let k = PhaseKind::Flare;
        let (vx, vz, th) = (
            self.state_scale(k, air_ix::VX),
            self.state_scale(k, air_ix::VZ),
            self.state_scale(k, air_ix::THETA),
        );
        self.see(Limit::TouchdownVxMax, t.vx_max_mps - td.vx_mps, vx);
        self.see(Limit::TouchdownVzMin, td.vz_mps - t.vz_range_mps[0], vz);
        self.see(Limit::TouchdownVzMax, t.vz_range_mps[1] - td.vz_mps, vz);
        self.see(Limit::TouchdownThetaMin, td.theta - t.theta_range_deg[0].to_radians(), th);
        self.see(Limit::TouchdownThetaMax, t.theta_range_deg[1].to_radians() - td.theta, th);
        // The touchdown alpha's row has the alpha path scale.
        self.see(Limit::TouchdownAlphaMin, td.alpha - t.alpha_min_deg.to_radians(), 0.1);
    }

    /// The flight's margins and its failures, in each limit's unit.
    fn verdict(&self) -> (BTreeMap<String, Margin>, Vec<(Limit, f64)>) {
        let mut margins = BTreeMap::new();
        let mut failures = Vec::new();
        for (&limit, w) in &self.worst {
            let unit = limit.si_per_unit();
            margins.insert(
                limit.name().to_string(),
                Margin {
                    value: w.margin / unit,
                    relative: w.relative,
                    phase: w.at.0.name().to_string(),
                    t_s: w.at.1,
                },
            );
            if w.relative.is_nan() || w.relative < -DENSE_TOLERANCE {
                failures.push((limit, (-w.margin / unit).max(0.0)));
            }
        }
        (margins, failures)
    }
}

/// The state of phase `kind` one RK4 step of `h` on, in `world` with the
/// rates `u` held; also the derived quantities at the step's start.
fn rk4(
    world: &Model,
    kind: PhaseKind,
    x: &[f64],
    u: &dyn Fn(f64, &[f64]) -> [f64; 2],
    h: f64,
    gear: bool,
) -> (Vec<f64>, crate::model::dynamics::Derived<0>) {
    let f = |s: f64, y: &[f64]| world.rhs(kind, y, &u(s, y), gear);
    let (k1, d) = f(0.0, x);
    let add =
        |a: &[f64], k: &[f64], s: f64| -> Vec<f64> { a.iter().zip(k).map(|(a, k)| a + s * k).collect() };
    let (k2, _) = f(0.5 * h, &add(x, &k1, 0.5 * h));
    let (k3, _) = f(0.5 * h, &add(x, &k2, 0.5 * h));
    let (k4, _) = f(h, &add(x, &k3, h));
    let next = (0..x.len()).map(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])).collect();
    (next, d)
}

/// The indices of the deflections in a phase's state.
fn surfaces_at(kind: PhaseKind) -> [usize; 2] {
    match kind {
        PhaseKind::Glide | PhaseKind::Flare => [air_ix::DB, air_ix::DE],
        PhaseKind::Derotation => [derot_ix::DB, derot_ix::DE],
        PhaseKind::Braking => [brake_ix::DB, brake_ix::DE],
    }
}

/// What ends phase `kind`: positive before its end, crossing zero at it.
fn end_of(kind: PhaseKind, world: &Model, x: &[f64], h_flare: f64, stop_speed: f64) -> f64 {
    let runway = world.env.runway_elevation_m;
    match kind {
        PhaseKind::Glide => x[air_ix::Z] - runway - h_flare,
        PhaseKind::Flare => {
            world.gear_height(Jet::<0>::constant(x[air_ix::Z]), Jet::constant(x[air_ix::THETA])).v
        }
        PhaseKind::Derotation => x[derot_ix::THETA],
        PhaseKind::Braking => x[brake_ix::VX] - stop_speed,
    }
}

/// Flies one world. `nominal` is the problem the plan was made for (its
/// model is the controller's, its limits the judge's); `world` is the
/// model of the world flown; `start` its state at the plan's first phase;
/// `gusts` its turbulence.
pub fn fly(
    tracker: &Tracker,
    nominal: &Problem,
    world: &Model,
    start: &Start,
    gusts: &mut dyn GustSource,
) -> Flight {
    let mut judge = Judge::new(nominal);
    let mut flight = Flight::default();
    let mut world = world.clone();
    // The glide ends where the plan's did: its last altitude above the
    // runway (the flare altitude, fixed or solved for).
    let h_flare = tracker.phase(PhaseKind::Glide).and_then(|p| p.plan.x.last()).map_or(0.0, |x| x[air_ix::Z])
        - world.env.runway_elevation_m;
    let stop_speed = nominal.file.limits.stop_speed_mps;
    let mut t_global = 0.0;
    let mut x_td = 0.0;
    let plan_td = tracker_touchdown_x(tracker);
    let mut x: Vec<f64> = match start {
        Start::Glide(s) => s.to_vec(),
        Start::Derotation(s) => s.to_vec(),
    };
    for tp in &tracker.phases {
        let kind = tp.plan.kind;
        let gear = nominal.gear_down(kind);
        let h = step_of(kind);
        let t_max = TIME_FACTOR * tp.plan.t[tp.plan.t.len() - 1] + 60.0;
        let mut rec = FlownPhase { kind: Some(kind), ..Default::default() };
        let mut t = 0.0;
        let mut next_sample = 0.0;
        loop {
            let (height, airspeed) = height_and_airspeed(&world, kind, &x);
            world.gust = gusts.gust(t_global + t, height, airspeed, h, !kind.airborne());
            let air_error = |y: &[f64]| {
                if kind.airborne() {
                    let c = Jet::<0>::constant;
                    let (vx, z) = (c(y[air_ix::VX]), c(y[air_ix::Z]));
                    world.env.air_vx(vx, z).v + world.gust.u - nominal.model.env.air_vx(vx, z).v
                } else {
                    0.0
                }
            };
            let cmd = tp.command(&nominal.model, &x, t, air_error(&x), surfaces_at(kind), &tracker.surfaces);
            let rates = if kind == PhaseKind::Braking { [0.0, 0.0] } else { cmd.rates };
            if t >= next_sample {
                rec.t.push(t_global + t);
                rec.x.push(x.clone());
                rec.u.push(rates.to_vec());
                next_sample += SAMPLE_EVERY;
            }
            // The law is evaluated at each RK4 stage, not held over the
            // step: a command held for a step lags the state by half a step,
            // and under a shear that lag is what overshoots alpha
            // (docs/model.md, "The tracking controller").
            let law = |s: f64, y: &[f64]| {
                if kind == PhaseKind::Braking {
                    rates
                } else {
                    tp.command(&nominal.model, y, t + s, air_error(y), surfaces_at(kind), &tracker.surfaces)
                        .rates
                }
            };
            let (mut next, d) = rk4(&world, kind, &x, &law, h, gear);
            judge.now = (kind, t_global + t);
            if kind.airborne() {
                judge.airborne(kind, &x, &d);
            } else {
                judge.ground(kind, &d);
            }
            if next.iter().any(|v| !v.is_finite()) {
                flight.incomplete =
                    Some(format!("the flight diverged in the {} at t = {:.2} s", kind.name(), t_global + t));
                break;
            }
            let g1 = end_of(kind, &world, &next, h_flare, stop_speed);
            if g1 <= 0.0 {
                // The phase ends within this step: bisect its fraction.
                let g0 = end_of(kind, &world, &x, h_flare, stop_speed);
                let (mut lo, mut hi) = (0.0, 1.0);
                let mut at = next.clone();
                if g0 > 0.0 {
                    for _ in 0..40 {
                        let mid = 0.5 * (lo + hi);
                        let (y, _) = rk4(&world, kind, &x, &law, mid * h, gear);
                        if end_of(kind, &world, &y, h_flare, stop_speed) > 0.0 {
                            lo = mid;
                        } else {
                            hi = mid;
                            at = y;
                        }
                    }
                } else {
                    hi = 0.0;
                    at = x.clone();
                }
                t += hi * h;
                next = at;
                clip(&mut next, kind, &tracker.surfaces);
                x = next;
                rec.t.push(t_global + t);
                rec.x.push(x.clone());
                rec.u.push(rates.to_vec());
                break;
            }
            clip(&mut next, kind, &tracker.surfaces);
            x = next;
            t += h;
            if t > t_max {
                flight.incomplete = Some(format!(
                    "the {} did not end within {t_max:.0} s (the plan's took {:.1} s)",
                    kind.name(),
                    tp.plan.t[tp.plan.t.len() - 1]
                ));
                break;
            }
        }
        t_global += t;
        flight.phases.push(rec);
        if flight.incomplete.is_some() {
            break;
        }
        // Into the next phase; its event judged at the phase's end.
        judge.now = (kind, t_global);
        x = match kind {
            PhaseKind::Glide => x,
            PhaseKind::Flare => {
                let td: [f64; AIR_NX] = std::array::from_fn(|i| x[i]);
                let (_, d) = world.rhs(PhaseKind::Flare, &x, &[0.0, 0.0], false);
                x_td = td[air_ix::X];
                let touch = Touchdown {
                    time_s: t_global,
                    x_m: x_td,
                    along_runway_m: plan_td.map_or(0.0, |p| x_td - p),
                    vx_mps: td[air_ix::VX],
                    vz_mps: td[air_ix::VZ],
                    theta: td[air_ix::THETA],
                    alpha: d.alpha.v,
                };
                judge.touchdown(&touch);
                flight.touchdown = Some(touch);
                world.after_impact(&td).to_vec()
            }
            PhaseKind::Derotation => {
                let nq = nominal.file.limits.nose_contact_q_max_degps.to_radians();
                let scale = judge.state_scale(PhaseKind::Derotation, derot_ix::Q);
                judge.see(Limit::NoseContactQ, nq - x[derot_ix::Q].abs(), scale);
                flight.nose_contact_q = Some(x[derot_ix::Q]);
                vec![x[derot_ix::X], x[derot_ix::VX], x[derot_ix::DB], x[derot_ix::DE]]
            }
            PhaseKind::Braking => {
                let along = x_td + x[brake_ix::X] - plan_td.unwrap_or(x_td);
                let stop = nominal.file.limits.stop_distance_max_m;
                let scale = judge.state_scale(PhaseKind::Braking, brake_ix::X);
                judge.see(Limit::StopDistance, stop - along, scale);
                flight.stop_m = Some(along);
                x
            }
        };
    }
    let (margins, failures) = judge.verdict();
    flight.margins = margins;
    flight.failures = failures;
    flight
}

/// The plan's touchdown downrange, from its flare's last point.
fn tracker_touchdown_x(tracker: &Tracker) -> Option<f64> {
    tracker.phase(PhaseKind::Flare).and_then(|p| p.plan.x.last()).map(|x| x[air_ix::X])
}

/// The height above the runway and the airspeed of a state, for the gust.
fn height_and_airspeed(world: &Model, kind: PhaseKind, x: &[f64]) -> (f64, f64) {
    let runway = world.env.runway_elevation_m;
    let c = Jet::<0>::constant;
    match kind {
        PhaseKind::Glide | PhaseKind::Flare => {
            let z = x[air_ix::Z];
            let ax = world.env.air_vx(c(x[air_ix::VX]), c(z)).v;
            (z - runway, (ax * ax + x[air_ix::VZ] * x[air_ix::VZ]).sqrt())
        }
        PhaseKind::Derotation => (0.0, world.env.air_vx(c(x[derot_ix::VX]), c(runway)).v),
        PhaseKind::Braking => (0.0, world.env.air_vx(c(x[brake_ix::VX]), c(runway)).v),
    }
}

/// Holds the deflections within their travel (the actuators' stops).
fn clip(x: &mut [f64], kind: PhaseKind, surfaces: &crate::model::vehicle::SurfaceLimits) {
    let [b, e] = surfaces_at(kind);
    let (lo, hi) = surfaces.bodyflap.range_rad();
    x[b] = x[b].clamp(lo, hi);
    let (lo, hi) = surfaces.elevon.range_rad();
    x[e] = x[e].clamp(lo, hi);
}

/// The start of a plan's flight in the nominal world: the plan's first
/// state, its downrange and deflections as planned.
pub fn nominal_start(tracker: &Tracker) -> Option<Start> {
    let first = tracker.phases.first()?;
    let x = first.plan.x.first()?;
    match first.plan.kind {
        PhaseKind::Glide => Some(Start::Glide(std::array::from_fn(|i| x[i]))),
        PhaseKind::Derotation => Some(Start::Derotation(std::array::from_fn(|i| x[i]))),
        _ => None,
    }
}
