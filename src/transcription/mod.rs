//! Direct collocation: turns phases of an optimal-control problem into one
//! sparse NLP.
//!
//! A phase's physics enters through a [`PointModel`]: at every collocation
//! point it maps `z = [x, u, p]` (states, controls, the phase's static
//! parameters) to the state derivatives `f`, the path outputs and the cost
//! integrand, written over [`Jet`]s. Inputs that enter nonlinearly are
//! seeded into the jets; the others enter linearly (dynamics) or as a
//! diagonal quadratic (cost) and are declared as such, so their derivatives
//! are constants the transcription adds without jets.
//!
//! Schemes (phase duration `T`, interval fractions `tau_k`, `h_k = T tau_k`):
//!
//! **Hermite-Simpson, separated form** (default). Points are the nodes and
//! the interval midpoints; states and controls are variables at all of
//! them. Per interval `k` with midpoint `m`:
//! ```text
//! x_{k+1} - x_k - h_k/6 (f_k + 4 f_m + f_{k+1}) = 0          (Simpson)
//! x_m - (x_k + x_{k+1})/2 - h_k/8 (f_k - f_{k+1}) = 0        (Hermite)
//! ```
//! and the integral cost is Simpson's rule on the same points.
//!
//! **Trapezoidal.** Points are the nodes only:
//! `x_{k+1} - x_k - h_k/2 (f_k + f_{k+1}) = 0`, trapezoidal cost.
//!
//! **Interpolant rows** (Hermite-Simpson, states in
//! [`PhaseSpec::hull_states`]). The state between two nodes is the cubic
//! with the node values and slopes `h_k f`; its Bernstein coefficients are
//! `x_k`, `x_k + h_k f_k / 3`, `x_{k+1} - h_k f_{k+1} / 3` and `x_{k+1}`,
//! and it lies in their convex hull. Bounding the two inner ones keeps the
//! whole cubic within the state's bounds, not only its points (except in
//! the first interval of a state fixed at the phase's start, whose rows
//! are free: see [`phase`]).
//!
//! Every defect row of state `i` is divided by that state's scale, path rows
//! by their scales, and variables are scaled (NLP value = physical /
//! scale), so IPOPT sees numbers of order one.

pub mod phase;
pub mod trajectory;
pub mod verify;

pub use crate::io::problem::Scheme;
use crate::model::jet::Jet;

/// Why a transcription could not be assembled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TranscriptionError {
    /// A phase could not be built.
    #[error(transparent)]
    Phase(#[from] phase::PhaseError),
    /// The phases do not occupy consecutive variables and rows.
    #[error("phase {0} is not laid out contiguously")]
    NotContiguous(String),
    /// An endpoint block names variables that do not exist.
    #[error("block {0} has invalid variables")]
    Block(String),
}

/// The largest number of `z` entries a point model may have.
pub const MAX_Z: usize = 20;

impl Scheme {
    /// Collocation points for `n` intervals.
    pub fn points(self, n: usize) -> usize {
        match self {
            Scheme::HermiteSimpson => 2 * n + 1,
            Scheme::Trapezoidal => n + 1,
        }
    }

    /// Point index of node `k`.
    pub fn node(self, k: usize) -> usize {
        match self {
            Scheme::HermiteSimpson => 2 * k,
            Scheme::Trapezoidal => k,
        }
    }
}

/// Where one phase's variables and rows sit in the NLP, and how many there
/// are: the one place the sizes of a transcribed phase are computed.
///
/// Variables `[T, z_0, ..., z_{P-1}]`, `z_p = (x_p, u_p)` at collocation
/// point `p`; rows: the defects interval by interval (Hermite-Simpson: the
/// `nx` Simpson rows, then the `nx` Hermite rows), then the path rows point
/// by point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PhaseLayout {
    /// Scheme.
    pub scheme: Scheme,
    /// Intervals.
    pub intervals: usize,
    /// States per point.
    pub nx: usize,
    /// Controls per point.
    pub nu: usize,
    /// Path outputs per point.
    pub n_path: usize,
    /// First variable (the duration), assigned by [`place`].
    pub var0: usize,
    /// First row, assigned by [`place`].
    pub row0: usize,
    /// States whose interpolant is held within its bounds
    /// ([`PhaseSpec::hull_states`]; Hermite-Simpson only).
    pub hull: usize,
}

