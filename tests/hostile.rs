//! The hostile or careless invocations of the trial in the vehicle issue:
//! each gets a clear error naming the file, the JSON path (or argument)
//! and the reason with a non-zero exit, or the behaviour a user expects,
//! and nothing is overwritten or lost unasked. Every test here failed on
//! the build before the fixes.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Runs the binary in `dir`: exit code and all it printed.
fn touchdown_in(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_touchdown")).args(args).current_dir(dir).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    (out.status.code(), text)
}

fn touchdown(args: &[&str]) -> (Option<i32>, String) {
    touchdown_in(&root(), args)
}

/// A copy of the Shuttle database and a landing problem naming it, in
/// `dir`: (problem, database).
fn landing_copy(dir: &Path) -> (PathBuf, PathBuf) {
    std::fs::create_dir_all(dir.join("aero")).unwrap();
    let db = dir.join("aero/shuttle_subsonic.json");
    std::fs::copy(root().join("problems/aero/shuttle_subsonic.json"), &db).unwrap();
    let p = dir.join("landing.json");
    std::fs::write(
        &p,
        r#"{"schema": "touchdown.problem/1", "mode": "landing", "aero": "aero/shuttle_subsonic.json"}"#,
    )
    .unwrap();
    (p, db)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn an_output_that_is_not_a_regular_file_is_never_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let tmp = tempfile::tempdir().unwrap();
    let (problem, _) = landing_copy(tmp.path());
    // A FIFO, and a link to it.
    let fifo = tmp.path().join("fifo");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let link_to_fifo = tmp.path().join("link_to_fifo");
    std::os::unix::fs::symlink(&fifo, &link_to_fifo).unwrap();
    let dangling = tmp.path().join("dangling");
    std::os::unix::fs::symlink(tmp.path().join("nothing/here"), &dangling).unwrap();
    for out in [fifo.as_path(), link_to_fifo.as_path(), dangling.as_path(), Path::new("/dev/null")] {
        let (code, log) = touchdown(&["solve", s(&problem), "--out", s(out)]);
        assert_eq!(code, Some(1), "{}: {log}", out.display());
        assert!(log.contains("cannot write") && !log.contains("verdict"), "{}: {log}", out.display());
    }
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    assert!(std::fs::symlink_metadata(&link_to_fifo).unwrap().file_type().is_symlink());
    assert!(std::fs::metadata("/dev/null").unwrap().file_type().is_char_device());
    // A link to a regular file is followed: the file is written, the link stays.
    let target = tmp.path().join("target.json");
    std::fs::write(&target, "old").unwrap();
    let link = tmp.path().join("link.json");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let (code, log) = touchdown(&["solve", s(&problem), "--out", s(&link)]);
    assert_eq!(code, Some(0), "{log}");
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert!(std::fs::read_to_string(&target).unwrap().contains("touchdown.results/1"));
}

#[test]
fn no_command_writes_over_an_input_it_reads() {
    let tmp = tempfile::tempdir().unwrap();
    let (problem, db) = landing_copy(tmp.path());
    let before = std::fs::read(&db).unwrap();
    for cmd in ["solve", "simulate"] {
        let (code, log) = touchdown(&[cmd, s(&problem), "--out", s(&db)]);
        assert_eq!(code, Some(1), "{cmd}: {log}");
        assert!(log.contains("it is the input"), "{cmd}: {log}");
    }
    let (code, log) = touchdown(&["bench", s(&problem), "--scales", "1", "--out", s(&db)]);
    assert!(code == Some(1) && log.contains("it is the input"), "{log}");
    let (code, log) = touchdown(&["requirement", s(&problem), "--minimize", "wing_area_m2", "--out", s(&db)]);
    assert!(code == Some(1) && log.contains("it is the input"), "{log}");
    assert_eq!(std::fs::read(&db).unwrap(), before, "the database was changed");
    // A comparison into the directory that holds its problem.
    let x = tmp.path().join("x");
    std::fs::create_dir_all(&x).unwrap();
    let inside = x.join("collocation.json");
    std::fs::copy(&problem, &inside).unwrap();
    std::fs::create_dir_all(x.join("aero")).unwrap();
    std::fs::copy(&db, x.join("aero/shuttle_subsonic.json")).unwrap();
    let text = std::fs::read_to_string(&inside).unwrap();
    let (code, log) = touchdown(&["compare", s(&inside), "--out", s(&x)]);
    assert!(code == Some(1) && log.contains("lies inside it"), "{log}");
    assert_eq!(std::fs::read_to_string(&inside).unwrap(), text);
}

