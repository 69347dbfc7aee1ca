//! The physics: atmosphere, aerodynamic tables, vehicle, and the dynamics of
//! each phase, all with exact derivatives. Knows nothing of the NLP.

pub mod aero;
pub mod atmosphere;
pub mod dynamics;
pub mod interp;
pub mod jet;
pub mod vehicle;

/// Degrees per radian: multiply an angle in radians by this to get degrees.
pub const DEG_PER_RAD: f64 = 180.0 / std::f64::consts::PI;
/// Radians per degree: multiply an angle in degrees by this to get radians.
pub const RAD_PER_DEG: f64 = std::f64::consts::PI / 180.0;

/// A number as messages print it: plainly where that is short, in
/// scientific notation where plain digits would run to hundreds
/// (`1e300` prints as `1e300`, not as 301 digits).
pub fn shown(v: f64) -> String {
    let a = v.abs();
    if v.is_finite() && a != 0.0 && !(1e-6..1e15).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// The unit a quantity's name implies and the factor from SI to it. State,
/// control and limit names carry theirs (`theta_deg`, `q_degps`, `vx_mps`,
/// `x_m`); path outputs and constraint blocks are named by quantity
/// (`alpha`, `gear_height`, `normal_load`, `touchdown.alpha`,
/// `impact.q`), the last dotted segment counting and a `.min`/`.max` side
/// ignored. Dimensionless quantities (Mach, load factor) have unit "".
pub fn unit_of(name: &str) -> (&'static str, f64) {
    let base = name.trim_end_matches(".min").trim_end_matches(".max");
    let last = base.rsplit('.').next().unwrap_or(base);
    if last.ends_with("_degps") {
        ("deg/s", DEG_PER_RAD)
    } else if last.ends_with("_deg") {
        ("deg", DEG_PER_RAD)
    } else if last.ends_with("_mps") {
        ("m/s", 1.0)
    } else if last.ends_with("_m")
        || last.contains("height")
        || last.contains("altitude")
        || last.contains("clearance")
    {
        ("m", 1.0)
    } else if last.starts_with("alpha") {
        ("deg", DEG_PER_RAD)
    } else if last == "q" || last.starts_with("q_") {
        ("deg/s", DEG_PER_RAD)
    } else if last.contains("normal_load") {
        ("N", 1.0)
    } else {
        ("", 1.0)
    }
}
