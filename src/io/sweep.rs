//! Sweep files (`touchdown.sweep/1`: a base problem, a grid of values and
//! fixed changes) with the case problems they expand into, and sweep
//! summaries (`touchdown.sweep-summary/1`).

use super::problem::{InputError, Mode};
use super::results::{CaseStatus, Failure, Method, TouchdownResult, Verdict, Violation};
use super::FileError;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::Path;

/// Schema tag of sweep files.
pub const SWEEP_SCHEMA: &str = "touchdown.sweep/1";
/// Schema tag of sweep summaries.
pub const SUMMARY_SCHEMA: &str = "touchdown.sweep-summary/1";

/// Values of one grid axis: a list, or an inclusive range with a step count.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum AxisValues {
    /// Explicit values.
    List(Vec<f64>),
    /// `steps` values evenly from `from` to `to`.
    Range {
        /// First value.
        from: f64,
        /// Last value.
        to: f64,
        /// Number of values (at least 2).
        steps: usize,
    },
}

impl AxisValues {
    fn values(&self) -> Vec<f64> {
        match self {
            AxisValues::List(v) => v.clone(),
            AxisValues::Range { from, to, steps } => {
                (0..*steps).map(|i| from + (to - from) * i as f64 / (*steps - 1).max(1) as f64).collect()
            }
        }
    }
}

/// A sweep file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Must be `touchdown.sweep/1`.
    pub schema: String,
    /// Name.
    #[serde(default)]
    pub name: String,
    /// Base problem file, relative to the sweep file.
    pub base: String,
    /// Override of the base problem's mode (`merged`, `sequential`, ...).
    #[serde(default)]
    pub mode: Option<Mode>,
    /// Grid axes: a vehicle field (`mass_kg`) or a dotted problem path
    /// (`limits.stop_distance_max_m`) mapped to its values, in the order written (cases run
    /// row-major over them).
    pub grid: serde_json::Map<String, Value>,
    /// Per-solve wall-clock limit in seconds (unless the base sets one).
    #[serde(default)]
    pub max_wall_time_s: Option<f64>,
    /// Fixed changes to the base problem for every case: dotted path ->
    /// value (e.g. `"transcription.refine.max_passes": 4`).
    #[serde(default)]
    pub set: serde_json::Map<String, Value>,
    /// The most cases the grid may expand into (default
    /// [`DEFAULT_MAX_CASES`]); a larger grid is refused before anything is
    /// allocated.
    #[serde(default)]
    pub max_cases: Option<usize>,
    /// Where a case starts: from the guess law (`none`, the default) or
    /// from its neighbour's verified trajectory (`neighbour`).
    #[serde(default)]
    pub continuation: Continuation,
}

/// Where a sweep case starts.
///
/// Cold starts are the default: each case's answer then depends on its own
/// problem file alone (`touchdown solve problems/case_NNN.json` gives it),
/// no case waits for another, and they measured faster. A warm case begins
/// on its own first mesh from the neighbour's verified trajectory (it once
/// began on the neighbour's refined mesh, and along a chain the inherited
/// meshes grew: 77.5 t / 100 m^2 / XLD 1.5 took 2025 s warm, 218 s cold).
/// On the thesis grid the warm sweep then took 10 213 IPOPT iterations in
/// place of 16 331, with the same verdicts, but 961 s of case time against
/// 883 s and 546 s wall against 450 s: a warm case skips the sequential
/// start, whose iterations are the cheap ones, and workers wait for their
/// sources (docs/thesis.md).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Continuation {
    /// Every case from the guess law.
    #[default]
    None,
    /// From the neighbour one step back along the axis of the smallest
    /// relative step, when it has a verified trajectory, on the case's
    /// own first mesh.
    Neighbour,
}

impl Continuation {
    /// The name in files.
    pub fn as_str(self) -> &'static str {
        match self {
            Continuation::None => "none",
            Continuation::Neighbour => "neighbour",
        }
    }

    /// What the fingerprint records of the start: the name, and for a warm
    /// start the mesh it begins on (a case solved when warm starts began on
    /// the neighbour's refined mesh is not reused).
    fn fingerprint_tag(self) -> &'static str {
        match self {
            Continuation::None => "none",
            Continuation::Neighbour => "neighbour on the case's own first mesh",
        }
    }
}

