//! The results file of one or more solved NLPs: their trajectories through
//! the one results builder ([`crate::report::results`]), the solver
//! statistics summed over them, and the re-integration's verification.

use super::attempt::Solved;
use crate::io::problem::Problem;
use crate::io::results::{IntervalChecks, MeshPass, Method, Results, SolverStats, Status, WorstEntry};
use crate::model::dynamics::PhaseKind;
use crate::report::{self, Samples};
use crate::transcription::phase::PhaseTrajectory;
use std::collections::BTreeMap;

/// Puts a solve's mesh passes into its results file, with
/// `solver.iterations` their sum: every pass of every NLP the answer took
/// (docs/results.md), where [`results`] sees only the NLPs reported.
pub fn attach_history(res: &mut Results, history: Vec<MeshPass>) {
    if let Some(st) = res.solver.as_mut() {
        st.iterations = history.iter().map(|m| m.iterations).sum();
    }
    res.mesh_history = history;
}

fn worst(name: &str, index: usize, quantity: &str, value: f64) -> WorstEntry {
    WorstEntry { phase: name.into(), index, quantity: quantity.into(), value }
}

/// Assembles the results file of one or more solved NLPs (in order).
pub fn results(problem: &Problem, solved: &[Solved]) -> Results {
    let mut stats = SolverStats::default();
    let mut statuses = Vec::new();
    let mut objective = 0.0;
    let mut t_offset = 0.0;
    let mut parameters = BTreeMap::new();
    let mut trajectories: Vec<(PhaseKind, Vec<f64>, PhaseTrajectory)> = Vec::new();
    for s in solved {
        let r = &s.report;
        statuses.push(r.status.clone());
        stats.iterations += r.iterations as i64;
        stats.wall_time_s += r.wall_time_s;
        stats.eval_time_s += r.eval_time_s;
        stats.setup_time_s += s.setup_s;
        stats.constraint_violation = stats.constraint_violation.max(r.constraint_violation);
        stats.variables += r.x.len();
        stats.constraints += r.g.len();
        for (k, v) in [
            ("objective", r.counts.objective),
            ("gradient", r.counts.gradient),
            ("constraints", r.counts.constraints),
            ("jacobian", r.counts.jacobian),
            ("hessian", r.counts.hessian),
            ("failed", r.counts.failed),
        ] {
            *stats.evaluations.entry(k.into()).or_insert(0) += v;
        }
        objective += r.objective / s.transcribed.nlp.objective_scale;
        let statics = s.params();
        if let Some([g0, hf]) = statics.descent {
            parameters.insert("gamma0_deg".to_string(), g0.to_degrees());
            parameters.insert("h_flare_m".to_string(), hf);
        }
        if let (Some(v), Some(g)) = (statics.design, &problem.design) {
            parameters.insert(g.design.param.field().to_string(), v);
        }
        for (traj, kind) in s.trajectories().into_iter().zip(&s.transcribed.kinds) {
            let t: Vec<f64> = traj.t.iter().map(|x| t_offset + x * traj.duration).collect();
            t_offset += traj.duration;
            trajectories.push((*kind, t, traj));
        }
    }
    let samples: Vec<Samples> =
        trajectories.iter().map(|(k, t, tr)| Samples { kind: *k, t, x: &tr.x, u: &tr.u }).collect();
    let mut res = report::results(problem, Method::Collocation, &samples);
    // The builder judged the data excursion; the re-integration adds the rest.
    let mut ver = res.verification.take().unwrap_or_default();
    for c in solved.iter().flat_map(|s| &s.checks) {
        if c.max_local_error >= ver.max_local_error {
            ver.max_local_error = c.max_local_error;
            ver.worst_local = worst(&c.name, c.worst_interval, &c.worst_state, c.max_local_error);
        }
        ver.drift.insert(c.name.clone(), c.drift);
        ver.intervals.insert(
            c.name.clone(),
            IntervalChecks { local_error: c.local_errors.clone(), dense: c.dense_errors.clone() },
        );
        if let Some((k, t, why)) = &c.drift_escape {
            res.notes.push(format!(
                "{}: the open-loop replay (reported, not judged) left the model's domain in interval {k} \
                 (t = {t:.2} s: {why}); its drift is the drift before it",
                c.name
            ));
        }
        ver.dense.extend(c.dense.iter().cloned());
        if c.resimulated_violation >= ver.resimulated_violation {
            ver.resimulated_violation = c.resimulated_violation;
            ver.worst_resimulated =
                worst(&c.name, c.worst_resimulated.0, &c.worst_resimulated.1, c.resimulated_violation);
        }
    }
    ver.events = solved.iter().flat_map(|s| s.events.iter().cloned()).collect();
    ver.dense.sort_by(|a, b| b.scaled.total_cmp(&a.scaled));
    ver.events.sort_by(|a, b| b.scaled.total_cmp(&a.scaled));
    ver.dense_violation = ver.dense.first().map_or(0.0, |f| f.scaled);
    ver.event_violation = ver.events.first().map_or(0.0, |f| f.scaled);
    ver.dense_tolerance = report::DENSE_TOLERANCE;
    ver.max_constraint_violation = stats.constraint_violation;
    stats.objective = objective;
    stats.status = statuses.into_iter().find(|s| !s.is_success()).unwrap_or(Status::SUCCEEDED);
    res.status = stats.status.clone();
    res.objective = Some(objective);
    res.feasible = solved.iter().all(|s| s.verified);
    res.parameters = parameters;
    res.solver = Some(stats);
    res.verification = Some(ver);
    res
}
