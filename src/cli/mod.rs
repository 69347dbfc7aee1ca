//! The subcommands behind `src/main.rs`: each takes parsed arguments, calls
//! the library, prints, and returns an error for the exit code. Only the
//! binary has this module; the library never prints.

/// `print!` to stdout that returns its error, a closed pipe excepted:
/// `touchdown … | head` stops the output, not the work (files are still
/// written), and never panics.
macro_rules! out {
    ($($t:tt)*) => { $crate::cli::write_stdout(format_args!($($t)*)) };
}

/// [`out!`] with a newline.
macro_rules! outln {
    () => { out!("\n") };
    ($($t:tt)*) => { out!("{}\n", format_args!($($t)*)) };
}

pub mod dispersions;
mod print;
pub mod requirement;
pub mod submit;

use anyhow::{bail, Context, Result};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use touchdown::io::bench::{Bench, BenchRow, RateRow, BENCH_SCHEMA};
use touchdown::io::problem::{Intervals, Mode, Problem};
use touchdown::io::results::{MeshPass, Method, Results, Verdict};
use touchdown::ipopt::{Flow, Iteration};
use touchdown::sim::guess::GuessLaw;
use touchdown::solve::{solve_problem, Observer, PassStart, SolveOptions};
use touchdown::sweep::Progress;

/// Writes to stdout; a reader that went away (broken pipe) is not an error.
pub fn write_stdout(args: std::fmt::Arguments) -> Result<()> {
    match std::io::stdout().lock().write_fmt(args) {
        Err(e) if e.kind() != std::io::ErrorKind::BrokenPipe => Err(anyhow::Error::new(e).context("stdout")),
        _ => Ok(()),
    }
}

/// `touchdown check`.
pub fn check(path: &Path) -> Result<()> {
    let p = Problem::load(path)?;
    outln!("{}: valid ({} problem)", path.display(), p.file.mode.as_str())?;
    // In the problem file's own fields, every default filled in, so it can
    // be pasted back into a problem file.
    outln!("{}", print::sources(&p))?;
    let vehicle = serde_json::json!({ "vehicle": p.model.vehicle.spec() });
    outln!("resolved vehicle:\n{}", serde_json::to_string_pretty(&vehicle)?)?;
    Ok(())
}

/// `touchdown simulate`.
pub fn simulate(path: &Path, out: Option<&Path>) -> Result<()> {
    let p = Problem::load(path)?;
    if let Some(out) = out {
        touchdown::io::check_output(out, &paths(&p.input_files()), false)?;
    }
    // A landing problem's flight starts from its own touchdown state.
    let law = GuessLaw::from_problem(&p);
    let res = match p.file.mode {
        Mode::Landing => {
            let x_d = p.model.after_impact(&p.file.landing.touchdown.airborne_state());
            let phases = law.fly_landing(&p.model, 0.0, &x_d)?;
            touchdown::report::landing_flight_results(&p, &phases)
        }
        _ => touchdown::report::flight_results(&p, &law.fly_problem(&p)?),
    };
    if let Some(td) = &res.touchdown {
        outln!(
            "touchdown at t = {:.1} s, x = {:.0} m: vx {:.2} m/s, vz {:.2} m/s, theta {:.2} deg, alpha {:.2} deg",
            td.time_s, td.x_m, td.vx_mps, td.vz_mps, td.theta_deg, td.alpha_deg
        )?;
    }
    if let Some(s) = &res.stop {
        outln!(
            "stop {:.0} m after touchdown ({:.1} s; derotation {:.1} s)",
            s.distance_m,
            s.time_s,
            s.derotation_time_s
        )?;
    }
    if let Some(out) = out {
        res.write(out)?;
        outln!("wrote {}", out.display())?;
    }
    Ok(())
}

