//! Second-order forward-mode automatic differentiation: a [`Jet`] carries a
//! value, its gradient and its Hessian with respect to `N` seeded inputs.
//!
//! The whole physics model is written once over `Jet<N>`. `Jet<0>` is a
//! plain number (the simulator's case), `Jet<N>` seeded on a collocation
//! point's states and controls gives the exact Jacobian rows and the exact
//! Hessians of every output that the NLP needs. Table interpolation enters
//! through [`Jet::compose`], which applies a function whose own local
//! gradient and Hessian are known (the spline's) by the chain rule.
//!
//! For `c = a * b` the rule is
//! `grad c = a grad b + b grad a`,
//! `Hess c = a Hess b + b Hess a + grad a grad b^T + grad b grad a^T`;
//! for a scalar function `c = f(a)`:
//! `grad c = f' grad a`, `Hess c = f' Hess a + f'' grad a grad a^T`.

use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub};

/// A value with its gradient and Hessian with respect to `N` inputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet<const N: usize> {
    /// Value.
    pub v: f64,
    /// Gradient.
    pub g: [f64; N],
    /// Hessian (symmetric, stored in full).
    pub h: [[f64; N]; N],
}

/// A plain number in the model's arithmetic.
pub type Real = Jet<0>;

impl<const N: usize> Default for Jet<N> {
    fn default() -> Self {
        Self::constant(0.0)
    }
}

impl<const N: usize> From<f64> for Jet<N> {
    fn from(v: f64) -> Self {
        Self::constant(v)
    }
}

impl<const N: usize> Jet<N> {
    /// A constant (zero derivatives).
    #[inline]
    pub fn constant(v: f64) -> Self {
        Jet { v, g: [0.0; N], h: [[0.0; N]; N] }
    }

    /// The `i`-th seeded input with value `v`.
    #[inline]
    pub fn variable(v: f64, i: usize) -> Self {
        let mut j = Self::constant(v);
        j.g[i] = 1.0;
        j
    }

    /// Seeds every entry of `values` as an input, in order.
    pub fn seed(values: &[f64; N]) -> [Self; N] {
        std::array::from_fn(|i| Self::variable(values[i], i))
    }

    /// `f(self)` given `f`, `f'`, `f''` at `self.v`.
    #[inline]
    pub fn chain(&self, f: f64, d1: f64, d2: f64) -> Self {
        let mut out = Jet { v: f, g: [0.0; N], h: [[0.0; N]; N] };
        for i in 0..N {
            out.g[i] = d1 * self.g[i];
        }
        for i in 0..N {
            let gi = d2 * self.g[i];
            for j in 0..N {
                out.h[i][j] = d1 * self.h[i][j] + gi * self.g[j];
            }
        }
        out
    }

    /// `f(inputs)` for a function of `K` arguments whose value, gradient
    /// and Hessian at the inputs' values are given.
    pub fn compose<const K: usize>(
        inputs: &[Jet<N>; K],
        f: f64,
        grad: &[f64; K],
        hess: &[[f64; K]; K],
    ) -> Self {
        let mut out = Jet::constant(f);
        for (k, a) in inputs.iter().enumerate() {
            for i in 0..N {
                out.g[i] += grad[k] * a.g[i];
            }
            for i in 0..N {
                for j in 0..N {
                    out.h[i][j] += grad[k] * a.h[i][j];
                }
            }
        }
        for k in 0..K {
            for l in 0..K {
                let c = hess[k][l];
                if c == 0.0 {
                    continue;
                }
                let (ak, al) = (&inputs[k], &inputs[l]);
                for i in 0..N {
                    let gi = c * ak.g[i];
                    for j in 0..N {
                        out.h[i][j] += gi * al.g[j];
                    }
                }
            }
        }
        out
    }

    /// Sine.
    #[inline]
    pub fn sin(&self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(s, c, -s)
    }

    /// Cosine.
    #[inline]
    pub fn cos(&self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(c, -s, -c)
    }

    /// Square root.
    #[inline]
    pub fn sqrt(&self) -> Self {
        let r = self.v.sqrt();
        self.chain(r, 0.5 / r, -0.25 / (r * self.v))
    }

    /// Exponential.
    #[inline]
    pub fn exp(&self) -> Self {
        let e = self.v.exp();
        self.chain(e, e, e)
    }

    /// Natural logarithm.
    #[inline]
    pub fn ln(&self) -> Self {
        self.chain(self.v.ln(), 1.0 / self.v, -1.0 / (self.v * self.v))
    }

    /// Real power `self^p`.
    #[inline]
    pub fn powf(&self, p: f64) -> Self {
        let f = self.v.powf(p);
        self.chain(f, p * self.v.powf(p - 1.0), p * (p - 1.0) * self.v.powf(p - 2.0))
    }

    /// Square.
    #[inline]
    pub fn sq(&self) -> Self {
        *self * *self
    }

    /// Reciprocal.
    #[inline]
    pub fn recip(&self) -> Self {
        let r = 1.0 / self.v;
        self.chain(r, -r * r, 2.0 * r * r * r)
    }

