//! Tensor-product interpolating splines on rectilinear grids in one to three
//! dimensions, with exact gradients and Hessians.
//!
//! Each axis carries a B-spline basis of degree `k = min(3, n - 1)` for `n`
//! breakpoints. For `k = 3` the knot vector is the **not-a-knot** one,
//! `[x0, x0, x0, x0, x2, ..., x(n-3), x(n-1) x4]`, which makes the interpolant
//! identical to scipy's `make_interp_spline(x, y, k=3)` applied axis by axis
//! (and to CasADi's `bspline` interpolant). Axes of two or three points fall
//! back to the linear or quadratic interpolant through them.
//!
//! Coefficients come from solving the interpolation conditions
//! `sum_j c_j B_j(x_i) = y_i` along each axis in turn (precomputed at load).
//!
//! **Beyond the grid** each axis continues smoothly: the interpolant keeps
//! the value, slope and curvature it has at the edge, and the curvature
//! fades to zero over one grid interval (the last one of that end),
//!
//! ```text
//! f(b + d) = f(b) + f'(b) d + f''(b) K(|d|),   K(0) = K'(0) = 0, K''(0) = 1,
//! K''(t w) = 1 - 3t^2 + 2t^3 for t = |d| / w < 1, 0 beyond,
//! ```
//!
//! so the extension is C2 across the edge (C3 at `b +- w`) and linear
//! beyond `b +- w`. A hard clamp (the edge value held, zero slope outside)
//! has a kink at the edge that makes Newton's method cycle wherever the
//! edge coincides with a limit an iterate may cross. [`Spline::eval`]
//! reports how far each input lay outside the grid, so that results can say
//! when a solution touched or left the data.
//!
//! Jets without slots (re-integration in verification, the guess law's
//! flight) get the value alone: the same sums in the same order, so the
//! same number to the bit, without the gradient and Hessian they would drop.

use super::jet::Jet;
use nalgebra::DMatrix;

/// Why a table cannot be interpolated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InterpError {
    /// An axis has fewer than two breakpoints.
    #[error("axis {axis} has {n} breakpoints, at least 2 are needed")]
    TooFewPoints {
        /// Axis index.
        axis: usize,
        /// Breakpoint count.
        n: usize,
    },
    /// Breakpoints are not strictly increasing or not finite.
    #[error("axis {axis} breakpoints are not strictly increasing and finite at index {index}")]
    NotIncreasing {
        /// Axis index.
        axis: usize,
        /// First offending index.
        index: usize,
    },
    /// The value array does not have the product of the axis lengths.
    #[error("values have {got} entries, the axes need {want}")]
    Shape {
        /// Entries given.
        got: usize,
        /// Entries required.
        want: usize,
    },
    /// A value is NaN or infinite.
    #[error("value at flat index {index} is not finite")]
    NonFinite {
        /// Flat (row-major) index.
        index: usize,
    },
    /// More than three axes.
    #[error("{0} axes: at most 3 are supported")]
    TooManyAxes(usize),
    /// The interpolation conditions of an axis have no unique solution.
    #[error("axis {axis}: the interpolation matrix is singular")]
    Singular {
        /// Axis index.
        axis: usize,
    },
}

/// The spline basis of one axis.
#[derive(Debug, Clone, PartialEq)]
struct Axis {
    breaks: Vec<f64>,
    knots: Vec<f64>,
    degree: usize,
    /// Per knot span `s` (from `degree`), the Taylor coefficients at the
    /// span's left knot of its `degree + 1` non-zero basis functions:
    /// `B(t_s + u) = c0 + c1 u + c2 u² + c3 u³` (cubics are exact). Built
    /// once by the recursion, so an evaluation is a search and a Horner
    /// step.
    spans: Vec<[[f64; 4]; 4]>,
}

/// Non-zero basis functions at one coordinate: the first index and the
/// values, first and second derivatives of the `degree + 1` functions.
#[derive(Debug, Clone, Copy)]
struct Basis {
    first: usize,
    count: usize,
    b: [[f64; 4]; 3],
}

impl Axis {
    fn new(axis: usize, breaks: &[f64]) -> Result<Axis, InterpError> {
        let n = breaks.len();
        if n < 2 {
            return Err(InterpError::TooFewPoints { axis, n });
        }
        for i in 0..n {
            if !breaks[i].is_finite() || (i > 0 && breaks[i] <= breaks[i - 1]) {
                return Err(InterpError::NotIncreasing { axis, index: i });
            }
        }
        let degree = (n - 1).min(3);
        let mut knots = vec![breaks[0]; degree + 1];
        if degree == 3 {
            knots.extend_from_slice(&breaks[2..n - 2]);
        }
        knots.extend(std::iter::repeat_n(breaks[n - 1], degree + 1));
        let mut a = Axis { breaks: breaks.to_vec(), knots, degree, spans: Vec::new() };
        a.spans = (degree..n)
            .map(|s| {
                let (t0, h) = (a.knots[s], a.knots[s + 1] - a.knots[s]);
                let (b0, bm) = (a.basis_recursive(t0), a.basis_recursive(t0 + 0.5 * h));
                std::array::from_fn(|j| {
                    // The third derivative is constant on the span: from
                    // the second derivatives at its start and middle.
                    let d3 = 2.0 * (bm.b[2][j] - b0.b[2][j]) / h;
                    [b0.b[0][j], b0.b[1][j], 0.5 * b0.b[2][j], d3 / 6.0]
                })
            })
            .collect();
        Ok(a)
    }

