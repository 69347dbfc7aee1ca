//! The single-shooting baseline (SPEC §5) and `touchdown compare`, on the
//! shipped baseline with small swarm and refinement budgets.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use touchdown::io::problem::Problem;
use touchdown::io::results::IpoptCode;
use touchdown::io::results::{Method, Results, Status};
use touchdown::shooting::fd::Shot;
use touchdown::shooting::solve_shooting;
use touchdown::shooting::stages::{GuidanceShot, Setup};

/// The sequential baseline with a small shooting budget, written into `dir`.
fn small_problem(dir: &Path, particles: usize, iterations: usize, local: i32) -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("problems/shuttle_sequential.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["aero"] = root.join("problems/aero/shuttle_subsonic.json").display().to_string().into();
    v["shooting"] = serde_json::json!({
        "particles": particles, "swarm_iterations": iterations, "local_max_iter": local, "landing_knots": 10
    });
    let p = dir.join("small.json");
    std::fs::write(&p, serde_json::to_string_pretty(&v).unwrap()).unwrap();
    p
}

/// The verdict follows the collocation's rules from the recorded numbers.
fn assert_judged_by_the_rules(res: &Results) {
    let v = res.verification.as_ref().expect("a verification section");
    let rules = res.status == Status::Ipopt(IpoptCode::SolveSucceeded)
        && v.max_local_error <= v.local_tolerance
        && v.max_constraint_violation <= v.violation_tolerance;
    assert_eq!(res.feasible, rules, "status {}, verification {v:?}", res.status);
    if res.feasible {
        // Margins are in the limits' units; the normal load's is newtons.
        let weight = res.vehicle.as_ref().unwrap().mass_kg * 9.80665;
        for (k, m) in &res.margins {
            let scale = if k == "normal_load_n" { weight } else { 1.0 };
            assert!(m / scale >= -1e-5, "a feasible result outside {k}: {m}");
        }
    }
}

#[test]
fn the_baseline_pipeline_touches_down_and_is_verified_by_the_collocation_rules() {
    let dir = tempfile::tempdir().unwrap();
    let p = Problem::load(&small_problem(dir.path(), 8, 3, 3)).unwrap();
    let res = solve_shooting(&p);
    assert_eq!(res.method, Method::Shooting);
    assert_ne!(res.status, Status::SimulationFailed, "notes: {:?}", res.notes);
    let names: Vec<&str> = res.phases.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["glide", "flare", "derotation", "braking"]);
    // The descent ends on the runway: main gear at zero height.
    let flare = &res.phases[1];
    let h = flare.derived["gear_height_m"].last().copied().unwrap();
    assert!(h.abs() < 1e-6, "gear height at touchdown {h}");
    // The braking roll ends at the stop speed.
    let vx = res.phases[3].states["vx_mps"].last().copied().unwrap();
    assert!((vx - p.file.limits.stop_speed_mps).abs() < 1e-6, "final speed {vx}");
    // RK4 at 0.05 s is accurate: the step-by-step re-integration agrees.
    let v = res.verification.as_ref().unwrap();
    assert!(v.max_local_error < 1e-3, "local error {:?}", v.worst_local);
    assert_judged_by_the_rules(&res);
    let sh = res.shooting.as_ref().unwrap();
    assert_eq!(sh.stages.len(), 3);
    // The report holds the point each stage kept: flying the recorded
    // guidance variables again gives the recorded cost.
    let guidance = &sh.stages[0];
    let x: Vec<f64> =
        ["alpha1", "alpha2", "T1", "T2", "gamma0"].iter().map(|k| guidance.variables[*k]).collect();
    let setup = Setup::new(&p);
    let again = GuidanceShot(&setup).evaluate(&x).unwrap();
    assert!(
        (again.cost - guidance.cost).abs() <= 1e-9 * guidance.cost.abs().max(1.0),
        "{} vs {}",
        again.cost,
        guidance.cost
    );
    // Every stage ran its swarm and its refinement.
    for s in &sh.stages {
        assert_eq!(s.swarm_simulations, 8 * 4, "{}", s.name);
        assert!(s.local_simulations > 0, "{}", s.name);
    }
    assert_eq!(sh.stages[2].variables.len(), 1 + 2 * 10);
    // The results file round-trips.
    let text = serde_json::to_string(&res).unwrap();
    let back: Results = serde_json::from_str(&text).unwrap();
    let (a, b) = (back.shooting.unwrap(), res.shooting.as_ref().unwrap().clone());
    assert_eq!(a.stages.len(), b.stages.len());
    for (x, y) in a.stages.iter().zip(&b.stages) {
        assert!(
            x.name == y.name && (x.cost - y.cost).abs() <= 1e-12 * y.cost.abs(),
            "{} vs {}",
            x.name,
            y.name
        );
    }
    assert_eq!(a.guidance.t.len(), b.guidance.t.len());
}

#[test]
fn a_seed_repeats_a_run_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let p = Problem::load(&small_problem(dir.path(), 6, 2, 0)).unwrap();
    let (a, b) = (solve_shooting(&p), solve_shooting(&p));
    assert_eq!(a.parameters, b.parameters);
    assert_eq!(a.objective, b.objective);
    let mut q = p.clone();
    q.file.shooting.seed = 2;
    assert_ne!(solve_shooting(&q).parameters, a.parameters);
}

#[test]
fn compare_writes_both_rows_with_the_same_fields() {
    let dir = tempfile::tempdir().unwrap();
    let path = small_problem(dir.path(), 6, 2, 2);
    let out = dir.path().join("cmp");
    let c = touchdown::compare::compare(&path, Some(&out), 1, &mut |_| {}).unwrap();
    let methods: Vec<&str> = c.rows.iter().map(|r| r.method.as_str()).collect();
    assert_eq!(methods, ["collocation", "shooting"]);
    // The collocation baseline is verified feasible (SPEC §3.4).
    assert!(c.rows[0].feasible, "{:?}", c.rows[0]);
    assert!(c.rows.iter().all(|r| r.evaluations > 0 && r.wall_time_s > 0.0));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("comparison.json")).unwrap()).unwrap();
    let keys = |r: &serde_json::Value| r.as_object().unwrap().keys().cloned().collect::<Vec<_>>();
    assert_eq!(keys(&json["rows"][0]), keys(&json["rows"][1]));
    assert_eq!(json["totals"].as_array().unwrap().len(), 2);
    for f in ["collocation.json", "shooting.json"] {
        let r = Results::read(&out.join(f)).unwrap();
        assert_judged_by_the_rules(&r);
    }
    assert_eq!(
        c.totals.iter().map(|t| t.method).collect::<Vec<_>>(),
        [Method::Collocation, Method::Shooting]
    );
}
