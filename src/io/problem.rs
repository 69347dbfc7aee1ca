//! The problem file (`touchdown.problem/1`): serde structures with every
//! default filled in, unknown fields rejected, units in field names
//! (`_deg`, `_m`, `_mps`, `_degps`, `_s`, `_kg`), and validation whose
//! errors name the JSON path and the reason.
//!
//! The resolved form ([`Problem`]) is SI and radians throughout.

use crate::io::dispersions::{DispersionSpec, PlanMargins};
use crate::model::aero::{Aero, AeroFactors, Polynomial, Tables};
use crate::model::atmosphere::air;
use crate::model::dynamics::{Environment, Gust, Model, PhaseKind, AIR_NX};
use crate::model::jet::Jet;
use crate::model::shown;
use crate::model::vehicle::{
    Design, Provenance, Source, Surface, SurfaceDefaults, SurfaceLimits, VehicleSpec,
};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Schema tag of problem files.
pub const PROBLEM_SCHEMA: &str = "touchdown.problem/1";

/// The collocation scheme (`transcription.method`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scheme {
    /// Hermite-Simpson, separated form.
    #[default]
    HermiteSimpson,
    /// Trapezoidal.
    Trapezoidal,
}

/// IPOPT's barrier-parameter update rule (`solver.mu_strategy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MuStrategy {
    /// Fiacco-McCormick monotone decrease; adaptive took 2 to 4 times more
    /// iterations on these problems.
    #[default]
    Monotone,
    /// Adaptive update.
    Adaptive,
}

/// How the Lagrangian Hessian is obtained (`solver.hessian`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HessianMode {
    /// The exact Hessian of the transcription.
    #[default]
    Exact,
    /// IPOPT's limited-memory BFGS approximation.
    LimitedMemory,
}

/// A raw IPOPT option value (`solver.raw`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum OptionValue {
    /// Integer option.
    Int(i32),
    /// Numeric option.
    Num(f64),
    /// String option.
    Str(String),
}

/// Solver settings (`solver`): the typed ones the project relies on, and a
/// pass-through map of any other IPOPT option by IPOPT's own name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverSpec {
    /// Convergence tolerance (`tol`).
    pub tol: f64,
    /// Iteration limit (`max_iter`).
    pub max_iter: i32,
    /// Barrier update (`mu_strategy`).
    pub mu_strategy: MuStrategy,
    /// Linear solver (`linear_solver`); Debian's build has `mumps`.
    pub linear_solver: String,
    /// MUMPS' fill-reducing ordering (`mumps_pivot_order`): 0 AMD, 2 AMF,
    /// 3 SCOTCH, 4 PORD, 5 METIS, 6 QAMD, 7 automatic. Default 6: MUMPS'
    /// automatic choice picks SCOTCH for some matrices, whose random seed
    /// made two runs of the same problem differ (seen: 55 to 68 iterations
    /// in the same pass); QAMD is deterministic and was the fastest on the
    /// baseline descent (docs/problem-file.md).
    pub mumps_pivot_order: i32,
    /// MUMPS' ordering strategy for symmetric matrices, ICNTL(12), which
    /// Ipopt 3.11 has no option for (src/ipopt/mumps.rs sets it): 0
    /// automatic, 1 the usual ordering, 2 the ordering of the compressed
    /// graph (rows paired by a matching first), 3 constrained (AMF only).
    /// Default 0, MUMPS' own: 2 with AMD was faster on a 12-case part of
    /// the thesis grid, but on the whole grid one case's factorisations
    /// exploded (docs/problem-file.md).
    pub mumps_ordering_strategy: i32,
    /// Skip the first factorisation of an iteration, as a predicted wrong
    /// inertia, when the iteration before took a step with a perturbed
    /// Hessian and rejected a factorisation (src/ipopt/mumps.rs; default
    /// on: the unperturbed matrix nearly always has the wrong inertia
    /// again, docs/problem-file.md).
    pub skip_unperturbed: bool,
    /// Exact Hessian or limited memory.
    pub hessian: HessianMode,
    /// IPOPT's console output level (0 = silent).
    pub print_level: i32,
    /// Start every refinement pass after the first with a small barrier
    /// parameter and no push off the bounds (it starts from the previous
    /// pass's solution).
    pub warm_passes: bool,
    /// IPOPT's `mu_init` in a warm pass (1e-6). Starting where the previous
    /// pass ended (1e-9) cut most passes to a few iterations but made the
    /// first pass after a coarse one, and the thesis sweep as a whole,
    /// slower (docs/problem-file.md has the measurement).
    pub warm_mu_init: f64,
    /// IPOPT's `mu_init` in a warm pass of the problem itself whose start
    /// is already close, every interval of the previous pass within a
    /// local error of 1e-2 (`solve::FINE_START_ERROR`): 1e-9, where a
    /// converged pass ends. From 1e-6 such a pass spent about a dozen
    /// iterations returning to 1e-9 (docs/problem-file.md).
    pub fine_mu_init: f64,
    /// IPOPT's `mu_init` in the first pass of a minimum-violation solve,
    /// whose start meets every constraint but the dynamics (0.1, IPOPT's
    /// own default; docs/problem-file.md).
    pub elastic_mu_init: f64,
    /// Curvature of the proximal term in every minimum-violation pass:
    /// `w / 2 |x - x_start|^2` over the scaled trajectory variables (not
    /// the slacks), centred on the pass's start, after the first pass the
    /// previous pass's solution on the new mesh (1e-4; 0 turns it off).
    /// Without it a pass wandered for one to four hundred iterations along
    /// directions in which the slacks' sum is flat (docs/problem-file.md).
    pub elastic_proximal: f64,
    /// The same proximal term in every refinement pass after the first of
    /// the problem itself; a verified pass is then solved once more
    /// without it (0, off: on the thesis grid that second solve seldom
    /// verified, so the answers would be the biased ones; docs/problem-file.md).
    pub proximal: f64,
    /// Iterations one solve may spend over all its attempts and mesh
    /// passes (and, merged, its sequential start): the deterministic bound
    /// of a solve's cost.
    pub iteration_budget: usize,
    /// Opt-in wall-clock limit per attempt in seconds, enforced between
    /// iterations (a safety net: a verdict then depends on the machine's
    /// load).
    pub max_wall_time_s: Option<f64>,
    /// Any other IPOPT option, by IPOPT's own name.
    pub raw: BTreeMap<String, OptionValue>,
    /// Count the linear solver's factorisations and read its factor size
    /// from IPOPT's detailed journal (`touchdown bench`; not a file field).
    #[serde(skip)]
    pub linear_stats: bool,
}

impl Default for SolverSpec {
    fn default() -> Self {
        SolverSpec {
            tol: 1e-8,
            max_iter: 3000,
            mu_strategy: MuStrategy::Monotone,
            linear_solver: "mumps".into(),
            mumps_pivot_order: 6,
            mumps_ordering_strategy: 0,
            skip_unperturbed: true,
            hessian: HessianMode::Exact,
            print_level: 0,
            warm_passes: true,
            warm_mu_init: 1e-6,
            fine_mu_init: 1e-9,
            elastic_mu_init: 0.1,
            elastic_proximal: 1e-4,
            proximal: 0.0,
            iteration_budget: 10_000,
            max_wall_time_s: None,
            raw: BTreeMap::new(),
            linear_stats: false,
        }
    }
}

