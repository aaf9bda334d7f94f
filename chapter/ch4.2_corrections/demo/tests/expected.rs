//! The native side of the demo's parity test: what the wasm build must reproduce.
//!
//! - `parity/expert.json`: the expert's episodes from 20 starts of the artifact's
//!   development split, ending in states whose bits the wasm build must match exactly;
//! - `parity/policies.json`: the outcome of BC's and the selected round's policy (the
//!   weights `cargo xtask measure` keeps in `measured/`) on the default seed's 200
//!   development starts, which the wasm build must agree with on at least 97% of starts.
//!
//! The files are compared with what this code computes now; `cargo xtask build-demo`
//! runs this test with `CHAPTERKIT_DEMO_WRITE_EXPECTED=1`, which writes them instead.
//! `CHAPTERKIT_DEMO_WEIGHTS=DIR` and `CHAPTERKIT_DEMO_PARITY=DIR` read the weights from,
//! and write the expectations to, other directories (to check weights not yet kept).

use std::path::{Path, PathBuf};

use dagger_demo::{Demo, Policy, SUCCEEDED};
use serde_json::{json, Value};

/// The artifact's development split (`DEV_STARTS` in `dagger.rs`, its test split until the
/// fresh one): start seeds `TEST_STARTS + suite * 1000 + episode`, 20 suites of 10 episodes
/// (`eval_start`). Parity needs only starts the native build also ran, not the test split.
const TEST_STARTS: u64 = 2 << 40;
const SUITES: u64 = 20;
const EPISODES: u64 = 10;

fn test_starts() -> Vec<u64> {
    (0..SUITES)
        .flat_map(|s| (0..EPISODES).map(move |e| TEST_STARTS + s * 1000 + e))
        .collect()
}

fn demo_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn parity_dir() -> PathBuf {
    std::env::var_os("CHAPTERKIT_DEMO_PARITY")
        .map_or_else(|| demo_dir().join("parity"), PathBuf::from)
}

fn writing() -> bool {
    std::env::var_os("CHAPTERKIT_DEMO_WRITE_EXPECTED").is_some_and(|v| v == "1")
}

/// Compares `value` with the committed file, or writes it when asked to.
fn expect(name: &str, value: &Value) {
    let path = parity_dir().join(name);
    let text = serde_json::to_string_pretty(value).expect("json") + "\n";
    if writing() {
        std::fs::create_dir_all(parity_dir()).expect("create the parity directory");
        let tmp = path.with_extension("json.tmp");
        std::fs::write(&tmp, &text).expect("write the expectations");
        std::fs::rename(&tmp, &path).expect("move the expectations into place");
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == text,
        "{} does not hold what the native build computes now; run `cargo xtask build-demo` \
         (it rebuilds the wasm and writes this file) and commit the chapter's demo/",
        path.display()
    );
}

#[test]
fn expert_episodes_end_in_the_expected_bits() {
    // The first episode of each of the 20 test suites.
    let starts: Vec<u64> = (0..SUITES).map(|s| TEST_STARTS + s * 1000).collect();
    let mut episodes = Vec::new();
    let mut demo = Demo::new();
    for &start in &starts {
        demo.reset_seed(start);
        while demo.step_expert() == dagger_demo::RUNNING {}
        let bits: Vec<String> = demo
            .state()
            .iter()
            .map(|v| format!("{:08x}", v.to_bits()))
            .collect();
        episodes.push(json!({ "start": start, "state_bits": bits }));
    }
    let value = json!({
        "what": "expert episodes from 20 test starts: the final demo_state, as f32 bits",
        "episodes": episodes,
    });
    expect("expert.json", &value);
}

/// The policy files `cargo xtask measure` keeps for the default seed.
const POLICIES: [(&str, &str); 2] = [("bc", "bc.safetensors"), ("selected", "policy.safetensors")];

