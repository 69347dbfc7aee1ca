//! Continuous turbulence: the Dryden model of MIL-F-8785C, longitudinal
//! (`u`) and vertical (`w`) gusts, by shaping filters driven by white
//! noise (`docs/model.md`, "Turbulence").
//!
//! The spectra in spatial frequency Ω (rad/m), one-sided, each integrating
//! to its variance:
//! `Φu(Ω) = σu² (2 Lu/π) / (1 + (Lu Ω)²)`,
//! `Φw(Ω) = σw² (Lw/π) (1 + 3 (Lw Ω)²) / (1 + (Lw Ω)²)²`.
//! Flown at airspeed V, the time constants are `τ = L/V`. Each filter is
//! advanced by its exact discretisation over the step (the transition of
//! its linear system and the covariance of the noise it integrates), so
//! the sampled process has the Dryden statistics at any step; the filters
//! run at unit variance and their output is scaled by the intensity at the
//! current height, so that a changing height changes the intensity
//! without a jump in the state.
//!
//! Scale lengths and intensities against height above the runway h:
//! below 1000 ft, `Lw = h`, `Lu = h / (0.177 + 0.000823 h)^1.2` (ft),
//! `σw = 0.1 W20`, `σu = σw / (0.177 + 0.000823 h)^0.4`, h floored at
//! 10 ft, W20 = 15, 30, 45 kt for light, moderate, severe; above 2000 ft,
//! `L = 1750 ft` and `σu = σw` from the exceedance table (probabilities
//! 1e-2, 1e-3, 1e-5); between, both linear in h.

use crate::dispersion::sample::standard_normal;
use crate::fly::GustSource;
use crate::io::dispersions::{Turbulence, KT};
use crate::model::dynamics::Gust;
use rand::rngs::StdRng;

/// One foot, m.
const FT: f64 = 0.3048;

/// MIL-F-8785C's high-altitude intensities, ft/s, at the heights of
/// [`HIGH_H_FT`]: light, moderate, severe.
const HIGH_SIGMA_FTPS: [[f64; 7]; 3] = [
    [6.9, 7.4, 6.7, 4.6, 2.7, 0.4, 0.0],
    [9.6, 10.6, 10.1, 8.0, 6.6, 5.0, 4.2],
    [17.6, 23.0, 23.6, 22.1, 20.0, 16.0, 15.1],
];
/// The heights of [`HIGH_SIGMA_FTPS`], ft.
const HIGH_H_FT: [f64; 7] = [1750.0, 3750.0, 7500.0, 15000.0, 25000.0, 35000.0, 45000.0];

/// The turbulence's statistics at one height: scale lengths (m) and
/// intensities (m/s) of `u` and `w`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intensity {
    /// Longitudinal scale length, m.
    pub l_u: f64,
    /// Vertical scale length, m.
    pub l_w: f64,
    /// Longitudinal intensity, m/s.
    pub sigma_u: f64,
    /// Vertical intensity, m/s.
    pub sigma_w: f64,
}

fn level_index(level: Turbulence) -> Option<usize> {
    match level {
        Turbulence::None => None,
        Turbulence::Light => Some(0),
        Turbulence::Moderate => Some(1),
        Turbulence::Severe => Some(2),
    }
}

/// Linear interpolation in a table, held at its ends.
fn table(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    if x <= xs[0] {
        return ys[0];
    }
    for i in 1..xs.len() {
        if x <= xs[i] {
            let s = (x - xs[i - 1]) / (xs[i] - xs[i - 1]);
            return ys[i - 1] + s * (ys[i] - ys[i - 1]);
        }
    }
    ys[ys.len() - 1]
}

/// The low-altitude model at `h_ft` (ft): (L_u, L_w, σu, σw) in ft, ft/s.
fn low(h_ft: f64, w20_ftps: f64) -> [f64; 4] {
    let h = h_ft.max(10.0);
    let k = 0.177 + 0.000823 * h;
    let sigma_w = 0.1 * w20_ftps;
    [h / k.powf(1.2), h, sigma_w / k.powf(0.4), sigma_w]
}

/// The high-altitude model at `h_ft` (ft).
fn high(h_ft: f64, level: usize) -> [f64; 4] {
    let s = table(&HIGH_H_FT, &HIGH_SIGMA_FTPS[level], h_ft);
    [1750.0, 1750.0, s, s]
}

/// The turbulence's statistics at height `h` m above the runway; `None`
/// without turbulence.
pub fn intensity(level: Turbulence, h: f64) -> Option<Intensity> {
    let i = level_index(level)?;
    let w20 = [15.0, 30.0, 45.0][i] * KT / FT;
    let h_ft = h / FT;
    let v = if h_ft <= 1000.0 {
        low(h_ft, w20)
    } else if h_ft >= 2000.0 {
        high(h_ft, i)
    } else {
        let (a, b) = (low(1000.0, w20), high(2000.0, i));
        let s = (h_ft - 1000.0) / 1000.0;
        std::array::from_fn(|k| a[k] + s * (b[k] - a[k]))
    };
    Some(Intensity { l_u: v[0] * FT, l_w: v[1] * FT, sigma_u: v[2] * FT, sigma_w: v[3] * FT })
}