/// An input error: file, JSON path, reason.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}: {at}: {reason}")]
pub struct InputError {
    /// The file.
    pub file: String,
    /// JSON path inside it (`$` for the whole file).
    pub at: String,
    /// What is wrong and what was expected.
    pub reason: String,
}

/// Which phases a problem solves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Glide and flare to main-gear touchdown.
    Descent,
    /// Derotation and braking from a given touchdown state.
    Landing,
    /// Descent, impact map, then landing from the solved touchdown.
    Sequential,
    /// Glide, flare, derotation and braking in one NLP.
    Merged,
}

impl Mode {
    /// The name in files.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Descent => "descent",
            Mode::Landing => "landing",
            Mode::Sequential => "sequential",
            Mode::Merged => "merged",
        }
    }
}

/// Where the aerodynamics come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum AeroSource {
    /// Path of a `touchdown.aero/1` file, relative to the problem file.
    File(String),
    /// An analytic model.
    Polynomial {
        /// The polynomial coefficients.
        polynomial: Box<Polynomial>,
    },
}

/// The aerodynamic database of a problem file that names none, relative
/// to the problem file.
pub const DEFAULT_AERO: &str = "aero/shuttle_subsonic.json";

impl Default for AeroSource {
    fn default() -> Self {
        AeroSource::File(DEFAULT_AERO.into())
    }
}

/// Initial state of the descent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InitialSpec {
    /// Downrange, m.
    pub x_m: f64,
    /// CG altitude above mean sea level, m.
    pub altitude_m: f64,
    /// Mach number (with the ISA speed of sound at that altitude).
    pub mach: f64,
    /// Flight-path angle, deg.
    pub gamma_deg: f64,
    /// Pitch attitude, deg; absent: free within the alpha bounds.
    pub theta_deg: Option<f64>,
    /// Pitch rate, deg/s.
    pub q_degps: f64,
    /// Elevon, deg; absent: free within its range.
    pub elevon_deg: Option<f64>,
    /// Body flap, deg; absent: free within its range.
    pub bodyflap_deg: Option<f64>,
}

impl Default for InitialSpec {
    fn default() -> Self {
        InitialSpec {
            x_m: 0.0,
            altitude_m: 15_000.0,
            mach: 0.8,
            gamma_deg: -50.0,
            theta_deg: None,
            q_degps: 0.0,
            elevon_deg: None,
            bodyflap_deg: None,
        }
    }
}

impl Limits {
    /// These limits moved inward by the plan's margins `m`; an error names
    /// the limit a margin closes.
    pub fn with_margins(&self, m: &PlanMargins) -> Result<Limits, (String, String)> {
        let mut l = self.clone();
        let narrow = |r: [f64; 2], m: f64, at: &str| -> Result<[f64; 2], (String, String)> {
            let n = [r[0] + m, r[1] - m];
            if n[0] >= n[1] {
                return Err((
                    format!("$.dispersions.plan_margins.{at}"),
                    format!("{m} closes the range {r:?}"),
                ));
            }
            Ok(n)
        };
        l.alpha_deg = narrow(l.alpha_deg, m.alpha_deg, "alpha_deg")?;
        l.touchdown.vz_range_mps = narrow(l.touchdown.vz_range_mps, m.touchdown_vz_mps, "touchdown_vz_mps")?;
        l.touchdown.theta_range_deg =
            narrow(l.touchdown.theta_range_deg, m.touchdown_theta_deg, "touchdown_theta_deg")?;
        let less = |v: f64, m: f64, at: &str| -> Result<f64, (String, String)> {
            if v - m <= 0.0 {
                return Err((
                    format!("$.dispersions.plan_margins.{at}"),
                    format!("{m} leaves nothing of the limit {v}"),
                ));
            }
            Ok(v - m)
        };
        l.nz_max = less(l.nz_max, m.nz, "nz")?;
        l.q_max_degps = less(l.q_max_degps, m.q_degps, "q_degps")?;
        l.touchdown.vx_max_mps = less(l.touchdown.vx_max_mps, m.touchdown_vx_mps, "touchdown_vx_mps")?;
        l.nose_contact_q_max_degps =
            less(l.nose_contact_q_max_degps, m.nose_contact_q_degps, "nose_contact_q_degps")?;
        l.stop_distance_max_m = less(l.stop_distance_max_m, m.stop_distance_m, "stop_distance_m")?;
        Ok(l)
    }
}

/// Touchdown limits: the box the state at main-gear contact must lie in
/// (thesis §5.3.1, its sink-rate box read as `-4 < vz < 0`; see
/// `docs/model.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TouchdownLimits {
    /// Smallest angle of attack at touchdown, deg.
    pub alpha_min_deg: f64,
    /// Pitch range at touchdown (tail strike above), deg.
    pub theta_range_deg: [f64; 2],
    /// Largest horizontal speed at touchdown, m/s.
    pub vx_max_mps: f64,
    /// Sink-rate range at touchdown, m/s (vz, negative down).
    pub vz_range_mps: [f64; 2],
}

impl Default for TouchdownLimits {
    fn default() -> Self {
        TouchdownLimits {
            alpha_min_deg: 0.0,
            theta_range_deg: [0.0, 15.0],
            vx_max_mps: 100.0,
            vz_range_mps: [-4.0, 0.0],
        }
    }
}

/// Path, range, rate and event limits of the descent and the landing
/// (`docs/problem-file.md` gives each default and its source).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    /// Angle-of-attack range in flight, deg.
    pub alpha_deg: [f64; 2],
    /// Largest Mach number.
    pub mach_max: f64,
    /// Largest load factor normal to the path.
    pub nz_max: f64,
    /// Largest pitch-rate magnitude in flight, deg/s.
    pub q_max_degps: f64,
    /// Elevon range, deg (default: the database's travel within its
    /// tables' breakpoints).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub elevon_range_deg: Option<[f64; 2]>,
    /// Body-flap range, deg (default: the database's travel within its
    /// tables' breakpoints).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bodyflap_range_deg: Option<[f64; 2]>,
    /// Elevon rate limit, deg/s (default: the database's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub elevon_rate_degps: Option<f64>,
    /// Body-flap rate limit, deg/s (default: the database's).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bodyflap_rate_degps: Option<f64>,
    /// Keep the main gear above the runway in flight.
    pub gear_clearance: bool,
    /// No climb in the flare (`vz <= 0`).
    pub flare_no_climb: bool,
    /// Touchdown limits.
    pub touchdown: TouchdownLimits,
    /// Stop within this distance from touchdown, m (Santa Maria 3048 less a margin).
    pub stop_distance_max_m: f64,
    /// Largest pitch-rate magnitude at nose-gear contact, deg/s.
    pub nose_contact_q_max_degps: f64,
    /// Speed that ends the braking roll, m/s.
    pub stop_speed_mps: f64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            alpha_deg: ALPHA_DEFAULT_DEG,
            mach_max: MACH_DEFAULT,
            nz_max: 2.5,
            q_max_degps: 10.0,
            elevon_range_deg: None,
            bodyflap_range_deg: None,
            elevon_rate_degps: None,
            bodyflap_rate_degps: None,
            gear_clearance: true,
            flare_no_climb: true,
            touchdown: TouchdownLimits::default(),
            stop_distance_max_m: 2629.0,
            nose_contact_q_max_degps: 5.0,
            stop_speed_mps: 0.5,
        }
    }
}

