//! One dispersed world: its draws, reproducible from the seed and its
//! index alone, and the world they make of the nominal problem (its model
//! for a flight, its problem file for a solve or a replay).
//!
//! Each quantity draws from its own stream, seeded from (seed, index,
//! quantity): sample i of seed s is the same on any machine, with any
//! number of jobs and any split of the samples, and dispersing one more
//! quantity leaves the other quantities' draws as they were.

use crate::io::dispersions::{DispersionSet, Dist, Turbulence, AERO_NAMES};
use crate::io::problem::{Problem, ProblemFile};
use crate::model::aero::AeroFactors;
use crate::model::dynamics::{air_ix, Model, Shear, ShearProfile, AIR_NX};
use crate::model::vehicle::Vehicle;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

/// The stream of one quantity of one sample.
pub fn stream(seed: u64, index: u64, quantity: u64) -> StdRng {
    StdRng::seed_from_u64(mix(mix(mix(seed) ^ index) ^ quantity))
}

/// SplitMix64's finaliser: a bijection of u64 that spreads nearby inputs.
fn mix(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A standard normal draw (Box–Muller, one of the pair).
pub fn standard_normal(rng: &mut StdRng) -> f64 {
    // u1 in (0, 1]: its logarithm is finite.
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// The most draws a truncated normal rejects before it takes the bound:
/// with a truncation of at least 0.5 sigma a draw is kept with
/// probability 0.38 or more, so this is never reached in practice.
const MAX_REJECTIONS: usize = 1000;

/// One draw of `d`.
pub fn draw(d: &Dist, rng: &mut StdRng) -> f64 {
    match *d {
        Dist::Fixed(v) => v,
        Dist::Uniform([a, b]) => a + (b - a) * rng.random::<f64>(),
        Dist::Normal(n) => {
            if n.sigma == 0.0 {
                return n.mean;
            }
            let k = n.truncate.unwrap_or(f64::INFINITY);
            for _ in 0..MAX_REJECTIONS {
                let z = standard_normal(rng);
                if z.abs() <= k {
                    return n.mean + n.sigma * z;
                }
            }
            n.mean + n.sigma * k
        }
    }
}

/// The state at the glide's start, as offsets from the plan's.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Entry {
    /// Downrange, m.
    pub downrange_m: f64,
    /// Altitude, m.
    pub altitude_m: f64,
    /// Relative error of the speed.
    pub speed: f64,
    /// Flight-path angle, deg.
    pub gamma_deg: f64,
    /// Angle of attack, deg.
    pub alpha_deg: f64,
    /// Pitch rate, deg/s.
    pub q_degps: f64,
}

/// One sample's draws.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Its index under its seed.
    pub index: u64,
    /// Steady headwind added to the problem's, m/s.
    pub headwind_mps: f64,
    /// Log-profile roughness, m (`None`: the problem's profile).
    pub shear_roughness_m: Option<f64>,
    /// Turbulence severity.
    pub turbulence: Turbulence,
    /// ISA offset added, K.
    pub temperature_offset_k: f64,
    /// Relative mass error.
    pub mass: f64,
    /// Relative pitch-inertia error.
    pub iy: f64,
    /// CG forward, m.
    pub cg_forward_m: f64,
    /// Relative friction error.
    pub friction: f64,
    /// The aerodynamic factors.
    pub aero: AeroFactors,
    /// The glide's start.
    pub entry: Entry,
}

/// The quantities' stream numbers (fixed: a new quantity takes a new one).
mod q {
    pub const HEADWIND: u64 = 1;
    pub const SHEAR: u64 = 2;
    pub const TEMPERATURE: u64 = 3;
    pub const MASS: u64 = 4;
    pub const IY: u64 = 5;
    pub const CG: u64 = 6;
    pub const FRICTION: u64 = 7;
    /// The aerodynamic factors: AERO + their index.
    pub const AERO: u64 = 100;
    /// The entry state: ENTRY + its index.
    pub const ENTRY: u64 = 200;
    /// The turbulence's white noise.
    pub const TURBULENCE: u64 = 1000;
}

