//! Figures are drawn from files: results, sweep summaries, comparisons.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use touchdown::io::compare::{Comparison, Row, COMPARISON_SCHEMA};
use touchdown::io::results::Method;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn assert_png_and_svg(files: &[std::path::PathBuf], must_say: &str) {
    assert!(!files.is_empty());
    let mut said = false;
    for f in files {
        let bytes = std::fs::read(f).unwrap();
        assert!(bytes.len() > 10_000, "{} is only {} bytes", f.display(), bytes.len());
        match f.extension().and_then(|e| e.to_str()) {
            Some("png") => assert_eq!(&bytes[..4], b"\x89PNG", "{}", f.display()),
            Some("svg") => {
                let text = String::from_utf8(bytes).unwrap();
                assert!(text.starts_with("<svg"), "{}", f.display());
                said |= text.contains(must_say);
            }
            other => panic!("unexpected file {other:?}"),
        }
    }
    assert!(said, "no figure says {must_say:?}");
    // No temporary file is left behind.
    let dir = files[0].parent().unwrap();
    for e in std::fs::read_dir(dir).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().into_owned();
        assert!(!n.contains(".tmp"), "left over: {n}");
    }
}

#[test]
fn a_sequential_result_gives_the_descent_and_the_landing_figures() {
    let tmp = tempfile::tempdir().unwrap();
    let files = touchdown::plot::plot(&root().join("results/shuttle_sequential.json"), tmp.path()).unwrap();
    let names: Vec<String> =
        files.iter().map(|f| f.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(
        names,
        [
            "shuttle_sequential_descent.png",
            "shuttle_sequential_descent.svg",
            "shuttle_sequential_landing.png",
            "shuttle_sequential_landing.svg",
            "shuttle_sequential_verification.png",
            "shuttle_sequential_verification.svg",
            "shuttle_sequential_mesh.png",
            "shuttle_sequential_mesh.svg"
        ]
    );
    assert_png_and_svg(&files, "Angle of attack");
    let landing = std::fs::read_to_string(&files[3]).unwrap();
    assert!(landing.contains("Pitch rate") && landing.contains("at nose-gear contact"));
    let mesh = std::fs::read_to_string(&files[7]).unwrap();
    assert!(mesh.contains("Intervals per phase") && mesh.contains("local tolerance"));
}

#[test]
fn a_landing_result_gives_only_the_landing_figure() {
    let tmp = tempfile::tempdir().unwrap();
    let files = touchdown::plot::plot(&root().join("results/shuttle_landing.json"), tmp.path()).unwrap();
    assert_eq!(files.len(), 6, "the landing, the re-integration check and the mesh history");
    assert_png_and_svg(&files[..2], "Distance from touchdown");
}

#[test]
fn a_sweep_summary_gives_the_feasibility_map() {
    let tmp = tempfile::tempdir().unwrap();
    let files = touchdown::plot::plot(&root().join("results/sweep_thesis/summary.json"), tmp.path()).unwrap();
    assert_png_and_svg(&files, "feasible (binding limit, margin)");
    let svg = std::fs::read_to_string(&files[1]).unwrap();
    // Each feasible cell names its binding limit (nz_max binds at 10 t),
    // each infeasible one its violated limits with the amounts.
    assert!(svg.contains("binds: nz max"), "no binding limit on the map");
    assert!(svg.contains("nose q +"), "no violation amount on the map");
    for panel in ["= 1.5", "wing area, m²", "mass, kg"] {
        assert!(svg.contains(panel), "{panel}");
    }
}

#[test]
fn a_comparison_gives_bars_per_method() {
    let tmp = tempfile::tempdir().unwrap();
    let rows = vec![
        Row {
            case: "a".into(),
            method: Method::Collocation,
            feasible: true,
            wall_time_s: 2.0,
            evaluations: 400,
            ..Default::default()
        },
        Row {
            case: "a".into(),
            method: Method::Shooting,
            wall_time_s: 90.0,
            evaluations: 9000,
            ..Default::default()
        },
    ];
    let c = Comparison {
        schema: COMPARISON_SCHEMA.into(),
        name: "t".into(),
        totals: touchdown::compare::totals(&rows),
        rows,
        notes: vec![],
    };
    let path = tmp.path().join("comparison.json");
    std::fs::write(&path, serde_json::to_string(&c).unwrap()).unwrap();
    let files = touchdown::plot::plot(&path, &tmp.path().join("fig")).unwrap();
    assert_png_and_svg(&files, "Wall time");
}

#[test]
fn a_file_of_another_kind_is_refused_with_its_schema() {
    let tmp = tempfile::tempdir().unwrap();
    let e = touchdown::plot::plot(&root().join("problems/shuttle_descent.json"), tmp.path()).unwrap_err();
    let msg = format!("{e:#}");
    assert!(msg.contains("$.schema") && msg.contains("touchdown.problem/1"), "{msg}");
    assert!(touchdown::plot::plot(&tmp.path().join("missing.json"), tmp.path()).is_err());
}

#[test]
fn files_of_the_same_name_are_told_apart_by_their_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let summary = root().join("results/sweep_thesis/summary.json");
    let mut files = Vec::new();
    for d in ["collocation", "shooting"] {
        std::fs::create_dir_all(tmp.path().join(d)).unwrap();
        let f = tmp.path().join(d).join("summary.json");
        std::fs::copy(&summary, &f).unwrap();
        files.push(f);
    }
    let out = tmp.path().join("fig");
    touchdown::plot::plot_files(&files, Some(&out)).unwrap();
    for d in ["collocation", "shooting"] {
        assert!(out.join(format!("{d}_summary_map.png")).is_file(), "{d}");
    }
    assert!(!out.join("summary_map.png").exists());
    // The same file twice would draw over itself: refused, nothing drawn.
    let twice = [files[0].clone(), files[0].clone()];
    let out2 = tmp.path().join("fig2");
    let e = touchdown::plot::plot_files(&twice, Some(&out2)).unwrap_err();
    assert!(format!("{e:#}").contains("overwrite"), "{e:#}");
    assert!(!out2.exists());
}

