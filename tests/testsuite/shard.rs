//! Shards and merging on `tests/fixtures/measure`: `cargo xtask measure --records-out`
//! writes a shard and nothing in the tree, `--merge` writes exactly what one run writes
//! and refuses shards that are broken or disagree, leaving every file of the tree as it
//! was; and `.github/workflows/measure.yml` parses, runs only commands the tool has, and
//! its list, shard and merge steps, run in sequence here, regenerate the fixture's records.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use chapterkit::tree::fingerprint::Fingerprint;

use crate::support::{append, copy_tree, git, repo, run, Output, Tree, XTASK};

const MEASURED: &str = "chapter/ch-tiny/measured";
const LEDGER: &str = "chapter/wallclock.csv";
const WORKFLOW: &str = ".github/workflows/measure.yml";

/// This machine's tier, as `cargo xtask measure` names it by default.
fn machine_tier() -> String {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    format!("{}-{cores}core", std::env::consts::ARCH)
}

/// The measure fixture, its ledger row renamed to this machine's tier (a tier named
/// `<arch>-<N>core` is only accepted from such a machine).
fn tiny() -> Tree {
    let tree = Tree::fixture("measure");
    tree.edit(LEDGER, "ch-tiny,x86_64-2core,", &format!("ch-tiny,{},", machine_tier()));
    tree
}

fn xtask(tree: &Tree, args: &[&str]) -> Output {
    let root = tree.root().to_str().unwrap().to_string();
    // Right after the subcommand: before any `--` and the artifact's arguments.
    let mut all: Vec<&str> = args.to_vec();
    all.splice(1..1, ["--root", root.as_str()]);
    run(XTASK, &all, tree.root())
}

/// `measure ch-tiny --seeds SEEDS --records-out DIR` (and `extra`).
fn shard(tree: &Tree, seeds: &str, dir: &Path, extra: &[&str]) {
    let dir = dir.to_str().unwrap();
    let mut args = vec!["measure", "ch-tiny", "--seeds", seeds, "--records-out", dir];
    args.extend_from_slice(extra);
    let out = xtask(tree, &args);
    assert_eq!(out.code, 0, "{out:?}");
    assert!(out.stdout.contains("wrote shard"), "{out:?}");
}

fn merge(tree: &Tree, shards: &[PathBuf]) -> Output {
    let mut args = vec!["measure", "--merge"];
    args.extend(shards.iter().map(|s| s.to_str().unwrap()));
    xtask(tree, &args)
}

/// sha256 of every file of the tree (build output under `target/` aside).
fn hashes(tree: &Tree) -> BTreeMap<String, String> {
    walkdir::WalkDir::new(tree.root())
        .into_iter()
        .filter_entry(|e| e.file_name() != "target")
        .map(Result::unwrap)
        .filter(|e| e.file_type().is_file())
        .map(|e| {
            let rel = e.path().strip_prefix(tree.root()).unwrap().display().to_string();
            (rel, Fingerprint::of(std::fs::read(e.path()).unwrap()).hex())
        })
        .collect()
}

/// A record's text with the run's own timings (its wall seconds and `timings`) masked:
/// everything else must be the same bytes.
pub(crate) fn without_times(text: &str) -> String {
    let mut out = Vec::new();
    let mut in_timings = false;
    for line in text.lines() {
        if line.contains("\"wall_seconds\": ") {
            out.push("    \"wall_seconds\": MASKED,".to_string());
        } else if line.contains("\"timings\": {") {
            in_timings = true;
            out.push(line.to_string());
        } else if in_timings && line.trim_start().starts_with('}') {
            in_timings = false;
            out.push(line.to_string());
        } else if in_timings {
            out.push("      MASKED".to_string());
        } else {
            out.push(line.to_string());
        }
    }
    out.join("\n")
}

