//! Results files from trajectories, and the rules that judge them.
//!
//! [`results`] is the one builder of a results file, used by the collocation
//! solver, the shooting baseline and the guess-law simulation: named,
//! unit-carrying time histories with the derived quantities recomputed from
//! the model, the touchdown and stop conditions, the table edges touched
//! and the signed margins to every limit (`margins.rs`; [`binding`] names
//! the binding one). Each method then adds its own solver statistics and
//! verification.
//!
//! The verification rule ([`verified`]) and its tolerances live here too,
//! so every method is judged by the same numbers.

mod margins;

pub use margins::{binding, margin_scale};

use crate::io::problem::Problem;
use crate::io::results::{
    Method, PhaseResult, Results, Status, StopResult, TouchdownResult, Verification, WorstEntry,
    RESULTS_SCHEMA,
};
use crate::model::aero::Edges;
use crate::model::dynamics::{air_ix, derot_ix, Model, PhaseKind, AIR_NX};
use crate::model::jet::Jet;
use crate::model::DEG_PER_RAD;
use std::collections::BTreeMap;

/// Worst local re-integration error accepted, in the states' scales: each
/// interval integrated from its own start node must end within 1e-3 of a
/// state's scale of its end node.
pub const LOCAL_TOLERANCE: f64 = 1e-3;
/// Worst constraint violation accepted, in the constraints' scales.
pub const VIOLATION_TOLERANCE: f64 = 1e-6;
/// Farthest a verified solution may reach beyond the aerodynamic data, as
/// a fraction of an axis' span (alpha: 3.5e-4 deg; Mach: 7.3e-6), which is
/// more than the constraints' tolerance allows at a limit on an edge.
pub const OUTSIDE_TOLERANCE: f64 = 1e-5;

/// Worst violation accepted between the nodes and at the re-checked events,
/// in the constraints' scales: 1e-3 of a scale, as for the local error
/// (e.g. 5.7e-3 deg of alpha, 1e-3 g of load factor, 1 mm of touchdown gear
/// height, 2e-4 deg/s of nose-contact pitch rate).
pub const DENSE_TOLERANCE: f64 = 1e-3;

/// The verification rule: the solver succeeded, every constraint holds to
/// [`VIOLATION_TOLERANCE`] of its scale, every local re-integration error is
/// within [`LOCAL_TOLERANCE`] of its state's scale, the re-integrated
/// trajectory meets every path constraint between the nodes and every event
/// constraint at the phase ends to [`DENSE_TOLERANCE`] of its scale
/// (`dense`: the worse of the two), and the solution stays inside the
/// aerodynamic data (to [`OUTSIDE_TOLERANCE`]).
pub fn verified(status: &Status, violation: f64, local_error: f64, dense: f64, outside: f64) -> bool {
    status.is_success()
        && violation <= VIOLATION_TOLERANCE
        && local_error <= LOCAL_TOLERANCE
        && dense <= DENSE_TOLERANCE
        && outside <= OUTSIDE_TOLERANCE
}

/// How far the samples reach outside the aerodynamic data, and where.
pub fn outside_data(problem: &Problem, phases: &[Samples]) -> (f64, WorstEntry) {
    let mut worst = (0.0, WorstEntry::default());
    for s in phases {
        let gear = problem.gear_down(s.kind);
        for (i, (x, u)) in s.x.iter().zip(s.u).enumerate() {
            let (_, d) = problem.model.rhs(s.kind, x, u, gear);
            if d.excursion > worst.0 {
                let quantity = d.edges.to_string();
                worst = (
                    d.excursion,
                    WorstEntry { phase: s.kind.name().into(), index: i, quantity, value: d.excursion },
                );
            }
        }
    }
    worst
}

/// One phase's samples in SI: times (s from the start of the trajectory),
/// states and controls.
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
}

/// The results file of a trajectory: the problem echoed, every phase with
/// its derived quantities, touchdown (the flare's last sample), stop (the
/// derotation and braking samples), edges and their notes, margins. The
/// caller sets the status and adds its statistics and verification.
pub fn results(problem: &Problem, method: Method, phases: &[Samples]) -> Results {
    let model = &problem.model;
    let mut res = Results {
        schema: RESULTS_SCHEMA.into(),
        method,
        name: problem.file.name.clone(),
        problem: problem.echo(),
        vehicle: Some(model.vehicle),
        surfaces: model.aero.surface_names(),
        ..Default::default()
    };
    for s in phases {
        let (ph, e, note) = phase_result(problem, s);
        if s.kind.airborne() {
            res.edges = res.edges.union(e);
        }
        res.notes.extend(note);
        res.phases.push(ph);
    }
    if let Some(s) = phases.iter().find(|s| s.kind == PhaseKind::Flare) {
        if let (Some(&t), Some(x)) = (s.t.last(), s.x.last()) {
            res.touchdown = Some(touchdown(model, t, x));
        }
    }
    let find = |k: PhaseKind| phases.iter().find(|s| s.kind == k);
    if let (Some(d), Some(b)) = (find(PhaseKind::Derotation), find(PhaseKind::Braking)) {
        res.stop = stop(d, b);
    }
    res.margins =
        margins::margins(&problem.file.limits, &res.phases, res.touchdown.as_ref(), res.stop.as_ref());
    let (outside, where_) = outside_data(problem, phases);
    res.verification = Some(Verification {
        local_tolerance: LOCAL_TOLERANCE,
        violation_tolerance: VIOLATION_TOLERANCE,
        outside_data: outside,
        worst_outside: where_,
        outside_tolerance: OUTSIDE_TOLERANCE,
        ..Default::default()
    });
    res
}