#[test]
fn requirement_curves_are_drawn_alone_and_over_the_map() {
    use touchdown::io::requirement::{RequirementFile, RequirementPoint, REQUIREMENT_SCHEMA};
    use touchdown::io::results::Verdict;
    use touchdown::model::vehicle::DesignParam;
    let tmp = tempfile::tempdir().unwrap();
    let point = |m: f64, xld: f64, s: f64, end: bool| RequirementPoint {
        at: [("mass_kg".to_string(), m), ("xld".to_string(), xld)].into_iter().collect(),
        verdict: Verdict::Feasible,
        value: Some(s),
        at_range_end: end,
        ..Default::default()
    };
    let r = RequirementFile {
        schema: REQUIREMENT_SCHEMA.into(),
        name: "curves".into(),
        param: Some(DesignParam::WingArea),
        range: [25.0, 300.0],
        points: vec![
            point(10e3, 1.0, 25.0, true),
            point(55e3, 1.0, 90.0, false),
            point(100e3, 1.0, 150.0, false),
        ],
        ..Default::default()
    };
    let path = tmp.path().join("curves.json");
    r.write(&path).unwrap();
    let summary = root().join("results/sweep_thesis/summary.json");
    let files = touchdown::plot::plot_files(&[summary, path], Some(tmp.path())).unwrap();
    let names: Vec<String> =
        files.iter().map(|f| f.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(names, ["summary_map.png", "summary_map.svg", "curves_curves.png", "curves_curves.svg"]);
    assert_png_and_svg(&files[..2], "requirement solved");
    assert_png_and_svg(&files[2..], "smallest wing area");
}

#[test]
fn an_xld_requirement_is_drawn_on_the_map_turned_to_xld() {
    use touchdown::io::requirement::{RequirementFile, RequirementPoint, REQUIREMENT_SCHEMA};
    use touchdown::io::results::Verdict;
    use touchdown::model::vehicle::DesignParam;
    let tmp = tempfile::tempdir().unwrap();
    let point = |m: f64, s: f64, xld: f64| RequirementPoint {
        at: [("mass_kg".to_string(), m), ("wing_area_m2".to_string(), s)].into_iter().collect(),
        verdict: Verdict::Feasible,
        value: Some(xld),
        ..Default::default()
    };
    let r = RequirementFile {
        schema: REQUIREMENT_SCHEMA.into(),
        name: "band".into(),
        param: Some(DesignParam::Xld),
        maximize: true,
        range: [0.5, 3.0],
        points: vec![point(10e3, 200.0, 2.9), point(55e3, 200.0, 2.1), point(100e3, 200.0, 1.6)],
        ..Default::default()
    };
    let path = tmp.path().join("band.json");
    r.write(&path).unwrap();
    let summary = root().join("results/sweep_thesis/summary.json");
    let files = touchdown::plot::plot_files(&[summary, path], Some(tmp.path())).unwrap();
    let names: Vec<String> =
        files.iter().map(|f| f.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(
        names,
        [
            "summary_map.png",
            "summary_map.svg",
            "summary_map_xld.png",
            "summary_map_xld.svg",
            "band_curves.png",
            "band_curves.svg"
        ]
    );
    // The wing-area map has no XLD curve; the turned map has it, with the
    // wing area in its panels and XLD across.
    let svg = |f: &std::path::Path| std::fs::read_to_string(f).unwrap();
    assert!(!svg(&files[1]).contains("requirement solved"));
    let turned = svg(&files[3]);
    for text in ["requirement solved", "XLD (lift factor)", "wing area, m² = 200"] {
        assert!(turned.contains(text), "{text}");
    }
    assert!(!turned.contains("dashed: smallest feasible"));
    assert_png_and_svg(&files[2..4], "requirement solved");
}

#[test]
fn a_robust_requirement_is_drawn_at_its_robust_values_with_its_flights() {
    let tmp = tempfile::tempdir().unwrap();
    let file = root().join("results/sweep_thesis_wing_area_m2_xld1_p0.5.json");
    let files = touchdown::plot::plot_files(std::slice::from_ref(&file), Some(tmp.path())).unwrap();
    let svg: String = files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "svg"))
        .map(|f| std::fs::read_to_string(f).unwrap())
        .collect();
    // What each point must say, read from the file itself.
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    assert!(svg.contains(&format!("with P ≥ {}", v["robust"]["probability"])));
    let mut reached = 0;
    for p in v["points"].as_array().unwrap() {
        let rb = &p["robust"];
        let nominal = format!("(nominal {:.1})", p["value"].as_f64().unwrap());
        let (value, words) = if rb["verdict"] == "reached" {
            reached += 1;
            (rb["value"].as_f64().unwrap(), format!("{}/{} landed {nominal}", rb["landed"], rb["samples"]))
        } else {
            (rb["best_value"].as_f64().unwrap(), format!("best {}/{} {nominal}", rb["landed"], rb["samples"]))
        };
        // The robust value, not the nominal one, is the point.
        // Written to 0.1, a whole number without its ".0".
        let v1 = format!("{value:.1}");
        let label = format!("{}: {words}", v1.strip_suffix(".0").unwrap_or(&v1));
        assert!(svg.contains(&label), "no point says {label:?}");
    }
    assert!(reached > 0 && reached < 5, "the file has reached and unreached points");
    assert!(svg.contains(&format!("({reached} of 5 points reached")));
    assert!(svg.contains("robust requirement (ring: not reached"));
}

