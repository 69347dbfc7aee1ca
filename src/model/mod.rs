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
