//! One transcribed phase: its variables, defect and path rows, integral
//! cost, and their exact first and second derivatives assembled from the
//! point model's jets.
//!
//! Variable layout (scaled: NLP value = physical / scale):
//! `[T, z_0, z_1, ..., z_{P-1}]` with `z_p = (x_p, u_p)` at collocation
//! point `p` (nodes and, for Hermite-Simpson, midpoints, in time order).
//! Rows: the defects interval by interval (Hermite-Simpson: the `nx`
//! Simpson rows, then the `nx` Hermite rows), then the path rows point by
//! point.
//!
//! The Jacobian and Hessian are emitted entry by entry by one function each
//! ([`PhaseNlp::jacobian`], [`PhaseNlp::hessian`]) whose sequence of
//! (row, column) pairs never depends on the values, so the sparsity pattern
//! and the values come from the same code.

use super::{point_times, PhaseLayout, PhaseSpec, PointModel, Scheme, MAX_Z};
use crate::model::jet::Jet;
use crate::nlp::{Bounds, EvalError, EvalResult, INF};
use rayon::prelude::*;

/// An initial guess (or a solution) of one phase, physical units.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PhaseTrajectory {
    /// Duration, s.
    pub duration: f64,
    /// Normalised times in [0, 1].
    pub t: Vec<f64>,
    /// States at those times.
    pub x: Vec<Vec<f64>>,
    /// Controls at those times.
    pub u: Vec<Vec<f64>>,
}

/// The shortest duration a guess is given, s: a phase whose samples span
/// no time still maps onto [0, 1].
pub const MIN_GUESS_DURATION: f64 = 1e-6;

impl PhaseTrajectory {
    /// A trajectory from samples at times `t` (s, any origin): the
    /// duration is their span and the times are normalised onto [0, 1].
    pub fn from_samples(t: &[f64], x: Vec<Vec<f64>>, u: Vec<Vec<f64>>) -> Self {
        let t0 = t.first().copied().unwrap_or(0.0);
        let duration = (t.last().copied().unwrap_or(1.0) - t0).max(MIN_GUESS_DURATION);
        PhaseTrajectory { duration, t: t.iter().map(|t| (t - t0) / duration).collect(), x, u }
    }

    /// Linear interpolation at normalised time `s` (clamped).
    pub fn at(&self, s: f64) -> (Vec<f64>, Vec<f64>) {
        let n = self.t.len();
        if n == 1 || s <= self.t[0] {
            return (self.x[0].clone(), self.u[0].clone());
        }
        if s >= self.t[n - 1] {
            return (self.x[n - 1].clone(), self.u[n - 1].clone());
        }
        let k = self.t.partition_point(|&t| t <= s).clamp(1, n - 1);
        let (t0, t1) = (self.t[k - 1], self.t[k]);
        let w = if t1 > t0 { (s - t0) / (t1 - t0) } else { 0.0 };
        let lerp = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(a, b)| a + w * (b - a)).collect();
        (lerp(&self.x[k - 1], &self.x[k]), lerp(&self.u[k - 1], &self.u[k]))
    }
}

/// One term of a defect row.
#[derive(Debug, Clone, Copy)]
enum Term {
    /// `T * coef * f_state(point) / scale_state`.
    Rate { row: usize, point: usize, state: usize, coef: f64 },
    /// `coef * x_state(point) / scale_state`.
    State { row: usize, point: usize, state: usize, coef: f64 },
}

/// What the trajectory NLP needs from a phase (object safe).
pub trait PhaseNlp: Send + Sync {
    /// The phase description.
    fn spec(&self) -> &PhaseSpec;
    /// Where the phase's variables and rows are.
    fn layout(&self) -> PhaseLayout;
    /// First variable (the duration) and the variable count.
    fn vars(&self) -> (usize, usize);
    /// First row and the row count.
    fn rows(&self) -> (usize, usize);
    /// Collocation points.
    fn n_points(&self) -> usize;
    /// Point index of node `k`.
    fn node_point(&self, k: usize) -> usize;
    /// Global index of state `i` at point `p`.
    fn state_var(&self, p: usize, i: usize) -> usize;
    /// Global index of control `j` at point `p`.
    fn control_var(&self, p: usize, j: usize) -> usize;
    /// Global index of the duration.
    fn duration_var(&self) -> usize {
        self.vars().0
    }
    /// Writes the phase's bounds into the global bounds.
    fn bounds(&self, b: &mut Bounds);
    /// Forgets cached evaluations (x changed).
    fn invalidate(&mut self);
    /// Evaluates the point values at `x` if not cached.
    fn ensure_values(&mut self, x: &[f64]) -> EvalResult<()>;
    /// Evaluates the point jets at `x` if not cached.
    fn ensure_derivatives(&mut self, x: &[f64]) -> EvalResult<()>;
    /// Integral cost (weighted), from the value cache.
    fn objective(&self, x: &[f64]) -> f64;
    /// Adds the cost gradient into `grad` (derivative cache).
    fn gradient(&self, x: &[f64], grad: &mut [f64]);
    /// Writes the phase's rows of g (value cache).
    fn constraints(&self, x: &[f64], g: &mut [f64]);
    /// Emits the Jacobian entries (derivative cache).
    fn jacobian(&self, x: &[f64], emit: &mut dyn FnMut(usize, usize, f64));
    /// Emits the Lagrangian Hessian entries (derivative cache).
    fn hessian(&self, x: &[f64], sigma: f64, lambda: &[f64], emit: &mut dyn FnMut(usize, usize, f64));
    /// Writes an initial guess into `x`.
    fn set_guess(&self, x: &mut [f64], guess: &PhaseTrajectory);
    /// Reads the phase's trajectory at its collocation points.
    fn extract(&self, x: &[f64]) -> PhaseTrajectory;
    /// Plain evaluation of the dynamics and the path outputs at a physical
    /// state and control, with the parameters read from the NLP point.
    fn point_eval(&self, nlp_x: &[f64], x: &[f64], u: &[f64]) -> (Vec<f64>, Vec<f64>);
    /// A name for variable `v` of this phase, if it is one.
    fn variable_name(&self, v: usize) -> Option<String>;
    /// A name for row `r` of this phase, if it is one.
    fn row_name(&self, r: usize) -> Option<String>;
}

