//! How a solve ended, in three kinds that never mix: what IPOPT returned
//! ([`IpoptCode`]), why touchdown stopped a solve before IPOPT ended it
//! ([`Stop`]), and what a sweep case or a comparison row says when it left
//! no results ([`CaseStatus`]). [`Status`] is the status of one solve or
//! results file: IPOPT's word, our stop, or a simulation's outcome.
//!
//! In files every status is one snake-case string (IPOPT's return codes by
//! their C names, the others by theirs); a string this build does not know
//! is kept as [`Status::Other`], so older and newer files still read.

use serde::{Deserialize, Serialize};

/// IPOPT's `ApplicationReturnStatus`, one variant per code of Ipopt 3.11.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IpoptCode {
    /// Converged to the requested tolerance.
    SolveSucceeded,
    /// Converged to IPOPT's "acceptable" tolerances only.
    SolvedToAcceptableLevel,
    /// IPOPT's restoration phase found the constraints locally infeasible.
    InfeasibleProblemDetected,
    /// The search direction became too small to make progress.
    SearchDirectionBecomesTooSmall,
    /// The iterates diverged.
    DivergingIterates,
    /// The intermediate callback asked IPOPT to stop.
    UserRequestedStop,
    /// A feasible point was found (square problems).
    FeasiblePointFound,
    /// The iteration limit was reached.
    MaximumIterationsExceeded,
    /// The restoration phase failed.
    RestorationFailed,
    /// The linear system of a step could not be solved.
    ErrorInStepComputation,
    /// IPOPT's CPU-time limit was reached.
    MaximumCpuTimeExceeded,
    /// Fewer free variables than equality constraints.
    NotEnoughDegreesOfFreedom,
    /// IPOPT rejected the problem definition.
    InvalidProblemDefinition,
    /// IPOPT rejected an option.
    InvalidOption,
    /// A callback returned NaN or infinity where IPOPT could not back off.
    InvalidNumberDetected,
    /// IPOPT threw an unrecoverable exception.
    UnrecoverableException,
    /// A non-IPOPT exception was thrown.
    NonIpoptExceptionThrown,
    /// IPOPT ran out of memory.
    InsufficientMemory,
    /// IPOPT's internal error.
    InternalError,
    /// A code this build does not know (written `ipopt_code_N`).
    Unknown(i32),
}

/// Each known code, its C value and its name in files.
const IPOPT_CODES: [(IpoptCode, i32, &str); 19] = [
    (IpoptCode::SolveSucceeded, 0, "solve_succeeded"),
    (IpoptCode::SolvedToAcceptableLevel, 1, "solved_to_acceptable_level"),
    (IpoptCode::InfeasibleProblemDetected, 2, "infeasible_problem_detected"),
    (IpoptCode::SearchDirectionBecomesTooSmall, 3, "search_direction_becomes_too_small"),
    (IpoptCode::DivergingIterates, 4, "diverging_iterates"),
    (IpoptCode::UserRequestedStop, 5, "user_requested_stop"),
    (IpoptCode::FeasiblePointFound, 6, "feasible_point_found"),
    (IpoptCode::MaximumIterationsExceeded, -1, "maximum_iterations_exceeded"),
    (IpoptCode::RestorationFailed, -2, "restoration_failed"),
    (IpoptCode::ErrorInStepComputation, -3, "error_in_step_computation"),
    (IpoptCode::MaximumCpuTimeExceeded, -4, "maximum_cpu_time_exceeded"),
    (IpoptCode::NotEnoughDegreesOfFreedom, -10, "not_enough_degrees_of_freedom"),
    (IpoptCode::InvalidProblemDefinition, -11, "invalid_problem_definition"),
    (IpoptCode::InvalidOption, -12, "invalid_option"),
    (IpoptCode::InvalidNumberDetected, -13, "invalid_number_detected"),
    (IpoptCode::UnrecoverableException, -100, "unrecoverable_exception"),
    (IpoptCode::NonIpoptExceptionThrown, -101, "non_ipopt_exception_thrown"),
    (IpoptCode::InsufficientMemory, -102, "insufficient_memory"),
    (IpoptCode::InternalError, -199, "internal_error"),
];