#[test]
fn a_one_axis_sweep_gets_its_trend_figure_with_the_limits() {
    use touchdown::io::sweep::Summary;
    let tmp = tempfile::tempdir().unwrap();
    // The thesis grid's 200 m^2 / XLD 1 column as a sweep of the mass alone.
    let mut s = Summary::read(&root().join("results/sweep_thesis/summary.json")).unwrap();
    s.cases.retain(|c| c.config["wing_area_m2"] == 200.0 && c.config["xld"] == 1.0);
    for c in &mut s.cases {
        c.config.retain(|k, _| k == "mass_kg");
    }
    s.axes.retain(|k, _| k == "mass_kg");
    assert_eq!(s.cases.len(), 5);
    let path = tmp.path().join("column.json");
    std::fs::write(&path, serde_json::to_string(&s).unwrap()).unwrap();
    let files = touchdown::plot::plot(&path, &tmp.path().join("fig")).unwrap();
    let trend: Vec<_> =
        files.iter().filter(|f| f.to_string_lossy().contains("column_trend")).cloned().collect();
    assert_eq!(trend.len(), 2, "{files:?}");
    assert_png_and_svg(&trend, "Stopping distance after touchdown");
    let svg =
        std::fs::read_to_string(trend.iter().find(|f| f.extension().unwrap() == "svg").unwrap()).unwrap();
    for text in ["Touchdown ground speed", "limit", "5 cases, 5 verified feasible", "mass, kg"] {
        assert!(svg.contains(text), "{text}");
    }
    // A grid of more axes has none.
    let grid =
        touchdown::plot::plot(&root().join("results/sweep_thesis/summary.json"), &tmp.path().join("g"))
            .unwrap();
    assert!(grid.iter().all(|f| !f.to_string_lossy().contains("_trend")), "{grid:?}");
}
