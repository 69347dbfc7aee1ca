//! Aerodynamic coefficients: the tabulated `touchdown.aero/1` database
//! (Space-Shuttle-derived, see `problems/aero/README.md`) interpolated by
//! C2 splines, or an analytic polynomial model for tests and generic
//! vehicles. Both give `CL`, `CD`, `Cm` (about the moment reference point)
//! and `Cmq` as [`Jet`]s of Mach, angle of attack and the deflections.
//!
//! Below the tables' first Mach number the coefficients are held (the data
//! README's rule), blended in over [`MACH_HOLD_BAND`] so they stay C2.
//!
//! Units at this boundary: angles in radians (the tables are in degrees and
//! are converted here), Mach dimensionless. Sign conventions: positive
//! deflection is trailing edge down (more lift, nose-down moment).

use super::interp::{InterpError, Spline, SplineSet};
use super::jet::Jet;
use super::vehicle::{SurfaceNames, VehicleDefaults, VehicleDefaultsFile};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::path::Path;

/// Schema tag of the tabulated database.
pub const AERO_SCHEMA: &str = "touchdown.aero/1";

/// Why an aerodynamic database could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum AeroError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// File path.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The file is not valid JSON.
    #[error("{path}: invalid JSON: {source}")]
    Json {
        /// File path.
        path: String,
        /// Cause.
        source: serde_json::Error,
    },
    /// A structural problem, at a JSON path.
    #[error("{path}: {at}: {reason}")]
    Invalid {
        /// File path.
        path: String,
        /// JSON path inside the file.
        at: String,
        /// What is wrong.
        reason: String,
    },
}

/// Which grid edges an evaluation passed (inputs beyond a table's grid,
/// where the tables continue by their C2 extension).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Edges {
    /// Mach below the first breakpoint (expected on the ground roll).
    pub mach_low: bool,
    /// Mach above the last breakpoint.
    pub mach_high: bool,
    /// Angle of attack outside the table.
    pub alpha: bool,
    /// Elevon outside the table.
    pub elevon: bool,
    /// Body flap outside the table.
    pub bodyflap: bool,
}

impl Edges {
    /// Union of two edge records.
    pub fn union(self, o: Edges) -> Edges {
        Edges {
            mach_low: self.mach_low || o.mach_low,
            mach_high: self.mach_high || o.mach_high,
            alpha: self.alpha || o.alpha,
            elevon: self.elevon || o.elevon,
            bodyflap: self.bodyflap || o.bodyflap,
        }
    }

    /// True when an edge other than low Mach was touched.
    pub fn any_in_flight(&self) -> bool {
        self.mach_high || self.alpha || self.elevon || self.bodyflap
    }
}

impl std::fmt::Display for Edges {
    /// The edges touched, by name (`alpha, elevon`), or `none`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let names: Vec<&str> = [
            (self.mach_low, "low Mach"),
            (self.mach_high, "high Mach"),
            (self.alpha, "alpha"),
            (self.elevon, "elevon"),
            (self.bodyflap, "body flap"),
        ]
        .iter()
        .filter(|(on, _)| *on)
        .map(|(_, n)| *n)
        .collect();
        f.write_str(if names.is_empty() { "none" } else { "" })?;
        f.write_str(&names.join(", "))
    }
}

/// Aerodynamic coefficients at one flight condition.
#[derive(Debug, Clone, Copy)]
pub struct Coefficients<const N: usize> {
    /// Lift coefficient (before the lift factor XLD).
    pub cl: Jet<N>,
    /// Drag coefficient.
    pub cd: Jet<N>,
    /// Pitching-moment coefficient about the MRP.
    pub cm: Jet<N>,
    /// Pitch-damping derivative, per rad (multiplies `q cbar / (2 V)`).
    pub cmq: Jet<N>,
    /// Grid edges passed (inputs beyond a table's grid).
    pub edges: Edges,
    /// How far outside its data the evaluation reached: the largest
    /// distance of an input beyond its table's grid, as a fraction of that
    /// axis' span (0 inside the data).
    pub excursion: f64,
}

/// Uncertainty of an aerodynamic model: factors on the clean lift and drag,
/// an offset of the clean pitching moment, factors on the control
/// surfaces' and the ground effect's increments (all three coefficients
/// of each), and on the pitch damping. [`AeroFactors::NOMINAL`] is the
/// model itself.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AeroFactors {
    /// Factor on the clean CL.
    pub cl: f64,
    /// Factor on the clean CD.
    pub cd: f64,
    /// Offset of the clean Cm.
    pub cm_offset: f64,
    /// Factor on the elevon's increments.
    pub elevon: f64,
    /// Factor on the body flap's increments.
    pub bodyflap: f64,
    /// Factor on the ground effect's increments.
    pub ground_effect: f64,
    /// Factor on Cmq.
    pub cmq: f64,
}

impl AeroFactors {
    /// No uncertainty.
    pub const NOMINAL: AeroFactors = AeroFactors {
        cl: 1.0,
        cd: 1.0,
        cm_offset: 0.0,
        elevon: 1.0,
        bodyflap: 1.0,
        ground_effect: 1.0,
        cmq: 1.0,
    };
}

/// The flight condition the coefficients depend on.
#[derive(Debug, Clone, Copy)]
pub struct Condition<const N: usize> {
    /// Mach number.
    pub mach: Jet<N>,
    /// Angle of attack, rad.
    pub alpha: Jet<N>,
    /// Elevon, rad.
    pub elevon: Jet<N>,
    /// Body flap, rad.
    pub bodyflap: Jet<N>,
    /// Height over span for ground effect (`None`: out of ground effect).
    pub h_over_b: Option<Jet<N>>,
    /// Landing gear down (adds its drag increment).
    pub gear_down: bool,
}

/// Ground-effect increments (optional part of the database).
#[derive(Debug, Clone)]
pub struct GroundEffect {
    /// (elevon deg, alpha deg, h/b) tables of dCL, dCD, dCm.
    pub elevon: SplineSet<3>,
    /// (body flap deg, alpha deg, h/b) tables of dCL, dCD, dCm.
    pub bodyflap: SplineSet<3>,
}

