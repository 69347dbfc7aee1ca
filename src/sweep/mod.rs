//! Requirement sweeps: a grid of vehicle (or limit) values over a base
//! problem, solved case by case in worker processes of this binary (Debian's
//! Ipopt 3.11 is not thread-safe, and a process isolates a crash), with
//! continuation, resume, sharding and a summary with margins and the
//! requirement read-out.
//!
//! Layout of an output directory:
//! `problems/case_NNN.json` (each case's problem file),
//! `cases/case_NNN.json` (its results, written atomically when it
//! finishes), `cases/case_NNN.error.json` (a failed or crashed case), and
//! `summary.json`.
//!
//! **Continuation is deterministic**: case `(i0, i1, ...)` warm-starts from
//! `(i0 - 1, i1, ...)` along the first grid axis when that case is finished
//! and verified feasible, otherwise from the guess law. A case waits for
//! its source, so `--jobs 1` and `--jobs 2` give identical results. Across
//! shards a source in another shard is not waited for.

use crate::io::problem::{InputError, ProblemFile};
use crate::io::results::Results;
use crate::io::write_json_atomic;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Instant;

/// Schema tag of sweep files.
pub const SWEEP_SCHEMA: &str = "touchdown.sweep/1";
/// Schema tag of sweep summaries.
pub const SUMMARY_SCHEMA: &str = "touchdown.sweep-summary/1";

/// Values of one grid axis: a list, or an inclusive range with a step count.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum AxisValues {
    /// Explicit values.
    List(Vec<f64>),
    /// `steps` values evenly from `from` to `to`.
    Range {
        /// First value.
        from: f64,
        /// Last value.
        to: f64,
        /// Number of values (at least 2).
        steps: usize,
    },
}

impl AxisValues {
    fn values(&self) -> Vec<f64> {
        match self {
            AxisValues::List(v) => v.clone(),
            AxisValues::Range { from, to, steps } => {
                (0..*steps).map(|i| from + (to - from) * i as f64 / (*steps - 1).max(1) as f64).collect()
            }
        }
    }
}

/// A sweep file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Must be `touchdown.sweep/1`.
    pub schema: String,
    /// Name.
    #[serde(default)]
    pub name: String,
    /// Base problem file, relative to the sweep file.
    pub base: String,
    /// Override of the base problem's mode (`merged`, `sequential`, ...).
    #[serde(default)]
    pub mode: Option<crate::io::problem::Mode>,
    /// Grid axes: a vehicle field (`mass_kg`) or a dotted problem path
    /// (`limits.stop_distance_max_m`) mapped to its values. The first axis
    /// (in the order written) is the continuation axis.
    pub grid: serde_json::Map<String, Value>,
    /// Per-solve wall-clock limit in seconds (unless the base sets one).
    #[serde(default)]
    pub max_wall_time_s: Option<f64>,
    /// Fixed changes to the base problem for every case: dotted path ->
    /// value (e.g. `"transcription.refine.max_passes": 4`).
    #[serde(default)]
    pub set: serde_json::Map<String, Value>,
}

/// One case of the grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Case {
    /// Index in the grid (row-major over the axes).
    pub index: usize,
    /// Grid indices per axis.
    pub grid_index: Vec<usize>,
    /// Field -> value.
    pub config: BTreeMap<String, f64>,
}

/// A loaded sweep: the case problems ready to write.
pub struct Sweep {
    /// The file.
    pub file: SweepFile,
    /// Axis names in order.
    pub axes: Vec<String>,
    /// Axis values.
    pub values: Vec<Vec<f64>>,
    /// The cases.
    pub cases: Vec<Case>,
    /// The base problem as JSON (aero path made absolute).
    pub base: Value,
}

fn input_err(file: &str, at: &str, reason: impl Into<String>) -> anyhow::Error {
    InputError { file: file.into(), at: at.into(), reason: reason.into() }.into()
}

/// Sets `path` (dotted, relative to the problem root) in a JSON object.
fn set_path(root: &mut Value, path: &str, v: impl Into<Value>) -> Result<(), String> {
    let v: Value = v.into();
    let mut node = root;
    let parts: Vec<&str> = path.split('.').collect();
    for (i, p) in parts.iter().enumerate() {
        let obj = node
            .as_object_mut()
            .ok_or_else(|| format!("{path}: {} is not an object", parts[..i].join(".")))?;
        if i + 1 == parts.len() {
            obj.insert((*p).to_string(), v);
            return Ok(());
        }
        node = obj.entry((*p).to_string()).or_insert_with(|| Value::Object(Default::default()));
    }
    Ok(())
}