/// Descent objective and flare settings: glide-slope tracking, the
/// exponential flare law and the rate regularisation (`docs/model.md`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DescentSpec {
    /// Flare altitude of the CG above the runway, m (fixed).
    pub h_flare_m: f64,
    /// When given, the flare altitude is a decision variable in this range.
    pub h_flare_range_m: Option<[f64; 2]>,
    /// Glide-slope target, deg (fixed).
    pub gamma0_deg: f64,
    /// When given, gamma0 is a decision variable in this range.
    pub gamma0_range_deg: Option<[f64; 2]>,
    /// Flare-law time constant, s.
    pub flare_tau_s: f64,
    /// Flare-law sink rate at touchdown, m/s.
    pub flare_sink_mps: f64,
    /// Weight of the flare tracking term.
    pub flare_weight: f64,
    /// Weight of the deflection-rate regularisation.
    pub rate_weight: f64,
    /// Landing gear down in the flare (adds its drag).
    pub gear_down_in_flare: bool,
    /// Further objective terms.
    pub extra_terms: Vec<ObjectiveTerm>,
}

impl Default for DescentSpec {
    fn default() -> Self {
        DescentSpec {
            h_flare_m: 600.0,
            h_flare_range_m: None,
            gamma0_deg: -20.0,
            gamma0_range_deg: None,
            flare_tau_s: 8.0,
            flare_sink_mps: 0.6,
            flare_weight: 1e-3,
            rate_weight: 1e-2,
            gear_down_in_flare: false,
            extra_terms: Vec::new(),
        }
    }
}

/// Extra objective terms a user may add (weights in the cost's SI units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum ObjectiveTerm {
    /// `weight * (glide + flare duration)`, s.
    MinTime {
        /// Weight.
        weight: f64,
    },
    /// `weight * vx_td^2`.
    TouchdownSpeed {
        /// Weight.
        weight: f64,
    },
    /// `weight * vz_td^2`.
    SinkRate {
        /// Weight.
        weight: f64,
    },
    /// `-weight * x_td` (maximum downrange).
    MaxDownrange {
        /// Weight.
        weight: f64,
    },
    /// `weight * (x_td - target)^2`.
    TouchdownPoint {
        /// Weight.
        weight: f64,
        /// Target downrange, m.
        target_m: f64,
    },
}

/// A touchdown state (before the impact map).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TouchdownState {
    /// Horizontal speed, m/s.
    pub vx_mps: f64,
    /// Vertical speed, m/s.
    pub vz_mps: f64,
    /// Pitch, deg.
    pub theta_deg: f64,
    /// Pitch rate, deg/s.
    pub q_degps: f64,
    /// Elevon, deg.
    pub elevon_deg: f64,
    /// Body flap, deg.
    pub bodyflap_deg: f64,
}

impl TouchdownState {
    /// The airborne state `[x, z, vx, vz, theta, q, db, de]` (SI, rad) at
    /// this touchdown, at the origin of the runway coordinates.
    pub fn airborne_state(&self) -> [f64; AIR_NX] {
        [
            0.0,
            0.0,
            self.vx_mps,
            self.vz_mps,
            self.theta_deg.to_radians(),
            self.q_degps.to_radians(),
            self.bodyflap_deg.to_radians(),
            self.elevon_deg.to_radians(),
        ]
    }
}

impl Default for TouchdownState {
    fn default() -> Self {
        TouchdownState {
            vx_mps: 100.0,
            vz_mps: -0.6,
            theta_deg: 13.0,
            q_degps: 0.0,
            elevon_deg: 0.0,
            bodyflap_deg: 0.0,
        }
    }
}

/// Landing objective and initial state: derotation-rate tracking
/// (thesis eq. 5.14, squared) and the rate regularisation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LandingSpec {
    /// Target pitch rate of the derotation, deg/s.
    pub q0_degps: f64,
    /// Weight of the deflection-rate regularisation.
    pub rate_weight: f64,
    /// Factor on the landing cost so that IPOPT sees order one.
    pub objective_scale: f64,
    /// Weight of the landing cost in the merged problem.
    pub merged_weight: f64,
    /// The touchdown state a `landing` problem starts from.
    pub touchdown: TouchdownState,
    /// Further objective terms of the landing.
    pub extra_terms: Vec<LandingTerm>,
    /// The landing gear's drag increment in derotation and braking (the
    /// database's `dCD_gear_down`). Physically it is there; `false` leaves
    /// it out, as the thesis and tools without it do.
    pub gear_drag: bool,
}

/// Extra objective terms of the landing (weights in the cost's SI units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, tag = "kind", rename_all = "snake_case")]
pub enum LandingTerm {
    /// `weight * stop distance` (m): the shortest stop.
    StopDistance {
        /// Weight.
        weight: f64,
    },
}

impl Default for LandingSpec {
    fn default() -> Self {
        LandingSpec {
            q0_degps: -0.5,
            rate_weight: 1e-4,
            objective_scale: 1e3,
            merged_weight: 1.0,
            touchdown: TouchdownState::default(),
            extra_terms: Vec::new(),
            gear_drag: true,
        }
    }
}

/// Intervals per phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Intervals {
    /// Glide.
    pub glide: usize,
    /// Flare.
    pub flare: usize,
    /// Derotation.
    pub derotation: usize,
    /// Braking.
    pub braking: usize,
}

impl Default for Intervals {
    fn default() -> Self {
        Intervals { glide: 400, flare: 120, derotation: 40, braking: 40 }
    }
}

/// Transcription settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TranscriptionSpec {
    /// Scheme.
    pub method: Scheme,
    /// Uniform intervals per phase: the mesh without refinement (400, 120,
    /// 40, 40: the smallest uniform mesh found whose every interval meets
    /// the 1e-3 local-error tolerance on the baseline).
    pub intervals: Intervals,
    /// Explicit interval fractions per phase (a non-uniform mesh; each list
    /// is normalised to sum 1). Overrides `intervals` for that phase.
    pub fractions: PhaseFractions,
    /// Error-driven mesh refinement.
    pub refine: RefineSpec,
}

impl Default for TranscriptionSpec {
    fn default() -> Self {
        TranscriptionSpec {
            method: Scheme::HermiteSimpson,
            intervals: Intervals::default(),
            fractions: PhaseFractions::default(),
            refine: RefineSpec::default(),
        }
    }
}

/// Optional interval fractions per phase.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhaseFractions {
    /// Glide.
    pub glide: Option<Vec<f64>>,
    /// Flare.
    pub flare: Option<Vec<f64>>,
    /// Derotation.
    pub derotation: Option<Vec<f64>>,
    /// Braking.
    pub braking: Option<Vec<f64>>,
}

/// Mesh-refinement settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RefineSpec {
    /// Refine (default); `false` solves once on `intervals`/`fractions`.
    pub enabled: bool,
    /// Uniform start mesh of the refinement (glide 50, flare 20,
    /// derotation 20, braking 10). Its solutions only place the next mesh
    /// and start the next pass, so they need not be accurate: from half
    /// the former 100 and 40 the thesis sweep's first descent passes took
    /// 77 s of case time in place of 231 s (docs/problem-file.md). A phase
    /// the file leaves out keeps its default here.
    #[serde(deserialize_with = "start_intervals")]
    pub start_intervals: Intervals,
    /// Local-error tolerance, in state scales (1e-3).
    pub tolerance: f64,
    /// Most solve passes.
    pub max_passes: usize,
    /// Most intervals over all phases.
    pub max_intervals: usize,
}

