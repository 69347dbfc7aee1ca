//! `touchdown requirement`: the smallest wing area or lift factor (the
//! largest mass) that lands, nominally and, with `--probability`, under
//! the problem's dispersions; resumable, and split by curves with
//! `--shard`, merged with `--merge`.

use super::{default_jobs, parse_shard, paths, print, NoVerdict};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use touchdown::io::requirement::{RequirementFile, RobustSettings};
use touchdown::io::results::Verdict;
use touchdown::model::vehicle::DesignParam;
use touchdown::requirement::{Goal, RequirementRobust, RunOptions};

/// What the command was asked.
pub struct Args<'a> {
    /// Problem or sweep file.
    pub file: &'a Path,
    /// `--minimize FIELD`.
    pub minimize: Option<&'a str>,
    /// `--maximize FIELD`.
    pub maximize: Option<&'a str>,
    /// `--range LO,HI`.
    pub range: Option<&'a [f64]>,
    /// `--at FIELD=V1,V2,...`.
    pub at: &'a [String],
    /// Requirement file to write.
    pub out: Option<&'a Path>,
    /// `--probability P`: the robust requirement.
    pub probability: Option<f64>,
    /// Flights per trial.
    pub samples: u64,
    /// Seed of the samples.
    pub seed: u64,
    /// Confidence of the interval.
    pub confidence: f64,
    /// Bisection tolerance (relative).
    pub tolerance: f64,
    /// Ladder step.
    pub ratio: f64,
    /// Threads for the flights.
    pub jobs: Option<usize>,
    /// `--shard K/N` of the curves.
    pub shard: Option<&'a str>,
    /// Requirement files (shards) to merge into `--out`.
    pub merge: &'a [PathBuf],
}

/// The free parameter and its direction, refused when it means nothing.
fn goal_of(a: &Args) -> Result<(DesignParam, bool, &'static str)> {
    let (field, max) = match (a.minimize, a.maximize) {
        (Some(f), None) => (f, false),
        (None, Some(f)) => (f, true),
        _ => bail!("give one of --minimize FIELD and --maximize FIELD"),
    };
    let param = DesignParam::from_field(field).with_context(|| {
        format!("--{}imize {field}: expected wing_area_m2, xld or mass_kg", if max { "max" } else { "min" })
    })?;
    // The directions that mean something: the smallest wing or lift
    // factor that lands, the largest mass, and the band of lift factors
    // (a larger wing and a lighter vehicle only land more easily).
    match (param, max) {
        (DesignParam::Mass, false) => bail!(
            "--minimize mass_kg: a lighter vehicle lands more easily, so the smallest mass that lands is the \
             range's low end; --maximize mass_kg gives the largest mass that lands"
        ),
        (DesignParam::WingArea, true) => bail!(
            "--maximize wing_area_m2: a larger wing lands more easily, so the largest wing that lands is the \
             range's high end; --minimize wing_area_m2 gives the smallest wing that lands"
        ),
        _ => {}
    }
    Ok((param, max, param.field()))
}

/// `--at` values: repeated fields add values (mass_kg=8000 and
/// mass_kg=9000 is mass_kg=8000,9000).
fn fixed_axes(at: &[String]) -> Result<Vec<(String, Vec<f64>)>> {
    let mut fixed: Vec<(String, Vec<f64>)> = Vec::new();
    for a in at {
        let (f, vs) = a.split_once('=').with_context(|| format!("--at {a}: expected FIELD=V1,V2,..."))?;
        let values = vs
            .split(',')
            .map(|v| v.trim().parse::<f64>().ok().filter(|x| x.is_finite() && *x > 0.0))
            .collect::<Option<Vec<f64>>>()
            .with_context(|| format!("--at {a}: every value must be a positive number"))?;
        let field = f.trim().to_string();
        match fixed.iter_mut().find(|(g, _)| *g == field) {
            Some((_, old)) => old.extend(values.into_iter().filter(|v| !old.contains(v)).collect::<Vec<_>>()),
            None => fixed.push((field, values)),
        }
    }
    Ok(fixed)
}

/// The robust settings from the flags, checked.
fn robust_of(a: &Args) -> Result<Option<RobustSettings>> {
    let Some(p) = a.probability else { return Ok(None) };
    if !(p > 0.0 && p < 1.0) {
        bail!("--probability {p}: expected a probability strictly between 0 and 1");
    }
    if !(a.confidence > 0.0 && a.confidence < 1.0) {
        bail!("--confidence {}: expected a level strictly between 0 and 1", a.confidence);
    }
    if a.samples == 0 || a.samples > touchdown::requirement::robust::MAX_SAMPLES {
        bail!("--samples {}: expected 1 to {}", a.samples, touchdown::requirement::robust::MAX_SAMPLES);
    }
    let need = touchdown::requirement::robust::samples_needed(p, a.confidence);
    if a.samples < need {
        bail!(
            "--samples {}: too few to show P >= {p} at {} confidence even if every flight lands; at least {need}",
            a.samples,
            a.confidence
        );
    }
    if !(a.tolerance > 0.0 && a.tolerance < 0.5) {
        bail!("--tolerance {}: expected a fraction in (0, 0.5)", a.tolerance);
    }
    if !(a.ratio > 1.0 && a.ratio <= 4.0) {
        bail!("--ratio {}: expected a step in (1, 4]", a.ratio);
    }
    Ok(Some(RobustSettings {
        probability: p,
        confidence: a.confidence,
        samples: a.samples,
        seed: a.seed,
        tolerance: a.tolerance,
        ratio: a.ratio,
    }))
}

