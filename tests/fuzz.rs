//! A seeded fuzzer over problem and sweep files: random mutations of the
//! shipped files (values of every JSON type and absurd magnitudes, deleted
//! and unknown fields, truncated text) go through parse, validation and the
//! building of the NLP on a tiny mesh, without a solve. No input may panic,
//! and every rejection must name the file and a JSON path.

// Tests unwrap: a failure is the test failing, with its message.
#![allow(clippy::unwrap_used)]

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use touchdown::io::problem::{Problem, ProblemFile};
use touchdown::io::sweep::Sweep;
use touchdown::model::dynamics::PhaseKind;
use touchdown::ocp::{build, sim_to_guess, uniform_mesh, Formulation, LandingStart};
use touchdown::sim::guess::GuessLaw;

/// Problem inputs tried (the issue asks for at least 10 000).
const PROBLEM_INPUTS: usize = 10_000;
/// Sweep inputs tried.
const SWEEP_INPUTS: usize = 2_000;

fn problems_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems")
}

/// Every JSON path of a document (objects and arrays).
fn paths(v: &serde_json::Value, at: Vec<String>, out: &mut Vec<Vec<String>>) {
    out.push(at.clone());
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                let mut p = at.clone();
                p.push(k.clone());
                paths(x, p, out);
            }
        }
        serde_json::Value::Array(a) => {
            // Long numeric arrays (tables, meshes) need not be walked whole.
            for (i, x) in a.iter().enumerate().take(4) {
                let mut p = at.clone();
                p.push(i.to_string());
                paths(x, p, out);
            }
        }
        _ => {}
    }
}