/// Reference geometry of a database.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Reference {
    /// Reference area, m^2.
    pub area_m2: f64,
    /// Reference chord, m.
    pub chord_m: f64,
    /// Reference span, m.
    pub span_m: f64,
}

/// The tabulated database.
#[derive(Debug, Clone)]
pub struct Tables {
    /// Clean CL, CD, Cm over (Mach, alpha deg).
    pub clean: SplineSet<3>,
    /// Elevon increments over (Mach, alpha deg, elevon deg).
    pub elevon: SplineSet<3>,
    /// Body-flap increments over (Mach, alpha deg, body flap deg).
    pub bodyflap: SplineSet<3>,
    /// Cmq over Mach, or over (Mach, alpha deg) when the file gives it so.
    pub cmq: Spline,
    /// Gear-down drag increment.
    pub dcd_gear_down: f64,
    /// Ground-effect increments, when present.
    pub ground_effect: Option<GroundEffect>,
    /// Reference geometry.
    pub reference: Reference,
    /// The default vehicle of the file (`vehicle_defaults` with the
    /// reference geometry).
    pub vehicle: VehicleDefaults,
    /// The surfaces' names, when the file gives them.
    pub surface_names: Option<SurfaceNames>,
    /// Deflection coverage: (elevon min, max), (body flap min, max), deg.
    pub coverage_deg: [(f64, f64); 2],
}

/// One monomial `c * alpha^a * mach^m * elevon^e * bodyflap^b` (angles in
/// rad).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Monomial {
    /// Coefficient.
    pub c: f64,
    /// Power of alpha.
    #[serde(default)]
    pub alpha: u8,
    /// Power of Mach.
    #[serde(default)]
    pub mach: u8,
    /// Power of the elevon deflection.
    #[serde(default)]
    pub elevon: u8,
    /// Power of the body-flap deflection.
    #[serde(default)]
    pub bodyflap: u8,
}

/// An analytic aerodynamic model: each coefficient a sum of monomials.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Polynomial {
    /// Lift coefficient terms.
    pub cl: Vec<Monomial>,
    /// Drag coefficient terms.
    pub cd: Vec<Monomial>,
    /// Moment coefficient terms.
    pub cm: Vec<Monomial>,
    /// Pitch damping, per rad.
    pub cmq: f64,
    /// Reference geometry.
    pub reference: Reference,
    /// The default vehicle, as a database file's `vehicle_defaults`.
    #[serde(default)]
    pub vehicle_defaults: VehicleDefaultsFile,
}

/// An aerodynamic model.
#[derive(Debug, Clone)]
pub enum Aero {
    /// Interpolated tables.
    Tables(Box<Tables>),
    /// Analytic polynomial.
    Polynomial(Box<Polynomial>),
}

use super::DEG_PER_RAD;

fn sum_monomials<const N: usize>(terms: &[Monomial], c: &Condition<N>) -> Jet<N> {
    let mut out = Jet::constant(0.0);
    for t in terms {
        let mut p = Jet::constant(t.c);
        for (base, pow) in
            [(c.alpha, t.alpha), (c.mach, t.mach), (c.elevon, t.elevon), (c.bodyflap, t.bodyflap)]
        {
            for _ in 0..pow {
                p = p * base;
            }
        }
        out += p;
    }
    out
}

impl Aero {
    /// The default vehicle of the model, the reference of the scaling laws.
    pub fn vehicle_defaults(&self) -> VehicleDefaults {
        match self {
            Aero::Tables(t) => t.vehicle,
            Aero::Polynomial(p) => {
                let r = p.reference;
                p.vehicle_defaults.with_reference(r.area_m2, r.chord_m, r.span_m)
            }
        }
    }

    /// The surfaces' names, when the database gives them.
    pub fn surface_names(&self) -> Option<SurfaceNames> {
        match self {
            Aero::Tables(t) => t.surface_names.clone(),
            Aero::Polynomial(p) => p.vehicle_defaults.surface_names(),
        }
    }

    /// The deflections the data cover, deg: (elevon low, high), (body flap
    /// low, high); `None` for a polynomial model, which has no edges.
    pub fn surface_coverage_deg(&self) -> Option<[(f64, f64); 2]> {
        match self {
            Aero::Tables(t) => Some(t.coverage_deg),
            Aero::Polynomial(_) => None,
        }
    }

    /// Reference geometry of the model.
    pub fn reference(&self) -> Reference {
        match self {
            Aero::Tables(t) => t.reference,
            Aero::Polynomial(p) => p.reference,
        }
    }

    /// The flight envelope the data cover: angle of attack (rad, low and
    /// high) and the highest Mach number of the clean tables; `None` for a
    /// polynomial model, which has no edges.
    pub fn data_range(&self) -> Option<([f64; 2], f64)> {
        match self {
            Aero::Tables(t) => {
                let a = t.clean[0].breaks(1);
                Some(([a[0] * super::RAD_PER_DEG, a[a.len() - 1] * super::RAD_PER_DEG], t.mach_range().1))
            }
            Aero::Polynomial(_) => None,
        }
    }

    /// Coefficients at a flight condition.
    pub fn coefficients<const N: usize>(&self, c: &Condition<N>) -> Coefficients<N> {
        self.coefficients_with(c, None)
    }

    /// [`Aero::coefficients`] under the uncertainty `f` (none: the model
    /// itself, to the bit).
    pub fn coefficients_with<const N: usize>(
        &self,
        c: &Condition<N>,
        f: Option<&AeroFactors>,
    ) -> Coefficients<N> {
        match self {
            Aero::Polynomial(p) => {
                let mut out = Coefficients {
                    cl: sum_monomials(&p.cl, c),
                    cd: sum_monomials(&p.cd, c),
                    cm: sum_monomials(&p.cm, c),
                    cmq: Jet::constant(p.cmq),
                    edges: Edges::default(),
                    excursion: 0.0,
                };
                if let Some(f) = f {
                    out.cl = out.cl * f.cl;
                    out.cd = out.cd * f.cd;
                    out.cm = out.cm + f.cm_offset;
                    out.cmq = out.cmq * f.cmq;
                }
                out
            }
            Aero::Tables(t) => t.coefficients(c, f),
        }
    }