    fn n(&self) -> usize {
        self.breaks.len()
    }

    /// The edge nearest `x` when it lies outside the grid, with the signed
    /// distance beyond it and the width of the end interval (the margin
    /// over which the extension's curvature fades); `None` inside.
    fn outside(&self, x: f64) -> Option<(f64, f64, f64)> {
        let n = self.n();
        let (lo, hi) = (self.breaks[0], self.breaks[n - 1]);
        if x < lo {
            Some((lo, x - lo, self.breaks[1] - lo))
        } else if x > hi {
            Some((hi, x - hi, hi - self.breaks[n - 2]))
        } else {
            None
        }
    }

    /// Basis functions at `x` anywhere: inside the grid the spline's own,
    /// outside the C2 extension of the module docs applied to each basis
    /// function (the extension is linear in the function, so extending the
    /// basis extends the interpolant).
    fn basis_anywhere(&self, x: f64) -> (Basis, f64) {
        let Some((edge, d, w)) = self.outside(x) else { return (self.basis(x), 0.0) };
        let mut b = self.basis(edge);
        let (k0, k1, k2) = fade(d.abs(), w);
        let sign = d.signum();
        for i in 0..b.count {
            let (v, s1, s2) = (b.b[0][i], b.b[1][i], b.b[2][i]);
            b.b[0][i] = v + s1 * d + s2 * k0;
            b.b[1][i] = s1 + s2 * sign * k1;
            b.b[2][i] = s2 * k2;
        }
        (b, d)
    }

    /// Basis functions and two derivatives at `x` (inside the grid), from
    /// the span's Taylor coefficients.
    fn basis(&self, x: f64) -> Basis {
        let (p, n) = (self.degree, self.n());
        let s = p + self.knots[p + 1..n].partition_point(|&k| k <= x);
        let u = x - self.knots[s];
        let c = &self.spans[s - p];
        let mut b = [[0.0; 4]; 3];
        for j in 0..=p {
            let [c0, c1, c2, c3] = c[j];
            b[0][j] = c0 + u * (c1 + u * (c2 + u * c3));
            b[1][j] = c1 + u * (2.0 * c2 + 3.0 * c3 * u);
            b[2][j] = 2.0 * c2 + 6.0 * c3 * u;
        }
        Basis { first: s - p, count: p + 1, b }
    }