/// The turbulence stream of a sample.
pub fn turbulence_stream(seed: u64, index: u64) -> StdRng {
    stream(seed, index, q::TURBULENCE)
}

impl Sample {
    /// Sample `index` of `seed` from `set`.
    pub fn draw(set: &DispersionSet, seed: u64, index: u64) -> Sample {
        let one = |d: &Dist, quantity: u64| draw(d, &mut stream(seed, index, quantity));
        let a: [f64; 7] = std::array::from_fn(|i| one(&set.aero[i], q::AERO + i as u64));
        let e: [f64; 6] = std::array::from_fn(|i| one(&set.entry[i], q::ENTRY + i as u64));
        debug_assert_eq!(AERO_NAMES.len(), a.len());
        Sample {
            index,
            headwind_mps: one(&set.headwind_mps, q::HEADWIND),
            shear_roughness_m: set.shear_roughness_m.map(|d| one(&d, q::SHEAR)),
            turbulence: set.turbulence,
            temperature_offset_k: one(&set.temperature_offset_k, q::TEMPERATURE),
            mass: one(&set.mass, q::MASS),
            iy: one(&set.iy, q::IY),
            cg_forward_m: one(&set.cg_forward_m, q::CG),
            friction: one(&set.friction, q::FRICTION),
            aero: AeroFactors {
                cl: 1.0 + a[0],
                cd: 1.0 + a[1],
                cm_offset: a[2],
                elevon: 1.0 + a[3],
                bodyflap: 1.0 + a[4],
                ground_effect: 1.0 + a[5],
                cmq: 1.0 + a[6],
            },
            entry: Entry {
                downrange_m: e[0],
                altitude_m: e[1],
                speed: e[2],
                gamma_deg: e[3],
                alpha_deg: e[4],
                q_degps: e[5],
            },
        }
    }

    /// The vehicle of this world.
    pub fn vehicle(&self, nominal: &Vehicle) -> Vehicle {
        let mut v = *nominal;
        v.mass_kg *= 1.0 + self.mass;
        v.iy_kgm2 *= 1.0 + self.iy;
        // Every point given relative to the CG moves aft as the CG moves
        // forward.
        v.mrp_m[0] -= self.cg_forward_m;
        v.main_gear_m[0] -= self.cg_forward_m;
        v.nose_gear_m[0] -= self.cg_forward_m;
        v.mu_roll *= 1.0 + self.friction;
        v.mu_brake *= 1.0 + self.friction;
        v
    }

    /// The model of this world (its steady parts; the turbulence is the
    /// flight's gust source).
    pub fn model(&self, nominal: &Model) -> Model {
        let mut m = nominal.clone();
        m.vehicle = self.vehicle(&nominal.vehicle);
        m.env.wind.headwind_mps += self.headwind_mps;
        if let Some(z0) = self.shear_roughness_m {
            let reference = m.env.wind.shear.map_or(10.0, |s| s.reference_height_m);
            m.env.wind.shear = Some(Shear {
                profile: ShearProfile::Log,
                reference_height_m: reference,
                roughness_m: z0,
                exponent: 1.0 / 7.0,
            });
        }
        m.env.temperature_offset_k += self.temperature_offset_k;
        let base = nominal.uncertainty.unwrap_or(AeroFactors::NOMINAL);
        m.uncertainty = Some(AeroFactors {
            cl: base.cl * self.aero.cl,
            cd: base.cd * self.aero.cd,
            cm_offset: base.cm_offset + self.aero.cm_offset,
            elevon: base.elevon * self.aero.elevon,
            bodyflap: base.bodyflap * self.aero.bodyflap,
            ground_effect: base.ground_effect * self.aero.ground_effect,
            cmq: base.cmq * self.aero.cmq,
        });
        m
    }

