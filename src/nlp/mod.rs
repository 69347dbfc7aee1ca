//! The sparse nonlinear program boundary: the [`Nlp`] trait is all that the
//! IPOPT wrapper sees, and the derivative checker works on the same trait.
//!
//! The problem form is
//!
//! ```text
//! minimise f(x)   subject to   x_L <= x <= x_U,   g_L <= g(x) <= g_U
//! ```
//!
//! with the constraint Jacobian given as a fixed list of (row, column)
//! entries, and optionally the Hessian of the Lagrangian
//! `sigma * f(x) + lambda^T g(x)` as a fixed list of lower-triangle entries.

pub mod check;

/// Bounds at or beyond this magnitude are infinite (IPOPT's
/// `nlp_upper_bound_inf` default).
pub const INF: f64 = 1e20;

/// Why an evaluation could not be done. IPOPT is told "false" and cuts the
/// step back; the message is kept for the report.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct EvalError(pub String);

impl EvalError {
    /// An evaluation that produced NaN or an infinity in `what`.
    pub fn non_finite(what: &str) -> Self {
        EvalError(format!("non-finite value in {what}"))
    }
}

/// Result of one NLP evaluation.
pub type EvalResult<T> = Result<T, EvalError>;

/// Returns an error naming `what` when any entry of `v` is not finite.
pub fn ensure_finite(v: &[f64], what: &str) -> EvalResult<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(EvalError::non_finite(what))
    }
}

/// Variable and constraint bounds, in the NLP's own (scaled) units.
#[derive(Debug, Clone, PartialEq)]
pub struct Bounds {
    /// Lower bounds on x (length n); `-INF` for none.
    pub x_lower: Vec<f64>,
    /// Upper bounds on x (length n); `INF` for none.
    pub x_upper: Vec<f64>,
    /// Lower bounds on g (length m).
    pub g_lower: Vec<f64>,
    /// Upper bounds on g (length m).
    pub g_upper: Vec<f64>,
}

/// A sparse nonlinear program as IPOPT consumes it.
///
/// Every `new_x` flag tells whether `x` differs from the previous call, so
/// an implementation may cache work shared by several callbacks.
pub trait Nlp {
    /// Number of variables.
    fn num_variables(&self) -> usize;
    /// Number of constraints.
    fn num_constraints(&self) -> usize;
    /// Variable and constraint bounds.
    fn bounds(&self) -> Bounds;
    /// Starting point (length n).
    fn initial_point(&self) -> Vec<f64>;
    /// Objective f(x).
    fn objective(&mut self, x: &[f64], new_x: bool) -> EvalResult<f64>;
    /// Objective gradient into `grad` (length n).
    fn gradient(&mut self, x: &[f64], new_x: bool, grad: &mut [f64]) -> EvalResult<()>;
    /// Constraints g(x) into `g` (length m).
    fn constraints(&mut self, x: &[f64], new_x: bool, g: &mut [f64]) -> EvalResult<()>;
    /// Jacobian sparsity, as (row, column) pairs. Asked for once per solve;
    /// the order is the order of [`Nlp::jacobian_values`]. Duplicates add.
    fn jacobian_structure(&self) -> Vec<(usize, usize)>;
    /// Jacobian values in the order of [`Nlp::jacobian_structure`].
    fn jacobian_values(&mut self, x: &[f64], new_x: bool, values: &mut [f64]) -> EvalResult<()>;
    /// Lower-triangle (row >= column) sparsity of the Lagrangian Hessian, or
    /// `None` when the problem has no exact Hessian (IPOPT then runs its
    /// limited-memory quasi-Newton mode).
    fn hessian_structure(&self) -> Option<Vec<(usize, usize)>> {
        None
    }
    /// Values of `sigma * Hess f + sum_i lambda_i Hess g_i` in the order of
    /// [`Nlp::hessian_structure`].
    fn hessian_values(
        &mut self,
        _x: &[f64],
        _new_x: bool,
        _sigma: f64,
        _lambda: &[f64],
        _values: &mut [f64],
    ) -> EvalResult<()> {
        Err(EvalError("this problem has no exact Hessian".into()))
    }
    /// A readable name of variable `j` (for diagnostics).
    fn variable_name(&self, _j: usize) -> Option<String> {
        None
    }
    /// A readable name of constraint `i` (for diagnostics).
    fn constraint_name(&self, _i: usize) -> Option<String> {
        None
    }
}

/// Worst violation of the bounds of `x` and `g`, in the NLP's units.
pub fn max_violation(bounds: &Bounds, x: &[f64], g: &[f64]) -> f64 {
    fn worst(lo: &[f64], hi: &[f64], v: &[f64]) -> f64 {
        lo.iter().zip(hi).zip(v).map(|((&l, &u), &v)| (l - v).max(v - u).max(0.0)).fold(0.0, f64::max)
    }
    worst(&bounds.x_lower, &bounds.x_upper, x).max(worst(&bounds.g_lower, &bounds.g_upper, g))
}