impl Sweep {
    /// Reads and validates a sweep file and its base problem.
    pub fn load(path: &Path) -> Result<Sweep> {
        let name = path.display().to_string();
        let text =
            std::fs::read_to_string(path).map_err(|e| input_err(&name, "$", format!("cannot read: {e}")))?;
        let de = &mut serde_json::Deserializer::from_str(&text);
        let file: SweepFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let at = e.path().to_string();
            let at = if at == "." || at.contains('?') { "$".into() } else { format!("$.{at}") };
            input_err(&name, &at, e.into_inner().to_string())
        })?;
        if file.schema != SWEEP_SCHEMA {
            return Err(input_err(
                &name,
                "$.schema",
                format!("expected \"{SWEEP_SCHEMA}\", found {:?}", file.schema),
            ));
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        let base_path = dir.join(&file.base);
        let base_text = std::fs::read_to_string(&base_path)
            .map_err(|e| input_err(&name, "$.base", format!("cannot read {}: {e}", base_path.display())))?;
        let mut base: Value = serde_json::from_str(&base_text)
            .map_err(|e| input_err(&base_path.display().to_string(), "$", e.to_string()))?;
        // Case problems live elsewhere: make the aero path absolute.
        let aero =
            base.get("aero").and_then(Value::as_str).unwrap_or("aero/shuttle_subsonic.json").to_string();
        let base_dir = base_path.parent().unwrap_or(Path::new("."));
        let abs = std::fs::canonicalize(base_dir.join(&aero))
            .map_err(|e| input_err(&base_path.display().to_string(), "$.aero", format!("{aero}: {e}")))?;
        if base.get("aero").is_none_or(Value::is_string) {
            base["aero"] = Value::from(abs.display().to_string());
        }
        for (k, v) in &file.set {
            set_path(&mut base, k, v.clone()).map_err(|e| input_err(&name, &format!("$.set.{k}"), e))?;
        }
        if let Some(mode) = file.mode {
            base["mode"] = serde_json::to_value(mode)?;
        }
        if let Some(limit) = file.max_wall_time_s {
            let solver = base
                .as_object_mut()
                .map(|o| o.entry("solver").or_insert_with(|| Value::Object(Default::default())));
            if let Some(Value::Object(s)) = solver {
                s.entry("max_wall_time_s").or_insert(Value::from(limit));
            }
        }
        let mut axes = Vec::new();
        let mut values = Vec::new();
        for (k, v) in &file.grid {
            let at = format!("$.grid.{k}");
            let ax: AxisValues = serde_json::from_value(v.clone()).map_err(|_| {
                input_err(&name, &at, "expected a list of numbers or {\"from\", \"to\", \"steps\"}")
            })?;
            if let AxisValues::Range { steps, .. } = ax {
                if steps < 2 {
                    return Err(input_err(&name, &format!("{at}.steps"), "at least 2"));
                }
            }
            let vals = ax.values();
            if vals.is_empty() || vals.iter().any(|x| !x.is_finite()) {
                return Err(input_err(&name, &at, "values must be finite and at least one"));
            }
            axes.push(if k.contains('.') { k.clone() } else { format!("vehicle.{k}") });
            values.push(vals);
        }
        if axes.is_empty() {
            return Err(input_err(&name, "$.grid", "needs at least one axis"));
        }
        let total: usize = values.iter().map(Vec::len).product();
        let mut cases = Vec::with_capacity(total);
        for index in 0..total {
            let mut rem = index;
            let mut gi = vec![0; axes.len()];
            for a in (0..axes.len()).rev() {
                gi[a] = rem % values[a].len();
                rem /= values[a].len();
            }
            let config =
                axes.iter().zip(&gi).enumerate().map(|(a, (k, &i))| (short(k), values[a][i])).collect();
            cases.push(Case { index, grid_index: gi, config });
        }
        Ok(Sweep { file, axes, values, cases, base })
    }

    /// The problem JSON of a case (not yet validated).
    pub fn case_problem(&self, case: &Case) -> Result<Value, String> {
        let mut p = self.base.clone();
        for (a, (axis, &i)) in self.axes.iter().zip(&case.grid_index).enumerate() {
            set_path(&mut p, axis, self.values[a][i])?;
        }
        p["name"] = Value::from(format!("case_{:03}", case.index));
        Ok(p)
    }

    /// The case this one warm-starts from (one step back on the first axis).
    pub fn source(&self, case: &Case) -> Option<usize> {
        if case.grid_index[0] == 0 {
            return None;
        }
        let stride: usize = self.values[1..].iter().map(Vec::len).product();
        Some(case.index - stride)
    }
}

