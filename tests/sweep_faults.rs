//! Sweep bookkeeping under faults: a changed grid, a killed worker, an
//! interrupted parent, two sweeps on one directory, merges of foreign or
//! missing cases. Each must end with a summary that is right for the
//! current sweep file and loses no finished case.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use touchdown::io::results::CaseStatus;
use touchdown::io::results::{Results, Verdict};
use touchdown::io::sweep::Summary;

fn write_sweep(dir: &Path, file: &str, base: &str, grid: &str) -> PathBuf {
    let base = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems").join(base);
    let text = format!(
        r#"{{"schema": "touchdown.sweep/1", "name": "t", "base": "{}", "grid": {grid}}}"#,
        base.display()
    );
    let p = dir.join(file);
    std::fs::write(&p, text).unwrap();
    p
}

fn touchdown() -> Command {
    Command::new(env!("CARGO_BIN_EXE_touchdown"))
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
    let out = touchdown().args(args).output().unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr),
    )
}

fn sweep_into(sweep: &Path, out: &Path) -> (bool, String) {
    run(&["sweep", sweep.to_str().unwrap(), "--out", out.to_str().unwrap(), "--jobs", "1"])
}

fn summary(dir: &Path) -> Summary {
    Summary::read(&dir.join("summary.json")).unwrap()
}

/// The process ids whose parent is `parent` (from /proc).
fn children(parent: u32) -> Vec<u32> {
    let mut out = Vec::new();
    for e in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else { continue };
        let Ok(stat) = std::fs::read_to_string(e.path().join("stat")) else { continue };
        // pid (comm) state ppid ...: the name may hold spaces, the ")" ends it.
        let Some(rest) = stat.rsplit_once(')').map(|x| x.1) else { continue };
        if rest.split_whitespace().nth(1).and_then(|p| p.parse::<u32>().ok()) == Some(parent) {
            out.push(pid);
        }
    }
    out
}

