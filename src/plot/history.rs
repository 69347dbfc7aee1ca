//! Time histories of one results file: the descent (glide and flare,
//! thesis Figures 5.5-5.13) and the landing (derotation and braking,
//! 5.14-5.19) on one time line from the glide's start, each phase shaded.
//!
//! A limit is drawn where it holds: a path limit over the phases it holds
//! in, a touchdown limit as the allowed interval at touchdown, the
//! nose-contact limit at nose-gear contact, the stopping distance at the
//! stop. The title says the verdict; the binding limit (feasible) or every
//! violated one (infeasible: the nearest landing found) is named with its
//! amount in the panel that shows it, and its value is marked.

use super::{named, series, Bar, Figure, Mark, NamedFigure, Panel, Series, Shade, Span};
use crate::io::problem::{Limits, ProblemFile};
use crate::io::results::{binding, margin_unit, on_the_limit, PhaseResult, Results, Verdict, Violation};

/// A number with about four significant digits.
pub(super) fn num(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e5).contains(&a) {
        format!("{v:.2e}")
    } else if a >= 100.0 {
        format!("{v:.1}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

/// The verdict as a title says it.
fn verdict_words(res: &Results) -> String {
    let verdict = res.verdict.unwrap_or(if res.feasible { Verdict::Feasible } else { Verdict::Undecided });
    match verdict {
        Verdict::Feasible => match binding(&res.margins) {
            Some((k, v)) if on_the_limit(&k, v) => {
                format!("verified feasible; binding: {k} (on the limit)")
            }
            Some((k, v)) => format!("verified feasible; binding: {k}, margin {} {}", num(v), margin_unit(&k)),
            None => "verified feasible".into(),
        },
        Verdict::Infeasible => {
            let n = res.violations.len();
            match res.violations.first() {
                Some(v) => format!(
                    "infeasible: the nearest landing found, {} violated ({} by {} {}{})",
                    n,
                    v.limit,
                    num(v.amount),
                    v.unit,
                    if n > 1 { ", each in its panel" } else { "" }
                ),
                None => "infeasible: the nearest landing found".into(),
            }
        }
        Verdict::Undecided => format!("undecided ({}): not verified", res.status.name().replace('_', " ")),
    }
}

fn limits_of(res: &Results) -> Limits {
    serde_json::from_value::<ProblemFile>(res.problem.clone()).map(|p| p.limits).unwrap_or_default()
}

fn get(ph: &[&PhaseResult], key: &str) -> (Vec<f64>, Vec<f64>) {
    let mut t = Vec::new();
    let mut v = Vec::new();
    for p in ph {
        if let Some(s) = p.states.get(key).or_else(|| p.derived.get(key)).or_else(|| p.controls.get(key)) {
            t.extend_from_slice(&p.t);
            v.extend_from_slice(s);
        }
    }
    (t, v)
}

fn line(label: &str, ph: &[&PhaseResult], key: &str, scale: f64) -> Series {
    let (t, v) = get(ph, key);
    let v: Vec<f64> = v.iter().map(|x| x * scale).collect();
    series(label, &t, &v)
}

/// What a panel says of the binding or violated limits among `keys`.
struct Judged<'a> {
    res: &'a Results,
    binding: Option<(String, f64)>,
}

impl Judged<'_> {
    fn violation(&self, key: &str) -> Option<&Violation> {
        self.res.violations.iter().find(|v| v.limit == key)
    }

    /// A limit this trajectory misses without a verdict that says so (an
    /// undecided solve): its margin is negative beyond the NLP's tolerance.
    fn missed(&self, key: &str) -> Option<f64> {
        let m = *self.res.margins.get(key)?;
        (m < 0.0 && !on_the_limit(key, m)).then_some(-m)
    }

    /// The panel title with the binding margin or the violations among
    /// the panel's limits.
    fn title(&self, title: &str, keys: &[&str]) -> String {
        let mut bad: Vec<String> = keys
            .iter()
            .filter_map(|k| self.violation(k))
            .map(|v| format!("{} violated by {} {}", v.limit, num(v.amount), v.unit))
            .collect();
        if self.res.violations.is_empty() {
            bad.extend(keys.iter().filter_map(|k| {
                self.missed(k).map(|m| format!("{k} missed by {} {}", num(m), margin_unit(k)))
            }));
        }
        if !bad.is_empty() {
            return format!("{title}: {}", bad.join("; "));
        }
        match &self.binding {
            Some((k, v)) if keys.contains(&k.as_str()) && self.res.violations.is_empty() => {
                if on_the_limit(k, *v) {
                    format!("{title} (binding: on the limit)")
                } else {
                    format!("{title} (binding: margin {} {})", num(*v), margin_unit(k))
                }
            }
            _ => title.to_string(),
        }
    }

    fn bad(&self, keys: &[&str]) -> bool {
        keys.iter().any(|k| self.violation(k).is_some() || self.missed(k).is_some())
    }
}

