//! The landing problem's point models: what each phase contributes at one
//! collocation point (dynamics, path outputs, cost integrand), built on the
//! physics of [`crate::model::dynamics`].
//!
//! In every phase the controls are the deflection rates and enter the
//! dynamics linearly (`db' = ddb`, `de' = dde`) and the cost as
//! `w (ddb^2 + dde^2)`; they are declared as linear and quadratic terms, so
//! the jets are seeded on the states (and parameters) only.
//!
//! A requirement solve's design variable (mass, wing area or XLD) is each
//! phase's last parameter: the point models seed it and evaluate the
//! vehicle's quantities from it ([`Design::at`]).

/// The design variable a point model sees: the vehicle's laws and the
/// variable's index in `z`.
#[derive(Debug, Clone)]
pub struct DesignVar {
    /// The free parameter and the laws it acts through.
    pub design: Arc<Design>,
    /// Its index in the point's `z`.
    pub z: usize,
}

/// The vehicle's quantities at a point: constants, or jets of the design
/// variable.
fn vehicle_at<const N: usize>(model: &Model, design: &Option<DesignVar>, z: &[Jet<N>]) -> VehicleJets<N> {
    match design {
        Some(d) => d.design.at(z[d.z]),
        None => model.vehicle.jets(),
    }
}

/// The seeded inputs `base`, with the design variable's index last.
fn with_design(base: &[usize], design: &Option<DesignVar>) -> Vec<usize> {
    base.iter().copied().chain(design.as_ref().map(|d| d.z)).collect()
}

use crate::model::dynamics::{air_ix, brake_ix, derot_ix, Model, PhaseKind, AIR_NX, BRAKE_NX, DEROT_NX, NU};
use crate::model::jet::Jet;
use crate::model::vehicle::{Design, VehicleJets};
use crate::transcription::PointModel;
use std::sync::Arc;

/// Airborne path outputs: alpha (rad), Mach, nz, main-gear height (m).
pub const AIR_PATH: [&str; 4] = ["alpha", "mach", "nz", "gear_height"];

/// Airborne path outputs of the elastic problem, each a limit's quantity
/// with its slack: `alpha - s`, `alpha + s`, `Mach - s`, `nz - s`,
/// `gear height + s`, `q - s`, `q + s` (slacks in the order of
/// [`super::elastic::AIR_PATH_LIMITS`]; `q`'s two sides share one), then
/// alpha and Mach without slack, held inside the aerodynamic data: beyond
/// the tables no solution verifies, and the extrapolated model there drew
/// minimum-violation solves into runaways on the thesis grid.
pub const ELASTIC_AIR_PATH: [&str; 9] = [
    "alpha_max",
    "alpha_min",
    "mach_max",
    "nz_max",
    "gear_clearance",
    "q_max",
    "q_min",
    "alpha_data",
    "mach_data",
];

/// Glide or flare at one point. `z = [x, z, vx, vz, theta, q, db, de, ddb,
/// dde, gamma0, slacks]` (gamma0 only in the glide, the six path slacks
/// only in the elastic problem): the states at their [`air_ix`] indices,
/// then the controls, then the parameters.
pub struct AirPoint {
    /// The physics.
    pub model: Arc<Model>,
    /// True in the flare.
    pub flare: bool,
    /// Gear down (drag).
    pub gear_down: bool,
    /// Rate-regularisation weight.
    pub rate_weight: f64,
    /// Flare-law weight, time constant (s), touchdown sink rate (m/s).
    pub flare_law: (f64, f64, f64),
    linear: [(usize, usize, f64); 2],
    quadratic: [(usize, f64); 2],
    /// The elastic path outputs' slack terms (empty in the original problem).
    slack_terms: Vec<(usize, usize, f64)>,
    design: Option<DesignVar>,
    inputs: Vec<usize>,
}