/// The default bound on a sweep's cases (at tens of seconds a case, days
/// of computing); a sweep file's `max_cases` raises it.
pub const DEFAULT_MAX_CASES: usize = 10_000;

/// The most cases `max_cases` may allow: each case's problem, results and
/// summary line are files and memory of their own.
pub const HARD_MAX_CASES: usize = 1_000_000;

/// Schema tag of the manifest a sweep writes into its output directory.
pub const MANIFEST_SCHEMA: &str = "touchdown.sweep-manifest/1";

/// What a sweep's output directory carries so that `touchdown merge` and
/// `touchdown status` need nothing outside it (`manifest.json`): the sweep
/// file, its base problem as the sweep loaded it (the sweep's `set` and
/// `mode` applied, the aerodynamic database named by its absolute path)
/// and the database's digest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// `touchdown.sweep-manifest/1`.
    pub schema: String,
    /// The sweep file, as written.
    pub sweep: SweepFile,
    /// The base problem, as loaded.
    pub base: Value,
    /// The digest of the aerodynamic database the base names.
    pub aero_digest: Option<String>,
    /// The number of cases of the grid.
    pub cases: usize,
}

/// One case of the grid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Case {
    /// Index in the grid (row-major over the axes).
    pub index: usize,
    /// Grid indices per axis.
    pub grid_index: Vec<usize>,
    /// Field -> value.
    pub config: BTreeMap<String, f64>,
}

/// A loaded sweep: the case problems ready to write.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The file.
    pub file: SweepFile,
    /// The base problem's path (the sweep file's `base` from its directory).
    pub base_path: std::path::PathBuf,
    /// Axis names in order.
    pub axes: Vec<String>,
    /// Axis values.
    pub values: Vec<Vec<f64>>,
    /// The number of cases (the product of the axes' lengths).
    pub n_cases: usize,
    /// The base problem as JSON (aero path made absolute).
    pub base: Value,
    /// The digest of the aero file the base names by path: a case's
    /// fingerprint knows the data by its content, not by where it lies.
    pub aero_digest: Option<String>,
}

fn input_err(file: &Path, at: &str, reason: impl Into<String>) -> InputError {
    InputError { file: file.display().to_string(), at: at.into(), reason: reason.into() }
}

/// A dotted path that cannot be set because it runs through a value that
/// is not an object.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{path}: {parent} is not an object")]
pub struct SetPathError {
    /// The dotted path.
    pub path: String,
    /// Its part that is not an object.
    pub parent: String,
}

/// Sets `path` (dotted, relative to the problem root) in a JSON object.
fn set_path(root: &mut Value, path: &str, v: impl Into<Value>) -> Result<(), SetPathError> {
    let v: Value = v.into();
    let mut node = root;
    let parts: Vec<&str> = path.split('.').collect();
    for (i, p) in parts.iter().enumerate() {
        let obj = node
            .as_object_mut()
            .ok_or_else(|| SetPathError { path: path.into(), parent: parts[..i].join(".") })?;
        if i + 1 == parts.len() {
            obj.insert((*p).to_string(), v);
            return Ok(());
        }
        node = obj.entry((*p).to_string()).or_insert_with(|| Value::Object(Default::default()));
    }
    Ok(())
}

/// True when the dotted `path` names a field of the problem file whose
/// every field `defaults` holds; below a free map (`solver.raw`) any key is.
fn known_path(defaults: &Value, path: &str) -> bool {
    let mut node = defaults;
    for part in path.split('.') {
        match node.as_object() {
            Some(m) if m.is_empty() => return true,
            Some(m) => match m.get(part) {
                Some(next) => node = next,
                None => return false,
            },
            None => return false,
        }
    }
    true
}

