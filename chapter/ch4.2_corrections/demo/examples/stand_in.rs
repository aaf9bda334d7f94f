//! The page's "Correct it yourself" and "Retrain", natively, with the scripted expert as a
//! stand-in for the reader: the same code path the wasm build runs in the page (and the
//! browser test drives), for checking and for choosing the fine-tuning's settings on the
//! validation split.
//!
//! For each of `--episodes` practice starts, BC drives; whenever its action and the
//! expert's differ by more than `--threshold` (m/s, on either axis) the expert's action is
//! taken and recorded, as a reader who grabs the pusher would. Then BC is fine-tuned on its
//! demos plus those pairs and both policies are evaluated on the first `--starts` far
//! starts of a held-out split.
//!
//! Run: cargo run --release -p dagger-demo --example stand_in -- --split val

use dagger_demo::tune::{self, Dataset, Tuner};
use dagger_demo::{Demo, Policy, RUNNING, SUCCEEDED};

fn arg(name: &str, default: &str) -> String {
    let args: Vec<String> = std::env::args().collect();
    let at = args.iter().position(|a| a == name);
    at.and_then(|i| args.get(i + 1).cloned())
        .unwrap_or_else(|| default.to_string())
}

fn num<T: std::str::FromStr>(name: &str, default: &str) -> T {
    arg(name, default).parse().unwrap_or_else(|_| {
        eprintln!("error: {name} must be a number");
        std::process::exit(2)
    })
}

fn main() {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../measured");
    let bytes = std::fs::read(dir.join("bc.safetensors")).unwrap_or_else(|e| {
        eprintln!(
            "error: cannot read BC's weights in {} ({e}): run cargo xtask measure",
            dir.display()
        );
        std::process::exit(2)
    });
    let bc = Policy::from_safetensors(&bytes, "bc.safetensors").unwrap();
    let split = match arg("--split", "val").as_str() {
        "val" => 1u64 << 40,
        "dev" => 2 << 40,
        "test" => 3 << 40,
        other => {
            eprintln!("error: --split is val, dev or test, not {other}");
            std::process::exit(2)
        }
    };
    // The page's settings are these defaults (demo/page.js: TUNE_STEPS, LR, EVAL_STARTS;
    // the browser test's stand-in: its threshold and episodes).
    let (episodes, threshold): (u64, f32) = (num("--episodes", "10"), num("--threshold", "0.1"));
    let (steps, lr, starts): (usize, f32, usize) = (
        num("--steps", "150"),
        num("--lr", "0.001"),
        num("--starts", "50"),
    );
    // The default seed's configuration, from its record.
    let path = dir.join("seed0.json");
    let record: serde_json::Value = std::fs::read_to_string(&path)
        .ok()
        .and_then(|text| serde_json::from_str(&text).ok())
        .unwrap_or_else(|| {
            eprintln!(
                "error: cannot read {}: run cargo xtask measure",
                path.display()
            );
            std::process::exit(2)
        });
    let config = &record["metrics"]["config"];
    let field = |name: &str| {
        config[name].as_f64().unwrap_or_else(|| {
            eprintln!("error: the record's configuration has no number `{name}`");
            std::process::exit(2)
        })
    };
    let (seed, r_max) = (field("seed") as u64, field("r_max") as f32);
    let demos = field("bc_demos") as usize;

    let mut pairs = Dataset::new();
    let mut demo = Demo::new();
    demo.load_policy(bc.clone());
    for e in 0..episodes {
        demo.reset_seed(tune::practice_start(r_max, e));
        let mut taken = 0;
        loop {
            let label = demo.expert_label();
            let act = demo.policy_action().unwrap();
            let off = (act[0] - label[0]).abs().max((act[1] - label[1]).abs()) > threshold;
            let Some((pair, outcome)) = demo.step_action(if off { label } else { act }) else {
                break;
            };
            if off {
                pairs.push(pair);
                taken += 1;
            }
            if outcome != RUNNING {
                println!(
                    "episode {e}: {taken} frames corrected, success {}",
                    outcome == SUCCEEDED
                );
                break;
            }
        }
    }
    let mut data = tune::bc_demos(seed, r_max, demos);
    data.extend(pairs.iter().copied());
    let mut tuner = Tuner::new(&bc, &data, steps, lr, 1, "yours").unwrap();
    while tuner.step().is_some() {}
    let yours = tuner.policy();
    let far = tune::far_starts(split, r_max, starts);
    for (name, policy) in [("BC", &bc), ("yours", &yours)] {
        let k = far.iter().filter(|&&s| tune::succeeds(policy, s)).count();
        println!("{name}: {k} of {} far starts", far.len());
    }
    println!(
        "{} pairs corrected in {episodes} episodes; {} rows trained on",
        pairs.len(),
        data.len()
    );
}
