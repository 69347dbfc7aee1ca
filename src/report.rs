//! Builds results files from trajectories: named, unit-carrying time
//! histories with the derived quantities recomputed from the model, the
//! touchdown and stop conditions, the table edges touched, and the signed
//! margins to every limit.

use crate::io::problem::Limits;
use crate::io::results::{PhaseResult, StopResult, TouchdownResult};
use crate::model::aero::Edges;
use crate::model::dynamics::{Model, PhaseKind};
use crate::model::jet::Jet;
use std::collections::BTreeMap;

const DEG: f64 = 180.0 / std::f64::consts::PI;

/// One phase's samples in SI: times, states, controls.
#[derive(Debug, Clone)]
pub struct Samples<'a> {
    /// Which phase.
    pub kind: PhaseKind,
    /// Times, s.
    pub t: &'a [f64],
    /// States.
    pub x: &'a [Vec<f64>],
    /// Controls.
    pub u: &'a [Vec<f64>],
    /// Gear down (adds drag).
    pub gear_down: bool,
}

/// Where a phase first touched an aerodynamic table edge (other than the
/// low-Mach hold), as a readable note.
pub fn edge_note(name: &str, t: &[f64], edges: &[Edges]) -> Option<String> {
    let k = edges.iter().position(Edges::any_in_flight)?;
    let last = edges.iter().rposition(Edges::any_in_flight)?;
    let count = edges.iter().filter(|e| e.any_in_flight()).count();
    Some(format!(
        "{name}: an aerodynamic table edge was touched at {count} of {} points, first at t = {:.2} s, last at t = {:.2} s ({:?})",
        t.len(),
        t[k],
        t[last],
        edges[k]
    ))
}

/// Converts samples into a results phase; also returns the edges touched
/// (their union) and a note saying where.
pub fn phase_result(model: &Model, s: &Samples) -> (PhaseResult, Edges) {
    let (p, e, _) = phase_result_with_note(model, s);
    (p, e)
}

/// [`phase_result`] with the note of [`edge_note`].
pub fn phase_result_with_note(model: &Model, s: &Samples) -> (PhaseResult, Edges, Option<String>) {
    let mut out = PhaseResult { name: s.kind.name().into(), t: s.t.to_vec(), ..Default::default() };
    for (i, (name, k)) in s.kind.states().iter().enumerate() {
        out.states.insert((*name).into(), s.x.iter().map(|x| x[i] * k).collect());
    }
    for (i, (name, k)) in s.kind.controls().iter().enumerate() {
        out.controls.insert((*name).into(), s.u.iter().map(|u| u[i] * k).collect());
    }
    let mut edges = Edges::default();
    let mut per_point = Vec::with_capacity(s.x.len());
    let mut d: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let w = model.vehicle.mass_kg;
    for (x, u) in s.x.iter().zip(s.u) {
        let (_, dv) = model.rhs(s.kind, x, u, s.gear_down);
        edges = edges.union(dv.edges);
        per_point.push(dv.edges);
        let g = crate::model::atmosphere::gravity(Jet::<0>::constant(if s.kind.airborne() {
            x[1]
        } else {
            model.env.runway_elevation_m + 5.0
        }))
        .v;
        for (name, v) in [
            ("alpha_deg", dv.alpha.v * DEG),
            ("gamma_deg", dv.gamma.v * DEG),
            ("airspeed_mps", dv.airspeed.v),
            ("mach", dv.mach.v),
            ("qbar_pa", dv.qbar.v),
            ("nz", dv.nz.v),
            ("nz_body", dv.nz_body.v),
            ("lift_over_drag", dv.lift_over_drag()),
            ("lift_over_weight", dv.lift.v / (w * g)),
            ("gear_height_m", dv.gear_height.v),
            ("normal_load_n", dv.normal_load.v),
        ] {
            d.entry(name.into()).or_default().push(v);
        }
    }
    out.derived = d;
    let note = if s.kind.airborne() { edge_note(s.kind.name(), s.t, &per_point) } else { None };
    (out, edges, note)
}