/// The refinement's default start mesh.
pub const START_INTERVALS: Intervals = Intervals { glide: 50, flare: 20, derotation: 20, braking: 10 };

/// `refine.start_intervals`: each phase the file gives, the rest from
/// [`START_INTERVALS`] (not from the fixed mesh's defaults).
fn start_intervals<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Intervals, D::Error> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Given {
        glide: Option<usize>,
        flare: Option<usize>,
        derotation: Option<usize>,
        braking: Option<usize>,
    }
    let g = Given::deserialize(d)?;
    let s = START_INTERVALS;
    Ok(Intervals {
        glide: g.glide.unwrap_or(s.glide),
        flare: g.flare.unwrap_or(s.flare),
        derotation: g.derotation.unwrap_or(s.derotation),
        braking: g.braking.unwrap_or(s.braking),
    })
}

impl Default for RefineSpec {
    fn default() -> Self {
        RefineSpec {
            enabled: true,
            start_intervals: START_INTERVALS,
            tolerance: 1e-3,
            max_passes: 10,
            max_intervals: 20_000,
        }
    }
}

/// Settings of the thesis' single-shooting baseline (`touchdown compare`,
/// thesis chapters 4-5).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ShootingSpec {
    /// Seed of the particle swarms (a seed repeats a run exactly).
    pub seed: u64,
    /// Particles per swarm.
    pub particles: usize,
    /// Swarm iterations per stage.
    pub swarm_iterations: usize,
    /// Penalty on the summed scaled constraint violations in the swarm.
    pub penalty: f64,
    /// IPOPT iterations of the finite-difference refinement per stage.
    pub local_max_iter: i32,
    /// IPOPT tolerance of the refinement.
    pub local_tol: f64,
    /// Forward-difference step in the unit box of the decision variables.
    pub fd_step: f64,
    /// RK4 step of the guidance stage, s (thesis: 0.5).
    pub guidance_dt_s: f64,
    /// RK4 step (and PID sample time) of the controlled descent, s.
    pub control_dt_s: f64,
    /// RK4 step of the landing, s.
    pub landing_dt_s: f64,
    /// Time constant of the rate-limited first-order actuators, s.
    pub actuator_tau_s: f64,
    /// Knots per surface of the landing (thesis: 50).
    pub landing_knots: usize,
    /// Bounds of the guidance's glide target gamma0, deg.
    pub gamma0_range_deg: [f64; 2],
    /// Upper bounds of Kp (1/rad), Ki (1/(rad s)), Kd (s/rad).
    pub gains_max: [f64; 3],
    /// Bounds of the landing's free duration T, s.
    pub landing_time_range_s: [f64; 2],
}

impl Default for ShootingSpec {
    fn default() -> Self {
        ShootingSpec {
            seed: 1,
            particles: 24,
            swarm_iterations: 30,
            penalty: 100.0,
            local_max_iter: 50,
            local_tol: 1e-6,
            fd_step: 1e-6,
            guidance_dt_s: 0.5,
            control_dt_s: 0.05,
            landing_dt_s: 0.05,
            actuator_tau_s: 0.2,
            landing_knots: 50,
            gamma0_range_deg: [-35.0, -5.0],
            gains_max: [100.0, 50.0, 50.0],
            landing_time_range_s: [5.0, 200.0],
        }
    }
}

/// The largest `transcription.refine.max_intervals` accepted: the NLP of
/// that many intervals takes about 18 GB.
pub const MAX_INTERVALS_HARD: usize = 1_000_000;

/// The problem file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemFile {
    /// Must be `touchdown.problem/1`.
    pub schema: String,
    /// A name for results and logs.
    #[serde(default)]
    pub name: String,
    /// Which phases to solve.
    pub mode: Mode,
    /// Aerodynamics.
    #[serde(default)]
    pub aero: AeroSource,
    /// Vehicle (absent fields: the baseline, scaled).
    #[serde(default)]
    pub vehicle: VehicleSpec,
    /// Environment.
    #[serde(default)]
    pub environment: Environment,
    /// Descent initial state.
    #[serde(default)]
    pub initial: InitialSpec,
    /// Limits.
    #[serde(default)]
    pub limits: Limits,
    /// Descent objective.
    #[serde(default)]
    pub descent: DescentSpec,
    /// Landing objective.
    #[serde(default)]
    pub landing: LandingSpec,
    /// Transcription.
    #[serde(default)]
    pub transcription: TranscriptionSpec,
    /// IPOPT options.
    #[serde(default)]
    pub solver: SolverSpec,
    /// The single-shooting baseline.
    #[serde(default)]
    pub shooting: ShootingSpec,
    /// Uncertainty of the aerodynamics: this world's factors on the
    /// database (a dispersed sample's, written so that `touchdown solve`
    /// replays it); absent: the database as it is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub aero_factors: Option<AeroFactors>,
    /// The distributions `touchdown dispersions` draws worlds from;
    /// absent: the default set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dispersions: Option<DispersionSpec>,
}

/// A resolved problem: the model and the file (validated).
#[derive(Debug, Clone)]
pub struct Problem {
    /// The file as parsed, defaults filled in.
    pub file: ProblemFile,
    /// Where it came from.
    pub path: PathBuf,
    /// Vehicle, aerodynamics and environment.
    pub model: Model,
    /// A requirement solve's free vehicle parameter (set by `touchdown
    /// requirement`, never by the file); `None` in every other solve.
    pub design: Option<DesignGoal>,
    /// Where each resolved vehicle field and database-given limit came
    /// from (problem, database, scaling law, default).
    pub sources: Provenance,
}

/// A vehicle parameter made a variable of the NLP, with its range and its
/// term in the objective: `weight * p / reference` (minimised), or its
/// negative when `maximize`. The problem's own cost stays in the objective
/// at its usual weight, which keeps the trajectory well defined; the
/// weight makes the parameter the dominant term.
#[derive(Debug, Clone)]
pub struct DesignGoal {
    /// The parameter and the vehicle's scaling laws about the file's vehicle.
    pub design: std::sync::Arc<Design>,
    /// Bounds on the parameter, in its unit.
    pub range: [f64; 2],
    /// Maximise (mass) instead of minimise (wing area, XLD).
    pub maximize: bool,
    /// Weight of the parameter term.
    pub weight: f64,
}

impl Problem {
    /// This problem with `param` free in `range` (a requirement solve's
    /// NLP), the parameter term weighted by `weight`.
    pub fn with_design(
        &self,
        param: crate::model::vehicle::DesignParam,
        range: [f64; 2],
        maximize: bool,
        weight: f64,
    ) -> Result<Problem, InputError> {
        let design = Design::new(param, &self.file.vehicle, &self.model.aero.vehicle_defaults()).map_err(
            |(f, r)| InputError {
                file: self.path.display().to_string(),
                at: format!("$.vehicle.{f}"),
                reason: r,
            },
        )?;
        let mut p = self.clone();
        p.design = Some(DesignGoal { design: std::sync::Arc::new(design), range, maximize, weight });
        Ok(p)
    }

