//! A vehicle is its database: the defaults of a vehicle and of its
//! surfaces' limits come from the aerodynamic database it names, scaled
//! from that database's own reference, and `touchdown check` says where
//! each value came from.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use touchdown::io::problem::Problem;
use touchdown::model::vehicle::Source;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A problem in `dir` naming the shipped HL-20 database, with `vehicle`
/// (JSON) as its vehicle.
fn hl20(dir: &Path, mode: &str, vehicle: &str) -> Problem {
    let db = root().join("problems/aero/hl20_subsonic.json");
    let p = dir.join("p.json");
    std::fs::write(
        &p,
        format!(
            r#"{{"schema": "touchdown.problem/1", "mode": "{mode}", "aero": {:?}, "vehicle": {vehicle}}}"#,
            db
        ),
    )
    .unwrap();
    Problem::load(&p).unwrap()
}

#[test]
fn the_hl20_database_with_only_the_mass_set_resolves_to_the_hl20_vehicle() {
    let tmp = tempfile::tempdir().unwrap();
    let p = hl20(tmp.path(), "merged", r#"{"mass_kg": 11000}"#);
    let v = p.model.vehicle;
    // The independent route: the numbers of NASA TM-4302 and TM-107580 as
    // the database's README gives them (area 286.45 ft^2, chord 28.24 ft,
    // span 13.89 ft, Iy 33 594 slug ft^2 at 19 100 lb, the MRP 0.015 of
    // the body length ahead of the CG) and its assumed gear.
    let ft = 0.3048;
    let (m0, iy0) = (19_100.0 * 0.453_592_37, 33_594.0 * 14.593_902_937 * ft * ft);
    let close =
        |a: f64, b: f64, what: &str| assert!((a - b).abs() <= 1e-5 * b.abs().max(1.0), "{what}: {a} vs {b}");
    close(v.mass_kg, 11_000.0, "mass");
    close(v.wing_area_m2, 286.45 * ft * ft, "wing area");
    close(v.cbar_m, 28.24 * ft, "chord");
    close(v.span_m, 13.89 * ft, "span");
    // Iy with the mass: (m / m_db) of the database's.
    close(v.iy_kgm2, iy0 * 11_000.0 / m0, "Iy");
    close(v.mrp_m[0], (0.555 - 0.54) * 28.24 * ft, "MRP forward");
    assert_eq!(v.main_gear_m, [-0.6138, -1.3475]);
    assert_eq!(v.nose_gear_m, [3.885, -0.9873]);
    // Not the Shuttle's: its surfaces, from its database.
    let sf = p.model.surfaces;
    assert_eq!((sf.elevon.range_deg, sf.elevon.rate_degps), ([-30.0, 30.0], 20.0));
    assert_eq!((sf.bodyflap.range_deg, sf.bodyflap.rate_degps), ([0.0, 60.0], 20.0));
    // Each field's source.
    let source = |f: &str| p.sources.iter().find(|(n, _)| *n == f).map(|s| s.1).unwrap();
    assert_eq!(source("mass_kg"), Source::Problem);
    assert!(matches!(source("iy_kgm2"), Source::Scaled(_)), "{:?}", source("iy_kgm2"));
    for f in [
        "wing_area_m2",
        "cbar_m",
        "span_m",
        "mrp_forward_m",
        "mrp_up_m",
        "main_gear_aft_m",
        "main_gear_below_m",
        "nose_gear_forward_m",
        "nose_gear_below_m",
        "limits.elevon_range_deg",
        "limits.elevon_rate_degps",
        "limits.bodyflap_range_deg",
        "limits.bodyflap_rate_degps",
    ] {
        assert_eq!(source(f), Source::Database, "{f}");
    }
    for f in ["xld", "mu_roll", "mu_brake"] {
        assert!(matches!(source(f), Source::Default(_)), "{f}: {:?}", source(f));
    }
    // A smaller wing scales every length from the HL-20's own reference.
    let q = hl20(tmp.path(), "merged", r#"{"wing_area_m2": 13.3060379}"#);
    close(q.model.vehicle.cbar_m, 28.24 * ft / 2f64.sqrt(), "scaled chord");
    let source = |f: &str| q.sources.iter().find(|(n, _)| *n == f).map(|s| s.1).unwrap();
    assert!(matches!(source("cbar_m"), Source::Scaled(_)));
    assert!(matches!(source("iy_kgm2"), Source::Scaled(_)));
}

#[test]
fn the_shuttle_surfaces_are_its_travel_within_its_tables() {
    let p = Problem::load(&root().join("problems/shuttle_landing.json")).unwrap();
    // The thesis' travel ([-40, 25] and [-25, 25] deg) within the data's
    // breakpoints ([-40, 20] and [-11.7, 22.5] deg).
    assert_eq!(p.model.surfaces.elevon.range_deg, [-40.0, 20.0]);
    assert_eq!(p.model.surfaces.bodyflap.range_deg, [-11.7, 22.5]);
    let source = |f: &str| p.sources.iter().find(|(n, _)| *n == f).map(|s| s.1).unwrap();
    assert!(matches!(source("limits.elevon_range_deg"), Source::Within(_)));
    // Echoed into results, so that a results file says what was flown.
    let echo = p.echo();
    assert_eq!(echo["limits"]["bodyflap_range_deg"], serde_json::json!([-11.7, 22.5]));
}

#[test]
fn a_database_without_a_field_the_problem_needs_is_an_error_naming_both() {
    let tmp = tempfile::tempdir().unwrap();
    // The HL-20 tables without their gear or surfaces.
    let mut db: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("problems/aero/hl20_subsonic.json")).unwrap(),
    )
    .unwrap();
    let d = db["vehicle_defaults"].as_object_mut().unwrap();
    d.remove("main_gear_rel_cg_m");
    d.remove("surfaces");
    let path = tmp.path().join("bare.json");
    std::fs::write(&path, db.to_string()).unwrap();
    let p = tmp.path().join("p.json");
    std::fs::write(&p, r#"{"schema": "touchdown.problem/1", "mode": "landing", "aero": "bare.json"}"#)
        .unwrap();
    let e = Problem::load(&p).unwrap_err();
    assert_eq!(e.at, "$.vehicle.main_gear_aft_m");
    assert!(e.reason.contains("bare.json") && e.reason.contains("main_gear_rel_cg_m.aft"), "{}", e.reason);
    // Given by the problem, the gear is found; the surfaces are missed next.
    std::fs::write(
        &p,
        r#"{"schema": "touchdown.problem/1", "mode": "landing", "aero": "bare.json",
            "vehicle": {"main_gear_aft_m": 0.6, "main_gear_below_m": 1.3}}"#,
    )
    .unwrap();
    let e = Problem::load(&p).unwrap_err();
    assert_eq!(e.at, "$.limits.elevon_range_deg");
    assert!(e.reason.contains("surfaces.elevon.travel_deg"), "{}", e.reason);
}

