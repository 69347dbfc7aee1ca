//! The landing problem as optimal control (`docs/model.md`): phases with
//! their bounds, path constraints and costs, the static parameters
//! (`gamma0`, `h_flare`), the linkages between phases (continuity, the
//! glide-end and touchdown events, the impact map) and the extra objective
//! terms, built into one [`TrajectoryNlp`].

pub mod elastic;
pub mod points;

use crate::io::problem::{ObjectiveTerm, Problem};
use crate::model::dynamics::{air_ix, brake_ix, derot_ix, Model, PhaseKind};
use crate::model::jet::Jet;
use crate::model::vehicle::{Design, VehicleJets};
use crate::nlp::INF;
use crate::sim::guess::SimPhase;
use crate::transcription::phase::{Phase, PhaseNlp, PhaseTrajectory};
use crate::transcription::trajectory::{Block, BlockKind, Param, TrajectoryNlp, BLOCK_N};
use crate::transcription::{place, PhaseLayout, PhaseSpec, PointModel, Range, TranscriptionError};
use elastic::{Limit, AIR_PATH_LIMITS, TOUCHDOWN_LIMITS};
use points::{state_scales, AirPoint, BrakingPoint, DerotationPoint, AIR_PATH, ELASTIC_AIR_PATH};
use std::sync::Arc;

/// Why a problem could not be built into an NLP.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OcpError {
    /// The transcription rejected a phase or a block.
    #[error(transparent)]
    Transcription(#[from] TranscriptionError),
    /// Two phases that cannot follow each other.
    #[error("phases {0} and {1} cannot follow each other")]
    Sequence(&'static str, &'static str),
    /// The mesh or the guesses do not match the phases.
    #[error("{0}")]
    Mismatch(String),
}

/// Index of `gamma0` among the parameters.
pub const GAMMA0: usize = 0;
/// Index of `h_flare` among the parameters.
pub const H_FLARE: usize = 1;

/// Values for an NLP's static parameters (a start, or a solution's).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Statics {
    /// `gamma0` (rad) and `h_flare` (m), when the NLP has a glide.
    pub descent: Option<[f64; 2]>,
    /// The design variable, in a requirement solve.
    pub design: Option<f64>,
}

/// Where the landing starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LandingStart {
    /// A fixed post-impact derotation state `[x, vx, theta, q, db, de]`.
    Fixed([f64; 6]),
    /// Linked to the flare's end through the impact map (merged problem).
    Linked,
}

/// Which form of the problem an NLP is built in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Formulation {
    /// The limits as hard constraints, the problem's objective.
    #[default]
    Original,
    /// The minimum-violation form ([`elastic`]).
    Elastic,
}

/// A built NLP and what its phases are.
pub struct Transcribed {
    /// The NLP.
    pub nlp: TrajectoryNlp,
    /// Phase kinds in order.
    pub kinds: Vec<PhaseKind>,
    /// Gear down per phase.
    pub gear_down: Vec<bool>,
    /// The form it was built in.
    pub formulation: Formulation,
    /// The elastic problem's slacks: each limit and the index of its
    /// parameter in `nlp.params` (empty in the original problem).
    pub slacks: Vec<(Limit, usize)>,
}

impl Transcribed {
    /// Each slack's value at the NLP point `x`, in the limit's unit.
    pub fn slack_values(&self, x: &[f64]) -> Vec<(Limit, f64)> {
        self.slacks
            .iter()
            .map(|&(l, k)| (l, x[self.nlp.param_index(k)] * self.nlp.params[k].scale / l.si_per_unit()))
            .collect()
    }
}

/// The elastic form of a phase's description: the limits that become
/// slack-relaxed leave the bounds (the pitch rate in flight, the touchdown
/// box, the nose-contact rate, the stop distance) and the airborne path
/// outputs become the elastic ones.
fn make_elastic(spec: &mut PhaseSpec, kind: PhaseKind, problem: &Problem) {
    let l = &problem.file.limits;
    let free = (-INF, INF);
    match kind {
        PhaseKind::Glide | PhaseKind::Flare => {
            // A physical bound stays, far outside any limit.
            spec.state_bounds[air_ix::Q] = (-1.0, 1.0);
            spec.hull_states.clear();
            spec.hull_free_start.clear();
            let q_max = l.q_max_degps.to_radians();
            let clearance = if l.gear_clearance { 0.0 } else { -INF };
            spec.path_names = ELASTIC_AIR_PATH.iter().map(|s| s.to_string()).collect();
            spec.path_bounds = vec![
                (-INF, l.alpha_deg[1].to_radians()),
                (l.alpha_deg[0].to_radians(), INF),
                (-INF, l.mach_max),
                (-INF, l.nz_max),
                (clearance, INF),
                (-INF, q_max),
                (-q_max, INF),
            ];
            let (alpha_data, mach_data) = problem
                .model
                .aero
                .data_range()
                .map_or(((-INF, INF), (-INF, INF)), |(a, m)| ((a[0], a[1]), (-INF, m)));
            spec.path_bounds.extend([alpha_data, mach_data]);
            let gear_scale = spec.path_scale[3];
            spec.path_scale = vec![0.1, 0.1, 1.0, 1.0, gear_scale, 0.1, 0.1, 0.1, 1.0];
            if kind == PhaseKind::Flare {
                for i in [air_ix::VX, air_ix::VZ, air_ix::THETA] {
                    spec.final_bounds[i] = free;
                }
            }
        }
        PhaseKind::Derotation => spec.final_bounds[derot_ix::Q] = free,
        PhaseKind::Braking => spec.final_bounds[brake_ix::X] = free,
    }
    spec.cost_weight *= elastic::COST_WEIGHT;
}

/// Intervals per phase (uniform unless the caller gives fractions).
pub type Mesh = Vec<Vec<f64>>;

/// The mesh of a problem without refinement: the explicit fractions where
/// given (normalised), else the uniform `intervals`.
pub fn default_mesh(problem: &Problem, kinds: &[PhaseKind]) -> Mesh {
    let t = &problem.file.transcription;
    uniform_mesh(&t.intervals, kinds)
        .into_iter()
        .zip(kinds)
        .map(|(uniform, k)| {
            let fr = match k {
                PhaseKind::Glide => &t.fractions.glide,
                PhaseKind::Flare => &t.fractions.flare,
                PhaseKind::Derotation => &t.fractions.derotation,
                PhaseKind::Braking => &t.fractions.braking,
            };
            match fr {
                Some(f) => {
                    let sum: f64 = f.iter().sum();
                    f.iter().map(|v| v / sum).collect()
                }
                None => uniform,
            }
        })
        .collect()
}

