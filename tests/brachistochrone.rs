//! Golden test of the transcription engine: the brachistochrone from
//! (0, 10) to (10, 5) under g = 9.80665, minimum time 1.8016 s.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

use touchdown::io::results::{IpoptCode, Status};
use touchdown::ipopt::{Quiet, Solver};
use touchdown::model::jet::Jet;
use touchdown::nlp::check::{check_derivatives, CheckOptions};
use touchdown::nlp::{Nlp, INF};
use touchdown::transcription::phase::{Phase, PhaseTrajectory};
use touchdown::transcription::trajectory::TrajectoryNlp;
use touchdown::transcription::{PhaseLayout, PhaseSpec, PointModel, Scheme};

const G: f64 = 9.80665;

/// States [x, y, v], control [theta] (angle from the downward vertical).
struct Brachistochrone;

impl PointModel for Brachistochrone {
    fn nx(&self) -> usize {
        3
    }
    fn nu(&self) -> usize {
        1
    }
    fn n_path(&self) -> usize {
        0
    }
    fn jet_inputs(&self) -> &[usize] {
        &[2, 3]
    }
    fn eval<const N: usize>(&self, z: &[Jet<N>], f: &mut [Jet<N>], _path: &mut [Jet<N>]) -> Jet<N> {
        let (v, th) = (z[2], z[3]);
        f[0] = v * th.sin();
        f[1] = -(v * th.cos());
        f[2] = th.cos() * G;
        Jet::constant(1.0)
    }
}

fn build(method: Scheme, n: usize) -> TrajectoryNlp {
    let free = (-INF, INF);
    let spec = PhaseSpec {
        name: "arc".into(),
        method,
        fractions: PhaseSpec::uniform(n),
        state_scale: vec![10.0, 10.0, 10.0],
        control_scale: vec![1.0],
        state_names: vec!["x".into(), "y".into(), "v".into()],
        control_names: vec!["theta".into()],
        path_names: vec![],
        duration: (0.1, 10.0),
        duration_scale: 1.0,
        state_bounds: vec![free, free, (0.0, 100.0)],
        initial_bounds: vec![(0.0, 0.0), (10.0, 10.0), (0.0, 0.0)],
        final_bounds: vec![(10.0, 10.0), (5.0, 5.0), free],
        control_bounds: vec![(0.0, std::f64::consts::PI)],
        path_bounds: vec![],
        path_scale: vec![],
        cost_weight: 1.0,
        hull_states: vec![],
        hull_free_start: vec![],
    };
    let layout = PhaseLayout::of(method, n, &Brachistochrone);
    let phase = Phase::<_, 2>::new(spec, Brachistochrone, layout, vec![], &[1.0, 8.0, 3.0, 1.0]).unwrap();
    let guess = PhaseTrajectory {
        duration: 2.0,
        t: vec![0.0, 1.0],
        x: vec![vec![0.0, 10.0, 0.0], vec![10.0, 5.0, 9.9]],
        u: vec![vec![1.0], vec![1.5]],
    };
    let mut nlp = TrajectoryNlp::new(vec![Box::new(phase)], vec![], vec![], 1.0).unwrap();
    let mut x0 = nlp.x0.clone();
    nlp.phases[0].set_guess(&mut x0, &guess);
    nlp.x0 = x0;
    nlp
}

fn solve(method: Scheme, n: usize) -> (f64, TrajectoryNlp) {
    let mut nlp = build(method, n);
    let report = Solver::default().solve(&mut nlp, &mut Quiet).unwrap();
    assert_eq!(report.status, Status::Ipopt(IpoptCode::SolveSucceeded), "{method:?} {n}");
    (report.objective, nlp)
}

#[test]
fn hermite_simpson_finds_the_known_minimum_time() {
    let (t, _) = solve(Scheme::HermiteSimpson, 30);
    assert!((t - 1.8016).abs() < 2e-4, "T = {t}");
}

#[test]
fn trapezoidal_converges_to_the_same_minimum_at_second_order() {
    let (t_hs, _) = solve(Scheme::HermiteSimpson, 80);
    let e1 = (solve(Scheme::Trapezoidal, 20).0 - t_hs).abs();
    let e2 = (solve(Scheme::Trapezoidal, 40).0 - t_hs).abs();
    assert!(e1 < 5e-3, "trapezoidal error {e1}");
    let ratio = e1 / e2;
    assert!(ratio > 3.0 && ratio < 5.5, "error ratio {ratio} on doubling (second order: 4)");
}

#[test]
fn nlp_derivatives_match_finite_differences() {
    for method in [Scheme::HermiteSimpson, Scheme::Trapezoidal] {
        let mut nlp = build(method, 5);
        // A perturbed point away from the guess.
        let x: Vec<f64> =
            nlp.x0.iter().enumerate().map(|(i, v)| v + 0.05 * ((i * 7 % 11) as f64 / 11.0 - 0.3)).collect();
        let report = check_derivatives(&mut nlp, &x, &CheckOptions::default()).unwrap();
        assert!(report.passed(), "{method:?}\n{report}");
        assert!(report.hessian.unwrap().compared > 10);
        assert_eq!(nlp.num_constraints(), if method == Scheme::HermiteSimpson { 30 } else { 15 });
    }
}
