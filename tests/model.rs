//! The model and simulator end to end: the guess law flies the baseline
//! to a stop, and bad problem files give clear errors.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;
use touchdown::io::problem::Problem;
use touchdown::report::flight_results;
use touchdown::sim::guess::GuessLaw;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn guess_law_flies_the_baseline_to_the_runway_and_to_a_stop() {
    let p = Problem::load(&root().join("problems/shuttle_descent.json")).unwrap();
    let flight = GuessLaw::from_problem(&p).fly_problem(&p).unwrap();
    let names: Vec<&str> = flight.phases.iter().map(|ph| ph.name.as_str()).collect();
    assert_eq!(names, ["glide", "flare", "derotation", "braking"]);
    let res = flight_results(&p, &flight);
    let td = res.touchdown.as_ref().unwrap();
    // The main gear is on the runway, sinking gently, nose up.
    let flare = &res.phases[1];
    assert!(flare.derived["gear_height_m"].last().unwrap().abs() < 1e-6);
    assert!((-4.0..=0.0).contains(&td.vz_mps), "vz {}", td.vz_mps);
    assert!(td.theta_deg > 0.0 && td.theta_deg < 15.0, "theta {}", td.theta_deg);
    // The roll ends at the stop speed, nose down.
    let brake = &res.phases[3];
    assert!((brake.states["vx_mps"].last().unwrap() - 0.5).abs() < 1e-6);
    assert!(res.phases[2].states["theta_deg"].last().unwrap().abs() < 1e-6);
    let stop = res.stop.as_ref().unwrap();
    assert!(stop.distance_m > 500.0 && stop.distance_m < 5000.0, "stop {}", stop.distance_m);
    // The gear never went through the runway on the way down.
    for ph in &res.phases[..2] {
        assert!(ph.derived["gear_height_m"].iter().all(|h| *h > -1e-6));
    }
}

fn run_check(text: Option<&str>, dir: &Path) -> (bool, String) {
    let path = dir.join("p.json");
    if let Some(t) = text {
        std::fs::write(&path, t).unwrap();
        std::fs::create_dir_all(dir.join("aero")).unwrap();
        std::fs::copy(
            root().join("problems/aero/shuttle_subsonic.json"),
            dir.join("aero/shuttle_subsonic.json"),
        )
        .unwrap();
    }
    let out = Command::new(env!("CARGO_BIN_EXE_touchdown")).arg("check").arg(&path).output().unwrap();
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn bad_problem_files_name_the_field_and_fail() {
    let dir = tempfile::tempdir().unwrap();
    let base = r#"{"schema": "touchdown.problem/1", "mode": "descent" PATCH}"#;
    let cases = [
        (r#", "vehicle": {"mass_kg": -5}"#, "$.vehicle.mass_kg"),
        (r#", "vehicle": {"wing_area_m2": 0}"#, "$.vehicle.wing_area_m2"),
        (r#", "vehicle": {"colour": "white"}"#, "unknown field `colour`"),
        (r#", "limits": {"alpha_deg": [25, -10]}"#, "$.limits.alpha_deg"),
        (r#", "limits": {"elevon_range_deg": [20, -40]}"#, "$.limits.elevon_range_deg"),
        (r#", "vehicle": {"mass_kg": NaN}"#, "expected value"),
        (r#", "transcription": {"intervals": {"glide": 0}}"#, "$.transcription.intervals.glide"),
        (r#", "aero": "aero/missing.json""#, "$.aero"),
        // Accepted before, failing late or never:
        (r#", "initial": {"mach": 5}"#, "$.initial.mach"),
        (r#", "solver": {"max_wall_time_s": -3}"#, "$.solver.max_wall_time_s"),
        (r#", "solver": {"warm_mu_init": 0}"#, "$.solver.warm_mu_init"),
        (r#", "solver": {"fine_mu_init": -1e-9}"#, "$.solver.fine_mu_init"),
        (r#", "solver": {"mumps_ordering_strategy": 4}"#, "$.solver.mumps_ordering_strategy"),
        (r#", "solver": {"mumps_ordering_strategy": 3}"#, "$.solver.mumps_ordering_strategy"),
        (r#", "solver": {"elastic_mu_init": -1e-4}"#, "$.solver.elastic_mu_init"),
        (r#", "solver": {"elastic_proximal": -1e-4}"#, "$.solver.elastic_proximal"),
        (r#", "solver": {"proximal": -1}"#, "$.solver.proximal"),
        (r#", "environment": {"runway_elevation_m": -2000}"#, "$.environment.runway_elevation_m"),
        (r#", "environment": {"wind": {"headwind_mps": 80}}"#, "$.environment.wind.headwind_mps"),
        (
            r#", "environment": {"wind": {"headwind_mps": 5, "shear": {"profile": "log", "roughness_m": 3}}}"#,
            "$.environment.wind.shear.roughness_m",
        ),
        (
            r#", "environment": {"wind": {"headwind_mps": 5, "shear": {"profile": "cubic"}}}"#,
            "unknown variant `cubic`",
        ),
        (r#", "initial": {"bodyflap_deg": -90}"#, "$.initial.bodyflap_deg"),
        (
            r#", "transcription": {"refine": {"max_intervals": 10}}"#,
            "transcription.refine.max_intervals = 10",
        ),
        // 100 000 intervals a phase ran silently at 7 GB.
        (
            r#", "transcription": {"intervals": {"glide": 100000}}"#,
            "exceed transcription.refine.max_intervals",
        ),
        (r#", "transcription": {"refine": {"max_intervals": 100000000}}"#, "at most 1000000"),
    ];
    for (patch, want) in cases {
        let (ok, err) = run_check(Some(&base.replace("PATCH", patch)), dir.path());
        assert!(!ok, "{patch} was accepted");
        assert!(err.contains(want), "{patch}: stderr {err:?} lacks {want:?}");
        assert!(!err.contains("panicked"), "{patch}: {err}");
    }
    // A landing's touchdown state is judged by the touchdown box (in a
    // landing problem, the one mode that flies from it).
    let landing = r#"{"schema": "touchdown.problem/1", "mode": "landing" PATCH}"#;
    for (patch, want) in [
        (r#", "landing": {"touchdown": {"theta_deg": 40}}"#, "$.landing.touchdown.theta_deg"),
        (r#", "landing": {"touchdown": {"elevon_deg": 90}}"#, "$.landing.touchdown.elevon_deg"),
        (r#", "limits": {"touchdown": {"vx_max_mps": 50}}"#, "$.landing.touchdown.vx_mps"),
        (
            r#", "landing": {"touchdown": {"theta_deg": 0.0, "vz_mps": -0.1}}, "limits": {"touchdown": {"alpha_min_deg": 2}}"#,
            "$.landing.touchdown",
        ),
    ] {
        let (ok, err) = run_check(Some(&landing.replace("PATCH", patch)), dir.path());
        assert!(!ok && err.contains(want), "{patch}: {err}");
    }
    let (ok, err) = run_check(Some("[1, 2]"), dir.path());
    assert!(!ok && err.contains("$: expected a JSON object (a problem file), found an array"), "{err}");
    let (ok, err) = run_check(Some(r#"{"schema": "touchdown.problem/1", "mode": "hover"}"#), dir.path());
    assert!(!ok && err.contains("$.mode") && err.contains("unknown variant"), "{err}");
    let (ok, err) = run_check(Some(&base.replace("PATCH", "")), dir.path());
    assert!(ok, "the minimal file is valid: {err}");
    let missing = dir.path().join("nothing_here");
    let (ok, err) = run_check(None, &missing);
    assert!(!ok && err.contains("cannot read"), "{err}");
}
