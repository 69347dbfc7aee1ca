//! The collocation solver on the shipped problems: exact derivatives of
//! the whole NLP, solutions verified by re-integration, and the two
//! schemes converging to each other.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

mod common;

use std::path::PathBuf;
use touchdown::io::problem::{Problem, Scheme};
use touchdown::io::results::{IpoptCode, Status};
use touchdown::nlp::check::{check_derivatives, CheckOptions};
use touchdown::ocp::{Formulation, Statics};
use touchdown::solve::{solve_problem, SolveOptions};

/// A point off the guess and off any kink: each entry moved by up to
/// ±0.5 % in a fixed pattern.
fn perturbed(x0: &[f64]) -> Vec<f64> {
    x0.iter().enumerate().map(|(i, v)| v * (1.0 + 0.01 * ((i * 37 % 17) as f64 / 17.0 - 0.5))).collect()
}

fn problem(name: &str) -> Problem {
    Problem::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems").join(name)).unwrap()
}

#[test]
fn merged_nlp_jacobian_and_hessian_match_finite_differences() {
    let p = problem("shuttle_merged.json");
    for method in [Scheme::HermiteSimpson, Scheme::Trapezoidal] {
        let mut q = p.clone();
        q.file.transcription.method = method;
        let mut t = common::small_merged_nlp_of(&q, &p, Statics::default(), Formulation::Original);
        // A perturbed point, away from the guess and from any kink.
        let x: Vec<f64> = perturbed(&t.nlp.x0);
        let opts = CheckOptions { rtol: 2e-5, atol: 2e-6, ..Default::default() };
        let report = check_derivatives(&mut t.nlp, &x, &opts).unwrap();
        assert!(report.passed(), "{method:?}\n{report}");
        assert!(report.jacobian.compared > 500 && report.hessian.as_ref().unwrap().compared > 300);
    }
}

#[test]
fn merged_nlp_derivatives_hold_in_a_sheared_wind() {
    use touchdown::model::dynamics::{Shear, ShearProfile};
    let calm = problem("shuttle_merged.json");
    for profile in [Some(ShearProfile::Log), Some(ShearProfile::Power), None] {
        let mut p = calm.clone();
        p.model.env.wind.headwind_mps = -8.0;
        p.model.env.wind.shear = profile.map(|profile| Shear {
            profile,
            reference_height_m: 10.0,
            roughness_m: 0.03,
            exponent: 0.2,
        });
        let mut t = common::small_merged_nlp_of(&p, &calm, Statics::default(), Formulation::Original);
        // atol 2e-5, not 2e-6: the body-flap diagonal of the Lagrangian's
        // Hessian is a small sum of large multiplier-weighted terms (-0.08
        // at glide point 3 in this wind), where central differences of the
        // gradient are good to about 1e-5 absolute (measured: 1.2e-5 there,
        // every other entry within 2e-6). The wind's own second derivatives
        // are checked exactly in `model::dynamics` (a steady wind's jets are
        // calm air's at the shifted speed) and against central differences
        // of the profiles.
        let x: Vec<f64> = perturbed(&t.nlp.x0);
        let opts = CheckOptions { rtol: 2e-5, atol: 2e-5, ..Default::default() };
        let report = check_derivatives(&mut t.nlp, &x, &opts).unwrap();
        assert!(report.passed(), "{profile:?}\n{report}");
        // The wind is in the equations: the touchdown alpha row reads the
        // altitude, and the defects differ from calm air's.
        let mut g_calm = vec![0.0; touchdown::nlp::Nlp::num_constraints(&t.nlp)];
        let mut g_wind = g_calm.clone();
        let mut c = common::small_merged_nlp(Formulation::Original);
        touchdown::nlp::Nlp::constraints(&mut t.nlp, &x, true, &mut g_wind).unwrap();
        touchdown::nlp::Nlp::constraints(&mut c.nlp, &x, true, &mut g_calm).unwrap();
        assert!(g_calm.iter().zip(&g_wind).any(|(a, b)| (a - b).abs() > 1e-6), "{profile:?}");
    }
}

