//! The artifact's promises, checked through its command line: determinism across runs and
//! thread counts, intervals that match an independent computation, clear errors for bad
//! values, and a saved policy that loads.

use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

const DAGGER: &str = env!("CARGO_BIN_EXE_dagger");

/// A configuration small enough for a test but with several rounds, so the Bonferroni
/// correction has something to correct. `--dev`: tests never spend the test split.
const TINY: &[&str] = &[
    "--dev",
    "--bc-demos",
    "3",
    "--dagger-iters",
    "4",
    "--rollouts",
    "2",
    "--epochs",
    "2",
    "--hidden-dim",
    "16",
    "--n-seeds",
    "1",
    "--eval-episodes",
    "4",
];

fn run(args: &[&str], out: &Path, threads: &str) -> Output {
    let output = Command::new(DAGGER)
        .args(args)
        .arg("--out")
        .arg(out)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .expect("run the dagger binary");
    assert!(
        output.status.success(),
        "dagger {args:?} failed:\n{}",
        String::from_utf8_lossy(&output.stderr)
    );
    output
}

fn metrics(dir: &Path) -> Value {
    let text = std::fs::read_to_string(dir.join("metrics.json")).expect("metrics.json written");
    serde_json::from_str(&text).expect("metrics.json is JSON")
}

#[test]
fn smoke_metrics_are_byte_identical_across_runs_and_thread_counts() {
    let tmp = tempfile::tempdir().unwrap();
    let dirs: Vec<_> = ["1", "2", "2"]
        .iter()
        .enumerate()
        .map(|(i, threads)| {
            let dir = tmp.path().join(format!("run{i}"));
            run(&["--smoke", "--seed", "3"], &dir, threads);
            std::fs::read_to_string(dir.join("metrics.json")).unwrap()
        })
        .collect();
    assert_eq!(dirs[0], dirs[1], "1 thread and 2 threads disagree");
    assert_eq!(dirs[1], dirs[2], "two runs with 2 threads disagree");
    // And the seed matters: another seed gives other data.
    let other = tmp.path().join("other");
    run(&["--smoke", "--seed", "4"], &other, "2");
    let (a, b) = (metrics(&tmp.path().join("run0")), metrics(&other));
    assert_ne!(
        a["rounds"][0]["frames"], b["rounds"][0]["frames"],
        "seeds 3 and 4 collected the same demos"
    );
}