impl Sweep {
    /// Reads and validates a sweep file and its base problem.
    pub fn load(path: &Path) -> Result<Sweep, InputError> {
        let text = super::read_text(path).map_err(|e| input_err(path, "$", e.to_string()))?;
        let file: SweepFile = super::parse_json(&text, path).map_err(|e| match e {
            FileError::Format { at, reason, .. } => input_err(path, &at, reason),
            other => input_err(path, "$", other.to_string()),
        })?;
        if file.schema != SWEEP_SCHEMA {
            return Err(input_err(
                path,
                "$.schema",
                format!("expected \"{SWEEP_SCHEMA}\", found {:?}", file.schema),
            ));
        }
        check_name(&file.name).map_err(|r| input_err(path, "$.name", r))?;
        if let Some(m) = file.max_cases.filter(|&m| m > HARD_MAX_CASES) {
            return Err(input_err(
                path,
                "$.max_cases",
                format!("{m}: at most {HARD_MAX_CASES} (every case is files and memory of its own)"),
            ));
        }
        let mut seen: BTreeMap<String, &str> = BTreeMap::new();
        for k in file.grid.keys() {
            let dotted = if k.contains('.') { k.clone() } else { format!("vehicle.{k}") };
            if let Some(first) = seen.insert(dotted.clone(), k) {
                return Err(input_err(
                    path,
                    &format!("$.grid.{k}"),
                    format!("{k} and {first} name the same field {dotted}: give it one axis"),
                ));
            }
        }
        for k in file.set.keys() {
            if let Some(axis) = seen.get(k.as_str()).or_else(|| seen.get(&format!("vehicle.{k}"))) {
                return Err(input_err(
                    path,
                    &format!("$.set.{k}"),
                    format!("{k} is the grid's axis {axis}: an axis's values would replace it in every case"),
                ));
            }
        }
        let base_path = super::parent_dir(path).join(&file.base);
        let base_text = super::read_text(&base_path).map_err(|e| input_err(path, "$.base", e.to_string()))?;
        let mut base: Value =
            serde_json::from_str(&base_text).map_err(|e| input_err(&base_path, "$", e.to_string()))?;
        // Case problems live elsewhere: the aero path is made absolute here
        // and relative to each case file when it is written.
        let aero =
            base.get("aero").and_then(Value::as_str).unwrap_or(super::problem::DEFAULT_AERO).to_string();
        let abs = std::fs::canonicalize(super::parent_dir(&base_path).join(&aero))
            .map_err(|e| input_err(&base_path, "$.aero", format!("{aero}: {e}")))?;
        let mut aero_digest = None;
        if base.get("aero").is_none_or(Value::is_string) {
            let bytes =
                std::fs::read(&abs).map_err(|e| input_err(&base_path, "$.aero", format!("{aero}: {e}")))?;
            aero_digest = Some(super::digest(&bytes));
            base["aero"] = Value::from(abs.display().to_string());
        }
        for (k, v) in &file.set {
            set_path(&mut base, k, v.clone())
                .map_err(|e| input_err(path, &format!("$.set.{k}"), e.to_string()))?;
        }
        if let Some(mode) = file.mode {
            base["mode"] = serde_json::to_value(mode).unwrap_or_default();
        }
        if let Some(limit) = file.max_wall_time_s {
            let solver = base
                .as_object_mut()
                .map(|o| o.entry("solver").or_insert_with(|| Value::Object(Default::default())));
            if let Some(Value::Object(s)) = solver {
                s.entry("max_wall_time_s").or_insert(Value::from(limit));
            }
        }
        // Every axis and `set` path must name a field of a problem file:
        // a typo would otherwise fail every case, after the sweep started.
        let defaults = super::problem::ProblemFile::parse(
            r#"{"schema": "touchdown.problem/1", "mode": "merged"}"#,
            "the default problem",
        )
        .ok()
        .and_then(|f| serde_json::to_value(f).ok())
        .unwrap_or_default();
        // Fields a written problem leaves out while unset (a calm wind and
        // its shear) are fields too.
        let mut defaults = defaults;
        if let Some(env) = defaults.get_mut("environment").and_then(Value::as_object_mut) {
            use crate::model::dynamics::{Shear, ShearProfile, Wind};
            let shear = Shear {
                profile: ShearProfile::Log,
                reference_height_m: 0.0,
                roughness_m: 0.0,
                exponent: 0.0,
            };
            let wind = Wind { headwind_mps: 0.0, shear: Some(shear) };
            env.insert("wind".into(), serde_json::to_value(wind).unwrap_or_default());
        }
        for (k, at) in file.grid.keys().map(|k| (k, "grid")).chain(file.set.keys().map(|k| (k, "set"))) {
            let dotted = if at == "grid" && !k.contains('.') { format!("vehicle.{k}") } else { k.clone() };
            if !known_path(&defaults, &dotted) {
                return Err(input_err(path, &format!("$.{at}.{k}"), format!("no problem field {dotted}")));
            }
        }
        let mut axes = Vec::new();
        let mut values = Vec::new();
        for (k, v) in &file.grid {
            let at = format!("$.grid.{k}");
            let ax: AxisValues = serde_json::from_value(v.clone()).map_err(|_| {
                input_err(path, &at, "expected a list of numbers or {\"from\", \"to\", \"steps\"}")
            })?;
            let max_cases = file.max_cases.unwrap_or(DEFAULT_MAX_CASES);
            if let AxisValues::Range { steps, .. } = ax {
                if steps < 2 {
                    return Err(input_err(path, &format!("{at}.steps"), "at least 2"));
                }
                if steps > max_cases {
                    return Err(input_err(
                        path,
                        &format!("{at}.steps"),
                        format!(
                            "{steps} steps exceed the sweep's case limit {max_cases} ($.max_cases raises it)"
                        ),
                    ));
                }
            }
            let vals = ax.values();
            if vals.is_empty() || vals.iter().any(|x| !x.is_finite()) {
                return Err(input_err(path, &at, "values must be finite and at least one"));
            }
            axes.push(if k.contains('.') { k.clone() } else { format!("vehicle.{k}") });
            values.push(vals);
        }
        if axes.is_empty() {
            return Err(input_err(path, "$.grid", "needs at least one axis"));
        }
        let max_cases = file.max_cases.unwrap_or(DEFAULT_MAX_CASES);
        let total = values.iter().try_fold(1usize, |n, v| n.checked_mul(v.len())).filter(|&n| n <= max_cases);
        let Some(total) = total else {
            let sizes: Vec<String> = values.iter().map(|v| v.len().to_string()).collect();
            return Err(input_err(
                path,
                "$.grid",
                format!("{} cases exceed the limit {max_cases} ($.max_cases raises it)", sizes.join(" x ")),
            ));
        };
        Ok(Sweep { file, base_path, axes, values, n_cases: total, base, aero_digest })
    }

