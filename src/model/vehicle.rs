//! The vehicle: mass properties, reference geometry, gear geometry, runway
//! friction and the lift factor XLD, with the scaling laws below.
//!
//! A vehicle is its database: the aerodynamic database's `reference`
//! geometry and `vehicle_defaults` ([`VehicleDefaults`]) give the default
//! vehicle and the reference of every scaling law. For another wing area
//! `S` every length scales with `sqrt(S / S_db)`, and
//! `Iy = Iy_db (m / m_db) (S / S_db)` (inertia ~ mass x length^2); every
//! scaled quantity can be set in the problem file instead. A quantity that
//! neither the problem nor the database gives is an error naming both.
//! The runway friction coefficients default to the thesis' runway
//! (`MU_ROLL`, `MU_BRAKE`) unless the database gives its own.
//!
//! A [`Design`] makes one of mass, wing area or XLD a variable of the NLP:
//! [`Design::at`] gives the vehicle's quantities as jets of it through the
//! same laws, so their derivatives are exact (an overridden quantity stays
//! fixed, as it does in [`VehicleSpec::resolve`]).

use super::jet::Jet;
use serde::{Deserialize, Serialize};

/// Rolling friction coefficient of the runway during derotation (thesis
/// §5.3.2), when the database gives none.
pub const MU_ROLL: f64 = 0.02;
/// Braking friction coefficient, a fraction of the normal load (thesis
/// §5.3.2), when the database gives none.
pub const MU_BRAKE: f64 = 0.3;

/// The vehicle part of a problem file. Absent fields take the database's
/// default vehicle, scaled.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleSpec {
    /// Mass, kg (the database's).
    pub mass_kg: Option<f64>,
    /// Wing (reference) area, m^2 (the database's).
    pub wing_area_m2: Option<f64>,
    /// Lift factor XLD: multiplies the lift everywhere (1).
    pub xld: Option<f64>,
    /// Pitch inertia, kg m^2 (the database's, scaled).
    pub iy_kgm2: Option<f64>,
    /// Reference chord, m (scaled).
    pub cbar_m: Option<f64>,
    /// Span, m (scaled).
    pub span_m: Option<f64>,
    /// MRP position forward of the CG, m (scaled).
    pub mrp_forward_m: Option<f64>,
    /// MRP position above the CG, m (scaled).
    pub mrp_up_m: Option<f64>,
    /// Main-gear contact point aft of the CG, m (scaled).
    pub main_gear_aft_m: Option<f64>,
    /// Main-gear contact point below the CG, m (scaled).
    pub main_gear_below_m: Option<f64>,
    /// Nose-gear contact point forward of the CG, m (scaled).
    pub nose_gear_forward_m: Option<f64>,
    /// Nose-gear contact point below the CG, m (scaled).
    pub nose_gear_below_m: Option<f64>,
    /// Rolling friction coefficient during derotation.
    pub mu_roll: Option<f64>,
    /// Braking friction coefficient, fraction of the normal load.
    pub mu_brake: Option<f64>,
}

/// A control surface's travel and rate limit, as a database gives them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceDefaults {
    /// Travel (low, high), deg, positive trailing edge down.
    pub travel_deg: [f64; 2],
    /// Rate limit, deg/s.
    pub rate_degps: f64,
}

/// The default vehicle a database carries (its `vehicle_defaults` and its
/// `reference` geometry), the reference of every scaling law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VehicleDefaults {
    /// Mass, kg.
    pub mass_kg: Option<f64>,
    /// Wing area, m^2 (`vehicle_defaults.wing_area_m2`, else the
    /// reference area).
    pub wing_area_m2: f64,
    /// Chord, m (`vehicle_defaults.cbar_m`, else the reference chord).
    pub cbar_m: f64,
    /// Span, m (`vehicle_defaults.span_m`, else the reference span).
    pub span_m: f64,
    /// Pitch inertia, kg m^2.
    pub iy_kgm2: Option<f64>,
    /// MRP relative to the CG (forward, up), m.
    pub mrp_m: Option<[f64; 2]>,
    /// Main-gear contact point relative to the CG (aft, below), m.
    pub main_gear_m: Option<[f64; 2]>,
    /// Nose-gear contact point relative to the CG (forward, below), m.
    pub nose_gear_m: Option<[f64; 2]>,
    /// Rolling friction coefficient.
    pub mu_roll: Option<f64>,
    /// Braking friction coefficient.
    pub mu_brake: Option<f64>,
    /// The elevon's travel and rate.
    pub elevon: Option<SurfaceDefaults>,
    /// The body flap's travel and rate.
    pub bodyflap: Option<SurfaceDefaults>,
}

