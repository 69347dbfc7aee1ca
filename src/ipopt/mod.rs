//! The only `unsafe` code of the crate: IPOPT's C interface (bindgen output
//! in `sys`), one trampoline per callback, and a safe [`Solver`] over any
//! [`Nlp`].
//!
//! Guarantees of the safe API:
//! - A panic inside an [`Nlp`] callback or the iteration sink never crosses
//!   the FFI boundary: it is caught, IPOPT is told to stop, and the solve
//!   returns [`SolveError::Panic`] with the panic message.
//! - An evaluation error returns "false" to IPOPT, which cuts the step back.
//! - Debian's Ipopt 3.11.9 with MUMPS is not thread-safe (two concurrent
//!   solves in one process crash), so every solve holds a process-wide lock:
//!   solves from several threads are serialised, never concurrent.
//! - The outcome of a solve is data ([`Status`], the results files' own
//!   status type); its options are the problem file's `solver` settings
//!   ([`Options`]). Only set-up failures and
//!   caught panics are errors.

#![allow(unsafe_code)]

pub mod mumps;

mod sys {
    #![allow(
        non_camel_case_types,
        non_snake_case,
        non_upper_case_globals,
        dead_code,
        missing_docs,
        clippy::undocumented_unsafe_blocks
    )]
    include!(concat!(env!("OUT_DIR"), "/ipopt_sys.rs"));
}

pub use crate::io::problem::{HessianMode, MuStrategy, OptionValue, SolverSpec as Options};
pub use crate::io::results::{CpuTimes, IpoptCode, Status, Stop};
use crate::nlp::{max_violation, EvalError, Nlp};
use std::ffi::CString;
use std::os::raw::{c_int, c_void};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// Serialises every IPOPT solve of this process (see the module docs).
static SOLVE_LOCK: Mutex<()> = Mutex::new(());

/// One IPOPT iteration, as the intermediate callback reports it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iteration {
    /// Iteration number.
    pub iter: i32,
    /// True in the restoration phase.
    pub restoration: bool,
    /// Objective (unscaled).
    pub objective: f64,
    /// Primal infeasibility (of IPOPT's internal, scaled problem).
    pub inf_pr: f64,
    /// Dual infeasibility.
    pub inf_du: f64,
    /// Barrier parameter.
    pub mu: f64,
    /// Step norm.
    pub d_norm: f64,
    /// Hessian regularisation.
    pub regularization: f64,
    /// Dual step size.
    pub alpha_du: f64,
    /// Primal step size.
    pub alpha_pr: f64,
    /// Line-search trials.
    pub ls_trials: i32,
}

/// What the iteration sink tells the solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Go on iterating.
    Continue,
    /// Stop now (the solve ends with [`IpoptCode::UserRequestedStop`]).
    Stop,
}

/// Receives the iteration log and may stop the solve.
pub trait IterationSink {
    /// Called once per IPOPT iteration.
    fn iteration(&mut self, it: &Iteration) -> Flow;
}

/// A sink that discards the log.
#[derive(Debug, Default, Clone, Copy)]
pub struct Quiet;

impl IterationSink for Quiet {
    fn iteration(&mut self, _it: &Iteration) -> Flow {
        Flow::Continue
    }
}

impl<F: FnMut(&Iteration) -> Flow> IterationSink for F {
    fn iteration(&mut self, it: &Iteration) -> Flow {
        self(it)
    }
}

/// How often each callback ran.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct EvalCounts {
    /// Objective evaluations.
    pub objective: u64,
    /// Gradient evaluations.
    pub gradient: u64,
    /// Constraint evaluations.
    pub constraints: u64,
    /// Jacobian evaluations.
    pub jacobian: u64,
    /// Hessian evaluations.
    pub hessian: u64,
    /// Evaluations that returned an error (IPOPT backed off).
    pub failed: u64,
}

