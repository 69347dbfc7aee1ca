//! The event conditions at the phases' ends: main-gear contact at the
//! flare's end (the touchdown event) with its angle-of-attack limit, and a
//! requirement solve's fixed landing start, whose pitch rate follows the
//! vehicle through the impact map.

use super::elastic::Limit;
use super::{block_vehicle, LandingStart, Parts};
use crate::model::dynamics::{air_ix, derot_ix, PhaseKind};
use crate::model::jet::Jet;
use crate::nlp::INF;
use crate::transcription::trajectory::{Block, BlockKind, BLOCK_N};

/// The event blocks of the phases.
pub(super) fn events(parts: &Parts) -> Vec<Block> {
    let mut blocks: Vec<Block> = design_impact(parts).into_iter().collect();
    if let Some(fi) = parts.phase(PhaseKind::Flare) {
        blocks.extend(touchdown(parts, fi));
    }
    blocks
}

/// A requirement solve's fixed landing start: the derotation's first pitch
/// rate from the file's touchdown state through the impact map of the
/// vehicle at the design value.
fn design_impact(parts: &Parts) -> Option<Block> {
    let dv = parts.design_var().first().copied()?;
    if !matches!(parts.start, Some(LandingStart::Fixed(_)))
        || parts.kinds.first() != Some(&PhaseKind::Derotation)
    {
        return None;
    }
    let td = parts.problem.file.landing.touchdown.airborne_state();
    let (th, q, vz) = (td[air_ix::THETA], td[air_ix::Q], td[air_ix::VZ]);
    let q0 = parts.sv(0, 0, derot_ix::Q);
    let (m, dz) = (parts.model.clone(), parts.design.clone());
    Some(Block {
        name: "impact.q".into(),
        interval: None,
        vars: vec![q0.0, dv.0],
        scales: vec![q0.1, dv.1],
        kind: BlockKind::Constraint { lower: vec![0.0], upper: vec![0.0], scale: vec![0.02] },
        f: Box::new(move |z: &[Jet<BLOCK_N>]| {
            let veh = block_vehicle(&m, &dz, z, 1);
            let c = Jet::constant;
            vec![z[0] - m.impact_of(&veh, c(th), c(q), c(vz)).0]
        }),
    })
}

/// At the flare's end (phase `fi`): the main gear on the runway, and the
/// angle of attack at its limit or above (relaxed by its slack in the
/// minimum-violation form).
fn touchdown(parts: &Parts, fi: usize) -> Vec<Block> {
    let p = parts.end(fi);
    let (m, dz) = (parts.model.clone(), parts.design.clone());
    let (z, th) = (parts.sv(fi, p, air_ix::Z), parts.sv(fi, p, air_ix::THETA));
    let ins: Vec<(usize, f64)> = [z, th].into_iter().chain(parts.design_var()).collect();
    let gear = Block {
        name: "touchdown.gear_height".into(),
        interval: None,
        vars: ins.iter().map(|v| v.0).collect(),
        scales: ins.iter().map(|v| v.1).collect(),
        kind: BlockKind::Constraint { lower: vec![0.0], upper: vec![0.0], scale: vec![1.0] },
        f: Box::new(move |z: &[Jet<BLOCK_N>]| {
            let veh = block_vehicle(&m, &dz, z, 2);
            vec![m.gear_height_of(&veh, z[0], z[1])]
        }),
    };
    let (vx, vz) = (parts.sv(fi, p, air_ix::VX), parts.sv(fi, p, air_ix::VZ));
    let alpha_min = parts.problem.file.limits.touchdown.alpha_min_deg.to_radians();
    // The aerodynamic angle of attack: against the air-relative velocity,
    // which in wind needs the touchdown altitude too (in calm air the block
    // keeps its three inputs, and its sparsity).
    let env = parts.model.env;
    let mut ins = vec![vx, vz, th];
    if !env.wind.is_calm() {
        ins.push(z);
    }
    let n_in = ins.len();
    ins.extend(parts.slack(Limit::TouchdownAlphaMin));
    let alpha = Block {
        name: "touchdown.alpha".into(),
        interval: None,
        vars: ins.iter().map(|v| v.0).collect(),
        scales: ins.iter().map(|v| v.1).collect(),
        kind: BlockKind::Constraint { lower: vec![alpha_min], upper: vec![INF], scale: vec![0.1] },
        f: Box::new(move |x: &[Jet<BLOCK_N>]| {
            let ax = if n_in > 3 { env.air_vx(x[0], x[3]) } else { x[0] };
            let alpha = x[2] - x[1].atan2(&ax);
            vec![if x.len() > n_in { alpha + x[n_in] } else { alpha }]
        }),
    };
    vec![gear, alpha]
}
