//! Verification between the nodes and at the events: a solution whose
//! nodes meet every bound but whose control interpolant does not is not
//! verified, and refinement then meshes it until it is.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

mod common;

use common::{landing_parts, solve_once};
use std::path::PathBuf;
use touchdown::io::problem::{Intervals, Problem};
use touchdown::io::results::Verdict;
use touchdown::model::dynamics::PhaseKind;
use touchdown::ocp::{uniform_mesh, Formulation};
use touchdown::report::{DENSE_TOLERANCE, LOCAL_TOLERANCE};
use touchdown::solve::{solve_problem, SolveOptions};

fn landing() -> Problem {
    Problem::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/shuttle_landing.json")).unwrap()
}

/// The baseline landing solved once on a uniform mesh.
fn landing_on(p: &Problem, derotation: usize, braking: usize) -> touchdown::solve::Solved {
    let (start, guess) = landing_parts(p);
    let kinds = [PhaseKind::Derotation, PhaseKind::Braking];
    let mesh = uniform_mesh(&Intervals { derotation, braking, ..Default::default() }, &kinds);
    let s = solve_once(p, &kinds, &mesh, Some(start), &guess, Formulation::Original);
    assert!(s.report.status.is_success() && s.report.constraint_violation <= 1e-6);
    s
}

/// Quadratic through `a, m, b` at `s` in [0, 1] (Hermite-Simpson's control).
fn quadratic(a: f64, m: f64, b: f64, s: f64) -> f64 {
    (1.0 - s) * (1.0 - 2.0 * s) * a + 4.0 * s * (1.0 - s) * m + s * (2.0 * s - 1.0) * b
}

#[test]
fn a_lift_off_between_the_nodes_fails_verification_though_every_node_meets_its_bounds() {
    // On the default 40 + 40 mesh the derotation's normal load N >= 0 is
    // active at its start; the nodes meet it, the flight between them does
    // not.
    let p = landing();
    let s = landing_on(&p, 40, 40);
    let local = s.checks.iter().map(|c| c.max_local_error).fold(0.0, f64::max);
    assert!(local <= LOCAL_TOLERANCE, "local error {local}: the nodes alone would verify");
    assert!(s.dense() > DENSE_TOLERANCE, "dense {}", s.dense());
    assert!(!s.verified, "a violation between the nodes must fail the verdict");
    let f = &s.checks[0].dense[0];
    assert_eq!(
        (f.constraint.as_str(), f.phase.as_str(), f.unit.as_str()),
        ("normal_load", "derotation", "N")
    );
    // The pass record names the same place.
    let worst = s.worst_place(&s.interval_errors()).unwrap();
    assert!(
        worst.starts_with(&format!("derotation interval {} ", f.interval))
            && worst.contains("normal_load between the nodes"),
        "{worst}"
    );

    // The same finding by another route: the interval flown here by fixed
    // RK4 steps (4000 per interval) from its start node with the quadratic
    // control, N read off the model at every step.
    let tr = &s.trajectories()[0];
    let k = f.interval;
    let h = tr.duration * s.transcribed.nlp.phases[0].spec().fractions[k];
    let u = |t: f64| -> Vec<f64> {
        (0..2).map(|j| quadratic(tr.u[2 * k][j], tr.u[2 * k + 1][j], tr.u[2 * k + 2][j], t / h)).collect()
    };
    let rhs = |t: f64, x: &[f64]| p.model.rhs(PhaseKind::Derotation, x, &u(t), true);
    let steps = 4000;
    let dt = h / steps as f64;
    let mut x = tr.x[2 * k].clone();
    let mut lowest = f64::INFINITY;
    for i in 0..steps {
        let t = i as f64 * dt;
        let add =
            |x: &[f64], k: &[f64], c: f64| -> Vec<f64> { x.iter().zip(k).map(|(a, b)| a + c * b).collect() };
        let k1 = rhs(t, &x).0;
        let k2 = rhs(t + dt / 2.0, &add(&x, &k1, dt / 2.0)).0;
        let k3 = rhs(t + dt / 2.0, &add(&x, &k2, dt / 2.0)).0;
        let k4 = rhs(t + dt, &add(&x, &k3, dt)).0;
        for j in 0..x.len() {
            x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
        }
        lowest = lowest.min(rhs(t + dt, &x).1.normal_load.v);
    }
    assert!(
        (-lowest - f.amount).abs() <= 0.01 * f.amount,
        "found {} N below 0, RK4 reaches {lowest} N",
        f.amount
    );
    // Refined, the same landing verifies.
    let res = solve_problem(&p, SolveOptions::default()).unwrap();
    assert_eq!(res.verdict, Some(Verdict::Feasible));
}

#[test]
fn the_hermite_simpson_control_stays_within_its_rate_limits_between_the_nodes() {
    // On this mesh, before the NLP bounded the quadratic's middle Bernstein
    // coefficient, the body-flap rate overshot its limit by 0.56 deg/s
    // between the nodes.
    let p = landing();
    let s = landing_on(&p, 48, 10);
    for (ph, tr) in s.transcribed.nlp.phases.iter().zip(s.trajectories()) {
        let spec = ph.spec();
        for k in 0..spec.intervals() {
            for (j, &(lo, hi)) in spec.control_bounds.iter().enumerate() {
                let (a, m, b) = (tr.u[2 * k][j], tr.u[2 * k + 1][j], tr.u[2 * k + 2][j]);
                for i in 0..=100 {
                    let v = quadratic(a, m, b, i as f64 / 100.0);
                    assert!(
                        v >= lo - 1e-6 * hi.abs() && v <= hi + 1e-6 * hi.abs(),
                        "{} {k}: {v} beyond [{lo}, {hi}]",
                        spec.control_names[j]
                    );
                }
            }
        }
    }
    assert!(s.checks.iter().all(|c| c.dense.iter().all(|f| !f.constraint.ends_with("_rate_degps"))));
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
