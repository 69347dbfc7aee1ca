//! The multiphase NLP: transcribed phases, static parameters and endpoint
//! blocks (boundary conditions, linkages between phases, event conditions
//! and terminal cost terms), implementing [`Nlp`].
//!
//! Variables: each phase's block in order, then the static parameters
//! (fixed ones have equal bounds; IPOPT removes them). Rows: each phase's
//! rows, then one row per output of every constraint block.

use super::phase::PhaseNlp;
use super::TranscriptionError;
use crate::model::jet::Jet;
use crate::nlp::{Bounds, EvalError, EvalResult, Nlp, INF};

/// Jet slots of an endpoint block (the most variables one block may use).
pub const BLOCK_N: usize = 12;

/// An endpoint function of a few variables.
pub type BlockFn = Box<dyn Fn(&[Jet<BLOCK_N>]) -> Vec<Jet<BLOCK_N>> + Send + Sync>;

/// What a block's outputs are.
pub enum BlockKind {
    /// Constraints `lower <= out / scale <= upper` (bounds in physical units).
    Constraint {
        /// Lower bounds.
        lower: Vec<f64>,
        /// Upper bounds.
        upper: Vec<f64>,
        /// Row scales.
        scale: Vec<f64>,
    },
    /// A single output added to the objective with this weight.
    Objective {
        /// Weight.
        weight: f64,
    },
}

/// A function of endpoint variables: linkage, event or terminal cost.
pub struct Block {
    /// Name (diagnostics).
    pub name: String,
    /// Global variables it reads, in the order of the function's inputs.
    pub vars: Vec<usize>,
    /// Physical value per unit of each variable (its scale).
    pub scales: Vec<f64>,
    /// Constraint or objective.
    pub kind: BlockKind,
    /// The function (of physical values).
    pub f: BlockFn,
    /// `(phase, interval)` for one of a family of blocks with one block per
    /// mesh interval (placed after every other block of the NLP); `None`
    /// for a block of the phases' ends.
    pub interval: Option<(usize, usize)>,
}

impl Block {
    fn n_rows(&self) -> usize {
        match &self.kind {
            BlockKind::Constraint { lower, .. } => lower.len(),
            BlockKind::Objective { .. } => 0,
        }
    }

    /// Outputs as jets of the block's inputs, at the NLP point `x`.
    fn eval(&self, x: &[f64]) -> Vec<Jet<BLOCK_N>> {
        let inputs: Vec<Jet<BLOCK_N>> = self
            .vars
            .iter()
            .zip(&self.scales)
            .enumerate()
            .map(|(k, (&v, &s))| Jet::variable(x[v] * s, k))
            .collect();
        (self.f)(&inputs)
    }
}

/// One constraint output of an endpoint block at a point.
#[derive(Debug, Clone, PartialEq)]
pub struct EventRow {
    /// The block's name (with the output's index when it has several).
    pub name: String,
    /// Value, physical.
    pub value: f64,
    /// Bounds, physical.
    pub range: (f64, f64),
    /// Row scale.
    pub scale: f64,
    /// The phase whose variables the block reads first.
    pub phase: Option<usize>,
}

/// A static parameter (e.g. the glide-slope target or the flare altitude).
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// Name.
    pub name: String,
    /// Initial value (physical).
    pub value: f64,
    /// Bounds (equal: fixed).
    pub bounds: (f64, f64),
    /// Scale.
    pub scale: f64,
}

/// A proximal term `weight / 2 * sum (x_j - center_j)^2` over the scaled
/// variables `vars`, added to the (scaled) objective. It gives directions
/// in which the rest of the objective is flat a curvature of `weight`, so
/// a Newton step along them is bounded and the optimum there is the point
/// nearest the center.
#[derive(Debug, Clone, PartialEq)]
pub struct Proximal {
    /// Curvature per scaled variable.
    pub weight: f64,
    /// The point it pulls towards (scaled, one value per NLP variable).
    pub center: Vec<f64>,
    /// The variables it covers.
    pub vars: Vec<usize>,
}

/// The multiphase NLP.
pub struct TrajectoryNlp {
    /// Phases in order.
    pub phases: Vec<Box<dyn PhaseNlp>>,
    /// Static parameters (variables after the phases).
    pub params: Vec<Param>,
    /// Endpoint blocks.
    pub blocks: Vec<Block>,
    /// Factor on the whole objective.
    pub objective_scale: f64,
    /// The initial point.
    pub x0: Vec<f64>,
    /// Variables whose phase bound a constraint block supersedes, with the
    /// looser scaled bounds `(variable, lower, upper)` that replace it.
    pub loosened: Vec<(usize, f64, f64)>,
    /// An optional proximal term of the objective (see [`Proximal`]).
    pub proximal: Option<Proximal>,
    n: usize,
    m: usize,
    block_row0: Vec<usize>,
}

