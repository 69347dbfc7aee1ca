//! The objective terms beyond the phases' integral costs: the problem
//! file's extra descent and landing terms, and a requirement solve's
//! design term. In the minimum-violation form the problem's own terms are
//! weighted by [`COST_WEIGHT`] like its integral costs; the design term
//! keeps its weight.

use super::elastic::COST_WEIGHT;
use super::Parts;
use crate::io::problem::{LandingTerm, ObjectiveTerm};
use crate::model::dynamics::{air_ix, brake_ix, PhaseKind};
use crate::model::jet::Jet;
use crate::transcription::phase::PhaseNlp;
use crate::transcription::trajectory::{Block, BlockFn, BlockKind, BLOCK_N};

/// An objective block of `vars` with `weight`.
fn term(name: String, vars: &[(usize, f64)], f: BlockFn, weight: f64) -> Block {
    Block {
        name,
        interval: None,
        vars: vars.iter().map(|v| v.0).collect(),
        scales: vars.iter().map(|v| v.1).collect(),
        kind: BlockKind::Objective { weight },
        f,
    }
}

/// The factor on the problem's own terms in this form.
fn own_weight(parts: &Parts) -> f64 {
    if parts.elastic {
        COST_WEIGHT
    } else {
        1.0
    }
}

/// The descent's extra terms (`descent.extra_terms`), at the touchdown.
pub(super) fn descent_terms(parts: &Parts) -> Vec<Block> {
    let Some(fi) = parts.phase(PhaseKind::Flare) else { return Vec::new() };
    let p = parts.end(fi);
    let td = |i: usize| parts.sv(fi, p, i);
    let factor = own_weight(parts);
    let mut out = Vec::new();
    for t in &parts.problem.file.descent.extra_terms {
        let (vars, f, weight): (Vec<(usize, f64)>, BlockFn, f64) = match *t {
            ObjectiveTerm::MinTime { weight } => {
                let tv = |ph: &dyn PhaseNlp| (ph.duration_var(), ph.spec().duration_scale);
                let (gl, fl) = (&*parts.phases[fi - 1], &*parts.phases[fi]);
                (vec![tv(gl), tv(fl)], Box::new(|z: &[Jet<BLOCK_N>]| vec![z[0] + z[1]]), weight)
            }
            ObjectiveTerm::TouchdownSpeed { weight } => {
                (vec![td(air_ix::VX)], Box::new(|z: &[Jet<BLOCK_N>]| vec![z[0].sq()]), weight)
            }
            ObjectiveTerm::SinkRate { weight } => {
                (vec![td(air_ix::VZ)], Box::new(|z: &[Jet<BLOCK_N>]| vec![z[0].sq()]), weight)
            }
            ObjectiveTerm::MaxDownrange { weight } => {
                (vec![td(air_ix::X)], Box::new(|z: &[Jet<BLOCK_N>]| vec![-z[0]]), weight)
            }
            ObjectiveTerm::TouchdownPoint { weight, target_m } => (
                vec![td(air_ix::X)],
                Box::new(move |z: &[Jet<BLOCK_N>]| vec![(z[0] - target_m).sq()]),
                weight,
            ),
        };
        out.push(term(format!("objective.{t:?}"), &vars, f, weight * factor));
    }
    out
}

/// The landing's extra terms (`landing.extra_terms`), at the stop.
pub(super) fn landing_terms(parts: &Parts) -> Vec<Block> {
    let Some(bi) = parts.phase(PhaseKind::Braking) else { return Vec::new() };
    let x = parts.sv(bi, parts.end(bi), brake_ix::X);
    let factor = own_weight(parts);
    let terms = &parts.problem.file.landing.extra_terms;
    terms
        .iter()
        .map(|t| {
            let LandingTerm::StopDistance { weight } = *t;
            let f: BlockFn = Box::new(|z: &[Jet<BLOCK_N>]| vec![z[0]]);
            term("objective.stop_distance".into(), &[x], f, weight * factor)
        })
        .collect()
}

/// A requirement solve's design term: `weight * p / reference`, negated
/// when the parameter is maximised.
pub(super) fn design_term(parts: &Parts) -> Option<Block> {
    let g = parts.problem.design.as_ref()?;
    let v = parts.design_var().first().copied()?;
    let reference = g.reference();
    let weight = if g.maximize { -g.weight } else { g.weight };
    let f: BlockFn = Box::new(move |z: &[Jet<BLOCK_N>]| vec![z[0] / reference]);
    Some(term(format!("objective.design.{}", g.design.param.field()), &[v], f, weight))
}