/// A uniform mesh with the given interval counts.
pub fn uniform_mesh(iv: &crate::io::problem::Intervals, kinds: &[PhaseKind]) -> Mesh {
    kinds
        .iter()
        .map(|k| {
            PhaseSpec::uniform(match k {
                PhaseKind::Glide => iv.glide,
                PhaseKind::Flare => iv.flare,
                PhaseKind::Derotation => iv.derotation,
                PhaseKind::Braking => iv.braking,
            })
        })
        .collect()
}

fn deg(r: [f64; 2]) -> Range {
    (r[0].to_radians(), r[1].to_radians())
}

fn names(kind: PhaseKind) -> Vec<String> {
    kind.states().iter().map(|(n, _)| n.to_string()).collect()
}

/// The phase description of `kind` under the problem's limits.
pub fn phase_spec(
    problem: &Problem,
    kind: PhaseKind,
    fractions: Vec<f64>,
    start: Option<LandingStart>,
) -> PhaseSpec {
    let f = &problem.file;
    let l = &f.limits;
    let model = &problem.model;
    let runway = model.env.runway_elevation_m;
    let (db, de) = (deg(l.bodyflap_range_deg), deg(l.elevon_range_deg));
    let rates = [l.bodyflap_rate_degps.to_radians(), l.elevon_rate_degps.to_radians()];
    let free = (-INF, INF);
    let nx = kind.nx();
    let mut spec = PhaseSpec {
        name: kind.name().into(),
        method: problem.file.transcription.method,
        fractions,
        state_scale: state_scales(kind),
        control_scale: rates.to_vec(),
        state_names: names(kind),
        control_names: kind.controls().iter().map(|(n, _)| n.to_string()).collect(),
        path_names: Vec::new(),
        duration: (1.0, 1000.0),
        duration_scale: 10.0,
        state_bounds: vec![free; nx],
        initial_bounds: vec![free; nx],
        final_bounds: vec![free; nx],
        control_bounds: vec![(-rates[0], rates[0]), (-rates[1], rates[1])],
        path_bounds: Vec::new(),
        path_scale: Vec::new(),
        cost_weight: 1.0,
        params: Vec::new(),
        hull_states: Vec::new(),
        hull_free_start: Vec::new(),
    };
    let q_max = l.q_max_degps.to_radians();
    let weight = model.vehicle.mass_kg * 9.80665;
    match kind {
        PhaseKind::Glide | PhaseKind::Flare => {
            spec.state_bounds = vec![
                (-1e5, 1e6),
                (runway - 50.0, 40_000.0),
                (1.0, 500.0),
                (-500.0, 300.0),
                (-1.5, 1.5),
                (-q_max, q_max),
                db,
                de,
            ];
            // The optimum rides the pitch-rate limit along arcs of the
            // glide, and with only its points bounded the cubic between
            // them overshot it (55 t / 100 m² / XLD 1 on the thesis grid:
            // 1.2e-3 to 4.8e-2 of the scale between the nodes in 17 of 25
            // refined passes, wherever the mesh was split). Its interpolant
            // rows keep the whole cubic within the limit (docs/model.md,
            // "Scales and the verification rule").
            spec.hull_states = vec![air_ix::Q];
            spec.hull_free_start = vec![air_ix::Q];
            spec.path_names = AIR_PATH.iter().map(|s| s.to_string()).collect();
            let clearance = if l.gear_clearance { 0.0 } else { -INF };
            spec.path_bounds = vec![deg(l.alpha_deg), (-INF, l.mach_max), (-INF, l.nz_max), (clearance, INF)];
            if kind == PhaseKind::Glide {
                let s0 = crate::io::problem::initial_velocity(&f.initial);
                let i = &f.initial;
                let fix = |v: f64| (v, v);
                spec.initial_bounds = vec![
                    fix(s0[0]),
                    fix(s0[1]),
                    fix(s0[2]),
                    fix(s0[3]),
                    i.theta_deg.map_or(free, |t| fix(t.to_radians())),
                    fix(i.q_degps.to_radians()),
                    i.bodyflap_deg.map_or(free, |t| fix(t.to_radians())),
                    i.elevon_deg.map_or(free, |t| fix(t.to_radians())),
                ];
                spec.path_scale = vec![0.1, 1.0, 1.0, 1000.0];
                spec.duration = (5.0, 2000.0);
                spec.duration_scale = 100.0;
                spec.params = vec![GAMMA0];
            } else {
                if l.flare_no_climb {
                    spec.state_bounds[air_ix::VZ].1 = 0.0;
                }
                let t = &l.touchdown;
                spec.final_bounds[air_ix::VX] = (-INF, t.vx_max_mps);
                spec.final_bounds[air_ix::VZ] = (t.vz_range_mps[0], t.vz_range_mps[1]);
                spec.final_bounds[air_ix::THETA] = deg(t.theta_range_deg);
                spec.path_scale = vec![0.1, 1.0, 1.0, 10.0];
                spec.duration = (1.0, 500.0);
            }
        }
        PhaseKind::Derotation => {
            spec.state_bounds = vec![(-100.0, 1e5), (0.0, 500.0), (0.0, 0.6), (-0.5, 0.5), db, de];
            spec.initial_bounds[derot_ix::X] = (0.0, 0.0);
            // The surfaces ride their travel limits in the derotation, and
            // their cubic between the nodes bulged past them: in the thesis
            // sweep a minimum-violation landing was refined pass after pass
            // for a body flap beyond its travel between the nodes, the
            // violation moving one interval each time (77.5 t / 100 m² /
            // XLD 2 on the refined descent's mesh: eight passes; with these
            // rows two). A deflection's
            // rate is its control, so the cubic is the deflection itself
            // and the rows bound it exactly (docs/model.md, "Scales and
            // the verification rule").
            spec.hull_states = vec![derot_ix::DB, derot_ix::DE];
            if let Some(LandingStart::Fixed(s)) = start {
                spec.initial_bounds = s.iter().map(|&v| (v, v)).collect();
                // The pitch and pitch-rate boxes only keep iterates finite;
                // they are no mission limit. A vehicle of small pitch
                // inertia leaves the impact faster than 0.5 rad/s, and the
                // box must then hold its fixed start and the motion after
                // it (an empty box is an IPOPT exception, not a verdict).
                let th = &mut spec.state_bounds[derot_ix::THETA];
                *th = (th.0.min(s[derot_ix::THETA]), th.1.max(s[derot_ix::THETA]));
                let w = 0.5 + s[derot_ix::Q].abs();
                spec.state_bounds[derot_ix::Q] = (-w, w);
            }
            let nq = l.nose_contact_q_max_degps.to_radians();
            spec.final_bounds[derot_ix::THETA] = (0.0, 0.0);
            spec.final_bounds[derot_ix::Q] = (-nq, nq);
            spec.path_names = vec!["normal_load".into()];
            spec.path_bounds = vec![(0.0, INF)];
            spec.path_scale = vec![weight];
            spec.duration = (0.2, 300.0);
        }
        PhaseKind::Braking => {
            spec.state_bounds = vec![(-100.0, 1e5), (0.0, 500.0), db, de];
            spec.final_bounds[brake_ix::X] = (-INF, l.stop_distance_max_m);
            spec.final_bounds[brake_ix::VX] = (l.stop_speed_mps, l.stop_speed_mps);
            spec.control_bounds = vec![(0.0, 0.0), (0.0, 0.0)];
            spec.path_names = vec!["normal_load".into()];
            spec.path_bounds = vec![(0.0, INF)];
            spec.path_scale = vec![weight];
            spec.duration = (0.5, 1000.0);
        }
    }
    spec
}

