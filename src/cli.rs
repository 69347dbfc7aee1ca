//! Subcommand implementations behind `src/main.rs`: each takes parsed
//! arguments, does its job, and returns an error for the exit code.

use crate::io::problem::{initial_velocity, Problem};
use crate::io::results::{Results, RESULTS_SCHEMA};
use crate::io::write_json_atomic;
use crate::model::dynamics::{PhaseKind, AIR_NX};
use crate::report::{self, Samples};
use crate::sim::guess::{Flight, GuessLaw};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// The guess law configured from a problem's limits and descent settings.
pub fn guess_law(p: &Problem) -> GuessLaw {
    let f = &p.file;
    let l = &f.limits;
    let r = |v: [f64; 2]| [v[0].to_radians(), v[1].to_radians()];
    GuessLaw {
        gamma0: f.descent.gamma0_deg.to_radians(),
        h_flare: f.descent.h_flare_m,
        tau: f.descent.flare_tau_s,
        sink: f.descent.flare_sink_mps,
        alpha_range: [(l.alpha_deg[0] + 5.0).to_radians(), (l.alpha_deg[1] - 5.0).min(20.0).to_radians()],
        nz_max: l.nz_max,
        q_max: l.q_max_degps.to_radians(),
        elevon_range: r(l.elevon_range_deg),
        elevon_rate: l.elevon_rate_degps.to_radians(),
        q0: f.landing.q0_degps.to_radians(),
        stop_speed: l.stop_speed_mps,
        gear_down_in_flare: f.descent.gear_down_in_flare,
    }
}

/// Flies the guess law from the problem's initial state.
pub fn fly_guess(p: &Problem) -> Result<Flight> {
    let law = guess_law(p);
    let init = &p.file.initial;
    let s = initial_velocity(init);
    let (theta, de) = law.initial_attitude(&p.model, s);
    let x0: [f64; AIR_NX] = [
        s[0],
        s[1],
        s[2],
        s[3],
        init.theta_deg.map_or(theta, f64::to_radians),
        init.q_degps.to_radians(),
        init.bodyflap_deg.unwrap_or(0.0).to_radians(),
        init.elevon_deg.map_or(de, f64::to_radians),
    ];
    law.fly(&p.model, &x0).map_err(|e| anyhow::anyhow!(e))
}

/// Results of a simulated flight (status `simulated`).
pub fn flight_results(p: &Problem, flight: &Flight) -> Results {
    let mut res = Results {
        schema: RESULTS_SCHEMA.into(),
        method: "simulation".into(),
        status: "simulated".into(),
        name: p.file.name.clone(),
        problem: serde_json::to_value(&p.file).unwrap_or_default(),
        vehicle: Some(p.model.vehicle),
        ..Default::default()
    };
    let kinds = [PhaseKind::Glide, PhaseKind::Flare, PhaseKind::Derotation, PhaseKind::Braking];
    let samples: Vec<Samples> = flight
        .phases
        .iter()
        .zip(kinds)
        .map(|(ph, kind)| Samples {
            kind,
            t: &ph.t,
            x: &ph.x,
            u: &ph.u,
            gear_down: match kind {
                PhaseKind::Glide => false,
                PhaseKind::Flare => p.file.descent.gear_down_in_flare,
                _ => true,
            },
        })
        .collect();
    for s in &samples {
        let (ph, e) = report::phase_result(&p.model, s);
        res.edges = res.edges.union(if s.kind.airborne() { e } else { Default::default() });
        res.phases.push(ph);
    }
    if let (Some(td), Some(flare)) = (&flight.touchdown, flight.phases.get(1)) {
        res.touchdown = Some(report::touchdown(&p.model, *flare.t.last().unwrap_or(&0.0), td));
    }
    if samples.len() == 4 {
        res.stop = report::stop(&samples[2], &samples[3]);
    }
    res.margins = report::margins(&p.file.limits, &res.phases, res.touchdown.as_ref(), res.stop.as_ref());
    res
}

/// `touchdown check`.
pub fn check(path: &Path) -> Result<()> {
    let p = Problem::load(path)?;
    println!("{}: valid ({:?} problem)", path.display(), p.file.mode);
    println!("resolved vehicle:\n{}", serde_json::to_string_pretty(&p.model.vehicle)?);
    Ok(())
}

