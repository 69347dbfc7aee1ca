//! Starts read from a results file: its phases as guesses, its mesh and
//! its static parameters (`touchdown solve --warm-start`, a sweep's
//! continuation, a requirement solve's start).

use super::CollocationError;
use crate::io::results::{PhaseResult, Results};
use crate::model::dynamics::PhaseKind;
use crate::ocp::Mesh;
use crate::transcription::phase::PhaseTrajectory;
use crate::transcription::Scheme;
use std::collections::BTreeMap;

/// A results phase as a guess (units converted back to SI).
pub fn result_to_guess(kind: PhaseKind, ph: &PhaseResult) -> Result<PhaseTrajectory, CollocationError> {
    let n = ph.t.len();
    let bad = |m: String| CollocationError::WarmStart(m);
    if n < 2 {
        return Err(bad(format!("phase {} has {n} samples", ph.name)));
    }
    let col = |map: &BTreeMap<String, Vec<f64>>, name: &str, k: f64| -> Result<Vec<f64>, CollocationError> {
        let v = map.get(name).ok_or_else(|| bad(format!("phase {} lacks {name}", ph.name)))?;
        if v.len() != n {
            return Err(bad(format!("phase {}: {name} has {} samples, t has {n}", ph.name, v.len())));
        }
        if v.iter().any(|x| !x.is_finite()) {
            return Err(bad(format!("phase {}: {name} is not finite", ph.name)));
        }
        Ok(v.iter().map(|x| x / k).collect())
    };
    let xs: Vec<Vec<f64>> =
        kind.states().iter().map(|(name, k)| col(&ph.states, name, *k)).collect::<Result<_, _>>()?;
    let us: Vec<Vec<f64>> =
        kind.controls().iter().map(|(name, k)| col(&ph.controls, name, *k)).collect::<Result<_, _>>()?;
    Ok(PhaseTrajectory::from_samples(
        &ph.t,
        (0..n).map(|i| xs.iter().map(|c| c[i]).collect()).collect(),
        (0..n).map(|i| us.iter().map(|c| c[i]).collect()).collect(),
    ))
}

/// The mesh of a results file's phases (interval fractions from the node
/// times), for continuation: a neighbour's refined mesh is a good start.
pub fn warm_mesh(warm: &Results, kinds: &[PhaseKind], method: Scheme) -> Option<Mesh> {
    kinds
        .iter()
        .map(|k| {
            let ph = warm.phases.iter().find(|p| p.name == k.name())?;
            let (t0, t1) = (*ph.t.first()?, *ph.t.last()?);
            let step = match method {
                Scheme::HermiteSimpson if ph.t.len() % 2 == 1 => 2,
                Scheme::Trapezoidal => 1,
                _ => return None,
            };
            let nodes: Vec<f64> = ph.t.iter().step_by(step).map(|t| (t - t0) / (t1 - t0)).collect();
            let fr: Vec<f64> = nodes.windows(2).map(|w| w[1] - w[0]).collect();
            (fr.len() >= 2 && fr.iter().all(|f| *f > 0.0)).then_some(fr)
        })
        .collect()
}

/// A results file's `gamma0` (rad) and `h_flare` (m), when it has them.
pub fn descent_params(r: &Results) -> Option<[f64; 2]> {
    Some([r.parameters.get("gamma0_deg")?.to_radians(), *r.parameters.get("h_flare_m")?])
}

/// A results file's phases of `kinds` as guesses.
pub fn warm_guesses(warm: &Results, kinds: &[PhaseKind]) -> Result<Vec<PhaseTrajectory>, CollocationError> {
    kinds
        .iter()
        .map(|&k| {
            let ph = warm.phases.iter().find(|p| p.name == k.name()).ok_or_else(|| {
                CollocationError::WarmStart(format!("the warm-start file has no phase {}", k.name()))
            })?;
            result_to_guess(k, ph)
        })
        .collect()
}
