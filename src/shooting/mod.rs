//! The thesis' single-shooting baseline (thesis chapters 4-5): three
//! black-box stages ([`stages`]), each optimised as the thesis did — a
//! particle swarm for a global start (`pso.rs`), then a gradient method on
//! finite differences ([`fd`]). SNOPT is not available here; the local
//! refinement is IPOPT in its limited-memory quasi-Newton mode on forward
//! differences, the closest this machine allows.
//!
//! The outcome is a results file of the same schema as the collocation
//! solver's (`method: "shooting"`), built by the same builder and verified
//! by the same rules: the stepped trajectory re-integrated step by step by
//! adaptive Dormand-Prince (local error, in the collocation's state
//! scales), open loop over each phase (drift), and every limit of the
//! problem checked along the trajectory with the collocation's own bounds
//! and scales.

pub mod fd;
pub(crate) mod pso;
pub mod stages;

use crate::io::problem::{Problem, ShootingSpec};
use crate::io::results::{
    GuidanceHistory, IpoptCode, Kept, Method, Results, ShootingReport, SolverStats, StageReport, Status,
    Verdict, WorstEntry,
};
use crate::ipopt::{HessianMode, Options, Quiet, Solver};
use crate::model::dynamics::{air_ix, PhaseKind, AIR_NX, BRAKE_NX, DEROT_NX};
use crate::ocp::points::state_scales;
use crate::report::{self, Samples, VIOLATION_TOLERANCE};
use crate::sim::integrate::{dopri45, Tolerances};
use crate::sim::SimError;
use fd::{max_violation, natural, penalised, unit, FdNlp, Shot};
use stages::{AltitudeSchedule, ControlShot, Gains, GuidanceShot, LandingShot, Marched, Setup};
use std::time::Instant;

/// What the output says about the optimizer.
pub const OPTIMIZER_NOTE: &str = "shooting: particle swarm, then IPOPT 3.11 (limited-memory BFGS) on \
     forward-difference gradients; the thesis refined with SNOPT, which is not available here";