/// `touchdown requirement`.
pub fn run(a: &Args) -> Result<()> {
    let (param, max, field) = goal_of(a)?;
    let fixed = fixed_axes(a.at)?;
    let robust = robust_of(a)?;
    let touchdown::requirement::Points { name, points, own_values: axis } =
        touchdown::requirement::load_points(a.file, param, &fixed)?;
    let range = match (a.range, axis) {
        (Some(r), _) => {
            if r.len() != 2 || !(r[0].is_finite() && r[1].is_finite() && 0.0 < r[0] && r[0] < r[1]) {
                bail!("--range {r:?}: expected LO,HI with 0 < LO < HI");
            }
            [r[0], r[1]]
        }
        (None, Some(v)) if v.len() >= 2 => {
            [v.iter().copied().fold(f64::INFINITY, f64::min), v.iter().copied().fold(0.0, f64::max)]
        }
        _ => match param {
            DesignParam::WingArea => [50.0, 500.0],
            DesignParam::Xld => [0.5, 3.0],
            DesignParam::Mass => [5e3, 3e5],
        },
    };
    let suffix = robust.map_or(String::new(), |r| format!("_p{}", r.probability));
    let out = a
        .out
        .map(Path::to_path_buf)
        .unwrap_or_else(|| Path::new("results").join(format!("{name}_{field}{suffix}.json")));
    let mut files = vec![a.file.to_path_buf()];
    files.extend(points.first().map(|gp| gp.problem.input_files()).unwrap_or_default());
    files.extend(a.merge.iter().cloned());
    touchdown::io::check_output(&out, &paths(&files), false)?;
    let goal = Goal { param, maximize: max, range, weight: touchdown::requirement::WEIGHT };
    let shard = a.shard.map(parse_shard).transpose()?.map(|(k, n)| (k - 1, n));
    // Earlier points of this run: the file being resumed, or the shards.
    let mut resume = Vec::new();
    let sources: Vec<PathBuf> = if a.merge.is_empty() {
        vec![out.clone()].into_iter().filter(|p| p.exists()).collect()
    } else {
        a.merge.to_vec()
    };
    for f in &sources {
        let old = RequirementFile::read_to_rewrite(f)?;
        if old.param != Some(param) || old.maximize != max || old.robust != robust {
            bail!(
                "{}: holds another requirement run (its parameter, direction or robust settings differ); \
                 remove it or choose another --out",
                f.display()
            );
        }
        resume.extend(old.points);
    }
    if !a.merge.is_empty() {
        if shard.is_some() {
            bail!("--merge takes the shards' files and writes the whole grid: give no --shard with it");
        }
        // A merge solves nothing: every point must be in a shard's file.
        let missing: Vec<String> = points
            .iter()
            .filter(|gp| {
                let fp = touchdown::requirement::fingerprint(&gp.problem, &goal, robust.as_ref());
                !resume.iter().any(|p| p.at == gp.at && p.fingerprint.as_deref() == Some(fp.as_str()))
            })
            .map(|gp| print::at_label(&gp.at))
            .collect();
        if !missing.is_empty() {
            bail!(
                "--merge: {} point(s) are in none of the files given (or were computed from other inputs): {}",
                missing.len(),
                missing.join("; ")
            );
        }
    }
    let opts = RunOptions {
        robust: robust.map(|settings| RequirementRobust { settings, jobs: default_jobs(a.jobs) }),
        resume,
        shard,
    };
    let mine = points.iter().filter(|gp| shard.is_none_or(|(k, n)| gp.curve % n == k)).count();
    outln!(
        "{} {field} in [{}, {}] at {mine} point(s){}, one solve at a time:",
        if max { "largest" } else { "smallest" },
        range[0],
        range[1],
        robust.map_or(String::new(), |r| format!(
            ", robust at P >= {} ({} confidence, {} flights per trial, seed {})",
            r.probability, r.confidence, r.samples, r.seed
        ))
    )?;
    let mut done = 0usize;
    let mut on_trial = |gp: &touchdown::requirement::GridPoint, t: &touchdown::io::requirement::Trial| {
        eprintln!(
            "    {}: {field} {:.4}: plan {}, landed {} of {}{} ({:.1} s)",
            print::at_label(&gp.at),
            t.value,
            t.plan.as_str(),
            t.landed,
            t.samples,
            if t.passed {
                ", passes"
            } else if t.stopped_early {
                ", stopped early"
            } else {
                ""
            },
            t.wall_time_s
        );
    };
    // Written after every point (atomically): a stopped run keeps what it
    // solved, and resumes from it.
    let file = touchdown::requirement::run(
        &name,
        &points,
        &goal,
        &opts,
        &mut |f| {
            if let Some(p) = f.points.last() {
                done += 1;
                let _ = outln!("{}", print::requirement_row(done - 1, mine, field, p));
            }
            Ok(f.write(&out)?)
        },
        &mut on_trial,
    )?;
    // Also when this shard held no point: its file says so.
    file.write(&out)?;
    out!("{}", print::requirement_table(&file))?;
    outln!("wrote {}", out.display())?;
    let open = file.points.iter().filter(|p| p.verdict == Verdict::Undecided).count();
    if open > 0 {
        return Err(NoVerdict(format!("{}: {open} of {mine} points without a verdict", out.display())).into());
    }
    Ok(())
}