/// Everything a solve produced.
#[derive(Debug, Clone, PartialEq)]
pub struct SolveReport {
    /// How IPOPT ended.
    pub status: Status,
    /// Final point.
    pub x: Vec<f64>,
    /// Constraint values at `x`.
    pub g: Vec<f64>,
    /// Constraint multipliers.
    pub lambda: Vec<f64>,
    /// Lower-bound multipliers.
    pub z_lower: Vec<f64>,
    /// Upper-bound multipliers.
    pub z_upper: Vec<f64>,
    /// Objective at `x`.
    pub objective: f64,
    /// Worst bound violation of `x` and `g(x)`, in the NLP's units.
    pub constraint_violation: f64,
    /// IPOPT iterations.
    pub iterations: i32,
    /// Wall time of `IpoptSolve`, seconds.
    pub wall_time_s: f64,
    /// Wall time spent inside our callbacks, seconds.
    pub eval_time_s: f64,
    /// Callback counts.
    pub counts: EvalCounts,
    /// The last message of a failed evaluation, if any.
    pub last_eval_error: Option<String>,
    /// Iterations whose step needed a Hessian regularisation (IPOPT's
    /// inertia correction: the KKT matrix was factorised again).
    pub regularized_iterations: i32,
    /// With [`Options::linear_stats`]: the linear solver's work.
    pub linear: Option<LinearStats>,
}

impl SolveReport {
    /// Counts the work of another attempt at the same NLP in this one:
    /// iterations, regularisations, factorisations and time (the largest
    /// factor is the larger of the two).
    pub fn add_work(&mut self, other: &SolveReport) {
        self.iterations += other.iterations;
        self.regularized_iterations += other.regularized_iterations;
        self.wall_time_s += other.wall_time_s;
        self.eval_time_s += other.eval_time_s;
        self.linear = match (self.linear, other.linear) {
            (Some(a), Some(b)) => Some(LinearStats {
                factorizations: a.factorizations + b.factorizations,
                factor_reals: a.factor_reals.max(b.factor_reals),
                cpu: a.cpu.plus(b.cpu),
            }),
            (a, b) => a.or(b),
        };
    }
}

/// What MUMPS did during one solve, and where IPOPT's time went, as
/// IPOPT's detailed journal reports them.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LinearStats {
    /// Numerical factorisations of the KKT matrix.
    pub factorizations: u64,
    /// Largest number of reals MUMPS held for a factor (its INFO(9)).
    pub factor_reals: u64,
    /// IPOPT's timing statistics.
    pub cpu: CpuTimes,
}

impl LinearStats {
    /// Reads IPOPT's journal at `file_print_level` 6 with
    /// `print_timing_statistics`: MUMPS prints its factor size once per
    /// numerical factorisation, IPOPT its timers at the end.
    fn read(path: &std::path::Path) -> std::io::Result<LinearStats> {
        use std::io::BufRead;
        const KEY: &str = "Number of doubles for MUMPS to hold factorization";
        let mut stats = LinearStats::default();
        for line in std::io::BufReader::new(std::fs::File::open(path)?).lines() {
            let line = line?;
            if line.starts_with(KEY) {
                stats.factorizations += 1;
                let reals = line.rsplit('=').next().and_then(|v| v.trim().parse().ok()).unwrap_or(0);
                stats.factor_reals = stats.factor_reals.max(reals);
            } else if let Some((name, cpu)) = timer(&line) {
                match name {
                    "OverallAlgorithm" => stats.cpu.total_s = cpu,
                    "ComputeSearchDirection" => stats.cpu.search_direction_s = cpu,
                    "Function Evaluations" => stats.cpu.evaluations_s = cpu,
                    _ => {}
                }
            }
        }
        Ok(stats)
    }
}

/// A line of IPOPT's timing statistics, `Name.....:  1.234 (sys: … wall: …)`:
/// the timer's name and its CPU seconds.
fn timer(line: &str) -> Option<(&str, f64)> {
    let (name, rest) = line.split_once(':')?;
    let name = name.trim().trim_end_matches('.');
    let cpu = rest.split_whitespace().next()?.parse().ok()?;
    rest.contains("wall:").then_some((name, cpu))
}

/// A journal file of its own for each solve of this process.
fn journal_path() -> std::path::PathBuf {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    std::env::temp_dir().join(format!("touchdown-ipopt-{}-{k}.log", std::process::id()))
}

/// Why a solve could not be run (outcomes of a run are [`Status`]es).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// A callback panicked; IPOPT was stopped.
    #[error("a callback panicked: {message}")]
    Panic {
        /// The panic payload, when it was a string.
        message: String,
    },
    /// IPOPT rejected an option.
    #[error("IPOPT rejected option `{name}` = {value}")]
    InvalidOption {
        /// Option name.
        name: String,
        /// Value as given.
        value: String,
    },
    /// IPOPT refused its options when the solve began (it accepts an
    /// option's value when it is set and checks it only then).
    #[error("IPOPT refused its options at the start of the solve ({0})")]
    RefusedAtStart(String),
    /// The problem's sizes or structure do not fit together.
    #[error("invalid problem: {0}")]
    InvalidProblem(String),
    /// IPOPT could not create the problem.
    #[error("IPOPT could not create the problem")]
    CreateFailed,
}