fn short(axis: &str) -> String {
    axis.strip_prefix("vehicle.").unwrap_or(axis).to_string()
}

/// Files of a case in an output directory.
pub fn case_paths(out: &Path, index: usize) -> (PathBuf, PathBuf, PathBuf) {
    let n = format!("case_{index:03}");
    (
        out.join("problems").join(format!("{n}.json")),
        out.join("cases").join(format!("{n}.json")),
        out.join("cases").join(format!("{n}.error.json")),
    )
}

/// How a case ended, for the summary.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CaseSummary {
    /// Index.
    pub index: usize,
    /// Field -> value.
    pub config: BTreeMap<String, f64>,
    /// Solver status, or `failed` / `crashed`.
    pub status: String,
    /// Verified feasible.
    pub feasible: bool,
    /// Objective.
    pub objective: Option<f64>,
    /// Touchdown state.
    pub touchdown: Option<crate::io::results::TouchdownResult>,
    /// Stopping distance, m.
    pub stop_distance_m: Option<f64>,
    /// Signed margins to every limit, in the limit's units.
    pub margins: BTreeMap<String, f64>,
    /// The smallest margin relative to its limit's scale.
    pub binding: Option<(String, f64)>,
    /// IPOPT iterations over every pass.
    pub iterations: i64,
    /// Wall time of the case, s.
    pub wall_time_s: f64,
    /// Case it warm-started from.
    pub warm_start_from: Option<usize>,
    /// Error message of a failed case.
    pub error: Option<String>,
}

/// The sweep summary.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// `touchdown.sweep-summary/1`.
    pub schema: String,
    /// Sweep name.
    pub name: String,
    /// Axes and their values.
    pub axes: BTreeMap<String, Vec<f64>>,
    /// Every case, by index.
    pub cases: Vec<CaseSummary>,
    /// Cases finished.
    pub finished: usize,
    /// Cases verified feasible.
    pub feasible: usize,
    /// Cases that failed or crashed.
    pub failed: usize,
    /// Sum of the case wall times, s.
    pub case_time_s: f64,
    /// Wall time of this run, s.
    pub wall_time_s: f64,
    /// For each (mass, XLD): the smallest feasible wing area (m^2), if any.
    pub min_wing_area_m2: Vec<Requirement>,
    /// For each (mass, wing area): the smallest feasible XLD, if any.
    pub min_xld: Vec<Requirement>,
}

/// One line of the requirement read-out.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Requirement {
    /// The fixed values.
    pub at: BTreeMap<String, f64>,
    /// The smallest feasible value of the free field, if any was feasible.
    pub smallest_feasible: Option<f64>,
}

/// Typical size of each margin, to compare margins of different units.
fn margin_scale(name: &str) -> f64 {
    if name.ends_with("_deg") || name.ends_with("_degps") || name.ends_with("_mps") {
        10.0
    } else if name == "stop_distance_m" {
        1000.0
    } else if name == "normal_load_n" {
        1e5
    } else {
        1.0
    }
}

/// The binding margin: the smallest margin relative to its scale.
pub fn binding(margins: &BTreeMap<String, f64>) -> Option<(String, f64)> {
    margins
        .iter()
        .min_by(|a, b| (a.1 / margin_scale(a.0)).total_cmp(&(b.1 / margin_scale(b.0))))
        .map(|(k, v)| (k.clone(), *v))
}

