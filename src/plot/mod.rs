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
use crate::io::problem::{Limits, ProblemFile};
use crate::io::requirement::{RequirementFile, REQUIREMENT_SCHEMA};
use crate::io::results::{
    margin_scale, CaseStatus, IpoptCode, PhaseResult, Results, Status, Stop, Verdict, RESULTS_SCHEMA,
};
use crate::io::sweep::{CaseSummary, Summary, SUMMARY_SCHEMA};
use crate::io::FileError;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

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

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel) -> Result<(), DrawError> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| DrawError(e.to_string());
    let all = || p.series.iter().chain(&p.points);
    let (x0, x1) = range(all().flat_map(|s| s.x.iter().copied()).chain(p.events.iter().map(|l| l.0)));
    let (y0, y1) = range(all().flat_map(|s| s.y.iter().copied()).chain(p.limits.iter().map(|l| l.0)));
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (SANS, 17))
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
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(e)?;
    for (v, label) in &p.limits {
        chart
            .draw_series(DashedLineSeries::new([(x0, *v), (x1, *v)], 8, 5, LIMIT.stroke_width(1)))
            .map_err(e)?;
        chart
            .draw_series(std::iter::once(Text::new(
                label.clone(),
                (x0 + 0.01 * (x1 - x0), *v),
                (SANS, 12).into_font().color(&LIMIT),
            )))
            .map_err(e)?;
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
            .draw_series(std::iter::once(Text::new(
                label.clone(),
                (*v + 0.005 * (x1 - x0), y1 - 0.15 * (y1 - y0)),
                (SANS, 12).into_font().color(&LIMIT),
            )))
            .map_err(e)?;
    }
    for (k, s) in p.series.iter().enumerate() {
        let c = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(s.x.iter().copied().zip(s.y.iter().copied()), c.stroke_width(2)))
            .map_err(e)?
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], c.stroke_width(2)));
    }
    // The last set first, so that the first (what passed) is not hidden
    // under the others.
    for (k, s) in p.points.iter().enumerate().rev() {
        let c = POINTS[k % POINTS.len()];
        chart
            .draw_series(s.x.iter().zip(&s.y).map(|(x, y)| Circle::new((*x, *y), 2, c.mix(0.6).filled())))
            .map_err(e)?
            .label(s.label.clone())
            .legend(move |(x, y)| Circle::new((x + 9, y), 3, c.filled()));
    }
    if p.series.len() + p.points.len() > 1 {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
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

/// Writes a figure of `panels` on a grid of `cols` columns as `stem.png`
/// and `stem.svg`: for figures of other rooms' files (the dispersions').
pub fn write_panels(
    stem: &Path,
    size: (u32, u32),
    title: &str,
    panels: Vec<Panel>,
    cols: usize,
) -> Result<Vec<PathBuf>, PlotError> {
    write_figure(stem, size, Figure::Grid { title: title.into(), panels, cols })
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

fn get(ph: &[&PhaseResult], key: &str) -> Vec<f64> {
    ph.iter()
        .flat_map(|p| {
            let v = p.states.get(key).or_else(|| p.derived.get(key)).or_else(|| p.controls.get(key));
            v.cloned().unwrap_or_else(|| vec![0.0; p.t.len()])
        })
        .collect()
}

fn limits_of(res: &Results) -> Limits {
    serde_json::from_value::<ProblemFile>(res.problem.clone()).map(|p| p.limits).unwrap_or_default()
}

fn pair(r: impl Into<Option<[f64; 2]>>, what: &str) -> Vec<(f64, String)> {
    r.into().map_or_else(Vec::new, |r| vec![(r[0], format!("{what} min")), (r[1], format!("{what} max"))])
}

/// Panels of the descent (glide and flare), thesis Figures 5.5-5.13.
pub fn descent_panels(res: &Results) -> Option<Vec<Panel>> {
    let ph: Vec<&PhaseResult> =
        res.phases.iter().filter(|p| p.name == "glide" || p.name == "flare").collect();
    if ph.is_empty() {
        return None;
    }
    let l = limits_of(res);
    let t: Vec<f64> = ph.iter().flat_map(|p| p.t.iter().copied()).collect();
    let flare = res.phases.iter().find(|p| p.name == "flare").and_then(|p| p.t.first().copied());
    let events: Vec<(f64, String)> = flare.map(|f| vec![(f, "flare".to_string())]).unwrap_or_default();
    let time = "time, s";
    let mk = |title: &str, y: &str, s: Vec<Series>, limits: Vec<(f64, String)>| Panel {
        title: title.into(),
        x_label: time.into(),
        y_label: y.into(),
        series: s,
        limits,
        events: events.clone(),
        points: Vec::new(),
    };
    let td = &l.touchdown;
    let mut alpha = vec![series("alpha", &t, &get(&ph, "alpha_deg"))];
    if let Some(sh) = &res.shooting {
        if sh.alpha_command_deg.len() == t.len() {
            alpha.push(series("alpha_id(z), PID command", &t, &sh.alpha_command_deg));
        }
        alpha.push(series("guidance profile (point mass)", &sh.guidance.t, &sh.guidance.alpha_deg));
    }
    let mut gamma_limits = Vec::new();
    if let Some(g0) = res.parameters.get("gamma0_deg") {
        gamma_limits.push((*g0, "gamma0".to_string()));
    }
    Some(vec![
        mk("Altitude of the CG", "z, m", vec![series("z", &t, &get(&ph, "z_m"))], vec![]),
        mk(
            "Velocity",
            "m/s",
            vec![series("vx", &t, &get(&ph, "vx_mps")), series("vz", &t, &get(&ph, "vz_mps"))],
            vec![(td.vx_max_mps, "touchdown vx max".into())],
        ),
        mk(
            "Pitch attitude",
            "theta, deg",
            vec![series("theta", &t, &get(&ph, "theta_deg"))],
            pair(td.theta_range_deg, "touchdown theta"),
        ),
        mk("Angle of attack", "alpha, deg", alpha, pair(l.alpha_deg, "alpha")),
        mk(
            "Flight-path angle",
            "gamma, deg",
            vec![series("gamma", &t, &get(&ph, "gamma_deg"))],
            gamma_limits,
        ),
        mk(
            "Pitch rate",
            "q, deg/s",
            vec![series("q", &t, &get(&ph, "q_degps"))],
            vec![(-l.q_max_degps, "q min".into()), (l.q_max_degps, "q max".into())],
        ),
        mk(
            "Body flap",
            "deg",
            vec![series("body flap", &t, &get(&ph, "bodyflap_deg"))],
            pair(l.bodyflap_range_deg, "body flap"),
        ),
        mk(
            "Elevon",
            "deg",
            vec![series("elevon", &t, &get(&ph, "elevon_deg"))],
            pair(l.elevon_range_deg, "elevon"),
        ),
        mk(
            "Load factor and Mach",
            "-",
            vec![series("nz", &t, &get(&ph, "nz")), series("Mach", &t, &get(&ph, "mach"))],
            vec![(l.nz_max, "nz max".into()), (l.mach_max, "Mach max".into())],
        ),
    ])
}

/// Panels of the landing (derotation and braking), thesis Figures 5.14-5.19.
pub fn landing_panels(res: &Results) -> Option<Vec<Panel>> {
    let ph: Vec<&PhaseResult> =
        res.phases.iter().filter(|p| p.name == "derotation" || p.name == "braking").collect();
    let t0 = ph.first()?.t.first().copied()?;
    let l = limits_of(res);
    let t: Vec<f64> = ph.iter().flat_map(|p| p.t.iter().map(|t| t - t0)).collect();
    let nose = res.phases.iter().find(|p| p.name == "braking").and_then(|p| p.t.first()).map(|b| b - t0);
    let events: Vec<(f64, String)> =
        nose.map(|n| vec![(n, "nose gear down".to_string())]).unwrap_or_default();
    let mk = |title: &str, y: &str, key: &str, limits: Vec<(f64, String)>| Panel {
        title: title.into(),
        x_label: "time from touchdown, s".into(),
        y_label: y.into(),
        series: vec![series(key, &t, &get(&ph, key))],
        limits,
        events: events.clone(),
        points: Vec::new(),
    };
    let nq = l.nose_contact_q_max_degps;
    Some(vec![
        mk(
            "Distance from touchdown",
            "x, m",
            "x_m",
            vec![(l.stop_distance_max_m, "stop distance max".into())],
        ),
        mk("Speed", "vx, m/s", "vx_mps", vec![(l.stop_speed_mps, "stop speed".into())]),
        mk("Pitch attitude", "theta, deg", "theta_deg", vec![]),
        mk("Pitch rate", "q, deg/s", "q_degps", vec![(-nq, "nose-contact q limit".into())]),
        mk("Body flap", "deg", "bodyflap_deg", pair(l.bodyflap_range_deg, "body flap")),
        mk("Elevon", "deg", "elevon_deg", pair(l.elevon_range_deg, "elevon")),
    ])
}

/// The feasibility map of a sweep summary.
#[derive(Debug, Clone)]
struct MapFigure {
    title: String,
    x_axis: String,
    y_axis: String,
    panel_axis: Option<String>,
    panel_values: Vec<f64>,
    /// (panel value, x, y, verdict, label)
    points: Vec<(f64, f64, f64, Verdict, String)>,
    /// (panel value, [(x_min_feasible, y)])
    boundary: Vec<(f64, Vec<(f64, f64)>)>,
    /// Requirement curves solved directly.
    curves: Vec<Curve>,
}

/// A requirement curve in one panel: (panel value, [(x, y)] along y, the
/// points at the searched range's end).
type Curve = (f64, Vec<(f64, f64)>, Vec<(f64, f64)>);

fn short_margin(name: &str) -> String {
    name.replace("touchdown_", "td ")
        .replace("_max", "")
        .replace("_min", "")
        .replace("_mps", "")
        .replace("_degps", "")
        .replace("_deg", "")
        .replace("_m", "")
        .replace("_n", "")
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
            let label = match c.verdict {
                Verdict::Feasible => c.binding.as_ref().map(|(k, _)| short_margin(k)).unwrap_or_default(),
                // The limits that must move, largest relative move first.
                Verdict::Infeasible => {
                    let mut v = c.violations.clone();
                    v.sort_by(|a, b| {
                        (b.amount / margin_scale(&b.limit)).total_cmp(&(a.amount / margin_scale(&a.limit)))
                    });
                    v.iter()
                        .take(2)
                        .map(|x| {
                            format!(
                                "{} +{}{}",
                                short_margin(&x.limit),
                                format_value(x.amount),
                                unit_suffix(&x.unit)
                            )
                        })
                        .collect::<Vec<_>>()
                        .join("; ")
                }
                Verdict::Undecided if c.status.status().is_some_and(Status::is_success) => {
                    "not verified".into()
                }
                Verdict::Undecided => short_status(&c.status),
            };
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
    }
}

/// A one-axis sweep's landing against its axis: the stopping distance and
/// the touchdown ground speed of every case that reached the runway, with
/// the limits (read back from a case's value and signed margin). `None`
/// for grids of more axes, which the map shows.
fn trend_panels(s: &Summary) -> Option<Vec<Panel>> {
    if s.axes.len() != 1 {
        return None;
    }
    let axis = s.axes.keys().next()?;
    let mut cases: Vec<&CaseSummary> = s.cases.iter().filter(|c| c.config.contains_key(axis)).collect();
    cases.sort_by(|a, b| a.config[axis].total_cmp(&b.config[axis]));
    let panel = |title: &str, y_label: &str, value: &dyn Fn(&CaseSummary) -> Option<f64>, margin: &str| {
        // Landings and nearest landings apart: an infeasible case's values
        // are those of the nearest landing found, which no limit allows.
        let (mut ok, mut near) = ((Vec::new(), Vec::new()), (Vec::new(), Vec::new()));
        let mut limit = None;
        for c in &cases {
            let Some(v) = value(c) else { continue };
            let to = if c.verdict == Verdict::Feasible { &mut ok } else { &mut near };
            to.0.push(c.config[axis]);
            to.1.push(v);
            if let (None, Some(m)) = (limit, c.margins.get(margin)) {
                limit = Some(v + m);
            }
        }
        let title = format!("{title}: {} cases, {} verified feasible", ok.0.len() + near.0.len(), ok.0.len());
        let mut series = vec![Series { label: "verified feasible".into(), x: ok.0, y: ok.1 }];
        if !near.0.is_empty() {
            series.push(Series { label: "infeasible: nearest landing found".into(), x: near.0, y: near.1 });
        }
        Panel {
            title,
            x_label: axis_label(axis),
            y_label: y_label.into(),
            series,
            limits: limit.map(|l| vec![(l, "limit".to_string())]).unwrap_or_default(),
            events: Vec::new(),
            points: Vec::new(),
        }
    };
    Some(vec![
        panel("Stopping distance after touchdown", "distance, m", &|c| c.stop_distance_m, "stop_distance_m"),
        panel(
            "Touchdown ground speed",
            "vx, m/s",
            &|c| c.touchdown.as_ref().map(|t| t.vx_mps),
            "touchdown_vx_max_mps",
        ),
    ])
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
    let mut curves: Vec<Curve> = Vec::new();
    for p in r.points.iter().filter(|p| p.verdict == Verdict::Feasible) {
        let (Some(x), Some(&y)) = (p.value, p.at.get(field(y_axis))) else { continue };
        let pv = panel_axis.and_then(|a| p.at.get(field(a)).copied()).unwrap_or(0.0);
        let i = match curves.iter().position(|c| c.0 == pv) {
            Some(i) => i,
            None => {
                curves.push((pv, Vec::new(), Vec::new()));
                curves.len() - 1
            }
        };
        curves[i].1.push((x, y));
        if p.at_range_end {
            curves[i].2.push((x, y));
        }
    }
    for c in &mut curves {
        c.1.sort_by(|a, b| a.1.total_cmp(&b.1));
    }
    curves
}

/// A requirement file drawn alone: its curves on the axes of the thesis
/// map (the parameter across, mass up, the remaining axis in panels).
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
    MapFigure {
        title: format!(
            "{}: {} {} solved directly ({decided} of {} points)",
            r.name,
            if r.maximize { "largest" } else { "smallest" },
            axis_label(&x_axis),
            r.points.len()
        ),
        curves: requirement_curves(r, &x_axis, &y_axis, panel_axis.as_deref()),
        x_axis,
        y_axis,
        panel_axis,
        panel_values,
        points: Vec::new(),
        boundary: Vec::new(),
    }
}

