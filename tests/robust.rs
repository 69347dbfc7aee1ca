//! The robust requirement (`touchdown requirement --probability`) and a
//! sweep under dispersions, end to end on the landing problem (whose
//! solves take a second): the nominal world gives the nominal
//! requirement, a higher probability needs a larger wing, the answers do
//! not depend on `--jobs` or on a split into shards, the shipped file says
//! where its estimates are not monotone, and a sweep case's probability is
//! the one `touchdown dispersions` finds for the case's own problem.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use touchdown::io::requirement::{RequirementFile, RobustVerdict};

fn touchdown(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_touchdown"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// A scratch directory of its own per test (under `target/`).
fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("target").join("test-robust").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// No margin in the plan: the plan is the nominal problem's solution.
const NO_MARGINS: &str = r#""plan_margins": {"alpha_deg": 0, "nz": 0, "q_degps": 0, "touchdown_vx_mps": 0,
    "touchdown_vz_mps": 0, "touchdown_theta_deg": 0, "nose_contact_q_degps": 0, "stop_distance_m": 0}"#;

/// The spread the tests fly: the mass (3 %) and the pitching moment's
/// offset (0.004), which move the nose-contact rate the landing's
/// requirement is limited by.
const SPREAD: &str = r#""mass": {"normal": {"sigma": 0.03}}, "aero": {"cm": {"normal": {"sigma": 0.004}}}"#;

/// The shipped landing problem with a dispersions section.
fn landing(dir: &Path, name: &str, dispersions: &str) -> String {
    let aero = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/aero/shuttle_subsonic.json");
    let text = format!(
        r#"{{"schema": "touchdown.problem/1", "name": "{name}", "mode": "landing", "aero": "{}",
        "landing": {{"touchdown": {{"vx_mps": 100.0, "vz_mps": -0.6, "theta_deg": 13.0, "q_degps": 0.0,
        "elevon_deg": 0.0, "bodyflap_deg": 0.0}}}},
        "dispersions": {{"base": "none", {dispersions}}}}}"#,
        aero.display()
    );
    let p = dir.join(format!("{name}.json"));
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

/// Runs a robust requirement and reads its file.
fn robust(problem: &str, out: &Path, extra: &[&str]) -> RequirementFile {
    let mut args = vec!["requirement", problem, "--minimize", "wing_area_m2", "--out", out.to_str().unwrap()];
    args.extend(extra);
    ok(&touchdown(&args));
    RequirementFile::read(out).unwrap()
}

#[test]
fn in_the_nominal_world_the_robust_requirement_is_the_nominal_one() {
    let d = scratch("zero");
    let p = landing(&d, "zero", NO_MARGINS);
    // 36 flights can show P >= 0.9 at 95 % (0.025^(1/36) = 0.9026).
    let f = robust(&p, &d.join("r.json"), &["--probability", "0.9", "--samples", "36"]);
    let pt = &f.points[0];
    let (nominal, r) = (pt.value.unwrap(), pt.robust.as_ref().unwrap());
    assert_eq!(r.verdict, RobustVerdict::Reached, "{:?}", r.notes);
    let v = r.value.unwrap();
    // Every world is the nominal one: the answer is the nominal
    // requirement to within the bisection's tolerance (1 % of the answer).
    assert!(v >= nominal && v - nominal <= 0.01 * v, "robust {v}, nominal {nominal}");
    assert_eq!((r.landed, r.samples), (36, 36));
    // The same world 36 times: every trial lands all or none.
    for t in &r.trials {
        assert!(t.landed == 0 || t.landed == t.samples, "{t:?}");
    }
}

