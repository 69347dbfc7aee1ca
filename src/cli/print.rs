//! The text the commands print: each function formats one kind of output
//! and returns it, so the commands decide where it goes.

use std::collections::BTreeMap;
use std::fmt::Write;
use touchdown::io::compare::Comparison;
use touchdown::io::requirement::{RequirementFile, RequirementPoint};
use touchdown::io::results::{MeshPass, Results, Verdict};
use touchdown::io::sweep::{CaseSummary, Summary};
use touchdown::ipopt::Iteration;
use touchdown::solve::PassStart;

/// The header of one pass's iteration log: which NLP, which mesh, and the
/// columns of [`iteration`].
pub fn iteration_header(p: &PassStart) -> String {
    format!(
        "{} pass {}: {} intervals\n{:>4} {:>14} {:>9} {:>9} {:>8} {:>9}",
        MeshPass::name(p.stage, p.intervals, p.elastic),
        p.pass,
        intervals(p.intervals),
        "iter",
        "objective",
        "inf_pr",
        "inf_du",
        "mu",
        "step"
    )
}

/// One line of IPOPT's iteration log: the primal step size is "step" (IPOPT
/// calls it alpha, which here is the angle of attack); `r` marks the
/// restoration phase.
pub fn iteration(it: &Iteration) -> String {
    format!(
        "{:4} {:>14.7e} {:>9.2e} {:>9.2e} {:>8.1e} {:>9.2e}{}",
        it.iter,
        it.objective,
        it.inf_pr,
        it.inf_du,
        it.mu,
        it.alpha_pr,
        if it.restoration { " r" } else { "" }
    )
}

/// Where each resolved vehicle field and database-given limit of a problem
/// came from, with its value.
pub fn sources(p: &touchdown::Problem) -> String {
    let vehicle = serde_json::to_value(p.model.vehicle.spec()).unwrap_or_default();
    let mut echo = p.echo();
    let mut s = String::from("where each value came from:");
    for (field, source) in &p.sources {
        let value = match field.split_once('.') {
            Some((section, key)) => echo.get_mut(section).and_then(|v| v.get(key)).cloned(),
            None => vehicle.get(field).cloned(),
        };
        let value = value.map_or(String::new(), |v| v.to_string());
        let _ = write!(s, "\n  {field:<28} {value:<24} {source}");
    }
    s
}

/// `glide 140, flare 40`, in flight order.
fn intervals(iv: &BTreeMap<String, usize>) -> String {
    let order = |k: &str| ["glide", "flare", "derotation", "braking"].iter().position(|p| *p == k);
    let mut v: Vec<(&String, &usize)> = iv.iter().collect();
    v.sort_by_key(|(k, _)| order(k));
    v.iter().map(|(k, n)| format!("{k} {n}")).collect::<Vec<_>>().join(", ")
}

/// One mesh pass as solved and verified.
pub fn pass_line(m: &MeshPass) -> String {
    format!(
        "{} pass {}: {} intervals, local error {:.2e}, between nodes {:.2e}, {} in {} iterations, {:.2} s{}{}",
        MeshPass::name(m.stage, &m.intervals, m.elastic),
        m.pass,
        intervals(&m.intervals),
        m.max_local_error,
        m.dense_violation,
        m.status,
        m.iterations,
        m.wall_time_s,
        if m.feasible { ", verified" } else { "" },
        m.worst.as_ref().filter(|_| !m.feasible).map_or(String::new(), |w| format!("; worst {w}"))
    )
}