#[test]
fn user_numbers_and_files_cannot_allocate_without_bound() {
    let tmp = tempfile::tempdir().unwrap();
    let (problem, _) = landing_copy(tmp.path());
    let sweep = |name: &str, body: &str| {
        let p = tmp.path().join(name);
        std::fs::write(&p, format!(r#"{{"schema": "touchdown.sweep/1", "base": "landing.json", {body}}}"#))
            .unwrap();
        p
    };
    let huge = sweep(
        "huge.json",
        r#""max_cases": 1000000000, "grid": {"mass_kg": {"from": 1e4, "to": 1e5, "steps": 100000000}}"#,
    );
    let (code, log) = touchdown(&["sweep", s(&huge), "--out", s(&tmp.path().join("o1"))]);
    assert!(code == Some(1) && log.contains("$.max_cases") && log.contains("at most"), "{log}");
    let many = sweep("many.json", r#""grid": {"mass_kg": {"from": 1e4, "to": 1e5, "steps": 100000000}}"#);
    let (code, log) = touchdown(&["sweep", s(&many), "--out", s(&tmp.path().join("o2"))]);
    assert!(code == Some(1) && log.contains("steps") && log.contains("limit"), "{log}");
    // A database that is a device is never read.
    let zero = tmp.path().join("zero.json");
    std::fs::write(&zero, r#"{"schema": "touchdown.problem/1", "mode": "landing", "aero": "/dev/zero"}"#)
        .unwrap();
    let (code, log) = touchdown(&["check", s(&zero)]);
    assert!(code == Some(1) && log.contains("$.aero") && log.contains("not a regular file"), "{log}");
    let _ = problem;
}

#[test]
fn a_sweep_name_is_a_file_name_and_never_a_path() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, _) = landing_copy(tmp.path());
    for name in ["../../ESCAPED", "/tmp/absolute", ".", "..", "a/b"] {
        let p = tmp.path().join("s.json");
        std::fs::write(
            &p,
            format!(
                r#"{{"schema": "touchdown.sweep/1", "name": {name:?}, "base": "landing.json", "grid": {{"mass_kg": [85230]}}}}"#
            ),
        )
        .unwrap();
        // No --out: the name alone would place the output.
        let (code, log) = touchdown_in(tmp.path(), &["sweep", s(&p)]);
        assert!(code == Some(1) && log.contains("$.name") && log.contains("file name"), "{name}: {log}");
    }
    assert!(!tmp.path().join("results").exists() && !Path::new("/tmp/absolute").exists());
}

#[test]
fn a_sweep_refuses_a_directory_that_is_not_its_own() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, _) = landing_copy(tmp.path());
    let p = tmp.path().join("s.json");
    std::fs::write(&p, r#"{"schema": "touchdown.sweep/1", "name": "s", "base": "landing.json", "grid": {"mass_kg": [85230]}}"#)
        .unwrap();
    // Someone's directory, with a summary and a problem of its own.
    let theirs = tmp.path().join("theirs");
    std::fs::create_dir_all(theirs.join("problems")).unwrap();
    std::fs::write(theirs.join("summary.json"), "mine").unwrap();
    std::fs::write(theirs.join("problems/case_000.json"), "mine too").unwrap();
    let (code, log) = touchdown(&["sweep", s(&p), "--out", s(&theirs)]);
    assert!(code == Some(1) && log.contains("not a sweep's output directory"), "{log}");
    assert_eq!(std::fs::read_to_string(theirs.join("summary.json")).unwrap(), "mine");
    assert_eq!(std::fs::read_to_string(theirs.join("problems/case_000.json")).unwrap(), "mine too");
    // Another sweep's directory.
    let out = tmp.path().join("out");
    assert_eq!(touchdown(&["sweep", s(&p), "--out", s(&out)]).0, Some(0));
    let q = tmp.path().join("q.json");
    std::fs::write(&q, r#"{"schema": "touchdown.sweep/1", "name": "other", "base": "landing.json", "grid": {"mass_kg": [80000]}}"#)
        .unwrap();
    let (code, log) = touchdown(&["sweep", s(&q), "--out", s(&out)]);
    assert!(code == Some(1) && log.contains("it holds the sweep \"s\""), "{log}");
}

#[test]
fn a_grid_field_is_named_once_and_never_also_set() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, _) = landing_copy(tmp.path());
    for (body, at) in [
        (
            r#""grid": {"mass_kg": [85230, 90000], "vehicle.mass_kg": [95000, 99000]}"#,
            "$.grid.vehicle.mass_kg",
        ),
        (r#""grid": {"mass_kg": [85230]}, "set": {"vehicle.mass_kg": 90000}"#, "$.set.vehicle.mass_kg"),
    ] {
        let p = tmp.path().join("s.json");
        std::fs::write(&p, format!(r#"{{"schema": "touchdown.sweep/1", "base": "landing.json", {body}}}"#))
            .unwrap();
        let (code, log) = touchdown(&["sweep", s(&p), "--out", s(&tmp.path().join("o"))]);
        assert!(code == Some(1) && log.contains(at), "{body}: {log}");
    }
}

#[test]
fn a_partial_start_mesh_keeps_the_other_phases_defaults() {
    let text = r#"{"schema": "touchdown.problem/1", "mode": "landing",
                   "transcription": {"refine": {"start_intervals": {"derotation": 30}}}}"#;
    let f = touchdown::io::problem::ProblemFile::parse(text, "t.json").unwrap();
    let s = f.transcription.refine.start_intervals;
    let d = touchdown::io::problem::START_INTERVALS;
    assert_eq!((s.glide, s.flare, s.derotation, s.braking), (d.glide, d.flare, 30, d.braking));
}

#[test]
fn merge_names_the_missing_cases_and_needs_nothing_outside_the_directories() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, _) = landing_copy(tmp.path());
    let p = tmp.path().join("s.json");
    std::fs::write(
        &p,
        r#"{"schema": "touchdown.sweep/1", "name": "m", "base": "landing.json", "grid": {"mass_kg": [85230, 90000]}}"#,
    )
    .unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    assert_eq!(touchdown(&["sweep", s(&p), "--shard", "1/2", "--out", s(&a)]).0, Some(0));
    let (code, log) = touchdown(&["merge", s(&a)]);
    assert!(code == Some(1) && log.contains("1 of 2 cases have no file") && log.contains(": 1;"), "{log}");
    let (code, log) = touchdown(&["merge", s(&a), "--partial"]);
    assert!(code == Some(0) && log.contains("partial: 1 case(s) missing: 1"), "{log}");
    let partial = touchdown::io::sweep::Summary::read(&a.join("summary.json")).unwrap();
    assert_eq!(partial.missing, [1]);
    assert_eq!(touchdown(&["sweep", s(&p), "--shard", "2/2", "--out", s(&b)]).0, Some(0));
    // The shards moved elsewhere, their base and database gone.
    let moved = tmp.path().join("moved");
    std::fs::create_dir_all(&moved).unwrap();
    for d in ["a", "b"] {
        std::fs::rename(tmp.path().join(d), moved.join(d)).unwrap();
    }
    std::fs::remove_file(tmp.path().join("landing.json")).unwrap();
    std::fs::remove_dir_all(tmp.path().join("aero")).unwrap();
    let (code, log) = touchdown(&["merge", s(&moved.join("a")), s(&moved.join("b"))]);
    assert_eq!(code, Some(0), "{log}");
    let whole = touchdown::io::sweep::Summary::read(&moved.join("a/summary.json")).unwrap();
    assert_eq!((whole.finished, whole.missing.len()), (2, 0));
}

