//! Requirement sweeps: a grid of vehicle (or limit) values over a base
//! problem, solved case by case in worker processes of this binary (Debian's
//! Ipopt 3.11 is not thread-safe, and a process isolates a crash), with
//! continuation, resume, sharding and a summary with margins and the
//! requirement read-out. The file formats are in [`crate::io::sweep`].
//!
//! Layout of an output directory:
//! `sweep.json` (the sweep file, its base relative to the directory),
//! `problems/case_NNN.json` (each case's problem file),
//! `cases/case_NNN.json` (its results, written atomically when it
//! finishes), `cases/case_NNN.error.json` (a failed or crashed case), and
//! `summary.json`.
//!
//! **Continuation is deterministic**: a case warm-starts from its neighbour
//! one step back along the axis of the smallest relative step
//! ([`Sweep::source`]; the sources form a tree rooted at the first case)
//! when that neighbour has a verified trajectory (verdict `feasible`, or
//! `infeasible` with its verified nearest landing), otherwise from the
//! guess law. A case waits for its source, and solves are bounded by
//! iterations, not seconds, so `--jobs 1` and `--jobs 2` give identical
//! results. Across shards a source in another shard is not waited for.
//!
//! A worker is this program run as `touchdown worker` with the arguments of
//! [`Job::args`]; it calls [`run_job`].

use crate::io::problem::{InputError, Problem, ProblemFile};
use crate::io::results::{Method, Results, Status, Verdict};
use crate::io::sweep::{Case, CaseFailure, CaseSummary, Requirement, Summary, Sweep, SUMMARY_SCHEMA};
use crate::io::{write_json_atomic, FileError};
use crate::report::binding;
use crate::solve::CollocationError;
use std::collections::BTreeMap;
use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Instant;

/// The subcommand of this program that runs one case.
pub const WORKER_COMMAND: &str = "worker";

