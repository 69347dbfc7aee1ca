//! Each phase's description under the problem's limits ([`phase_spec`]):
//! bounds, boundary conditions, path constraints and their scales; its
//! minimum-violation form ([`make_elastic`]); and the meshes a problem
//! file asks for.

use super::points::{state_scales, AIR_PATH, ELASTIC_AIR_PATH};
use super::LandingStart;
use crate::io::problem::{Intervals, Problem};
use crate::model::atmosphere::G0;
use crate::model::dynamics::{air_ix, brake_ix, derot_ix, PhaseKind};
use crate::nlp::INF;
use crate::transcription::{PhaseSpec, Range};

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
pub fn uniform_mesh(iv: &Intervals, kinds: &[PhaseKind]) -> Mesh {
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
    let sf = &problem.model.surfaces;
    let rates = [sf.bodyflap.rate_radps(), sf.elevon.rate_radps()];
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
        hull_states: Vec::new(),
        hull_free_start: Vec::new(),
    };
    match kind {
        PhaseKind::Glide | PhaseKind::Flare => airborne(&mut spec, problem, kind),
        PhaseKind::Derotation => derotation(&mut spec, problem, start),
        PhaseKind::Braking => braking(&mut spec, problem),
    }
    spec
}

/// The glide and the flare: the airborne state box, the path limits, the
/// glide's fixed start and the flare's touchdown box.
fn airborne(spec: &mut PhaseSpec, problem: &Problem, kind: PhaseKind) {
    let f = &problem.file;
    let l = &f.limits;
    let free = (-INF, INF);
    let runway = problem.model.env.runway_elevation_m;
    let q_max = l.q_max_degps.to_radians();
    spec.state_bounds = vec![
        (-1e5, 1e6),
        (runway - 50.0, 40_000.0),
        (1.0, 500.0),
        (-500.0, 300.0),
        (-1.5, 1.5),
        (-q_max, q_max),
        problem.model.surfaces.bodyflap.range_rad(),
        problem.model.surfaces.elevon.range_rad(),
    ];
    // The optimum rides the pitch-rate limit along arcs of the glide, and
    // with only its points bounded the cubic between them overshoots it
    // wherever the mesh is split; its interpolant rows keep the whole
    // cubic within the limit (docs/model.md, "Scales and the verification
    // rule").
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

/// The derotation: the state box, the start at the runway's origin (or
/// the fixed post-impact state), nose-gear contact at its end, and the
/// normal load.
fn derotation(spec: &mut PhaseSpec, problem: &Problem, start: Option<LandingStart>) {
    let l = &problem.file.limits;
    let (db, de) = (problem.model.surfaces.bodyflap.range_rad(), problem.model.surfaces.elevon.range_rad());
    spec.state_bounds = vec![(-100.0, 1e5), (0.0, 500.0), (0.0, 0.6), (-0.5, 0.5), db, de];
    spec.initial_bounds[derot_ix::X] = (0.0, 0.0);
    // The surfaces ride their travel limits in the derotation, and their
    // cubic between the nodes bulges past them. A deflection's rate is its
    // control, so the cubic is the deflection itself and the interpolant
    // rows bound it exactly (docs/model.md, "Scales and the verification
    // rule").
    spec.hull_states = vec![derot_ix::DB, derot_ix::DE];
    if let Some(LandingStart::Fixed(s)) = start {
        spec.initial_bounds = s.iter().map(|&v| (v, v)).collect();
        // The pitch and pitch-rate boxes only keep iterates finite; they
        // are no mission limit. A vehicle of small pitch inertia leaves the
        // impact faster than 0.5 rad/s, and the box must then hold its
        // fixed start and the motion after it (an empty box is an IPOPT
        // exception, not a verdict).
        let th = &mut spec.state_bounds[derot_ix::THETA];
        *th = (th.0.min(s[derot_ix::THETA]), th.1.max(s[derot_ix::THETA]));
        let w = 0.5 + s[derot_ix::Q].abs();
        spec.state_bounds[derot_ix::Q] = (-w, w);
    }
    let nq = l.nose_contact_q_max_degps.to_radians();
    spec.final_bounds[derot_ix::THETA] = (0.0, 0.0);
    spec.final_bounds[derot_ix::Q] = (-nq, nq);
    normal_load(spec, problem);
    spec.duration = (0.2, 300.0);
}

/// The braking roll: the state box, the stop within the runway at the
/// stop speed, the deflections held, and the normal load.
fn braking(spec: &mut PhaseSpec, problem: &Problem) {
    let l = &problem.file.limits;
    let sf = &problem.model.surfaces;
    spec.state_bounds = vec![(-100.0, 1e5), (0.0, 500.0), sf.bodyflap.range_rad(), sf.elevon.range_rad()];
    spec.final_bounds[brake_ix::X] = (-INF, l.stop_distance_max_m);
    spec.final_bounds[brake_ix::VX] = (l.stop_speed_mps, l.stop_speed_mps);
    spec.control_bounds = vec![(0.0, 0.0), (0.0, 0.0)];
    normal_load(spec, problem);
    spec.duration = (0.5, 1000.0);
}

/// A ground phase's one path output, the normal load `N >= 0`, in units of
/// the vehicle's weight.
fn normal_load(spec: &mut PhaseSpec, problem: &Problem) {
    spec.path_names = vec!["normal_load".into()];
    spec.path_bounds = vec![(0.0, INF)];
    spec.path_scale = vec![problem.model.vehicle.mass_kg * G0];
}

/// The elastic form of a phase's description: the limits that become
/// slack-relaxed leave the bounds (the pitch rate in flight, the touchdown
/// box, the nose-contact rate, the stop distance) and the airborne path
/// outputs become the elastic ones.
pub fn make_elastic(spec: &mut PhaseSpec, kind: PhaseKind, problem: &Problem) {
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
            let gear = spec.path_names.iter().position(|n| n == "gear_height");
            let gear_scale = gear.map_or(1.0, |k| spec.path_scale[k]);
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
    spec.cost_weight *= super::elastic::COST_WEIGHT;
}