/// The `vehicle_defaults` object of a database file, as written.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleDefaultsFile {
    /// Where the numbers come from.
    #[serde(default)]
    pub note: Option<String>,
    /// Mass, kg.
    pub mass_kg: Option<f64>,
    /// The default vehicle's wing area, m^2, when it is not the reference
    /// area.
    pub wing_area_m2: Option<f64>,
    /// The default vehicle's chord, m, when it is not the reference chord.
    pub cbar_m: Option<f64>,
    /// The default vehicle's span, m, when it is not the reference span.
    pub span_m: Option<f64>,
    /// Pitch inertia, kg m^2.
    #[serde(rename = "Iy_kgm2")]
    pub iy_kgm2: Option<f64>,
    /// The MRP relative to the CG.
    pub mrp_rel_cg_m: Option<ForwardUp>,
    /// The main-gear contact point relative to the CG.
    pub main_gear_rel_cg_m: Option<AftBelow>,
    /// The nose-gear contact point relative to the CG.
    pub nose_gear_rel_cg_m: Option<ForwardBelow>,
    /// Runway friction coefficients for this vehicle's gear.
    pub friction: Option<Friction>,
    /// The control surfaces' travel and rates.
    pub surfaces: Option<Surfaces>,
}

/// Forward and up, m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForwardUp {
    /// Forward, m.
    pub forward: f64,
    /// Up, m.
    pub up: f64,
    /// Where the numbers come from.
    #[serde(default)]
    pub note: Option<String>,
}

/// Aft and below, m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AftBelow {
    /// Aft, m.
    pub aft: f64,
    /// Below, m.
    pub below: f64,
    /// Where the numbers come from.
    #[serde(default)]
    pub note: Option<String>,
}

/// Forward and below, m.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForwardBelow {
    /// Forward, m.
    pub forward: f64,
    /// Below, m.
    pub below: f64,
    /// Where the numbers come from.
    #[serde(default)]
    pub note: Option<String>,
}

/// Friction coefficients.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Friction {
    /// Rolling, during derotation.
    pub mu_roll: f64,
    /// Braking.
    pub mu_brake: f64,
}

/// A control surface as a database file writes it: its travel and rate
/// and, optionally, its name on this vehicle (the HL-20's "elevon" slot is
/// its wing flaps).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SurfaceFile {
    /// The surface's name on this vehicle, for figures and reports.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// Travel (low, high), deg, positive trailing edge down.
    pub travel_deg: [f64; 2],
    /// Rate limit, deg/s.
    pub rate_degps: f64,
}

impl SurfaceFile {
    /// The travel and rate.
    pub fn limits(&self) -> SurfaceDefaults {
        SurfaceDefaults { travel_deg: self.travel_deg, rate_degps: self.rate_degps }
    }
}

/// The two surfaces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Surfaces {
    /// The elevon.
    pub elevon: Option<SurfaceFile>,
    /// The body flap.
    pub bodyflap: Option<SurfaceFile>,
}

/// What the two surfaces are called on a vehicle (figures, reports): the
/// database's `vehicle_defaults.surfaces.*.name`, else "elevon" and "body
/// flap", the Shuttle's.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SurfaceNames {
    /// The surface in the elevon's slot (`elevon_deg`).
    pub elevon: String,
    /// The surface in the body flap's slot (`bodyflap_deg`).
    pub bodyflap: String,
}

impl Default for SurfaceNames {
    fn default() -> Self {
        SurfaceNames { elevon: "elevon".into(), bodyflap: "body flap".into() }
    }
}