    /// This problem with the vehicle parameter `param` set to `value` (and
    /// no design variable): the ordinary problem at one point of a
    /// requirement curve.
    pub fn at_design(
        &self,
        param: crate::model::vehicle::DesignParam,
        value: f64,
    ) -> Result<Problem, InputError> {
        let mut file = self.file.clone();
        file.vehicle = param.set(&file.vehicle, value);
        let mut p = self.clone();
        p.model.vehicle = file.vehicle.resolve(&self.model.aero.vehicle_defaults()).map_err(|(f, r)| {
            InputError { file: self.path.display().to_string(), at: format!("$.vehicle.{f}"), reason: r }
        })?;
        p.file = file;
        p.design = None;
        Ok(p)
    }
}

impl DesignGoal {
    /// The value the parameter is referred to (and scaled by): the file's
    /// vehicle's.
    pub fn reference(&self) -> f64 {
        self.design.param.of(&self.design.base)
    }
}

/// Descent initial state in SI: `[x, z, vx, vz]`, with the speed of sound of
/// the ISA at that altitude.
pub fn initial_velocity(init: &InitialSpec) -> [f64; 4] {
    let a = air(Jet::<0>::constant(init.altitude_m)).sound_speed.v;
    let v = init.mach * a;
    let g = init.gamma_deg.to_radians();
    [init.x_m, init.altitude_m, v * g.cos(), v * g.sin()]
}

/// A world's aerodynamic factors: each factor within [0.1, 10], the
/// moment's offset within ±0.5.
fn check_factors(f: &AeroFactors) -> Checked {
    let factors = [
        ("cl", f.cl),
        ("cd", f.cd),
        ("elevon", f.elevon),
        ("bodyflap", f.bodyflap),
        ("ground_effect", f.ground_effect),
        ("cmq", f.cmq),
    ];
    for (n, v) in factors {
        if !(0.1..=10.0).contains(&v) {
            return fail(&format!("$.aero_factors.{n}"), format!("{v}: a factor must lie within [0.1, 10]"));
        }
    }
    if !(-0.5..=0.5).contains(&f.cm_offset) {
        return fail("$.aero_factors.cm_offset", format!("{}: the offset must lie within ±0.5", f.cm_offset));
    }
    Ok(())
}

fn range_ok(r: [f64; 2]) -> bool {
    r[0].is_finite() && r[1].is_finite() && r[0] < r[1]
}

impl ProblemFile {
    /// Parses JSON text; errors carry the JSON path.
    pub fn parse(text: &str, file: &str) -> Result<ProblemFile, InputError> {
        // A document that is JSON but not an object is named as such, not
        // by the first field serde happens to expect.
        if let Ok(v) = serde_json::from_str::<serde_json::Value>(text) {
            if !v.is_object() {
                let kind = match v {
                    serde_json::Value::Array(_) => "an array",
                    serde_json::Value::String(_) => "a string",
                    serde_json::Value::Number(_) => "a number",
                    serde_json::Value::Bool(_) => "a boolean",
                    _ => "null",
                };
                return Err(InputError {
                    file: file.into(),
                    at: "$".into(),
                    reason: format!("expected a JSON object (a problem file), found {kind}"),
                });
            }
        }
        let parsed: ProblemFile = crate::io::parse_json(text, Path::new(file)).map_err(|e| match e {
            crate::io::FileError::Format { at, reason, .. } => InputError { file: file.into(), at, reason },
            other => InputError { file: file.into(), at: "$".into(), reason: other.to_string() },
        })?;
        parsed.validate().map_err(|(at, reason)| InputError { file: file.into(), at, reason })?;
        Ok(parsed)
    }

    /// Checks every value against its valid range: the first value out of
    /// range, by its JSON path and the reason.
    pub fn validate(&self) -> Result<(), (String, String)> {
        if self.schema != PROBLEM_SCHEMA {
            return fail("$.schema", format!("expected \"{PROBLEM_SCHEMA}\", found {:?}", self.schema));
        }
        self.vehicle.check_given().map_err(|(f, r)| (format!("$.vehicle.{f}"), r))?;
        self.check_values()?;
        self.check_initial()?;
        if let Some(f) = &self.aero_factors {
            check_factors(f)?;
        }
        if let Some(d) = &self.dispersions {
            d.validate("$.dispersions")?;
        }
        self.check_mesh()?;
        self.check_shooting()?;
        self.check_solver()?;
        self.check_environment()?;
        self.check_size()?;
        self.check_starts()
    }

