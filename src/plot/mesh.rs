//! The mesh-refinement history of a results file: per pass (numbered
//! across the solve's NLPs, each NLP shaded), the intervals of each phase,
//! the largest scaled local error against the verification's tolerance
//! and the dense violation, on a log scale (`log10`), and IPOPT's
//! iterations.

use super::{series, Figure, Panel, Series, Shade, Span};
use crate::io::results::{MeshPass, Results};

/// `log10` of a positive number; a zero (exact) shows at -12.
fn lg(v: f64) -> f64 {
    if v > 0.0 {
        v.log10()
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
            ..Panel::default()
        },
        errors,
        Panel {
            title: "IPOPT iterations per pass".into(),
            x_label: "pass".into(),
            y_label: "iterations".into(),
            series: vec![series("iterations", &x, &iterations)],
            shades,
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
