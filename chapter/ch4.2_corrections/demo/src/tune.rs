//! Human-gated DAgger in the page: the data a reader's corrections are aggregated with, and
//! the chapter's trainer to fine-tune BC's policy on the aggregate.
//!
//! - [`bc_demos`]: BC's demonstrations, made again exactly as `dagger.rs` collects them
//!   (`collect_bc_demos`): the same starts, the same expert, every visited state with its
//!   label. The native test checks them against the record (their frame count) and against
//!   the kept BC policy (its input scaling is fitted on exactly these observations).
//! - [`Tuner`]: `dagger.rs`'s `train` (MSE, Adam through `nn::Trainer`, batches of 256,
//!   a cosine learning rate, the frozen input scaling), started from BC's weights instead
//!   of fresh ones and run for a given number of steps: a page has seconds, not the
//!   minutes training from scratch takes.

use nn::{MinMax, Trainer};
use pusht::{Action, Expert, Obs, PushTEnv, OBS_DIM};

use crate::Policy;

/// (observation, action) pairs: the observation before a control step and the action
/// taken there, clipped to [-1, 1] per axis, as `dagger.rs` records the expert's labels.
pub type Dataset = Vec<(Obs, Action)>;

/// Rows per Adam step (`BATCH` in `dagger.rs`).
pub const BATCH: usize = 256;

/// Round 0's training start `episode` for `seed` (`train_start(seed, 0, episode)` in
/// `dagger.rs`: seed, round and episode in disjoint digits, round 0 adding nothing).
pub fn bc_start(seed: u64, episode: u64) -> u64 {
    assert!(
        episode < 10_000,
        "bc_start: episode {episode} does not fit below 10000"
    );
    seed * 1_000_000 + episode
}

/// Whether the block of `start`'s start state lies within `r_max` of the goal, where BC's
/// demos begin (`is_near` in `dagger.rs`).
pub fn is_near(start: u64, r_max: f32) -> bool {
    let (block, _) = pusht::env::sample_start(start);
    block.x.hypot(block.y) <= r_max
}

/// One expert episode from `start`, every state with the expert's clipped label (the
/// executed action), until the episode ends (`episode(start, None, 1.0)` in `dagger.rs`).
pub fn expert_episode(start: u64) -> Dataset {
    let (mut env, mut expert) = (PushTEnv::new(), Expert::new());
    let (mut obs, mut data) = (env.reset(start), Dataset::new());
    loop {
        let label = expert.act(&obs).map(|a| a.clamp(-1.0, 1.0));
        data.push((obs, label));
        let step = env.step(label);
        if step.done {
            return data;
        }
        obs = step.obs;
    }
}

/// BC's demos for `seed`: expert episodes from the first `demos` of round 0's training
/// starts whose block starts within `r_max` of the goal, in start order, joined.
pub fn bc_demos(seed: u64, r_max: f32, demos: usize) -> Dataset {
    let starts = (0..)
        .map(|e| bc_start(seed, e))
        .filter(|&s| is_near(s, r_max));
    starts.take(demos).flat_map(expert_episode).collect()
}

/// A deterministic stream for the batch order (splitmix64), the same on every target.
#[derive(Clone, Debug)]
struct Shuffle(u64);

impl Shuffle {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Fisher-Yates.
    fn shuffle(&mut self, order: &mut [usize]) {
        for i in (1..order.len()).rev() {
            let j = (self.next() % (i as u64 + 1)) as usize;
            order.swap(i, j);
        }
    }
}

/// Fine-tunes a policy on a data set, one Adam step at a time (so a page can show
/// progress and stay responsive between steps).
#[derive(Clone, Debug)]
pub struct Tuner {
    trainer: Trainer,
    scale: MinMax<OBS_DIM>,
    round: String,
    /// The observations, scaled with the policy's frozen input scaling, and the actions.
    x: Vec<Obs>,
    y: Vec<Action>,
    /// This epoch's order of the rows, and where the next batch begins in it.
    order: Vec<usize>,
    next: usize,
    shuffle: Shuffle,
    lr: f32,
    steps: usize,
    taken: usize,
}

