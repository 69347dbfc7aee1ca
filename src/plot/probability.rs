//! The probability map of a sweep whose cases were flown under
//! dispersions: each case a cell coloured by its estimated probability of
//! landing, the contours P = 0.5, 0.9 and 0.99 over the grid (marching
//! squares, linear along each cell edge), and the nominal and robust
//! requirement curves of requirement files drawn over it.

use super::{axis_label, field, map_panel, DrawError, SANS};
use crate::io::requirement::{RequirementFile, RobustVerdict};
use crate::io::sweep::Summary;
use plotters::coord::Shift;
use plotters::prelude::*;

/// The contour levels drawn, with their line widths.
pub const LEVELS: [(f64, u32); 3] = [(0.5, 1), (0.9, 2), (0.99, 4)];

/// A panel's requirement curves: (panel value, nominal, robust), each
/// `(x, y)` ordered along y.
type PanelCurves = (f64, Vec<(f64, f64)>, Vec<(f64, f64)>);

/// A case's cell: (panel value, x, y, estimate (none without flights),
/// samples, what the cell says without an estimate).
type Cell = (f64, f64, f64, Option<f64>, u64, String);

/// A probability map's content.
#[derive(Debug, Clone)]
pub struct ProbabilityFigure {
    pub(super) title: String,
    pub(super) x_axis: String,
    pub(super) y_axis: String,
    pub(super) panel_axis: Option<String>,
    pub(super) panel_values: Vec<f64>,
    /// The grid's values along x and y.
    pub(super) xs: Vec<f64>,
    pub(super) ys: Vec<f64>,
    /// (panel value, x, y, estimate: none without flights, samples, why
    /// none).
    pub(super) cells: Vec<Cell>,
    /// The nominal and robust curves of requirement files.
    pub(super) curves: Vec<PanelCurves>,
    /// Each requirement file's probability, and whether any of its robust
    /// values was reached (for the legend).
    pub(super) robust_p: Vec<(f64, bool)>,
}

/// The figure of `s`, or `None` when no case carries a probability.
pub fn figure(s: &Summary, requirements: &[RequirementFile]) -> Option<ProbabilityFigure> {
    if s.cases.iter().all(|c| c.dispersions.is_none()) {
        return None;
    }
    let names: Vec<String> = s.axes.keys().cloned().collect();
    let find = |k: &str| names.iter().find(|n| field(n) == k).cloned();
    let y_axis = find("mass_kg").or_else(|| names.first().cloned())?;
    // A map needs two axes: a one-axis sweep's probabilities are in its summary.
    let x_axis = find("wing_area_m2")
        .filter(|x| *x != y_axis)
        .or_else(|| names.iter().find(|n| **n != y_axis).cloned())?;
    let panel_axis = names.iter().find(|n| **n != x_axis && **n != y_axis).cloned();
    let panel_values = panel_axis.as_ref().and_then(|a| s.axes.get(a).cloned()).unwrap_or_else(|| vec![0.0]);
    let val = |c: &crate::io::sweep::CaseSummary, k: &str| c.config.get(k).copied().unwrap_or(0.0);
    let cells = s
        .cases
        .iter()
        .map(|c| {
            let pv = panel_axis.as_ref().map_or(0.0, |a| val(c, a));
            let d = c.dispersions.as_ref();
            // Without flights: the nominal case does not land, or its plan
            // (with the margins) does not.
            let why = match d {
                Some(d) if d.notes.iter().any(|n| n.starts_with("the nominal case")) => "infeasible",
                Some(d) if d.estimate.is_none() => "no plan",
                Some(_) => "",
                None => "not flown",
            };
            (
                pv,
                val(c, &x_axis),
                val(c, &y_axis),
                d.and_then(|d| d.estimate),
                d.map_or(0, |d| d.samples),
                why.to_string(),
            )
        })
        .collect::<Vec<_>>();
    let samples: Vec<u64> = cells.iter().map(|c| c.4).filter(|&n| n > 0).collect();
    let n = match (samples.iter().min(), samples.iter().max()) {
        (Some(a), Some(b)) if a == b => format!("{a} flights per case"),
        (Some(a), Some(b)) => format!("{a}-{b} flights per case"),
        _ => "no flights".into(),
    };
    let mut curves = Vec::new();
    let mut robust_p = Vec::new();
    for r in requirements.iter().filter(|r| r.param.map(|p| p.field()) == Some(field(&x_axis))) {
        for pv in &panel_values {
            let on = |p: &&crate::io::requirement::RequirementPoint| {
                panel_axis.as_ref().is_none_or(|a| p.at.get(field(a)) == Some(pv))
            };
            let y_of = |p: &crate::io::requirement::RequirementPoint| p.at.get(field(&y_axis)).copied();
            let mut nominal: Vec<(f64, f64)> = r
                .points
                .iter()
                .filter(on)
                .filter(|p| p.verdict == crate::io::results::Verdict::Feasible)
                .filter_map(|p| Some((p.value?, y_of(p)?)))
                .collect();
            let mut robust: Vec<(f64, f64)> = r
                .points
                .iter()
                .filter(on)
                .filter_map(|p| {
                    let rp = p.robust.as_ref().filter(|rp| rp.verdict == RobustVerdict::Reached)?;
                    Some((rp.value?, y_of(p)?))
                })
                .collect();
            nominal.sort_by(|a, b| a.1.total_cmp(&b.1));
            robust.sort_by(|a, b| a.1.total_cmp(&b.1));
            if !nominal.is_empty() || !robust.is_empty() {
                curves.push((*pv, nominal, robust));
            }
        }
        if let Some(s) = r.robust {
            let reached = r
                .points
                .iter()
                .any(|p| p.robust.as_ref().is_some_and(|rp| rp.verdict == RobustVerdict::Reached));
            robust_p.push((s.probability, reached));
        }
    }
    Some(ProbabilityFigure {
        title: format!("{}: probability of landing under dispersions (fly mode, {n})", s.name),
        xs: s.axes.get(&x_axis).cloned().unwrap_or_default(),
        ys: s.axes.get(&y_axis).cloned().unwrap_or_default(),
        x_axis,
        y_axis,
        panel_axis,
        panel_values,
        cells,
        curves,
        robust_p,
    })
}