    /// Basis functions and two derivatives at `x` (inside the grid), by the
    /// Cox-de Boor recursion with derivatives (Piegl & Tiller, A2.3).
    fn basis_recursive(&self, x: f64) -> Basis {
        let p = self.degree;
        let n = self.n();
        let t = &self.knots;
        // Span index s with t[s] <= x < t[s+1], p <= s <= n-1 (binary
        // search over the interior knots).
        let s = p + t[p + 1..n].partition_point(|&k| k <= x);
        let mut ndu = [[0.0f64; 4]; 4];
        let mut left = [0.0f64; 4];
        let mut right = [0.0f64; 4];
        ndu[0][0] = 1.0;
        for j in 1..=p {
            left[j] = x - t[s + 1 - j];
            right[j] = t[s + j] - x;
            let mut saved = 0.0;
            for r in 0..j {
                ndu[j][r] = right[r + 1] + left[j - r];
                let temp = ndu[r][j - 1] / ndu[j][r];
                ndu[r][j] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            ndu[j][j] = saved;
        }
        let mut ders = [[0.0f64; 4]; 3];
        for j in 0..=p {
            ders[0][j] = ndu[j][p];
        }
        let mut a = [[0.0f64; 4]; 2];
        for r in 0..=p {
            let (mut s1, mut s2) = (0usize, 1usize);
            a[0][0] = 1.0;
            for k in 1..=2usize.min(p) {
                let mut d = 0.0;
                let rk = r as isize - k as isize;
                let pk = p - k;
                if r >= k {
                    a[s2][0] = a[s1][0] / ndu[pk + 1][rk as usize];
                    d = a[s2][0] * ndu[rk as usize][pk];
                }
                let j1 = if rk >= -1 { 1 } else { (-rk) as usize };
                let j2 = if (r as isize - 1) <= pk as isize { k - 1 } else { p - r };
                for j in j1..=j2 {
                    let idx = (rk + j as isize) as usize;
                    a[s2][j] = (a[s1][j] - a[s1][j - 1]) / ndu[pk + 1][idx];
                    d += a[s2][j] * ndu[idx][pk];
                }
                if r <= pk {
                    a[s2][k] = -a[s1][k - 1] / ndu[pk + 1][r];
                    d += a[s2][k] * ndu[r][pk];
                }
                ders[k][r] = d;
                std::mem::swap(&mut s1, &mut s2);
            }
        }
        let mut factor = p as f64;
        for k in 1..=2usize.min(p) {
            for j in 0..=p {
                ders[k][j] *= factor;
            }
            factor *= (p - k) as f64;
        }
        Basis { first: s - p, count: p + 1, b: ders }
    }

    /// Inverse of the interpolation matrix `A[i][j] = B_j(x_i)`.
    fn inverse_collocation(&self, axis: usize) -> Result<DMatrix<f64>, InterpError> {
        let n = self.n();
        let mut a = DMatrix::<f64>::zeros(n, n);
        for (i, &x) in self.breaks.iter().enumerate() {
            let b = self.basis_recursive(x);
            for k in 0..b.count {
                a[(i, b.first + k)] = b.b[0][k];
            }
        }
        // Square, banded and non-singular for strictly increasing breaks
        // (Schoenberg-Whitney holds for these knots); a singular matrix
        // would mean breakpoints too close for f64, reported, not patched.
        a.try_inverse().ok_or(InterpError::Singular { axis })
    }
}

/// The longest axis solved by its dense inverse.
const DENSE_AXIS_MAX: usize = 64;

/// How the interpolation conditions along one axis are solved.
enum LineSolver {
    /// The inverse of the collocation matrix.
    Dense(DMatrix<f64>),
    /// Its banded factors.
    Banded(Banded),
}

/// The LU factors of an axis' collocation matrix `A[i][j] = B_j(x_i)`,
/// whose row `i` is nonzero only on the four B-splines around `x_i`:
/// banded, and totally positive, so Gaussian elimination without pivoting
/// is stable (de Boor, A Practical Guide to Splines, ch. XIII).
struct Banded {
    /// Rows: the first nonzero column and the row's entries from it, of
    /// `U` after the elimination.
    rows: Vec<(usize, Vec<f64>)>,
    /// The multipliers of `L`, per row: (pivot row, multiplier).
    lower: Vec<Vec<(usize, f64)>>,
}

impl Banded {
    fn factor(axis: &Axis, index: usize) -> Result<Banded, InterpError> {
        let n = axis.n();
        let width = 2 * (axis.degree + 1);
        let mut rows: Vec<(usize, Vec<f64>)> = axis
            .breaks
            .iter()
            .map(|&x| {
                let b = axis.basis_recursive(x);
                let mut r = vec![0.0; width];
                r[..b.count].copy_from_slice(&b.b[0][..b.count]);
                (b.first, r)
            })
            .collect();
        let mut lower = vec![Vec::new(); n];
        for k in 0..n {
            let (first, ref row) = rows[k];
            let off =
                k.checked_sub(first).filter(|&o| o < width).ok_or(InterpError::Singular { axis: index })?;
            let pivot = row[off];
            if pivot.abs() < 1e-300 {
                return Err(InterpError::Singular { axis: index });
            }
            let pivot_row: Vec<f64> = row.clone();
            for i in k + 1..n.min(k + width) {
                let (fi, ref mut ri) = rows[i];
                if fi > k {
                    continue;
                }
                let m = ri[k - fi] / pivot;
                if m == 0.0 {
                    continue;
                }
                for c in k..(first + width).min(fi + width) {
                    ri[c - fi] -= m * pivot_row[c - first];
                }
                lower[i].push((k, m));
            }
        }
        Ok(Banded { rows, lower })
    }

    /// Solves `A c = y` in place.
    fn solve(&self, y: &mut [f64]) {
        let n = y.len();
        for i in 0..n {
            for &(k, m) in &self.lower[i] {
                y[i] -= m * y[k];
            }
        }
        for k in (0..n).rev() {
            let (first, ref row) = self.rows[k];
            let mut s = y[k];
            for c in k + 1..(first + row.len()).min(n) {
                s -= row[c - first] * y[c];
            }
            y[k] = s / row[k - first];
        }
    }
}

/// `K(a)`, `K'(a)`, `K''(a)` of the extension (module docs) at distance
/// `a >= 0` beyond the edge, for the margin `w`.
fn fade(a: f64, w: f64) -> (f64, f64, f64) {
    let t = a / w;
    if t >= 1.0 {
        (0.35 * w * w + 0.5 * w * (a - w), 0.5 * w, 0.0)
    } else {
        let (t2, t3) = (t * t, t * t * t);
        (
            w * w * (0.5 * t2 - 0.25 * t2 * t2 + 0.1 * t2 * t3),
            w * (t - t3 + 0.5 * t2 * t2),
            1.0 - 3.0 * t2 + 2.0 * t3,
        )
    }
}

/// A tensor-product spline in `D <= 3` dimensions.
#[derive(Debug, Clone, PartialEq)]
pub struct Spline {
    axes: Vec<Axis>,
    /// B-spline coefficients, row-major in axis order.
    coef: Vec<f64>,
    strides: Vec<usize>,
}

/// A spline value with its gradient and Hessian with respect to the `D`
/// inputs (entries beyond `D` are zero), and how far each input lay outside
/// the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SplineValue {
    /// Value.
    pub value: f64,
    /// Gradient.
    pub grad: [f64; 3],
    /// Hessian.
    pub hess: [[f64; 3]; 3],
    /// Signed distance of each input beyond its axis' grid, in the axis'
    /// unit (0 inside; negative below the first breakpoint).
    pub outside: [f64; 3],
}