impl TrajectoryNlp {
    /// Assembles the NLP. Phases must occupy variables `0..` contiguously
    /// and rows `0..` contiguously, in order.
    pub fn new(
        phases: Vec<Box<dyn PhaseNlp>>,
        params: Vec<Param>,
        blocks: Vec<Block>,
        objective_scale: f64,
    ) -> Result<Self, TranscriptionError> {
        let mut nv = 0;
        let mut nr = 0;
        for ph in &phases {
            let (v0, n) = ph.vars();
            let (r0, m) = ph.rows();
            if v0 != nv || r0 != nr {
                return Err(TranscriptionError::NotContiguous(ph.spec().name.clone()));
            }
            nv += n;
            nr += m;
        }
        let n = nv + params.len();
        let mut block_row0 = Vec::with_capacity(blocks.len());
        for b in &blocks {
            if b.vars.len() > BLOCK_N || b.vars.iter().any(|&v| v >= n) || b.vars.len() != b.scales.len() {
                return Err(TranscriptionError::Block(b.name.clone()));
            }
            block_row0.push(nr);
            nr += b.n_rows();
        }
        let mut nlp = TrajectoryNlp {
            phases,
            params,
            blocks,
            objective_scale,
            x0: vec![0.0; n],
            loosened: Vec::new(),
            proximal: None,
            n,
            m: nr,
            block_row0,
        };
        for (k, p) in nlp.params.iter().enumerate() {
            nlp.x0[nv + k] = p.value / p.scale;
        }
        Ok(nlp)
    }

    /// Every constraint output of the endpoint blocks (not the per-interval
    /// ones) at the point `x`:
    /// name, value and bounds (physical), scale, and the phase whose
    /// variables it reads first (the earlier phase of a linkage).
    pub fn event_rows(&self, x: &[f64]) -> Vec<EventRow> {
        let mut rows = Vec::new();
        for b in &self.blocks {
            let BlockKind::Constraint { lower, upper, scale } = &b.kind else { continue };
            if b.interval.is_some() {
                // Mesh rows on the controls: not events, and the phase ends
                // do not move them.
                continue;
            }
            let first = b.vars.iter().min().copied().unwrap_or(0);
            let phase = self.phases.iter().position(|ph| {
                let (v0, n) = ph.vars();
                (v0..v0 + n).contains(&first)
            });
            for (o, out) in b.eval(x).iter().enumerate() {
                let name = if lower.len() == 1 { b.name.clone() } else { format!("{}[{o}]", b.name) };
                rows.push(EventRow {
                    name,
                    value: out.v,
                    range: (lower[o], upper[o]),
                    scale: scale[o],
                    phase,
                });
            }
        }
        rows
    }

    /// Global variable of parameter `k`.
    pub fn param_index(&self, k: usize) -> usize {
        self.n - self.params.len() + k
    }

    fn invalidate(&mut self) {
        for ph in &mut self.phases {
            ph.invalidate();
        }
    }

    fn ensure_values(&mut self, x: &[f64]) -> EvalResult<()> {
        for ph in &mut self.phases {
            ph.ensure_values(x)?;
        }
        Ok(())
    }

    fn ensure_derivatives(&mut self, x: &[f64]) -> EvalResult<()> {
        for ph in &mut self.phases {
            ph.ensure_derivatives(x)?;
        }
        Ok(())
    }

    fn jacobian_entries(&self, x: &[f64], emit: &mut dyn FnMut(usize, usize, f64)) {
        for ph in &self.phases {
            ph.jacobian(x, emit);
        }
        for (b, &r0) in self.blocks.iter().zip(&self.block_row0) {
            if let BlockKind::Constraint { scale, .. } = &b.kind {
                let out = b.eval(x);
                for (o, jet) in out.iter().enumerate() {
                    for (k, &v) in b.vars.iter().enumerate() {
                        emit(r0 + o, v, jet.g[k] * b.scales[k] / scale[o]);
                    }
                }
            }
        }
    }