impl PhaseLayout {
    /// The layout of a phase of `model` on `intervals` intervals, placed at
    /// the origin until [`place`] moves it.
    pub fn of<M: PointModel>(scheme: Scheme, intervals: usize, model: &M) -> Self {
        PhaseLayout {
            scheme,
            intervals,
            nx: model.nx(),
            nu: model.nu(),
            n_path: model.n_path(),
            var0: 0,
            row0: 0,
            hull: 0,
        }
    }

    /// [`PhaseLayout::of`] with the interpolant rows `spec` asks for.
    pub fn for_spec<M: PointModel>(spec: &PhaseSpec, model: &M) -> Self {
        PhaseLayout { hull: spec.hull_count(), ..Self::of(spec.method, spec.intervals(), model) }
    }

    /// Collocation points.
    pub fn points(&self) -> usize {
        self.scheme.points(self.intervals)
    }

    /// Variables: the duration and the states and controls at every point.
    pub fn n_vars(&self) -> usize {
        1 + self.points() * (self.nx + self.nu)
    }

    /// Defect rows.
    pub fn n_defects(&self) -> usize {
        match self.scheme {
            Scheme::HermiteSimpson => 2 * self.nx * self.intervals,
            Scheme::Trapezoidal => self.nx * self.intervals,
        }
    }

    /// All rows: defects, path rows, then the interpolant rows.
    pub fn n_rows(&self) -> usize {
        self.n_defects() + self.points() * self.n_path + 2 * self.hull * self.intervals
    }

    /// Global row of interpolant row `side` (0: after the interval's start,
    /// 1: before its end) of hull state `h` on interval `k`.
    pub fn hull_row(&self, k: usize, h: usize, side: usize) -> usize {
        self.row0 + self.n_defects() + self.points() * self.n_path + 2 * (k * self.hull + h) + side
    }

    /// Global variable of state or control `c` (`c < nx + nu`) at point `p`.
    pub fn z_var(&self, p: usize, c: usize) -> usize {
        self.var0 + 1 + p * (self.nx + self.nu) + c
    }

    /// Global row of path output `j` at point `p`.
    pub fn path_row(&self, p: usize, j: usize) -> usize {
        self.row0 + self.n_defects() + p * self.n_path + j
    }
}

/// Places consecutive phases one after another (variables and rows from 0)
/// and returns the totals `(variables, rows)`.
pub fn place(layouts: &mut [PhaseLayout]) -> (usize, usize) {
    let (mut v, mut r) = (0, 0);
    for l in layouts {
        l.var0 = v;
        l.row0 = r;
        v += l.n_vars();
        r += l.n_rows();
    }
    (v, r)
}

