//! Figures, drawn from files only, never from in-memory state: a results file gives the
//! descent time histories (thesis Figures 5.5-5.13) and the landing ones
//! (5.14-5.19); a sweep summary the feasibility map (6.1) with the binding
//! margins and the smallest feasible wing area; a comparison file bars of
//! time, evaluations and verified cases per method. Each figure is written
//! as PNG and SVG, atomically. Limits are dashed lines.
//!
//! Text uses DejaVu Sans, embedded in the binary (`assets/`), so figures
//! render the same on a machine without fonts.

use crate::io::compare::{Comparison, COMPARISON_SCHEMA};
use crate::io::requirement::{RequirementFile, REQUIREMENT_SCHEMA};
use crate::io::results::{
    margin_scale, margin_unit, on_the_limit, CaseStatus, IpoptCode, Results, Status, Stop, Verdict,
    RESULTS_SCHEMA,
};
use crate::io::sweep::{CaseSummary, Summary, SUMMARY_SCHEMA};
use crate::io::FileError;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::{Path, PathBuf};

mod history;
mod mesh;
mod probability;

/// Why figures could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A file could not be read or written, or is of the wrong kind.
    #[error(transparent)]
    File(#[from] FileError),
    /// The drawing backend failed.
    #[error("cannot draw {path}: {reason}")]
    Draw {
        /// The figure.
        path: String,
        /// The backend's message.
        reason: String,
    },
    /// A results file without phases.
    #[error("{0}: the results file has no phases to plot")]
    Empty(String),
    /// Two inputs would write figures of the same name.
    #[error("{file}: its figures would overwrite another file's ({name} in {dir}); plot them into separate --out directories")]
    Clash {
        /// The second input.
        file: String,
        /// The figure name.
        name: String,
        /// The directory.
        dir: String,
    },
}

/// A drawing backend's error message.
#[derive(Debug)]
struct DrawError(String);

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
const SANS: &str = "sans-serif";

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The font is compiled in; a failure here is a build defect that
        // shows as missing text, not a reason to stop.
        let _ = plotters::style::register_font(SANS, FontStyle::Normal, FONT);
    });
}

/// Colours of the series in a panel, in order.
const PALETTE: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
];
const LIMIT: RGBColor = RGBColor(90, 90, 90);
/// Colours of a panel's point sets, in order: the first is what passed
/// (green), the second what failed (red).
const POINTS: [RGBColor; 3] = [RGBColor(44, 160, 44), RGBColor(214, 39, 40), RGBColor(148, 103, 189)];
/// Requirement curves.
const CURVE: RGBColor = RGBColor(31, 119, 180);

/// One curve.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
}

/// One chart of a figure.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Title.
    pub title: String,
    /// Abscissa label with unit.
    pub x_label: String,
    /// Ordinate label with unit.
    pub y_label: String,
    /// Curves.
    pub series: Vec<Series>,
    /// Horizontal limit lines: value and label.
    pub limits: Vec<(f64, String)>,
    /// Vertical event lines: abscissa and label.
    pub events: Vec<(f64, String)>,
    /// Point sets, drawn as dots (a scatter): the first green, the second
    /// red.
    pub points: Vec<Series>,
    /// Shaded spans of the abscissa (the phases of a flight).
    pub shades: Vec<Shade>,
    /// Limits that hold over part of the abscissa only (a path limit of
    /// the flight, not of the roll).
    pub spans: Vec<Span>,
    /// Limits that hold at one instant (at touchdown, at nose-gear
    /// contact, at the stop), drawn as an allowed interval there.
    pub bars: Vec<Bar>,
    /// Marked points (the touchdown, the binding value).
    pub marks: Vec<Mark>,
    /// Draw each series' points as dots too (sparse data: one per pass or
    /// interval).
    pub markers: bool,
}

/// A shaded span of the abscissa with its name.
#[derive(Debug, Clone)]
pub struct Shade {
    /// Start and end.
    pub x: [f64; 2],
    /// Name written at the top.
    pub label: String,
}

/// A limit `value` that holds for abscissae in `x`.
#[derive(Debug, Clone)]
pub struct Span {
    /// Where it holds.
    pub x: [f64; 2],
    /// The limit.
    pub value: f64,
    /// Label.
    pub label: String,
}

/// An allowed interval `[lo, hi]` at abscissa `x` (an open end infinite).
#[derive(Debug, Clone)]
pub struct Bar {
    /// Where it holds.
    pub x: f64,
    /// Lower end (`-inf`: none).
    pub lo: f64,
    /// Upper end (`inf`: none).
    pub hi: f64,
    /// Label.
    pub label: String,
}

/// A marked point; `bad` draws it red (a violated limit), else black.
#[derive(Debug, Clone)]
pub struct Mark {
    /// Abscissa.
    pub x: f64,
    /// Ordinate.
    pub y: f64,
    /// Label.
    pub label: String,
    /// A violation.
    pub bad: bool,
}

/// Tick text: at most three decimals, trailing zeros dropped.
fn tick(v: &f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = ((hi - lo) * 0.06).max(1e-6 * hi.abs().max(1.0));
    (lo - pad, hi + pad)
}

