//! The reactive clone's ceiling for this expert: behaviour cloning on N expert demos from
//! the *full* start annulus, so that coverage is not what it lacks.
//!
//! ```text
//! cargo run --release -p dagger --example ceiling -- [--seed S] [--demos 50,200,400]
//! ```
//!
//! For each N it runs the chapter's own binary with its default configuration except
//! `--bc-demos N --r-max 0.24` (the annulus's outer radius, so every start qualifies) and
//! one one-rollout DAgger round, which the binary needs and this table ignores. It prints
//! BC's successes on the test and the validation split with their 95% Wilson intervals.
//! For seed 0 the chapter measures the same three runs as its experiments (`ceiling50`,
//! `ceiling200`, `ceiling400` in meta.yaml), whose records the page quotes; this prints
//! the table for any seed.
//! Design an expert against this number (on validation), never against the chapter's
//! test numbers.

use std::path::Path;
use std::process::Command;

fn main() {
    let (mut seed, mut demos) = (0u64, vec![50usize, 200, 400]);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let value = args.next().unwrap_or_default();
        match a.as_str() {
            "--seed" => {
                seed = value
                    .parse()
                    .unwrap_or_else(|_| usage("--seed takes a number"))
            }
            "--demos" => {
                let parsed: Result<Vec<usize>, _> = value.split(',').map(str::parse).collect();
                demos = parsed
                    .ok()
                    .filter(|d| !d.is_empty() && !d.contains(&0))
                    .unwrap_or_else(|| {
                        usage("--demos takes counts of at least 1, comma-separated")
                    });
            }
            _ => usage(&format!("unknown argument {a}")),
        }
    }
    let out = tempfile::tempdir().expect("a temporary directory");
    println!("seed {seed}: BC on N full-annulus expert demos, the chapter's policy and training");
    println!(
        "{:>5} {:>8} {:>8}  {:>17} {:>9}  {:>17}",
        "N", "frames", "test", "95% Wilson CI", "val", "95% Wilson CI"
    );
    for n in demos {
        let dir = out.path().join(n.to_string());
        let row = bc_row(seed, n, &dir);
        println!(
            "{n:>5} {:>8} {:>8}  {:>17} {:>9}  {:>17}",
            row["frames"].as_u64().unwrap(),
            format!("{}/{}", row["k"], row["n"]),
            ci(row["k"].as_u64().unwrap(), row["n"].as_u64().unwrap()),
            format!("{}/{}", row["val_k"], row["val_n"]),
            ci(
                row["val_k"].as_u64().unwrap(),
                row["val_n"].as_u64().unwrap()
            ),
        );
    }
}

/// Runs the chapter's binary for `n` demos and returns its BC row.
fn bc_row(seed: u64, n: usize, dir: &Path) -> serde_json::Value {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .args([
            "run",
            "--release",
            "-q",
            "-p",
            "dagger",
            "--bin",
            "dagger",
            "--",
        ])
        .args([
            "--seed",
            &seed.to_string(),
            "--bc-demos",
            &n.to_string(),
            "--r-max",
            "0.24",
        ])
        .args(["--dagger-iters", "1", "--rollouts", "1", "--out"])
        .arg(dir)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(std::process::Stdio::null())
        .status()
        .expect("run cargo");
    assert!(
        status.success(),
        "the dagger run for N = {n} failed ({status})"
    );
    let text = std::fs::read_to_string(dir.join("metrics.json")).expect("metrics.json written");
    let metrics: serde_json::Value = serde_json::from_str(&text).expect("metrics.json is JSON");
    metrics["rounds"][0].clone()
}

/// "rate [lo, hi]" in percent, the Wilson score interval at 95%.
fn ci(k: u64, n: u64) -> String {
    let (k, n, z) = (k as f64, n as f64, 1.959963985);
    let p = k / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    let (lo, hi) = ((centre - half).max(0.0), (centre + half).min(1.0));
    format!("{:.1}% [{:.1}, {:.1}]", 100.0 * p, 100.0 * lo, 100.0 * hi)
}

fn usage(message: &str) -> ! {
    eprintln!("error: {message}\nusage: ceiling [--seed S] [--demos N,N,...]");
    std::process::exit(2);
}
