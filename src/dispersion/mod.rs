//! Landing under dispersions: worlds drawn from the problem's
//! `dispersions` section ([`sample`]), continuous turbulence ([`dryden`]),
//! each world assessed ([`mod@assess`]: flown by the plan's tracker, or solved
//! again with perfect knowledge), and what the samples say together
//! ([`stats`], [`report`]): the probability of landing with its confidence
//! interval, failures by limit, the touchdown's and the stop's
//! distributions, the worst samples.
//!
//! This room sits above `fly`, `control` and `solve`, and below the CLI.

pub mod assess;
pub mod dryden;
pub mod figures;
pub mod plan;
pub mod report;
pub mod sample;
pub mod stats;

pub use assess::{assess, AssessError, AssessMode, Assessor};
pub use plan::{plan_problem, solve_plan};
pub use report::{DispersionResults, SampleRecord, DISPERSIONS_SCHEMA};
pub use sample::Sample;
