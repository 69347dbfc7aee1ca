//! Riccati equations of the linear-quadratic regulator, over dense
//! matrices: the continuous algebraic equation of a constant system (for
//! tests and for a terminal weight) and the differential equation of a
//! time-varying one, integrated backward from its terminal weight.
//!
//! For `x' = A x + B u` and the cost `∫ xᵀ Q x + uᵀ R u dt + x(T)ᵀ Qf x(T)`
//! the optimal feedback is `u = -K x`, `K = R⁻¹ Bᵀ S`, where `S(t)` solves
//!
//! ```text
//! -S' = Q + S A + Aᵀ S - S B R⁻¹ Bᵀ S,   S(T) = Qf
//! ```
//!
//! and, for a constant system over an infinite horizon, its steady state,
//! the algebraic equation `0 = Q + S A + Aᵀ S - S B R⁻¹ Bᵀ S`.

use nalgebra::DMatrix;

/// Why a Riccati solution could not be found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RiccatiError {
    /// The control weight is not positive definite.
    #[error("the control weight R is not invertible")]
    SingularR,
    /// The matrices' sizes do not fit together.
    #[error("matrix sizes do not fit: {0}")]
    Shape(String),
    /// The solution grew without bound or became non-finite.
    #[error("the Riccati solution diverged at step {0}")]
    Diverged(usize),
    /// The algebraic equation's iteration did not settle.
    #[error("the algebraic Riccati equation did not converge")]
    NoConvergence,
}

