//! `touchdown compare`: the collocation solver and the thesis' shooting
//! baseline on the same cases, side by side, judged by the same rules.
//!
//! A comparison file (`touchdown.comparison/1`) has one row per case and
//! method and one total per method. "Evaluations" are each method's own
//! unit of work: NLP callbacks for collocation (each evaluates the model
//! at every collocation point), whole-trajectory simulations for shooting.

use crate::cli::{read_results, MethodArg};
use crate::io::problem::Problem;
use crate::io::results::Results;
use crate::io::write_json_atomic;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Schema tag of comparison files.
pub const COMPARISON_SCHEMA: &str = "touchdown.comparison/1";

/// One method on one case.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Row {
    /// Case name.
    pub case: String,
    /// `collocation` or `shooting`.
    pub method: String,
    /// Solver status (`failed` when the run produced no results).
    pub status: String,
    /// Verified feasible: solver success and the verification passed.
    pub feasible: bool,
    /// The verification alone passed (every limit met within 1e-6, local
    /// error within tolerance) and the vehicle stopped, whatever the
    /// solver's status.
    pub limits_met: bool,
    /// Objective in the method's own terms.
    pub objective: Option<f64>,
    /// Touchdown horizontal speed, m/s.
    pub touchdown_vx_mps: Option<f64>,
    /// Touchdown sink rate, m/s.
    pub touchdown_vz_mps: Option<f64>,
    /// Touchdown pitch, deg.
    pub touchdown_theta_deg: Option<f64>,
    /// Stopping distance from touchdown, m.
    pub stop_distance_m: Option<f64>,
    /// Worst scaled constraint violation of the solution (collocation: at
    /// its points; shooting: along its simulated trajectory).
    pub violation: Option<f64>,
    /// The binding limit and its margin (the smallest margin relative to
    /// its typical size, as in sweep summaries).
    pub binding: Option<(String, f64)>,
    /// Wall time, s.
    pub wall_time_s: f64,
    /// Evaluations (see the module docs).
    pub evaluations: u64,
    /// IPOPT iterations.
    pub iterations: i64,
}

/// Totals of one method.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Total {
    /// Method.
    pub method: String,
    /// Cases run.
    pub cases: usize,
    /// Verified feasible.
    pub feasible: usize,
    /// Limits met.
    pub limits_met: usize,
    /// Summed wall time of the cases, s.
    pub wall_time_s: f64,
    /// Summed evaluations.
    pub evaluations: u64,
    /// Summed IPOPT iterations.
    pub iterations: i64,
}

/// A comparison file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// `touchdown.comparison/1`.
    pub schema: String,
    /// Problem or sweep name.
    pub name: String,
    /// Rows, case by case, collocation first.
    pub rows: Vec<Row>,
    /// Totals per method.
    pub totals: Vec<Total>,
    /// Notes (e.g. the optimizer the baseline had to use).
    pub notes: Vec<String>,
}

/// The row of a results file.
pub fn row(case: &str, res: &Results) -> Row {
    let v = res.verification.as_ref();
    let st = res.solver.clone().unwrap_or_default();
    let evaluations = if res.method == "shooting" {
        st.evaluations.get("simulations").copied().unwrap_or(0)
    } else {
        ["objective", "gradient", "constraints", "jacobian", "hessian"]
            .iter()
            .map(|k| st.evaluations.get(*k).copied().unwrap_or(0))
            .sum()
    };
    Row {
        case: case.into(),
        method: res.method.clone(),
        status: res.status.clone(),
        feasible: res.feasible,
        limits_met: v.is_some_and(|v| {
            v.max_local_error <= v.local_tolerance && v.max_constraint_violation <= v.violation_tolerance
        }) && res.stop.is_some(),
        objective: res.objective,
        touchdown_vx_mps: res.touchdown.as_ref().map(|t| t.vx_mps),
        touchdown_vz_mps: res.touchdown.as_ref().map(|t| t.vz_mps),
        touchdown_theta_deg: res.touchdown.as_ref().map(|t| t.theta_deg),
        stop_distance_m: res.stop.as_ref().map(|s| s.distance_m),
        violation: v.map(|v| v.max_constraint_violation),
        binding: crate::sweep::binding(&res.margins),
        wall_time_s: res.total_time_s,
        evaluations,
        iterations: st.iterations,
    }
}

/// A row for a run that left no results.
pub fn failed_row(case: &str, method: &str, error: &str, wall: f64) -> Row {
    Row {
        case: case.into(),
        method: method.into(),
        status: format!("failed: {error}"),
        wall_time_s: wall,
        ..Default::default()
    }
}

/// Totals per method, in the order the methods first appear.
pub fn totals(rows: &[Row]) -> Vec<Total> {
    let mut out: Vec<Total> = Vec::new();
    for r in rows {
        let t = match out.iter().position(|t| t.method == r.method) {
            Some(i) => &mut out[i],
            None => {
                out.push(Total { method: r.method.clone(), ..Default::default() });
                out.last_mut().unwrap_or_else(|| unreachable!())
            }
        };
        t.cases += 1;
        t.feasible += r.feasible as usize;
        t.limits_met += r.limits_met as usize;
        t.wall_time_s += r.wall_time_s;
        t.evaluations += r.evaluations;
        t.iterations += r.iterations;
    }
    out
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.prec$}"))
}

