//! The flown assessment in the nominal world: the plan's tracker, flying
//! a world with no dispersion, reproduces the plan it was built from.
#![allow(clippy::unwrap_used)]

use std::path::Path;
use touchdown::control::{Plan, Tracker};
use touchdown::fly::{fly, nominal_start, Calm};
use touchdown::io::problem::Problem;
use touchdown::io::results::Results;

/// The touchdown state's scales of the flare phase's NLP (x, vx, vz,
/// pitch): the tolerance of the reproduction is 1e-3 of each.
const SCALES: [f64; 4] = [1e4, 100.0, 10.0, 0.2];

fn flown(name: &str) -> (Results, touchdown::fly::Flight) {
    let problem = Problem::load(Path::new(&format!("problems/{name}.json"))).unwrap();
    let res = Results::read(Path::new(&format!("results/{name}.json"))).unwrap();
    let gear = |k| problem.gear_down(k);
    let plan = Plan::from_results(&res, &problem.model, &gear).unwrap();
    let tracker = Tracker::new(&plan, &problem.model, &gear).unwrap();
    let start = nominal_start(&tracker).unwrap();
    let f = fly(&tracker, &problem, &problem.model, &start, &mut Calm);
    (res, f)
}

/// The nominal flight of a verified whole plan lands within every limit,
/// and touches down where and as the plan did.
fn reproduces(name: &str) {
    let (res, f) = flown(name);
    assert!(f.landed(), "{name}: failures {:?}, incomplete {:?}", f.failures, f.incomplete);
    let plan = res.touchdown.unwrap();
    let td = f.touchdown.unwrap();
    let pairs = [
        (td.x_m, plan.x_m),
        (td.vx_mps, plan.vx_mps),
        (td.vz_mps, plan.vz_mps),
        (td.theta, plan.theta_deg.to_radians()),
    ];
    for ((flown, planned), scale) in pairs.iter().zip(SCALES) {
        assert!(
            (flown - planned).abs() <= 1e-3 * scale,
            "{name}: flown {flown} against the plan's {planned} (scale {scale})"
        );
    }
    // The stop is measured from the plan's touchdown point: it is the
    // plan's roll within the runway.
    let stop = f.stop_m.unwrap();
    assert!(stop > 0.0 && stop < 3000.0, "{name}: stop {stop}");
}

#[test]
fn the_merged_baseline_flown_reproduces_its_plan() {
    reproduces("shuttle_merged");
}

#[test]
fn the_sequential_baseline_flown_reproduces_its_plan() {
    reproduces("shuttle_sequential");
}

#[test]
fn the_wind_shear_plan_flown_reproduces_its_plan() {
    reproduces("shuttle_wind_shear");
}

/// A plan that is itself infeasible is flown into the same violation:
/// the HL-20 sequential plan's nose-gear contact rate is over its limit by
/// what the results file says.
#[test]
fn an_infeasible_plan_flown_fails_its_own_limit() {
    let (res, f) = flown("hl20_sequential");
    let by = f.failures.iter().find(|(l, _)| l.name() == "nose_contact_q_degps").map(|(_, by)| *by).unwrap();
    let planned =
        res.violations.iter().find(|v| v.limit == "nose_contact_q_degps").map(|v| v.amount).unwrap();
    assert!((by - planned).abs() < 0.01 * planned, "flown {by} against the plan's {planned}");
}