/// Why a shooting stage could not produce a trajectory.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShootingError {
    /// No particle of a stage's swarm flew a complete simulation.
    #[error("{0}: no particle of the swarm flew a complete {0} stage")]
    NoParticle(&'static str),
    /// The kept point of a stage no longer simulates.
    #[error("{0}: the kept point no longer simulates")]
    Lost(&'static str),
    /// A simulation of the kept trajectory failed.
    #[error(transparent)]
    Sim(#[from] SimError),
}

struct Optimised {
    x: Vec<f64>,
    report: StageReport,
    status: Status,
}

/// Swarm, then IPOPT on finite differences, for one stage.
fn optimise(
    shot: &dyn Shot,
    name: &'static str,
    seeds: &[Vec<f64>],
    spec: &ShootingSpec,
    solver: &Options,
    seed_offset: u64,
) -> Result<Optimised, ShootingError> {
    let cons = shot.constraints();
    let n = shot.lower().len();
    let t0 = Instant::now();
    let unit_seeds: Vec<Vec<f64>> = seeds.iter().map(|s| unit(shot, s)).collect();
    let opts = pso::SwarmOptions {
        particles: spec.particles,
        iterations: spec.swarm_iterations,
        seed: spec.seed.wrapping_add(seed_offset),
        max_velocity: 0.2,
    };
    let swarm = pso::minimise(n, &unit_seeds, &opts, |y| penalised(shot, &cons, y, spec.penalty));
    let swarm_time_s = t0.elapsed().as_secs_f64();
    if !swarm.fitness.is_finite() {
        return Err(ShootingError::NoParticle(name));
    }
    let t1 = Instant::now();
    let mut nlp = FdNlp::new(shot, swarm.best.clone(), spec.fd_step, 1.0);
    let options = Options {
        tol: spec.local_tol,
        max_iter: spec.local_max_iter,
        hessian: HessianMode::LimitedMemory,
        print_level: 0,
        ..solver.clone()
    };
    let local = Solver::new(options).solve(&mut nlp, &mut Quiet);
    let local_time_s = t1.elapsed().as_secs_f64();
    let sims = nlp.simulations();
    let judge = |y: &[f64]| -> Option<(f64, f64, Vec<f64>)> {
        let o = shot.evaluate(&natural(shot, y)).ok()?;
        Some((max_violation(&cons, &o.g), o.cost, o.g))
    };
    let swarm_point = judge(&swarm.best);
    let (status, local_y, iterations) = match &local {
        Ok(r) => (r.status.clone(), Some(r.x.clone()), r.iterations as i64),
        Err(_) => (Status::Ipopt(IpoptCode::InternalError), None, 0),
    };
    let local_point = local_y.as_deref().and_then(judge);
    // Keep IPOPT's point unless it is worse: less feasible, or as feasible
    // and costlier.
    let better = |a: &(f64, f64, Vec<f64>), b: &(f64, f64, Vec<f64>)| {
        let (fa, fb) = (a.0 <= VIOLATION_TOLERANCE, b.0 <= VIOLATION_TOLERANCE);
        if fa && fb {
            a.1 <= b.1
        } else {
            a.0 <= b.0
        }
    };
    let (kept, y, point) = match (local_point, swarm_point) {
        (Some(l), Some(s)) if !better(&l, &s) => (Kept::Swarm, swarm.best.clone(), s),
        (Some(l), _) => (Kept::Ipopt, local_y.unwrap_or_default(), l),
        (None, Some(s)) => (Kept::Swarm, swarm.best.clone(), s),
        (None, None) => return Err(ShootingError::Lost(name)),
    };
    let x = natural(shot, &y);
    let report = StageReport {
        name: name.into(),
        variables: shot.names().into_iter().zip(x.iter().copied()).collect(),
        cost: point.1,
        max_violation: point.0,
        constraints: cons.iter().map(|c| c.name.clone()).zip(point.2.iter().copied()).collect(),
        swarm_fitness: swarm.fitness,
        swarm_simulations: swarm.evaluations,
        swarm_time_s,
        local_status: status.clone(),
        local_iterations: iterations,
        local_simulations: sims,
        local_time_s,
        kept,
    };
    Ok(Optimised { x, report, status })
}

/// Runs the whole shooting pipeline on a problem (its descent, impact and
/// landing; the problem's `mode` is not consulted: the thesis flies all).
pub fn solve_shooting(problem: &Problem) -> Results {
    let t0 = Instant::now();
    let mut sh = ShootingReport { optimizer: OPTIMIZER_NOTE.into(), ..Default::default() };
    let mut res = pipeline(problem, &mut sh);
    res.notes.insert(0, OPTIMIZER_NOTE.into());
    let mut stats = res.solver.take().unwrap_or_default();
    for s in &sh.stages {
        stats.iterations += s.local_iterations;
        stats.wall_time_s += s.local_time_s + s.swarm_time_s;
        *stats.evaluations.entry("swarm_simulations".into()).or_insert(0) += s.swarm_simulations as u64;
        *stats.evaluations.entry("fd_simulations".into()).or_insert(0) += s.local_simulations as u64;
        *stats.evaluations.entry("simulations".into()).or_insert(0) +=
            (s.swarm_simulations + s.local_simulations) as u64;
        stats.constraint_violation = stats.constraint_violation.max(s.max_violation);
        stats.variables += s.variables.len();
        stats.constraints += s.constraints.len();
    }
    stats.eval_time_s = stats.wall_time_s;
    if stats.status == Status::Unset {
        stats.status = res.status.clone();
    }
    res.solver = Some(stats);
    res.shooting = Some(sh);
    res.total_time_s = t0.elapsed().as_secs_f64();
    res
}

/// The stages in order; when one fails, the results so far (its
/// parameters) with status `simulation_failed` and the reason as a note.
fn pipeline(problem: &Problem, sh: &mut ShootingReport) -> Results {
    let mut res = report::results(problem, Method::Shooting, &[]);
    match stages_and_trajectory(problem, sh, &mut res) {
        Ok(r) => r,
        Err(e) => {
            res.status = Status::SimulationFailed;
            res.feasible = false;
            res.notes.push(e.to_string());
            res
        }
    }
}

/// Each stage's cost among the parameters, and a note for each stage
/// that kept the swarm's point.
fn stage_notes(sh: &ShootingReport, res: &mut Results) {
    for s in &sh.stages {
        res.parameters.insert(format!("cost_{}", s.name), s.cost);
    }
    for s in &sh.stages {
        if s.kept == Kept::Swarm {
            res.notes.push(format!(
                "{}: the IPOPT refinement ended worse than the swarm's best ({}); the swarm's point is kept",
                s.name, s.local_status
            ));
        }
    }
}

/// Each phase re-integrated from its own samples by the collocation's
/// rules, into `ver`: the worst local error and violation, and the drift.
fn check_phases(
    problem: &Problem,
    phases: &[(&PhaseData, &Marched, &stages::HeldRhs)],
    ver: &mut crate::io::results::Verification,
) -> Result<(), ShootingError> {
    for &(p, run, rhs) in phases {
        let c = check_phase(problem, p, run, rhs)?;
        if c.local.value >= ver.max_local_error {
            ver.max_local_error = c.local.value;
            ver.worst_local = c.local.clone();
        }
        ver.drift.insert(p.kind.name().into(), c.drift);
        if c.violation.value >= ver.resimulated_violation {
            ver.resimulated_violation = c.violation.value;
            ver.worst_resimulated = c.violation.clone();
        }
    }
    ver.max_constraint_violation = ver.resimulated_violation;
    Ok(())
}

fn stages_and_trajectory(
    problem: &Problem,
    sh: &mut ShootingReport,
    res: &mut Results,
) -> Result<Results, ShootingError> {
    let spec = &problem.file.shooting;
    let solver = &problem.file.solver.clone();
    let setup = Setup::new(problem);
    let deg = |v: f64| v.to_radians();
    let mut statuses = Vec::new();

    // Stage 1: guidance.
    let g0 = problem.file.descent.gamma0_deg.clamp(spec.gamma0_range_deg[0], spec.gamma0_range_deg[1]);
    let guidance_seeds = vec![
        vec![deg(8.0), deg(12.0), 200.0, 215.0, deg(g0)],
        vec![deg(6.0), deg(14.0), 180.0, 200.0, deg(g0)],
        vec![deg(10.0), deg(10.0), 220.0, 230.0, deg(g0)],
    ];
    let shot = GuidanceShot(&setup);
    let st1 = optimise(&shot, "guidance", &guidance_seeds, spec, solver, 0)?;
    statuses.push(st1.status);
    let (prof, gamma0) = GuidanceShot::unpack(&st1.x);
    let guidance = setup.fly_guidance(&prof, gamma0)?;
    sh.stages.push(st1.report);
    sh.guidance = GuidanceHistory {
        t: guidance.run.t.clone(),
        alpha_deg: guidance.alpha.iter().map(|a| a.to_degrees()).collect(),
        z_m: guidance.run.y.iter().map(|y| y[1]).collect(),
        gamma_deg: guidance.run.y.iter().map(|y| y[3].atan2(y[2]).to_degrees()).collect(),
    };
    let runway = problem.model.env.runway_elevation_m;
    let z_flare =
        guidance.run.t.iter().position(|&t| t >= prof.t1 - 1e-9).map_or(runway, |k| guidance.run.y[k][1]);
    for (k, v) in [
        ("alpha1_deg", prof.alpha1.to_degrees()),
        ("alpha2_deg", prof.alpha2.to_degrees()),
        ("T1_s", prof.t1),
        ("T2_s", prof.t2),
        ("gamma0_deg", gamma0.to_degrees()),
        ("h_flare_m", z_flare - runway),
    ] {
        res.parameters.insert(k.into(), v);
    }

    // Stage 2: control.
    let schedule = AltitudeSchedule::new(&guidance);
    let theta0 = setup.theta0(prof.alpha1);
    let shot = ControlShot { setup: &setup, schedule: schedule.clone(), theta0, z_flare };
    let control_seeds = vec![vec![10.0, 1.0, 1.0], vec![30.0, 5.0, 5.0], vec![3.0, 0.3, 0.3]];
    let st2 = optimise(&shot, "control", &control_seeds, spec, solver, 1)?;
    statuses.push(st2.status);
    let gains = Gains { kp: st2.x[0], ki: st2.x[1], kd: st2.x[2] };
    let descent = setup.fly_control(&schedule, gains, theta0, z_flare)?;
    sh.stages.push(st2.report);
    for (k, v) in [("Kp", gains.kp), ("Ki", gains.ki), ("Kd", gains.kd)] {
        res.parameters.insert(k.into(), v);
    }

    // Impact, then stage 3: landing.
    let td = descent.y.last().cloned().unwrap_or_default();
    let t_td = *descent.t.last().unwrap_or(&0.0);
    let td_air: [f64; AIR_NX] = std::array::from_fn(|i| td.get(i).copied().unwrap_or(0.0));
    let x_d = problem.model.after_impact(&td_air);
    let shot = LandingShot { setup: &setup, start: x_d };
    let n = setup.knots;
    let landing_seeds: Vec<Vec<f64>> = [0.0, -10.0, -20.0]
        .iter()
        .map(|&de| [vec![60.0], vec![td_air[air_ix::DB]; n], vec![deg(de); n]].concat())
        .chain(std::iter::once(
            [vec![60.0], vec![td_air[air_ix::DB]; n], vec![td_air[air_ix::DE]; n]].concat(),
        ))
        .collect();
    let st3 = optimise(&shot, "landing", &landing_seeds, spec, solver, 2)?;
    statuses.push(st3.status);
    let ctl = shot.unpack(&st3.x);
    let landing = setup.fly_landing(&x_d, &ctl)?;
    sh.stages.push(st3.report);
    res.parameters.insert("landing_T_s".into(), ctl.duration);
    stage_notes(sh, res);

    // The trajectory in the results schema.
    let split = descent.y.iter().position(|y| y[air_ix::Z] < z_flare).unwrap_or(descent.y.len()).max(1);
    let air_u =
        |k: usize, y: &[f64]| setup.actuator_rates(&descent.held[k], [y[air_ix::DB], y[air_ix::DE]]).to_vec();
    let glide = PhaseData::new(PhaseKind::Glide, &descent, 0..split, AIR_NX, 0.0, &air_u);
    let flare = PhaseData::new(PhaseKind::Flare, &descent, split - 1..descent.t.len(), AIR_NX, 0.0, &air_u);
    use crate::model::dynamics::derot_ix;
    let d_u = |k: usize, y: &[f64]| {
        setup.actuator_rates(&ctl.at(landing.derotation.t[k]), [y[derot_ix::DB], y[derot_ix::DE]]).to_vec()
    };
    let derot = PhaseData::new(
        PhaseKind::Derotation,
        &landing.derotation,
        0..landing.derotation.t.len(),
        DEROT_NX,
        t_td,
        &d_u,
    );
    let b_u = |_k: usize, _y: &[f64]| vec![0.0; 2];
    let brake = PhaseData::new(
        PhaseKind::Braking,
        &landing.braking,
        0..landing.braking.t.len(),
        BRAKE_NX,
        t_td,
        &b_u,
    );
    let samples: Vec<Samples> = [&glide, &flare, &derot, &brake]
        .iter()
        .map(|p| Samples { kind: p.kind, t: &p.t, x: &p.x, u: &p.u })
        .collect();
    let mut full = report::results(problem, Method::Shooting, &samples);
    full.parameters = std::mem::take(&mut res.parameters);
    full.notes = std::mem::take(&mut res.notes).into_iter().chain(full.notes).collect();
    let mut res = full;
    sh.alpha_command_deg =
        glide.x.iter().chain(&flare.x).map(|y| schedule.at(y[air_ix::Z]).to_degrees()).collect();

    // Verification by the collocation's rules.
    let mut ver = res.verification.take().unwrap_or_default();
    let air_rhs = setup.control_rhs(&schedule, z_flare);
    let derot_rhs = setup.derotation_rhs(&ctl);
    let brake_rhs = setup.braking_rhs();
    let phases: [(&PhaseData, &Marched, &stages::HeldRhs); 4] = [
        (&glide, &descent, &air_rhs),
        (&flare, &descent, &air_rhs),
        (&derot, &landing.derotation, &derot_rhs),
        (&brake, &landing.braking, &brake_rhs),
    ];
    check_phases(problem, &phases, &mut ver)?;
    res.status = statuses.into_iter().find(|s| !s.is_success()).unwrap_or(Status::SUCCEEDED);
    // Shooting integrates the flight itself: its constraints were judged
    // along that integration (the violation above), so no dense term.
    res.feasible = report::verified(
        &res.status,
        ver.max_constraint_violation,
        ver.max_local_error,
        0.0,
        ver.outside_data,
    );
    // The baseline has no minimum-violation form: a result that does not
    // verify decides nothing.
    res.verdict = Some(if res.feasible { Verdict::Feasible } else { Verdict::Undecided });
    if !res.feasible {
        res.notes.push(format!(
            "undecided: the shooting solution did not verify (status {}, worst violation {:.2e} at {} {}); \
             the baseline has no minimum-violation form to say more",
            res.status,
            ver.max_constraint_violation,
            ver.worst_resimulated.phase,
            ver.worst_resimulated.quantity
        ));
    }
    res.verification = Some(ver);
    res.objective = Some(sh.stages.iter().map(|s| s.cost).sum());
    res.solver = Some(SolverStats {
        status: res.status.clone(),
        objective: res.objective.unwrap_or(0.0),
        ..Default::default()
    });
    Ok(res)
}

/// One phase cut out of a stepped run: the model states (cost integral
/// dropped), times on the trajectory clock, deflection rates.
struct PhaseData {
    kind: PhaseKind,
    first: usize,
    t: Vec<f64>,
    x: Vec<Vec<f64>>,
    u: Vec<Vec<f64>>,
}

impl PhaseData {
    fn new(
        kind: PhaseKind,
        run: &Marched,
        range: std::ops::Range<usize>,
        nx: usize,
        offset: f64,
        rates: &dyn Fn(usize, &[f64]) -> Vec<f64>,
    ) -> Self {
        let first = range.start;
        let t = run.t[range.clone()].iter().map(|t| t + offset).collect();
        let x = run.y[range.clone()].iter().map(|y| y[..nx].to_vec()).collect();
        let u = range.map(|k| rates(k, &run.y[k])).collect();
        PhaseData { kind, first, t, x, u }
    }
}

struct PhaseVerdict {
    local: WorstEntry,
    drift: f64,
    violation: WorstEntry,
}

const TOL: Tolerances =
    Tolerances { rtol: 1e-10, atol: 1e-10, h0: 1e-3, h_max: f64::INFINITY, max_steps: 200_000 };

/// Local error, drift and violations of one phase.
fn check_phase(
    problem: &Problem,
    p: &PhaseData,
    run: &Marched,
    rhs: &stages::HeldRhs,
) -> Result<PhaseVerdict, SimError> {
    let nx = p.kind.nx();
    let mut scale = state_scales(p.kind);
    // The cost integral rides along but is not judged.
    scale.push(f64::INFINITY);
    let names: Vec<&str> = p.kind.states().iter().map(|(n, _)| *n).collect();
    let step = |k: usize, y0: &[f64]| -> Result<Vec<f64>, SimError> {
        let (ta, tb) = (run.t[k], run.t[k + 1]);
        let held = &run.held[k];
        let mut f = |t: f64, y: &[f64], dy: &mut [f64]| rhs(t, y, held, dy);
        let h = tb - ta;
        if h <= 0.0 {
            return Ok(y0.to_vec());
        }
        let tol = Tolerances { h0: h / 10.0, h_max: h, ..TOL };
        let tr = dopri45(&mut f, ta, y0, tb, &tol, &scale, &[])?;
        Ok(tr.last().to_vec())
    };
    let worst_of = |a: &[f64], b: &[f64]| -> (f64, usize) {
        (0..nx)
            .map(|i| ((a[i] - b[i]).abs() / scale[i], i))
            .fold((0.0, 0), |m, e| if e.0 > m.0 { e } else { m })
    };
    let n = p.t.len();
    let mut local = WorstEntry { phase: p.kind.name().into(), ..Default::default() };
    let mut drift = 0.0_f64;
    let mut open = run.y[p.first].clone();
    for i in 0..n.saturating_sub(1) {
        let k = p.first + i;
        let end = step(k, &run.y[k])?;
        let (e, j) = worst_of(&end, &run.y[k + 1]);
        if e > local.value {
            local = WorstEntry { phase: p.kind.name().into(), index: i, quantity: names[j].into(), value: e };
        }
        open = match step(k, &open) {
            Ok(v) => v,
            Err(_) => {
                drift = f64::INFINITY;
                break;
            }
        };
        drift = drift.max(worst_of(&open, &run.y[k + 1]).0);
    }
    // Every limit of the collocation problem, at every sample.
    let spec = crate::ocp::phase_spec(problem, p.kind, vec![1.0], None);
    let mut violation = WorstEntry { phase: p.kind.name().into(), ..Default::default() };
    let mut judge = |i: usize, what: &str, v: f64, (lo, hi): (f64, f64), s: f64| {
        let e = (lo - v).max(v - hi).max(0.0) / s;
        if e > violation.value {
            violation = WorstEntry { phase: p.kind.name().into(), index: i, quantity: what.into(), value: e };
        }
    };
    let gear = problem.gear_down(p.kind);
    for (i, (x, u)) in p.x.iter().zip(&p.u).enumerate() {
        for j in 0..nx {
            judge(i, &spec.state_names[j], x[j], spec.state_bounds[j], spec.state_scale[j]);
        }
        for j in 0..u.len() {
            judge(i, &spec.control_names[j], u[j], spec.control_bounds[j], spec.control_scale[j]);
        }
        let (_, d) = problem.model.rhs(p.kind, x, u, gear);
        for (j, name) in spec.path_names.iter().enumerate() {
            let v = match name.as_str() {
                "alpha" => d.alpha.v,
                "mach" => d.mach.v,
                "nz" => d.nz.v,
                "gear_height" => d.gear_height.v,
                _ => d.normal_load.v,
            };
            judge(i, name, v, spec.path_bounds[j], spec.path_scale[j]);
        }
    }
    if let (Some(x0), Some(x1)) = (p.x.first(), p.x.last()) {
        for j in 0..nx {
            judge(
                0,
                &format!("initial {}", spec.state_names[j]),
                x0[j],
                spec.initial_bounds[j],
                spec.state_scale[j],
            );
            judge(
                n - 1,
                &format!("final {}", spec.state_names[j]),
                x1[j],
                spec.final_bounds[j],
                spec.state_scale[j],
            );
        }
    }
    Ok(PhaseVerdict { local, drift, violation })
}