/// The headline of a results file.
pub fn summary(res: &Results) -> String {
    let mut s = String::new();
    let st = res.solver.clone().unwrap_or_default();
    if let Some(v) = res.verdict {
        let _ = writeln!(s, "{}: verdict {}", res.name, v.as_str());
        if !res.violations.is_empty() {
            let _ = writeln!(s, "  no feasible landing found; the nearest found violates:");
        }
        for x in &res.violations {
            let text = touchdown::report::violation_text(x);
            let more =
                touchdown::ocp::elastic::Limit::from_name(&x.limit).and_then(|l| l.consequence(x.amount));
            let _ = writeln!(s, "    {}", more.map_or(text.clone(), |c| format!("{text}: {c}")));
        }
    }
    let _ = writeln!(
        s,
        "{}: status {}, verified feasible: {}, objective {:.6e}, {} iterations, solve {:.2} s (callbacks {:.2} s), set-up {:.2} s",
        res.name,
        res.status,
        res.feasible,
        res.objective.unwrap_or(f64::NAN),
        st.iterations,
        st.wall_time_s,
        st.eval_time_s,
        st.setup_time_s
    );
    for (k, v) in &res.parameters {
        let _ = writeln!(s, "  {k} = {v:.4}");
    }
    if let Some(td) = &res.touchdown {
        let _ = writeln!(
            s,
            "  touchdown t = {:.1} s, x = {:.0} m: vx {:.2} m/s, vz {:.3} m/s, theta {:.2} deg, alpha {:.2} deg (q after impact {:.2} deg/s)",
            td.time_s, td.x_m, td.vx_mps, td.vz_mps, td.theta_deg, td.alpha_deg, td.q_after_impact_degps
        );
    }
    if let Some(st) = &res.stop {
        let _ = writeln!(
            s,
            "  stop {:.0} m after touchdown in {:.1} s (derotation {:.1} s over {:.0} m, nose contact at {:.2} deg/s)",
            st.distance_m, st.time_s, st.derotation_time_s, st.derotation_distance_m, st.nose_contact_q_degps
        );
    }
    if let Some(v) = &res.verification {
        let _ = writeln!(
            s,
            "  verification: local error {:.2e} (tol {:.0e}; worst {} interval {} {}), constraint violation {:.2e}",
            v.max_local_error,
            v.local_tolerance,
            v.worst_local.phase,
            v.worst_local.index,
            v.worst_local.quantity,
            v.max_constraint_violation
        );
        let _ = writeln!(
            s,
            "  between the nodes: worst {:.2e}, at the events: worst {:.2e} (tol {:.0e}, in the constraints' scales)",
            v.dense_violation, v.event_violation, v.dense_tolerance
        );
        for f in v.dense.iter().chain(&v.events).filter(|f| f.scaled > v.dense_tolerance) {
            let _ = writeln!(
                s,
                "    {} beyond its bound by {:.3e} {} ({} interval {}, t = {:.2} s)",
                f.constraint, f.amount, f.unit, f.phase, f.interval, f.time_s
            );
        }
    }
    let _ = writeln!(s, "  total wall time {:.2} s", res.total_time_s);
    for n in &res.notes {
        let _ = writeln!(s, "  note: {n}");
    }
    for m in &res.mesh_history {
        let _ = writeln!(s, "  mesh: {}", pass_line(m));
    }
    if let Some((k, m)) = touchdown::report::binding(&res.margins) {
        let _ = writeln!(s, "  binding margin: {k} = {}", margin(&k, m));
    }
    s
}

/// A margin as printed: a limit met to the constraints' tolerance (1e-6 of
/// the limit's typical size) is met, and prints as `0.000`, never as a
/// small negative number beside a feasible verdict.
fn margin(name: &str, v: f64) -> String {
    let tol = touchdown::report::VIOLATION_TOLERANCE * touchdown::report::margin_scale(name);
    signed(if v < 0.0 && v >= -tol { 0.0 } else { v }, 3)
}

/// A value with a sign, `0` rather than `-0.000` when it rounds to zero.
fn signed(v: f64, prec: usize) -> String {
    let text = format!("{v:+.prec$}");
    if text.trim_start_matches(['+', '-']).chars().all(|c| c == '0' || c == '.') {
        format!("{:.prec$}", 0.0)
    } else {
        text
    }
}

