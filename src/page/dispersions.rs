//! The page of a dispersion assessment (`touchdown.dispersions/1`): the
//! probability of landing with its sample count and intervals, the limits
//! the failed samples broke, the touchdown and stop distributions, the
//! worst samples, the touchdown and stop figures, and the distributions as
//! drawn. The flown-trajectory figure needs the plan's tracker to fly the
//! samples again, so it stays with `touchdown dispersions --figures`.

use super::{esc, num, Page, PageError};
use crate::dispersion::figures::record_figures;
use crate::dispersion::DispersionResults;
use crate::io::problem::Limits;
use crate::io::results::Results;
use std::path::{Path, PathBuf};

/// The plan's results file: as the assessment names it (relative to where
/// it ran), else by its file name beside the assessment.
fn plan_path(path: &Path, plan: &str) -> Option<PathBuf> {
    let given = PathBuf::from(plan);
    if given.is_file() {
        return Some(given);
    }
    let beside = crate::io::parent_dir(path).join(given.file_name()?);
    beside.is_file().then_some(beside)
}

/// The limits to draw, and whose they are: the problem's own (those the
/// samples were judged by) when its file is found; else the plan's (the
/// problem's moved in by the plan's margins); else the defaults.
fn judged_limits(path: &Path, r: &DispersionResults) -> (Limits, String) {
    let limits_of = |v: &serde_json::Value| {
        v.get("limits").and_then(|l| serde_json::from_value::<Limits>(l.clone()).ok())
    };
    if let Ok(p) = crate::io::problem::Problem::load(Path::new(&r.problem)) {
        return (p.file.limits, format!("{}'s", r.problem));
    }
    if let Some(l) =
        plan_path(path, &r.plan).and_then(|p| Results::read(&p).ok()).and_then(|p| limits_of(&p.problem))
    {
        return (l, format!("the plan's: the problem file {} was not found", r.problem));
    }
    (Limits::default(), format!("the defaults: neither {} nor the plan was found", r.problem))
}

pub(super) fn dispersion_page(path: &Path) -> Result<Page, PageError> {
    let r = DispersionResults::read(path)?;
    let pr = &r.probability;
    let mut page = Page { title: format!("{} under dispersions ({})", r.name, r.mode), body: String::new() };
    // Two decimals: one sample in 10 000 must not read as none.
    let pct = |x: f64| format!("{:.2} %", 100.0 * x);
    page.p(&format!(
        "<span class=\"verdict\" id=\"probability\" data-landed=\"{}\" data-samples=\"{}\">P(land) = {} of {} = {}; \
         {:.0} % Clopper-Pearson [{}, {}] (Wilson [{}, {}]); met in at least {} of flights at 90 % confidence \
         (one-sided)</span>",
        pr.landed,
        pr.samples,
        pr.landed,
        pr.samples,
        pct(pr.estimate),
        100.0 * pr.level,
        pct(pr.clopper_pearson.low),
        pct(pr.clopper_pearson.high),
        pct(pr.wilson.low),
        pct(pr.wilson.high),
        pct(pr.lower_bound_90)
    ));
    page.p(&format!(
        "Seed {}; samples 0 to {} of it; plan <code>{}</code>; problem <code>{}</code>.",
        r.seed,
        pr.samples.saturating_sub(1),
        esc(&r.plan),
        esc(&r.problem)
    ));
    for n in &r.notes {
        page.p(&esc(n));
    }
    let (limits, source) = judged_limits(path, &r);
    page.h2("Figures");
    let stem = crate::io::file_stem(path, "dispersions");
    for f in record_figures(&stem, &r, &limits, &source) {
        page.figure(&f)?;
    }
    page.h2("Limits the failed samples broke");
    let share = |n: u64| pct(n as f64 / pr.samples.max(1) as f64);
    let mut rows: Vec<Vec<String>> =
        r.failures.iter().map(|(limit, n)| vec![limit.clone(), n.to_string(), share(*n)]).collect();
    if r.incomplete > 0 {
        rows.push(vec!["ended before the stop".into(), r.incomplete.to_string(), share(r.incomplete)]);
    }
    let head = |h: &[&str]| h.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    page.table("failures", &head(&["limit", "samples", "share (a sample may fail several)"]), &rows);
    page.h2("Touchdown and stop");
    let mut rows = Vec::new();
    let mut stat = |name: &str, s: &crate::dispersion::stats::Summary| {
        rows.push(
            std::iter::once(name.to_string())
                .chain([s.n as f64, s.mean, s.sigma, s.min, s.p1, s.p50, s.p99, s.max].map(|v| num(Some(v))))
                .collect(),
        );
    };
    if let Some(t) = &r.touchdown {
        stat("touchdown along the runway from the plan's, m", &t.along_runway_m);
        stat("touchdown ground speed, m/s", &t.vx_mps);
        stat("touchdown sink rate, m/s", &t.vz_mps);
        stat("touchdown pitch, deg", &t.theta_deg);
    }
    if let Some(s) = &r.stop {
        stat("stop from the plan's touchdown, m", &s.distance_m);
        page.p(&format!(
            "Runway available from the plan's touchdown: {} m; {} samples stopped beyond it.",
            num(Some(s.limit_m)),
            s.beyond
        ));
    }
    page.table(
        "distributions",
        &head(&["quantity", "n", "mean", "σ", "min", "p1", "p50", "p99", "max"]),
        &rows,
    );
    page.h2("Worst samples");
    let rows: Vec<Vec<String>> = r
        .worst
        .iter()
        .map(|w| {
            vec![
                w.index.to_string(),
                if w.landed { "landed" } else { "failed" }.into(),
                w.relative_margin.map_or("ended before its stop".into(), |m| num(Some(m))),
                w.limit.clone(),
            ]
        })
        .collect();
    page.table("worst", &head(&["sample", "outcome", "relative margin", "worst limit"]), &rows);
    page.p(&format!(
        "Sample i of seed {} is the same on any machine and with any number of jobs: \
         <code>touchdown dispersions {} --world I --out world.json</code> writes its world as a problem file.",
        r.seed,
        esc(&r.problem)
    ));
    page.h2("As run");
    page.json("The distributions", &serde_json::to_value(r.set).unwrap_or_default());
    page.p(&format!("Fingerprint (program version and tracker): <code>{}</code>.", esc(&r.fingerprint)));
    Ok(page)
}