/// The corner of the plot area with the fewest data points, for the
/// legend: it covers no curve where one can be avoided.
fn legend_corner(p: &Panel, (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> SeriesLabelPosition {
    let corners = [
        (SeriesLabelPosition::UpperRight, (0.55, 1.0), (0.65, 1.0)),
        (SeriesLabelPosition::UpperLeft, (0.0, 0.45), (0.65, 1.0)),
        (SeriesLabelPosition::LowerRight, (0.55, 1.0), (0.0, 0.35)),
        (SeriesLabelPosition::LowerLeft, (0.0, 0.45), (0.0, 0.35)),
    ];
    let count = |(a, b): (f64, f64), (c, d): (f64, f64)| {
        p.series
            .iter()
            .chain(&p.points)
            .flat_map(|s| s.x.iter().zip(&s.y))
            .filter(|(x, y)| {
                let u = (**x - x0) / (x1 - x0);
                let v = (**y - y0) / (y1 - y0);
                u >= a && u <= b && v >= c && v <= d
            })
            .count()
    };
    let mut best = (SeriesLabelPosition::UpperRight, usize::MAX);
    for (pos, xs, ys) in corners {
        let n = count(xs, ys);
        if n < best.1 {
            best = (pos, n);
        }
    }
    best.0
}

/// Finite ends of a bar, for the axis range.
fn bar_ends(b: &Bar) -> impl Iterator<Item = f64> {
    [b.lo, b.hi].into_iter().filter(|v| v.is_finite())
}

type Chart<'a, DB> = ChartContext<
    'a,
    DB,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// A panel's limits at one instant (bars) and its marked points.
fn draw_instants<DB: DrawingBackend>(
    chart: &mut Chart<'_, DB>,
    p: &Panel,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<(), DrawError> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| DrawError(e.to_string());
    let small = (SANS, 12).into_font().color(&LIMIT);
    // Text beside a point in the right half of the plot goes to its left,
    // so that it stays inside the plot.
    let right = |x: f64| x > x0 + 0.6 * (x1 - x0);
    let beside = |x: f64, style: TextStyle<'static>| {
        if right(x) {
            style.pos(Pos::new(HPos::Right, VPos::Top))
        } else {
            style
        }
    };
    let black = RGBColor(20, 20, 20);
    for b in &p.bars {
        // The allowed interval at one instant: a thick bar with end ticks.
        let lo = if b.lo.is_finite() { b.lo } else { y0 };
        let hi = if b.hi.is_finite() { b.hi } else { y1 };
        chart
            .draw_series(std::iter::once(PathElement::new(
                [(b.x, lo), (b.x, hi)],
                LIMIT.mix(0.5).stroke_width(6),
            )))
            .map_err(e)?;
        for end in [b.lo, b.hi].into_iter().filter(|v| v.is_finite()) {
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((b.x, end)) + PathElement::new([(-7, 0), (7, 0)], LIMIT.stroke_width(2)),
                ))
                .map_err(e)?;
        }
        let top = if b.hi.is_finite() { b.hi } else { lo };
        let dx = if right(b.x) { -10 } else { 10 };
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((b.x, top))
                    + Text::new(b.label.clone(), (dx, -16), beside(b.x, small.clone())),
            ))
            .map_err(e)?;
    }
    for m in &p.marks {
        let c = if m.bad { RGBColor(214, 39, 40) } else { black };
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((m.x, m.y))
                    + Circle::new((0, 0), 5, c.filled())
                    + Text::new(
                        m.label.clone(),
                        (if right(m.x) { -9 } else { 9 }, 2),
                        beside(m.x, (SANS, 12).into_font().color(&c)),
                    ),
            ))
            .map_err(e)?;
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<(), DrawError> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| DrawError(e.to_string());
    let all = || p.series.iter().chain(&p.points);
    let (x0, x1) = range(
        all()
            .flat_map(|s| s.x.iter().copied())
            .chain(p.events.iter().map(|l| l.0))
            .chain(p.shades.iter().flat_map(|s| s.x))
            .chain(p.bars.iter().map(|b| b.x)),
    );
    let (y0, y1) = range(
        all()
            .flat_map(|s| s.y.iter().copied())
            .chain(p.limits.iter().map(|l| l.0))
            .chain(p.spans.iter().map(|l| l.value))
            .chain(p.bars.iter().flat_map(bar_ends))
            .chain(p.marks.iter().map(|m| m.y)),
    );
    // Room above the data for the phase names.
    let y1 = if p.shades.is_empty() { y1 } else { y1 + 0.08 * (y1 - y0) };
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (SANS, 16))
        .margin(10)
        .x_label_area_size(38)
        .y_label_area_size(62)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style((SANS, 13))
        .axis_desc_style((SANS, 14))
        // Shaded phases carry no fine grid: it would show only between them.
        .light_line_style(if p.shades.is_empty() { RGBColor(235, 235, 235).mix(1.0) } else { WHITE.mix(0.0) })
        .draw()
        .map_err(e)?;
    let small = (SANS, 12).into_font().color(&LIMIT);
    // A label sits above its line, shifted in pixels, so that the line
    // does not strike it through.
    let above = |label: &str, at: (f64, f64)| {
        EmptyElement::at(at) + Text::new(label.to_string(), (3, -15), small.clone())
    };
    for (k, sh) in p.shades.iter().enumerate() {
        let fill = if k % 2 == 0 { RGBColor(242, 242, 250) } else { RGBColor(250, 246, 238) };
        chart
            .draw_series(std::iter::once(Rectangle::new([(sh.x[0], y0), (sh.x[1], y1)], fill.filled())))
            .map_err(e)?;
        // A phase too short to hold its name goes unnamed (its neighbours
        // and the event lines tell it).
        if sh.x[1] - sh.x[0] > 0.12 * (x1 - x0) {
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((sh.x[0], y1)) + Text::new(sh.label.clone(), (3, 3), small.clone()),
                ))
                .map_err(e)?;
        }
    }
    for (v, label) in &p.limits {
        chart
            .draw_series(DashedLineSeries::new([(x0, *v), (x1, *v)], 8, 5, LIMIT.stroke_width(1)))
            .map_err(e)?;
        chart.draw_series(std::iter::once(above(label, (x0, *v)))).map_err(e)?;
    }
    for sp in &p.spans {
        chart
            .draw_series(DashedLineSeries::new(
                [(sp.x[0], sp.value), (sp.x[1], sp.value)],
                8,
                5,
                LIMIT.stroke_width(1),
            ))
            .map_err(e)?;
        chart.draw_series(std::iter::once(above(&sp.label, (sp.x[0], sp.value)))).map_err(e)?;
    }
    for (v, label) in &p.events {
        chart
            .draw_series(DashedLineSeries::new(
                [(*v, y0), (*v, y1)],
                4,
                4,
                RGBColor(150, 150, 150).stroke_width(1),
            ))
            .map_err(e)?;
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((*v, y1)) + Text::new(label.clone(), (3, 18), small.clone()),
            ))
            .map_err(e)?;
    }
    for (k, s) in p.series.iter().enumerate() {
        let c = PALETTE[k % PALETTE.len()];
        // The first series is drawn widest and last, on top: it is the
        // flown one, the others (commands, profiles) sit under it.
        chart
            .draw_series(LineSeries::new(
                s.x.iter().copied().zip(s.y.iter().copied()),
                c.stroke_width(if k == 0 { 2 } else { 1 }),
            ))
            .map_err(e)?
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    if p.markers {
        for (k, s) in p.series.iter().enumerate() {
            let c = PALETTE[k % PALETTE.len()];
            chart
                .draw_series(s.x.iter().zip(&s.y).map(|(x, y)| Circle::new((*x, *y), 3, c.filled())))
                .map_err(e)?;
        }
    }
    if let Some(s) = p.series.first().filter(|_| p.series.len() > 1) {
        chart
            .draw_series(LineSeries::new(
                s.x.iter().copied().zip(s.y.iter().copied()),
                PALETTE[0].stroke_width(2),
            ))
            .map_err(e)?;
    }
    draw_instants(&mut chart, p, (x0, x1), (y0, y1))?;
    // The last set first, so that the first (what passed) is not hidden
    // under the others.
    // A few points (one per case) are drawn large, thousands (one per
    // flight) small.
    let r = if p.points.iter().map(|s| s.x.len()).sum::<usize>() < 200 { 4 } else { 2 };
    for (k, s) in p.points.iter().enumerate().rev() {
        let c = POINTS[k % POINTS.len()];
        chart
            .draw_series(s.x.iter().zip(&s.y).map(|(x, y)| Circle::new((*x, *y), r, c.mix(0.6).filled())))
            .map_err(e)?
            .label(s.label.clone())
            .legend(move |(x, y)| Circle::new((x + 9, y), 3, c.filled()));
    }
    if p.series.len() + p.points.len() > 1 {
        chart
            .configure_series_labels()
            .position(legend_corner(p, (x0, x1), (y0, y1)))
            .label_font((SANS, 12))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(200, 200, 200))
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// A figure of panels on a grid, with a title.
fn draw_grid<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    title: &str,
    panels: &[Panel],
    cols: usize,
) -> Result<(), DrawError> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| DrawError(e.to_string());
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, (SANS, 22)).map_err(e)?;
    let rows = panels.len().div_ceil(cols);
    for (area, p) in root.split_evenly((rows, cols)).iter().zip(panels) {
        draw_panel(area, p)?;
    }
    root.present().map_err(e)
}

