//! Derivative checker: compares an [`Nlp`]'s gradient, Jacobian and
//! Hessian with central finite differences at a given point, reports the
//! worst entries by row and column (with names where the problem gives
//! them), and lists every entry whose finite difference is non-zero but
//! which the declared sparsity does not contain.
//!
//! The Jacobian and gradient are differenced from `g` and `f`; the Hessian
//! is differenced from the analytic gradient of the Lagrangian
//! `sigma * grad f + J^T lambda`, so a Hessian check is only as good as the
//! Jacobian check beside it (run both).

use super::{EvalResult, Nlp};
use std::collections::HashMap;

/// Settings of a derivative check.
#[derive(Debug, Clone)]
pub struct CheckOptions {
    /// Relative step: `h_j = step * max(1, |x_j|)`.
    pub step: f64,
    /// An entry passes when `|analytic - fd| <= atol + rtol * |fd|`.
    pub rtol: f64,
    /// Absolute part of the tolerance.
    pub atol: f64,
    /// A finite difference of magnitude above this, at a position the
    /// sparsity does not declare, is a missing entry.
    pub structure_threshold: f64,
    /// Check the Hessian too (when the problem declares one).
    pub hessian: bool,
    /// Objective factor of the Lagrangian for the Hessian check.
    pub sigma: f64,
    /// Constraint multipliers for the Hessian check; `None` picks distinct
    /// non-zero values so that no term cancels.
    pub lambda: Option<Vec<f64>>,
    /// How many worst entries to report per matrix.
    pub worst: usize,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            step: 1e-6,
            rtol: 1e-5,
            atol: 1e-6,
            structure_threshold: 1e-7,
            hessian: true,
            sigma: 1.0,
            lambda: None,
            worst: 10,
        }
    }
}

/// One compared entry.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// Row (constraint index; for the gradient always 0).
    pub row: usize,
    /// Column (variable index).
    pub col: usize,
    /// Row name, when the problem names it.
    pub row_name: Option<String>,
    /// Column name, when the problem names it.
    pub col_name: Option<String>,
    /// Analytic value (0 for a missing entry).
    pub analytic: f64,
    /// Central finite difference.
    pub finite_difference: f64,
    /// `|analytic - fd| / (atol + rtol * |fd|)`: above 1 fails.
    pub ratio: f64,
}

/// The comparison of one derivative (gradient, Jacobian or Hessian).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MatrixCheck {
    /// Entries compared.
    pub compared: usize,
    /// The worst entries, worst first.
    pub worst: Vec<Entry>,
    /// Entries with a non-zero finite difference outside the declared
    /// sparsity.
    pub missing: Vec<Entry>,
    /// Entries whose ratio exceeds 1.
    pub failed: usize,
}

impl MatrixCheck {
    /// True when every entry is within tolerance and none is missing.
    pub fn passed(&self) -> bool {
        self.failed == 0 && self.missing.is_empty()
    }

    /// The largest ratio seen (0 when nothing was compared).
    pub fn max_ratio(&self) -> f64 {
        self.worst.first().map_or(0.0, |e| e.ratio)
    }
}

/// The result of [`check_derivatives`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CheckReport {
    /// Objective gradient.
    pub gradient: MatrixCheck,
    /// Constraint Jacobian.
    pub jacobian: MatrixCheck,
    /// Lagrangian Hessian (absent when not checked or not declared).
    pub hessian: Option<MatrixCheck>,
}

impl CheckReport {
    /// True when every checked derivative passed.
    pub fn passed(&self) -> bool {
        self.gradient.passed()
            && self.jacobian.passed()
            && self.hessian.as_ref().is_none_or(MatrixCheck::passed)
    }
}