fn wait_until(what: &str, mut f: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !f() {
        assert!(t0.elapsed() < Duration::from_secs(120), "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn signal(pid: i64, sig: &str) {
    let ok = Command::new("kill").args([sig, "--", &pid.to_string()]).status().unwrap().success();
    assert!(ok, "kill {sig} {pid}");
}

#[test]
fn a_changed_grid_reruns_the_cases_it_changed_and_keeps_the_others() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let first = write_sweep(tmp.path(), "a.json", "shuttle_landing.json", r#"{"mass_kg": [85230, 85230]}"#);
    let (ok, log) = sweep_into(&first, &out);
    assert!(ok, "{log}");
    let kept = out.join("cases/case_000.json");
    let stamp = std::fs::metadata(&kept).unwrap().modified().unwrap();
    // The axis typo fixed: the second case is another vehicle now.
    let fixed = write_sweep(tmp.path(), "b.json", "shuttle_landing.json", r#"{"mass_kg": [85230, 95000]}"#);
    let (ok, log) = sweep_into(&fixed, &out);
    assert!(ok, "{log}");
    assert!(log.contains("1 case file(s)") && log.contains("set aside"), "{log}");
    let s = summary(&out);
    assert_eq!(s.finished, 2);
    for c in &s.cases {
        // Every case's results are of the vehicle its summary line names.
        let r = Results::read(&out.join(format!("cases/case_{:03}.json", c.index))).unwrap();
        assert_eq!(r.vehicle.unwrap().mass_kg, c.config["mass_kg"], "case {}", c.index);
        assert_eq!(c.verdict, Verdict::Feasible);
    }
    assert_eq!(std::fs::metadata(&kept).unwrap().modified().unwrap(), stamp, "the unchanged case was redone");
    // The old file is kept, not overwritten.
    let stale: Vec<_> = std::fs::read_dir(out.join("cases/stale")).unwrap().flatten().collect();
    assert_eq!(stale.len(), 1);
    // Results from before fingerprints are stale too.
    let mut r = Results::read(&kept).unwrap();
    r.fingerprint = None;
    r.write(&kept).unwrap();
    let (ok, log) = sweep_into(&fixed, &out);
    assert!(ok && log.contains("1 case file(s)"), "{log}");
    assert!(Results::read(&kept).unwrap().fingerprint.is_some());
}

#[test]
fn a_killed_worker_is_recorded_with_its_signal_and_run_again_on_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    // A runway too short: the verdict takes a few solves, time enough to
    // find and kill the worker.
    let sweep =
        write_sweep(tmp.path(), "s.json", "shuttle_landing.json", r#"{"limits.stop_distance_max_m": [800]}"#);
    let mut parent = touchdown()
        .args(["sweep", sweep.to_str().unwrap(), "--out", out.to_str().unwrap(), "--jobs", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let mut worker = Vec::new();
    wait_until("the worker", || {
        worker = children(parent.id());
        !worker.is_empty()
    });
    signal(worker[0] as i64, "-KILL");
    parent.wait().unwrap();
    let s = summary(&out);
    assert_eq!((s.finished, s.failed), (1, 1));
    assert_eq!(s.cases[0].status, CaseStatus::Crashed);
    assert!(s.cases[0].error.as_deref().unwrap_or("").contains("signal 9"), "{:?}", s.cases[0].error);
    let (ok, log) = sweep_into(&sweep, &out);
    assert!(ok && log.contains("1 crashed or failed case(s) run again"), "{log}");
    let s = summary(&out);
    assert_eq!((s.finished, s.failed, s.infeasible), (1, 0, 1), "{:?}", s.cases);
}

#[test]
fn an_interrupted_sweep_loses_no_finished_case() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    // A quick first case, a slower second one (a runway too short).
    let grid = r#"{"limits.stop_distance_max_m": [2629, 800]}"#;
    let sweep = write_sweep(tmp.path(), "s.json", "shuttle_landing.json", grid);
    // Its own process group, as a shell gives a foreground job: Ctrl-C
    // reaches the parent and its workers.
    let mut parent = touchdown()
        .args(["sweep", sweep.to_str().unwrap(), "--out", out.to_str().unwrap(), "--jobs", "1"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .process_group(0)
        .spawn()
        .unwrap();
    let done = out.join("cases/case_000.json");
    wait_until("the first case", || done.exists() && !children(parent.id()).is_empty());
    let stamp = std::fs::metadata(&done).unwrap().modified().unwrap();
    signal(-(parent.id() as i64), "-INT");
    parent.wait().unwrap();
    let (ok, log) = sweep_into(&sweep, &out);
    assert!(ok && log.contains("1 already finished"), "{log}");
    let s = summary(&out);
    assert_eq!((s.finished, s.failed), (2, 0), "{:?}", s.cases);
    assert_eq!(std::fs::metadata(&done).unwrap().modified().unwrap(), stamp, "the finished case was redone");
}

#[test]
fn a_second_sweep_into_a_busy_directory_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    std::fs::create_dir_all(&out).unwrap();
    let sweep = write_sweep(tmp.path(), "s.json", "shuttle_landing.json", r#"{"mass_kg": [85230]}"#);
    // The lock a running sweep holds.
    let held =
        std::fs::OpenOptions::new().create(true).truncate(false).write(true).open(out.join(".lock")).unwrap();
    held.try_lock().unwrap();
    let (ok, log) = sweep_into(&sweep, &out);
    assert!(!ok && log.contains("another sweep is running"), "{log}");
    assert!(!out.join("cases").exists() || std::fs::read_dir(out.join("cases")).unwrap().next().is_none());
    drop(held);
    let (ok, log) = sweep_into(&sweep, &out);
    assert!(ok, "{log}");
}

#[test]
fn merge_refuses_foreign_directories_and_keeps_a_fuller_summary() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    let one = write_sweep(tmp.path(), "one.json", "shuttle_landing.json", r#"{"mass_kg": [85230]}"#);
    let other = write_sweep(tmp.path(), "other.json", "shuttle_landing.json", r#"{"mass_kg": [95000]}"#);
    assert!(sweep_into(&one, &a).0 && sweep_into(&other, &b).0);
    let before = std::fs::read_to_string(a.join("summary.json")).unwrap();
    let (ok, log) = run(&["merge", a.to_str().unwrap(), b.to_str().unwrap()]);
    assert!(!ok && log.contains("defines other cases"), "{log}");
    // A directory whose case files are gone (as in a fresh clone, where
    // cases/ is not tracked) does not erase its summary.
    std::fs::remove_dir_all(a.join("cases")).unwrap();
    let (ok, log) = run(&["merge", a.to_str().unwrap()]);
    assert!(!ok && log.contains("1 of 1 cases have no file") && log.contains("--partial"), "{log}");
    let (ok, log) = run(&["merge", a.to_str().unwrap(), "--partial"]);
    assert!(!ok && log.contains("not replaced") && log.contains("1 finished"), "{log}");
    assert_eq!(std::fs::read_to_string(a.join("summary.json")).unwrap(), before);
}

#[test]
fn retry_failed_runs_a_failed_case_again() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let sweep = write_sweep(tmp.path(), "s.json", "shuttle_landing.json", r#"{"xld": [-1.0]}"#);
    let args = ["sweep", sweep.to_str().unwrap(), "--out", out.to_str().unwrap()];
    let (exit, log) = code(&args);
    assert_eq!(exit, Some(2), "{log}");
    assert_eq!(summary(&out).failed, 1);
    // Kept as it is without the flag, run again with it.
    let (exit, log) = code(&args);
    assert!(exit == Some(2) && log.contains("1 already finished"), "{log}");
    let (exit, log) = code(&[&args[..], &["--retry-failed"]].concat());
    assert!(exit == Some(2) && log.contains("1 crashed or failed case(s) run again"), "{log}");
    assert_eq!(summary(&out).failed, 1, "the case is still broken");
    assert_eq!(std::fs::read_dir(out.join("cases/stale")).unwrap().count(), 1);
}

#[test]
fn an_unreadable_results_file_is_counted_as_failed_and_retried() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let sweep = write_sweep(tmp.path(), "s.json", "shuttle_landing.json", r#"{"mass_kg": [85230]}"#);
    assert!(sweep_into(&sweep, &out).0);
    // A file cut short (not JSON at all, so of no known origin) is this
    // case's, and failed: counted, not taken for another problem's.
    let case = out.join("cases/case_000.json");
    let text = std::fs::read_to_string(&case).unwrap();
    std::fs::write(&case, &text[..text.len() / 2]).unwrap();
    let (exit, log) = code(&["sweep", sweep.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(exit, Some(2), "{log}");
    assert!(!log.contains("set aside"), "a truncated file is not another problem's: {log}");
    let s = summary(&out);
    assert_eq!((s.finished, s.failed), (1, 1), "counted, not dropped");
    assert!(s.cases[0].error.as_deref().unwrap_or("").contains("cannot be read"), "{:?}", s.cases[0].error);
    let (ok, log) =
        run(&["sweep", sweep.to_str().unwrap(), "--out", out.to_str().unwrap(), "--retry-failed"]);
    assert!(ok, "{log}");
    let s = summary(&out);
    assert_eq!((s.finished, s.failed, s.feasible), (1, 0, 1), "{:?}", s.cases);
}