#[test]
fn the_command_line_says_what_it_means() {
    // Usage errors are not "undecided" (2).
    let (code, _) = touchdown(&["solve"]);
    assert_eq!(code, Some(64));
    assert_eq!(touchdown(&["--help"]).0, Some(0));
    // Meaningless requirement directions.
    let p = root().join("problems/shuttle_landing.json");
    for (dir, field) in [("--minimize", "mass_kg"), ("--maximize", "wing_area_m2")] {
        let (code, log) = touchdown(&["requirement", s(&p), dir, field]);
        assert!(code == Some(1) && log.contains(&format!("{dir} {field}")), "{log}");
    }
    // Bad numbers for the benchmark and the trim.
    let (code, log) = touchdown(&["bench", s(&p), "--scales", "0,-1,NaN"]);
    assert!(code == Some(1) && log.contains("--scales"), "{log}");
    let (code, log) = touchdown(&["trim", s(&p), "--mach", "5"]);
    assert!(code == Some(1) && log.contains("--mach 5") && log.contains("highest Mach"), "{log}");
}

#[test]
fn a_linear_solver_ipopt_lacks_is_an_error_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, _) = landing_copy(tmp.path());
    let p = tmp.path().join("ma57.json");
    std::fs::write(
        &p,
        r#"{"schema": "touchdown.problem/1", "mode": "landing", "aero": "aero/shuttle_subsonic.json",
            "solver": {"linear_solver": "ma57"}}"#,
    )
    .unwrap();
    let out = tmp.path().join("r.json");
    let (code, log) = touchdown(&["solve", s(&p), "--out", s(&out)]);
    assert!(code == Some(1) && log.contains("ma57") && !log.contains("undecided"), "{log}");
    assert!(!out.exists());
}