/// `touchdown trim`: elevon that trims the pitch moment about the CG at
/// `q = 0`, versus angle of attack, at the given Mach numbers.
pub fn trim(path: &Path, machs: &[f64], bodyflap_deg: f64, altitude_m: f64) -> Result<()> {
    let p = Problem::load(path)?;
    if let Some(m) = machs.iter().find(|m| !(m.is_finite() && **m > 0.0)) {
        bail!("--mach {m}: expected positive Mach numbers");
    }
    // Beyond the tables the coefficients are the edge's held values: a
    // trim there would be an extrapolation, not data.
    if let Some((_, top)) = p.model.aero.data_range() {
        if let Some(m) = machs.iter().find(|m| **m > top) {
            bail!("--mach {m}: above the aerodynamic data's highest Mach number, {top}");
        }
    }
    if !(altitude_m.is_finite() && (-500.0..=30_000.0).contains(&altitude_m)) {
        bail!("--altitude-m {altitude_m}: expected -500 to 30000 m (the atmosphere model)");
    }
    let [lo, hi] = p.model.surfaces.elevon.range_deg;
    out!("{:>9}", "alpha_deg")?;
    for m in machs {
        out!("  {:>12}", format!("de@M{m:.2}"))?;
    }
    outln!()?;
    for a in (-5..=25).step_by(5) {
        out!("{a:>9}")?;
        for &m in machs {
            let de = p.model.trim_elevon(
                m,
                (a as f64).to_radians(),
                bodyflap_deg.to_radians(),
                altitude_m,
                lo.to_radians(),
                hi.to_radians(),
            );
            match de {
                Some(d) => out!("  {:>12.2}", d.to_degrees())?,
                None => out!("  {:>12}", "no trim")?,
            }
        }
        outln!()?;
    }
    outln!("(elevon deg, body flap {bodyflap_deg} deg, altitude {altitude_m} m, moments about the CG)")?;
    Ok(())
}

/// The paths of `files`, borrowed.
fn paths(files: &[PathBuf]) -> Vec<&Path> {
    files.iter().map(PathBuf::as_path).collect()
}

/// `results/STEM{suffix}.json` for a problem file.
fn default_out(path: &Path, suffix: &str) -> PathBuf {
    let stem = touchdown::io::file_stem(path, "result");
    Path::new("results").join(format!("{stem}{suffix}.json"))
}

/// `touchdown solve`.
pub fn solve(
    path: &Path,
    out: Option<&Path>,
    warm: Option<&Path>,
    verbose: bool,
    no_refine: bool,
    method: Method,
) -> Result<()> {
    let mut p = Problem::load(path)?;
    // A nameless problem is known by its file's stem.
    if p.file.name.is_empty() {
        p.file.name = touchdown::io::file_stem(path, "problem");
    }
    let suffix = if method == Method::Shooting { "_shooting" } else { "" };
    let out = out.map(Path::to_path_buf).unwrap_or_else(|| default_out(path, suffix));
    let files = p.input_files();
    let inputs: Vec<&Path> = paths(&files).into_iter().chain(warm).collect();
    touchdown::io::check_output(&out, &inputs, false)?;
    let res = if method == Method::Shooting {
        touchdown::shooting::solve_shooting(&p)
    } else {
        let warm = warm.map(Results::read).transpose()?;
        let mut view = SolveView::new(verbose);
        let opts = SolveOptions {
            warm_start: warm.as_ref(),
            observer: Some(&mut view),
            no_refine,
            ..Default::default()
        };
        solve_problem(&p, opts)?
    };
    out!("{}", print::summary(&res))?;
    out!("{}", print::stages(&res))?;
    res.write(&out)?;
    outln!("wrote {}", out.display())?;
    // The shooting baseline has no verdict stage: its answer is its
    // verification, feasible or not.
    if method != Method::Shooting && res.verdict.is_none_or(|v| v == Verdict::Undecided) {
        return Err(NoVerdict(format!("{}: undecided (see its notes)", out.display())).into());
    }
    Ok(())
}

/// Shows a solve as it goes: a line per mesh pass on stderr (under a
/// spinner on a terminal) and, with `-v`, IPOPT's iteration log on stdout
/// with a header per pass.
struct SolveView {
    verbose: bool,
    spinner: Option<indicatif::ProgressBar>,
}

