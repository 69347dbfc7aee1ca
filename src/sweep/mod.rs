//! Requirement sweeps: a grid of vehicle (or limit) values over a base
//! problem, solved case by case in worker processes of this binary (Debian's
//! Ipopt 3.11 is not thread-safe, and a process isolates a crash), with
//! continuation, resume, sharding and a summary with margins and the
//! requirement read-out. The file formats are in [`crate::io::sweep`].
//!
//! Layout of an output directory:
//! `manifest.json` (the sweep file and its base as loaded: what `merge`
//! and `status` need, with nothing outside the directory),
//! `problems/case_NNN.json` (each case's problem file),
//! `cases/case_NNN.json` (its results, written atomically when it
//! finishes), `cases/case_NNN.error.json` (a failed or crashed case), and
//! `summary.json`.
//!
//! **Starts are deterministic**: by default every case starts from the
//! guess law ([`crate::io::sweep::Continuation`] says why). With
//! `"continuation": "neighbour"` a case warm-starts from its neighbour one
//! step back along the axis of the smallest relative step
//! ([`Sweep::source`]; the sources form a tree rooted at the first case)
//! when that neighbour has a verified trajectory (verdict `feasible`, or
//! `infeasible` with its verified nearest landing), on its own first mesh,
//! otherwise from the guess law; it then waits for its source. Solves are
//! bounded by iterations, not seconds, so `--jobs 1` and `--jobs 2` give
//! identical results. Across shards a source in another shard is not waited for.
//!
//! A worker is this program run as `touchdown worker` with the arguments of
//! [`Job::args`]; it calls [`run_job`].

use crate::io::problem::{InputError, Problem, ProblemFile};
use crate::io::results::{CaseStatus, Failure, MeshPass, Method, Results, Verdict};
pub use crate::io::sweep::NO_START_EXIT;
use crate::io::sweep::{
    Case, CaseFailure, CaseSummary, Continuation, Requirement, Summary, Sweep, SUMMARY_SCHEMA,
};
use crate::io::{create_dir, write_json_atomic, FileError};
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
    /// Another sweep holds the output directory.
    #[error("{0}: another sweep is running into this directory (its lock is held); wait for it or use another --out")]
    Busy(String),
    /// `merge` of directories that hold different sweeps.
    #[error("{dir}: its sweep defines other cases than {first}'s (case {case} differs); merge only shards of one sweep")]
    Mismatch {
        /// The directory that differs.
        dir: String,
        /// The first directory.
        first: String,
        /// The first case whose problem differs.
        case: usize,
    },
    /// A summary would lose finished cases.
    #[error(
        "{path}: not replaced: it lists {old} finished cases, the case files found give {new} \
         (are the shards' cases/ directories missing?)"
    )]
    Shrink {
        /// The summary kept.
        path: String,
        /// Its finished cases.
        old: usize,
        /// The finished cases found now.
        new: usize,
    },
    /// `merge` of directories that do not hold every case.
    #[error(
        "{count} of {total} cases have no file in the directories given: {missing}; merge the other shards too, \
         or pass --partial to write a summary that says which are missing"
    )]
    Incomplete {
        /// The missing cases, listed.
        missing: String,
        /// How many.
        count: usize,
        /// Of how many.
        total: usize,
    },
    /// `sweep --out` names a directory that holds something else.
    #[error(
        "{dir}: not a sweep's output directory (it has files and no manifest.json); give a new or empty \
         directory"
    )]
    NotSweepDir {
        /// The directory.
        dir: String,
    },
    /// `sweep --out` names another sweep's directory.
    #[error("{dir}: it holds the sweep {other}, not {this}; give another --out")]
    OtherSweep {
        /// The directory.
        dir: String,
        /// The sweep it holds.
        other: String,
        /// This sweep.
        this: String,
    },
    /// The scheduler found cases that can never start.
    #[error("internal error: the remaining cases wait for sources that never finish")]
    Stuck,
    /// The collocation solve of a case failed.
    #[error(transparent)]
    Collocation(#[from] CollocationError),
}

