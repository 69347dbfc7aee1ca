//! The figures of an assessment: the touchdown points over the touchdown
//! box with their 3-σ ellipse, the stop-distance histogram against the
//! runway's end, and a few flown trajectories over the plan.

use super::assess::Assessor;
use super::report::DispersionResults;
use crate::fly::Flight;
use crate::io::problem::Limits;
use crate::model::dynamics::air_ix;
use crate::plot::{NamedFigure, Panel, PlotError, Series};
use std::path::{Path, PathBuf};

fn series(label: &str, x: Vec<f64>, y: Vec<f64>) -> Series {
    Series { label: label.into(), x, y }
}

/// The touchdown points (landed and not) in (along the runway, sink rate)
/// with the box's sink-rate limits and the 3-σ ellipse.
pub fn touchdown_panel(r: &DispersionResults, limits: &Limits) -> Panel {
    let mut ok = (Vec::new(), Vec::new());
    let mut bad = (Vec::new(), Vec::new());
    for s in &r.samples {
        if let Some(t) = s.touchdown {
            let to = if s.landed { &mut ok } else { &mut bad };
            to.0.push(t.along_runway_m);
            to.1.push(t.vz_mps);
        }
    }
    let mut series_ = Vec::new();
    if let Some(e) = r.touchdown.as_ref().and_then(|t| t.ellipse) {
        let o = e.outline(120);
        series_.push(series(
            "3-σ ellipse",
            o.iter().map(|p| p[0]).collect(),
            o.iter().map(|p| p[1]).collect(),
        ));
    }
    let [lo, hi] = limits.touchdown.vz_range_mps;
    Panel {
        title: format!("Touchdown points ({} samples)", r.probability.samples),
        x_label: "along the runway from the plan's touchdown (m)".into(),
        y_label: "vz at touchdown (m/s)".into(),
        series: series_,
        limits: vec![(lo, format!("vz min {lo}")), (hi, format!("vz max {hi}"))],
        events: vec![(0.0, "plan".into())],
        points: vec![series("landed", ok.0, ok.1), series("failed", bad.0, bad.1)],
        ..Default::default()
    }
}

/// The stop distances' histogram, as a step outline, with the runway's end.
pub fn stop_panel(r: &DispersionResults) -> Option<Panel> {
    let stops: Vec<f64> = r.samples.iter().filter_map(|s| s.stop_m).collect();
    let st = r.stop.as_ref()?;
    let (lo, hi) = (st.distance_m.min, st.distance_m.max.max(st.distance_m.min + 1.0));
    let bins = 40usize;
    let w = (hi - lo) / bins as f64;
    let mut counts = vec![0u64; bins];
    for s in &stops {
        let k = (((s - lo) / w) as usize).min(bins - 1);
        counts[k] += 1;
    }
    let (mut x, mut y) = (vec![lo], vec![0.0]);
    for (k, c) in counts.iter().enumerate() {
        let a = lo + k as f64 * w;
        x.extend([a, a + w]);
        y.extend([*c as f64, *c as f64]);
    }
    x.push(hi);
    y.push(0.0);
    Some(Panel {
        title: format!(
            "Stop distance (p50 {:.0} m, p99 {:.0} m, max {:.0} m)",
            st.distance_m.p50, st.distance_m.p99, st.distance_m.max
        ),
        x_label: "stop from the plan's touchdown point (m)".into(),
        y_label: "samples per bin".into(),
        series: vec![series("samples", x, y)],
        limits: Vec::new(),
        events: vec![(st.limit_m, "runway end".into())],
        ..Default::default()
    })
}

/// Altitude over downrange of flown samples (each labelled) and of the
/// plan. The flights come first, so the first is drawn widest and on top
/// and none hides under the plan it follows closely.
pub fn trajectory_panel(a: &Assessor, flights: &[(String, Flight)]) -> Panel {
    let mut s = Vec::new();
    for (label, f) in flights {
        let (mut x, mut z) = (Vec::new(), Vec::new());
        for ph in f.phases.iter().filter(|p| p.kind.is_some_and(|k| k.airborne())) {
            for st in &ph.x {
                x.push(st[air_ix::X]);
                z.push(st[air_ix::Z]);
            }
        }
        s.push(series(label, x, z));
    }
    let (mut px, mut pz) = (Vec::new(), Vec::new());
    for ph in a.tracker.phases.iter().filter(|p| p.plan.kind.airborne()) {
        for x in &ph.plan.x {
            px.push(x[air_ix::X]);
            pz.push(x[air_ix::Z]);
        }
    }
    s.push(series("plan", px, pz));
    Panel {
        title: "Flown trajectories over the plan".into(),
        x_label: "downrange (m)".into(),
        y_label: "altitude (m)".into(),
        series: s,
        ..Default::default()
    }
}

/// Writes the three figures into `dir` as `STEM_touchdown`, `STEM_stop`
/// and `STEM_flights` (PNG and SVG); the flights are the two worst samples
/// and the first two that landed, flown again.
pub fn write(dir: &Path, stem: &str, r: &DispersionResults, a: &Assessor) -> Result<Vec<PathBuf>, PlotError> {
    let mut files = Vec::new();
    for f in record_figures(stem, r, &a.nominal.file.limits, "the problem's") {
        files.extend(f.write(dir)?);
    }
    // The two worst, then the first two that landed.
    let mut picks: Vec<u64> = r.worst.iter().take(2).map(|w| w.index).collect();
    for s in r.samples.iter().filter(|s| s.landed).take(2) {
        if !picks.contains(&s.index) {
            picks.push(s.index);
        }
    }
    // Each flight says how it ended: landed, or its record's reason to
    // end early, else the limits it failed.
    let label = |i: u64, f: &Flight| match r.samples.iter().find(|s| s.index == i) {
        Some(rec) if !rec.landed => {
            let why = rec.incomplete.clone().unwrap_or_else(|| {
                rec.failures.iter().map(|f| f.limit.as_str()).collect::<Vec<_>>().join(", ")
            });
            format!("sample {i}, failed: {why}")
        }
        Some(_) => format!("sample {i}, landed"),
        None => format!("sample {i}, {}", if f.landed() { "landed" } else { "failed" }),
    };
    let flights: Vec<(String, Flight)> = picks
        .iter()
        .map(|&i| {
            let f = a.flight(i);
            (label(i, &f), f)
        })
        .collect();
    let caption = "Flown samples over the plan.".to_string();
    let f = NamedFigure::grid(
        format!("{stem}_flights"),
        (1000, 650),
        caption,
        vec![trajectory_panel(a, &flights)],
    );
    files.extend(f.write(dir)?);
    Ok(files)
}

/// The figures drawn from the records alone (no flight again):
/// `STEM_touchdown` against `limits` (`whose`: where they come from, for
/// the caption) and, when samples stopped, `STEM_stop`.
pub fn record_figures(stem: &str, r: &DispersionResults, limits: &Limits, whose: &str) -> Vec<NamedFigure> {
    let mut figures = vec![NamedFigure::grid(
        format!("{stem}_touchdown"),
        (900, 650),
        format!(
            "Each sample's touchdown against the sink-rate limits ({whose}); a failed sample inside them \
             broke another limit."
        ),
        vec![touchdown_panel(r, limits)],
    )];
    if let Some(p) = stop_panel(r) {
        figures.push(NamedFigure::grid(
            format!("{stem}_stop"),
            (900, 600),
            "The stop distances against the runway's end.".into(),
            vec![p],
        ));
    }
    figures
}
