//! `touchdown submit` and `touchdown status`: a sweep, a dispersion run or
//! a requirement run spread over a Slurm job array, with a merge job that
//! waits for the array (`afterany`: it runs when every task has ended, and
//! refuses, naming what is missing, when one did not finish); and what an
//! array's output directory holds, read from its files alone.
//!
//! Each task is this program with `--shard K/N` (sweeps, requirement
//! curves) or a range of sample indices (dispersions) into its own part of
//! the output directory; every part resumes, so submitting the same run
//! again runs only what is missing or failed.

use super::paths;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Schema tag of `submit.json`.
pub const SUBMIT_SCHEMA: &str = "touchdown.submit/1";

/// The run to spread, as `main` parsed it.
pub enum Work {
    /// `touchdown sweep FILE EXTRA...`.
    Sweep {
        /// The sweep file.
        file: PathBuf,
        /// Its other flags, written out.
        extra: Vec<String>,
    },
    /// `touchdown dispersions PROBLEM EXTRA...` over samples
    /// `first .. first + samples`.
    Dispersions {
        /// The problem file.
        problem: PathBuf,
        /// Samples asked for (default: the problem's).
        samples: Option<u64>,
        /// The first index.
        first: u64,
        /// Its other flags.
        extra: Vec<String>,
    },
    /// `touchdown requirement FILE EXTRA...`, split by curves.
    Requirement {
        /// The problem or sweep file.
        file: PathBuf,
        /// Its other flags.
        extra: Vec<String>,
    },
}

impl Work {
    fn kind(&self) -> &'static str {
        match self {
            Work::Sweep { .. } => "sweep",
            Work::Dispersions { .. } => "dispersions",
            Work::Requirement { .. } => "requirement",
        }
    }

    fn input(&self) -> &Path {
        match self {
            Work::Sweep { file, .. } | Work::Requirement { file, .. } => file,
            Work::Dispersions { problem, .. } => problem,
        }
    }
}

/// The scheduler's settings.
pub struct Args<'a> {
    /// Array tasks.
    pub tasks: usize,
    /// Cores per task (each task's `--jobs`).
    pub cpus_per_task: usize,
    /// `--partition`.
    pub partition: Option<&'a str>,
    /// `--time`.
    pub time: Option<&'a str>,
    /// `--mem`.
    pub mem: Option<&'a str>,
    /// Output directory.
    pub out: Option<&'a Path>,
    /// Print the scripts; write and submit nothing.
    pub dry_run: bool,
}

/// What `submit.json` records: enough for `status` and a resubmission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SubmitFile {
    /// `touchdown.submit/1`.
    pub schema: String,
    /// `sweep`, `dispersions` or `requirement`.
    pub kind: String,
    /// The input file.
    pub input: String,
    /// Each task's command line (after the program).
    pub tasks: Vec<Vec<String>>,
    /// Each task's output (a directory for a sweep, a file otherwise).
    pub parts: Vec<String>,
    /// Samples each dispersions part must hold.
    #[serde(default)]
    pub part_samples: Vec<u64>,
    /// The merge job's command line.
    pub merge: Vec<String>,
    /// The merged output.
    pub merged: String,
    /// Job ids of each submission, oldest first (array, merge).
    #[serde(default)]
    pub jobs: Vec<[String; 2]>,
}

/// `arg` quoted for a POSIX shell.
fn quote(arg: &str) -> String {
    if !arg.is_empty() && arg.bytes().all(|b| b.is_ascii_alphanumeric() || b"-_./=:,".contains(&b)) {
        return arg.to_string();
    }
    format!("'{}'", arg.replace('\'', r"'\''"))
}

