//! Requirement mode: the boundary value solved directly with the parameter
//! as a variable of the NLP, checked against ordinary solves on either side
//! of it (an independent route: no design variable, the vehicle resolved
//! from the problem file's fields) and against other cost weights.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;
use touchdown::io::problem::Problem;
use touchdown::io::requirement::RequirementPoint;
use touchdown::io::results::Verdict;
use touchdown::model::vehicle::DesignParam;
use touchdown::report::{LOCAL_TOLERANCE, VIOLATION_TOLERANCE};
use touchdown::requirement::{solve_point, Goal, WEIGHT};
use touchdown::solve::{solve_problem, SolveOptions};

fn problem(name: &str) -> Problem {
    Problem::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems").join(name)).unwrap()
}

/// The largest mass with which the shipped landing (touchdown at 100 m/s)
/// still derotates and stops within the limits.
fn heaviest(p: &Problem) -> RequirementPoint {
    let goal = Goal { param: DesignParam::Mass, maximize: true, range: [50e3, 300e3], weight: WEIGHT };
    solve_point(p, &goal, None).unwrap()
}

fn lands(p: &Problem, mass: f64) -> bool {
    let at = p.at_design(DesignParam::Mass, mass).unwrap();
    solve_problem(&at, SolveOptions::default()).unwrap().verdict == Some(Verdict::Feasible)
}

#[test]
fn the_largest_mass_that_lands_is_bracketed_by_ordinary_solves() {
    let p = problem("shuttle_landing.json");
    let point = heaviest(&p);
    assert_eq!(point.verdict, Verdict::Feasible, "{:?}", point.notes);
    let m = point.value.unwrap();
    assert!(!point.at_range_end && m > p.model.vehicle.mass_kg, "{m}");
    // The answer's trajectory is verified by re-integration with the vehicle
    // resolved at the answer.
    let r = point.results.as_ref().unwrap();
    let v = r.verification.as_ref().unwrap();
    assert!(
        r.feasible
            && v.max_local_error <= LOCAL_TOLERANCE
            && v.max_constraint_violation <= VIOLATION_TOLERANCE
    );
    assert_eq!(r.vehicle.unwrap().mass_kg, m);
    assert!(r.margins.values().all(|&x| x >= -1e-6), "{:?}", r.margins);
    // A limit binds there: the nose-contact pitch rate, per the multipliers
    // and per the margin.
    assert_eq!(point.binding[0].name, "derotation.end.q_degps", "{:?}", point.binding);
    assert!(r.margins["nose_contact_q_degps"].abs() < 1e-6, "{:?}", r.margins);
    // Bisection with the ordinary solve from a bracket of +-3 %: the answer
    // stays inside the bracket to 0.1 % (the ordinary solve's verdict flips
    // within 0.2 % of it).
    let (mut lo, mut hi) = (0.97 * m, 1.03 * m);
    assert!(lands(&p, lo) && !lands(&p, hi));
    for _ in 0..5 {
        let mid = 0.5 * (lo + hi);
        if lands(&p, mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let tol = 1e-3 * m;
    assert!(lo - tol <= m && m <= hi + tol, "requirement {m} outside the bisection bracket [{lo}, {hi}]");
}

#[test]
fn the_boundary_does_not_depend_on_the_cost_weights() {
    let p = problem("shuttle_landing.json");
    let m0 = heaviest(&p).value.unwrap();
    let mut q = p.clone();
    q.file.landing.rate_weight *= 10.0;
    q.file.landing.q0_degps *= 0.5;
    let point = heaviest(&q);
    assert_eq!(point.verdict, Verdict::Feasible, "{:?}", point.notes);
    let m1 = point.value.unwrap();
    // Measured: 9.3e-7 relative (0.15 kg). The two solves refine different
    // meshes, each verified to a local error of 1e-3 of the state scales;
    // the bound leaves room for that, and for nothing like a cost trade-off
    // (a 1 % move of the mass is worth 1.0 of objective, J is about 1e-3).
    assert!((m1 - m0).abs() <= 1e-5 * m0, "{m0} vs {m1} with other landing cost weights");
}

#[test]
fn bad_requirement_input_is_refused_with_its_reason_and_nothing_written() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r.json");
    let o = out.display().to_string();
    for (args, says) in [
        (
            vec!["problems/shuttle_landing.json", "--minimize", "span_m"],
            "expected wing_area_m2, xld or mass_kg",
        ),
        (
            vec!["problems/shuttle_landing.json", "--maximize", "mass_kg", "--at", "xld=abc"],
            "positive number",
        ),
        (vec!["problems/shuttle_landing.json", "--maximize", "mass_kg", "--range", "3,1"], "0 < LO < HI"),
        (
            vec!["problems/shuttle_landing.json", "--maximize", "mass_kg", "--at", "mass_kg=1"],
            "other than the free",
        ),
        (vec!["problems/shuttle_sequential.json", "--minimize", "wing_area_m2"], "mode merged"),
    ] {
        let run = std::process::Command::new(env!("CARGO_BIN_EXE_touchdown"))
            .arg("requirement")
            .args(&args)
            .args(["--out", &o])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success() && err.contains(says), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} wrote {o}");
    }
}