impl Tuner {
    /// A tuner that will take `steps` Adam steps from `from`'s weights on `data`, with a
    /// learning rate from `lr` down to 0 on a cosine, batches in an order drawn from
    /// `seed`. `round` names the result.
    pub fn new(
        from: &Policy,
        data: &[(Obs, Action)],
        steps: usize,
        lr: f32,
        seed: u64,
        round: &str,
    ) -> Result<Tuner, String> {
        if data.is_empty() {
            return Err("there is nothing to train on: the data set is empty".into());
        }
        if !(lr > 0.0 && lr < 1.0) {
            return Err(format!("the learning rate must lie in (0, 1), not {lr}"));
        }
        let scale = from.scale;
        let x = data.iter().map(|(o, _)| scale.apply(o)).collect();
        let y = data.iter().map(|(_, a)| *a).collect();
        let mut shuffle = Shuffle(seed);
        let mut order: Vec<usize> = (0..data.len()).collect();
        shuffle.shuffle(&mut order);
        Ok(Tuner {
            trainer: Trainer::new(from.net.clone(), BATCH),
            scale,
            round: round.to_string(),
            x,
            y,
            order,
            next: 0,
            shuffle,
            lr,
            steps,
            taken: 0,
        })
    }

    /// One Adam step on the next batch (a new shuffled epoch when one ends; an epoch's last
    /// batch may be short, as in `dagger.rs`). Returns the batch's loss, or None when the
    /// steps asked for are taken.
    pub fn step(&mut self) -> Option<f32> {
        if self.taken >= self.steps {
            return None;
        }
        if self.next >= self.order.len() {
            self.shuffle.shuffle(&mut self.order);
            self.next = 0;
        }
        let end = (self.next + BATCH).min(self.order.len());
        let batch = &self.order[self.next..end];
        let bx: Vec<Obs> = batch.iter().map(|&i| self.x[i]).collect(); // (n, 10)
        let by: Vec<Action> = batch.iter().map(|&i| self.y[i]).collect(); // (n, 2)
        let (step, total) = (self.taken as f32, self.steps as f32);
        let lr = self.lr * 0.5 * (1.0 + (std::f32::consts::PI * step / total).cos());
        let loss = self.trainer.step(bx.as_flattened(), by.as_flattened(), lr);
        self.next = end;
        self.taken += 1;
        Some(loss)
    }

    /// Adam steps taken so far, and asked for.
    pub fn progress(&self) -> (usize, usize) {
        (self.taken, self.steps)
    }

    /// The policy as trained so far.
    pub fn policy(&self) -> Policy {
        Policy {
            net: self.trainer.mlp().clone(),
            scale: self.scale,
            round: self.round.clone(),
        }
    }
}

/// The first start at or after `PRACTICE_STARTS + index` whose block starts farther than
/// `r_max` from the goal: the starts "Correct it yourself" runs, one per episode, the same
/// for every reader. Their range lies below every held-out split (`VAL_STARTS` in
/// `dagger.rs` is 2^40) and above every training start the artifact draws.
pub fn practice_start(r_max: f32, index: u64) -> u64 {
    let mut start = PRACTICE_STARTS + index * 1000;
    while is_near(start, r_max) {
        start += 1;
    }
    start
}

/// Where the practice starts begin.
pub const PRACTICE_STARTS: u64 = 1 << 39;

/// The first `n` far starts of a held-out split (`VAL_STARTS`, `DEV_STARTS` or
/// `TEST_STARTS` in `dagger.rs`), in the artifact's order (`eval_start`: suite by suite,
/// 10 episodes each): the starts the page evaluates the reader's policy on.
pub fn far_starts(split: u64, r_max: f32, n: usize) -> Vec<u64> {
    let all = (0..1 << 20).flat_map(move |s| (0..10).map(move |e| split + s * 1000 + e));
    all.filter(|&s| !is_near(s, r_max)).take(n).collect()
}

/// Whether `policy` alone brings the block to the goal from `start`.
pub fn succeeds(policy: &Policy, start: u64) -> bool {
    let mut demo = crate::Demo::new();
    demo.load_policy(policy.clone());
    demo.reset_seed(start);
    loop {
        match demo.step_policy() {
            crate::RUNNING => {}
            outcome => return outcome == crate::SUCCEEDED,
        }
    }
}