/// `touchdown simulate`.
pub fn simulate(path: &Path, out: Option<&Path>) -> Result<()> {
    let p = Problem::load(path)?;
    let flight = fly_guess(&p).context("the guess law failed")?;
    let res = flight_results(&p, &flight);
    if let Some(td) = &res.touchdown {
        println!(
            "touchdown at t = {:.1} s, x = {:.0} m: vx {:.2} m/s, vz {:.2} m/s, theta {:.2} deg, alpha {:.2} deg",
            td.time_s, td.x_m, td.vx_mps, td.vz_mps, td.theta_deg, td.alpha_deg
        );
    }
    if let Some(s) = &res.stop {
        println!(
            "stop {:.0} m after touchdown ({:.1} s; derotation {:.1} s)",
            s.distance_m, s.time_s, s.derotation_time_s
        );
    }
    if let Some(out) = out {
        write_json_atomic(out, &res).with_context(|| format!("cannot write {}", out.display()))?;
        println!("wrote {}", out.display());
    }
    Ok(())
}

/// `touchdown trim`: elevon that trims the pitch moment about the CG at
/// `q = 0`, versus angle of attack, at the given Mach numbers.
pub fn trim(path: &Path, machs: &[f64], bodyflap_deg: f64, altitude_m: f64) -> Result<()> {
    let p = Problem::load(path)?;
    let [lo, hi] = p.file.limits.elevon_range_deg;
    print!("{:>9}", "alpha_deg");
    for m in machs {
        print!("  {:>12}", format!("de@M{m:.2}"));
    }
    println!();
    for a in (-5..=25).step_by(5) {
        print!("{a:>9}");
        for &m in machs {
            let de = p.model.trim_elevon(
                m,
                (a as f64).to_radians(),
                bodyflap_deg.to_radians(),
                altitude_m,
                lo.to_radians(),
                hi.to_radians(),
            );
            match de {
                Some(d) => print!("  {:>12.2}", d.to_degrees()),
                None => print!("  {:>12}", "no trim"),
            }
        }
        println!();
    }
    println!("(elevon deg, body flap {bodyflap_deg} deg, altitude {altitude_m} m, moments about the CG)");
    Ok(())
}

/// Reads a results file.
pub fn read_results(path: &Path) -> Result<Results> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let res: Results =
        serde_json::from_str(&text).with_context(|| format!("{}: not a results file", path.display()))?;
    if res.schema != RESULTS_SCHEMA {
        anyhow::bail!("{}: $.schema: expected \"{RESULTS_SCHEMA}\", found {:?}", path.display(), res.schema);
    }
    Ok(res)
}

/// Prints the headline of a results file.
pub fn print_summary(res: &Results) {
    let s = res.solver.clone().unwrap_or_default();
    println!(
        "{}: status {}, verified feasible: {}, objective {:.6e}, {} iterations, solve {:.2} s (callbacks {:.2} s), set-up {:.2} s",
        res.name, res.status, res.feasible, res.objective.unwrap_or(f64::NAN), s.iterations, s.wall_time_s, s.eval_time_s, s.setup_time_s
    );
    for (k, v) in &res.parameters {
        println!("  {k} = {v:.4}");
    }
    if let Some(td) = &res.touchdown {
        println!(
            "  touchdown t = {:.1} s, x = {:.0} m: vx {:.2} m/s, vz {:.3} m/s, theta {:.2} deg, alpha {:.2} deg (q after impact {:.2} deg/s)",
            td.time_s, td.x_m, td.vx_mps, td.vz_mps, td.theta_deg, td.alpha_deg, td.q_after_impact_degps
        );
    }
    if let Some(st) = &res.stop {
        println!(
            "  stop {:.0} m after touchdown in {:.1} s (derotation {:.1} s over {:.0} m, nose contact at {:.2} deg/s)",
            st.distance_m, st.time_s, st.derotation_time_s, st.derotation_distance_m, st.nose_contact_q_degps
        );
    }
    if let Some(v) = &res.verification {
        println!(
            "  verification: local error {:.2e} (tol {:.0e}; worst {} interval {} {}), constraint violation {:.2e}",
            v.max_local_error, v.local_tolerance, v.worst_local.phase, v.worst_local.index, v.worst_local.quantity, v.max_constraint_violation
        );
    }
    println!("  total wall time {:.2} s", res.total_time_s);
    for n in &res.notes {
        println!("  note: {n}");
    }
    for m in &res.mesh_history {
        println!(
            "  mesh pass {}.{}: {:?} intervals, local error {:.2e}, {} in {} iterations, {:.2} s{}",
            m.stage,
            m.pass,
            m.intervals,
            m.max_local_error,
            m.status,
            m.iterations,
            m.wall_time_s,
            if m.feasible { ", verified" } else { "" }
        );
    }
    if let Some((k, m)) = report::binding_margin(&res.margins) {
        println!("  smallest margin: {k} = {m:.3}");
    }
}

