//! The mesh-refinement history of a results file: per pass (numbered
//! across the solve's NLPs, each NLP shaded), the intervals of each phase,
//! the largest scaled local error against the verification's tolerance
//! and the dense violation, on a log scale (`log10`), and IPOPT's
//! iterations.

use super::{series, Figure, Panel, Series, Shade, Span};
use crate::io::results::{MeshPass, Results};

/// `log10` of a positive number, at least -12 (a zero, exact, shows
/// there).
fn lg(v: f64) -> f64 {
    if v > 0.0 {
        v.log10().max(-12.0)
    } else {
        -12.0
    }
}

/// The figure, or `None` for a file without a mesh history.
pub(super) fn figure(res: &Results) -> Option<Figure> {
    let h = &res.mesh_history;
    if h.is_empty() {
        return None;
    }
    let x: Vec<f64> = (1..=h.len()).map(|i| i as f64).collect();
    // One shade per NLP: consecutive passes of one stage and flight.
    let name = |p: &MeshPass| MeshPass::name(p.stage, &p.intervals, p.elastic);
    let mut shades: Vec<Shade> = Vec::new();
    for (i, p) in h.iter().enumerate() {
        let n = name(p);
        let at = [i as f64 + 0.5, i as f64 + 1.5];
        match shades.last_mut() {
            Some(s) if s.label == n => s.x[1] = at[1],
            _ => shades.push(Shade { x: at, label: n }),
        }
    }
    let mut phases: Vec<String> = Vec::new();
    for p in h {
        for k in p.intervals.keys() {
            if !phases.contains(k) {
                phases.push(k.clone());
            }
        }
    }
    let intervals: Vec<Series> = phases
        .iter()
        .map(|ph| {
            let (xs, ys): (Vec<f64>, Vec<f64>) =
                h.iter().zip(&x).filter_map(|(p, x)| p.intervals.get(ph).map(|n| (*x, *n as f64))).unzip();
            series(ph, &xs, &ys)
        })
        .collect();
    let local: Vec<f64> = h.iter().map(|p| lg(p.max_local_error)).collect();
    let dense: Vec<f64> = h.iter().map(|p| lg(p.dense_violation)).collect();
    let iterations: Vec<f64> = h.iter().map(|p| p.iterations as f64).collect();
    let xr = [0.5, h.len() as f64 + 0.5];
    let mut errors = Panel {
        title: "Largest scaled error per pass".into(),
        x_label: "pass".into(),
        y_label: "log10 of the error".into(),
        series: vec![series("local error", &x, &local), series("dense violation", &x, &dense)],
        shades: shades.clone(),
        markers: true,
        ..Panel::default()
    };
    if let Some(v) = &res.verification {
        errors.spans.push(Span { x: xr, value: lg(v.local_tolerance), label: "local tolerance".into() });
        errors.spans.push(Span { x: xr, value: lg(v.dense_tolerance), label: "dense tolerance".into() });
    }
    let panels = vec![
        Panel {
            title: "Intervals per phase".into(),
            x_label: "pass".into(),
            y_label: "intervals".into(),
            series: intervals,
            shades: shades.clone(),
            markers: true,
            ..Panel::default()
        },
        errors,
        Panel {
            title: "IPOPT iterations per pass".into(),
            x_label: "pass".into(),
            y_label: "iterations".into(),
            series: vec![series("iterations", &x, &iterations)],
            shades,
            markers: true,
            ..Panel::default()
        },
    ];
    let title = format!(
        "Mesh refinement of {}: {} passes, {} iterations",
        res.name,
        h.len(),
        h.iter().map(|p| p.iterations).sum::<i64>()
    );
    Some(Figure::Grid { title, panels, cols: 3 })
}

/// The start time of each of `n` intervals of a phase whose nodes (and
/// midpoints, for Hermite-Simpson) are at `t`.
fn interval_starts(t: &[f64], n: usize) -> Option<Vec<f64>> {
    if n == 0 {
        return None;
    }
    let stride = if t.len() == 2 * n + 1 {
        2
    } else if t.len() == n + 1 {
        1
    } else {
        return None;
    };
    Some((0..n).map(|k| t[k * stride]).collect())
}

/// The re-integration check along the flight: each interval integrated
/// from its start node and compared with its end node (the scaled local
/// error), and the worst bound violation along it, against the tolerances
/// the verdict is judged by. The solution and its re-integration would be
/// two coincident curves; their difference is what this figure draws.
pub(super) fn verification_figure(res: &Results) -> Option<Figure> {
    let v = res.verification.as_ref()?;
    let mut local = Vec::new();
    let mut dense = Vec::new();
    let mut shades = Vec::new();
    for p in &res.phases {
        let Some(c) = v.intervals.get(&p.name) else { continue };
        let Some(t) = interval_starts(&p.t, c.local_error.len()) else { continue };
        local.push(series(&p.name, &t, &c.local_error.iter().map(|e| lg(*e)).collect::<Vec<_>>()));
        let td = interval_starts(&p.t, c.dense.len()).unwrap_or_default();
        dense.push(series(&p.name, &td, &c.dense.iter().map(|e| lg(*e)).collect::<Vec<_>>()));
        if let (Some(a), Some(b)) = (p.t.first(), p.t.last()) {
            shades.push(Shade { x: [*a, *b], label: p.name.clone() });
        }
    }
    if local.is_empty() {
        return None;
    }
    let span =
        [shades.first().map_or(0.0, |s: &Shade| s.x[0]), shades.last().map_or(1.0, |s: &Shade| s.x[1])];
    let panels = vec![
        Panel {
            title: format!("Local error per interval (largest {:.2e})", v.max_local_error),
            x_label: "time, s".into(),
            y_label: "log10 of the scaled error".into(),
            series: local,
            spans: vec![Span { x: span, value: lg(v.local_tolerance), label: "tolerance".into() }],
            shades: shades.clone(),
            markers: true,
            ..Panel::default()
        },
        Panel {
            title: format!("Worst bound violation between the nodes (largest {:.2e})", v.dense_violation),
            x_label: "time, s".into(),
            y_label: "log10 of the scaled violation (-12: none)".into(),
            series: dense,
            spans: vec![Span { x: span, value: lg(v.dense_tolerance), label: "tolerance".into() }],
            shades,
            markers: true,
            ..Panel::default()
        },
    ];
    let title =
        format!("Re-integration of {}: each interval from its start node against its end node", res.name);
    Some(Figure::Grid { title, panels, cols: 2 })
}
