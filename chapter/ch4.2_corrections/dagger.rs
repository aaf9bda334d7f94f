//! Chapter 4.2 — Corrections: DAgger on PushT.
//!
//! Behaviour cloning (BC) copies an expert from demonstrations. Here the demos all start
//! with the block near the goal (within `--r-max`), and the policy is tested from anywhere
//! in the start annulus: it drifts into states the demos never showed and does not know how
//! to come back (covariate shift). DAgger (Ross, Gordon & Bagnell, 2011) fixes the data, not
//! the learner: roll the policy out, ask the expert what it would have done in every state
//! it visited, add those labels, retrain, repeat. `--controls` and `--retrains` measure what
//! it adds: BC on as many expert frames, and the spread of training runs on the same data.
//! The environment, the expert, the network and the plumbing are in `chapter/common`.
//!
//! Run:   cargo run --release -p dagger -- --seed 0
//! Smoke: cargo run --release -p dagger -- --smoke

use std::{path::PathBuf, process::ExitCode, time::Instant};

use clap::Parser;
use nn::{MinMax, Mlp, Trainer};
use plumbing::stats::{bonferroni_z, digits, gain, header, Control, Retrained, Row, Splits};
use plumbing::ParallelProgressIterator;
use plumbing::{at_least_one, count_below, in_range, in_unit_interval, progress, write_json};
use pusht::env::{sample_start, side_stream};
use pusht::{Action, Expert, Obs, PushTEnv, Step, ACT_DIM, OBS_DIM, SPAWN_R_MAX, SPAWN_R_MIN};
use rand::{seq::SliceRandom, Rng, SeedableRng};
use rand_pcg::Pcg64;
use rayon::prelude::*;
use serde::Serialize;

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
    /// DAgger rounds after BC; round 99's starts are the full-range control's.
    #[arg(long, default_value_t = 4, value_parser = count_below(CONTROL_ROUND as usize))]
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
    /// Also grade the development split, and the controls: BC on the selected round's frames.
    #[arg(long)]
    controls: bool,
    /// Retrain BC, the selected round and the controls this many more times, with other
    /// initialisation and shuffle seeds on the same data (training noise).
    #[arg(long, default_value_t = 0)]
    retrains: u64,
    /// Report the development split in the test split's place: trying code out spends
    /// no test starts.
    #[arg(long)]
    dev: bool,
    /// A tiny configuration that runs in seconds (CI): overrides the sizes above, and
    /// implies `--dev`.
    #[arg(long)]
    smoke: bool,
}

impl Args {
    fn resolve(mut self) -> Args {
        if self.smoke {
            (self.bc_demos, self.dagger_iters, self.rollouts) = (6, 1, 3);
            (self.epochs, self.n_seeds, self.eval_episodes, self.dev) = (3, 2, 3, true);
        }
        self
    }

    /// The split whose numbers are reported: the test split, or the dev split with `--dev`.
    fn test_split(&self) -> u64 {
        [TEST_STARTS, DEV_STARTS][self.dev as usize]
    }
}

/// Start states come from `PushTEnv::reset(start_seed)`, in disjoint ranges: no held-out
/// start is ever trained on. The dev split was the test split while the code and expert
/// were designed; the test split is a range no code evaluated before every choice was fixed.
const TRAIN_STARTS: u64 = 0;
const VAL_STARTS: u64 = 1 << 40;
const DEV_STARTS: u64 = 2 << 40;
const TEST_STARTS: u64 = 3 << 40;

/// Round 0 is BC's demos (and the near-start control's, which continues their stream),
/// rounds 1 to `--dagger-iters` are DAgger's, and this one is the full-range control's.
const CONTROL_ROUND: u64 = 99;

/// A training start: every seed and round has starts of its own, and `digits` refuses
/// a part that would carry into the next, which would reuse another round's starts.
fn train_start(seed: u64, round: u64, episode: u64) -> u64 {
    TRAIN_STARTS
        + digits(&[
            ("seed", seed, 1_000_000),
            ("round", round, CONTROL_ROUND + 1),
            ("episode", episode, 10_000),
        ])
}

