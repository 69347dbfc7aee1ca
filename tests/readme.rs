//! The README's commands work: each example line has a fast variant here
//! (same subcommand and options, smaller inputs or temporary outputs) that
//! runs the binary and checks that its outputs exist and parse. A README
//! line without a variant, or a variant whose line left the README, fails.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::Command;
use touchdown::io::results::{Method, Status};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn run(args: &[String]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_touchdown")).args(args).current_dir(root()).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    // The coarse merged stand-in (one mesh pass of 60 + 16 intervals) may
    // end `undecided` (exit 2: finished and written, no verdict); every
    // other command must succeed.
    let coarse = args.iter().any(|a| a.ends_with("merged_problem.json"));
    // The comparison's shooting side, on a swarm of a few particles, may
    // end undecided too (exit 2), its collocation side feasible.
    let shooting = args.first().is_some_and(|a| a == "compare");
    let ok = out.status.success()
        || (coarse && out.status.code() == Some(2) && text.contains("verdict undecided"))
        || (shooting && out.status.code() == Some(2) && text.contains("runs without a verdict"));
    assert!(ok, "touchdown {}: {text}", args.join(" "));
    text
}

fn results(p: &Path) -> touchdown::io::results::Results {
    touchdown::io::results::Results::read(p).unwrap_or_else(|e| panic!("{e}"))
}

/// The README's example lines (after `cargo run --release -- `).
fn readme_examples() -> Vec<String> {
    let text = std::fs::read_to_string(root().join("README.md")).unwrap();
    text.lines()
        .filter_map(|l| l.trim().strip_prefix("cargo run --release -- "))
        .map(|l| l.split('#').next().unwrap_or("").trim().to_string())
        .collect()
}

