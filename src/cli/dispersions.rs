//! `touchdown dispersions`: the probability of landing under the
//! problem's dispersions, about a verified plan.

use super::{default_jobs, paths, NoVerdict};
use anyhow::{bail, Context as _, Result};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use touchdown::dispersion::report::Context;
use touchdown::dispersion::{assess, AssessMode, Assessor, DispersionResults, SampleRecord};
use touchdown::io::dispersions::{DispersionSet, DEFAULT_SAMPLES, MAX_SAMPLES};
use touchdown::io::problem::Problem;
use touchdown::io::results::Results;
use touchdown::solve::{solve_problem, SolveOptions};

/// What the command was asked.
pub struct Args<'a> {
    /// Problem file.
    pub problem: &'a Path,
    /// Samples to assess (default: the problem's).
    pub samples: Option<u64>,
    /// The first sample's index.
    pub first: u64,
    /// Seed (default: the problem's).
    pub seed: Option<u64>,
    /// Fly or replan.
    pub mode: AssessMode,
    /// Threads (fly).
    pub jobs: Option<usize>,
    /// Results file.
    pub out: Option<&'a Path>,
    /// The plan's results file (default: solved now).
    pub plan: Option<&'a Path>,
    /// Where the figures go (default: none).
    pub figures: Option<&'a Path>,
    /// Results files to merge instead of assessing.
    pub merge: &'a [PathBuf],
    /// A merge may lack samples.
    pub partial: bool,
    /// `replan` warm-started from the plan.
    pub warm: bool,
    /// Write this sample's world as a problem file instead (its steady
    /// parts: `touchdown solve` replays it).
    pub world: Option<u64>,
}

/// How many samples between the results file's checkpoints.
const CHECKPOINT: usize = 250;

/// `touchdown dispersions`.
pub fn run(a: &Args) -> Result<()> {
    let mut problem = Problem::load(a.problem)?;
    if problem.file.name.is_empty() {
        problem.file.name = touchdown::io::file_stem(a.problem, "problem");
    }
    let spec = problem.file.dispersions.unwrap_or_default();
    let (samples, seed) =
        (a.samples.or(spec.samples).unwrap_or(DEFAULT_SAMPLES), a.seed.or(spec.seed).unwrap_or(1));
    if samples == 0 || samples > MAX_SAMPLES {
        bail!("--samples {samples}: expected 1 to {MAX_SAMPLES}");
    }
    if a.first.checked_add(samples).is_none() {
        bail!("--first {} with --samples {samples}: the indices overflow", a.first);
    }
    let out = a.out.map(Path::to_path_buf).unwrap_or_else(|| {
        PathBuf::from("results").join(format!("{}_dispersions_{}.json", problem.file.name, a.mode.name()))
    });
    let files = problem.input_files();
    let mut inputs: Vec<&Path> = paths(&files);
    inputs.extend(a.plan);
    inputs.extend(a.merge.iter().map(PathBuf::as_path));
    touchdown::io::check_output(&out, &inputs, false)?;
    let set = problem.file.dispersions.unwrap_or_default().resolve();
    if let Some(i) = a.world {
        return write_world(&problem, &set, seed, i, &out);
    }
    let (plan, plan_name) = plan_of(a, &problem, &set, &out, &inputs)?;
    let mut assessor = Assessor::new(&problem, &plan, set, seed, a.mode)
        .with_context(|| format!("{}", a.problem.display()))?;
    assessor.warm = a.warm;
    let problem_name = a.problem.display().to_string();
    let ctx = Context {
        name: &problem.file.name,
        problem: &problem_name,
        plan: &plan_name,
        mode: a.mode.name(),
        seed,
        fingerprint: assessor.fingerprint(),
        set,
        stop_limit_m: problem.file.limits.stop_distance_max_m,
    };
    let records =
        if a.merge.is_empty() { run_samples(a, samples, &assessor, &ctx, &out)? } else { merged(a, &ctx)? };
    // A merge covers the samples asked for, or says which are missing.
    let have: std::collections::BTreeSet<u64> = records.iter().map(|r| r.index).collect();
    let missing: Vec<u64> = (a.first..a.first + samples).filter(|i| !have.contains(i)).collect();
    let missing_note = (!a.merge.is_empty() && !missing.is_empty()).then(|| {
        format!("{} of samples {}..{} missing: {}", missing.len(), a.first, a.first + samples, runs(&missing))
    });
    if let Some(m) = missing_note.as_ref().filter(|_| !a.partial) {
        bail!("--merge: {m}; merge the other parts too, or pass --partial to write what there is");
    }
    let mut res = DispersionResults::from_records(&ctx, records);
    if let Some(m) = missing_note {
        res.notes.push(format!("partial: {m}"));
    }
    res.notes.push(
        "probability: landed samples over assessed ones; intervals at 95 %: Clopper-Pearson (exact, conservative) \
         and Wilson; lower_bound_90 is the one-sided Clopper-Pearson bound at 90 %"
            .into(),
    );
    if a.mode == AssessMode::Replan {
        res.notes.push(
            "replan: each world's steady parts solved again with perfect knowledge (no turbulence): \
             an upper bound on what a controller can do"
                .into(),
        );
    }
    res.write(&out)?;
    print(&res)?;
    outln!("wrote {}", out.display())?;
    if let Some(dir) = a.figures {
        std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
        let stem = touchdown::io::file_stem(&out, "dispersions");
        for f in touchdown::dispersion::figures::write(dir, &stem, &res, &assessor)? {
            outln!("wrote {}", f.display())?;
        }
    }
    if a.mode == AssessMode::Replan && res.incomplete > 0 {
        return Err(
            NoVerdict(format!("{}: {} samples without a verdict", out.display(), res.incomplete)).into()
        );
    }
    Ok(())
}