fn summarize_case(case: &Case, out: &Path, source: Option<usize>) -> Option<CaseSummary> {
    let (_, res_path, err_path) = case_paths(out, case.index);
    let mut s = CaseSummary {
        index: case.index,
        config: case.config.clone(),
        warm_start_from: source,
        ..Default::default()
    };
    if let Ok(text) = std::fs::read_to_string(&res_path) {
        let r: Results = serde_json::from_str(&text).ok()?;
        s.status = r.status.clone();
        s.feasible = r.feasible;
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
    let text = std::fs::read_to_string(&err_path).ok()?;
    let v: Value = serde_json::from_str(&text).ok()?;
    s.status = v["status"].as_str().unwrap_or("failed").into();
    s.error = v["error"].as_str().map(String::from);
    s.wall_time_s = v["wall_time_s"].as_f64().unwrap_or(0.0);
    Some(s)
}

/// Builds the summary from whatever case files exist in `dirs`.
pub fn summarize(sweep: &Sweep, dirs: &[PathBuf], wall: f64) -> Summary {
    let mut sum = Summary {
        schema: SUMMARY_SCHEMA.into(),
        name: sweep.file.name.clone(),
        axes: sweep.axes.iter().zip(&sweep.values).map(|(a, v)| (short(a), v.clone())).collect(),
        wall_time_s: wall,
        ..Default::default()
    };
    for case in &sweep.cases {
        let s = dirs.iter().find_map(|d| summarize_case(case, d, sweep.source(case)));
        if let Some(s) = s {
            sum.finished += 1;
            sum.feasible += usize::from(s.feasible);
            sum.failed += usize::from(s.error.is_some());
            sum.case_time_s += s.wall_time_s;
            sum.cases.push(s);
        }
    }
    let names: Vec<String> = sweep.axes.iter().map(|a| short(a)).collect();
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

/// Runs a sweep (or one shard of it) into `out` with `jobs` workers.
pub fn run(
    path: &Path,
    out: &Path,
    jobs: usize,
    shard: Option<(usize, usize)>,
    method: crate::cli::MethodArg,
) -> Result<Summary> {
    let t0 = Instant::now();
    let sweep = Sweep::load(path)?;
    std::fs::create_dir_all(out.join("problems"))
        .with_context(|| format!("cannot create {}", out.display()))?;
    std::fs::create_dir_all(out.join("cases"))?;
    // A copy with the base path made absolute, for `touchdown merge`.
    let mut copy = sweep.file.clone();
    let dir = path.parent().unwrap_or(Path::new("."));
    copy.base = std::fs::canonicalize(dir.join(&copy.base))?.display().to_string();
    write_json_atomic(&out.join("sweep.json"), &copy)?;
    let exe = std::env::current_exe().context("cannot find this program's path")?;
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
        let value = sweep.case_problem(case).map_err(anyhow::Error::msg)?;
        let text = serde_json::to_string_pretty(&value)?;
        if let Err(e) = ProblemFile::parse(&text, &prob.display().to_string()) {
            write_json_atomic(
                &err,
                &serde_json::json!({"status": "failed", "error": e.to_string(), "wall_time_s": 0.0}),
            )?;
            continue;
        }
        write_json_atomic(&prob, &value)?;
        pending.push(i);
    }
    let total = mine.len();
    let done_before = total - pending.len();
    let bar = if std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(total as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:40} {pos}/{len} cases, {elapsed} elapsed, ETA {eta} {msg}",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b.set_position(done_before as u64);
        Some(b)
    } else {
        eprintln!("sweep {}: {total} cases, {done_before} already finished", sweep.file.name);
        None
    };
    let finished = |i: usize| case_paths(out, i).1.exists() || case_paths(out, i).2.exists();
    let feasible_source = |i: usize| -> Option<PathBuf> {
        let res = case_paths(out, i).1;
        let text = std::fs::read_to_string(&res).ok()?;
        let r: Results = serde_json::from_str(&text).ok()?;
        r.feasible.then_some(res)
    };
    let mut running: Vec<(usize, Child, Instant)> = Vec::new();
    let jobs = jobs.max(1);
    while !pending.is_empty() || !running.is_empty() {
        // Launch every ready case while a worker is free.
        let mut k = 0;
        while running.len() < jobs && k < pending.len() {
            let i = pending[k];
            let src = sweep.source(&sweep.cases[i]);
            let waiting = src.is_some_and(|s| mine.contains(&s) && !finished(s));
            if waiting {
                k += 1;
                continue;
            }
            pending.remove(k);
            let (prob, res, _) = case_paths(out, i);
            let mut cmd = Command::new(&exe);
            cmd.arg("solve").arg(&prob).arg("--out").arg(&res);
            if method == crate::cli::MethodArg::Shooting {
                // The thesis' method has no warm start: every case is
                // optimised from its own swarm.
                cmd.arg("--method").arg("shooting");
            } else if let Some(w) = src.and_then(feasible_source) {
                cmd.arg("--warm-start").arg(w);
            }
            cmd.stdout(Stdio::null()).stderr(Stdio::piped());
            let child = cmd.spawn().with_context(|| format!("cannot start a worker for case {i}"))?;
            running.push((i, child, Instant::now()));
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
        let mut still = Vec::new();
        for (i, mut child, started) in running.drain(..) {
            match child.try_wait()? {
                None => still.push((i, child, started)),
                Some(status) => {
                    let (_, res, err) = case_paths(out, i);
                    let mut stderr = String::new();
                    if let Some(mut e) = child.stderr.take() {
                        use std::io::Read;
                        let _ = e.read_to_string(&mut stderr);
                    }
                    if !status.success() || !res.exists() {
                        let kind = if status.code().is_none() { "crashed" } else { "failed" };
                        let msg = stderr
                            .lines()
                            .rev()
                            .find(|l| !l.trim().is_empty())
                            .unwrap_or("no message")
                            .to_string();
                        write_json_atomic(
                            &err,
                            &serde_json::json!({"status": kind, "error": msg, "exit": status.code(), "wall_time_s": started.elapsed().as_secs_f64()}),
                        )?;
                    }
                    let line = summarize_case(&sweep.cases[i], out, None)
                        .map(|s| {
                            format!(
                                "case {i:03} {:?}: {} feasible={} {}",
                                s.config,
                                s.status,
                                s.feasible,
                                s.binding.map(|(k, v)| format!("binding {k} = {v:.3}")).unwrap_or_default()
                            )
                        })
                        .unwrap_or_default();
                    match &bar {
                        Some(b) => {
                            b.inc(1);
                            b.println(line);
                        }
                        None => eprintln!("{line}"),
                    }
                }
            }
        }
        running = still;
        if pending
            .iter()
            .all(|&i| sweep.source(&sweep.cases[i]).is_some_and(|s| mine.contains(&s) && !finished(s)))
            && running.is_empty()
            && !pending.is_empty()
        {
            bail!("internal error: the remaining cases wait for sources that never finish");
        }
    }
    if let Some(b) = bar {
        b.finish();
    }
    let summary = summarize(&sweep, &[out.to_path_buf()], t0.elapsed().as_secs_f64());
    write_json_atomic(&out.join("summary.json"), &summary)?;
    Ok(summary)
}

/// Combines the case files of several output directories (shards) into one
/// summary written to the first directory.
pub fn merge(dirs: &[PathBuf]) -> Result<Summary> {
    let Some(first) = dirs.first() else { bail!("merge needs at least one directory") };
    let sweep = Sweep::load(&first.join("sweep.json"))?;
    let summary = summarize(&sweep, dirs, 0.0);
    write_json_atomic(&dirs[0].join("summary.json"), &summary)?;
    Ok(summary)
}

/// Prints the feasibility map (first axis down, second across, one block per
/// further value).
pub fn print_summary(summary: &Summary) {
    println!(
        "{} cases finished, {} verified feasible, {} failed; case time {:.1} s, wall {:.1} s",
        summary.finished, summary.feasible, summary.failed, summary.case_time_s, summary.wall_time_s
    );
    for c in &summary.cases {
        let cfg: Vec<String> = c.config.iter().map(|(k, v)| format!("{k}={v}")).collect();
        println!(
            "  {:03} {:<48} {:<26} {:<5} {}",
            c.index,
            cfg.join(" "),
            c.status,
            if c.feasible { "yes" } else { "no" },
            c.binding.as_ref().map(|(k, v)| format!("{k} {v:+.3}")).or(c.error.clone()).unwrap_or_default()
        );
    }
    for (title, list) in [
        ("smallest feasible wing area", &summary.min_wing_area_m2),
        ("smallest feasible XLD", &summary.min_xld),
    ] {
        if list.is_empty() {
            continue;
        }
        println!("{title}:");
        for r in list {
            let at: Vec<String> = r.at.iter().map(|(k, v)| format!("{k}={v}")).collect();
            println!(
                "  {:<40} {}",
                at.join(" "),
                r.smallest_feasible.map_or("none in the grid".into(), |v| format!("{v}"))
            );
        }
    }
}