    /// The glide's start in this world, from the plan's: downrange and
    /// altitude moved, the speed scaled and the flight path turned (with
    /// the pitch, so that the angle of attack moves only by its own
    /// draw), the pitch rate offset.
    pub fn start(&self, plan: &[f64; AIR_NX]) -> [f64; AIR_NX] {
        let mut x = *plan;
        let e = &self.entry;
        x[air_ix::X] += e.downrange_m;
        x[air_ix::Z] += e.altitude_m;
        let v = x[air_ix::VX].hypot(x[air_ix::VZ]) * (1.0 + e.speed);
        let gamma = x[air_ix::VZ].atan2(x[air_ix::VX]) + e.gamma_deg.to_radians();
        x[air_ix::VX] = v * gamma.cos();
        x[air_ix::VZ] = v * gamma.sin();
        x[air_ix::THETA] += (e.gamma_deg + e.alpha_deg).to_radians();
        x[air_ix::Q] += e.q_degps.to_radians();
        x
    }

    /// The problem file of this world's steady parts, for `touchdown
    /// solve` (a replay, or the replan assessment): every vehicle field
    /// written out, the database named by its absolute path.
    pub fn problem_file(&self, nominal: &Problem) -> ProblemFile {
        let mut f = nominal.file_with_absolute_aero();
        let model = self.model(&nominal.model);
        f.name = format!("{}_sample_{}", nominal.file.name, self.index);
        f.vehicle = model.vehicle.spec();
        f.environment = model.env;
        f.aero_factors = model.uncertainty;
        let e = &self.entry;
        let i = &mut f.initial;
        i.x_m += e.downrange_m;
        i.altitude_m += e.altitude_m;
        i.mach *= 1.0 + e.speed;
        i.gamma_deg += e.gamma_deg;
        i.theta_deg = i.theta_deg.map(|t| t + e.gamma_deg + e.alpha_deg);
        i.q_degps += e.q_degps;
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::dispersions::Normal;

    #[test]
    fn a_sample_depends_on_its_seed_and_index_only() {
        let set = DispersionSet::DEFAULT;
        let a = Sample::draw(&set, 7, 123);
        assert_eq!(a, Sample::draw(&set, 7, 123));
        assert_ne!(a, Sample::draw(&set, 7, 124));
        assert_ne!(a, Sample::draw(&set, 8, 123));
        // Dispersing one more quantity leaves the others' draws.
        let mut more = set;
        more.entry[1] = Dist::Normal(Normal { sigma: 100.0, mean: 0.0, truncate: Some(3.0) });
        let b = Sample::draw(&more, 7, 123);
        assert_eq!(a.mass, b.mass);
        assert_eq!(a.aero, b.aero);
        assert_ne!(a.entry.altitude_m, b.entry.altitude_m);
    }

    #[test]
    fn draws_have_their_distribution_moments_and_stay_within_truncation() {
        let n = 200_000;
        let d = Dist::Normal(Normal { sigma: 2.0, mean: 1.0, truncate: Some(2.0) });
        let mut rng = stream(1, 2, 3);
        let xs: Vec<f64> = (0..n).map(|_| draw(&d, &mut rng)).collect();
        assert!(xs.iter().all(|x| (-3.0..=5.0).contains(x)));
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        // A normal truncated at ±2 sigma has variance
        // sigma² (1 - 2·2·φ(2) / (2Φ(2) - 1)) = 0.7737 sigma²
        // (φ(2) = 0.053991, Φ(2) = 0.977250).
        let want = 4.0 * (1.0 - 4.0 * 0.053_991 / (2.0 * 0.977_250 - 1.0));
        assert!((mean - 1.0).abs() < 0.01, "mean {mean}");
        assert!((var - want).abs() < 0.02 * want, "variance {var} against {want}");
        let u = Dist::Uniform([-1.0, 3.0]);
        let us: Vec<f64> = (0..n).map(|_| draw(&u, &mut rng)).collect();
        let m = us.iter().sum::<f64>() / n as f64;
        let v = us.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n as f64;
        assert!(us.iter().all(|x| (-1.0..3.0).contains(x)));
        // Uniform on [a, b]: mean (a+b)/2, variance (b-a)²/12.
        assert!((m - 1.0).abs() < 0.01 && (v - 16.0 / 12.0).abs() < 0.01 * 16.0 / 12.0, "{m} {v}");
    }
}