impl AirPoint {
    /// A glide (`flare = false`) or flare point model; `elastic` gives it
    /// the elastic path outputs and their six slack parameters; `design`
    /// adds the design variable as the last parameter.
    pub fn new(
        model: Arc<Model>,
        flare: bool,
        gear_down: bool,
        rate_weight: f64,
        flare_law: (f64, f64, f64),
        elastic: bool,
        design: Option<Arc<Design>>,
    ) -> Self {
        let base = AIR_GAMMA0 + usize::from(!flare);
        let slack_terms = if elastic {
            vec![
                (0, base, -1.0),
                (1, base + 1, 1.0),
                (2, base + 2, -1.0),
                (3, base + 3, -1.0),
                (4, base + 4, 1.0),
                (5, base + 5, -1.0),
                (6, base + 5, 1.0),
            ]
        } else {
            Vec::new()
        };
        let design = design.map(|design| DesignVar { design, z: base + if elastic { 6 } else { 0 } });
        use air_ix::*;
        let seeded: &[usize] =
            if flare { &[Z, VX, VZ, THETA, Q, DB, DE] } else { &[Z, VX, VZ, THETA, Q, DB, DE, AIR_GAMMA0] };
        AirPoint {
            inputs: with_design(seeded, &design),
            design,
            model,
            flare,
            gear_down,
            rate_weight,
            flare_law,
            linear: [(air_ix::DB, AIR_DDB, 1.0), (air_ix::DE, AIR_DDE, 1.0)],
            quadratic: [(AIR_DDB, rate_weight), (AIR_DDE, rate_weight)],
            slack_terms,
        }
    }

    fn elastic(&self) -> bool {
        !self.slack_terms.is_empty()
    }
}

/// `z` indices of the airborne controls and of gamma0.
const AIR_DDB: usize = AIR_NX;
const AIR_DDE: usize = AIR_NX + 1;
const AIR_GAMMA0: usize = AIR_NX + 2;

impl PointModel for AirPoint {
    fn nx(&self) -> usize {
        AIR_NX
    }
    fn nu(&self) -> usize {
        NU
    }
    fn n_params(&self) -> usize {
        usize::from(!self.flare) + if self.elastic() { 6 } else { 0 } + usize::from(self.design.is_some())
    }
    fn n_path(&self) -> usize {
        if self.elastic() {
            ELASTIC_AIR_PATH.len()
        } else {
            AIR_PATH.len()
        }
    }
    fn linear_path(&self) -> &[(usize, usize, f64)] {
        &self.slack_terms
    }
    fn jet_inputs(&self) -> &[usize] {
        // Everything but x (which nothing depends on) and the rates (linear
        // in the dynamics, quadratic in the cost).
        &self.inputs
    }
    fn linear_rhs(&self) -> &[(usize, usize, f64)] {
        &self.linear
    }
    fn quadratic_cost(&self) -> &[(usize, f64)] {
        &self.quadratic
    }
    fn eval<const N: usize>(&self, z: &[Jet<N>], f: &mut [Jet<N>], path: &mut [Jet<N>]) -> Jet<N> {
        let x: [Jet<N>; AIR_NX] = std::array::from_fn(|i| z[i]);
        let (ddb, dde) = (z[AIR_DDB], z[AIR_DDE]);
        let veh = vehicle_at(&self.model, &self.design, z);
        let r = self.model.airborne_of(&veh, &x, &[ddb, dde], self.gear_down);
        f.copy_from_slice(&r.f);
        let d = r.derived;
        if self.elastic() {
            let s = |k: usize| z[self.slack_terms[k].1];
            let q = z[air_ix::Q];
            path[0] = d.alpha - s(0);
            path[1] = d.alpha + s(1);
            path[2] = d.mach - s(2);
            path[3] = d.nz - s(3);
            path[4] = d.gear_height + s(4);
            path[5] = q - s(5);
            path[6] = q + s(6);
            path[7] = d.alpha;
            path[8] = d.mach;
        } else {
            path[0] = d.alpha;
            path[1] = d.mach;
            path[2] = d.nz;
            path[3] = d.gear_height;
        }
        let rates = (ddb.sq() + dde.sq()) * self.rate_weight;
        if self.flare {
            let (w, tau, sink) = self.flare_law;
            let vz_ref = -(d.gear_height / tau) - sink;
            (z[air_ix::VZ] - vz_ref).sq() * w + rates
        } else {
            (d.gamma - z[AIR_GAMMA0]).sq() + rates
        }
    }
}

