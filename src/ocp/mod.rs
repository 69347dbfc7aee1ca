//! The landing problem as optimal control (SPEC §3): phases with their
//! bounds, path constraints and costs, the static parameters (`gamma0`,
//! `h_flare`), the linkages between phases (continuity, the glide-end and
//! touchdown events, the impact map) and the extra objective terms; built
//! into one [`TrajectoryNlp`].

pub mod points;

use crate::io::problem::{ObjectiveTerm, Problem};
use crate::model::dynamics::{Model, PhaseKind};
use crate::model::jet::Jet;
use crate::nlp::INF;
use crate::transcription::phase::{Phase, PhaseNlp, PhaseTrajectory};
use crate::transcription::trajectory::{Block, BlockKind, Param, TrajectoryNlp, BLOCK_N};
use crate::transcription::{Method, PhaseSpec, PointModel, Range};
use points::{state_scales, AirPoint, BrakingPoint, DerotationPoint, AIR_PATH};
use std::sync::Arc;

/// Index of `gamma0` among the parameters.
pub const GAMMA0: usize = 0;
/// Index of `h_flare` among the parameters.
pub const H_FLARE: usize = 1;

/// Where the landing starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LandingStart {
    /// A fixed post-impact derotation state `[x, vx, theta, q, db, de]`.
    Fixed([f64; 6]),
    /// Linked to the flare's end through the impact map (merged problem).
    Linked,
}

/// A built NLP and what its phases are.
pub struct Transcribed {
    /// The NLP.
    pub nlp: TrajectoryNlp,
    /// Phase kinds in order.
    pub kinds: Vec<PhaseKind>,
    /// Gear down per phase.
    pub gear_down: Vec<bool>,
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
                    spec.state_bounds[3].1 = 0.0;
                }
                let t = &l.touchdown;
                spec.final_bounds[2] = (-INF, t.vx_max_mps);
                spec.final_bounds[3] = (t.vz_range_mps[0], t.vz_range_mps[1]);
                spec.final_bounds[4] = deg(t.theta_range_deg);
                spec.path_scale = vec![0.1, 1.0, 1.0, 10.0];
                spec.duration = (1.0, 500.0);
            }
        }
        PhaseKind::Derotation => {
            spec.state_bounds = vec![(-100.0, 1e5), (0.0, 500.0), (0.0, 0.6), (-0.5, 0.5), db, de];
            spec.initial_bounds[0] = (0.0, 0.0);
            if let Some(LandingStart::Fixed(s)) = start {
                spec.initial_bounds = s.iter().map(|&v| (v, v)).collect();
            }
            let nq = l.nose_contact_q_max_degps.to_radians();
            spec.final_bounds[2] = (0.0, 0.0);
            spec.final_bounds[3] = (-nq, nq);
            spec.path_names = vec!["normal_load".into()];
            spec.path_bounds = vec![(0.0, INF)];
            spec.path_scale = vec![weight];
            spec.duration = (0.2, 300.0);
        }
        PhaseKind::Braking => {
            spec.state_bounds = vec![(-100.0, 1e5), (0.0, 500.0), db, de];
            spec.final_bounds[0] = (-INF, l.stop_distance_max_m);
            spec.final_bounds[1] = (l.stop_speed_mps, l.stop_speed_mps);
            spec.control_bounds = vec![(0.0, 0.0), (0.0, 0.0)];
            spec.path_names = vec!["normal_load".into()];
            spec.path_bounds = vec![(0.0, INF)];
            spec.path_scale = vec![weight];
            spec.duration = (0.5, 1000.0);
        }
    }
    spec
}

fn vars_rows(kind: PhaseKind, spec: &PhaseSpec) -> (usize, usize) {
    let nx = kind.nx();
    let n_path = spec.path_bounds.len();
    let p = spec.method.points(spec.intervals());
    let defects = match spec.method {
        Method::HermiteSimpson => 2 * nx * spec.intervals(),
        Method::Trapezoidal => nx * spec.intervals(),
    };
    (1 + p * (nx + 2), defects + p * n_path)
}

fn probe(guess: &PhaseTrajectory, params: &[f64]) -> Vec<f64> {
    let (x, u) = guess.at(0.5);
    x.into_iter().chain(u).chain(params.iter().copied()).collect()
}