/// Sample indices as runs, `0-9, 12` (the sweep's case lists' form).
fn runs(v: &[u64]) -> String {
    let v: Vec<usize> = v.iter().map(|&i| usize::try_from(i).unwrap_or(usize::MAX)).collect();
    touchdown::sweep::list_cases(&v)
}

/// `--world I`: sample I's steady world as a problem file.
fn write_world(problem: &Problem, set: &DispersionSet, seed: u64, i: u64, out: &Path) -> Result<()> {
    let s = touchdown::dispersion::Sample::draw(set, seed, i);
    let mut file = s.problem_file(problem);
    file.dispersions = None;
    touchdown::io::write_json_atomic(out, &file)?;
    outln!("sample {i} of seed {seed}: {}", serde_json::to_string(&s)?)?;
    outln!("wrote {} (its steady world; the turbulence is not in a problem file)", out.display())?;
    Ok(())
}

/// The plan: the `--plan` file, or the problem solved with its limits
/// moved in by the plan's margins (written beside the results).
fn plan_of(
    a: &Args,
    problem: &Problem,
    set: &DispersionSet,
    out: &Path,
    inputs: &[&Path],
) -> Result<(Results, String)> {
    if let Some(p) = a.plan {
        return Ok((Results::read(p)?, p.display().to_string()));
    }
    let plan_problem = touchdown::dispersion::plan_problem(problem, set)?;
    let plan_out = out.with_file_name(format!("{}_plan.json", touchdown::io::file_stem(out, "dispersions")));
    touchdown::io::check_output(&plan_out, inputs, false)?;
    eprintln!("solving the plan of {} with its margins ...", a.problem.display());
    let plan = solve_problem(&plan_problem, SolveOptions::default())?;
    plan.write(&plan_out)?;
    let verdict = plan.verdict.map_or("none", touchdown::io::results::Verdict::as_str);
    eprintln!("wrote {} (verdict {verdict})", plan_out.display());
    Ok((plan, plan_out.display().to_string()))
}

/// `--merge`: the samples of results files of this assessment.
fn merged(a: &Args, ctx: &Context) -> Result<Vec<SampleRecord>> {
    let empty = DispersionResults::from_records(ctx, Vec::new());
    let mut records: std::collections::BTreeMap<u64, SampleRecord> = std::collections::BTreeMap::new();
    for m in a.merge {
        let part = DispersionResults::read(m)?;
        empty
            .same_assessment(&part)
            .map_err(|why| anyhow::anyhow!("{}: {why} than this assessment", m.display()))?;
        for r in part.samples {
            match records.get(&r.index) {
                Some(old) if *old != r => {
                    bail!("{}: sample {} differs from the same sample in another part", m.display(), r.index)
                }
                _ => {
                    records.insert(r.index, r);
                }
            }
        }
    }
    Ok(records.into_values().collect())
}

