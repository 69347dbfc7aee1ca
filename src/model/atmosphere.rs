//! International Standard Atmosphere (troposphere and lower stratosphere,
//! 0 to 20 km and beyond to 32 km) and inverse-square gravity, written over
//! [`Jet`] so that every quantity comes with its exact derivatives with
//! respect to geometric altitude.
//!
//! Source: ISO 2533:1975 / U.S. Standard Atmosphere 1976 (sea level
//! 288.15 K, 101325 Pa, lapse -6.5 K/km to 11 km geopotential, isothermal
//! 216.65 K above; R = 287.05287 J/(kg K), g0 = 9.80665 m/s^2). Geopotential
//! altitude `H = R_E z / (R_E + z)` with `R_E = 6356766 m`.
//!
//! **Tropopause.** The exact ISA has a kink at 11 km: `dT/dH` jumps from
//! -6.5 K/km to 0 and `d rho/dH` by about 23 %. A Newton-type solver sees the
//! jump as a discontinuous Jacobian, so temperature and log-density are
//! blended between the two analytic branches with a quintic smoothstep over
//! 11 km +- 200 m (geopotential). The blend is C2, equal to ISA outside the
//! band, and within the band deviates from ISA by at most 0.05 % (density,
//! temperature; tested).

use super::jet::Jet;

/// Earth radius for geopotential altitude, m.
pub const EARTH_RADIUS_M: f64 = 6_356_766.0;
/// Standard gravity, m/s^2.
pub const G0: f64 = 9.80665;
/// Specific gas constant of air, J/(kg K).
pub const R_AIR: f64 = 287.05287;
/// Ratio of specific heats.
pub const GAMMA_AIR: f64 = 1.4;
/// Sea-level temperature, K.
pub const T0: f64 = 288.15;
/// Sea-level pressure, Pa.
pub const P0: f64 = 101_325.0;
/// Troposphere lapse rate, K/m.
pub const LAPSE: f64 = 0.0065;
/// Tropopause geopotential altitude, m.
pub const H_TROPOPAUSE: f64 = 11_000.0;
/// Half-width of the tropopause blend, m (geopotential).
pub const BLEND_HALF_WIDTH: f64 = 200.0;

/// Air state at one altitude.
#[derive(Debug, Clone, Copy)]
pub struct Air<const N: usize> {
    /// Density, kg/m^3.
    pub rho: Jet<N>,
    /// Temperature, K.
    pub temperature: Jet<N>,
    /// Pressure, Pa.
    pub pressure: Jet<N>,
    /// Speed of sound, m/s.
    pub sound_speed: Jet<N>,
}

/// Quintic smoothstep on [0, 1] with its first two derivatives.
fn smoothstep(t: f64) -> (f64, f64, f64) {
    if t <= 0.0 {
        (0.0, 0.0, 0.0)
    } else if t >= 1.0 {
        (1.0, 0.0, 0.0)
    } else {
        let t2 = t * t;
        (
            t2 * t * (10.0 - 15.0 * t + 6.0 * t2),
            30.0 * t2 * (1.0 - t).powi(2),
            60.0 * t * (1.0 - t) * (1.0 - 2.0 * t),
        )
    }
}

/// Geopotential altitude of geometric altitude `z` (m).
pub fn geopotential<const N: usize>(z: Jet<N>) -> Jet<N> {
    z * EARTH_RADIUS_M / (z + EARTH_RADIUS_M)
}

/// Gravity `g0 (R_E / (R_E + z))^2`, m/s^2.
pub fn gravity<const N: usize>(z: Jet<N>) -> Jet<N> {
    let r = EARTH_RADIUS_M / (z + EARTH_RADIUS_M);
    r.sq() * G0
}

/// ISA air at geometric altitude `z` (m), with the smoothed tropopause.
pub fn air<const N: usize>(z: Jet<N>) -> Air<N> {
    let h = geopotential(z);
    let n = G0 / (R_AIR * LAPSE);
    let t11 = T0 - LAPSE * H_TROPOPAUSE;
    let ln_p11 = P0.ln() + n * (t11 / T0).ln();
    // Troposphere branch: T = T0 - L H, ln p = ln p0 + n ln(T / T0).
    let trop = || {
        let t = 288.15 - h * LAPSE;
        let ln_p = (t / T0).ln() * n + P0.ln();
        (t, ln_p)
    };
    // Stratosphere branch: T = T11, ln p = ln p11 - g0 (H - H11) / (R T11).
    let strat = || {
        let t = Jet::constant(t11);
        let ln_p = (h - H_TROPOPAUSE) * (-G0 / (R_AIR * t11)) + ln_p11;
        (t, ln_p)
    };
    let s = (h.v - (H_TROPOPAUSE - BLEND_HALF_WIDTH)) / (2.0 * BLEND_HALF_WIDTH);
    let (temperature, ln_p) = if s <= 0.0 {
        trop()
    } else if s >= 1.0 {
        strat()
    } else {
        let (w, w1, w2) = smoothstep(s);
        let k = 1.0 / (2.0 * BLEND_HALF_WIDTH);
        let w = h.chain(w, w1 * k, w2 * k * k);
        let (ta, pa) = trop();
        let (tb, pb) = strat();
        let one_minus = 1.0 - w;
        (one_minus * ta + w * tb, one_minus * pa + w * pb)
    };
    let pressure = ln_p.exp();
    let rho = pressure / (temperature * R_AIR);
    let sound_speed = (temperature * (GAMMA_AIR * R_AIR)).sqrt();
    Air { rho, temperature, pressure, sound_speed }
}