#[test]
fn merged_nlp_derivatives_hold_across_every_table_edge() {
    use touchdown::model::dynamics::{air_ix, derot_ix};
    let p = problem("shuttle_merged.json");
    let mut t = common::small_merged_nlp(Formulation::Original);
    // Off the guess (whose first point sits on the Mach 0.8 breakpoint,
    // where the third derivative jumps), then onto the edges.
    let mut x: Vec<f64> = perturbed(&t.nlp.x0);
    let rad = |d: f64| d.to_radians();
    // Put collocation points on either side of each edge of the tables:
    // alpha -10/25 deg, Mach 0.98, body flap -11.7/22.5 deg, elevon -40/20 deg.
    let nlp = &t.nlp;
    let set = |x: &mut Vec<f64>, ph: usize, point: usize, state: usize, value: f64| {
        let v = nlp.phases[ph].state_var(point, state);
        x[v] = value / nlp.phases[ph].spec().state_scale[state];
    };
    let get = |x: &[f64], ph: usize, point: usize, state: usize| {
        x[nlp.phases[ph].state_var(point, state)] * nlp.phases[ph].spec().state_scale[state]
    };
    let offsets = [-1e-3, -1e-6, 1e-6, 1e-3];
    for (k, off) in offsets.iter().enumerate() {
        // Glide points 0..7: alpha at 25 deg (point k) and at -10 deg (point k + 1 of the flare).
        let gamma = get(&x, 0, k + 1, air_ix::VZ).atan2(get(&x, 0, k + 1, air_ix::VX));
        set(&mut x, 0, k + 1, air_ix::THETA, gamma + rad(25.0) + off);
        let gamma = get(&x, 1, k, air_ix::VZ).atan2(get(&x, 1, k, air_ix::VX));
        set(&mut x, 1, k, air_ix::THETA, gamma + rad(-10.0) + off);
        // Mach 0.98 at another glide point, speed scaled along its path.
        let pnt = 6 - k.min(5);
        let (vx, vz, z) =
            (get(&x, 0, pnt, air_ix::VX), get(&x, 0, pnt, air_ix::VZ), get(&x, 0, pnt, air_ix::Z));
        let a = touchdown::model::atmosphere::air(touchdown::model::jet::Jet::<0>::constant(z)).sound_speed.v;
        let f = (0.98 + off) * a / (vx * vx + vz * vz).sqrt();
        set(&mut x, 0, pnt, air_ix::VX, vx * f);
        set(&mut x, 0, pnt, air_ix::VZ, vz * f);
        // Deflections: flare points, and the derotation's pitch as alpha.
        let (db, de) = if k % 2 == 0 { (22.5, 20.0) } else { (-11.7, -40.0) };
        set(&mut x, 1, 4 - k, air_ix::DB, rad(db) + off);
        set(&mut x, 1, 4 - k, air_ix::DE, rad(de) + off);
        set(&mut x, 2, k + 1, derot_ix::THETA, rad(25.0) + off);
    }
    // The points do lie beyond every edge.
    let mut passed = touchdown::model::aero::Edges::default();
    for (ph, kind) in t.nlp.phases.iter().zip(t.kinds.clone()) {
        let tr = ph.extract(&x);
        for (xs, us) in tr.x.iter().zip(&tr.u) {
            passed = passed.union(p.model.rhs(kind, xs, us, p.gear_down(kind)).1.edges);
        }
    }
    assert!(passed.alpha && passed.mach_high && passed.bodyflap && passed.elevon, "{passed}");
    let opts = CheckOptions { rtol: 2e-5, atol: 2e-6, ..Default::default() };
    let report = check_derivatives(&mut t.nlp, &x, &opts).unwrap();
    assert!(report.passed(), "{report}");
}

/// The baseline descent at a fine uniform mesh (glide 800, flare 240
/// intervals, `--no-refine`; local error 6.0e-5, between the nodes 1.2e-4,
/// 46 iterations), recorded 2026-12-16: objective, touchdown vx, vz (m/s)
/// and theta (deg).
const FINE_DESCENT: (f64, f64, f64, f64) =
    (1.1824199814172116, 99.99955027484653, -0.5854552850368917, 13.121671476140815);

