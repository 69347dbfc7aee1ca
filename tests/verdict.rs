//! Verdicts: a case that cannot land is `infeasible` with the limit that
//! must move and by how much, a case that lands is `feasible` as before,
//! and the minimum-violation problem is exact where the limits leave room.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

mod common;

use common::{landing_parts, solve_once, thesis_case};
use std::path::PathBuf;
use touchdown::io::problem::{LandingTerm, Problem};
use touchdown::io::results::{IpoptCode, Status};
use touchdown::io::results::{Results, Verdict};
use touchdown::model::dynamics::PhaseKind;
use touchdown::nlp::check::{check_derivatives, CheckOptions};
use touchdown::nlp::Nlp;
use touchdown::ocp::elastic::Limit;
use touchdown::ocp::{build, sim_to_guess, uniform_mesh, Formulation, Statics};
use touchdown::sim::guess::GuessLaw;
use touchdown::solve::{original_objective, solve_problem, Part, SolveOptions, Stage};
use touchdown::transcription::trajectory::Proximal;

fn problem(name: &str) -> Problem {
    Problem::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems").join(name)).unwrap()
}

#[test]
fn a_runway_too_short_is_infeasible_by_the_shortest_stop_this_vehicle_can_make() {
    let mut p = problem("shuttle_landing.json");
    p.file.limits.stop_distance_max_m = 800.0;
    let res = solve_problem(&p, SolveOptions::default()).unwrap();
    assert_eq!(res.verdict, Some(Verdict::Infeasible), "{:?}", res.notes);
    assert!(!res.feasible);
    let stop = res.violations.iter().find(|v| v.limit == "stop_distance_m").expect("names the stop distance");
    assert_eq!((stop.unit.as_str(), stop.limit_value), ("m", 800.0));
    // The reported trajectory is the nearest landing: it stops where the
    // violation says.
    let distance = res.stop.as_ref().unwrap().distance_m;
    assert!((distance - stop.needed).abs() < 1e-3, "{distance} vs {}", stop.needed);
    assert!(
        res.notes.iter().any(|n| n
            .starts_with("no feasible landing found; the nearest found violates: stop_distance_m needs ≥")),
        "{:?}",
        res.notes
    );
    // A direct solve for the shortest stop, the other limits hard, agrees
    // within the verification tolerance (1e-3 of the 1000 m scale).
    let mut q = problem("shuttle_landing.json");
    q.file.limits.stop_distance_max_m = 1e5;
    q.file.landing.extra_terms = vec![LandingTerm::StopDistance { weight: 1.0 }];
    let direct = solve_problem(&q, SolveOptions::default()).unwrap();
    assert_eq!(direct.verdict, Some(Verdict::Feasible));
    let shortest = direct.stop.unwrap().distance_m;
    assert!(
        (shortest - stop.needed).abs() < 1.0,
        "shortest stop {shortest} m, elastic needs {} m",
        stop.needed
    );
    assert!(shortest > 800.0);
    // The file says so too.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r.json");
    res.write(&out).unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("\"verdict\": \"infeasible\"") && text.contains("\"violations\""));
    assert_eq!(Results::read(&out).unwrap().violations, res.violations);
}

#[test]
fn the_minimum_violation_barrier_start_moves_the_iterations_not_the_answer() {
    let short = |mu: Option<f64>| {
        let mut p = problem("shuttle_landing.json");
        p.file.limits.stop_distance_max_m = 800.0;
        if let Some(mu) = mu {
            p.file.solver.elastic_mu_init = mu;
        }
        let res = solve_problem(&p, SolveOptions::default()).unwrap();
        assert_eq!(res.verdict, Some(Verdict::Infeasible), "{:?}", res.notes);
        let needed = res.violations.iter().find(|v| v.limit == "stop_distance_m").unwrap().needed;
        let first = res.mesh_history.iter().find(|m| m.elastic).expect("an elastic pass").iterations;
        // The file's iteration count is that of every pass, the original
        // problem's that did not verify included.
        let all: i64 = res.mesh_history.iter().map(|m| m.iterations).sum();
        assert_eq!(res.solver.as_ref().unwrap().iterations, all);
        assert!(res.mesh_history.iter().any(|m| !m.elastic && m.iterations > 0));
        (needed, first)
    };
    let (default, small) = (short(None), short(Some(1e-4)));
    // The setting reaches IPOPT: the first minimum-violation pass runs
    // another course ...
    assert_ne!(default.1, small.1, "{default:?} {small:?}");
    // ... to the same nearest landing, within the verification tolerance
    // (1e-3 of the 1000 m scale).
    assert!((default.0 - small.0).abs() < 1.0, "{default:?} {small:?}");
}

