//! The tracking controller a flown world is landed with: a time-varying
//! LQR about a verified plan ([`Tracker`]), its gains from the plan's own
//! linearisation (the model's exact Jacobians along the collocation
//! solution) and scheduled on a variable that stays meaningful when the
//! world changes the pace. It knows the nominal model only; the world it
//! flies in is the flown assessment's (`crate::fly`).
//!
//! The rooms: `riccati` (the algebraic and the differential Riccati
//! equations), `plan` (a results file as a reference: states, controls,
//! slopes, the scheduling variable, the Jacobians) and `tracker` (the
//! gains and the saturated law).

pub mod plan;
pub mod riccati;
pub mod tracker;

pub use plan::{Plan, PlanError, PlanPhase, Schedule};
pub use riccati::RiccatiError;
pub use tracker::{Command, TrackedPhase, Tracker};