    /// `atan2(self, x)`: the angle of the vector (x, self).
    pub fn atan2(&self, x: &Self) -> Self {
        let (y0, x0) = (self.v, x.v);
        let r2 = x0 * x0 + y0 * y0;
        let grad = [x0 / r2, -y0 / r2];
        let r4 = r2 * r2;
        let hyy = -2.0 * x0 * y0 / r4;
        let hxy = (y0 * y0 - x0 * x0) / r4;
        Jet::compose(&[*self, *x], y0.atan2(x0), &grad, &[[hyy, hxy], [hxy, -hyy]])
    }

    /// Scales value and derivatives by `k`.
    #[inline]
    pub fn scale(&self, k: f64) -> Self {
        let mut out = *self;
        out.v *= k;
        for i in 0..N {
            out.g[i] *= k;
            for j in 0..N {
                out.h[i][j] *= k;
            }
        }
        out
    }

    /// True when value, gradient and Hessian are all finite.
    pub fn is_finite(&self) -> bool {
        self.v.is_finite()
            && self.g.iter().all(|v| v.is_finite())
            && self.h.iter().flatten().all(|v| v.is_finite())
    }
}

impl<const N: usize> Add for Jet<N> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: Self) -> Self {
        self += o;
        self
    }
}

impl<const N: usize> AddAssign for Jet<N> {
    #[inline]
    fn add_assign(&mut self, o: Self) {
        self.v += o.v;
        for i in 0..N {
            self.g[i] += o.g[i];
            for j in 0..N {
                self.h[i][j] += o.h[i][j];
            }
        }
    }
}

impl<const N: usize> Sub for Jet<N> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        self + (-o)
    }
}

impl<const N: usize> Neg for Jet<N> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        self.scale(-1.0)
    }
}

impl<const N: usize> Mul for Jet<N> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        let mut out = Jet { v: self.v * o.v, g: [0.0; N], h: [[0.0; N]; N] };
        for i in 0..N {
            out.g[i] = self.v * o.g[i] + o.v * self.g[i];
        }
        for i in 0..N {
            for j in 0..N {
                out.h[i][j] =
                    self.v * o.h[i][j] + o.v * self.h[i][j] + self.g[i] * o.g[j] + o.g[i] * self.g[j];
            }
        }
        out
    }
}

impl<const N: usize> Div for Jet<N> {
    type Output = Self;
    #[inline]
    #[allow(clippy::suspicious_arithmetic_impl)]
    fn div(self, o: Self) -> Self {
        self * o.recip()
    }
}

impl<const N: usize> Add<f64> for Jet<N> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: f64) -> Self {
        self.v += o;
        self
    }
}

impl<const N: usize> Sub<f64> for Jet<N> {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: f64) -> Self {
        self.v -= o;
        self
    }
}

impl<const N: usize> Mul<f64> for Jet<N> {
    type Output = Self;
    #[inline]
    fn mul(self, o: f64) -> Self {
        self.scale(o)
    }
}

impl<const N: usize> Div<f64> for Jet<N> {
    type Output = Self;
    #[inline]
    fn div(self, o: f64) -> Self {
        self.scale(1.0 / o)
    }
}

impl<const N: usize> Add<Jet<N>> for f64 {
    type Output = Jet<N>;
    #[inline]
    fn add(self, o: Jet<N>) -> Jet<N> {
        o + self
    }
}

impl<const N: usize> Sub<Jet<N>> for f64 {
    type Output = Jet<N>;
    #[inline]
    fn sub(self, o: Jet<N>) -> Jet<N> {
        (-o) + self
    }
}

impl<const N: usize> Mul<Jet<N>> for f64 {
    type Output = Jet<N>;
    #[inline]
    fn mul(self, o: Jet<N>) -> Jet<N> {
        o.scale(self)
    }
}

impl<const N: usize> Div<Jet<N>> for f64 {
    type Output = Jet<N>;
    #[inline]
    fn div(self, o: Jet<N>) -> Jet<N> {
        o.recip().scale(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A test function touching every operation.
    fn f(x: [Jet<3>; 3]) -> Jet<3> {
        let [a, b, c] = x;
        (a * b).sin() + (b / c).sqrt() * a.cos() + c.atan2(&a) - (a.sq() + 1.0).ln() * c.exp() / 3.0
            + (2.0 - b).powf(1.5)
            + 1.0 / (c + 2.0)
    }

    fn value(x: [f64; 3]) -> f64 {
        f(Jet::seed(&x)).v
    }

    #[test]
    fn gradient_and_hessian_match_central_differences() {
        let x0 = [0.7, 0.4, 1.3];
        let jet = f(Jet::seed(&x0));
        let h = 1e-5;
        for i in 0..3 {
            let (mut xp, mut xm) = (x0, x0);
            xp[i] += h;
            xm[i] -= h;
            let fd = (value(xp) - value(xm)) / (2.0 * h);
            assert!((jet.g[i] - fd).abs() < 1e-8, "grad {i}: {} vs {fd}", jet.g[i]);
            let (gp, gm) = (f(Jet::seed(&xp)).g, f(Jet::seed(&xm)).g);
            for j in 0..3 {
                let fd = (gp[j] - gm[j]) / (2.0 * h);
                assert!((jet.h[i][j] - fd).abs() < 1e-7, "hess {i}{j}: {} vs {fd}", jet.h[i][j]);
                assert!((jet.h[i][j] - jet.h[j][i]).abs() < 1e-12);
            }
        }
    }
}