    /// Case `index` of the grid (row-major over the axes): computed from
    /// its index, so no list of every case is ever held.
    pub fn case(&self, index: usize) -> Case {
        let mut rem = index;
        let mut gi = vec![0; self.axes.len()];
        for a in (0..self.axes.len()).rev() {
            gi[a] = rem % self.values[a].len();
            rem /= self.values[a].len();
        }
        let config =
            self.axes.iter().zip(&gi).enumerate().map(|(a, (k, &i))| (short(k), self.values[a][i])).collect();
        Case { index, grid_index: gi, config }
    }

    /// Every case, in order.
    pub fn cases(&self) -> impl Iterator<Item = Case> + '_ {
        (0..self.n_cases).map(|i| self.case(i))
    }

    /// What the output directory `dir` carries of this sweep (the base's
    /// database named relative to `dir`, as results files name theirs).
    pub fn manifest(&self, dir: &Path) -> Manifest {
        let mut base = self.base.clone();
        if let Some(aero) = base.get("aero").and_then(Value::as_str).filter(|a| Path::new(a).is_absolute()) {
            base["aero"] = super::relative_to(Path::new(aero), dir).display().to_string().into();
        }
        Manifest {
            schema: MANIFEST_SCHEMA.into(),
            sweep: self.file.clone(),
            base,
            aero_digest: self.aero_digest.clone(),
            cases: self.n_cases,
        }
    }

    /// The sweep of an output directory, from its manifest alone (the
    /// base and its database need not exist any more).
    pub fn from_manifest(path: &Path) -> Result<Sweep, FileError> {
        let mut m: Manifest = super::read_schema(path, MANIFEST_SCHEMA)?;
        // The database as the sweep named it, from the manifest's place.
        if let Some(aero) = m.base.get("aero").and_then(Value::as_str).filter(|a| !Path::new(a).is_absolute())
        {
            let abs = super::parent_dir(path).join(aero);
            m.base["aero"] = std::fs::canonicalize(&abs).unwrap_or(abs).display().to_string().into();
        }
        let mut axes = Vec::new();
        let mut values = Vec::new();
        for (k, v) in &m.sweep.grid {
            let ax: AxisValues = serde_json::from_value(v.clone())
                .map_err(|e| FileError::format(path, &format!("$.sweep.grid.{k}"), e.to_string()))?;
            if let AxisValues::Range { steps, .. } = ax {
                if !(2..=HARD_MAX_CASES).contains(&steps) {
                    return Err(FileError::format(path, &format!("$.sweep.grid.{k}.steps"), "out of range"));
                }
            }
            axes.push(if k.contains('.') { k.clone() } else { format!("vehicle.{k}") });
            values.push(ax.values());
        }
        let n: Option<usize> = values.iter().try_fold(1usize, |n, v| n.checked_mul(v.len()));
        if n != Some(m.cases) || m.cases > HARD_MAX_CASES {
            return Err(FileError::format(path, "$.cases", "does not match the grid"));
        }
        Ok(Sweep {
            file: m.sweep,
            base_path: path.to_path_buf(),
            axes,
            values,
            n_cases: m.cases,
            base: m.base,
            aero_digest: m.aero_digest,
        })
    }

    /// The problem JSON of a case (not yet validated), with its aero path
    /// made relative to `dir`, where the case file will be written.
    pub fn case_problem(&self, case: &Case, dir: &Path) -> Result<Value, SetPathError> {
        let mut p = self.case_value(case)?;
        if let Some(aero) = p.get("aero").and_then(Value::as_str).filter(|a| Path::new(a).is_absolute()) {
            p["aero"] = super::relative_to(Path::new(aero), dir).display().to_string().into();
        }
        Ok(p)
    }

    /// The case's problem JSON with the aero path as loaded (absolute).
    fn case_value(&self, case: &Case) -> Result<Value, SetPathError> {
        let mut p = self.base.clone();
        for (a, (axis, &i)) in self.axes.iter().zip(&case.grid_index).enumerate() {
            // A whole number is written as an integer: an integer field
            // (`solver.iteration_budget`) refuses 12.0, a real one takes 12.
            let v = self.values[a][i];
            let v = if v.fract() == 0.0 && v.abs() < 9.0e15 { Value::from(v as i64) } else { Value::from(v) };
            set_path(&mut p, axis, v)?;
        }
        p["name"] = Value::from(format!("case_{:03}", case.index));
        Ok(p)
    }

    /// The fingerprint of a case: a digest of its problem (with this
    /// build's defaults filled in, keys in sorted order, the aero file by
    /// its content), the method and this program's version. A case file is
    /// reused, summarised or merged only under the fingerprint of the
    /// current sweep file.
    pub fn fingerprint(&self, case: &Case, method: Method) -> Result<String, SetPathError> {
        let p = self.case_value(case)?;
        // With every default filled in: a build whose defaults differ (the
        // linear solver's ordering, a tolerance) then reads the same file as
        // another problem and re-runs the case, instead of reusing a result
        // the current defaults would not give. A case that does not parse
        // keeps its text; it fails validation when it runs.
        let mut p = super::problem::ProblemFile::deserialize(&p)
            .ok()
            .and_then(|f| serde_json::to_value(f).ok())
            .unwrap_or(p);
        if let Some(d) = &self.aero_digest {
            p["aero"] = Value::from(format!("digest:{d}"));
        }
        // The start is part of what made a result: a cold case's file is
        // not a warm case's, though both are valid answers.
        let text = format!(
            "{}|{}|{}|touchdown {}",
            super::canonical_json(&p),
            method.as_str(),
            self.file.continuation.fingerprint_tag(),
            env!("CARGO_PKG_VERSION")
        );
        Ok(super::digest(text.as_bytes()))
    }

    /// Every file the sweep of the sweep file `path` reads: the sweep
    /// file, its base problem and the base's aerodynamic database.
    pub fn input_files(&self, path: &Path) -> Vec<std::path::PathBuf> {
        let mut files = vec![path.to_path_buf(), self.base_path.clone()];
        if let Some(aero) = self.base.get("aero").and_then(Value::as_str) {
            files.push(aero.into());
        }
        files
    }

    /// The names of the axes as a summary lists them (`mass_kg`,
    /// `limits.stop_distance_max_m`).
    pub fn axis_names(&self) -> Vec<String> {
        self.axes.iter().map(|a| short(a)).collect()
    }

    /// The case this one warm-starts from (`None` without continuation):
    /// its neighbour one step back along the axis where that step is the
    /// smallest relative change (`|ln(v_i / v_(i-1))|` for values of one
    /// sign; the first such axis on a tie). A neighbour that differs least
    /// is the best start: on the thesis grid the step from 10 to 32.5 t
    /// left a start 1.8 off the dynamics that IPOPT could not recover from,
    /// where the step from lift factor 1.5 to 2 converged. Every source
    /// has a smaller index, so the sources form a tree rooted at the first
    /// case, and the choice does not depend on the number of workers.
    pub fn source(&self, case: &Case) -> Option<usize> {
        if self.file.continuation == Continuation::None {
            return None;
        }
        self.neighbour(case)
    }

    /// The neighbour one step back along the axis of the smallest relative
    /// step (the warm mode's source).
    pub fn neighbour(&self, case: &Case) -> Option<usize> {
        self.neighbours(case).into_iter().find(|&(_, back)| back).map(|(i, _)| i)
    }

    /// Every case one step away along one axis, back or forward, nearest
    /// first by relative step (ties: axis order, back before forward),
    /// with `true` for a step back: the starts a cold sweep tries, in this
    /// order, for a case left undecided.
    pub fn neighbours(&self, case: &Case) -> Vec<(usize, bool)> {
        let step = |v: f64, w: f64| {
            if v * w > 0.0 {
                (v / w).ln().abs()
            } else {
                (v - w).abs() / v.abs().max(w.abs()).max(f64::MIN_POSITIVE)
            }
        };
        let mut out: Vec<(f64, usize, bool)> = Vec::new();
        for a in 0..case.grid_index.len() {
            let (k, vals) = (case.grid_index[a], &self.values[a]);
            let stride: usize = self.values[a + 1..].iter().map(Vec::len).product();
            if k > 0 {
                out.push((step(vals[k], vals[k - 1]), case.index - stride, true));
            }
            if k + 1 < vals.len() {
                out.push((step(vals[k], vals[k + 1]), case.index + stride, false));
            }
        }
        // A stable sort keeps axis order, back before forward, on ties.
        out.sort_by(|x, y| x.0.total_cmp(&y.0));
        out.into_iter().map(|(_, i, back)| (i, back)).collect()
    }
}