/// Per-solve state behind IPOPT's user-data pointer.
struct Context<'a, P: Nlp> {
    nlp: &'a mut P,
    sink: &'a mut dyn IterationSink,
    jac: Vec<(c_int, c_int)>,
    hess: Vec<(c_int, c_int)>,
    panic: Option<String>,
    counts: EvalCounts,
    eval_time: Duration,
    iterations: i32,
    regularized: i32,
    last_error: Option<String>,
    started: Instant,
    max_wall: Option<f64>,
    timed_out: bool,
}

impl<P: Nlp> Context<'_, P> {
    /// Runs one callback body with timing, error accounting and panic
    /// capture. Returns IPOPT's Bool.
    fn guarded(&mut self, body: impl FnOnce(&mut Self) -> Result<(), EvalError>) -> c_int {
        if self.panic.is_some() {
            return 0;
        }
        let t0 = Instant::now();
        let outcome = catch_unwind(AssertUnwindSafe(|| body(self)));
        self.eval_time += t0.elapsed();
        match outcome {
            Ok(Ok(())) => 1,
            Ok(Err(e)) => {
                self.counts.failed += 1;
                self.last_error = Some(e.0);
                0
            }
            Err(payload) => {
                self.panic = Some(panic_message(payload.as_ref()));
                0
            }
        }
    }
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "panic with a non-string payload".to_string()
    }
}