#[test]
fn baseline_descent_refines_to_the_fine_mesh_answer() {
    let p = problem("shuttle_descent.json");
    let res = solve_problem(&p, SolveOptions::default()).unwrap();
    assert_eq!(res.status, Status::Ipopt(IpoptCode::SolveSucceeded));
    assert!(res.feasible, "not verified: {:?}", res.verification);
    let v = res.verification.as_ref().unwrap();
    assert!(v.max_local_error <= 1e-3 && v.max_constraint_violation <= 1e-6);
    assert!(v.dense_violation <= 1e-3 && v.event_violation <= 1e-3);
    let (j, vx, vz, theta) = FINE_DESCENT;
    let td = res.touchdown.as_ref().unwrap();
    let obj = res.objective.unwrap();
    assert!((obj - j).abs() <= 1e-4 * j, "objective {obj} vs {j}");
    assert!((td.vx_mps - vx).abs() <= 0.01, "vx {}", td.vx_mps);
    assert!((td.vz_mps - vz).abs() <= 0.01, "vz {}", td.vz_mps);
    // Measured 0.015 deg from the fine mesh: the refined mesh resolves the
    // flare's theta to its tolerance, 1e-3 of the 0.2 rad scale (0.011 deg),
    // and the touchdown pitch sits on a flat optimum.
    assert!((td.theta_deg - theta).abs() <= 0.02, "theta {}", td.theta_deg);
    let glide = &res.phases[0];
    let z_end = glide.states["z_m"].last().unwrap();
    assert!((z_end - 694.0).abs() < 1e-3, "glide ends at {z_end}");
    // The gear stays above the runway at every collocation point.
    for ph in &res.phases {
        assert!(ph.derived["gear_height_m"].iter().all(|h| *h > -1e-6));
    }
}

#[test]
fn skipping_predicted_wrong_inertia_keeps_the_baseline_descent_s_answer_with_fewer_factorisations() {
    use touchdown::ipopt::mumps;
    let run = |skip: bool| {
        let mut p = problem("shuttle_descent.json");
        p.file.solver.skip_unperturbed = skip;
        let (ran, skipped) = (mumps::factorisations(), mumps::skipped_factorisations());
        let res = solve_problem(&p, SolveOptions::default()).unwrap();
        (res, mumps::factorisations() - ran, mumps::skipped_factorisations() - skipped)
    };
    let (on, ran_on, skipped_on) = run(true);
    let (off, ran_off, skipped_off) = run(false);
    // Both answers verified by re-integration, and the same optimum: the
    // skipped matrices are the ones IPOPT would have rejected, or the step
    // is taken with a perturbation that converges to the same point.
    assert!(on.feasible && off.feasible, "{:?} / {:?}", on.verification, off.verification);
    let (a, b) = (on.objective.unwrap(), off.objective.unwrap());
    assert!((a - b).abs() <= 1e-9 * b, "objective {a} with skipping, {b} without");
    assert_eq!(skipped_off, 0);
    assert!(skipped_on > 0, "nothing skipped");
    // Measured 91 against 119 on the former 100/40 start mesh (2026-12-21).
    assert!(ran_on < ran_off, "MUMPS ran {ran_on} factorisations with skipping, {ran_off} without");
}

#[test]
fn baseline_landing_solves_and_verifies_and_stops_on_the_runway() {
    let p = problem("shuttle_landing.json");
    let res = solve_problem(&p, SolveOptions::default()).unwrap();
    assert!(res.feasible, "{:?}", res.verification);
    let stop = res.stop.as_ref().unwrap();
    assert!(stop.distance_m < 2629.0 && stop.distance_m > 1000.0, "stop {}", stop.distance_m);
    assert!(stop.nose_contact_q_degps.abs() <= 5.0 + 1e-6);
    assert!(stop.derotation_time_s > 5.0, "derotation {}", stop.derotation_time_s);
    let braking = &res.phases[1];
    assert!((braking.states["vx_mps"].last().unwrap() - 0.5).abs() < 1e-6);
}