/// The slowest airspeed the filters' time constants are formed with, m/s:
/// on the ground at the roll's end the vehicle still moves through the
/// turbulence at the stop speed.
const V_FLOOR: f64 = 1.0;

/// A Dryden gust generator: two unit-variance shaping filters and their
/// noise.
pub struct Dryden {
    level: Turbulence,
    rng: StdRng,
    /// The `u` filter's state.
    u: f64,
    /// The `w` filter's two states.
    w: [f64; 2],
}

/// The stationary covariance of the `w` filter's states at unit variance
/// of their first: `x1' = (n - x1)/τ`, `x2' = (x1 - x2)/τ` has
/// `P = [[1, 1/2], [1/2, 1/2]]` (the Lyapunov equation solved by hand).
const P_W: [[f64; 2]; 2] = [[1.0, 0.5], [0.5, 0.5]];

/// The output map of the `w` filter, `w = C x`: the transfer function
/// `(1 + √3 τ s)/(1 + τ s)² = √3/(1 + τ s) + (1 - √3)/(1 + τ s)²`, scaled to
/// unit variance (`C P Cᵀ = 2` unscaled).
fn c_w() -> [f64; 2] {
    let r3 = 3f64.sqrt();
    let s = std::f64::consts::FRAC_1_SQRT_2;
    [r3 * s, (1.0 - r3) * s]
}

impl Dryden {
    /// A generator at `level` drawing from `rng`, its filters started in
    /// their stationary distribution.
    pub fn new(level: Turbulence, mut rng: StdRng) -> Dryden {
        let u = standard_normal(&mut rng);
        let (n1, n2) = (standard_normal(&mut rng), standard_normal(&mut rng));
        let l = chol(P_W);
        let w = [l[0][0] * n1, l[1][0] * n1 + l[1][1] * n2];
        Dryden { level, rng, u, w }
    }

    /// The unit-variance filter outputs, advanced by `dt` at time
    /// constants `tau_u`, `tau_w` (s).
    fn advance(&mut self, dt: f64, tau_u: f64, tau_w: f64) -> (f64, f64) {
        let a = (-dt / tau_u).exp();
        self.u = a * self.u + (1.0 - a * a).max(0.0).sqrt() * standard_normal(&mut self.rng);
        // Φ = e^{-dt/τ} [[1, 0], [dt/τ, 1]]; the noise covariance
        // Qd = P - Φ P Φᵀ, exact for the step.
        let e = (-dt / tau_w).exp();
        let r = dt / tau_w;
        let phi = [[e, 0.0], [e * r, e]];
        let mut q = [[0.0; 2]; 2];
        for (i, row) in q.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                let mut fpf = 0.0;
                for k in 0..2 {
                    for l in 0..2 {
                        fpf += phi[i][k] * P_W[k][l] * phi[j][l];
                    }
                }
                *v = P_W[i][j] - fpf;
            }
        }
        let l = chol(q);
        let (n1, n2) = (standard_normal(&mut self.rng), standard_normal(&mut self.rng));
        let x = self.w;
        self.w = [
            phi[0][0] * x[0] + l[0][0] * n1,
            phi[1][0] * x[0] + phi[1][1] * x[1] + l[1][0] * n1 + l[1][1] * n2,
        ];
        let c = c_w();
        (self.u, c[0] * self.w[0] + c[1] * self.w[1])
    }
}

/// The lower Cholesky factor of a 2×2 covariance, its negative roundoff
/// taken as zero.
fn chol(p: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let l00 = p[0][0].max(0.0).sqrt();
    let l10 = if l00 > 0.0 { p[1][0] / l00 } else { 0.0 };
    let l11 = (p[1][1] - l10 * l10).max(0.0).sqrt();
    [[l00, 0.0], [l10, l11]]
}

