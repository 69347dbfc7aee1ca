//! `touchdown submit --dry-run`: the array's tasks split the run as the
//! local run is split by hand, the merge job joins them, nothing is
//! written, and the flags each task sets itself are refused in the
//! command. (The scripts run on a real Slurm in `.ci/slurm-test`.)
#![allow(clippy::unwrap_used)]

use std::process::{Command, Output};

fn touchdown(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_touchdown"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap()
}

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target").join("test-submit").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_dry_run_prints_the_split_and_writes_nothing() {
    let d = scratch("dry").join("out");
    let out = d.to_str().unwrap();
    let o = touchdown(&[
        "submit",
        "--tasks",
        "3",
        "--out",
        out,
        "--dry-run",
        "--",
        "sweep",
        "problems/sweep_hl20_mass.json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    for k in 1..=3 {
        assert!(text.contains(&format!("--shard {k}/3 --jobs 1 --out {out}/task_{k}")), "{text}");
    }
    assert!(text.contains("#SBATCH --array=1-3"), "{text}");
    assert!(
        text.contains(&format!("merge {out}/task_1 {out}/task_2 {out}/task_3 --summary {out}/summary.json"))
    );
    assert!(!d.exists(), "a dry run wrote {}", d.display());
    // Ten samples in three tasks: index ranges 0-2, 3-5, 6-9, one seed.
    let o = touchdown(&[
        "submit",
        "--tasks",
        "3",
        "--out",
        out,
        "--dry-run",
        "--",
        "dispersions",
        "problems/shuttle_landing.json",
        "--samples",
        "10",
        "--seed",
        "4",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    for (first, n) in [(0, 3), (3, 3), (6, 4)] {
        assert!(text.contains(&format!("--seed 4 --first {first} --samples {n} --jobs 1")), "{text}");
    }
    assert!(text.contains("--first 0 --samples 10 --merge"), "{text}");
}

#[test]
fn the_flags_a_task_sets_itself_are_refused() {
    let d = scratch("refused").join("out");
    let out = d.to_str().unwrap();
    for (command, flag) in [
        (vec!["sweep", "problems/sweep_hl20_mass.json", "--out", "x"], "--out"),
        (vec!["sweep", "problems/sweep_hl20_mass.json", "--shard", "1/2"], "--shard"),
        (vec!["dispersions", "problems/shuttle_landing.json", "--jobs", "2"], "--jobs"),
        (
            vec![
                "requirement",
                "problems/shuttle_landing.json",
                "--maximize",
                "mass_kg",
                "--merge",
                "a.json",
            ],
            "--merge",
        ),
        (vec!["solve", "problems/shuttle_landing.json"], "expected sweep, dispersions or requirement"),
    ] {
        let mut args = vec!["submit", "--out", out, "--dry-run", "--"];
        args.extend(&command);
        let o = touchdown(&args);
        assert!(!o.status.success(), "{command:?} was accepted");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(flag), "{command:?}: {err}");
    }
    assert!(!d.exists());
}
