//! The problem file's `dispersions` section: the distribution of every
//! dispersed quantity of a world (`docs/problem-file.md`, "dispersions"),
//! its defaults with their sources, and its validation. The draws
//! themselves are `crate::dispersion`'s.

use serde::{Deserialize, Serialize};

/// One quantity's distribution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Dist {
    /// Always this value.
    Fixed(f64),
    /// Uniform between the bounds.
    Uniform([f64; 2]),
    /// Normal, optionally truncated at `truncate` standard deviations.
    Normal(Normal),
}

/// A normal distribution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Normal {
    /// Standard deviation.
    pub sigma: f64,
    /// Mean (0 by default).
    #[serde(default)]
    pub mean: f64,
    /// Truncation, in standard deviations (3 by default; `null`: none).
    #[serde(default = "Normal::default_truncate")]
    pub truncate: Option<f64>,
}

impl Normal {
    fn default_truncate() -> Option<f64> {
        Some(3.0)
    }
}

/// `N(0, sigma)` truncated at 3 sigma.
const fn normal(sigma: f64) -> Dist {
    Dist::Normal(Normal { sigma, mean: 0.0, truncate: Some(3.0) })
}

/// Off.
const OFF: Dist = Dist::Fixed(0.0);

/// The continuous turbulence's severity (MIL-F-8785C: the wind at 20 ft
/// of 15, 30 and 45 kt below 1000 ft; the exceedance probabilities 1e-2,
/// 1e-3 and 1e-5 above 2000 ft).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Turbulence {
    /// No turbulence.
    None,
    /// Light.
    #[default]
    Light,
    /// Moderate.
    Moderate,
    /// Severe.
    Severe,
}

/// Which set the section's absent fields come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Base {
    /// The default set (`docs/problem-file.md`, "dispersions").
    #[default]
    Default,
    /// Nothing dispersed: the nominal world.
    None,
}

/// The aerodynamic uncertainty's distributions: relative on factors
/// (`CL (1 + draw)`), absolute on the moment's offset.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AeroDispersions {
    /// Relative error of the clean CL.
    pub cl: Option<Dist>,
    /// Relative error of the clean CD.
    pub cd: Option<Dist>,
    /// Offset of the clean Cm.
    pub cm: Option<Dist>,
    /// Relative error of the elevon's increments.
    pub elevon: Option<Dist>,
    /// Relative error of the body flap's increments.
    pub bodyflap: Option<Dist>,
    /// Relative error of the ground effect's increments.
    pub ground_effect: Option<Dist>,
    /// Relative error of the pitch damping Cmq.
    pub cmq: Option<Dist>,
}

/// The state at the glide's start: offsets from the plan's.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EntryDispersions {
    /// Downrange, m (positive: nearer the runway).
    pub downrange_m: Option<Dist>,
    /// Altitude, m.
    pub altitude_m: Option<Dist>,
    /// Relative error of the speed.
    pub speed: Option<Dist>,
    /// Flight-path angle, deg.
    pub gamma_deg: Option<Dist>,
    /// Angle of attack, deg (the pitch moves with it and with gamma).
    pub alpha_deg: Option<Dist>,
    /// Pitch rate, deg/s.
    pub q_degps: Option<Dist>,
}