fn panel(title: String, y_label: &str, series: Vec<Series>) -> Panel {
    Panel {
        title,
        x_label: "time from the glide's start, s".into(),
        y_label: y_label.into(),
        series,
        ..Panel::default()
    }
}

fn span(x: [f64; 2], value: f64, label: &str) -> Span {
    Span { x, value, label: label.into() }
}

fn bar(x: f64, lo: f64, hi: f64, label: &str) -> Bar {
    Bar { x, lo, hi, label: label.into() }
}

fn mark(x: f64, y: f64, label: &str, bad: bool) -> Mark {
    Mark { x, y, label: label.into(), bad }
}

/// The start and end of the named phases.
fn extent(ph: &[&PhaseResult]) -> Option<[f64; 2]> {
    Some([*ph.first()?.t.first()?, *ph.last()?.t.last()?])
}

fn shades(ph: &[&PhaseResult]) -> Vec<Shade> {
    ph.iter()
        .filter_map(|p| Some(Shade { x: [*p.t.first()?, *p.t.last()?], label: p.name.clone() }))
        .collect()
}

/// The two surfaces as the database names them (the HL-20's "elevon" is
/// its wing flaps, its "body flap" the lower body flaps), as the results
/// file carries them, else the Shuttle's names.
fn surface_names(res: &Results) -> [String; 2] {
    let n = res.surfaces.clone().unwrap_or_default();
    [n.elevon, n.bodyflap]
}

fn surface_panels(res: &Results, ph: &[&PhaseResult], l: &Limits, j: &Judged, sh: &[Shade]) -> Vec<Panel> {
    let [elevon, flap] = surface_names(res);
    let Some(all) = extent(ph) else { return Vec::new() };
    let mut out = Vec::new();
    for (name, key, range) in
        [(elevon, "elevon_deg", l.elevon_range_deg), (flap, "bodyflap_deg", l.bodyflap_range_deg)]
    {
        let mut p = panel(j.title(&capital(&name), &[]), "deflection, deg", vec![line(&name, ph, key, 1.0)]);
        if let Some(r) = range {
            p.spans = vec![span(all, r[0], &format!("{name} min")), span(all, r[1], &format!("{name} max"))];
        }
        p.shades = sh.to_vec();
        out.push(p);
    }
    out
}

fn capital(s: &str) -> String {
    let mut c = s.chars();
    c.next().map(|f| f.to_uppercase().chain(c).collect()).unwrap_or_default()
}

