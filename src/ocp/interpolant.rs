//! The interpolant rows of the controls: one linear row per interval and
//! bounded control that keeps Hermite-Simpson's control quadratic, not only
//! its points, within the control's bounds.

use crate::model::jet::Jet;
use crate::nlp::INF;
use crate::transcription::phase::PhaseNlp;
use crate::transcription::trajectory::{Block, BlockKind, BLOCK_N};
use crate::transcription::Scheme;

/// Hermite-Simpson's control on an interval is the quadratic through its
/// node, midpoint and node values `a, m, b`; bounds on those three points
/// leave it free to overshoot between them (by up to `|a - b| / 8` when
/// `a = m` sits on a rate limit, whatever the mesh). In Bernstein form its
/// coefficients are `a`, `c = 2m - (a + b) / 2` and `b`, and the quadratic
/// lies in their convex hull: bounding `c` as well (one linear row per
/// interval and control) keeps the whole interpolant, the control the
/// verification flies, within the control's bounds. Trapezoidal controls
/// are linear and need no row.
///
/// With `a`, `b` and `c` bounded, the midpoint `m = (a + 2c + b) / 4` is
/// within the bounds at every feasible point, so its own box bound goes
/// (loosened to half the range beyond each side, which only keeps iterates
/// finite). Kept, it is active together with the row and the node bounds
/// wherever the control rides its limit (`a = m = b = c` on the bound):
/// four active constraints on three variables, whose gradients are
/// dependent (docs/model.md, "Scales and the verification rule", has what
/// that cost). Returns the rows and the loosened `(variable, lower, upper)`
/// (scaled).
pub(super) fn interpolant_bounds(phase: usize, ph: &dyn PhaseNlp) -> (Vec<Block>, Vec<(usize, f64, f64)>) {
    let spec = ph.spec();
    if spec.method != Scheme::HermiteSimpson {
        return (Vec::new(), Vec::new());
    }
    let mut out = Vec::new();
    let mut loosened = Vec::new();
    for (j, &(lo, hi)) in spec.control_bounds.iter().enumerate() {
        if lo <= -INF && hi >= INF {
            continue;
        }
        let sc = spec.control_scale[j];
        let two_sided = lo > -INF && hi < INF;
        let w = 0.5 * (hi - lo);
        for k in 0..spec.intervals() {
            let vars =
                vec![ph.control_var(2 * k, j), ph.control_var(2 * k + 1, j), ph.control_var(2 * k + 2, j)];
            if two_sided {
                loosened.push((vars[1], (lo - w) / sc, (hi + w) / sc));
            }
            out.push(Block {
                name: format!("{}.{}.interpolant", spec.name, spec.control_names[j]),
                interval: Some((phase, k)),
                vars,
                scales: vec![sc; 3],
                kind: BlockKind::Constraint { lower: vec![lo], upper: vec![hi], scale: vec![sc] },
                f: Box::new(|z: &[Jet<BLOCK_N>]| vec![z[1] * 2.0 - (z[0] + z[2]) * 0.5]),
            });
        }
    }
    (out, loosened)
}