/// The `dispersions` section as written: each absent field from `base`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DispersionSpec {
    /// The set absent fields come from.
    #[serde(default)]
    pub base: Base,
    /// Steady headwind added to the problem's at its reference height, m/s.
    pub headwind_mps: Option<Dist>,
    /// The log shear profile's roughness length, m; a world without a
    /// shear in its problem gets the log profile with this roughness.
    pub shear_roughness_m: Option<Dist>,
    /// Continuous turbulence (Dryden, MIL-F-8785C).
    pub turbulence: Option<Turbulence>,
    /// The air's temperature offset from the ISA, K.
    pub temperature_offset_k: Option<Dist>,
    /// Relative error of the mass.
    pub mass: Option<Dist>,
    /// Relative error of the pitch inertia.
    pub iy: Option<Dist>,
    /// The CG's offset forward, m (the moment reference moves aft by it).
    pub cg_forward_m: Option<Dist>,
    /// Relative error of the rolling and braking friction coefficients.
    pub friction: Option<Dist>,
    /// Aerodynamics.
    #[serde(default)]
    pub aero: AeroDispersions,
    /// The state at the glide's start.
    #[serde(default)]
    pub entry: EntryDispersions,
    /// How much tighter than the problem's limits the plan that is flown
    /// is solved (the margin the tracker has to the limits it is judged
    /// by).
    #[serde(default)]
    pub plan_margins: PlanMargins,
    /// Flights per assessment when none is asked for on the command line,
    /// and per case of a sweep (default [`DEFAULT_SAMPLES`]).
    pub samples: Option<u64>,
    /// The samples' seed, likewise (default 1).
    pub seed: Option<u64>,
}

/// Flights per assessment when neither the command line nor the problem
/// says.
pub const DEFAULT_SAMPLES: u64 = 1000;

/// The most samples one assessment may ask for: every sample's record is
/// kept.
pub const MAX_SAMPLES: u64 = 1_000_000;

/// The plan's margins to the limits: the plan flown under dispersions is
/// the solution of the problem with each limit moved inward by its margin;
/// the flights are judged by the problem's own limits. A plan that rides
/// a limit (an optimum does) leaves a tracker nothing to work in.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlanMargins {
    /// Off both ends of the angle-of-attack range, deg.
    pub alpha_deg: f64,
    /// Off the load-factor limit, g.
    pub nz: f64,
    /// Off the pitch-rate limit, deg/s.
    pub q_degps: f64,
    /// Off the touchdown ground-speed limit, m/s.
    pub touchdown_vx_mps: f64,
    /// Off both ends of the touchdown sink-rate range, m/s.
    pub touchdown_vz_mps: f64,
    /// Off both ends of the touchdown pitch range, deg.
    pub touchdown_theta_deg: f64,
    /// Off the nose-gear contact rate limit, deg/s.
    pub nose_contact_q_degps: f64,
    /// Off the stop distance, m.
    pub stop_distance_m: f64,
}

impl Default for PlanMargins {
    fn default() -> Self {
        PlanMargins::DEFAULT
    }
}

impl PlanMargins {
    /// Judgement values, each about the spread one dispersion of the
    /// default set moves its quantity by (`docs/problem-file.md`).
    pub const DEFAULT: PlanMargins = PlanMargins {
        alpha_deg: 5.0,
        nz: 0.25,
        q_degps: 1.0,
        touchdown_vx_mps: 3.0,
        touchdown_vz_mps: 0.5,
        touchdown_theta_deg: 1.0,
        nose_contact_q_degps: 1.0,
        stop_distance_m: 200.0,
    };

    /// No margin: the plan is the problem's own solution.
    pub const NONE: PlanMargins = PlanMargins {
        alpha_deg: 0.0,
        nz: 0.0,
        q_degps: 0.0,
        touchdown_vx_mps: 0.0,
        touchdown_vz_mps: 0.0,
        touchdown_theta_deg: 0.0,
        nose_contact_q_degps: 0.0,
        stop_distance_m: 0.0,
    };

    fn check(&self) -> Result<(), (String, String)> {
        let all = [
            ("alpha_deg", self.alpha_deg),
            ("nz", self.nz),
            ("q_degps", self.q_degps),
            ("touchdown_vx_mps", self.touchdown_vx_mps),
            ("touchdown_vz_mps", self.touchdown_vz_mps),
            ("touchdown_theta_deg", self.touchdown_theta_deg),
            ("nose_contact_q_degps", self.nose_contact_q_degps),
            ("stop_distance_m", self.stop_distance_m),
        ];
        for (n, v) in all {
            if !(v.is_finite() && v >= 0.0) {
                return Err((
                    format!("$.dispersions.plan_margins.{n}"),
                    format!("{v}: a margin must be finite and not negative"),
                ));
            }
        }
        Ok(())
    }
}

