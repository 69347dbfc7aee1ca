//! The file formats: a problem survives the trip through a results file's
//! `$.problem`, a results file survives writing and reading, and every
//! shipped output reads with the typed readers.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use touchdown::io::compare::Comparison;
use touchdown::io::problem::{AeroSource, Problem, ProblemFile};
use touchdown::io::results::{Method, Results};
use touchdown::io::sweep::Summary;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The aero path of a problem file resolved against its directory.
fn aero_of(file: &ProblemFile, dir: &Path) -> PathBuf {
    match &file.aero {
        AeroSource::File(rel) => std::fs::canonicalize(dir.join(rel)).unwrap(),
        AeroSource::Polynomial { .. } => PathBuf::new(),
    }
}

#[test]
fn a_problem_file_survives_the_trip_through_the_results_echo() {
    let tmp = tempfile::tempdir().unwrap();
    for name in ["shuttle_descent", "shuttle_landing", "shuttle_sequential", "shuttle_merged"] {
        let path = root().join("problems").join(format!("{name}.json"));
        let p = Problem::load(&path).unwrap();
        let res = touchdown::report::results(&p, Method::Collocation, &[]);
        let out = tmp.path().join("deep/dir").join(format!("{name}.json"));
        res.write(&out).unwrap();
        let back = Results::read(&out).unwrap();
        let aero = back.problem["aero"].as_str().unwrap();
        assert!(!Path::new(aero).is_absolute(), "{name}: an absolute path was written: {aero}");
        // $.problem written as a problem file beside the results file.
        let again = out.with_extension("problem.json");
        std::fs::write(&again, serde_json::to_string_pretty(&back.problem).unwrap()).unwrap();
        let q = Problem::load(&again).unwrap();
        assert_eq!(aero_of(&q.file, again.parent().unwrap()), aero_of(&p.file, path.parent().unwrap()));
        let (mut a, mut b) = (p.file.clone(), q.file.clone());
        a.aero = AeroSource::default();
        b.aero = AeroSource::default();
        assert_eq!(a, b, "{name}: the echo is not the problem");
        assert_eq!(p.model.vehicle, q.model.vehicle);
    }
}

#[test]
fn a_results_file_reads_back_equal_to_what_was_written() {
    let tmp = tempfile::tempdir().unwrap();
    let p = Problem::load(&root().join("problems/shuttle_landing.json")).unwrap();
    let opts = touchdown::solve::SolveOptions { no_refine: true, ..Default::default() };
    let mut p20 = p.clone();
    p20.file.transcription.intervals.derotation = 20;
    p20.file.transcription.intervals.braking = 10;
    let res = touchdown::solve::solve_problem(&p20, opts).unwrap();
    let out = tmp.path().join("r.json");
    res.write(&out).unwrap();
    let mut back = Results::read(&out).unwrap();
    // Only the aero path differs: relative to the file once written.
    assert_ne!(back.problem["aero"], res.problem["aero"]);
    back.problem["aero"] = res.problem["aero"].clone();
    assert_eq!(back, res);
}

#[test]
fn every_shipped_output_reads_with_its_reader() {
    let mut seen = 0;
    let mut stack = vec![root().join("results")];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let path = e.unwrap().path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            if path.extension().and_then(|x| x.to_str()) != Some("json") {
                continue;
            }
            let text = std::fs::read_to_string(&path).unwrap();
            let v: serde_json::Value = serde_json::from_str(&text).unwrap();
            match v.get("schema").and_then(|s| s.as_str()) {
                Some("touchdown.results/1") => drop(Results::read(&path).unwrap()),
                Some("touchdown.sweep-summary/1") => drop(Summary::read(&path).unwrap()),
                Some("touchdown.comparison/1") => drop(Comparison::read(&path).unwrap()),
                Some("touchdown.bench/1") => drop(touchdown::io::bench::Bench::read(&path).unwrap()),
                Some("touchdown.requirement/1") => {
                    let r = touchdown::io::requirement::RequirementFile::read(&path).unwrap();
                    for p in r.points.iter().filter_map(|p| p.results.as_ref()) {
                        let aero = p.problem["aero"].as_str().unwrap_or_default();
                        assert!(!Path::new(aero).is_absolute(), "{}: absolute aero {aero}", path.display());
                    }
                }
                Some("touchdown.sweep/1") => {
                    let base = v["base"].as_str().unwrap();
                    assert!(!Path::new(base).is_absolute(), "{}: absolute base {base}", path.display());
                    touchdown::io::sweep::Sweep::load(&path).unwrap();
                }
                // A sweep case's problem (a run writes them beside its cases).
                Some("touchdown.problem/1") => drop(Problem::load(&path).unwrap()),
                Some("touchdown.sweep-manifest/1") => {
                    // Written by every sweep run (not shipped: it names the
                    // database by its absolute path on the machine that ran).
                    let _: touchdown::io::sweep::Manifest = serde_json::from_str(&text).unwrap();
                }
                Some("touchdown.dispersions/1") => {
                    let r = touchdown::dispersion::DispersionResults::read(&path).unwrap();
                    // Its statistics are those of its records.
                    let landed = r.samples.iter().filter(|s| s.landed).count() as u64;
                    assert_eq!(
                        (r.probability.landed, r.probability.samples),
                        (landed, r.samples.len() as u64)
                    );
                    assert!(
                        !Path::new(&r.plan).is_absolute(),
                        "{}: absolute plan {}",
                        path.display(),
                        r.plan
                    );
                }
                other => panic!("{}: unknown schema {other:?}", path.display()),
            }
            seen += 1;
        }
    }
    assert!(seen >= 10, "only {seen} files");
}

