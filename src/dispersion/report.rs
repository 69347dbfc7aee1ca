//! The results file of an assessment (`touchdown.dispersions/1`,
//! `docs/results.md`, "Dispersions"): every sample's record, and the
//! statistics computed from the records alone (so that a resumed run, or
//! runs merged, give the statistics of one run over the same samples).

use super::stats::{clopper_pearson, clopper_pearson_lower, wilson, Ellipse, Interval, Summary, Z_95};
use crate::io::dispersions::DispersionSet;
use crate::io::FileError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The schema tag.
pub const DISPERSIONS_SCHEMA: &str = "touchdown.dispersions/1";

/// A limit a sample failed, and by how much.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailedLimit {
    /// The limit, by its margin's name (`nose_contact_q_degps`, ...).
    pub limit: String,
    /// By how much, in the limit's unit.
    pub amount: f64,
}

/// The touchdown of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TouchdownRecord {
    /// Along the runway from the plan's touchdown point, m.
    pub along_runway_m: f64,
    /// Ground speed, m/s.
    pub vx_mps: f64,
    /// Sink rate, m/s.
    pub vz_mps: f64,
    /// Pitch, deg.
    pub theta_deg: f64,
}

/// What one sample came to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleRecord {
    /// Its index under the seed.
    pub index: u64,
    /// It landed within every limit.
    pub landed: bool,
    /// The limits it failed.
    pub failures: Vec<FailedLimit>,
    /// Why it ended before its stop (a flight), or why no verdict was
    /// reached (a replan), if so.
    pub incomplete: Option<String>,
    /// Its touchdown.
    pub touchdown: Option<TouchdownRecord>,
    /// Its stop, from the plan's touchdown point, m.
    pub stop_m: Option<f64>,
    /// Its worst limit by the margin relative to the limit's scale, and
    /// that relative margin (negative: beyond).
    pub worst: Option<(String, f64)>,
}

/// The probability of landing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Probability {
    /// Samples that landed.
    pub landed: u64,
    /// Samples assessed.
    pub samples: u64,
    /// `landed / samples`.
    pub estimate: f64,
    /// The confidence level of the intervals.
    pub level: f64,
    /// Clopper–Pearson's exact two-sided interval (the one to sign).
    pub clopper_pearson: Interval,
    /// Wilson's score interval, beside it.
    pub wilson: Interval,
    /// The one-sided Clopper–Pearson lower bound at 90 % (Hanson and
    /// Beard's "met in y % of cases at 90 % confidence").
    pub lower_bound_90: f64,
}

/// The touchdown state's distributions.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TouchdownStats {
    /// Along the runway from the plan's touchdown point, m.
    pub along_runway_m: Summary,
    /// Ground speed, m/s.
    pub vx_mps: Summary,
    /// Sink rate, m/s.
    pub vz_mps: Summary,
    /// Pitch, deg.
    pub theta_deg: Summary,
    /// The 3-σ ellipse of (along the runway m, sink rate m/s).
    pub ellipse: Option<Ellipse>,
}

/// The stop's distribution against the runway.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StopStats {
    /// The stop's distance from the plan's touchdown point, m.
    pub distance_m: Summary,
    /// The runway available from that point (the stop-distance limit), m.
    pub limit_m: f64,
    /// Samples that stopped beyond it.
    pub beyond: u64,
}

/// A sample among the worst.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorstSample {
    /// Its index under the seed.
    pub index: u64,
    /// Its worst limit.
    pub limit: String,
    /// That limit's margin relative to its scale (`None`: the sample
    /// ended before its stop, and ranks first).
    pub relative_margin: Option<f64>,
    /// It landed.
    pub landed: bool,
}

/// An assessment's results file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DispersionResults {
    /// [`DISPERSIONS_SCHEMA`].
    pub schema: String,
    /// The problem's name.
    pub name: String,
    /// The problem file, as given.
    pub problem: String,
    /// Where the plan came from (a results file, or solved for this run).
    pub plan: String,
    /// `fly` or `replan`.
    pub mode: String,
    /// The seed.
    pub seed: u64,
    /// The program's version and the tracker's fingerprint
    /// (`Assessor::fingerprint`).
    pub fingerprint: String,
    /// The distributions drawn from.
    pub set: DispersionSet,
    /// The probability of landing.
    pub probability: Probability,
    /// Samples that failed each limit (a sample may fail several).
    pub failures: BTreeMap<String, u64>,
    /// Samples that ended before their stop, or without a verdict.
    pub incomplete: u64,
    /// The touchdown's distributions (over the samples that touched down).
    pub touchdown: Option<TouchdownStats>,
    /// The stop's distribution (over the samples that stopped).
    pub stop: Option<StopStats>,
    /// The worst samples, worst first, by their worst relative margin.
    pub worst: Vec<WorstSample>,
    /// What a reader should know about these numbers.
    pub notes: Vec<String>,
    /// Every sample's record, by index.
    pub samples: Vec<SampleRecord>,
}

/// How many samples [`DispersionResults::worst`] lists.
pub const WORST_LISTED: usize = 10;

/// How many records failed each limit (a record may fail several).
pub fn failure_counts(records: &[SampleRecord]) -> BTreeMap<String, u64> {
    let mut failures = BTreeMap::new();
    for r in records {
        for f in &r.failures {
            *failures.entry(f.limit.clone()).or_insert(0) += 1;
        }
    }
    failures
}