/// The ledger with each row's minutes masked.
pub(crate) fn without_minutes(text: &str) -> String {
    text.lines()
        .map(|l| {
            let mut f: Vec<&str> = l.split(',').collect();
            if f.len() == 7 && f[6] == "MEASURED" {
                f[2] = "MASKED";
            }
            f.join(",")
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The chapter's own record files (not its experiments' directories), by name.
pub(crate) fn record_files(tree: &Tree) -> BTreeMap<String, String> {
    std::fs::read_dir(tree.path(MEASURED))
        .unwrap()
        .filter(|e| e.as_ref().unwrap().file_type().unwrap().is_file())
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read_to_string(e.path()).unwrap(),
            )
        })
        .collect()
}

#[test]
fn shards_from_two_runs_merge_into_the_bytes_one_run_writes() {
    // One run, two jobs: it measures into two shards and merges them.
    let single = tiny();
    let out = xtask(&single, &["measure", "ch-tiny", "--seeds", "0,1,2", "--jobs", "2"]);
    assert_eq!(out.code, 0, "{out:?}");
    assert!(out.stderr.contains("merging 2 shard(s) into the tree"), "{out:?}");

    // Two separate runs, each a shard; the tree untouched until the merge.
    let sharded = tiny();
    let shards = tempfile::tempdir().unwrap();
    let (a, b) = (shards.path().join("a"), shards.path().join("b"));
    let before = hashes(&sharded);
    shard(&sharded, "0", &a, &[]);
    shard(&sharded, "2,1", &b, &[]);
    assert_eq!(hashes(&sharded), before, "--records-out touches nothing in the tree");
    assert!(a.join("shard.json").is_file() && a.join("ch-tiny/seed0.json").is_file());
    assert!(b.join("ch-tiny/seed1.json").is_file() && b.join("ch-tiny/seed2.json").is_file());

    let out = merge(&sharded, &[a.clone(), b.clone()]);
    assert_eq!(out.code, 0, "{out:?}");
    assert!(out.stdout.contains("merged 2 shard(s)"), "{out:?}");
    let merged = record_files(&sharded);
    assert_eq!(merged.len(), 3);
    for (name, text) in &merged {
        let from = if name == "seed0.json" { &a } else { &b };
        let shard_text = std::fs::read_to_string(from.join("ch-tiny").join(name)).unwrap();
        assert_eq!(text, &shard_text, "{name}: the merge writes the shard's record verbatim");
    }
    // The same bytes as the single run, but for each run's own wall time.
    let one = record_files(&single);
    for (name, text) in &merged {
        assert_eq!(without_times(text), without_times(&one[name]), "{name}");
    }
    assert_eq!(without_minutes(&sharded.read(LEDGER)), without_minutes(&single.read(LEDGER)));
    // Nothing else differs.
    let others = |t: &Tree| {
        let mut h = hashes(t);
        h.retain(|k, _| !k.starts_with(MEASURED) && k != LEDGER);
        h
    };
    assert_eq!(others(&sharded), others(&single));
    assert_eq!(others(&sharded), others(&tiny()), "only the records and the ledger change");

    // The order of the shards does not matter.
    let reversed = tiny();
    assert_eq!(merge(&reversed, &[b, a]).code, 0);
    assert_eq!(record_files(&reversed), merged);
    assert_eq!(reversed.read(LEDGER), sharded.read(LEDGER));

    // The merged tree renders and passes the gate.
    assert_eq!(sharded.render(&[]).code, 0);
    let gate = sharded.gate(&[]);
    assert_eq!(gate.code, 0, "{gate:?}");
}