impl SolveView {
    fn new(verbose: bool) -> Self {
        // A spinner would tear the iteration log on the same terminal.
        let spinner = (!verbose && std::io::stderr().is_terminal()).then(|| {
            let s = indicatif::ProgressBar::new_spinner();
            s.enable_steady_tick(std::time::Duration::from_millis(200));
            s
        });
        SolveView { verbose, spinner }
    }
}

impl Observer for SolveView {
    fn iteration(&mut self, it: &Iteration) -> Flow {
        if self.verbose {
            let _ = outln!("{}", print::iteration(it));
        }
        Flow::Continue
    }

    fn pass_begins(&mut self, p: &PassStart) {
        if self.verbose {
            let _ = outln!("{}", print::iteration_header(p));
        }
        if let Some(s) = &self.spinner {
            s.set_message(format!(
                "solving {} pass {}",
                MeshPass::name(p.stage, p.intervals, p.elastic),
                p.pass
            ));
        }
    }

    fn pass_ends(&mut self, m: &MeshPass) {
        progress_line(self.spinner.as_ref(), print::pass_line(m));
    }
}

impl Drop for SolveView {
    fn drop(&mut self) {
        if let Some(s) = self.spinner.take() {
            s.finish_and_clear();
        }
    }
}

/// A progress line on stderr: above the bar or spinner when there is one
/// (so it is not overdrawn), plain otherwise.
fn progress_line(bar: Option<&indicatif::ProgressBar>, line: String) {
    match bar {
        Some(b) => b.println(line),
        None => eprintln!("{line}"),
    }
}

/// A run that finished and wrote its files without a verdict for every
/// answer (an `undecided` solve, a failed or undecided sweep case): exit
/// code 2, apart from the errors (bad input, files) of exit code 1.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct NoVerdict(pub String);

/// `touchdown worker`: one sweep case, in its own process.
pub fn worker(job: touchdown::sweep::Job, sweep_pid: Option<u32>) -> Result<()> {
    // A worker outlives no sweep: when its parent dies (killed, even by
    // SIGKILL, which it cannot forward), the worker is handed to another
    // parent, and it stops before it writes into a directory whose lock
    // is gone. Its writes are atomic, so it leaves no half-written file.
    // The sweep names itself, so a sweep killed before this line ran is
    // seen too (on a loaded machine the worker may start that late).
    let parent = sweep_pid.unwrap_or_else(std::os::unix::process::parent_id);
    std::thread::spawn(move || loop {
        if std::os::unix::process::parent_id() != parent {
            // Its stderr was the dead sweep's pipe: a write may fail, and
            // must not stop the exit.
            let _ = writeln!(std::io::stderr(), "the sweep that started this worker has ended: stopping");
            std::process::exit(3);
        }
        std::thread::sleep(std::time::Duration::from_millis(200));
    });
    match touchdown::sweep::run_job(&job) {
        // The sweep reads this code as "no answer yet", and starts the case
        // again from a neighbour's trajectory.
        Err(e) if e.is_no_start() => {
            let _ = writeln!(std::io::stderr(), "error: {e}");
            std::process::exit(touchdown::sweep::NO_START_EXIT);
        }
        r => r.map(|_| ()).map_err(Into::into),
    }
}

