//! Chapter 4.2 — Corrections: DAgger on PushT.
//!
//! Behaviour cloning (BC) copies an expert from demonstrations. Here the demos all start
//! with the block near the goal (within `--r-max`), and the policy is tested from anywhere
//! in the start annulus: it drifts into states the demos never showed and does not know how
//! to come back (covariate shift). DAgger (Ross, Gordon & Bagnell, 2011) fixes the data, not
//! the learner: roll the policy out, ask the expert what it would have done in every state
//! it visited, add those labels, retrain, repeat. The environment, the expert, the network
//! and the plumbing are in `chapter/common`.
//!
//! Run:   cargo run --release -p dagger -- --seed 0
//! Smoke: cargo run --release -p dagger -- --smoke

use std::{path::PathBuf, process::ExitCode, time::Instant};

use clap::Parser;
use nn::{MinMax, Mlp, Trainer};
use plumbing::ParallelProgressIterator;
use plumbing::{at_least_one, in_range, in_unit_interval, progress, write_json};
use pusht::env::{sample_start, side_stream};
use pusht::{Action, Expert, Obs, PushTEnv, Step, ACT_DIM, OBS_DIM, SPAWN_R_MAX, SPAWN_R_MIN};
use rand::{seq::SliceRandom, Rng, SeedableRng};
use rand_pcg::Pcg64;
use rayon::prelude::*;
use serde::Serialize;
use statrs::distribution::{ContinuousCDF, Normal};

// --- region: setup ---
/// DAgger vs behaviour cloning on PushT.
#[derive(Parser, Debug, Clone, Serialize)]
struct Args {
    /// Directory for metrics.json, timings.json and the best policy.
    #[arg(long, default_value = "outputs/ch4.2-corrections")]
    #[serde(skip)] // where results go is not part of the experiment
    out: PathBuf,
    /// Master seed: demos, network init, shuffles and rollouts all derive from it.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Expert demonstrations for behaviour cloning.
    #[arg(long, default_value_t = 50, value_parser = at_least_one)]
    bc_demos: usize,
    /// Demos only start with the block within this distance (m) of the goal. It must lie in
    /// the spawn annulus, or the demos cover nothing.
    #[arg(long, default_value_t = 0.13)]
    #[arg(value_parser = in_range(SPAWN_R_MIN, SPAWN_R_MAX, ", the spawn annulus"))]
    r_max: f32,
    /// DAgger rounds after BC.
    #[arg(long, default_value_t = 4, value_parser = at_least_one)]
    dagger_iters: usize,
    /// Policy rollouts per DAgger round.
    #[arg(long, default_value_t = 40, value_parser = at_least_one)]
    rollouts: usize,
    /// Round i executes the expert's action with probability beta_decay^(i-1).
    #[arg(long, default_value_t = 0.7, value_parser = in_unit_interval)]
    beta_decay: f32,
    /// Width of both hidden layers.
    #[arg(long, default_value_t = 256, value_parser = at_least_one)]
    hidden_dim: usize,
    /// Passes over the aggregated data set per training run.
    #[arg(long, default_value_t = 120, value_parser = at_least_one)]
    epochs: usize,
    /// Adam's learning rate at the start of each training run (a cosine takes it to 0):
    /// higher fits in fewer epochs, until the updates overshoot and the fit gets worse.
    #[arg(long, default_value_t = 2e-3, value_parser = in_unit_interval)]
    lr: f32,
    /// Episodes per evaluation suite.
    #[arg(long, default_value_t = 10, value_parser = at_least_one)]
    eval_episodes: usize,
    /// Evaluation suites per split (pooled N = n_seeds x eval_episodes).
    #[arg(long, default_value_t = 20, value_parser = at_least_one)]
    n_seeds: usize,
    /// A tiny configuration that runs in seconds (CI): overrides the sizes above.
    #[arg(long)]
    smoke: bool,
}

impl Args {
    fn resolve(mut self) -> Args {
        if self.smoke {
            (self.bc_demos, self.dagger_iters, self.rollouts) = (6, 1, 3);
            (self.epochs, self.n_seeds, self.eval_episodes) = (3, 2, 3);
        }
        self
    }
}