/// Every distribution of a world, resolved.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DispersionSet {
    /// Steady headwind added, m/s.
    pub headwind_mps: Dist,
    /// Log-profile roughness, m; `None`: the problem's own profile.
    pub shear_roughness_m: Option<Dist>,
    /// Turbulence.
    pub turbulence: Turbulence,
    /// ISA offset, K.
    pub temperature_offset_k: Dist,
    /// Relative mass error.
    pub mass: Dist,
    /// Relative pitch-inertia error.
    pub iy: Dist,
    /// CG forward, m.
    pub cg_forward_m: Dist,
    /// Relative friction error.
    pub friction: Dist,
    /// CL, CD, Cm, elevon, body flap, ground effect, Cmq.
    pub aero: [Dist; 7],
    /// Downrange, altitude, speed, gamma, alpha, q.
    pub entry: [Dist; 6],
    /// The plan's margins to the limits.
    pub plan_margins: PlanMargins,
}

/// The names of [`DispersionSet::aero`]'s entries, in order.
pub const AERO_NAMES: [&str; 7] = ["cl", "cd", "cm", "elevon", "bodyflap", "ground_effect", "cmq"];
/// The names of [`DispersionSet::entry`]'s entries, in order.
pub const ENTRY_NAMES: [&str; 6] =
    ["downrange_m", "altitude_m", "speed", "gamma_deg", "alpha_deg", "q_degps"];

impl DispersionSet {
    /// The default set (`docs/problem-file.md` gives each value's source):
    /// the Shuttle's landing wind limits as a uniform headwind, light
    /// Dryden turbulence, and judgement values for the rest.
    pub const DEFAULT: DispersionSet = DispersionSet {
        // -10 kt (tailwind) to +25 kt (headwind).
        headwind_mps: Dist::Uniform([-10.0 * KT, 25.0 * KT]),
        shear_roughness_m: None,
        turbulence: Turbulence::Light,
        temperature_offset_k: normal(5.0),
        mass: normal(0.01),
        iy: normal(0.05),
        cg_forward_m: normal(0.1),
        friction: normal(0.10),
        aero: [
            normal(0.03),
            normal(0.05),
            normal(0.005),
            normal(0.05),
            normal(0.05),
            normal(0.15),
            normal(0.15),
        ],
        entry: [normal(500.0), OFF, normal(0.02), normal(1.0), normal(1.0), normal(0.5)],
        plan_margins: PlanMargins::DEFAULT,
    };

    /// Nothing dispersed.
    pub const NONE: DispersionSet = DispersionSet {
        headwind_mps: OFF,
        shear_roughness_m: None,
        turbulence: Turbulence::None,
        temperature_offset_k: OFF,
        mass: OFF,
        iy: OFF,
        cg_forward_m: OFF,
        friction: OFF,
        aero: [OFF; 7],
        entry: [OFF; 6],
        plan_margins: PlanMargins::DEFAULT,
    };
}

/// One knot, m/s.
pub const KT: f64 = 1852.0 / 3600.0;