/// The stages of a shooting result (empty for other methods).
pub fn stages(res: &Results) -> String {
    let mut s = String::new();
    let Some(sh) = &res.shooting else { return s };
    for st in &sh.stages {
        let _ = writeln!(
            s,
            "  {:<9} cost {:.5e}, violation {:.2e}; swarm {} sims {:.1} s (fitness {:.4e}); IPOPT-FD {} in {} it, {} sims {:.1} s; kept {}",
            st.name,
            st.cost,
            st.max_violation,
            st.swarm_simulations,
            st.swarm_time_s,
            st.swarm_fitness,
            st.local_status,
            st.local_iterations,
            st.local_simulations,
            st.local_time_s,
            if st.kept == touchdown::io::results::Kept::Swarm { "swarm" } else { "ipopt" }
        );
    }
    s
}

/// The header of the benchmark table.
pub fn bench_header() -> String {
    format!(
        "{:<22} {:>8} {:>24} {:>7} {:>7} {:>7} {:>7} {:>5} {:>5} {:>6} {:>9} {:>8} {:>8} {:>8} {:>8} {:>8}",
        "problem",
        "mesh",
        "intervals",
        "vars",
        "setup_s",
        "solve_s",
        "total_s",
        "iter",
        "regul",
        "factor",
        "factor_MB",
        "callback",
        "kkt_ms",
        "eval_ms",
        "ipopt_ms",
        "verified"
    )
}

/// One row of the benchmark table; the CPU split is per iteration, in ms.
pub fn bench_row(r: &touchdown::io::bench::BenchRow) -> String {
    let per_iteration = |s: f64| 1e3 * s / r.iterations.max(1) as f64;
    format!(
        "{:<22} {:>8} {:>24} {:>7} {:>7.3} {:>7.3} {:>7.3} {:>5} {:>5} {:>6} {:>9.1} {:>7.1}% {:>8.1} {:>8.1} {:>8.1} {:>8}",
        r.problem,
        r.mesh,
        r.intervals,
        r.variables,
        r.setup_s,
        r.solve_s,
        r.total_s,
        r.iterations,
        r.regularized_iterations,
        r.factorizations,
        r.factor_reals as f64 * 8.0 / 1e6,
        100.0 * r.callback_share,
        per_iteration(r.cpu.search_direction_s),
        per_iteration(r.cpu.evaluations_s),
        per_iteration(r.cpu.ipopt_s()),
        r.verified
    )
}

fn config(c: &CaseSummary) -> String {
    c.config.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" ")
}

/// The line a finished sweep case prints.
pub fn case_line(c: &CaseSummary) -> String {
    format!("case {:03} {}: {} ({}) {}", c.index, config(c), c.verdict.as_str(), c.status, decided(c))
}

/// What decided a case: the binding margin of a feasible one, the
/// violations of an infeasible one, the error of a failed one.
fn decided(c: &CaseSummary) -> String {
    match c.verdict {
        touchdown::io::results::Verdict::Infeasible => c
            .violations
            .iter()
            .map(|v| format!("{} +{:.4}", v.limit, v.amount))
            .collect::<Vec<_>>()
            .join(", "),
        _ => c
            .binding
            .as_ref()
            .map(|(k, v)| format!("binding {k} {}", margin(k, *v)))
            .or(c.error.clone())
            .unwrap_or_default(),
    }
}

/// The feasibility map of a sweep summary as text: one line per case, then
/// the requirement read-out.
pub fn sweep_summary(summary: &Summary) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} cases finished: {} feasible, {} infeasible, {} undecided ({} failed); case time {:.1} s, wall {:.1} s",
        summary.finished,
        summary.feasible,
        summary.infeasible,
        summary.undecided,
        summary.failed,
        summary.case_time_s,
        summary.wall_time_s
    );
    for c in &summary.cases {
        // Under dispersions: the probability of landing beside the verdict.
        let p = c.dispersions.as_ref().map_or(String::new(), |d| match (d.estimate, d.interval) {
            (Some(e), Some([lo, hi])) => format!("; P(land) {e:.3} [{lo:.3}, {hi:.3}] of {}", d.samples),
            _ => format!("; P(land) -: {}", d.notes.join("; ")),
        });
        let _ = writeln!(
            s,
            "  {:03} {:<48} {:<10} {:<26} {}{p}",
            c.index,
            config(c),
            c.verdict.as_str(),
            c.status,
            decided(c)
        );
    }
    for (title, list) in [
        ("smallest feasible wing area", &summary.min_wing_area_m2),
        ("smallest feasible XLD", &summary.min_xld),
    ] {
        if list.is_empty() {
            continue;
        }
        let _ = writeln!(s, "{title}:");
        for r in list {
            let at: Vec<String> = r.at.iter().map(|(k, v)| format!("{k}={v}")).collect();
            let _ = writeln!(
                s,
                "  {:<40} {}",
                at.join(" "),
                r.smallest_feasible.map_or("none in the grid".into(), |v| format!("{v}"))
            );
        }
    }
    s
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or("-".into(), |v| format!("{v:.prec$}"))
}