/// Recovers the context from IPOPT's user-data pointer.
///
/// # Safety
/// `user_data` must be the pointer [`Solver::solve`] passed to `IpoptSolve`,
/// which points to a live `Context<P>` for the whole duration of the call;
/// IPOPT calls back on the solving thread only, one callback at a time, so
/// the exclusive borrow is unique.
unsafe fn context<'a, P: Nlp>(user_data: sys::UserDataPtr) -> &'a mut Context<'a, P> {
    // SAFETY: guaranteed by the caller (see above).
    unsafe { &mut *(user_data as *mut Context<'a, P>) }
}

/// Builds a slice from IPOPT's pointer, empty for a null pointer or n = 0.
///
/// # Safety
/// A non-null `ptr` must point to `len` valid, initialised f64 values.
unsafe fn slice<'a>(ptr: *const f64, len: c_int) -> &'a [f64] {
    if ptr.is_null() || len <= 0 {
        &[]
    } else {
        // SAFETY: guaranteed by the caller.
        unsafe { std::slice::from_raw_parts(ptr, len as usize) }
    }
}

/// Mutable variant of [`slice`].
///
/// # Safety
/// A non-null `ptr` must point to `len` writable f64 values not aliased
/// elsewhere during the borrow.
unsafe fn slice_mut<'a>(ptr: *mut f64, len: c_int) -> &'a mut [f64] {
    if ptr.is_null() || len <= 0 {
        &mut []
    } else {
        // SAFETY: guaranteed by the caller.
        unsafe { std::slice::from_raw_parts_mut(ptr, len as usize) }
    }
}

/// Writes a sparsity pattern into IPOPT's index arrays; false (0) when the
/// counts disagree.
///
/// # Safety
/// Non-null `i_row` and `j_col` must each point to `nele` writable ints.
unsafe fn fill_structure(
    pairs: &[(c_int, c_int)],
    nele: c_int,
    i_row: *mut c_int,
    j_col: *mut c_int,
) -> c_int {
    if i_row.is_null() || j_col.is_null() || nele as usize != pairs.len() {
        return 0;
    }
    // SAFETY: guaranteed by the caller; the length was checked above.
    let (rows, cols) = unsafe {
        (
            std::slice::from_raw_parts_mut(i_row, pairs.len()),
            std::slice::from_raw_parts_mut(j_col, pairs.len()),
        )
    };
    for (k, &(r, c)) in pairs.iter().enumerate() {
        rows[k] = r;
        cols[k] = c;
    }
    1
}

extern "C" fn eval_f<P: Nlp>(
    n: c_int,
    x: *mut f64,
    new_x: c_int,
    obj: *mut f64,
    user_data: sys::UserDataPtr,
) -> c_int {
    // SAFETY: IPOPT passes back our user data, x of length n, and a valid
    // output pointer for the objective.
    let (ctx, x, obj) = unsafe { (context::<P>(user_data), slice(x, n), &mut *obj) };
    ctx.guarded(|c| {
        c.counts.objective += 1;
        *obj = c.nlp.objective(x, new_x != 0)?;
        Ok(())
    })
}

extern "C" fn eval_grad_f<P: Nlp>(
    n: c_int,
    x: *mut f64,
    new_x: c_int,
    grad: *mut f64,
    user_data: sys::UserDataPtr,
) -> c_int {
    // SAFETY: IPOPT passes our user data and two distinct arrays of length n.
    let (ctx, x, grad) = unsafe { (context::<P>(user_data), slice(x, n), slice_mut(grad, n)) };
    ctx.guarded(|c| {
        c.counts.gradient += 1;
        c.nlp.gradient(x, new_x != 0, grad)
    })
}

extern "C" fn eval_g<P: Nlp>(
    n: c_int,
    x: *mut f64,
    new_x: c_int,
    m: c_int,
    g: *mut f64,
    user_data: sys::UserDataPtr,
) -> c_int {
    // SAFETY: IPOPT passes our user data, x of length n and g of length m.
    let (ctx, x, g) = unsafe { (context::<P>(user_data), slice(x, n), slice_mut(g, m)) };
    ctx.guarded(|c| {
        c.counts.constraints += 1;
        c.nlp.constraints(x, new_x != 0, g)
    })
}

#[allow(clippy::too_many_arguments)]
extern "C" fn eval_jac_g<P: Nlp>(
    n: c_int,
    x: *mut f64,
    new_x: c_int,
    _m: c_int,
    nele: c_int,
    i_row: *mut c_int,
    j_col: *mut c_int,
    values: *mut f64,
    user_data: sys::UserDataPtr,
) -> c_int {
    // SAFETY: IPOPT passes back our user data.
    let ctx = unsafe { context::<P>(user_data) };
    if values.is_null() {
        // SAFETY: structure mode: IPOPT passes two index arrays of length nele.
        return unsafe { fill_structure(&ctx.jac, nele, i_row, j_col) };
    }
    // SAFETY: in value mode x has length n and values has length nele.
    let (x, values) = unsafe { (slice(x, n), slice_mut(values, nele)) };
    ctx.guarded(|c| {
        c.counts.jacobian += 1;
        c.nlp.jacobian_values(x, new_x != 0, values)
    })
}

#[allow(clippy::too_many_arguments)]
extern "C" fn eval_h<P: Nlp>(
    n: c_int,
    x: *mut f64,
    new_x: c_int,
    obj_factor: f64,
    m: c_int,
    lambda: *mut f64,
    _new_lambda: c_int,
    nele: c_int,
    i_row: *mut c_int,
    j_col: *mut c_int,
    values: *mut f64,
    user_data: sys::UserDataPtr,
) -> c_int {
    // SAFETY: IPOPT passes back our user data.
    let ctx = unsafe { context::<P>(user_data) };
    if values.is_null() {
        // SAFETY: structure mode: IPOPT passes two index arrays of length nele.
        return unsafe { fill_structure(&ctx.hess, nele, i_row, j_col) };
    }
    // SAFETY: value mode: x has length n, lambda length m, values length nele.
    let (x, lambda, values) = unsafe { (slice(x, n), slice(lambda, m), slice_mut(values, nele)) };
    ctx.guarded(|c| {
        c.counts.hessian += 1;
        c.nlp.hessian_values(x, new_x != 0, obj_factor, lambda, values)
    })
}

#[allow(clippy::too_many_arguments)]
extern "C" fn intermediate<P: Nlp>(
    alg_mod: c_int,
    iter_count: c_int,
    obj_value: f64,
    inf_pr: f64,
    inf_du: f64,
    mu: f64,
    d_norm: f64,
    regularization_size: f64,
    alpha_du: f64,
    alpha_pr: f64,
    ls_trials: c_int,
    user_data: sys::UserDataPtr,
) -> c_int {
    // SAFETY: IPOPT passes back our user data.
    let ctx = unsafe { context::<P>(user_data) };
    if ctx.panic.is_some() {
        return 0;
    }
    ctx.iterations = iter_count;
    mumps::iteration_ended(regularization_size > 0.0);
    if regularization_size > 0.0 {
        ctx.regularized += 1;
    }
    let it = Iteration {
        iter: iter_count,
        restoration: alg_mod == 1,
        objective: obj_value,
        inf_pr,
        inf_du,
        mu,
        d_norm,
        regularization: regularization_size,
        alpha_du,
        alpha_pr,
        ls_trials,
    };
    if let Some(limit) = ctx.max_wall {
        if ctx.started.elapsed().as_secs_f64() > limit {
            ctx.timed_out = true;
            return 0;
        }
    }
    let sink = &mut *ctx.sink;
    match catch_unwind(AssertUnwindSafe(|| sink.iteration(&it))) {
        Ok(Flow::Continue) => 1,
        Ok(Flow::Stop) => 0,
        Err(payload) => {
            ctx.panic = Some(panic_message(payload.as_ref()));
            0
        }
    }
}

/// Owns an `IpoptProblem` and frees it on drop.
struct Problem(sys::IpoptProblem);

impl Drop for Problem {
    fn drop(&mut self) {
        // SAFETY: the pointer came from CreateIpoptProblem, is non-null and
        // is freed exactly once, here.
        unsafe { sys::FreeIpoptProblem(self.0) }
    }
}

impl Problem {
    fn set(&self, name: &str, value: &OptionValue) -> Result<(), SolveError> {
        let bad = || SolveError::InvalidOption { name: name.to_string(), value: format!("{value:?}") };
        let key = CString::new(name).map_err(|_| bad())?;
        // IPOPT takes `char*` but does not modify the strings.
        let ok = match value {
            // SAFETY: self.0 is a live problem; key is a valid C string.
            OptionValue::Int(v) => unsafe { sys::AddIpoptIntOption(self.0, key.as_ptr() as *mut _, *v) },
            // SAFETY: as above.
            OptionValue::Num(v) => unsafe { sys::AddIpoptNumOption(self.0, key.as_ptr() as *mut _, *v) },
            OptionValue::Str(s) => {
                let val = CString::new(s.as_str()).map_err(|_| bad())?;
                // SAFETY: as above; val is a valid C string.
                unsafe { sys::AddIpoptStrOption(self.0, key.as_ptr() as *mut _, val.as_ptr() as *mut _) }
            }
        };
        if ok != 0 {
            Ok(())
        } else {
            Err(bad())
        }
    }
}

fn to_index(v: usize, what: &str) -> Result<c_int, SolveError> {
    c_int::try_from(v)
        .map_err(|_| SolveError::InvalidProblem(format!("{what} = {v} exceeds IPOPT's index range")))
}

fn index_pairs(
    pairs: &[(usize, usize)],
    rows: usize,
    cols: usize,
    what: &str,
) -> Result<Vec<(c_int, c_int)>, SolveError> {
    pairs
        .iter()
        .map(|&(r, c)| {
            if r >= rows || c >= cols {
                Err(SolveError::InvalidProblem(format!("{what} entry ({r}, {c}) outside {rows} x {cols}")))
            } else {
                Ok((r as c_int, c as c_int))
            }
        })
        .collect()
}

/// The safe IPOPT solver.
#[derive(Debug, Clone, Default)]
pub struct Solver {
    /// Options applied to every solve.
    pub options: Options,
}

/// Optional starting multipliers (IPOPT's warm start).
#[derive(Debug, Clone, Default)]
pub struct WarmStart {
    /// Constraint multipliers (length m).
    pub lambda: Vec<f64>,
    /// Lower-bound multipliers (length n).
    pub z_lower: Vec<f64>,
    /// Upper-bound multipliers (length n).
    pub z_upper: Vec<f64>,
}

impl Solver {
    /// A solver with the given options.
    pub fn new(options: Options) -> Self {
        Solver { options }
    }

    /// Solves `nlp` from its initial point.
    pub fn solve<P: Nlp>(
        &self,
        nlp: &mut P,
        sink: &mut dyn IterationSink,
    ) -> Result<SolveReport, SolveError> {
        self.solve_warm(nlp, sink, None)
    }

    /// Sets the options of this solver on `problem` (the journal of
    /// `linear_stats` included, whose path is returned), IPOPT's Hessian
    /// mode, and its warm start when `warm`.
    fn set_options(
        &self,
        problem: &Problem,
        use_hessian: bool,
        warm: bool,
    ) -> Result<Option<std::path::PathBuf>, SolveError> {
        let o = &self.options;
        problem.set("print_level", &OptionValue::Int(o.print_level))?;
        problem.set("sb", &OptionValue::Str("yes".into()))?;
        problem.set("tol", &OptionValue::Num(o.tol))?;
        problem.set("max_iter", &OptionValue::Int(o.max_iter))?;
        let mu = match o.mu_strategy {
            MuStrategy::Monotone => "monotone",
            MuStrategy::Adaptive => "adaptive",
        };
        problem.set("mu_strategy", &OptionValue::Str(mu.into()))?;
        problem.set("linear_solver", &OptionValue::Str(o.linear_solver.clone()))?;
        if o.linear_solver == "mumps" {
            problem.set("mumps_pivot_order", &OptionValue::Int(o.mumps_pivot_order))?;
            mumps::set_strategy(o.mumps_ordering_strategy);
            mumps::set_skip_unperturbed(o.skip_unperturbed);
        }
        let approx = if use_hessian { "exact" } else { "limited-memory" };
        problem.set("hessian_approximation", &OptionValue::Str(approx.into()))?;
        if warm {
            problem.set("warm_start_init_point", &OptionValue::Str("yes".into()))?;
        }
        for (name, value) in &o.raw {
            problem.set(name, value)?;
        }
        let journal = o.linear_stats.then(journal_path);
        if let Some(path) = &journal {
            problem.set("output_file", &OptionValue::Str(path.display().to_string()))?;
            problem.set("file_print_level", &OptionValue::Int(6))?;
            problem.set("print_timing_statistics", &OptionValue::Str("yes".into()))?;
        }
        Ok(journal)
    }

    /// Solves `nlp`, optionally starting from given multipliers (sets
    /// `warm_start_init_point = yes`).
    pub fn solve_warm<P: Nlp>(
        &self,
        nlp: &mut P,
        sink: &mut dyn IterationSink,
        warm: Option<&WarmStart>,
    ) -> Result<SolveReport, SolveError> {
        let n = nlp.num_variables();
        let m = nlp.num_constraints();
        let mut bounds = nlp.bounds();
        if bounds.x_lower.len() != n
            || bounds.x_upper.len() != n
            || bounds.g_lower.len() != m
            || bounds.g_upper.len() != m
        {
            return Err(SolveError::InvalidProblem("bound vectors do not match n and m".into()));
        }
        let mut x = nlp.initial_point();
        if x.len() != n {
            return Err(SolveError::InvalidProblem(format!(
                "initial point has {} entries, n = {n}",
                x.len()
            )));
        }
        let jac = index_pairs(&nlp.jacobian_structure(), m, n, "Jacobian")?;
        let declared = match self.options.hessian {
            HessianMode::LimitedMemory => None,
            HessianMode::Exact => nlp.hessian_structure(),
        };
        let use_hessian = declared.is_some();
        // IPOPT reads one triangle: normalise every entry to row >= column.
        let lower: Vec<(usize, usize)> =
            declared.unwrap_or_default().iter().map(|&(r, c)| (r.max(c), r.min(c))).collect();
        let hess = index_pairs(&lower, n, n, "Hessian")?;
        let (ni, mi) = (to_index(n, "n")?, to_index(m, "m")?);
        let (nj, nh) = (to_index(jac.len(), "Jacobian entries")?, to_index(hess.len(), "Hessian entries")?);

        let _guard = SOLVE_LOCK.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        // SAFETY: the bound arrays have lengths n and m (checked above) and
        // are copied by IPOPT; the callbacks match the C signatures.
        let raw = unsafe {
            sys::CreateIpoptProblem(
                ni,
                bounds.x_lower.as_mut_ptr(),
                bounds.x_upper.as_mut_ptr(),
                mi,
                bounds.g_lower.as_mut_ptr(),
                bounds.g_upper.as_mut_ptr(),
                nj,
                nh,
                0,
                Some(eval_f::<P>),
                Some(eval_g::<P>),
                Some(eval_grad_f::<P>),
                Some(eval_jac_g::<P>),
                Some(eval_h::<P>),
            )
        };
        if raw.is_null() {
            return Err(SolveError::CreateFailed);
        }
        let problem = Problem(raw);
        let o = &self.options;
        let mut lambda = vec![0.0; m];
        let mut z_lower = vec![0.0; n];
        let mut z_upper = vec![0.0; n];
        if let Some(w) = warm {
            if w.lambda.len() != m || w.z_lower.len() != n || w.z_upper.len() != n {
                return Err(SolveError::InvalidProblem("warm-start multipliers do not match n and m".into()));
            }
            lambda.clone_from(&w.lambda);
            z_lower.clone_from(&w.z_lower);
            z_upper.clone_from(&w.z_upper);
        }
        let journal = self.set_options(&problem, use_hessian, warm.is_some())?;
        // SAFETY: problem is live; the callback matches Intermediate_CB.
        unsafe { sys::SetIntermediateCallback(problem.0, Some(intermediate::<P>)) };

        let mut ctx = Context {
            nlp,
            sink,
            jac,
            hess,
            panic: None,
            counts: EvalCounts::default(),
            eval_time: Duration::ZERO,
            iterations: 0,
            regularized: 0,
            last_error: None,
            started: Instant::now(),
            max_wall: o.max_wall_time_s,
            timed_out: false,
        };
        let mut g = vec![0.0; m];
        let mut objective = f64::NAN;
        let factorised = mumps::factorisations();
        let t0 = Instant::now();
        // SAFETY: x, g and the multiplier arrays have lengths n, m, m, n, n
        // as IPOPT expects; ctx outlives the call and is only reached
        // through the user-data pointer while IPOPT runs.
        let code = unsafe {
            sys::IpoptSolve(
                problem.0,
                x.as_mut_ptr(),
                g.as_mut_ptr(),
                &mut objective,
                lambda.as_mut_ptr(),
                z_lower.as_mut_ptr(),
                z_upper.as_mut_ptr(),
                &mut ctx as *mut Context<P> as *mut c_void,
            )
        };
        let wall = t0.elapsed();
        // Dropping the problem closes its journal.
        drop(problem);
        let linear = journal.and_then(|path| {
            let mut stats = LinearStats::read(&path).ok();
            let _ = std::fs::remove_file(&path);
            // IPOPT's journal also reports the factorisations the MUMPS
            // entry point skipped (src/ipopt/mumps.rs); the count is the
            // ones MUMPS ran.
            if let Some(s) = stats.as_mut().filter(|_| o.linear_solver == "mumps") {
                s.factorizations = mumps::factorisations() - factorised;
            }
            stats
        });
        if let Some(message) = ctx.panic {
            return Err(SolveError::Panic { message });
        }
        let constraint_violation = max_violation(&bounds, &x, &g);
        if IpoptCode::from_c(code) == IpoptCode::InvalidOption {
            return Err(SolveError::RefusedAtStart(format!(
                "invalid_option: an option or a linear solver this build of Ipopt lacks; linear_solver is {:?}, \
                 and Debian's Ipopt 3.11 has \"mumps\"",
                o.linear_solver
            )));
        }
        // The wall-clock limit is ours: IPOPT sees a user stop.
        let status = match IpoptCode::from_c(code) {
            IpoptCode::UserRequestedStop if ctx.timed_out => Status::Stopped(Stop::MaximumWallTimeExceeded),
            other => Status::Ipopt(other),
        };
        Ok(SolveReport {
            status,
            x,
            g,
            lambda,
            z_lower,
            z_upper,
            objective,
            constraint_violation,
            iterations: ctx.iterations,
            wall_time_s: wall.as_secs_f64(),
            eval_time_s: ctx.eval_time.as_secs_f64(),
            counts: ctx.counts,
            last_eval_error: ctx.last_error,
            regularized_iterations: ctx.regularized,
            linear,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::timer;

    #[test]
    fn timer_lines_give_their_name_and_cpu_seconds_and_nothing_else_does() {
        // Lines as IPOPT 3.11.9 prints them with `print_timing_statistics`.
        let overall = "OverallAlgorithm....................:     17.976 (sys:      1.087 wall:     29.119)";
        assert_eq!(timer(overall), Some(("OverallAlgorithm", 17.976)));
        let nested = " ComputeSearchDirection.............:     14.456 (sys:      1.022 wall:     23.885)";
        assert_eq!(timer(nested), Some(("ComputeSearchDirection", 14.456)));
        let evals = "Function Evaluations................:      2.919 (sys:      0.032 wall:      4.217)";
        assert_eq!(timer(evals), Some(("Function Evaluations", 2.919)));
        assert_eq!(timer("Number of Iterations....: 53"), None);
        assert_eq!(timer("Objective...............:   1.18e+00    1.18e+00"), None);
    }
}