    fn hessian_entries(
        &self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        emit: &mut dyn FnMut(usize, usize, f64),
    ) {
        for ph in &self.phases {
            ph.hessian(x, sigma * self.objective_scale, lambda, emit);
        }
        for (b, &r0) in self.blocks.iter().zip(&self.block_row0) {
            let out = b.eval(x);
            let weights: Vec<f64> = match &b.kind {
                BlockKind::Constraint { scale, .. } => {
                    (0..out.len()).map(|o| lambda[r0 + o] / scale[o]).collect()
                }
                BlockKind::Objective { weight } => vec![sigma * self.objective_scale * weight],
            };
            for a in 0..b.vars.len() {
                for c in 0..=a {
                    let h: f64 = out.iter().zip(&weights).map(|(j, w)| w * j.h[a][c]).sum();
                    emit(b.vars[a], b.vars[c], h * b.scales[a] * b.scales[c]);
                }
            }
        }
        if let Some(p) = &self.proximal {
            for &v in &p.vars {
                emit(v, v, sigma * p.weight);
            }
        }
    }

    /// The proximal term's value at `x` (0 without one).
    fn proximal_value(&self, x: &[f64]) -> f64 {
        self.proximal.as_ref().map_or(0.0, |p| {
            0.5 * p.weight * p.vars.iter().map(|&v| (x[v] - p.center[v]).powi(2)).sum::<f64>()
        })
    }
}

impl Nlp for TrajectoryNlp {
    fn num_variables(&self) -> usize {
        self.n
    }

    fn num_constraints(&self) -> usize {
        self.m
    }

    fn bounds(&self) -> Bounds {
        let mut b = Bounds {
            x_lower: vec![-INF; self.n],
            x_upper: vec![INF; self.n],
            g_lower: vec![-INF; self.m],
            g_upper: vec![INF; self.m],
        };
        for ph in &self.phases {
            ph.bounds(&mut b);
        }
        for (k, p) in self.params.iter().enumerate() {
            let v = self.param_index(k);
            b.x_lower[v] = p.bounds.0 / p.scale;
            b.x_upper[v] = p.bounds.1 / p.scale;
        }
        for &(v, lo, hi) in &self.loosened {
            b.x_lower[v] = lo;
            b.x_upper[v] = hi;
        }
        for (blk, &r0) in self.blocks.iter().zip(&self.block_row0) {
            if let BlockKind::Constraint { lower, upper, scale } = &blk.kind {
                for o in 0..lower.len() {
                    b.g_lower[r0 + o] = if lower[o] <= -INF { -INF } else { lower[o] / scale[o] };
                    b.g_upper[r0 + o] = if upper[o] >= INF { INF } else { upper[o] / scale[o] };
                }
            }
        }
        b
    }

    fn initial_point(&self) -> Vec<f64> {
        self.x0.clone()
    }

    fn objective(&mut self, x: &[f64], new_x: bool) -> EvalResult<f64> {
        if new_x {
            self.invalidate();
        }
        self.ensure_values(x)?;
        let mut f: f64 = self.phases.iter().map(|ph| ph.objective(x)).sum();
        for b in &self.blocks {
            if let BlockKind::Objective { weight } = b.kind {
                let out = b.eval(x);
                f += weight * out[0].v;
            }
        }
        let f = f * self.objective_scale + self.proximal_value(x);
        if f.is_finite() {
            Ok(f)
        } else {
            Err(EvalError::non_finite("objective"))
        }
    }

    fn gradient(&mut self, x: &[f64], new_x: bool, grad: &mut [f64]) -> EvalResult<()> {
        if new_x {
            self.invalidate();
        }
        self.ensure_derivatives(x)?;
        grad.fill(0.0);
        for ph in &self.phases {
            ph.gradient(x, grad);
        }
        for b in &self.blocks {
            if let BlockKind::Objective { weight } = b.kind {
                let out = b.eval(x);
                for (k, &v) in b.vars.iter().enumerate() {
                    grad[v] += weight * out[0].g[k] * b.scales[k];
                }
            }
        }
        grad.iter_mut().for_each(|g| *g *= self.objective_scale);
        if let Some(p) = &self.proximal {
            for &v in &p.vars {
                grad[v] += p.weight * (x[v] - p.center[v]);
            }
        }
        crate::nlp::ensure_finite(grad, "objective gradient")
    }