/// A simulated phase as a guess (normalised time).
pub fn sim_to_guess(ph: &SimPhase) -> PhaseTrajectory {
    let t0 = ph.t.first().copied().unwrap_or(0.0);
    let dur = (ph.t.last().copied().unwrap_or(1.0) - t0).max(1e-6);
    PhaseTrajectory {
        duration: dur,
        t: ph.t.iter().map(|t| (t - t0) / dur).collect(),
        x: ph.x.clone(),
        u: ph.u.clone(),
    }
}

fn probe(guess: &PhaseTrajectory, params: &[f64]) -> Vec<f64> {
    let (x, u) = guess.at(0.5);
    x.into_iter().chain(u).chain(params.iter().copied()).collect()
}

/// A phase's point model, before it is placed and boxed.
enum PointOf {
    Air(AirPoint),
    Derotation(DerotationPoint),
    Braking(BrakingPoint),
}

impl PointOf {
    fn layout(&self, spec: &PhaseSpec) -> PhaseLayout {
        match self {
            PointOf::Air(m) => PhaseLayout::for_spec(spec, m),
            PointOf::Derotation(m) => PhaseLayout::for_spec(spec, m),
            PointOf::Braking(m) => PhaseLayout::for_spec(spec, m),
        }
    }

    /// The transcribed phase; the jet width fits each model's seeded inputs.
    fn phase(
        self,
        spec: PhaseSpec,
        layout: PhaseLayout,
        params: Vec<(usize, f64)>,
        probe: &[f64],
    ) -> Result<Box<dyn PhaseNlp>, TranscriptionError> {
        // One slot more for a requirement solve's design variable.
        Ok(match self {
            PointOf::Air(m) if m.jet_inputs().len() > 8 => {
                Box::new(Phase::<_, 9>::new(spec, m, layout, params, probe)?)
            }
            PointOf::Air(m) => Box::new(Phase::<_, 8>::new(spec, m, layout, params, probe)?),
            PointOf::Derotation(m) if m.jet_inputs().len() > 5 => {
                Box::new(Phase::<_, 6>::new(spec, m, layout, params, probe)?)
            }
            PointOf::Derotation(m) => Box::new(Phase::<_, 5>::new(spec, m, layout, params, probe)?),
            PointOf::Braking(m) if m.jet_inputs().len() > 3 => {
                Box::new(Phase::<_, 4>::new(spec, m, layout, params, probe)?)
            }
            PointOf::Braking(m) => Box::new(Phase::<_, 3>::new(spec, m, layout, params, probe)?),
        })
    }
}

/// Hermite-Simpson's control on an interval is the quadratic through its
/// node, midpoint and node values `a, m, b`; bounds on those three points
/// leave it free to overshoot between them (by up to `|a - b| / 8` when
/// `a = m` sits on a rate limit, whatever the mesh). In Bernstein form its
/// coefficients are `a`, `c = 2m - (a + b) / 2` and `b`, and the quadratic
/// lies in their convex hull: bounding `c` as well (one linear row per
/// interval and control) keeps the whole interpolant, the control the
/// verification flies, within the control's bounds. Trapezoidal controls
/// are linear and need no row.
///
/// With `a`, `b` and `c` bounded, the midpoint `m = (a + 2c + b) / 4` is
/// within the bounds at every feasible point, so its own box bound goes
/// (loosened to half the range beyond each side, which only keeps iterates
/// finite). Kept, it is active together with the row and the node bounds
/// wherever the control rides its limit (`a = m = b = c` on the bound):
/// four active constraints on three variables, dependent gradients, and
/// IPOPT took 320 iterations on the baseline descent's first mesh instead of
/// 109. Returns the rows and the loosened `(variable, lower, upper)`
/// (scaled).
fn interpolant_bounds(phase: usize, ph: &dyn PhaseNlp) -> (Vec<Block>, Vec<(usize, f64, f64)>) {
    let spec = ph.spec();
    if spec.method != crate::transcription::Scheme::HermiteSimpson {
        return (Vec::new(), Vec::new());
    }
    let mut out = Vec::new();
    let mut loosened = Vec::new();
    for (j, &(lo, hi)) in spec.control_bounds.iter().enumerate() {
        if lo <= -INF && hi >= INF {
            continue;
        }
        let sc = spec.control_scale[j];
        let two_sided = lo > -INF && hi < INF;
        let w = 0.5 * (hi - lo);
        for k in 0..spec.intervals() {
            let vars =
                vec![ph.control_var(2 * k, j), ph.control_var(2 * k + 1, j), ph.control_var(2 * k + 2, j)];
            if two_sided {
                loosened.push((vars[1], (lo - w) / sc, (hi + w) / sc));
            }
            out.push(Block {
                name: format!("{}.{}.interpolant", spec.name, spec.control_names[j]),
                interval: Some((phase, k)),
                vars,
                scales: vec![sc; 3],
                kind: BlockKind::Constraint { lower: vec![lo], upper: vec![hi], scale: vec![sc] },
                f: Box::new(|z: &[Jet<BLOCK_N>]| vec![z[1] * 2.0 - (z[0] + z[2]) * 0.5]),
            });
        }
    }
    (out, loosened)
}

