//! Outputs are checked before any work: a results file never replaces its
//! own input, and an unwritable place is found before the solve, not after.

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
