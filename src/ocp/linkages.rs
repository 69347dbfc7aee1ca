//! The linkages between consecutive phases: continuity of the states, the
//! glide's end at the flare altitude, and at touchdown the impact map
//! (`x` restarts at the runway's origin; the pitch rate jumps).

use super::{block_vehicle, OcpError, Parts};
use crate::model::dynamics::{air_ix, brake_ix, derot_ix, PhaseKind};
use crate::model::jet::Jet;
use crate::transcription::trajectory::{Block, BlockKind, BLOCK_N};

/// A linear block `a - b = 0` between two variables (continuity).
fn continuity(name: String, a: (usize, f64), b: (usize, f64), scale: f64) -> Block {
    Block {
        name,
        interval: None,
        vars: vec![a.0, b.0],
        scales: vec![a.1, b.1],
        kind: BlockKind::Constraint { lower: vec![0.0], upper: vec![0.0], scale: vec![scale] },
        f: Box::new(|z: &[Jet<BLOCK_N>]| vec![z[0] - z[1]]),
    }
}

/// Every linkage of the phases, pair by pair in flight order.
pub(super) fn linkages(parts: &Parts) -> Result<Vec<Block>, OcpError> {
    let mut blocks = Vec::new();
    for w in 0..parts.kinds.len().saturating_sub(1) {
        match (parts.kinds[w], parts.kinds[w + 1]) {
            (PhaseKind::Glide, PhaseKind::Flare) => glide_flare(parts, w, &mut blocks),
            (PhaseKind::Flare, PhaseKind::Derotation) => impact(parts, w, &mut blocks),
            (PhaseKind::Derotation, PhaseKind::Braking) => nose_contact(parts, w, &mut blocks),
            (ka, kb) => return Err(OcpError::Sequence(ka.name(), kb.name())),
        }
    }
    Ok(blocks)
}

/// Glide `a` to flare: every state continuous, and the glide ends with the
/// CG `h_flare` above the runway.
fn glide_flare(parts: &Parts, a: usize, blocks: &mut Vec<Block>) {
    let (pa, b) = (parts.end(a), a + 1);
    let names = &parts.phases[a].spec().state_names;
    for (i, name) in names.iter().enumerate() {
        let scale = parts.phases[b].spec().state_scale[i];
        blocks.push(continuity(format!("glide_flare.{name}"), parts.sv(b, 0, i), parts.sv(a, pa, i), scale));
    }
    let z = parts.sv(a, pa, air_ix::Z);
    let Some(hf) = parts.index.h_flare.map(|k| parts.param_var(k)) else { return };
    let runway = parts.problem.model.env.runway_elevation_m;
    blocks.push(Block {
        name: "glide_end_altitude".into(),
        interval: None,
        vars: vec![z.0, hf.0],
        scales: vec![z.1, hf.1],
        kind: BlockKind::Constraint { lower: vec![0.0], upper: vec![0.0], scale: vec![100.0] },
        f: Box::new(move |z: &[Jet<BLOCK_N>]| vec![z[0] - z[1] - runway]),
    });
}

/// Flare `a` to derotation: `vx`, `theta`, `db`, `de` continuous (`x`
/// restarts at the runway's origin), and the pitch rate through the impact
/// map of the vehicle (at the design value, in a requirement solve).
fn impact(parts: &Parts, a: usize, blocks: &mut Vec<Block>) {
    let (pa, b) = (parts.end(a), a + 1);
    let pairs = [
        (air_ix::VX, derot_ix::VX),
        (air_ix::THETA, derot_ix::THETA),
        (air_ix::DB, derot_ix::DB),
        (air_ix::DE, derot_ix::DE),
    ];
    continuous(parts, a, "impact", &pairs, blocks);
    let (m, dz) = (parts.model.clone(), parts.design.clone());
    let ins = [
        parts.sv(a, pa, air_ix::THETA),
        parts.sv(a, pa, air_ix::Q),
        parts.sv(a, pa, air_ix::VZ),
        parts.sv(b, 0, derot_ix::Q),
    ];
    let ins: Vec<(usize, f64)> = ins.into_iter().chain(parts.design_var()).collect();
    blocks.push(Block {
        name: "impact.q".into(),
        interval: None,
        vars: ins.iter().map(|v| v.0).collect(),
        scales: ins.iter().map(|v| v.1).collect(),
        kind: BlockKind::Constraint { lower: vec![0.0], upper: vec![0.0], scale: vec![0.02] },
        f: Box::new(move |z: &[Jet<BLOCK_N>]| {
            let veh = block_vehicle(&m, &dz, z, 4);
            vec![z[3] - m.impact_of(&veh, z[0], z[1], z[2]).0]
        }),
    });
}

/// Derotation `a` to braking at nose-gear contact: `x`, `vx`, `db`, `de`
/// continuous.
fn nose_contact(parts: &Parts, a: usize, blocks: &mut Vec<Block>) {
    let pairs = [
        (derot_ix::X, brake_ix::X),
        (derot_ix::VX, brake_ix::VX),
        (derot_ix::DB, brake_ix::DB),
        (derot_ix::DE, brake_ix::DE),
    ];
    continuous(parts, a, "nose_contact", &pairs, blocks);
}

/// Continuity of the states `pairs` (phase `a`'s, the next phase's) from
/// the end of phase `a` to the start of the next, each block named
/// `NAME.STATE` after the next phase's state.
fn continuous(parts: &Parts, a: usize, name: &str, pairs: &[(usize, usize)], blocks: &mut Vec<Block>) {
    let (pa, b) = (parts.end(a), a + 1);
    let spec = parts.phases[b].spec();
    for &(ia, ib) in pairs {
        let row = format!("{name}.{}", spec.state_names[ib]);
        blocks.push(continuity(row, parts.sv(b, 0, ib), parts.sv(a, pa, ia), spec.state_scale[ib]));
    }
}
