//! Sweeps: worker processes, determinism across job counts, resume, and a
//! broken case that does not stop the others.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;
use touchdown::io::results::CaseStatus;
use touchdown::io::sweep::Summary;

fn write_sweep(dir: &Path, grid: &str) -> PathBuf {
    write_sweep_with(dir, grid, "")
}

/// A sweep over the landing with the given `continuation` (`""`: the
/// field left out).
fn write_sweep_with(dir: &Path, grid: &str, continuation: &str) -> PathBuf {
    let base = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/shuttle_landing.json");
    let field = if continuation.is_empty() {
        String::new()
    } else {
        format!(r#", "continuation": "{continuation}""#)
    };
    let text = format!(
        r#"{{"schema": "touchdown.sweep/1", "name": "t", "base": "{}", "grid": {grid}{field}}}"#,
        base.display()
    );
    let p = dir.join(format!("sweep{continuation}.json.in"));
    std::fs::write(&p, text).unwrap();
    p
}

/// The exit code and the output: 2 is "finished, without a verdict for
/// every answer".
fn code(args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_touchdown")).args(args).output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr),
    )
}

fn run(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_touchdown")).args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr),
    )
}

fn summary(dir: &Path) -> Summary {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

const GRID: &str = r#"{"mass_kg": [85230, 95000], "mu_brake": [0.3, 0.35]}"#;

/// Two masses on the baseline runway and on one too short for either.
const DECIDED: &str = r#"{"mass_kg": [85230, 95000], "limits.stop_distance_max_m": [2629, 800]}"#;

#[test]
fn jobs_one_and_two_give_identical_verdicts() {
    for continuation in ["none", "neighbour"] {
        identical_verdicts_with(continuation);
    }
}

fn identical_verdicts_with(continuation: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = write_sweep_with(tmp.path(), DECIDED, continuation);
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    for (dir, jobs) in [(&a, "1"), (&b, "2")] {
        let (ok, log) =
            run(&["sweep", sweep.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--jobs", jobs]);
        assert!(ok, "{log}");
    }
    let (sa, sb) = (summary(&a), summary(&b));
    assert_eq!(sa.finished, 4);
    assert_eq!((sa.feasible, sa.infeasible, sa.undecided), (2, 2, 0), "{:?}", sa.cases);
    for (x, y) in sa.cases.iter().zip(&sb.cases) {
        assert_eq!((x.index, &x.status, x.feasible), (y.index, &y.status, y.feasible));
        assert_eq!((x.verdict, &x.violations), (y.verdict, &y.violations), "case {}", x.index);
        assert_eq!(x.objective, y.objective, "case {}", x.index);
        assert_eq!(x.stop_distance_m, y.stop_distance_m);
        assert_eq!(x.warm_start_from, y.warm_start_from);
    }
    // The short runway is infeasible by the stop distance: the nearest
    // landing's stop less the 800 m.
    for c in [&sa.cases[1], &sa.cases[3]] {
        assert_eq!(c.verdict, touchdown::io::results::Verdict::Infeasible);
        let v = c.violations.iter().find(|v| v.limit == "stop_distance_m").expect("names the stop distance");
        let stop = c.stop_distance_m.unwrap();
        assert!(v.amount > 0.0 && (stop - 800.0 - v.amount).abs() < 1e-3, "{stop} m, over by {}", v.amount);
    }
    // Continuation: one step back along the first axis not at its start;
    // without it every case starts from the guess law.
    let sources: Vec<_> = sa.cases.iter().map(|c| c.warm_start_from).collect();
    match continuation {
        "neighbour" => assert_eq!(sources, [None, Some(0), Some(0), Some(1)]),
        _ => assert_eq!(sources, [None; 4]),
    }
    // Heavier vehicles need more runway.
    assert!(sa.cases[2].stop_distance_m.unwrap() > sa.cases[0].stop_distance_m.unwrap());
    // The requirement read-out is absent for axes it does not cover (no
    // wing area or XLD axis here), the margins are present.
    assert!(sa.min_wing_area_m2.is_empty() && sa.min_xld.is_empty());
    assert!(sa.cases[0].margins.contains_key("stop_distance_m"));
}

#[test]
fn a_stopped_sweep_resumes_without_redoing_finished_cases() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = write_sweep(tmp.path(), GRID);
    let out = tmp.path().join("out");
    let o = out.to_str().unwrap();
    // The first half, as if the run had been stopped there.
    let (ok, log) = run(&["sweep", sweep.to_str().unwrap(), "--out", o, "--shard", "1/2"]);
    assert!(ok, "{log}");
    assert_eq!(summary(&out).finished, 2);
    let first = out.join("cases/case_000.json");
    let stamp = std::fs::metadata(&first).unwrap().modified().unwrap();
    let (ok, log) = run(&["sweep", sweep.to_str().unwrap(), "--out", o]);
    assert!(ok, "{log}");
    assert!(log.contains("2 already finished"), "{log}");
    assert_eq!(summary(&out).finished, 4);
    assert_eq!(std::fs::metadata(&first).unwrap().modified().unwrap(), stamp, "case 0 was redone");
    // Shards merge into the same summary.
    let (ok, log) = run(&["merge", o]);
    assert!(ok && log.contains("4 cases finished"), "{log}");
}

#[test]
fn a_broken_case_is_reported_and_the_others_finish() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = write_sweep(tmp.path(), r#"{"xld": [1.0, -1.0], "mu_brake": [0.3]}"#);
    let out = tmp.path().join("out");
    let (exit, log) = code(&["sweep", sweep.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(exit, Some(2), "finished, one case without a verdict: {log}");
    assert!(log.contains("1 of 2 cases without a verdict"), "{log}");
    let s = summary(&out);
    assert_eq!(s.finished, 2);
    assert_eq!(s.failed, 1);
    let broken = &s.cases[1];
    assert_eq!(broken.status, CaseStatus::Failed);
    assert!(broken.error.as_deref().unwrap_or("").contains("xld"), "{broken:?}");
    assert!(s.cases[0].feasible);
}

#[test]
fn bad_sweep_files_name_the_field() {
    let tmp = tempfile::tempdir().unwrap();
    let sweep = write_sweep(tmp.path(), r#"{"mass_kg": "heavy"}"#);
    let (ok, log) = run(&["sweep", sweep.to_str().unwrap(), "--out", tmp.path().join("o").to_str().unwrap()]);
    assert!(!ok && log.contains("$.grid.mass_kg"), "{log}");
    let (ok, log) = run(&["sweep", sweep.to_str().unwrap(), "--shard", "3/2"]);
    assert!(!ok && log.contains("--shard"), "{log}");
    // A misspelt axis or `set` path is refused before any case runs (it
    // used to fail every case and exit 0).
    let out = tmp.path().join("typo");
    let sweep = write_sweep(tmp.path(), r#"{"mass_kgg": [85230, 95000]}"#);
    let (ok, log) = run(&["sweep", sweep.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(!ok && log.contains("$.grid.mass_kgg") && log.contains("no problem field"), "{log}");
    assert!(!out.join("cases").exists(), "a case ran");
    let text = std::fs::read_to_string(&sweep).unwrap().replace(
        r#""grid": {"mass_kgg""#,
        r#""set": {"solver.raw.mumps_pivtolmax": 0.01, "limits.stop_distanse_max_m": 900}, "grid": {"mass_kg""#,
    );
    std::fs::write(&sweep, text).unwrap();
    let (ok, log) = run(&["sweep", sweep.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(!ok && log.contains("$.set.limits.stop_distanse_max_m"), "{log}");
    // Sizes are bounded before anything is allocated: one axis of 1e9
    // steps (an 8 GB allocation before), three of 1e7 (an overflow panic).
    for grid in [
        r#"{"mass_kg": {"from": 1e4, "to": 1e5, "steps": 1000000000}}"#,
        r#"{"mass_kg": {"from": 1e4, "to": 1e5, "steps": 10000}, "xld": {"from": 1, "to": 2, "steps": 10000}, "wing_area_m2": {"from": 100, "to": 300, "steps": 10000}}"#,
    ] {
        let sweep = write_sweep(tmp.path(), grid);
        let (ok, log) = run(&["sweep", sweep.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        assert!(!ok && log.contains("$.max_cases raises it") && !log.contains("panicked"), "{log}");
    }
}

/// The fingerprint of the one case of a sweep over `base` (a problem JSON).
fn fingerprint_over(dir: &Path, tag: &str, base: serde_json::Value) -> String {
    use touchdown::io::results::Method;
    let base_path = dir.join(format!("base_{tag}.json"));
    std::fs::write(&base_path, base.to_string()).unwrap();
    let text = format!(
        r#"{{"schema": "touchdown.sweep/1", "name": "t", "base": "{}", "grid": {{"mass_kg": [85230]}}}}"#,
        base_path.display()
    );
    let sweep_path = dir.join(format!("sweep_{tag}.json"));
    std::fs::write(&sweep_path, text).unwrap();
    let sweep = touchdown::io::sweep::Sweep::load(&sweep_path).unwrap();
    sweep.fingerprint(&sweep.case(0), Method::Collocation).unwrap()
}

#[test]
fn a_case_fingerprint_holds_the_defaults_so_a_build_with_other_defaults_does_not_reuse_it() {
    let tmp = tempfile::tempdir().unwrap();
    let problems = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems");
    let mut base: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(problems.join("shuttle_landing.json")).unwrap())
            .unwrap();
    base["aero"] = problems.join("aero/shuttle_subsonic.json").display().to_string().into();
    let order = touchdown::io::problem::SolverSpec::default().mumps_pivot_order;
    let with_order = |o: i32| {
        let mut b = base.clone();
        b["solver"] = serde_json::json!({ "mumps_pivot_order": o });
        b
    };
    let omitted = fingerprint_over(tmp.path(), "omitted", base.clone());
    // Writing out the default is the same problem; a build whose default
    // ordering differs is a different one, as an explicit other ordering is.
    assert_eq!(omitted, fingerprint_over(tmp.path(), "explicit", with_order(order)));
    let other = if order == 0 { 6 } else { 0 };
    assert_ne!(omitted, fingerprint_over(tmp.path(), "other", with_order(other)));
}

#[test]
fn a_cold_sweep_does_not_reuse_a_warm_sweep_s_results() {
    use touchdown::io::results::Method;
    let tmp = tempfile::tempdir().unwrap();
    let fp = |c: &str| {
        let sweep = touchdown::io::sweep::Sweep::load(&write_sweep_with(tmp.path(), GRID, c)).unwrap();
        (1..sweep.n_cases)
            .map(|i| sweep.fingerprint(&sweep.case(i), Method::Collocation).unwrap())
            .collect::<Vec<_>>()
    };
    let (cold, warm) = (fp("none"), fp("neighbour"));
    assert!(cold.iter().zip(&warm).all(|(c, w)| c != w));
    // The default is cold, and says so.
    let plain = touchdown::io::sweep::Sweep::load(&write_sweep(tmp.path(), GRID)).unwrap();
    assert_eq!(plain.file.continuation, touchdown::io::sweep::Continuation::None);
}

#[test]
fn a_cold_case_left_undecided_is_solved_again_from_its_verified_neighbour() {
    use touchdown::io::results::{Results, Verdict};
    // The same landing twice, the second with too few iterations for a cold
    // start (about 50 needed) but enough from the first one's solution.
    let tmp = tempfile::tempdir().unwrap();
    let sweep = write_sweep(tmp.path(), r#"{"solver.iteration_budget": [1000, 30]}"#);
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    for (dir, jobs) in [(&a, "1"), (&b, "2")] {
        let (ok, log) =
            run(&["sweep", sweep.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--jobs", jobs]);
        assert!(ok, "{log}");
        assert!(log.contains("1 undecided case(s) solved again from a verified neighbour"), "{log}");
    }
    let (sa, sb) = (summary(&a), summary(&b));
    assert_eq!((sa.feasible, sa.undecided), (2, 0), "{:?}", sa.cases);
    let c = &sa.cases[1];
    assert_eq!((c.verdict, c.warm_start_from), (Verdict::Feasible, Some(0)));
    assert_eq!((c.objective, c.stop_distance_m), (sb.cases[1].objective, sb.cases[1].stop_distance_m));
    // The file says how it was reached, and counts the cold attempt's cost.
    let r = Results::read(&a.join("cases/case_001.json")).unwrap();
    assert!(r.feasible && r.retried_from == [0]);
    assert!(r.notes.iter().any(|n| n.contains("solved again from case 0")), "{:?}", r.notes);
    assert!(c.iterations > 30, "the cold attempt's 30 iterations and the retry's: {}", c.iterations);
    let all: i64 = r.mesh_history.iter().map(|m| m.iterations).sum();
    assert_eq!(r.solver.as_ref().map(|s| s.iterations), Some(all), "the file counts both attempts too");
    // A resumed run keeps it and retries nothing.
    let (ok, log) = run(&["sweep", sweep.to_str().unwrap(), "--out", a.to_str().unwrap()]);
    assert!(ok && !log.contains("solved again"), "{log}");
}

#[test]
fn a_case_the_guess_law_cannot_start_is_solved_from_its_verified_neighbour() {
    use touchdown::io::results::{Results, Verdict};
    use touchdown::io::sweep::CaseFailure;
    // With a braking friction of 0.002 the guess law's braking roll lasts
    // beyond its 600 s; at 0.005 it stops. The runway is long enough for
    // both, so each case has an answer.
    let tmp = tempfile::tempdir().unwrap();
    let grid = |mu: &str| format!(r#"{{"mu_brake": {mu}, "limits.stop_distance_max_m": [50000]}}"#);
    let sweep = write_sweep(tmp.path(), &grid("[0.005, 0.002]"));
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    for (dir, jobs) in [(&a, "1"), (&b, "2")] {
        let (exit, log) =
            code(&["sweep", sweep.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--jobs", jobs]);
        assert_eq!(exit, Some(0), "every case answered: {log}");
        assert!(log.contains("the guess law did not stop the braking roll within 600 s"), "{log}");
        assert!(log.contains("1 undecided case(s) solved again from a verified neighbour"), "{log}");
    }
    let (sa, sb) = (summary(&a), summary(&b));
    assert_eq!((sa.feasible, sa.undecided, sa.failed), (2, 0, 0), "{:?}", sa.cases);
    let c = &sa.cases[1];
    assert_eq!((c.verdict, c.warm_start_from, c.error.as_deref()), (Verdict::Feasible, Some(0), None));
    assert_eq!((c.objective, c.stop_distance_m), (sb.cases[1].objective, sb.cases[1].stop_distance_m));
    // Less friction, a longer roll (drag does most of the braking at these
    // frictions): the retry solved its own case, not its neighbour's.
    let (near, far) = (sa.cases[0].stop_distance_m.unwrap(), c.stop_distance_m.unwrap());
    assert!(far > near, "the stop at mu 0.002 ({far} m) against 0.005 ({near} m)");
    let r = Results::read(&a.join("cases/case_001.json")).unwrap();
    assert!(r.feasible && r.retried_from == [0]);
    assert!(r.notes.iter().any(|n| n.contains("the guess law could not start it; solved again from case 0")));
    assert!(!a.join("cases/case_001.error.json").exists(), "the failure record gives way to the results");
    let (exit, log) = code(&["sweep", sweep.to_str().unwrap(), "--out", a.to_str().unwrap()]);
    assert!(exit == Some(0) && !log.contains("solved again"), "{log}");
    // No verified neighbour to start from: the case stays failed, said so,
    // and the sweep ends.
    let none = tmp.path().join("none");
    std::fs::create_dir(&none).unwrap();
    let sweep = write_sweep(&none, &grid("[0.002, 0.001]"));
    let (exit, log) = code(&["sweep", sweep.to_str().unwrap(), "--out", none.join("out").to_str().unwrap()]);
    assert_eq!(exit, Some(2), "{log}");
    assert!(!log.contains("solved again"), "{log}");
    let f = CaseFailure::read(&none.join("out/cases/case_001.error.json")).unwrap();
    assert!(f.no_start() && f.retried_from.is_empty(), "{f:?}");
}

#[test]
fn an_undecided_case_tries_its_neighbours_nearest_first() {
    // On the thesis grid (row-major over mass, wing area, XLD): 100 t /
    // 100 m^2 / XLD 1 first from 77.5 t (ln(100/77.5) = 0.25), then XLD
    // 1.5 (0.41), then 200 m^2 (0.69); 55 t / 100 m^2 / XLD 2 from XLD 1.5
    // (0.29), 77.5 t (0.34), 32.5 t (0.53), 200 m^2.
    let sweep = touchdown::io::sweep::Sweep::load(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/sweep_thesis.json"),
    )
    .unwrap();
    let order = |i: usize| sweep.neighbours(&sweep.case(i));
    assert_eq!(order(36), [(27, true), (37, false), (39, false)]);
    assert_eq!(order(20), [(19, true), (29, false), (11, true), (23, false)]);
    // The warm mode's source is the nearest step back.
    assert_eq!(sweep.neighbour(&sweep.case(20)), Some(19));
    assert_eq!(sweep.neighbour(&sweep.case(0)), None);
}