impl IpoptCode {
    /// The code of IPOPT's C return value.
    pub fn from_c(code: i32) -> IpoptCode {
        IPOPT_CODES.iter().find(|(_, c, _)| *c == code).map_or(IpoptCode::Unknown(code), |(k, _, _)| *k)
    }

    /// The name in files.
    pub fn name(self) -> String {
        match self {
            IpoptCode::Unknown(c) => format!("ipopt_code_{c}"),
            known => IPOPT_CODES.iter().find(|(k, _, _)| *k == known).map_or(String::new(), |e| e.2.into()),
        }
    }

    fn parse(s: &str) -> Option<IpoptCode> {
        if let Some(c) = s.strip_prefix("ipopt_code_").and_then(|c| c.parse().ok()) {
            return Some(IpoptCode::from_c(c));
        }
        IPOPT_CODES.iter().find(|(_, _, n)| *n == s).map(|(k, _, _)| *k)
    }
}

/// Why touchdown stopped a solve before IPOPT ended it. Every rule but the
/// opt-in wall-clock limit counts iterations, never seconds
/// (`src/solve/guard.rs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// The iterate cycled between a few points (a kink of the model).
    Cycled,
    /// The optimality error made no progress for hundreds of iterations.
    Stalled,
    /// The barrier parameter ran away.
    Diverged,
    /// The iteration budget of the solve (every attempt and pass) was spent.
    IterationBudgetExhausted,
    /// The opt-in wall-clock limit `solver.max_wall_time_s` was reached.
    MaximumWallTimeExceeded,
}

const STOPS: [(Stop, &str); 5] = [
    (Stop::Cycled, "cycled"),
    (Stop::Stalled, "stalled"),
    (Stop::Diverged, "diverged"),
    (Stop::IterationBudgetExhausted, "iteration_budget_exhausted"),
    (Stop::MaximumWallTimeExceeded, "maximum_wall_time_exceeded"),
];

impl Stop {
    /// The name in files.
    pub fn name(self) -> &'static str {
        STOPS.iter().find(|(k, _)| *k == self).map_or("", |e| e.1)
    }
}

/// How one solve, simulation or results file ended (`status`).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(from = "String", into = "String")]
pub enum Status {
    /// IPOPT ended the solve with this code.
    Ipopt(IpoptCode),
    /// touchdown stopped the solve.
    Stopped(Stop),
    /// A guess-law flight (`touchdown simulate`), not a solve.
    Simulated,
    /// A shooting stage could not fly its simulation.
    SimulationFailed,
    /// Not yet set.
    #[default]
    Unset,
    /// A status string this build does not know.
    Other(String),
}

impl Status {
    /// IPOPT's success.
    pub const SUCCEEDED: Status = Status::Ipopt(IpoptCode::SolveSucceeded);
    /// IPOPT's acceptable level.
    pub const ACCEPTABLE: Status = Status::Ipopt(IpoptCode::SolvedToAcceptableLevel);
    /// IPOPT's certificate of local infeasibility.
    pub const LOCALLY_INFEASIBLE: Status = Status::Ipopt(IpoptCode::InfeasibleProblemDetected);

    /// The name in files.
    pub fn name(&self) -> String {
        match self {
            Status::Ipopt(c) => c.name(),
            Status::Stopped(s) => s.name().into(),
            Status::Simulated => "simulated".into(),
            Status::SimulationFailed => "simulation_failed".into(),
            Status::Unset => String::new(),
            Status::Other(s) => s.clone(),
        }
    }

    /// Converged to the requested tolerance.
    pub fn is_success(&self) -> bool {
        matches!(self, Status::Ipopt(IpoptCode::SolveSucceeded | IpoptCode::FeasiblePointFound))
    }

    /// Converged, if only to IPOPT's acceptable tolerances.
    pub fn is_converged(&self) -> bool {
        self.is_success() || *self == Status::ACCEPTABLE
    }
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name())
    }
}