#[test]
fn a_non_finite_number_is_written_as_null_with_a_note_and_only_a_judged_one_changes_the_verdict() {
    use touchdown::io::results::Verdict;
    let shipped = Path::new(env!("CARGO_MANIFEST_DIR")).join("results/shuttle_landing.json");
    let r = Results::read(&shipped).unwrap();
    assert_eq!(r.verdict, Some(Verdict::Feasible));
    let tmp = tempfile::tempdir().unwrap();
    // Information (a time, the open-loop drift): written as null, the
    // verdict stands, a note says where.
    let mut info = r.clone();
    info.phases[0].t[1] = f64::NAN;
    info.verification.as_mut().unwrap().drift.insert("derotation".into(), f64::INFINITY);
    let out = tmp.path().join("info.json");
    info.write(&out).unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert!(v["phases"][0]["t"][1].is_null() && v["verification"]["drift"]["derotation"].is_null());
    let back = Results::read(&out).unwrap();
    assert!(back.phases[0].t[1].is_nan());
    assert_eq!(back.verdict, Some(Verdict::Feasible));
    for at in ["$.phases[0].t[1]", "$.verification.drift.derotation"] {
        assert!(
            back.notes.iter().any(|n| n.contains(at) && n.contains("written as null")),
            "{:?}",
            back.notes
        );
    }
    // A number the verdict rests on: the file is written, the verdict is
    // undecided, and the note says why.
    let mut judged = r;
    judged.verification.as_mut().unwrap().max_local_error = f64::NAN;
    let out = tmp.path().join("judged.json");
    judged.write(&out).unwrap();
    let back = Results::read(&out).unwrap();
    assert_eq!(back.verdict, Some(Verdict::Undecided));
    assert!(!back.feasible);
    assert!(back
        .notes
        .iter()
        .any(|n| n.contains("$.verification.max_local_error") && n.contains("rests on it")));
}

#[test]
fn the_shipped_wing_requirement_lies_within_the_grid_s_brackets() {
    use touchdown::io::requirement::RequirementFile;
    use touchdown::io::results::Verdict;
    // Two independent routes: the grid's ordinary solves at fixed wing
    // areas, and the requirement NLP with the wing area free.
    let s = Summary::read(&root().join("results/sweep_thesis/summary.json")).unwrap();
    let mut points = Vec::new();
    for e in std::fs::read_dir(root().join("results")).unwrap() {
        let path = e.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name.starts_with("sweep_thesis_wing_area_m2") && name.ends_with(".json") {
            let f = RequirementFile::read(&path).unwrap();
            // The robust runs repeat the nominal points (checked below).
            if f.robust.is_none() {
                points.extend(f.points);
            }
        }
    }
    assert_eq!(points.len(), 15, "the five thesis masses at three XLD values");
    let mut decided = 0;
    for p in &points {
        let (m, xld) = (p.at["mass_kg"], p.at["xld"]);
        let at = |v: Verdict| {
            s.cases
                .iter()
                .filter(move |c| c.config["mass_kg"] == m && c.config["xld"] == xld && c.verdict == v)
                .map(|c| c.config["wing_area_m2"])
        };
        let infeasible = at(Verdict::Infeasible).fold(f64::NEG_INFINITY, f64::max);
        let feasible = at(Verdict::Feasible).fold(f64::INFINITY, f64::min);
        match p.verdict {
            Verdict::Feasible => {
                let v = p.value.unwrap();
                assert!(
                    infeasible < v && v <= feasible * (1.0 + 1e-9),
                    "{m} kg, XLD {xld}: S_min {v} outside the grid's bracket ({infeasible}, {feasible}]"
                );
                // Verified, with the vehicle resolved at the answer.
                let res = p.results.as_ref().unwrap();
                let ver = res.verification.as_ref().unwrap();
                assert!(res.feasible && ver.max_local_error <= 1e-3 && ver.max_constraint_violation <= 1e-6);
                assert_eq!(res.vehicle.unwrap().wing_area_m2, v);
                assert!(!p.binding.is_empty());
                decided += 1;
            }
            // Every grid row has a feasible wing in the range: "none in
            // range" would contradict the grid.
            Verdict::Infeasible => {
                panic!("{m} kg, XLD {xld}: infeasible, but the grid lands at {feasible} m^2")
            }
            Verdict::Undecided => assert!(p.value.is_none() && !p.notes.is_empty(), "{m} kg, XLD {xld}"),
        }
    }
    assert_eq!(decided, points.len(), "every point decided");
    // The robust runs solved each point's nominal requirement again (from
    // other starts: continuation within a curve only): the same answers.
    for name in ["sweep_thesis_wing_area_m2_p0.99.json", "sweep_thesis_wing_area_m2_xld1_p0.5.json"] {
        let f = RequirementFile::read(&root().join("results").join(name)).unwrap();
        assert!(f.robust.is_some(), "{name}");
        for p in &f.points {
            let twin = points.iter().find(|q| q.at == p.at).unwrap();
            let (a, b) = (p.value.unwrap(), twin.value.unwrap());
            assert!((a - b).abs() <= 1e-3 * b, "{name} {:?}: nominal {a} against {b}", p.at);
        }
    }
}