    fn constraints(&mut self, x: &[f64], new_x: bool, g: &mut [f64]) -> EvalResult<()> {
        if new_x {
            self.invalidate();
        }
        self.ensure_values(x)?;
        for ph in &self.phases {
            ph.constraints(x, g);
        }
        for (b, &r0) in self.blocks.iter().zip(&self.block_row0) {
            if let BlockKind::Constraint { scale, .. } = &b.kind {
                let out = b.eval(x);
                for (o, jet) in out.iter().enumerate() {
                    g[r0 + o] = jet.v / scale[o];
                }
            }
        }
        crate::nlp::ensure_finite(g, "constraints")
    }

    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        let mut s = Vec::new();
        self.jacobian_entries(&self.x0, &mut |r, c, _| s.push((r, c)));
        s
    }

    fn jacobian_values(&mut self, x: &[f64], new_x: bool, values: &mut [f64]) -> EvalResult<()> {
        if new_x {
            self.invalidate();
        }
        self.ensure_derivatives(x)?;
        let mut k = 0;
        self.jacobian_entries(x, &mut |_, _, v| {
            values[k] = v;
            k += 1;
        });
        crate::nlp::ensure_finite(values, "Jacobian")
    }

    fn hessian_structure(&self) -> Option<Vec<(usize, usize)>> {
        let mut s = Vec::new();
        let lambda = vec![0.0; self.m];
        self.hessian_entries(&self.x0, 1.0, &lambda, &mut |r, c, _| s.push((r.max(c), r.min(c))));
        Some(s)
    }

    fn hessian_values(
        &mut self,
        x: &[f64],
        new_x: bool,
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> EvalResult<()> {
        if new_x {
            self.invalidate();
        }
        self.ensure_derivatives(x)?;
        let mut k = 0;
        self.hessian_entries(x, sigma, lambda, &mut |_, _, v| {
            values[k] = v;
            k += 1;
        });
        crate::nlp::ensure_finite(values, "Hessian")
    }

    fn variable_name(&self, j: usize) -> Option<String> {
        if j >= self.n - self.params.len() {
            return self.params.get(j + self.params.len() - self.n).map(|p| p.name.clone());
        }
        self.phases.iter().find_map(|ph| ph.variable_name(j))
    }

    fn constraint_name(&self, i: usize) -> Option<String> {
        if let Some(name) = self.phases.iter().find_map(|ph| ph.row_name(i)) {
            return Some(name);
        }
        self.blocks
            .iter()
            .zip(&self.block_row0)
            .find(|(b, &r0)| i >= r0 && i < r0 + b.n_rows())
            .map(|(b, &r0)| format!("{}[{}]", b.name, i - r0))
    }
}

/// Multipliers of a solution carried onto another mesh of the same phases
/// and blocks: constraint multipliers (`lambda`, length of the rows) and
/// bound multipliers (`z_lower`, `z_upper`, length of the variables).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Multipliers {
    /// Constraint multipliers.
    pub lambda: Vec<f64>,
    /// Lower-bound multipliers.
    pub z_lower: Vec<f64>,
    /// Upper-bound multipliers.
    pub z_upper: Vec<f64>,
}

/// Linear interpolation of `v(t)` given at increasing times `t` (held
/// beyond the ends).
fn lerp(t: &[f64], v: &[f64], s: f64) -> f64 {
    let n = t.len();
    if n == 1 || s <= t[0] {
        return v[0];
    }
    if s >= t[n - 1] {
        return v[n - 1];
    }
    let k = t.partition_point(|&x| x <= s).clamp(1, n - 1);
    let w = if t[k] > t[k - 1] { (s - t[k - 1]) / (t[k] - t[k - 1]) } else { 0.0 };
    v[k - 1] + w * (v[k] - v[k - 1])
}

/// The interval of a mesh (fractions) that holds normalised time `s`, and
/// its length.
fn interval_at(fr: &[f64], s: f64) -> (usize, f64) {
    let mut acc = 0.0;
    for (k, &f) in fr.iter().enumerate() {
        if s <= acc + f || k + 1 == fr.len() {
            return (k, f);
        }
        acc += f;
    }
    (0, fr.first().copied().unwrap_or(1.0))
}