    /// The lift coefficient alone, the same to the bit as
    /// [`Aero::coefficients`]' `cl` at the same condition clear of the
    /// ground: the guess law searches alpha for a lift, and drag and
    /// pitching moment would cost twice as much again.
    pub fn lift<const N: usize>(&self, c: &Condition<N>) -> Jet<N> {
        match self {
            Aero::Polynomial(p) => sum_monomials(&p.cl, c),
            Aero::Tables(t) if c.h_over_b.is_none() => t.lift(c),
            Aero::Tables(t) => t.coefficients(c, None).cl,
        }
    }
}

/// Width of the Mach band above the table's first breakpoint over which the
/// low-Mach hold is blended in, so that the coefficients stay C2 in Mach.
pub const MACH_HOLD_BAND: f64 = 0.02;

/// `x` held at `lo` below it, identity above `lo + band`, and the C2 blend
/// `lo + band P(t)`, `P(t) = 6t^3 - 8t^4 + 3t^5`, in between (P is monotone
/// with P(0) = 0, P(1) = 1, P'(1) = 1 and vanishing second derivatives at
/// both ends). A hard clamp has a kink at `lo` that makes Newton's method
/// cycle when the ground roll slows through the table's lowest Mach number.
pub fn smooth_hold_low<const N: usize>(x: Jet<N>, lo: f64, band: f64) -> Jet<N> {
    if x.v <= lo {
        return Jet::constant(lo);
    }
    if x.v >= lo + band {
        return x;
    }
    let t = (x.v - lo) / band;
    let (t2, t3) = (t * t, t * t * t);
    let p = 6.0 * t3 - 8.0 * t3 * t + 3.0 * t3 * t2;
    let d1 = 18.0 * t2 - 32.0 * t3 + 15.0 * t2 * t2;
    let d2 = 36.0 * t - 96.0 * t2 + 60.0 * t3;
    x.chain(lo + band * p, d1, d2 / band)
}

/// How far the inputs `outside` (per axis, in the axis' unit) lie beyond a
/// table's grid on the listed axes, as a fraction of each axis' span.
fn excursion(s: &Spline, outside: &[f64; 3], axes: &[usize]) -> f64 {
    axes.iter()
        .map(|&a| {
            let b = s.breaks(a);
            outside[a].abs() / (b[b.len() - 1] - b[0])
        })
        .fold(0.0, f64::max)
}

/// 1 up to `top`, 0 from `top + w`, and between them `1 - S(t)` with the
/// quintic smoothstep `S(t) = 10t^3 - 15t^4 + 6t^5`, `t = (x - top) / w`: C2.
fn fade_above<const N: usize>(x: Jet<N>, top: f64, w: f64) -> Jet<N> {
    if x.v <= top {
        return Jet::constant(1.0);
    }
    if x.v >= top + w {
        return Jet::constant(0.0);
    }
    let t = (x.v - top) / w;
    let (t2, t3) = (t * t, t * t * t);
    let s = t3 * (10.0 - 15.0 * t + 6.0 * t2);
    let d1 = 30.0 * t2 * (1.0 - t) * (1.0 - t) / w;
    let d2 = 60.0 * t * (1.0 - t) * (1.0 - 2.0 * t) / (w * w);
    x.chain(1.0 - s, -d1, -d2)
}

impl Tables {
    /// The tables' inputs at a condition: the Mach number held below the
    /// first breakpoint ([`smooth_hold_low`]), then alpha, elevon and body
    /// flap in degrees; with the breakpoint.
    fn inputs<const N: usize>(&self, c: &Condition<N>) -> ([Jet<N>; 4], f64) {
        let mach_lo = self.clean[0].breaks(0)[0];
        let mach = smooth_hold_low(c.mach, mach_lo, MACH_HOLD_BAND);
        ([mach, c.alpha * DEG_PER_RAD, c.elevon * DEG_PER_RAD, c.bodyflap * DEG_PER_RAD], mach_lo)
    }

    /// [`Tables::coefficients`]' `cl` away from the ground: the three lift
    /// tables alone, at the same inputs, summed in the same order.
    fn lift<const N: usize>(&self, c: &Condition<N>) -> Jet<N> {
        let ([mach, alpha, de, db], _) = self.inputs(c);
        let (v, _) = self.clean[0].eval_jet(&[mach, alpha]);
        let (e, _) = self.elevon[0].eval_jet(&[mach, alpha, de]);
        let (b, _) = self.bodyflap[0].eval_jet(&[mach, alpha, db]);
        v + e + b
    }

