//! The report page: one self-contained HTML file for a solve, a sweep, a
//! requirement run, a comparison or a dispersion assessment. Figures are
//! inlined as SVG, the styles sit in the page, nothing is fetched; a small
//! inline script sorts the tables when a header is clicked, and the page
//! reads the same without it.
//! The page states the verdict, the table of cases or points, the figures,
//! the limits and margins, the problem as run and the build that wrote the
//! page; it prints to PDF on A4 landscape.

use crate::dispersion::DISPERSIONS_SCHEMA;
use crate::io::compare::{Comparison, COMPARISON_SCHEMA};
use crate::io::requirement::{RequirementFile, REQUIREMENT_SCHEMA};
use crate::io::results::{
    binding, margin_unit as unit, on_the_limit, Results, Verdict, Violation, RESULTS_SCHEMA,
};
use crate::io::sweep::{CaseSummary, Summary, SUMMARY_SCHEMA};
use crate::io::FileError;
use crate::plot::{figures_of, NamedFigure, PlotError};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

mod dispersions;

/// The marker that tells a page this command wrote (which it may replace)
/// from any other file (which it refuses to).
pub const GENERATOR: &str = "touchdown report";

/// Why a page could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PageError {
    /// A file could not be read or written, or is of the wrong kind.
    #[error(transparent)]
    File(#[from] FileError),
    /// A figure could not be drawn.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// The target exists and is not a page this command wrote.
    #[error("{0}: exists and is not a touchdown report; choose another --out or remove it")]
    Exists(String),
}

/// Text made safe for HTML.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// A number for a table: four significant digits, `—` when absent.
fn num(v: Option<f64>) -> String {
    match v {
        None => "—".into(),
        Some(v) if !v.is_finite() => "—".into(),
        Some(v) => {
            let a = v.abs();
            if a != 0.0 && !(1e-3..1e6).contains(&a) {
                format!("{v:.3e}")
            } else if a >= 1000.0 {
                format!("{v:.0}")
            } else if a >= 10.0 {
                format!("{v:.2}")
            } else {
                format!("{v:.4}")
            }
        }
    }
}

fn violations_text(v: &[Violation]) -> String {
    v.iter()
        .map(|x| format!("{} by {} {}", x.limit, num(Some(x.amount)), x.unit))
        .collect::<Vec<_>>()
        .join("; ")
}

/// What a feasible case binds, or what an infeasible one violates.
fn judged(verdict: Verdict, binding: Option<&(String, f64)>, violations: &[Violation]) -> String {
    match verdict {
        Verdict::Feasible => binding.map_or(String::new(), |(k, v)| {
            if on_the_limit(k, *v) {
                format!("{k} (on the limit)")
            } else {
                format!("{k}, margin {} {}", num(Some(*v)), unit(k))
            }
        }),
        Verdict::Infeasible => violations_text(violations),
        Verdict::Undecided => String::new(),
    }
}

/// A page under construction.
struct Page {
    title: String,
    body: String,
}

impl Page {
    fn h2(&mut self, t: &str) {
        let _ = writeln!(self.body, "<h2>{}</h2>", esc(t));
    }

    fn p(&mut self, html: &str) {
        let _ = writeln!(self.body, "<p>{html}</p>");
    }

    /// A table; `head` and each row's cells are plain text, escaped here.
    fn table(&mut self, id: &str, head: &[String], rows: &[Vec<String>]) {
        let _ = writeln!(self.body, "<div class=\"wide\"><table class=\"sortable\" id=\"{id}\"><thead><tr>");
        for h in head {
            let _ = write!(self.body, "<th>{}</th>", esc(h));
        }
        let _ = writeln!(self.body, "</tr></thead><tbody>");
        for r in rows {
            let _ = write!(self.body, "<tr>");
            for (k, c) in r.iter().enumerate() {
                let class = if head.get(k).is_some_and(|h| h == "verdict") {
                    format!(" class=\"{c}\"")
                } else {
                    String::new()
                };
                let _ = write!(self.body, "<td{class}>{}</td>", esc(c));
            }
            let _ = writeln!(self.body, "</tr>");
        }
        let _ = writeln!(self.body, "</tbody></table></div>");
    }

    fn figures(&mut self, path: &Path, requirements: &[RequirementFile]) -> Result<(), PageError> {
        let stem = crate::io::file_stem(path, "figure");
        for f in figures_of(path, &stem, requirements)? {
            self.figure(&f)?;
        }
        Ok(())
    }