/// The table as text.
pub fn table(c: &Comparison) -> String {
    let mut s = format!(
        "{:<20} {:<11} {:<28} {:>8} {:>6} {:>11} {:>7} {:>7} {:>6} {:>7} {:>9} {:>9} {:>9} {:>6}\n",
        "case",
        "method",
        "status",
        "verified",
        "limits",
        "objective",
        "vx m/s",
        "vz m/s",
        "th deg",
        "stop m",
        "violation",
        "time s",
        "evals",
        "iters"
    );
    for r in &c.rows {
        let mut status = r.status.clone();
        status.truncate(28);
        s += &format!(
            "{:<20} {:<11} {:<28} {:>8} {:>6} {:>11} {:>7} {:>7} {:>6} {:>7} {:>9} {:>9.2} {:>9} {:>6}\n",
            r.case,
            r.method,
            status,
            if r.feasible { "yes" } else { "no" },
            if r.limits_met { "yes" } else { "no" },
            r.objective.map_or("-".into(), |v| format!("{v:.4e}")),
            opt(r.touchdown_vx_mps, 2),
            opt(r.touchdown_vz_mps, 3),
            opt(r.touchdown_theta_deg, 2),
            opt(r.stop_distance_m, 0),
            r.violation.map_or("-".into(), |v| format!("{v:.1e}")),
            r.wall_time_s,
            r.evaluations,
            r.iterations
        );
    }
    s += "totals:\n";
    for t in &c.totals {
        s += &format!(
            "  {:<11} {} cases, {} verified feasible, {} within every limit, {:.1} s, {} evaluations, {} IPOPT iterations\n",
            t.method, t.cases, t.feasible, t.limits_met, t.wall_time_s, t.evaluations, t.iterations
        );
    }
    if let (Some(a), Some(b)) = (c.totals.first(), c.totals.get(1)) {
        if a.wall_time_s > 0.0 {
            s += &format!(
                "  wall-time ratio {} / {}: {:.1}\n",
                b.method,
                a.method,
                b.wall_time_s / a.wall_time_s
            );
        }
    }
    for n in &c.notes {
        s += &format!("note: {n}\n");
    }
    s
}

/// Is this JSON file a sweep file?
fn is_sweep(path: &Path) -> Result<bool> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
    Ok(v.get("schema").and_then(|s| s.as_str()) == Some(crate::sweep::SWEEP_SCHEMA))
}

/// Where `compare` writes without `--out`: `results/compare_STEM/`.
pub fn default_dir(path: &Path) -> PathBuf {
    Path::new("results").join(format!("compare_{}", crate::io::file_stem(path, "compare")))
}

/// `touchdown compare FILE [--out DIR] [--jobs N]`: a problem or a sweep.
pub fn compare(path: &Path, out: Option<&Path>, jobs: Option<usize>) -> Result<Comparison> {
    let stem = crate::io::file_stem(path, "compare");
    let out = out.map_or_else(|| default_dir(path), Path::to_path_buf);
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    let mut c = Comparison {
        schema: COMPARISON_SCHEMA.into(),
        name: stem.clone(),
        notes: vec![crate::shooting::OPTIMIZER_NOTE.into()],
        ..Default::default()
    };
    if is_sweep(path)? {
        let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        let sweep = crate::sweep::Sweep::load(path)?;
        let mut dirs: Vec<(MethodArg, PathBuf)> = Vec::new();
        for (m, name) in [(MethodArg::Collocation, "collocation"), (MethodArg::Shooting, "shooting")] {
            let dir = out.join(name);
            eprintln!("compare: {name} on {} cases into {}", sweep.cases.len(), dir.display());
            crate::sweep::run(path, &dir, jobs, None, m)?;
            dirs.push((m, dir));
        }
        for case in &sweep.cases {
            for (m, dir) in &dirs {
                let name = format!("case_{:03}", case.index);
                let method = if *m == MethodArg::Shooting { "shooting" } else { "collocation" };
                let (_, res, err) = crate::sweep::case_paths(dir, case.index);
                c.rows.push(match read_results(&res) {
                    Ok(r) => row(&name, &r),
                    Err(_) => {
                        let e: serde_json::Value = std::fs::read_to_string(&err)
                            .ok()
                            .and_then(|t| serde_json::from_str(&t).ok())
                            .unwrap_or_default();
                        failed_row(
                            &name,
                            method,
                            e.get("error").and_then(|v| v.as_str()).unwrap_or("no results"),
                            e.get("wall_time_s").and_then(|v| v.as_f64()).unwrap_or(0.0),
                        )
                    }
                });
            }
        }
    } else {
        let p = Problem::load(path)?;
        if matches!(p.file.mode, crate::io::problem::Mode::Descent | crate::io::problem::Mode::Landing) {
            c.notes.push(format!(
                "the problem's mode is {:?}: collocation solves only that part, the shooting pipeline always flies descent and landing",
                p.file.mode
            ));
        }
        let coll = crate::solve::solve_problem(&p, Default::default());
        let shoot = crate::shooting::solve_shooting(&p);
        match coll {
            Ok(r) => {
                write_json_atomic(&out.join("collocation.json"), &r)?;
                c.rows.push(row(&p.file.name, &r));
            }
            Err(e) => c.rows.push(failed_row(&p.file.name, "collocation", &format!("{e:#}"), 0.0)),
        }
        write_json_atomic(&out.join("shooting.json"), &shoot)?;
        c.rows.push(row(&p.file.name, &shoot));
    }
    c.totals = totals(&c.rows);
    write_json_atomic(&out.join("comparison.json"), &c)?;
    Ok(c)
}