impl VehicleDefaultsFile {
    /// The defaults with the database's reference geometry (area, chord,
    /// span, m^2 and m) where the file gives no default vehicle's own.
    pub fn with_reference(&self, area_m2: f64, chord_m: f64, span_m: f64) -> VehicleDefaults {
        VehicleDefaults {
            mass_kg: self.mass_kg,
            wing_area_m2: self.wing_area_m2.unwrap_or(area_m2),
            cbar_m: self.cbar_m.unwrap_or(chord_m),
            span_m: self.span_m.unwrap_or(span_m),
            iy_kgm2: self.iy_kgm2,
            mrp_m: self.mrp_rel_cg_m.as_ref().map(|o| [o.forward, o.up]),
            main_gear_m: self.main_gear_rel_cg_m.as_ref().map(|o| [o.aft, o.below]),
            nose_gear_m: self.nose_gear_rel_cg_m.as_ref().map(|o| [o.forward, o.below]),
            mu_roll: self.friction.map(|f| f.mu_roll),
            mu_brake: self.friction.map(|f| f.mu_brake),
            elevon: self.surfaces.as_ref().and_then(|s| s.elevon.as_ref()).map(SurfaceFile::limits),
            bodyflap: self.surfaces.as_ref().and_then(|s| s.bodyflap.as_ref()).map(SurfaceFile::limits),
        }
    }

    /// The surfaces' names when the file names either (the other keeps the
    /// Shuttle's); `None` when it names neither.
    pub fn surface_names(&self) -> Option<SurfaceNames> {
        let s = self.surfaces.as_ref()?;
        let name = |f: &Option<SurfaceFile>| f.as_ref().and_then(|f| f.name.clone());
        let (e, b) = (name(&s.elevon), name(&s.bodyflap));
        if e.is_none() && b.is_none() {
            return None;
        }
        let d = SurfaceNames::default();
        Some(SurfaceNames { elevon: e.unwrap_or(d.elevon), bodyflap: b.unwrap_or(d.bodyflap) })
    }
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

/// A control surface's limits as the problem flies them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    /// Travel (low, high), deg, positive trailing edge down.
    pub range_deg: [f64; 2],
    /// Rate limit, deg/s.
    pub rate_degps: f64,
}

impl Surface {
    /// The travel in rad.
    pub fn range_rad(&self) -> (f64, f64) {
        (self.range_deg[0].to_radians(), self.range_deg[1].to_radians())
    }

    /// The rate limit in rad/s.
    pub fn rate_radps(&self) -> f64 {
        self.rate_degps.to_radians()
    }
}

/// The limits of both surfaces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceLimits {
    /// The elevon.
    pub elevon: Surface,
    /// The body flap.
    pub bodyflap: Surface,
}

/// A field that failed validation: its name and the reason.
pub type FieldError = (String, String);

/// Where a resolved value came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// The problem file set it.
    Problem,
    /// The database's default vehicle, as it is.
    Database,
    /// The database's default vehicle through a scaling law (its text).
    Scaled(&'static str),
    /// The database's value held within its data (what held it).
    Within(&'static str),
    /// A default of the program (its reason).
    Default(&'static str),
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Source::Problem => f.write_str("problem"),
            Source::Database => f.write_str("database"),
            Source::Scaled(law) => write!(f, "database, scaled by {law}"),
            Source::Within(data) => write!(f, "database, within {data}"),
            Source::Default(why) => write!(f, "default ({why})"),
        }
    }
}

/// Each resolved field of a vehicle (by its problem-file name) and where
/// its value came from.
pub type Provenance = Vec<(&'static str, Source)>;

fn check(name: &str, v: f64, lo: f64, hi: f64, open_lo: bool) -> Result<f64, FieldError> {
    let ok = v.is_finite() && (if open_lo { v > lo } else { v >= lo }) && v <= hi;
    if ok {
        Ok(v)
    } else {
        let bracket = if open_lo { "(" } else { "[" };
        Err((
            name.to_string(),
            format!(
                "{} is outside the valid range {bracket}{}, {}]",
                super::shown(v),
                super::shown(lo),
                super::shown(hi)
            ),
        ))
    }
}

/// The error of a field that neither the problem nor the database gives.
fn missing(name: &str, db: &str) -> FieldError {
    (name.to_string(), format!("not set, and the aerodynamic database gives no vehicle_defaults.{db}"))
}

/// A resolution in progress: the values' sources as they are chosen.
struct Resolving<'a> {
    d: &'a VehicleDefaults,
    /// `sqrt(S / S_db)`.
    k: f64,
    sources: Provenance,
}

