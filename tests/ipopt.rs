//! The safe IPOPT wrapper on HS071 and friends.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

mod common;

use common::{Hs071, Infeasible, HS071_F, HS071_X};
use touchdown::ipopt::{
    Flow, HessianMode, IpoptCode, Iteration, OptionValue, Options, Quiet, SolveError, Solver, Status, Stop,
};

fn assert_hs071(report: &touchdown::ipopt::SolveReport) {
    assert_eq!(report.status, Status::Ipopt(IpoptCode::SolveSucceeded));
    assert!((report.objective - HS071_F).abs() < 1e-6, "objective {}", report.objective);
    for (x, e) in report.x.iter().zip(HS071_X) {
        assert!((x - e).abs() < 1e-3, "x = {:?}", report.x);
    }
    assert!(report.constraint_violation < 1e-6, "violation {}", report.constraint_violation);
    assert!(report.iterations > 0);
    assert!(report.counts.objective > 0 && report.counts.jacobian > 0);
    assert!(report.eval_time_s <= report.wall_time_s);
}

#[test]
fn hs071_exact_hessian() {
    let report = Solver::default().solve(&mut Hs071::default(), &mut Quiet).unwrap();
    assert_hs071(&report);
    assert!(report.counts.hessian > 0, "exact mode must call the Hessian");
}

#[test]
fn hs071_limited_memory() {
    let options = Options { hessian: HessianMode::LimitedMemory, ..Options::default() };
    let report = Solver::new(options).solve(&mut Hs071::default(), &mut Quiet).unwrap();
    assert_hs071(&report);
    assert_eq!(report.counts.hessian, 0);
}

#[test]
fn hs071_without_declared_hessian_falls_back_to_limited_memory() {
    let report =
        Solver::default().solve(&mut Hs071 { no_hessian: true, ..Default::default() }, &mut Quiet).unwrap();
    assert_hs071(&report);
    assert_eq!(report.counts.hessian, 0);
}

#[test]
fn panicking_callback_is_reported_and_the_process_survives() {
    let mut nlp = Hs071 { panic_at: Some(4), ..Default::default() };
    let err = Solver::default().solve(&mut nlp, &mut Quiet).unwrap_err();
    match err {
        SolveError::Panic { message } => assert!(message.contains("boom in objective #4"), "{message}"),
        other => panic!("expected a panic error, got {other:?}"),
    }
    // The process, and IPOPT, still work.
    assert_hs071(&Solver::default().solve(&mut Hs071::default(), &mut Quiet).unwrap());
}

#[test]
fn panicking_sink_is_reported() {
    let mut sink = |it: &Iteration| -> Flow {
        if it.iter == 2 {
            panic!("sink gave up");
        }
        Flow::Continue
    };
    let err = Solver::default().solve(&mut Hs071::default(), &mut sink).unwrap_err();
    assert!(matches!(err, SolveError::Panic { ref message } if message == "sink gave up"), "{err:?}");
}

#[test]
fn evaluation_error_makes_ipopt_back_off_and_still_converge() {
    let mut nlp = Hs071 { fail_at: Some(3), ..Default::default() };
    let report = Solver::default().solve(&mut nlp, &mut Quiet).unwrap();
    assert_hs071(&report);
    assert_eq!(report.counts.failed, 1);
    assert_eq!(report.last_eval_error.as_deref(), Some("deliberate evaluation failure"));
}

#[test]
fn infeasible_problem_is_a_status_not_an_error() {
    let report = Solver::default().solve(&mut Infeasible, &mut Quiet).unwrap();
    assert_eq!(report.status, Status::Ipopt(IpoptCode::InfeasibleProblemDetected));
    assert!(report.constraint_violation > 0.1);
}

#[test]
fn sink_receives_the_log_and_can_stop_the_solve() {
    let mut seen = Vec::new();
    let mut sink = |it: &Iteration| {
        seen.push(it.iter);
        if it.iter >= 3 {
            Flow::Stop
        } else {
            Flow::Continue
        }
    };
    let report = Solver::default().solve(&mut Hs071::default(), &mut sink).unwrap();
    assert_eq!(report.status, Status::Ipopt(IpoptCode::UserRequestedStop));
    assert_eq!(seen, vec![0, 1, 2, 3]);
    assert_eq!(report.iterations, 3);
}

#[test]
fn unknown_or_invalid_raw_options_are_rejected() {
    for (name, value) in [
        ("no_such_option", OptionValue::Int(1)),
        ("mu_strategy", OptionValue::Str("sideways".into())),
        ("tol", OptionValue::Num(-1.0)),
    ] {
        let mut options = Options::default();
        options.raw.insert(name.into(), value);
        let err = Solver::new(options).solve(&mut Hs071::default(), &mut Quiet).unwrap_err();
        assert!(matches!(err, SolveError::InvalidOption { name: ref n, .. } if n == name), "{err:?}");
    }
    let mut options = Options::default();
    options.raw.insert("acceptable_tol".into(), OptionValue::Num(1e-5));
    assert_hs071(&Solver::new(options).solve(&mut Hs071::default(), &mut Quiet).unwrap());
}