/// A sweep's name names its output directory (`results/NAME`): a plain
/// file name, never a path.
fn check_name(name: &str) -> Result<(), String> {
    let bad = name == "."
        || name == ".."
        || name.contains('/')
        || name.contains('\\')
        || name.contains('\0')
        || Path::new(name).is_absolute();
    if bad {
        return Err(format!("{name:?}: a sweep's name is a file name (no path, no . or ..)"));
    }
    Ok(())
}

fn short(axis: &str) -> String {
    axis.strip_prefix("vehicle.").unwrap_or(axis).to_string()
}

/// How a case ended, for the summary.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CaseSummary {
    /// Index.
    pub index: usize,
    /// Field -> value.
    pub config: BTreeMap<String, f64>,
    /// Solver status, or `failed` / `crashed`.
    pub status: CaseStatus,
    /// Verified feasible.
    pub feasible: bool,
    /// The verdict (`undecided` for a case that left no results).
    #[serde(default)]
    pub verdict: Verdict,
    /// With `verdict: "infeasible"`: the limits the nearest landing found
    /// violates.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub violations: Vec<Violation>,
    /// Objective.
    pub objective: Option<f64>,
    /// Touchdown state.
    pub touchdown: Option<TouchdownResult>,
    /// Stopping distance, m.
    pub stop_distance_m: Option<f64>,
    /// Signed margins to every limit, in the limit's units.
    pub margins: BTreeMap<String, f64>,
    /// The smallest margin relative to its limit's scale.
    pub binding: Option<(String, f64)>,
    /// IPOPT iterations over every pass.
    pub iterations: i64,
    /// Wall time of the case, s.
    pub wall_time_s: f64,
    /// Case it warm-started from.
    pub warm_start_from: Option<usize>,
    /// The case's landing under its problem's dispersions (a sweep whose
    /// problem carries them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dispersions: Option<super::results::CaseDispersions>,
    /// Error message of a failed case.
    pub error: Option<String>,
}