impl Resolving<'_> {
    /// A scaled quantity: the problem's value, or the database's `base`
    /// times `sqrt(S / S_db)`; checked in `[lo, hi]` (`lo` open when
    /// `open_lo`).
    fn scaled(
        &mut self,
        name: &'static str,
        given: Option<f64>,
        base: Option<f64>,
        db: &str,
        (lo, hi, open_lo): (f64, f64, bool),
    ) -> Result<f64, FieldError> {
        let (v, source) = match (given, base) {
            (Some(v), _) => (v, Source::Problem),
            (None, Some(b)) if self.k == 1.0 => (b, Source::Database),
            (None, Some(b)) => (b * self.k, Source::Scaled("sqrt(S / S_db)")),
            (None, None) => return Err(missing(name, db)),
        };
        self.sources.push((name, source));
        check(name, v, lo, hi, open_lo)
    }

    /// A quantity that the database gives as it is (or, failing that, the
    /// program's `default`).
    fn plain(
        &mut self,
        name: &'static str,
        given: Option<f64>,
        base: Option<f64>,
        default: Option<(f64, &'static str)>,
        db: &str,
    ) -> Result<f64, FieldError> {
        let (v, source) = match (given, base, default) {
            (Some(v), _, _) => (v, Source::Problem),
            (None, Some(b), _) => (b, Source::Database),
            (None, None, Some((v, why))) => (v, Source::Default(why)),
            (None, None, None) => return Err(missing(name, db)),
        };
        self.sources.push((name, source));
        Ok(v)
    }
}

const LENGTH: (f64, f64, bool) = (0.0, 1e4, true);
const OFFSET: (f64, f64, bool) = (-1e4, 1e4, false);

impl VehicleSpec {
    /// Fills defaults from the database's default vehicle `d`, applies the
    /// scaling laws and validates every value. An error names the field
    /// (relative to the vehicle object).
    pub fn resolve(&self, d: &VehicleDefaults) -> Result<Vehicle, FieldError> {
        self.resolve_traced(d).map(|(v, _)| v)
    }

