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
//! - [`nlp`]: the [`nlp::Nlp`] trait and the derivative checker.
//! - [`ipopt`]: the FFI boundary to IPOPT; a safe, serialised solver.

pub mod cli;
pub mod compare;
pub mod io;
pub mod ipopt;
pub mod model;
pub mod nlp;
pub mod ocp;
pub mod plot;
pub mod report;
pub mod shooting;
pub mod sim;
pub mod solve;
pub mod sweep;
pub mod transcription;