/// The colour of probability `p`: red at 0 through yellow at 0.5 to green
/// at 1.
pub fn colour(p: f64) -> RGBColor {
    let p = p.clamp(0.0, 1.0);
    let lerp = |a: u8, b: u8, t: f64| (f64::from(a) + (f64::from(b) - f64::from(a)) * t).round() as u8;
    let (a, b, t) = if p < 0.5 {
        ((215, 48, 39), (254, 224, 139), p / 0.5)
    } else {
        ((254, 224, 139), (26, 152, 80), (p - 0.5) / 0.5)
    };
    RGBColor(lerp(a.0, b.0, t), lerp(a.1, b.1, t), lerp(a.2, b.2, t))
}

/// The segments of the contour `level` of `z` on the grid `xs` x `ys`
/// (`z[j][i]` at `(xs[i], ys[j])`; a missing value counts as 0: no plan,
/// no landing). Marching squares, the crossing on each edge linear in `z`;
/// a saddle cell is split by its centre's mean.
pub fn contour(xs: &[f64], ys: &[f64], z: &[Vec<f64>], level: f64) -> Vec<[(f64, f64); 2]> {
    let mut out = Vec::new();
    let cross = |(x0, y0, z0): (f64, f64, f64), (x1, y1, z1): (f64, f64, f64)| {
        let t = if z1 == z0 { 0.5 } else { (level - z0) / (z1 - z0) };
        (x0 + t * (x1 - x0), y0 + t * (y1 - y0))
    };
    for j in 0..ys.len().saturating_sub(1) {
        for i in 0..xs.len().saturating_sub(1) {
            // Corners counter-clockwise from the lower left.
            let c = [
                (xs[i], ys[j], z[j][i]),
                (xs[i + 1], ys[j], z[j][i + 1]),
                (xs[i + 1], ys[j + 1], z[j + 1][i + 1]),
                (xs[i], ys[j + 1], z[j + 1][i]),
            ];
            // The edges the level crosses (one corner at or above, the other below).
            let above = |k: usize| c[k].2 >= level;
            let crossed: Vec<(f64, f64)> = (0..4)
                .filter(|&k| above(k) != above((k + 1) % 4))
                .map(|k| cross(c[k], c[(k + 1) % 4]))
                .collect();
            match crossed.len() {
                2 => out.push([crossed[0], crossed[1]]),
                4 => {
                    // A saddle: the centre's mean says which pairs join.
                    let centre = c.iter().map(|k| k.2).sum::<f64>() / 4.0;
                    if (centre >= level) == above(0) {
                        out.push([crossed[0], crossed[3]]);
                        out.push([crossed[1], crossed[2]]);
                    } else {
                        out.push([crossed[0], crossed[1]]);
                        out.push([crossed[2], crossed[3]]);
                    }
                }
                _ => {}
            }
        }
    }
    out
}

