//! Error-driven mesh refinement.

use std::path::PathBuf;
use touchdown::io::problem::{Intervals, Problem};
use touchdown::solve::{solve_problem, split_mesh, SolveOptions};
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
    let hist = &refined.mesh_history;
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
        assert!(r.mesh_history[1..].iter().all(|m| m.elastic || m.stage >= 5), "{:?}", r.mesh_history);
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
}