impl SweepError {
    /// The guess law could not start the case's solve: a worker exits with
    /// [`NO_START_EXIT`], and the sweep tries a neighbour's trajectory.
    pub fn is_no_start(&self) -> bool {
        matches!(self, SweepError::Collocation(CollocationError::Guess(_)))
    }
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
    /// The case's fingerprint, written into its results.
    pub fingerprint: Option<String>,
    /// A retry of an undecided cold start from this case's verified
    /// trajectory (`warm_start`); the cold attempt's results are at `out`.
    pub retry_from: Option<usize>,
}

impl Job {
    /// The worker's command line after the program name, run by this
    /// process (the sweep): its pid goes with it, so that a worker whose
    /// sweep died before the worker started knows at once.
    pub fn args(&self) -> Vec<OsString> {
        let mut a: Vec<OsString> =
            vec![WORKER_COMMAND.into(), self.problem.clone().into(), "--out".into(), self.out.clone().into()];
        a.extend(["--sweep-pid".into(), std::process::id().to_string().into()]);
        if let Some(w) = &self.warm_start {
            a.extend(["--warm-start".into(), w.clone().into()]);
        }
        if self.method == Method::Shooting {
            a.extend(["--method".into(), "shooting".into()]);
        }
        if let Some(f) = &self.fingerprint {
            a.extend(["--fingerprint".into(), f.into()]);
        }
        if let Some(n) = self.retry_from {
            a.extend(["--retry-from".into(), n.to_string().into()]);
        }
        a
    }
}

