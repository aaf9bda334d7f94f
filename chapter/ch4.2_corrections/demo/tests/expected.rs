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