/// A phase transcribed with jets of `N` slots.
pub struct Phase<M: PointModel, const N: usize> {
    spec: PhaseSpec,
    model: M,
    layout: PhaseLayout,
    /// Global variable and scale of each phase parameter.
    param_vars: Vec<(usize, f64)>,
    nx: usize,
    nu: usize,
    n_path: usize,
    n_points: usize,
    /// Scale of each z entry.
    z_scale: Vec<f64>,
    /// Seeded slots each output depends on (f..., path..., cost).
    deps: Vec<Vec<usize>>,
    /// Lower-triangle slot pairs of the per-point Hessian.
    hess_pairs: Vec<(usize, usize)>,
    /// Slots the dynamics or the cost depend on (duration cross terms).
    t_cross: Vec<usize>,
    /// Cost quadrature weight of each point (times T gives the weight).
    quad: Vec<f64>,
    vals: Vec<f64>,
    grads: Vec<f64>,
    hess: Vec<f64>,
    values_fresh: bool,
    derivs_fresh: bool,
}

/// Why a phase could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("phase {phase}: {reason}")]
pub struct PhaseError {
    /// Phase name.
    pub phase: String,
    /// What is wrong.
    pub reason: String,
}

impl<M: PointModel, const N: usize> Phase<M, N> {
    /// Builds the phase at its place `layout` (see [`super::place`]).
    /// `param_vars` gives the global variable and scale of each parameter
    /// the phase sees; `probe` is a physical `z` at which the dependencies
    /// of every output are found by NaN probing.
    pub fn new(
        spec: PhaseSpec,
        model: M,
        layout: PhaseLayout,
        param_vars: Vec<(usize, f64)>,
        probe: &[f64],
    ) -> Result<Self, PhaseError> {
        let err = |reason: String| PhaseError { phase: spec.name.clone(), reason };
        let (nx, nu, np, n_path) = (model.nx(), model.nu(), model.n_params(), model.n_path());
        let own =
            PhaseLayout { var0: layout.var0, row0: layout.row0, ..PhaseLayout::for_spec(&spec, &model) };
        if own != layout {
            return Err(err(format!("the layout {layout:?} does not fit the model and the mesh ({own:?})")));
        }
        let nz = nx + nu + np;
        if nz > MAX_Z || model.jet_inputs().len() > N || probe.len() != nz || param_vars.len() != np {
            return Err(err(format!(
                "sizes do not fit: nz {nz}, seeded {}, N {N}, probe {}",
                model.jet_inputs().len(),
                probe.len()
            )));
        }
        if spec.state_scale.len() != nx || spec.control_scale.len() != nu || spec.path_scale.len() != n_path {
            return Err(err("scale vectors do not match the model".into()));
        }
        if spec.hull_states.iter().any(|&i| i >= nx) {
            return Err(err(format!("interpolant rows for states {:?} of {nx}", spec.hull_states)));
        }
        let n_points = layout.points();
        let mut z_scale = spec.state_scale.clone();
        z_scale.extend(&spec.control_scale);
        z_scale.extend(param_vars.iter().map(|p| p.1));
        let n_out = nx + n_path + 1;

        // Dependencies by NaN probing: an output depends on z_c when a NaN
        // in z_c makes it NaN.
        let eval0 = |z: &[f64]| -> Vec<f64> {
            let zj: Vec<Jet<0>> = z.iter().map(|&v| Jet::constant(v)).collect();
            let mut f = vec![Jet::<0>::default(); nx];
            let mut path = vec![Jet::<0>::default(); n_path];
            let c = model.eval(&zj, &mut f, &mut path);
            f.iter().chain(&path).map(|j| j.v).chain(std::iter::once(c.v)).collect()
        };
        let base = eval0(probe);
        if base.iter().any(|v| !v.is_finite()) {
            return Err(err("the model is not finite at the probe point".into()));
        }
        let seeded = model.jet_inputs();
        let mut deps = vec![Vec::new(); n_out];
        for c in 0..nz {
            let mut z = probe.to_vec();
            z[c] = f64::NAN;
            let out = eval0(&z);
            for o in 0..n_out {
                if !out[o].is_nan() {
                    continue;
                }
                match seeded.iter().position(|&s| s == c) {
                    Some(slot) => deps[o].push(slot),
                    None => {
                        let declared = if o < nx {
                            model.linear_rhs().iter().any(|&(r, zc, _)| r == o && zc == c)
                        } else if o == n_out - 1 {
                            model.quadratic_cost().iter().any(|&(zc, _)| zc == c)
                        } else {
                            model.linear_path().iter().any(|&(j, zc, _)| j == o - nx && zc == c)
                        };
                        if !declared {
                            return Err(err(format!(
                                "output {o} depends on unseeded input z[{c}] without a declared linear/quadratic term"
                            )));
                        }
                    }
                }
            }
        }
        let mut hess_pairs = Vec::new();
        for d in &deps {
            for &a in d {
                for &b in d {
                    if a >= b && !hess_pairs.contains(&(a, b)) {
                        hess_pairs.push((a, b));
                    }
                }
            }
        }
        hess_pairs.sort_unstable();
        let mut t_cross: Vec<usize> =
            deps[..nx].iter().chain(std::iter::once(&deps[n_out - 1])).flatten().copied().collect();
        t_cross.sort_unstable();
        t_cross.dedup();

        let mut quad = vec![0.0; n_points];
        for (k, &tau) in spec.fractions.iter().enumerate() {
            let a = spec.method.node(k);
            match spec.method {
                Scheme::HermiteSimpson => {
                    quad[a] += tau / 6.0;
                    quad[a + 1] += 4.0 * tau / 6.0;
                    quad[a + 2] += tau / 6.0;
                }
                Scheme::Trapezoidal => {
                    quad[a] += tau / 2.0;
                    quad[a + 1] += tau / 2.0;
                }
            }
        }
        Ok(Phase {
            vals: vec![0.0; n_points * n_out],
            grads: vec![0.0; n_points * n_out * N],
            hess: vec![0.0; n_points * n_out * N * N],
            spec,
            model,
            layout,
            param_vars,
            nx,
            nu,
            n_path,
            n_points,
            z_scale,
            deps,
            hess_pairs,
            t_cross,
            quad,
            values_fresh: false,
            derivs_fresh: false,
        })
    }