impl TrajectoryNlp {
    /// The multipliers `old` (of the NLP `from`, same phases and blocks on
    /// another mesh) carried onto this NLP: bound multipliers interpolated
    /// in time point by point; Simpson defect multipliers (estimates of the
    /// costates, independent of the interval length) taken from the old
    /// interval at each new interval's middle, Hermite defect and path
    /// multipliers (proportional to the interval length) scaled by the
    /// ratio of the lengths; the parameters' and blocks' multipliers as
    /// they were.
    pub fn carry_multipliers(&self, from: &TrajectoryNlp, old: &Multipliers) -> Multipliers {
        let mut out =
            Multipliers { lambda: vec![0.0; self.m], z_lower: vec![0.0; self.n], z_upper: vec![0.0; self.n] };
        for (new, prev) in self.phases.iter().zip(&from.phases) {
            let (ln, lo) = (new.layout(), prev.layout());
            let (sn, so) = (new.spec(), prev.spec());
            let tn = super::point_times(ln.scheme, &sn.fractions);
            let to = super::point_times(lo.scheme, &so.fractions);
            let nxu = ln.nx + ln.nu;
            // The duration and the point variables.
            out.z_lower[ln.var0] = old.z_lower[lo.var0];
            out.z_upper[ln.var0] = old.z_upper[lo.var0];
            for c in 0..nxu {
                let col = |z: &[f64]| -> Vec<f64> { (0..to.len()).map(|p| z[lo.z_var(p, c)]).collect() };
                let (zl, zu) = (col(&old.z_lower), col(&old.z_upper));
                for (p, &s) in tn.iter().enumerate() {
                    out.z_lower[ln.z_var(p, c)] = lerp(&to, &zl, s);
                    out.z_upper[ln.z_var(p, c)] = lerp(&to, &zu, s);
                }
            }
            // Defect rows, interval by interval.
            let per_n = ln.n_defects() / ln.intervals.max(1);
            let per_o = lo.n_defects() / lo.intervals.max(1);
            let mut acc = 0.0;
            for (k, &f) in sn.fractions.iter().enumerate() {
                let (ko, fo) = interval_at(&so.fractions, acc + 0.5 * f);
                acc += f;
                for r in 0..per_n.min(per_o) {
                    let hermite = ln.scheme == super::Scheme::HermiteSimpson && r >= ln.nx;
                    let ratio = if hermite { f / fo } else { 1.0 };
                    out.lambda[ln.row0 + per_n * k + r] = old.lambda[lo.row0 + per_o * ko + r] * ratio;
                }
            }
            // Path rows, point by point, scaled by the local interval length.
            for j in 0..ln.n_path {
                let v: Vec<f64> = (0..to.len()).map(|p| old.lambda[lo.path_row(p, j)]).collect();
                for (p, &s) in tn.iter().enumerate() {
                    let ratio = interval_at(&sn.fractions, s).1 / interval_at(&so.fractions, s).1;
                    out.lambda[ln.path_row(p, j)] = lerp(&to, &v, s) * ratio;
                }
            }
        }
        // Parameters, then block rows, in the same order in both NLPs.
        let (np_new, np_old) = (self.n - self.params.len(), from.n - from.params.len());
        for k in 0..self.params.len().min(from.params.len()) {
            out.z_lower[np_new + k] = old.z_lower[np_old + k];
            out.z_upper[np_new + k] = old.z_upper[np_old + k];
        }
        let fixed = |b: &&Block| b.interval.is_none();
        let pairs = self.blocks.iter().take_while(fixed).zip(from.blocks.iter().take_while(fixed));
        for (k, (b, _)) in pairs.enumerate() {
            let (r_new, r_old) = (self.block_row0[k], from.block_row0[k]);
            for o in 0..b.n_rows() {
                out.lambda[r_new + o] = old.lambda[r_old + o];
            }
        }
        // The blocks of the mesh (one per interval, last): from the old
        // interval at each new interval's middle, scaled by the ratio of
        // the lengths, as the path rows.
        let mut old_rows: std::collections::HashMap<(&str, usize, usize), usize> = Default::default();
        for (b, &r) in from.blocks.iter().zip(&from.block_row0) {
            if let Some((p, k)) = b.interval {
                old_rows.insert((b.name.as_str(), p, k), r);
            }
        }
        for (b, &r_new) in self.blocks.iter().zip(&self.block_row0) {
            let Some((p, k)) = b.interval else { continue };
            let (Some(new), Some(prev)) = (self.phases.get(p), from.phases.get(p)) else { continue };
            let (fn_, fo_) = (&new.spec().fractions, &prev.spec().fractions);
            let mid = fn_[..k].iter().sum::<f64>() + 0.5 * fn_[k];
            let (ko, fo) = interval_at(fo_, mid);
            if let Some(&r_old) = old_rows.get(&(b.name.as_str(), p, ko)) {
                for o in 0..b.n_rows() {
                    out.lambda[r_new + o] = old.lambda[r_old + o] * fn_[k] / fo;
                }
            }
        }
        out
    }
}
