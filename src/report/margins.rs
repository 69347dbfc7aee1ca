//! Signed margins to every limit (positive: inside), in each limit's own
//! unit, and the one rule that names the binding one.

use crate::io::problem::Limits;
pub use crate::io::results::{binding, margin_scale};
use crate::io::results::{PhaseResult, StopResult, TouchdownResult};
use std::collections::BTreeMap;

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_binding_margin_is_judged_relative_to_its_scale() {
        // 40 m of runway left is less than 2 deg of pitch left, relative to
        // their scales (0.04 against 0.2); the raw minimum would say pitch.
        let m: BTreeMap<String, f64> =
            [("stop_distance_m".to_string(), 40.0), ("touchdown_theta_max_deg".to_string(), 2.0)].into();
        assert_eq!(binding(&m), Some(("stop_distance_m".to_string(), 40.0)));
        let m: BTreeMap<String, f64> =
            [("stop_distance_m".to_string(), 500.0), ("touchdown_theta_max_deg".to_string(), 2.0)].into();
        assert_eq!(binding(&m), Some(("touchdown_theta_max_deg".to_string(), 2.0)));
        assert_eq!(binding(&BTreeMap::new()), None);
    }
}
