//! Forward simulation: ODE integrators with events, and the closed-loop
//! guidance law that flies a vehicle from the descent's initial state to a
//! stop on the runway (the automatic initial guess of the collocation).

pub mod guess;
pub mod integrate;