    fn coefficients<const N: usize>(&self, c: &Condition<N>, f: Option<&AeroFactors>) -> Coefficients<N> {
        let ([mach, alpha, de, db], mach_lo) = self.inputs(c);
        let c = &Condition { mach, ..*c };
        // Below the lowest Mach the hold applies, so a Mach input outside
        // the grid lies above it.
        let mut edges = Edges { mach_low: c.mach.v <= mach_lo, ..Default::default() };
        let mut excess = 0.0_f64;
        let mut out = [Jet::constant(0.0); 3];
        let clean = self.clean.eval_jet(&[c.mach, alpha]);
        let elevon = self.elevon.eval_jet(&[c.mach, alpha, de]);
        let bodyflap = self.bodyflap.eval_jet(&[c.mach, alpha, db]);
        // The increments vanish at the top of their h/b grid (1.5); above
        // it they fade to zero over one grid interval, C2, rather than
        // continue. Below the lowest height (0.025) the table continues to
        // the runway, which the gear reaches at every touchdown: no
        // excursion is counted on that axis.
        let ground = match (&self.ground_effect, c.h_over_b) {
            (Some(ge), Some(hb)) => {
                let fade: [Jet<N>; 3] = std::array::from_fn(|k| {
                    let hs = ge.elevon[k].breaks(2);
                    fade_above(hb, hs[hs.len() - 1], hs[hs.len() - 1] - hs[hs.len() - 2])
                });
                fade.iter().any(|f| f.v > 0.0).then(|| {
                    (ge, fade, ge.elevon.eval_jet(&[de, alpha, hb]), ge.bodyflap.eval_jet(&[db, alpha, hb]))
                })
            }
            _ => None,
        };
        for k in 0..3 {
            let (v, o) = clean[k];
            excess = excess.max(excursion(&self.clean[k], &o, &[0, 1]));
            edges.mach_high |= o[0] > 0.0;
            edges.alpha |= o[1] != 0.0;
            let (e, oe) = elevon[k];
            excess = excess.max(excursion(&self.elevon[k], &oe, &[0, 1, 2]));
            edges.mach_high |= oe[0] > 0.0;
            edges.alpha |= oe[1] != 0.0;
            edges.elevon |= oe[2] != 0.0;
            let (b, ob) = bodyflap[k];
            excess = excess.max(excursion(&self.bodyflap[k], &ob, &[0, 1, 2]));
            edges.mach_high |= ob[0] > 0.0;
            edges.alpha |= ob[1] != 0.0;
            edges.bodyflap |= ob[2] != 0.0;
            out[k] = match f {
                None => v + e + b,
                Some(f) => {
                    let clean = [v * f.cl, v * f.cd, v + f.cm_offset][k];
                    clean + e * f.elevon + b * f.bodyflap
                }
            };
            // Each table fades at the top of its own h/b grid.
            if let Some((ge, fade, ie, ib)) = ground.as_ref() {
                if fade[k].v > 0.0 {
                    let ((ie, oie), (ib, oib)) = (ie[k], ib[k]);
                    excess = excess.max(excursion(&ge.elevon[k], &oie, &[0, 1]));
                    excess = excess.max(excursion(&ge.bodyflap[k], &oib, &[0, 1]));
                    let g = f.map_or(1.0, |f| f.ground_effect);
                    out[k] += (ie + ib) * fade[k] * g;
                }
            }
        }
        if c.gear_down {
            out[1] = out[1] + self.dcd_gear_down;
        }
        let (cmq, oq) = if self.cmq.dims() == 2 {
            self.cmq.eval_jet(&[c.mach, alpha])
        } else {
            self.cmq.eval_jet(&[c.mach])
        };
        edges.alpha |= self.cmq.dims() == 2 && oq[1] != 0.0;
        let cmq = f.map_or(cmq, |f| cmq * f.cmq);
        Coefficients { cl: out[0], cd: out[1], cm: out[2], cmq, edges, excursion: excess }
    }

    /// Loads and validates a `touchdown.aero/1` file (the tests' door: the
    /// program reads databases through its bounded reader, `io::read_text`,
    /// and [`Tables::parse`]).
    #[cfg(test)]
    pub(crate) fn load(path: &Path) -> Result<Tables, AeroError> {
        let text = std::fs::read_to_string(path)
            .map_err(|source| AeroError::Io { path: path.display().to_string(), source })?;
        Tables::parse(&text, path)
    }

    /// Parses and validates the text of a `touchdown.aero/1` file read
    /// from `path`.
    pub fn parse(text: &str, path: &Path) -> Result<Tables, AeroError> {
        let p = path.display().to_string();
        let v: Value =
            serde_json::from_str(text).map_err(|source| AeroError::Json { path: p.clone(), source })?;
        Tables::from_json(&v).map_err(|(at, reason)| AeroError::Invalid { path: p, at, reason })
    }

    /// Builds the database from parsed JSON; errors carry (JSON path, reason).
    pub fn from_json(v: &Value) -> Result<Tables, (String, String)> {
        let schema = v.get("schema").and_then(Value::as_str).unwrap_or("");
        if schema != AERO_SCHEMA {
            return Err(("$.schema".into(), format!("expected \"{AERO_SCHEMA}\", found {schema:?}")));
        }
        let tables = v.get("tables").ok_or(("$.tables".to_string(), "missing".to_string()))?;
        let get = |name: &str, axes: &[&str]| table(tables, name, axes);
        let num = |at: &str, x: Option<&Value>| -> Result<f64, (String, String)> {
            x.and_then(Value::as_f64)
                .filter(|f| f.is_finite() && *f > 0.0)
                .ok_or((at.to_string(), "expected a positive number".to_string()))
        };
        let r = v.get("reference");
        let reference = Reference {
            area_m2: num("$.reference.S_ref_m2", r.and_then(|r| r.get("S_ref_m2")))?,
            chord_m: num("$.reference.cbar_m", r.and_then(|r| r.get("cbar_m")))?,
            span_m: num("$.reference.span_m", r.and_then(|r| r.get("span_m")))?,
        };
        let defaults_file = match v.get("vehicle_defaults") {
            None => VehicleDefaultsFile::default(),
            Some(d) => serde_path_to_error::deserialize(d).map_err(|e| {
                let inner = e.path().to_string();
                let at = if inner == "." {
                    "$.vehicle_defaults".into()
                } else {
                    format!("$.vehicle_defaults.{inner}")
                };
                (at, e.into_inner().to_string())
            })?,
        };
        let vehicle = defaults_file.with_reference(reference.area_m2, reference.chord_m, reference.span_m);
        let surface_names = defaults_file.surface_names();
        let ma = ["mach", "alpha_deg"];
        let clean = SplineSet::new([get("CL", &ma)?, get("CD", &ma)?, get("Cm", &ma)?]);
        let me = ["mach", "alpha_deg", "elevon_deg"];
        let elevon =
            SplineSet::new([get("dCL_elevon", &me)?, get("dCD_elevon", &me)?, get("dCm_elevon", &me)?]);
        let mb = ["mach", "alpha_deg", "bodyflap_deg"];
        let bodyflap =
            SplineSet::new([get("dCL_bodyflap", &mb)?, get("dCD_bodyflap", &mb)?, get("dCm_bodyflap", &mb)?]);
        // Pitch damping over Mach (the Shuttle's constant) or over Mach and
        // alpha (a lifting body's, tabulated against alpha).
        let cmq_axes: &[&str] = match tables.get("Cmq").and_then(|t| t.get("axes")).and_then(Value::as_array)
        {
            Some(a) if a.len() == 2 => &["mach", "alpha_deg"],
            _ => &["mach"],
        };
        let cmq = get("Cmq", cmq_axes)?;
        let dcd_gear_down = match tables.get("dCD_gear_down") {
            None => 0.0,
            Some(x) => x
                .as_f64()
                .filter(|f| f.is_finite())
                .ok_or(("$.tables.dCD_gear_down".to_string(), "expected a number".to_string()))?,
        };
        let ground_effect = if tables.get("dCL_ground_effect_elevon").is_some() {
            let ge = ["elevon_deg", "alpha_deg", "h_over_b"];
            let gb = ["bodyflap_deg", "alpha_deg", "h_over_b"];
            Some(GroundEffect {
                elevon: SplineSet::new([
                    get("dCL_ground_effect_elevon", &ge)?,
                    get("dCD_ground_effect_elevon", &ge)?,
                    get("dCm_ground_effect_elevon", &ge)?,
                ]),
                bodyflap: SplineSet::new([
                    get("dCL_ground_effect_bodyflap", &gb)?,
                    get("dCD_ground_effect_bodyflap", &gb)?,
                    get("dCm_ground_effect_bodyflap", &gb)?,
                ]),
            })
        } else {
            None
        };
        let range = |s: &Spline, axis: usize| {
            let b = s.breaks(axis);
            (b[0], b[b.len() - 1])
        };
        let coverage_deg = [range(&elevon[0], 2), range(&bodyflap[0], 2)];
        Ok(Tables {
            clean,
            elevon,
            bodyflap,
            cmq,
            dcd_gear_down,
            ground_effect,
            reference,
            vehicle,
            coverage_deg,
            surface_names,
        })
    }

