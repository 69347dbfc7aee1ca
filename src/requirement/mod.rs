//! Requirement mode: the smallest or largest wing area, XLD or mass with
//! which a vehicle still lands, solved directly. The parameter is a
//! variable of the NLP ([`crate::model::vehicle::Design`]) and the
//! objective's dominant term; the problem's own cost stays in it so that the
//! trajectory at the boundary is well defined (`docs/model.md`,
//! "Requirement mode").
//!
//! One point: an ordinary solve at the problem's own value, or else at the
//! favourable end of the range (the largest wing, the smallest mass; both
//! ends for XLD, which acts both ways), decides whether any value lands;
//! when one does, the requirement NLP starts from that verified landing and
//! is refined and verified like any solve. Along a grid each
//! point starts from its predecessor's answer (continuation) and falls back
//! to the favourable end when that start does not verify.

use crate::io::problem::{Mode, Problem};
use crate::io::requirement::{Binding, RequirementFile, RequirementPoint, REQUIREMENT_SCHEMA};
use crate::io::results::MeshPass;
use crate::io::results::{Results, Verdict};
use crate::ipopt::Quiet;
use crate::model::dynamics::PhaseKind;
use crate::model::vehicle::DesignParam;
use crate::nlp::Nlp;
use crate::ocp::{uniform_mesh, LandingStart, Statics};
use crate::solve::{
    self, solve_problem, warm_guesses, warm_mesh, CollocationError, Request, Solve, SolveOptions, Solved,
};
use std::collections::BTreeMap;
use std::time::Instant;

pub mod robust;

pub use robust::{robust_point, TrialContext};

/// Weight of the parameter term `p / p_ref` in the objective. The problem's
/// own cost is O(1) on the baseline; with this weight a 1 % change of the
/// parameter outweighs it, and the boundary value does not depend on the
/// cost weights (tested: `tests/requirement.rs`).
pub const WEIGHT: f64 = 100.0;