/// Half the distance to the neighbours of `v` in the sorted `values`
/// (the cell's extent on each side).
fn half_widths(values: &[f64], v: f64) -> (f64, f64) {
    let i = values.iter().position(|&x| x == v).unwrap_or(0);
    let step = |a: usize, b: usize| (values[b] - values[a]).abs() / 2.0;
    let n = values.len();
    let lo = if i > 0 {
        step(i - 1, i)
    } else if n > 1 {
        step(0, 1)
    } else {
        v.abs() * 0.1 + 1.0
    };
    let hi = if i + 1 < n {
        step(i, i + 1)
    } else if n > 1 {
        step(n - 2, n - 1)
    } else {
        v.abs() * 0.1 + 1.0
    };
    (lo, hi)
}

/// Draws the figure.
pub fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    m: &ProbabilityFigure,
) -> Result<(), DrawError> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| DrawError(e.to_string());
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(&m.title, (SANS, 22)).map_err(e)?;
    let (body, legend) = root.split_vertically(root.dim_in_pixel().1 as i32 - 70);
    let mut xs = m.xs.clone();
    let mut ys = m.ys.clone();
    xs.sort_by(f64::total_cmp);
    ys.sort_by(f64::total_cmp);
    let extent = |v: &[f64]| {
        let (a, b) = (v.first().copied().unwrap_or(0.0), v.last().copied().unwrap_or(1.0));
        let (l, _) = half_widths(v, a);
        let (_, h) = half_widths(v, b);
        (a - l, b + h)
    };
    let curve_x = m.curves.iter().flat_map(|c| c.1.iter().chain(&c.2)).map(|p| p.0);
    let (mut x0, mut x1) = extent(&xs);
    for x in curve_x {
        x0 = x0.min(x - 5.0);
        x1 = x1.max(x + 5.0);
    }
    let (y0, y1) = extent(&ys);
    let nominal = RGBColor(31, 80, 180);
    let robust = RGBColor(150, 30, 150);
    for (area, &pv) in body.split_evenly((1, m.panel_values.len().max(1))).iter().zip(&m.panel_values) {
        let title = m.panel_axis.as_ref().map_or(String::new(), |a| format!("{} = {pv}", axis_label(a)));
        let mut chart = map_panel(area, title, (x0, x1), (y0, y1), (&m.x_axis, &m.y_axis), None)?;
        let mut z = vec![vec![0.0; xs.len()]; ys.len()];
        for c in m.cells.iter().filter(|c| c.0 == pv) {
            let (xl, xh) = half_widths(&xs, c.1);
            let (yl, yh) = half_widths(&ys, c.2);
            let fill = c.3.map_or(RGBColor(200, 200, 200), colour);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(c.1 - xl, c.2 - yl), (c.1 + xh, c.2 + yh)],
                    fill.filled(),
                )))
                .map_err(e)?;
            let label = c.3.map_or(c.5.clone(), |p| format!("{p:.2}"));
            chart
                .draw_series(std::iter::once(Text::new(label, (c.1 - 0.45 * xl, c.2), (SANS, 13))))
                .map_err(e)?;
            if let (Some(i), Some(j)) = (xs.iter().position(|&x| x == c.1), ys.iter().position(|&y| y == c.2))
            {
                z[j][i] = c.3.unwrap_or(0.0);
            }
        }
        for (level, width) in LEVELS {
            for seg in contour(&xs, &ys, &z, level) {
                chart.draw_series(LineSeries::new(seg, BLACK.stroke_width(width))).map_err(e)?;
            }
        }
        for (_, nom, rob) in m.curves.iter().filter(|c| c.0 == pv) {
            if !nom.is_empty() {
                chart.draw_series(LineSeries::new(nom.clone(), nominal.stroke_width(3))).map_err(e)?;
                chart.draw_series(nom.iter().map(|&p| Circle::new(p, 4, nominal.filled()))).map_err(e)?;
            }
            if !rob.is_empty() {
                chart
                    .draw_series(DashedLineSeries::new(rob.clone(), 10, 6, robust.stroke_width(3)))
                    .map_err(e)?;
                chart.draw_series(rob.iter().map(|&p| Circle::new(p, 5, robust.filled()))).map_err(e)?;
            }
        }
    }
    // The colour scale, then the lines.
    let w = legend.dim_in_pixel().0 as i32;
    let (bx, bw) = (20, (w / 3).max(100));
    for k in 0..bw {
        let c = colour(f64::from(k) / f64::from(bw - 1));
        legend.draw(&Rectangle::new([(bx + k, 8), (bx + k + 1, 28)], c.filled())).map_err(e)?;
    }
    for (p, text) in [(0.0, "0"), (0.5, "0.5"), (0.9, "0.9"), (1.0, "1")] {
        let x = bx + (p * f64::from(bw - 1)) as i32;
        legend.draw(&PathElement::new([(x, 28), (x, 34)], BLACK)).map_err(e)?;
        legend.draw(&Text::new(text, (x - 6, 38), (SANS, 12))).map_err(e)?;
    }
    legend
        .draw(&Text::new(
            "estimated P(land); grey: no flight (nominal infeasible, or no plan within the margins; 0 for the contours)",
            (bx, 54),
            (SANS, 13),
        ))
        .map_err(e)?;
    let mut x = bx + bw + 30;
    for (level, width) in LEVELS {
        legend.draw(&PathElement::new([(x, 18), (x + 24, 18)], BLACK.stroke_width(width))).map_err(e)?;
        legend.draw(&Text::new(format!("P = {level}"), (x + 30, 10), (SANS, 14))).map_err(e)?;
        x += 110;
    }
    legend.draw(&PathElement::new([(x, 18), (x + 24, 18)], nominal.stroke_width(3))).map_err(e)?;
    legend.draw(&Text::new("nominal requirement", (x + 30, 10), (SANS, 14))).map_err(e)?;
    x += 190;
    let said: Vec<String> = m
        .robust_p
        .iter()
        .map(|&(p, reached)| if reached { format!("P >= {p}") } else { format!("P >= {p} not reached") })
        .collect();
    let rp = if said.is_empty() {
        "robust requirement".to_string()
    } else {
        format!("robust: {}", said.join("; "))
    };
    legend.draw(&PathElement::new([(x, 18), (x + 24, 18)], robust.stroke_width(3))).map_err(e)?;
    legend.draw(&Text::new(rp, (x + 30, 10), (SANS, 14))).map_err(e)?;
    root.present().map_err(e)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_plane_gives_its_straight_contour() {
        // z = x / 10 on x in {0, 10, 20}: the 0.5 contour is x = 5 at
        // every y, by hand.
        let xs = [0.0, 10.0, 20.0];
        let ys = [0.0, 1.0, 2.0];
        let z: Vec<Vec<f64>> = ys.iter().map(|_| xs.iter().map(|x| x / 20.0).collect()).collect();
        let segs = contour(&xs, &ys, &z, 0.25);
        assert_eq!(segs.len(), 2);
        for s in &segs {
            for p in s {
                assert!((p.0 - 5.0).abs() < 1e-12, "{segs:?}");
            }
        }
        // A level outside the values crosses nothing.
        assert!(contour(&xs, &ys, &z, 2.0).is_empty());
    }

    #[test]
    fn the_scale_runs_red_to_yellow_to_green() {
        assert_eq!(colour(0.0), RGBColor(215, 48, 39));
        assert_eq!(colour(0.5), RGBColor(254, 224, 139));
        assert_eq!(colour(1.0), RGBColor(26, 152, 80));
        assert_eq!(colour(2.0), colour(1.0));
    }
}
