//! Test problems shared by the integration tests.
#![allow(dead_code)]

use touchdown::nlp::{Bounds, EvalError, EvalResult, Nlp, INF};

/// Hock-Schittkowski problem 71, the IPOPT smoke test:
/// min x0 x3 (x0 + x1 + x2) + x2  s.t.  x0 x1 x2 x3 >= 25,
/// sum x_i^2 = 40, 1 <= x <= 5, from (1, 5, 5, 1).
#[derive(Debug, Default, Clone)]
pub struct Hs071 {
    /// Panic inside the objective at this evaluation count.
    pub panic_at: Option<u64>,
    /// Return an evaluation error at this objective evaluation count.
    pub fail_at: Option<u64>,
    /// Corrupt Jacobian entry (row 0, col 1) by this amount.
    pub jacobian_error: f64,
    /// Leave the (row 1, col 3) entry out of the Jacobian structure.
    pub drop_jacobian_entry: bool,
    /// Declare no Hessian.
    pub no_hessian: bool,
    pub objective_calls: u64,
}

pub const HS071_F: f64 = 17.0140172;
pub const HS071_X: [f64; 4] = [1.0, 4.743, 3.821, 1.379];

impl Hs071 {
    fn jac_pairs(&self) -> Vec<(usize, usize)> {
        let mut v: Vec<(usize, usize)> = (0..2).flat_map(|r| (0..4).map(move |c| (r, c))).collect();
        if self.drop_jacobian_entry {
            v.retain(|&rc| rc != (1, 3));
        }
        v
    }
}

impl Nlp for Hs071 {
    fn num_variables(&self) -> usize {
        4
    }
    fn num_constraints(&self) -> usize {
        2
    }
    fn bounds(&self) -> Bounds {
        Bounds {
            x_lower: vec![1.0; 4],
            x_upper: vec![5.0; 4],
            g_lower: vec![25.0, 40.0],
            g_upper: vec![INF, 40.0],
        }
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![1.0, 5.0, 5.0, 1.0]
    }
    fn objective(&mut self, x: &[f64], _new_x: bool) -> EvalResult<f64> {
        self.objective_calls += 1;
        if self.panic_at == Some(self.objective_calls) {
            panic!("boom in objective #{}", self.objective_calls);
        }
        if self.fail_at == Some(self.objective_calls) {
            return Err(EvalError("deliberate evaluation failure".into()));
        }
        Ok(x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2])
    }
    fn gradient(&mut self, x: &[f64], _new_x: bool, g: &mut [f64]) -> EvalResult<()> {
        g[0] = x[3] * (2.0 * x[0] + x[1] + x[2]);
        g[1] = x[0] * x[3];
        g[2] = x[0] * x[3] + 1.0;
        g[3] = x[0] * (x[0] + x[1] + x[2]);
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], _new_x: bool, g: &mut [f64]) -> EvalResult<()> {
        g[0] = x[0] * x[1] * x[2] * x[3];
        g[1] = x.iter().map(|v| v * v).sum();
        Ok(())
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.jac_pairs()
    }
    fn jacobian_values(&mut self, x: &[f64], _new_x: bool, values: &mut [f64]) -> EvalResult<()> {
        let full = [
            x[1] * x[2] * x[3],
            x[0] * x[2] * x[3] + self.jacobian_error,
            x[0] * x[1] * x[3],
            x[0] * x[1] * x[2],
            2.0 * x[0],
            2.0 * x[1],
            2.0 * x[2],
            2.0 * x[3],
        ];
        let mut k = 0;
        for (idx, (r, c)) in (0..2).flat_map(|r| (0..4).map(move |c| (r, c))).enumerate() {
            if self.drop_jacobian_entry && (r, c) == (1, 3) {
                continue;
            }
            values[k] = full[idx];
            k += 1;
        }
        Ok(())
    }
    fn hessian_structure(&self) -> Option<Vec<(usize, usize)>> {
        if self.no_hessian {
            return None;
        }
        Some((0..4).flat_map(|r| (0..=r).map(move |c| (r, c))).collect())
    }
    fn hessian_values(
        &mut self,
        x: &[f64],
        _new_x: bool,
        s: f64,
        l: &[f64],
        v: &mut [f64],
    ) -> EvalResult<()> {
        // Lower triangle, row-major: (0,0) (1,0) (1,1) (2,0) (2,1) (2,2) (3,0) (3,1) (3,2) (3,3).
        v[0] = s * 2.0 * x[3] + l[1] * 2.0;
        v[1] = s * x[3] + l[0] * x[2] * x[3];
        v[2] = l[1] * 2.0;
        v[3] = s * x[3] + l[0] * x[1] * x[3];
        v[4] = l[0] * x[0] * x[3];
        v[5] = l[1] * 2.0;
        v[6] = s * (2.0 * x[0] + x[1] + x[2]) + l[0] * x[1] * x[2];
        v[7] = s * x[0] + l[0] * x[0] * x[2];
        v[8] = s * x[0] + l[0] * x[0] * x[1];
        v[9] = l[1] * 2.0;
        Ok(())
    }
    fn variable_name(&self, j: usize) -> Option<String> {
        Some(format!("x{j}"))
    }
    fn constraint_name(&self, i: usize) -> Option<String> {
        Some(["product", "sum_of_squares"][i].to_string())
    }
}

/// x in [0, 1]^2 with x0^2 + x1^2 <= 1 and x0 + x1 >= 3: no feasible point.
#[derive(Debug, Default)]
pub struct Infeasible;