/// The comparison table.
pub fn comparison(c: &Comparison) -> String {
    let mut s = format!(
        "{:<20} {:<11} {:<28} {:>10} {:>6} {:>11} {:>7} {:>7} {:>6} {:>7} {:>9} {:>9} {:>9} {:>6}\n",
        "case",
        "method",
        "status",
        "verdict",
        "limits",
        "objective",
        "vx m/s",
        "vz m/s",
        "th deg",
        "stop m",
        "violation",
        "time s",
        "evals",
        "iters"
    );
    for r in &c.rows {
        let mut status = match &r.error {
            Some(e) => format!("{}: {e}", r.status),
            None => r.status.to_string(),
        };
        status.truncate(28);
        let _ = writeln!(
            s,
            "{:<20} {:<11} {:<28} {:>10} {:>6} {:>11} {:>7} {:>7} {:>6} {:>7} {:>9} {:>9.2} {:>9} {:>6}",
            r.case,
            r.method.as_str(),
            status,
            r.verdict.as_str(),
            if r.limits_met { "yes" } else { "no" },
            r.objective.map_or("-".into(), |v| format!("{v:.4e}")),
            opt(r.touchdown_vx_mps, 2),
            opt(r.touchdown_vz_mps, 3),
            opt(r.touchdown_theta_deg, 2),
            opt(r.stop_distance_m, 0),
            r.violation.map_or("-".into(), |v| format!("{v:.1e}")),
            r.wall_time_s,
            r.evaluations,
            r.iterations
        );
    }
    s += "totals:\n";
    for t in &c.totals {
        let _ = writeln!(
            s,
            "  {:<11} {} cases, {} feasible, {} infeasible, {} within every limit, {:.1} s, {} evaluations, {} IPOPT iterations",
            t.method.as_str(),
            t.cases,
            t.feasible,
            t.infeasible,
            t.limits_met,
            t.wall_time_s,
            t.evaluations,
            t.iterations
        );
    }
    if let (Some(a), Some(b)) = (c.totals.first(), c.totals.get(1)) {
        if a.wall_time_s > 0.0 {
            let _ = writeln!(
                s,
                "  wall-time ratio {} / {}: {:.1}",
                b.method.as_str(),
                a.method.as_str(),
                b.wall_time_s / a.wall_time_s
            );
        }
    }
    for n in &c.notes {
        let _ = writeln!(s, "note: {n}");
    }
    s
}

/// The fixed parameters of a requirement point, `mass_kg 55000, xld 1.5`.
fn point_at(p: &RequirementPoint) -> String {
    at_label(&p.at)
}

/// A grid point's fixed parameters, `field value, ...`.
pub fn at_label(at: &std::collections::BTreeMap<String, f64>) -> String {
    at.iter().map(|(k, v)| format!("{k} {v}")).collect::<Vec<_>>().join(", ")
}