/// Touchdown conditions from the airborne state at main-gear contact.
pub fn touchdown(model: &Model, t: f64, x: &[f64]) -> TouchdownResult {
    let (_, d) = model.rhs(PhaseKind::Flare, x, &[0.0, 0.0], false);
    let (qp, vzp) = model.impact(Jet::<0>::constant(x[4]), Jet::constant(x[5]), Jet::constant(x[3]));
    TouchdownResult {
        time_s: t,
        x_m: x[0],
        vx_mps: x[2],
        vz_mps: x[3],
        theta_deg: x[4] * DEG,
        alpha_deg: d.alpha.v * DEG,
        q_degps: x[5] * DEG,
        q_after_impact_degps: qp.v * DEG,
        vz_after_impact_mps: vzp.v,
    }
}

/// Stop conditions from the derotation and braking samples (runway x).
pub fn stop(derot: &Samples, brake: &Samples) -> Option<StopResult> {
    let (d0, d1) = (derot.x.first()?, derot.x.last()?);
    let b1 = brake.x.last()?;
    Some(StopResult {
        distance_m: b1[0] - d0[0],
        time_s: brake.t.last()? - derot.t.first()?,
        derotation_time_s: derot.t.last()? - derot.t.first()?,
        derotation_distance_m: d1[0] - d0[0],
        nose_contact_q_degps: d1[3] * DEG,
    })
}

/// Signed margins to the limits (positive: inside), in the limits' units.
pub fn margins(
    limits: &Limits,
    phases: &[PhaseResult],
    td: Option<&TouchdownResult>,
    stop: Option<&StopResult>,
) -> BTreeMap<String, f64> {
    let mut m = BTreeMap::new();
    let series = |phase: &str, key: &str| -> Vec<f64> {
        phases
            .iter()
            .filter(|p| phase == "*" && (p.name == "glide" || p.name == "flare") || p.name == phase)
            .flat_map(|p| p.derived.get(key).or_else(|| p.states.get(key)).cloned().unwrap_or_default())
            .collect()
    };
    let max = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let alpha = series("*", "alpha_deg");
    if !alpha.is_empty() {
        m.insert("alpha_max_deg".into(), limits.alpha_deg[1] - max(&alpha));
        m.insert("alpha_min_deg".into(), min(&alpha) - limits.alpha_deg[0]);
        m.insert("mach_max".into(), limits.mach_max - max(&series("*", "mach")));
        m.insert("nz_max".into(), limits.nz_max - max(&series("*", "nz")));
        let q = series("*", "q_degps");
        m.insert(
            "q_max_degps".into(),
            limits.q_max_degps - max(&q.iter().map(|v| v.abs()).collect::<Vec<_>>()),
        );
        // The main-gear height is 0 at touchdown by definition, so its
        // minimum is no margin; its constraint is still enforced and
        // verified at every point.
    }
    if let Some(td) = td {
        let t = &limits.touchdown;
        m.insert("touchdown_vx_max_mps".into(), t.vx_max_mps - td.vx_mps);
        m.insert("touchdown_vz_min_mps".into(), td.vz_mps - t.vz_range_mps[0]);
        m.insert("touchdown_vz_max_mps".into(), t.vz_range_mps[1] - td.vz_mps);
        m.insert("touchdown_theta_min_deg".into(), td.theta_deg - t.theta_range_deg[0]);
        m.insert("touchdown_theta_max_deg".into(), t.theta_range_deg[1] - td.theta_deg);
        m.insert("touchdown_alpha_min_deg".into(), td.alpha_deg - t.alpha_min_deg);
    }
    if let Some(s) = stop {
        m.insert("stop_distance_m".into(), limits.stop_distance_max_m - s.distance_m);
        m.insert(
            "nose_contact_q_degps".into(),
            limits.nose_contact_q_max_degps - s.nose_contact_q_degps.abs(),
        );
        let n = series("derotation", "normal_load_n");
        let nb = series("braking", "normal_load_n");
        let all: Vec<f64> = n.into_iter().chain(nb).collect();
        if !all.is_empty() {
            m.insert("normal_load_n".into(), min(&all));
        }
    }
    m
}

/// The margin that binds (the smallest), if any.
pub fn binding_margin(margins: &BTreeMap<String, f64>) -> Option<(String, f64)> {
    margins.iter().min_by(|a, b| a.1.total_cmp(b.1)).map(|(k, v)| (k.clone(), *v))
}