/// Which method `solve` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// Direct collocation with exact derivatives (the tool's method).
    Collocation,
    /// The thesis' single-shooting baseline (SPEC §5).
    Shooting,
}

/// `touchdown solve`.
pub fn solve(
    path: &Path,
    out: Option<&Path>,
    warm: Option<&Path>,
    verbose: bool,
    no_refine: bool,
    method: MethodArg,
) -> Result<()> {
    let p = Problem::load(path)?;
    if method == MethodArg::Shooting {
        let res = crate::shooting::solve_shooting(&p);
        print_summary(&res);
        print_stages(&res);
        let out = out.map(Path::to_path_buf).unwrap_or_else(|| default_out(path, "_shooting"));
        write_json_atomic(&out, &res).with_context(|| format!("cannot write {}", out.display()))?;
        println!("wrote {}", out.display());
        return Ok(());
    }
    let warm = warm.map(read_results).transpose()?;
    let mut log = |it: &crate::ipopt::Iteration| {
        println!(
            "{:4} {:>14.7e} inf_pr {:.2e} inf_du {:.2e} mu {:.1e} alpha {:.2e}{}",
            it.iter,
            it.objective,
            it.inf_pr,
            it.inf_du,
            it.mu,
            it.alpha_pr,
            if it.restoration { " r" } else { "" }
        );
        crate::ipopt::Flow::Continue
    };
    let opts = crate::solve::SolveOptions {
        warm_start: warm.as_ref(),
        sink: if verbose { Some(&mut log) } else { None },
        no_refine,
        ..Default::default()
    };
    let res = crate::solve::solve_problem(&p, opts)?;
    print_summary(&res);
    let out = out.map(Path::to_path_buf).unwrap_or_else(|| default_out(path, ""));
    write_json_atomic(&out, &res).with_context(|| format!("cannot write {}", out.display()))?;
    println!("wrote {}", out.display());
    Ok(())
}

/// `results/STEM{suffix}.json` for a problem file.
fn default_out(path: &Path, suffix: &str) -> PathBuf {
    let stem = crate::io::file_stem(path, "result");
    Path::new("results").join(format!("{stem}{suffix}.json"))
}

/// Prints the stages of a shooting result.
pub fn print_stages(res: &Results) {
    let Some(sh) = &res.shooting else { return };
    for s in &sh.stages {
        println!(
            "  {:<9} cost {:.5e}, violation {:.2e}; swarm {} sims {:.1} s (fitness {:.4e}); IPOPT-FD {} in {} it, {} sims {:.1} s; kept {}",
            s.name, s.cost, s.max_violation, s.swarm_simulations, s.swarm_time_s, s.swarm_fitness,
            s.local_status, s.local_iterations, s.local_simulations, s.local_time_s, s.kept
        );
    }
}

/// `touchdown bench`: wall time (set-up and solve), iterations and the
/// share of the solve spent in our callbacks, for each problem at the given
/// multiples of its mesh. One process, one solve at a time.
pub fn bench(problems: &[PathBuf], scales: &[f64]) -> Result<()> {
    println!(
        "{:<22} {:>8} {:>24} {:>8} {:>9} {:>9} {:>9} {:>6} {:>9} {:>9}",
        "problem",
        "mesh",
        "intervals",
        "vars",
        "setup_s",
        "solve_s",
        "total_s",
        "iter",
        "callback",
        "feasible"
    );
    for path in problems {
        let base = Problem::load(path)?;
        for &s in scales {
            let mut p = base.clone();
            let iv = &mut p.file.transcription.intervals;
            let sc = |n: usize| ((n as f64 * s).round() as usize).max(2);
            *iv = crate::io::problem::Intervals {
                glide: sc(iv.glide),
                flare: sc(iv.flare),
                derotation: sc(iv.derotation),
                braking: sc(iv.braking),
            };
            let iv = p.file.transcription.intervals;
            let opts = crate::solve::SolveOptions { no_refine: true, ..Default::default() };
            let res = crate::solve::solve_problem(&p, opts)?;
            let intervals = match p.file.mode {
                crate::io::problem::Mode::Descent => format!("{}+{}", iv.glide, iv.flare),
                crate::io::problem::Mode::Landing => format!("{}+{}", iv.derotation, iv.braking),
                _ => format!("{}+{}+{}+{}", iv.glide, iv.flare, iv.derotation, iv.braking),
            };
            bench_row(&p.file.name, &format!("x{s}"), intervals, &res);
        }
        let res = crate::solve::solve_problem(&base, Default::default())?;
        let last: Vec<String> = res
            .mesh_history
            .iter()
            .rev()
            .take_while(|m| m.stage == res.mesh_history.last().map_or(0, |l| l.stage))
            .next()
            .map(|m| m.intervals.iter().map(|(k, n)| format!("{}{n}", &k[..1])).collect())
            .unwrap_or_default();
        bench_row(&base.file.name, "refined", last.join(" "), &res);
    }
    Ok(())
}