    fn figure(&mut self, f: &NamedFigure) -> Result<(), PageError> {
        let svg = f.svg()?;
        let _ = writeln!(
            self.body,
            "<figure id=\"{}\">{}<figcaption>{}</figcaption></figure>",
            esc(&f.name),
            svg.trim(),
            esc(&f.caption)
        );
        Ok(())
    }

    fn json(&mut self, title: &str, v: &serde_json::Value) {
        let text = serde_json::to_string_pretty(v).unwrap_or_default();
        let _ = writeln!(self.body, "<h3>{}</h3><pre>{}</pre>", esc(title), esc(&text));
    }

    fn html(self, source: &Path) -> String {
        let mut s = String::new();
        let _ = write!(
            s,
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
             <meta name=\"generator\" content=\"{GENERATOR}\">\
             <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
             <title>{}</title><style>{STYLE}</style></head><body>\n<h1>{}</h1>\n",
            esc(&self.title),
            esc(&self.title)
        );
        s.push_str(&self.body);
        let _ = write!(
            s,
            "<footer>Written by touchdown {} from <code>{}</code>. Regenerate with \
             <code>touchdown report {}</code>.</footer>\n<script>{SCRIPT}</script></body></html>\n",
            env!("CARGO_PKG_VERSION"),
            esc(&source.display().to_string()),
            esc(&source.display().to_string())
        );
        s
    }
}

const STYLE: &str = "body{font-family:'DejaVu Sans',sans-serif;margin:1.5em auto;max-width:1200px;padding:0 1em;color:#222}\
h1{font-size:1.5em}h2{font-size:1.2em;border-bottom:1px solid #ccc;margin-top:1.6em}h3{font-size:1em}\
.wide{max-width:100%;overflow-x:auto}table{border-collapse:collapse;font-size:0.8em;margin:0.5em 0}\
th,td{border:1px solid #ccc;padding:2px 6px;text-align:right;vertical-align:top}th{background:#f0f0f0;cursor:pointer}\
td:last-child{text-align:left}td.feasible{background:#dcf2dc}td.infeasible{background:#fadede}td.undecided{background:#eaeaea}\
figure{margin:1em 0;break-inside:avoid}figure svg{max-width:100%;height:auto;display:block}\
figcaption{font-size:0.85em;color:#555}pre{white-space:pre-wrap;word-break:break-all;font-size:0.75em;background:#f7f7f7;padding:0.5em}\
.verdict{font-size:1.1em;padding:0.4em;border-left:4px solid #888}footer{margin-top:2em;font-size:0.8em;color:#555}\
@media print{@page{size:A4 landscape;margin:12mm}body{max-width:none;margin:0}.wide{overflow:visible}\
table{font-size:7pt}th{cursor:auto}pre{font-size:6.5pt}h2{break-after:avoid}tr{break-inside:avoid}}";

/// Sorts a table by the clicked column (numbers as numbers); the page is
/// complete without it. On load it also records on `<body>` how the page
/// laid out (figures drawn with a size, content wider than the window),
/// for a browser test to read from the DOM.
const SCRIPT: &str = "window.addEventListener('load',function(){var f=document.querySelectorAll('figure'),n=0;\
f.forEach(function(x){var s=x.querySelector('svg');if(s){var r=s.getBoundingClientRect();if(r.width>0&&r.height>0)n++}});\
var o=document.documentElement.scrollWidth>window.innerWidth?1:0;document.querySelectorAll('.wide').forEach(function(w){if(w.scrollWidth>w.clientWidth+1)o++});\
document.body.dataset.figures=f.length;document.body.dataset.drawn=n;document.body.dataset.overflow=o});\
document.querySelectorAll('table.sortable th').forEach(function(th){th.addEventListener('click',function(){\
var i=th.cellIndex,t=th.closest('table'),b=t.tBodies[0],r=Array.from(b.rows),d=th.dataset.dir==='a'?-1:1;th.dataset.dir=d>0?'a':'d';\
r.sort(function(x,y){var p=x.cells[i].textContent,q=y.cells[i].textContent,m=parseFloat(p),n=parseFloat(q);\
return d*(isNaN(m)||isNaN(n)?p.localeCompare(q):m-n)});r.forEach(function(e){b.appendChild(e)})})});";

fn verdict_counts(page: &mut Page, feasible: usize, infeasible: usize, undecided: usize, of: usize) {
    page.p(&format!(
        "<span class=\"verdict\" id=\"verdicts\" data-feasible=\"{feasible}\" data-infeasible=\"{infeasible}\" \
         data-undecided=\"{undecided}\" data-cases=\"{of}\">{feasible} feasible, {infeasible} infeasible, \
         {undecided} undecided of {of}</span>"
    ));
}

