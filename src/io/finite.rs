//! Numbers that may be missing: a non-finite number (NaN or infinite) is
//! written as `null`, and `null` is read back as NaN, so that a results
//! file whose solve produced one is still written and read, with a note
//! saying where (`Results::write`). Each module is a `serde(with = ...)`
//! helper for one shape: a number, a list, a map of numbers, a map of
//! lists.

use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::collections::BTreeMap;

fn out(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

fn back(v: Option<f64>) -> f64 {
    v.unwrap_or(f64::NAN)
}

/// One number.
pub mod num {
    use super::*;

    /// Writes `v`, or `null` when it is not finite.
    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        out(*v).serialize(s)
    }

    /// Reads a number, `null` as NaN.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(back(Option::<f64>::deserialize(d)?))
    }
}

/// A list of numbers.
pub mod list {
    use super::*;

    /// Writes each number, `null` where it is not finite.
    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        v.iter().map(|x| out(*x)).collect::<Vec<_>>().serialize(s)
    }

    /// Reads the list, `null` as NaN.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Ok(Vec::<Option<f64>>::deserialize(d)?.into_iter().map(back).collect())
    }
}

/// A map of numbers.
pub mod map {
    use super::*;

    /// Writes each number, `null` where it is not finite.
    pub fn serialize<S: Serializer>(v: &BTreeMap<String, f64>, s: S) -> Result<S::Ok, S::Error> {
        v.iter().map(|(k, x)| (k, out(*x))).collect::<BTreeMap<_, _>>().serialize(s)
    }

    /// Reads the map, `null` as NaN.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<BTreeMap<String, f64>, D::Error> {
        Ok(BTreeMap::<String, Option<f64>>::deserialize(d)?.into_iter().map(|(k, x)| (k, back(x))).collect())
    }
}

/// A map of lists of numbers (a phase's time histories).
pub mod series {
    use super::*;

    /// Writes each number, `null` where it is not finite.
    pub fn serialize<S: Serializer>(v: &BTreeMap<String, Vec<f64>>, s: S) -> Result<S::Ok, S::Error> {
        v.iter()
            .map(|(k, xs)| (k, xs.iter().map(|x| out(*x)).collect::<Vec<_>>()))
            .collect::<BTreeMap<_, _>>()
            .serialize(s)
    }

    /// Reads the map, `null` as NaN.
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<BTreeMap<String, Vec<f64>>, D::Error> {
        Ok(BTreeMap::<String, Vec<Option<f64>>>::deserialize(d)?
            .into_iter()
            .map(|(k, xs)| (k, xs.into_iter().map(back).collect()))
            .collect())
    }
}

/// Where a number is not finite: `path` (a JSON path) for each of
/// `values` that is not, with its index or key appended.
pub struct Scan {
    /// The JSON paths found, in the order scanned.
    pub paths: Vec<String>,
}

impl Scan {
    /// An empty scan.
    pub fn new() -> Self {
        Scan { paths: Vec::new() }
    }

    /// One number at `path`.
    pub fn num(&mut self, path: &str, v: f64) {
        if !v.is_finite() {
            self.paths.push(path.to_string());
        }
    }

    /// A list at `path`: the first element that is not finite, with how
    /// many are not.
    pub fn list(&mut self, path: &str, v: &[f64]) {
        let bad: Vec<usize> = (0..v.len()).filter(|&i| !v[i].is_finite()).collect();
        if let Some(&first) = bad.first() {
            let more = if bad.len() > 1 { format!(" (and {} more)", bad.len() - 1) } else { String::new() };
            self.paths.push(format!("{path}[{first}]{more}"));
        }
    }

    /// A map of numbers at `path`.
    pub fn map(&mut self, path: &str, v: &BTreeMap<String, f64>) {
        for (k, x) in v {
            self.num(&format!("{path}.{k}"), *x);
        }
    }

    /// A map of lists at `path`.
    pub fn series(&mut self, path: &str, v: &BTreeMap<String, Vec<f64>>) {
        for (k, xs) in v {
            self.list(&format!("{path}.{k}"), xs);
        }
    }
}

impl Default for Scan {
    fn default() -> Self {
        Scan::new()
    }
}