    /// The limits' ranges, and every value that must be positive or
    /// non-negative.
    fn check_values(&self) -> Checked {
        let l = &self.limits;
        rng("$.limits.alpha_deg", l.alpha_deg)?;
        for (at, r) in [
            ("$.limits.elevon_range_deg", l.elevon_range_deg),
            ("$.limits.bodyflap_range_deg", l.bodyflap_range_deg),
        ] {
            r.map_or(Ok(()), |r| rng(at, r))?;
        }
        for (at, v) in [
            ("$.limits.elevon_rate_degps", l.elevon_rate_degps),
            ("$.limits.bodyflap_rate_degps", l.bodyflap_rate_degps),
        ] {
            v.map_or(Ok(()), |v| pos(at, v))?;
        }
        rng("$.limits.touchdown.theta_range_deg", l.touchdown.theta_range_deg)?;
        rng("$.limits.touchdown.vz_range_mps", l.touchdown.vz_range_mps)?;
        for (at, v) in [
            ("$.limits.mach_max", l.mach_max),
            ("$.limits.nz_max", l.nz_max),
            ("$.limits.q_max_degps", l.q_max_degps),
            ("$.limits.touchdown.vx_max_mps", l.touchdown.vx_max_mps),
            ("$.limits.stop_distance_max_m", l.stop_distance_max_m),
            ("$.limits.nose_contact_q_max_degps", l.nose_contact_q_max_degps),
            ("$.limits.stop_speed_mps", l.stop_speed_mps),
            ("$.descent.h_flare_m", self.descent.h_flare_m),
            ("$.descent.flare_tau_s", self.descent.flare_tau_s),
            ("$.landing.objective_scale", self.landing.objective_scale),
            ("$.landing.touchdown.vx_mps", self.landing.touchdown.vx_mps),
            ("$.initial.mach", self.initial.mach),
            ("$.solver.tol", self.solver.tol),
            ("$.solver.warm_mu_init", self.solver.warm_mu_init),
            ("$.solver.fine_mu_init", self.solver.fine_mu_init),
            ("$.solver.elastic_mu_init", self.solver.elastic_mu_init),
        ] {
            pos(at, v)?;
        }
        for (at, v) in [
            ("$.descent.flare_weight", self.descent.flare_weight),
            ("$.descent.rate_weight", self.descent.rate_weight),
            ("$.descent.flare_sink_mps", self.descent.flare_sink_mps),
            ("$.landing.rate_weight", self.landing.rate_weight),
            ("$.landing.merged_weight", self.landing.merged_weight),
            ("$.solver.elastic_proximal", self.solver.elastic_proximal),
            ("$.solver.proximal", self.solver.proximal),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return fail(at, format!("{} must be a non-negative number", shown(v)));
            }
        }
        Ok(())
    }

    /// The descent's start and its parameters' ranges.
    fn check_initial(&self) -> Checked {
        let floor = self.environment.runway_elevation_m + self.descent.h_flare_m;
        if !self.initial.altitude_m.is_finite() || self.initial.altitude_m <= floor {
            return fail(
                "$.initial.altitude_m",
                format!(
                    "{} must lie above the runway plus the flare altitude",
                    shown(self.initial.altitude_m)
                ),
            );
        }
        if self.initial.altitude_m > 30_000.0 {
            return fail("$.initial.altitude_m", "the atmosphere model covers up to 30 km".into());
        }
        if !(self.initial.gamma_deg.is_finite() && self.initial.gamma_deg.abs() < 89.0) {
            return fail(
                "$.initial.gamma_deg",
                format!("{} must lie in (-89, 89)", shown(self.initial.gamma_deg)),
            );
        }
        for (at, r) in [
            ("$.descent.h_flare_range_m", self.descent.h_flare_range_m),
            ("$.descent.gamma0_range_deg", self.descent.gamma0_range_deg),
        ] {
            if let Some(r) = r {
                rng(at, r)?;
            }
        }
        Ok(())
    }

    /// The mesh: the interval counts, the refinement's settings and the
    /// fractions.
    fn check_mesh(&self) -> Checked {
        let iv = &self.transcription.intervals;
        for (at, n) in [
            ("$.transcription.intervals.glide", iv.glide),
            ("$.transcription.intervals.flare", iv.flare),
            ("$.transcription.intervals.derotation", iv.derotation),
            ("$.transcription.intervals.braking", iv.braking),
        ] {
            if !(2..=100_000).contains(&n) {
                return fail(at, format!("{n} intervals: expected 2 to 100000"));
            }
        }
        let r = &self.transcription.refine;
        if !(r.tolerance.is_finite() && r.tolerance > 0.0) {
            return fail(
                "$.transcription.refine.tolerance",
                format!("{} must be a positive number", shown(r.tolerance)),
            );
        }
        if r.max_passes == 0 {
            return fail("$.transcription.refine.max_passes", "must be at least 1".into());
        }
        let sv = &r.start_intervals;
        for (at, n) in [
            ("$.transcription.refine.start_intervals.glide", sv.glide),
            ("$.transcription.refine.start_intervals.flare", sv.flare),
            ("$.transcription.refine.start_intervals.derotation", sv.derotation),
            ("$.transcription.refine.start_intervals.braking", sv.braking),
        ] {
            if !(1..=100_000).contains(&n) {
                return fail(at, format!("{n} intervals: expected 1 to 100000"));
            }
        }
        let fr = &self.transcription.fractions;
        for (at, f) in [
            ("$.transcription.fractions.glide", &fr.glide),
            ("$.transcription.fractions.flare", &fr.flare),
            ("$.transcription.fractions.derotation", &fr.derotation),
            ("$.transcription.fractions.braking", &fr.braking),
        ] {
            if let Some(f) = f {
                if f.is_empty() || f.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                    return fail(at, "expected a non-empty list of positive numbers".into());
                }
            }
        }
        Ok(())
    }

    /// The shooting baseline's settings.
    fn check_shooting(&self) -> Checked {
        let sh = &self.shooting;
        for (at, v) in [
            ("$.shooting.penalty", sh.penalty),
            ("$.shooting.local_tol", sh.local_tol),
            ("$.shooting.fd_step", sh.fd_step),
            ("$.shooting.guidance_dt_s", sh.guidance_dt_s),
            ("$.shooting.control_dt_s", sh.control_dt_s),
            ("$.shooting.landing_dt_s", sh.landing_dt_s),
            ("$.shooting.actuator_tau_s", sh.actuator_tau_s),
            ("$.shooting.gains_max[0]", sh.gains_max[0]),
            ("$.shooting.gains_max[1]", sh.gains_max[1]),
            ("$.shooting.gains_max[2]", sh.gains_max[2]),
        ] {
            pos(at, v)?;
        }
        if sh.fd_step >= 0.1 {
            return fail(
                "$.shooting.fd_step",
                format!("{} must be below 0.1 (a unit-box step)", shown(sh.fd_step)),
            );
        }
        if sh.particles == 0 {
            return fail("$.shooting.particles", "must be at least 1".into());
        }
        if !(2..=500).contains(&sh.landing_knots) {
            return fail("$.shooting.landing_knots", format!("{}: expected 2 to 500", sh.landing_knots));
        }
        if sh.local_max_iter < 0 {
            return fail("$.shooting.local_max_iter", "must be non-negative".into());
        }
        rng("$.shooting.gamma0_range_deg", sh.gamma0_range_deg)?;
        rng("$.shooting.landing_time_range_s", sh.landing_time_range_s)?;
        if sh.landing_time_range_s[0] <= 0.0 {
            return fail("$.shooting.landing_time_range_s", "the shortest duration must be positive".into());
        }
        Ok(())
    }

    /// IPOPT's settings.
    fn check_solver(&self) -> Checked {
        if self.solver.max_iter < 0 {
            return fail("$.solver.max_iter", "must be non-negative".into());
        }
        if !(0..=7).contains(&self.solver.mumps_pivot_order) || self.solver.mumps_pivot_order == 1 {
            return fail(
                "$.solver.mumps_pivot_order",
                format!("{}: expected 0, 2, 3, 4, 5, 6 or 7", self.solver.mumps_pivot_order),
            );
        }
        let strategy = self.solver.mumps_ordering_strategy;
        if !(0..=3).contains(&strategy) {
            return fail("$.solver.mumps_ordering_strategy", format!("{strategy}: expected 0, 1, 2 or 3"));
        }
        if strategy == 3 && self.solver.mumps_pivot_order != 2 {
            return fail(
                "$.solver.mumps_ordering_strategy",
                "3 (constrained ordering) needs mumps_pivot_order 2 (AMF)".into(),
            );
        }
        if self.solver.iteration_budget == 0 {
            return fail("$.solver.iteration_budget", "must be at least 1".into());
        }
        if let Some(t) = self.solver.max_wall_time_s {
            pos("$.solver.max_wall_time_s", t)?;
        }
        Ok(())
    }

    /// The initial Mach number against the data's edge, the runway and the
    /// wind.
    fn check_environment(&self) -> Checked {
        let l = &self.limits;
        let dt = self.environment.temperature_offset_k;
        if !(dt.is_finite() && dt.abs() <= 60.0) {
            return fail(
                "$.environment.temperature_offset_k",
                format!("{} K: expected -60 to 60 K from the ISA", shown(dt)),
            );
        }
        // The initial Mach number must lie inside the aerodynamic database
        // (`limits.mach_max` is its edge by default): the guess law would
        // otherwise fly outside the data from the first step.
        if self.initial.mach > l.mach_max {
            return fail(
                "$.initial.mach",
                format!(
                    "{} lies above limits.mach_max = {} (the aerodynamic database's edge)",
                    self.initial.mach, l.mach_max
                ),
            );
        }
        // The ISA troposphere of docs/model.md: below -500 m or above the
        // initial altitude the runway is outside the model or the flight.
        let rw = self.environment.runway_elevation_m;
        if !(rw.is_finite() && (-500.0..=10_000.0).contains(&rw)) {
            return fail(
                "$.environment.runway_elevation_m",
                format!("{} m: expected -500 to 10000 m (the atmosphere model's troposphere)", shown(rw)),
            );
        }
        let w = &self.environment.wind;
        if !(w.headwind_mps.is_finite() && w.headwind_mps.abs() <= 50.0) {
            return fail(
                "$.environment.wind.headwind_mps",
                format!("{} m/s: expected -50 to 50 m/s (negative: a tailwind)", shown(w.headwind_mps)),
            );
        }
        if let Some(sh) = &w.shear {
            let h = sh.reference_height_m;
            if !(h.is_finite() && (0.5..=1000.0).contains(&h)) {
                return fail(
                    "$.environment.wind.shear.reference_height_m",
                    format!("{} m: expected 0.5 to 1000 m", shown(h)),
                );
            }
            let z0 = sh.roughness_m;
            if !(z0.is_finite() && z0 > 0.0 && z0 < 0.1 * h) {
                return fail(
                    "$.environment.wind.shear.roughness_m",
                    format!(
                        "{} m: expected above 0 and below a tenth of the reference height ({} m)",
                        shown(z0),
                        shown(h)
                    ),
                );
            }
            let p = sh.exponent;
            if !(p.is_finite() && p > 0.0 && p <= 1.0) {
                return fail(
                    "$.environment.wind.shear.exponent",
                    format!("{}: expected above 0, at most 1", shown(p)),
                );
            }
        }
        Ok(())
    }

    /// The NLP's size.
    fn check_size(&self) -> Checked {
        let r = &self.transcription.refine;
        let (iv, sv) = (&self.transcription.intervals, &r.start_intervals);
        // The NLP's size is bounded before anything is allocated: about
        // 18 kB per interval (measured: 400 000 intervals took 7 GB), so the
        // default 20 000 is ~0.4 GB; raise `refine.max_intervals` to allow
        // more, up to the hard limit.
        if r.max_intervals > MAX_INTERVALS_HARD {
            return fail(
                "$.transcription.refine.max_intervals",
                format!("{}: at most {MAX_INTERVALS_HARD} (about 18 GB)", r.max_intervals),
            );
        }
        let fixed: usize = [iv.glide, iv.flare, iv.derotation, iv.braking].iter().sum();
        if fixed > r.max_intervals {
            return fail(
                "$.transcription.intervals",
                format!(
                    "{fixed} intervals in all exceed transcription.refine.max_intervals = {} (the size limit; \
                     raise it to allow a larger NLP)",
                    r.max_intervals
                ),
            );
        }
        let start: usize = [sv.glide, sv.flare, sv.derotation, sv.braking].iter().sum();
        if r.max_intervals < start {
            return fail(
                "$.transcription.refine.max_intervals",
                format!("{} is below the start mesh's {start} intervals", r.max_intervals),
            );
        }
        Ok(())
    }

    /// A landing's touchdown state and the descent's start deflections
    /// against the limits (the surfaces' once they are resolved).
    fn check_starts(&self) -> Checked {
        let l = &self.limits;
        let ld = &self.landing.touchdown;
        // The touchdown state starts a landing problem only; it is judged by
        // the touchdown box, as a descent's touchdown is.
        let landing = if self.mode == Mode::Landing {
            vec![
                ("$.landing.touchdown.theta_deg", ld.theta_deg, Some(l.touchdown.theta_range_deg)),
                ("$.landing.touchdown.elevon_deg", ld.elevon_deg, l.elevon_range_deg),
                ("$.landing.touchdown.bodyflap_deg", ld.bodyflap_deg, l.bodyflap_range_deg),
                ("$.landing.touchdown.vz_mps", ld.vz_mps, Some(l.touchdown.vz_range_mps)),
                ("$.landing.touchdown.vx_mps", ld.vx_mps, Some([0.0, l.touchdown.vx_max_mps])),
            ]
        } else {
            Vec::new()
        };
        for (at, v, range) in landing {
            if !v.is_finite() {
                return fail(at, format!("{} must be a finite number", shown(v)));
            }
            // The vehicle rolls forward at touchdown: zero is not a landing.
            if at == "$.landing.touchdown.vx_mps" && v <= 0.0 {
                return fail(at, format!("{} must be positive", shown(v)));
            }
            if let Some([lo, hi]) = range.filter(|[lo, hi]| !(*lo..=*hi).contains(&v)) {
                return fail(at, format!("{} lies outside its limit range [{lo}, {hi}]", shown(v)));
            }
        }
        for (at, v, range) in [
            ("$.initial.elevon_deg", self.initial.elevon_deg, l.elevon_range_deg),
            ("$.initial.bodyflap_deg", self.initial.bodyflap_deg, l.bodyflap_range_deg),
        ] {
            let Some(v) = v else { continue };
            if !v.is_finite() {
                return fail(at, format!("{} must be a finite number", shown(v)));
            }
            if let Some([lo, hi]) = range.filter(|[lo, hi]| !(*lo..=*hi).contains(&v)) {
                return fail(at, format!("{} lies outside its limit range [{lo}, {hi}]", shown(v)));
            }
        }
        Ok(())
    }
}