#[test]
fn broken_or_disagreeing_shards_are_refused_and_the_tree_is_untouched() {
    let tree = tiny();
    let dir = tempfile::tempdir().unwrap();
    let at = |name: &str| dir.path().join(name);
    shard(&tree, "0,1", &at("a"), &[]);
    shard(&tree, "1,2", &at("b"), &[]);
    shard(&tree, "2", &at("c"), &[]);
    shard(&tree, "2", &at("c-two-rounds"), &["--", "--rounds", "2"]);
    // Other code: a literal of the loop changed.
    let changed = tiny();
    changed.edit("chapter/ch-tiny/tiny.rs", "let bc_k = n / 20", "let bc_k = n / 19");
    shard(&changed, "0,1,2", &at("other-code"), &[]);
    // A chapter this tree does not have.
    let renamed = tiny();
    renamed.edit("chapter/ch-tiny/meta.yaml", "id: ch-tiny", "id: ch-elsewhere");
    let out = xtask(
        &renamed,
        &[
            "measure",
            "ch-elsewhere",
            "--seeds",
            "0,1,2",
            "--records-out",
            at("unknown").to_str().unwrap(),
        ],
    );
    assert_eq!(out.code, 0, "{out:?}");
    // A record cut short, and a manifest cut short.
    shard(&tree, "0,1,2", &at("whole"), &[]);
    for name in ["truncated-record", "truncated-manifest"] {
        copy_tree(&at("whole"), &at(name));
    }
    let cut = |path: PathBuf| {
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    };
    cut(at("truncated-record").join("ch-tiny/seed1.json"));
    cut(at("truncated-manifest").join("shard.json"));
    // A record, rewritten whole (its manifest's sha256 too), whose date would add a row.
    copy_tree(&at("whole"), &at("bad-date"));
    let path = at("bad-date").join("ch-tiny/seed0.json");
    let mut record: chapterkit::measurement::measured::Record =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    record.provenance.date = "2026-12-15\nch-evil,t,1.00,,,,MEASURED".into();
    std::fs::write(&path, record.to_json()).unwrap();
    let manifest = at("bad-date").join("shard.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&manifest).unwrap()).unwrap();
    m["seeds"]["0"]["sha256"] = Fingerprint::of(record.to_json()).hex().into();
    std::fs::write(&manifest, serde_json::to_string_pretty(&m).unwrap() + "\n").unwrap();
    // A shard whose manifest claims a tier of other hardware.
    copy_tree(&at("whole"), &at("other-machine"));
    let manifest = at("other-machine").join("shard.json");
    let text = std::fs::read_to_string(&manifest).unwrap();
    let claimed = format!("\"tier\": \"{}-999core\"", std::env::consts::ARCH);
    let text = text.replace(&format!("\"tier\": \"{}\"", machine_tier()), &claimed);
    assert!(text.contains(&claimed), "{text}");
    std::fs::write(&manifest, text).unwrap();

    let before = hashes(&tree);
    let tier = machine_tier();
    let duplicate = format!("seed 1 of `ch-tiny` on tier `{tier}` is in two shards");
    let cases: Vec<(Vec<&str>, Vec<String>)> = vec![
        (
            vec!["a", "b"],
            vec![duplicate, at("a").display().to_string(), at("b").display().to_string()],
        ),
        (
            vec!["a"],
            vec!["needs seeds 0,1,2".into(), "lack seed 2".into(), at("a").display().to_string()],
        ),
        (
            vec!["a", "c-two-rounds"],
            vec![
                "the shards of `ch-tiny` ran with different configurations".into(),
                at("a").display().to_string(),
                at("c-two-rounds").display().to_string(),
            ],
        ),
        (
            vec!["other-code"],
            vec![
                format!("shard {} was measured on other code", at("other-code").display()),
                "region `loop` changed".into(),
            ],
        ),
        (
            vec!["c", "truncated-record"],
            vec![
                at("truncated-record").join("ch-tiny/seed1.json").display().to_string(),
                "truncated or corrupt".into(),
            ],
        ),
        (
            vec!["truncated-manifest"],
            vec![
                at("truncated-manifest").join("shard.json").display().to_string(),
                "the manifest is truncated or corrupt".into(),
            ],
        ),
        (
            vec!["bad-date"],
            vec![at("bad-date").display().to_string(), "breaks the ledger's rules".into()],
        ),
        (
            vec!["other-machine"],
            vec![
                format!(
                    "shard {}: tier `{}-999core` is for",
                    at("other-machine").display(),
                    std::env::consts::ARCH
                ),
                "with 999 cores, but it ran on".into(),
            ],
        ),
        (
            vec!["whole", "unknown"],
            vec![
                format!("shard {}", at("unknown").display()),
                "no measured chapter has id `ch-elsewhere`".into(),
                "ch-tiny".into(),
            ],
        ),
    ];
    for (names, mentions) in cases {
        let shards: Vec<PathBuf> = names.iter().map(|n| at(n)).collect();
        let out = merge(&tree, &shards);
        assert_eq!(out.code, 1, "{names:?}: {out:?}");
        for m in &mentions {
            assert!(out.stderr.contains(m.as_str()), "{names:?} should say `{m}`: {}", out.stderr);
        }
        assert!(out.stderr.contains("nothing was written"), "{names:?}: {}", out.stderr);
        assert_eq!(hashes(&tree), before, "{names:?}: the tree is untouched");
    }

    // A shard directory is new or empty, and --verify writes no shard.
    let out = xtask(&tree, &["measure", "ch-tiny", "--records-out", at("a").to_str().unwrap()]);
    assert_eq!(out.code, 2, "{out:?}");
    assert!(out.stderr.contains("is not empty"), "{out:?}");
    let out = xtask(&tree, &["measure", "--verify", "--records-out", at("new").to_str().unwrap()]);
    assert_eq!(out.code, 2, "{out:?}");
    // A tier named after a machine this is not.
    let out = xtask(&tree, &["measure", "ch-tiny", "--tier", "x86_64-999core"]);
    assert_eq!(out.code, 2, "{out:?}");
    assert!(out.stderr.contains("is for x86_64 machines with 999 cores"), "{out:?}");
    assert_eq!(hashes(&tree), before);

    // The same shards, whole and without overlap, merge.
    let out = merge(&tree, &[at("c"), at("a")]);
    assert_eq!(out.code, 0, "{out:?}");
}

#[test]
fn a_shard_of_another_machine_class_gives_only_its_tiers_row() {
    let tree = tiny();
    let dir = tempfile::tempdir().unwrap();
    let (here, there) = (dir.path().join("here"), dir.path().join("there"));
    shard(&tree, "0,1,2", &here, &[]);
    shard(&tree, "0,1,2", &there, &["--tier", "ci-other"]);
    let out = merge(&tree, &[there.clone(), here.clone()]);
    assert_eq!(out.code, 0, "{out:?}");
    // The records are this tier's (the chapter's first ledger row).
    for (name, text) in record_files(&tree) {
        assert_eq!(text, std::fs::read_to_string(here.join("ch-tiny").join(&name)).unwrap());
    }
    let ledger = tree.read(LEDGER);
    for tier in [machine_tier(), "ci-other".to_string()] {
        let rows: Vec<&str> =
            ledger.lines().filter(|l| l.starts_with(&format!("ch-tiny,{tier},"))).collect();
        assert_eq!(rows.len(), 1, "{ledger}");
        assert!(rows[0].ends_with(",MEASURED"), "{ledger}");
    }
    // Or the other tier's records, when asked for.
    let other = tiny();
    let shards = [here.to_str().unwrap(), there.to_str().unwrap()];
    let out =
        xtask(&other, &["measure", "--merge", shards[0], shards[1], "--records-tier", "ci-other"]);
    assert_eq!(out.code, 0, "{out:?}");
    for (name, text) in record_files(&other) {
        assert_eq!(text, std::fs::read_to_string(there.join("ch-tiny").join(&name)).unwrap());
    }
}

/// The workflow, parsed.
fn workflow() -> serde_yaml::Value {
    let text = std::fs::read_to_string(repo().join(WORKFLOW)).unwrap();
    serde_yaml::from_str(&text).unwrap_or_else(|e| panic!("{WORKFLOW} does not parse: {e}"))
}

fn steps<'a>(wf: &'a serde_yaml::Value, job: &str) -> &'a Vec<serde_yaml::Value> {
    wf["jobs"][job]["steps"].as_sequence().unwrap_or_else(|| panic!("job `{job}` has no steps"))
}