    /// [`VehicleSpec::resolve`], with where each value came from.
    pub fn resolve_traced(&self, d: &VehicleDefaults) -> Result<(Vehicle, Provenance), FieldError> {
        let mut r = Resolving { d, k: 1.0, sources: Vec::new() };
        let mass = r.plain("mass_kg", self.mass_kg, d.mass_kg, None, "mass_kg")?;
        let mass = check("mass_kg", mass, 0.0, 1e7, true)?;
        let area = r.plain("wing_area_m2", self.wing_area_m2, Some(d.wing_area_m2), None, "wing_area_m2")?;
        let area = check("wing_area_m2", area, 0.0, 1e5, true)?;
        let xld = r.plain("xld", self.xld, None, Some((1.0, "the database's lift as it is")), "xld")?;
        let xld = check("xld", xld, 0.0, 100.0, true)?;
        r.k = (area / r.d.wing_area_m2).sqrt();
        let iy = match (self.iy_kgm2, d.iy_kgm2, d.mass_kg) {
            (Some(v), _, _) => {
                r.sources.push(("iy_kgm2", Source::Problem));
                v
            }
            (None, Some(iy), Some(m0)) => {
                let same = mass == m0 && area == d.wing_area_m2;
                r.sources.push((
                    "iy_kgm2",
                    if same { Source::Database } else { Source::Scaled("(m / m_db) (S / S_db)") },
                ));
                iy * (mass / m0) * (area / d.wing_area_m2)
            }
            (None, None, _) => return Err(missing("iy_kgm2", "Iy_kgm2")),
            (None, Some(_), None) => {
                return Err(missing("iy_kgm2", "mass_kg (the reference of Iy's scaling)"))
            }
        };
        let iy = check("iy_kgm2", iy, 0.0, 1e15, true)?;
        let (mrp, main, nose) = (d.mrp_m, d.main_gear_m, d.nose_gear_m);
        Ok((
            Vehicle {
                mass_kg: mass,
                wing_area_m2: area,
                xld,
                iy_kgm2: iy,
                cbar_m: r.scaled("cbar_m", self.cbar_m, Some(d.cbar_m), "cbar_m", LENGTH)?,
                span_m: r.scaled("span_m", self.span_m, Some(d.span_m), "span_m", LENGTH)?,
                mrp_m: [
                    r.scaled(
                        "mrp_forward_m",
                        self.mrp_forward_m,
                        mrp.map(|m| m[0]),
                        "mrp_rel_cg_m.forward",
                        OFFSET,
                    )?,
                    r.scaled("mrp_up_m", self.mrp_up_m, mrp.map(|m| m[1]), "mrp_rel_cg_m.up", OFFSET)?,
                ],
                main_gear_m: [
                    -r.scaled(
                        "main_gear_aft_m",
                        self.main_gear_aft_m,
                        main.map(|m| m[0]),
                        "main_gear_rel_cg_m.aft",
                        OFFSET,
                    )?,
                    -r.scaled(
                        "main_gear_below_m",
                        self.main_gear_below_m,
                        main.map(|m| m[1]),
                        "main_gear_rel_cg_m.below",
                        LENGTH,
                    )?,
                ],
                nose_gear_m: [
                    r.scaled(
                        "nose_gear_forward_m",
                        self.nose_gear_forward_m,
                        nose.map(|m| m[0]),
                        "nose_gear_rel_cg_m.forward",
                        OFFSET,
                    )?,
                    -r.scaled(
                        "nose_gear_below_m",
                        self.nose_gear_below_m,
                        nose.map(|m| m[1]),
                        "nose_gear_rel_cg_m.below",
                        LENGTH,
                    )?,
                ],
                mu_roll: check(
                    "mu_roll",
                    r.plain(
                        "mu_roll",
                        self.mu_roll,
                        d.mu_roll,
                        Some((MU_ROLL, "the thesis' runway")),
                        "friction",
                    )?,
                    0.0,
                    2.0,
                    false,
                )?,
                mu_brake: check(
                    "mu_brake",
                    r.plain(
                        "mu_brake",
                        self.mu_brake,
                        d.mu_brake,
                        Some((MU_BRAKE, "the thesis' runway")),
                        "friction",
                    )?,
                    0.0,
                    2.0,
                    false,
                )?,
            },
            r.sources,
        ))
    }