#[test]
fn two_threads_solving_at_once_both_succeed() {
    let handles: Vec<_> = (0..2)
        .map(|_| {
            std::thread::spawn(|| {
                (0..5)
                    .map(|_| Solver::default().solve(&mut Hs071::default(), &mut Quiet).unwrap())
                    .collect::<Vec<_>>()
            })
        })
        .collect();
    for h in handles {
        for report in h.join().unwrap() {
            assert_hs071(&report);
        }
    }
}

#[test]
fn options_round_trip_through_json_and_reject_unknown_fields() {
    let mut options = Options::default();
    options.raw.insert("acceptable_iter".into(), OptionValue::Int(5));
    let text = serde_json::to_string(&options).unwrap();
    let back: Options = serde_json::from_str(&text).unwrap();
    assert_eq!(back, options);
    assert!(serde_json::from_str::<Options>(r#"{"tolerance": 1e-6}"#).is_err());
    // The raw option reaches IPOPT (an unknown one is refused there).
    assert_hs071(&Solver::new(back).solve(&mut Hs071::default(), &mut Quiet).unwrap());
    let mut bad = Options::default();
    bad.raw.insert("no_such_option".into(), OptionValue::Int(1));
    assert!(Solver::new(bad).solve(&mut Hs071::default(), &mut Quiet).is_err());
}

#[test]
fn wall_time_limit_is_its_own_status() {
    let options = Options { max_wall_time_s: Some(0.0), ..Options::default() };
    let report = Solver::new(options).solve(&mut Hs071::default(), &mut Quiet).unwrap();
    assert_eq!(report.status, Status::Stopped(Stop::MaximumWallTimeExceeded));
}

#[test]
fn linear_stats_count_the_factorisations_and_leave_no_journal_behind() {
    let mut regularized = 0;
    let mut sink = |it: &Iteration| {
        if it.regularization > 0.0 {
            regularized += 1;
        }
        Flow::Continue
    };
    let options = Options { linear_stats: true, ..Options::default() };
    let report = Solver::new(options).solve(&mut Hs071::default(), &mut sink).unwrap();
    assert_hs071(&report);
    assert_eq!(report.regularized_iterations, regularized);
    let linear = report.linear.expect("asked for");
    // Every iteration solves one KKT system, and an inertia correction
    // factorises it again.
    assert!(
        linear.factorizations >= report.iterations as u64,
        "{} factorisations in {} iterations",
        linear.factorizations,
        report.iterations
    );
    // HS071's KKT matrix is 4 variables and 2 constraints: its factor is a
    // few dozen reals, never none.
    assert!((1..=1000).contains(&linear.factor_reals), "factor of {} reals", linear.factor_reals);
    // IPOPT's timers (1 ms resolution) split its CPU time: neither part
    // exceeds the whole, and the whole is no more than the solve's wall
    // time on one thread.
    let cpu = linear.cpu;
    assert!(
        cpu.search_direction_s <= cpu.total_s + 1e-3 && cpu.evaluations_s <= cpu.total_s + 1e-3,
        "{cpu:?}"
    );
    assert!(cpu.total_s <= report.wall_time_s + 1e-3, "{cpu:?} in {} s", report.wall_time_s);
    let prefix = format!("touchdown-ipopt-{}-", std::process::id());
    let left: Vec<_> = std::fs::read_dir(std::env::temp_dir())
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
        .collect();
    assert!(left.is_empty(), "journals left behind: {left:?}");
    let plain = Solver::default().solve(&mut Hs071::default(), &mut Quiet).unwrap();
    assert_eq!(plain.linear, None);
}

#[test]
fn mumps_calls_come_through_the_ordering_hook_with_the_file_s_strategy() {
    use touchdown::ipopt::mumps;
    // Ipopt 3.11 has no option for ICNTL(12); the program's own `dmumps_c`
    // sets it. If the dynamic linker bound libipopt straight to libdmumps
    // instead, no call would be counted and the setting would be lost.
    for (strategy, order) in [(1, 0), (2, 0), (3, 2), (0, 6)] {
        let before = mumps::calls();
        let options =
            Options { mumps_ordering_strategy: strategy, mumps_pivot_order: order, ..Options::default() };
        let report = Solver::new(options).solve(&mut Hs071::default(), &mut Quiet).unwrap();
        assert_hs071(&report);
        assert!(mumps::calls() > before, "strategy {strategy}: no MUMPS call came through the hook");
        assert_eq!(mumps::last_analysis_strategy(), Some(strategy));
    }
}
