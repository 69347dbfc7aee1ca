//! The assessment of samples: each world drawn, then either flown by the
//! plan's tracker (`fly`) or solved again with perfect knowledge of its
//! steady parts (`replan`, an upper bound on `fly`), and recorded in the
//! same words.
//!
//! `fly` runs its samples on a pool of `jobs` threads: a flight touches no
//! solver, and its record depends on its index alone, so the records are
//! the same with any number of jobs. `replan` solves one sample at a time
//! in this process (IPOPT 3.11 with MUMPS is not thread-safe).

use super::dryden::Dryden;
use super::report::{FailedLimit, SampleRecord, TouchdownRecord};
use super::sample::{turbulence_stream, Sample};
use crate::control::{Plan, PlanError, RiccatiError, Tracker};
use crate::fly::{fly, nominal_start, Flight, Start};
use crate::io::dispersions::DispersionSet;
use crate::io::problem::Problem;
use crate::io::results::{Results, Verdict};
use crate::model::dynamics::PhaseKind;
use crate::solve::{solve_problem, SolveOptions};
use rayon::prelude::*;

/// How a sample is assessed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AssessMode {
    /// Flown in closed loop by the plan's tracker through the world.
    Fly,
    /// The world's problem (its steady parts) solved again (from the
    /// guess law, or warm from the plan).
    Replan,
}

impl AssessMode {
    /// Its name in files.
    pub fn name(self) -> &'static str {
        match self {
            AssessMode::Fly => "fly",
            AssessMode::Replan => "replan",
        }
    }
}

/// Why an assessment cannot start.
#[derive(Debug, thiserror::Error)]
pub enum AssessError {
    /// The plan is not a verified landing: a tracker of it would fly the
    /// plan's own violation into every sample.
    #[error("the plan is not verified feasible (its verdict: {0}); dispersions are assessed about a verified plan")]
    NotFeasible(String),
    /// The plan cannot be read as a tracker's reference.
    #[error("the plan: {0}")]
    Plan(#[from] PlanError),
    /// The tracker's gains could not be computed.
    #[error("the tracker's gains: {0}")]
    Gains(#[from] RiccatiError),
    /// The plan has no phase a flight can start from.
    #[error("the plan starts with no glide or derotation phase to fly from")]
    NoStart,
}

/// Everything a sample's assessment needs, built once.
pub struct Assessor<'a> {
    /// The nominal problem (the controller's model, the judge's limits).
    pub nominal: &'a Problem,
    /// The plan, as solved.
    pub plan: &'a Results,
    /// The plan's tracker.
    pub tracker: Tracker,
    /// The nominal start.
    pub start: Start,
    /// The distributions.
    pub set: DispersionSet,
    /// The seed.
    pub seed: u64,
    /// How samples are assessed.
    pub mode: AssessMode,
    /// `replan` warm-started from the plan instead of from the guess law.
    /// Off by default: measured on the sequential baseline (8 samples of
    /// the default set), the warm solves took 2.3 times as long as the
    /// cold ones, on the plan's refined mesh (docs/model.md, "Replan").
    pub warm: bool,
}

impl<'a> Assessor<'a> {
    /// The assessor of `plan` (a verified solution of `nominal`).
    pub fn new(
        nominal: &'a Problem,
        plan: &'a Results,
        set: DispersionSet,
        seed: u64,
        mode: AssessMode,
    ) -> Result<Assessor<'a>, AssessError> {
        if plan.verdict != Some(Verdict::Feasible) {
            let v = plan.verdict.map_or("none".to_string(), |v| format!("{v:?}").to_lowercase());
            return Err(AssessError::NotFeasible(v));
        }
        let gear = |k: PhaseKind| nominal.gear_down(k);
        let p = Plan::from_results(plan, &nominal.model, &gear)?;
        let tracker = Tracker::new(&p, &nominal.model, &gear)?;
        let start = nominal_start(&tracker).ok_or(AssessError::NoStart)?;
        Ok(Assessor { nominal, plan, tracker, start, set, seed, mode, warm: false })
    }

    /// A fingerprint of what a sample's record depends on beyond its draws:
    /// the program's version, and the tracker (the plan's points and every
    /// gain, bit for bit). A results file is resumed or merged only into
    /// an assessment of the same fingerprint.
    pub fn fingerprint(&self) -> String {
        // The version, a separator, then every value's bits.
        let mut bytes: Vec<u8> = env!("CARGO_PKG_VERSION").as_bytes().to_vec();
        bytes.push(0xff);
        for p in &self.tracker.phases {
            let values =
                p.plan.x.iter().chain(&p.plan.u).flatten().chain(p.gains.iter().flat_map(|k| k.iter()));
            for v in values {
                bytes.extend_from_slice(&v.to_bits().to_le_bytes());
            }
        }
        crate::io::digest(&bytes)
    }

    /// Sample `index`'s draws.
    pub fn sample(&self, index: u64) -> Sample {
        Sample::draw(&self.set, self.seed, index)
    }