#[test]
fn schemes_agree_and_converge_as_the_mesh_doubles() {
    let base = problem("shuttle_landing.json");
    let solve = |method: Scheme, n: usize| {
        let mut p = base.clone();
        p.file.transcription.method = method;
        p.file.transcription.intervals.derotation = n;
        p.file.transcription.intervals.braking = n;
        let res = solve_problem(&p, SolveOptions { no_refine: true, ..Default::default() }).unwrap();
        assert_eq!(res.status, Status::Ipopt(IpoptCode::SolveSucceeded), "{method:?} {n}");
        (res.objective.unwrap(), res.stop.unwrap().distance_m)
    };
    let (j_ref, d_ref) = solve(Scheme::HermiteSimpson, 160);
    let errs: Vec<(f64, f64)> = [20, 40, 80]
        .iter()
        .map(|&n| {
            let (j, d) = solve(Scheme::Trapezoidal, n);
            ((j - j_ref).abs() / j_ref, (d - d_ref).abs())
        })
        .collect();
    // Close to the Hermite-Simpson answer, and closer on every doubling.
    assert!(errs[2].0 < 1e-2 && errs[2].1 < 5.0, "{errs:?}");
    assert!(errs[1].0 < errs[0].0 && errs[2].0 < errs[1].0, "{errs:?}");
    assert!(errs[1].1 < errs[0].1 && errs[2].1 < errs[1].1, "{errs:?}");
    // Hermite-Simpson at 40 intervals already agrees with 160.
    let (j40, d40) = solve(Scheme::HermiteSimpson, 40);
    assert!(
        (j40 - j_ref).abs() / j_ref < 1e-3 && (d40 - d_ref).abs() < 0.5,
        "{j40} {d40} vs {j_ref} {d_ref}"
    );
}

#[test]
fn warm_start_from_a_results_file_reproduces_the_solution_quickly() {
    let mut p = problem("shuttle_landing.json");
    // On the default 40 intervals the derotation's first intervals dip
    // below N = 0 between the nodes (3 kN) and do not verify; on 60 they do.
    p.file.transcription.intervals.derotation = 60;
    let opts = || SolveOptions { no_refine: true, ..Default::default() };
    let first = solve_problem(&p, opts()).unwrap();
    // Through the file format, as `--warm-start` reads it.
    let text = serde_json::to_string(&first).unwrap();
    let back: touchdown::io::results::Results = serde_json::from_str(&text).unwrap();
    // The first iterate of each solve: the warm one starts at the solution.
    let mut cold_log = FirstIterate::default();
    let cold = solve_problem(&p, SolveOptions { observer: Some(&mut cold_log), ..opts() }).unwrap();
    let mut warm_log = FirstIterate::default();
    let warm =
        solve_problem(&p, SolveOptions { warm_start: Some(&back), observer: Some(&mut warm_log), ..opts() })
            .unwrap();
    assert!(warm.feasible && cold.feasible);
    let (a, b) = (first.objective.unwrap(), warm.objective.unwrap());
    assert!((a - b).abs() < 1e-6 * a, "{a} vs {b}");
    let (w, c) = (warm_log.0.unwrap(), cold_log.0.unwrap());
    // IPOPT moves a start that sits on a bound inside by `bound_push`
    // (1e-2; the controls are scaled by their rate limits): node controls
    // on a limit move inside, which moves the interpolant row
    // `2m - (a + b) / 2` beyond it by 1e-2, while the row's own slack is
    // pushed 1e-2 inside (`slack_bound_push`): at most 2e-2 is all the warm
    // start's first infeasibility is, and why a primal-only start saves few
    // iterations (refinement passes also carry the multipliers, with
    // pushes of 1e-9 and the bound multipliers floored at 1e-3).
    assert!(w.1 <= 2.1e-2 && w.1 < 0.05 * c.1, "first primal infeasibility: warm {} vs cold {}", w.1, c.1);
    // Objectives as IPOPT sees them (scaled): the cold solve's last one is
    // the optimum.
    let optimum = cold_log.1;
    assert!(
        (w.0 - optimum).abs() < 1e-2 * optimum,
        "warm start's first objective {} vs the optimum {optimum}",
        w.0
    );
    assert!(
        (c.0 - optimum).abs() > 0.1 * optimum,
        "the cold start's first objective {} is near the optimum",
        c.0
    );
}

/// The objective and primal infeasibility of a solve's first iterate, and
/// the objective of its last.
#[derive(Default)]
struct FirstIterate(Option<(f64, f64)>, f64);

