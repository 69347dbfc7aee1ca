//! The statistics of an assessment: the probability of landing with its
//! confidence interval (Clopper–Pearson, exact and conservative, and
//! Wilson's score interval beside it), quantiles, and the covariance
//! ellipse of two quantities.

use serde::{Deserialize, Serialize};

/// A confidence interval of a proportion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// Lower bound.
    pub low: f64,
    /// Upper bound.
    pub high: f64,
}

/// `ln n!` for every n up to `n`.
fn ln_factorials(n: u64) -> Vec<f64> {
    let mut v = Vec::with_capacity(n as usize + 1);
    let mut acc = 0.0;
    v.push(0.0);
    for k in 1..=n {
        acc += (k as f64).ln();
        v.push(acc);
    }
    v
}

/// `P(X >= k)` for `X ~ Binomial(n, p)`.
fn upper_tail(lf: &[f64], n: u64, k: u64, p: f64) -> f64 {
    if k == 0 {
        return 1.0;
    }
    if p <= 0.0 {
        return 0.0;
    }
    if p >= 1.0 {
        return 1.0;
    }
    let (lp, lq) = (p.ln(), (1.0 - p).ln());
    let nn = n as usize;
    (k as usize..=nn)
        .map(|j| (lf[nn] - lf[j] - lf[nn - j] + j as f64 * lp + (nn - j) as f64 * lq).exp())
        .sum::<f64>()
        .min(1.0)
}

/// The `p` where a monotone increasing `f` crosses `target`, by bisection.
fn solve(f: &dyn Fn(f64) -> f64, target: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo < 1e-15 {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// Clopper and Pearson's two-sided interval at `level` (0.95) for `k`
/// successes in `n` trials: the `p` where `P(X >= k) = α/2` and where
/// `P(X <= k) = α/2`.
pub fn clopper_pearson(k: u64, n: u64, level: f64) -> Interval {
    if n == 0 {
        return Interval { low: 0.0, high: 1.0 };
    }
    let alpha = 1.0 - level;
    let lf = ln_factorials(n);
    let low = if k == 0 { 0.0 } else { solve(&|p| upper_tail(&lf, n, k, p), alpha / 2.0) };
    // P(X <= k) = 1 - P(X >= k+1) falls with p.
    let high = if k == n { 1.0 } else { solve(&|p| upper_tail(&lf, n, k + 1, p), 1.0 - alpha / 2.0) };
    Interval { low, high }
}

/// The one-sided Clopper–Pearson lower bound at `level`: the `p` where
/// `P(X >= k) = 1 - level`.
pub fn clopper_pearson_lower(k: u64, n: u64, level: f64) -> f64 {
    if n == 0 || k == 0 {
        return 0.0;
    }
    let lf = ln_factorials(n);
    solve(&|p| upper_tail(&lf, n, k, p), 1.0 - level)
}

/// Wilson's score interval at the normal quantile `z` (1.959964 for 95 %).
pub fn wilson(k: u64, n: u64, z: f64) -> Interval {
    if n == 0 {
        return Interval { low: 0.0, high: 1.0 };
    }
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    Interval { low: (c - h).max(0.0), high: (c + h).min(1.0) }
}

/// The standard normal's 97.5 % quantile.
pub const Z_95: f64 = 1.959_963_984_540_054;

/// A quantity's distribution over the samples.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Summary {
    /// How many values.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Standard deviation (n - 1).
    pub sigma: f64,
    /// Smallest.
    pub min: f64,
    /// 1st percentile.
    pub p1: f64,
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Largest.
    pub max: f64,
}

/// The `q` quantile of sorted values, linear between order statistics
/// (Hyndman and Fan's type 7).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let h = (sorted.len() - 1) as f64 * q;
    let (i, s) = (h.floor() as usize, h - h.floor());
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + s * (sorted[j] - sorted[i])
}

impl Summary {
    /// The summary of `values` (`None` when there are none).
    pub fn of(values: &[f64]) -> Option<Summary> {
        if values.is_empty() {
            return None;
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n as f64;
        let var =
            if n > 1 { v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64 } else { 0.0 };
        Some(Summary {
            n,
            mean,
            sigma: var.sqrt(),
            min: v[0],
            p1: quantile(&v, 0.01),
            p50: quantile(&v, 0.5),
            p99: quantile(&v, 0.99),
            max: v[n - 1],
        })
    }
}

/// The k-σ ellipse of two quantities: their means, covariance, and the
/// ellipse's semi-axes and the angle of its first axis from the first
/// quantity's axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ellipse {
    /// Means of the two quantities.
    pub center: [f64; 2],
    /// Their covariance.
    pub covariance: [[f64; 2]; 2],
    /// How many standard deviations the ellipse is drawn at.
    pub sigmas: f64,
    /// The semi-axes, largest first, in the quantities' units.
    pub semi_axes: [f64; 2],
    /// The first semi-axis's angle from the first quantity's axis, rad
    /// (in the quantities' units, not scaled).
    pub angle_rad: f64,
}