    fn n_out(&self) -> usize {
        self.nx + self.n_path + 1
    }

    fn nxu(&self) -> usize {
        self.nx + self.nu
    }

    fn n_defects(&self) -> usize {
        self.layout.n_defects()
    }

    /// Global variable of z entry `c` at point `p`.
    fn var_z(&self, p: usize, c: usize) -> usize {
        if c < self.nxu() {
            self.layout.z_var(p, c)
        } else {
            self.param_vars[c - self.nxu()].0
        }
    }

    fn duration(&self, x: &[f64]) -> f64 {
        x[self.layout.var0] * self.spec.duration_scale
    }

    /// Physical z at point p.
    fn z_at(&self, x: &[f64], p: usize, z: &mut [f64; MAX_Z]) {
        let nz = self.z_scale.len();
        for c in 0..nz {
            z[c] = x[self.var_z(p, c)] * self.z_scale[c];
        }
    }

    /// Value of state i at point p (physical).
    fn xs(&self, x: &[f64], p: usize, i: usize) -> f64 {
        x[self.var_z(p, i)] * self.z_scale[i]
    }

    fn val(&self, p: usize, o: usize) -> f64 {
        self.vals[p * self.n_out() + o]
    }

    fn grad(&self, p: usize, o: usize) -> &[f64] {
        let k = (p * self.n_out() + o) * N;
        &self.grads[k..k + N]
    }

    fn hess_of(&self, p: usize, o: usize) -> &[f64] {
        let k = (p * self.n_out() + o) * N * N;
        &self.hess[k..k + N * N]
    }

    /// Visits every term of every defect row, interval by interval in row
    /// order: `T * coef * f_state(point) / scale` and
    /// `coef * x_state(point) / scale`.
    fn defect_terms(&self, mut visit: impl FnMut(Term)) {
        let nx = self.nx;
        for (k, &tau) in self.spec.fractions.iter().enumerate() {
            match self.spec.method {
                Scheme::HermiteSimpson => {
                    let (a, m, b) = (2 * k, 2 * k + 1, 2 * k + 2);
                    for i in 0..nx {
                        let row = self.layout.row0 + 2 * nx * k + i;
                        visit(Term::State { row, point: b, state: i, coef: 1.0 });
                        visit(Term::State { row, point: a, state: i, coef: -1.0 });
                        for (point, w) in [(a, 1.0), (m, 4.0), (b, 1.0)] {
                            visit(Term::Rate { row, point, state: i, coef: -tau * w / 6.0 });
                        }
                        let row = self.layout.row0 + 2 * nx * k + nx + i;
                        visit(Term::State { row, point: m, state: i, coef: 1.0 });
                        visit(Term::State { row, point: a, state: i, coef: -0.5 });
                        visit(Term::State { row, point: b, state: i, coef: -0.5 });
                        for (point, w) in [(a, 1.0), (b, -1.0)] {
                            visit(Term::Rate { row, point, state: i, coef: -tau * w / 8.0 });
                        }
                    }
                }
                Scheme::Trapezoidal => {
                    let (a, b) = (k, k + 1);
                    for i in 0..nx {
                        let row = self.layout.row0 + nx * k + i;
                        visit(Term::State { row, point: b, state: i, coef: 1.0 });
                        visit(Term::State { row, point: a, state: i, coef: -1.0 });
                        for point in [a, b] {
                            visit(Term::Rate { row, point, state: i, coef: -tau / 2.0 });
                        }
                    }
                }
            }
        }
        // The cubic's inner Bernstein coefficients x_a + h f_a / 3 and
        // x_b - h f_b / 3 (module docs of `transcription`).
        let hull = &self.spec.hull_states[..self.layout.hull];
        for (k, &tau) in self.spec.fractions.iter().enumerate() {
            let (a, b) = (2 * k, 2 * k + 2);
            for (h, &i) in hull.iter().enumerate() {
                for (side, point, sign) in [(0, a, 1.0), (1, b, -1.0)] {
                    let row = self.layout.hull_row(k, h, side);
                    visit(Term::State { row, point, state: i, coef: 1.0 });
                    visit(Term::Rate { row, point, state: i, coef: sign * tau / 3.0 });
                }
            }
        }
    }

    /// The rows built from [`Term`]s: the defects and the interpolant rows.
    fn term_rows(&self) -> impl Iterator<Item = usize> {
        let l = self.layout;
        let hull0 = l.row0 + l.n_defects() + l.points() * l.n_path;
        (l.row0..l.row0 + l.n_defects()).chain(hull0..l.row0 + l.n_rows())
    }