fn results_page(path: &Path) -> Result<Page, PageError> {
    let r = Results::read(path)?;
    let verdict = r.verdict.unwrap_or(if r.feasible { Verdict::Feasible } else { Verdict::Undecided });
    let mut page = Page { title: format!("{}: a {} solve", r.name, r.method.as_str()), body: String::new() };
    let b = binding(&r.margins);
    let what = judged(verdict, b.as_ref(), &r.violations);
    page.p(&format!(
        "<span class=\"verdict\" id=\"verdict\" data-verdict=\"{}\"><b>{}</b>{}</span>",
        verdict.as_str(),
        verdict.as_str(),
        if what.is_empty() { String::new() } else { format!(": {}", esc(&what)) }
    ));
    if verdict == Verdict::Infeasible {
        page.p("The figures show the nearest landing found, which violates the limits above.");
    }
    page.h2("Limits and margins");
    let head: Vec<String> = ["limit", "margin", "unit", "verdict"].iter().map(|s| s.to_string()).collect();
    let rows: Vec<Vec<String>> = r
        .margins
        .iter()
        .map(|(k, v)| {
            let state = if r.violations.iter().any(|x| &x.limit == k) {
                "infeasible"
            } else if b.as_ref().is_some_and(|(bk, _)| bk == k) {
                "binding"
            } else {
                "met"
            };
            vec![k.clone(), num(Some(*v)), unit(k).into(), state.into()]
        })
        .collect();
    page.table("margins", &head, &rows);
    if let Some(t) = &r.touchdown {
        let mut rows = vec![
            vec!["time".into(), num(Some(t.time_s)), "s".into()],
            vec!["ground speed vx".into(), num(Some(t.vx_mps)), "m/s".into()],
            vec!["sink rate vz".into(), num(Some(t.vz_mps)), "m/s".into()],
            vec!["pitch".into(), num(Some(t.theta_deg)), "deg".into()],
            vec!["angle of attack".into(), num(Some(t.alpha_deg)), "deg".into()],
        ];
        if let Some(s) = &r.stop {
            rows.push(vec!["stop distance from touchdown".into(), num(Some(s.distance_m)), "m".into()]);
            rows.push(vec![
                "pitch rate at nose-gear contact".into(),
                num(Some(s.nose_contact_q_degps)),
                "deg/s".into(),
            ]);
        }
        page.h2("Touchdown and stop");
        page.table("touchdown", &["quantity".into(), "value".into(), "unit".into()], &rows);
    }
    if let Some(v) = &r.verification {
        page.h2("Verification between the nodes");
        let rows = vec![
            vec![
                "largest scaled local error".into(),
                num(Some(v.max_local_error)),
                num(Some(v.local_tolerance)),
            ],
            vec![
                "dense violation between the nodes".into(),
                num(Some(v.dense_violation)),
                num(Some(v.dense_tolerance)),
            ],
            vec![
                "violation at the re-checked events".into(),
                num(Some(v.event_violation)),
                num(Some(v.dense_tolerance)),
            ],
            vec![
                "re-simulated violation".into(),
                num(Some(v.resimulated_violation)),
                num(Some(v.violation_tolerance)),
            ],
        ];
        page.table("verification", &["check".into(), "value".into(), "tolerance".into()], &rows);
    }
    if let Some(s) = &r.solver {
        page.p(&format!(
            "Solver: {}, {} IPOPT iterations over {} mesh passes, {} s wall ({} variables, {} constraints in the last NLP).",
            esc(&s.status.to_string()),
            r.mesh_history.iter().map(|p| p.iterations).sum::<i64>(),
            r.mesh_history.len(),
            num(Some(r.total_time_s)),
            s.variables,
            s.constraints
        ));
    }
    page.h2("Figures");
    page.figures(path, &[])?;
    page.h2("The problem as run");
    page.json("problem", &r.problem);
    Ok(page)
}