#[test]
fn the_shipped_xld_band_holds_the_grid_s_feasible_lift_factors_and_no_infeasible_one() {
    use touchdown::io::requirement::RequirementFile;
    use touchdown::io::results::Verdict;
    // The band's edges come from requirement NLPs with XLD free; the grid's
    // verdicts from ordinary solves at XLD 1, 1.5 and 2.
    let s = Summary::read(&root().join("results/sweep_thesis/summary.json")).unwrap();
    let read = |edge: &str| {
        let r = RequirementFile::read(&root().join(format!("results/sweep_thesis_xld_{edge}_s200.json")))
            .unwrap();
        assert_eq!(r.maximize, edge == "max");
        r.points
    };
    let (lower, upper) = (read("min"), read("max"));
    assert_eq!((lower.len(), upper.len()), (5, 5), "the five thesis masses");
    for (lo, hi) in lower.iter().zip(&upper) {
        let m = lo.at["mass_kg"];
        assert_eq!((hi.at["mass_kg"], lo.at["wing_area_m2"], hi.at["wing_area_m2"]), (m, 200.0, 200.0));
        for p in [lo, hi] {
            assert_eq!(p.verdict, Verdict::Feasible, "{m} kg: {:?}", p.notes);
            let res = p.results.as_ref().unwrap();
            assert!(res.feasible && res.vehicle.unwrap().xld == p.value.unwrap(), "{m} kg");
        }
        let (a, b) = (lo.value.unwrap(), hi.value.unwrap());
        assert!(a <= b, "{m} kg: band [{a}, {b}]");
        let mut checked = 0;
        for c in s.cases.iter().filter(|c| c.config["mass_kg"] == m && c.config["wing_area_m2"] == 200.0) {
            let x = c.config["xld"];
            let inside = a * (1.0 - 1e-9) <= x && x <= b * (1.0 + 1e-9);
            match c.verdict {
                Verdict::Feasible => assert!(inside, "{m} kg: the grid lands at XLD {x}, outside [{a}, {b}]"),
                Verdict::Infeasible => {
                    assert!(!inside, "{m} kg: the grid fails at XLD {x}, inside [{a}, {b}]")
                }
                Verdict::Undecided => continue,
            }
            checked += 1;
        }
        assert_eq!(checked, 3, "{m} kg: three grid XLD decided");
    }
}

#[test]
fn every_shipped_result_names_its_aero_database_relative_to_its_own_directory() {
    // A file written elsewhere and moved here would name a path of that
    // place (a requirement file written under /tmp did).
    let mut checked = 0;
    let mut visit = |file: &std::path::Path, v: &serde_json::Value| {
        let mut stack = vec![v];
        while let Some(v) = stack.pop() {
            match v {
                serde_json::Value::Object(m) => {
                    if let (Some(serde_json::Value::String(a)), Some(_)) = (m.get("aero"), m.get("schema")) {
                        let at = file.parent().unwrap().join(a);
                        assert!(
                            !std::path::Path::new(a).is_absolute() && at.is_file(),
                            "{}: {a}",
                            file.display()
                        );
                        checked += 1;
                    }
                    stack.extend(m.values());
                }
                serde_json::Value::Array(a) => stack.extend(a),
                _ => {}
            }
        }
    };
    for e in std::fs::read_dir(root().join("results")).unwrap() {
        let path = e.unwrap().path();
        if path.extension().is_some_and(|x| x == "json") {
            let v: serde_json::Value =
                serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
            visit(&path, &v);
        }
    }
    assert!(checked >= 4 + 15, "{checked} problems checked");
}