/// The sweep summary.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// `touchdown.sweep-summary/1`.
    pub schema: String,
    /// Sweep name.
    pub name: String,
    /// Axes and their values.
    pub axes: BTreeMap<String, Vec<f64>>,
    /// Every case, by index.
    pub cases: Vec<CaseSummary>,
    /// Cases finished.
    pub finished: usize,
    /// Cases verified feasible.
    pub feasible: usize,
    /// Cases decided infeasible.
    #[serde(default)]
    pub infeasible: usize,
    /// Cases without a verdict (failed and crashed cases included).
    #[serde(default)]
    pub undecided: usize,
    /// Cases that failed or crashed.
    pub failed: usize,
    /// Sum of the case wall times, s.
    pub case_time_s: f64,
    /// Wall time of this run, s.
    pub wall_time_s: f64,
    /// For each (mass, XLD): the smallest feasible wing area (m^2), if any.
    pub min_wing_area_m2: Vec<Requirement>,
    /// For each (mass, wing area): the smallest feasible XLD, if any.
    pub min_xld: Vec<Requirement>,
    /// The cases that have no file, in a summary merged from some of a
    /// sweep's directories only (`touchdown merge --partial`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missing: Vec<usize>,
}

/// One line of the requirement read-out.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Requirement {
    /// The fixed values.
    pub at: BTreeMap<String, f64>,
    /// The smallest feasible value of the free field, if any was feasible.
    pub smallest_feasible: Option<f64>,
}