fn node<'a>(v: &'a mut serde_json::Value, at: &[String]) -> Option<&'a mut serde_json::Value> {
    let mut n = v;
    for k in at {
        n = match n {
            serde_json::Value::Object(m) => m.get_mut(k)?,
            serde_json::Value::Array(a) => a.get_mut(k.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    Some(n)
}

/// A value of a random type, often an absurd one.
fn random_value(rng: &mut fastrand::Rng) -> serde_json::Value {
    use serde_json::json;
    match rng.usize(0..18) {
        0 => json!(null),
        1 => json!(rng.bool()),
        2 => json!(0),
        3 => json!(-1),
        4 => json!(1e308),
        5 => json!(-1e308),
        6 => json!(1e-300),
        7 => json!(rng.f64() * 200.0 - 100.0),
        8 => json!(rng.u64(0..u64::MAX)),
        9 => json!("NaN"),
        10 => json!([]),
        11 => json!([1, 2, 3]),
        12 => json!({}),
        // Names that are paths, and counts that would allocate without end.
        13 => json!("../../ESCAPED"),
        14 => json!("/tmp/absolute"),
        15 => json!("."),
        16 => json!(1_000_000_000u64),
        _ => json!({"unknown_field": 1}),
    }
}

/// One random mutation of `doc` (as text: some are not even JSON).
fn mutate(doc: &serde_json::Value, rng: &mut fastrand::Rng) -> String {
    let mut v = doc.clone();
    let mut all = Vec::new();
    paths(&v, Vec::new(), &mut all);
    for _ in 0..rng.usize(1..4) {
        let at = &all[rng.usize(0..all.len())];
        match rng.usize(0..10) {
            0 if !at.is_empty() => {
                // Delete the field.
                let (last, parent) = at.split_last().unwrap_or((&at[0], &[]));
                if let Some(serde_json::Value::Object(m)) = node(&mut v, parent) {
                    m.remove(last);
                }
            }
            1 => {
                if let Some(serde_json::Value::Object(m)) = node(&mut v, at) {
                    m.insert(format!("no_such_field_{}", rng.u8(..)), random_value(rng));
                }
            }
            2 => {
                // Scale a number by a huge or tiny factor, or flip its sign.
                if let Some(n) = node(&mut v, at) {
                    if let Some(x) = n.as_f64() {
                        let f = [1e6, 1e-6, -1.0, 1e12, 0.0][rng.usize(0..5)];
                        *n = serde_json::json!(x * f);
                    }
                }
            }
            _ => {
                if let Some(n) = node(&mut v, at) {
                    *n = random_value(rng);
                }
            }
        }
    }
    let text = serde_json::to_string_pretty(&v).unwrap_or_default();
    if rng.usize(0..20) == 0 {
        // Cut anywhere (on a character boundary).
        let mut cut = rng.usize(0..text.len().max(1));
        while !text.is_char_boundary(cut) {
            cut -= 1;
        }
        return text[..cut].to_string();
    }
    text
}

/// Builds the NLP of a valid problem on a tiny mesh from its guess law.
fn build_tiny(p: &Problem) {
    let Ok(flight) = GuessLaw::from_problem(p).fly_problem(p) else { return };
    let (kinds, start): (&[PhaseKind], Option<LandingStart>) = match p.file.mode {
        touchdown::io::problem::Mode::Descent | touchdown::io::problem::Mode::Sequential => {
            (&[PhaseKind::Glide, PhaseKind::Flare], None)
        }
        touchdown::io::problem::Mode::Landing => return,
        touchdown::io::problem::Mode::Merged => (
            &[PhaseKind::Glide, PhaseKind::Flare, PhaseKind::Derotation, PhaseKind::Braking],
            Some(LandingStart::Linked),
        ),
    };
    if flight.phases.len() < kinds.len() {
        return;
    }
    let guesses: Vec<_> = flight.phases.iter().take(kinds.len()).map(sim_to_guess).collect();
    let tiny = touchdown::io::problem::Intervals { glide: 3, flare: 3, derotation: 3, braking: 3 };
    let mesh = uniform_mesh(&tiny, kinds);
    for f in [Formulation::Original, Formulation::Elastic] {
        let _ = build(p, kinds, &mesh, start, &guesses, touchdown::ocp::Statics::default(), f);
    }
}

fn check_rejection(file: &str, at: &str, reason: &str, input: &str) {
    assert!(at.starts_with('$'), "rejection without a JSON path ({at}: {reason}) for\n{input}");
    assert!(!reason.is_empty(), "rejection without a reason at {at} in {file}");
}

#[test]
fn random_problem_files_never_panic_and_every_rejection_names_a_path() {
    let dir = problems_dir();
    let seeds: Vec<serde_json::Value> =
        ["shuttle_descent.json", "shuttle_landing.json", "shuttle_merged.json", "shuttle_sequential.json"]
            .iter()
            .map(|n| serde_json::from_str(&std::fs::read_to_string(dir.join(n)).unwrap()).unwrap())
            .collect();
    let mut rng = fastrand::Rng::with_seed(0x70c4_d0d1);
    let (mut accepted, mut built) = (0, 0);
    let file = dir.join("fuzz.json");
    for i in 0..PROBLEM_INPUTS {
        let text = mutate(&seeds[i % seeds.len()], &mut rng);
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            match ProblemFile::parse(&text, "fuzz.json") {
                Err(e) => check_rejection(&e.file, &e.at, &e.reason, &text),
                Ok(f) => match Problem::from_file(f, &file) {
                    Err(e) => check_rejection(&e.file, &e.at, &e.reason, &text),
                    Ok(p) => {
                        accepted += 1;
                        // The guess law flies for a few seconds of CPU; a
                        // sample of the valid inputs is built.
                        if accepted % 100 == 1 {
                            build_tiny(&p);
                            built += 1;
                        }
                    }
                },
            }
        }));
        assert!(outcome.is_ok(), "input {i} panicked:\n{text}");
    }
    // The mutations must reach past the parser, or the build is not tested.
    eprintln!("{accepted} of {PROBLEM_INPUTS} accepted, {built} built");
    assert!(accepted > 100 && built > 5, "{accepted} accepted, {built} built");
}

#[test]
fn random_sweep_files_never_panic_and_every_rejection_names_a_path() {
    let seed: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(problems_dir().join("sweep_thesis.json")).unwrap())
            .unwrap();
    let tmp = tempfile::tempdir().unwrap();
    // Beside the shipped problems, so that `base` resolves.
    let base = problems_dir().join("shuttle_merged.json");
    let mut rng = fastrand::Rng::with_seed(0x5eed_5eed);
    let mut accepted = 0;
    for i in 0..SWEEP_INPUTS {
        let mut text = mutate(&seed, &mut rng);
        text = text.replace("\"shuttle_merged.json\"", &format!("{:?}", base.display().to_string()));
        let path = tmp.path().join("s.json");
        std::fs::write(&path, &text).unwrap();
        let outcome = catch_unwind(AssertUnwindSafe(|| match Sweep::load(Path::new(&path)) {
            Err(e) => check_rejection(&e.file, &e.at, &e.reason, &text),
            Ok(s) => {
                accepted += 1;
                // Whatever was accepted is bounded and names no path.
                assert!(s.n_cases <= touchdown::io::sweep::HARD_MAX_CASES, "{} cases:\n{text}", s.n_cases);
                assert!(!s.file.name.contains('/') && s.file.name != "." && s.file.name != "..", "{text}");
                for c in s.cases().take(3) {
                    let _ = s.case_problem(&c, tmp.path());
                }
            }
        }));
        assert!(outcome.is_ok(), "sweep input {i} panicked:\n{text}");
    }
    assert!(accepted > 50, "{accepted} accepted");
}