impl Spline {
    /// Builds the interpolant of `values` (row-major, axis 0 slowest) on the
    /// given breakpoints.
    pub fn new(breaks: &[&[f64]], values: &[f64]) -> Result<Spline, InterpError> {
        if breaks.len() > 3 {
            return Err(InterpError::TooManyAxes(breaks.len()));
        }
        let axes: Vec<Axis> =
            breaks.iter().enumerate().map(|(i, b)| Axis::new(i, b)).collect::<Result<_, _>>()?;
        let want: usize = axes.iter().map(Axis::n).product();
        if values.len() != want {
            return Err(InterpError::Shape { got: values.len(), want });
        }
        if let Some(index) = values.iter().position(|v| !v.is_finite()) {
            return Err(InterpError::NonFinite { index });
        }
        let d = axes.len();
        let mut strides = vec![1usize; d];
        for i in (0..d.saturating_sub(1)).rev() {
            strides[i] = strides[i + 1] * axes[i + 1].n();
        }
        // Solve the interpolation conditions along each axis in turn: a
        // short axis by its dense inverse (the coefficients of every
        // shipped table), a long one by a banded elimination, whose cost
        // grows with its length and not with its cube.
        let mut coef = values.to_vec();
        for (ax, axis) in axes.iter().enumerate() {
            let n = axis.n();
            let solver = if n <= DENSE_AXIS_MAX {
                LineSolver::Dense(axis.inverse_collocation(ax)?)
            } else {
                LineSolver::Banded(Banded::factor(axis, ax)?)
            };
            let stride = strides[ax];
            let mut line = vec![0.0; n];
            for start in 0..want {
                // `start` is the first element of a line along `ax`.
                if !(start / stride).is_multiple_of(n) {
                    continue;
                }
                for (i, l) in line.iter_mut().enumerate() {
                    *l = coef[start + i * stride];
                }
                match &solver {
                    LineSolver::Dense(inv) => {
                        for i in 0..n {
                            coef[start + i * stride] = (0..n).map(|j| inv[(i, j)] * line[j]).sum();
                        }
                    }
                    LineSolver::Banded(b) => {
                        b.solve(&mut line);
                        for (i, l) in line.iter().enumerate() {
                            coef[start + i * stride] = *l;
                        }
                    }
                }
            }
        }
        Ok(Spline { axes, coef, strides })
    }

    /// Number of input dimensions.
    pub fn dims(&self) -> usize {
        self.axes.len()
    }

    /// The breakpoints of axis `i`.
    pub fn breaks(&self, i: usize) -> &[f64] {
        &self.axes[i].breaks
    }

    /// Value, gradient and Hessian at `x` (first `dims()` entries used).
    pub fn eval(&self, x: &[f64]) -> SplineValue {
        let (bases, outside) = self.bases(x);
        self.contract(&bases, outside)
    }

    /// The non-zero basis functions of every axis at `x` (a trivial one for
    /// the axes beyond `dims()`), and how far each input lay outside.
    fn bases(&self, x: &[f64]) -> ([Basis; 3], [f64; 3]) {
        let mut outside = [0.0; 3];
        let mut bases = [Basis { first: 0, count: 1, b: [[1.0, 0.0, 0.0, 0.0], [0.0; 4], [0.0; 4]] }; 3];
        for ax in 0..self.dims() {
            (bases[ax], outside[ax]) = self.axes[ax].basis_anywhere(x[ax]);
        }
        (bases, outside)
    }

    /// The tensor product of `bases` with the coefficients. The usual
    /// counts (cubic axes, a trivial third axis of a 2-D table) get their
    /// own copy with constant loop bounds, which the compiler unrolls; the
    /// sums are formed in the same order in every copy.
    fn contract(&self, bases: &[Basis; 3], outside: [f64; 3]) -> SplineValue {
        match (bases[0].count, bases[1].count, bases[2].count) {
            (4, 4, 4) => self.contract_counts(bases, outside, 4, 4, 4),
            (4, 4, 1) => self.contract_counts(bases, outside, 4, 4, 1),
            (4, 1, 1) => self.contract_counts(bases, outside, 4, 1, 1),
            (n0, n1, n2) => self.contract_counts(bases, outside, n0, n1, n2),
        }
    }

