//! The vehicle: mass properties, reference geometry, gear geometry, runway
//! friction and the lift factor XLD, with the scaling laws below.
//!
//! Baseline (thesis §5.1.1, JSBSim Shuttle gear): m0 = 85230 kg,
//! S0 = 249.91 m^2, cbar0 = 12.06 m, span0 = 23.79 m, Iy0 = 9.68e6 kg m^2;
//! MRP 0.157 m aft of and 0.635 m above the CG; main gear 2.3368 m aft,
//! 5.1308 m below; nose gear 17.907 m forward, 3.7592 m below. For another
//! (m, S) every length scales with `sqrt(S / S0)` and
//! `Iy = Iy0 (m / m0) (S / S0)`. Every scaled quantity can be overridden.

use serde::{Deserialize, Serialize};

/// Baseline mass, kg.
pub const M0: f64 = 85_230.0;
/// Baseline wing area (scaling reference), m^2.
pub const S0: f64 = 249.91;
/// Baseline mean aerodynamic chord (scaling reference), m.
pub const CBAR0: f64 = 12.06;
/// Baseline span, m.
pub const SPAN0: f64 = 23.79;
/// Baseline pitch inertia, kg m^2.
pub const IY0: f64 = 9.68e6;

/// The vehicle part of a problem file. Absent fields take the baseline or
/// its scaled value.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    /// Mass, kg (baseline 85230).
    pub mass_kg: Option<f64>,
    /// Wing (reference) area, m^2 (baseline 249.91).
    pub wing_area_m2: Option<f64>,
    /// Lift factor XLD: multiplies the lift everywhere (baseline 1).
    pub xld: Option<f64>,
    /// Pitch inertia, kg m^2 (scaled from 9.68e6).
    pub iy_kgm2: Option<f64>,
    /// Reference chord, m (scaled from 12.06).
    pub cbar_m: Option<f64>,
    /// Span, m (scaled from 23.79).
    pub span_m: Option<f64>,
    /// MRP position forward of the CG, m (scaled from -0.157).
    pub mrp_forward_m: Option<f64>,
    /// MRP position above the CG, m (scaled from 0.635).
    pub mrp_up_m: Option<f64>,
    /// Main-gear contact point aft of the CG, m (scaled from 2.3368).
    pub main_gear_aft_m: Option<f64>,
    /// Main-gear contact point below the CG, m (scaled from 5.1308).
    pub main_gear_below_m: Option<f64>,
    /// Nose-gear contact point forward of the CG, m (scaled from 17.907).
    pub nose_gear_forward_m: Option<f64>,
    /// Nose-gear contact point below the CG, m (scaled from 3.7592).
    pub nose_gear_below_m: Option<f64>,
    /// Rolling friction coefficient during derotation (0.02).
    pub mu_roll: Option<f64>,
    /// Braking friction coefficient, fraction of the normal load (0.3).
    pub mu_brake: Option<f64>,
}

/// A resolved vehicle, SI units; body axes x forward, z up.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Vehicle {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Wing area, m^2.
    pub wing_area_m2: f64,
    /// Lift factor.
    pub xld: f64,
    /// Pitch inertia, kg m^2.
    pub iy_kgm2: f64,
    /// Reference chord, m.
    pub cbar_m: f64,
    /// Span, m.
    pub span_m: f64,
    /// MRP relative to the CG in body axes (forward, up), m.
    pub mrp_m: [f64; 2],
    /// Main-gear contact point relative to the CG in body axes (lx, lz), m.
    pub main_gear_m: [f64; 2],
    /// Nose-gear contact point relative to the CG in body axes, m.
    pub nose_gear_m: [f64; 2],
    /// Rolling friction coefficient.
    pub mu_roll: f64,
    /// Braking friction coefficient.
    pub mu_brake: f64,
}

impl Default for Vehicle {
    fn default() -> Self {
        VehicleSpec::default().resolve().unwrap_or_else(|_| unreachable!("the baseline is valid"))
    }
}

/// A field that failed validation: its name and the reason.
pub type FieldError = (String, String);

fn check(name: &str, v: f64, lo: f64, hi: f64, open_lo: bool) -> Result<f64, FieldError> {
    let ok = v.is_finite() && (if open_lo { v > lo } else { v >= lo }) && v <= hi;
    if ok {
        Ok(v)
    } else {
        let bracket = if open_lo { "(" } else { "[" };
        Err((name.to_string(), format!("{v} is outside the valid range {bracket}{lo}, {hi}]")))
    }
}