/// A ground phase's normal-load output `N + s >= 0` in the elastic
/// problem: its slack's index in `z` (the phase's first parameter), as a
/// linear term of the one path output.
fn normal_load_slack(elastic: bool, z: usize) -> Vec<(usize, usize, f64)> {
    if elastic {
        vec![(0, z, 1.0)]
    } else {
        Vec::new()
    }
}

/// The normal load as a ground phase's path output: `N`, or `N + s` with
/// the slack of `slack` (its linear term) in the elastic problem.
fn normal_load_output<const N: usize>(n: Jet<N>, slack: &[(usize, usize, f64)], z: &[Jet<N>]) -> Jet<N> {
    match slack.first() {
        Some(&(_, k, c)) => n + z[k] * c,
        None => n,
    }
}

/// Derotation at one point: `z = [x, vx, theta, q, db, de, ddb, dde,
/// slack]` (the normal load's slack in the elastic problem only, then the
/// design variable); path output: the normal load N (newtons).
pub struct DerotationPoint {
    /// The physics.
    pub model: Arc<Model>,
    /// Target pitch rate, rad/s.
    pub q0: f64,
    linear: [(usize, usize, f64); 2],
    quadratic: [(usize, f64); 2],
    slack: Vec<(usize, usize, f64)>,
    design: Option<DesignVar>,
    inputs: Vec<usize>,
}

impl DerotationPoint {
    /// The derotation point model with target rate `q0` and rate weight;
    /// `elastic` gives its normal load a slack parameter, and `design` adds
    /// the design variable as its last parameter.
    pub fn new(
        model: Arc<Model>,
        q0: f64,
        rate_weight: f64,
        elastic: bool,
        design: Option<Arc<Design>>,
    ) -> Self {
        let p0 = DEROT_NX + NU;
        let design = design.map(|design| DesignVar { design, z: p0 + usize::from(elastic) });
        use derot_ix::*;
        DerotationPoint {
            model,
            q0,
            inputs: with_design(&[VX, THETA, Q, DB, DE], &design),
            design,
            linear: [(derot_ix::DB, DEROT_NX, 1.0), (derot_ix::DE, DEROT_NX + 1, 1.0)],
            quadratic: [(DEROT_NX, rate_weight), (DEROT_NX + 1, rate_weight)],
            slack: normal_load_slack(elastic, p0),
        }
    }
}

impl PointModel for DerotationPoint {
    fn nx(&self) -> usize {
        DEROT_NX
    }
    fn nu(&self) -> usize {
        NU
    }
    fn n_params(&self) -> usize {
        self.slack.len() + usize::from(self.design.is_some())
    }
    fn n_path(&self) -> usize {
        1
    }
    fn linear_path(&self) -> &[(usize, usize, f64)] {
        &self.slack
    }
    fn jet_inputs(&self) -> &[usize] {
        &self.inputs
    }
    fn linear_rhs(&self) -> &[(usize, usize, f64)] {
        &self.linear
    }
    fn quadratic_cost(&self) -> &[(usize, f64)] {
        &self.quadratic
    }
    fn eval<const N: usize>(&self, z: &[Jet<N>], f: &mut [Jet<N>], path: &mut [Jet<N>]) -> Jet<N> {
        let x: [Jet<N>; DEROT_NX] = std::array::from_fn(|i| z[i]);
        let (ddb, dde) = (z[DEROT_NX], z[DEROT_NX + 1]);
        let veh = vehicle_at(&self.model, &self.design, z);
        let r = self.model.derotation_of(&veh, &x, &[ddb, dde]);
        f.copy_from_slice(&r.f);
        path[0] = normal_load_output(r.derived.normal_load, &self.slack, z);
        let w = self.quadratic[0].1;
        (z[derot_ix::Q] - self.q0).sq() + (ddb.sq() + dde.sq()) * w
    }
}