/// Panels of the descent: altitude, speeds, attitude, rates, loads,
/// surfaces.
fn descent_panels(res: &Results) -> Option<Vec<Panel>> {
    let ph: Vec<&PhaseResult> =
        res.phases.iter().filter(|p| p.name == "glide" || p.name == "flare").collect();
    let air = extent(&ph)?;
    let l = limits_of(res);
    let j = Judged { res, binding: binding(&res.margins) };
    let sh = shades(&ph);
    let td = &l.touchdown;
    let t_td = res.touchdown.as_ref().map_or(air[1], |t| t.time_s);
    let tdv = res.touchdown.as_ref();
    let flare = ph.iter().find(|p| p.name == "flare").and_then(|p| p.t.first().copied());
    let mut panels = Vec::new();
    let mut push = |mut p: Panel| {
        p.shades = sh.clone();
        panels.push(p);
    };

    push(panel(j.title("Altitude of the CG", &[]), "z, m", vec![line("z", &ph, "z_m", 1.0)]));

    let k = ["touchdown_vx_max_mps"];
    let mut p = panel(j.title("Ground speed", &k), "vx, m/s", vec![line("vx", &ph, "vx_mps", 1.0)]);
    p.bars.push(bar(t_td, f64::NEG_INFINITY, td.vx_max_mps, "touchdown max"));
    if let Some(t) = tdv {
        p.marks.push(mark(t_td, t.vx_mps, &format!("touchdown {}", num(t.vx_mps)), j.bad(&k)));
    }
    push(p);

    let k = ["touchdown_vz_min_mps", "touchdown_vz_max_mps"];
    let mut p =
        panel(j.title("Sink rate", &k), "vz, m/s (up positive)", vec![line("vz", &ph, "vz_mps", 1.0)]);
    p.bars.push(bar(t_td, td.vz_range_mps[0], td.vz_range_mps[1], "touchdown range"));
    if let (Some(f), true) = (flare, l.flare_no_climb) {
        p.spans.push(span([f, air[1]], 0.0, "no climb in the flare"));
    }
    if let Some(t) = tdv {
        p.marks.push(mark(t_td, t.vz_mps, &format!("touchdown {}", num(t.vz_mps)), j.bad(&k)));
    }
    push(p);

    let k = ["touchdown_theta_min_deg", "touchdown_theta_max_deg"];
    let mut p =
        panel(j.title("Pitch attitude", &k), "theta, deg", vec![line("theta", &ph, "theta_deg", 1.0)]);
    p.bars.push(bar(t_td, td.theta_range_deg[0], td.theta_range_deg[1], "touchdown range"));
    if let Some(t) = tdv {
        p.marks.push(mark(t_td, t.theta_deg, &format!("touchdown {}", num(t.theta_deg)), j.bad(&k)));
    }
    push(p);

    let k = ["alpha_min_deg", "alpha_max_deg", "touchdown_alpha_min_deg"];
    let mut alpha = vec![line("alpha flown", &ph, "alpha_deg", 1.0)];
    if let Some(s) = &res.shooting {
        let t: Vec<f64> = ph.iter().flat_map(|p| p.t.iter().copied()).collect();
        if s.alpha_command_deg.len() == t.len() {
            alpha.push(series("PID command alpha_id", &t, &s.alpha_command_deg));
        }
        let end = s.guidance.t.last().copied().unwrap_or(0.0);
        alpha.push(series(
            &format!("guidance profile (point mass, down at {end:.0} s)"),
            &s.guidance.t,
            &s.guidance.alpha_deg,
        ));
    }
    let mut p = panel(j.title("Angle of attack", &k), "alpha, deg", alpha);
    p.spans = vec![span(air, l.alpha_deg[0], "alpha min"), span(air, l.alpha_deg[1], "alpha max")];
    p.bars.push(bar(t_td, td.alpha_min_deg, f64::INFINITY, "touchdown min"));
    if let Some(t) = tdv {
        p.marks.push(mark(t_td, t.alpha_deg, &format!("touchdown {}", num(t.alpha_deg)), j.bad(&k)));
    }
    push(p);

    let mut p =
        panel(j.title("Flight-path angle", &[]), "gamma, deg", vec![line("gamma", &ph, "gamma_deg", 1.0)]);
    if let (Some(g0), Some(f)) = (res.parameters.get("gamma0_deg"), flare) {
        p.spans.push(span([air[0], f], *g0, "gamma0 (the glide's target)"));
    }
    push(p);

    let k = ["q_max_degps"];
    let mut p = panel(j.title("Pitch rate", &k), "q, deg/s", vec![line("q", &ph, "q_degps", 1.0)]);
    p.spans = vec![span(air, -l.q_max_degps, "q min"), span(air, l.q_max_degps, "q max")];
    push(p);

    let k = ["nz_max"];
    let mut p =
        panel(j.title("Load factor normal to the path", &k), "nz, g", vec![line("nz", &ph, "nz", 1.0)]);
    p.spans = vec![span(air, l.nz_max, "nz max")];
    push(p);

    let k = ["mach_max"];
    let mut p = panel(j.title("Mach number", &k), "Mach", vec![line("Mach", &ph, "mach", 1.0)]);
    p.spans = vec![span(air, l.mach_max, "Mach max (the data's edge)")];
    push(p);

    panels.extend(surface_panels(res, &ph, &l, &j, &sh));
    Some(panels)
}