/// The air of an atmosphere `dt` kelvin warmer than the ISA at every
/// altitude, at the ISA's pressure there (the usual "ISA + dT" day, read at
/// pressure altitude): the temperature shifts, so do the density and the
/// speed of sound. With `dt = 0` it is [`air`] to the bit.
pub fn air_offset<const N: usize>(z: Jet<N>, dt: f64) -> Air<N> {
    let isa = air(z);
    if dt == 0.0 {
        return isa;
    }
    let temperature = isa.temperature + dt;
    let rho = isa.pressure / (temperature * R_AIR);
    let sound_speed = (temperature * (GAMMA_AIR * R_AIR)).sqrt();
    Air { rho, temperature, pressure: isa.pressure, sound_speed }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// U.S. Standard Atmosphere 1976 table values at geometric altitude:
    /// (z m, T K, p Pa, rho kg/m^3, a m/s), geometric altitude.
    const TABLE: [(f64, f64, f64, f64, f64); 8] = [
        (0.0, 288.150, 101_325.0, 1.2250, 340.294),
        (1000.0, 281.651, 89_876.0, 1.1117, 336.435),
        (5000.0, 255.676, 54_048.0, 0.73643, 320.545),
        (10_000.0, 223.252, 26_500.0, 0.41351, 299.532),
        (12_000.0, 216.650, 19_399.0, 0.31194, 295.069),
        (15_000.0, 216.650, 12_111.0, 0.19476, 295.069),
        (18_000.0, 216.650, 7_565.2, 0.12165, 295.069),
        (20_000.0, 216.650, 5_529.3, 0.088910, 295.069),
    ];

    #[test]
    fn a_warmer_day_has_thinner_air_at_the_same_pressure() {
        // The gas law by hand: rho = p / (R T) at the ISA's p and T + 15 K.
        let (z, dt) = (Jet::<0>::constant(1000.0), 15.0);
        let (isa, warm) = (air(z), air_offset(z, dt));
        assert_eq!(warm.pressure.v, isa.pressure.v);
        assert!((warm.rho.v - isa.pressure.v / (287.052_87 * (isa.temperature.v + dt))).abs() < 1e-12);
        assert!(warm.rho.v < isa.rho.v && warm.sound_speed.v > isa.sound_speed.v);
        assert_eq!(air_offset(z, 0.0).rho.v, isa.rho.v);
    }

    #[test]
    fn matches_standard_table_within_a_tenth_of_a_percent() {
        for (z, t, p, rho, a) in TABLE {
            let air = air(Jet::<0>::constant(z));
            for (name, got, want) in [
                ("T", air.temperature.v, t),
                ("p", air.pressure.v, p),
                ("rho", air.rho.v, rho),
                ("a", air.sound_speed.v, a),
            ] {
                assert!(((got - want) / want).abs() < 1e-3, "{name} at {z} m: {got} vs {want}");
            }
        }
    }

    #[test]
    fn tropopause_blend_stays_within_five_hundredths_of_a_percent_of_isa() {
        // Exact ISA, kink included.
        fn exact(z: f64) -> (f64, f64) {
            let h = EARTH_RADIUS_M * z / (EARTH_RADIUS_M + z);
            let n = G0 / (R_AIR * LAPSE);
            let t11 = T0 - LAPSE * H_TROPOPAUSE;
            if h <= H_TROPOPAUSE {
                let t = T0 - LAPSE * h;
                (t, P0 * (t / T0).powf(n) / (R_AIR * t))
            } else {
                let p11 = P0 * (t11 / T0).powf(n);
                (t11, p11 * (-G0 * (h - H_TROPOPAUSE) / (R_AIR * t11)).exp() / (R_AIR * t11))
            }
        }
        let mut z = 10_000.0;
        while z < 12_000.0 {
            let a = air(Jet::<0>::constant(z));
            let (t, rho) = exact(z);
            assert!(((a.temperature.v - t) / t).abs() < 5e-4, "T at {z}");
            assert!(((a.rho.v - rho) / rho).abs() < 5e-4, "rho at {z}");
            z += 7.0;
        }
    }

    #[test]
    fn derivatives_match_central_differences() {
        let h = 0.05;
        for z0 in [0.0, 3000.0, 10_850.0, 10_950.0, 11_050.0, 11_200.0, 14_000.0, 19_500.0] {
            let jet = air(Jet::<1>::variable(z0, 0));
            let g = gravity(Jet::<1>::variable(z0, 0));
            let at = |z: f64| {
                let a = air(Jet::<1>::variable(z, 0));
                let g = gravity(Jet::<1>::variable(z, 0));
                [a.rho, a.sound_speed, a.temperature, g]
            };
            let (p, m) = (at(z0 + h), at(z0 - h));
            for (k, q) in [jet.rho, jet.sound_speed, jet.temperature, g].iter().enumerate() {
                let d1 = (p[k].v - m[k].v) / (2.0 * h);
                let d2 = (p[k].g[0] - m[k].g[0]) / (2.0 * h);
                let tol1 = 1e-5 * q.g[0].abs();
                assert!((q.g[0] - d1).abs() <= tol1.max(1e-14), "d/dz #{k} at {z0}: {} vs {d1}", q.g[0]);
                assert!(
                    (q.h[0][0] - d2).abs() <= 1e-5 * q.h[0][0].abs() + 1e-13,
                    "d2/dz2 #{k} at {z0}: {} vs {d2}",
                    q.h[0][0]
                );
            }
        }
    }
}