#[test]
fn trailing_content_and_huge_numbers_are_read_and_said_plainly() {
    let tmp = tempfile::tempdir().unwrap();
    let (_, _) = landing_copy(tmp.path());
    let p = tmp.path().join("p.json");
    std::fs::write(&p, r#"{"schema": "touchdown.problem/1", "mode": "landing", "aero": "aero/shuttle_subsonic.json"} {"more": 1}"#)
        .unwrap();
    let (code, log) = touchdown(&["check", s(&p)]);
    assert!(code == Some(1) && log.contains("after the JSON document"), "{log}");
    std::fs::write(
        &p,
        r#"{"schema": "touchdown.problem/1", "mode": "landing", "aero": "aero/shuttle_subsonic.json", "vehicle": {"mass_kg": 1e300}}"#,
    )
    .unwrap();
    let (code, log) = touchdown(&["check", s(&p)]);
    assert!(code == Some(1) && log.contains("$.vehicle.mass_kg") && log.contains("1e300"), "{log}");
    assert!(!log.contains("0000000000"), "a number printed as hundreds of digits: {log}");
}

#[test]
fn simulate_flies_a_landing_from_its_own_touchdown() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("guess.json");
    let p = root().join("problems/shuttle_landing.json");
    let (code, log) = touchdown(&["simulate", s(&p), "--out", s(&out)]);
    assert_eq!(code, Some(0), "{log}");
    let r = touchdown::io::results::Results::read(&out).unwrap();
    let names: Vec<&str> = r.phases.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["derotation", "braking"]);
    let file = touchdown::io::problem::Problem::load(&p).unwrap().file;
    assert_eq!(r.phases[0].states["vx_mps"][0], file.landing.touchdown.vx_mps);
    assert!(r.stop.is_some() && r.touchdown.is_none());
}

#[test]
fn a_results_file_whose_series_do_not_fit_its_times_is_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(root().join("results/shuttle_landing.json")).unwrap())
            .unwrap();
    v["phases"][0]["states"]["x_m"].as_array_mut().unwrap().pop();
    let bad = tmp.path().join("bad.json");
    std::fs::write(&bad, v.to_string()).unwrap();
    let (code, log) = touchdown(&["plot", s(&bad), "--out", s(&tmp.path().join("fig"))]);
    assert!(code == Some(1) && log.contains("$.phases[0].states.x_m") && log.contains("samples"), "{log}");
}

#[test]
fn repeated_at_values_add_up() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("req.json");
    let p = root().join("problems/shuttle_landing.json");
    let (code, log) = touchdown(&[
        "requirement",
        s(&p),
        "--minimize",
        "wing_area_m2",
        "--range",
        "150,300",
        "--at",
        "mass_kg=80000",
        "--at",
        "mass_kg=85230",
        "--out",
        s(&out),
    ]);
    assert!(code == Some(0) || code == Some(2), "{log}");
    assert!(log.contains("at 2 point(s)"), "{log}");
    let r = touchdown::io::requirement::RequirementFile::read(&out).unwrap();
    let at: Vec<f64> = r.points.iter().map(|p| p.at["mass_kg"]).collect();
    assert_eq!(at, [80000.0, 85230.0]);
}