fn axis_label(name: &str) -> String {
    match name.rsplit('.').next().unwrap_or(name) {
        "mass_kg" => "mass, kg".into(),
        "wing_area_m2" => "wing area, m^2".into(),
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
    grid: bool,
) -> Result<
    ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    DrawError,
> {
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
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .label_style((SANS, 13))
        .axis_desc_style((SANS, 14))
        .light_line_style(RGBColor(235, 235, 235));
    if !grid {
        mesh.disable_mesh();
    }
    mesh.draw().map_err(e)?;
    Ok(chart)
}

fn draw_map<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, m: &MapFigure) -> Result<(), DrawError> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| DrawError(e.to_string());
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(&m.title, (SANS, 22)).map_err(e)?;
    let (body, legend) = root.split_vertically(root.dim_in_pixel().1 as i32 - 40);
    let curve_points = || m.curves.iter().flat_map(|c| c.1.iter().copied());
    let (x0, x1) = range(m.points.iter().map(|p| p.1).chain(curve_points().map(|p| p.0)));
    let (y0, y1) = range(m.points.iter().map(|p| p.2).chain(curve_points().map(|p| p.1)));
    let (x0, x1) = (x0 - 0.12 * (x1 - x0), x1 + 0.2 * (x1 - x0));
    let (y0, y1) = (y0 - 0.08 * (y1 - y0), y1 + 0.08 * (y1 - y0));
    let green = RGBColor(44, 160, 44);
    let red = RGBColor(214, 39, 40);
    let grey = RGBColor(150, 150, 150);
    for (area, &pv) in body.split_evenly((1, m.panel_values.len().max(1))).iter().zip(&m.panel_values) {
        let title = m.panel_axis.as_ref().map_or(String::new(), |a| format!("{} = {pv}", axis_label(a)));
        let mut chart = map_panel(area, title, (x0, x1), (y0, y1), (&m.x_axis, &m.y_axis), true)?;
        if let Some((_, line)) = m.boundary.iter().find(|b| b.0 == pv) {
            if line.len() > 1 {
                chart
                    .draw_series(DashedLineSeries::new(line.clone(), 8, 5, LIMIT.stroke_width(2)))
                    .map_err(e)?;
            }
        }
        for (_, line, ends) in m.curves.iter().filter(|c| c.0 == pv) {
            chart.draw_series(LineSeries::new(line.clone(), CURVE.stroke_width(3))).map_err(e)?;
            chart
                .draw_series(line.iter().map(|&(x, y)| Circle::new((x, y), 4, CURVE.filled())))
                .map_err(e)?;
            // At the searched range's end the requirement is there or beyond.
            chart
                .draw_series(ends.iter().map(|&(x, y)| Circle::new((x, y), 8, CURVE.stroke_width(2))))
                .map_err(e)?;
        }
        for p in m.points.iter().filter(|p| p.0 == pv) {
            let c = match p.3 {
                Verdict::Feasible => green,
                Verdict::Infeasible => red,
                Verdict::Undecided => grey,
            };
            chart.draw_series(std::iter::once(Circle::new((p.1, p.2), 9, c.filled()))).map_err(e)?;
            // One line per part (status, binding margin): a grid's columns
            // leave room for short lines only.
            for (k, part) in p.4.split("; ").enumerate() {
                let y = p.2 + (0.025 - 0.03 * k as f64) * (y1 - y0);
                chart
                    .draw_series(std::iter::once(Text::new(
                        part.to_string(),
                        (p.1 + 0.035 * (x1 - x0), y),
                        (SANS, 11),
                    )))
                    .map_err(e)?;
            }
        }
    }
    let mut items = vec![
        (green, "feasible (binding margin)"),
        (red, "infeasible (limit to move, by how much)"),
        (grey, "undecided (why)"),
    ];
    if m.boundary.iter().any(|b| b.1.len() > 1) {
        items.push((LIMIT, "dashed: smallest feasible grid point"));
    }
    if m.points.is_empty() {
        items.clear();
    }
    if !m.curves.is_empty() {
        items.push((CURVE, "solid: requirement solved (ring: range end)"));
    }
    let w = legend.dim_in_pixel().0 as i32 / items.len().max(1) as i32;
    for (k, (c, text)) in items.iter().enumerate() {
        let x = 20 + k as i32 * w;
        if *c == LIMIT || *c == CURVE {
            legend.draw(&PathElement::new([(x - 8, 18), (x + 8, 18)], c.stroke_width(2))).map_err(e)?;
        } else {
            legend.draw(&Circle::new((x, 18), 7, c.filled())).map_err(e)?;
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

/// [`plot_as`] with requirement curves drawn over a sweep summary's map.
fn plot_with(
    path: &Path,
    out: &Path,
    stem: &str,
    requirements: &[RequirementFile],
) -> Result<Vec<PathBuf>, PlotError> {
    let text = crate::io::read_text(path)?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| FileError::format(path, "$", format!("not JSON: {e}")))?;
    let schema = crate::io::schema_of(&v).unwrap_or_default();
    crate::io::create_dir(out)?;
    let mut written = Vec::new();
    match schema.as_str() {
        RESULTS_SCHEMA => {
            let res = Results::read(path)?;
            let who = format!(
                "{} ({}, {})",
                res.name,
                res.method.as_str(),
                if res.feasible { "verified feasible" } else { "not verified" }
            );
            if let Some(p) = descent_panels(&res) {
                let fig = Figure::Grid { title: format!("Descent: {who}"), panels: p, cols: 3 };
                written.extend(write_figure(&out.join(format!("{stem}_descent")), (1500, 1150), fig)?);
            }
            if let Some(p) = landing_panels(&res) {
                let fig = Figure::Grid { title: format!("Landing: {who}"), panels: p, cols: 3 };
                written.extend(write_figure(&out.join(format!("{stem}_landing")), (1500, 800), fig)?);
            }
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
                let fig = Figure::Grid { title, panels, cols: 2 };
                written.extend(write_figure(&out.join(format!("{stem}_trend")), (1400, 560), fig)?);
            }
            if let Some(pm) = probability::figure(&s, requirements) {
                written.extend(write_figure(
                    &out.join(format!("{stem}_probability")),
                    (1600, 660),
                    Figure::Probability(pm),
                )?);
            }
            let m = with_curves(map_figure(&s, None));
            let default_x = field(&m.x_axis).to_string();
            written.extend(write_figure(&out.join(format!("{stem}_map")), (1600, 620), Figure::Map(m))?);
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
                written.extend(write_figure(
                    &out.join(format!("{stem}_map_{f}")),
                    (1600, 620),
                    Figure::Map(m),
                )?);
            }
        }
        REQUIREMENT_SCHEMA => {
            let r = RequirementFile::read(path)?;
            written.extend(write_figure(
                &out.join(format!("{stem}_curves")),
                (1600, 620),
                Figure::Map(requirement_figure(&r)),
            )?);
        }
        COMPARISON_SCHEMA => {
            let c = Comparison::read(path)?;
            written.extend(write_figure(
                &out.join(format!("{stem}_bars")),
                (1400, 520),
                Figure::Bars(bar_figure(&c)),
            )?);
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
