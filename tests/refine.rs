//! Error-driven mesh refinement.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::PathBuf;
use touchdown::io::problem::{Intervals, Problem};
use touchdown::io::results::{IpoptCode, Status, Stop};
use touchdown::solve::{
    refine_from, solve_again, solve_problem, split_mesh, Progress, SolveOptions, NEAR_FEASIBLE_STALL,
};
use touchdown::transcription::Scheme;

fn landing() -> Problem {
    Problem::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/shuttle_landing.json")).unwrap()
}

#[test]
fn split_mesh_splits_only_the_intervals_over_tolerance() {
    let mesh = vec![vec![0.25, 0.25, 0.5], vec![1.0]];
    let errors = vec![vec![1e-4, 3.2e-2, 1e-3], vec![5e-4]];
    let new = split_mesh(&mesh, &errors, 1e-3, Scheme::HermiteSimpson).unwrap();
    // 32x the tolerance: ceil(1.5 * 32^(1/5)) = 3 pieces.
    assert_eq!(new[0], vec![0.25, 0.25 / 3.0, 0.25 / 3.0, 0.25 / 3.0, 0.5]);
    assert_eq!(new[1], vec![1.0]);
    assert!((new[0].iter().sum::<f64>() - 1.0).abs() < 1e-15);
    assert!(split_mesh(&mesh, &[vec![1e-4; 3], vec![1e-3]], 1e-3, Scheme::HermiteSimpson).is_none());
}

#[test]
fn refined_mesh_meets_the_tolerance_with_fewer_intervals_than_any_uniform_mesh_that_does() {
    let p = landing();
    let refined = solve_problem(&p, SolveOptions::default()).unwrap();
    assert!(refined.feasible, "{:?}", refined.mesh_history);
    // The refinement's passes, without the second solve of the verified
    // one without its proximal term.
    let polish = refined.mesh_history.iter().filter(|m| m.polish).count();
    assert!(polish <= 1 && refined.mesh_history.iter().rev().skip(polish).all(|m| !m.polish));
    let hist = &refined.mesh_history[..refined.mesh_history.len() - polish];
    assert!(hist.len() >= 2, "the coarse start needed refinement: {hist:?}");
    assert!(hist.last().unwrap().feasible && hist[..hist.len() - 1].iter().all(|m| !m.feasible));
    for w in hist.windows(2) {
        let n = |m: &touchdown::io::results::MeshPass| m.intervals.values().sum::<usize>();
        assert!(n(&w[1]) > n(&w[0]), "each pass adds intervals");
    }
    let refined_n: usize = hist.last().unwrap().intervals.values().sum();
    // The smallest uniform mesh (same count in both phases) that verifies.
    let mut smallest = None;
    for n in [10, 20, 30, 40, 60] {
        let mut q = p.clone();
        q.file.transcription.intervals = Intervals { derotation: n, braking: n, ..Intervals::default() };
        let r = solve_problem(&q, SolveOptions { no_refine: true, ..Default::default() }).unwrap();
        // The problem's own solve on that mesh (a mesh that does not verify
        // goes on to the minimum-violation passes of the verdict).
        let own = &r.mesh_history[0];
        assert!(
            r.mesh_history[1..].iter().all(|m| m.elastic
                || matches!(
                    m.stage,
                    touchdown::solve::Stage::MovedTouchdown
                        | touchdown::solve::Stage::FromMinimumViolation(_)
                )),
            "{:?}",
            r.mesh_history
        );
        if own.feasible {
            smallest = Some(2 * n);
            break;
        }
    }
    let uniform_n = smallest.expect("some uniform mesh verifies");
    assert!(refined_n < uniform_n, "refined {refined_n} intervals, uniform {uniform_n}");
    // Same answer within the discretisation error.
    let uniform = {
        let mut q = p.clone();
        q.file.transcription.intervals =
            Intervals { derotation: uniform_n / 2, braking: uniform_n / 2, ..Intervals::default() };
        solve_problem(&q, SolveOptions { no_refine: true, ..Default::default() }).unwrap()
    };
    let (a, b) = (refined.stop.unwrap().distance_m, uniform.stop.unwrap().distance_m);
    assert!((a - b).abs() < 2.0, "stop {a} vs {b}");
}