/// Braking roll at one point: `z = [x, vx, db, de, ddb, dde, slack]` (the
/// normal load's slack in the elastic problem only, then the design
/// variable); path output: the normal load N.
pub struct BrakingPoint {
    /// The physics.
    pub model: Arc<Model>,
    linear: [(usize, usize, f64); 2],
    quadratic: [(usize, f64); 2],
    slack: Vec<(usize, usize, f64)>,
    design: Option<DesignVar>,
    inputs: Vec<usize>,
}

impl BrakingPoint {
    /// The braking point model with the rate weight; `elastic` gives its
    /// normal load a slack parameter, and `design` adds the design variable
    /// as its last parameter.
    pub fn new(model: Arc<Model>, rate_weight: f64, elastic: bool, design: Option<Arc<Design>>) -> Self {
        let p0 = BRAKE_NX + NU;
        let design = design.map(|design| DesignVar { design, z: p0 + usize::from(elastic) });
        use brake_ix::*;
        BrakingPoint {
            model,
            inputs: with_design(&[VX, DB, DE], &design),
            design,
            linear: [(brake_ix::DB, BRAKE_NX, 1.0), (brake_ix::DE, BRAKE_NX + 1, 1.0)],
            quadratic: [(BRAKE_NX, rate_weight), (BRAKE_NX + 1, rate_weight)],
            slack: normal_load_slack(elastic, p0),
        }
    }
}

impl PointModel for BrakingPoint {
    fn nx(&self) -> usize {
        BRAKE_NX
    }
    fn nu(&self) -> usize {
        NU
    }
    fn n_params(&self) -> usize {
        self.slack.len() + usize::from(self.design.is_some())
    }
    fn n_path(&self) -> usize {
        1
    }
    fn linear_path(&self) -> &[(usize, usize, f64)] {
        &self.slack
    }
    fn jet_inputs(&self) -> &[usize] {
        &self.inputs
    }
    fn linear_rhs(&self) -> &[(usize, usize, f64)] {
        &self.linear
    }
    fn quadratic_cost(&self) -> &[(usize, f64)] {
        &self.quadratic
    }
    fn eval<const N: usize>(&self, z: &[Jet<N>], f: &mut [Jet<N>], path: &mut [Jet<N>]) -> Jet<N> {
        let x: [Jet<N>; BRAKE_NX] = std::array::from_fn(|i| z[i]);
        let (ddb, dde) = (z[BRAKE_NX], z[BRAKE_NX + 1]);
        let veh = vehicle_at(&self.model, &self.design, z);
        let r = self.model.braking_of(&veh, &x, &[ddb, dde]);
        f.copy_from_slice(&r.f);
        path[0] = normal_load_output(r.derived.normal_load, &self.slack, z);
        (ddb.sq() + dde.sq()) * self.quadratic[0].1
    }
}

/// The state scales of each phase, in state order (also the verification
/// scales and the defect scales; `docs/model.md` lists them).
pub fn state_scales(kind: PhaseKind) -> Vec<f64> {
    match kind {
        PhaseKind::Glide => vec![1e4, 1e4, 100.0, 100.0, 0.5, 0.1, 0.2, 0.3],
        PhaseKind::Flare => vec![1e4, 1e3, 100.0, 10.0, 0.2, 0.05, 0.2, 0.3],
        PhaseKind::Derotation => vec![1e3, 100.0, 0.1, 0.02, 0.2, 0.3],
        PhaseKind::Braking => vec![1e3, 100.0, 0.2, 0.3],
    }
}
