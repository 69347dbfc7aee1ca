//! A black-box shooting problem and the two ways it is optimised: the
//! penalised fitness the particle swarm minimises, and an [`Nlp`] whose
//! gradient and Jacobian are forward finite differences of the simulation
//! (SNOPT's default), for IPOPT's limited-memory quasi-Newton mode.
//!
//! Both work in the unit box `y in [0, 1]^n` mapped linearly onto the
//! decision variables' bounds, so that gains, times and angles of very
//! different sizes see the same step and the same swarm velocity.

use crate::nlp::{Bounds, EvalError, EvalResult, Nlp};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};

/// One constraint of a shooting problem, in its own units.
#[derive(Debug, Clone)]
pub struct Constraint {
    /// Name (for tables and diagnostics).
    pub name: String,
    /// Lower bound (`-INF` for none).
    pub lower: f64,
    /// Upper bound (`INF` for none).
    pub upper: f64,
    /// Scale: a violation of one scale unit counts as 1.
    pub scale: f64,
}

impl Constraint {
    /// A constraint `lower <= g <= upper`.
    pub fn new(name: &str, lower: f64, upper: f64, scale: f64) -> Self {
        Constraint { name: name.into(), lower, upper, scale }
    }

    /// Scaled violation of a value.
    pub fn violation(&self, g: f64) -> f64 {
        (self.lower - g).max(g - self.upper).max(0.0) / self.scale
    }
}

/// What one simulation of a candidate gives.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Cost.
    pub cost: f64,
    /// Constraint values, in the order of [`Shot::constraints`].
    pub g: Vec<f64>,
}

/// A problem solved by simulating a candidate decision vector.
pub trait Shot: Sync {
    /// Decision-variable names.
    fn names(&self) -> Vec<String>;
    /// Lower bounds of the decision variables.
    fn lower(&self) -> Vec<f64>;
    /// Upper bounds of the decision variables.
    fn upper(&self) -> Vec<f64>;
    /// The constraints.
    fn constraints(&self) -> Vec<Constraint>;
    /// Simulates the candidate `x` (natural units).
    fn evaluate(&self, x: &[f64]) -> Result<Outcome, crate::sim::SimError>;
}

/// Maps a unit-box point onto the decision variables.
pub fn natural(shot: &dyn Shot, y: &[f64]) -> Vec<f64> {
    let (lo, hi) = (shot.lower(), shot.upper());
    y.iter().zip(lo.iter().zip(&hi)).map(|(y, (l, h))| l + y * (h - l)).collect()
}

/// Maps decision variables into the unit box.
pub fn unit(shot: &dyn Shot, x: &[f64]) -> Vec<f64> {
    let (lo, hi) = (shot.lower(), shot.upper());
    x.iter().zip(lo.iter().zip(&hi)).map(|(x, (l, h))| ((x - l) / (h - l)).clamp(0.0, 1.0)).collect()
}

/// Worst scaled constraint violation of an outcome.
pub fn max_violation(constraints: &[Constraint], g: &[f64]) -> f64 {
    constraints.iter().zip(g).map(|(c, g)| c.violation(*g)).fold(0.0, f64::max)
}

/// The swarm's fitness: cost plus `penalty` times the summed scaled
/// violations; a failed simulation is worth `f64::INFINITY`.
pub fn penalised(shot: &dyn Shot, constraints: &[Constraint], y: &[f64], penalty: f64) -> f64 {
    match shot.evaluate(&natural(shot, y)) {
        Ok(o) => o.cost + penalty * constraints.iter().zip(&o.g).map(|(c, g)| c.violation(*g)).sum::<f64>(),
        Err(_) => f64::INFINITY,
    }
}

/// Cost gradient and dense constraint Jacobian (row per constraint).
type Derivatives = (Vec<f64>, Vec<Vec<f64>>);