/// What a figure is made of.
#[derive(Debug, Clone)]
enum Figure {
    Grid { title: String, panels: Vec<Panel>, cols: usize },
    Map(MapFigure),
    Bars(BarFigure),
    Probability(probability::ProbabilityFigure),
}

fn draw_figure<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure) -> Result<(), DrawError> {
    match fig {
        Figure::Grid { title, panels, cols } => draw_grid(root, title, panels, *cols),
        Figure::Map(m) => draw_map(root, m),
        Figure::Bars(b) => draw_bars(root, b),
        Figure::Probability(m) => probability::draw(root, m),
    }
}

/// Writes `stem.png` and `stem.svg`, each through a temporary file.
fn write_figure(stem: &Path, size: (u32, u32), fig: Figure) -> Result<Vec<PathBuf>, PlotError> {
    register_font();
    // Appended, not `with_extension`: a stem with a dot (a file named
    // `..._xld1.5-2.json`) keeps its whole name.
    let with = |ext: &str| {
        let mut s = stem.as_os_str().to_owned();
        s.push(ext);
        PathBuf::from(s)
    };
    let png = with(".png");
    let svg = with(".svg");
    let draw_err = |p: &Path, e: DrawError| PlotError::Draw { path: p.display().to_string(), reason: e.0 };
    // The bitmap encoder picks the format by extension: keep `.png` last.
    let tmp_png = with(".tmp.png");
    if let Err(e) = draw_figure(BitMapBackend::new(&tmp_png, size).into_drawing_area(), &fig) {
        let _ = std::fs::remove_file(&tmp_png);
        return Err(draw_err(&png, e));
    }
    std::fs::rename(&tmp_png, &png).map_err(|source| FileError::Io {
        path: png.display().to_string(),
        action: "cannot write",
        cause: source,
    })?;
    let mut text = String::new();
    draw_figure(SVGBackend::with_string(&mut text, size).into_drawing_area(), &fig)
        .map_err(|e| draw_err(&svg, e))?;
    crate::io::write_text_atomic(&svg, &text)?;
    Ok(vec![png, svg])
}

fn series(label: &str, x: &[f64], y: &[f64]) -> Series {
    Series { label: label.into(), x: x.to_vec(), y: y.to_vec() }
}

/// The feasibility map of a sweep summary.
#[derive(Debug, Clone)]
struct MapFigure {
    title: String,
    x_axis: String,
    y_axis: String,
    panel_axis: Option<String>,
    panel_values: Vec<f64>,
    /// (panel value, x, y, verdict, the lines written in its cell)
    points: Vec<(f64, f64, f64, Verdict, Vec<String>)>,
    /// (panel value, [(x_min_feasible, y)])
    boundary: Vec<(f64, Vec<(f64, f64)>)>,
    /// Requirement curves solved directly.
    curves: Vec<Curve>,
    /// A requirement file's searched range (drawn alone, without cases).
    x_range: Option<[f64; 2]>,
    /// The curves' legend entry.
    curve_legend: &'static str,
}

/// The legend of requirement curves solved directly.
const SOLVED_CURVES: &str = "requirement solved (ring: at the searched range's end)";

/// A point of a requirement curve.
#[derive(Debug, Clone)]
struct CurvePoint {
    x: f64,
    y: f64,
    /// The answer is the searched range's end: the requirement is there or
    /// beyond, so the point is not joined to the curve.
    at_end: bool,
    /// The limit that binds there (from the multipliers).
    binding: Option<String>,
}

/// A requirement curve in one panel: the panel value and its points along
/// y.
type Curve = (f64, Vec<CurvePoint>);

fn short_margin(name: &str) -> String {
    let mut n = name;
    for suffix in ["_degps", "_deg", "_mps", "_m", "_n"] {
        if let Some(stem) = n.strip_suffix(suffix) {
            n = stem;
            break;
        }
    }
    n.replace("touchdown_", "td ")
        .replace("nose_contact_q", "nose q")
        .replace("normal_load", "gear load")
        .replace('_', " ")
}

/// A unit after a number (`m`, `deg`, ...), or nothing.
fn unit_suffix(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// IPOPT's status names, short enough to sit beside a point of the map.
fn short_status(status: &CaseStatus) -> String {
    let CaseStatus::Ended(status) = status else { return status.to_string() };
    match status {
        Status::Stopped(Stop::MaximumWallTimeExceeded) => "time limit".into(),
        Status::Ipopt(IpoptCode::MaximumIterationsExceeded) => "iteration limit".into(),
        Status::Ipopt(IpoptCode::InvalidNumberDetected) => "invalid number".into(),
        other => other.name().replace('_', " "),
    }
}

/// The lines a case's cell of the map says: a feasible case's binding
/// limit and its margin; an infeasible case's violated limits, largest
/// relative move first, each with its amount; an undecided case's reason.
fn cell_lines(c: &CaseSummary) -> Vec<String> {
    match c.verdict {
        Verdict::Feasible => match &c.binding {
            Some((k, v)) if on_the_limit(k, *v) => {
                vec![format!("binds: {}", short_margin(k)), "on the limit".into()]
            }
            Some((k, v)) => vec![
                format!("binds: {}", short_margin(k)),
                format!("margin {}{}", history::num(*v), unit_suffix(margin_unit(k))),
            ],
            None => vec!["feasible".into()],
        },
        Verdict::Infeasible => {
            let mut v = c.violations.clone();
            v.sort_by(|a, b| {
                (b.amount / margin_scale(&b.limit)).total_cmp(&(a.amount / margin_scale(&a.limit)))
            });
            // Every one: a cell holds five lines (the cases table of the
            // report has them all in any case).
            let mut lines: Vec<String> = v
                .iter()
                .take(5)
                .map(|x| {
                    format!("{} +{}{}", short_margin(&x.limit), format_value(x.amount), unit_suffix(&x.unit))
                })
                .collect();
            if v.len() > 5 {
                lines.push(format!("and {} more", v.len() - 5));
            }
            lines
        }
        Verdict::Undecided if c.status.status().is_some_and(Status::is_success) => {
            vec!["not verified".into()]
        }
        Verdict::Undecided => vec![short_status(&c.status)],
    }
}

/// The map of a sweep summary with the axis of field `across` (the wing
/// area when `None`) across, the mass up and a third axis in panels.
fn map_figure(s: &Summary, across: Option<&str>) -> MapFigure {
    let names: Vec<String> = s.axes.keys().cloned().collect();
    let find = |k: &str| names.iter().find(|n| field(n) == k).cloned();
    let y_axis = find("mass_kg").or_else(|| names.first().cloned()).unwrap_or_default();
    let x_axis = find(across.unwrap_or("wing_area_m2"))
        .or_else(|| names.iter().find(|n| **n != y_axis).cloned())
        .unwrap_or_default();
    let panel_axis = names.iter().find(|n| **n != x_axis && **n != y_axis).cloned();
    let panel_values = panel_axis.as_ref().and_then(|a| s.axes.get(a).cloned()).unwrap_or_else(|| vec![0.0]);
    let val = |c: &CaseSummary, k: &str| c.config.get(k).copied().unwrap_or(0.0);
    let points = s
        .cases
        .iter()
        .map(|c| {
            let pv = panel_axis.as_ref().map_or(0.0, |a| val(c, a));
            let label = cell_lines(c);
            (pv, val(c, &x_axis), val(c, &y_axis), c.verdict, label)
        })
        .collect::<Vec<_>>();
    let ys = s.axes.get(&y_axis).cloned().unwrap_or_default();
    let boundary = panel_values
        .iter()
        .map(|&pv| {
            let line = ys
                .iter()
                .filter_map(|&y| {
                    points
                        .iter()
                        .filter(|p| p.0 == pv && p.2 == y && p.3 == Verdict::Feasible)
                        .map(|p| p.1)
                        .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.min(x))))
                        .map(|x| (x, y))
                })
                .collect();
            (pv, line)
        })
        .collect();
    MapFigure {
        title: format!(
            "{}: {} feasible, {} infeasible, {} undecided of {} cases",
            s.name,
            s.feasible,
            s.infeasible,
            s.undecided,
            s.cases.len()
        ),
        x_axis,
        y_axis,
        panel_axis,
        panel_values,
        points,
        boundary,
        curves: Vec::new(),
        x_range: None,
        curve_legend: SOLVED_CURVES,
    }
}