/// Wilson score interval, written independently of the artifact.
fn wilson(k: f64, n: f64, z: f64) -> (f64, f64) {
    let p = k / n;
    let centre = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
    let half = z / (1.0 + z * z / n) * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// Newcombe's hybrid score interval for pa - pb.
fn newcombe(ka: f64, na: f64, kb: f64, nb: f64, z: f64) -> (f64, f64) {
    let (pa, pb) = (ka / na, kb / nb);
    let ((la, ua), (lb, ub)) = (wilson(ka, na, z), wilson(kb, nb, z));
    let lo = pa - pb - ((pa - la).powi(2) + (ub - pb).powi(2)).sqrt();
    let hi = pa - pb + ((ua - pa).powi(2) + (pb - lb).powi(2)).sqrt();
    (lo, hi)
}

const Z95: f64 = 1.959963985;

#[test]
fn reference_implementation_matches_published_values() {
    // 10/200: the interval every statistics table gives; 35/200 vs 10/200: the course's
    // original DAgger result, whose recovery CI was reported as [+0.064, +0.188].
    let (lo, hi) = wilson(10.0, 200.0, Z95);
    assert!(
        (lo - 0.027_382_6).abs() < 1e-6 && (hi - 0.089_578_1).abs() < 1e-6,
        "{lo} {hi}"
    );
    let (lo, hi) = newcombe(35.0, 200.0, 10.0, 200.0, Z95);
    assert_eq!(
        (format!("{lo:.3}"), format!("{hi:.3}")),
        ("0.064".into(), "0.188".into())
    );
}

#[test]
fn intervals_in_metrics_match_an_independent_computation() {
    let tmp = tempfile::tempdir().unwrap();
    run(TINY, tmp.path(), "2");
    let m = metrics(tmp.path());
    // Four comparisons with BC at family-wise 0.05: z = Phi^-1(1 - 0.05 / 8).
    let z4 = m["bonferroni_z"].as_f64().unwrap();
    assert!(
        (z4 - 2.497_705_474_412_373_7).abs() < 1e-9,
        "bonferroni_z = {z4}"
    );
    let rounds = m["rounds"].as_array().unwrap();
    assert_eq!(rounds.len(), 5, "BC plus four DAgger rounds");
    let get = |r: &Value, key: &str| r[key].as_f64().unwrap();
    let bc = &rounds[0];
    assert!(
        get(bc, "diff") == 0.0 && get(bc, "mcnemar_p") == 1.0 && get(bc, "wins") == 0.0,
        "BC compared with itself gains nothing"
    );
    for r in rounds {
        let (k, n) = (get(r, "k"), get(r, "n"));
        assert_eq!(get(r, "rate"), k / n);
        let (lo, hi) = wilson(k, n, Z95);
        let ci = r["wilson"].as_array().unwrap();
        assert!(
            (ci[0].as_f64().unwrap() - lo).abs() < 1e-12,
            "wilson of {r}"
        );
        assert!(
            (ci[1].as_f64().unwrap() - hi).abs() < 1e-12,
            "wilson of {r}"
        );
    }
    for r in rounds {
        // The outcomes, start by start, add up to the counts.
        for (split, k, n) in [
            ("test", "k", "n"),
            ("val", "val_k", "val_n"),
            ("dev", "dev_k", "dev_n"),
        ] {
            let bits = r[format!("{split}_outcomes")].as_str().unwrap();
            assert_eq!(bits.len() as f64, get(r, n), "{split} of {r}");
            assert_eq!(
                bits.matches('1').count() as f64,
                get(r, k),
                "{split} of {r}"
            );
        }
        let pairs = |a: char, b: char| {
            let (mine, bcs) = (
                r["test_outcomes"].as_str().unwrap(),
                bc["test_outcomes"].as_str().unwrap(),
            );
            mine.chars()
                .zip(bcs.chars())
                .filter(|&(x, y)| x == a && y == b)
                .count() as f64
        };
        assert_eq!(
            (get(r, "wins"), get(r, "losses")),
            (pairs('1', '0'), pairs('0', '1'))
        );
    }
    for r in &rounds[1..] {
        let (k, n, bk, bn) = (get(r, "k"), get(r, "n"), get(bc, "k"), get(bc, "n"));
        for (key, z) in [("diff_ci", Z95), ("bonferroni_ci", z4)] {
            let (lo, hi) = newcombe(k, n, bk, bn, z);
            let ci = r[key].as_array().unwrap();
            assert!((ci[0].as_f64().unwrap() - lo).abs() < 1e-12, "{key} of {r}");
            assert!((ci[1].as_f64().unwrap() - hi).abs() < 1e-12, "{key} of {r}");
        }
        assert_eq!(
            r["significant"].as_bool().unwrap(),
            r["diff_ci"][0].as_f64().unwrap() > 0.0
        );
    }
    // Both selections point at a round, BC included, and the validation one is the
    // earliest with the most validation successes.
    for key in ["best_on_test", "best_on_val"] {
        let i = m[key].as_u64().unwrap() as usize;
        assert!(i < rounds.len(), "{key} = {i}");
    }
    let val: Vec<f64> = rounds.iter().map(|r| get(r, "val_k")).collect();
    let best = val.iter().cloned().fold(f64::MIN, f64::max);
    let first = val.iter().position(|&v| v == best).unwrap();
    assert_eq!(
        m["best_on_val"].as_u64().unwrap() as usize,
        first,
        "validation {val:?}"
    );
}

#[test]
fn a_smoke_run_reports_the_dev_split_and_never_the_test_split() {
    // The development split is graded beside the controls, so the two can be compared.
    let tmp = tempfile::tempdir().unwrap();
    run(&["--smoke", "--controls"], tmp.path(), "2");
    let m = metrics(tmp.path());
    assert_eq!(m["config"]["dev"], Value::Bool(true));
    for r in m["rounds"].as_array().unwrap() {
        assert!(
            !r["dev_outcomes"].as_str().unwrap().is_empty(),
            "graded: {r}"
        );
        assert_eq!(
            r["test_outcomes"], r["dev_outcomes"],
            "the reported split is the dev split"
        );
    }
    // Without the controls the default run leaves the development split out.
    let tmp = tempfile::tempdir().unwrap();
    run(&["--smoke"], tmp.path(), "2");
    let m = metrics(tmp.path());
    for r in m["rounds"].as_array().unwrap() {
        assert_eq!(r["dev_n"], 0, "not graded: {r}");
    }
}

#[test]
fn controls_match_the_selected_rounds_frames_and_retrains_start_from_the_chapters_run() {
    let tmp = tempfile::tempdir().unwrap();
    let args: Vec<&str> = TINY
        .iter()
        .copied()
        .chain(["--controls", "--retrains", "2"])
        .collect();
    run(&args, tmp.path(), "2");
    let m = metrics(tmp.path());
    let rounds = m["rounds"].as_array().unwrap();
    let selected = &rounds[m["best_on_val"].as_u64().unwrap() as usize];
    let controls = m["controls"].as_array().unwrap();
    let labels: Vec<&str> = controls
        .iter()
        .map(|c| c["label"].as_str().unwrap())
        .collect();
    assert_eq!(labels, ["full-range", "near-start"]);
    let (budget, bc_frames) = (
        selected["frames"].as_u64().unwrap(),
        rounds[0]["frames"].as_u64().unwrap(),
    );
    for c in controls {
        // At least the budget, and over it by less than one episode (at most 300 steps).
        let frames = c["frames"].as_u64().unwrap();
        assert!(
            frames >= budget && frames < budget.max(bc_frames) + 300,
            "{frames} vs {budget}"
        );
        let gain = &c["selected_gain"];
        let diff = selected["rate"].as_f64().unwrap() - c["rate"].as_f64().unwrap();
        assert!(
            (gain["diff"].as_f64().unwrap() - diff).abs() < 1e-12,
            "{gain}"
        );
    }
    let retrained = m["retrained"].as_array().unwrap();
    assert_eq!(
        retrained.len(),
        4,
        "BC, the selected round and both controls"
    );
    let first_runs: Vec<&Value> = rounds[..1]
        .iter()
        .chain([selected])
        .chain(controls)
        .map(|r| &r["k"])
        .collect();
    for (r, k) in retrained.iter().zip(first_runs) {
        let ks = r["k"].as_array().unwrap();
        assert_eq!((ks.len(), &ks[0]), (3, k), "{r}");
    }
}

#[test]
fn saved_policy_loads_with_its_normaliser() {
    let tmp = tempfile::tempdir().unwrap();
    run(&["--smoke"], tmp.path(), "2");
    let (mlp, extra) = nn::Mlp::load_safetensors(&tmp.path().join("policy.safetensors")).unwrap();
    assert_eq!(mlp.sizes(), &[pusht::OBS_DIM, 256, 256, pusht::ACT_DIM]);
    let names: Vec<&str> = extra.iter().map(|(name, _)| name.as_str()).collect();
    assert_eq!(names, ["norm.lo", "norm.range"]);
    assert!(extra.iter().all(|(_, v)| v.len() == pusht::OBS_DIM));
    let timings: Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.path().join("timings.json")).unwrap())
            .unwrap();
    assert!(timings["bc"].as_f64().unwrap() >= 0.0);
}

#[test]
fn bad_values_are_rejected_with_a_clear_message() {
    for (args, expected) in [
        (&["--eval-episodes", "0"][..], "at least 1"),
        (&["--rollouts", "0"][..], "at least 1"),
        (&["--r-max", "0.30"][..], "spawn annulus"),
        (&["--r-max", "0.05"][..], "spawn annulus"),
        (&["--beta-decay", "0"][..], "(0, 1]"),
        (&["--beta-decay", "1.5"][..], "(0, 1]"),
        (&["--dagger-iters", "99"][..], "must be below 99"),
        (&["--seed", "minus-one"][..], "invalid digit"),
    ] {
        let out = Command::new(DAGGER)
            .args(args)
            .arg("--out")
            .arg("/nonexistent/never")
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains(args[0]) && stderr.contains(expected),
            "{args:?}: {stderr}"
        );
    }
}

#[test]
fn unwritable_out_dir_is_an_error_not_a_panic() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("a-file");
    std::fs::write(&file, "not a directory").unwrap();
    let out = Command::new(DAGGER)
        .args(["--smoke", "--out"])
        .arg(&file)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("--out") && !stderr.contains("panicked"),
        "{stderr}"
    );
}