    #[inline(always)]
    fn contract_counts(
        &self,
        bases: &[Basis; 3],
        outside: [f64; 3],
        n0: usize,
        n1: usize,
        n2: usize,
    ) -> SplineValue {
        let d = self.dims();
        let stride = |ax: usize| if ax < d { self.strides[ax] } else { 0 };
        let (s0, s1, s2) = (stride(0), stride(1), stride(2));
        let mut out = SplineValue { value: 0.0, grad: [0.0; 3], hess: [[0.0; 3]; 3], outside };
        let [b0, b1, b2] = bases;
        // The tensor product contracted one axis at a time: over the last
        // axis with its three derivative orders, then over the middle one
        // with the six order pairs of total order <= 2, then over the
        // first; about an eighth of the products of the direct triple sum.
        // Order pairs (o1, o2) kept after the middle axis.
        const PAIRS: [(usize, usize); 6] = [(0, 0), (1, 0), (0, 1), (2, 0), (0, 2), (1, 1)];
        for i in 0..n0 {
            let mut mid = [0.0; 6];
            for j in 0..n1 {
                let row = (b0.first + i) * s0 + (b1.first + j) * s1;
                let mut last = [0.0; 3];
                for k in 0..n2 {
                    let c = self.coef[row + (b2.first + k) * s2];
                    for (o, l) in last.iter_mut().enumerate() {
                        *l += c * b2.b[o][k];
                    }
                }
                for (m, &(o1, o2)) in mid.iter_mut().zip(&PAIRS) {
                    *m += b1.b[o1][j] * last[o2];
                }
            }
            let [m00, m10, m01, m20, m02, m11] = mid;
            let (v, d1, d2) = (b0.b[0][i], b0.b[1][i], b0.b[2][i]);
            out.value += v * m00;
            out.grad[0] += d1 * m00;
            out.grad[1] += v * m10;
            out.grad[2] += v * m01;
            out.hess[0][0] += d2 * m00;
            out.hess[1][1] += v * m20;
            out.hess[2][2] += v * m02;
            out.hess[0][1] += d1 * m10;
            out.hess[0][2] += d1 * m01;
            out.hess[1][2] += v * m11;
        }
        out.hess[1][0] = out.hess[0][1];
        out.hess[2][0] = out.hess[0][2];
        out.hess[2][1] = out.hess[1][2];
        out
    }

    /// The value alone from `bases`: the sums of [`Spline::contract`]'s
    /// value, formed in the same order, so the result is the same to the
    /// bit at about a quarter of the products.
    fn contract_value(&self, bases: &[Basis; 3]) -> f64 {
        match (bases[0].count, bases[1].count, bases[2].count) {
            (4, 4, 4) => self.contract_value_counts(bases, 4, 4, 4),
            (4, 4, 1) => self.contract_value_counts(bases, 4, 4, 1),
            (4, 1, 1) => self.contract_value_counts(bases, 4, 1, 1),
            (n0, n1, n2) => self.contract_value_counts(bases, n0, n1, n2),
        }
    }

    #[inline(always)]
    fn contract_value_counts(&self, bases: &[Basis; 3], n0: usize, n1: usize, n2: usize) -> f64 {
        let d = self.dims();
        let stride = |ax: usize| if ax < d { self.strides[ax] } else { 0 };
        let (s0, s1, s2) = (stride(0), stride(1), stride(2));
        let [b0, b1, b2] = bases;
        let mut value = 0.0;
        for i in 0..n0 {
            let mut m00 = 0.0;
            for j in 0..n1 {
                let row = (b0.first + i) * s0 + (b1.first + j) * s1;
                let mut last = 0.0;
                for k in 0..n2 {
                    last += self.coef[row + (b2.first + k) * s2] * b2.b[0][k];
                }
                m00 += b1.b[0][j] * last;
            }
            value += b0.b[0][i] * m00;
        }
        value
    }

    /// What [`Spline::contract`] gives jets of `N` slots: a plain value
    /// (`N` = 0, as in re-integration and the guess law) needs neither
    /// gradient nor Hessian, which are left at zero.
    fn contract_for<const N: usize>(&self, bases: &[Basis; 3], outside: [f64; 3]) -> SplineValue {
        if N == 0 {
            SplineValue { value: self.contract_value(bases), grad: [0.0; 3], hess: [[0.0; 3]; 3], outside }
        } else {
            self.contract(bases, outside)
        }
    }

    /// The spline applied to jets (exact chain rule), with the distances
    /// outside the grid.
    pub fn eval_jet<const N: usize, const D: usize>(&self, x: &[Jet<N>; D]) -> (Jet<N>, [f64; 3]) {
        let (bases, outside) = self.bases(&values(x));
        let s = self.contract_for::<N>(&bases, outside);
        (compose(x, &s), s.outside)
    }
}

/// The plain values of jet inputs, padded to three.
fn values<const N: usize, const D: usize>(x: &[Jet<N>; D]) -> [f64; 3] {
    let mut p = [0.0; 3];
    for (k, xi) in x.iter().enumerate() {
        p[k] = xi.v;
    }
    p
}

/// A spline value carried through the jets of its inputs.
fn compose<const N: usize, const D: usize>(x: &[Jet<N>; D], s: &SplineValue) -> Jet<N> {
    let grad: [f64; D] = std::array::from_fn(|k| s.grad[k]);
    let hess: [[f64; D]; D] = std::array::from_fn(|k| std::array::from_fn(|l| s.hess[k][l]));
    Jet::compose(x, s.value, &grad, &hess)
}

/// Splines read at the same inputs (a database's CL, CD and Cm tables).
/// When all of them share one grid the basis functions at a point are
/// found once for the set; the values are those of evaluating each member
/// alone, bit for bit.
#[derive(Debug, Clone, PartialEq)]
pub struct SplineSet<const M: usize> {
    members: [Spline; M],
    shared: bool,
}

impl<const M: usize> SplineSet<M> {
    /// The set of `members`, which may lie on different grids.
    pub fn new(members: [Spline; M]) -> SplineSet<M> {
        let shared = members.iter().all(|s| s.axes == members[0].axes);
        SplineSet { members, shared }
    }