impl From<String> for Status {
    fn from(s: String) -> Self {
        if let Some(c) = IpoptCode::parse(&s) {
            return Status::Ipopt(c);
        }
        if let Some((k, _)) = STOPS.iter().find(|(_, n)| *n == s) {
            return Status::Stopped(*k);
        }
        match s.as_str() {
            "simulated" => Status::Simulated,
            "simulation_failed" => Status::SimulationFailed,
            "" => Status::Unset,
            _ => Status::Other(s),
        }
    }
}

impl From<Status> for String {
    fn from(s: Status) -> Self {
        s.name()
    }
}

/// How a sweep case or a comparison row ended: its results' status, or
/// the failure of the process that should have written them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(from = "String", into = "String")]
pub enum CaseStatus {
    /// It left results with this status.
    Ended(Status),
    /// Its worker (or its in-process run) reported an error.
    Failed,
    /// Its worker died.
    Crashed,
}

impl Default for CaseStatus {
    fn default() -> Self {
        CaseStatus::Ended(Status::Unset)
    }
}

impl CaseStatus {
    /// A case that left no results.
    pub fn is_failure(&self) -> bool {
        matches!(self, CaseStatus::Failed | CaseStatus::Crashed)
    }

    /// The results' status, if it left results.
    pub fn status(&self) -> Option<&Status> {
        match self {
            CaseStatus::Ended(s) => Some(s),
            _ => None,
        }
    }
}

impl std::fmt::Display for CaseStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&String::from(self.clone()))
    }
}

impl From<String> for CaseStatus {
    fn from(s: String) -> Self {
        match s.as_str() {
            "failed" => CaseStatus::Failed,
            "crashed" => CaseStatus::Crashed,
            _ => CaseStatus::Ended(Status::from(s)),
        }
    }
}

impl From<CaseStatus> for String {
    fn from(s: CaseStatus) -> Self {
        match s {
            CaseStatus::Ended(s) => s.name(),
            CaseStatus::Failed => "failed".into(),
            CaseStatus::Crashed => "crashed".into(),
        }
    }
}

/// A process that ended without results: `failed` (it reported an error)
/// or `crashed` (it died), as a case's failure record says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Failure {
    /// It reported an error.
    #[default]
    Failed,
    /// It died.
    Crashed,
}

impl From<Failure> for CaseStatus {
    fn from(f: Failure) -> Self {
        match f {
            Failure::Failed => CaseStatus::Failed,
            Failure::Crashed => CaseStatus::Crashed,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip<T: Serialize + serde::de::DeserializeOwned + PartialEq + std::fmt::Debug>(
        v: T,
        name: &str,
    ) {
        let j = serde_json::to_value(&v).unwrap();
        assert_eq!(j, serde_json::Value::from(name));
        assert_eq!(serde_json::from_value::<T>(j).unwrap(), v);
    }

    #[test]
    fn every_status_reads_and_writes_as_its_string() {
        for (c, n, name) in IPOPT_CODES {
            assert_eq!(IpoptCode::from_c(n), c);
            round_trip(Status::Ipopt(c), name);
            round_trip(CaseStatus::Ended(Status::Ipopt(c)), name);
        }
        for (s, name) in STOPS {
            round_trip(Status::Stopped(s), name);
        }
        round_trip(Status::Simulated, "simulated");
        round_trip(Status::SimulationFailed, "simulation_failed");
        round_trip(Status::Unset, "");
        round_trip(Status::Ipopt(IpoptCode::Unknown(-7)), "ipopt_code_-7");
        round_trip(Status::Other("cycled_forever".into()), "cycled_forever");
        round_trip(CaseStatus::Failed, "failed");
        round_trip(CaseStatus::Crashed, "crashed");
        round_trip(Failure::Crashed, "crashed");
        assert!(Status::SUCCEEDED.is_success() && Status::ACCEPTABLE.is_converged());
        assert!(!Status::ACCEPTABLE.is_success() && !Status::Stopped(Stop::Stalled).is_converged());
    }
}