#[test]
fn a_higher_probability_needs_a_larger_wing() {
    let d = scratch("levels");
    let p = landing(&d, "spread", &format!("{NO_MARGINS}, {SPREAD}"));
    let half = robust(&p, &d.join("p05.json"), &["--probability", "0.5", "--samples", "100"]);
    let high = robust(&p, &d.join("p099.json"), &["--probability", "0.99", "--samples", "368"]);
    let (h, q) = (half.points[0].robust.as_ref().unwrap(), high.points[0].robust.as_ref().unwrap());
    assert_eq!((h.verdict, q.verdict), (RobustVerdict::Reached, RobustVerdict::Reached), "{h:?}\n{q:?}");
    let (s05, s099) = (h.value.unwrap(), q.value.unwrap());
    assert!(s099 >= s05, "P 0.99 at {s099} m^2 below P 0.5 at {s05} m^2");
    // 368 of 368 landed at the answer: the lower bound (0.025)^(1/368)
    // = 0.990026 reaches 0.99 (the hand formula of an all-landed count).
    assert_eq!((q.landed, q.samples), (368, 368));
    assert!(0.025f64.powf(1.0 / 368.0) >= 0.99 && q.interval[0] >= 0.99);
    // The bracket's failing end did not pass and names what failed there.
    let below = q.below.unwrap();
    assert!(below < s099);
    let failing = q.trials.iter().find(|t| t.value == below).unwrap();
    assert!(!failing.passed);
    assert!(!q.failing_below.is_empty() || failing.samples == 0, "{q:?}");
    // At P = 0.5 with 100 flights, at least 61 landed (the smallest count
    // whose 95 % Clopper-Pearson lower bound, 0.5073, reaches 0.5).
    assert!(h.landed >= 61 && h.samples == 100, "{h:?}");
}