/// The runway's end as the judge sees it, and the confidence level.
pub struct Context<'a> {
    /// Problem name.
    pub name: &'a str,
    /// Problem file.
    pub problem: &'a str,
    /// Plan source.
    pub plan: &'a str,
    /// Mode.
    pub mode: &'a str,
    /// Seed.
    pub seed: u64,
    /// The assessor's fingerprint.
    pub fingerprint: String,
    /// Distributions.
    pub set: DispersionSet,
    /// The stop-distance limit, m.
    pub stop_limit_m: f64,
}

impl DispersionResults {
    /// The results of `records` (any order; duplicates of an index must be
    /// equal and count once).
    pub fn from_records(ctx: &Context, mut records: Vec<SampleRecord>) -> DispersionResults {
        records.sort_by_key(|r| r.index);
        records.dedup_by_key(|r| r.index);
        let n = records.len() as u64;
        let landed = records.iter().filter(|r| r.landed).count() as u64;
        let failures = failure_counts(&records);
        let incomplete = records.iter().filter(|r| r.incomplete.is_some()).count() as u64;
        let tds: Vec<TouchdownRecord> = records.iter().filter_map(|r| r.touchdown).collect();
        let col = |f: fn(&TouchdownRecord) -> f64| tds.iter().map(f).collect::<Vec<_>>();
        let touchdown = (|| {
            Some(TouchdownStats {
                along_runway_m: Summary::of(&col(|t| t.along_runway_m))?,
                vx_mps: Summary::of(&col(|t| t.vx_mps))?,
                vz_mps: Summary::of(&col(|t| t.vz_mps))?,
                theta_deg: Summary::of(&col(|t| t.theta_deg))?,
                ellipse: Ellipse::of(
                    &tds.iter().map(|t| [t.along_runway_m, t.vz_mps]).collect::<Vec<_>>(),
                    3.0,
                ),
            })
        })();
        let stops: Vec<f64> = records.iter().filter_map(|r| r.stop_m).collect();
        let stop = Summary::of(&stops).map(|s| StopStats {
            distance_m: s,
            limit_m: ctx.stop_limit_m,
            beyond: stops.iter().filter(|d| **d > ctx.stop_limit_m).count() as u64,
        });
        let mut worst: Vec<WorstSample> = records
            .iter()
            .filter_map(|r| {
                r.worst.as_ref().filter(|_| r.incomplete.is_none()).map(|(l, m)| WorstSample {
                    index: r.index,
                    limit: l.clone(),
                    relative_margin: Some(*m),
                    landed: r.landed,
                })
            })
            .collect();
        // Incomplete samples first (they have no margin to rank by), then
        // by the relative margin; ties by index.
        let rank = |w: &WorstSample| w.relative_margin.unwrap_or(f64::NEG_INFINITY);
        worst.sort_by(|a, b| rank(a).total_cmp(&rank(b)).then(a.index.cmp(&b.index)));
        let mut listed: Vec<WorstSample> = records
            .iter()
            .filter(|r| r.incomplete.is_some())
            .map(|r| WorstSample {
                index: r.index,
                limit: "incomplete".into(),
                relative_margin: None,
                landed: false,
            })
            .take(WORST_LISTED)
            .collect();
        let room = WORST_LISTED.saturating_sub(listed.len());
        listed.extend(worst.into_iter().filter(|w| w.relative_margin.is_some_and(f64::is_finite)).take(room));
        let estimate = if n > 0 { landed as f64 / n as f64 } else { 0.0 };
        DispersionResults {
            schema: DISPERSIONS_SCHEMA.into(),
            name: ctx.name.into(),
            problem: ctx.problem.into(),
            plan: ctx.plan.into(),
            mode: ctx.mode.into(),
            seed: ctx.seed,
            fingerprint: ctx.fingerprint.clone(),
            set: ctx.set,
            probability: Probability {
                landed,
                samples: n,
                estimate,
                level: 0.95,
                clopper_pearson: clopper_pearson(landed, n, 0.95),
                wilson: wilson(landed, n, Z_95),
                lower_bound_90: clopper_pearson_lower(landed, n, 0.90),
            },
            failures,
            incomplete,
            touchdown,
            stop,
            worst: listed,
            notes: Vec::new(),
            samples: records,
        }
    }

    /// Reads a results file of this schema.
    pub fn read(path: &Path) -> Result<DispersionResults, FileError> {
        let text = crate::io::read_text(path)?;
        let r: DispersionResults = crate::io::parse_json(&text, path)?;
        if r.schema != DISPERSIONS_SCHEMA {
            return Err(FileError::format(
                path,
                "$.schema",
                format!("expected \"{DISPERSIONS_SCHEMA}\", found {:?}", r.schema),
            ));
        }
        Ok(r)
    }

    /// Writes it atomically.
    pub fn write(&self, path: &Path) -> Result<(), FileError> {
        crate::io::write_json_atomic(path, self)
    }

    /// The same assessment as `other` (problem, mode, seed, set): its
    /// samples may be merged with or resumed from `other`'s.
    pub fn same_assessment(&self, other: &DispersionResults) -> Result<(), String> {
        if self.name != other.name {
            return Err(format!("another problem ({:?}, not {:?})", other.name, self.name));
        }
        if self.mode != other.mode {
            return Err(format!("another mode ({}, not {})", other.mode, self.mode));
        }
        if self.seed != other.seed {
            return Err(format!("another seed ({}, not {})", other.seed, self.seed));
        }
        if self.set != other.set {
            return Err("other distributions".into());
        }
        if self.fingerprint != other.fingerprint {
            return Err(format!(
                "another program or tracker (fingerprint {}, not {})",
                other.fingerprint, self.fingerprint
            ));
        }
        // The plan's file name is not compared: the fingerprint holds the
        // plan's points and the gains bit for bit, so the same plan solved
        // by two tasks of an array (two files) is one assessment.
        Ok(())
    }
}