#[test]
fn a_verified_first_minimum_violation_pass_is_solved_again_centred_on_its_solution() {
    // The first minimum-violation pass carries a proximal term centred on
    // its start, the guess law's landing, far from the nearest landing.
    let short = |w: f64, mesh: Option<Vec<Vec<f64>>>| {
        let mut p = problem("shuttle_landing.json");
        p.file.limits.stop_distance_max_m = 800.0;
        p.file.solver.elastic_proximal = w;
        let mesh = mesh.map(|m| {
            let kinds = [PhaseKind::Derotation, PhaseKind::Braking];
            touchdown::solve::PhaseMeshes(kinds.into_iter().zip(m).collect())
        });
        let res = solve_problem(&p, SolveOptions { mesh, ..Default::default() }).unwrap();
        assert_eq!(res.verdict, Some(Verdict::Infeasible), "{:?}", res.notes);
        let needed = res.violations.iter().find(|v| v.limit == "stop_distance_m").unwrap().needed;
        let passes: Vec<_> = res.mesh_history.into_iter().filter(|m| m.elastic).collect();
        (needed, passes)
    };
    // Started on a fine mesh the first pass verifies, so its mesh is
    // solved once more, and that solve is the answer ...
    let (refined, _) = short(1e-4, None);
    let mesh = vec![vec![1.0 / 120.0; 120], vec![1.0 / 20.0; 20]];
    let (with, passes) = short(1e-4, Some(mesh.clone()));
    assert!(passes[0].feasible, "{passes:?}");
    assert_eq!(passes.len(), 2, "{passes:?}");
    assert_eq!(passes[1].intervals, passes[0].intervals);
    assert!(passes[1].feasible);
    // ... while without the term nothing pulls the first pass, and it is
    // the answer.
    let (without, plain) = short(0.0, Some(mesh));
    assert!(plain.len() == 1 && plain[0].feasible, "{plain:?}");
    // The same shortest stop, within the verification tolerance (1e-3 of
    // the 1000 m scale).
    for need in [refined, with] {
        assert!((need - without).abs() < 1.0, "{need} m with the term, {without} m without");
    }
}

#[test]
fn a_landing_that_leaves_the_impact_faster_than_the_pitch_rate_box_gets_a_verdict() {
    // The HL-20 (pitch inertia 45 547 kg m^2) with its main gear 1.43 m aft
    // of the CG touches down at 15 deg: the impact map alone gives it a
    // pitch rate beyond 0.5 rad/s, the derotation's numerical box. That box
    // once emptied the first node's bounds (an IPOPT exception, no verdict).
    let mut p = problem("hl20_sequential.json");
    p.file.mode = touchdown::io::problem::Mode::Landing;
    p.file.vehicle.main_gear_aft_m = Some(1.4314);
    p.file.landing.touchdown = touchdown::io::problem::TouchdownState {
        vx_mps: 74.91,
        vz_mps: -3.46,
        theta_deg: 15.0,
        ..Default::default()
    };
    let p = Problem::from_file(p.file, &p.path).unwrap();
    let res = solve_problem(&p, SolveOptions::default()).unwrap();
    let derotation = res.phases.iter().find(|ph| ph.name == "derotation").unwrap();
    let q_after = derotation.states["q_degps"][0];
    assert!(q_after < -0.5f64.to_degrees(), "{q_after} deg/s");
    assert_eq!(res.verdict, Some(Verdict::Infeasible), "{:?}", res.notes);
    // The verified nearest landing slams the nose gear down: the limit that
    // must move is the nose-contact pitch rate, by tens of deg/s.
    let v =
        res.violations.iter().find(|v| v.limit == "nose_contact_q_degps").expect("names the nose contact");
    assert!(v.amount > 10.0 && v.unit == "deg/s", "{v:?}");
}