/// Panels of the landing roll: distance, speed, attitude, pitch rate at
/// nose-gear contact, the gear's normal load, surfaces.
fn landing_panels(res: &Results) -> Option<Vec<Panel>> {
    let ph: Vec<&PhaseResult> =
        res.phases.iter().filter(|p| p.name == "derotation" || p.name == "braking").collect();
    let roll = extent(&ph)?;
    let l = limits_of(res);
    let j = Judged { res, binding: binding(&res.margins) };
    let sh = shades(&ph);
    let td = &l.touchdown;
    let t0 = roll[0];
    let nose = res.phases.iter().find(|p| p.name == "braking").and_then(|p| p.t.first().copied());
    let stop = res.stop.as_ref();
    let mut panels = Vec::new();
    let mut push = |mut p: Panel| {
        p.shades = sh.clone();
        panels.push(p);
    };

    let k = ["stop_distance_m"];
    let (t, x) = get(&ph, "x_m");
    let x0 = x.first().copied().unwrap_or(0.0);
    let dx: Vec<f64> = x.iter().map(|v| v - x0).collect();
    let mut p =
        panel(j.title("Distance from touchdown", &k), "distance, m", vec![series("distance", &t, &dx)]);
    p.bars.push(bar(roll[1], f64::NEG_INFINITY, l.stop_distance_max_m, "stop max"));
    if let Some(s) = stop {
        p.marks.push(mark(roll[1], s.distance_m, &format!("stop {:.0} m", s.distance_m), j.bad(&k)));
    }
    push(p);

    let k = ["touchdown_vx_max_mps"];
    let mut p = panel(j.title("Ground speed", &k), "vx, m/s", vec![line("vx", &ph, "vx_mps", 1.0)]);
    p.bars.push(bar(t0, f64::NEG_INFINITY, td.vx_max_mps, "touchdown max"));
    if let Some(t) = &res.touchdown {
        p.marks.push(mark(t0, t.vx_mps, &format!("touchdown {}", num(t.vx_mps)), j.bad(&k)));
    }
    p.marks.push(mark(roll[1], l.stop_speed_mps, &format!("stop at {} m/s", num(l.stop_speed_mps)), false));
    push(p);

    let k = ["touchdown_theta_min_deg", "touchdown_theta_max_deg"];
    let mut p =
        panel(j.title("Pitch attitude", &k), "theta, deg", vec![line("theta", &ph, "theta_deg", 1.0)]);
    p.bars.push(bar(t0, td.theta_range_deg[0], td.theta_range_deg[1], "touchdown range"));
    push(p);

    let k = ["nose_contact_q_degps"];
    let mut p = panel(j.title("Pitch rate", &k), "q, deg/s", vec![line("q", &ph, "q_degps", 1.0)]);
    let nq = l.nose_contact_q_max_degps;
    if let Some(n) = nose {
        p.bars.push(bar(n, -nq, nq, "at nose-gear contact"));
        if let Some(s) = stop {
            p.marks.push(mark(
                n,
                s.nose_contact_q_degps,
                &format!("{} deg/s", num(s.nose_contact_q_degps)),
                j.bad(&k),
            ));
        }
    }
    push(p);

    let k = ["normal_load_n"];
    let mut p = panel(
        j.title("Normal load on the gear", &k),
        "kN",
        vec![line("normal load", &ph, "normal_load_n", 1e-3)],
    );
    p.spans.push(span(roll, 0.0, "no lift-off (load >= 0)"));
    push(p);

    panels.extend(surface_panels(res, &ph, &l, &j, &sh));
    Some(panels)
}