    fn path_row(&self, p: usize, j: usize) -> usize {
        self.layout.path_row(p, j)
    }
}

fn check_finite(v: &[f64], phase: &str) -> EvalResult<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(EvalError(format!("non-finite model output in phase {phase}")))
    }
}

impl<M: PointModel, const N: usize> PhaseNlp for Phase<M, N> {
    fn spec(&self) -> &PhaseSpec {
        &self.spec
    }

    fn layout(&self) -> PhaseLayout {
        self.layout
    }

    fn vars(&self) -> (usize, usize) {
        (self.layout.var0, self.layout.n_vars())
    }

    fn rows(&self) -> (usize, usize) {
        (self.layout.row0, self.layout.n_rows())
    }

    fn n_points(&self) -> usize {
        self.n_points
    }

    fn node_point(&self, k: usize) -> usize {
        self.spec.method.node(k)
    }

    fn state_var(&self, p: usize, i: usize) -> usize {
        self.var_z(p, i)
    }

    fn control_var(&self, p: usize, j: usize) -> usize {
        self.var_z(p, self.nx + j)
    }

    fn bounds(&self, b: &mut Bounds) {
        let s = &self.spec;
        let ts = s.duration_scale;
        b.x_lower[self.layout.var0] = s.duration.0 / ts;
        b.x_upper[self.layout.var0] = s.duration.1 / ts;
        let last = self.n_points - 1;
        for p in 0..self.n_points {
            for i in 0..self.nx {
                let (mut lo, mut hi) = s.state_bounds[i];
                if p == 0 {
                    lo = lo.max(s.initial_bounds[i].0);
                    hi = hi.min(s.initial_bounds[i].1);
                }
                if p == last {
                    lo = lo.max(s.final_bounds[i].0);
                    hi = hi.min(s.final_bounds[i].1);
                }
                let v = self.var_z(p, i);
                b.x_lower[v] = lo / s.state_scale[i];
                b.x_upper[v] = hi / s.state_scale[i];
            }
            for j in 0..self.nu {
                let v = self.var_z(p, self.nx + j);
                b.x_lower[v] = s.control_bounds[j].0 / s.control_scale[j];
                b.x_upper[v] = s.control_bounds[j].1 / s.control_scale[j];
            }
            for j in 0..self.n_path {
                let r = self.path_row(p, j);
                b.g_lower[r] = s.path_bounds[j].0 / s.path_scale[j];
                b.g_upper[r] = s.path_bounds[j].1 / s.path_scale[j];
            }
        }
        for r in self.layout.row0..self.layout.row0 + self.n_defects() {
            b.g_lower[r] = 0.0;
            b.g_upper[r] = 0.0;
        }
        for k in 0..self.layout.intervals {
            for (h, &i) in s.hull_states.iter().enumerate().take(self.layout.hull) {
                let (lo, hi) = s.state_bounds[i];
                // A state of `hull_free_start` fixed at the phase's start
                // leaves its first interval's rows free: there the first
                // inner coefficient, `x_0 + h f_0 / 3`, bounds the initial
                // rate of change times the whole first interval, which on a
                // coarse first mesh held back the initial pitch-up (10 t /
                // 300 m² / XLD 1.5: 1468 iterations, against 246 with the
                // rows free). The dense check still judges that interval's
                // motion, and refinement shrinks it. Only where that pays:
                // the one free interval is where an optimum pressed by the
                // other rows puts its bulge (with a derotation's body flap
                // free there, an HL-20 minimum-violation landing bulged past
                // its travel in that interval on every pass and ended
                // outside the aerodynamic data, undecided).
                let fixed_start = k == 0
                    && s.hull_free_start.contains(&i)
                    && s.initial_bounds[i].0 == s.initial_bounds[i].1;
                for side in 0..2 {
                    let r = self.layout.hull_row(k, h, side);
                    (b.g_lower[r], b.g_upper[r]) = if fixed_start {
                        (-INF, INF)
                    } else {
                        (lo / s.state_scale[i], hi / s.state_scale[i])
                    };
                }
                // With the four coefficients bounded the midpoint is within
                // the bounds at every feasible point (it is their weighted
                // mean, by the Hermite row); its own bound would be active
                // with them on a riding arc, dependent gradients, as for the
                // controls' interpolant (`ocp`). Loosened to half the range
                // beyond each side, which only keeps iterates finite.
                let w = 0.5 * (hi - lo);
                if w.is_finite() {
                    let v = self.var_z(2 * k + 1, i);
                    b.x_lower[v] = (lo - w) / s.state_scale[i];
                    b.x_upper[v] = (hi + w) / s.state_scale[i];
                }
            }
        }
    }

    fn invalidate(&mut self) {
        self.values_fresh = false;
        self.derivs_fresh = false;
    }

    fn ensure_values(&mut self, x: &[f64]) -> EvalResult<()> {
        if self.values_fresh {
            return Ok(());
        }
        let n_out = self.n_out();
        let (nx, n_path, nz) = (self.nx, self.n_path, self.z_scale.len());
        let mut vals = std::mem::take(&mut self.vals);
        let this = &*self;
        vals.par_chunks_mut(n_out).enumerate().for_each(|(p, out)| {
            let mut z = [0.0; MAX_Z];
            this.z_at(x, p, &mut z);
            let zj: [Jet<0>; MAX_Z] = std::array::from_fn(|c| Jet::constant(z[c]));
            let mut f = [Jet::<0>::default(); MAX_Z];
            let mut path = [Jet::<0>::default(); MAX_Z];
            let c = this.model.eval(&zj[..nz], &mut f[..nx], &mut path[..n_path]);
            for i in 0..nx {
                out[i] = f[i].v;
            }
            for j in 0..n_path {
                out[nx + j] = path[j].v;
            }
            out[nx + n_path] = c.v;
        });
        let ok = check_finite(&vals, &self.spec.name);
        self.vals = vals;
        ok?;
        self.values_fresh = true;
        Ok(())
    }