#[test]
fn a_vehicle_that_lands_is_feasible_with_the_objective_of_the_plain_solve() {
    lands_with_the_plain_optimum(problem("shuttle_landing.json"));
}

#[test]
fn with_a_proximal_term_the_verified_pass_is_solved_again_to_the_plain_optimum() {
    // With the term the landing's cost came out 3e-5 above the plain
    // optimum on the same mesh; the second solve without it removes that.
    let mut p = problem("shuttle_landing.json");
    p.file.solver.proximal = 1e-4;
    lands_with_the_plain_optimum(p);
}

fn lands_with_the_plain_optimum(p: Problem) {
    let res = solve_problem(&p, SolveOptions::default()).unwrap();
    assert_eq!(res.verdict, Some(Verdict::Feasible));
    assert!(res.feasible && res.violations.is_empty());
    // The verdict adds nothing to a verified solve: no minimum-violation pass.
    assert!(res.mesh_history.iter().all(|m| !m.elastic));
    // A second solve without the proximal term exactly when there is one,
    // and then it is the answer.
    let polish: Vec<_> = res.mesh_history.iter().filter(|m| m.polish).collect();
    if p.file.solver.proximal > 0.0 {
        assert!(polish.len() == 1 && polish[0].feasible, "{:?}", res.mesh_history);
        assert!(res.mesh_history.last().unwrap().polish);
    } else {
        assert!(polish.is_empty());
    }
    // Its objective is the plain problem's optimum: one cold solve on the
    // final mesh from the guess law finds the same cost (the refined solve's
    // last pass starts from the previous pass's multipliers and stops at
    // another point within IPOPT's tolerance, 1e-8 on the scaled problem).
    let kinds = [PhaseKind::Derotation, PhaseKind::Braking];
    let mesh = touchdown::solve::warm_mesh(&res, &kinds, p.file.transcription.method).unwrap();
    let (start, guesses) = landing_parts(&p);
    let plain = solve_once(&p, &kinds, &mesh, Some(start), &guesses, Formulation::Original);
    assert!(plain.verified);
    let j = res.objective.unwrap();
    let j_plain = original_objective(&p, &plain).unwrap();
    assert!((j - j_plain).abs() <= 1e-6 * j, "{j} vs {j_plain}");
}

#[test]
fn the_minimum_violation_form_of_the_baseline_meets_every_limit() {
    let p = problem("shuttle_landing.json");
    let (start, guesses) = landing_parts(&p);
    let kinds = [PhaseKind::Derotation, PhaseKind::Braking];
    let mesh = uniform_mesh(
        &touchdown::io::problem::Intervals { derotation: 40, braking: 20, ..Default::default() },
        &kinds,
    );
    let s = solve_once(&p, &kinds, &mesh, Some(start), &guesses, Formulation::Elastic);
    assert!(s.report.status.is_success(), "{}", s.report.status);
    let slacks = s.transcribed.slack_values(&s.report.x);
    assert_eq!(
        slacks.iter().map(|s| s.0).collect::<Vec<_>>(),
        [Limit::NoseContactQ, Limit::StopDistance, Limit::NormalLoad]
    );
    for (l, v) in slacks {
        assert!(v <= 1e-6 * touchdown::io::results::margin_scale(l.name()), "{}: {v}", l.name());
    }
    // With every slack at zero the minimum-violation optimum is a feasible
    // point of the problem itself: its cost there is no lower than the plain
    // optimum on the same mesh, and near it (the cost weighs 1e-4 in the
    // minimum-violation objective, so IPOPT's tolerance leaves it above:
    // 0.3 %, and 1.04 % since the derotation's surfaces have interpolant
    // rows).
    let plain = solve_once(&p, &kinds, &mesh, Some(start), &guesses, Formulation::Original);
    assert!(plain.report.status.is_success());
    let j_plain = plain.report.objective / plain.transcribed.nlp.objective_scale;
    let j_elastic = original_objective(&p, &s).unwrap();
    assert!(j_elastic >= j_plain * (1.0 - 1e-8) && j_elastic <= 1.02 * j_plain, "{j_elastic} vs {j_plain}");
    assert!(
        j_elastic != s.report.objective / s.transcribed.nlp.objective_scale,
        "the cost, not the elastic objective"
    );
    // The descent too, on a coarse mesh: its twelve slacks all vanish.
    let p = problem("shuttle_descent.json");
    let flight = GuessLaw::from_problem(&p).fly_problem(&p).unwrap();
    let guesses: Vec<_> = flight.phases.iter().take(2).map(sim_to_guess).collect();
    let kinds = [PhaseKind::Glide, PhaseKind::Flare];
    let mesh = uniform_mesh(
        &touchdown::io::problem::Intervals { glide: 80, flare: 30, ..Default::default() },
        &kinds,
    );
    let s = solve_once(&p, &kinds, &mesh, None, &guesses, Formulation::Elastic);
    assert!(s.report.status.is_success(), "{}", s.report.status);
    let slacks = s.transcribed.slack_values(&s.report.x);
    assert_eq!(slacks.len(), 12);
    for (l, v) in slacks {
        assert!(v <= 1e-6 * touchdown::io::results::margin_scale(l.name()), "{}: {v}", l.name());
    }
}

