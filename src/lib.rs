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
//! The layers, from the bottom (`docs/architecture.md` draws them):
//! - [`model`]: the physics; [`nlp`]: the NLP boundary and the derivative
//!   checker; [`io`]: every file format;
//! - [`ipopt`]: the FFI boundary to IPOPT, a safe, serialised solver;
//!   [`sim`]: integrators and the guess law; [`transcription`]:
//!   collocation; [`ocp`]: the landing problem as an NLP;
//! - [`report`]: results files and the rules that judge them;
//! - [`solve`]: collocation solves; [`shooting`]: the thesis' baseline;
//! - [`sweep`]: grids in worker processes; [`requirement`]: the smallest
//!   wing or XLD (the largest mass) that lands, solved directly;
//!   [`compare`]: both methods side by side; [`plot`]: figures from files.
//!
//! The command line (`src/main.rs`) is not part of the library.

pub mod compare;
pub mod io;
pub mod ipopt;
pub mod model;
pub mod nlp;
pub mod ocp;
pub mod plot;
pub mod report;
pub mod requirement;
pub mod shooting;
pub mod sim;
pub mod solve;
pub mod sweep;
pub mod transcription;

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
}