/// Start states come from `PushTEnv::reset(start_seed)`. Training, validation and test
/// draw from disjoint seed ranges, so no evaluation start is ever trained on.
const TRAIN_STARTS: u64 = 0;
const VAL_STARTS: u64 = 1 << 40;
const TEST_STARTS: u64 = 2 << 40;

/// Round 0 is BC's demos. Every seed trains on starts of its own.
fn train_start(seed: u64, round: u64, episode: u64) -> u64 {
    TRAIN_STARTS + seed * 1_000_000 + round * 10_000 + episode
}

/// `split` is `VAL_STARTS` or `TEST_STARTS`. Every seed is evaluated on the same starts.
fn eval_start(split: u64, suite: u64, episode: u64) -> u64 {
    split + suite * 1_000 + episode
}
// --- endregion ---

// --- region: stats ---
/// z for a two-sided 95% interval.
const Z95: f64 = 1.959963985;

/// Wilson score interval for k successes out of n. Unlike the normal approximation it
/// stays inside [0, 1] and behaves at k = 0, which BC often hits.
fn wilson(k: usize, n: usize, z: f64) -> [f64; 2] {
    let (k, n) = (k as f64, n as f64);
    let p = k / n;
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

/// Newcombe's hybrid score interval for p_a - p_b (two independent proportions), built
/// from the two Wilson intervals. It excludes 0 when the difference is significant.
fn newcombe(ka: usize, na: usize, kb: usize, nb: usize, z: f64) -> [f64; 2] {
    let (pa, pb) = (ka as f64 / na as f64, kb as f64 / nb as f64);
    let ([la, ua], [lb, ub]) = (wilson(ka, na, z), wilson(kb, nb, z));
    let d = pa - pb;
    let lo = d - ((pa - la).powi(2) + (ub - pb).powi(2)).sqrt();
    let hi = d + ((ua - pa).powi(2) + (pb - lb).powi(2)).sqrt();
    [lo, hi]
}

/// z for m simultaneous two-sided 95% intervals (Bonferroni): comparing every round with
/// BC is m tests, and picking the best of them is only fair at this stricter level.
fn bonferroni_z(m: usize) -> f64 {
    let normal = Normal::new(0.0, 1.0).expect("standard normal");
    normal.inverse_cdf(1.0 - 0.05 / (2.0 * m as f64))
}
// --- endregion ---

// --- region: policy ---
/// (state, expert action) pairs: what the policy is trained on. DAgger only ever appends.
type Dataset = Vec<(Obs, Action)>;

/// Per-dimension min/max scaling of the observation to [-1, 1], fitted on the BC demos and
/// then frozen: every round's network sees the same coordinates, so rounds differ only in
/// their data.
type Normalizer = MinMax<OBS_DIM>;

/// The reactive policy: normalised observation -> MLP(10 -> 256 -> 256 -> 2, ReLU) ->
/// pusher velocity. No memory, no history: it sees only the current state.
#[derive(Clone)]
struct Policy {
    net: Mlp,
    norm: Normalizer,
}

impl Policy {
    /// One forward pass for n observations: (n, 10) -> (n, 2). A row's action does not
    /// depend on the other rows, so batching changes the speed, not the policy.
    fn act(&self, obs: &[Obs]) -> Vec<Action> {
        let x: Vec<f32> = obs.iter().flat_map(|o| self.norm.apply(o)).collect();
        let y = self.net.forward(&x, obs.len()); // (n, 2), row-major
        y.chunks_exact(ACT_DIM).map(|a| [a[0], a[1]]).collect()
    }
}

/// Rows per Adam step: larger gives smoother gradients but fewer steps per epoch.
const BATCH: usize = 256;

/// Plain behaviour cloning: MSE regression of the expert's action on the observation,
/// Adam with a cosine learning-rate decay. Every round retrains from scratch with the
/// same seed, so a round's policy depends only on the data it was given.
fn train(data: &Dataset, norm: Normalizer, args: &Args) -> Policy {
    let sizes = [OBS_DIM, args.hidden_dim, args.hidden_dim, ACT_DIM];
    let mut trainer = Trainer::new(Mlp::new(&sizes, args.seed), BATCH);
    let x: Vec<Obs> = data.iter().map(|(o, _)| norm.apply(o)).collect();
    let mut order: Vec<usize> = (0..data.len()).collect();
    let mut rng = Pcg64::seed_from_u64(!args.seed); // a stream apart from the init's
    let total = (args.epochs * data.len().div_ceil(BATCH)) as f32;
    let mut step = 0.0;
    for _epoch in 0..args.epochs {
        order.shuffle(&mut rng);
        for batch in order.chunks(BATCH) {
            let bx: Vec<Obs> = batch.iter().map(|&i| x[i]).collect(); // (256, 10)
            let by: Vec<Action> = batch.iter().map(|&i| data[i].1).collect(); // (256, 2)
            let lr = args.lr * 0.5 * (1.0 + (std::f32::consts::PI * step / total).cos());
            trainer.step(bx.as_flattened(), by.as_flattened(), lr); // one Adam step
            step += 1.0;
        }
    }
    let net = trainer.into_mlp();
    Policy { net, norm }
}
// --- endregion ---

// --- region: data ---
/// Runs one episode from `start`. At every state the expert is asked for its action (the
/// label); the executed action is the expert's with probability `beta`, else the policy's.
fn episode(start: u64, policy: Option<&Policy>, beta: f64) -> Dataset {
    // Coin flips from a stream of the episode's own: the same numbers on any thread, any order.
    let (mut env, mut expert, mut coin) = (PushTEnv::new(), Expert::new(), side_stream(start));
    let (mut obs, mut data) = (env.reset(start), Dataset::new());
    loop {
        let label = expert.act(&obs).map(|a| a.clamp(-1.0, 1.0));
        let action = match policy {
            Some(p) if coin.gen::<f64>() >= beta => p.act(&[obs])[0],
            _ => label,
        };
        data.push((obs, label));
        let step = env.step(action);
        if step.done {
            return data;
        }
        obs = step.obs;
    }
}

/// Runs one episode per start in parallel (rayon); their data in start order, joined.
fn run_episodes(what: &str, starts: &[u64], policy: Option<&Policy>, beta: f64) -> Dataset {
    let runs: Vec<Dataset> = starts
        .par_iter()
        .progress_with(progress(what, starts.len()))
        .map(|&start| episode(start, policy, beta))
        .collect();
    runs.concat()
}

/// Whether `start` puts the block within `r_max` of the goal, where BC's demos begin.
fn is_near(start: u64, args: &Args) -> bool {
    let (block, _) = sample_start(start); // the start state, without the physics
    block.x.hypot(block.y) <= args.r_max
}

/// BC's demos: expert episodes whose block starts within `r_max` of the goal. Far starts
/// are skipped, which is exactly what leaves BC blind to them.
fn collect_bc_demos(args: &Args) -> Dataset {
    let candidates = (0..).map(|i| train_start(args.seed, 0, i));
    let starts: Vec<u64> = candidates
        .filter(|&s| is_near(s, args))
        .take(args.bc_demos)
        .collect();
    run_episodes("BC demos", &starts, None, 1.0)
}

/// DAgger's roll-out and relabel: `rollouts` episodes from full-annulus starts, the policy
/// mixed with the expert at rate `beta`, every visited state labelled by the expert.
fn dagger_rollout(policy: &Policy, round: u64, beta: f64, args: &Args) -> Dataset {
    let episodes = 0..args.rollouts as u64;
    let starts: Vec<u64> = episodes.map(|e| train_start(args.seed, round, e)).collect();
    let what = format!("round {round} rollouts");
    run_episodes(&what, &starts, Some(policy), beta)
}

/// Successes over `n_seeds` suites of `eval_episodes` held-out starts from `split`, with
/// the policy alone in control (no expert, no labels, only the outcomes). Returns each
/// start with whether it succeeded. The episodes run in lock step: each control step is
/// one batched forward pass.
fn eval_suites(policy: &Policy, split: u64, what: &str, args: &Args) -> Vec<(u64, bool)> {
    let starts: Vec<u64> = (0..args.n_seeds as u64)
        .flat_map(|s| (0..args.eval_episodes as u64).map(move |e| eval_start(split, s, e)))
        .collect();
    let mut live: Vec<(u64, PushTEnv)> = starts.iter().map(|&s| (s, PushTEnv::new())).collect();
    for (start, env) in live.iter_mut() {
        env.reset(*start);
    }
    let bar = progress(what, starts.len());
    let mut outcomes = Vec::with_capacity(starts.len());
    while !live.is_empty() {
        let obs: Vec<Obs> = live.iter().map(|(_, env)| env.obs()).collect();
        let actions = policy.act(&obs);
        let step = |((_, env), a): (&mut (u64, PushTEnv), Action)| env.step(a);
        let steps: Vec<Step> = live.par_iter_mut().zip(actions).map(step).collect();
        // Record the episodes that are over; keep the others.
        let (over, going): (Vec<_>, Vec<_>) =
            live.into_iter().zip(steps).partition(|(_, s)| s.done);
        outcomes.extend(over.iter().map(|((start, _), step)| (*start, step.success)));
        bar.inc(over.len() as u64);
        live = going.into_iter().map(|(pair, _)| pair).collect();
    }
    outcomes
}
// --- endregion ---

/// One row of the results table: a policy on both held-out splits and, for DAgger rounds,
/// its gain over BC with a 95% and a Bonferroni-adjusted interval (None for BC itself).
#[derive(Serialize, Clone)]
struct Round {
    label: String,
    k: usize,
    n: usize,
    rate: f64,
    wilson: [f64; 2],
    far_k: usize,
    far_n: usize,
    val_k: usize,
    val_n: usize,
    frames: usize,
    diff: Option<f64>,
    diff_ci: Option<[f64; 2]>,
    significant: Option<bool>,
    bonferroni_ci: Option<[f64; 2]>,
    bonferroni_significant: Option<bool>,
}

fn evaluate(label: &str, policy: &Policy, frames: usize, bc: Option<&Round>, args: &Args) -> Round {
    let (test, val) = rayon::join(
        || eval_suites(policy, TEST_STARTS, "test", args),
        || eval_suites(policy, VAL_STARTS, "validation", args),
    );
    let wins = |outcomes: &[(u64, bool)]| outcomes.iter().filter(|(_, won)| *won).count();
    let ((k, n), (val_k, val_n)) = ((wins(&test), test.len()), (wins(&val), val.len()));
    // The test starts beyond the demos' radius, where covariate shift bites.
    let far: Vec<(u64, bool)> = test
        .into_iter()
        .filter(|&(s, _)| !is_near(s, args))
        .collect();
    let rate = k as f64 / n as f64;
    let ci = wilson(k, n, Z95);
    let [lo, hi] = ci;
    let test = format!("{k}/{n}");
    let val = format!("{val_k}/{val_n}");
    let pct = 100.0 * rate;
    println!("{label:<9} {test:>9} {pct:>6.1}%  [{lo:.3}, {hi:.3}]  {val:>9}  {frames:>8}");
    // A DAgger round's gain over BC is significant when its interval excludes 0.
    let diff_ci = bc.map(|bc| newcombe(k, n, bc.k, bc.n, Z95));
    let z = bonferroni_z(args.dagger_iters);
    let bonferroni_ci = bc.map(|bc| newcombe(k, n, bc.k, bc.n, z));
    Round {
        label: label.to_string(),
        k,
        n,
        rate,
        wilson: ci,
        far_k: wins(&far),
        far_n: far.len(),
        val_k,
        val_n,
        frames,
        diff: bc.map(|bc| rate - bc.rate),
        diff_ci,
        significant: diff_ci.map(|ci| ci[0] > 0.0),
        bonferroni_ci,
        bonferroni_significant: bonferroni_ci.map(|ci| ci[0] > 0.0),
    }
}

#[derive(Serialize)]
struct Metrics<'a> {
    config: &'a Args,
    rounds: &'a [Round],
    bonferroni_z: f64,
    best_on_test: usize,
    best_on_val: usize,
}