/// The samples `first .. first + samples` assessed, resuming from `out`
/// when it holds this assessment, checkpointed into it as they go.
fn run_samples(
    a: &Args,
    samples: u64,
    assessor: &Assessor,
    ctx: &Context,
    out: &Path,
) -> Result<Vec<SampleRecord>> {
    let mut records: Vec<SampleRecord> = Vec::new();
    let range = a.first..a.first + samples;
    if out.exists() {
        let old = DispersionResults::read(out)?;
        DispersionResults::from_records(ctx, Vec::new()).same_assessment(&old).map_err(|why| {
            anyhow::anyhow!("{}: exists and holds {why}; remove it or choose another --out", out.display())
        })?;
        records = old.samples.into_iter().filter(|r| range.contains(&r.index)).collect();
        if !records.is_empty() {
            eprintln!("resuming: {} of {} samples already in {}", records.len(), samples, out.display());
        }
    }
    let have: std::collections::BTreeSet<u64> = records.iter().map(|r| r.index).collect();
    let todo: Vec<u64> = range.filter(|i| !have.contains(i)).collect();
    let bar = if std::io::stderr().is_terminal() {
        indicatif::ProgressBar::new(samples)
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} samples, {per_sec}, eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_position(have.len() as u64);
    let jobs = default_jobs(a.jobs);
    let t0 = std::time::Instant::now();
    for chunk in todo.chunks(CHECKPOINT) {
        let tick = || bar.inc(1);
        records.extend(assess(assessor, chunk, jobs, &tick));
        DispersionResults::from_records(ctx, records.clone()).write(out)?;
    }
    bar.finish_and_clear();
    if !todo.is_empty() {
        let dt = t0.elapsed().as_secs_f64();
        eprintln!(
            "{} samples in {dt:.1} s ({:.1} samples/s, {jobs} jobs)",
            todo.len(),
            todo.len() as f64 / dt
        );
    }
    Ok(records)
}

/// The assessment's summary on stdout.
fn print(r: &DispersionResults) -> Result<()> {
    let p = &r.probability;
    outln!(
        "{} ({}, seed {}): landed {} of {} = {:.4}; 95 % Clopper-Pearson [{:.4}, {:.4}], Wilson [{:.4}, {:.4}]",
        r.name,
        r.mode,
        r.seed,
        p.landed,
        p.samples,
        p.estimate,
        p.clopper_pearson.low,
        p.clopper_pearson.high,
        p.wilson.low,
        p.wilson.high
    )?;
    let mut f: Vec<(&String, &u64)> = r.failures.iter().collect();
    f.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
    for (limit, n) in f {
        outln!("  failed {limit}: {n}")?;
    }
    if r.incomplete > 0 {
        outln!("  incomplete: {}", r.incomplete)?;
    }
    if let Some(t) = &r.touchdown {
        for (name, s) in [
            ("along runway m", &t.along_runway_m),
            ("vx m/s", &t.vx_mps),
            ("vz m/s", &t.vz_mps),
            ("theta deg", &t.theta_deg),
        ] {
            outln!(
                "  touchdown {name:>15}: mean {:>9.3}  sigma {:>8.3}  p1 {:>9.3}  p99 {:>9.3}",
                s.mean,
                s.sigma,
                s.p1,
                s.p99
            )?;
        }
    }
    if let Some(s) = &r.stop {
        outln!(
            "  stop: p50 {:.0} m, p99 {:.0} m, max {:.0} m; runway {:.0} m; beyond it: {}",
            s.distance_m.p50,
            s.distance_m.p99,
            s.distance_m.max,
            s.limit_m,
            s.beyond
        )?;
    }
    for w in r.worst.iter().take(5) {
        let m = w.relative_margin.map_or("incomplete".to_string(), |m| format!("{m:.4}"));
        outln!("  worst: sample {} ({}, relative margin {m})", w.index, w.limit)?;
    }
    Ok(())
}