    /// Sample `index` flown.
    pub fn flight(&self, index: u64) -> Flight {
        let s = self.sample(index);
        let world = s.model(&self.nominal.model);
        let start = match &self.start {
            Start::Glide(x) => Start::Glide(s.start(x)),
            // A landing's flight starts at its touchdown: the entry's
            // dispersions do not reach it.
            other => other.clone(),
        };
        let mut gusts = Dryden::new(s.turbulence, turbulence_stream(self.seed, index));
        fly(&self.tracker, self.nominal, &world, &start, &mut gusts)
    }

    /// Sample `index` assessed.
    pub fn one(&self, index: u64) -> SampleRecord {
        match self.mode {
            AssessMode::Fly => record_of(index, &self.flight(index)),
            AssessMode::Replan => self.replan(index),
        }
    }

    /// The plan's touchdown downrange, m.
    fn plan_touchdown_x(&self) -> Option<f64> {
        self.plan.touchdown.as_ref().map(|t| t.x_m)
    }

    /// Sample `index`'s world solved again from the plan.
    fn replan(&self, index: u64) -> SampleRecord {
        let s = self.sample(index);
        let mut rec = SampleRecord {
            index,
            landed: false,
            failures: Vec::new(),
            incomplete: None,
            touchdown: None,
            stop_m: None,
            worst: None,
        };
        let file = s.problem_file(self.nominal);
        let problem = match Problem::from_file(file, &self.nominal.path) {
            Ok(p) => p,
            Err(e) => {
                rec.incomplete = Some(format!("the world's problem: {e}"));
                return rec;
            }
        };
        let res = match solve_problem(
            &problem,
            SolveOptions { warm_start: self.warm.then_some(self.plan), ..Default::default() },
        ) {
            Ok(r) => r,
            Err(e) => {
                rec.incomplete = Some(format!("the solve: {e}"));
                return rec;
            }
        };
        match res.verdict {
            Some(Verdict::Feasible) => rec.landed = true,
            Some(Verdict::Infeasible) => {
                rec.failures = res
                    .violations
                    .iter()
                    .map(|v| FailedLimit { limit: v.limit.clone(), amount: v.amount })
                    .collect();
            }
            _ => rec.incomplete = Some(format!("undecided: {}", res.notes.join("; "))),
        }
        if let (Some(td), Some(plan_x)) = (&res.touchdown, self.plan_touchdown_x()) {
            let along = td.x_m - plan_x;
            rec.touchdown = Some(TouchdownRecord {
                along_runway_m: along,
                vx_mps: td.vx_mps,
                vz_mps: td.vz_mps,
                theta_deg: td.theta_deg,
            });
            rec.stop_m = res.stop.as_ref().map(|s| along + s.distance_m);
        }
        // A replanned world's worst limit: its largest violation (in the
        // limit's unit; replans are ranked by it).
        rec.worst = rec
            .failures
            .iter()
            .max_by(|a, b| a.amount.total_cmp(&b.amount))
            .map(|f| (f.limit.clone(), -f.amount));
        rec
    }
}

/// A flight's record.
pub fn record_of(index: u64, f: &Flight) -> SampleRecord {
    let failures =
        f.failures.iter().map(|(l, by)| FailedLimit { limit: l.name().to_string(), amount: *by }).collect();
    let touchdown = f.touchdown.map(|t| TouchdownRecord {
        along_runway_m: t.along_runway_m,
        vx_mps: t.vx_mps,
        vz_mps: t.vz_mps,
        theta_deg: t.theta.to_degrees(),
    });
    let worst = f
        .margins
        .iter()
        .filter(|(_, m)| m.relative.is_finite())
        .min_by(|a, b| a.1.relative.total_cmp(&b.1.relative))
        .map(|(n, m)| (n.clone(), m.relative));
    SampleRecord {
        index,
        landed: f.landed(),
        failures,
        incomplete: f.incomplete.clone(),
        touchdown: touchdown
            .filter(|t| [t.along_runway_m, t.vx_mps, t.vz_mps, t.theta_deg].iter().all(|v| v.is_finite())),
        stop_m: f.stop_m.filter(|s| s.is_finite()),
        worst,
    }
}

/// The records of `indices`, in their order: `fly` on `jobs` threads,
/// `replan` one at a time; `done` is told of each finished sample.
pub fn assess(a: &Assessor, indices: &[u64], jobs: usize, done: &(dyn Fn() + Sync)) -> Vec<SampleRecord> {
    match a.mode {
        AssessMode::Replan => indices
            .iter()
            .map(|&i| {
                let r = a.one(i);
                done();
                r
            })
            .collect(),
        AssessMode::Fly => {
            let run = || {
                indices
                    .par_iter()
                    .map(|&i| {
                        let r = a.one(i);
                        done();
                        r
                    })
                    .collect()
            };
            match rayon::ThreadPoolBuilder::new().num_threads(jobs.max(1)).build() {
                Ok(pool) => pool.install(run),
                Err(_) => run(),
            }
        }
    }
}