    fn ensure_derivatives(&mut self, x: &[f64]) -> EvalResult<()> {
        if self.derivs_fresh {
            return Ok(());
        }
        let n_out = self.n_out();
        let (nx, n_path, nz) = (self.nx, self.n_path, self.z_scale.len());
        let mut vals = std::mem::take(&mut self.vals);
        let mut grads = std::mem::take(&mut self.grads);
        let mut hess = std::mem::take(&mut self.hess);
        let this = &*self;
        let seeded = this.model.jet_inputs();
        vals.par_chunks_mut(n_out)
            .zip(grads.par_chunks_mut(n_out * N))
            .zip(hess.par_chunks_mut(n_out * N * N))
            .enumerate()
            .for_each(|(p, ((v, g), h))| {
                let mut z = [0.0; MAX_Z];
                this.z_at(x, p, &mut z);
                let mut zj: [Jet<N>; MAX_Z] = std::array::from_fn(|c| Jet::constant(z[c]));
                for (slot, &c) in seeded.iter().enumerate() {
                    zj[c] = Jet::variable(z[c], slot);
                }
                let mut f = [Jet::<N>::default(); MAX_Z];
                let mut path = [Jet::<N>::default(); MAX_Z];
                let cost = this.model.eval(&zj[..nz], &mut f[..nx], &mut path[..n_path]);
                let outs = f[..nx].iter().chain(&path[..n_path]).chain(std::iter::once(&cost));
                for (o, jet) in outs.enumerate() {
                    v[o] = jet.v;
                    g[o * N..(o + 1) * N].copy_from_slice(&jet.g);
                    for a in 0..N {
                        h[(o * N + a) * N..(o * N + a + 1) * N].copy_from_slice(&jet.h[a]);
                    }
                }
            });
        let ok = check_finite(&vals, &self.spec.name)
            .and_then(|_| check_finite(&grads, &self.spec.name))
            .and_then(|_| check_finite(&hess, &self.spec.name));
        self.vals = vals;
        self.grads = grads;
        self.hess = hess;
        ok?;
        self.derivs_fresh = true;
        self.values_fresh = true;
        Ok(())
    }

    fn objective(&self, x: &[f64]) -> f64 {
        let t = self.duration(x);
        let c = self.n_out() - 1;
        self.spec.cost_weight * t * (0..self.n_points).map(|p| self.quad[p] * self.val(p, c)).sum::<f64>()
    }

    fn gradient(&self, x: &[f64], grad: &mut [f64]) {
        let t = self.duration(x);
        let cw = self.spec.cost_weight;
        let c = self.n_out() - 1;
        let seeded = self.model.jet_inputs();
        let mut sum = 0.0;
        let mut z = [0.0; MAX_Z];
        for p in 0..self.n_points {
            let q = self.quad[p];
            sum += q * self.val(p, c);
            let g = self.grad(p, c);
            for &slot in &self.deps[c] {
                let zc = seeded[slot];
                grad[self.var_z(p, zc)] += cw * t * q * g[slot] * self.z_scale[zc];
            }
            self.z_at(x, p, &mut z);
            for &(zc, w) in self.model.quadratic_cost() {
                grad[self.var_z(p, zc)] += cw * t * q * 2.0 * w * z[zc] * self.z_scale[zc];
            }
        }
        grad[self.layout.var0] += cw * sum * self.spec.duration_scale;
    }

    fn constraints(&self, x: &[f64], g: &mut [f64]) {
        let t = self.duration(x);
        let scale = &self.spec.state_scale;
        for r in self.term_rows() {
            g[r] = 0.0;
        }
        self.defect_terms(|term| match term {
            Term::Rate { row, point, state, coef } => {
                g[row] += t * coef * self.val(point, state) / scale[state]
            }
            Term::State { row, point, state, coef } => {
                g[row] += coef * self.xs(x, point, state) / scale[state]
            }
        });
        for p in 0..self.n_points {
            for j in 0..self.n_path {
                g[self.path_row(p, j)] = self.val(p, self.nx + j) / self.spec.path_scale[j];
            }
        }
    }

    fn jacobian(&self, x: &[f64], emit: &mut dyn FnMut(usize, usize, f64)) {
        let t = self.duration(x);
        let ts = self.spec.duration_scale;
        let scale = &self.spec.state_scale;
        let seeded = self.model.jet_inputs();
        self.defect_terms(|term| match term {
            Term::Rate { row, point, state, coef } => {
                let g = self.grad(point, state);
                for &slot in &self.deps[state] {
                    let zc = seeded[slot];
                    emit(row, self.var_z(point, zc), t * coef * g[slot] * self.z_scale[zc] / scale[state]);
                }
                for &(r, zc, lc) in self.model.linear_rhs() {
                    if r == state {
                        emit(row, self.var_z(point, zc), t * coef * lc * self.z_scale[zc] / scale[state]);
                    }
                }
                emit(row, self.layout.var0, coef * self.val(point, state) * ts / scale[state]);
            }
            Term::State { row, point, state, coef } => {
                emit(row, self.var_z(point, state), coef * self.z_scale[state] / scale[state])
            }
        });
        for p in 0..self.n_points {
            for j in 0..self.n_path {
                let o = self.nx + j;
                let g = self.grad(p, o);
                for &slot in &self.deps[o] {
                    let zc = seeded[slot];
                    emit(
                        self.path_row(p, j),
                        self.var_z(p, zc),
                        g[slot] * self.z_scale[zc] / self.spec.path_scale[j],
                    );
                }
                for &(jj, zc, coef) in self.model.linear_path() {
                    if jj == j {
                        emit(
                            self.path_row(p, j),
                            self.var_z(p, zc),
                            coef * self.z_scale[zc] / self.spec.path_scale[j],
                        );
                    }
                }
            }
        }
    }