#[test]
fn a_verified_start_mesh_is_kept() {
    let mut p = landing();
    p.file.transcription.refine.start_intervals =
        Intervals { derotation: 60, braking: 40, ..Intervals::default() };
    let r = solve_problem(&p, SolveOptions::default()).unwrap();
    assert!(r.feasible);
    assert_eq!(r.mesh_history.len(), 1, "a verified solution is not refined further");
    assert_eq!(r.mesh_history[0].intervals["derotation"], 60);
}

#[test]
fn continuation_starts_from_the_warm_files_refined_mesh() {
    use touchdown::model::dynamics::PhaseKind;
    let p = landing();
    let first = solve_problem(&p, SolveOptions::default()).unwrap();
    let last = first.mesh_history.last().unwrap().clone();
    let kinds = [PhaseKind::Derotation, PhaseKind::Braking];
    let mesh = touchdown::solve::warm_mesh(&first, &kinds, Scheme::HermiteSimpson).unwrap();
    assert_eq!(mesh[0].len(), last.intervals["derotation"]);
    assert_eq!(mesh[1].len(), last.intervals["braking"]);
    assert!(mesh.iter().all(|m| (m.iter().sum::<f64>() - 1.0).abs() < 1e-9));
    let again = solve_problem(&p, SolveOptions { warm_start: Some(&first), ..Default::default() }).unwrap();
    assert!(again.feasible);
    assert_eq!(again.mesh_history.len(), 1, "the warm mesh already meets the tolerance");
    // A sweep's continuation begins on the problem's own first mesh, so
    // a chain of neighbours does not pass its refinements on, and refines
    // from there to a verified solution of its own.
    let start = &p.file.transcription.refine.start_intervals;
    let own = solve_problem(
        &p,
        SolveOptions { warm_start: Some(&first), warm_on_start_mesh: true, ..Default::default() },
    )
    .unwrap();
    assert!(own.feasible);
    let pass1 = &own.mesh_history[0];
    assert_eq!(
        (pass1.intervals["derotation"], pass1.intervals["braking"]),
        (start.derotation, start.braking)
    );
    assert_ne!(
        start.derotation, last.intervals["derotation"],
        "the two starts must differ for this to test anything"
    );
    assert!(
        (own.objective.unwrap() - first.objective.unwrap()).abs() <= 1e-6 * first.objective.unwrap().abs(),
        "{:?} against {:?}",
        own.objective,
        first.objective
    );
}

#[test]
fn the_interpolant_rows_multipliers_follow_their_intervals_onto_a_split_mesh() {
    use touchdown::model::dynamics::PhaseKind;
    use touchdown::nlp::Nlp;
    use touchdown::ocp::{build, uniform_mesh, Formulation, Statics};
    use touchdown::transcription::trajectory::Multipliers;
    let p = landing();
    let (start, guess) = common::landing_parts(&p);
    let kinds = [PhaseKind::Derotation, PhaseKind::Braking];
    let coarse = uniform_mesh(&Intervals { derotation: 10, braking: 10, ..Default::default() }, &kinds);
    // Every interval split in two.
    let fine: Vec<Vec<f64>> =
        coarse.iter().map(|m| m.iter().flat_map(|f| [f / 2.0, f / 2.0]).collect()).collect();
    let start = Some(start);
    let a = build(&p, &kinds, &coarse, start, &guess, Statics::default(), Formulation::Original).unwrap().nlp;
    let b = build(&p, &kinds, &fine, start, &guess, Statics::default(), Formulation::Original).unwrap().nlp;
    let rows = |nlp: &touchdown::transcription::trajectory::TrajectoryNlp| -> Vec<usize> {
        (0..nlp.num_constraints())
            .filter(|&i| {
                nlp.constraint_name(i)
                    .is_some_and(|n| n.starts_with("derotation.elevon_rate_degps.interpolant"))
            })
            .collect()
    };
    let (ra, rb) = (rows(&a), rows(&b));
    assert_eq!((ra.len(), rb.len()), (10, 20));
    let mut old = Multipliers {
        lambda: vec![0.0; a.num_constraints()],
        z_lower: vec![0.0; a.num_variables()],
        z_upper: vec![0.0; a.num_variables()],
    };
    for (k, &r) in ra.iter().enumerate() {
        old.lambda[r] = (k + 1) as f64;
    }
    let carried = b.carry_multipliers(&a, &old);
    for (k, &r) in rb.iter().enumerate() {
        // Each half takes its parent's multiplier times the length ratio.
        let want = (k / 2 + 1) as f64 * 0.5;
        assert!((carried.lambda[r] - want).abs() < 1e-12, "interval {k}: {} vs {want}", carried.lambda[r]);
    }
}