/// The descent and the landing figures of a results file, each titled
/// with the verdict.
pub(super) fn figures(res: &Results, stem: &str) -> Vec<NamedFigure> {
    let who = format!("{} ({}): {}", res.name, res.method.as_str(), verdict_words(res));
    let mut out = Vec::new();
    if let Some(panels) = descent_panels(res) {
        let caption =
            "The glide and the flare; limits where they hold, touchdown limits as intervals at touchdown.";
        let fig = Figure::Grid { title: format!("Descent of {who}"), panels, cols: 4 };
        out.push(named(format!("{stem}_descent"), (1800, 1150), caption.into(), fig));
    }
    if let Some(panels) = landing_panels(res) {
        let caption =
            "The landing roll; the nose-contact limit at nose-gear contact, the stop limits at the stop.";
        let fig = Figure::Grid { title: format!("Landing of {who}"), panels, cols: 4 };
        out.push(named(format!("{stem}_landing"), (1800, 800), caption.into(), fig));
    }
    if let Some(fig) = super::mesh::verification_figure(res) {
        let caption = "The verification: every interval re-integrated and compared, and the bounds checked between the nodes.";
        out.push(named(format!("{stem}_verification"), (1600, 560), caption.into(), fig));
    }
    if let Some(fig) = super::mesh::figure(res) {
        let caption =
            "Each pass of the mesh refinement: intervals, the largest local error and the dense violation.";
        out.push(named(format!("{stem}_mesh"), (1400, 520), caption.into(), fig));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped(name: &str) -> Results {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("results").join(name);
        match Results::read(&path) {
            Ok(r) => r,
            Err(e) => panic!("{e}"),
        }
    }

    fn find<'a>(panels: &'a [Panel], title: &str) -> &'a Panel {
        match panels.iter().find(|p| p.title.starts_with(title)) {
            Some(p) => p,
            None => panic!("no panel {title}"),
        }
    }

    #[test]
    fn touchdown_limits_are_intervals_at_touchdown_and_path_limits_hold_in_flight_only() {
        let r = shipped("shuttle_sequential.json");
        let td = r.touchdown.as_ref().map(|t| t.time_s).unwrap_or_default();
        let d = descent_panels(&r).unwrap_or_default();
        for title in ["Ground speed", "Sink rate", "Pitch attitude"] {
            let p = find(&d, title);
            // No line across the whole flight: the limit is at touchdown.
            assert!(p.limits.is_empty() && p.spans.iter().all(|s| s.label.contains("climb")), "{title}");
            assert_eq!(p.bars.len(), 1, "{title}");
            assert!((p.bars[0].x - td).abs() < 1e-9, "{title}: at {} not {td}", p.bars[0].x);
            assert_eq!(p.marks.len(), 1, "{title}: the touchdown value marked");
        }
        // The sink-rate range is the problem's [-4, 0] m/s.
        let vz = &find(&d, "Sink rate").bars[0];
        assert_eq!((vz.lo, vz.hi), (-4.0, 0.0));
        // The angle-of-attack limits hold over glide and flare, not beyond.
        let a = find(&d, "Angle of attack");
        let glide0 = r.phases[0].t[0];
        assert!(a.spans.iter().all(|s| s.x == [glide0, td]), "{:?}", a.spans);
        // nz and Mach have panels of their own.
        assert!(find(&d, "Load factor").y_label.contains("nz"));
        assert!(find(&d, "Mach").y_label.contains("Mach"));
        // The landing: the nose-contact limit at nose-gear contact only.
        let l = landing_panels(&r).unwrap_or_default();
        let q = find(&l, "Pitch rate");
        let braking = r.phases.iter().find(|p| p.name == "braking").map(|p| p.t[0]).unwrap_or_default();
        assert!(q.limits.is_empty() && q.spans.is_empty());
        assert_eq!(q.bars.len(), 1);
        assert_eq!((q.bars[0].x, q.bars[0].lo, q.bars[0].hi), (braking, -5.0, 5.0));
        assert!(l.iter().any(|p| p.title.starts_with("Normal load")));
        // Four phases shaded on one clock: the landing starts where the
        // descent ends.
        assert_eq!(d[0].shades.len(), 2);
        assert_eq!(l[0].shades.len(), 2);
        assert!((l[0].shades[0].x[0] - d[0].shades[1].x[1]).abs() < 1e-9);
    }

    #[test]
    fn an_infeasible_result_is_titled_so_with_its_violation_in_its_panel() {
        let r = shipped("hl20_sequential.json");
        assert_eq!(r.verdict, Some(Verdict::Infeasible));
        let words = verdict_words(&r);
        assert!(words.starts_with("infeasible: the nearest landing found"), "{words}");
        let l = landing_panels(&r).unwrap_or_default();
        let v = &r.violations[0];
        let p = l.iter().find(|p| p.title.contains(&format!("{} violated", v.limit)));
        let p = p.unwrap_or_else(|| panic!("no panel names {}", v.limit));
        assert!(p.marks.iter().any(|m| m.bad), "the violating value is not marked");
        // Its surfaces by the HL-20's names.
        assert!(l.iter().any(|p| p.title.starts_with("Lower body flaps")));
    }
}