fn case_row(c: &CaseSummary, axes: &[String]) -> Vec<String> {
    let mut row = vec![c.index.to_string()];
    row.extend(axes.iter().map(|a| num(c.config.get(a).copied())));
    row.push(c.verdict.as_str().into());
    row.push(
        c.dispersions
            .as_ref()
            .map_or("—".into(), |d| format!("{} of {} ({})", d.landed, d.samples, num(d.estimate))),
    );
    row.push(num(c.touchdown.as_ref().map(|t| t.vx_mps)));
    row.push(num(c.touchdown.as_ref().map(|t| t.vz_mps)));
    row.push(num(c.touchdown.as_ref().map(|t| t.theta_deg)));
    row.push(num(c.stop_distance_m));
    row.push(num(c.objective));
    row.push(c.iterations.to_string());
    row.push(num(Some(c.wall_time_s)));
    let mut what = judged(c.verdict, c.binding.as_ref(), &c.violations);
    if c.verdict == Verdict::Undecided {
        what = c.error.clone().unwrap_or_else(|| c.status.to_string());
    }
    row.push(what);
    row
}

fn summary_page(
    path: &Path,
    requirements: &[RequirementFile],
    req_paths: &[PathBuf],
) -> Result<Page, PageError> {
    let s = Summary::read(path)?;
    let mut page =
        Page { title: format!("{}: a sweep of {} cases", s.name, s.cases.len()), body: String::new() };
    let count = |v: Verdict| s.cases.iter().filter(|c| c.verdict == v).count();
    verdict_counts(
        &mut page,
        count(Verdict::Feasible),
        count(Verdict::Infeasible),
        count(Verdict::Undecided),
        s.cases.len(),
    );
    page.p(&format!(
        "Axes: {}. {} s wall, {} s of case time.",
        esc(&s
            .axes
            .iter()
            .map(|(k, v)| format!("{k} = {}", v.iter().map(|x| num(Some(*x))).collect::<Vec<_>>().join(", ")))
            .collect::<Vec<_>>()
            .join("; ")),
        num(Some(s.wall_time_s)),
        num(Some(s.case_time_s))
    ));
    page.h2("Figures");
    page.figures(path, requirements)?;
    for r in req_paths {
        page.figures(r, &[])?;
    }
    page.h2("Cases");
    page.p("A feasible case names its binding limit and margin; an infeasible one every limit its nearest landing violates and by how much. Click a header to sort.");
    let axes: Vec<String> = s.axes.keys().cloned().collect();
    let mut head = vec!["case".to_string()];
    head.extend(axes.iter().cloned());
    head.extend(
        [
            "verdict",
            "P(land)",
            "td vx, m/s",
            "td vz, m/s",
            "td pitch, deg",
            "stop, m",
            "objective",
            "iterations",
            "wall, s",
            "binding or violated",
        ]
        .iter()
        .map(|s| s.to_string()),
    );
    let rows: Vec<Vec<String>> = s.cases.iter().map(|c| case_row(c, &axes)).collect();
    page.table("cases", &head, &rows);
    let manifest = crate::io::parent_dir(path).join("sweep.json");
    if let Ok(text) = crate::io::read_text(&manifest) {
        if let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) {
            page.h2("The sweep as run");
            page.json(&manifest.display().to_string(), &v);
        }
    }
    Ok(page)
}

fn requirement_page(path: &Path) -> Result<Page, PageError> {
    let r = RequirementFile::read(path)?;
    let param = r.param.map_or("value".to_string(), |p| p.field().to_string());
    let goal = if r.maximize { "largest" } else { "smallest" };
    let mut page = Page { title: format!("{}: the {goal} {param} that lands", r.name), body: String::new() };
    let count = |v: Verdict| r.points.iter().filter(|p| p.verdict == v).count();
    verdict_counts(
        &mut page,
        count(Verdict::Feasible),
        count(Verdict::Infeasible),
        count(Verdict::Undecided),
        r.points.len(),
    );
    page.p(&format!("Searched range: {} to {}.", num(Some(r.range[0])), num(Some(r.range[1]))));
    page.h2("Figures");
    page.figures(path, &[])?;
    page.h2("Points");
    let axes: Vec<String> = r.points.first().map(|p| p.at.keys().cloned().collect()).unwrap_or_default();
    let mut head = axes.clone();
    head.extend(
        ["verdict", &param, "at range end", "robust", "iterations", "wall, s", "binding (multipliers)"]
            .iter()
            .map(|s| s.to_string()),
    );
    let rows: Vec<Vec<String>> = r
        .points
        .iter()
        .map(|p| {
            let mut row: Vec<String> = axes.iter().map(|a| num(p.at.get(a).copied())).collect();
            row.push(p.verdict.as_str().into());
            row.push(num(p.value));
            row.push(if p.at_range_end { "yes".into() } else { "no".into() });
            row.push(
                p.robust
                    .as_ref()
                    .map_or("—".into(), |b| format!("{} {}", b.verdict.as_str(), num(b.value))),
            );
            row.push(p.iterations.to_string());
            row.push(num(Some(p.wall_time_s)));
            row.push(p.binding.iter().take(3).map(|b| b.name.clone()).collect::<Vec<_>>().join(", "));
            row
        })
        .collect();
    page.table("points", &head, &rows);
    Ok(page)
}