#[test]
fn refinement_gives_up_after_two_passes_that_do_not_beat_the_best() {
    // The baseline merged NLP's worst intervals, pass by pass (measured):
    // the fourth and fifth passes do not beat the third.
    let mut p = Progress::default();
    let stops: Vec<bool> =
        [1.58e-1, 1.98e-2, 2.72e-3, 3.13e-3, 5.09e-3].iter().map(|&e| p.stalled(e)).collect();
    assert_eq!(stops, [false, false, false, false, true]);
    // An improvement in between resets the count.
    let mut p = Progress::default();
    let stops: Vec<bool> = [1e-2, 2e-2, 5e-3, 6e-3, 4e-3, 7e-3].iter().map(|&e| p.stalled(e)).collect();
    assert_eq!(stops, [false, false, false, false, false, false]);
}

#[test]
fn a_pass_short_of_ipopts_tolerance_on_a_fine_enough_mesh_is_solved_again() {
    let fine = vec![vec![2e-4, 7.2e-4], vec![3.4e-4]];
    let coarse = vec![vec![2e-4, 1.2e-3], vec![3.4e-4]];
    assert!(solve_again(&Status::Ipopt(IpoptCode::SolvedToAcceptableLevel), &fine, 1e-3));
    assert!(solve_again(&Status::Stopped(Stop::Stalled), &fine, 1e-3));
    // A coarse mesh is refined instead; a converged or a hopeless solve is
    // not repeated.
    assert!(!solve_again(&Status::Ipopt(IpoptCode::SolvedToAcceptableLevel), &coarse, 1e-3));
    assert!(!solve_again(&Status::Ipopt(IpoptCode::SolveSucceeded), &fine, 1e-3));
    assert!(!solve_again(&Status::Ipopt(IpoptCode::InfeasibleProblemDetected), &fine, 1e-3));
    assert!(!solve_again(&Status::Stopped(Stop::IterationBudgetExhausted), &fine, 1e-3));
}

#[test]
fn a_minimum_violation_pass_that_stalls_nearly_feasible_is_refined_and_no_other_stall_is() {
    use touchdown::ocp::Formulation::{Elastic, Original};
    // The elastic NLP has a feasible point, so a stall close to it is slow
    // progress on a coarse mesh: refining is the way on.
    assert!(refine_from(Elastic, &Status::Stopped(Stop::Stalled), 1.3e-4));
    assert!(refine_from(Elastic, &Status::Stopped(Stop::Stalled), NEAR_FEASIBLE_STALL));
    assert!(!refine_from(Elastic, &Status::Stopped(Stop::Stalled), 2.0 * NEAR_FEASIBLE_STALL));
    // The original NLP may have no feasible point at all: its stall goes to
    // the minimum-violation solve instead.
    assert!(!refine_from(Original, &Status::Stopped(Stop::Stalled), 1.3e-4));
    for f in [Elastic, Original] {
        assert!(refine_from(f, &Status::Ipopt(IpoptCode::SolveSucceeded), 0.0));
        assert!(refine_from(f, &Status::Ipopt(IpoptCode::SolvedToAcceptableLevel), 1e-6));
        assert!(!refine_from(f, &Status::Stopped(Stop::IterationBudgetExhausted), 1e-6));
        assert!(!refine_from(f, &Status::Ipopt(IpoptCode::RestorationFailed), 1e-6));
    }
}