impl DispersionSpec {
    /// The set this section describes.
    pub fn resolve(&self) -> DispersionSet {
        let b = match self.base {
            Base::Default => DispersionSet::DEFAULT,
            Base::None => DispersionSet::NONE,
        };
        let a = &self.aero;
        let e = &self.entry;
        let aero = [a.cl, a.cd, a.cm, a.elevon, a.bodyflap, a.ground_effect, a.cmq];
        let entry = [e.downrange_m, e.altitude_m, e.speed, e.gamma_deg, e.alpha_deg, e.q_degps];
        DispersionSet {
            headwind_mps: self.headwind_mps.unwrap_or(b.headwind_mps),
            shear_roughness_m: self.shear_roughness_m.or(b.shear_roughness_m),
            turbulence: self.turbulence.unwrap_or(b.turbulence),
            temperature_offset_k: self.temperature_offset_k.unwrap_or(b.temperature_offset_k),
            mass: self.mass.unwrap_or(b.mass),
            iy: self.iy.unwrap_or(b.iy),
            cg_forward_m: self.cg_forward_m.unwrap_or(b.cg_forward_m),
            friction: self.friction.unwrap_or(b.friction),
            aero: std::array::from_fn(|i| aero[i].unwrap_or(b.aero[i])),
            entry: std::array::from_fn(|i| entry[i].unwrap_or(b.entry[i])),
            plan_margins: self.plan_margins,
        }
    }

    /// Checks every distribution: the first one out of range, by its JSON
    /// path (under `at`) and the reason.
    pub fn validate(&self, at: &str) -> Result<(), (String, String)> {
        self.plan_margins.check()?;
        // Every sample's record is kept: a bound on the count bounds the
        // memory a problem file can ask for.
        if let Some(n) = self.samples.filter(|&n| n == 0 || n > MAX_SAMPLES) {
            return Err((format!("{at}.samples"), format!("{n}: expected 1 to {MAX_SAMPLES}")));
        }
        let s = self.resolve();
        // Each quantity's largest magnitude a draw may have: beyond it the
        // world is not one the model describes (a negative mass, a
        // temperature the ISA offset refuses, ...).
        let mut checks: Vec<(String, Dist, f64)> = vec![
            ("headwind_mps".into(), s.headwind_mps, 60.0),
            ("temperature_offset_k".into(), s.temperature_offset_k, 60.0),
            ("mass".into(), s.mass, 0.5),
            ("iy".into(), s.iy, 0.5),
            ("cg_forward_m".into(), s.cg_forward_m, 5.0),
            ("friction".into(), s.friction, 0.9),
        ];
        if let Some(r) = s.shear_roughness_m {
            checks.push(("shear_roughness_m".into(), r, 5.0));
        }
        let aero_bounds = [0.9, 0.9, 0.5, 0.9, 0.9, 0.9, 0.9];
        for (i, n) in AERO_NAMES.iter().enumerate() {
            checks.push((format!("aero.{n}"), s.aero[i], aero_bounds[i]));
        }
        let entry_bounds = [20_000.0, 5_000.0, 0.5, 30.0, 20.0, 20.0];
        for (i, n) in ENTRY_NAMES.iter().enumerate() {
            checks.push((format!("entry.{n}"), s.entry[i], entry_bounds[i]));
        }
        for (name, d, bound) in checks {
            let path = format!("{at}.{name}");
            d.check(bound).map_err(|r| (path, r))?;
        }
        if let Some(r) = s.shear_roughness_m {
            if r.support()[0] <= 0.0 {
                return Err((
                    format!("{at}.shear_roughness_m"),
                    "a roughness length must stay above 0 m".into(),
                ));
            }
        }
        Ok(())
    }
}

impl Dist {
    /// The smallest interval every draw lies in.
    pub fn support(&self) -> [f64; 2] {
        match *self {
            Dist::Fixed(v) => [v, v],
            Dist::Uniform(b) => b,
            Dist::Normal(n) => match n.truncate {
                Some(k) => [n.mean - k * n.sigma, n.mean + k * n.sigma],
                None => [f64::NEG_INFINITY, f64::INFINITY],
            },
        }
    }