impl GustSource for Dryden {
    fn gust(&mut self, _t: f64, h: f64, v: f64, dt: f64, _on_ground: bool) -> Gust {
        let Some(i) = intensity(self.level, h) else {
            return Gust::CALM;
        };
        let v = v.max(V_FLOOR);
        let (u, w) = self.advance(dt, i.l_u / v, i.l_w / v);
        // The filters' `u` is along the flight; the model's gust `u` is a
        // headwind gust, the same direction of air velocity relative to
        // the vehicle.
        Gust { u: i.sigma_u * u, w: i.sigma_w * w }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dispersion::sample::turbulence_stream;

    /// One-sided temporal spectrum, (m/s)²/Hz, of the Dryden spatial
    /// spectra flown at `v`: `S(f) = Φ(2πf/V) 2π/V`.
    fn dryden_psd(i: &Intensity, v: f64, f: f64) -> (f64, f64) {
        let om = std::f64::consts::TAU * f / v;
        let pi = std::f64::consts::PI;
        let (lu, lw) = (i.l_u * om, i.l_w * om);
        let phi_u = i.sigma_u.powi(2) * 2.0 * i.l_u / pi / (1.0 + lu * lu);
        let phi_w = i.sigma_w.powi(2) * i.l_w / pi * (1.0 + 3.0 * lw * lw) / (1.0 + lw * lw).powi(2);
        let j = std::f64::consts::TAU / v;
        (phi_u * j, phi_w * j)
    }

    #[test]
    fn the_intensities_are_the_standards_at_its_example_heights() {
        // MIL-F-8785C at 100 ft, moderate: L_u = 100/(0.177+0.0823)^1.2
        // = 505 ft, σw = 0.1 × 30 kt = 5.06 ft/s, σu = 1.72 σw.
        let i = intensity(Turbulence::Moderate, 100.0 * FT).unwrap();
        assert!((i.l_u / FT - 505.0).abs() < 1.0, "{}", i.l_u / FT);
        assert!((i.l_w / FT - 100.0).abs() < 1e-9);
        assert!((i.sigma_w / FT - 5.06).abs() < 0.01, "{}", i.sigma_w / FT);
        assert!((i.sigma_u / i.sigma_w - 1.72).abs() < 0.01);
        // Above 2000 ft the table: severe at 15 000 ft is 22.1 ft/s, L 1750 ft.
        let h = intensity(Turbulence::Severe, 15_000.0 * FT).unwrap();
        assert!((h.sigma_u / FT - 22.1).abs() < 1e-9 && (h.l_w / FT - 1750.0).abs() < 1e-9);
        assert!(intensity(Turbulence::None, 100.0).is_none());
    }

    /// A long run at a fixed height and speed: its variance and its
    /// spectrum (Hann-windowed segments, averaged, at frequencies from a
    /// tenth of the corner to ten times it) against MIL-F-8785C's, at two
    /// steps (the discretisation is exact, so the step does not matter
    /// below the Nyquist frequency).
    #[test]
    fn a_long_run_has_the_dryden_variance_and_spectrum() {
        let (h, v) = (30.0, 100.0);
        let i = intensity(Turbulence::Moderate, h).unwrap();
        for dt in [0.02, 0.05] {
            let n_seg = 8192;
            let segments = 256;
            let mut g = Dryden::new(Turbulence::Moderate, turbulence_stream(3, 5));
            let series: Vec<(f64, f64)> = (0..n_seg * segments)
                .map(|_| {
                    let x = g.gust(0.0, h, v, dt, false);
                    (x.u, x.w)
                })
                .collect();
            let n = series.len() as f64;
            let var_u = series.iter().map(|s| s.0 * s.0).sum::<f64>() / n;
            let var_w = series.iter().map(|s| s.1 * s.1).sum::<f64>() / n;
            assert!(
                (var_u / i.sigma_u.powi(2) - 1.0).abs() < 0.04,
                "dt {dt}: var u {var_u} against {}",
                i.sigma_u.powi(2)
            );
            assert!(
                (var_w / i.sigma_w.powi(2) - 1.0).abs() < 0.03,
                "dt {dt}: var w {var_w} against {}",
                i.sigma_w.powi(2)
            );
            // Welch's estimate at chosen bins.
            let hann: Vec<f64> = (0..n_seg)
                .map(|k| 0.5 - 0.5 * (std::f64::consts::TAU * k as f64 / n_seg as f64).cos())
                .collect();
            let u_w: f64 = hann.iter().map(|w| w * w).sum();
            let df = 1.0 / (n_seg as f64 * dt);
            for (which, corner) in [(0usize, v / i.l_u), (1, v / i.l_w)] {
                let f_c = corner / std::f64::consts::TAU;
                for factor in [0.1, 0.3, 1.0, 3.0, 10.0] {
                    let f = f_c * factor;
                    if f > 0.2 / dt {
                        continue;
                    }
                    // Five neighbouring bins around f.
                    let k0 = (f / df).round().max(3.0) as usize;
                    let mut est = 0.0;
                    let mut want = 0.0;
                    for k in k0 - 2..=k0 + 2 {
                        let mut p = 0.0;
                        for s in 0..segments {
                            let (mut re, mut im) = (0.0, 0.0);
                            for (j, w) in hann.iter().enumerate() {
                                let x = series[s * n_seg + j];
                                let x = if which == 0 { x.0 } else { x.1 } * w;
                                let a = std::f64::consts::TAU * (k * j) as f64 / n_seg as f64;
                                re += x * a.cos();
                                im -= x * a.sin();
                            }
                            p += 2.0 * (re * re + im * im) * dt / u_w;
                        }
                        est += p / segments as f64;
                        let (su, sw) = dryden_psd(&i, v, k as f64 * df);
                        want += if which == 0 { su } else { sw };
                    }
                    let ratio = est / want;
                    assert!(
                        (ratio - 1.0).abs() < 0.10,
                        "dt {dt}, {} at {factor} x corner: ratio {ratio}",
                        ["u", "w"][which]
                    );
                }
            }
        }
    }
}
