//! Forward simulation: ODE integrators with events ([`integrate`]), and the
//! closed-loop guidance law that flies a vehicle from the descent's initial
//! state to a stop on the runway ([`guess`], the automatic initial guess of
//! the collocation).

pub mod guess;
pub mod integrate;

/// Why a simulation stopped short.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The right-hand side produced NaN or an infinity.
    #[error("non-finite derivative at t = {t:.3} s")]
    NonFinite {
        /// Time, s.
        t: f64,
    },
    /// The state became NaN or infinite.
    #[error("the simulation diverged at t = {t:.2} s")]
    Diverged {
        /// Time, s.
        t: f64,
    },
    /// The adaptive integrator's step budget ran out.
    #[error("step budget of {budget} exhausted at t = {t} s")]
    StepBudget {
        /// Steps allowed.
        budget: usize,
        /// Time reached, s.
        t: f64,
    },
    /// The adaptive step shrank below 1e-14 s.
    #[error("step size underflow at t = {t} s")]
    StepUnderflow {
        /// Time, s.
        t: f64,
    },
    /// A stepped shooting flight did not end as its stage requires.
    #[error("{0}")]
    Incomplete(&'static str),
    /// A phase of the guess law did not reach its end event.
    #[error("initial guess: the guess law did not {what} within {limit_s} s")]
    NoEvent {
        /// What did not happen (`reach the flare altitude`, ...).
        what: &'static str,
        /// The time allowed, s.
        limit_s: f64,
    },
}
