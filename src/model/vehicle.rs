//! The vehicle: mass properties, reference geometry, gear geometry, runway
//! friction and the lift factor XLD, with the scaling laws below.
//!
//! Baseline (thesis §5.1.1, JSBSim Shuttle gear): m0 = 85230 kg,
//! S0 = 249.91 m^2, cbar0 = 12.06 m, span0 = 23.79 m, Iy0 = 9.68e6 kg m^2;
//! MRP 0.157 m aft of and 0.635 m above the CG; main gear 2.3368 m aft,
//! 5.1308 m below; nose gear 17.907 m forward, 3.7592 m below. For another
//! (m, S) every length scales with `sqrt(S / S0)` and
//! `Iy = Iy0 (m / m0) (S / S0)`. Every scaled quantity can be overridden.
//!
//! A [`Design`] makes one of mass, wing area or XLD a variable of the NLP:
//! [`Design::at`] gives the vehicle's quantities as jets of it through the
//! same laws, so their derivatives are exact (an overridden quantity stays
//! fixed, as it does in [`VehicleSpec::resolve`]).

use super::jet::Jet;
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

/// The vehicle quantities the equations of motion read, as jets (constants
/// for a fixed vehicle, functions of the design variable for a [`Design`]).
#[derive(Debug, Clone, Copy)]
pub struct VehicleJets<const N: usize> {
    /// Mass, kg.
    pub mass: Jet<N>,
    /// Wing area, m^2.
    pub wing_area: Jet<N>,
    /// Lift factor.
    pub xld: Jet<N>,
    /// Pitch inertia, kg m^2.
    pub iy: Jet<N>,
    /// Reference chord, m.
    pub cbar: Jet<N>,
    /// Span, m.
    pub span: Jet<N>,
    /// MRP relative to the CG (forward, up), m.
    pub mrp: [Jet<N>; 2],
    /// Main-gear contact point relative to the CG (lx, lz), m.
    pub main_gear: [Jet<N>; 2],
    /// Rolling friction coefficient.
    pub mu_roll: f64,
    /// Braking friction coefficient.
    pub mu_brake: f64,
}

/// A vehicle parameter that a requirement solve varies.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum DesignParam {
    /// Wing area, m^2 (every length follows `sqrt(S)`, `Iy` follows `S`).
    #[serde(rename = "wing_area_m2")]
    WingArea,
    /// Lift factor.
    #[serde(rename = "xld")]
    Xld,
    /// Mass, kg (`Iy` follows `m`).
    #[serde(rename = "mass_kg")]
    Mass,
}

impl DesignParam {
    /// The problem file's field name.
    pub fn field(self) -> &'static str {
        match self {
            DesignParam::WingArea => "wing_area_m2",
            DesignParam::Xld => "xld",
            DesignParam::Mass => "mass_kg",
        }
    }

    /// Parses a field name.
    pub fn from_field(s: &str) -> Option<Self> {
        [DesignParam::WingArea, DesignParam::Xld, DesignParam::Mass].into_iter().find(|p| p.field() == s)
    }

    /// The parameter's value in a vehicle.
    pub fn of(self, v: &Vehicle) -> f64 {
        match self {
            DesignParam::WingArea => v.wing_area_m2,
            DesignParam::Xld => v.xld,
            DesignParam::Mass => v.mass_kg,
        }
    }

    /// A spec with the parameter set to `value`.
    pub fn set(self, spec: &VehicleSpec, value: f64) -> VehicleSpec {
        let mut s = spec.clone();
        match self {
            DesignParam::WingArea => s.wing_area_m2 = Some(value),
            DesignParam::Xld => s.xld = Some(value),
            DesignParam::Mass => s.mass_kg = Some(value),
        }
        s
    }
}

/// A vehicle with one parameter free: the resolved vehicle at a reference
/// value and which of its quantities follow the parameter's scaling law
/// (those the problem file did not override).
#[derive(Debug, Clone, PartialEq)]
pub struct Design {
    /// The free parameter.
    pub param: DesignParam,
    /// The vehicle at the reference value.
    pub base: Vehicle,
    /// The spec it was resolved from (which fields are overridden).
    pub spec: VehicleSpec,
}

impl Design {
    /// The design of `param` about the vehicle that `spec` resolves to.
    pub fn new(param: DesignParam, spec: &VehicleSpec) -> Result<Self, FieldError> {
        Ok(Design { param, base: spec.resolve()?, spec: spec.clone() })
    }