#[test]
fn the_minimum_violation_nlp_has_exact_derivatives() {
    let mut t = common::small_merged_nlp(Formulation::Elastic);
    assert_eq!(t.params.slacks.len(), 15);
    let x: Vec<f64> = t
        .nlp
        .x0
        .iter()
        .enumerate()
        .map(|(i, v)| v * (1.0 + 0.01 * ((i * 37 % 17) as f64 / 17.0 - 0.5)) + 1e-3)
        .collect();
    let opts = CheckOptions { rtol: 2e-5, atol: 2e-6, ..Default::default() };
    let report = check_derivatives(&mut t.nlp, &x, &opts).unwrap();
    assert!(report.passed(), "{report}");
}

#[test]
fn the_proximal_term_has_exact_derivatives_and_leaves_the_slacks_free() {
    let mut t = common::small_merged_nlp(Formulation::Elastic);
    let n = t.nlp.x0.len();
    let slack_vars: Vec<usize> = t.params.slacks.iter().map(|&(_, k)| t.nlp.param_index(k)).collect();
    let center = t.nlp.x0.clone();
    let x: Vec<f64> =
        center.iter().enumerate().map(|(i, v)| v + 0.01 * ((i * 37 % 17) as f64 / 17.0 - 0.5)).collect();
    let plain = t.nlp.objective(&x, true).unwrap();
    t.nlp.proximal = Some(Proximal {
        weight: 0.3,
        center: center.clone(),
        vars: (0..n).filter(|v| !slack_vars.contains(v)).collect(),
    });
    // By hand: half the weight times the squared distance over the
    // non-slack variables.
    let by_hand: f64 =
        0.15 * (0..n).filter(|v| !slack_vars.contains(v)).map(|v| (x[v] - center[v]).powi(2)).sum::<f64>();
    let with = t.nlp.objective(&x, true).unwrap();
    assert!((with - plain - by_hand).abs() <= 1e-12 * (1.0 + by_hand), "{with} - {plain} vs {by_hand}");
    let mut g = vec![0.0; n];
    t.nlp.gradient(&x, true, &mut g).unwrap();
    let mut g0 = vec![0.0; n];
    let saved = t.nlp.proximal.take();
    t.nlp.gradient(&x, true, &mut g0).unwrap();
    for &v in &slack_vars {
        assert_eq!(g[v], g0[v], "slack variable {v} is pulled");
    }
    t.nlp.proximal = saved;
    let opts = CheckOptions { rtol: 2e-5, atol: 2e-6, ..Default::default() };
    let report = check_derivatives(&mut t.nlp, &x, &opts).unwrap();
    assert!(report.passed(), "{report}");
}

#[test]
fn every_slack_starts_at_the_violation_of_the_guess() {
    // A runway of 100 m: the guess stops about two kilometres further on.
    let mut p = problem("shuttle_landing.json");
    p.file.limits.stop_distance_max_m = 100.0;
    let (start, guesses) = landing_parts(&p);
    let kinds = [PhaseKind::Derotation, PhaseKind::Braking];
    let mesh = uniform_mesh(
        &touchdown::io::problem::Intervals { derotation: 10, braking: 5, ..Default::default() },
        &kinds,
    );
    let t =
        build(&p, &kinds, &mesh, Some(start), &guesses, Statics::default(), Formulation::Elastic).unwrap();
    let stop = guesses[1].x.last().unwrap()[0];
    let slacks = t.slack_values(&t.nlp.x0);
    let s = slacks.iter().find(|s| s.0 == Limit::StopDistance).unwrap().1;
    assert!((s - (stop - 100.0)).abs() < 1e-9, "{s} vs {}", stop - 100.0);
}