fn comparison_page(path: &Path) -> Result<Page, PageError> {
    let c = Comparison::read(path)?;
    let mut page =
        Page { title: format!("{}: collocation and the shooting baseline", c.name), body: String::new() };
    for t in &c.totals {
        page.p(&format!(
            "<b>{}</b>: {} feasible, {} infeasible of {} cases; {} s wall, {} evaluations, {} iterations.",
            t.method.as_str(),
            t.feasible,
            t.infeasible,
            t.cases,
            num(Some(t.wall_time_s)),
            t.evaluations,
            t.iterations
        ));
    }
    for n in &c.notes {
        page.p(&esc(n));
    }
    page.h2("Figures");
    page.figures(path, &[])?;
    page.h2("Rows");
    let head: Vec<String> = [
        "case",
        "method",
        "status",
        "verdict",
        "objective",
        "td vx, m/s",
        "td vz, m/s",
        "td pitch, deg",
        "stop, m",
        "wall, s",
        "evaluations",
        "binding or violated",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let rows: Vec<Vec<String>> = c
        .rows
        .iter()
        .map(|r| {
            vec![
                r.case.clone(),
                r.method.as_str().into(),
                r.status.to_string(),
                r.verdict.as_str().into(),
                num(r.objective),
                num(r.touchdown_vx_mps),
                num(r.touchdown_vz_mps),
                num(r.touchdown_theta_deg),
                num(r.stop_distance_m),
                num(Some(r.wall_time_s)),
                r.evaluations.to_string(),
                judged(r.verdict, r.binding.as_ref(), &r.violations),
            ]
        })
        .collect();
    page.table("rows", &head, &rows);
    Ok(page)
}

/// The file a report is made from: a file, or the summary or comparison
/// in a directory.
pub fn source_of(path: &Path) -> PathBuf {
    if path.is_dir() {
        for name in ["summary.json", "comparison.json"] {
            if path.join(name).is_file() {
                return path.join(name);
            }
        }
    }
    path.to_path_buf()
}

/// Where a report goes by default: `report.html` in a directory given, else
/// beside the file, named after it.
pub fn default_out(path: &Path) -> PathBuf {
    if path.is_dir() {
        path.join("report.html")
    } else {
        crate::io::parent_dir(path).join(format!("{}_report.html", crate::io::file_stem(path, "report")))
    }
}

/// The page of `path` (a file or a directory), with `requirements` drawn over
/// a sweep's map, as HTML text.
pub fn render(path: &Path, requirements: &[PathBuf]) -> Result<String, PageError> {
    let source = source_of(path);
    let text = crate::io::read_text(&source)?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| FileError::format(&source, "$", format!("not JSON: {e}")))?;
    let reqs = requirements.iter().map(|p| RequirementFile::read(p)).collect::<Result<Vec<_>, _>>()?;
    let page = match crate::io::schema_of(&v).unwrap_or_default().as_str() {
        RESULTS_SCHEMA => results_page(&source)?,
        SUMMARY_SCHEMA => summary_page(&source, &reqs, requirements)?,
        REQUIREMENT_SCHEMA => requirement_page(&source)?,
        COMPARISON_SCHEMA => comparison_page(&source)?,
        DISPERSIONS_SCHEMA => dispersions::dispersion_page(&source)?,
        other => {
            return Err(FileError::format(
                &source,
                "$.schema",
                format!(
                    "expected a results file, a sweep summary, a requirement file, a comparison or a \
                     dispersion assessment, found {other:?}"
                ),
            )
            .into())
        }
    };
    Ok(page.html(&source))
}

/// Writes the page of `path` to `out` (by rename), replacing only a page
/// this command wrote before.
pub fn write(path: &Path, requirements: &[PathBuf], out: &Path) -> Result<(), PageError> {
    if out.exists() {
        let old = crate::io::read_text(out).unwrap_or_default();
        if !old.contains(&format!("<meta name=\"generator\" content=\"{GENERATOR}\">")) {
            return Err(PageError::Exists(out.display().to_string()));
        }
    }
    let html = render(path, requirements)?;
    crate::io::write_text_atomic(out, &html)?;
    Ok(())
}