fn bench_row(name: &str, mesh: &str, intervals: String, res: &Results) {
    let st = res.solver.clone().unwrap_or_default();
    println!(
        "{:<22} {:>8} {:>24} {:>8} {:>9.3} {:>9.3} {:>9.3} {:>6} {:>8.1}% {:>9}",
        name,
        mesh,
        intervals,
        st.variables,
        st.setup_time_s,
        st.wall_time_s,
        res.total_time_s,
        res.mesh_history.iter().map(|m| m.iterations).sum::<i64>(),
        100.0 * st.eval_time_s / st.wall_time_s.max(1e-12),
        res.feasible
    );
}

/// `touchdown sweep`.
pub fn sweep(
    path: &Path,
    jobs: Option<usize>,
    out: Option<&Path>,
    shard: Option<&str>,
    method: MethodArg,
) -> Result<()> {
    let shard = shard
        .map(|s| -> Result<(usize, usize)> {
            let (k, n) = s.split_once('/').ok_or_else(|| anyhow::anyhow!("--shard {s}: expected K/N"))?;
            let (k, n): (usize, usize) = (k.trim().parse()?, n.trim().parse()?);
            if n == 0 || k == 0 || k > n {
                anyhow::bail!("--shard {s}: expected 1 <= K <= N");
            }
            Ok((k, n))
        })
        .transpose()?;
    let sw = crate::sweep::Sweep::load(path)?;
    let name =
        if sw.file.name.is_empty() { crate::io::file_stem(path, "sweep") } else { sw.file.name.clone() };
    let out = out.map(Path::to_path_buf).unwrap_or_else(|| Path::new("results").join(name));
    let jobs = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let summary = crate::sweep::run(path, &out, jobs, shard, method)?;
    crate::sweep::print_summary(&summary);
    println!("wrote {}", out.join("summary.json").display());
    Ok(())
}

/// `touchdown compare`.
pub fn compare(path: &Path, out: Option<&Path>, jobs: Option<usize>) -> Result<()> {
    let c = crate::compare::compare(path, out, jobs)?;
    print!("{}", crate::compare::table(&c));
    let dir = out.map_or_else(|| crate::compare::default_dir(path), Path::to_path_buf);
    println!("wrote {}", dir.join("comparison.json").display());
    Ok(())
}

/// `touchdown plot`. Figures are named after their file; files of the same
/// name going into one directory (the two `summary.json` of a grid
/// comparison) are told apart by their directory's name, and a clash that
/// remains is refused before anything is drawn.
pub fn plot(files: &[PathBuf], out: Option<&Path>) -> Result<()> {
    let dir_of = |f: &Path| {
        out.map(Path::to_path_buf).unwrap_or_else(|| {
            f.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new(".")).join("figures")
        })
    };
    let plain: Vec<(PathBuf, String)> =
        files.iter().map(|f| (dir_of(f), crate::io::file_stem(f, "figure"))).collect();
    let mut targets: Vec<(PathBuf, String)> = Vec::new();
    for (f, t) in files.iter().zip(&plain) {
        let name = if plain.iter().filter(|o| *o == t).count() > 1 {
            let parent = f.parent().and_then(|p| p.file_name()).map(|s| s.to_string_lossy().into_owned());
            format!("{}_{}", parent.unwrap_or_default(), t.1)
        } else {
            t.1.clone()
        };
        let target = (t.0.clone(), name);
        if targets.contains(&target) {
            bail!(
                "{}: its figures would overwrite another file's ({} in {}); plot them into separate --out directories",
                f.display(),
                target.1,
                target.0.display()
            );
        }
        targets.push(target);
    }
    for (f, (dir, name)) in files.iter().zip(&targets) {
        for w in crate::plot::plot_as(f, dir, name)? {
            println!("wrote {}", w.display());
        }
    }
    Ok(())
}

/// `touchdown merge`.
pub fn merge(dirs: &[PathBuf]) -> Result<()> {
    let summary = crate::sweep::merge(dirs)?;
    crate::sweep::print_summary(&summary);
    if let Some(d) = dirs.first() {
        println!("wrote {}", d.join("summary.json").display());
    }
    Ok(())
}