/// A linear block `a - b = 0` between two variables (continuity).
fn continuity(name: String, a: (usize, f64), b: (usize, f64), scale: f64) -> Block {
    Block {
        name,
        interval: None,
        vars: vec![a.0, b.0],
        scales: vec![a.1, b.1],
        kind: BlockKind::Constraint { lower: vec![0.0], upper: vec![0.0], scale: vec![scale] },
        f: Box::new(|z: &[Jet<BLOCK_N>]| vec![z[0] - z[1]]),
    }
}

/// Builds the NLP of the given consecutive phases with guesses (physical).
pub fn build(
    problem: &Problem,
    kinds: &[PhaseKind],
    mesh: &Mesh,
    start: Option<LandingStart>,
    guesses: &[PhaseTrajectory],
    statics: Statics,
    formulation: Formulation,
) -> Result<Transcribed, OcpError> {
    let params_guess = statics.descent;
    let goal = problem.design.as_ref();
    let design = goal.map(|g| g.design.clone());
    let is_elastic = formulation == Formulation::Elastic;
    if mesh.len() != kinds.len() || guesses.len() != kinds.len() {
        return Err(OcpError::Mismatch(format!(
            "{} phases, {} meshes and {} guesses",
            kinds.len(),
            mesh.len(),
            guesses.len()
        )));
    }
    let f = &problem.file;
    let model: Arc<Model> = Arc::new(problem.model.clone());
    let has_glide = kinds.contains(&PhaseKind::Glide);
    let d = &f.descent;
    let landing_weight = if has_glide { f.landing.merged_weight } else { 1.0 };
    let mut specs = Vec::with_capacity(kinds.len());
    let mut points = Vec::with_capacity(kinds.len());
    for (&kind, fr) in kinds.iter().zip(mesh) {
        let mut spec = phase_spec(problem, kind, fr.clone(), start);
        let rate_w = if kind.airborne() { d.rate_weight } else { f.landing.rate_weight };
        let point = match kind {
            PhaseKind::Glide | PhaseKind::Flare => PointOf::Air(AirPoint::new(
                model.clone(),
                kind == PhaseKind::Flare,
                problem.gear_down(kind),
                rate_w,
                (d.flare_weight, d.flare_tau_s, d.flare_sink_mps),
                is_elastic,
                design.clone(),
            )),
            PhaseKind::Derotation => {
                spec.cost_weight = landing_weight;
                PointOf::Derotation(DerotationPoint::new(
                    model.clone(),
                    f.landing.q0_degps.to_radians(),
                    rate_w,
                    design.clone(),
                ))
            }
            PhaseKind::Braking => {
                spec.cost_weight = landing_weight;
                PointOf::Braking(BrakingPoint::new(model.clone(), rate_w, design.clone()))
            }
        };
        if is_elastic {
            make_elastic(&mut spec, kind, problem);
        }
        // A requirement solve's fixed landing start: its pitch rate follows
        // the vehicle through the impact map (a block below).
        if design.is_some() && kind == PhaseKind::Derotation && matches!(start, Some(LandingStart::Fixed(_)))
        {
            spec.initial_bounds[derot_ix::Q] = (-INF, INF);
        }
        specs.push(spec);
        points.push(point);
    }
    let mut layouts: Vec<PhaseLayout> = points.iter().zip(&specs).map(|(m, s)| m.layout(s)).collect();
    let (n_phase_vars, _) = place(&mut layouts);
    let mut params = Vec::new();
    if has_glide {
        let g0 = d.gamma0_range_deg.map_or((d.gamma0_deg, d.gamma0_deg), |r| (r[0], r[1]));
        let hf = d.h_flare_range_m.map_or((d.h_flare_m, d.h_flare_m), |r| (r[0], r[1]));
        let pg = params_guess.unwrap_or([d.gamma0_deg.to_radians(), d.h_flare_m]);
        params.push(Param {
            name: "gamma0".into(),
            value: pg[0].clamp(g0.0.to_radians(), g0.1.to_radians()),
            bounds: (g0.0.to_radians(), g0.1.to_radians()),
            scale: 0.3,
        });
        params.push(Param {
            name: "h_flare".into(),
            value: pg[1].clamp(hf.0, hf.1),
            bounds: hf,
            scale: 1000.0,
        });
    }
    // The design variable, after the descent parameters.
    let design_k = goal.map(|g| {
        let reference = g.reference();
        let start = statics.design.unwrap_or(reference).clamp(g.range[0], g.range[1]);
        params.push(Param {
            name: format!("design.{}", g.design.param.field()),
            value: start,
            bounds: (g.range[0], g.range[1]),
            scale: reference,
        });
        params.len() - 1
    });
    // The elastic problem's slacks, after the descent parameters; each
    // starts at zero and is raised to the guess's violation below.
    let mut slacks: Vec<(Limit, usize)> = Vec::new();
    if is_elastic {
        let mut limits: Vec<Limit> = Vec::new();
        if kinds.iter().any(|k| k.airborne()) {
            limits.extend(AIR_PATH_LIMITS);
        }
        if kinds.contains(&PhaseKind::Flare) {
            limits.extend(TOUCHDOWN_LIMITS);
        }
        if kinds.contains(&PhaseKind::Derotation) {
            limits.push(Limit::NoseContactQ);
        }
        if kinds.contains(&PhaseKind::Braking) {
            limits.push(Limit::StopDistance);
        }
        for l in limits {
            slacks.push((l, params.len()));
            params.push(Param { name: l.param_name(), value: 0.0, bounds: (0.0, INF), scale: l.scale_si() });
        }
    }
    let param_var = |k: usize| (n_phase_vars + k, params[k].scale);
    // A block that reads the vehicle reads the design variable as its last input.
    let design_var: Vec<(usize, f64)> = design_k.map(param_var).into_iter().collect();
    let slack_of = |l: Limit| slacks.iter().find(|s| s.0 == l).map(|&(_, k)| param_var(k));

    let mut phases: Vec<Box<dyn PhaseNlp>> = Vec::with_capacity(kinds.len());
    for (i, ((point, spec), layout)) in points.into_iter().zip(specs).zip(layouts).enumerate() {
        // The glide's cost tracks gamma0; the airborne elastic path outputs
        // see their six slacks.
        let mut ks: Vec<usize> = Vec::new();
        if kinds[i] == PhaseKind::Glide {
            ks.push(GAMMA0);
        }
        if is_elastic && kinds[i].airborne() {
            ks.extend(AIR_PATH_LIMITS.iter().filter_map(|&l| slacks.iter().find(|s| s.0 == l).map(|s| s.1)));
        }
        // The design variable is every phase's last parameter.
        ks.extend(design_k);
        let pv: Vec<(usize, f64)> = ks.iter().map(|&k| param_var(k)).collect();
        let pvals: Vec<f64> = ks.iter().map(|&k| params[k].value).collect();
        phases.push(point.phase(spec, layout, pv, &probe(&guesses[i], &pvals))?);
    }

    let mut blocks = Vec::new();
    let last = |ph: &dyn PhaseNlp| ph.n_points() - 1;
    let sv = |ph: &dyn PhaseNlp, p: usize, i: usize| (ph.state_var(p, i), ph.spec().state_scale[i]);
    let runway = problem.model.env.runway_elevation_m;
    for w in 0..kinds.len().saturating_sub(1) {
        let (a, b) = (&*phases[w], &*phases[w + 1]);
        let (ka, kb) = (kinds[w], kinds[w + 1]);
        let pa = last(a);
        match (ka, kb) {
            (PhaseKind::Glide, PhaseKind::Flare) => {
                for i in 0..a.spec().state_names.len() {
                    let name = format!("glide_flare.{}", a.spec().state_names[i]);
                    blocks.push(continuity(name, sv(b, 0, i), sv(a, pa, i), b.spec().state_scale[i]));
                }
                // Glide ends with the CG h_flare above the runway.
                let z = sv(a, pa, air_ix::Z);
                blocks.push(Block {
                    name: "glide_end_altitude".into(),
                    interval: None,
                    vars: vec![z.0, param_var(H_FLARE).0],
                    scales: vec![z.1, param_var(H_FLARE).1],
                    kind: BlockKind::Constraint { lower: vec![0.0], upper: vec![0.0], scale: vec![100.0] },
                    f: Box::new(move |z: &[Jet<BLOCK_N>]| vec![z[0] - z[1] - runway]),
                });
            }
            (PhaseKind::Flare, PhaseKind::Derotation) => {
                // x restarts at 0 (runway coordinate); vx, theta, db, de
                // continuous; the pitch rate through the impact map.
                for (ia, ib) in [
                    (air_ix::VX, derot_ix::VX),
                    (air_ix::THETA, derot_ix::THETA),
                    (air_ix::DB, derot_ix::DB),
                    (air_ix::DE, derot_ix::DE),
                ] {
                    let name = format!("impact.{}", b.spec().state_names[ib]);
                    blocks.push(continuity(name, sv(b, 0, ib), sv(a, pa, ia), b.spec().state_scale[ib]));
                }
                let m = model.clone();
                let dz = design.clone();
                let ins = [
                    sv(a, pa, air_ix::THETA),
                    sv(a, pa, air_ix::Q),
                    sv(a, pa, air_ix::VZ),
                    sv(b, 0, derot_ix::Q),
                ];
                let ins: Vec<(usize, f64)> = ins.into_iter().chain(design_var.iter().copied()).collect();
                blocks.push(Block {
                    name: "impact.q".into(),
                    interval: None,
                    vars: ins.iter().map(|v| v.0).collect(),
                    scales: ins.iter().map(|v| v.1).collect(),
                    kind: BlockKind::Constraint { lower: vec![0.0], upper: vec![0.0], scale: vec![0.02] },
                    f: Box::new(move |z: &[Jet<BLOCK_N>]| {
                        let veh = block_vehicle(&m, &dz, z, 4);
                        vec![z[3] - m.impact_of(&veh, z[0], z[1], z[2]).0]
                    }),
                });
            }
            (PhaseKind::Derotation, PhaseKind::Braking) => {
                for (ia, ib) in [
                    (derot_ix::X, brake_ix::X),
                    (derot_ix::VX, brake_ix::VX),
                    (derot_ix::DB, brake_ix::DB),
                    (derot_ix::DE, brake_ix::DE),
                ] {
                    let name = format!("nose_contact.{}", b.spec().state_names[ib]);
                    blocks.push(continuity(name, sv(b, 0, ib), sv(a, pa, ia), b.spec().state_scale[ib]));
                }
            }
            _ => return Err(OcpError::Sequence(ka.name(), kb.name())),
        }
    }
    if let (Some(&dv), Some(LandingStart::Fixed(_)), Some(PhaseKind::Derotation)) =
        (design_var.first(), start, kinds.first())
    {
        // The derotation's first pitch rate from the file's touchdown state
        // through the impact map of the vehicle at the design value.
        let td = f.landing.touchdown.airborne_state();
        let (th, q, vz) = (td[air_ix::THETA], td[air_ix::Q], td[air_ix::VZ]);
        let q0 = sv(&*phases[0], 0, derot_ix::Q);
        let (m, dz) = (model.clone(), design.clone());
        blocks.push(Block {
            name: "impact.q".into(),
            interval: None,
            vars: vec![q0.0, dv.0],
            scales: vec![q0.1, dv.1],
            kind: BlockKind::Constraint { lower: vec![0.0], upper: vec![0.0], scale: vec![0.02] },
            f: Box::new(move |z: &[Jet<BLOCK_N>]| {
                let veh = block_vehicle(&m, &dz, z, 1);
                let c = Jet::constant;
                vec![z[0] - m.impact_of(&veh, c(th), c(q), c(vz)).0]
            }),
        });
    }
    if let Some(fi) = kinds.iter().position(|&k| k == PhaseKind::Flare) {
        let fl = &*phases[fi];
        let p = last(fl);
        let m = model.clone();
        let dz = design.clone();
        let (z, th) = (sv(fl, p, air_ix::Z), sv(fl, p, air_ix::THETA));
        let ins: Vec<(usize, f64)> = [z, th].into_iter().chain(design_var.iter().copied()).collect();
        blocks.push(Block {
            name: "touchdown.gear_height".into(),
            interval: None,
            vars: ins.iter().map(|v| v.0).collect(),
            scales: ins.iter().map(|v| v.1).collect(),
            kind: BlockKind::Constraint { lower: vec![0.0], upper: vec![0.0], scale: vec![1.0] },
            f: Box::new(move |z: &[Jet<BLOCK_N>]| {
                let veh = block_vehicle(&m, &dz, z, 2);
                vec![m.gear_height_of(&veh, z[0], z[1])]
            }),
        });
        let (vx, vz) = (sv(fl, p, air_ix::VX), sv(fl, p, air_ix::VZ));
        let alpha_min = f.limits.touchdown.alpha_min_deg.to_radians();
        // The aerodynamic angle of attack: against the air-relative
        // velocity, which in wind needs the touchdown altitude too (in calm
        // air the block keeps its three inputs, and its sparsity).
        let env = model.env;
        let mut ins = vec![vx, vz, th];
        if !env.wind.is_calm() {
            ins.push(z);
        }
        let n_in = ins.len();
        let slack = slack_of(Limit::TouchdownAlphaMin);
        ins.extend(slack);
        blocks.push(Block {
            name: "touchdown.alpha".into(),
            interval: None,
            vars: ins.iter().map(|v| v.0).collect(),
            scales: ins.iter().map(|v| v.1).collect(),
            kind: BlockKind::Constraint { lower: vec![alpha_min], upper: vec![INF], scale: vec![0.1] },
            f: Box::new(move |x: &[Jet<BLOCK_N>]| {
                let ax = if n_in > 3 { env.air_vx(x[0], x[3]) } else { x[0] };
                let alpha = x[2] - x[1].atan2(&ax);
                vec![if x.len() > n_in { alpha + x[n_in] } else { alpha }]
            }),
        });
        if is_elastic {
            let t = &f.limits.touchdown;
            let rad = |d: f64| d.to_radians();
            // (state, slack below, slack above, limits, row scale)
            let boxes = [
                (vx, None, Some(Limit::TouchdownVxMax), (-INF, t.vx_max_mps), 10.0),
                (
                    vz,
                    Some(Limit::TouchdownVzMin),
                    Some(Limit::TouchdownVzMax),
                    (t.vz_range_mps[0], t.vz_range_mps[1]),
                    1.0,
                ),
                (
                    th,
                    Some(Limit::TouchdownThetaMin),
                    Some(Limit::TouchdownThetaMax),
                    (rad(t.theta_range_deg[0]), rad(t.theta_range_deg[1])),
                    0.1,
                ),
            ];
            for (name, (state, below, above, (lo, hi), scale)) in
                ["touchdown.vx", "touchdown.vz", "touchdown.theta"].into_iter().zip(boxes)
            {
                blocks.extend(elastic_box(
                    name,
                    state,
                    below.and_then(slack_of),
                    above.and_then(slack_of),
                    lo,
                    hi,
                    scale,
                ));
            }
        }
        for term in &d.extra_terms {
            let td = |i: usize| sv(fl, p, i);
            let (vars, f, weight): (Vec<(usize, f64)>, crate::transcription::trajectory::BlockFn, f64) =
                match *term {
                    ObjectiveTerm::MinTime { weight } => {
                        let gl = &*phases[fi - 1];
                        let tv = |ph: &dyn PhaseNlp| (ph.duration_var(), ph.spec().duration_scale);
                        (vec![tv(gl), tv(fl)], Box::new(|z: &[Jet<BLOCK_N>]| vec![z[0] + z[1]]), weight)
                    }
                    ObjectiveTerm::TouchdownSpeed { weight } => {
                        (vec![td(air_ix::VX)], Box::new(|z: &[Jet<BLOCK_N>]| vec![z[0].sq()]), weight)
                    }
                    ObjectiveTerm::SinkRate { weight } => {
                        (vec![td(air_ix::VZ)], Box::new(|z: &[Jet<BLOCK_N>]| vec![z[0].sq()]), weight)
                    }
                    ObjectiveTerm::MaxDownrange { weight } => {
                        (vec![td(air_ix::X)], Box::new(|z: &[Jet<BLOCK_N>]| vec![-z[0]]), weight)
                    }
                    ObjectiveTerm::TouchdownPoint { weight, target_m } => (
                        vec![td(air_ix::X)],
                        Box::new(move |z: &[Jet<BLOCK_N>]| vec![(z[0] - target_m).sq()]),
                        weight,
                    ),
                };
            blocks.push(Block {
                name: format!("objective.{term:?}"),
                interval: None,
                vars: vars.iter().map(|v| v.0).collect(),
                scales: vars.iter().map(|v| v.1).collect(),
                kind: BlockKind::Objective { weight },
                f,
            });
        }
    }
    if is_elastic {
        if let Some(di) = kinds.iter().position(|&k| k == PhaseKind::Derotation) {
            let ph = &*phases[di];
            let nq = f.limits.nose_contact_q_max_degps.to_radians();
            let q = sv(ph, last(ph), derot_ix::Q);
            let s = slack_of(Limit::NoseContactQ);
            blocks.extend(elastic_box("nose_contact.q", q, s, s, -nq, nq, 0.02));
        }
        if let Some(bi) = kinds.iter().position(|&k| k == PhaseKind::Braking) {
            let ph = &*phases[bi];
            let x = sv(ph, last(ph), brake_ix::X);
            let stop = f.limits.stop_distance_max_m;
            // (The landing's extra terms are added below, in both forms.)
            blocks.extend(elastic_box(
                "stop_distance",
                x,
                None,
                slack_of(Limit::StopDistance),
                -INF,
                stop,
                1000.0,
            ));
        }
        for &(l, k) in &slacks {
            let v = param_var(k);
            blocks.push(Block {
                name: format!("objective.{}", l.param_name()),
                interval: None,
                vars: vec![v.0],
                scales: vec![v.1],
                kind: BlockKind::Objective { weight: 1.0 / l.scale_si() },
                f: Box::new(|z: &[Jet<BLOCK_N>]| vec![z[0]]),
            });
        }
        for b in blocks.iter_mut() {
            if let BlockKind::Objective { weight } = &mut b.kind {
                if !b.name.starts_with("objective.slack.") {
                    *weight *= elastic::COST_WEIGHT;
                }
            }
        }
    }
    if let Some(bi) = kinds.iter().position(|&k| k == PhaseKind::Braking) {
        let ph = &*phases[bi];
        let x = sv(ph, last(ph), brake_ix::X);
        for term in &f.landing.extra_terms {
            let crate::io::problem::LandingTerm::StopDistance { weight } = *term;
            let weight = if is_elastic { weight * elastic::COST_WEIGHT } else { weight };
            blocks.push(Block {
                name: "objective.stop_distance".into(),
                interval: None,
                vars: vec![x.0],
                scales: vec![x.1],
                kind: BlockKind::Objective { weight },
                f: Box::new(|z: &[Jet<BLOCK_N>]| vec![z[0]]),
            });
        }
    }
    if let (Some(g), Some(&(v, scale))) = (goal, design_var.first()) {
        let reference = g.reference();
        blocks.push(Block {
            name: format!("objective.design.{}", g.design.param.field()),
            interval: None,
            vars: vec![v],
            scales: vec![scale],
            kind: BlockKind::Objective { weight: if g.maximize { -g.weight } else { g.weight } },
            f: Box::new(move |z: &[Jet<BLOCK_N>]| vec![z[0] / reference]),
        });
    }
    let objective_scale = if has_glide { 1.0 } else { f.landing.objective_scale };
    // Last: their count follows the mesh, and multipliers carried between
    // meshes match the blocks before them by position.
    let mut loosened = Vec::new();
    for (i, ph) in phases.iter().enumerate() {
        let (rows, loose) = interpolant_bounds(i, &**ph);
        blocks.extend(rows);
        loosened.extend(loose);
    }
    let mut nlp = TrajectoryNlp::new(phases, params, blocks, objective_scale)?;
    nlp.loosened = loosened;
    let mut x0 = nlp.x0.clone();
    for (ph, g) in nlp.phases.iter().zip(guesses) {
        ph.set_guess(&mut x0, g);
    }
    nlp.x0 = x0;
    let gear_down = kinds.iter().map(|&k| problem.gear_down(k)).collect();
    let mut t = Transcribed { nlp, kinds: kinds.to_vec(), gear_down, formulation, slacks };
    if is_elastic {
        start_slacks(&mut t, problem);
    }
    Ok(t)
}

