//! The minimum-violation (elastic) form of the landing problem: every
//! mission limit gets a non-negative slack in its own unit, and the
//! objective is the sum of the slacks divided by their typical sizes, plus
//! the original objective times [`COST_WEIGHT`] so that the optimum is
//! unique where the limits leave room. The dynamics, the linkages, the
//! impact map, the events' definitions, the deflection ranges and rates and
//! the aerodynamic data's edges stay hard: a real vehicle cannot violate
//! them, or the model has nothing to say beyond them (`docs/results.md`,
//! "Verdicts", gives the list and why). The gear on the runway (`N >= 0`)
//! is a limit like the others, since a vehicle can lift off.
//!
//! One slack serves a limit over its whole extent (every collocation point
//! of a path limit), so a slack is the distance the limit must move for the
//! nearest landing found to meet it: `alpha - s <= alpha_max` everywhere,
//! `x_stop - s <= stop_distance_max`, `|q_nose| - s <= 5 deg/s`, ...
//!
//! Every slack starts at the violation of the initial guess, so the start
//! satisfies every constraint but the dynamics: the problem is well posed
//! for any vehicle, including those the original problem cannot land.
//!
//! This module owns the limits ([`Limit`]) and the form's blocks: the
//! touchdown box and the landing's limits with their slacks, the slack
//! terms of the objective, and the slacks' start.

use super::{Parts, Transcribed};
use crate::io::problem::{Limits, Problem};
use crate::io::results::{margin_scale, Violation};
use crate::model::dynamics::{air_ix, brake_ix, derot_ix, PhaseKind};
use crate::model::jet::Jet;
use crate::model::RAD_PER_DEG;
use crate::nlp::INF;
use crate::transcription::trajectory::{Block, BlockKind, BLOCK_N};
use std::collections::BTreeMap;

/// Factor on the original objective in the elastic one: small enough that
/// no slack is traded for cost (a slack's term is its violation over a
/// typical size of 1 to 1000 units), large enough to pin the trajectory
/// where the limits do not.
pub const COST_WEIGHT: f64 = 1e-4;

/// A mission limit that the elastic problem relaxes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Limit {
    /// Largest angle of attack in flight.
    AlphaMax,
    /// Smallest angle of attack in flight.
    AlphaMin,
    /// Largest Mach number.
    MachMax,
    /// Largest load factor.
    NzMax,
    /// Largest pitch-rate magnitude in flight.
    QMax,
    /// Main gear above the runway in flight.
    GearClearance,
    /// Largest horizontal speed at touchdown.
    TouchdownVxMax,
    /// Most negative sink rate at touchdown.
    TouchdownVzMin,
    /// Least negative sink rate at touchdown (no climb).
    TouchdownVzMax,
    /// Smallest pitch at touchdown.
    TouchdownThetaMin,
    /// Largest pitch at touchdown (tail strike).
    TouchdownThetaMax,
    /// Smallest angle of attack at touchdown.
    TouchdownAlphaMin,
    /// Stop within the runway.
    StopDistance,
    /// Largest pitch-rate magnitude at nose-gear contact.
    NoseContactQ,
    /// The gear on the runway (`N >= 0`) in derotation and braking: a
    /// vehicle whose lift exceeds its weight after touchdown lifts off.
    NormalLoad,
}

/// The limits of the airborne path, in the order of the elastic path
/// outputs' slacks.
pub const AIR_PATH_LIMITS: [Limit; 6] =
    [Limit::AlphaMax, Limit::AlphaMin, Limit::MachMax, Limit::NzMax, Limit::GearClearance, Limit::QMax];

/// Every limit.
pub const ALL_LIMITS: [Limit; 15] = [
    Limit::AlphaMax,
    Limit::AlphaMin,
    Limit::MachMax,
    Limit::NzMax,
    Limit::QMax,
    Limit::GearClearance,
    Limit::TouchdownVxMax,
    Limit::TouchdownVzMin,
    Limit::TouchdownVzMax,
    Limit::TouchdownThetaMin,
    Limit::TouchdownThetaMax,
    Limit::TouchdownAlphaMin,
    Limit::StopDistance,
    Limit::NoseContactQ,
    Limit::NormalLoad,
];

/// The touchdown limits.
pub const TOUCHDOWN_LIMITS: [Limit; 6] = [
    Limit::TouchdownVxMax,
    Limit::TouchdownVzMin,
    Limit::TouchdownVzMax,
    Limit::TouchdownThetaMin,
    Limit::TouchdownThetaMax,
    Limit::TouchdownAlphaMin,
];