fn main() -> ExitCode {
    let Err(message) = run() else {
        return ExitCode::SUCCESS;
    };
    eprintln!("error: {message}");
    ExitCode::from(2)
}

fn run() -> Result<(), String> {
    let args = Args::parse().resolve();
    std::fs::create_dir_all(&args.out)
        .map_err(|e| format!("cannot create --out {}: {e}", args.out.display()))?;
    let (mut timings, mut clock) = (serde_json::Map::new(), Instant::now());
    let mut lap = |name: &str| {
        timings.insert(name.into(), clock.elapsed().as_secs_f64().into());
        clock = Instant::now();
    };

    // --- region: loop ---
    // BEHAVIOUR CLONING: expert demos from near starts only, one supervised fit.
    let mut data = collect_bc_demos(&args);
    let norm = Normalizer::fit(data.iter().map(|(o, _)| o));
    let mut policy = train(&data, norm, &args);
    println!("round      test k/n     rate   95% Wilson CI     val k/n    frames");
    let mut rounds = vec![evaluate("BC", &policy, data.len(), None, &args)];
    let mut policies = vec![policy.clone()];
    lap("bc");

    for i in 1..=args.dagger_iters {
        // ROLL OUT the current policy (mixed with the expert at rate beta) from the full
        // start annulus, and RELABEL every state it visited with the expert's action.
        let beta = (args.beta_decay as f64).powi(i as i32 - 1);
        let fresh = dagger_rollout(&policy, i as u64, beta, &args);
        // AGGREGATE: keep every label ever collected; old states still matter.
        data.extend(fresh);
        // RETRAIN from scratch on the aggregate, and EVALUATE on both held-out splits.
        policy = train(&data, norm, &args);
        let label = format!("DAgger {i}");
        let row = evaluate(&label, &policy, data.len(), Some(&rounds[0]), &args);
        rounds.push(row);
        policies.push(policy.clone());
        lap(&format!("round{i}"));
    }
    // --- endregion ---

    // --- region: verdict ---
    // The best round on the test split is optimistic: selecting on the numbers you report
    // is a winner's curse. Selecting on the validation split and reporting test is not.
    // Ties go to the earlier round (less data, same result).
    let best_by = |score: fn(&Round) -> usize| {
        (1..rounds.len())
            .max_by_key(|&r| (score(&rounds[r]), std::cmp::Reverse(r)))
            .expect("one round")
    };
    let (best_on_test, best_on_val) = (best_by(|r| r.k), best_by(|r| r.val_k));
    for (name, r) in [
        ("best on test", &rounds[best_on_test]),
        ("best on validation", &rounds[best_on_val]),
    ] {
        let (diff, [lo, hi]) = (r.diff.unwrap_or(0.0), r.diff_ci.unwrap_or_default());
        let sig = |s| match s {
            Some(true) => "excludes 0",
            _ => "includes 0",
        };
        let (sig95, sig_bonferroni) = (sig(r.significant), sig(r.bonferroni_significant));
        let gain = format!("{diff:+.3} vs BC, CI [{lo:+.3}, {hi:+.3}] {sig95}");
        println!("{name}: {} {gain}; Bonferroni {sig_bonferroni}", r.label);
    }

    // Keep BC's policy and the validation-selected one (chosen without looking at test).
    for (file, r) in [("bc.safetensors", 0), ("policy.safetensors", best_on_val)] {
        let (net, norm) = (&policies[r].net, &policies[r].norm);
        let extra = [("norm.lo", &norm.lo[..]), ("norm.range", &norm.range[..])];
        let round = [("round", rounds[r].label.as_str())];
        let saved = net.save_safetensors(&args.out.join(file), &extra, &round);
        saved.map_err(|e| e.to_string())?;
    }
    let bonferroni_z = bonferroni_z(args.dagger_iters);
    let metrics = Metrics {
        config: &args,
        rounds: &rounds,
        bonferroni_z,
        best_on_test,
        best_on_val,
    };
    write_json(&args.out.join("metrics.json"), &metrics)?;
    // --- endregion ---
    lap("verdict");
    write_json(&args.out.join("timings.json"), &timings)
}