/// The shooting problem as an NLP over the unit box, with forward
/// differences of step `step` (backward at the upper bound), the `n`
/// perturbed simulations of one gradient run in parallel.
pub struct FdNlp<'a> {
    shot: &'a dyn Shot,
    constraints: Vec<Constraint>,
    start: Vec<f64>,
    step: f64,
    cost_scale: f64,
    cache: Option<(Vec<f64>, Outcome)>,
    derivative_cache: Option<(Vec<f64>, Derivatives)>,
    simulations: AtomicUsize,
}

impl<'a> FdNlp<'a> {
    /// The NLP of `shot`, starting at the unit-box point `start`.
    pub fn new(shot: &'a dyn Shot, start: Vec<f64>, step: f64, cost_scale: f64) -> Self {
        FdNlp {
            constraints: shot.constraints(),
            shot,
            start,
            step,
            cost_scale,
            cache: None,
            derivative_cache: None,
            simulations: AtomicUsize::new(0),
        }
    }

    /// Simulations run so far.
    pub fn simulations(&self) -> usize {
        self.simulations.load(Ordering::Relaxed)
    }

    fn run(&self, y: &[f64]) -> EvalResult<Outcome> {
        self.simulations.fetch_add(1, Ordering::Relaxed);
        let o = self.shot.evaluate(&natural(self.shot, y)).map_err(|e| EvalError(e.to_string()))?;
        if o.cost.is_finite() && o.g.iter().all(|v| v.is_finite()) {
            Ok(o)
        } else {
            Err(EvalError::non_finite("the simulation's cost or constraints"))
        }
    }

    fn outcome(&mut self, y: &[f64]) -> EvalResult<Outcome> {
        if let Some((c, o)) = &self.cache {
            if c == y {
                return Ok(o.clone());
            }
        }
        let o = self.run(y)?;
        self.cache = Some((y.to_vec(), o.clone()));
        Ok(o)
    }

    /// Cost gradient and constraint Jacobian (dense, row per constraint).
    fn derivatives(&mut self, y: &[f64]) -> EvalResult<Derivatives> {
        if let Some((c, d)) = &self.derivative_cache {
            if c == y {
                return Ok(d.clone());
            }
        }
        let base = self.outcome(y)?;
        let h = self.step;
        let columns: Vec<(f64, Outcome)> = (0..y.len())
            .into_par_iter()
            .map(|j| {
                let mut yp = y.to_vec();
                let dh = if y[j] + h <= 1.0 { h } else { -h };
                yp[j] += dh;
                Ok((dh, self.run(&yp)?))
            })
            .collect::<EvalResult<_>>()?;
        let grad: Vec<f64> = columns.iter().map(|(dh, o)| (o.cost - base.cost) / dh).collect();
        let jac: Vec<Vec<f64>> = (0..self.constraints.len())
            .map(|i| columns.iter().map(|(dh, o)| (o.g[i] - base.g[i]) / dh).collect())
            .collect();
        self.derivative_cache = Some((y.to_vec(), (grad.clone(), jac.clone())));
        Ok((grad, jac))
    }
}