/// A one-axis sweep's landing against its axis: the stopping distance,
/// the touchdown ground speed and the margin of every limit that some case
/// violates, each case a marker (verified landings and nearest landings
/// apart), the verdict boundary marked between the last feasible and the
/// first infeasible value. `None` for grids of more axes, which the map
/// shows.
fn trend_panels(s: &Summary) -> Option<Vec<Panel>> {
    if s.axes.len() != 1 {
        return None;
    }
    let axis = s.axes.keys().next()?;
    let mut cases: Vec<&CaseSummary> = s.cases.iter().filter(|c| c.config.contains_key(axis)).collect();
    cases.sort_by(|a, b| a.config[axis].total_cmp(&b.config[axis]));
    // Where the verdict changes along the axis.
    let boundaries: Vec<(f64, String)> = cases
        .windows(2)
        .filter(|w| (w[0].verdict == Verdict::Feasible) != (w[1].verdict == Verdict::Feasible))
        .map(|w| {
            let (a, b) = (w[0].config[axis], w[1].config[axis]);
            ((a + b) / 2.0, format!("verdict changes between {} and {}", tick(&a), tick(&b)))
        })
        .collect();
    let panel =
        |title: &str, y_label: &str, value: &dyn Fn(&CaseSummary) -> Option<f64>, limit: Option<f64>| {
            // Landings and nearest landings apart: an infeasible case's values
            // are those of the nearest landing found, which no limit allows.
            let (mut ok, mut near) = ((Vec::new(), Vec::new()), (Vec::new(), Vec::new()));
            for c in &cases {
                let Some(v) = value(c) else { continue };
                let to = if c.verdict == Verdict::Feasible { &mut ok } else { &mut near };
                to.0.push(c.config[axis]);
                to.1.push(v);
            }
            let title =
                format!("{title}: {} cases, {} verified feasible", ok.0.len() + near.0.len(), ok.0.len());
            Panel {
                title,
                x_label: axis_label(axis),
                y_label: y_label.into(),
                limits: limit.map(|l| vec![(l, "limit".to_string())]).unwrap_or_default(),
                events: boundaries.clone(),
                points: vec![
                    Series { label: "verified feasible".into(), x: ok.0, y: ok.1 },
                    Series { label: "infeasible: nearest landing found".into(), x: near.0, y: near.1 },
                ],
                ..Panel::default()
            }
        };
    // A limit read back from a case's value and its signed margin.
    let limit_of = |value: &dyn Fn(&CaseSummary) -> Option<f64>, margin: &str| {
        cases.iter().find_map(|c| Some(value(c)? + c.margins.get(margin)?))
    };
    let stop = |c: &CaseSummary| c.stop_distance_m;
    let vx = |c: &CaseSummary| c.touchdown.as_ref().map(|t| t.vx_mps);
    let mut panels = vec![
        panel("Stopping distance after touchdown", "distance, m", &stop, limit_of(&stop, "stop_distance_m")),
        panel("Touchdown ground speed", "vx, m/s", &vx, limit_of(&vx, "touchdown_vx_max_mps")),
    ];
    let mut violated: Vec<&str> = Vec::new();
    for c in &cases {
        for v in &c.violations {
            if !violated.contains(&v.limit.as_str()) {
                violated.push(&v.limit);
            }
        }
    }
    for k in violated {
        let m = |c: &CaseSummary| c.margins.get(k).copied();
        let unit = margin_unit(k);
        panels.push(panel(
            &format!("Margin to {k} (negative: violated)"),
            &format!("margin, {unit}"),
            &m,
            Some(0.0),
        ));
    }
    Some(panels)
}

/// The field name an axis stands for (`vehicle.mass_kg` -> `mass_kg`).
fn field(axis: &str) -> &str {
    axis.rsplit('.').next().unwrap_or(axis)
}

/// A requirement file's curves on a map's axes: its parameter on x, one
/// curve per panel value, ordered along y. Empty when the file's parameter
/// is not the map's x axis.
fn requirement_curves(
    r: &RequirementFile,
    x_axis: &str,
    y_axis: &str,
    panel_axis: Option<&str>,
) -> Vec<Curve> {
    if r.param.map(|p| p.field()) != Some(field(x_axis)) {
        return Vec::new();
    }
    let mut points = Vec::new();
    for p in r.points.iter().filter(|p| p.verdict == Verdict::Feasible) {
        // A file of one point (no grid) draws it on a row of its own.
        let y = if y_axis.is_empty() { Some(&0.0) } else { p.at.get(field(y_axis)) };
        let (Some(x), Some(&y)) = (p.value, y) else { continue };
        let pv = panel_axis.and_then(|a| p.at.get(field(a)).copied()).unwrap_or(0.0);
        // The touchdown's gear-height equality and the design variable's
        // own bound are active at every point; the limit is the next one.
        let binding = p
            .binding
            .iter()
            .find(|b| !b.name.starts_with("design.") && !b.name.ends_with("gear_height"))
            .map(|b| b.name.clone());
        points.push((pv, CurvePoint { x, y, at_end: p.at_range_end, binding }));
    }
    into_curves(points)
}