    /// Mach range of the clean tables.
    pub fn mach_range(&self) -> (f64, f64) {
        let b = self.clean[0].breaks(0);
        (b[0], b[b.len() - 1])
    }
}

/// Reads one table: checks the axis names, breakpoints and nested shape.
fn table(tables: &Value, name: &str, axes: &[&str]) -> Result<Spline, (String, String)> {
    let at = format!("$.tables.{name}");
    let t = tables.get(name).ok_or((at.clone(), "missing table".to_string()))?;
    let names: Vec<&str> = t
        .get("axes")
        .and_then(Value::as_array)
        .map(|a| a.iter().filter_map(Value::as_str).collect())
        .unwrap_or_default();
    if names != axes {
        return Err((format!("{at}.axes"), format!("expected {axes:?}, found {names:?}")));
    }
    let mut breaks = Vec::new();
    for a in axes {
        let list = t
            .get(*a)
            .and_then(Value::as_array)
            .ok_or((format!("{at}.{a}"), "missing breakpoint list".to_string()))?;
        let mut b = Vec::with_capacity(list.len());
        for (i, x) in list.iter().enumerate() {
            let f = x
                .as_f64()
                .filter(|f| f.is_finite() && f.abs() <= MAX_MAGNITUDE)
                .ok_or((format!("{at}.{a}[{i}]"), implausible()))?;
            if i > 0 && f <= b[i - 1] {
                return Err((
                    format!("{at}.{a}[{i}]"),
                    format!("breakpoints must increase ({} then {f})", b[i - 1]),
                ));
            }
            b.push(f);
        }
        breaks.push(b);
    }
    let mut flat = Vec::new();
    flatten(t.get("values").unwrap_or(&Value::Null), &breaks, 0, &format!("{at}.values"), &mut flat)?;
    let refs: Vec<&[f64]> = breaks.iter().map(Vec::as_slice).collect();
    Spline::new(&refs, &flat).map_err(|e: InterpError| (at, e.to_string()))
}

/// The largest magnitude a table value or breakpoint may have: angles are
/// in degrees, Mach and height ratios are O(1), and the coefficients and
/// their per-radian derivatives of a winged vehicle are O(1) to O(10) (the
/// shipped database's largest is Cmq = -6.2). A value beyond it is a typo
/// or a unit slip, refused before it reaches the model.
const MAX_MAGNITUDE: f64 = 1e3;

fn implausible() -> String {
    format!("expected a finite number of magnitude at most {MAX_MAGNITUDE}")
}

