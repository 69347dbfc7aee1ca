//! `touchdown compare`: the collocation solver and the thesis' shooting
//! baseline on the same cases, side by side, judged by the same rules. The
//! file format is [`crate::io::compare`].

use crate::io::compare::{Comparison, Row, Total, COMPARISON_SCHEMA};
use crate::io::problem::{Mode, Problem};
use crate::io::results::{CaseStatus, Method, Results};
use crate::io::sweep::{CaseFailure, Sweep};
use crate::io::{schema_of, write_json_atomic, FileError};
use crate::report::binding;
use crate::sweep::{Progress, SweepError};
use std::path::{Path, PathBuf};

/// The row of a results file.
pub fn row(case: &str, res: &Results) -> Row {
    let v = res.verification.as_ref();
    let st = res.solver.clone().unwrap_or_default();
    let evaluations = if res.method == Method::Shooting {
        st.evaluations.get("simulations").copied().unwrap_or(0)
    } else {
        ["objective", "gradient", "constraints", "jacobian", "hessian"]
            .iter()
            .map(|k| st.evaluations.get(*k).copied().unwrap_or(0))
            .sum()
    };
    Row {
        case: case.into(),
        method: res.method,
        status: CaseStatus::Ended(res.status.clone()),
        error: None,
        feasible: res.feasible,
        verdict: res.verdict.unwrap_or_default(),
        violations: res.violations.clone(),
        limits_met: v.is_some_and(|v| {
            v.max_local_error <= v.local_tolerance && v.max_constraint_violation <= v.violation_tolerance
        }) && res.stop.is_some(),
        objective: res.objective,
        touchdown_vx_mps: res.touchdown.as_ref().map(|t| t.vx_mps),
        touchdown_vz_mps: res.touchdown.as_ref().map(|t| t.vz_mps),
        touchdown_theta_deg: res.touchdown.as_ref().map(|t| t.theta_deg),
        stop_distance_m: res.stop.as_ref().map(|s| s.distance_m),
        violation: v.map(|v| v.max_constraint_violation),
        binding: binding(&res.margins),
        wall_time_s: res.total_time_s,
        evaluations,
        iterations: st.iterations,
    }
}

/// A row for a run that left no results.
pub fn failed_row(case: &str, method: Method, error: &str, wall: f64) -> Row {
    Row {
        case: case.into(),
        method,
        status: CaseStatus::Failed,
        error: Some(error.into()),
        wall_time_s: wall,
        ..Default::default()
    }
}

/// Totals per method, in the order the methods first appear.
pub fn totals(rows: &[Row]) -> Vec<Total> {
    let mut out: Vec<Total> = Vec::new();
    for r in rows {
        let i = match out.iter().position(|t| t.method == r.method) {
            Some(i) => i,
            None => {
                out.push(Total { method: r.method, ..Default::default() });
                out.len() - 1
            }
        };
        let t = &mut out[i];
        t.cases += 1;
        t.feasible += usize::from(r.feasible);
        t.infeasible += usize::from(r.verdict == crate::io::results::Verdict::Infeasible);
        t.limits_met += usize::from(r.limits_met);
        t.wall_time_s += r.wall_time_s;
        t.evaluations += r.evaluations;
        t.iterations += r.iterations;
    }
    out
}

/// Is this JSON file a sweep file?
fn is_sweep(path: &Path) -> Result<bool, FileError> {
    let text = crate::io::read_text(path)?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| FileError::format(path, "$", format!("not JSON: {e}")))?;
    Ok(schema_of(&v).as_deref() == Some(crate::io::sweep::SWEEP_SCHEMA))
}