/// Points grouped into one curve per panel value (in the order the panel
/// values first appear), each ordered along y.
fn into_curves(points: Vec<(f64, CurvePoint)>) -> Vec<Curve> {
    let mut curves: Vec<Curve> = Vec::new();
    for (pv, point) in points {
        match curves.iter_mut().find(|c| c.0 == pv) {
            Some(c) => c.1.push(point),
            None => curves.push((pv, vec![point])),
        }
    }
    for c in &mut curves {
        c.1.sort_by(|a, b| a.y.total_cmp(&b.y));
    }
    curves
}

/// A robust requirement file's curves: each point's robust value, labelled
/// with its flights and its nominal value; a point whose search did not
/// reach the probability is a ring at its best trial, not joined.
fn robust_curves(r: &RequirementFile, y_axis: &str, panel_axis: Option<&str>) -> Vec<Curve> {
    let mut points = Vec::new();
    for p in &r.points {
        let Some(rb) = p.robust.as_ref() else { continue };
        let reached = rb.verdict == crate::io::requirement::RobustVerdict::Reached;
        let (Some(x), Some(&y)) = (if reached { rb.value } else { rb.best_value }, p.at.get(field(y_axis)))
        else {
            continue;
        };
        // Short, so that it fits beside the point: the title says the
        // probability and what a ring means.
        let nominal = p.value.map_or(String::new(), |v| format!(" (nominal {v:.1})"));
        let binding = if reached {
            format!("{}/{} landed{nominal}", rb.landed, rb.samples)
        } else {
            format!("best {}/{}{nominal}", rb.landed, rb.samples)
        };
        let pv = panel_axis.and_then(|a| p.at.get(field(a)).copied()).unwrap_or(0.0);
        points.push((pv, CurvePoint { x, y, at_end: !reached, binding: Some(binding) }));
    }
    into_curves(points)
}

/// A requirement file drawn alone: its curves on the axes of the thesis
/// map (the parameter across, mass up, the remaining axis in panels); a
/// robust file's curves are its robust values.
fn requirement_figure(r: &RequirementFile) -> MapFigure {
    let x_axis = r.param.map_or("value", |p| p.field()).to_string();
    let names: Vec<String> = r.points.first().map(|p| p.at.keys().cloned().collect()).unwrap_or_default();
    let y_axis = names.iter().find(|n| *n == "mass_kg").or(names.first()).cloned().unwrap_or_default();
    let panel_axis = names.iter().find(|n| **n != y_axis).cloned();
    let mut panel_values: Vec<f64> = Vec::new();
    for p in &r.points {
        let pv = panel_axis.as_ref().and_then(|a| p.at.get(a).copied()).unwrap_or(0.0);
        if !panel_values.contains(&pv) {
            panel_values.push(pv);
        }
    }
    let decided = r.points.iter().filter(|p| p.verdict == Verdict::Feasible).count();
    let goal = if r.maximize { "largest" } else { "smallest" };
    let what = match field(&x_axis) {
        "wing_area_m2" => "wing area",
        "mass_kg" => "mass",
        "xld" => "lift factor XLD",
        other => other,
    };
    let (title, curves, curve_legend) = match &r.robust {
        Some(s) => {
            let reached = r
                .points
                .iter()
                .filter(|p| {
                    p.robust
                        .as_ref()
                        .is_some_and(|b| b.verdict == crate::io::requirement::RobustVerdict::Reached)
                })
                .count();
            (
                format!(
                    "{}: the {goal} {what} that lands with P ≥ {} under dispersions ({reached} of {} points reached; rings: not reached, at the best trial)",
                    r.name,
                    s.probability,
                    r.points.len()
                ),
                robust_curves(r, &y_axis, panel_axis.as_deref()),
                "robust requirement (ring: not reached, at its best trial)",
            )
        }
        None => (
            format!(
                "{}: the {goal} {what} that lands, solved directly ({decided} of {} points verified)",
                r.name,
                r.points.len()
            ),
            requirement_curves(r, &x_axis, &y_axis, panel_axis.as_deref()),
            SOLVED_CURVES,
        ),
    };
    MapFigure {
        title,
        curves,
        x_axis,
        y_axis,
        panel_axis,
        panel_values,
        points: Vec::new(),
        boundary: Vec::new(),
        x_range: Some(r.range),
        curve_legend,
    }
}

fn axis_label(name: &str) -> String {
    match name.rsplit('.').next().unwrap_or(name) {
        "mass_kg" => "mass, kg".into(),
        "wing_area_m2" => "wing area, m²".into(),
        "xld" => "XLD (lift factor)".into(),
        "headwind_mps" => "headwind, m/s (negative: tailwind)".into(),
        other => other.replace('_', " "),
    }
}

/// A map panel's chart: `x` across, `y` up, each axis named by its field,
/// with the light grid or without it.
fn map_panel<'a, DB: DrawingBackend>(
    area: &'a DrawingArea<DB, Shift>,
    title: String,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
    (x_axis, y_axis): (&str, &str),
    ticks: Option<Ticks>,
) -> Result<Chart<'a, DB>, DrawError> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| DrawError(e.to_string());
    let mut chart = ChartBuilder::on(area)
        .caption(title, (SANS, 17))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(axis_label(x_axis))
        .y_desc(axis_label(y_axis))
        .label_style((SANS, 13))
        .axis_desc_style((SANS, 14))
        .light_line_style(RGBColor(235, 235, 235));
    match &ticks {
        // Cells: labels only at the cell centres, no grid lines through them.
        Some(t) => {
            mesh.x_label_formatter(&t.x)
                .y_label_formatter(&t.y)
                .x_labels(t.n.0)
                .y_labels(t.n.1)
                .disable_mesh();
        }
        None => {
            mesh.x_label_formatter(&tick).y_label_formatter(&tick).disable_mesh();
        }
    }
    mesh.draw().map_err(e)?;
    Ok(chart)
}

/// Tick labels of a map of cells: a formatter per axis and how many
/// candidate positions each axis offers it.
struct Ticks {
    x: Box<dyn Fn(&f64) -> String>,
    y: Box<dyn Fn(&f64) -> String>,
    n: (usize, usize),
}

/// An axis of the map's cells: the grid's values at cell centres 0, 1, ...;
/// a value between or beyond them placed by linear interpolation (beyond
/// the ends, at the end spacing), so that a requirement curve sits where
/// its values fall between the grid's.
struct CellAxis(Vec<f64>);

impl CellAxis {
    fn new(values: impl Iterator<Item = f64>) -> CellAxis {
        let mut v: Vec<f64> = values.filter(|v| v.is_finite()).collect();
        v.sort_by(f64::total_cmp);
        v.dedup();
        CellAxis(v)
    }