impl VehicleSpec {
    /// Fills defaults, applies the scaling laws and validates every value.
    /// An error names the field (relative to the vehicle object).
    pub fn resolve(&self) -> Result<Vehicle, FieldError> {
        let mass = check("mass_kg", self.mass_kg.unwrap_or(M0), 0.0, 1e7, true)?;
        let area = check("wing_area_m2", self.wing_area_m2.unwrap_or(S0), 0.0, 1e5, true)?;
        let xld = check("xld", self.xld.unwrap_or(1.0), 0.0, 100.0, true)?;
        let k = (area / S0).sqrt();
        let len = |name: &str, v: Option<f64>, base: f64| check(name, v.unwrap_or(base * k), 0.0, 1e4, true);
        let off =
            |name: &str, v: Option<f64>, base: f64| check(name, v.unwrap_or(base * k), -1e4, 1e4, false);
        let iy = check("iy_kgm2", self.iy_kgm2.unwrap_or(IY0 * (mass / M0) * (area / S0)), 0.0, 1e15, true)?;
        Ok(Vehicle {
            mass_kg: mass,
            wing_area_m2: area,
            xld,
            iy_kgm2: iy,
            cbar_m: len("cbar_m", self.cbar_m, CBAR0)?,
            span_m: len("span_m", self.span_m, SPAN0)?,
            mrp_m: [
                off("mrp_forward_m", self.mrp_forward_m, -0.157)?,
                off("mrp_up_m", self.mrp_up_m, 0.635)?,
            ],
            main_gear_m: [
                -off("main_gear_aft_m", self.main_gear_aft_m, 2.3368)?,
                -len("main_gear_below_m", self.main_gear_below_m, 5.1308)?,
            ],
            nose_gear_m: [
                off("nose_gear_forward_m", self.nose_gear_forward_m, 17.907)?,
                -len("nose_gear_below_m", self.nose_gear_below_m, 3.7592)?,
            ],
            mu_roll: check("mu_roll", self.mu_roll.unwrap_or(0.02), 0.0, 2.0, false)?,
            mu_brake: check("mu_brake", self.mu_brake.unwrap_or(0.3), 0.0, 2.0, false)?,
        })
    }
}

impl Vehicle {
    /// The vehicle in the problem file's own fields, every value explicit:
    /// resolving it gives this vehicle back, so `check` can print it for
    /// pasting into a problem file.
    pub fn spec(&self) -> VehicleSpec {
        VehicleSpec {
            mass_kg: Some(self.mass_kg),
            wing_area_m2: Some(self.wing_area_m2),
            xld: Some(self.xld),
            iy_kgm2: Some(self.iy_kgm2),
            cbar_m: Some(self.cbar_m),
            span_m: Some(self.span_m),
            mrp_forward_m: Some(self.mrp_m[0]),
            mrp_up_m: Some(self.mrp_m[1]),
            main_gear_aft_m: Some(-self.main_gear_m[0]),
            main_gear_below_m: Some(-self.main_gear_m[1]),
            nose_gear_forward_m: Some(self.nose_gear_m[0]),
            nose_gear_below_m: Some(-self.nose_gear_m[1]),
            mu_roll: Some(self.mu_roll),
            mu_brake: Some(self.mu_brake),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_explicit_spec_resolves_to_the_same_vehicle() {
        let spec = VehicleSpec { mass_kg: Some(40e3), wing_area_m2: Some(120.0), ..Default::default() };
        let v = spec.resolve().unwrap();
        let back = v.spec();
        assert_eq!(back.resolve().unwrap(), v);
        assert_eq!(back.main_gear_below_m, Some(5.1308 * (120.0f64 / S0).sqrt()));
    }

    #[test]
    fn baseline_resolves_to_the_thesis_values() {
        let v = Vehicle::default();
        assert_eq!(v.mass_kg, M0);
        assert_eq!(v.iy_kgm2, IY0);
        assert!((v.cbar_m - 12.06).abs() < 1e-12);
        assert_eq!(v.main_gear_m, [-2.3368, -5.1308]);
        assert_eq!(v.mrp_m, [-0.157, 0.635]);
    }

    #[test]
    fn scaling_laws_apply_and_overrides_win() {
        let spec =
            VehicleSpec { mass_kg: Some(M0 / 2.0), wing_area_m2: Some(4.0 * S0), ..Default::default() };
        let v = spec.resolve().unwrap();
        assert!((v.cbar_m - 2.0 * CBAR0).abs() < 1e-12);
        assert!((v.span_m - 2.0 * SPAN0).abs() < 1e-12);
        assert!((v.iy_kgm2 - IY0 * 0.5 * 4.0).abs() < 1e-3);
        assert!((v.main_gear_m[1] + 2.0 * 5.1308).abs() < 1e-12);
        let v = VehicleSpec { iy_kgm2: Some(1e6), cbar_m: Some(5.0), ..spec }.resolve().unwrap();
        assert_eq!((v.iy_kgm2, v.cbar_m), (1e6, 5.0));
    }

    #[test]
    fn bad_values_name_the_field() {
        for (spec, field) in [
            (VehicleSpec { mass_kg: Some(-1.0), ..Default::default() }, "mass_kg"),
            (VehicleSpec { wing_area_m2: Some(0.0), ..Default::default() }, "wing_area_m2"),
            (VehicleSpec { xld: Some(f64::NAN), ..Default::default() }, "xld"),
            (VehicleSpec { mu_brake: Some(-0.1), ..Default::default() }, "mu_brake"),
        ] {
            assert_eq!(spec.resolve().unwrap_err().0, field);
        }
    }
}