/// The robust search's answer, in a few words.
fn robust_answer(field: &str, r: &touchdown::io::requirement::RobustPoint) -> String {
    use touchdown::io::requirement::RobustVerdict;
    let p = format!("{}/{} [{:.4}, {:.4}]", r.landed, r.samples, r.interval[0], r.interval[1]);
    match (r.verdict, r.value) {
        (RobustVerdict::Reached, Some(v)) => format!(
            "robust {field} {v:.4} (margin {:+.4}), landed {p}{}",
            r.margin.unwrap_or(f64::NAN),
            if r.monotone { "" } else { ", NOT MONOTONE" }
        ),
        (RobustVerdict::NotReached, _) => format!(
            "robust: not reached; best {} landed {p}{}",
            r.best_value.map_or("-".to_string(), |v| format!("{v:.4}")),
            r.failing_below.first().map_or(String::new(), |(l, n)| format!(", most failed {l} ({n})"))
        ),
        _ => "robust: no nominal requirement".to_string(),
    }
}

/// What a requirement point found, in a few words.
fn point_answer(field: &str, p: &RequirementPoint) -> String {
    match (p.verdict, p.value) {
        (Verdict::Feasible, Some(v)) => {
            let end = if p.at_range_end { " (range end)" } else { "" };
            let by = p.binding.first().map_or(String::new(), |b| format!(", limited by {}", b.name));
            format!("{field} {v:.4}{end}{by}")
        }
        (Verdict::Infeasible, _) => "none in range".to_string(),
        _ => format!("undecided: {}", p.notes.last().map_or("", String::as_str)),
    }
}

/// One line as a requirement point finishes.
pub fn requirement_row(i: usize, n: usize, field: &str, p: &RequirementPoint) -> String {
    let robust = p.robust.as_ref().map_or(String::new(), |r| {
        format!("; {} ({} flights, {:.1} s)", robust_answer(field, r), r.flights, r.wall_time_s)
    });
    format!(
        "  [{}/{n}] {}: {} ({} iterations, {:.1} s){robust}",
        i + 1,
        point_at(p),
        point_answer(field, p),
        p.iterations,
        p.wall_time_s
    )
}

/// The requirement table.
pub fn requirement_table(f: &RequirementFile) -> String {
    let field = f.param.map_or("value", |p| p.field());
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} {field}, {} point(s), wall {:.1} s",
        if f.maximize { "largest" } else { "smallest" },
        f.points.len(),
        f.wall_time_s
    );
    let _ = writeln!(s, "  {:<32} {:<10} {:>14}  limited by", "at", "verdict", field);
    for p in &f.points {
        let value =
            p.value.map_or("-".to_string(), |v| format!("{v:.4}{}", if p.at_range_end { "*" } else { "" }));
        let by: Vec<&str> = p.binding.iter().take(2).map(|b| b.name.as_str()).collect();
        let _ =
            writeln!(s, "  {:<32} {:<10} {:>14}  {}", point_at(p), p.verdict.as_str(), value, by.join(", "));
    }
    if let Some(r) = &f.robust {
        let _ = writeln!(
            s,
            "robust at P >= {} ({} confidence, {} flights per trial, seed {}):",
            r.probability, r.confidence, r.samples, r.seed
        );
        for p in &f.points {
            if let Some(rp) = &p.robust {
                let _ = writeln!(s, "  {:<32} {}", point_at(p), robust_answer(field, rp));
            }
        }
    }
    if f.points.iter().any(|p| p.at_range_end) {
        let _ = writeln!(s, "  * the end of the searched range: the requirement is there or beyond it");
    }
    s
}

#[cfg(test)]
mod tests {
    use super::signed;

    #[test]
    fn a_limit_met_to_the_tolerance_prints_a_zero_margin() {
        // The normal load's typical size is 1e5 N: 0.008 N below zero is
        // within its 0.1 N tolerance, 1 N below is not.
        assert_eq!(super::margin("normal_load_n", -0.008), "0.000");
        assert_eq!(super::margin("normal_load_n", -1.0), "-1.000");
        assert_eq!(super::margin("alpha_max_deg", -0.25), "-0.250");
    }

    #[test]
    fn a_margin_that_rounds_to_zero_prints_as_zero() {
        assert_eq!(signed(-0.0001, 3), "0.000");
        assert_eq!(signed(0.0004, 3), "0.000");
        assert_eq!(signed(-0.25, 3), "-0.250");
        assert_eq!(signed(2.0, 1), "+2.0");
    }
}