/// Every `cargo xtask ...` command line of the workflow's `run` scripts.
fn xtask_commands(wf: &serde_yaml::Value) -> Vec<String> {
    let mut out = Vec::new();
    for (_, job) in wf["jobs"].as_mapping().unwrap() {
        for step in job["steps"].as_sequence().unwrap() {
            for line in step["run"].as_str().unwrap_or_default().lines() {
                if let Some((_, rest)) = line.split_once("cargo xtask ") {
                    out.push(rest.trim().to_string());
                }
            }
        }
    }
    out
}

#[test]
fn the_workflow_parses_pins_its_actions_and_runs_only_commands_the_tool_has() {
    let wf = workflow();
    let inputs = &wf["on"]["workflow_dispatch"]["inputs"];
    for input in ["chapters", "seeds", "tiers"] {
        assert!(inputs[input].is_mapping(), "workflow_dispatch input `{input}`");
    }
    for job in ["matrix", "shard", "merge"] {
        assert!(!steps(&wf, job).is_empty(), "job `{job}`");
    }
    let mut uses = Vec::new();
    for (_, job) in wf["jobs"].as_mapping().unwrap() {
        for step in job["steps"].as_sequence().unwrap() {
            if let Some(action) = step["uses"].as_str() {
                uses.push(action.to_string());
            }
        }
    }
    for action in &uses {
        let (name, version) = action.split_once('@').unwrap_or((action, ""));
        let parts: Vec<&str> = version.strip_prefix('v').unwrap_or("").split('.').collect();
        let pinned = parts.len() == 3
            && parts.iter().all(|p| !p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()));
        assert!(pinned && name.contains('/'), "`{action}` is not pinned to a version vX.Y.Z");
    }
    for needed in [
        "actions/upload-artifact@",
        "actions/download-artifact@",
        "peter-evans/create-pull-request@",
    ] {
        assert!(uses.iter().any(|u| u.starts_with(needed)), "{needed} in {uses:?}");
    }

    let commands = xtask_commands(&wf);
    // The experiments run after the merge, and their records go into the pull request.
    let merge_steps = steps(&wf, "merge");
    let paths: Vec<&str> =
        merge_steps.iter().filter_map(|s| s["with"]["add-paths"].as_str()).collect();
    assert!(paths.iter().any(|p| p.contains("measured/*/*.json")), "{paths:?}");
    for flag in ["--list-matrix", "--records-out", "--merge", "--experiments"] {
        assert!(
            commands.iter().any(|c| c.contains(flag)),
            "the workflow runs {flag}: {commands:?}"
        );
    }
    for command in &commands {
        let words: Vec<&str> = command.split_whitespace().collect();
        let help = run(XTASK, &[words[0], "--help"], repo());
        assert_eq!(help.code, 0, "`cargo xtask {command}`: no subcommand `{}`: {help:?}", words[0]);
        for flag in words.iter().filter(|w| w.starts_with("--")) {
            let flag = flag.split('=').next().unwrap();
            let known = help.stdout.contains(&format!("{flag} "))
                || help.stdout.contains(&format!("{flag}\n"));
            assert!(
                known,
                "`cargo xtask {command}`: `{}` has no {flag}: {}",
                words[0], help.stdout
            );
        }
    }

    // The matrix of the real tree with the workflow's runner labels: every tier of the
    // chapter's ledger rows, every committed seed, a runner for each.
    let runners = wf["env"]["RUNNERS"].as_str().unwrap();
    let root = repo().to_str().unwrap();
    let out =
        run(XTASK, &["measure", "--list-matrix", "--runners", runners, "--root", root], repo());
    assert_eq!(out.code, 0, "{out:?}");
    let matrix: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
    let jobs = matrix["include"].as_array().unwrap();
    let ledger = std::fs::read_to_string(repo().join(LEDGER)).unwrap();
    let rows = ledger.lines().skip(1).filter(|l| !l.trim().is_empty()).count();
    let seeds = std::fs::read_dir(repo().join("chapter/ch4.2_corrections/measured"))
        .unwrap()
        .filter(|e| {
            let name = e.as_ref().unwrap().file_name().to_string_lossy().into_owned();
            name.starts_with("seed") && name.ends_with(".json")
        })
        .count();
    assert_eq!(jobs.len(), rows * seeds, "{matrix}");
    assert!(
        jobs.iter().all(|j| j["runner"].is_string() && j["chapter"] == "ch4.2-corrections"),
        "{matrix}"
    );
}