    /// The distribution is well formed and its draws stay within
    /// `±bound`.
    fn check(&self, bound: f64) -> Result<(), String> {
        let finite = |v: f64| v.is_finite();
        match *self {
            Dist::Fixed(v) if !finite(v) => return Err("the value must be finite".into()),
            Dist::Uniform([a, b]) if !(finite(a) && finite(b) && a <= b) => {
                return Err(format!("the bounds [{a}, {b}] must be finite and in order"))
            }
            Dist::Normal(n) => {
                if !(finite(n.sigma) && n.sigma >= 0.0 && finite(n.mean)) {
                    return Err("sigma must be finite and not negative, the mean finite".into());
                }
                match n.truncate {
                    Some(k) if !(finite(k) && k >= 0.5) => {
                        return Err(format!("truncate = {k}: a truncation must be at least 0.5 standard deviations"))
                    }
                    None if n.sigma > 0.0 => {
                        return Err(format!(
                            "an untruncated normal has draws beyond ±{bound}; give \"truncate\" (in standard deviations)"
                        ))
                    }
                    _ => {}
                }
            }
            _ => {}
        }
        let [lo, hi] = self.support();
        if lo < -bound || hi > bound {
            return Err(format!(
                "its draws reach [{lo}, {hi}], beyond ±{bound}, where the model no longer holds"
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_absent_field_comes_from_the_base_and_a_written_one_overrides_it() {
        let spec: DispersionSpec = serde_json::from_str(r#"{"mass": {"normal": {"sigma": 0.02}}}"#).unwrap();
        let s = spec.resolve();
        assert_eq!(s.mass, normal(0.02));
        assert_eq!(s.iy, DispersionSet::DEFAULT.iy);
        let none: DispersionSpec =
            serde_json::from_str(r#"{"base": "none", "turbulence": "severe"}"#).unwrap();
        let s = none.resolve();
        assert_eq!(s.turbulence, Turbulence::Severe);
        assert_eq!(s.mass, Dist::Fixed(0.0));
    }

    #[test]
    fn the_plan_margins_move_each_limit_inward_and_refuse_to_close_one() {
        let l = crate::io::problem::Limits::default();
        let m = PlanMargins::DEFAULT;
        let t = l.with_margins(&m).unwrap();
        assert_eq!(t.alpha_deg, [l.alpha_deg[0] + 5.0, l.alpha_deg[1] - 5.0]);
        assert_eq!(t.touchdown.vx_max_mps, l.touchdown.vx_max_mps - 3.0);
        assert_eq!(
            t.touchdown.vz_range_mps,
            [l.touchdown.vz_range_mps[0] + 0.5, l.touchdown.vz_range_mps[1] - 0.5]
        );
        assert_eq!(t.stop_distance_max_m, l.stop_distance_max_m - 200.0);
        assert_eq!(t.nz_max, l.nz_max - 0.25);
        let wide = PlanMargins { touchdown_vz_mps: 10.0, ..m };
        let (at, _) = l.with_margins(&wide).unwrap_err();
        assert_eq!(at, "$.dispersions.plan_margins.touchdown_vz_mps");
        assert_eq!(l.with_margins(&PlanMargins::NONE).unwrap(), l);
    }

    #[test]
    fn the_default_set_is_valid_and_bad_distributions_are_named() {
        DispersionSpec::default().validate("$.dispersions").unwrap();
        for (text, path) in [
            (r#"{"mass": {"normal": {"sigma": 0.3}}}"#, "$.dispersions.mass"),
            (r#"{"aero": {"cl": {"normal": {"sigma": 0.1, "truncate": null}}}}"#, "$.dispersions.aero.cl"),
            (r#"{"headwind_mps": {"uniform": [5, -5]}}"#, "$.dispersions.headwind_mps"),
            (r#"{"shear_roughness_m": {"uniform": [0, 0.1]}}"#, "$.dispersions.shear_roughness_m"),
        ] {
            let spec: DispersionSpec = serde_json::from_str(text).unwrap();
            let (at, _) = spec.validate("$.dispersions").unwrap_err();
            assert_eq!(at, path, "{text}");
        }
    }
}
