//! The `touchdown` command line: parse, run, map errors to exit codes. The
//! commands themselves are in [`cli`]; everything they call is the
//! library's.

mod cli;

use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;
use touchdown::io::results::Method;

#[derive(Parser)]
#[command(
    name = "touchdown",
    version,
    about = "Glide, flare, touch down and stop: direct collocation + IPOPT"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Which method a command runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum MethodArg {
    /// Direct collocation with exact derivatives (the tool's method).
    Collocation,
    /// The thesis' single-shooting baseline.
    Shooting,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Method {
        match m {
            MethodArg::Collocation => Method::Collocation,
            MethodArg::Shooting => Method::Shooting,
        }
    }
}

/// How `touchdown dispersions` assesses a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum AssessArg {
    /// Flown in closed loop by the plan's tracker.
    Fly,
    /// Solved again with perfect knowledge of the world's steady parts.
    Replan,
}

#[derive(Subcommand)]
enum Command {
    /// Validate a problem file and print the resolved vehicle.
    Check {
        /// Problem file.
        problem: PathBuf,
    },
    /// Fly the guess law (closed-loop simulation) and write its trajectory.
    Simulate {
        /// Problem file.
        problem: PathBuf,
        /// Results file to write.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Solve a problem by direct collocation and write its results.
    Solve {
        /// Problem file.
        problem: PathBuf,
        /// Results file to write (default: results/NAME.json).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Start from a previous results file.
        #[arg(long)]
        warm_start: Option<PathBuf>,
        /// Print IPOPT's iteration log.
        #[arg(long, short)]
        verbose: bool,
        /// Solve once on the problem's mesh instead of refining it.
        #[arg(long)]
        no_refine: bool,
        /// `collocation` (default) or the thesis' `shooting` baseline.
        #[arg(long, value_enum, default_value_t = MethodArg::Collocation)]
        method: MethodArg,
    },
    /// Benchmark the solver on problems at multiples of their mesh.
    Bench {
        /// Problem files (default: the shipped descent, landing and merged problems).
        problems: Vec<PathBuf>,
        /// Mesh multiples.
        #[arg(long, value_delimiter = ',', default_value = "0.5,1,2")]
        scales: Vec<f64>,
        /// Also write the rows as JSON to this file (e.g. results/bench.json).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Also measure dispersion samples per second on one core: `fly` on
        /// the baseline landing, sequential and merged problems, `replan`
        /// (cold and warm) on the landing and the merged one (a few minutes).
        #[arg(long)]
        rates: bool,
    },
    /// Solve for the smallest wing area or XLD, or the largest mass, with
    /// which the vehicle still lands (the parameter a variable of the NLP).
    Requirement {
        /// Problem file, or sweep file (its grid's other vehicle axes give the points).
        file: PathBuf,
        /// Minimise this vehicle field: wing_area_m2 or xld.
        #[arg(long, conflicts_with = "maximize", required_unless_present = "maximize")]
        minimize: Option<String>,
        /// Maximise this vehicle field: mass_kg.
        #[arg(long)]
        maximize: Option<String>,
        /// Search range LO,HI (default: the sweep's values of the field, else
        /// 50-500 m^2, XLD 0.5-3, 5-300 t).
        #[arg(long, value_delimiter = ',')]
        range: Option<Vec<f64>>,
        /// Fixed values of another vehicle field, FIELD=V1,V2,... (repeatable).
        #[arg(long)]
        at: Vec<String>,
        /// Requirement file to write (default: results/NAME_FIELD.json, with
        /// `_pP` for a robust run). An existing file of the same run is resumed.
        #[arg(long)]
        out: Option<PathBuf>,
        /// The robust requirement: the value whose probability of landing
        /// in `fly` mode under the problem's dispersions has a lower
        /// confidence bound of at least P.
        #[arg(long)]
        probability: Option<f64>,
        /// Flights per trial value (the same samples at every value).
        #[arg(long, default_value_t = 1000)]
        samples: u64,
        /// Seed of the samples.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Confidence level of the two-sided Clopper-Pearson interval.
        #[arg(long, default_value_t = 0.95)]
        confidence: f64,
        /// The bisection stops at a bracket narrower than this fraction of its passing end.
        #[arg(long, default_value_t = 0.01)]
        tolerance: f64,
        /// The bracketing ladder's step factor from the nominal requirement.
        #[arg(long, default_value_t = 1.25)]
        ratio: f64,
        /// Threads for the flights (default: all cores; the records do not depend on it).
        #[arg(long)]
        jobs: Option<usize>,
        /// Solve only curve slice K of N (1-based; a curve runs along the grid's first axis).
        #[arg(long)]
        shard: Option<String>,
        /// Merge these shards' requirement files into --out (solves nothing).
        #[arg(long, num_args = 1..)]
        merge: Vec<PathBuf>,
    },
    /// Solve a grid of configurations in worker processes; resume a stopped run.
    Sweep {
        /// Sweep file.
        sweep: PathBuf,
        /// Worker processes (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Output directory (default: results/NAME).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run only slice K of N (1-based), e.g. 2/8.
        #[arg(long)]
        shard: Option<String>,
        /// `collocation` (default) or the thesis' `shooting` baseline.
        #[arg(long, value_enum, default_value_t = MethodArg::Collocation)]
        method: MethodArg,
        /// Run again the cases that failed in an earlier run into the same
        /// `--out` (crashed cases always run again).
        #[arg(long)]
        retry_failed: bool,
    },
    /// Run collocation and the thesis' shooting baseline on a problem or a
    /// sweep's cases and print the side-by-side table.
    Compare {
        /// Problem file or sweep file.
        file: PathBuf,
        /// Output directory (default: results/compare_NAME).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker processes for a sweep (default: all cores).
        #[arg(long)]
        jobs: Option<usize>,
    },
    /// The probability of landing under the problem's dispersions: each
    /// sample's world flown by the plan's tracking controller (`fly`) or
    /// solved again with perfect knowledge (`replan`).
    Dispersions {
        /// Problem file (its `dispersions` section, or the default set).
        problem: PathBuf,
        /// How many samples (default: the problem's `dispersions.samples`, else 1000).
        #[arg(long)]
        samples: Option<u64>,
        /// The first sample's index (a split of the samples: run 0..N and
        /// N..2N apart, then `--merge` them).
        #[arg(long, default_value_t = 0)]
        first: u64,
        /// Seed: sample i of seed s is the same on any machine and with
        /// any --jobs (default: the problem's `dispersions.seed`, else 1).
        #[arg(long)]
        seed: Option<u64>,
        /// `fly` (closed loop, the default) or `replan`.
        #[arg(long, value_enum, default_value_t = AssessArg::Fly)]
        mode: AssessArg,
        /// Threads for `fly` (default: all cores); `replan` solves one at a
        /// time.
        #[arg(long)]
        jobs: Option<usize>,
        /// Results file (default: results/NAME_dispersions_MODE.json); an
        /// existing one of the same assessment is resumed.
        #[arg(long)]
        out: Option<PathBuf>,
        /// The plan's results file (default: the problem solved now).
        #[arg(long)]
        plan: Option<PathBuf>,
        /// Write the figures into this directory.
        #[arg(long)]
        figures: Option<PathBuf>,
        /// Merge these results files of one assessment into --out instead
        /// of assessing (every sample of --first .. --first + --samples
        /// must be in one of them).
        #[arg(long)]
        merge: Vec<PathBuf>,
        /// With --merge: write the merged file even when samples are
        /// missing (its notes list them).
        #[arg(long)]
        partial: bool,
        /// Write sample I's world as a problem file to --out instead.
        #[arg(long)]
        world: Option<u64>,
        /// `replan` each world warm-started from the plan (by default from
        /// the guess law: measured faster).
        #[arg(long)]
        warm: bool,
    },
    /// Combine the output directories of sharded sweeps into one summary.
    Merge {
        /// Output directories of the shards (the first receives the summary).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Write the summary even when cases are missing (it lists them);
        /// without it a merge of an incomplete sweep is refused.
        #[arg(long)]
        partial: bool,
        /// Write the summary here instead of into the first directory.
        #[arg(long)]
        summary: Option<PathBuf>,
    },
    /// Spread a sweep, a dispersion run or a requirement run over a Slurm
    /// job array with a merge job after it; submitting again runs only what
    /// is missing or failed.
    Submit {
        /// Array tasks.
        #[arg(long, default_value_t = 2)]
        tasks: usize,
        /// Cores per task (each task's --jobs).
        #[arg(long, default_value_t = 1)]
        cpus_per_task: usize,
        /// Slurm partition.
        #[arg(long)]
        partition: Option<String>,
        /// Slurm time limit per task (e.g. 2:00:00).
        #[arg(long)]
        time: Option<String>,
        /// Slurm memory per task (e.g. 2G).
        #[arg(long)]
        mem: Option<String>,
        /// Output directory of the parts, the scripts, the logs and the merge
        /// (default: results/slurm_NAME).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the job scripts; write and submit nothing.
        #[arg(long)]
        dry_run: bool,
        /// The run, after `--`: `sweep SWEEP.json ...`, `dispersions PROBLEM.json ...`
        /// or `requirement FILE ...` (without --out, --jobs, --shard or --merge).
        #[arg(last = true, required = true)]
        command: Vec<String>,
    },
    /// What a submitted run's directory holds: each task's cases, samples or
    /// points done, running, failed, and what is missing (from the files).
    Status {
        /// The directory `touchdown submit` wrote.
        dir: PathBuf,
    },
    /// Draw the figures of results files, sweep summaries or comparisons
    /// (PNG and SVG).
    Plot {
        /// Files to plot.
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Output directory (default: a `figures` directory beside each file).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Write one self-contained HTML page (figures inline as SVG) for a
    /// results file, a sweep (its directory or summary), a requirement file,
    /// a comparison or a dispersion assessment.
    Report {
        /// The file or directory.
        path: PathBuf,
        /// Requirement files drawn over a sweep's map.
        requirements: Vec<PathBuf>,
        /// The page (default: `report.html` in a directory given, else
        /// `NAME_report.html` beside the file).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Print the trim elevon versus angle of attack.
    Trim {
        /// Problem file (vehicle and aerodynamics).
        problem: PathBuf,
        /// Mach numbers.
        #[arg(long, value_delimiter = ',', default_value = "0.3,0.6,0.9")]
        mach: Vec<f64>,
        /// Body flap, deg.
        #[arg(long, default_value_t = 0.0)]
        bodyflap_deg: f64,
        /// Altitude, m.
        #[arg(long, default_value_t = 5000.0)]
        altitude_m: f64,
    },
    /// One case of a sweep (run by `sweep`, not by hand).
    #[command(hide = true)]
    Worker {
        /// The case's problem file.
        problem: PathBuf,
        /// Its results file.
        #[arg(long)]
        out: PathBuf,
        /// A verified neighbour to start from.
        #[arg(long)]
        warm_start: Option<PathBuf>,
        /// Collocation or shooting.
        #[arg(long, value_enum, default_value_t = MethodArg::Collocation)]
        method: MethodArg,
        /// The case's fingerprint, written into its results.
        #[arg(long)]
        fingerprint: Option<String>,
        /// A retry: the case whose verified trajectory `--warm-start`
        /// holds (the results at `--out` are the undecided cold attempt).
        #[arg(long)]
        retry_from: Option<usize>,
        /// The sweep's process id: the worker stops when its parent is
        /// another (default: its parent at start).
        #[arg(long)]
        sweep_pid: Option<u32>,
    },
}

/// The exit code of a command line that does not parse (sysexits'
/// `EX_USAGE`): apart from 2, which says "done, but undecided".
const EXIT_USAGE: u8 = 64;

/// The run `touchdown submit` spreads, parsed as this program parses it,
/// with the flags each task sets itself refused.
fn work_of(command: &[String]) -> anyhow::Result<cli::submit::Work> {
    use cli::submit::Work;
    let cli = Cli::try_parse_from(std::iter::once("touchdown".to_string()).chain(command.iter().cloned()))
        .map_err(|e| anyhow::anyhow!("the command after --: {}", e.render().to_string().trim()))?;
    let own = |set: bool, flag: &str| -> anyhow::Result<()> {
        if set {
            anyhow::bail!(
                "the command after --: {flag} is set by touchdown submit for each task; leave it out"
            );
        }
        Ok(())
    };
    let s = |v: &dyn std::fmt::Display| v.to_string();
    match cli.command {
        Command::Sweep { sweep, jobs, out, shard, method, retry_failed } => {
            own(jobs.is_some(), "--jobs")?;
            own(out.is_some(), "--out")?;
            own(shard.is_some(), "--shard")?;
            let mut extra = Vec::new();
            if method == MethodArg::Shooting {
                extra.extend(["--method".into(), "shooting".into()]);
            }
            if retry_failed {
                extra.push("--retry-failed".into());
            }
            Ok(Work::Sweep { file: sweep, extra })
        }
        Command::Dispersions {
            problem,
            samples,
            first,
            seed,
            mode,
            jobs,
            out,
            plan,
            figures,
            merge,
            partial,
            world,
            warm,
        } => {
            own(jobs.is_some(), "--jobs")?;
            own(out.is_some(), "--out")?;
            own(!merge.is_empty() || partial, "--merge")?;
            own(world.is_some(), "--world")?;
            own(figures.is_some(), "--figures (draw them from the merged file)")?;
            let mut extra = Vec::new();
            if let Some(seed) = seed {
                extra.extend(["--seed".into(), s(&seed)]);
            }
            if mode == AssessArg::Replan {
                extra.extend(["--mode".into(), "replan".into()]);
            }
            if let Some(p) = plan {
                extra.extend(["--plan".into(), p.display().to_string()]);
            }
            if warm {
                extra.push("--warm".into());
            }
            Ok(Work::Dispersions { problem, samples, first, extra })
        }
        Command::Requirement {
            file,
            minimize,
            maximize,
            range,
            at,
            out,
            probability,
            samples,
            seed,
            confidence,
            tolerance,
            ratio,
            jobs,
            shard,
            merge,
        } => {
            own(jobs.is_some(), "--jobs")?;
            own(out.is_some(), "--out")?;
            own(shard.is_some(), "--shard")?;
            own(!merge.is_empty(), "--merge")?;
            let mut extra = Vec::new();
            for (flag, v) in [("--minimize", minimize), ("--maximize", maximize)] {
                if let Some(v) = v {
                    extra.extend([flag.into(), v]);
                }
            }
            if let Some(r) = range {
                extra.extend(["--range".into(), r.iter().map(|v| s(v)).collect::<Vec<_>>().join(",")]);
            }
            for a in at {
                extra.extend(["--at".into(), a]);
            }
            if let Some(p) = probability {
                extra.extend(["--probability".into(), s(&p)]);
                extra.extend(["--samples".into(), s(&samples), "--seed".into(), s(&seed)]);
                extra.extend(["--confidence".into(), s(&confidence), "--tolerance".into(), s(&tolerance)]);
                extra.extend(["--ratio".into(), s(&ratio)]);
            }
            Ok(Work::Requirement { file, extra })
        }
        _ => anyhow::bail!("the command after --: expected sweep, dispersions or requirement"),
    }
}

fn main() -> ExitCode {
    let args = match Cli::try_parse() {
        Ok(a) => a,
        Err(e) => {
            let code = if e.use_stderr() { EXIT_USAGE } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    let result = match args.command {
        Command::Check { problem } => cli::check(&problem),
        Command::Simulate { problem, out } => cli::simulate(&problem, out.as_deref()),
        Command::Solve { problem, out, warm_start, verbose, no_refine, method } => {
            cli::solve(&problem, out.as_deref(), warm_start.as_deref(), verbose, no_refine, method.into())
        }
        Command::Bench { problems, scales, out, rates } => {
            cli::bench(&problems, &scales, out.as_deref(), rates)
        }
        Command::Sweep { sweep, jobs, out, shard, method, retry_failed } => {
            cli::sweep(&sweep, jobs, out.as_deref(), shard.as_deref(), method.into(), retry_failed)
        }
        Command::Requirement {
            file,
            minimize,
            maximize,
            range,
            at,
            out,
            probability,
            samples,
            seed,
            confidence,
            tolerance,
            ratio,
            jobs,
            shard,
            merge,
        } => cli::requirement::run(&cli::requirement::Args {
            file: &file,
            minimize: minimize.as_deref(),
            maximize: maximize.as_deref(),
            range: range.as_deref(),
            at: &at,
            out: out.as_deref(),
            probability,
            samples,
            seed,
            confidence,
            tolerance,
            ratio,
            jobs,
            shard: shard.as_deref(),
            merge: &merge,
        }),
        Command::Compare { file, out, jobs } => cli::compare(&file, out.as_deref(), jobs),
        Command::Merge { dirs, partial, summary } => cli::merge(&dirs, partial, summary.as_deref()),
        Command::Dispersions {
            problem,
            samples,
            first,
            seed,
            mode,
            jobs,
            out,
            plan,
            figures,
            merge,
            partial,
            world,
            warm,
        } => cli::dispersions::run(&cli::dispersions::Args {
            problem: &problem,
            samples,
            first,
            seed,
            mode: match mode {
                AssessArg::Fly => touchdown::dispersion::AssessMode::Fly,
                AssessArg::Replan => touchdown::dispersion::AssessMode::Replan,
            },
            jobs,
            out: out.as_deref(),
            plan: plan.as_deref(),
            figures: figures.as_deref(),
            merge: &merge,
            partial,
            world,
            warm,
        }),
        Command::Plot { files, out } => cli::plot(&files, out.as_deref()),
        Command::Report { path, requirements, out } => cli::report(&path, &requirements, out.as_deref()),
        Command::Submit { tasks, cpus_per_task, partition, time, mem, out, dry_run, command } => {
            work_of(&command).and_then(|w| {
                cli::submit::run(
                    &w,
                    &cli::submit::Args {
                        tasks,
                        cpus_per_task,
                        partition: partition.as_deref(),
                        time: time.as_deref(),
                        mem: mem.as_deref(),
                        out: out.as_deref(),
                        dry_run,
                    },
                )
            })
        }
        Command::Status { dir } => cli::submit::status(&dir),
        Command::Trim { problem, mach, bodyflap_deg, altitude_m } => {
            cli::trim(&problem, &mach, bodyflap_deg, altitude_m)
        }
        Command::Worker { problem, out, warm_start, method, fingerprint, retry_from, sweep_pid } => {
            cli::worker(
                touchdown::sweep::Job {
                    problem,
                    out,
                    warm_start,
                    method: method.into(),
                    fingerprint,
                    retry_from,
                },
                sweep_pid,
            )
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.downcast_ref::<cli::NoVerdict>().is_some() => {
            eprintln!("no verdict: {e:#}");
            ExitCode::from(2)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
