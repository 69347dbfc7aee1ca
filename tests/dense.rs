//! Verification between the nodes and at the events: a solution whose
//! nodes meet every bound but whose control interpolant does not is not
//! verified, and refinement then meshes it until it is.

use std::path::PathBuf;
use touchdown::io::problem::{Intervals, Problem};
use touchdown::io::results::Verdict;
use touchdown::ipopt::Quiet;
use touchdown::model::dynamics::PhaseKind;
use touchdown::ocp::{sim_to_guess, uniform_mesh, Formulation, LandingStart};
use touchdown::report::{DENSE_TOLERANCE, LOCAL_TOLERANCE};
use touchdown::sim::guess::GuessLaw;
use touchdown::solve::guard::Budget;
use touchdown::solve::{solve_nlp, solve_problem, SolveOptions};

fn landing() -> Problem {
    Problem::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/shuttle_landing.json")).unwrap()
}

#[test]
fn a_control_interpolant_beyond_its_rate_limit_between_the_nodes_fails_verification() {
    let p = landing();
    let x_d = p.model.after_impact(&p.file.landing.touchdown.airborne_state());
    let guess: Vec<_> = GuessLaw::from_problem(&p)
        .fly_landing(&p.model, 0.0, &x_d)
        .unwrap()
        .iter()
        .map(sim_to_guess)
        .collect();
    let kinds = [PhaseKind::Derotation, PhaseKind::Braking];
    // A uniform mesh on which the nodes meet the local-error tolerance but
    // the Hermite-Simpson control quadratic overshoots a rate limit.
    let mesh = uniform_mesh(&Intervals { derotation: 48, braking: 10, ..Default::default() }, &kinds);
    let mut budget = Budget { remaining: 3000 };
    let s = solve_nlp(
        &p,
        &kinds,
        &mesh,
        Some(LandingStart::Fixed(x_d)),
        &guess,
        None,
        &mut Quiet,
        &mut budget,
        Formulation::Original,
        None,
    )
    .unwrap();
    assert!(s.report.status.is_success() && s.report.constraint_violation <= 1e-6);
    let local = s.checks.iter().map(|c| c.max_local_error).fold(0.0, f64::max);
    assert!(local <= LOCAL_TOLERANCE, "local error {local}: the nodes alone would verify");
    assert!(s.dense() > DENSE_TOLERANCE, "dense {}", s.dense());
    assert!(!s.feasible(&p), "a violation between the nodes must fail the verdict");

    // The finding, recomputed here from the three control points of its
    // interval: the quadratic through them, sampled finely, against the
    // bound; the points themselves are inside it.
    let phase = s.checks.iter().position(|c| c.max_dense() > DENSE_TOLERANCE).unwrap();
    let f = &s.checks[phase].dense[0];
    let spec = s.transcribed.nlp.phases[phase].spec();
    let j = spec.control_names.iter().position(|n| *n == f.name).expect("a control rate limit");
    let (lo, hi) = spec.control_bounds[j];
    let u = &s.trajectories()[phase].u;
    let (a, m, b) = (u[2 * f.interval][j], u[2 * f.interval + 1][j], u[2 * f.interval + 2][j]);
    for v in [a, m, b] {
        assert!(v >= lo - 1e-6 && v <= hi + 1e-6, "{v} outside [{lo}, {hi}] at a point");
    }
    let worst = (0..=10_000)
        .map(|i| {
            let s = i as f64 / 10_000.0;
            let v = (1.0 - s) * (1.0 - 2.0 * s) * a + 4.0 * s * (1.0 - s) * m + s * (2.0 * s - 1.0) * b;
            (lo - v).max(v - hi).max(0.0)
        })
        .fold(0.0, f64::max)
        .to_degrees();
    assert!(
        (f.amount - worst).abs() <= 0.01 * worst,
        "found {} deg/s, the quadratic reaches {worst}",
        f.amount
    );
    assert_eq!(f.unit, "deg/s");
}

#[test]
fn the_refined_landing_meets_every_constraint_between_the_nodes_and_at_its_events() {
    let res = solve_problem(&landing(), SolveOptions::default()).unwrap();
    assert_eq!(res.verdict, Some(Verdict::Feasible));
    let v = res.verification.unwrap();
    assert!(v.dense_violation <= v.dense_tolerance && v.event_violation <= v.dense_tolerance, "{v:?}");
    assert_eq!(v.dense_tolerance, DENSE_TOLERANCE);
    // Every pass that verified met the dense rule; a pass that met the
    // local error but not the dense rule was refined.
    for m in &res.mesh_history {
        if m.feasible {
            assert!(m.dense_violation <= DENSE_TOLERANCE && m.max_local_error <= LOCAL_TOLERANCE);
        }
    }
}
