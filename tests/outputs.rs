//! Outputs are checked before any work: a results file never replaces its
//! own input, and an unwritable place is found before the solve, not after.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

use std::path::PathBuf;
use std::process::Command;

fn run(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_touchdown")).args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr),
    )
}

#[test]
fn an_output_over_the_input_is_refused_and_the_input_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let problem = tmp.path().join("p.json");
    let aero = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/aero/shuttle_subsonic.json");
    let text =
        format!(r#"{{"schema": "touchdown.problem/1", "mode": "landing", "aero": "{}"}}"#, aero.display());
    std::fs::write(&problem, &text).unwrap();
    let p = problem.to_str().unwrap();
    for cmd in [vec!["solve", p, "--out", p], vec!["simulate", p, "--out", p]] {
        let (ok, log) = run(&cmd);
        assert!(!ok && log.contains("it is the input"), "{cmd:?}: {log}");
        assert_eq!(std::fs::read_to_string(&problem).unwrap(), text, "{cmd:?} replaced the problem file");
    }
    // A nameless problem is known by its file's stem.
    let (ok, log) = run(&["solve", p, "--out", tmp.path().join("r.json").to_str().unwrap()]);
    assert!(ok && log.starts_with("p: verdict feasible"), "{log}");
    // A sweep or a comparison into a directory named like its input file.
    let sweep = tmp.path().join("s.json");
    std::fs::write(&sweep, "{}").unwrap();
    let (ok, log) = run(&["sweep", sweep.to_str().unwrap(), "--out", sweep.to_str().unwrap()]);
    assert!(!ok && log.contains("s.json"), "{log}");
}

#[test]
fn an_unwritable_output_is_found_before_the_solve() {
    let tmp = tempfile::tempdir().unwrap();
    let problem = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/shuttle_landing.json");
    // A file where the output's directory must go: no directory can be made.
    let blocker = tmp.path().join("file");
    std::fs::write(&blocker, "").unwrap();
    let out = blocker.join("r.json");
    let (ok, log) = run(&["solve", problem.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(!ok && log.contains("cannot create"), "{log}");
    // Nothing was solved: the solve's summary line never printed.
    assert!(!log.contains("verdict"), "{log}");
}

#[test]
fn a_closed_pipe_ends_the_output_not_the_work() {
    use std::process::Stdio;
    let tmp = tempfile::tempdir().unwrap();
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let landing = root.join("problems/shuttle_landing.json");
    let out = tmp.path().join("r.json");
    let runs: [Vec<&str>; 2] = [
        vec!["trim", landing.to_str().unwrap()],
        vec!["solve", landing.to_str().unwrap(), "--out", out.to_str().unwrap()],
    ];
    for args in runs {
        let mut child = Command::new(env!("CARGO_BIN_EXE_touchdown"))
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // The reader goes away before the first line (as `| head -0` would):
        // every write to stdout meets a broken pipe.
        drop(child.stdout.take());
        let done = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&done.stderr);
        assert!(done.status.success() && !err.contains("panicked"), "{args:?}: {:?} {err}", done.status);
    }
    // The solve still wrote its results.
    assert!(touchdown::io::results::Results::read(&out).is_ok());
}

#[test]
fn check_prints_a_vehicle_that_pastes_back_into_a_problem_file() {
    let tmp = tempfile::tempdir().unwrap();
    let aero = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/aero/shuttle_subsonic.json");
    let write = |name: &str, vehicle: &str| {
        let path = tmp.path().join(name);
        let text = format!(
            r#"{{"schema": "touchdown.problem/1", "mode": "landing", "aero": "{}", "vehicle": {vehicle}}}"#,
            aero.display()
        );
        std::fs::write(&path, text).unwrap();
        path
    };
    let scaled = write("scaled.json", r#"{"mass_kg": 40000, "wing_area_m2": 120}"#);
    let (ok, log) = run(&["check", scaled.to_str().unwrap()]);
    assert!(ok, "{log}");
    let json = log.split_once("resolved vehicle:\n").map(|(_, j)| j).unwrap_or_default();
    let printed: serde_json::Value = serde_json::from_str(json).unwrap_or_else(|e| panic!("{e}: {log}"));
    let pasted = write("pasted.json", &printed["vehicle"].to_string());
    let a = touchdown::io::problem::Problem::load(&scaled).unwrap();
    let b = touchdown::io::problem::Problem::load(&pasted).unwrap();
    assert_eq!(a.model.vehicle, b.model.vehicle);
    // Every field explicit, and no value of the baseline where it scales.
    assert_eq!(printed["vehicle"].as_object().map(|o| o.len()), Some(14));
    assert!(
        (printed["vehicle"]["cbar_m"].as_f64().unwrap() - 12.06 * (120.0f64 / 249.91).sqrt()).abs() < 1e-9
    );
}

#[test]
fn the_iteration_log_names_its_pass_and_the_passes_are_reported() {
    let tmp = tempfile::tempdir().unwrap();
    let landing = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/shuttle_landing.json");
    let out = tmp.path().join("r.json");
    let done = Command::new(env!("CARGO_BIN_EXE_touchdown"))
        .args(["solve", landing.to_str().unwrap(), "--out", out.to_str().unwrap(), "-v"])
        .output()
        .unwrap();
    assert!(done.status.success());
    let (stdout, stderr) = (String::from_utf8_lossy(&done.stdout), String::from_utf8_lossy(&done.stderr));
    // The log: a header per pass, naming it, with the columns; the step
    // size is not called alpha (the angle of attack).
    let header = stdout.lines().position(|l| l.starts_with("landing pass 1: derotation ")).expect(&stdout);
    let columns: Vec<&str> = stdout.lines().nth(header + 1).unwrap().split_whitespace().collect();
    assert_eq!(columns, ["iter", "objective", "inf_pr", "inf_du", "mu", "step"]);
    assert!(!stdout.contains("alpha "), "{stdout}");
    // Progress on stderr: one line per pass of the results' mesh history.
    let res = touchdown::io::results::Results::read(&out).unwrap();
    let lines = stderr.lines().filter(|l| l.contains(" pass ") && l.contains("iterations")).count();
    assert_eq!(lines, res.mesh_history.len(), "{stderr}");
}
