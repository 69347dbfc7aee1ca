//! The landing problem as optimal control (`docs/model.md`): phases with
//! their bounds, path constraints and costs, the static parameters, the
//! linkages between phases, the events, the minimum-violation form and the
//! extra objective terms, built into one [`TrajectoryNlp`] by [`build`].
//!
//! The rooms (files of this folder): `spec` (each phase's description and
//! the meshes), `params` (the static parameters and where they are,
//! [`ParamIndex`]), `linkages`, `events`, [`elastic`] (the
//! minimum-violation form), `objective` (the extra terms), `interpolant`
//! (the controls' interpolant rows) and `points` (the point models the
//! transcription evaluates). The blocks' row order is a type, [`Section`].

pub mod elastic;
mod events;
mod interpolant;
mod linkages;
mod objective;
mod params;
pub(crate) mod points;
mod spec;

pub use params::ParamIndex;
pub use spec::{default_mesh, make_elastic, phase_spec, uniform_mesh, Mesh};

use crate::io::problem::Problem;
use crate::model::dynamics::{derot_ix, Model, PhaseKind};
use crate::model::jet::Jet;
use crate::model::vehicle::{Design, VehicleJets};
use crate::nlp::INF;
use crate::sim::guess::SimPhase;
use crate::transcription::phase::{Phase, PhaseNlp, PhaseTrajectory};
use crate::transcription::trajectory::{Block, Param, TrajectoryNlp, BLOCK_N};
use crate::transcription::{place, PhaseLayout, PhaseSpec, PointModel, TranscriptionError};
use elastic::{Limit, AIR_PATH_LIMITS};
use points::{AirPoint, BrakingPoint, DerotationPoint};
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
    /// Where each static parameter is among `nlp.params`.
    pub params: ParamIndex,
}

impl Transcribed {
    /// Each slack's value at the NLP point `x`, in the limit's unit.
    pub fn slack_values(&self, x: &[f64]) -> Vec<(Limit, f64)> {
        self.params
            .slacks
            .iter()
            .map(|&(l, k)| (l, x[self.nlp.param_index(k)] * self.nlp.params[k].scale / l.si_per_unit()))
            .collect()
    }
}

/// Where a block's rows go. Sections follow each other in this order, and
/// blocks of one section keep the order they were made in. The blocks of
/// the phases' ends come first, in an order that does not depend on the
/// mesh, because multipliers carried from one mesh to the next match them
/// by position; the per-interval blocks come last.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Section {
    /// The linkages between phases (`linkages`).
    Linkage,
    /// The events at the phases' ends (`events`).
    Event,
    /// The touchdown box of the minimum-violation form ([`elastic`]).
    TouchdownBox,
    /// The descent's extra objective terms (`objective`).
    DescentTerm,
    /// The landing's limits of the minimum-violation form ([`elastic`]).
    LandingBox,
    /// The slack terms of the minimum-violation objective ([`elastic`]).
    SlackTerm,
    /// The landing's extra objective terms (`objective`).
    LandingTerm,
    /// A requirement solve's design term (`objective`).
    DesignTerm,
    /// The controls' interpolant rows, one per interval (`interpolant`).
    Interpolant,
}

/// The blocks of an NLP by section, in row order once sorted.
#[derive(Default)]
struct Blocks(Vec<(Section, Block)>);

impl Blocks {
    fn add(&mut self, section: Section, blocks: impl IntoIterator<Item = Block>) {
        self.0.extend(blocks.into_iter().map(|b| (section, b)));
    }

    /// The blocks in row order (a stable sort by section).
    fn into_rows(mut self) -> Vec<Block> {
        self.0.sort_by_key(|(s, _)| *s);
        self.0.into_iter().map(|(_, b)| b).collect()
    }
}

/// What the block builders read: the problem, the phases as transcribed
/// and where the static parameters are.
struct Parts<'a> {
    problem: &'a Problem,
    model: &'a Arc<Model>,
    kinds: &'a [PhaseKind],
    phases: &'a [Box<dyn PhaseNlp>],
    params: &'a [Param],
    index: &'a ParamIndex,
    n_phase_vars: usize,
    design: Option<Arc<Design>>,
    start: Option<LandingStart>,
    elastic: bool,
}

impl Parts<'_> {
    /// Parameter `k`'s variable and scale.
    fn param_var(&self, k: usize) -> (usize, f64) {
        (self.n_phase_vars + k, self.params[k].scale)
    }

    /// The design variable, as the last input of a block that reads the
    /// vehicle (none outside a requirement solve).
    fn design_var(&self) -> Vec<(usize, f64)> {
        self.index.design.map(|k| self.param_var(k)).into_iter().collect()
    }

    /// The slack of `limit`'s variable, in the minimum-violation form.
    fn slack(&self, limit: Limit) -> Option<(usize, f64)> {
        self.index.slack(limit).map(|k| self.param_var(k))
    }

    /// State `i` of phase `ph` at point `p`: its variable and scale.
    fn sv(&self, ph: usize, p: usize, i: usize) -> (usize, f64) {
        let phase = &self.phases[ph];
        (phase.state_var(p, i), phase.spec().state_scale[i])
    }

    /// Phase `ph`'s last point.
    fn end(&self, ph: usize) -> usize {
        self.phases[ph].n_points() - 1
    }

    /// The index of the phase of `kind`.
    fn phase(&self, kind: PhaseKind) -> Option<usize> {
        self.kinds.iter().position(|&k| k == kind)
    }
}