impl Summary {
    /// Reads a sweep summary (schema checked, errors with their JSON path).
    pub fn read(path: &Path) -> Result<Summary, FileError> {
        let mut s: Summary = super::read_schema(path, SUMMARY_SCHEMA)?;
        // A summary written before verdicts existed has none: its verified
        // cases are `feasible`, the others stay `undecided`.
        let old = s.cases.iter().all(|c| c.verdict == Verdict::Undecided && c.violations.is_empty());
        if old {
            for c in s.cases.iter_mut().filter(|c| c.feasible) {
                c.verdict = Verdict::Feasible;
            }
        }
        Ok(s)
    }
}

/// The record a failed or crashed case leaves instead of its results
/// (`cases/case_NNN.error.json`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CaseFailure {
    /// `failed` (the worker reported an error) or `crashed` (it died).
    pub status: Failure,
    /// The worker's last words.
    pub error: String,
    /// The worker's exit code, when it exited.
    #[serde(default)]
    pub exit: Option<i32>,
    /// Wall time until it ended, s.
    #[serde(default)]
    pub wall_time_s: f64,
    /// The case's fingerprint ([`Sweep::fingerprint`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fingerprint: Option<String>,
    /// The neighbours whose verified trajectories the case was started
    /// from again after its cold start could not begin ([`NO_START_EXIT`]),
    /// in order; each of these attempts failed too.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub retried_from: Vec<usize>,
}

/// The exit code of a sweep worker whose case the guess law could not
/// start (it did not reach an event of the flight in its time): no NLP was
/// built, so the case has no answer yet, and the sweep starts it again from
/// a verified neighbour's trajectory as it does an undecided one.
pub const NO_START_EXIT: i32 = 4;

impl CaseFailure {
    /// Reads a case's failure record.
    pub fn read(path: &Path) -> Result<CaseFailure, FileError> {
        super::parse_json(&super::read_text(path)?, path)
    }

    /// The worker reported that the guess law could not start the case.
    pub fn no_start(&self) -> bool {
        self.status == Failure::Failed && self.exit == Some(NO_START_EXIT)
    }
}