/// A check's outcome: the JSON path and the reason of the first failure.
type Checked = Result<(), (String, String)>;

fn fail(at: &str, reason: String) -> Checked {
    Err((at.to_string(), reason))
}

/// `v` is a positive number.
fn pos(at: &str, v: f64) -> Checked {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        fail(at, format!("{} must be a positive number", shown(v)))
    }
}

/// `r` is a finite range, its lower bound below its upper.
fn rng(at: &str, r: [f64; 2]) -> Checked {
    if range_ok(r) {
        Ok(())
    } else {
        fail(
            at,
            format!("[{}, {}] must be finite with the lower bound below the upper", shown(r[0]), shown(r[1])),
        )
    }
}

impl Problem {
    /// Landing gear down in phase `kind` (its drag increment applies): never
    /// in the glide, in the flare when `descent.gear_down_in_flare`, on the
    /// runway unless `landing.gear_drag` is false.
    pub fn gear_down(&self, kind: PhaseKind) -> bool {
        match kind {
            PhaseKind::Glide => false,
            PhaseKind::Flare => self.file.descent.gear_down_in_flare,
            PhaseKind::Derotation | PhaseKind::Braking => self.model.gear_drag,
        }
    }

    /// The problem as results echo it (`$.problem`): every default filled in
    /// and the aerodynamic database named by its absolute path, which the
    /// results writer makes relative to the results file.
    pub fn echo(&self) -> serde_json::Value {
        serde_json::to_value(self.file_with_absolute_aero()).unwrap_or_default()
    }

    /// The file, its aerodynamic database named by its absolute path (a
    /// copy that reads the same database from any directory).
    pub fn file_with_absolute_aero(&self) -> ProblemFile {
        let mut file = self.file.clone();
        if let AeroSource::File(rel) = &file.aero {
            let p = crate::io::parent_dir(&self.path).join(rel);
            file.aero = AeroSource::File(std::fs::canonicalize(&p).unwrap_or(p).display().to_string());
        }
        file
    }

    /// Every file this problem reads: the problem file and its aerodynamic
    /// database (outputs must not replace them).
    pub fn input_files(&self) -> Vec<PathBuf> {
        let mut files = vec![self.path.clone()];
        if let AeroSource::File(rel) = &self.file.aero {
            files.push(crate::io::parent_dir(&self.path).join(rel));
        }
        files
    }