    fn at(&self, v: f64) -> f64 {
        let g = &self.0;
        match g.len() {
            0 => 0.0,
            1 => (v - g[0]) / g[0].abs().max(1.0),
            n => {
                let i = g.iter().position(|&x| x > v).unwrap_or(n).clamp(1, n - 1) - 1;
                i as f64 + (v - g[i]) / (g[i + 1] - g[i])
            }
        }
    }

    /// The grid value at a cell centre, for tick labels; empty between.
    fn label(&self, c: f64) -> String {
        let k = c.round();
        if (c - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < self.0.len() {
            tick(&self.0[k as usize])
        } else {
            String::new()
        }
    }
}

fn draw_map<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, m: &MapFigure) -> Result<(), DrawError> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| DrawError(e.to_string());
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(&m.title, (SANS, 22)).map_err(e)?;
    let (body, legend) = root.split_vertically(root.dim_in_pixel().1 as i32 - 40);
    let curve_points = || m.curves.iter().flat_map(|c| c.1.iter());
    // Grid cases sit in cells; a requirement file alone has no cases, and
    // its parameter runs over the searched range.
    let cells = !m.points.is_empty();
    let xa = CellAxis::new(m.points.iter().map(|p| p.1));
    let ya = CellAxis::new(m.points.iter().map(|p| p.2).chain(curve_points().map(|p| p.y)));
    let fx = |x: f64| if cells { xa.at(x).clamp(-0.9, xa.0.len() as f64 - 0.1) } else { x };
    let (x0, x1) = if cells {
        // Curves may run beyond the grid by half a cell; points further out
        // are drawn at the edge (their value is written beside them).
        (-1.0, xa.0.len() as f64)
    } else {
        let [a, b] = m.x_range.unwrap_or([0.0, 1.0]);
        (a - 0.04 * (b - a), b + 0.04 * (b - a))
    };
    let (y0, y1) = (-0.5, ya.0.len().max(1) as f64 - 0.5);
    let green = RGBColor(44, 160, 44);
    let red = RGBColor(214, 39, 40);
    let grey = RGBColor(150, 150, 150);
    for (area, &pv) in body.split_evenly((1, m.panel_values.len().max(1))).iter().zip(&m.panel_values) {
        let title =
            m.panel_axis.as_ref().map_or(String::new(), |a| format!("{} = {}", axis_label(a), tick(&pv)));
        let (xs, ys) = (CellAxis(xa.0.clone()), CellAxis(ya.0.clone()));
        let no_y = m.y_axis.is_empty();
        let ticks = Ticks {
            x: if cells { Box::new(move |x: &f64| xs.label(*x)) } else { Box::new(tick) },
            y: Box::new(move |y: &f64| if no_y { String::new() } else { ys.label(*y) }),
            n: (if cells { 40 } else { 8 }, 40),
        };
        let mut chart = map_panel(area, title, (x0, x1), (y0, y1), (&m.x_axis, &m.y_axis), Some(ticks))?;
        if let (false, Some([a, b])) = (cells, m.x_range) {
            for v in [a, b] {
                chart
                    .draw_series(DashedLineSeries::new([(v, y0), (v, y1)], 6, 4, LIMIT.stroke_width(1)))
                    .map_err(e)?;
            }
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at((a, y1))
                        + Text::new("searched range", (4, 4), (SANS, 12).into_font().color(&LIMIT)),
                ))
                .map_err(e)?;
        }
        for p in m.points.iter().filter(|p| p.0 == pv) {
            let (fill, edge) = match p.3 {
                Verdict::Feasible => (RGBColor(220, 242, 220), green),
                Verdict::Infeasible => (RGBColor(250, 222, 222), red),
                Verdict::Undecided => (RGBColor(234, 234, 234), grey),
            };
            let (cx, cy) = (xa.at(p.1), ya.at(p.2));
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(cx - 0.47, cy - 0.45), (cx + 0.47, cy + 0.45)],
                    fill.filled(),
                )))
                .map_err(e)?;
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(cx - 0.47, cy - 0.45), (cx + 0.47, cy + 0.45)],
                    edge.stroke_width(1),
                )))
                .map_err(e)?;
            let corner = (cx - 0.44, cy + 0.4);
            chart
                .draw_series(std::iter::once(
                    EmptyElement::at(corner) + Circle::new((5, 7), 5, edge.filled()),
                ))
                .map_err(e)?;
            for (k, line) in p.4.iter().enumerate() {
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at(corner)
                            + Text::new(line.clone(), (14, 1 + 14 * k as i32), (SANS, 11)),
                    ))
                    .map_err(e)?;
            }
        }
        if let Some((_, line)) = m.boundary.iter().find(|b| b.0 == pv) {
            // Along the left edges of the smallest feasible cells.
            let line: Vec<(f64, f64)> = line.iter().map(|&(x, y)| (xa.at(x) - 0.5, ya.at(y))).collect();
            if line.len() > 1 {
                chart.draw_series(DashedLineSeries::new(line, 8, 5, LIMIT.stroke_width(2))).map_err(e)?;
            }
        }
        for (_, points) in m.curves.iter().filter(|c| c.0 == pv) {
            // Joined where solved inside the range; a range-end answer
            // stands alone as a ring.
            for run in points.split(|p| p.at_end).filter(|r| r.len() > 1) {
                let xy: Vec<(f64, f64)> = run.iter().map(|p| (fx(p.x), ya.at(p.y))).collect();
                chart.draw_series(LineSeries::new(xy, CURVE.stroke_width(3))).map_err(e)?;
            }
            for p in points {
                let at = (fx(p.x), ya.at(p.y));
                let style = if p.at_end { CURVE.stroke_width(2) } else { CURVE.filled() };
                let size = if p.at_end { 7 } else { 4 };
                chart.draw_series(std::iter::once(Circle::new(at, size, style))).map_err(e)?;
                if !cells || at.0 != xa.at(p.x) {
                    let words = format!(
                        "{}{}",
                        format_value(p.x),
                        p.binding.as_ref().map_or(String::new(), |b| format!(": {b}"))
                    );
                    // Beside the point, or before it when the words would
                    // run past the panel's right edge (about 7 px a
                    // character at this size).
                    let right_px = chart.backend_coord(&(x1, at.1)).0;
                    let words_px = 7 * words.chars().count() as i32;
                    let (dx, style) = if chart.backend_coord(&at).0 + 10 + words_px > right_px {
                        (-10, (SANS, 12).into_font().color(&BLACK).pos(Pos::new(HPos::Right, VPos::Top)))
                    } else {
                        (10, (SANS, 12).into_font().color(&BLACK))
                    };
                    chart
                        .draw_series(std::iter::once(
                            EmptyElement::at(at) + Text::new(words, (dx, -16), style),
                        ))
                        .map_err(e)?;
                }
            }
        }
    }
    let mut items: Vec<(RGBColor, &str, bool)> = Vec::new();
    let has = |v: Verdict| m.points.iter().any(|p| p.3 == v);
    if has(Verdict::Feasible) {
        items.push((green, "feasible (binding limit, margin)", false));
    }
    if has(Verdict::Infeasible) {
        items.push((red, "infeasible (limits to move, by how much)", false));
    }
    if has(Verdict::Undecided) {
        items.push((grey, "undecided (why)", false));
    }
    if m.boundary.iter().any(|b| b.1.len() > 1) {
        items.push((LIMIT, "dashed: smallest feasible grid wing", true));
    }
    if !m.curves.is_empty() {
        items.push((CURVE, m.curve_legend, true));
    }
    let w = legend.dim_in_pixel().0 as i32 / items.len().max(1) as i32;
    for (k, (c, text, is_line)) in items.iter().enumerate() {
        let x = 20 + k as i32 * w;
        if *is_line {
            legend.draw(&PathElement::new([(x - 8, 18), (x + 8, 18)], c.stroke_width(2))).map_err(e)?;
        } else {
            legend.draw(&Rectangle::new([(x - 7, 11), (x + 7, 25)], c.filled())).map_err(e)?;
        }
        legend.draw(&Text::new(*text, (x + 14, 10), (SANS, 14))).map_err(e)?;
    }
    root.present().map_err(e)
}