#[test]
fn check_prints_where_each_value_came_from() {
    let tmp = tempfile::tempdir().unwrap();
    let db = root().join("problems/aero/hl20_subsonic.json");
    let p = tmp.path().join("p.json");
    std::fs::write(
        &p,
        format!(r#"{{"schema": "touchdown.problem/1", "mode": "landing", "aero": {db:?}, "vehicle": {{"mass_kg": 11000}}}}"#),
    )
    .unwrap();
    let out =
        std::process::Command::new(env!("CARGO_BIN_EXE_touchdown")).arg("check").arg(&p).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    let line = |f: &str| text.lines().find(|l| l.trim_start().starts_with(f)).unwrap_or_default().to_string();
    assert!(line("mass_kg").ends_with("problem"), "{text}");
    assert!(line("iy_kgm2").contains("scaled by (m / m_db) (S / S_db)"), "{text}");
    assert!(
        line("limits.bodyflap_range_deg").contains("[0.0,60.0]")
            && line("limits.bodyflap_range_deg").ends_with("database")
    );
}

#[test]
fn the_hl20_at_11_t_verifies_and_its_file_is_written() {
    // The merged HL-20 at 11 t: every pass converged and verified, and the
    // open-loop derotation replay left the model's domain, which once
    // made its drift infinite and the results file unwritable.
    let tmp = tempfile::tempdir().unwrap();
    let p = hl20(tmp.path(), "merged", r#"{"mass_kg": 11000}"#);
    let res = touchdown::solve_problem(&p, Default::default()).unwrap();
    assert_eq!(res.verdict, Some(touchdown::Verdict::Feasible), "{:?}", res.notes);
    let out = tmp.path().join("r.json");
    res.write(&out).unwrap();
    let back = touchdown::Results::read(&out).unwrap();
    assert_eq!(back.verdict, Some(touchdown::Verdict::Feasible));
    let drift = back.verification.unwrap().drift;
    assert!(drift.values().all(|d| d.is_finite()), "{drift:?}");
}