impl Nlp for FdNlp<'_> {
    fn num_variables(&self) -> usize {
        self.start.len()
    }
    fn num_constraints(&self) -> usize {
        self.constraints.len()
    }
    fn bounds(&self) -> Bounds {
        let n = self.start.len();
        let sc = |v: f64, c: &Constraint| if v.abs() >= crate::nlp::INF { v } else { v / c.scale };
        Bounds {
            x_lower: vec![0.0; n],
            x_upper: vec![1.0; n],
            g_lower: self.constraints.iter().map(|c| sc(c.lower, c)).collect(),
            g_upper: self.constraints.iter().map(|c| sc(c.upper, c)).collect(),
        }
    }
    fn initial_point(&self) -> Vec<f64> {
        self.start.clone()
    }
    fn objective(&mut self, x: &[f64], _new_x: bool) -> EvalResult<f64> {
        Ok(self.outcome(x)?.cost * self.cost_scale)
    }
    fn gradient(&mut self, x: &[f64], _new_x: bool, grad: &mut [f64]) -> EvalResult<()> {
        let (g, _) = self.derivatives(x)?;
        for (o, v) in grad.iter_mut().zip(g) {
            *o = v * self.cost_scale;
        }
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], _new_x: bool, g: &mut [f64]) -> EvalResult<()> {
        let o = self.outcome(x)?;
        for ((out, v), c) in g.iter_mut().zip(&o.g).zip(&self.constraints) {
            *out = v / c.scale;
        }
        Ok(())
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let n = self.start.len();
        (0..self.constraints.len()).flat_map(|i| (0..n).map(move |j| (i, j))).collect()
    }
    fn jacobian_values(&mut self, x: &[f64], _new_x: bool, values: &mut [f64]) -> EvalResult<()> {
        let (_, jac) = self.derivatives(x)?;
        let n = self.start.len();
        for (i, row) in jac.iter().enumerate() {
            for j in 0..n {
                values[i * n + j] = row[j] / self.constraints[i].scale;
            }
        }
        Ok(())
    }
    fn variable_name(&self, j: usize) -> Option<String> {
        self.shot.names().get(j).cloned()
    }
    fn constraint_name(&self, i: usize) -> Option<String> {
        self.constraints.get(i).map(|c| c.name.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nlp::check::{check_derivatives, CheckOptions};

    /// min (x0 - 1)^2 + x1^2 s.t. x0 + x1 >= 2 on [-3, 3]^2.
    struct Quad;
    impl Shot for Quad {
        fn names(&self) -> Vec<String> {
            vec!["a".into(), "b".into()]
        }
        fn lower(&self) -> Vec<f64> {
            vec![-3.0, -3.0]
        }
        fn upper(&self) -> Vec<f64> {
            vec![3.0, 3.0]
        }
        fn constraints(&self) -> Vec<Constraint> {
            vec![Constraint::new("sum", 2.0, crate::nlp::INF, 2.0)]
        }
        fn evaluate(&self, x: &[f64]) -> Result<Outcome, crate::sim::SimError> {
            Ok(Outcome { cost: (x[0] - 1.0).powi(2) + x[1] * x[1], g: vec![x[0] + x[1]] })
        }
    }

    #[test]
    fn finite_difference_derivatives_agree_with_central_differences() {
        let mut nlp = FdNlp::new(&Quad, vec![0.3, 0.6], 1e-7, 1.0);
        let opts = CheckOptions { rtol: 1e-4, atol: 1e-5, ..Default::default() };
        let rep = check_derivatives(&mut nlp, &[0.3, 0.6], &opts).unwrap();
        assert!(rep.passed(), "{rep}");
        // A wrong step size shows: forward differences with h = 0.1 are off
        // by h/2 f'' = 1.8 on this quadratic.
        let mut coarse = FdNlp::new(&Quad, vec![0.3, 0.6], 0.1, 1.0);
        assert!(!check_derivatives(&mut coarse, &[0.3, 0.6], &opts).unwrap().passed());
    }

    #[test]
    fn ipopt_solves_the_finite_difference_nlp() {
        let mut nlp = FdNlp::new(&Quad, vec![0.5, 0.5], 1e-8, 1.0);
        let opts = crate::ipopt::Options {
            tol: 1e-7,
            hessian: crate::ipopt::HessianMode::LimitedMemory,
            ..Default::default()
        };
        let r = crate::ipopt::Solver::new(opts).solve(&mut nlp, &mut crate::ipopt::Quiet).unwrap();
        assert!(r.status.is_success(), "{:?}", r.status);
        let x = natural(&Quad, &r.x);
        // KKT point: x0 = 1.5, x1 = 0.5.
        assert!((x[0] - 1.5).abs() < 1e-4 && (x[1] - 0.5).abs() < 1e-4, "{x:?}");
        assert!(nlp.simulations() > 3);
    }
}