impl Nlp for Infeasible {
    fn num_variables(&self) -> usize {
        2
    }
    fn num_constraints(&self) -> usize {
        2
    }
    fn bounds(&self) -> Bounds {
        Bounds {
            x_lower: vec![-INF; 2],
            x_upper: vec![INF; 2],
            g_lower: vec![-INF, 3.0],
            g_upper: vec![1.0, INF],
        }
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![0.2, 0.3]
    }
    fn objective(&mut self, x: &[f64], _: bool) -> EvalResult<f64> {
        Ok(x[0] + x[1])
    }
    fn gradient(&mut self, _: &[f64], _: bool, g: &mut [f64]) -> EvalResult<()> {
        g.fill(1.0);
        Ok(())
    }
    fn constraints(&mut self, x: &[f64], _: bool, g: &mut [f64]) -> EvalResult<()> {
        g[0] = x[0] * x[0] + x[1] * x[1];
        g[1] = x[0] + x[1];
        Ok(())
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (0, 1), (1, 0), (1, 1)]
    }
    fn jacobian_values(&mut self, x: &[f64], _: bool, v: &mut [f64]) -> EvalResult<()> {
        v.copy_from_slice(&[2.0 * x[0], 2.0 * x[1], 1.0, 1.0]);
        Ok(())
    }
    fn hessian_structure(&self) -> Option<Vec<(usize, usize)>> {
        Some(vec![(0, 0), (1, 1)])
    }
    fn hessian_values(&mut self, _: &[f64], _: bool, _: f64, l: &[f64], v: &mut [f64]) -> EvalResult<()> {
        v[0] = 2.0 * l[0];
        v[1] = 2.0 * l[0];
        Ok(())
    }
}

/// The baseline merged NLP on a four-phase, seven-interval mesh, started
/// from the guess law's flight: small enough for the derivative checker.
pub fn small_merged_nlp(formulation: touchdown::ocp::Formulation) -> touchdown::ocp::Transcribed {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/shuttle_merged.json");
    let p = touchdown::io::problem::Problem::load(&path).unwrap();
    small_merged_nlp_of(&p, &p, touchdown::ocp::Statics::default(), formulation)
}

/// [`small_merged_nlp`] of problem `p` (another scheme, a wind, a design
/// variable) with the statics `statics`, started from the guess law's
/// flight of `guess_from`.
pub fn small_merged_nlp_of(
    p: &touchdown::io::problem::Problem,
    guess_from: &touchdown::io::problem::Problem,
    statics: touchdown::ocp::Statics,
    formulation: touchdown::ocp::Formulation,
) -> touchdown::ocp::Transcribed {
    use touchdown::model::dynamics::PhaseKind;
    let flight = touchdown::sim::guess::GuessLaw::from_problem(guess_from).fly_problem(guess_from).unwrap();
    let guesses: Vec<_> = flight.phases.iter().map(touchdown::ocp::sim_to_guess).collect();
    let kinds = [PhaseKind::Glide, PhaseKind::Flare, PhaseKind::Derotation, PhaseKind::Braking];
    let mesh = vec![vec![0.2, 0.3, 0.5], vec![0.5, 0.5], vec![0.6, 0.4], vec![1.0]];
    let start = Some(touchdown::ocp::LandingStart::Linked);
    touchdown::ocp::build(p, &kinds, &mesh, start, &guesses, statics, formulation).unwrap()
}

/// The baseline landing's start (its touchdown through the impact map) and
/// the guess law's flight from it.
pub fn landing_parts(
    p: &touchdown::io::problem::Problem,
) -> (touchdown::ocp::LandingStart, Vec<touchdown::transcription::phase::PhaseTrajectory>) {
    let x_d = p.model.after_impact(&p.file.landing.touchdown.airborne_state());
    let phases = touchdown::sim::guess::GuessLaw::from_problem(p).fly_landing(&p.model, 0.0, &x_d).unwrap();
    (touchdown::ocp::LandingStart::Fixed(x_d), phases.iter().map(touchdown::ocp::sim_to_guess).collect())
}

/// One solve of `kinds` on a fixed mesh, no refinement, a 3000-iteration
/// budget.
pub fn solve_once(
    p: &touchdown::io::problem::Problem,
    kinds: &[touchdown::model::dynamics::PhaseKind],
    mesh: &touchdown::ocp::Mesh,
    start: Option<touchdown::ocp::LandingStart>,
    guesses: &[touchdown::transcription::phase::PhaseTrajectory],
    formulation: touchdown::ocp::Formulation,
) -> touchdown::solve::Solved {
    let mut quiet = touchdown::ipopt::Quiet;
    let mut solve = touchdown::solve::Solve::new(p, &mut quiet).with_budget(3000);
    let req =
        touchdown::solve::Request::new(kinds, mesh.clone(), start, guesses.to_vec()).formulation(formulation);
    solve.attempt(&req, None, false).unwrap()
}

/// The thesis grid's merged case of `mass_kg`, `wing_area_m2` and `xld`
/// with the `solver` object `solver` (JSON), written into `dir` and loaded
/// as the sweep writes its cases.
pub fn thesis_case(
    dir: &std::path::Path,
    [mass_kg, wing_area_m2, xld]: [f64; 3],
    solver: &str,
) -> touchdown::io::problem::Problem {
    let aero = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/aero/shuttle_subsonic.json");
    let file = dir.join("case.json");
    let text = format!(
        r#"{{"schema": "touchdown.problem/1", "name": "case", "mode": "merged", "aero": {:?},
            "vehicle": {{"mass_kg": {mass_kg}, "wing_area_m2": {wing_area_m2}, "xld": {xld}}},
            "solver": {solver}}}"#,
        aero.display().to_string()
    );
    std::fs::write(&file, text).unwrap();
    touchdown::io::problem::Problem::load(&file).unwrap()
}
