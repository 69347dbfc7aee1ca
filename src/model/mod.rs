//! The physics: atmosphere, aerodynamic tables, vehicle, and the dynamics of
//! each phase, all with exact derivatives. Knows nothing of the NLP.

pub mod aero;
pub mod atmosphere;
pub mod dynamics;
pub mod interp;
pub mod jet;
pub mod vehicle;