#[test]
fn a_worker_whose_sweep_died_before_it_started_stops_at_once() {
    // The sweep passes its pid; a worker started after that sweep died has
    // another parent from its first instant (here: this test) and must not
    // run its case.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("case.json");
    let problem = root().join("problems/shuttle_merged.json");
    let o = Command::new(env!("CARGO_BIN_EXE_touchdown"))
        .args(["worker", s(&problem), "--out", s(&out), "--sweep-pid", "1"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(3), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("has ended: stopping"));
    // Exit 3 and no results: it stopped before its solve finished.
    assert!(!out.exists(), "the orphaned worker wrote its results");
}

#[test]
fn a_worker_stops_when_its_sweep_is_killed() {
    let tmp = tempfile::tempdir().unwrap();
    let base = root().join("problems/shuttle_merged.json");
    let p = tmp.path().join("s.json");
    std::fs::write(
        &p,
        format!(
            r#"{{"schema": "touchdown.sweep/1", "name": "k", "base": {:?}, "grid": {{"mass_kg": [85230]}}}}"#,
            s(&base)
        ),
    )
    .unwrap();
    let out = tmp.path().join("out");
    let mut parent = Command::new(env!("CARGO_BIN_EXE_touchdown"))
        .args(["sweep", s(&p), "--out", s(&out), "--jobs", "1"])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // The worker: a process whose parent is the sweep.
    let child_of = |ppid: u32| -> Option<u32> {
        std::fs::read_dir("/proc").ok()?.filter_map(Result::ok).find_map(|e| {
            let pid: u32 = e.file_name().to_str()?.parse().ok()?;
            let stat = std::fs::read_to_string(e.path().join("stat")).ok()?;
            let after = stat.rsplit_once(')')?.1;
            let ppid_here: u32 = after.split_whitespace().nth(1)?.parse().ok()?;
            (ppid_here == ppid).then_some(pid)
        })
    };
    let mut worker = None;
    for _ in 0..200 {
        worker = child_of(parent.id());
        if worker.is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(25));
    }
    let worker = worker.expect("the sweep started a worker");
    parent.kill().unwrap();
    parent.wait().unwrap();
    let alive = || {
        Path::new(&format!("/proc/{worker}")).exists()
            && !std::fs::read_to_string(format!("/proc/{worker}/stat")).unwrap_or_default().contains(") Z")
    };
    for _ in 0..100 {
        if !alive() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    assert!(!alive(), "worker {worker} still runs after its sweep was killed");
    assert!(!out.join("cases/case_000.json").exists(), "the orphaned worker wrote its results");
}

#[test]
fn a_comparison_with_an_undecided_side_exits_2() {
    // The thesis' method on a swarm of two particles and one iteration,
    // with no local refinement: it cannot verify, so that side is
    // undecided, and the run says so by its exit code.
    let tmp = tempfile::tempdir().unwrap();
    let aero = root().join("problems/aero/shuttle_subsonic.json");
    let p = tmp.path().join("p.json");
    std::fs::write(
        &p,
        format!(
            r#"{{"schema": "touchdown.problem/1", "name": "c", "mode": "sequential", "aero": {aero:?},
                "shooting": {{"particles": 2, "swarm_iterations": 1, "local_max_iter": 0, "landing_knots": 4}}}}"#
        ),
    )
    .unwrap();
    let out = tmp.path().join("cmp");
    let (code, log) = touchdown(&["compare", s(&p), "--out", s(&out)]);
    let c = touchdown::io::compare::Comparison::read(&out.join("comparison.json")).unwrap();
    let shooting = c.rows.iter().find(|r| r.method == touchdown::io::results::Method::Shooting).unwrap();
    assert_eq!(shooting.verdict, touchdown::Verdict::Undecided, "{log}");
    assert_eq!(code, Some(2), "{log}");
}
