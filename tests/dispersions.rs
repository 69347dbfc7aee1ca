//! `touchdown dispersions` end to end: the nominal world lands every
//! time, the records do not depend on the jobs or on a split of the
//! samples, a run resumes, the replan assessment finds the baseline's
//! tailwind limit, and bad sections are named.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use touchdown::dispersion::DispersionResults;

fn touchdown(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_touchdown"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

/// A scratch directory of its own per test (under `target/`).
fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("target").join("test-dispersions").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes a problem file whose database is the shipped Shuttle one.
fn problem(dir: &Path, mode: &str, dispersions: &str) -> String {
    let aero = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/aero/shuttle_subsonic.json");
    let text = format!(
        r#"{{"schema": "touchdown.problem/1", "name": "shuttle_{mode}", "mode": "{mode}", "aero": "{}", "dispersions": {dispersions}}}"#,
        aero.display()
    );
    let p = dir.join(format!("{mode}.json"));
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "stdout {}\nstderr {}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn with_no_dispersion_every_flight_lands_and_the_probability_is_one() {
    let d = scratch("none");
    let p = problem(&d, "merged", r#"{"base": "none"}"#);
    let out = d.join("r.json").display().to_string();
    let o = touchdown(&[
        "dispersions",
        &p,
        "--plan",
        "results/shuttle_merged.json",
        "--samples",
        "12",
        "--out",
        &out,
    ]);
    ok(&o);
    let r = DispersionResults::read(Path::new(&out)).unwrap();
    assert_eq!((r.probability.landed, r.probability.samples), (12, 12));
    assert_eq!(r.probability.estimate, 1.0);
    assert!(r.failures.is_empty() && r.incomplete == 0);
    // Every sample is the nominal world: each touches down where the
    // plan does (within 1e-3 of the downrange scale, 1e4 m).
    let td = r.touchdown.unwrap();
    assert!(td.along_runway_m.max.abs() < 10.0 && td.along_runway_m.min.abs() < 10.0, "{td:?}");
    // Clopper-Pearson at 12 of 12: [0.025^(1/12), 1].
    assert!((r.probability.clopper_pearson.low - 0.025f64.powf(1.0 / 12.0)).abs() < 1e-6);
}

#[test]
fn the_records_are_the_same_with_any_jobs_and_any_split_and_a_run_resumes() {
    let d = scratch("determinism");
    let p = problem(&d, "merged", "{}");
    let path = |n: &str| d.join(n).display().to_string();
    // The plan with its margins, solved once, then given to every run.
    let first = touchdown(&["dispersions", &p, "--samples", "4", "--jobs", "2", "--out", &path("a.json")]);
    ok(&first);
    let plan = path("a_plan.json");
    assert!(Path::new(&plan).exists());
    let run = |args: &[&str]| {
        let mut v = vec!["dispersions", p.as_str(), "--plan", plan.as_str()];
        v.extend_from_slice(args);
        let o = touchdown(&v);
        ok(&o);
    };
    run(&["--samples", "24", "--jobs", "1", "--out", &path("one.json")]);
    run(&["--samples", "24", "--jobs", "2", "--out", &path("two.json")]);
    run(&["--samples", "10", "--jobs", "2", "--out", &path("lo.json")]);
    run(&["--samples", "14", "--first", "10", "--jobs", "1", "--out", &path("hi.json")]);
    run(&[
        "--samples",
        "24",
        "--merge",
        &path("lo.json"),
        "--merge",
        &path("hi.json"),
        "--out",
        &path("joined.json"),
    ]);
    // A resumed run: the first 10 samples are read back, 14 are flown.
    std::fs::copy(path("lo.json"), path("resumed.json")).unwrap();
    let o =
        touchdown(&["dispersions", &p, "--plan", &plan, "--samples", "24", "--out", &path("resumed.json")]);
    ok(&o);
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("resuming: 10 of 24"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let read = |n: &str| DispersionResults::read(Path::new(&path(n))).unwrap();
    let one = read("one.json");
    assert_eq!(one.samples.len(), 24);
    for other in ["two.json", "joined.json", "resumed.json"] {
        let r = read(other);
        assert_eq!(r.samples, one.samples, "{other}");
        assert_eq!(r.probability, one.probability, "{other}");
        assert_eq!(r.failures, one.failures, "{other}");
    }
    // Another seed is another assessment: it is not resumed into this one.
    let o = touchdown(&[
        "dispersions",
        &p,
        "--plan",
        &plan,
        "--samples",
        "2",
        "--seed",
        "9",
        "--out",
        &path("one.json"),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("another seed"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The sequential baseline lands in a steady tailwind of 23 m/s and not
/// in one of 24 m/s, where the nose-gear contact rate is beyond its
/// limit (the wind sweep's verdicts, results/sweep_wind): `replan`
/// solves each world again and finds the same.
#[test]
fn replan_finds_the_baselines_tailwind_limit() {
    let d = scratch("tailwind");
    for (w, lands) in [(-23.0, true), (-24.0, false)] {
        let p =
            problem(&d, "sequential", &format!(r#"{{"base": "none", "headwind_mps": {{"fixed": {w}}}}}"#));
        let out = d.join(format!("r{w}.json")).display().to_string();
        let o = touchdown(&[
            "dispersions",
            &p,
            "--plan",
            "results/shuttle_sequential.json",
            "--mode",
            "replan",
            "--samples",
            "1",
            "--out",
            &out,
        ]);
        ok(&o);
        let r = DispersionResults::read(Path::new(&out)).unwrap();
        assert_eq!(r.probability.landed, u64::from(lands), "{w} m/s: {:?}", r.samples);
        if !lands {
            assert_eq!(
                r.failures.keys().collect::<Vec<_>>(),
                vec!["nose_contact_q_degps"],
                "{:?}",
                r.failures
            );
        }
    }
}

#[test]
fn a_sample_world_is_a_problem_file_solve_can_replay() {
    let d = scratch("world");
    let p = problem(&d, "merged", "{}");
    let out = d.join("w.json").display().to_string();
    ok(&touchdown(&["dispersions", &p, "--world", "5", "--seed", "3", "--out", &out]));
    let o = touchdown(&["check", &out]);
    ok(&o);
    let w: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let s = touchdown::dispersion::Sample::draw(&touchdown::io::dispersions::DispersionSet::DEFAULT, 3, 5);
    let mass = w["vehicle"]["mass_kg"].as_f64().unwrap();
    let nominal = touchdown::io::problem::Problem::load(Path::new("problems/shuttle_merged.json")).unwrap();
    assert!((mass - nominal.model.vehicle.mass_kg * (1.0 + s.mass)).abs() < 1e-6, "{mass}");
    assert_eq!(w["aero_factors"]["cl"].as_f64().unwrap(), s.aero.cl);
}

#[test]
fn a_bad_dispersions_section_is_named_by_its_path() {
    let d = scratch("bad");
    for (section, path) in [
        (r#"{"mass": {"normal": {"sigma": 0.4}}}"#, "$.dispersions.mass"),
        (r#"{"entry": {"speed": {"uniform": [0.1, -0.1]}}}"#, "$.dispersions.entry.speed"),
        (r#"{"plan_margins": {"alpha_deg": -1}}"#, "$.dispersions.plan_margins.alpha_deg"),
        (r#"{"turbulence": "hurricane"}"#, "$.dispersions.turbulence"),
    ] {
        let p = problem(&d, "merged", section);
        let o = touchdown(&["check", &p]);
        assert_eq!(o.status.code(), Some(1), "{section}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(path) && err.contains(&p), "{section}: {err}");
    }
}