#[test]
fn the_shipped_wind_sweep_is_decided_with_its_tailwind_limit_and_a_headwind_lowers_the_touchdown_speed() {
    use touchdown::io::results::Verdict;
    let s = Summary::read(&root().join("results/sweep_wind/summary.json")).unwrap();
    let axis = "environment.wind.headwind_mps";
    let mut cases: Vec<_> = s.cases.iter().collect();
    cases.sort_by(|a, b| a.config[axis].total_cmp(&b.config[axis]));
    assert_eq!(cases.len(), 12);
    // The tailwind limit: every wind from -23 to 15 m/s lands, none from
    // -24 m/s down, and what stops those is the nose-contact pitch rate.
    for c in &cases {
        let w = c.config[axis];
        if w >= -23.0 {
            assert_eq!(c.verdict, Verdict::Feasible, "headwind {w} m/s");
        } else {
            assert_eq!(c.verdict, Verdict::Infeasible, "headwind {w} m/s");
            assert!(c.violations.iter().any(|v| v.limit == "nose_contact_q_degps"), "{:?}", c.violations);
        }
    }
    let cases: Vec<_> = cases.into_iter().filter(|c| c.verdict == Verdict::Feasible).collect();
    // The touchdown limit is on the ground speed: a headwind lets the
    // vehicle touch down slower over the ground, never faster. (The
    // stopping distance is not the descent's objective, and across these
    // local optima it is not monotone: README, "Wind".)
    for w in cases.windows(2) {
        let (va, vb) = (w[0].touchdown.as_ref().unwrap().vx_mps, w[1].touchdown.as_ref().unwrap().vx_mps);
        assert!(va >= vb - 1e-6 && va <= 100.0 + 1e-6, "touchdown {va} then {vb} m/s");
    }
    let v = |w: f64| cases.iter().find(|c| c.config[axis] == w).unwrap().touchdown.as_ref().unwrap().vx_mps;
    assert!(v(15.0) < v(0.0) - 10.0, "a 15 m/s headwind touches down {} m/s slower", v(0.0) - v(15.0));
}

#[test]
fn the_shipped_hl20_results_say_what_the_readme_says_and_agree_with_each_other() {
    use touchdown::io::requirement::RequirementFile;
    use touchdown::io::results::Verdict;
    let seq = Results::read(&root().join("results/hl20_sequential.json")).unwrap();
    assert_eq!(seq.verdict, Some(Verdict::Infeasible));
    let v = seq.violations.iter().find(|v| v.limit == "nose_contact_q_degps").expect("the nose contact");
    assert!(v.needed > 20.0 && v.limit_value == 5.0, "{v:?}");
    let merged = Results::read(&root().join("results/hl20_merged.json")).unwrap();
    assert_eq!(merged.verdict, Some(Verdict::Feasible));
    assert!(merged.feasible && merged.violations.is_empty());
    // Planned with the rollout the flare touches down faster than alone.
    let (ts, tm) = (seq.touchdown.unwrap(), merged.touchdown.unwrap());
    assert!(tm.vx_mps > ts.vx_mps + 5.0, "{} vs {}", tm.vx_mps, ts.vx_mps);
    // Two separate solves, one varying the area at the HL-20's mass, one
    // the mass at its area, both limited by the touchdown speed: the wing
    // loading they end at is nearly the same (the area also scales the
    // lengths and Iy, the mass does not).
    let vehicle = merged.vehicle.unwrap();
    let s_min = RequirementFile::read(&root().join("results/hl20_merged_wing_area_m2.json")).unwrap();
    let m_max = RequirementFile::read(&root().join("results/hl20_merged_mass_kg.json")).unwrap();
    let (s, m) = (s_min.points[0].value.unwrap(), m_max.points[0].value.unwrap());
    assert!(s < vehicle.wing_area_m2 && m > vehicle.mass_kg);
    let (wa, wb) = (vehicle.mass_kg / s, m / vehicle.wing_area_m2);
    assert!((wa / wb - 1.0).abs() < 0.05, "{wa} vs {wb} kg/m^2");
}