#[test]
fn a_merged_case_certified_infeasible_on_its_first_mesh_goes_to_its_minimum_violation_form() {
    // 32.5 t on a 100 m² wing at XLD 2, from the thesis grid: the merged
    // NLP on the first mesh ends with IPOPT's infeasibility certificate.
    let tmp = tempfile::tempdir().unwrap();
    let p = thesis_case(tmp.path(), [32500.0, 100.0, 2.0], "{}");
    let res = solve_problem(&p, SolveOptions::default()).unwrap();
    assert_eq!(res.verdict, Some(Verdict::Infeasible), "{:?}", res.notes);
    let v = res.violations.iter().find(|v| v.limit == "nose_contact_q_degps").expect("names nose contact");
    assert!(v.amount > 0.0 && v.unit == "deg/s");
    // The nearest landing in the file is the one the violation describes.
    let q = res.stop.as_ref().unwrap().nose_contact_q_degps;
    assert!((q.abs() - v.needed).abs() < 1e-2, "nose contact at {q} deg/s, needed {}", v.needed);
    // The order: sequential start and merged NLP on the first mesh, the
    // sequential solution refined, then the minimum-violation passes; the
    // merged NLP is not solved again on the refined mesh.
    let stages: Vec<Stage> = res.mesh_history.iter().map(|m| m.stage).collect();
    let elastic = Stage::MinimumViolation(Part::First);
    let first_elastic = stages.iter().position(|&s| s == elastic).expect("a minimum-violation pass");
    assert_eq!(stages.iter().filter(|&&s| s == Stage::Merged).count(), 1, "{stages:?}");
    let merged = res.mesh_history.iter().find(|m| m.stage == Stage::Merged).unwrap();
    assert_eq!(merged.status, Status::Ipopt(IpoptCode::InfeasibleProblemDetected));
    assert!(stages[..first_elastic].iter().filter(|&&s| s == Stage::Problem).count() >= 2, "{stages:?}");
    assert!(stages[first_elastic..].iter().all(|&s| s == elastic), "{stages:?}");
    let last = res.mesh_history.last().unwrap();
    assert!(last.elastic && last.feasible, "the nearest landing verified: {last:?}");
    assert!(
        res.notes
            .iter()
            .any(|n| n.contains("solved in its minimum-violation form from the refined sequential")),
        "{:?}",
        res.notes
    );
}

#[test]
fn the_thesis_literal_start_lifts_off_after_touchdown_and_says_so() {
    // The thesis' own start (the attitude fixed at -40 deg, the glide
    // slope free in [-35, -5] deg): the descent lands, but the landing's
    // gear cannot stay on the runway; the minimum-violation form relaxes
    // the normal load, and the verdict names it with its amount.
    let tmp = tempfile::tempdir().unwrap();
    let aero = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/aero/shuttle_subsonic.json");
    let path = tmp.path().join("literal.json");
    std::fs::write(
        &path,
        format!(
            r#"{{"schema": "touchdown.problem/1", "mode": "sequential", "aero": {aero:?},
                "initial": {{"theta_deg": -40}}, "descent": {{"gamma0_range_deg": [-35, -5]}}}}"#
        ),
    )
    .unwrap();
    let p = Problem::load(&path).unwrap();
    let res = solve_problem(&p, SolveOptions::default()).unwrap();
    assert_eq!(res.verdict, Some(Verdict::Infeasible), "{:?}", res.notes);
    let v = res.violations.iter().find(|v| v.limit == "normal_load_n").expect("the normal load");
    assert!(v.amount > 1e3 && v.unit == "N", "{v:?}");
    assert!(res.notes.iter().any(|n| n.contains("lifts off after touchdown")), "{:?}", res.notes);
    // The nearest landing found verified: the last pass of each part.
    let last = res.mesh_history.last().unwrap();
    assert!(last.elastic && last.feasible, "{last:?}");
}