impl std::fmt::Display for CheckReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut part = |name: &str, c: &MatrixCheck| -> std::fmt::Result {
            writeln!(
                f,
                "{name}: {} compared, {} failed, {} missing, worst ratio {:.3e}",
                c.compared,
                c.failed,
                c.missing.len(),
                c.max_ratio()
            )?;
            for (tag, list) in [("worst", &c.worst), ("missing", &c.missing)] {
                for e in list.iter().take(5) {
                    writeln!(
                        f,
                        "  {tag} ({}, {}) [{} / {}]: analytic {:.9e}, fd {:.9e}, ratio {:.3e}",
                        e.row,
                        e.col,
                        e.row_name.as_deref().unwrap_or("-"),
                        e.col_name.as_deref().unwrap_or("-"),
                        e.analytic,
                        e.finite_difference,
                        e.ratio
                    )?;
                }
            }
            Ok(())
        };
        part("gradient", &self.gradient)?;
        part("jacobian", &self.jacobian)?;
        if let Some(h) = &self.hessian {
            part("hessian", h)?;
        }
        Ok(())
    }
}

/// Collects compared entries and keeps the worst ones.
struct Collector<'a, P: Nlp> {
    nlp: &'a P,
    opts: &'a CheckOptions,
    row_is_constraint: bool,
    out: MatrixCheck,
}

impl<P: Nlp> Collector<'_, P> {
    fn compare(&mut self, row: usize, col: usize, analytic: Option<f64>, fd: f64) {
        let name = |r: usize, c: usize| {
            let row_name =
                if self.row_is_constraint { self.nlp.constraint_name(r) } else { self.nlp.variable_name(r) };
            (row_name, self.nlp.variable_name(c))
        };
        match analytic {
            None if fd.abs() > self.opts.structure_threshold => {
                let (row_name, col_name) = name(row, col);
                self.out.missing.push(Entry {
                    row,
                    col,
                    row_name,
                    col_name,
                    analytic: 0.0,
                    finite_difference: fd,
                    ratio: f64::INFINITY,
                });
            }
            None => {}
            Some(a) => {
                self.out.compared += 1;
                let ratio = (a - fd).abs() / (self.opts.atol + self.opts.rtol * fd.abs());
                let ratio = if ratio.is_nan() { f64::INFINITY } else { ratio };
                if ratio > 1.0 {
                    self.out.failed += 1;
                }
                if self.out.worst.len() < self.opts.worst
                    || ratio > self.out.worst.last().map_or(0.0, |e| e.ratio)
                {
                    let (row_name, col_name) = name(row, col);
                    self.out.worst.push(Entry {
                        row,
                        col,
                        row_name,
                        col_name,
                        analytic: a,
                        finite_difference: fd,
                        ratio,
                    });
                    self.out.worst.sort_by(|a, b| b.ratio.total_cmp(&a.ratio));
                    self.out.worst.truncate(self.opts.worst);
                }
            }
        }
    }
}

/// Gradient of the Lagrangian `sigma * grad f + J^T lambda` at `x`.
fn lagrangian_gradient<P: Nlp>(
    nlp: &mut P,
    x: &[f64],
    sigma: f64,
    lambda: &[f64],
    structure: &[(usize, usize)],
) -> EvalResult<Vec<f64>> {
    let mut grad = vec![0.0; x.len()];
    nlp.gradient(x, true, &mut grad)?;
    grad.iter_mut().for_each(|v| *v *= sigma);
    let mut vals = vec![0.0; structure.len()];
    nlp.jacobian_values(x, true, &mut vals)?;
    for (&(r, c), v) in structure.iter().zip(&vals) {
        grad[c] += lambda[r] * v;
    }
    Ok(grad)
}