/// Bars of a comparison: one group per quantity, one bar per method.
#[derive(Debug, Clone)]
struct BarFigure {
    title: String,
    methods: Vec<String>,
    /// (panel title, unit, log scale, value per method)
    panels: Vec<(String, String, bool, Vec<f64>)>,
}

fn draw_bars<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, b: &BarFigure) -> Result<(), DrawError> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| DrawError(e.to_string());
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(&b.title, (SANS, 22)).map_err(e)?;
    let n = b.methods.len().max(1);
    for (area, (title, unit, log, values)) in
        root.split_evenly((1, b.panels.len().max(1))).iter().zip(&b.panels)
    {
        let top = values.iter().copied().fold(0.0_f64, f64::max).max(1e-9);
        let names = b.methods.clone();
        let fmt = move |x: &f64| {
            let i = x.floor() as usize;
            if (x - x.floor() - 0.5).abs() < 0.26 {
                names.get(i).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        let bar = |chart_values: &[f64]| -> Vec<(usize, f64)> {
            chart_values.iter().copied().enumerate().collect()
        };
        if *log {
            let mut chart = ChartBuilder::on(area)
                .caption(title, (SANS, 17))
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..n as f64, (0.5..top * 3.0).log_scale())
                .map_err(e)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(4 * n)
                .x_label_formatter(&fmt)
                .y_label_formatter(&tick)
                .y_desc(unit.as_str())
                .label_style((SANS, 13))
                .axis_desc_style((SANS, 14))
                .draw()
                .map_err(e)?;
            for (i, v) in bar(values) {
                let c = PALETTE[i % PALETTE.len()];
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(i as f64 + 0.2, 0.5), (i as f64 + 0.8, v.max(0.5))],
                        c.filled(),
                    )))
                    .map_err(e)?;
                chart
                    .draw_series(std::iter::once(Text::new(
                        format_value(v),
                        (i as f64 + 0.3, v.max(0.5) * 1.3),
                        (SANS, 13),
                    )))
                    .map_err(e)?;
            }
        } else {
            let mut chart = ChartBuilder::on(area)
                .caption(title, (SANS, 17))
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(70)
                .build_cartesian_2d(0.0..n as f64, 0.0..top * 1.2)
                .map_err(e)?;
            chart
                .configure_mesh()
                .disable_x_mesh()
                .x_labels(4 * n)
                .x_label_formatter(&fmt)
                // Counts: whole numbers only.
                .y_label_formatter(&|v: &f64| if v.fract() == 0.0 { tick(v) } else { String::new() })
                .y_desc(unit.as_str())
                .label_style((SANS, 13))
                .axis_desc_style((SANS, 14))
                .draw()
                .map_err(e)?;
            for (i, v) in bar(values) {
                let c = PALETTE[i % PALETTE.len()];
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(i as f64 + 0.2, 0.0), (i as f64 + 0.8, v)],
                        c.filled(),
                    )))
                    .map_err(e)?;
                chart
                    .draw_series(std::iter::once(Text::new(
                        format_value(v),
                        (i as f64 + 0.3, v + 0.04 * top),
                        (SANS, 13),
                    )))
                    .map_err(e)?;
            }
        }
    }
    root.present().map_err(e)
}