/// `S' ` as the backward equation gives it: `Q + S A + Aᵀ S - S B R⁻¹ Bᵀ S`
/// (the derivative of `S` in backward time).
fn backward_rate(
    s: &DMatrix<f64>,
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    r_inv: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> DMatrix<f64> {
    let sb = s * b;
    q + s * a + a.transpose() * s - &sb * r_inv * sb.transpose()
}

fn check(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, RiccatiError> {
    let n = a.nrows();
    if a.ncols() != n || b.nrows() != n || q.shape() != (n, n) || r.shape() != (b.ncols(), b.ncols()) {
        return Err(RiccatiError::Shape(format!(
            "A {:?}, B {:?}, Q {:?}, R {:?}",
            a.shape(),
            b.shape(),
            q.shape(),
            r.shape()
        )));
    }
    r.clone().try_inverse().ok_or(RiccatiError::SingularR)
}

/// The gain `K = R⁻¹ Bᵀ S`.
pub fn gain(s: &DMatrix<f64>, b: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<DMatrix<f64>, RiccatiError> {
    let r_inv = r.clone().try_inverse().ok_or(RiccatiError::SingularR)?;
    Ok(r_inv * b.transpose() * s)
}

/// The relative change of `S` over an interval at which the backward
/// integration halves its steps no further.
pub const STEP_TOLERANCE: f64 = 1e-9;

/// The most steps one interval is split into.
pub const MAX_SUBSTEPS: usize = 1 << 14;

/// A linear-quadratic problem at one time: `A`, `B` and the state weight
/// `Q`.
pub type Lq = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

/// `S` one interval back: from `s` at the interval's later end, RK4 in
/// `m` equal steps of backward time `h`, the system and its weight linear
/// in between (`late` at the later end, `early` at the earlier).
fn across(s: &DMatrix<f64>, late: &Lq, early: &Lq, h: f64, m: usize, r_inv: &DMatrix<f64>) -> DMatrix<f64> {
    let at = |w: f64| {
        (
            &late.0 * (1.0 - w) + &early.0 * w,
            &late.1 * (1.0 - w) + &early.1 * w,
            &late.2 * (1.0 - w) + &early.2 * w,
        )
    };
    let step = h / m as f64;
    let mut s = s.clone();
    for j in 0..m {
        let (w0, w1) = (j as f64 / m as f64, (j + 1) as f64 / m as f64);
        let ((a0, b0, q0), (am, bm, qm), (a1, b1, q1)) = (at(w0), at(0.5 * (w0 + w1)), at(w1));
        let k1 = backward_rate(&s, &a0, &b0, r_inv, &q0);
        let k2 = backward_rate(&(&s + &k1 * (0.5 * step)), &am, &bm, r_inv, &qm);
        let k3 = backward_rate(&(&s + &k2 * (0.5 * step)), &am, &bm, r_inv, &qm);
        let k4 = backward_rate(&(&s + &k3 * step), &a1, &b1, r_inv, &q1);
        s += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (step / 6.0);
        // The solution is symmetric; rounding is kept from breaking it.
        s = (&s + s.transpose()) * 0.5;
        if s.iter().any(|v| !v.is_finite()) {
            break;
        }
    }
    s
}

/// A step's `S` could be the solution: finite, of a size whose norm is
/// finite, and with no negative diagonal (the solution is positive
/// semidefinite). An explicit step too long for the equation's stiffness
/// breaks one of these before the step-halving test can tell.
fn plausible(s: &DMatrix<f64>) -> bool {
    s.iter().all(|v| v.is_finite() && v.abs() <= 1e100) && s.diagonal().iter().all(|&v| v >= 0.0)
}

/// Integrates the differential Riccati equation backward over the times
/// `t` (increasing), from `S(t_last) = qf`, with the system and state
/// weight `(A, B, Q)` of each time given by `system` and the constant
/// control weight `r`: classical
/// RK4 on every interval, the system linear between its ends, the
/// interval's steps halved (from `substeps`) until halving them once more
/// changes `S` by at most [`STEP_TOLERANCE`] of its size. The equation is
/// stiff where the closed loop is fast (a large terminal weight, a fast
/// surface): an explicit step must resolve it, and the halving finds the
/// step that does. Returns `S` at every time of `t`, in order.
pub fn backward(
    t: &[f64],
    system: &dyn Fn(usize) -> Lq,
    r: &DMatrix<f64>,
    qf: &DMatrix<f64>,
    substeps: usize,
) -> Result<Vec<DMatrix<f64>>, RiccatiError> {
    let n = t.len();
    let mut out = vec![qf.clone(); n];
    if n == 0 {
        return Ok(out);
    }
    let late_end = system(n - 1);
    let r_inv = check(&late_end.0, &late_end.1, &late_end.2, r)?;
    let mut s = qf.clone();
    let mut late = late_end;
    let mut m = substeps.max(1);
    for k in (0..n - 1).rev() {
        let early = system(k);
        let h = t[k + 1] - t[k];
        // Start each interval from the step the last one needed, halved
        // once more for a check; never below the caller's.
        m = (m / 2).max(substeps.max(1));
        let mut coarse = across(&s, &late, &early, h, m, &r_inv);
        loop {
            let fine = across(&s, &late, &early, h, 2 * m, &r_inv);
            if plausible(&fine)
                && plausible(&coarse)
                && (&fine - &coarse).norm() <= STEP_TOLERANCE * fine.norm().max(f64::MIN_POSITIVE)
            {
                s = fine;
                break;
            }
            m *= 2;
            if m > MAX_SUBSTEPS {
                return Err(RiccatiError::Diverged(k));
            }
            coarse = fine;
        }
        out[k] = s.clone();
        late = early;
    }
    Ok(out)
}

/// The stabilising solution of the continuous algebraic Riccati equation
/// of a constant system, as the steady state of the differential one
/// integrated backward over a long horizon (step `h`, until `S` changes by
/// less than `tol` relative in a step, at most `max_steps` steps).
pub fn algebraic(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    h: f64,
    tol: f64,
    max_steps: usize,
) -> Result<DMatrix<f64>, RiccatiError> {
    let r_inv = check(a, b, q, r)?;
    let mut s = q.clone();
    for k in 0..max_steps {
        let k1 = backward_rate(&s, a, b, &r_inv, q);
        let k2 = backward_rate(&(&s + &k1 * (0.5 * h)), a, b, &r_inv, q);
        let k3 = backward_rate(&(&s + &k2 * (0.5 * h)), a, b, &r_inv, q);
        let k4 = backward_rate(&(&s + &k3 * h), a, b, &r_inv, q);
        let step = (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        s += &step;
        s = (&s + s.transpose()) * 0.5;
        if s.iter().any(|v| !v.is_finite()) {
            return Err(RiccatiError::Diverged(k));
        }
        if step.norm() <= tol * s.norm().max(1e-300) {
            return Ok(s);
        }
    }
    Err(RiccatiError::NoConvergence)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The double integrator `x'' = u` with `Q = diag(q1, q2)`, `R = r`:
    /// its algebraic Riccati solution by hand (the (1,1), (1,2) and (2,2)
    /// entries of the equation give, in turn, `S12 = sqrt(q1 r)`,
    /// `S22 = sqrt(r (q2 + 2 S12))` and `S11 = S12 S22 / r`).
    /// A, B, Q, R and the hand solution S.
    type Case = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

    fn double_integrator(q1: f64, q2: f64, r: f64) -> Case {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let q = DMatrix::from_row_slice(2, 2, &[q1, 0.0, 0.0, q2]);
        let rr = DMatrix::from_row_slice(1, 1, &[r]);
        let s12 = (q1 * r).sqrt();
        let s22 = (r * (q2 + 2.0 * s12)).sqrt();
        let s11 = s12 * s22 / r;
        let s = DMatrix::from_row_slice(2, 2, &[s11, s12, s12, s22]);
        (a, b, q, rr, s)
    }

    #[test]
    fn the_algebraic_solution_of_the_double_integrator_is_the_hand_one() {
        for (q1, q2, r) in [(1.0, 1.0, 1.0), (4.0, 0.5, 0.1), (100.0, 0.0, 2.0)] {
            let (a, b, q, rr, want) = double_integrator(q1, q2, r);
            let s = algebraic(&a, &b, &q, &rr, 1e-3, 1e-14, 10_000_000).unwrap();
            assert!((&s - &want).norm() <= 1e-8 * want.norm(), "{q1} {q2} {r}: {s} vs {want}");
            // The gain K = R⁻¹ Bᵀ S = [S12, S22] / r.
            let k = gain(&s, &b, &rr).unwrap();
            assert!((k[(0, 0)] - want[(0, 1)] / r).abs() < 1e-8 * (1.0 + k[(0, 0)].abs()));
            assert!((k[(0, 1)] - want[(1, 1)] / r).abs() < 1e-8 * (1.0 + k[(0, 1)].abs()));
        }
    }

    #[test]
    fn the_time_varying_integration_of_a_constant_system_reaches_the_algebraic_solution() {
        // Backward from a zero terminal weight over a horizon of many time
        // constants, on an uneven grid: at the start S is the steady one,
        // and at the end it is the terminal weight.
        let (a, b, q, rr, want) = double_integrator(4.0, 0.5, 0.1);
        let t: Vec<f64> = (0..400).map(|i| 0.05 * f64::from(i) + 0.01 * (f64::from(i) * 0.7).sin()).collect();
        let qf = DMatrix::zeros(2, 2);
        let s = backward(&t, &|_| (a.clone(), b.clone(), q.clone()), &rr, &qf, 4).unwrap();
        assert!((&s[0] - &want).norm() <= 1e-6 * want.norm(), "{} vs {want}", s[0]);
        assert_eq!(s[t.len() - 1], qf);
        // Halfway through the horizon it is already settled; near the end
        // it is not.
        assert!((&s[200] - &want).norm() <= 1e-6 * want.norm());
        assert!((&s[t.len() - 5] - &want).norm() > 1e-2 * want.norm());
    }
}