impl Ellipse {
    /// The `sigmas`-σ ellipse of the pairs (`None` below two pairs).
    pub fn of(pairs: &[[f64; 2]], sigmas: f64) -> Option<Ellipse> {
        if pairs.len() < 2 {
            return None;
        }
        let n = pairs.len() as f64;
        let m = [pairs.iter().map(|p| p[0]).sum::<f64>() / n, pairs.iter().map(|p| p[1]).sum::<f64>() / n];
        let mut c = [[0.0; 2]; 2];
        for p in pairs {
            let d = [p[0] - m[0], p[1] - m[1]];
            for i in 0..2 {
                for j in 0..2 {
                    c[i][j] += d[i] * d[j] / (n - 1.0);
                }
            }
        }
        // The symmetric 2×2 eigenproblem in closed form.
        let (a, b, d) = (c[0][0], c[0][1], c[1][1]);
        let tr = 0.5 * (a + d);
        let r = (0.25 * (a - d).powi(2) + b * b).sqrt();
        let (l1, l2) = (tr + r, (tr - r).max(0.0));
        let angle = 0.5 * (2.0 * b).atan2(a - d);
        Some(Ellipse {
            center: m,
            covariance: c,
            sigmas,
            semi_axes: [sigmas * l1.sqrt(), sigmas * l2.sqrt()],
            angle_rad: angle,
        })
    }

    /// Points on the ellipse, for a figure.
    pub fn outline(&self, n: usize) -> Vec<[f64; 2]> {
        let (c, s) = (self.angle_rad.cos(), self.angle_rad.sin());
        (0..=n)
            .map(|k| {
                let t = std::f64::consts::TAU * k as f64 / n as f64;
                let (x, y) = (self.semi_axes[0] * t.cos(), self.semi_axes[1] * t.sin());
                [self.center[0] + c * x - s * y, self.center[1] + s * x + c * y]
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_intervals_match_published_values() {
        // Brown, Cai and DasGupta (2001) and standard tables: 95 %
        // Clopper–Pearson for 0 of 10 is [0, 0.3085]; for 10 of 10
        // [0.6915, 1]; for 5 of 10 [0.1871, 0.8129].
        let i = clopper_pearson(0, 10, 0.95);
        assert!(i.low == 0.0 && (i.high - 0.308_5).abs() < 1e-4, "{i:?}");
        let i = clopper_pearson(10, 10, 0.95);
        assert!((i.low - 0.691_5).abs() < 1e-4 && i.high == 1.0, "{i:?}");
        let i = clopper_pearson(5, 10, 0.95);
        assert!((i.low - 0.187_1).abs() < 1e-4 && (i.high - 0.812_9).abs() < 1e-4, "{i:?}");
        // All n successes: the one-sided lower bound is (1 - level)^(1/n);
        // 0 failures in 2000 runs demonstrate 0.99865 at 90 % (Hanson and
        // Beard's table, NASA/TP-2010-216447).
        let l = clopper_pearson_lower(2000, 2000, 0.90);
        assert!((l - 0.1f64.powf(1.0 / 2000.0)).abs() < 1e-9 && l > 0.99865, "{l}");
        // Wilson, 5 of 10 at 95 %: 0.5 ± 0.2634 → [0.2366, 0.7634].
        let w = wilson(5, 10, Z_95);
        assert!((w.low - 0.236_6).abs() < 1e-4 && (w.high - 0.763_4).abs() < 1e-4, "{w:?}");
    }

    #[test]
    fn quantiles_and_the_ellipse_of_known_data() {
        let v: Vec<f64> = (0..101).map(f64::from).collect();
        let s = Summary::of(&v).unwrap();
        assert_eq!((s.p1, s.p50, s.p99, s.min, s.max), (1.0, 50.0, 99.0, 0.0, 100.0));
        // Points on a rotated ellipse: x = 2 cos t, y = sin t turned 30°.
        let a = 30f64.to_radians();
        let pts: Vec<[f64; 2]> = (0..3600)
            .map(|k| {
                let t = std::f64::consts::TAU * k as f64 / 3600.0;
                let (x, y) = (2.0 * t.cos(), t.sin());
                [x * a.cos() - y * a.sin() + 5.0, x * a.sin() + y * a.cos() - 1.0]
            })
            .collect();
        let e = Ellipse::of(&pts, 1.0).unwrap();
        // A uniform angle on an ellipse of semi-axes (2, 1) has standard
        // deviations 2/√2 and 1/√2 along its axes.
        assert!(
            (e.semi_axes[0] - 2f64.sqrt()).abs() < 1e-3 && (e.semi_axes[1] - 0.5f64.sqrt()).abs() < 1e-3,
            "{e:?}"
        );
        assert!((e.angle_rad - a).abs() < 1e-6 && (e.center[0] - 5.0).abs() < 1e-9, "{e:?}");
    }
}