    fn hessian(&self, x: &[f64], sigma: f64, lambda: &[f64], emit: &mut dyn FnMut(usize, usize, f64)) {
        let t = self.duration(x);
        let ts = self.spec.duration_scale;
        let (nx, n_out) = (self.nx, self.n_out());
        let scale = &self.spec.state_scale;
        // Weight of T * f_i(p) in the Lagrangian, per point.
        let mut wf = vec![0.0; self.n_points * nx];
        self.defect_terms(|term| {
            if let Term::Rate { row, point, state, coef } = term {
                wf[point * nx + state] += lambda[row] * coef / scale[state];
            }
        });
        let seeded = self.model.jet_inputs();
        let cw = self.spec.cost_weight;
        let mut hz = vec![0.0; N * N];
        let mut z = [0.0; MAX_Z];
        for p in 0..self.n_points {
            let w_cost = sigma * cw * self.quad[p];
            hz.fill(0.0);
            for o in 0..n_out {
                let w = if o < nx {
                    t * wf[p * nx + o]
                } else if o < n_out - 1 {
                    lambda[self.path_row(p, o - nx)] / self.spec.path_scale[o - nx]
                } else {
                    t * w_cost
                };
                if w != 0.0 {
                    for (acc, h) in hz.iter_mut().zip(self.hess_of(p, o)) {
                        *acc += w * h;
                    }
                }
            }
            for &(a, b) in &self.hess_pairs {
                let (ca, cb) = (seeded[a], seeded[b]);
                emit(
                    self.var_z(p, ca),
                    self.var_z(p, cb),
                    hz[a * N + b] * self.z_scale[ca] * self.z_scale[cb],
                );
            }
            self.z_at(x, p, &mut z);
            for &(zc, w) in self.model.quadratic_cost() {
                let v = self.var_z(p, zc);
                emit(v, v, t * w_cost * 2.0 * w * self.z_scale[zc] * self.z_scale[zc]);
            }
            // Cross terms with the duration: d/dT of T * (...) is linear.
            for &slot in &self.t_cross {
                let mut d = w_cost * self.grad(p, n_out - 1)[slot];
                for i in 0..nx {
                    d += wf[p * nx + i] * self.grad(p, i)[slot];
                }
                let zc = seeded[slot];
                emit(self.layout.var0, self.var_z(p, zc), d * self.z_scale[zc] * ts);
            }
            for &(i, zc, coef) in self.model.linear_rhs() {
                emit(self.layout.var0, self.var_z(p, zc), wf[p * nx + i] * coef * self.z_scale[zc] * ts);
            }
            for &(zc, w) in self.model.quadratic_cost() {
                emit(self.layout.var0, self.var_z(p, zc), w_cost * 2.0 * w * z[zc] * self.z_scale[zc] * ts);
            }
        }
    }

    fn set_guess(&self, x: &mut [f64], guess: &PhaseTrajectory) {
        x[self.layout.var0] = guess.duration / self.spec.duration_scale;
        let times = point_times(self.spec.method, &self.spec.fractions);
        for (p, &s) in times.iter().enumerate() {
            let (xs, us) = guess.at(s);
            for i in 0..self.nx {
                x[self.var_z(p, i)] = xs[i] / self.spec.state_scale[i];
            }
            for j in 0..self.nu {
                x[self.var_z(p, self.nx + j)] = us[j] / self.spec.control_scale[j];
            }
        }
    }

    fn extract(&self, x: &[f64]) -> PhaseTrajectory {
        let t = point_times(self.spec.method, &self.spec.fractions);
        let xs = (0..self.n_points).map(|p| (0..self.nx).map(|i| self.xs(x, p, i)).collect()).collect();
        let us = (0..self.n_points)
            .map(|p| {
                (0..self.nu).map(|j| x[self.var_z(p, self.nx + j)] * self.spec.control_scale[j]).collect()
            })
            .collect();
        PhaseTrajectory { duration: self.duration(x), t, x: xs, u: us }
    }

    fn point_eval(&self, nlp_x: &[f64], x: &[f64], u: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut zj = [Jet::<0>::default(); MAX_Z];
        for (i, &v) in x.iter().chain(u).enumerate() {
            zj[i] = Jet::constant(v);
        }
        for (k, &(var, sc)) in self.param_vars.iter().enumerate() {
            zj[self.nxu() + k] = Jet::constant(nlp_x[var] * sc);
        }
        let mut f = vec![Jet::<0>::default(); self.nx];
        let mut path = vec![Jet::<0>::default(); self.n_path];
        self.model.eval(&zj[..self.z_scale.len()], &mut f, &mut path);
        (f.iter().map(|j| j.v).collect(), path.iter().map(|j| j.v).collect())
    }

    fn variable_name(&self, v: usize) -> Option<String> {
        let (v0, n) = self.vars();
        if v < v0 || v >= v0 + n {
            return None;
        }
        if v == v0 {
            return Some(format!("{}.T", self.spec.name));
        }
        let k = v - v0 - 1;
        let (p, c) = (k / self.nxu(), k % self.nxu());
        let name =
            if c < self.nx { &self.spec.state_names[c] } else { &self.spec.control_names[c - self.nx] };
        Some(format!("{}[{p}].{name}", self.spec.name))
    }