/// `text` with every `${{ expr }}` replaced from `ctx`.
fn substitute(text: &str, ctx: &BTreeMap<&str, String>) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(start) = rest.find("${{") {
        out.push_str(&rest[..start]);
        let end = rest[start..].find("}}").expect("an expression ends") + start;
        let expr = rest[start + 3..end].trim();
        let value = ctx.get(expr).unwrap_or_else(|| panic!("the test has no value for `{expr}`"));
        out.push_str(value);
        rest = &rest[end + 2..];
    }
    out.push_str(rest);
    out
}

/// Run the steps of `job` that run `cargo xtask`, in order, as GitHub Actions runs them
/// (bash -e -o pipefail), in the tree, with `cargo xtask` the tool under test.
fn run_job(
    wf: &serde_yaml::Value,
    job: &str,
    tree: &Tree,
    ctx: &BTreeMap<&str, String>,
    env: &[(&str, String)],
) {
    for step in steps(wf, job) {
        let Some(script) = step["run"].as_str().filter(|s| s.contains("cargo xtask")) else {
            continue;
        };
        let shim = "cargo() { if [ \"$1\" = xtask ]; then shift; \"$XTASK_UNDER_TEST\" \"$@\"; else echo \"the workflow runs cargo $*\" >&2; return 97; fi; }\n";
        let mut command = Command::new("bash");
        command
            .args(["--noprofile", "--norc", "-e", "-o", "pipefail", "-c"])
            .arg(format!("{shim}{script}"));
        command.current_dir(tree.root()).env("XTASK_UNDER_TEST", XTASK);
        if let Some(vars) = step["env"].as_mapping() {
            for (k, v) in vars {
                command.env(k.as_str().unwrap(), substitute(v.as_str().unwrap(), ctx));
            }
        }
        for (k, v) in env {
            command.env(k, v);
        }
        let out = command.output().unwrap();
        assert!(
            out.status.success(),
            "job `{job}`, step `{}`: {}\n{}",
            step["name"].as_str().unwrap_or(script),
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

fn step_with<'a>(wf: &'a serde_yaml::Value, job: &str, action: &str) -> &'a serde_yaml::Value {
    let step = steps(wf, job)
        .iter()
        .find(|s| s["uses"].as_str().is_some_and(|u| u.starts_with(action)))
        .unwrap_or_else(|| panic!("job `{job}` uses no {action}"));
    &step["with"]
}

#[test]
fn the_workflows_list_shard_and_merge_steps_run_in_sequence_on_the_fixture() {
    let wf = workflow();
    let tree = tiny();
    let temp = tempfile::tempdir().unwrap();
    let tier = machine_tier();
    // The workflow's runner labels name GitHub's machines; here every tier runs locally.
    let runners = format!("{tier}=local,ci-other=local");
    let mut ctx: BTreeMap<&str, String> = BTreeMap::new();
    ctx.insert("inputs.chapters", "ch-tiny".into());
    ctx.insert("inputs.seeds", String::new());
    ctx.insert("inputs.tiers", format!("{tier},ci-other"));

    // matrix: the list of shards into $GITHUB_OUTPUT.
    let output = temp.path().join("github_output");
    std::fs::write(&output, "").unwrap();
    run_job(
        &wf,
        "matrix",
        &tree,
        &ctx,
        &[("RUNNERS", runners), ("GITHUB_OUTPUT", output.display().to_string())],
    );
    let output = std::fs::read_to_string(&output).unwrap();
    let matrix = output.lines().find_map(|l| l.strip_prefix("matrix=")).expect("a matrix output");
    let matrix: serde_json::Value = serde_json::from_str(matrix).unwrap();
    let jobs = matrix["include"].as_array().unwrap();
    assert_eq!(jobs.len(), 6, "three committed seeds on two tiers: {matrix}");

    // shard: one job per entry; its upload is copied where the merge job downloads it.
    let merge_temp = temp.path().join("merge");
    ctx.insert("runner.temp", merge_temp.display().to_string());
    let downloads = PathBuf::from(substitute(
        step_with(&wf, "merge", "actions/download-artifact@")["path"].as_str().unwrap(),
        &ctx,
    ));
    let before = hashes(&tree);
    for (i, job) in jobs.iter().enumerate() {
        let mut ctx = ctx.clone();
        ctx.insert("runner.temp", temp.path().join(format!("job{i}")).display().to_string());
        ctx.insert("matrix.chapter", job["chapter"].as_str().unwrap().to_string());
        ctx.insert("matrix.seed", job["seed"].to_string());
        ctx.insert("matrix.tier", job["tier"].as_str().unwrap().to_string());
        run_job(&wf, "shard", &tree, &ctx, &[]);
        let upload = step_with(&wf, "shard", "actions/upload-artifact@");
        let name = substitute(upload["name"].as_str().unwrap(), &ctx);
        let path = PathBuf::from(substitute(upload["path"].as_str().unwrap(), &ctx));
        copy_tree(&path, &downloads.join(name));
    }
    assert_eq!(hashes(&tree), before, "the shard jobs touch nothing in the tree");

    // merge: merge, run the chapter's experiments, render, gate.
    ctx.insert("needs.matrix.outputs.matrix", matrix.to_string());
    append(
        &tree,
        "chapter/ch-tiny/meta.yaml",
        "experiments:\n  longer:\n    args: [\"--episodes\", \"9\"]\n    seeds: [0]\n",
    );
    run_job(&wf, "merge", &tree, &ctx, &[]);
    let longer: serde_json::Value =
        serde_json::from_str(&tree.read(&format!("{MEASURED}/longer/seed0.json"))).unwrap();
    assert_eq!(longer["metrics"]["config"]["episodes"], 9, "the merge job runs the experiments");
    let ledger = tree.read(LEDGER);
    for t in [tier.as_str(), "ci-other"] {
        let row = ledger
            .lines()
            .find(|l| l.starts_with(&format!("ch-tiny,{t},")))
            .unwrap_or_else(|| panic!("{ledger}"));
        assert!(row.ends_with(",MEASURED"), "{ledger}");
    }
    let written = record_files(&tree);
    assert_eq!(written.len(), 3);
    for (name, text) in &written {
        let seed = name.trim_start_matches("seed").trim_end_matches(".json");
        let shard = downloads.join(format!("shard-ch-tiny-{tier}-seed{seed}"));
        assert_eq!(text, &std::fs::read_to_string(shard.join("ch-tiny").join(name)).unwrap());
    }
    assert!(tree.path("target/site/ch-tiny/index.html").is_file(), "the merge job renders");
}

#[test]
fn shards_of_two_commits_are_refused() {
    let tree = tiny();
    git(&tree, &["init", "-q"]);
    git(&tree, &["add", "-A"]);
    git(&tree, &["commit", "-q", "-m", "fixture"]);
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    shard(&tree, "0,1", &a, &[]);
    git(&tree, &["commit", "-q", "--allow-empty", "-m", "another commit, the same code"]);
    shard(&tree, "2", &b, &[]);
    let before = hashes(&tree);
    let out = merge(&tree, &[a.clone(), b.clone()]);
    assert_eq!(out.code, 1, "{out:?}");
    assert!(out.stderr.contains("the shards were measured at different commits"), "{out:?}");
    for dir in [&a, &b] {
        assert!(
            out.stderr.contains(&dir.display().to_string()),
            "names {}: {out:?}",
            dir.display()
        );
    }
    assert_eq!(hashes(&tree), before);
    // The same code at one commit merges, and its records say which commit.
    let c = dir.path().join("c");
    shard(&tree, "0,1", &c, &[]);
    assert_eq!(merge(&tree, &[c, b]).code, 0);
    let record: serde_json::Value =
        serde_json::from_str(&tree.read(&format!("{MEASURED}/seed0.json"))).unwrap();
    assert_eq!(record["provenance"]["dirty"], false, "{record}");
    assert_eq!(record["provenance"]["commit"].as_str().unwrap().len(), 40, "{record}");
}

#[test]
fn the_matrix_defaults_to_the_committed_seeds_and_the_ledgers_tiers() {
    let tree = tiny();
    let jobs = |args: &[&str]| {
        let mut all = vec!["measure", "--list-matrix"];
        all.extend_from_slice(args);
        let out = xtask(&tree, &all);
        assert_eq!(out.code, 0, "{out:?}");
        let matrix: serde_json::Value = serde_json::from_str(&out.stdout).unwrap();
        matrix["include"].as_array().unwrap().clone()
    };
    let tier = machine_tier();
    let default = jobs(&[]);
    let seeds: Vec<u64> = default.iter().map(|j| j["seed"].as_u64().unwrap()).collect();
    assert_eq!(seeds, [0, 1, 2]);
    assert!(default.iter().all(|j| j["tier"] == tier.as_str() && j["runner"].is_null()));
    // Empty inputs are the defaults, as the workflow passes them.
    assert_eq!(jobs(&["--chapters", "", "--seeds", "", "--tiers", ""]), default);
    let some = jobs(&["--seeds", "7", "--tiers", "a,b", "--runners", "a=one,b=two"]);
    let runners: Vec<&str> = some.iter().map(|j| j["runner"].as_str().unwrap()).collect();
    assert_eq!(runners, ["one", "two"]);
    // Refusals.
    let out = xtask(&tree, &["measure", "--list-matrix", "--tiers", "a,b", "--runners", "a=one"]);
    assert_eq!(out.code, 2, "{out:?}");
    assert!(out.stderr.contains("tier `b` has no runner"), "{out:?}");
    let out = xtask(&tree, &["measure", "--list-matrix", "--chapters", "ch-nope"]);
    assert_eq!(out.code, 2, "{out:?}");
    assert!(out.stderr.contains("no measured chapter has id `ch-nope`"), "{out:?}");
    let out =
        xtask(&tree, &["measure", "--list-matrix", "--seeds", "0", "--tiers", "a", "--verify"]);
    assert_eq!(out.code, 2, "--list-matrix measures nothing: {out:?}");
}

/// The files a record keeps (`keep:`) travel in its shard and come into the tree with it,
/// checked against the record's sha256; a shard without them is refused.
#[test]
fn kept_files_travel_in_the_shard_of_their_record() {
    let tree = tiny();
    let meta = "chapter/ch-tiny/meta.yaml";
    tree.write(meta, tree.read(meta) + "keep: [policy.safetensors]\n");
    let out_dir = tempfile::tempdir().unwrap();
    let (whole, part) = (out_dir.path().join("whole"), out_dir.path().join("part"));
    shard(&tree, "0,1,2", &whole, &[]);
    assert!(whole.join("ch-tiny/kept/policy.safetensors").is_file());
    copy_tree(&whole, &part);
    std::fs::remove_file(part.join("ch-tiny/kept/policy.safetensors")).unwrap();
    let before = hashes(&tree);
    let out = merge(&tree, &[part]);
    assert_eq!(out.code, 1, "{out:?}");
    assert!(out.stderr.contains("ch-tiny/kept/policy.safetensors"), "{out:?}");
    assert_eq!(hashes(&tree), before, "a refused merge writes nothing");
    let out = merge(&tree, &[whole]);
    assert_eq!(out.code, 0, "{out:?}");
    assert!(tree.path("chapter/ch-tiny/measured/policy.safetensors").is_file());
    let out = tree.render(&[]);
    assert_eq!(out.code, 0, "{out:?}");
    assert_eq!(tree.gate(&[]).code, 0, "{:?}", tree.gate(&[]));
}