fn flatten(
    v: &Value,
    breaks: &[Vec<f64>],
    depth: usize,
    at: &str,
    out: &mut Vec<f64>,
) -> Result<(), (String, String)> {
    if depth == breaks.len() {
        let f = v
            .as_f64()
            .filter(|f| f.is_finite() && f.abs() <= MAX_MAGNITUDE)
            .ok_or((at.to_string(), implausible()))?;
        out.push(f);
        return Ok(());
    }
    let list = v.as_array().ok_or((at.to_string(), "expected an array".to_string()))?;
    if list.len() != breaks[depth].len() {
        return Err((
            at.to_string(),
            format!("has {} entries, axis {depth} has {}", list.len(), breaks[depth].len()),
        ));
    }
    for (i, x) in list.iter().enumerate() {
        flatten(x, breaks, depth + 1, &format!("{at}[{i}]"), out)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load() -> Tables {
        Tables::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/aero/shuttle_subsonic.json")))
            .unwrap()
    }

    /// Each factor scales (or the offset shifts) its own part of the
    /// coefficients and nothing else: the nominal factors are the database
    /// to the bit, and a factor's effect is linear in it (twice the step,
    /// twice the change), which the database's own values give with no
    /// other route to the parts.
    #[test]
    fn uncertainty_factors_scale_their_own_part_linearly() {
        let aero = Aero::Tables(Box::new(load()));
        let c = Jet::<0>::constant;
        let d = 1f64.to_radians();
        let cond = Condition {
            mach: c(0.5),
            alpha: c(8.0 * d),
            elevon: c(5.0 * d),
            bodyflap: c(-4.0 * d),
            h_over_b: Some(c(0.4)),
            gear_down: true,
        };
        let at = |f: Option<&AeroFactors>| {
            let k = aero.coefficients_with(&cond, f);
            [k.cl.v, k.cd.v, k.cm.v, k.cmq.v]
        };
        let base = at(None);
        assert_eq!(at(Some(&AeroFactors::NOMINAL)), base);
        let set = |which: usize, v: f64| {
            let mut f = AeroFactors::NOMINAL;
            match which {
                0 => f.cl = v,
                1 => f.cd = v,
                2 => f.cm_offset = v - 1.0,
                3 => f.elevon = v,
                4 => f.bodyflap = v,
                5 => f.ground_effect = v,
                _ => f.cmq = v,
            }
            f
        };
        // Which coefficients each factor may move.
        let moves = [
            [true, false, false, false],
            [false, true, false, false],
            [false, false, true, false],
            [true, true, true, false],
            [true, true, true, false],
            [true, true, true, false],
            [false, false, false, true],
        ];
        for (which, mv) in moves.iter().enumerate() {
            let one = at(Some(&set(which, 1.1)));
            let two = at(Some(&set(which, 1.2)));
            let mut moved = false;
            for k in 0..4 {
                let (d1, d2) = (one[k] - base[k], two[k] - base[k]);
                if !mv[k] {
                    assert_eq!(d1, 0.0, "factor {which} moved coefficient {k}");
                }
                assert!(
                    (d2 - 2.0 * d1).abs() <= 1e-12 * (1.0 + base[k].abs()),
                    "factor {which}, coefficient {k}: {d1} {d2}"
                );
                moved |= d1 != 0.0;
            }
            assert!(moved, "factor {which} moved nothing");
        }
        // The moment's offset is exactly its value.
        assert!((at(Some(&set(2, 1.1)))[2] - base[2] - 0.1).abs() < 1e-15);
    }

    #[test]
    fn absurd_table_values_are_refused_with_their_path() {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/problems/aero/shuttle_subsonic.json"
        ))
        .unwrap();
        let v: Value = serde_json::from_str(&text).unwrap();
        let mut bad = v.clone();
        bad["tables"]["CD"]["values"][0][0] = serde_json::json!(3e7);
        let (at, reason) = Tables::from_json(&bad).err().unwrap();
        assert_eq!(at, "$.tables.CD.values[0][0]");
        assert!(reason.contains("magnitude"), "{reason}");
        let mut bad = v.clone();
        bad["tables"]["CL"]["alpha_deg"][0] = serde_json::json!(-1e9);
        assert_eq!(Tables::from_json(&bad).err().unwrap().0, "$.tables.CL.alpha_deg[0]");
        assert!(Tables::from_json(&v).is_ok());
    }

    /// The HL-20's polynomials as NASA TM-4302 prints them (alpha in deg,
    /// ascending powers), written out here independently of the sampling
    /// script `problems/aero/hl20_subsonic.py`.
    fn tm4302(c: &[f64], a: f64, step: i32) -> f64 {
        c.iter().enumerate().map(|(i, ci)| ci * a.powi(step * i as i32)).sum()
    }

    #[test]
    fn hl20_database_reproduces_the_memo_s_polynomials_between_its_samples() {
        let t =
            Tables::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/aero/hl20_subsonic.json")))
                .unwrap();
        assert!(t.ground_effect.is_none());
        assert_eq!(t.coverage_deg, [(-30.0, 30.0), (0.0, 60.0)]);
        let cn0 = [-9.025e-2, 4.070e-2, 3.094e-5, 1.564e-5, -1.386e-6, 2.545e-8, -1.189e-10];
        let cm0 = [2.632e-2, -2.226e-3, -1.859e-5, 6.001e-7, 1.828e-7, -9.733e-9, 1.710e-10];
        let ca0 = [7.362e-2, -2.560e-4, -2.208e-4, -2.262e-6, 2.966e-7, -3.640e-9, 9.388e-12];
        let cn_de = [5.140e-3, 3.683e-5, -6.092e-6, 2.818e-9, -2.459e-9];
        let cm_de = [-1.903e-3, -1.593e-5, 2.611e-6, 5.116e-8, -1.626e-9];
        let ca_de = [-1.854e-4, 2.830e-6, -6.966e-7, 1.323e-7, -2.758e-9];
        let cn_bf = [3.779e-3, -7.017e-7, 1.400e-10];
        let cm_bf = [-9.896e-4, -1.494e-9, 6.303e-11];
        let ca_bf = [1.310e-4, 1.565e-6, -1.542e-9];
        let aero = Aero::Tables(Box::new(t));
        // Off the 1-deg alpha grid, at Mach numbers the memo never varies,
        // with both surfaces deflected.
        for &(mach, a, de, bf) in &[
            (0.2, -7.3, -25.0, 0.0),
            (0.5, 3.7, 5.5, 16.4),
            (0.7, 12.45, 12.0, 41.0),
            (0.9, 27.9, -3.0, 60.0),
        ] {
            let cn = tm4302(&cn0, a, 1) + tm4302(&cn_de, a, 1) * de + tm4302(&cn_bf, a, 2) * bf;
            let ca = tm4302(&ca0, a, 1) + tm4302(&ca_de, a, 1) * de + tm4302(&ca_bf, a, 2) * bf;
            let cm = tm4302(&cm0, a, 1) + tm4302(&cm_de, a, 1) * de + tm4302(&cm_bf, a, 2) * bf;
            let r = a.to_radians();
            let (cl, cd) = (cn * r.cos() - ca * r.sin(), cn * r.sin() + ca * r.cos());
            let c = aero.coefficients::<0>(&Condition {
                mach: mach.into(),
                alpha: r.into(),
                elevon: de.to_radians().into(),
                bodyflap: bf.to_radians().into(),
                h_over_b: None,
                gear_down: false,
            });
            for (name, got, want) in [("CL", c.cl.v, cl), ("CD", c.cd.v, cd), ("Cm", c.cm.v, cm)] {
                assert!((got - want).abs() < 2e-6, "{name} at M {mach}, alpha {a}: {got} vs {want}");
            }
            assert!(!c.edges.any_in_flight(), "{:?}", c.edges);
        }
        // The memo's Cmq table, at its own entries (per rad).
        for (a, want) in [(0.0, -0.203), (10.0, -0.116), (14.0, -0.176), (20.0, -0.252), (25.0, -0.571)] {
            let c = aero.coefficients::<0>(&Condition {
                mach: 0.4.into(),
                alpha: f64::to_radians(a).into(),
                elevon: 0.0.into(),
                bodyflap: 0.0.into(),
                h_over_b: None,
                gear_down: false,
            });
            assert!((c.cmq.v - want).abs() < 1e-12, "Cmq at {a}: {}", c.cmq.v);
        }
    }

    #[test]
    fn a_pitch_damping_table_over_alpha_has_exact_derivatives_in_alpha() {
        let t =
            Tables::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/problems/aero/hl20_subsonic.json")))
                .unwrap();
        let aero = Aero::Tables(Box::new(t));
        let at = |a: f64| {
            let c = aero.coefficients::<1>(&Condition {
                mach: 0.4.into(),
                alpha: Jet::variable(a, 0),
                elevon: 0.0.into(),
                bodyflap: 0.0.into(),
                h_over_b: None,
                gear_down: false,
            });
            c.cmq
        };
        for a in [0.05, 0.19, 0.33] {
            let h = 1e-6;
            let fd = (at(a + h).v - at(a - h).v) / (2.0 * h);
            let fd2 = (at(a + h).g[0] - at(a - h).g[0]) / (2.0 * h);
            let j = at(a);
            assert!(j.g[0].abs() > 1e-3, "Cmq varies with alpha");
            assert!((j.g[0] - fd).abs() < 1e-6 * fd.abs().max(1.0), "{a}: {} vs {fd}", j.g[0]);
            assert!((j.h[0][0] - fd2).abs() < 1e-4 * fd2.abs().max(1.0), "{a}: {} vs {fd2}", j.h[0][0]);
        }
    }

    #[test]
    fn shuttle_database_loads_and_matches_its_readme_sanity_figures() {
        let t = load();
        assert!(t.ground_effect.is_some());
        // L/D max about 4.57 at Mach 0.3 (untrimmed, deflections 0).
        let aero = Aero::Tables(Box::new(t));
        let mut best = 0.0f64;
        for k in 0..=250 {
            let alpha = (k as f64 * 0.1).to_radians();
            let c = aero.coefficients::<0>(&Condition {
                mach: 0.3.into(),
                alpha: alpha.into(),
                elevon: 0.0.into(),
                bodyflap: 0.0.into(),
                h_over_b: None,
                gear_down: false,
            });
            best = best.max(c.cl.v / c.cd.v);
        }
        assert!((best - 4.57).abs() < 0.1, "L/D max {best}");
    }

    #[test]
    fn tables_match_scipy_golden_values() {
        let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/golden/splines.json"))
            .unwrap();
        let golden: Value = serde_json::from_str(&text).unwrap();
        let file: Value = serde_json::from_str(
            &std::fs::read_to_string(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/problems/aero/shuttle_subsonic.json"
            ))
            .unwrap(),
        )
        .unwrap();
        let cases = golden["cases"].as_array().unwrap();
        assert!(cases.len() >= 50);
        for case in cases {
            let name = case["table"].as_str().unwrap();
            let axes: Vec<&str> = file["tables"][name]["axes"]
                .as_array()
                .unwrap()
                .iter()
                .map(|a| a.as_str().unwrap())
                .collect();
            let s = table(&file["tables"], name, &axes).unwrap();
            let p: Vec<f64> = case["point"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            let e = s.eval(&p);
            let want = case["value"].as_f64().unwrap();
            assert!((e.value - want).abs() < 1e-12, "{name} {p:?}: {} vs {want}", e.value);
            for i in 0..p.len() {
                let g = case["grad"][i].as_f64().unwrap();
                assert!((e.grad[i] - g).abs() < 1e-12 * g.abs().max(1.0), "{name} grad {i}");
                for j in 0..p.len() {
                    let h = case["hess"][i][j].as_f64().unwrap();
                    assert!((e.hess[i][j] - h).abs() < 1e-11 * h.abs().max(1.0), "{name} hess {i}{j}");
                }
            }
        }
    }

    /// Every table of the database, by name.
    fn all_tables(t: &Tables) -> Vec<(&'static str, &Spline)> {
        let mut v: Vec<(&'static str, &Spline)> = vec![
            ("CL", &t.clean[0]),
            ("CD", &t.clean[1]),
            ("Cm", &t.clean[2]),
            ("dCL_elevon", &t.elevon[0]),
            ("dCD_elevon", &t.elevon[1]),
            ("dCm_elevon", &t.elevon[2]),
            ("dCL_bodyflap", &t.bodyflap[0]),
            ("dCD_bodyflap", &t.bodyflap[1]),
            ("dCm_bodyflap", &t.bodyflap[2]),
            ("Cmq", &t.cmq),
        ];
        let ge = t.ground_effect.as_ref().unwrap();
        for (k, n) in ["dCL", "dCD", "dCm"].iter().enumerate() {
            v.push((n, &ge.elevon[k]));
            v.push((n, &ge.bodyflap[k]));
        }
        v
    }

    #[test]
    fn every_table_has_exact_derivatives_across_every_edge() {
        let t = load();
        let mut checked = 0;
        for (name, s) in all_tables(&t) {
            let d = s.dims();
            let mid: Vec<f64> = (0..d)
                .map(|a| {
                    let b = s.breaks(a);
                    0.37 * b[0] + 0.63 * b[b.len() - 1]
                })
                .collect();
            for axis in 0..d {
                let b = s.breaks(axis);
                let span = b[b.len() - 1] - b[0];
                for edge in [b[0], b[b.len() - 1]] {
                    for off in [-1e-3, -1e-6, 1e-6, 1e-3] {
                        let mut p = [0.0; 3];
                        p[..d].copy_from_slice(&mid);
                        p[axis] = edge + off * span;
                        let e = s.eval(&p);
                        for i in 0..d {
                            let h = 1e-6 * (s.breaks(i)[s.breaks(i).len() - 1] - s.breaks(i)[0]);
                            let (mut pp, mut pm) = (p, p);
                            pp[i] += h;
                            pm[i] -= h;
                            let (ep, em) = (s.eval(&pp), s.eval(&pm));
                            let fd = (ep.value - em.value) / (2.0 * h);
                            let scale = e.grad[i].abs().max(e.value.abs() / span).max(1e-6);
                            assert!(
                                (e.grad[i] - fd).abs() <= 1e-6 * scale,
                                "{name}: d/dx{i} at {p:?}: {} vs {fd}",
                                e.grad[i]
                            );
                            for j in 0..d {
                                let fd2 = (ep.grad[j] - em.grad[j]) / (2.0 * h);
                                let sc = e.hess[i][j].abs().max(scale / span).max(1e-6);
                                assert!(
                                    (e.hess[i][j] - fd2).abs() <= 1e-4 * sc,
                                    "{name}: d2/dx{i}dx{j} at {p:?}: {} vs {fd2}",
                                    e.hess[i][j]
                                );
                            }
                        }
                        checked += 1;
                    }
                }
            }
        }
        // Cmq (1 axis), CL/CD/Cm (2), six deflection and six ground-effect
        // increments (3 each); 2 edges and 4 offsets per axis.
        assert_eq!(checked, 8 * (1 + 3 * 2 + 6 * 3 + 6 * 3));
    }

    #[test]
    fn the_coefficients_continue_beyond_the_limits_and_report_how_far() {
        let aero = Aero::Tables(Box::new(load()));
        let at = |mach: f64, alpha_deg: f64, de_deg: f64| {
            aero.coefficients::<1>(&Condition {
                mach: Jet::constant(mach),
                alpha: Jet::variable(alpha_deg.to_radians(), 0),
                elevon: Jet::constant(de_deg.to_radians()),
                bodyflap: Jet::constant(0.0),
                h_over_b: None,
                gear_down: false,
            })
        };
        let inside = at(0.5, 24.0, 0.0);
        assert!(!inside.edges.any_in_flight() && inside.excursion == 0.0);
        // 1 deg beyond alpha 25: the lift slope does not drop to zero.
        let out = at(0.5, 26.0, 0.0);
        assert!(out.edges.alpha && !out.edges.elevon);
        assert!(out.cl.g[0] > 0.5 * inside.cl.g[0], "{} vs {}", out.cl.g[0], inside.cl.g[0]);
        assert!((out.excursion - 1.0 / 35.0).abs() < 1e-12, "{}", out.excursion);
        assert!(at(0.99, 10.0, 21.0).edges.mach_high && at(0.99, 10.0, 21.0).edges.elevon);
    }

    #[test]
    fn the_lift_alone_is_the_coefficients_lift_to_the_bit() {
        // Conditions inside the data, in the low-Mach band, beyond alpha
        // and the elevon's range; with one slot (the guess law's alpha
        // search) and without.
        let aero = Aero::Tables(Box::new(load()));
        for (mach, alpha, de, db) in
            [(0.5, 8.0, -5.0, 3.0), (0.205, 14.0, 2.0, -10.0), (0.9, 27.0, 22.0, 0.0)]
        {
            let c = Condition {
                mach: Jet::<1>::constant(mach),
                alpha: Jet::variable(f64::to_radians(alpha), 0),
                elevon: Jet::constant(f64::to_radians(de)),
                bodyflap: Jet::constant(f64::to_radians(db)),
                h_over_b: None,
                gear_down: true,
            };
            let (lift, full) = (aero.lift(&c), aero.coefficients(&c).cl);
            assert_eq!((lift.v.to_bits(), lift.g[0].to_bits()), (full.v.to_bits(), full.g[0].to_bits()));
            assert_eq!(lift.h[0][0].to_bits(), full.h[0][0].to_bits(), "at {mach} {alpha}");
            let plain = Condition {
                mach: Jet::<0>::constant(mach),
                alpha: Jet::constant(c.alpha.v),
                elevon: Jet::constant(c.elevon.v),
                bodyflap: Jet::constant(c.bodyflap.v),
                h_over_b: None,
                gear_down: false,
            };
            assert_eq!(aero.lift(&plain).v.to_bits(), aero.coefficients(&plain).cl.v.to_bits());
        }
    }

    #[test]
    fn smooth_low_mach_hold_is_c2_and_exact_outside_its_band() {
        let f = |x: f64| smooth_hold_low(Jet::<1>::variable(x, 0), 0.25, 0.02);
        assert_eq!(f(0.1).v, 0.25);
        assert_eq!(f(0.3).v, 0.3);
        assert_eq!(f(0.25).v, 0.25);
        let h = 1e-6;
        for x in [0.2501, 0.255, 0.26, 0.265, 0.2699] {
            let (p, m, j) = (f(x + h), f(x - h), f(x));
            assert!((j.g[0] - (p.v - m.v) / (2.0 * h)).abs() < 1e-6, "slope at {x}");
            assert!(
                (j.h[0][0] - (p.g[0] - m.g[0]) / (2.0 * h)).abs() < 1e-3 * j.h[0][0].abs().max(1.0),
                "curvature at {x}"
            );
        }
        // Continuous slope and curvature at both ends of the band.
        assert!(f(0.25 + 1e-9).g[0] < 1e-6 && (f(0.27 - 1e-9).g[0] - 1.0).abs() < 1e-6);
    }

    #[test]
    fn validation_names_the_table_and_index() {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/problems/aero/shuttle_subsonic.json"
        ))
        .unwrap();
        let mut v: Value = serde_json::from_str(&text).unwrap();
        v["tables"]["CD"]["alpha_deg"][3] = Value::from(-100.0);
        let (at, reason) = Tables::from_json(&v).unwrap_err();
        assert_eq!(at, "$.tables.CD.alpha_deg[3]");
        assert!(reason.contains("increase"), "{reason}");

        let mut v: Value = serde_json::from_str(&text).unwrap();
        v["tables"]["dCm_elevon"]["values"][2][1].as_array_mut().unwrap().pop();
        let (at, reason) = Tables::from_json(&v).unwrap_err();
        assert_eq!(at, "$.tables.dCm_elevon.values[2][1]");
        assert!(reason.contains("axis 2"), "{reason}");

        let mut v: Value = serde_json::from_str(&text).unwrap();
        v["tables"]["CL"]["values"][0][0] = Value::from("NaN");
        assert_eq!(Tables::from_json(&v).unwrap_err().0, "$.tables.CL.values[0][0]");
    }
}