/// Where `compare` writes without `--out`: `results/compare_STEM/`.
/// Every file a comparison of `path` (a problem or a sweep file) reads.
pub fn input_files(path: &Path) -> Result<Vec<PathBuf>, crate::Error> {
    let text = crate::io::read_text(path)?;
    let value: serde_json::Value = crate::io::parse_json(&text, path)?;
    if crate::io::schema_of(&value).as_deref() == Some(crate::io::sweep::SWEEP_SCHEMA) {
        Ok(crate::io::sweep::Sweep::load(path)?.input_files(path))
    } else {
        Ok(crate::io::problem::Problem::load(path)?.input_files())
    }
}

/// The default output directory of a comparison of `path`.
pub fn default_dir(path: &Path) -> PathBuf {
    Path::new("results").join(format!("compare_{}", crate::io::file_stem(path, "compare")))
}

/// A solve's mesh passes as progress.
struct Passes<'a>(&'a mut dyn FnMut(Progress));

impl crate::solve::Observer for Passes<'_> {
    fn pass_ends(&mut self, pass: &crate::io::results::MeshPass) {
        (self.0)(Progress::Pass(pass));
    }
}

/// `touchdown compare FILE`: a problem or a sweep, both methods, into
/// `out` (default [`default_dir`]); a sweep runs `jobs` workers and reports
/// to `progress`.
pub fn compare(
    path: &Path,
    out: Option<&Path>,
    jobs: usize,
    progress: &mut dyn FnMut(Progress),
) -> Result<Comparison, SweepError> {
    let stem = crate::io::file_stem(path, "compare");
    let out = out.map_or_else(|| default_dir(path), Path::to_path_buf);
    let mut c = Comparison {
        schema: COMPARISON_SCHEMA.into(),
        name: stem,
        notes: vec![crate::shooting::OPTIMIZER_NOTE.into()],
        ..Default::default()
    };
    if is_sweep(path)? {
        let sweep = Sweep::load(path)?;
        let mut dirs: Vec<(Method, PathBuf)> = Vec::new();
        for m in [Method::Collocation, Method::Shooting] {
            let dir = out.join(m.as_str());
            let opts = crate::sweep::RunOptions { jobs, shard: None, method: m, retry_failed: false };
            crate::sweep::run(path, &dir, opts, progress)?;
            dirs.push((m, dir));
        }
        for case in sweep.cases() {
            let case = &case;
            for (m, dir) in &dirs {
                let name = format!("case_{:03}", case.index);
                let (_, res, err) = crate::sweep::case_paths(dir, case.index);
                c.rows.push(match Results::read(&res) {
                    Ok(r) => row(&name, &r),
                    Err(e) => match CaseFailure::read(&err) {
                        Ok(f) => failed_row(&name, *m, &f.error, f.wall_time_s),
                        Err(_) => failed_row(&name, *m, &e.to_string(), 0.0),
                    },
                });
            }
        }
    } else {
        let p = Problem::load(path)?;
        if matches!(p.file.mode, Mode::Descent | Mode::Landing) {
            c.notes.push(format!(
                "the problem's mode is {}: collocation solves only that part, the shooting pipeline always flies descent and landing",
                p.file.mode.as_str()
            ));
        }
        progress(Progress::Note(format!("{}: collocation", p.file.name)));
        let mut passes = Passes(progress);
        let opts = crate::solve::SolveOptions { observer: Some(&mut passes), ..Default::default() };
        let coll = crate::solve::solve_problem(&p, opts);
        progress(Progress::Note(format!("{}: shooting (the thesis' method; minutes)", p.file.name)));
        let shoot = crate::shooting::solve_shooting(&p);
        match coll {
            Ok(r) => {
                r.write(&out.join("collocation.json"))?;
                c.rows.push(row(&p.file.name, &r));
            }
            Err(e) => c.rows.push(failed_row(&p.file.name, Method::Collocation, &e.to_string(), 0.0)),
        }
        shoot.write(&out.join("shooting.json"))?;
        c.rows.push(row(&p.file.name, &shoot));
    }
    c.totals = totals(&c.rows);
    write_json_atomic(&out.join("comparison.json"), &c)?;
    Ok(c)
}
