//! # touchdown
//!
//! Can a re-entry vehicle of a given mass, wing area and lift factor glide
//! from 15 km, flare, touch down and stop on a runway, and by what margin?
//!
//! Each flight phase is transcribed by direct collocation into a sparse
//! nonlinear program whose exact derivatives are handed to IPOPT. Data flow:
//!
//! ```text
//! model (physics, exact derivatives) -> ocp (phases, limits, costs)
//!   -> transcription (collocation) -> nlp (the Nlp trait) -> ipopt (solve)
//! ```
//!
//! ## The public API
//!
//! What a user of the library needs, re-exported here by name:
//! - the files: [`Problem`] (a problem file, resolved), [`Results`] (a
//!   results file) with its [`Verdict`] and [`Status`], and every other
//!   format in [`io`];
//! - the answers: [`solve_problem`] (or a [`Solve`] for more control),
//!   [`sweep`] (grids in worker processes), [`requirement`] (the smallest
//!   wing or lift factor, the largest mass, that lands), [`compare`] (both
//!   methods side by side), [`shooting`] (the thesis' baseline), [`plot`]
//!   (figures from files) and [`report`] (the rules that judge a solution);
//! - landing under uncertainty: [`dispersion`] (worlds drawn from the
//!   problem's dispersions, the probability of landing), [`control`] (the
//!   tracking controller built from a plan) and [`fly`] (one world flown
//!   by it and judged);
//! - the physics, for people who bring their own tables or vehicle:
//!   [`model`].
//!
//! Beneath them, public because a user may build a problem of their own on
//! them (and the derivative and golden tests do): [`nlp`] (the NLP boundary
//! and the derivative checker), [`ipopt`] (the safe, serialised IPOPT
//! solver), [`transcription`] (direct collocation of any point model),
//! [`ocp`] (the landing problem as an NLP) and [`sim`] (integrators and the
//! guess law). Everything else (the solve's rooms, the NLP's builders, the
//! guard, the swarm) is internal to the crate. `docs/architecture.md` draws
//! the layers; the command line (`src/main.rs`) is not part of the library.

pub mod compare;
pub mod control;
pub mod dispersion;
pub mod fly;
pub mod io;
pub mod ipopt;
pub mod model;
pub mod nlp;
pub mod ocp;
pub mod page;
pub mod plot;
pub mod report;
pub mod requirement;
pub mod shooting;
pub mod sim;
pub mod solve;
pub mod sweep;
pub mod transcription;

pub use io::problem::{Problem, ProblemFile};
pub use io::results::{Results, Status, Verdict};
pub use solve::{solve_problem, Solve, SolveOptions};

/// Any error of the library: each module's own error, wrapped.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A problem or sweep file is invalid.
    #[error(transparent)]
    Input(#[from] io::problem::InputError),
    /// A file could not be read or written.
    #[error(transparent)]
    File(#[from] io::FileError),
    /// An aerodynamic database could not be loaded.
    #[error(transparent)]
    Aero(#[from] model::aero::AeroError),
    /// A table could not be interpolated.
    #[error(transparent)]
    Interp(#[from] model::interp::InterpError),
    /// A simulation stopped short.
    #[error(transparent)]
    Sim(#[from] sim::SimError),
    /// A problem could not be built into an NLP.
    #[error(transparent)]
    Ocp(#[from] ocp::OcpError),
    /// IPOPT could not be run.
    #[error(transparent)]
    Ipopt(#[from] ipopt::SolveError),
    /// A collocation solve failed.
    #[error(transparent)]
    Collocation(#[from] solve::CollocationError),
    /// A shooting stage failed.
    #[error(transparent)]
    Shooting(#[from] shooting::ShootingError),
    /// A sweep failed.
    #[error(transparent)]
    Sweep(#[from] sweep::SweepError),
    /// A requirement could not be computed.
    #[error(transparent)]
    Requirement(#[from] requirement::RequirementError),
    /// Figures could not be drawn.
    #[error(transparent)]
    Plot(#[from] plot::PlotError),
    /// A report page.
    #[error(transparent)]
    Page(#[from] page::PageError),
}