/// A violation as a reader reads it: the limit, by how much, and where the
/// limit would have to be.
pub fn violation_text(v: &crate::io::results::Violation) -> String {
    let unit = if v.unit.is_empty() { String::new() } else { format!(" {}", v.unit) };
    // The limit must be raised (an upper one) or lowered (a lower one) to
    // what the nearest landing needs.
    let side = if v.needed >= v.limit_value { '≥' } else { '≤' };
    format!(
        "{} needs {side} {:.4}{unit} (limit {}, beyond it by {:.4}{unit})",
        v.limit, v.needed, v.limit_value, v.amount
    )
}

/// The results file of a guess-law flight (`status: "simulated"`).
pub fn flight_results(problem: &Problem, flight: &crate::sim::guess::Flight) -> Results {
    simulated(problem, &flight.phases, &PhaseKind::ALL)
}

/// The results file of a guess-law landing (derotation and braking from a
/// touchdown), `status: "simulated"`.
pub fn landing_flight_results(problem: &Problem, phases: &[crate::sim::guess::SimPhase]) -> Results {
    simulated(problem, phases, &PhaseKind::LANDING)
}

fn simulated(problem: &Problem, phases: &[crate::sim::guess::SimPhase], kinds: &[PhaseKind]) -> Results {
    let samples: Vec<Samples> =
        phases.iter().zip(kinds).map(|(ph, &kind)| Samples { kind, t: &ph.t, x: &ph.x, u: &ph.u }).collect();
    let mut res = results(problem, Method::Simulation, &samples);
    res.status = Status::Simulated;
    res
}

/// Where a phase first touched an aerodynamic table edge (other than the
/// low-Mach hold), as a readable note.
pub fn edge_note(name: &str, t: &[f64], edges: &[Edges]) -> Option<String> {
    let k = edges.iter().position(Edges::any_in_flight)?;
    let last = edges.iter().rposition(Edges::any_in_flight)?;
    let count = edges.iter().filter(|e| e.any_in_flight()).count();
    Some(format!(
        "{name}: an aerodynamic table edge was touched at {count} of {} points, first at t = {:.2} s, last at t = {:.2} s ({})",
        t.len(),
        t[k],
        t[last],
        edges[k]
    ))
}

/// Converts samples into a results phase; also returns the edges touched
/// (their union) and, airborne, a note saying where.
fn phase_result(problem: &Problem, s: &Samples) -> (PhaseResult, Edges, Option<String>) {
    let model = &problem.model;
    let gear_down = problem.gear_down(s.kind);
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
        let (_, dv) = model.rhs(s.kind, x, u, gear_down);
        edges = edges.union(dv.edges);
        per_point.push(dv.edges);
        let g = crate::model::atmosphere::gravity(Jet::<0>::constant(if s.kind.airborne() {
            x[air_ix::Z]
        } else {
            model.env.runway_elevation_m + 5.0
        }))
        .v;
        for (name, v) in [
            ("alpha_deg", dv.alpha.v * DEG_PER_RAD),
            ("gamma_deg", dv.gamma.v * DEG_PER_RAD),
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
    use air_ix as a;
    let (_, d) = model.rhs(PhaseKind::Flare, x, &[0.0, 0.0], false);
    let td: [f64; AIR_NX] = std::array::from_fn(|i| x.get(i).copied().unwrap_or(0.0));
    let (q_after, vz_after) =
        model.impact(Jet::<0>::constant(td[a::THETA]), Jet::constant(td[a::Q]), Jet::constant(td[a::VZ]));
    TouchdownResult {
        time_s: t,
        x_m: td[a::X],
        vx_mps: td[a::VX],
        vz_mps: td[a::VZ],
        theta_deg: td[a::THETA] * DEG_PER_RAD,
        alpha_deg: d.alpha.v * DEG_PER_RAD,
        q_degps: td[a::Q] * DEG_PER_RAD,
        q_after_impact_degps: q_after.v * DEG_PER_RAD,
        vz_after_impact_mps: vz_after.v,
    }
}

/// Stop conditions from the derotation and braking samples (runway x).
fn stop(derot: &Samples, brake: &Samples) -> Option<StopResult> {
    use derot_ix as d;
    let (d0, d1) = (derot.x.first()?, derot.x.last()?);
    let b1 = brake.x.last()?;
    Some(StopResult {
        distance_m: b1[crate::model::dynamics::brake_ix::X] - d0[d::X],
        time_s: brake.t.last()? - derot.t.first()?,
        derotation_time_s: derot.t.last()? - derot.t.first()?,
        derotation_distance_m: d1[d::X] - d0[d::X],
        nose_contact_q_degps: d1[d::Q] * DEG_PER_RAD,
    })
}