#[test]
fn policies_on_the_test_starts_have_the_expected_outcomes() {
    let weights = std::env::var_os("CHAPTERKIT_DEMO_WEIGHTS")
        .map_or_else(|| demo_dir().join("../measured"), PathBuf::from);
    let present: Vec<bool> = POLICIES
        .iter()
        .map(|(_, f)| weights.join(f).is_file())
        .collect();
    let expected = parity_dir().join("policies.json");
    if present.iter().all(|p| !p) {
        // No weights kept yet: there must be no expectations from other weights either.
        assert!(
            writing() || !expected.exists(),
            "{} exists, but {} holds no policy weights; run `cargo xtask measure` and then \
             `cargo xtask build-demo`",
            expected.display(),
            weights.display()
        );
        if writing() && expected.exists() {
            std::fs::remove_file(&expected).expect("remove stale expectations");
        }
        return;
    }
    let starts = test_starts();
    let mut out = serde_json::Map::new();
    for (name, file) in POLICIES {
        let path = weights.join(file);
        let policy = load(&path);
        let mut demo = Demo::new();
        demo.load_policy(policy.clone());
        let (mut outcomes, mut steps, mut finals) = (Vec::new(), Vec::new(), Vec::new());
        for &start in &starts {
            demo.reset_seed(start);
            let mut last = dagger_demo::RUNNING;
            while last == dagger_demo::RUNNING {
                last = demo.step_policy();
            }
            outcomes.push(u8::from(last == SUCCEEDED));
            steps.push(demo.state()[5] as u32);
            finals.extend(demo.state().iter().flat_map(|v| v.to_le_bytes()));
        }
        let k: u32 = outcomes.iter().map(|&o| u32::from(o)).sum();
        let sha = sha256_hex(&std::fs::read(&path).expect("read weights"));
        out.insert(
            name.to_string(),
            json!({ "file": file, "sha256": sha, "round": policy.round, "k": k, "n": starts.len(), "success": outcomes, "steps": steps, "final_states_sha256": sha256_hex(&finals) }),
        );
    }
    out.insert(
        "starts".into(),
        json!({ "first": TEST_STARTS, "suites": SUITES, "episodes": EPISODES }),
    );
    expect("policies.json", &Value::Object(out));
}

fn load(path: &Path) -> Policy {
    let bytes =
        std::fs::read(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    Policy::from_safetensors(&bytes, &path.display().to_string()).unwrap_or_else(|e| panic!("{e}"))
}

/// The weights' sha256, as the record's provenance holds it.
fn sha256_hex(bytes: &[u8]) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The default seed's record (its configuration and BC's row).
fn record() -> Value {
    let path = demo_dir().join("../measured/seed0.json");
    let text = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).expect("the record is JSON")
}

#[test]
fn bc_demos_made_again_are_the_ones_bc_was_trained_on() {
    let weights = demo_dir().join("../measured/bc.safetensors");
    if !weights.is_file() {
        return; // nothing kept yet: policies_on_the_test_starts_... says what to run
    }
    let metrics = &record()["metrics"];
    let config = &metrics["config"];
    let (seed, r_max) = (
        config["seed"].as_u64().unwrap(),
        config["r_max"].as_f64().unwrap(),
    );
    let demos = config["bc_demos"].as_u64().unwrap() as usize;
    let data = dagger_demo::tune::bc_demos(seed, r_max as f32, demos);
    // As many frames as the artifact trained BC on...
    assert_eq!(
        data.len() as u64,
        metrics["rounds"][0]["frames"].as_u64().unwrap()
    );
    // ...and the very observations: BC's input scaling was fitted on them, bit for bit.
    let bytes = std::fs::read(&weights).expect("read bc.safetensors");
    let loaded = nn::Mlp::decode_safetensors(&bytes, &weights).expect("BC's weights");
    let fitted = nn::MinMax::fit(data.iter().map(|(o, _)| o));
    let kept = |name: &str| -> Vec<u32> {
        let (_, values) = loaded.extra.iter().find(|(n, _)| n == name).expect(name);
        values.iter().map(|v| v.to_bits()).collect()
    };
    let bits = |v: &[f32]| -> Vec<u32> { v.iter().map(|x| x.to_bits()).collect() };
    assert_eq!(bits(&fitted.lo), kept("norm.lo"));
    assert_eq!(bits(&fitted.range), kept("norm.range"));
}