impl Limit {
    /// The limit's name: the name of its margin in results files.
    pub fn name(self) -> &'static str {
        match self {
            Limit::AlphaMax => "alpha_max_deg",
            Limit::AlphaMin => "alpha_min_deg",
            Limit::MachMax => "mach_max",
            Limit::NzMax => "nz_max",
            Limit::QMax => "q_max_degps",
            Limit::GearClearance => "gear_clearance_m",
            Limit::TouchdownVxMax => "touchdown_vx_max_mps",
            Limit::TouchdownVzMin => "touchdown_vz_min_mps",
            Limit::TouchdownVzMax => "touchdown_vz_max_mps",
            Limit::TouchdownThetaMin => "touchdown_theta_min_deg",
            Limit::TouchdownThetaMax => "touchdown_theta_max_deg",
            Limit::TouchdownAlphaMin => "touchdown_alpha_min_deg",
            Limit::StopDistance => "stop_distance_m",
            Limit::NoseContactQ => "nose_contact_q_degps",
            Limit::NormalLoad => "normal_load_n",
        }
    }

    /// The unit the limit is written in.
    pub fn unit(self) -> &'static str {
        crate::model::unit_of(self.name()).0
    }

    /// SI (rad, rad/s) per unit of the file.
    pub fn si_per_unit(self) -> f64 {
        match self.unit() {
            "deg" | "deg/s" => RAD_PER_DEG,
            _ => 1.0,
        }
    }

    /// The slack's typical size in SI: the margin scale of its name.
    pub fn scale_si(self) -> f64 {
        margin_scale(self.name()) * self.si_per_unit()
    }

    /// The limit of a name ([`Limit::name`]).
    pub fn from_name(name: &str) -> Option<Limit> {
        ALL_LIMITS.into_iter().find(|l| l.name() == name)
    }

    /// The slack's name among the NLP's parameters.
    pub fn param_name(self) -> String {
        format!("slack.{}", self.name())
    }

    /// The limit's value in the problem (in its unit), and whether it
    /// bounds its quantity from above.
    pub fn value(self, l: &Limits) -> (f64, bool) {
        let t = &l.touchdown;
        match self {
            Limit::AlphaMax => (l.alpha_deg[1], true),
            Limit::AlphaMin => (l.alpha_deg[0], false),
            Limit::MachMax => (l.mach_max, true),
            Limit::NzMax => (l.nz_max, true),
            Limit::QMax => (l.q_max_degps, true),
            Limit::GearClearance => (0.0, false),
            Limit::TouchdownVxMax => (t.vx_max_mps, true),
            Limit::TouchdownVzMin => (t.vz_range_mps[0], false),
            Limit::TouchdownVzMax => (t.vz_range_mps[1], true),
            Limit::TouchdownThetaMin => (t.theta_range_deg[0], false),
            Limit::TouchdownThetaMax => (t.theta_range_deg[1], true),
            Limit::TouchdownAlphaMin => (t.alpha_min_deg, false),
            Limit::StopDistance => (l.stop_distance_max_m, true),
            Limit::NoseContactQ => (l.nose_contact_q_max_degps, true),
            Limit::NormalLoad => (0.0, false),
        }
    }

    /// The violation of a slack `amount` (in the limit's unit): where the
    /// limit would have to be for the landing to meet it.
    pub fn violation(self, amount: f64, l: &Limits) -> Violation {
        let (value, upper) = self.value(l);
        Violation {
            limit: self.name().into(),
            amount,
            unit: self.unit().into(),
            limit_value: value,
            needed: if upper { value + amount } else { value - amount },
        }
    }

    /// What a violation of `amount` (in the limit's unit) means for the
    /// vehicle, where it says more than the limit's name.
    pub fn consequence(self, amount: f64) -> Option<String> {
        match self {
            Limit::NormalLoad => Some(format!(
                "the vehicle lifts off after touchdown: the normal load needs {:.3} kN more to keep the gear on \
                 the runway",
                amount / 1e3
            )),
            _ => None,
        }
    }

    /// True when a slack of `amount` (in the limit's unit) counts as a
    /// violation: beyond 1e-6 of the limit's typical size, the constraints'
    /// own tolerance.
    pub fn violated(self, amount: f64) -> bool {
        amount > 1e-6 * margin_scale(self.name())
    }
}