/// The vehicle an endpoint block sees: the design's at input `k` of the
/// block, or the model's fixed one.
fn block_vehicle(
    model: &Model,
    design: &Option<Arc<Design>>,
    z: &[Jet<BLOCK_N>],
    k: usize,
) -> VehicleJets<BLOCK_N> {
    match design {
        Some(d) => d.at(z[k]),
        None => model.vehicle.jets(),
    }
}

/// Rows `lo <= v + s_below` and `v - s_above <= hi` of a state `v` and its
/// slacks (one side or both; a shared slack serves a symmetric limit).
fn elastic_box(
    name: &str,
    v: (usize, f64),
    below: Option<(usize, f64)>,
    above: Option<(usize, f64)>,
    lo: f64,
    hi: f64,
    scale: f64,
) -> Vec<Block> {
    let mut out = Vec::new();
    for (slack, sign, (l, u), side) in [(below, 1.0, (lo, INF), "min"), (above, -1.0, (-INF, hi), "max")] {
        if let Some(s) = slack {
            out.push(Block {
                name: format!("{name}.{side}"),
                interval: None,
                vars: vec![v.0, s.0],
                scales: vec![v.1, s.1],
                kind: BlockKind::Constraint { lower: vec![l], upper: vec![u], scale: vec![scale] },
                f: Box::new(move |z: &[Jet<BLOCK_N>]| vec![z[0] + z[1] * sign]),
            });
        }
    }
    out
}