/// Why a sweep (or one of its cases, in a worker) could not run.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The sweep or a case problem is invalid.
    #[error(transparent)]
    Input(#[from] InputError),
    /// A file could not be read or written.
    #[error(transparent)]
    File(#[from] FileError),
    /// A worker process could not be started.
    #[error("cannot start a worker for case {index}: {source}")]
    Spawn {
        /// Case index.
        index: usize,
        /// Cause.
        source: std::io::Error,
    },
    /// The path of this program is unknown.
    #[error("cannot find this program's path: {0}")]
    Exe(std::io::Error),
    /// `merge` without directories.
    #[error("merge needs at least one directory")]
    NoDirectories,
    /// The scheduler found cases that can never start.
    #[error("internal error: the remaining cases wait for sources that never finish")]
    Stuck,
    /// The collocation solve of a case failed.
    #[error(transparent)]
    Collocation(#[from] CollocationError),
}

/// One case for a worker: solve `problem` with `method` (from `warm_start`
/// when given) and write the results to `out`.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    /// The case's problem file.
    pub problem: PathBuf,
    /// Where its results go.
    pub out: PathBuf,
    /// A verified neighbour to start from.
    pub warm_start: Option<PathBuf>,
    /// Collocation or shooting.
    pub method: Method,
}

impl Job {
    /// The worker's command line after the program name.
    pub fn args(&self) -> Vec<OsString> {
        let mut a: Vec<OsString> =
            vec![WORKER_COMMAND.into(), self.problem.clone().into(), "--out".into(), self.out.clone().into()];
        if let Some(w) = &self.warm_start {
            a.extend(["--warm-start".into(), w.clone().into()]);
        }
        if self.method == Method::Shooting {
            a.extend(["--method".into(), "shooting".into()]);
        }
        a
    }
}

/// Runs one case in this process: solves and writes its results file.
pub fn run_job(job: &Job) -> Result<Results, SweepError> {
    let p = Problem::load(&job.problem)?;
    let res = match job.method {
        Method::Shooting => crate::shooting::solve_shooting(&p),
        _ => {
            let warm = job.warm_start.as_deref().map(Results::read).transpose()?;
            let opts = crate::solve::SolveOptions { warm_start: warm.as_ref(), ..Default::default() };
            crate::solve::solve_problem(&p, opts)?
        }
    };
    res.write(&job.out)?;
    Ok(res)
}

/// What a running sweep reports, for a progress display.
#[derive(Debug)]
pub enum Progress<'a> {
    /// A sweep starts: its label, the cases it owns, those already done.
    Start {
        /// The sweep's name (and method).
        label: String,
        /// Cases of this run (this shard).
        total: usize,
        /// Cases finished before this run.
        done: usize,
    },
    /// A case finished.
    Case(&'a CaseSummary),
}

/// Files of a case in an output directory: its problem, its results and
/// its failure record.
pub fn case_paths(out: &Path, index: usize) -> (PathBuf, PathBuf, PathBuf) {
    let n = format!("case_{index:03}");
    (
        out.join("problems").join(format!("{n}.json")),
        out.join("cases").join(format!("{n}.json")),
        out.join("cases").join(format!("{n}.error.json")),
    )
}

fn summarize_case(case: &Case, out: &Path, source: Option<usize>) -> Option<CaseSummary> {
    let (_, res_path, err_path) = case_paths(out, case.index);
    let mut s = CaseSummary {
        index: case.index,
        config: case.config.clone(),
        warm_start_from: source,
        ..Default::default()
    };
    if res_path.exists() {
        let r = match Results::read(&res_path) {
            Ok(r) => r,
            Err(e) => {
                // A results file this program cannot read is a failed case,
                // reported with the reason, never dropped.
                s.status = Status::Failed;
                s.error = Some(e.to_string());
                return Some(s);
            }
        };
        s.status = r.status.clone();
        s.feasible = r.feasible;
        // Files written before verdicts existed: feasible or undecided.
        s.verdict = r.verdict.unwrap_or(if r.feasible { Verdict::Feasible } else { Verdict::Undecided });
        s.violations = r.violations.clone();
        s.objective = r.objective;
        s.touchdown = r.touchdown.clone();
        s.stop_distance_m = r.stop.as_ref().map(|x| x.distance_m);
        // The main-gear height is zero at touchdown by definition: no margin
        // (results written before it was dropped from `margins` carry it).
        s.margins = r.margins.into_iter().filter(|(k, _)| k != "gear_height_m").collect();
        s.binding = binding(&s.margins);
        s.iterations = r.mesh_history.iter().map(|m| m.iterations).sum();
        s.wall_time_s = r.total_time_s;
        return Some(s);
    }
    if !err_path.exists() {
        return None;
    }
    match CaseFailure::read(&err_path) {
        Ok(f) => {
            s.status = if f.status == Status::Unset { Status::Failed } else { f.status };
            s.error = Some(f.error);
            s.wall_time_s = f.wall_time_s;
        }
        Err(e) => {
            s.status = Status::Failed;
            s.error = Some(e.to_string());
        }
    }
    Some(s)
}

/// Builds the summary from whatever case files exist in `dirs`.
pub fn summarize(sweep: &Sweep, dirs: &[PathBuf], wall: f64) -> Summary {
    let names = sweep.axis_names();
    let mut sum = Summary {
        schema: SUMMARY_SCHEMA.into(),
        name: sweep.file.name.clone(),
        axes: names.iter().cloned().zip(sweep.values.iter().cloned()).collect(),
        wall_time_s: wall,
        ..Default::default()
    };
    for case in &sweep.cases {
        let s = dirs.iter().find_map(|d| summarize_case(case, d, sweep.source(case)));
        if let Some(s) = s {
            sum.finished += 1;
            sum.feasible += usize::from(s.feasible);
            sum.infeasible += usize::from(s.verdict == Verdict::Infeasible);
            sum.undecided += usize::from(s.verdict == Verdict::Undecided);
            sum.failed += usize::from(s.error.is_some());
            sum.case_time_s += s.wall_time_s;
            sum.cases.push(s);
        }
    }
    for (free, out) in [("wing_area_m2", &mut sum.min_wing_area_m2), ("xld", &mut sum.min_xld)] {
        let Some(fa) = names.iter().position(|n| n == free) else { continue };
        let fixed: Vec<usize> = (0..names.len()).filter(|&a| a != fa).collect();
        let mut groups: BTreeMap<Vec<u64>, Requirement> = BTreeMap::new();
        for c in &sweep.cases {
            let key: Vec<u64> = fixed.iter().map(|&a| c.grid_index[a] as u64).collect();
            let entry = groups.entry(key).or_insert_with(|| Requirement {
                at: fixed.iter().map(|&a| (names[a].clone(), c.config[&names[a]])).collect(),
                smallest_feasible: None,
            });
            if sum.cases.iter().any(|s| s.index == c.index && s.feasible) {
                let v = c.config[free];
                entry.smallest_feasible = Some(entry.smallest_feasible.map_or(v, |m: f64| m.min(v)));
            }
        }
        *out = groups.into_values().collect();
    }
    sum
}

/// The sweep file as written into an output directory: its base relative
/// to that directory, so that `touchdown merge` finds it from there.
fn write_sweep_copy(sweep: &Sweep, out: &Path) -> Result<(), FileError> {
    let mut copy = sweep.file.clone();
    copy.base = crate::io::relative_to(&sweep.base_path, out).display().to_string();
    write_json_atomic(&out.join("sweep.json"), &copy)
}

/// Runs a sweep (or one shard of it) into `out` with `jobs` workers,
/// reporting each finished case to `progress`.
pub fn run(
    path: &Path,
    out: &Path,
    jobs: usize,
    shard: Option<(usize, usize)>,
    method: Method,
    progress: &mut dyn FnMut(Progress),
) -> Result<Summary, SweepError> {
    let t0 = Instant::now();
    let sweep = Sweep::load(path)?;
    let problems = out.join("problems");
    for d in [&problems, &out.join("cases")] {
        std::fs::create_dir_all(d).map_err(|source| FileError::Io {
            path: d.display().to_string(),
            action: "cannot create",
            source,
        })?;
    }
    write_sweep_copy(&sweep, out)?;
    let exe = std::env::current_exe().map_err(SweepError::Exe)?;
    let mine: Vec<usize> = sweep
        .cases
        .iter()
        .filter(|c| shard.is_none_or(|(k, n)| c.index % n == k - 1))
        .map(|c| c.index)
        .collect();
    // Write every case's problem, validated: a case with a bad value is
    // recorded as failed now and never run.
    let mut pending: Vec<usize> = Vec::new();
    for &i in &mine {
        let case = &sweep.cases[i];
        let (prob, res, err) = case_paths(out, i);
        if res.exists() || err.exists() {
            continue;
        }
        let value = sweep.case_problem(case, &problems).map_err(|e| InputError {
            file: path.display().to_string(),
            at: "$.grid".into(),
            reason: e.to_string(),
        })?;
        let text = serde_json::to_string_pretty(&value).unwrap_or_default();
        if let Err(e) = ProblemFile::parse(&text, &prob.display().to_string()) {
            let f =
                CaseFailure { status: Status::Failed, error: e.to_string(), exit: None, wall_time_s: 0.0 };
            write_json_atomic(&err, &f)?;
            continue;
        }
        write_json_atomic(&prob, &value)?;
        pending.push(i);
    }
    let total = mine.len();
    let label = if method == Method::Shooting {
        format!("{} (shooting)", sweep.file.name)
    } else {
        sweep.file.name.clone()
    };
    progress(Progress::Start { label, total, done: total - pending.len() });
    let finished = |i: usize| case_paths(out, i).1.exists() || case_paths(out, i).2.exists();
    let verified_source = |i: usize| -> Option<PathBuf> {
        let res = case_paths(out, i).1;
        let r = Results::read(&res).ok()?;
        matches!(r.verdict, Some(Verdict::Feasible | Verdict::Infeasible)).then_some(res)
    };
    let mut running: Vec<(usize, Child, Instant)> = Vec::new();
    let jobs = jobs.max(1);
    while !pending.is_empty() || !running.is_empty() {
        // Launch every ready case while a worker is free.
        let mut k = 0;
        while running.len() < jobs && k < pending.len() {
            let i = pending[k];
            let src = sweep.source(&sweep.cases[i]);
            if src.is_some_and(|s| mine.contains(&s) && !finished(s)) {
                k += 1;
                continue;
            }
            pending.remove(k);
            let (prob, res, _) = case_paths(out, i);
            // The thesis' method has no warm start: every case is optimised
            // from its own swarm.
            let warm_start = if method == Method::Shooting { None } else { src.and_then(verified_source) };
            let job = Job { problem: prob, out: res, warm_start, method };
            let child = Command::new(&exe)
                .args(job.args())
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .map_err(|source| SweepError::Spawn { index: i, source })?;
            running.push((i, child, Instant::now()));
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
        let mut still = Vec::new();
        for (i, mut child, started) in running.drain(..) {
            let status = match child.try_wait() {
                Ok(None) => {
                    still.push((i, child, started));
                    continue;
                }
                Ok(Some(status)) => Some(status),
                Err(_) => None,
            };
            let (_, res, err) = case_paths(out, i);
            let mut stderr = String::new();
            if let Some(mut e) = child.stderr.take() {
                use std::io::Read;
                let _ = e.read_to_string(&mut stderr);
            }
            if !status.is_some_and(|s| s.success()) || !res.exists() {
                let code = status.and_then(|s| s.code());
                let kind = if code.is_none() { Status::Crashed } else { Status::Failed };
                let msg =
                    stderr.lines().rev().find(|l| !l.trim().is_empty()).unwrap_or("no message").to_string();
                let f = CaseFailure {
                    status: kind,
                    error: msg,
                    exit: code,
                    wall_time_s: started.elapsed().as_secs_f64(),
                };
                write_json_atomic(&err, &f)?;
            }
            if let Some(s) = summarize_case(&sweep.cases[i], out, sweep.source(&sweep.cases[i])) {
                progress(Progress::Case(&s));
            }
        }
        running = still;
        if running.is_empty()
            && !pending.is_empty()
            && pending
                .iter()
                .all(|&i| sweep.source(&sweep.cases[i]).is_some_and(|s| mine.contains(&s) && !finished(s)))
        {
            return Err(SweepError::Stuck);
        }
    }
    let summary = summarize(&sweep, &[out.to_path_buf()], t0.elapsed().as_secs_f64());
    write_json_atomic(&out.join("summary.json"), &summary)?;
    Ok(summary)
}

/// Combines the case files of several output directories (shards) into one
/// summary written to the first directory.
pub fn merge(dirs: &[PathBuf]) -> Result<Summary, SweepError> {
    let Some(first) = dirs.first() else { return Err(SweepError::NoDirectories) };
    let sweep = Sweep::load(&first.join("sweep.json"))?;
    let summary = summarize(&sweep, dirs, 0.0);
    write_json_atomic(&first.join("summary.json"), &summary)?;
    Ok(summary)
}