/// The touchdown box's rows, each side with its slack (after the
/// touchdown events).
pub(super) fn touchdown_boxes(parts: &Parts) -> Vec<Block> {
    let Some(fi) = parts.phase(PhaseKind::Flare).filter(|_| parts.elastic) else { return Vec::new() };
    let p = parts.end(fi);
    let t = &parts.problem.file.limits.touchdown;
    let rad = |d: f64| d.to_radians();
    let (vx, vz, th) =
        (parts.sv(fi, p, air_ix::VX), parts.sv(fi, p, air_ix::VZ), parts.sv(fi, p, air_ix::THETA));
    // (name, state, slack below, slack above, limits, row scale)
    let boxes = [
        ("touchdown.vx", vx, None, Some(Limit::TouchdownVxMax), (-INF, t.vx_max_mps), 10.0),
        (
            "touchdown.vz",
            vz,
            Some(Limit::TouchdownVzMin),
            Some(Limit::TouchdownVzMax),
            (t.vz_range_mps[0], t.vz_range_mps[1]),
            1.0,
        ),
        (
            "touchdown.theta",
            th,
            Some(Limit::TouchdownThetaMin),
            Some(Limit::TouchdownThetaMax),
            (rad(t.theta_range_deg[0]), rad(t.theta_range_deg[1])),
            0.1,
        ),
    ];
    let slack = |l: Option<Limit>| l.and_then(|l| parts.slack(l));
    boxes
        .into_iter()
        .flat_map(|(name, state, below, above, (lo, hi), scale)| {
            elastic_box(name, state, slack(below), slack(above), lo, hi, scale)
        })
        .collect()
}

/// The landing's limits with their slacks: the nose-contact rate and the
/// stop distance.
pub(super) fn landing_boxes(parts: &Parts) -> Vec<Block> {
    let mut out = Vec::new();
    if !parts.elastic {
        return out;
    }
    let limits = &parts.problem.file.limits;
    if let Some(di) = parts.phase(PhaseKind::Derotation) {
        let nq = limits.nose_contact_q_max_degps.to_radians();
        let q = parts.sv(di, parts.end(di), derot_ix::Q);
        let s = parts.slack(Limit::NoseContactQ);
        out.extend(elastic_box("nose_contact.q", q, s, s, -nq, nq, 0.02));
    }
    if let Some(bi) = parts.phase(PhaseKind::Braking) {
        let x = parts.sv(bi, parts.end(bi), brake_ix::X);
        let stop = limits.stop_distance_max_m;
        out.extend(elastic_box(
            "stop_distance",
            x,
            None,
            parts.slack(Limit::StopDistance),
            -INF,
            stop,
            1000.0,
        ));
    }
    out
}

/// The objective's slack terms: each slack over its typical size.
pub(super) fn slack_terms(parts: &Parts) -> Vec<Block> {
    parts
        .index
        .slacks
        .iter()
        .map(|&(l, k)| {
            let v = parts.param_var(k);
            Block {
                name: format!("objective.{}", l.param_name()),
                interval: None,
                vars: vec![v.0],
                scales: vec![v.1],
                kind: BlockKind::Objective { weight: 1.0 / l.scale_si() },
                f: Box::new(|z: &[Jet<BLOCK_N>]| vec![z[0]]),
            }
        })
        .collect()
}

/// Rows `lo <= v + s_below` and `v - s_above <= hi` of a state `v` and its
/// slacks (one side or both; a shared slack serves a symmetric limit).
fn elastic_box(
    name: &str,
    v: (usize, f64),
    below: Option<(usize, f64)>,
    above: Option<(usize, f64)>,
    lo: f64,
    hi: f64,
    scale: f64,
) -> Vec<Block> {
    let mut out = Vec::new();
    for (slack, sign, (l, u), side) in [(below, 1.0, (lo, INF), "min"), (above, -1.0, (-INF, hi), "max")] {
        if let Some(s) = slack {
            out.push(Block {
                name: format!("{name}.{side}"),
                interval: None,
                vars: vec![v.0, s.0],
                scales: vec![v.1, s.1],
                kind: BlockKind::Constraint { lower: vec![l], upper: vec![u], scale: vec![scale] },
                f: Box::new(move |z: &[Jet<BLOCK_N>]| vec![z[0] + z[1] * sign]),
            });
        }
    }
    out
}