fn format_value(v: f64) -> String {
    if v.fract() == 0.0 || v >= 1000.0 {
        format!("{v:.0}")
    } else if v >= 10.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

fn bar_figure(c: &Comparison) -> BarFigure {
    let methods: Vec<String> = c.totals.iter().map(|t| t.method.as_str().to_string()).collect();
    let cases = c.totals.first().map_or(0, |t| t.cases);
    BarFigure {
        title: format!(
            "{}: collocation and the shooting baseline ({cases} case{})",
            c.name,
            if cases == 1 { "" } else { "s" }
        ),
        methods,
        panels: vec![
            ("Wall time".into(), "s".into(), true, c.totals.iter().map(|t| t.wall_time_s).collect()),
            (
                "Evaluations (NLP callbacks / simulations)".into(),
                "count".into(),
                true,
                c.totals.iter().map(|t| t.evaluations as f64).collect(),
            ),
            (
                "Verified feasible".into(),
                "cases".into(),
                false,
                c.totals.iter().map(|t| t.feasible as f64).collect(),
            ),
        ],
    }
}

/// Draws every figure a file gives into `out` (PNG and SVG each), named
/// after the file's stem; returns the files written.
pub fn plot(path: &Path, out: &Path) -> Result<Vec<PathBuf>, PlotError> {
    plot_as(path, out, &crate::io::file_stem(path, "figure"))
}

/// [`plot`] with the figures named `{stem}_descent`, `{stem}_map`, ...
pub fn plot_as(path: &Path, out: &Path, stem: &str) -> Result<Vec<PathBuf>, PlotError> {
    plot_with(path, out, stem, &[])
}

/// One figure a file gives: its name (`{stem}_descent`, ...), its size in
/// pixels and what it is made of.
#[derive(Debug, Clone)]
pub struct NamedFigure {
    /// The file name without extension.
    pub name: String,
    /// Width and height, px.
    pub size: (u32, u32),
    /// A one-line caption saying what the figure shows.
    pub caption: String,
    fig: Figure,
}

impl NamedFigure {
    /// The figure as an SVG document (text drawn as SVG text, no external
    /// references), for a page that inlines it.
    pub fn svg(&self) -> Result<String, PlotError> {
        register_font();
        let mut text = String::new();
        draw_figure(SVGBackend::with_string(&mut text, self.size).into_drawing_area(), &self.fig)
            .map_err(|e| PlotError::Draw { path: self.name.clone(), reason: e.0 })?;
        Ok(text)
    }

    /// Panels as one untitled figure in one column (a dispersion
    /// assessment's figures).
    pub fn grid(name: String, size: (u32, u32), caption: String, panels: Vec<Panel>) -> NamedFigure {
        named(name, size, caption, Figure::Grid { title: String::new(), panels, cols: 1 })
    }

    /// Writes it into `dir` as `NAME.png` and `NAME.svg`.
    pub fn write(self, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
        write_figure(&dir.join(&self.name), self.size, self.fig)
    }
}

fn named(name: String, size: (u32, u32), caption: String, fig: Figure) -> NamedFigure {
    NamedFigure { name, size, caption, fig }
}

/// [`plot_as`] with requirement curves drawn over a sweep summary's map.
fn plot_with(
    path: &Path,
    out: &Path,
    stem: &str,
    requirements: &[RequirementFile],
) -> Result<Vec<PathBuf>, PlotError> {
    let figures = figures_of(path, stem, requirements)?;
    crate::io::create_dir(out)?;
    let mut written = Vec::new();
    for f in figures {
        written.extend(f.write(out)?);
    }
    Ok(written)
}

/// Every figure of one file (a results file, a sweep summary, a requirement
/// file or a comparison), named after `stem`, with `requirements` drawn over
/// a summary's map; nothing is written.
pub fn figures_of(
    path: &Path,
    stem: &str,
    requirements: &[RequirementFile],
) -> Result<Vec<NamedFigure>, PlotError> {
    let text = crate::io::read_text(path)?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| FileError::format(path, "$", format!("not JSON: {e}")))?;
    let schema = crate::io::schema_of(&v).unwrap_or_default();
    let mut written = Vec::new();
    match schema.as_str() {
        RESULTS_SCHEMA => {
            let res = Results::read(path)?;
            written.extend(history::figures(&res, stem));
            if written.is_empty() {
                return Err(PlotError::Empty(path.display().to_string()));
            }
        }
        SUMMARY_SCHEMA => {
            let s = Summary::read(path)?;
            let with_curves = |mut m: MapFigure| {
                for r in requirements {
                    m.curves.extend(requirement_curves(r, &m.x_axis, &m.y_axis, m.panel_axis.as_deref()));
                }
                m
            };
            if let Some(panels) = trend_panels(&s) {
                let axis = s.axes.keys().next().cloned().unwrap_or_default();
                let title = format!("{}: the landing against {}", s.name, axis_label(&axis));
                let caption = format!("What binds along {}: each case's value and its limit.", axis_label(&axis));
                let fig = Figure::Grid { title, panels, cols: 2 };
                written.push(named(format!("{stem}_trend"), (1400, 900), caption, fig));
            }
            if let Some(pm) = probability::figure(&s, requirements) {
                let caption = "Probability of landing per case under dispersions, with its contours.".into();
                written.push(named(format!("{stem}_probability"), (1600, 660), caption, Figure::Probability(pm)));
            }
            if s.axes.len() > 1 {
                let m = with_curves(map_figure(&s, None));
                let default_x = field(&m.x_axis).to_string();
                let caption = "Feasibility of every case: the binding margin of a feasible case, the limits an infeasible one must move.".into();
                written.push(named(format!("{stem}_map"), (1800, 760), caption, Figure::Map(m)));
                // A requirement on another axis of the grid (XLD_min at fixed
                // wing areas) is drawn on the map turned to that axis.
                let mut others: Vec<&str> = Vec::new();
                for f in requirements.iter().filter_map(|r| r.param).map(|p| p.field()) {
                    let on_grid = s.axes.keys().any(|a| field(a) == f);
                    if on_grid && f != default_x && f != "mass_kg" && !others.contains(&f) {
                        others.push(f);
                    }
                }
                for f in others {
                    let mut m = with_curves(map_figure(&s, Some(f)));
                    // The dashed line marks the smallest feasible grid value,
                    // which is the requirement's side only for the wing area.
                    m.boundary.clear();
                    let caption = format!("The map turned to {} across.", axis_label(f));
                    written.push(named(format!("{stem}_map_{f}"), (1800, 760), caption, Figure::Map(m)));
                }
            }
        }
        REQUIREMENT_SCHEMA => {
            let r = RequirementFile::read(path)?;
            let caption = "The requirement solved directly at each grid point.".into();
            written.push(named(format!("{stem}_curves"), (1600, 660), caption, Figure::Map(requirement_figure(&r))));
        }
        COMPARISON_SCHEMA => {
            let c = Comparison::read(path)?;
            let caption = "Both methods judged by the same rules.".into();
            written.push(named(format!("{stem}_bars"), (1400, 520), caption, Figure::Bars(bar_figure(&c))));
        }
        other => {
            return Err(FileError::format(
                path,
                "$.schema",
                format!(
                    "expected a results file, a sweep summary, a requirement file or a comparison, found {other:?}"
                ),
            )
            .into())
        }
    }
    Ok(written)
}

/// Draws the figures of several files (requirement files also over the
/// map of every sweep summary among them). Each goes into `out`, or else into
/// a `figures` directory beside its file, named after the file; files of the
/// same name going into one directory (the two `summary.json` of a grid
/// comparison) are told apart by their directory's name, and a clash that
/// remains is refused before anything is drawn.
pub fn plot_files(files: &[PathBuf], out: Option<&Path>) -> Result<Vec<PathBuf>, PlotError> {
    let dir_of =
        |f: &Path| out.map(Path::to_path_buf).unwrap_or_else(|| crate::io::parent_dir(f).join("figures"));
    let plain: Vec<(PathBuf, String)> =
        files.iter().map(|f| (dir_of(f), crate::io::file_stem(f, "figure"))).collect();
    let mut targets: Vec<(PathBuf, String)> = Vec::new();
    for (f, t) in files.iter().zip(&plain) {
        let name = if plain.iter().filter(|o| *o == t).count() > 1 {
            let parent = f.parent().and_then(|p| p.file_name()).map(|s| s.to_string_lossy().into_owned());
            format!("{}_{}", parent.unwrap_or_default(), t.1)
        } else {
            t.1.clone()
        };
        let target = (t.0.clone(), name);
        if targets.contains(&target) {
            return Err(PlotError::Clash {
                file: f.display().to_string(),
                name: target.1,
                dir: target.0.display().to_string(),
            });
        }
        targets.push(target);
    }
    // Requirement files given beside a sweep summary are drawn over its map.
    let mut requirements = Vec::new();
    for f in files {
        let text = crate::io::read_text(f)?;
        let v: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| FileError::format(f, "$", format!("not JSON: {e}")))?;
        if crate::io::schema_of(&v).as_deref() == Some(REQUIREMENT_SCHEMA) {
            requirements.push(RequirementFile::read(f)?);
        }
    }
    let mut written = Vec::new();
    for (f, (dir, name)) in files.iter().zip(&targets) {
        written.extend(plot_with(f, dir, name, &requirements)?);
    }
    Ok(written)
}