    /// Checks the values the file sets, each in its valid range, without a
    /// database (the rest is checked when the database resolves it).
    pub fn check_given(&self) -> Result<(), FieldError> {
        let fields = [
            ("mass_kg", self.mass_kg, (0.0, 1e7, true)),
            ("wing_area_m2", self.wing_area_m2, (0.0, 1e5, true)),
            ("xld", self.xld, (0.0, 100.0, true)),
            ("iy_kgm2", self.iy_kgm2, (0.0, 1e15, true)),
            ("cbar_m", self.cbar_m, LENGTH),
            ("span_m", self.span_m, LENGTH),
            ("mrp_forward_m", self.mrp_forward_m, OFFSET),
            ("mrp_up_m", self.mrp_up_m, OFFSET),
            ("main_gear_aft_m", self.main_gear_aft_m, OFFSET),
            ("main_gear_below_m", self.main_gear_below_m, LENGTH),
            ("nose_gear_forward_m", self.nose_gear_forward_m, OFFSET),
            ("nose_gear_below_m", self.nose_gear_below_m, LENGTH),
            ("mu_roll", self.mu_roll, (0.0, 2.0, false)),
            ("mu_brake", self.mu_brake, (0.0, 2.0, false)),
        ];
        for (name, v, (lo, hi, open)) in fields {
            if let Some(v) = v {
                check(name, v, lo, hi, open)?;
            }
        }
        Ok(())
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
    /// The database's default vehicle it was resolved with.
    pub defaults: VehicleDefaults,
}

impl Design {
    /// The design of `param` about the vehicle that `spec` resolves to
    /// with the database's defaults `defaults`.
    pub fn new(
        param: DesignParam,
        spec: &VehicleSpec,
        defaults: &VehicleDefaults,
    ) -> Result<Self, FieldError> {
        Ok(Design { param, base: spec.resolve(defaults)?, spec: spec.clone(), defaults: *defaults })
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
        self.param.set(&self.spec, p).resolve(&self.defaults)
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

    // The thesis' baseline (its section 5.1.1; gear from JSBSim's Shuttle),
    // the numbers the Shuttle database's default vehicle must carry.
    const M0: f64 = 85_230.0;
    const S0: f64 = 249.91;
    const CBAR0: f64 = 12.06;
    const SPAN0: f64 = 23.79;
    const IY0: f64 = 9.68e6;

    fn baseline() -> VehicleDefaults {
        VehicleDefaults {
            mass_kg: Some(M0),
            wing_area_m2: S0,
            cbar_m: CBAR0,
            span_m: SPAN0,
            iy_kgm2: Some(IY0),
            mrp_m: Some([-0.157, 0.635]),
            main_gear_m: Some([2.3368, 5.1308]),
            nose_gear_m: Some([17.907, 3.7592]),
            mu_roll: None,
            mu_brake: None,
            elevon: Some(SurfaceDefaults { travel_deg: [-40.0, 25.0], rate_degps: 15.0 }),
            bodyflap: Some(SurfaceDefaults { travel_deg: [-25.0, 25.0], rate_degps: 4.5 }),
        }
    }

    #[test]
    fn a_database_names_its_surfaces_or_they_keep_the_shuttles_names() {
        let file = |json: &str| serde_json::from_str::<VehicleDefaultsFile>(json).unwrap();
        let s = |name: &str| format!(r#"{{{name}"travel_deg": [-30, 30], "rate_degps": 20}}"#);
        // Neither named: no names, and the travel is read as before.
        let none = file(&format!(r#"{{"surfaces": {{"elevon": {}, "bodyflap": {}}}}}"#, s(""), s("")));
        assert_eq!(none.surface_names(), None);
        let d = none.with_reference(1.0, 1.0, 1.0);
        assert_eq!(d.elevon, Some(SurfaceDefaults { travel_deg: [-30.0, 30.0], rate_degps: 20.0 }));
        // One named: that one's name, the other's the Shuttle's.
        let one = file(&format!(
            r#"{{"surfaces": {{"elevon": {}, "bodyflap": {}}}}}"#,
            s(r#""name": "wing flaps", "#),
            s("")
        ));
        let n = one.surface_names().unwrap();
        assert_eq!((n.elevon.as_str(), n.bodyflap.as_str()), ("wing flaps", "body flap"));
        // A misspelt key is refused, not ignored.
        let bad = format!(r#"{{"surfaces": {{"elevon": {}}}}}"#, s(r#""nmae": "x", "#));
        assert!(serde_json::from_str::<VehicleDefaultsFile>(&bad).is_err());
        // The shipped databases: the HL-20 names its flaps, the Shuttle
        // database names nothing.
        let load = |f: &str| {
            let path = format!("{}/problems/aero/{f}", env!("CARGO_MANIFEST_DIR"));
            crate::model::aero::Tables::load(std::path::Path::new(&path)).unwrap()
        };
        let hl20 = load("hl20_subsonic.json").surface_names.unwrap();
        assert_eq!(
            (hl20.elevon.as_str(), hl20.bodyflap.as_str()),
            ("wing flaps (elevon)", "lower body flaps")
        );
        assert_eq!(load("shuttle_subsonic.json").surface_names, None);
    }

    #[test]
    fn the_shuttle_database_carries_the_thesis_baseline() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/problems/aero/shuttle_subsonic.json");
        let t = crate::model::aero::Tables::load(std::path::Path::new(path)).unwrap();
        assert_eq!(t.vehicle, baseline());
    }

    #[test]
    fn the_explicit_spec_resolves_to_the_same_vehicle() {
        let spec = VehicleSpec { mass_kg: Some(40e3), wing_area_m2: Some(120.0), ..Default::default() };
        let v = spec.resolve(&baseline()).unwrap();
        let back = v.spec();
        assert_eq!(back.resolve(&baseline()).unwrap(), v);
        assert_eq!(back.main_gear_below_m, Some(5.1308 * (120.0f64 / S0).sqrt()));
    }

    #[test]
    fn baseline_resolves_to_the_thesis_values() {
        let (v, sources) = VehicleSpec::default().resolve_traced(&baseline()).unwrap();
        assert_eq!(v.mass_kg, M0);
        assert_eq!(v.iy_kgm2, IY0);
        assert!((v.cbar_m - 12.06).abs() < 1e-12);
        assert_eq!(v.main_gear_m, [-2.3368, -5.1308]);
        assert_eq!(v.mrp_m, [-0.157, 0.635]);
        assert_eq!((v.mu_roll, v.mu_brake), (0.02, 0.3));
        let of = |f: &str| sources.iter().find(|(n, _)| *n == f).map(|s| s.1);
        assert_eq!(of("mass_kg"), Some(Source::Database));
        assert_eq!(of("cbar_m"), Some(Source::Database));
        assert!(matches!(of("mu_roll"), Some(Source::Default(_))));
        assert!(matches!(of("xld"), Some(Source::Default(_))));
    }

    #[test]
    fn scaling_laws_apply_from_the_database_and_overrides_win() {
        let spec =
            VehicleSpec { mass_kg: Some(M0 / 2.0), wing_area_m2: Some(4.0 * S0), ..Default::default() };
        let (v, sources) = spec.resolve_traced(&baseline()).unwrap();
        assert!((v.cbar_m - 2.0 * CBAR0).abs() < 1e-12);
        assert!((v.span_m - 2.0 * SPAN0).abs() < 1e-12);
        assert!((v.iy_kgm2 - IY0 * 0.5 * 4.0).abs() < 1e-3);
        assert!((v.main_gear_m[1] + 2.0 * 5.1308).abs() < 1e-12);
        let of = |f: &str| sources.iter().find(|(n, _)| *n == f).map(|s| s.1);
        assert_eq!(of("mass_kg"), Some(Source::Problem));
        assert!(matches!(of("cbar_m"), Some(Source::Scaled(_))));
        assert!(matches!(of("iy_kgm2"), Some(Source::Scaled(_))));
        let v = VehicleSpec { iy_kgm2: Some(1e6), cbar_m: Some(5.0), ..spec }.resolve(&baseline()).unwrap();
        assert_eq!((v.iy_kgm2, v.cbar_m), (1e6, 5.0));
        // Another database scales from its own reference, not the Shuttle's:
        // a vehicle of half the reference wing has 1/sqrt(2) of its chord.
        let other = VehicleDefaults { wing_area_m2: 26.6, cbar_m: 8.6, mass_kg: Some(8000.0), ..baseline() };
        let v = VehicleSpec { wing_area_m2: Some(13.3), ..Default::default() }.resolve(&other).unwrap();
        assert!((v.cbar_m - 8.6 / 2f64.sqrt()).abs() < 1e-12);
        assert!((v.iy_kgm2 - IY0 * 0.5).abs() < 1e-6);
    }

    #[test]
    fn a_field_neither_the_problem_nor_the_database_gives_names_both() {
        let bare = VehicleDefaults { main_gear_m: None, iy_kgm2: None, ..baseline() };
        let e = VehicleSpec::default().resolve(&bare).unwrap_err();
        assert_eq!(e.0, "iy_kgm2");
        assert!(e.1.contains("vehicle_defaults.Iy_kgm2"), "{}", e.1);
        let spec = VehicleSpec { iy_kgm2: Some(1e6), ..Default::default() };
        let e = spec.resolve(&bare).unwrap_err();
        assert_eq!(e.0, "main_gear_aft_m");
        assert!(e.1.contains("not set") && e.1.contains("main_gear_rel_cg_m.aft"), "{}", e.1);
        // Set in the problem, it needs no database value.
        let spec = VehicleSpec { main_gear_aft_m: Some(1.0), main_gear_below_m: Some(2.0), ..spec };
        assert!(spec.resolve(&bare).is_ok());
    }

    #[test]
    fn a_design_follows_the_scaling_laws_and_keeps_overrides() {
        // Independent route: resolving the spec at each value.
        for param in [DesignParam::WingArea, DesignParam::Mass, DesignParam::Xld] {
            let spec = VehicleSpec { mass_kg: Some(55e3), wing_area_m2: Some(200.0), ..Default::default() };
            let d = Design::new(param, &spec, &baseline()).unwrap();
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
        let d = Design::new(DesignParam::WingArea, &spec, &baseline()).unwrap();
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
            assert_eq!(spec.resolve(&baseline()).unwrap_err().0, field);
        }
    }
}