/// `touchdown bench`: wall time (set-up and solve), iterations,
/// inertia corrections, factorisations and factor size, and the share of
/// the solve spent in our callbacks, for each problem at the given
/// multiples of its mesh and refined from its own. One process, one solve
/// at a time. `out` also gets the rows as JSON. With `rates`, also the
/// dispersion samples a core flies or replans per second ([`bench_rates`]).
pub fn bench(problems: &[PathBuf], scales: &[f64], out: Option<&Path>, rates: bool) -> Result<()> {
    if let Some(s) = scales.iter().find(|s| !(s.is_finite() && **s > 0.0)) {
        bail!("--scales {s}: every scale must be a positive number (a multiple of the problem's mesh)");
    }
    let defaults: Vec<PathBuf> = ["shuttle_descent", "shuttle_landing", "shuttle_merged"]
        .iter()
        .map(|n| PathBuf::from(format!("problems/{n}.json")))
        .collect();
    let problems = if problems.is_empty() { &defaults } else { problems };
    if let Some(out) = out {
        let mut files = Vec::new();
        let extra: Vec<PathBuf> =
            if rates { RATE_PROBLEMS.iter().map(PathBuf::from).collect() } else { Vec::new() };
        for p in problems.iter().chain(&extra) {
            files.extend(Problem::load(p)?.input_files());
        }
        touchdown::io::check_output(out, &paths(&files), false)?;
    }
    outln!("{}", print::bench_header())?;
    let mut rows = Vec::new();
    let mut row = |r: BenchRow| -> Result<()> {
        outln!("{}", print::bench_row(&r))?;
        rows.push(r);
        Ok(())
    };
    for path in problems {
        let mut base = Problem::load(path)?;
        base.file.solver.linear_stats = true;
        for &s in scales {
            let mut p = base.clone();
            let iv = p.file.transcription.intervals;
            let sc = |n: usize| ((n as f64 * s).round() as usize).max(2);
            p.file.transcription.intervals = Intervals {
                glide: sc(iv.glide),
                flare: sc(iv.flare),
                derotation: sc(iv.derotation),
                braking: sc(iv.braking),
            };
            let iv = p.file.transcription.intervals;
            // The scaled mesh is a problem of its own: the same checks (and
            // size limit) as a file.
            p.file.validate().map_err(|(at, reason)| {
                anyhow::anyhow!("{} at --scales {s}: {at}: {reason}", path.display())
            })?;
            // One NLP on this mesh: what it costs, and whether it verifies.
            let res =
                solve_problem(&p, SolveOptions { no_refine: true, no_verdict: true, ..Default::default() })?;
            let intervals = match p.file.mode {
                Mode::Descent => format!("{}+{}", iv.glide, iv.flare),
                Mode::Landing => format!("{}+{}", iv.derotation, iv.braking),
                _ => format!("{}+{}+{}+{}", iv.glide, iv.flare, iv.derotation, iv.braking),
            };
            row(BenchRow::new(&p.file.name, &format!("x{s}"), intervals, &res))?;
        }
        let res = solve_problem(&base, Default::default())?;
        let last_stage = res.mesh_history.last().map(|l| l.stage);
        let last: Vec<String> = res
            .mesh_history
            .iter()
            .rev()
            .find(|m| Some(m.stage) == last_stage)
            .map(|m| m.intervals.iter().map(|(k, n)| format!("{}{n}", &k[..1])).collect())
            .unwrap_or_default();
        row(BenchRow::new(&base.file.name, "refined", last.join(" "), &res))?;
    }
    let rates = if rates { bench_rates()? } else { Vec::new() };
    if let Some(out) = out {
        let file = Bench {
            schema: BENCH_SCHEMA.into(),
            // The command as anyone would type it, whatever the binary's path.
            command: std::iter::once("touchdown".to_string())
                .chain(std::env::args().skip(1))
                .collect::<Vec<_>>()
                .join(" "),
            cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            rows,
            rates,
        };
        touchdown::io::write_json_atomic(out, &file)?;
        outln!("wrote {}", out.display())?;
    }
    Ok(())
}

/// The problems `bench --rates` flies, and how many samples of each are
/// flown and replanned (cold and warm; 0: not replanned). Enough samples
/// for a rate to two digits on an idle machine, few enough for minutes.
const RATE_PROBLEMS: [&str; 3] =
    ["problems/shuttle_landing.json", "problems/shuttle_sequential.json", "problems/shuttle_merged.json"];
const RATE_SAMPLES: [(u64, u64); 3] = [(400, 20), (200, 0), (200, 4)];

