//! The NLP's static parameters, after the phases' variables and in this
//! order: the descent's `gamma0` and `h_flare` (with a glide), the design
//! variable of a requirement solve, and the minimum-violation form's
//! slacks, one per relaxed limit. [`ParamIndex`] says where each is, so
//! that no one finds a parameter by its name or its position.

use super::elastic::{Limit, AIR_PATH_LIMITS, TOUCHDOWN_LIMITS};
use super::{Formulation, Statics};
use crate::io::problem::Problem;
use crate::model::dynamics::PhaseKind;
use crate::nlp::INF;
use crate::transcription::trajectory::Param;

/// Where each static parameter is among the NLP's parameters.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamIndex {
    /// `gamma0`, with a glide.
    pub gamma0: Option<usize>,
    /// `h_flare`, with a glide.
    pub h_flare: Option<usize>,
    /// The design variable of a requirement solve.
    pub design: Option<usize>,
    /// The minimum-violation form's slacks: each limit and its parameter
    /// (empty in the problem's own form).
    pub slacks: Vec<(Limit, usize)>,
}

impl ParamIndex {
    /// The slack of `limit`, if the NLP relaxes it.
    pub fn slack(&self, limit: Limit) -> Option<usize> {
        self.slacks.iter().find(|s| s.0 == limit).map(|s| s.1)
    }
}

/// The limits the minimum-violation form of the phases `kinds` relaxes.
fn relaxed_limits(kinds: &[PhaseKind]) -> Vec<Limit> {
    let mut limits: Vec<Limit> = Vec::new();
    if kinds.iter().any(|k| k.airborne()) {
        limits.extend(AIR_PATH_LIMITS);
    }
    if kinds.contains(&PhaseKind::Flare) {
        limits.extend(TOUCHDOWN_LIMITS);
    }
    if kinds.contains(&PhaseKind::Derotation) {
        limits.push(Limit::NoseContactQ);
    }
    if kinds.contains(&PhaseKind::Braking) {
        limits.push(Limit::StopDistance);
    }
    if kinds.iter().any(|k| !k.airborne()) {
        limits.push(Limit::NormalLoad);
    }
    limits
}

/// The static parameters of the NLP of `kinds`, started at `statics`
/// (clamped into their bounds); each slack starts at zero and is raised to
/// the guess's violation once the NLP is built.
pub fn parameters(
    problem: &Problem,
    kinds: &[PhaseKind],
    statics: Statics,
    formulation: Formulation,
) -> (Vec<Param>, ParamIndex) {
    let d = &problem.file.descent;
    let mut params = Vec::new();
    let mut index = ParamIndex::default();
    if kinds.contains(&PhaseKind::Glide) {
        let g0 = d.gamma0_range_deg.map_or((d.gamma0_deg, d.gamma0_deg), |r| (r[0], r[1]));
        let hf = d.h_flare_range_m.map_or((d.h_flare_m, d.h_flare_m), |r| (r[0], r[1]));
        let pg = statics.descent.unwrap_or([d.gamma0_deg.to_radians(), d.h_flare_m]);
        index.gamma0 = Some(params.len());
        params.push(Param {
            name: "gamma0".into(),
            value: pg[0].clamp(g0.0.to_radians(), g0.1.to_radians()),
            bounds: (g0.0.to_radians(), g0.1.to_radians()),
            scale: 0.3,
        });
        index.h_flare = Some(params.len());
        params.push(Param {
            name: "h_flare".into(),
            value: pg[1].clamp(hf.0, hf.1),
            bounds: hf,
            scale: 1000.0,
        });
    }
    if let Some(g) = problem.design.as_ref() {
        let reference = g.reference();
        let start = statics.design.unwrap_or(reference).clamp(g.range[0], g.range[1]);
        index.design = Some(params.len());
        params.push(Param {
            name: format!("design.{}", g.design.param.field()),
            value: start,
            bounds: (g.range[0], g.range[1]),
            scale: reference,
        });
    }
    if formulation == Formulation::Elastic {
        for l in relaxed_limits(kinds) {
            index.slacks.push((l, params.len()));
            params.push(Param { name: l.param_name(), value: 0.0, bounds: (0.0, INF), scale: l.scale_si() });
        }
    }
    (params, index)
}