/// Compares the derivatives of `nlp` at `x` with central differences.
pub fn check_derivatives<P: Nlp>(nlp: &mut P, x: &[f64], opts: &CheckOptions) -> EvalResult<CheckReport> {
    let n = nlp.num_variables();
    let m = nlp.num_constraints();
    let steps: Vec<f64> = x.iter().map(|v| opts.step * v.abs().max(1.0)).collect();

    // Analytic values, duplicates summed.
    let jac_structure = nlp.jacobian_structure();
    let mut jac_vals = vec![0.0; jac_structure.len()];
    nlp.jacobian_values(x, true, &mut jac_vals)?;
    let mut jac: HashMap<(usize, usize), f64> = HashMap::new();
    for (&rc, v) in jac_structure.iter().zip(&jac_vals) {
        *jac.entry(rc).or_insert(0.0) += v;
    }
    let mut grad = vec![0.0; n];
    nlp.gradient(x, true, &mut grad)?;

    // All differences are taken first (they need `&mut nlp`), then compared.
    let mut fd_grad = vec![0.0; n];
    let mut fd_jac: Vec<Vec<f64>> = Vec::with_capacity(n);
    let mut xp = x.to_vec();
    let (mut gp, mut gm) = (vec![0.0; m], vec![0.0; m]);
    for j in 0..n {
        let h = steps[j];
        xp[j] = x[j] + h;
        let fp = nlp.objective(&xp, true)?;
        nlp.constraints(&xp, true, &mut gp)?;
        xp[j] = x[j] - h;
        let fm = nlp.objective(&xp, true)?;
        nlp.constraints(&xp, true, &mut gm)?;
        xp[j] = x[j];
        fd_grad[j] = (fp - fm) / (2.0 * h);
        fd_jac.push(gp.iter().zip(&gm).map(|(p, q)| (p - q) / (2.0 * h)).collect());
    }

    let hess_fd = match (opts.hessian, nlp.hessian_structure()) {
        (true, Some(structure)) => {
            let lambda = opts.lambda.clone().unwrap_or_else(|| {
                (0..m).map(|i| 1.0 + 0.37 * ((i % 7) as f64) - 0.11 * ((i % 3) as f64)).collect()
            });
            let mut vals = vec![0.0; structure.len()];
            nlp.hessian_values(x, true, opts.sigma, &lambda, &mut vals)?;
            let mut hess: HashMap<(usize, usize), f64> = HashMap::new();
            for (&(r, c), v) in structure.iter().zip(&vals) {
                *hess.entry((r.max(c), r.min(c))).or_insert(0.0) += v;
            }
            let mut cols = Vec::with_capacity(n);
            for j in 0..n {
                let h = steps[j];
                xp[j] = x[j] + h;
                let lp = lagrangian_gradient(nlp, &xp, opts.sigma, &lambda, &jac_structure)?;
                xp[j] = x[j] - h;
                let lm = lagrangian_gradient(nlp, &xp, opts.sigma, &lambda, &jac_structure)?;
                xp[j] = x[j];
                cols.push(lp.iter().zip(&lm).map(|(p, q)| (p - q) / (2.0 * h)).collect::<Vec<f64>>());
            }
            Some((hess, cols))
        }
        _ => None,
    };

    let nlp_ref = &*nlp;
    let mut gradient =
        Collector { nlp: nlp_ref, opts, row_is_constraint: false, out: MatrixCheck::default() };
    for j in 0..n {
        // The gradient is dense: every entry is declared.
        gradient.compare(0, j, Some(grad[j]), fd_grad[j]);
    }
    let mut jacobian = Collector { nlp: nlp_ref, opts, row_is_constraint: true, out: MatrixCheck::default() };
    for (j, col) in fd_jac.iter().enumerate() {
        for (i, &fd) in col.iter().enumerate() {
            jacobian.compare(i, j, jac.get(&(i, j)).copied(), fd);
        }
    }
    let hessian = hess_fd.map(|(hess, cols)| {
        let mut c = Collector { nlp: nlp_ref, opts, row_is_constraint: false, out: MatrixCheck::default() };
        for (j, col) in cols.iter().enumerate() {
            for (i, &fd) in col.iter().enumerate().skip(j) {
                // Symmetrise the difference: it is exact only up to O(h^2).
                let fd_sym = 0.5 * (fd + cols[i][j]);
                c.compare(i, j, hess.get(&(i, j)).copied(), fd_sym);
            }
        }
        c.out
    });
    Ok(CheckReport { gradient: gradient.out, jacobian: jacobian.out, hessian })
}