/// Dispersion samples per second on one thread: each problem's plan
/// solved with its margins (timed apart), then samples `0..N` of its
/// dispersions (seed 1) flown, and replanned from the guess law and from
/// the plan. One sample at a time, as `touchdown dispersions --jobs 1`.
fn bench_rates() -> Result<Vec<RateRow>> {
    use touchdown::dispersion::{assess, solve_plan, AssessMode, Assessor};
    outln!(
        "\n{:<22} {:>12} {:>7} {:>7} {:>8} {:>8} {:>10}",
        "problem",
        "mode",
        "samples",
        "landed",
        "plan_s",
        "wall_s",
        "per_s"
    )?;
    let mut rows = Vec::new();
    for (path, (fly_n, replan_n)) in RATE_PROBLEMS.iter().zip(RATE_SAMPLES) {
        let problem = Problem::load(&PathBuf::from(path))?;
        let set = problem.file.dispersions.unwrap_or_default().resolve();
        let t0 = std::time::Instant::now();
        let plan = solve_plan(&problem, &set)?;
        let mut assessor = Assessor::new(&problem, &plan, set, 1, AssessMode::Fly)
            .with_context(|| format!("{path}: no tracker for its plan"))?;
        let plan_s = t0.elapsed().as_secs_f64();
        let runs = [
            (AssessMode::Fly, false, fly_n),
            (AssessMode::Replan, false, replan_n),
            (AssessMode::Replan, true, replan_n),
        ];
        for (mode, warm, n) in runs.into_iter().filter(|r| r.2 > 0) {
            assessor.mode = mode;
            assessor.warm = warm;
            let indices: Vec<u64> = (0..n).collect();
            let t = std::time::Instant::now();
            let records = assess(&assessor, &indices, 1, &|| {});
            let wall_s = t.elapsed().as_secs_f64();
            let r = RateRow {
                problem: problem.file.name.clone(),
                mode: if warm { "replan_warm".into() } else { mode.name().into() },
                samples: n,
                landed: records.iter().filter(|r| r.landed).count() as u64,
                plan_s,
                wall_s,
                per_s: n as f64 / wall_s.max(1e-9),
            };
            outln!(
                "{:<22} {:>12} {:>7} {:>7} {:>8.3} {:>8.3} {:>10.2}",
                r.problem,
                r.mode,
                r.samples,
                r.landed,
                r.plan_s,
                r.wall_s,
                r.per_s
            )?;
            rows.push(r);
        }
    }
    Ok(rows)
}

/// Shows a sweep's progress: a bar on a terminal, a line per case otherwise.
struct ProgressView {
    bar: Option<indicatif::ProgressBar>,
}

impl ProgressView {
    fn new() -> Self {
        ProgressView { bar: None }
    }

    fn report(&mut self, p: Progress) {
        match p {
            Progress::Start { label, total, done } => {
                if let Some(b) = self.bar.take() {
                    b.finish();
                }
                if std::io::stderr().is_terminal() {
                    let b = indicatif::ProgressBar::new(total as u64);
                    b.set_style(
                        indicatif::ProgressStyle::with_template(
                            "{bar:40} {pos}/{len} cases, {elapsed} elapsed, ETA {eta} {msg}",
                        )
                        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                    );
                    b.set_position(done as u64);
                    b.set_message(label);
                    self.bar = Some(b);
                } else {
                    eprintln!("sweep {label}: {total} cases, {done} already finished");
                }
            }
            Progress::Note(n) => progress_line(self.bar.as_ref(), format!("note: {n}")),
            Progress::Pass(m) => progress_line(self.bar.as_ref(), print::pass_line(m)),
            Progress::Case(c) => {
                if let Some(b) = &self.bar {
                    b.inc(1);
                }
                progress_line(self.bar.as_ref(), print::case_line(c));
            }
        }
    }
}

impl Drop for ProgressView {
    fn drop(&mut self) {
        if let Some(b) = self.bar.take() {
            b.finish();
        }
    }
}

fn default_jobs(jobs: Option<usize>) -> usize {
    jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}

/// `--shard K/N` read as `(K, N)`, 1-based.
pub fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let (k, n) = s.split_once('/').with_context(|| format!("--shard {s}: expected K/N"))?;
    let (k, n): (usize, usize) = (
        k.trim().parse().with_context(|| format!("--shard {s}: expected K/N"))?,
        n.trim().parse().with_context(|| format!("--shard {s}: expected K/N"))?,
    );
    if n == 0 || k == 0 || k > n {
        bail!("--shard {s}: expected 1 <= K <= N");
    }
    Ok((k, n))
}