fn line(exe: &Path, args: &[String]) -> String {
    std::iter::once(quote(&exe.display().to_string()))
        .chain(args.iter().map(|a| quote(a)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The tasks of a run split by `--shard K/N` (a sweep, a requirement):
/// task K is `command INPUT EXTRA --shard K/N --jobs C --out part(K)`.
fn sharded(
    f: &mut SubmitFile,
    command: &str,
    extra: &[String],
    (n, jobs): (usize, &str),
    part: &dyn Fn(usize) -> String,
) {
    for k in 1..=n {
        let out = part(k);
        let mut t = vec![command.to_string(), f.input.clone()];
        t.extend(extra.iter().cloned());
        t.extend([
            "--shard".into(),
            format!("{k}/{n}"),
            "--jobs".into(),
            jobs.to_string(),
            "--out".into(),
            out.clone(),
        ]);
        f.tasks.push(t);
        f.parts.push(out);
    }
}

/// The tasks, their parts and the merge of `work` into `dir`.
fn plan(work: &Work, a: &Args, dir: &Path) -> Result<SubmitFile> {
    let s = |p: &Path| p.display().to_string();
    let n = a.tasks;
    let jobs = a.cpus_per_task.to_string();
    let input = s(work.input());
    let mut f = SubmitFile {
        schema: SUBMIT_SCHEMA.into(),
        kind: work.kind().into(),
        input: input.clone(),
        tasks: Vec::new(),
        parts: Vec::new(),
        part_samples: Vec::new(),
        merge: Vec::new(),
        merged: String::new(),
        jobs: Vec::new(),
    };
    match work {
        Work::Sweep { extra, .. } => {
            sharded(&mut f, "sweep", extra, (n, &jobs), &|k| s(&dir.join(format!("task_{k}"))));
            f.merged = s(&dir.join("summary.json"));
            f.merge = vec!["merge".into()];
            f.merge.extend(f.parts.iter().cloned());
            f.merge.extend(["--summary".into(), f.merged.clone()]);
        }
        Work::Dispersions { problem, samples, first, extra } => {
            let p = touchdown::io::problem::Problem::load(problem)?;
            let spec = p.file.dispersions.unwrap_or_default();
            let total = samples.or(spec.samples).unwrap_or(touchdown::io::dispersions::DEFAULT_SAMPLES);
            if total < n as u64 {
                bail!("--tasks {n}: more tasks than the {total} samples");
            }
            for k in 1..=n as u64 {
                let (lo, hi) = (first + (k - 1) * total / n as u64, first + k * total / n as u64);
                let part = s(&dir.join(format!("part_{k}.json")));
                let mut t = vec!["dispersions".into(), input.clone()];
                t.extend(extra.iter().cloned());
                t.extend([
                    "--first".into(),
                    lo.to_string(),
                    "--samples".into(),
                    (hi - lo).to_string(),
                    "--jobs".into(),
                    jobs.clone(),
                    "--out".into(),
                    part.clone(),
                ]);
                f.tasks.push(t);
                f.parts.push(part);
                f.part_samples.push(hi - lo);
            }
            let stem = touchdown::io::file_stem(problem, "problem");
            f.merged = s(&dir.join(format!("{stem}_dispersions.json")));
            f.merge = vec!["dispersions".into(), input.clone()];
            f.merge.extend(extra.iter().cloned());
            // Every task solved the same plan; the first one's is given.
            if !extra.iter().any(|e| e == "--plan") {
                f.merge.extend(["--plan".into(), s(&dir.join("part_1_plan.json"))]);
            }
            f.merge.extend(["--first".into(), first.to_string(), "--samples".into(), total.to_string()]);
            for part in &f.parts {
                f.merge.extend(["--merge".into(), part.clone()]);
            }
            f.merge.extend(["--out".into(), f.merged.clone()]);
        }
        Work::Requirement { extra, .. } => {
            sharded(&mut f, "requirement", extra, (n, &jobs), &|k| s(&dir.join(format!("part_{k}.json"))));
            f.merged = s(&dir.join("requirement.json"));
            f.merge = vec!["requirement".into(), input.clone()];
            f.merge.extend(extra.iter().cloned());
            f.merge.push("--merge".into());
            f.merge.extend(f.parts.iter().cloned());
            f.merge.extend(["--out".into(), f.merged.clone()]);
        }
    }
    Ok(f)
}

/// The `#SBATCH` lines every job carries.
fn header(a: &Args, name: &str, log: &Path, cpus: usize) -> String {
    let mut h = format!(
        "#!/bin/bash\n#SBATCH --job-name={name}\n#SBATCH --cpus-per-task={cpus}\n#SBATCH --output={}\n",
        log.display()
    );
    for (flag, v) in [("partition", a.partition), ("time", a.time), ("mem", a.mem)] {
        if let Some(v) = v {
            h.push_str(&format!("#SBATCH --{flag}={v}\n"));
        }
    }
    h
}

/// The array's and the merge's job scripts.
fn scripts(f: &SubmitFile, a: &Args, dir: &Path, exe: &Path, cwd: &Path) -> (String, String) {
    let logs = dir.join("logs");
    let name = format!("touchdown-{}", touchdown::io::file_stem(Path::new(&f.input), "run"));
    let mut array = header(a, &name, &logs.join("task_%a.log"), a.cpus_per_task);
    array.push_str(&format!("#SBATCH --array=1-{}\n", f.tasks.len()));
    array.push_str(
        "# Written by `touchdown submit`. Each task writes its own part and resumes\n\
         # from it: submitting this script again runs only what is missing or failed.\n\
         set -euo pipefail\n",
    );
    array.push_str(&format!("cd {}\ncase \"$SLURM_ARRAY_TASK_ID\" in\n", quote(&cwd.display().to_string())));
    for (k, t) in f.tasks.iter().enumerate() {
        array.push_str(&format!("  {}) exec {} ;;\n", k + 1, line(exe, t)));
    }
    array.push_str("  *) echo \"touchdown submit: no task $SLURM_ARRAY_TASK_ID\" >&2; exit 2 ;;\nesac\n");
    let mut merge = header(a, &format!("{name}-merge"), &logs.join("merge.log"), 1);
    merge.push_str(
        "# Runs after every array task has ended; refuses, naming what is missing,\n\
         # when a task did not finish (resubmit, then run this again).\n\
         set -euo pipefail\n",
    );
    merge.push_str(&format!("cd {}\nexec {}\n", quote(&cwd.display().to_string()), line(exe, &f.merge)));
    (array, merge)
}

/// `sbatch --parsable ARGS SCRIPT`: the job id.
fn sbatch(args: &[&str], script: &Path) -> Result<String> {
    let o = Command::new("sbatch")
        .arg("--parsable")
        .args(args)
        .arg(script)
        .output()
        .context("cannot run sbatch (is Slurm installed and on PATH?)")?;
    if !o.status.success() {
        bail!("sbatch {}: {}", script.display(), String::from_utf8_lossy(&o.stderr).trim());
    }
    let out = String::from_utf8_lossy(&o.stdout);
    // `--parsable` prints `id` or `id;cluster`.
    let id = out.trim().split(';').next().unwrap_or_default().to_string();
    if id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        bail!("sbatch {}: unexpected answer {out:?}", script.display());
    }
    Ok(id)
}

/// `touchdown submit`.
pub fn run(work: &Work, a: &Args) -> Result<()> {
    if a.tasks == 0 || a.tasks > 10_000 {
        bail!("--tasks {}: expected 1 to 10000", a.tasks);
    }
    if a.cpus_per_task == 0 || a.cpus_per_task > 1024 {
        bail!("--cpus-per-task {}: expected 1 to 1024", a.cpus_per_task);
    }
    let cwd = std::env::current_dir().context("the current directory")?;
    let dir = a.out.map(Path::to_path_buf).unwrap_or_else(|| {
        Path::new("results").join(format!("slurm_{}", touchdown::io::file_stem(work.input(), "run")))
    });
    // Absolute: the tasks run on other nodes, from the shared file system.
    let dir = if dir.is_absolute() { dir } else { cwd.join(dir) };
    let exe = std::env::current_exe().context("this program's path")?;
    let mut f = plan(work, a, &dir)?;
    let (array, merge) = scripts(&f, a, &dir, &exe, &cwd);
    if a.dry_run {
        outln!("# {}", dir.join("array.sh").display())?;
        out!("{array}")?;
        outln!("# {} (submitted with --dependency=afterany:ARRAY_ID)", dir.join("merge.sh").display())?;
        out!("{merge}")?;
        return Ok(());
    }
    let record = dir.join("submit.json");
    if record.exists() {
        // A resubmission of the same run keeps its parts; another run is refused.
        let old: SubmitFile = touchdown::io::read_schema(&record, SUBMIT_SCHEMA)?;
        if old.tasks != f.tasks || old.merge != f.merge {
            bail!(
                "{}: holds another submitted run ({} of {}); give another --out",
                dir.display(),
                old.kind,
                old.input
            );
        }
        f.jobs = old.jobs;
    } else if std::fs::read_dir(&dir).is_ok_and(|mut d| d.next().is_some()) {
        bail!("{}: exists and is not a submitted run's directory; give a new or empty --out", dir.display());
    }
    touchdown::io::check_output(&dir, &paths(&[work.input().to_path_buf()]), true)?;
    touchdown::io::create_dir(&dir.join("logs"))?;
    let (array_path, merge_path) = (dir.join("array.sh"), dir.join("merge.sh"));
    touchdown::io::write_text_atomic(&array_path, &array)?;
    touchdown::io::write_text_atomic(&merge_path, &merge)?;
    touchdown::io::write_json_atomic(&record, &f)?;
    let id = sbatch(&[], &array_path)?;
    let dep = format!("--dependency=afterany:{id}");
    let mid = sbatch(&[&dep], &merge_path)?;
    f.jobs.push([id.clone(), mid.clone()]);
    touchdown::io::write_json_atomic(&record, &f)?;
    outln!("submitted array job {id} ({} tasks) and merge job {mid} (after it)", f.tasks.len())?;
    outln!("progress: touchdown status {}", dir.display())?;
    outln!("the merged result: {}", f.merged)?;
    outln!(
        "resubmit what is missing or failed: the same `touchdown submit` again, or sbatch {} and then sbatch {} {}",
        array_path.display(),
        "--dependency=afterany:ARRAY_ID",
        merge_path.display()
    )?;
    Ok(())
}

/// One part's state, read from its files.
struct PartState {
    label: String,
    done: u64,
    of: Option<u64>,
    failed: u64,
    state: &'static str,
}

/// `touchdown status`.
pub fn status(dir: &Path) -> Result<()> {
    let f: SubmitFile = touchdown::io::read_schema(&dir.join("submit.json"), SUBMIT_SCHEMA)?;
    let mut parts: Vec<PartState> = Vec::new();
    let mut missing_line = String::new();
    match f.kind.as_str() {
        "sweep" => {
            let dirs: Vec<PathBuf> = f.parts.iter().map(PathBuf::from).collect();
            let started: Vec<PathBuf> =
                dirs.iter().filter(|d| d.join("manifest.json").exists()).cloned().collect();
            let sweep = match started.first() {
                Some(d) => touchdown::sweep::sweep_of_dir(d)?,
                None => touchdown::io::sweep::Sweep::load(Path::new(&f.input))?,
            };
            for (k, d) in dirs.iter().enumerate() {
                let s = touchdown::sweep::summarize(&sweep, std::slice::from_ref(d), 0.0, None);
                let n = sweep.cases().filter(|c| c.index % f.parts.len() == k).count() as u64;
                let state = if touchdown::sweep::is_running(d) {
                    "running"
                } else if !d.exists() {
                    "not started"
                } else if s.finished as u64 >= n {
                    "done"
                } else {
                    "stopped"
                };
                parts.push(PartState {
                    label: format!("task {}", k + 1),
                    done: s.finished as u64,
                    of: Some(n),
                    failed: s.failed as u64,
                    state,
                });
            }
            let missing = touchdown::sweep::missing_cases(&sweep, &dirs);
            missing_line = if missing.is_empty() {
                format!("every one of the {} cases has a file", sweep.n_cases)
            } else {
                format!(
                    "{} of {} cases missing: {}",
                    missing.len(),
                    sweep.n_cases,
                    touchdown::sweep::list_cases(&missing)
                )
            };
        }
        "dispersions" => {
            for (k, (p, &n)) in f.parts.iter().zip(&f.part_samples).enumerate() {
                let path = Path::new(p);
                let (done, failed) = match touchdown::dispersion::DispersionResults::read(path) {
                    Ok(r) => (r.samples.len() as u64, r.incomplete),
                    Err(_) => (0, 0),
                };
                let state = if !path.exists() {
                    "not started"
                } else if done >= n {
                    "done"
                } else {
                    "running or stopped"
                };
                parts.push(PartState { label: format!("task {}", k + 1), done, of: Some(n), failed, state });
            }
            let (have, want): (u64, u64) = (parts.iter().map(|p| p.done).sum(), f.part_samples.iter().sum());
            missing_line = format!("{} of {want} samples flown, {} missing", have, want - have.min(want));
        }
        _ => {
            for (k, p) in f.parts.iter().enumerate() {
                let path = Path::new(p);
                let (done, undecided) = match touchdown::io::requirement::RequirementFile::read(path) {
                    Ok(r) => (
                        r.points.len() as u64,
                        r.points
                            .iter()
                            .filter(|p| p.verdict == touchdown::io::results::Verdict::Undecided)
                            .count() as u64,
                    ),
                    Err(_) => (0, 0),
                };
                let state = if path.exists() { "written" } else { "not started" };
                parts.push(PartState {
                    label: format!("task {}", k + 1),
                    done,
                    of: None,
                    failed: undecided,
                    state,
                });
            }
        }
    }
    outln!("{} of {} in {} task(s); {}", f.kind, f.input, f.parts.len(), dir.display())?;
    for p in &parts {
        let of = p.of.map_or(String::new(), |n| format!(" of {n}"));
        let unit = match f.kind.as_str() {
            "sweep" => "cases",
            "dispersions" => "samples",
            _ => "points",
        };
        let bad = match f.kind.as_str() {
            "sweep" => "failed",
            "dispersions" => "incomplete",
            _ => "undecided",
        };
        outln!("  {:<8} {:>7}{of} {unit}, {} {bad}: {}", p.label, p.done, p.failed, p.state)?;
    }
    if !missing_line.is_empty() {
        outln!("  {missing_line}")?;
    }
    let merged = Path::new(&f.merged);
    outln!(
        "  merged: {}",
        if merged.exists() { format!("{} (written)", merged.display()) } else { "not yet".into() }
    )?;
    if let Some([a, m]) = f.jobs.last() {
        outln!("  last submission: array job {a}, merge job {m} ({} submission(s))", f.jobs.len())?;
    }
    Ok(())
}