#[test]
fn the_answers_do_not_depend_on_the_jobs_or_the_shards() {
    let d = scratch("shards");
    let p = landing(&d, "spread", &format!("{NO_MARGINS}, {SPREAD}"));
    // Two curves (one lift factor first, two masses): the shards take one each.
    let common = [
        "--probability",
        "0.9",
        "--samples",
        "40",
        "--tolerance",
        "0.03",
        "--at",
        "xld=1",
        "--at",
        "mass_kg=85230,88000",
    ];
    fn with<'a>(common: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
        common.iter().chain(extra).copied().collect()
    }
    let one = robust(&p, &d.join("one.json"), &with(&common, &["--jobs", "1"]));
    let two = robust(&p, &d.join("two.json"), &with(&common, &["--jobs", "2"]));
    robust(&p, &d.join("s1.json"), &with(&common, &["--shard", "1/2"]));
    robust(&p, &d.join("s2.json"), &with(&common, &["--shard", "2/2"]));
    let (s1, s2) = (d.join("s1.json"), d.join("s2.json"));
    let merged = robust(
        &p,
        &d.join("merged.json"),
        &with(&common, &["--merge", s1.to_str().unwrap(), s2.to_str().unwrap()]),
    );
    // Wall times differ; everything else must not.
    let answers = |f: &RequirementFile| {
        f.points
            .iter()
            .map(|pt| {
                let r = pt.robust.as_ref().unwrap();
                let trials: Vec<_> =
                    r.trials.iter().map(|t| (t.value, t.landed, t.samples, t.outcomes.clone())).collect();
                (pt.at.clone(), pt.value, r.value, r.landed, r.samples, trials)
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(one.points.len(), 2);
    assert_eq!(answers(&one), answers(&two));
    assert_eq!(answers(&one), answers(&merged));
    // A merge that lacks a shard is refused and names the missing point.
    let o = touchdown(&[
        "requirement",
        &p,
        "--minimize",
        "wing_area_m2",
        "--out",
        d.join("half.json").to_str().unwrap(),
        "--probability",
        "0.9",
        "--samples",
        "40",
        "--tolerance",
        "0.03",
        "--at",
        "xld=1",
        "--at",
        "mass_kg=85230,88000",
        "--merge",
        s1.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("mass_kg 88000"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!d.join("half.json").exists());
}

#[test]
fn too_few_samples_for_the_probability_are_refused() {
    let d = scratch("few");
    let p = landing(&d, "few", NO_MARGINS);
    let out = d.join("r.json");
    let o = touchdown(&[
        "requirement",
        &p,
        "--minimize",
        "wing_area_m2",
        "--probability",
        "0.99",
        "--samples",
        "100",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    // ln(0.025) / ln(0.99) = 367.04: 368 flights are the fewest.
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("at least 368"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(!out.exists());
}

/// The landed counts of `outcomes`' first `n` samples.
fn landed_in(outcomes: &str, n: usize) -> usize {
    outcomes.chars().take(n).filter(|&c| c == '1').count()
}

#[test]
fn the_shipped_robust_curves_say_where_the_estimate_is_not_monotone() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("results/sweep_thesis_wing_area_m2_p0.99.json");
    let f = RequirementFile::read(&path).unwrap();
    assert_eq!(f.points.len(), 15);
    for pt in &f.points {
        let Some(r) = &pt.robust else { panic!("{:?}: no robust search", pt.at) };
        if r.trials.is_empty() {
            continue;
        }
        // Recounted here from the flights' outcomes: with common random
        // numbers, consecutive wing areas compared on their common samples.
        let mut t: Vec<_> = r.trials.iter().filter(|t| !t.outcomes.is_empty()).collect();
        t.sort_by(|a, b| a.value.total_cmp(&b.value));
        let falls = t.windows(2).any(|w| {
            let n = w[0].outcomes.len().min(w[1].outcomes.len());
            landed_in(&w[1].outcomes, n) < landed_in(&w[0].outcomes, n)
        });
        if falls {
            assert!(!r.monotone, "{:?}: the estimate falls but the file says monotone", pt.at);
            assert!(r.notes.iter().any(|n| n.starts_with("not monotone")), "{:?}: {:?}", pt.at, r.notes);
        }
        // Every flown trial's counts agree with its outcomes.
        for tr in &t {
            assert_eq!(tr.samples as usize, tr.outcomes.len());
            assert_eq!(tr.landed as usize, landed_in(&tr.outcomes, tr.outcomes.len()));
        }
    }
}

#[test]
fn a_sweep_case_flies_its_own_problem() {
    let d = scratch("sweep");
    let p = landing(&d, "spread", &format!("{NO_MARGINS}, {SPREAD}, \"samples\": 40"));
    let sweep = d.join("sweep.json");
    std::fs::write(
        &sweep,
        format!(
            r#"{{"schema": "touchdown.sweep/1", "name": "spread_sweep", "base": "{p}",
            "grid": {{"vehicle.wing_area_m2": [170, 185], "vehicle.mass_kg": [82000, 85230]}}}}"#
        ),
    )
    .unwrap();
    let out = d.join("out");
    ok(&touchdown(&["sweep", sweep.to_str().unwrap(), "--out", out.to_str().unwrap(), "--jobs", "2"]));
    let s = touchdown::io::sweep::Summary::read(&out.join("summary.json")).unwrap();
    assert_eq!(s.cases.len(), 4);
    for c in &s.cases {
        let cd = c.dispersions.as_ref().unwrap();
        assert_eq!(cd.samples, 40, "{cd:?}");
        // The same samples of the case's own problem, assessed alone.
        let case = out.join("problems").join(format!("case_{:03}.json", c.index));
        let alone = d.join(format!("alone_{}.json", c.index));
        ok(&touchdown(&["dispersions", case.to_str().unwrap(), "--out", alone.to_str().unwrap()]));
        let a = touchdown::dispersion::DispersionResults::read(&alone).unwrap();
        assert_eq!(
            (cd.landed, cd.samples),
            (a.probability.landed, a.probability.samples),
            "case {}",
            c.index
        );
    }
    // The map draws the probability.
    let figs = d.join("figs");
    ok(&touchdown(&["plot", out.join("summary.json").to_str().unwrap(), "--out", figs.to_str().unwrap()]));
    assert!(figs.join("summary_probability.png").exists());
}