/// A simulated phase as a guess (normalised time).
pub fn sim_to_guess(ph: &SimPhase) -> PhaseTrajectory {
    PhaseTrajectory::from_samples(&ph.t, ph.x.clone(), ph.u.clone())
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

/// Each phase's description and point model, in the form asked for.
fn phase_models(
    problem: &Problem,
    model: &Arc<Model>,
    kinds: &[PhaseKind],
    mesh: &Mesh,
    start: Option<LandingStart>,
    elastic: bool,
) -> (Vec<PhaseSpec>, Vec<PointOf>) {
    let f = &problem.file;
    let d = &f.descent;
    let design = problem.design.as_ref().map(|g| g.design.clone());
    let landing_weight = if kinds.contains(&PhaseKind::Glide) { f.landing.merged_weight } else { 1.0 };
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
                elastic,
                design.clone(),
            )),
            PhaseKind::Derotation => {
                spec.cost_weight = landing_weight;
                let q0 = f.landing.q0_degps.to_radians();
                PointOf::Derotation(DerotationPoint::new(model.clone(), q0, rate_w, elastic, design.clone()))
            }
            PhaseKind::Braking => {
                spec.cost_weight = landing_weight;
                PointOf::Braking(BrakingPoint::new(model.clone(), rate_w, elastic, design.clone()))
            }
        };
        if elastic {
            make_elastic(&mut spec, kind, problem);
        }
        // A requirement solve's fixed landing start: its pitch rate follows
        // the vehicle through the impact map (an event block).
        if design.is_some() && kind == PhaseKind::Derotation && matches!(start, Some(LandingStart::Fixed(_)))
        {
            spec.initial_bounds[derot_ix::Q] = (-INF, INF);
        }
        specs.push(spec);
        points.push(point);
    }
    (specs, points)
}

/// The parameters phase `i` of `kinds` reads: the glide's cost tracks
/// `gamma0`, the airborne minimum-violation path outputs see their six
/// slacks, and the design variable is every phase's last.
fn phase_params(kinds: &[PhaseKind], i: usize, index: &ParamIndex) -> Vec<usize> {
    let mut ks: Vec<usize> = Vec::new();
    if kinds[i] == PhaseKind::Glide {
        ks.extend(index.gamma0);
    }
    if kinds[i].airborne() {
        ks.extend(AIR_PATH_LIMITS.iter().filter_map(|&l| index.slack(l)));
    } else {
        ks.extend(index.slack(Limit::NormalLoad));
    }
    ks.extend(index.design);
    ks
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
    let elastic = formulation == Formulation::Elastic;
    if mesh.len() != kinds.len() || guesses.len() != kinds.len() {
        return Err(OcpError::Mismatch(format!(
            "{} phases, {} meshes and {} guesses",
            kinds.len(),
            mesh.len(),
            guesses.len()
        )));
    }
    let model: Arc<Model> = Arc::new(problem.model.clone());
    let (specs, points) = phase_models(problem, &model, kinds, mesh, start, elastic);
    let mut layouts: Vec<PhaseLayout> = points.iter().zip(&specs).map(|(m, s)| m.layout(s)).collect();
    let (n_phase_vars, _) = place(&mut layouts);
    let (params, index) = params::parameters(problem, kinds, statics, formulation);
    let mut phases: Vec<Box<dyn PhaseNlp>> = Vec::with_capacity(kinds.len());
    for (i, ((point, spec), layout)) in points.into_iter().zip(specs).zip(layouts).enumerate() {
        let ks = phase_params(kinds, i, &index);
        let pv: Vec<(usize, f64)> = ks.iter().map(|&k| (n_phase_vars + k, params[k].scale)).collect();
        let pvals: Vec<f64> = ks.iter().map(|&k| params[k].value).collect();
        phases.push(point.phase(spec, layout, pv, &probe(&guesses[i], &pvals))?);
    }
    let parts = Parts {
        problem,
        model: &model,
        kinds,
        phases: &phases,
        params: &params,
        index: &index,
        n_phase_vars,
        design: problem.design.as_ref().map(|g| g.design.clone()),
        start,
        elastic,
    };
    let mut blocks = Blocks::default();
    blocks.add(Section::Linkage, linkages::linkages(&parts)?);
    blocks.add(Section::Event, events::events(&parts));
    blocks.add(Section::TouchdownBox, elastic::touchdown_boxes(&parts));
    blocks.add(Section::DescentTerm, objective::descent_terms(&parts));
    blocks.add(Section::LandingBox, elastic::landing_boxes(&parts));
    blocks.add(Section::SlackTerm, elastic::slack_terms(&parts));
    blocks.add(Section::LandingTerm, objective::landing_terms(&parts));
    blocks.add(Section::DesignTerm, objective::design_term(&parts));
    let mut loosened = Vec::new();
    for (i, ph) in phases.iter().enumerate() {
        let (rows, loose) = interpolant::interpolant_bounds(i, &**ph);
        blocks.add(Section::Interpolant, rows);
        loosened.extend(loose);
    }
    let objective_scale =
        if kinds.contains(&PhaseKind::Glide) { 1.0 } else { problem.file.landing.objective_scale };
    let mut nlp = TrajectoryNlp::new(phases, params, blocks.into_rows(), objective_scale)?;
    nlp.loosened = loosened;
    let mut x0 = nlp.x0.clone();
    for (ph, g) in nlp.phases.iter().zip(guesses) {
        ph.set_guess(&mut x0, g);
    }
    nlp.x0 = x0;
    let gear_down = kinds.iter().map(|&k| problem.gear_down(k)).collect();
    let mut t = Transcribed { nlp, kinds: kinds.to_vec(), gear_down, formulation, params: index };
    if elastic {
        elastic::start_slacks(&mut t, problem);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::dynamics::{air_ix, brake_ix};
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