/// Why a requirement could not be computed at all (a point that merely
/// finds no answer is a point with verdict `undecided`, not an error).
#[derive(Debug, thiserror::Error)]
pub enum RequirementError {
    /// The problem cannot take a design variable.
    #[error("{0}")]
    Unsupported(String),
    /// A point's vehicle is invalid.
    #[error(transparent)]
    Input(#[from] crate::io::problem::InputError),
    /// The input file could not be read.
    #[error(transparent)]
    File(#[from] crate::io::FileError),
    /// A solve failed outright.
    #[error(transparent)]
    Collocation(#[from] CollocationError),
    /// A robust trial's plan could not be posed or solved.
    #[error(transparent)]
    Plan(#[from] crate::dispersion::plan::PlanSolveError),
}

/// What to solve for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Goal {
    /// The free parameter.
    pub param: DesignParam,
    /// Maximise it (the mass, XLD's upper edge) instead of minimising it.
    pub maximize: bool,
    /// The range searched, in the parameter's unit.
    pub range: [f64; 2],
    /// Weight of the parameter term.
    pub weight: f64,
}

impl Goal {
    /// The end of the range where landing is easiest.
    pub fn favourable_end(&self) -> f64 {
        if self.maximize {
            self.range[0]
        } else {
            self.range[1]
        }
    }

    /// The end of the range the optimum moves towards.
    pub fn far_end(&self) -> f64 {
        if self.maximize {
            self.range[1]
        } else {
            self.range[0]
        }
    }

    /// The ends of the range an ordinary solve is tried at when the
    /// problem's own value does not land, and which must all be
    /// `infeasible` before the point is. For the wing area and the mass
    /// one end is enough: landing gets easier with a larger wing and a
    /// lighter vehicle. The lift factor acts both ways (`docs/model.md`,
    /// "Requirement mode": the landing XLD form a band at a fixed wing),
    /// so both of its ends are tried.
    pub fn ends(&self) -> Vec<f64> {
        match self.param {
            DesignParam::Xld => vec![self.favourable_end(), self.far_end()],
            DesignParam::WingArea | DesignParam::Mass => vec![self.favourable_end()],
        }
    }
}

/// The phases of a requirement solve and the landing start.
fn phases_of(problem: &Problem) -> Result<(Vec<PhaseKind>, Option<LandingStart>), RequirementError> {
    match problem.file.mode {
        Mode::Merged => Ok((PhaseKind::ALL.to_vec(), Some(LandingStart::Linked))),
        Mode::Landing => {
            let td = problem.file.landing.touchdown.airborne_state();
            Ok((PhaseKind::LANDING.to_vec(), Some(LandingStart::Fixed(problem.model.after_impact(&td)))))
        }
        m => Err(RequirementError::Unsupported(format!(
            "a requirement is solved in mode merged (descent and landing in one NLP) or landing, not {}: \
             in mode {} the phases are separate NLPs and a vehicle parameter cannot be shared between them",
            m.as_str(),
            m.as_str()
        ))),
    }
}

/// The constraint families active at a solution, strongest first: rows and
/// bounds within 1e-6 (scaled) of their bound, with their multipliers. A
/// phase's first and last points are named apart (`derotation.end.q_degps`
/// is the nose-contact limit, `flare.end.gear_height` the clearance row at
/// touchdown, where the touchdown event also holds the gear height at
/// zero), the points between as one family.
pub fn binding(s: &Solved) -> Vec<Binding> {
    let nlp = &s.transcribed.nlp;
    let b = nlp.bounds();
    let r = &s.report;
    let near = |v: f64, lo: f64, hi: f64| {
        (v - lo).abs() <= 1e-6 * (1.0 + lo.abs()) || (v - hi).abs() <= 1e-6 * (1.0 + hi.abs())
    };
    let mut families: BTreeMap<String, (f64, usize)> = BTreeMap::new();
    let mut add = |name: String, m: f64| {
        let e = families.entry(name).or_insert((0.0, 0));
        e.0 += m.abs();
        e.1 += 1;
    };
    for (i, &l) in r.lambda.iter().enumerate() {
        // Equality rows are dynamics and linkages, not limits.
        if b.g_lower[i] < b.g_upper[i] && l.abs() > 1e-9 && near(r.g[i], b.g_lower[i], b.g_upper[i]) {
            // A phase's path rows are named by point like its variables.
            let phase = nlp.phases.iter().find(|ph| {
                let (r0, n) = ph.rows();
                (r0..r0 + n).contains(&i)
            });
            if let Some(name) = nlp.constraint_name(i) {
                add(
                    match phase {
                        Some(ph) => point_family(&name, Some(ph.n_points() - 1)),
                        None => family(&name),
                    },
                    l,
                );
            }
        }
    }
    for j in 0..r.x.len() {
        let z = r.z_lower.get(j).copied().unwrap_or(0.0) - r.z_upper.get(j).copied().unwrap_or(0.0);
        if b.x_lower[j] < b.x_upper[j] && z.abs() > 1e-9 && near(r.x[j], b.x_lower[j], b.x_upper[j]) {
            if let Some(name) = nlp.variable_name(j) {
                let last = nlp
                    .phases
                    .iter()
                    .find(|ph| {
                        let (v0, n) = ph.vars();
                        (v0..v0 + n).contains(&j)
                    })
                    .map(|ph| ph.n_points() - 1);
                add(point_family(&name, last), z);
            }
        }
    }
    let mut out: Vec<Binding> = families
        .into_iter()
        .map(|(name, (multiplier, active))| Binding { name, multiplier, active })
        .collect();
    out.sort_by(|a, b| b.multiplier.total_cmp(&a.multiplier));
    out.truncate(8);
    out
}

/// A row name without its point or row index (`flare[12].nz` ->
/// `flare.nz`).
fn family(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    let mut depth = 0;
    for c in name.chars() {
        match c {
            '[' => depth += 1,
            ']' => depth -= 1,
            _ if depth == 0 => out.push(c),
            _ => {}
        }
    }
    out
}

/// A phase variable's family: `phase.start.state` at point 0,
/// `phase.end.state` at the phase's `last` point, `phase.state` between.
fn point_family(name: &str, last: Option<usize>) -> String {
    let index = name
        .split_once('[')
        .and_then(|(_, rest)| rest.split_once(']'))
        .and_then(|(k, _)| k.parse::<usize>().ok());
    let base = family(name);
    let at = match (index, last) {
        (Some(0), _) => "start.",
        (Some(k), Some(l)) if k == l => "end.",
        _ => return base,
    };
    match base.split_once('.') {
        Some((phase, rest)) => format!("{phase}.{at}{rest}"),
        None => base,
    }
}

/// The requirement NLP of `problem` (the design variable free) from a
/// verified results file and a start value of the parameter, refined and
/// verified; returns the problem with its design, the solution and the
/// mesh passes.
fn solve_design(
    problem: &Problem,
    goal: &Goal,
    start: &Results,
    p0: f64,
) -> Result<(Problem, Solved, Vec<MeshPass>), RequirementError> {
    let pd = problem.with_design(goal.param, goal.range, goal.maximize, goal.weight)?;
    let (kinds, landing) = phases_of(&pd)?;
    let scheme = pd.file.transcription.method;
    let mesh = warm_mesh(start, &kinds, scheme)
        .unwrap_or_else(|| uniform_mesh(&pd.file.transcription.refine.start_intervals, &kinds));
    let guesses = warm_guesses(start, &kinds)?;
    let statics = Statics { descent: solve::descent_params(start), design: Some(p0) };
    let mut quiet = Quiet;
    let mut solve = Solve::new(&pd, &mut quiet);
    let solved = solve.refined(Request::new(&kinds, mesh, landing, guesses).params(statics))?;
    let history = solve.into_history();
    Ok((pd, solved, history))
}

/// The value of `param` that gives `here` (a vehicle with `param` at `v`)
/// the lift loading `m / (S XLD)` of the neighbour `there`: the
/// neighbour's trajectory is then nearly this vehicle's (a 10 t vehicle's
/// 25 m^2 wing is a poor start for 32.5 t; 81 m^2 is a good one).
fn same_loading(
    param: DesignParam,
    here: &crate::model::vehicle::Vehicle,
    there: &crate::model::vehicle::Vehicle,
    v: f64,
) -> f64 {
    let loading = |x: &crate::model::vehicle::Vehicle| x.mass_kg / (x.wing_area_m2 * x.xld);
    let ratio = loading(here) / loading(there);
    match param {
        // Loading falls as the wing or the lift factor grows ...
        DesignParam::WingArea | DesignParam::Xld => v * ratio,
        // ... and rises with the mass.
        DesignParam::Mass => v / ratio,
    }
}

/// Where a requirement solve starts.
enum Start {
    /// A neighbour's verified requirement (its results, and the start value
    /// at its lift loading).
    Neighbour(Box<Results>, f64),
    /// The ordinary solve at this value.
    At(f64),
}

/// Solves one point: `problem` is the ordinary problem at the point's fixed
/// parameters; `warm` a neighbour's answer to start from.
pub fn solve_point(
    problem: &Problem,
    goal: &Goal,
    warm: Option<&RequirementPoint>,
) -> Result<RequirementPoint, RequirementError> {
    let t0 = Instant::now();
    phases_of(problem)?;
    let mut point = RequirementPoint::default();
    let mut iterations = 0i64;
    let count = |h: &[crate::io::results::MeshPass]| h.iter().map(|p| p.iterations).sum::<i64>();
    // Starts in order: the neighbour's verified answer, the problem's own
    // value, the favourable end; each but the first from an ordinary solve
    // there, which must verify.
    let own = goal.param.of(&problem.model.vehicle).clamp(goal.range[0], goal.range[1]);
    let fav = goal.favourable_end();
    let mut starts: Vec<Start> = Vec::new();
    // The neighbour's lift loading carries over along the mass for the wing
    // area (S_min is nearly proportional to m) but not for XLD, whose
    // requirement falls with the mass: at 100 m^2 it put 32.5 t and 55 t at
    // XLD 3, where the NLP ended infeasible_problem_detected before the
    // start at XLD 1 led to 1.98 and 1.09 (208 s and 821 s for the two
    // points). XLD starts from the point's own landings instead.
    let continued = goal.param != DesignParam::Xld;
    if let Some((r, v)) = warm
        .filter(|w| continued && w.verdict == Verdict::Feasible)
        .and_then(|w| Some((w.results.as_deref()?, w.value?)))
    {
        let here = problem.at_design(goal.param, v)?.model.vehicle;
        let p0 = r.vehicle.map_or(v, |there| same_loading(goal.param, &here, &there, v));
        starts.push(Start::Neighbour(Box::new(r.clone()), p0.clamp(goal.range[0], goal.range[1])));
    }
    starts.push(Start::At(own));
    let ends = goal.ends();
    starts.extend(ends.iter().filter(|&&e| e != own).map(|&e| Start::At(e)));
    let mut landed: Option<Results> = None;
    let mut at_fav: Option<Results> = None;
    // Whether every end tried was decided infeasible.
    let mut ends_infeasible = true;
    for s in starts {
        let (how, start, p0) = match s {
            Start::Neighbour(r, v) => {
                (format!("started from the neighbour's requirement, scaled to its lift loading ({v})"), *r, v)
            }
            Start::At(v) => {
                let r = solve_problem(&problem.at_design(goal.param, v)?, SolveOptions::default())?;
                iterations += count(&r.mesh_history);
                let verdict = r.verdict.unwrap_or_default();
                if v == fav {
                    at_fav = Some(r.clone());
                }
                if ends.contains(&v) && verdict != Verdict::Infeasible {
                    ends_infeasible = false;
                }
                if verdict != Verdict::Feasible {
                    point.notes.push(format!("{} = {v}: {}", goal.param.field(), verdict.as_str()));
                    continue;
                }
                landed.get_or_insert_with(|| r.clone());
                (format!("started from the verified landing at {} = {v}", goal.param.field()), r, v)
            }
        };
        let (pd, solved, history) = solve_design(problem, goal, &start, p0)?;
        iterations += count(&history);
        let Some(v) = solved.params().design.filter(|_| solved.verified) else {
            point.notes.push(format!(
                "{how}: the requirement NLP did not verify in {} mesh passes ({})",
                history.len(),
                solve::why(&solved)
            ));
            continue;
        };
        let mut at = problem.at_design(goal.param, v)?;
        at.design = pd.design.clone();
        let mut res = solve::results(&at, std::slice::from_ref(&solved));
        solve::attach_history(&mut res, history);
        // The objective in the problem's own terms: without the parameter's.
        let sign = if goal.maximize { -1.0 } else { 1.0 };
        let reference = pd.design.as_ref().map_or(1.0, |g| g.reference());
        res.objective = res.objective.map(|j| j - sign * goal.weight * v / reference);
        // The limits judged again with the vehicle resolved at the answer
        // from the problem file's own fields.
        res.verdict = Some(if res.feasible { Verdict::Feasible } else { Verdict::Undecided });
        point.verdict = res.verdict.unwrap_or_default();
        point.value = Some(v);
        point.at_range_end = (v - goal.far_end()).abs() <= 1e-6 * goal.far_end().abs().max(1.0);
        point.binding = binding(&solved);
        point.notes.push(how);
        if point.at_range_end {
            point.notes.push(format!(
                "the answer is the end of the range, {}: the requirement is there or beyond it",
                goal.far_end()
            ));
        }
        point.results = Some(Box::new(res));
        point.iterations = iterations;
        point.wall_time_s = t0.elapsed().as_secs_f64();
        return Ok(point);
    }
    // No start led to a verified requirement.
    match at_fav.filter(|r| landed.is_none() && ends_infeasible && r.verdict == Some(Verdict::Infeasible)) {
        Some(r) => {
            point.verdict = Verdict::Infeasible;
            let tried = ends.iter().map(|e| format!("{} = {e}", goal.param.field())).collect::<Vec<_>>();
            point.notes.push(format!(
                "no value in [{}, {}] was found to land: at {} no feasible landing was found, and the nearest \
                 found at the favourable end violates the limits in results.violations",
                goal.range[0],
                goal.range[1],
                tried.join(" and ")
            ));
            point.results = Some(Box::new(r));
        }
        None => {
            point.verdict = Verdict::Undecided;
            point.results = landed.map(Box::new);
        }
    }
    point.iterations = iterations;
    point.wall_time_s = t0.elapsed().as_secs_f64();
    Ok(point)
}

/// One point of a grid: its fixed parameters and the problem there.
pub struct GridPoint {
    /// Field -> value of the fixed parameters.
    pub at: BTreeMap<String, f64>,
    /// The ordinary problem at them.
    pub problem: Problem,
    /// Its curve: the points that differ only along the grid's first axis
    /// share one, and continuation runs within a curve only (so a curve
    /// gives the same answers whichever shard solves it).
    pub curve: usize,
}

/// How a run goes beyond the nominal requirement.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// The robust search's settings (`--probability`).
    pub robust: Option<RequirementRobust>,
    /// Points of an earlier run of this file: each is kept when its
    /// fingerprint is this run's for that point.
    pub resume: Vec<RequirementPoint>,
    /// Solve only the curves `k` of every `n` (`(k, n)`, `k` from 0).
    pub shard: Option<(usize, usize)>,
}

/// The robust search's settings and its threads.
#[derive(Debug, Clone, Copy)]
pub struct RequirementRobust {
    /// As written to the file.
    pub settings: crate::io::requirement::RobustSettings,
    /// Threads for the flights (they do not change a record).
    pub jobs: usize,
}

/// What a point's answer depends on: its problem (the aero database by
/// content), the goal, the robust settings and this program's version.
pub fn fingerprint(
    problem: &Problem,
    goal: &Goal,
    robust: Option<&crate::io::requirement::RobustSettings>,
) -> String {
    let mut file = serde_json::to_value(&problem.file).unwrap_or_default();
    if let Some(aero) = problem.input_files().get(1) {
        let bytes = std::fs::read(aero).unwrap_or_default();
        file["aero"] = serde_json::Value::from(format!("digest:{}", crate::io::digest(&bytes)));
    }
    let text = format!(
        "{}|{:?}|{}|{:?}|{}|{}|touchdown {}",
        crate::io::canonical_json(&file),
        goal.param,
        goal.maximize,
        goal.range,
        goal.weight,
        robust.map(|r| serde_json::to_string(r).unwrap_or_default()).unwrap_or_default(),
        env!("CARGO_PKG_VERSION")
    );
    crate::io::digest(text.as_bytes())
}

/// Solves every point in order (of the shard's curves), each starting
/// from the previous answer on its curve; with `robust`, searches its
/// robust requirement from the nominal one. `progress` sees the file after
/// each point, so that a long run can be written as it goes; `on_trial`
/// each robust trial as it ends.
pub fn run(
    name: &str,
    points: &[GridPoint],
    goal: &Goal,
    opts: &RunOptions,
    progress: &mut dyn FnMut(&RequirementFile) -> Result<(), RequirementError>,
    on_trial: &mut dyn FnMut(&GridPoint, &crate::io::requirement::Trial),
) -> Result<RequirementFile, RequirementError> {
    let t0 = Instant::now();
    let mut out = RequirementFile {
        schema: REQUIREMENT_SCHEMA.into(),
        name: name.into(),
        param: Some(goal.param),
        maximize: goal.maximize,
        range: goal.range,
        weight: goal.weight,
        robust: opts.robust.map(|r| r.settings),
        shard: opts.shard.map(|(k, n)| format!("{}/{n}", k + 1)),
        ..Default::default()
    };
    let mine = |gp: &GridPoint| opts.shard.is_none_or(|(k, n)| gp.curve % n == k);
    let mut last: Option<(usize, RequirementPoint)> = None;
    for gp in points.iter().filter(|gp| mine(gp)) {
        let fp = fingerprint(&gp.problem, goal, opts.robust.as_ref().map(|r| &r.settings));
        let kept =
            opts.resume.iter().find(|p| p.at == gp.at && p.fingerprint.as_deref() == Some(fp.as_str()));
        let p = match kept {
            Some(p) => p.clone(),
            None => {
                let warm = last.as_ref().filter(|(c, _)| *c == gp.curve).map(|(_, p)| p);
                let mut p = solve_point(&gp.problem, goal, warm)?;
                p.at = gp.at.clone();
                p.fingerprint = Some(fp);
                if let Some(r) = &opts.robust {
                    p.robust = Some(robust_of(gp, goal, r, &p, on_trial)?);
                }
                p
            }
        };
        last = Some((gp.curve, p.clone()));
        out.points.push(p);
        out.wall_time_s = t0.elapsed().as_secs_f64();
        progress(&out)?;
    }
    out.wall_time_s = t0.elapsed().as_secs_f64();
    Ok(out)
}

/// A point's robust requirement, from its nominal answer `p`.
fn robust_of(
    gp: &GridPoint,
    goal: &Goal,
    r: &RequirementRobust,
    p: &RequirementPoint,
    on_trial: &mut dyn FnMut(&GridPoint, &crate::io::requirement::Trial),
) -> Result<crate::io::requirement::RobustPoint, RequirementError> {
    use crate::io::requirement::{RobustPoint, RobustVerdict};
    let s = &r.settings;
    let Some(nominal) = p.value.filter(|_| p.verdict == Verdict::Feasible) else {
        return Ok(RobustPoint {
            verdict: RobustVerdict::NoNominal,
            notes: vec![format!("the nominal requirement is {}: no plan to fly", p.verdict.as_str())],
            ..Default::default()
        });
    };
    let allowed = robust::max_failures(s.samples, s.probability, s.confidence).ok_or_else(|| {
        RequirementError::Unsupported(format!(
            "--samples {}: too few to show P >= {} at {} confidence even if all land (at least {})",
            s.samples,
            s.probability,
            s.confidence,
            robust::samples_needed(s.probability, s.confidence)
        ))
    })?;
    let cx = TrialContext {
        problem: &gp.problem,
        goal,
        settings: s,
        set: gp.problem.file.dispersions.unwrap_or_default().resolve(),
        jobs: r.jobs,
        allowed,
    };
    robust_point(&cx, nominal, &mut |t| on_trial(gp, t))
}

/// The points of a requirement run, as [`load_points`] reads them.
pub struct Points {
    /// The run's name.
    pub name: String,
    /// The points, the first axis varying fastest.
    pub points: Vec<GridPoint>,
    /// The sweep's own values of the free parameter, if its grid has them.
    pub own_values: Option<Vec<f64>>,
}

/// The points of a requirement run: the input file (a problem, or a sweep
/// whose grid's other vehicle axes give the points) with `at` (field ->
/// values) added or overriding axes.
pub fn load_points(
    path: &std::path::Path,
    param: DesignParam,
    at: &[(String, Vec<f64>)],
) -> Result<Points, RequirementError> {
    use crate::io::problem::{InputError, ProblemFile};
    use crate::io::sweep::{Sweep, SWEEP_SCHEMA};
    let text = crate::io::read_text(path)?;
    let value: serde_json::Value = crate::io::parse_json(&text, path)?;
    let err = |at: String, reason: String| InputError { file: path.display().to_string(), at, reason };
    let (name, problem, mut axes, mut param_values) =
        if crate::io::schema_of(&value).as_deref() == Some(SWEEP_SCHEMA) {
            let sw = Sweep::load(path)?;
            let mut axes: Vec<(String, Vec<f64>)> = Vec::new();
            let mut own = None;
            for (axis, values) in sw.axes.iter().zip(&sw.values) {
                let field = axis.strip_prefix("vehicle.").unwrap_or(axis);
                match DesignParam::from_field(field) {
                    Some(p) if p == param => own = Some(values.clone()),
                    Some(_) => axes.push((field.to_string(), values.clone())),
                    None => {
                        return Err(err(
                            format!("$.grid.{axis}"),
                            "a requirement's grid takes the vehicle axes mass_kg, wing_area_m2 and xld only"
                                .into(),
                        )
                        .into())
                    }
                }
            }
            let name = if sw.file.name.is_empty() {
                crate::io::file_stem(path, "requirement")
            } else {
                sw.file.name.clone()
            };
            // The sweep's base with its `set` and `mode` applied.
            let text = serde_json::to_string(&sw.base).map_err(|e| err("$.base".into(), e.to_string()))?;
            let file = ProblemFile::parse(&text, &sw.base_path.display().to_string())?;
            (name, Problem::from_file(file, &sw.base_path)?, axes, own)
        } else {
            let p = Problem::load(path)?;
            (p.file.name.clone(), p, Vec::new(), None)
        };
    for (field, values) in at {
        if DesignParam::from_field(field).is_none() || DesignParam::from_field(field) == Some(param) {
            return Err(err(
                format!("--at {field}"),
                format!(
                    "a fixed axis is one of mass_kg, wing_area_m2 and xld other than the free {}",
                    param.field()
                ),
            )
            .into());
        }
        axes.retain(|(f, _)| f != field);
        axes.push((field.clone(), values.clone()));
    }
    if param_values.as_ref().is_some_and(Vec::is_empty) {
        param_values = None;
    }
    // The Cartesian product of the axes, the first axis varying fastest:
    // continuation runs along it (as in a sweep), mass first on the thesis
    // grid, so each curve S_min(m) is solved from one end to the other.
    let n = axes.iter().fold(1usize, |n, (_, v)| n.saturating_mul(v.len()));
    if n > crate::io::sweep::DEFAULT_MAX_CASES {
        return Err(err(
            "--at".into(),
            format!("{n} points, more than {}", crate::io::sweep::DEFAULT_MAX_CASES),
        )
        .into());
    }
    let mut points = vec![GridPoint { at: BTreeMap::new(), problem, curve: 0 }];
    for (field, values) in axes.iter().rev() {
        let p = DesignParam::from_field(field).unwrap_or(param);
        let mut next = Vec::with_capacity(points.len().saturating_mul(values.len()));
        for gp in &points {
            for &v in values {
                let mut at = gp.at.clone();
                at.insert(field.clone(), v);
                next.push(GridPoint { at, problem: gp.problem.at_design(p, v)?, curve: 0 });
            }
        }
        points = next;
    }
    // The first axis varies fastest: a curve is a run of its length.
    let along = axes.first().map_or(1, |(_, v)| v.len().max(1));
    for (i, gp) in points.iter_mut().enumerate() {
        gp.curve = i / along;
    }
    Ok(Points { name, points, own_values: param_values })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_family_drops_the_indices() {
        assert_eq!(family("flare[12].nz"), "flare.nz");
        assert_eq!(family("touchdown.alpha[0]"), "touchdown.alpha");
        assert_eq!(family("design.wing_area_m2"), "design.wing_area_m2");
        assert_eq!(point_family("derotation[40].q_degps", Some(40)), "derotation.end.q_degps");
        assert_eq!(point_family("glide[0].theta_deg", Some(40)), "glide.start.theta_deg");
        assert_eq!(point_family("glide[7].theta_deg", Some(40)), "glide.theta_deg");
    }

    #[test]
    fn only_the_lift_factor_is_tried_at_both_ends() {
        let goal = |param, maximize| Goal { param, maximize, range: [1.0, 2.0], weight: WEIGHT };
        assert_eq!(goal(DesignParam::WingArea, false).ends(), [2.0]);
        assert_eq!(goal(DesignParam::Mass, true).ends(), [1.0]);
        assert_eq!(goal(DesignParam::Xld, false).ends(), [2.0, 1.0]);
        assert_eq!(goal(DesignParam::Xld, true).ends(), [1.0, 2.0]);
    }
}