impl touchdown::solve::Observer for FirstIterate {
    fn iteration(&mut self, it: &touchdown::ipopt::Iteration) -> touchdown::ipopt::Flow {
        self.0.get_or_insert((it.objective, it.inf_pr));
        self.1 = it.objective;
        touchdown::ipopt::Flow::Continue
    }
}

#[test]
fn a_design_variable_s_columns_match_finite_differences_on_a_merged_grid() {
    use touchdown::model::vehicle::DesignParam;
    let base = problem("shuttle_merged.json");
    for (param, value) in [(DesignParam::WingArea, 180.0), (DesignParam::Xld, 1.3), (DesignParam::Mass, 70e3)]
    {
        let p =
            base.with_design(param, [0.5 * value, 2.0 * value], param == DesignParam::Mass, 100.0).unwrap();
        let statics = Statics { descent: None, design: Some(value) };
        let mut t = common::small_merged_nlp_of(&p, &base, statics, Formulation::Original);
        let k = t.nlp.params.iter().position(|q| q.name == format!("design.{}", param.field())).unwrap();
        let col = t.nlp.param_index(k);
        let x: Vec<f64> = perturbed(&t.nlp.x0);
        let opts = CheckOptions { rtol: 2e-5, atol: 2e-6, ..Default::default() };
        let report = check_derivatives(&mut t.nlp, &x, &opts).unwrap();
        assert!(report.passed(), "{param:?}\n{report}");
        // The design column is really there: every phase's defects and the
        // impact and touchdown linkages read it.
        let structure = touchdown::nlp::Nlp::jacobian_structure(&t.nlp);
        let in_col = structure.iter().filter(|&&(_, c)| c == col).count();
        assert!(in_col > 40, "{param:?}: {in_col} Jacobian entries in the design column");
        // The pitch rate's interpolant rows are in the check: two per
        // interval of the glide (3) and the flare (2).
        let rows = (0..touchdown::nlp::Nlp::num_constraints(&t.nlp))
            .filter_map(|r| touchdown::nlp::Nlp::constraint_name(&t.nlp, r))
            .filter(|n| n.contains(".interpolant[") && n.contains("q_degps"))
            .count();
        assert_eq!(rows, 2 * (3 + 2), "{param:?}");
        // And the surfaces' in the derotation: two surfaces, two rows per
        // interval (2).
        let surfaces = (0..touchdown::nlp::Nlp::num_constraints(&t.nlp))
            .filter_map(|r| touchdown::nlp::Nlp::constraint_name(&t.nlp, r))
            .filter(|n| n.starts_with("derotation.interpolant["))
            .count();
        assert_eq!(surfaces, 2 * 2 * 2, "{param:?}");
    }
}

#[test]
fn warm_passes_floor_the_carried_bound_multipliers_and_take_fewer_iterations() {
    // 55 t on a 200 m² wing at XLD 1, from the thesis grid: its second
    // merged pass starts on a mesh three times finer than the first's.
    // With the carried bound multipliers floored at 1e-9 that pass took 241
    // iterations, with IPOPT's floor of 1e-3 (the default) 32, to the same
    // optimum (2026-12-21).
    let tmp = tempfile::tempdir().unwrap();
    let run = |solver: &str| {
        let p = common::thesis_case(tmp.path(), [55000.0, 200.0, 1.0], solver);
        solve_problem(&p, SolveOptions::default()).unwrap()
    };
    let floored = run("{}");
    let bare = run(r#"{"raw": {"warm_start_mult_bound_push": 1e-9}}"#);
    assert!(floored.feasible && bare.feasible, "{:?} / {:?}", floored.verification, bare.verification);
    let (a, b) = (floored.objective.unwrap(), bare.objective.unwrap());
    assert!((a - b).abs() <= 1e-8 * b, "objective {a} with the floor, {b} without");
    let later = |r: &touchdown::io::results::Results| -> i64 {
        r.mesh_history
            .iter()
            .filter(|m| m.stage == touchdown::solve::Stage::Merged && m.pass > 1)
            .map(|m| m.iterations)
            .sum()
    };
    let (with, without) = (later(&floored), later(&bare));
    assert!(2 * with < without, "later merged passes: {with} iterations with the floor, {without} without");
}