    /// Each member applied to the jets `x`, with its distances outside the
    /// grid.
    pub fn eval_jet<const N: usize, const D: usize>(&self, x: &[Jet<N>; D]) -> [(Jet<N>, [f64; 3]); M] {
        let p = values(x);
        let shared = self.shared.then(|| self.members[0].bases(&p));
        std::array::from_fn(|i| {
            let s = &self.members[i];
            let v = match &shared {
                Some((bases, outside)) => s.contract_for::<N>(bases, *outside),
                None => {
                    let (bases, outside) = s.bases(&p);
                    s.contract_for::<N>(&bases, outside)
                }
            };
            (compose(x, &v), v.outside)
        })
    }
}

impl<const M: usize> std::ops::Index<usize> for SplineSet<M> {
    type Output = Spline;
    fn index(&self, i: usize) -> &Spline {
        &self.members[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table_2d() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let x: Vec<f64> = vec![0.0, 0.5, 1.5, 2.0, 3.5, 4.0];
        let y: Vec<f64> = vec![-1.0, 0.0, 2.0, 2.5, 3.0];
        let mut v = Vec::new();
        for &a in &x {
            for &b in &y {
                v.push((a * 0.7).sin() * (1.0 + b * b * 0.1) + a * b * 0.05);
            }
        }
        (x, y, v)
    }

    #[test]
    fn the_span_coefficients_give_the_recursion_s_basis() {
        // Every degree the axes use (1 to 3), uneven breaks, points across
        // every span and on the knots.
        for breaks in [vec![0.0, 2.0], vec![0.0, 1.0, 3.0], vec![-1.0, 0.0, 0.5, 2.0, 2.1, 4.0, 7.0]] {
            let a = Axis::new(0, &breaks).unwrap();
            let (lo, hi) = (breaks[0], breaks[breaks.len() - 1]);
            for k in 0..=200 {
                let x = lo + (hi - lo) * f64::from(k) / 200.0;
                let (fast, slow) = (a.basis(x), a.basis_recursive(x));
                assert_eq!((fast.first, fast.count), (slow.first, slow.count), "x = {x}");
                for o in 0..3 {
                    for j in 0..fast.count {
                        let (f, s) = (fast.b[o][j], slow.b[o][j]);
                        assert!((f - s).abs() <= 1e-11 * (1.0 + s.abs()), "x = {x}, order {o}: {f} vs {s}");
                    }
                }
            }
        }
    }

    #[test]
    fn reproduces_the_table_at_the_knots() {
        let (x, y, v) = table_2d();
        let s = Spline::new(&[&x, &y], &v).unwrap();
        for (i, &a) in x.iter().enumerate() {
            for (j, &b) in y.iter().enumerate() {
                let got = s.eval(&[a, b]).value;
                assert!((got - v[i * y.len() + j]).abs() < 1e-12, "({a}, {b})");
            }
        }
    }

    #[test]
    fn cubics_are_reproduced_exactly() {
        // Not-a-knot splines reproduce any cubic polynomial.
        let x = [0.0, 0.3, 1.0, 1.7, 2.0, 3.1, 4.0];
        let f = |t: f64| 1.0 - 2.0 * t + 0.5 * t * t - 0.3 * t * t * t;
        let v: Vec<f64> = x.iter().map(|&t| f(t)).collect();
        let s = Spline::new(&[&x], &v).unwrap();
        for t in [0.05, 0.77, 1.5, 2.9, 3.99] {
            let e = s.eval(&[t]);
            assert!((e.value - f(t)).abs() < 1e-12);
            assert!((e.grad[0] - (-2.0 + t - 0.9 * t * t)).abs() < 1e-11);
            assert!((e.hess[0][0] - (1.0 - 1.8 * t)).abs() < 1e-10);
        }
    }

    #[test]
    fn short_axes_fall_back_to_lower_degree() {
        let s = Spline::new(&[&[0.0, 2.0]], &[1.0, 5.0]).unwrap();
        assert!((s.eval(&[0.5]).value - 2.0).abs() < 1e-14);
        let s = Spline::new(&[&[0.0, 1.0, 3.0]], &[0.0, 1.0, 9.0]).unwrap();
        assert!((s.eval(&[2.0]).value - 4.0).abs() < 1e-12);
    }

    #[test]
    fn outside_the_grid_the_table_continues_with_its_edge_slope_and_curvature() {
        let (x, y, v) = table_2d();
        let s = Spline::new(&[&x, &y], &v).unwrap();
        let edge = s.eval(&[0.0, 1.0]);
        assert_eq!(edge.outside, [0.0; 3]);
        // Just beyond the edge: the second-order Taylor expansion of the edge.
        let d = -1e-3;
        let near = s.eval(&[d, 1.0]);
        assert_eq!(near.outside, [d, 0.0, 0.0]);
        let taylor = edge.value + edge.grad[0] * d + 0.5 * edge.hess[0][0] * d * d;
        assert!((near.value - taylor).abs() < 1e-9, "{} vs {taylor}", near.value);
        assert!((near.hess[0][0] - edge.hess[0][0]).abs() < 1e-2 * edge.hess[0][0].abs().max(1.0));
        // Beyond one end interval (0.5 wide here) the continuation is linear.
        let (a, b) = (s.eval(&[-1.0, 1.0]), s.eval(&[-2.0, 1.0]));
        assert_eq!(a.hess[0][0], 0.0);
        assert!((a.grad[0] - b.grad[0]).abs() < 1e-12);
        assert!((a.grad[0] - (edge.grad[0] - 0.5 * 0.5 * edge.hess[0][0])).abs() < 1e-12);
    }

    #[test]
    fn the_extension_is_c2_across_the_edge_and_at_the_end_of_its_margin() {
        // A cubic with curvature at its upper edge: value, slope and
        // curvature continuous at 4.0 (the edge) and at 4.5 (edge + margin).
        let x = [0.0, 1.0, 2.0, 3.5, 4.0];
        let v: Vec<f64> = x.iter().map(|&t: &f64| 0.3 * t.powi(3) - t).collect();
        let s = Spline::new(&[&x], &v).unwrap();
        for b in [4.0, 4.5, 0.0, -1.0] {
            let (l, r) = (s.eval(&[b - 1e-9]), s.eval(&[b + 1e-9]));
            assert!((l.value - r.value).abs() < 1e-7, "value at {b}");
            assert!((l.grad[0] - r.grad[0]).abs() < 1e-7, "slope at {b}");
            assert!((l.hess[0][0] - r.hess[0][0]).abs() < 1e-6, "curvature at {b}");
        }
    }

    #[test]
    fn derivatives_match_central_differences_in_three_dimensions() {
        let x: [f64; 5] = [0.0, 1.0, 2.0, 3.0, 4.5];
        let y: [f64; 4] = [-1.0, 0.0, 1.0, 2.0];
        let z: [f64; 6] = [0.0, 0.5, 1.0, 2.0, 2.5, 3.0];
        let mut v = Vec::new();
        for &a in &x {
            for &b in &y {
                for &c in &z {
                    v.push((a * 0.5 + b).cos() * (c * 0.3).exp() + a * b * c * 0.01);
                }
            }
        }
        let s = Spline::new(&[&x, &y, &z], &v).unwrap();
        let h = 1e-5;
        for p in [[0.3, -0.7, 0.2], [2.2, 0.5, 1.7], [4.1, 1.9, 2.9]] {
            let e = s.eval(&p);
            for i in 0..3 {
                let (mut pp, mut pm) = (p, p);
                pp[i] += h;
                pm[i] -= h;
                let (ep, em) = (s.eval(&pp), s.eval(&pm));
                let fd = (ep.value - em.value) / (2.0 * h);
                assert!((e.grad[i] - fd).abs() < 1e-8, "grad {i} at {p:?}");
                for j in 0..3 {
                    let fd = (ep.grad[j] - em.grad[j]) / (2.0 * h);
                    assert!(
                        (e.hess[i][j] - fd).abs() < 1e-6,
                        "hess {i}{j} at {p:?}: {} vs {fd}",
                        e.hess[i][j]
                    );
                }
            }
        }
    }

    #[test]
    fn a_set_gives_each_member_s_own_values_on_a_shared_grid_and_on_separate_ones() {
        // Three tables on one 3-D grid (one short axis, quadratic), and a
        // set whose last member has a grid of its own; points inside,
        // outside and on the knots, with jets that carry the chain rule.
        let x: [f64; 5] = [0.0, 1.0, 2.0, 3.0, 4.5];
        let y: [f64; 3] = [-1.0, 0.0, 2.0];
        let z: [f64; 6] = [0.0, 0.5, 1.0, 2.0, 2.5, 3.0];
        let table = |w: f64, z: &[f64]| {
            let mut v = Vec::new();
            for &a in &x {
                for &b in &y {
                    for &c in z {
                        v.push((a * 0.5 + w * b).cos() * (c * 0.3).exp() + w * a * b * c);
                    }
                }
            }
            Spline::new(&[&x, &y, z], &v).unwrap()
        };
        let z2 = [0.0, 1.0, 1.5, 3.0];
        let shared = SplineSet::new([table(0.1, &z), table(0.7, &z), table(-0.4, &z)]);
        let separate = SplineSet::new([table(0.1, &z), table(0.7, &z), table(-0.4, &z2)]);
        assert!(shared.shared && !separate.shared);
        for p in [[0.3, -0.7, 0.2], [2.0, 0.0, 1.0], [-0.5, 2.6, 3.4], [4.9, 1.9, -0.2]] {
            let jets: [Jet<2>; 3] = [
                Jet::variable(p[0], 0),
                Jet::variable(p[1], 1),
                Jet::variable(p[2], 0) * Jet::variable(1.5, 1),
            ];
            for set in [&shared, &separate] {
                let got = set.eval_jet(&jets);
                for (i, (jet, outside)) in got.iter().enumerate() {
                    let (want, want_outside) = set[i].eval_jet(&jets);
                    assert_eq!(*outside, want_outside, "member {i} at {p:?}");
                    assert_eq!((jet.v, jet.g, jet.h), (want.v, want.g, want.h), "member {i} at {p:?}");
                }
            }
        }
    }

    #[test]
    fn plain_values_are_the_full_evaluation_s_values_to_the_bit() {
        // The value-only contraction (jets without slots) against the value
        // of the one that also forms the gradient and Hessian, on 1-, 2-
        // and 3-D tables (a short axis among them), inside, outside and on
        // the knots.
        let (x, y, v) = table_2d();
        let two = Spline::new(&[&x, &y], &v).unwrap();
        let one = Spline::new(&[&x], &v[..x.len()]).unwrap();
        let z = [0.0, 1.0, 3.0];
        let v3: Vec<f64> =
            v.iter().flat_map(|&a| z.iter().map(move |&c| a * (1.0 + 0.2 * c) - c * c)).collect();
        let three = Spline::new(&[&x, &y, &z], &v3).unwrap();
        let set = SplineSet::new([three.clone(), three.clone(), three.clone()]);
        let mut differ = 0;
        for p in [[0.3, -0.7, 0.2], [1.5, 2.0, 1.0], [-0.6, 3.4, 3.5], [4.3, -1.2, -0.1], [2.2, 0.4, 2.7]] {
            let plain = |k: usize| Jet::<0>::constant(p[k]);
            let (a, _) = one.eval_jet(&[plain(0)]);
            assert_eq!(a.v.to_bits(), one.eval(&p).value.to_bits(), "1-D at {p:?}");
            let (b, _) = two.eval_jet(&[plain(0), plain(1)]);
            assert_eq!(b.v.to_bits(), two.eval(&p).value.to_bits(), "2-D at {p:?}");
            let (c, out) = three.eval_jet(&[plain(0), plain(1), plain(2)]);
            let full = three.eval(&p);
            assert_eq!((c.v.to_bits(), out), (full.value.to_bits(), full.outside), "3-D at {p:?}");
            for (m, _) in set.eval_jet(&[plain(0), plain(1), plain(2)]) {
                assert_eq!(m.v.to_bits(), full.value.to_bits(), "set at {p:?}");
            }
            // The points are not all where the table is flat.
            differ += usize::from(full.grad[0] != 0.0);
        }
        assert!(differ >= 4);
    }

    #[test]
    fn a_long_axis_is_solved_banded_to_the_dense_answer_and_reproduces_its_table() {
        // A smooth function on an uneven grid, just past the dense limit;
        // the dense inverse of the same axis is the independent route.
        let n = DENSE_AXIS_MAX + 37;
        let x: Vec<f64> = (0..n).map(|i| i as f64 + 0.3 * (i as f64 * 1.7).sin()).collect();
        let y: Vec<f64> = x.iter().map(|v| (0.13 * v).sin() + 0.01 * v * v).collect();
        let s = Spline::new(&[&x], &y).unwrap();
        let axis = Axis::new(0, &x).unwrap();
        let inv = axis.inverse_collocation(0).unwrap();
        for i in 0..n {
            let dense: f64 = (0..n).map(|j| inv[(i, j)] * y[j]).sum();
            assert!((s.coef[i] - dense).abs() <= 1e-9 * dense.abs().max(1.0), "coefficient {i}");
        }
        for (xi, yi) in x.iter().zip(&y) {
            assert!((s.eval(&[*xi]).value - yi).abs() < 1e-10);
        }
        // And a long one is fast: 4000 breakpoints by 400 in well under a
        // second where the dense route took minutes.
        let a: Vec<f64> = (0..400).map(f64::from).collect();
        let b: Vec<f64> = (0..4000).map(|i| f64::from(i) * 0.01).collect();
        let v: Vec<f64> = (0..400 * 4000).map(|k| ((k % 4000) as f64 * 1e-3).cos()).collect();
        let big = Spline::new(&[&a, &b], &v).unwrap();
        assert!((big.eval(&[3.0, 12.34]).value - (1234.0f64 * 1e-3).cos()).abs() < 1e-9);
    }

    #[test]
    fn a_singular_interpolation_matrix_is_an_error() {
        // Two equal breakpoints (which `Axis::new` refuses) make two equal
        // rows of the interpolation matrix.
        let breaks = vec![0.0, 1.0, 1.0, 2.0, 3.0];
        let axis = Axis {
            knots: vec![0.0, 0.0, 0.0, 0.0, 1.0, 3.0, 3.0, 3.0, 3.0],
            breaks,
            degree: 3,
            spans: Vec::new(),
        };
        assert_eq!(axis.inverse_collocation(4), Err(InterpError::Singular { axis: 4 }));
    }

    #[test]
    fn rejects_bad_tables() {
        assert!(matches!(
            Spline::new(&[&[0.0, 1.0, 1.0]], &[0.0; 3]),
            Err(InterpError::NotIncreasing { axis: 0, index: 2 })
        ));
        assert!(matches!(
            Spline::new(&[&[0.0, 1.0]], &[0.0; 3]),
            Err(InterpError::Shape { got: 3, want: 2 })
        ));
        assert!(matches!(
            Spline::new(&[&[0.0, 1.0]], &[0.0, f64::NAN]),
            Err(InterpError::NonFinite { index: 1 })
        ));
        assert!(matches!(Spline::new(&[&[0.0]], &[0.0]), Err(InterpError::TooFewPoints { .. })));
    }
}