fn boxed<M: PointModel + 'static, const N: usize>(
    spec: PhaseSpec,
    m: M,
    v0: usize,
    r0: usize,
    params: Vec<(usize, f64)>,
    probe: &[f64],
) -> Result<Box<dyn PhaseNlp>, String> {
    Ok(Box::new(Phase::<M, N>::new(spec, m, v0, r0, params, probe).map_err(|e| e.to_string())?))
}

/// A linear block `a - b = 0` between two variables (continuity).
fn continuity(name: String, a: (usize, f64), b: (usize, f64), scale: f64) -> Block {
    Block {
        name,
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
    params_guess: Option<[f64; 2]>,
) -> Result<Transcribed, String> {
    let f = &problem.file;
    let model: Arc<Model> = Arc::new(problem.model.clone());
    let specs: Vec<PhaseSpec> =
        kinds.iter().zip(mesh).map(|(&k, fr)| phase_spec(problem, k, fr.clone(), start)).collect();
    let sizes: Vec<(usize, usize)> = kinds.iter().zip(&specs).map(|(&k, s)| vars_rows(k, s)).collect();
    let n_phase_vars: usize = sizes.iter().map(|s| s.0).sum();
    let has_glide = kinds.contains(&PhaseKind::Glide);
    let d = &f.descent;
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
    let param_var = |k: usize| (n_phase_vars + k, params[k].scale);
    let param_values: Vec<f64> = params.iter().map(|p| p.value).collect();

    let mut phases: Vec<Box<dyn PhaseNlp>> = Vec::new();
    let (mut v0, mut r0) = (0, 0);
    let landing_weight = if has_glide { f.landing.merged_weight } else { 1.0 };
    for (i, (&kind, spec)) in kinds.iter().zip(specs).enumerate() {
        let g = &guesses[i];
        let rate_w = if kind.airborne() { d.rate_weight } else { f.landing.rate_weight };
        let mut spec = spec;
        let ph = match kind {
            PhaseKind::Glide | PhaseKind::Flare => {
                let flare = kind == PhaseKind::Flare;
                let pv: Vec<(usize, f64)> = if flare { vec![] } else { vec![param_var(GAMMA0)] };
                let pvals: Vec<f64> = if flare { vec![] } else { vec![param_values[GAMMA0]] };
                let gear = flare && d.gear_down_in_flare;
                let m = AirPoint::new(
                    model.clone(),
                    flare,
                    gear,
                    rate_w,
                    (d.flare_weight, d.flare_tau_s, d.flare_sink_mps),
                );
                boxed::<_, 8>(spec, m, v0, r0, pv, &probe(g, &pvals))?
            }
            PhaseKind::Derotation => {
                spec.cost_weight = landing_weight;
                let m = DerotationPoint::new(model.clone(), f.landing.q0_degps.to_radians(), rate_w);
                boxed::<_, 5>(spec, m, v0, r0, vec![], &probe(g, &[]))?
            }
            PhaseKind::Braking => {
                spec.cost_weight = landing_weight;
                boxed::<_, 3>(spec, BrakingPoint::new(model.clone(), rate_w), v0, r0, vec![], &probe(g, &[]))?
            }
        };
        v0 += sizes[i].0;
        r0 += sizes[i].1;
        phases.push(ph);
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
                for i in 0..8 {
                    let name = format!("glide_flare.{}", a.spec().state_names[i]);
                    blocks.push(continuity(name, sv(b, 0, i), sv(a, pa, i), b.spec().state_scale[i]));
                }
                // Glide ends with the CG h_flare above the runway.
                blocks.push(Block {
                    name: "glide_end_altitude".into(),
                    vars: vec![sv(a, pa, 1).0, param_var(H_FLARE).0],
                    scales: vec![sv(a, pa, 1).1, param_var(H_FLARE).1],
                    kind: BlockKind::Constraint { lower: vec![0.0], upper: vec![0.0], scale: vec![100.0] },
                    f: Box::new(move |z: &[Jet<BLOCK_N>]| vec![z[0] - z[1] - runway]),
                });
            }
            (PhaseKind::Flare, PhaseKind::Derotation) => {
                // x restarts at 0 (runway coordinate); vx, theta, db, de
                // continuous; the pitch rate through the impact map.
                for (ia, ib) in [(2, 1), (4, 2), (6, 4), (7, 5)] {
                    let name = format!("impact.{}", b.spec().state_names[ib]);
                    blocks.push(continuity(name, sv(b, 0, ib), sv(a, pa, ia), b.spec().state_scale[ib]));
                }
                let m = model.clone();
                blocks.push(Block {
                    name: "impact.q".into(),
                    vars: vec![sv(a, pa, 4).0, sv(a, pa, 5).0, sv(a, pa, 3).0, sv(b, 0, 3).0],
                    scales: vec![sv(a, pa, 4).1, sv(a, pa, 5).1, sv(a, pa, 3).1, sv(b, 0, 3).1],
                    kind: BlockKind::Constraint { lower: vec![0.0], upper: vec![0.0], scale: vec![0.02] },
                    f: Box::new(move |z: &[Jet<BLOCK_N>]| vec![z[3] - m.impact(z[0], z[1], z[2]).0]),
                });
            }
            (PhaseKind::Derotation, PhaseKind::Braking) => {
                for (ia, ib) in [(0, 0), (1, 1), (4, 2), (5, 3)] {
                    let name = format!("nose_contact.{}", b.spec().state_names[ib]);
                    blocks.push(continuity(name, sv(b, 0, ib), sv(a, pa, ia), b.spec().state_scale[ib]));
                }
            }
            _ => return Err(format!("phases {} and {} cannot follow each other", ka.name(), kb.name())),
        }
    }
    if let Some(fi) = kinds.iter().position(|&k| k == PhaseKind::Flare) {
        let fl = &*phases[fi];
        let p = last(fl);
        let m = model.clone();
        blocks.push(Block {
            name: "touchdown.gear_height".into(),
            vars: vec![sv(fl, p, 1).0, sv(fl, p, 4).0],
            scales: vec![sv(fl, p, 1).1, sv(fl, p, 4).1],
            kind: BlockKind::Constraint { lower: vec![0.0], upper: vec![0.0], scale: vec![1.0] },
            f: Box::new(move |z: &[Jet<BLOCK_N>]| vec![m.gear_height(z[0], z[1])]),
        });
        blocks.push(Block {
            name: "touchdown.alpha".into(),
            vars: vec![sv(fl, p, 2).0, sv(fl, p, 3).0, sv(fl, p, 4).0],
            scales: vec![sv(fl, p, 2).1, sv(fl, p, 3).1, sv(fl, p, 4).1],
            kind: BlockKind::Constraint {
                lower: vec![f.limits.touchdown.alpha_min_deg.to_radians()],
                upper: vec![INF],
                scale: vec![0.1],
            },
            f: Box::new(|z: &[Jet<BLOCK_N>]| vec![z[2] - z[1].atan2(&z[0])]),
        });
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
                        (vec![td(2)], Box::new(|z: &[Jet<BLOCK_N>]| vec![z[0].sq()]), weight)
                    }
                    ObjectiveTerm::SinkRate { weight } => {
                        (vec![td(3)], Box::new(|z: &[Jet<BLOCK_N>]| vec![z[0].sq()]), weight)
                    }
                    ObjectiveTerm::MaxDownrange { weight } => {
                        (vec![td(0)], Box::new(|z: &[Jet<BLOCK_N>]| vec![-z[0]]), weight)
                    }
                    ObjectiveTerm::TouchdownPoint { weight, target_m } => (
                        vec![td(0)],
                        Box::new(move |z: &[Jet<BLOCK_N>]| vec![(z[0] - target_m).sq()]),
                        weight,
                    ),
                };
            blocks.push(Block {
                name: format!("objective.{term:?}"),
                vars: vars.iter().map(|v| v.0).collect(),
                scales: vars.iter().map(|v| v.1).collect(),
                kind: BlockKind::Objective { weight },
                f,
            });
        }
    }
    let objective_scale = if has_glide { 1.0 } else { f.landing.objective_scale };
    let mut nlp = TrajectoryNlp::new(phases, params, blocks, objective_scale)?;
    let mut x0 = nlp.x0.clone();
    for (ph, g) in nlp.phases.iter().zip(guesses) {
        ph.set_guess(&mut x0, g);
    }
    nlp.x0 = x0;
    let gear_down = kinds
        .iter()
        .map(|k| match k {
            PhaseKind::Glide => false,
            PhaseKind::Flare => d.gear_down_in_flare,
            _ => true,
        })
        .collect();
    Ok(Transcribed { nlp, kinds: kinds.to_vec(), gear_down })
}