/// Raises every slack of an elastic NLP to the violation of its limit at
/// the initial point, so that the start meets every constraint but the
/// dynamics and the linkages.
pub(super) fn start_slacks(t: &mut Transcribed, problem: &Problem) {
    let l = &problem.file.limits;
    let x0 = t.nlp.x0.clone();
    let mut need: BTreeMap<Limit, f64> = BTreeMap::new();
    let mut raise = |lim: Limit, v: f64| {
        let e = need.entry(lim).or_insert(0.0);
        *e = e.max(v);
    };
    for (ph, &kind) in t.nlp.phases.iter().zip(&t.kinds) {
        let tr = ph.extract(&x0);
        let gear = problem.gear_down(kind);
        if !kind.airborne() {
            for (x, u) in tr.x.iter().zip(&tr.u) {
                let (_, d) = problem.model.rhs(kind, x, u, gear);
                raise(Limit::NormalLoad, -d.normal_load.v);
            }
        }
        if kind.airborne() {
            for (x, u) in tr.x.iter().zip(&tr.u) {
                let (_, d) = problem.model.rhs(kind, x, u, gear);
                raise(Limit::AlphaMax, d.alpha.v - l.alpha_deg[1].to_radians());
                raise(Limit::AlphaMin, l.alpha_deg[0].to_radians() - d.alpha.v);
                raise(Limit::MachMax, d.mach.v - l.mach_max);
                raise(Limit::NzMax, d.nz.v - l.nz_max);
                if l.gear_clearance {
                    raise(Limit::GearClearance, -d.gear_height.v);
                }
                raise(Limit::QMax, x[air_ix::Q].abs() - l.q_max_degps.to_radians());
            }
        }
        let Some(end) = tr.x.last() else { continue };
        let t_l = &l.touchdown;
        match kind {
            PhaseKind::Flare => {
                let c = Jet::<0>::constant;
                let ax = problem.model.env.air_vx(c(end[air_ix::VX]), c(end[air_ix::Z])).v;
                let alpha = end[air_ix::THETA] - end[air_ix::VZ].atan2(ax);
                raise(Limit::TouchdownVxMax, end[air_ix::VX] - t_l.vx_max_mps);
                raise(Limit::TouchdownVzMin, t_l.vz_range_mps[0] - end[air_ix::VZ]);
                raise(Limit::TouchdownVzMax, end[air_ix::VZ] - t_l.vz_range_mps[1]);
                raise(Limit::TouchdownThetaMin, t_l.theta_range_deg[0].to_radians() - end[air_ix::THETA]);
                raise(Limit::TouchdownThetaMax, end[air_ix::THETA] - t_l.theta_range_deg[1].to_radians());
                raise(Limit::TouchdownAlphaMin, t_l.alpha_min_deg.to_radians() - alpha);
            }
            PhaseKind::Derotation => {
                raise(Limit::NoseContactQ, end[derot_ix::Q].abs() - l.nose_contact_q_max_degps.to_radians())
            }
            PhaseKind::Braking => raise(Limit::StopDistance, end[brake_ix::X] - l.stop_distance_max_m),
            PhaseKind::Glide => {}
        }
    }
    for &(lim, k) in &t.params.slacks {
        let v = need.get(&lim).copied().unwrap_or(0.0).max(0.0);
        let i = t.nlp.param_index(k);
        t.nlp.x0[i] = v / t.nlp.params[k].scale;
        t.nlp.params[k].value = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_carry_their_margin_names_units_and_scales() {
        assert_eq!(Limit::StopDistance.unit(), "m");
        assert_eq!(Limit::StopDistance.scale_si(), 1000.0);
        assert_eq!(Limit::NoseContactQ.unit(), "deg/s");
        assert!((Limit::AlphaMax.scale_si() - 10f64.to_radians()).abs() < 1e-15);
        assert_eq!(Limit::NzMax.unit(), "");
        assert_eq!(Limit::MachMax.scale_si(), 1.0);
        assert_eq!(Limit::GearClearance.scale_si(), 1.0);
        let l = Limits::default();
        let v = Limit::StopDistance.violation(43.5, &l);
        assert_eq!((v.limit_value, v.needed, v.unit.as_str()), (2629.0, 2672.5, "m"));
        let v = Limit::TouchdownVzMin.violation(1.5, &l);
        assert_eq!(v.needed, -5.5, "a lower limit moves down");
        assert!(Limit::StopDistance.violated(0.01) && !Limit::StopDistance.violated(1e-4));
    }
}