/// Raises every slack of an elastic NLP to the violation of its limit at
/// the initial point, so that the start meets every constraint but the
/// dynamics and the linkages.
fn start_slacks(t: &mut Transcribed, problem: &Problem) {
    let l = &problem.file.limits;
    let x0 = t.nlp.x0.clone();
    let mut need: std::collections::BTreeMap<Limit, f64> = std::collections::BTreeMap::new();
    let mut raise = |lim: Limit, v: f64| {
        let e = need.entry(lim).or_insert(0.0);
        *e = e.max(v);
    };
    for (ph, &kind) in t.nlp.phases.iter().zip(&t.kinds) {
        let tr = ph.extract(&x0);
        let gear = problem.gear_down(kind);
        if kind.airborne() {
            for (x, u) in tr.x.iter().zip(&tr.u) {
                let (_, d) = problem.model.rhs(kind, x, u, gear);
                raise(Limit::AlphaMax, d.alpha.v - l.alpha_deg[1].to_radians());
                raise(Limit::AlphaMin, l.alpha_deg[0].to_radians() - d.alpha.v);
                raise(Limit::MachMax, d.mach.v - l.mach_max);
                raise(Limit::NzMax, d.nz.v - l.nz_max);
                if l.gear_clearance {
                    raise(Limit::GearClearance, -d.gear_height.v);
                }
                raise(Limit::QMax, x[air_ix::Q].abs() - l.q_max_degps.to_radians());
            }
        }
        let Some(end) = tr.x.last() else { continue };
        let t_l = &l.touchdown;
        match kind {
            PhaseKind::Flare => {
                let c = Jet::<0>::constant;
                let ax = problem.model.env.air_vx(c(end[air_ix::VX]), c(end[air_ix::Z])).v;
                let alpha = end[air_ix::THETA] - end[air_ix::VZ].atan2(ax);
                raise(Limit::TouchdownVxMax, end[air_ix::VX] - t_l.vx_max_mps);
                raise(Limit::TouchdownVzMin, t_l.vz_range_mps[0] - end[air_ix::VZ]);
                raise(Limit::TouchdownVzMax, end[air_ix::VZ] - t_l.vz_range_mps[1]);
                raise(Limit::TouchdownThetaMin, t_l.theta_range_deg[0].to_radians() - end[air_ix::THETA]);
                raise(Limit::TouchdownThetaMax, end[air_ix::THETA] - t_l.theta_range_deg[1].to_radians());
                raise(Limit::TouchdownAlphaMin, t_l.alpha_min_deg.to_radians() - alpha);
            }
            PhaseKind::Derotation => {
                raise(Limit::NoseContactQ, end[derot_ix::Q].abs() - l.nose_contact_q_max_degps.to_radians())
            }
            PhaseKind::Braking => raise(Limit::StopDistance, end[brake_ix::X] - l.stop_distance_max_m),
            PhaseKind::Glide => {}
        }
    }
    for &(lim, k) in &t.slacks {
        let v = need.get(&lim).copied().unwrap_or(0.0).max(0.0);
        let i = t.nlp.param_index(k);
        t.nlp.x0[i] = v / t.nlp.params[k].scale;
        t.nlp.params[k].value = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nlp::Nlp;
    use crate::sim::guess::GuessLaw;

    fn baseline(mode: &str) -> Problem {
        let text = format!(r#"{{"schema": "touchdown.problem/1", "mode": "{mode}"}}"#);
        let file = crate::io::problem::ProblemFile::parse(&text, "t.json").unwrap();
        let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/t.json"));
        Problem::from_file(file, dir).unwrap()
    }

    #[test]
    fn the_minimum_violation_flight_stays_inside_the_aerodynamic_data() {
        // The data's envelope read from the file itself: its CL table's
        // alpha and Mach breakpoints.
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/problems/aero/shuttle_subsonic.json"
        ))
        .unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let axis = |k: &str| -> Vec<f64> {
            v["tables"]["CL"][k].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
        };
        let (alpha, mach) = (axis("alpha_deg"), axis("mach"));
        let p = baseline("merged");
        for kind in [PhaseKind::Glide, PhaseKind::Flare] {
            let mut spec = phase_spec(&p, kind, vec![1.0], None);
            make_elastic(&mut spec, kind, &p);
            let row = |n: &str| spec.path_names.iter().position(|x| x == n).unwrap();
            let (lo, hi) = spec.path_bounds[row("alpha_data")];
            assert!(
                (lo.to_degrees() - alpha[0]).abs() < 1e-12
                    && (hi.to_degrees() - alpha[alpha.len() - 1]).abs() < 1e-12
            );
            assert_eq!(spec.path_bounds[row("mach_data")], (-INF, mach[mach.len() - 1]));
            // The limit itself stays relaxed by its slack.
            assert_eq!(spec.path_bounds[row("alpha_max")], (-INF, p.file.limits.alpha_deg[1].to_radians()));
        }
    }

    #[test]
    fn the_limits_become_the_bounds_of_the_phases() {
        let p = baseline("merged");
        let l = &p.file.limits;
        let flare = phase_spec(&p, PhaseKind::Flare, vec![1.0], None);
        assert_eq!(flare.final_bounds[air_ix::VX], (-INF, l.touchdown.vx_max_mps));
        assert_eq!(flare.final_bounds[air_ix::VZ], (-4.0, 0.0));
        assert_eq!(flare.state_bounds[air_ix::VZ].1, 0.0, "no climb in the flare");
        assert_eq!(flare.path_bounds[0], (-10f64.to_radians(), 25f64.to_radians()));
        assert_eq!(flare.path_bounds[1].1, 0.98);
        let derot = phase_spec(&p, PhaseKind::Derotation, vec![1.0], None);
        assert_eq!(derot.final_bounds[derot_ix::THETA], (0.0, 0.0));
        let nq = 5f64.to_radians();
        assert_eq!(derot.final_bounds[derot_ix::Q], (-nq, nq));
        let brake = phase_spec(&p, PhaseKind::Braking, vec![1.0], None);
        assert_eq!(brake.final_bounds[brake_ix::X], (-INF, 2629.0));
        assert_eq!(brake.final_bounds[brake_ix::VX], (0.5, 0.5));
        assert_eq!(brake.control_bounds, vec![(0.0, 0.0); 2], "deflections held while braking");
        // A fixed landing start pins every state of the first node.
        let start = [0.0, 100.0, 0.2, -0.01, 0.0, 0.1];
        let fixed = phase_spec(&p, PhaseKind::Derotation, vec![1.0], Some(LandingStart::Fixed(start)));
        assert!(fixed.initial_bounds.iter().zip(start).all(|(b, v)| *b == (v, v)));
    }

    #[test]
    fn the_merged_nlp_has_the_layouts_sizes_and_names_every_row() {
        let p = baseline("merged");
        let flight = GuessLaw::from_problem(&p).fly_problem(&p).unwrap();
        let guesses: Vec<_> = flight.phases.iter().map(sim_to_guess).collect();
        let kinds = [PhaseKind::Glide, PhaseKind::Flare, PhaseKind::Derotation, PhaseKind::Braking];
        let mesh: Mesh = vec![vec![0.5, 0.5], vec![1.0], vec![1.0], vec![1.0]];
        let t = build(
            &p,
            &kinds,
            &mesh,
            Some(LandingStart::Linked),
            &guesses,
            Statics::default(),
            Formulation::Original,
        )
        .unwrap();
        // Hermite-Simpson: 2n + 1 points of nx + 2 values, plus T; then the
        // two parameters.
        let vars =
            [(2, 8), (1, 8), (1, 6), (1, 4)].iter().map(|&(n, nx)| 1 + (2 * n + 1) * (nx + 2)).sum::<usize>();
        assert_eq!(t.nlp.num_variables(), vars + 2);
        for i in 0..t.nlp.num_constraints() {
            assert!(t.nlp.constraint_name(i).is_some(), "row {i} has no name");
        }
        assert_eq!(t.gear_down, [false, false, true, true]);
        // The guess satisfies the impact linkage only approximately, but the
        // linkage rows exist with their names.
        let names: Vec<String> =
            (0..t.nlp.num_constraints()).filter_map(|i| t.nlp.constraint_name(i)).collect();
        for want in
            ["impact.q[0]", "touchdown.gear_height[0]", "glide_end_altitude[0]", "nose_contact.x_m[0]"]
        {
            assert!(names.iter().any(|n| n == want), "{want}");
        }
    }

    #[test]
    fn phases_out_of_order_and_meshes_that_do_not_fit_are_refused() {
        let p = baseline("merged");
        let flight = GuessLaw::from_problem(&p).fly_problem(&p).unwrap();
        let g: Vec<_> = flight.phases.iter().map(sim_to_guess).collect();
        let e = build(
            &p,
            &[PhaseKind::Flare, PhaseKind::Glide],
            &vec![vec![1.0]; 2],
            None,
            &g[..2],
            Statics::default(),
            Formulation::Original,
        );
        assert!(matches!(e, Err(OcpError::Sequence("flare", "glide"))), "{:?}", e.err());
        let e = build(
            &p,
            &[PhaseKind::Glide, PhaseKind::Flare],
            &vec![vec![1.0]],
            None,
            &g[..2],
            Statics::default(),
            Formulation::Original,
        );
        assert!(matches!(e, Err(OcpError::Mismatch(_))));
    }
}