/// The merged baseline on a coarse mesh with one refinement pass: the same
/// command, seconds instead of a quarter of a minute.
fn coarse_merged_problem(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("problems/shuttle_merged.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["aero"] = root().join("problems/aero/shuttle_subsonic.json").display().to_string().into();
    v["transcription"] = serde_json::json!({"refine": {
        "start_intervals": {"glide": 40, "flare": 20, "derotation": 10, "braking": 6}, "max_passes": 1
    }});
    let p = dir.join("merged_problem.json");
    std::fs::write(&p, v.to_string()).unwrap();
    p
}

/// A small shooting budget on the sequential baseline.
fn small_shooting_problem(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(root().join("problems/shuttle_sequential.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["aero"] = root().join("problems/aero/shuttle_subsonic.json").display().to_string().into();
    v["shooting"] =
        serde_json::json!({"particles": 6, "swarm_iterations": 2, "local_max_iter": 2, "landing_knots": 10});
    let p = dir.join("small.json");
    std::fs::write(&p, v.to_string()).unwrap();
    p
}

/// A sweep file `NAME.json` in `dir` over the baseline landing with the
/// grid `grid` (JSON); returns its path.
fn landing_sweep(dir: &std::path::Path, name: &str, grid: &str) -> String {
    let path = dir.join(format!("{name}.json"));
    let base = root().join("problems/shuttle_landing.json");
    let text = format!(
        r#"{{"schema": "touchdown.sweep/1", "name": "{name}", "base": "{}", "grid": {grid}}}"#,
        base.display()
    );
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

#[test]
fn every_readme_command_runs_and_writes_files_that_parse() {
    let tmp = tempfile::tempdir().unwrap();
    let t = |name: &str| tmp.path().join(name).display().to_string();
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<String>>();
    let small = small_shooting_problem(tmp.path()).display().to_string();
    let coarse_merged = coarse_merged_problem(tmp.path()).display().to_string();
    let sweep = landing_sweep(tmp.path(), "s", r#"{"mass_kg": [85230, 90000]}"#);
    // The wind sweep's axis on the landing (seconds, not minutes).
    let wind_sweep = landing_sweep(tmp.path(), "w", r#"{"environment.wind.headwind_mps": [-5, 0]}"#);

    // The quick start's main command (with a temporary output).
    let text = run(&s(&["solve", "problems/shuttle_sequential.json", "--out", &t("seq.json")]));
    assert!(text.contains("verified feasible: true"), "{text}");
    assert!(results(&tmp.path().join("seq.json")).feasible);

    let variants: Vec<(&str, Vec<String>)> = vec![
        (
            "solve problems/shuttle_descent.json --out results/descent.json",
            s(&["solve", "problems/shuttle_descent.json", "--out", &t("descent.json")]),
        ),
        (
            "solve problems/shuttle_merged.json -v",
            s(&["solve", &coarse_merged, "-v", "--out", &t("merged.json")]),
        ),
        ("plot results/shuttle_sequential.json", s(&["plot", &t("seq.json"), "--out", &t("fig")])),
        (
            "solve problems/shuttle_landing.json",
            s(&["solve", "problems/shuttle_landing.json", "--out", &t("landing.json")]),
        ),
        ("compare problems/shuttle_sequential.json", s(&["compare", &small, "--out", &t("cmp")])),
        (
            "solve problems/shuttle_sequential.json --method shooting",
            s(&["solve", &small, "--method", "shooting", "--out", &t("shoot.json")]),
        ),
        (
            "sweep problems/sweep_thesis.json --jobs 2",
            s(&["sweep", &sweep, "--jobs", "2", "--out", &t("sweep")]),
        ),
        (
            "solve problems/hl20_merged.json",
            s(&["solve", "problems/hl20_merged.json", "--out", &t("hl20.json")]),
        ),
        (
            "requirement problems/hl20_merged.json --minimize wing_area_m2 --range 10,60",
            s(&[
                "requirement",
                "problems/hl20_merged.json",
                "--minimize",
                "wing_area_m2",
                "--range",
                "10,60",
                "--out",
                &t("hl20_req.json"),
            ]),
        ),
        (
            "sweep problems/sweep_wind.json --jobs 2",
            s(&["sweep", &wind_sweep, "--jobs", "2", "--out", &t("wind")]),
        ),
        ("plot results/sweep_wind/summary.json", s(&["plot", &t("wind/summary.json"), "--out", &t("fig")])),
        (
            "plot results/sweep_thesis/summary.json",
            s(&["plot", &t("sweep/summary.json"), "--out", &t("fig")]),
        ),
        ("report results/sweep_thesis", s(&["report", &t("sweep"), "--out", &t("page.html")])),
        (
            "requirement problems/sweep_thesis.json --minimize wing_area_m2 --range 25,300",
            s(&[
                "requirement",
                &sweep,
                "--minimize",
                "wing_area_m2",
                "--range",
                "25,300",
                "--out",
                &t("req.json"),
            ]),
        ),
        (
            "requirement problems/sweep_thesis.json --minimize xld --range 0.5,3 --at wing_area_m2=200",
            s(&["requirement", &sweep, "--minimize", "xld", "--range", "0.5,3", "--at", "wing_area_m2=200"])
                .into_iter()
                .chain(s(&["--out", &t("xmin.json")]))
                .collect(),
        ),
        (
            "requirement problems/sweep_thesis.json --maximize xld --range 0.5,3 --at wing_area_m2=200",
            s(&["requirement", &sweep, "--maximize", "xld", "--range", "0.5,3", "--at", "wing_area_m2=200"])
                .into_iter()
                .chain(s(&["--out", &t("xmax.json")]))
                .collect(),
        ),
        (
            "plot results/sweep_thesis/summary.json results/sweep_thesis_wing_area_m2.json",
            s(&["plot", &t("sweep/summary.json"), &t("req.json"), "--out", &t("fig")]),
        ),
        (
            "sweep problems/sweep_thesis.json --shard 1/2 --out results/part1",
            s(&["sweep", &sweep, "--shard", "1/2", "--out", &t("part1")]),
        ),
        ("merge results/part1 results/part2", {
            run(&s(&["sweep", &sweep, "--shard", "2/2", "--out", &t("part2")]));
            s(&["merge", &t("part1"), &t("part2")])
        }),
        (
            "simulate problems/shuttle_descent.json --out results/guess.json",
            s(&["simulate", "problems/shuttle_descent.json", "--out", &t("guess.json")]),
        ),
        ("check problems/shuttle_descent.json", s(&["check", "problems/shuttle_descent.json"])),
        (
            "trim problems/shuttle_descent.json --mach 0.5",
            s(&["trim", "problems/shuttle_descent.json", "--mach", "0.5"]),
        ),
        (
            "bench problems/shuttle_landing.json --scales 1",
            s(&["bench", "problems/shuttle_landing.json", "--scales", "1"]),
        ),
        (
            "requirement problems/shuttle_landing.json --minimize wing_area_m2 --probability 0.9 --samples 40",
            s(&[
                "requirement",
                "problems/shuttle_landing.json",
                "--minimize",
                "wing_area_m2",
                "--probability",
                "0.9",
                "--samples",
                "40",
                "--out",
                &t("robust.json"),
            ]),
        ),
        (
            "submit --tasks 4 --dry-run -- sweep problems/sweep_thesis_dispersions.json",
            s(&["submit", "--tasks", "4", "--dry-run", "--", "sweep", "problems/sweep_thesis_dispersions.json"]),
        ),
    ];
    let mut variants = variants;
    variants.extend(dispersion_variants(&t));
    let examples = readme_examples();
    for e in &examples {
        assert!(variants.iter().any(|(l, _)| l == e), "README command without a test variant: {e}");
    }
    for (line, args) in &variants {
        assert!(examples.iter().any(|e| e == line), "tested command no longer in the README: {line}");
        let text = run(args);
        if line.ends_with(" -v") {
            assert!(text.contains("inf_pr"), "{line} prints no iteration log: {text}");
        }
        if line.starts_with("solve ") && !line.contains("shooting") && !line.ends_with(" -v") {
            assert!(text.contains("verdict feasible"), "{line} prints no verdict: {text}");
        }
    }

    check_outputs(tmp.path());
}

/// The files the README's commands wrote into `dir`, each as it should be.
fn check_outputs(dir: &std::path::Path) {
    assert!(results(&dir.join("descent.json")).touchdown.is_some());
    assert!(results(&dir.join("merged.json")).stop.is_some());
    assert_eq!(results(&dir.join("shoot.json")).method, Method::Shooting);
    assert_eq!(results(&dir.join("guess.json")).status, Status::Simulated);
    let merged_run = results(&dir.join("merged.json"));
    let names: Vec<&str> = merged_run.phases.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(
        names,
        ["glide", "flare", "derotation", "braking"],
        "the merged problem flies all four phases"
    );
    // The HL-20 lands verified, and with a smaller area than its own.
    let hl20 = results(&dir.join("hl20.json"));
    assert!(hl20.feasible && hl20.verdict == Some(touchdown::io::results::Verdict::Feasible));
    let hreq = touchdown::io::requirement::RequirementFile::read(&dir.join("hl20_req.json")).unwrap();
    let s_min = hreq.points[0].value.unwrap();
    assert!(hreq.points[0].verdict == touchdown::io::results::Verdict::Feasible && s_min < 26.6, "{s_min}");
    let c = touchdown::io::compare::Comparison::read(&dir.join("cmp/comparison.json")).unwrap();
    assert_eq!(c.rows.len(), 2);
    let sw = touchdown::io::sweep::Summary::read(&dir.join("sweep/summary.json")).unwrap();
    assert_eq!(sw.finished, 2);
    let merged = touchdown::io::sweep::Summary::read(&dir.join("part1/summary.json")).unwrap();
    assert_eq!(merged.finished, 2, "the merge of the two slices");
    let req = touchdown::io::requirement::RequirementFile::read(&dir.join("req.json")).unwrap();
    assert_eq!(req.points.len(), 2, "one point per mass of the sweep");
    assert!(req.points.iter().all(|p| p.verdict == touchdown::io::results::Verdict::Feasible));
    // The test's sweep has one axis (the mass): its figure is the trend.
    for f in
        ["seq_descent.png", "seq_landing.svg", "summary_trend.png", "summary_trend.svg", "req_curves.png"]
    {
        assert!(dir.join("fig").join(f).exists(), "{f}");
    }
    let page = std::fs::read_to_string(dir.join("page.html")).unwrap();
    assert!(page.contains("data-feasible=\"2\"") && page.contains("<figure"), "the report page");
}

/// Opt-in (`cargo nextest run --release --run-ignored only`): it runs the
/// four example solves end to end, minutes on two cores, which the default
/// suite leaves to the faster variants above.
#[test]
#[ignore = "slow end-to-end regeneration; run with --run-ignored only"]
fn the_regeneration_script_writes_results_and_figures() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    assert!(readme.contains("bash results/regenerate.sh"));
    let tmp = tempfile::tempdir().unwrap();
    let out = Command::new("bash")
        .arg("results/regenerate.sh")
        .arg(tmp.path())
        .env("QUICK", "1")
        .env("TOUCHDOWN", env!("CARGO_BIN_EXE_touchdown"))
        .current_dir(root())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    for p in ["descent", "landing", "sequential", "merged"] {
        let r = results(&tmp.path().join(format!("shuttle_{p}.json")));
        assert!(r.feasible, "{p}: {}", r.status);
        assert!(
            tmp.path().join("figures").join(format!("shuttle_{p}_landing.png")).exists() || p == "descent"
        );
    }
    assert!(tmp.path().join("figures/shuttle_descent_descent.svg").exists());
}

/// The README's `dispersions` commands as the test runs them: a few
/// samples, the shipped plans, into the test's directory.
fn dispersion_variants(t: &dyn Fn(&str) -> String) -> Vec<(&'static str, Vec<String>)> {
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<String>>();
    vec![
        (
            "dispersions problems/shuttle_merged.json --samples 10000 --figures results/dispersions/figures",
            s(&[
                "dispersions",
                "problems/shuttle_merged.json",
                "--samples",
                "4",
                "--plan",
                "results/dispersions/shuttle_merged_fly_plan.json",
                "--out",
                &t("disp.json"),
                "--figures",
                &t("fig"),
            ]),
        ),
        (
            "dispersions problems/shuttle_sequential.json --mode replan --samples 20",
            s(&[
                "dispersions",
                "problems/shuttle_sequential.json",
                "--mode",
                "replan",
                "--samples",
                "1",
                "--plan",
                "results/dispersions/shuttle_sequential_fly_plan.json",
                "--out",
                &t("replan.json"),
            ]),
        ),
        (
            "dispersions problems/shuttle_merged.json --world 11 --out w.json",
            s(&["dispersions", "problems/shuttle_merged.json", "--world", "11", "--out", &t("w.json")]),
        ),
    ]
}