/// `touchdown sweep`.
pub fn sweep(
    path: &Path,
    jobs: Option<usize>,
    out: Option<&Path>,
    shard: Option<&str>,
    method: Method,
    retry_failed: bool,
) -> Result<()> {
    let shard = shard.map(parse_shard).transpose()?;
    let sw = touchdown::io::sweep::Sweep::load(path)?;
    let name =
        if sw.file.name.is_empty() { touchdown::io::file_stem(path, "sweep") } else { sw.file.name.clone() };
    let out = out.map(Path::to_path_buf).unwrap_or_else(|| Path::new("results").join(name));
    let files = sw.input_files(path);
    touchdown::io::check_output(&out, &paths(&files), true)?;
    let mut view = ProgressView::new();
    let opts = touchdown::sweep::RunOptions { jobs: default_jobs(jobs), shard, method, retry_failed };
    let summary = touchdown::sweep::run(path, &out, opts, &mut |p| view.report(p))?;
    drop(view);
    out!("{}", print::sweep_summary(&summary))?;
    outln!("wrote {}", out.join("summary.json").display())?;
    let open = summary.cases.iter().filter(|c| c.verdict == Verdict::Undecided || c.error.is_some()).count();
    if open > 0 {
        return Err(NoVerdict(format!(
            "{}: {open} of {} cases without a verdict (undecided or failed)",
            out.join("summary.json").display(),
            summary.cases.len()
        ))
        .into());
    }
    Ok(())
}

/// `touchdown compare`.
pub fn compare(path: &Path, out: Option<&Path>, jobs: Option<usize>) -> Result<()> {
    let dir = out.map_or_else(|| touchdown::compare::default_dir(path), Path::to_path_buf);
    let files = touchdown::compare::input_files(path)?;
    touchdown::io::check_output(&dir, &paths(&files), true)?;
    let mut view = ProgressView::new();
    let c = touchdown::compare::compare(path, out, default_jobs(jobs), &mut |p| view.report(p))?;
    drop(view);
    out!("{}", print::comparison(&c))?;
    outln!("wrote {}", dir.join("comparison.json").display())?;
    let open = c.rows.iter().filter(|r| r.verdict == Verdict::Undecided || r.status.is_failure()).count();
    if open > 0 {
        return Err(NoVerdict(format!(
            "{}: {open} of {} runs without a verdict (undecided or failed)",
            dir.join("comparison.json").display(),
            c.rows.len()
        ))
        .into());
    }
    Ok(())
}

/// `touchdown plot`.
pub fn plot(files: &[PathBuf], out: Option<&Path>) -> Result<()> {
    if let Some(out) = out {
        let inputs: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
        touchdown::io::check_output(out, &inputs, true)?;
    }
    for w in touchdown::plot::plot_files(files, out)? {
        outln!("wrote {}", w.display())?;
    }
    Ok(())
}

/// `touchdown report`.
pub fn report(path: &Path, requirements: &[PathBuf], out: Option<&Path>) -> Result<()> {
    let out = out.map_or_else(|| touchdown::page::default_out(path), Path::to_path_buf);
    touchdown::page::write(path, requirements, &out)?;
    outln!("wrote {}", out.display())?;
    Ok(())
}

/// `touchdown merge`.
pub fn merge(dirs: &[PathBuf], partial: bool, summary_path: Option<&Path>) -> Result<()> {
    let summary = touchdown::sweep::merge(dirs, partial, summary_path)?;
    if !summary.missing.is_empty() {
        outln!(
            "partial: {} case(s) missing: {}",
            summary.missing.len(),
            touchdown::sweep::list_cases(&summary.missing)
        )?;
    }
    out!("{}", print::sweep_summary(&summary))?;
    match (summary_path, dirs.first()) {
        (Some(p), _) => outln!("wrote {}", p.display())?,
        (None, Some(d)) => outln!("wrote {}", d.join("summary.json").display())?,
        _ => {}
    }
    Ok(())
}