    fn row_name(&self, r: usize) -> Option<String> {
        let (r0, n) = self.rows();
        if r < r0 || r >= r0 + n {
            return None;
        }
        let k = r - r0;
        if k < self.n_defects() {
            let per = if self.spec.method == Scheme::HermiteSimpson { 2 * self.nx } else { self.nx };
            let (iv, i) = (k / per, k % per);
            let (kind, i) = if i < self.nx { ("defect", i) } else { ("hermite", i - self.nx) };
            return Some(format!("{}.{kind}[{iv}].{}", self.spec.name, self.spec.state_names[i]));
        }
        let k = k - self.n_defects();
        let n_path_rows = self.n_points * self.n_path;
        if k >= n_path_rows {
            let k = k - n_path_rows;
            let (iv, h, side) = (k / (2 * self.layout.hull), (k / 2) % self.layout.hull, k % 2);
            let i = self.spec.hull_states[h];
            let end = if side == 0 { "start" } else { "end" };
            return Some(format!("{}.interpolant[{iv}].{}.{end}", self.spec.name, self.spec.state_names[i]));
        }
        Some(format!("{}[{}].{}", self.spec.name, k / self.n_path, self.spec.path_names[k % self.n_path]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nlp::{Nlp, INF};
    use crate::transcription::trajectory::TrajectoryNlp;

    /// The double integrator `x0' = x1, x1' = u` with the cost `u^2`, every
    /// input seeded.
    struct DoubleIntegrator;

    impl PointModel for DoubleIntegrator {
        fn nx(&self) -> usize {
            2
        }
        fn nu(&self) -> usize {
            1
        }
        fn n_path(&self) -> usize {
            0
        }
        fn jet_inputs(&self) -> &[usize] {
            &[0, 1, 2]
        }
        fn eval<const N: usize>(&self, z: &[Jet<N>], f: &mut [Jet<N>], _path: &mut [Jet<N>]) -> Jet<N> {
            f[0] = z[1];
            f[1] = z[2];
            z[2].sq()
        }
    }

    /// A phase of two intervals (a quarter and three quarters of T), unit
    /// scales, so that NLP values are the physical ones.
    fn nlp(scheme: Scheme) -> TrajectoryNlp {
        nlp_with(scheme, vec![])
    }

    /// [`nlp`] with state `b` bounded to [-3, 3] and the interpolant rows of
    /// `hull`.
    fn nlp_with(scheme: Scheme, hull_states: Vec<usize>) -> TrajectoryNlp {
        let free = (-INF, INF);
        let spec = PhaseSpec {
            name: "p".into(),
            method: scheme,
            fractions: vec![0.25, 0.75],
            state_scale: vec![1.0, 1.0],
            control_scale: vec![1.0],
            state_names: vec!["a".into(), "b".into()],
            control_names: vec!["u".into()],
            path_names: vec![],
            duration: (0.1, 10.0),
            duration_scale: 1.0,
            state_bounds: if hull_states.is_empty() { vec![free; 2] } else { vec![free, (-3.0, 3.0)] },
            initial_bounds: vec![free; 2],
            final_bounds: vec![free; 2],
            control_bounds: vec![free],
            path_bounds: vec![],
            path_scale: vec![],
            cost_weight: 1.0,
            hull_states,
            hull_free_start: vec![],
        };
        nlp_of(spec)
    }

    /// The double integrator's one-phase NLP on `spec`.
    fn nlp_of(spec: PhaseSpec) -> TrajectoryNlp {
        let layout = PhaseLayout::for_spec(&spec, &DoubleIntegrator);
        let phase = Phase::<_, 3>::new(spec, DoubleIntegrator, layout, vec![], &[0.1, 0.2, 0.3]).unwrap();
        TrajectoryNlp::new(vec![Box::new(phase)], vec![], vec![], 1.0).unwrap()
    }

    #[test]
    fn hermite_simpson_defects_and_simpson_quadrature_by_hand() {
        let mut p = nlp(Scheme::HermiteSimpson);
        // [T, (x0, x1, u) at the five points: node, mid, node, mid, node].
        let z = [[0.0, 1.0, 2.0], [0.3, 1.4, 1.0], [0.5, 2.0, -1.0], [1.7, 1.5, 0.5], [3.0, 0.0, 4.0]];
        let t = 2.0;
        let x: Vec<f64> = std::iter::once(t).chain(z.iter().flatten().copied()).collect();
        assert_eq!(p.num_variables(), 16);
        assert_eq!(p.num_constraints(), 8);
        let mut g = vec![0.0; 8];
        p.constraints(&x, true, &mut g).unwrap();
        let f = |k: usize| [z[k][1], z[k][2]];
        for (k, tau) in [(0, 0.25), (1, 0.75)] {
            let (a, m, b) = (2 * k, 2 * k + 1, 2 * k + 2);
            let h = t * tau;
            for i in 0..2 {
                let simpson = z[b][i] - z[a][i] - h / 6.0 * (f(a)[i] + 4.0 * f(m)[i] + f(b)[i]);
                let hermite = z[m][i] - 0.5 * (z[a][i] + z[b][i]) - h / 8.0 * (f(a)[i] - f(b)[i]);
                assert!((g[4 * k + i] - simpson).abs() < 1e-15, "Simpson row {k}.{i}");
                assert!((g[4 * k + 2 + i] - hermite).abs() < 1e-15, "Hermite row {k}.{i}");
            }
        }
        // T * sum over intervals of tau/6 (L_a + 4 L_m + L_b), L = u^2.
        let l = |k: usize| z[k][2] * z[k][2];
        let want = t * (0.25 / 6.0 * (l(0) + 4.0 * l(1) + l(2)) + 0.75 / 6.0 * (l(2) + 4.0 * l(3) + l(4)));
        assert!((p.objective(&x, false).unwrap() - want).abs() < 1e-14);
    }

    #[test]
    fn trapezoidal_defects_and_quadrature_by_hand() {
        let mut p = nlp(Scheme::Trapezoidal);
        let z = [[0.0, 1.0, 2.0], [0.5, 2.0, -1.0], [3.0, 0.0, 4.0]];
        let t = 4.0;
        let x: Vec<f64> = std::iter::once(t).chain(z.iter().flatten().copied()).collect();
        assert_eq!((p.num_variables(), p.num_constraints()), (10, 4));
        let mut g = vec![0.0; 4];
        p.constraints(&x, true, &mut g).unwrap();
        let f = |k: usize| [z[k][1], z[k][2]];
        for (k, tau) in [(0, 0.25), (1, 0.75)] {
            for i in 0..2 {
                let d = z[k + 1][i] - z[k][i] - t * tau / 2.0 * (f(k)[i] + f(k + 1)[i]);
                assert!((g[2 * k + i] - d).abs() < 1e-15, "row {k}.{i}");
            }
        }
        let l = |k: usize| z[k][2] * z[k][2];
        let want = t * (0.25 / 2.0 * (l(0) + l(1)) + 0.75 / 2.0 * (l(1) + l(2)));
        assert!((p.objective(&x, false).unwrap() - want).abs() < 1e-14);
        // Variables and rows are named for diagnostics.
        assert_eq!(p.variable_name(0).as_deref(), Some("p.T"));
        assert_eq!(p.variable_name(6).as_deref(), Some("p[1].u"));
        assert_eq!(p.constraint_name(3).as_deref(), Some("p.defect[1].b"));
    }

    #[test]
    fn interpolant_rows_are_the_cubic_s_inner_bernstein_coefficients() {
        let mut p = nlp_with(Scheme::HermiteSimpson, vec![1]);
        let z = [[0.0, 1.0, 2.0], [0.3, 1.4, 1.0], [0.5, 2.0, -1.0], [1.7, 1.5, 0.5], [3.0, 0.0, 4.0]];
        let t = 2.0;
        let x: Vec<f64> = std::iter::once(t).chain(z.iter().flatten().copied()).collect();
        // The 8 defects, then two rows per interval for state b.
        assert_eq!(p.num_constraints(), 12);
        let mut g = vec![0.0; 12];
        p.constraints(&x, true, &mut g).unwrap();
        // b' = u: x_a + h u_a / 3 and x_b - h u_b / 3 per interval.
        for (k, tau) in [(0, 0.25), (1, 0.75)] {
            let (a, b) = (2 * k, 2 * k + 2);
            let h = t * tau;
            assert!((g[8 + 2 * k] - (z[a][1] + h * z[a][2] / 3.0)).abs() < 1e-15, "interval {k} start");
            assert!((g[9 + 2 * k] - (z[b][1] - h * z[b][2] / 3.0)).abs() < 1e-15, "interval {k} end");
        }
        assert_eq!(p.constraint_name(11).as_deref(), Some("p.interpolant[1].b.end"));
        // The rows carry the state's bounds; the midpoints' own bound is
        // loosened by half the range on each side, the nodes' kept.
        let bounds = p.bounds();
        assert_eq!((bounds.g_lower[8], bounds.g_upper[11]), (-3.0, 3.0));
        assert_eq!((bounds.x_lower[5], bounds.x_upper[5]), (-6.0, 6.0));
        assert_eq!((bounds.x_lower[2], bounds.x_upper[8]), (-3.0, 3.0));
        // And their derivatives, the duration's column included.
        let report = crate::nlp::check::check_derivatives(&mut p, &x, &Default::default()).unwrap();
        assert!(report.passed(), "{report}");
        // The trapezoidal scheme has no such rows.
        assert_eq!(nlp_with(Scheme::Trapezoidal, vec![1]).num_constraints(), 4);
    }

    #[test]
    fn a_listed_state_fixed_at_the_start_leaves_the_first_interval_s_rows_free() {
        let mut spec = nlp_with(Scheme::HermiteSimpson, vec![1]).phases[0].spec().clone();
        spec.initial_bounds[1] = (1.0, 1.0);
        spec.hull_free_start = vec![1];
        let p = nlp_of(spec);
        let b = p.bounds();
        // Rows 8 and 9 are the first interval's, 10 and 11 the second's.
        for r in [8, 9] {
            assert_eq!((b.g_lower[r], b.g_upper[r]), (-INF, INF), "row {r}");
        }
        for r in [10, 11] {
            assert_eq!((b.g_lower[r], b.g_upper[r]), (-3.0, 3.0), "row {r}");
        }
        // The start itself stays fixed.
        assert_eq!((b.x_lower[2], b.x_upper[2]), (1.0, 1.0));
        // A fixed state not listed keeps every row bounded.
        let mut spec = p.phases[0].spec().clone();
        spec.hull_free_start.clear();
        let b = nlp_of(spec).bounds();
        for r in 8..12 {
            assert_eq!((b.g_lower[r], b.g_upper[r]), (-3.0, 3.0), "row {r}");
        }
    }

    #[test]
    fn a_layout_that_does_not_fit_the_model_is_refused() {
        let spec = nlp(Scheme::Trapezoidal).phases[0].spec().clone();
        let wrong = PhaseLayout { nx: 3, ..PhaseLayout::of(Scheme::Trapezoidal, 2, &DoubleIntegrator) };
        assert!(Phase::<_, 3>::new(spec, DoubleIntegrator, wrong, vec![], &[0.1, 0.2, 0.3]).is_err());
    }
}