/// The physics of a phase at one collocation point.
///
/// `z = [x (nx), u (nu), p (n_params)]`. [`PointModel::eval`] must compute
/// the *complete* values of all outputs; derivatives are taken from the jets
/// for the seeded entries ([`PointModel::jet_inputs`]) and from the declared
/// constant terms for the others.
pub trait PointModel: Send + Sync {
    /// State count.
    fn nx(&self) -> usize;
    /// Control count.
    fn nu(&self) -> usize;
    /// Static parameters this phase sees.
    fn n_params(&self) -> usize {
        0
    }
    /// Path outputs per point.
    fn n_path(&self) -> usize;
    /// Entries of `z` seeded into the jet slots, in slot order.
    fn jet_inputs(&self) -> &[usize];
    /// `(state row, z index, coefficient)`: constant `d f_row / d z_index`
    /// for entries outside [`PointModel::jet_inputs`].
    fn linear_rhs(&self) -> &[(usize, usize, f64)] {
        &[]
    }
    /// `(z index, weight)`: the integrand contains `weight * z_index^2` for
    /// entries outside [`PointModel::jet_inputs`].
    fn quadratic_cost(&self) -> &[(usize, f64)] {
        &[]
    }
    /// `(path output, z index, coefficient)`: constant `d path / d z_index`
    /// for entries outside [`PointModel::jet_inputs`] (an elastic slack).
    fn linear_path(&self) -> &[(usize, usize, f64)] {
        &[]
    }
    /// Evaluates `f` (nx) and the path outputs, returns the cost integrand.
    fn eval<const N: usize>(&self, z: &[Jet<N>], f: &mut [Jet<N>], path: &mut [Jet<N>]) -> Jet<N>;
}

/// Bounds as (lower, upper) pairs.
pub type Range = (f64, f64);

/// Everything the transcription needs to know about one phase, in physical
/// units (SI, rad).
#[derive(Debug, Clone)]
pub struct PhaseSpec {
    /// Name (for results and diagnostics).
    pub name: String,
    /// Scheme.
    pub method: Scheme,
    /// Interval fractions of the phase duration (sum 1).
    pub fractions: Vec<f64>,
    /// State scales (also the defect scales).
    pub state_scale: Vec<f64>,
    /// Control scales.
    pub control_scale: Vec<f64>,
    /// State names (diagnostics).
    pub state_names: Vec<String>,
    /// Control names (diagnostics).
    pub control_names: Vec<String>,
    /// Path output names (diagnostics).
    pub path_names: Vec<String>,
    /// Duration bounds, s.
    pub duration: Range,
    /// Duration scale, s.
    pub duration_scale: f64,
    /// State bounds at every point.
    pub state_bounds: Vec<Range>,
    /// State bounds at the first node (intersected with the above by the caller).
    pub initial_bounds: Vec<Range>,
    /// State bounds at the last node.
    pub final_bounds: Vec<Range>,
    /// Control bounds at every point.
    pub control_bounds: Vec<Range>,
    /// Path-output bounds.
    pub path_bounds: Vec<Range>,
    /// Path-output scales.
    pub path_scale: Vec<f64>,
    /// Factor on the integral cost in the objective.
    pub cost_weight: f64,
    /// States whose Hermite-Simpson interpolant (not only its points) is
    /// held within `state_bounds` (see [`phase`]).
    pub hull_states: Vec<usize>,
    /// Those of `hull_states` whose first interval's rows are left free
    /// when the state is fixed at the phase's start (see [`phase`]).
    pub hull_free_start: Vec<usize>,
}

impl PhaseSpec {
    /// Uniform fractions for `n` intervals.
    pub fn uniform(n: usize) -> Vec<f64> {
        vec![1.0 / n as f64; n]
    }

    /// Number of intervals.
    pub fn intervals(&self) -> usize {
        self.fractions.len()
    }

    /// States with interpolant rows: [`PhaseSpec::hull_states`] under
    /// Hermite-Simpson, none under the trapezoidal scheme.
    pub fn hull_count(&self) -> usize {
        if self.method == Scheme::HermiteSimpson {
            self.hull_states.len()
        } else {
            0
        }
    }
}

/// Normalised times of the points of a phase (0 at the start, 1 at the end).
pub fn point_times(method: Scheme, fractions: &[f64]) -> Vec<f64> {
    let mut t = vec![0.0];
    let mut acc = 0.0;
    for &f in fractions {
        if method == Scheme::HermiteSimpson {
            t.push(acc + 0.5 * f);
        }
        acc += f;
        t.push(acc);
    }
    // Remove the rounding of the running sum at the end.
    if let Some(last) = t.last_mut() {
        *last = 1.0;
    }
    t
}