/// Runs one case in this process: solves and writes its results file.
pub fn run_job(job: &Job) -> Result<Results, SweepError> {
    let p = Problem::load(&job.problem)?;
    let mut res = match job.method {
        Method::Shooting => crate::shooting::solve_shooting(&p),
        _ => {
            let warm = job.warm_start.as_deref().map(Results::read).transpose()?;
            // A continuation start begins on the case's own first mesh; a
            // retry of an undecided cold case on its neighbour's (as measured
            // when the retries were built).
            let opts = crate::solve::SolveOptions {
                warm_start: warm.as_ref(),
                warm_on_start_mesh: job.retry_from.is_none(),
                ..Default::default()
            };
            crate::solve::solve_problem(&p, opts)?
        }
    };
    res.fingerprint = job.fingerprint.clone();
    // A case whose problem carries dispersions is also flown through
    // them, about its own plan, on this worker's one thread (the sweep
    // runs a worker per job).
    if job.method != Method::Shooting && p.file.dispersions.is_some() {
        res.dispersions = Some(match res.verdict {
            Some(Verdict::Feasible) => crate::dispersion::plan::assess_case(&p, 1),
            v => crate::io::results::CaseDispersions {
                notes: vec![format!(
                    "the nominal case is {}: no plan to fly",
                    v.unwrap_or_default().as_str()
                )],
                ..Default::default()
            },
        });
    }
    if let Some(n) = job.retry_from {
        // The retry's cost includes the cold attempt's: its passes come
        // first in the history and its time is added.
        let earlier = match Results::read(&job.out) {
            Ok(before) => {
                res.total_time_s += before.total_time_s;
                let history =
                    before.mesh_history.into_iter().chain(std::mem::take(&mut res.mesh_history)).collect();
                crate::solve::attach_history(&mut res, history);
                res.retried_from = before.retried_from;
                "undecided from its earlier start"
            }
            // No results: the guess law could not start it (its failure
            // record is beside the results path), and earlier retries
            // from other neighbours failed too.
            Err(_) => {
                if let Ok(f) = CaseFailure::read(&failure_path(&job.out)) {
                    res.total_time_s += f.wall_time_s;
                    res.retried_from = f.retried_from;
                }
                "the guess law could not start it"
            }
        };
        res.retried_from.push(n);
        res.notes.push(format!("{earlier}; solved again from case {n}'s verified trajectory"));
    }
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
    /// Something the user should know before the cases run, or a stage of
    /// in-process work (`compare` of one problem).
    Note(String),
    /// A mesh pass of an in-process solve finished.
    Pass(&'a MeshPass),
}

/// Files of a case in an output directory: its problem, its results and
/// its failure record.
pub fn case_paths(out: &Path, index: usize) -> (PathBuf, PathBuf, PathBuf) {
    let n = format!("case_{index:03}.json");
    let res = out.join("cases").join(&n);
    let err = failure_path(&res);
    (out.join("problems").join(n), res, err)
}

/// A case's failure record, beside its results file `res`
/// (`case_NNN.error.json`).
fn failure_path(res: &Path) -> PathBuf {
    res.with_extension("error.json")
}

/// What a case's files in an output directory say, judged against the
/// fingerprints the current sweep file gives it, with what was read.
#[derive(Debug)]
enum CaseFiles {
    /// No file.
    Absent,
    /// Results of this very case.
    Done(Box<Results>),
    /// This case ended without results: its failure record (`failed`: the
    /// worker reported an error, or its results file cannot be read;
    /// `crashed`: the worker died).
    Ended(CaseFailure),
    /// Files of another problem, method or program version, or unreadable
    /// ones of unknown origin.
    Stale,
}

/// The fingerprint a case file carries and the method it was made with.
fn file_fingerprint(path: &Path) -> Option<(Option<String>, Option<Method>)> {
    let text = crate::io::read_text(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let fp = v.get("fingerprint").and_then(|f| f.as_str()).map(String::from);
    let method = v.get("method").and_then(|m| serde_json::from_value(m.clone()).ok());
    Some((fp, method))
}

/// Judges a case's files: results count only under the fingerprint of
/// their own method (`method` when given), a failure record under that of
/// `method` or, when none is given, of either method.
fn case_files(sweep: &Sweep, case: &Case, out: &Path, method: Option<Method>) -> CaseFiles {
    let (_, res, err) = case_paths(out, case.index);
    let expect = |m: Method| sweep.fingerprint(case, m).ok();
    if res.exists() {
        let ours = |fp: Option<&str>, m: Option<Method>| match (fp, m) {
            (Some(fp), Some(m)) => method.is_none_or(|x| x == m) && expect(m).as_deref() == Some(fp),
            _ => false,
        };
        // A results file of this case that this program cannot read (a
        // non-finite number, a truncated write) is a failed case: counted,
        // reported, and run again with `--retry-failed`.
        return match Results::read(&res) {
            Ok(r) if ours(r.fingerprint.as_deref(), Some(r.method)) => CaseFiles::Done(Box::new(r)),
            Ok(_) => CaseFiles::Stale,
            Err(e) => match file_fingerprint(&res) {
                Some((fp, m)) if ours(fp.as_deref(), m) => CaseFiles::Ended(CaseFailure {
                    status: Failure::Failed,
                    error: e.to_string(),
                    fingerprint: fp,
                    ..Default::default()
                }),
                // A file that is not JSON at all (truncated, overwritten)
                // says nothing of its origin: this case's, and failed.
                None => CaseFiles::Ended(CaseFailure {
                    status: Failure::Failed,
                    error: format!("its results file cannot be read: {e}"),
                    fingerprint: expect(method.unwrap_or(Method::Collocation)),
                    ..Default::default()
                }),
                _ => CaseFiles::Stale,
            },
        };
    }
    if !err.exists() {
        return CaseFiles::Absent;
    }
    let ok = |fp: &str| match method {
        Some(m) => expect(m).as_deref() == Some(fp),
        None => [Method::Collocation, Method::Shooting].iter().any(|&m| expect(m).as_deref() == Some(fp)),
    };
    match CaseFailure::read(&err) {
        Ok(f) if f.fingerprint.as_deref().is_some_and(ok) => CaseFiles::Ended(f),
        _ => CaseFiles::Stale,
    }
}

/// A case's summary line from its judged files (`None`: not finished).
fn summarize_case(case: &Case, source: Option<usize>, files: CaseFiles) -> Option<CaseSummary> {
    let mut s = CaseSummary {
        index: case.index,
        config: case.config.clone(),
        warm_start_from: source,
        ..Default::default()
    };
    match files {
        CaseFiles::Done(r) => {
            let r = *r;
            s.warm_start_from = source.or(r.retried_from.last().copied());
            s.status = CaseStatus::Ended(r.status.clone());
            s.feasible = r.feasible;
            // Files written before verdicts existed: feasible or undecided.
            s.verdict = r.verdict.unwrap_or(if r.feasible { Verdict::Feasible } else { Verdict::Undecided });
            s.violations = r.violations.clone();
            s.objective = r.objective;
            s.touchdown = r.touchdown.clone();
            s.stop_distance_m = r.stop.as_ref().map(|x| x.distance_m);
            // The main-gear height is zero at touchdown by definition: no
            // margin (results written before it was dropped carry it).
            s.margins = r.margins.into_iter().filter(|(k, _)| k != "gear_height_m").collect();
            s.binding = binding(&s.margins);
            s.iterations = r.mesh_history.iter().map(|m| m.iterations).sum();
            s.wall_time_s = r.total_time_s;
            s.dispersions = r.dispersions;
        }
        CaseFiles::Ended(f) => {
            s.status = f.status.into();
            s.error = Some(f.error);
            s.wall_time_s = f.wall_time_s;
        }
        CaseFiles::Absent | CaseFiles::Stale => return None,
    }
    Some(s)
}

/// Builds the summary from the case files in `dirs` that belong to this
/// sweep (their fingerprints match; of `method` when given).
pub fn summarize(sweep: &Sweep, dirs: &[PathBuf], wall: f64, method: Option<Method>) -> Summary {
    let names = sweep.axis_names();
    let mut sum = Summary {
        schema: SUMMARY_SCHEMA.into(),
        name: sweep.file.name.clone(),
        axes: names.iter().cloned().zip(sweep.values.iter().cloned()).collect(),
        wall_time_s: wall,
        ..Default::default()
    };
    for case in sweep.cases() {
        let case = &case;
        let s = dirs
            .iter()
            .find_map(|d| summarize_case(case, sweep.source(case), case_files(sweep, case, d, method)));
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
        for c in sweep.cases() {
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

/// Checks that `out` may hold `sweep`'s files: a new or empty directory,
/// or one that holds this sweep (the same name; a changed grid or base
/// only makes case files stale), never an unrelated directory or another
/// sweep's.
fn claim(out: &Path, sweep: &Sweep) -> Result<(), SweepError> {
    let Ok(entries) = std::fs::read_dir(out) else { return Ok(()) };
    // Hidden files (a lock, a temporary file) are no one's results.
    let mut entries =
        entries.filter_map(Result::ok).filter(|e| !e.file_name().to_string_lossy().starts_with('.'));
    let manifest = out.join("manifest.json");
    if manifest.exists() {
        let theirs = Sweep::from_manifest(&manifest)?;
        // A sweep edited since (another grid, another base) is the same
        // sweep: the case files it no longer gives are set aside.
        if theirs.file.name != sweep.file.name {
            let describe = |s: &Sweep| format!("{:?} over {}", s.file.name, s.axes.join(" x "));
            return Err(SweepError::OtherSweep {
                dir: out.display().to_string(),
                other: describe(&theirs),
                this: describe(sweep),
            });
        }
        return Ok(());
    }
    // A directory written before manifests existed has its sweep file.
    if out.join("sweep.json").exists() || entries.next().is_none() {
        return Ok(());
    }
    Err(SweepError::NotSweepDir { dir: out.display().to_string() })
}

/// How a sweep runs beyond its file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOptions {
    /// Worker processes.
    pub jobs: usize,
    /// Only slice K of N (1-based).
    pub shard: Option<(usize, usize)>,
    /// Collocation or shooting.
    pub method: Method,
    /// Run again the cases whose workers reported an error (crashed cases
    /// are always run again).
    pub retry_failed: bool,
}

/// Takes the output directory's lock (`.lock`, held until the returned
/// file is dropped; the system releases it when the process dies, so a
/// killed sweep leaves no stale lock).
fn lock(out: &Path) -> Result<std::fs::File, SweepError> {
    let path = out.join(".lock");
    let f = std::fs::OpenOptions::new().create(true).truncate(false).write(true).open(&path).map_err(
        |source| FileError::Io { path: path.display().to_string(), action: "cannot open", cause: source },
    )?;
    match f.try_lock() {
        Ok(()) => Ok(f),
        Err(std::fs::TryLockError::WouldBlock) => Err(SweepError::Busy(out.display().to_string())),
        Err(std::fs::TryLockError::Error(source)) => {
            Err(FileError::Io { path: path.display().to_string(), action: "cannot lock", cause: source }
                .into())
        }
    }
}

/// Moves a case's files of another problem (or a retried failure) to
/// `cases/stale/`, named with their fingerprint, instead of deleting them.
fn set_aside(out: &Path, index: usize) -> Result<(), FileError> {
    let (_, res, err) = case_paths(out, index);
    let stale = out.join("cases").join("stale");
    for f in [res, err].iter().filter(|f| f.exists()) {
        create_dir(&stale)?;
        let tag = file_fingerprint(f).and_then(|x| x.0).unwrap_or_else(|| "unknown".into());
        let name = f.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let to = stale.join(name.replacen(".json", &format!(".{tag}.json"), 1));
        std::fs::rename(f, &to).map_err(|source| FileError::Io {
            path: f.display().to_string(),
            action: "cannot move aside",
            cause: source,
        })?;
    }
    Ok(())
}

/// Runs a sweep (or one shard of it) into `out`, reporting each finished
/// case to `progress`. Resume: a case whose results carry the fingerprint
/// the sweep file now gives it is kept; files of another problem, method
/// or version are set aside and the case runs again, as does a crashed
/// case (and a failed one with `retry_failed`).
pub fn run(
    path: &Path,
    out: &Path,
    opts: RunOptions,
    progress: &mut dyn FnMut(Progress),
) -> Result<Summary, SweepError> {
    let RunOptions { jobs, shard, method, retry_failed } = opts;
    let t0 = Instant::now();
    let sweep = Sweep::load(path)?;
    claim(out, &sweep)?;
    let problems = out.join("problems");
    create_dir(out)?;
    let _lock = lock(out)?;
    for d in [&problems, &out.join("cases")] {
        create_dir(d)?;
    }
    write_json_atomic(&out.join("manifest.json"), &sweep.manifest(out))?;
    let exe = std::env::current_exe().map_err(SweepError::Exe)?;
    let mine: Vec<usize> = (0..sweep.n_cases).filter(|i| shard.is_none_or(|(k, n)| i % n == k - 1)).collect();
    // Write every case's problem, validated: a case with a bad value is
    // recorded as failed now and never run.
    let mut pending: Vec<usize> = Vec::new();
    let (mut stale, mut retried) = (0, 0);
    for &i in &mine {
        let case = &sweep.case(i);
        let (prob, _, err) = case_paths(out, i);
        let bad_grid = |e: crate::io::sweep::SetPathError| InputError {
            file: path.display().to_string(),
            at: "$.grid".into(),
            reason: e.to_string(),
        };
        let fp = sweep.fingerprint(case, method).map_err(bad_grid)?;
        match case_files(&sweep, case, out, Some(method)) {
            CaseFiles::Done(_) => continue,
            CaseFiles::Ended(f) if f.status != Failure::Crashed && !retry_failed => continue,
            CaseFiles::Absent => {}
            CaseFiles::Stale => {
                stale += 1;
                set_aside(out, i)?;
            }
            CaseFiles::Ended(_) => {
                retried += 1;
                set_aside(out, i)?;
            }
        }
        let value = sweep.case_problem(case, &problems).map_err(bad_grid)?;
        let text = serde_json::to_string_pretty(&value).unwrap_or_default();
        if let Err(e) = ProblemFile::parse(&text, &prob.display().to_string()) {
            let f = CaseFailure {
                status: Failure::Failed,
                error: e.to_string(),
                exit: None,
                wall_time_s: 0.0,
                fingerprint: Some(fp),
                retried_from: Vec::new(),
            };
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
    if stale > 0 {
        progress(Progress::Note(format!(
            "{stale} case file(s) in {} belong to another problem, method or program version: set aside in \
             cases/stale/ and run again",
            out.display()
        )));
    }
    if retried > 0 {
        progress(Progress::Note(format!("{retried} crashed or failed case(s) run again")));
    }
    progress(Progress::Start { label, total, done: total - pending.len() });
    let jobs = jobs.max(1);
    let ctx = Drive { exe: &exe, out, sweep: &sweep, mine: &mine, method, jobs };
    let first: Vec<Item> = pending
        .iter()
        .map(|&i| Item { index: i, wait: sweep.source(&sweep.case(i)), retry_from: None })
        .collect();
    ctx.drive(first, progress)?;
    // Cold cases that ended undecided, or that the guess law could not
    // start, are solved again from a neighbour's verified trajectory: the
    // nearest neighbour first, then the next, at most MAX_RETRIES times.
    // Each round runs after the last has finished and reads only what it
    // left, so the retries do not depend on the number of workers either.
    if sweep.file.continuation == Continuation::None && method == Method::Collocation {
        loop {
            let retries: Vec<Item> = mine
                .iter()
                .filter_map(|&i| {
                    let tried = unanswered(out, i)?;
                    if tried.len() >= MAX_RETRIES {
                        return None;
                    }
                    let from = sweep
                        .neighbours(&sweep.case(i))
                        .into_iter()
                        .map(|(n, _)| n)
                        .filter(|n| mine.contains(n) && !tried.contains(n))
                        .find_map(|n| Some((n, verified(out, n)?)))?;
                    Some(Item { index: i, wait: None, retry_from: Some(from) })
                })
                .collect();
            if retries.is_empty() {
                break;
            }
            progress(Progress::Note(format!(
                "{} undecided case(s) solved again from a verified neighbour",
                retries.len()
            )));
            ctx.drive(retries, progress)?;
        }
    }
    let summary = summarize(&sweep, &[out.to_path_buf()], t0.elapsed().as_secs_f64(), Some(method));
    write_json_atomic(&out.join("summary.json"), &summary)?;
    Ok(summary)
}

/// The most times a cold case left undecided is solved again, each time
/// from another verified neighbour (on the thesis grid the second
/// neighbour decided 100 t / 100 m^2 / XLD 1 where the first stalled).
pub const MAX_RETRIES: usize = 2;

/// A case to launch: wait for `wait` to finish first (and start from its
/// verified trajectory), or retry from `retry_from`, a neighbour and its
/// verified results file.
struct Item {
    index: usize,
    wait: Option<usize>,
    retry_from: Option<(usize, PathBuf)>,
}

/// The neighbours case `i` in `out` was already started from, when the case
/// has no answer a retry could improve on: its results are `undecided`, or
/// the guess law could not start it and no results were written since (its
/// record is the cold start's, or a failed retry's, which lists the
/// neighbours tried). A failed retry's record counts for an undecided case
/// too, so a neighbour is tried once.
fn unanswered(out: &Path, i: usize) -> Option<Vec<usize>> {
    let (_, res, err) = case_paths(out, i);
    let failed = CaseFailure::read(&err).ok();
    let mut tried = failed.as_ref().map(|f| f.retried_from.clone()).unwrap_or_default();
    match Results::read(&res) {
        Ok(r) if r.verdict == Some(Verdict::Undecided) => tried.extend(r.retried_from),
        Ok(_) => return None,
        Err(_)
            if failed.is_some_and(|f| {
                f.no_start() || (f.status == Failure::Failed && !f.retried_from.is_empty())
            }) => {}
        Err(_) => return None,
    }
    Some(tried)
}

/// The verified results of case `i` in `out` (verdict `feasible`, or
/// `infeasible` with its verified nearest landing).
fn verified(out: &Path, i: usize) -> Option<PathBuf> {
    let res = case_paths(out, i).1;
    let r = Results::read(&res).ok()?;
    matches!(r.verdict, Some(Verdict::Feasible | Verdict::Infeasible)).then_some(res)
}

/// A worker that is running: its case, the neighbour a retry starts from,
/// and since when.
struct Running {
    index: usize,
    retry_from: Option<usize>,
    child: Child,
    started: Instant,
}

/// What running a list of cases in worker processes needs.
struct Drive<'a> {
    exe: &'a Path,
    out: &'a Path,
    sweep: &'a Sweep,
    mine: &'a [usize],
    method: Method,
    jobs: usize,
}

impl Drive<'_> {
    /// Case `i`'s fingerprint (every case's grid path was checked when its
    /// problem was written).
    fn fingerprint(&self, i: usize) -> Option<String> {
        self.sweep.fingerprint(&self.sweep.case(i), self.method).ok()
    }

    /// Runs `items`, at most `jobs` at a time, each once what it waits for
    /// has finished; records a worker that failed or crashed.
    fn drive(&self, mut pending: Vec<Item>, progress: &mut dyn FnMut(Progress)) -> Result<(), SweepError> {
        let (out, sweep, mine, method) = (self.out, self.sweep, self.mine, self.method);
        let finished = |i: usize| case_paths(out, i).1.exists() || case_paths(out, i).2.exists();
        let mut running: Vec<Running> = Vec::new();
        while !pending.is_empty() || !running.is_empty() {
            // Launch every ready case while a worker is free.
            let mut k = 0;
            while running.len() < self.jobs && k < pending.len() {
                let item = &pending[k];
                if item.wait.is_some_and(|s| mine.contains(&s) && !finished(s)) {
                    k += 1;
                    continue;
                }
                let item = pending.remove(k);
                let i = item.index;
                let (prob, res, _) = case_paths(out, i);
                // The thesis' method has no warm start: every case is
                // optimised from its own swarm.
                let retry_from = item.retry_from.as_ref().map(|(n, _)| *n);
                let warm_start = match (method, item.retry_from) {
                    (Method::Shooting, _) => None,
                    (_, Some((_, path))) => Some(path),
                    _ => item.wait.and_then(|s| verified(out, s)),
                };
                let job = Job {
                    problem: prob,
                    out: res,
                    warm_start,
                    method,
                    fingerprint: self.fingerprint(i),
                    retry_from,
                };
                // Each worker keeps rayon's default pool of every core.
                // Tried: one thread per worker (cores / jobs) ran a 4-case
                // sweep 1.11x slower in wall time on 2 cores, because a
                // worker left alone at the end of a sweep then leaves a
                // core idle.
                let child = Command::new(self.exe)
                    .args(job.args())
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .map_err(|source| SweepError::Spawn { index: i, source })?;
                running.push(Running { index: i, retry_from, child, started: Instant::now() });
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
            let mut still = Vec::new();
            for mut run in running.drain(..) {
                let status = match run.child.try_wait() {
                    Ok(None) => {
                        still.push(run);
                        continue;
                    }
                    Ok(Some(status)) => Some(status),
                    Err(_) => None,
                };
                let i = run.index;
                let (_, res, err) = case_paths(out, i);
                let mut stderr = String::new();
                if let Some(mut e) = run.child.stderr.take() {
                    use std::io::Read;
                    let _ = e.read_to_string(&mut stderr);
                }
                if !status.is_some_and(|s| s.success()) || !res.exists() {
                    let code = status.and_then(|s| s.code());
                    let kind = if code.is_none() { Failure::Crashed } else { Failure::Failed };
                    let last = stderr.lines().rev().find(|l| !l.trim().is_empty()).map(String::from);
                    let msg = match (status.and_then(signal_of), last) {
                        (Some(sig), Some(l)) => format!("{sig}; last words: {l}"),
                        (Some(sig), None) => sig,
                        (None, Some(l)) => l,
                        (None, None) => format!("the worker exited with {status:?} without a message"),
                    };
                    // A failed retry adds its neighbour to the record, so the
                    // next round tries another (`unanswered`).
                    let mut retried_from = Vec::new();
                    if let Some(n) = run.retry_from {
                        retried_from = CaseFailure::read(&err).map(|f| f.retried_from).unwrap_or_default();
                        retried_from.push(n);
                    }
                    let f = CaseFailure {
                        status: kind,
                        error: msg,
                        exit: code,
                        wall_time_s: run.started.elapsed().as_secs_f64(),
                        fingerprint: self.fingerprint(i),
                        retried_from,
                    };
                    write_json_atomic(&err, &f)?;
                } else if err.exists() {
                    // A retry answered a case the guess law could not
                    // start: its results replace the failure record.
                    std::fs::remove_file(&err).map_err(|cause| FileError::Io {
                        path: err.display().to_string(),
                        action: "cannot remove",
                        cause,
                    })?;
                }
                let case = &sweep.case(i);
                if let Some(s) =
                    summarize_case(case, sweep.source(case), case_files(sweep, case, out, Some(method)))
                {
                    progress(Progress::Case(&s));
                }
            }
            running = still;
            if running.is_empty()
                && !pending.is_empty()
                && pending.iter().all(|it| it.wait.is_some_and(|s| mine.contains(&s) && !finished(s)))
            {
                return Err(SweepError::Stuck);
            }
        }
        Ok(())
    }
}

/// "killed by signal 9 (SIGKILL)" for a worker a signal ended.
fn signal_of(status: std::process::ExitStatus) -> Option<String> {
    use std::os::unix::process::ExitStatusExt;
    let sig = status.signal()?;
    let name = match sig {
        1 => " (SIGHUP)",
        2 => " (SIGINT)",
        6 => " (SIGABRT: an abort, e.g. in the solver)",
        9 => " (SIGKILL: killed, e.g. by the out-of-memory killer)",
        11 => " (SIGSEGV: a crash)",
        15 => " (SIGTERM)",
        _ => "",
    };
    Some(format!("the worker was killed by signal {sig}{name}"))
}

/// The sweep an output directory holds: from its manifest, or from the
/// sweep file copy of a directory written before manifests existed.
pub fn sweep_of_dir(dir: &Path) -> Result<Sweep, SweepError> {
    let manifest = dir.join("manifest.json");
    if manifest.exists() {
        return Ok(Sweep::from_manifest(&manifest)?);
    }
    Ok(Sweep::load(&dir.join("sweep.json"))?)
}

/// The cases of `sweep` that no directory of `dirs` has a file of (results
/// or a failure record) under the sweep's fingerprints.
pub fn missing_cases(sweep: &Sweep, dirs: &[PathBuf]) -> Vec<usize> {
    sweep
        .cases()
        .filter(|c| {
            dirs.iter().all(|d| matches!(case_files(sweep, c, d, None), CaseFiles::Absent | CaseFiles::Stale))
        })
        .map(|c| c.index)
        .collect()
}

/// Whether a sweep runs into `dir` now: its lock is held by a process
/// (the lock is released when that process ends, however it ends).
pub fn is_running(dir: &Path) -> bool {
    let Ok(f) = std::fs::OpenOptions::new().write(true).open(dir.join(".lock")) else { return false };
    matches!(f.try_lock(), Err(std::fs::TryLockError::WouldBlock))
}

/// Combines the case files of several output directories (shards) into one
/// summary written to `target` (default: the first directory's
/// `summary.json`). Every directory must hold the
/// same sweep (the same case fingerprints), every case must have a file
/// in one of them unless `partial` (the summary then lists the missing
/// cases), and a summary that would list fewer finished cases than the one
/// it replaces is not written.
pub fn merge(dirs: &[PathBuf], partial: bool, target: Option<&Path>) -> Result<Summary, SweepError> {
    let Some(first) = dirs.first() else { return Err(SweepError::NoDirectories) };
    let sweep = sweep_of_dir(first)?;
    let prints = |s: &Sweep| -> Vec<Option<String>> {
        s.cases().map(|c| s.fingerprint(&c, Method::Collocation).ok()).collect()
    };
    let mine = prints(&sweep);
    for d in &dirs[1..] {
        let other = prints(&sweep_of_dir(d)?);
        if other != mine {
            let case =
                mine.iter().zip(&other).position(|(a, b)| a != b).unwrap_or(mine.len().min(other.len()));
            return Err(SweepError::Mismatch {
                dir: d.display().to_string(),
                first: first.display().to_string(),
                case,
            });
        }
    }
    let missing = missing_cases(&sweep, dirs);
    if !missing.is_empty() && !partial {
        return Err(SweepError::Incomplete {
            missing: list_cases(&missing),
            count: missing.len(),
            total: sweep.n_cases,
        });
    }
    let mut summary = summarize(&sweep, dirs, 0.0, None);
    summary.missing = missing;
    let path = target.map_or_else(|| first.join("summary.json"), Path::to_path_buf);
    if path.exists() {
        let old = Summary::read(&path)?;
        if old.finished > summary.finished {
            return Err(SweepError::Shrink {
                path: path.display().to_string(),
                old: old.finished,
                new: summary.finished,
            });
        }
    }
    write_json_atomic(&path, &summary)?;
    Ok(summary)
}

/// Case indices as a reader reads them: `3, 5-9, 12` (at most 40 runs,
/// then how many more).
pub fn list_cases(cases: &[usize]) -> String {
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for &c in cases {
        match runs.last_mut() {
            Some((_, hi)) if *hi + 1 == c => *hi = c,
            _ => runs.push((c, c)),
        }
    }
    let text: Vec<String> =
        runs.iter().take(40).map(|&(a, b)| if a == b { a.to_string() } else { format!("{a}-{b}") }).collect();
    let more = if runs.len() > 40 { format!(" and {} more runs", runs.len() - 40) } else { String::new() };
    format!("{}{more}", text.join(", "))
}