/// `split` is one of the `*_STARTS` above. Every seed is evaluated on the same starts.
fn eval_start(split: u64, suite: u64, episode: u64) -> u64 {
    split + digits(&[("suite", suite, 1 << 30), ("episode", episode, 1_000)])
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
/// same `init` seed, so a round's policy depends only on the data it was given.
fn train(data: &Dataset, norm: Normalizer, init: u64, args: &Args) -> Policy {
    let sizes = [OBS_DIM, args.hidden_dim, args.hidden_dim, ACT_DIM];
    let mut trainer = Trainer::new(Mlp::new(&sizes, init), BATCH);
    let x: Vec<Obs> = data.iter().map(|(o, _)| norm.apply(o)).collect();
    let mut order: Vec<usize> = (0..data.len()).collect();
    let mut rng = Pcg64::seed_from_u64(!init); // a stream apart from the init's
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

/// Training round `round`'s candidate starts in order; only those within `r_max` of the
/// goal when `near`.
fn candidates(round: u64, near: bool, args: &Args) -> impl Iterator<Item = u64> + '_ {
    let all = (0..).map(move |i| train_start(args.seed, round, i));
    all.filter(move |&s| !near || is_near(s, args))
}

/// BC's demos: expert episodes whose block starts within `r_max` of the goal. Far starts
/// are skipped, which is exactly what leaves BC blind to them.
fn collect_bc_demos(args: &Args) -> Dataset {
    let starts: Vec<u64> = candidates(0, true, args).take(args.bc_demos).collect();
    run_episodes("BC demos", &starts, None, 1.0)
}

/// A control's data: BC's demos topped up with expert demos from `starts`, in order, until
/// they hold `budget` frames (the last demo passes it by less than an episode).
fn top_up(bc: &Dataset, budget: usize, mut starts: impl Iterator<Item = u64>) -> Dataset {
    let mut data = bc.clone();
    while data.len() < budget {
        let start = starts.next().expect("the candidate starts never run out");
        data.extend(episode(start, None, 1.0));
    }
    data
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
/// the policy alone in control (no expert, no labels): each start and whether it succeeded,
/// in start order, so two policies pair up start by start. The episodes run in lock step.
fn eval_suites(policy: &Policy, split: u64, what: &str, args: &Args) -> Vec<(u64, bool)> {
    let starts: Vec<u64> = (0..args.n_seeds as u64)
        .flat_map(|s| (0..args.eval_episodes as u64).map(move |e| eval_start(split, s, e)))
        .collect();
    let mut live: Vec<(u64, PushTEnv)> = starts.iter().map(|&s| (s, PushTEnv::new())).collect();
    live.iter_mut()
        .for_each(|(start, env)| _ = env.reset(*start));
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
    outcomes.sort_unstable_by_key(|&(start, _)| start);
    outcomes
}
// --- endregion ---

/// A policy on the held-out splits (development only with `--controls`): one row of the
/// results table, with its gain over BC on the same test starts (None for BC itself).
fn evaluate(label: &str, policy: &Policy, frames: usize, bc: Option<&Row>, args: &Args) -> Row {
    let eval = |split, what| eval_suites(policy, split, what, args);
    // The development split only beside the controls: the default run stays quick.
    let dev = || args.controls.then(|| eval(DEV_STARTS, "development"));
    let test_and_val = || {
        rayon::join(
            || eval(args.test_split(), "test"),
            || eval(VAL_STARTS, "validation"),
        )
    };
    let ((test, val), dev) = rayon::join(test_and_val, dev);
    // The test starts beyond the demos' radius, where covariate shift bites.
    let far = test
        .iter()
        .filter(|o| !is_near(o.0, args))
        .map(|o| o.1)
        .collect();
    let won = |outcomes: Vec<(u64, bool)>| outcomes.into_iter().map(|o| o.1).collect();
    let (test, val, dev) = (won(test), won(val), won(dev.unwrap_or_default()));
    let splits = Splits {
        test,
        far,
        val,
        dev,
    };
    let z = bonferroni_z(args.dagger_iters);
    let row = Row::new(label, frames, splits, bc.map(|bc| &bc.test[..]), z);
    println!("{row}");
    row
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
    let mut policy = train(&data, norm, args.seed, &args);
    println!("{}", header());
    let mut rounds = vec![evaluate("BC", &policy, data.len(), None, &args)];
    let mut policies = vec![policy.clone()];
    lap("bc");

    for i in 1..=args.dagger_iters {
        // ROLL OUT the current policy (mixed with the expert at rate beta) from the full
        // start annulus, and RELABEL every state it visited with the expert's action. In
        // round 1 beta is 1 and the expert drives alone: those rollouts are expert demos
        // from full-range starts, and the policy's own states come in from round 2.
        let beta = (args.beta_decay as f64).powi(i as i32 - 1);
        let fresh = dagger_rollout(&policy, i as u64, beta, &args);
        // AGGREGATE: keep every label ever collected; old states still matter.
        data.extend(fresh);
        // RETRAIN from scratch on the aggregate, and EVALUATE on the held-out splits.
        policy = train(&data, norm, args.seed, &args);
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
    // BC is a candidate too, so a DAgger round is selected only if it beats BC there.
    // Ties go to the earlier round (less data, same result).
    let best_by = |score: fn(&Row) -> usize| {
        (0..rounds.len())
            .max_by_key(|&r| (score(&rounds[r]), std::cmp::Reverse(r)))
            .expect("one round")
    };
    let (best_on_test, best_on_val) = (best_by(|r| r.k), best_by(|r| r.val_k));
    let (t, v) = (&rounds[best_on_test], &rounds[best_on_val]);
    println!("best on test: {} vs BC: {}", t.label, t.vs_bc);
    println!("best on validation: {} vs BC: {}", v.label, v.vs_bc);

    // Keep BC's policy and the validation-selected one (chosen without looking at test).
    for (file, r) in [("bc.safetensors", 0), ("policy.safetensors", best_on_val)] {
        let (net, norm) = (&policies[r].net, &policies[r].norm);
        let extra = [("norm.lo", &norm.lo[..]), ("norm.range", &norm.range[..])];
        let round = [("round", rounds[r].label.as_str())];
        let saved = net.save_safetensors(&args.out.join(file), &extra, &round);
        saved.map_err(|e| e.to_string())?;
    }
    // --- endregion ---
    lap("verdict");

    // --- region: controls ---
    // What DAgger adds, measured against BC on as many frames as the selected round's
    // aggregate, all of them the expert's own states: demos from DAgger's full-range starts
    // (the expert reset anywhere), or more from BC's near starts. Every data set begins
    // with BC's demos, so the three differ only in what was added to them.
    let (selected, budget) = (&rounds[best_on_val], rounds[best_on_val].frames);
    let bc_data = data[..rounds[0].frames].to_vec();
    let mut sets = vec![("BC", bc_data.clone(), rounds[0].k)];
    sets.push((&selected.label, data[..budget].to_vec(), selected.k));
    let mut controls = Vec::new();
    if args.controls {
        let full = top_up(&bc_data, budget, candidates(CONTROL_ROUND, false, &args));
        let near_starts = candidates(0, true, &args).skip(args.bc_demos); // after BC's own
        let near = top_up(&bc_data, budget, near_starts);
        for (label, control) in [("full-range", full), ("near-start", near)] {
            let policy = train(&control, norm, args.seed, &args);
            let row = evaluate(label, &policy, control.len(), Some(&rounds[0]), &args);
            let selected_gain = gain(&selected.test, &row.test);
            println!("{} vs {label}: {}", selected.label, selected_gain);
            sets.push((label, control, row.k));
            controls.push(Control { row, selected_gain });
        }
    }
    // Training noise, which the intervals leave out (they cover the sampling of test
    // starts): the same data, trained again from other initial weights and batch orders.
    let mut retrained = Vec::new();
    for (label, set, k) in sets.iter().filter(|_| args.retrains > 0) {
        let mut ks = vec![*k];
        for rerun in 1..=args.retrains {
            // Run `rerun`'s init and shuffle seed: the rerun above bit 32, the seed below.
            let init = digits(&[("rerun", rerun, 1 << 32), ("seed", args.seed, 1 << 32)]);
            let policy = train(set, norm, init, &args);
            let outcomes = eval_suites(&policy, args.test_split(), "retrained", &args);
            ks.push(outcomes.iter().filter(|o| o.1).count());
        }
        println!("{label} retrained: test successes {ks:?} of {}", selected.n);
        let (label, n) = (label.to_string(), selected.n);
        retrained.push(Retrained { label, k: ks, n });
    }
    // --- endregion ---
    lap("controls");
    let metrics = serde_json::json!({
        "config": args,
        "rounds": rounds,
        "bonferroni_z": bonferroni_z(args.dagger_iters),
        "best_on_test": best_on_test,
        "best_on_val": best_on_val,
        "controls": controls,
        "retrained": retrained,
    });
    write_json(&args.out.join("metrics.json"), &metrics)?;
    write_json(&args.out.join("timings.json"), &timings)
}