    /// The vehicle's quantities at the parameter value `p`.
    pub fn at<const N: usize>(&self, p: Jet<N>) -> VehicleJets<N> {
        let b = &self.base;
        let mut v = b.jets::<N>();
        let s = &self.spec;
        match self.param {
            DesignParam::Xld => v.xld = p,
            DesignParam::Mass => {
                v.mass = p;
                if s.iy_kgm2.is_none() {
                    v.iy = p * (b.iy_kgm2 / b.mass_kg);
                }
            }
            DesignParam::WingArea => {
                v.wing_area = p;
                // Every length not overridden is its reference value times
                // sqrt(S / S_ref); Iy is proportional to S.
                let k = (p / b.wing_area_m2).sqrt();
                let scale = |given: Option<f64>, len: f64, out: &mut Jet<N>| {
                    if given.is_none() {
                        *out = k * len;
                    }
                };
                scale(s.cbar_m, b.cbar_m, &mut v.cbar);
                scale(s.span_m, b.span_m, &mut v.span);
                scale(s.mrp_forward_m, b.mrp_m[0], &mut v.mrp[0]);
                scale(s.mrp_up_m, b.mrp_m[1], &mut v.mrp[1]);
                scale(s.main_gear_aft_m, b.main_gear_m[0], &mut v.main_gear[0]);
                scale(s.main_gear_below_m, b.main_gear_m[1], &mut v.main_gear[1]);
                if s.iy_kgm2.is_none() {
                    v.iy = p * (b.iy_kgm2 / b.wing_area_m2);
                }
            }
        }
        v
    }

    /// The resolved vehicle at the parameter value `p`.
    pub fn vehicle(&self, p: f64) -> Result<Vehicle, FieldError> {
        self.param.set(&self.spec, p).resolve()
    }
}

impl Vehicle {
    /// The vehicle's quantities as constant jets.
    pub fn jets<const N: usize>(&self) -> VehicleJets<N> {
        let c = Jet::constant;
        VehicleJets {
            mass: c(self.mass_kg),
            wing_area: c(self.wing_area_m2),
            xld: c(self.xld),
            iy: c(self.iy_kgm2),
            cbar: c(self.cbar_m),
            span: c(self.span_m),
            mrp: self.mrp_m.map(c),
            main_gear: self.main_gear_m.map(c),
            mu_roll: self.mu_roll,
            mu_brake: self.mu_brake,
        }
    }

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
    fn a_design_follows_the_scaling_laws_and_keeps_overrides() {
        // Independent route: resolving the spec at each value.
        for param in [DesignParam::WingArea, DesignParam::Mass, DesignParam::Xld] {
            let spec = VehicleSpec { mass_kg: Some(55e3), wing_area_m2: Some(200.0), ..Default::default() };
            let d = Design::new(param, &spec).unwrap();
            let p = 1.3 * param.of(&d.base);
            let want = d.vehicle(p).unwrap();
            let got = d.at::<1>(Jet::variable(p, 0));
            let pairs = [
                (got.mass.v, want.mass_kg),
                (got.wing_area.v, want.wing_area_m2),
                (got.xld.v, want.xld),
                (got.iy.v, want.iy_kgm2),
                (got.cbar.v, want.cbar_m),
                (got.span.v, want.span_m),
                (got.mrp[0].v, want.mrp_m[0]),
                (got.mrp[1].v, want.mrp_m[1]),
                (got.main_gear[0].v, want.main_gear_m[0]),
                (got.main_gear[1].v, want.main_gear_m[1]),
            ];
            for (a, b) in pairs {
                assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{param:?}: {a} vs {b}");
            }
            // The jets' derivatives against central differences of the
            // resolved vehicle.
            let h = 1e-4 * p;
            let (hi, lo) = (d.vehicle(p + h).unwrap(), d.vehicle(p - h).unwrap());
            let fd = |f: fn(&Vehicle) -> f64| (f(&hi) - f(&lo)) / (2.0 * h);
            let fd2 = |f: fn(&Vehicle) -> f64| (f(&hi) - 2.0 * f(&want) + f(&lo)) / (h * h);
            for (jet, f) in [
                (got.iy, (|v: &Vehicle| v.iy_kgm2) as fn(&Vehicle) -> f64),
                (got.cbar, |v: &Vehicle| v.cbar_m),
                (got.main_gear[1], |v: &Vehicle| v.main_gear_m[1]),
            ] {
                assert!((jet.g[0] - fd(f)).abs() <= 1e-6 * jet.g[0].abs().max(1e-9), "{param:?}");
                // Rounding in the second difference is about eps |f| / h^2.
                let noise = 1e-13 * f(&want).abs() / (h * h);
                assert!((jet.h[0][0] - fd2(f)).abs() <= 1e-4 * jet.h[0][0].abs() + noise, "{param:?}");
            }
        }
        // An override stays where the file put it.
        let spec = VehicleSpec { cbar_m: Some(10.0), iy_kgm2: Some(5e6), ..Default::default() };
        let d = Design::new(DesignParam::WingArea, &spec).unwrap();
        let got = d.at::<1>(Jet::variable(2.0 * S0, 0));
        assert_eq!((got.cbar.v, got.cbar.g[0], got.iy.v), (10.0, 0.0, 5e6));
        assert!((got.span.v - SPAN0 * 2f64.sqrt()).abs() < 1e-12);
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