    /// Reads, parses, validates and resolves a problem file.
    pub fn load(path: &Path) -> Result<Problem, InputError> {
        let name = path.display().to_string();
        let text = crate::io::read_bounded(path, crate::io::MAX_INPUT_BYTES).map_err(|e| InputError {
            file: name.clone(),
            at: "$".into(),
            reason: format!("cannot read: {e}"),
        })?;
        let file = ProblemFile::parse(&text, &name)?;
        Problem::from_file(file, path)
    }

    /// Resolves a parsed file; `path` locates relative aero paths.
    pub fn from_file(file: ProblemFile, path: &Path) -> Result<Problem, InputError> {
        let name = path.display().to_string();
        let aero = match &file.aero {
            AeroSource::File(rel) => {
                let base = path.parent().unwrap_or(Path::new("."));
                let p = base.join(rel);
                let err = |reason: String| InputError { file: name.clone(), at: "$.aero".into(), reason };
                let text = crate::io::read_text(&p).map_err(|e| err(e.to_string()))?;
                let tables = Tables::parse(&text, &p).map_err(|e| err(e.to_string()))?;
                Aero::Tables(Box::new(tables))
            }
            AeroSource::Polynomial { polynomial } => Aero::Polynomial(polynomial.clone()),
        };
        let db = match &file.aero {
            AeroSource::File(rel) => format!("the aerodynamic database {rel}"),
            AeroSource::Polynomial { .. } => "the polynomial model's vehicle_defaults".into(),
        };
        let bad = |at: String, reason: String| InputError { file: name.clone(), at, reason };
        let defaults = aero.vehicle_defaults();
        let (vehicle, mut sources) = file
            .vehicle
            .resolve_traced(&defaults)
            .map_err(|(f, r)| bad(format!("$.vehicle.{f}"), r.replace("the aerodynamic database", &db)))?;
        let mut file = file;
        let (surfaces, limit_sources) =
            resolve_limits(&mut file.limits, &aero, &db).map_err(|(at, r)| bad(at, r))?;
        sources.extend(limit_sources);
        file.check_starts().map_err(|(at, r)| bad(at, r))?;
        if file.mode == Mode::Landing {
            // The touchdown's angle of attack, against the air at the
            // touchdown's height.
            let s = file.landing.touchdown.airborne_state();
            let c = Jet::<0>::constant;
            use crate::model::dynamics::air_ix as a;
            let vx_air = file.environment.air_vx(c(s[a::VX]), c(s[a::Z])).v;
            let alpha = (s[a::THETA] - s[a::VZ].atan2(vx_air)).to_degrees();
            let min = file.limits.touchdown.alpha_min_deg;
            if alpha < min {
                return Err(bad(
                    "$.landing.touchdown".into(),
                    format!("its angle of attack {alpha:.4} deg lies below limits.touchdown.alpha_min_deg = {min}"),
                ));
            }
        }
        Ok(Problem {
            model: Model {
                vehicle,
                aero,
                env: file.environment,
                gear_drag: file.landing.gear_drag,
                surfaces,
                uncertainty: file.aero_factors,
                gust: Gust::CALM,
            },
            file,
            path: path.to_path_buf(),
            design: None,
            sources,
        })
    }
}

/// The default of `limits.alpha_deg`, deg: the thesis' range within the
/// Shuttle database's data, and the mission's limit for any database that
/// covers it.
pub const ALPHA_DEFAULT_DEG: [f64; 2] = [-10.0, 25.0];
/// The default of `limits.mach_max`.
pub const MACH_DEFAULT: f64 = 0.98;

/// Fills the limits whose defaults the database gives: each surface's
/// range (the database's travel within its tables' breakpoints) and rate;
/// and the default angle-of-attack range and Mach limit held within the
/// tables' data. Returns the surfaces and where each value came from; an
/// error names the limit and `db` when neither the problem nor the
/// database gives a value.
fn resolve_limits(
    l: &mut Limits,
    aero: &Aero,
    db: &str,
) -> Result<(SurfaceLimits, crate::model::vehicle::Provenance), (String, String)> {
    let defaults = aero.vehicle_defaults();
    let coverage = aero.surface_coverage_deg();
    let mut sources = Vec::new();
    let mut surface = |name: &'static str,
                       range: &mut Option<[f64; 2]>,
                       rate: &mut Option<f64>,
                       given: Option<SurfaceDefaults>,
                       data: Option<(f64, f64)>|
     -> Result<Surface, (String, String)> {
        let (range_field, rate_field) = match name {
            "elevon" => ("limits.elevon_range_deg", "limits.elevon_rate_degps"),
            _ => ("limits.bodyflap_range_deg", "limits.bodyflap_rate_degps"),
        };
        let missing = |what: &str| {
            (
                format!("$.{}", if what == "travel_deg" { range_field } else { rate_field }),
                format!("not set, and {db} gives no vehicle_defaults.surfaces.{name}.{what}"),
            )
        };
        let r = match (*range, given) {
            (Some(r), _) => {
                sources.push((range_field, Source::Problem));
                r
            }
            (None, Some(g)) => {
                let r = match data {
                    Some((lo, hi)) => [g.travel_deg[0].max(lo), g.travel_deg[1].min(hi)],
                    None => g.travel_deg,
                };
                if !range_ok(r) {
                    return Err((
                        format!("$.{range_field}"),
                        format!(
                            "not set, and {db}'s travel [{}, {}] deg and its tables' breakpoints {:?} do not overlap",
                            g.travel_deg[0], g.travel_deg[1], data
                        ),
                    ));
                }
                let source = if r == g.travel_deg {
                    Source::Database
                } else {
                    Source::Within("its tables' breakpoints")
                };
                sources.push((range_field, source));
                r
            }
            (None, None) => return Err(missing("travel_deg")),
        };
        let rt = match (*rate, given) {
            (Some(v), _) => {
                sources.push((rate_field, Source::Problem));
                v
            }
            (None, Some(g)) if g.rate_degps.is_finite() && g.rate_degps > 0.0 => {
                sources.push((rate_field, Source::Database));
                g.rate_degps
            }
            _ => return Err(missing("rate_degps")),
        };
        *range = Some(r);
        *rate = Some(rt);
        Ok(Surface { range_deg: r, rate_degps: rt })
    };
    let elevon = surface(
        "elevon",
        &mut l.elevon_range_deg,
        &mut l.elevon_rate_degps,
        defaults.elevon,
        coverage.map(|c| c[0]),
    )?;
    let bodyflap = surface(
        "bodyflap",
        &mut l.bodyflap_range_deg,
        &mut l.bodyflap_rate_degps,
        defaults.bodyflap,
        coverage.map(|c| c[1]),
    )?;
    // The default angle of attack and Mach limits never lie outside the
    // data: beyond it no solution verifies.
    if let Some((alpha, mach)) = aero.data_range() {
        let (lo, hi) = (alpha[0].to_degrees(), alpha[1].to_degrees());
        if l.alpha_deg == ALPHA_DEFAULT_DEG && (lo > l.alpha_deg[0] || hi < l.alpha_deg[1]) {
            l.alpha_deg = [l.alpha_deg[0].max(lo), l.alpha_deg[1].min(hi)];
            sources.push(("limits.alpha_deg", Source::Within("the data's angles of attack (default)")));
        }
        if l.mach_max == MACH_DEFAULT && mach < l.mach_max {
            l.mach_max = mach;
            sources.push(("limits.mach_max", Source::Within("the data's Mach numbers (default)")));
        }
    }
    Ok((SurfaceLimits { elevon, bodyflap }, sources))
}