/// The trainer's parity case: BC's policy fine-tuned for `TUNE_STEPS` Adam steps on BC's
/// first `TUNE_DEMOS` demos (more rows than a batch, so an epoch ends mid-run).
const TUNE_DEMOS: usize = 5;
const TUNE_STEPS: usize = 8;

#[test]
fn the_trainer_fine_tunes_to_the_expected_bits() {
    let weights = demo_dir().join("../measured/bc.safetensors");
    if !weights.is_file() {
        return;
    }
    let config = &record()["metrics"]["config"];
    let (seed, r_max) = (
        config["seed"].as_u64().unwrap(),
        config["r_max"].as_f64().unwrap(),
    );
    let lr = config["lr"].as_f64().unwrap() as f32;
    let data = dagger_demo::tune::bc_demos(seed, r_max as f32, TUNE_DEMOS);
    assert!(
        data.len() > dagger_demo::tune::BATCH,
        "{} rows fit in one batch",
        data.len()
    );
    let bc = load(&weights);
    let mut tuner = dagger_demo::tune::Tuner::new(&bc, &data, TUNE_STEPS, lr, 7, "tuned").unwrap();
    let mut losses = Vec::new();
    while let Some(loss) = tuner.step() {
        losses.push(format!("{:08x}", loss.to_bits()));
    }
    let mut demo = Demo::new();
    demo.load_policy(tuner.policy());
    let mut params = vec![0.0f32; 1 << 20];
    let n = unsafe { dagger_demo::demo_policy_params(&demo, params.as_mut_ptr(), params.len()) };
    let bytes: Vec<u8> = params[..n].iter().flat_map(|v| v.to_le_bytes()).collect();
    let value = json!({
        "what": "BC fine-tuned on a fixed data set: the batch losses and the weights, as f32 bits",
        "demos": TUNE_DEMOS, "rows": data.len(), "steps": TUNE_STEPS, "lr": lr, "shuffle_seed": 7,
        "losses": losses, "params": n, "params_sha256": sha256_hex(&bytes),
    });
    expect("trainer.json", &value);
}

#[test]
fn the_tuner_refuses_bad_input_with_a_reason() {
    let weights = demo_dir().join("../measured/bc.safetensors");
    if !weights.is_file() {
        return;
    }
    let bc = load(&weights);
    let empty = dagger_demo::tune::Tuner::new(&bc, &[], 10, 1e-3, 1, "x").unwrap_err();
    assert!(empty.contains("nothing to train on"), "{empty}");
    let pair = ([0.0f32; 10], [0.0f32; 2]);
    for lr in [0.0, -1.0, 1.0, f32::NAN] {
        let bad = dagger_demo::tune::Tuner::new(&bc, &[pair], 10, lr, 1, "x").unwrap_err();
        assert!(bad.contains("learning rate"), "{bad}");
    }
    let mut tuner = dagger_demo::tune::Tuner::new(&bc, &[pair], 2, 1e-3, 1, "x").unwrap();
    assert!(tuner.step().is_some() && tuner.step().is_some());
    assert_eq!(tuner.step(), None, "more steps than asked for");
    assert_eq!(tuner.progress(), (2, 2));
    // Parameters of the wrong length are refused, and the policy is left as it was.
    let mut demo = Demo::new();
    demo.load_policy(bc);
    let (short, name) = ([0.0f32; 3], b"yours");
    let failed = unsafe {
        dagger_demo::demo_set_params(
            &mut demo,
            short.as_ptr(),
            short.len(),
            name.as_ptr(),
            name.len(),
        )
    };
    assert_eq!(failed, 1);
    let message = unsafe {
        let at = dagger_demo::demo_message(&demo);
        std::str::from_utf8(std::slice::from_raw_parts(
            at,
            dagger_demo::demo_message_len(&demo),
        ))
        .unwrap()
        .to_string()
    };
    assert!(message.contains("3 parameters do not fit"), "{message}");
    assert_eq!(demo.policy().unwrap().round, "BC");
}
