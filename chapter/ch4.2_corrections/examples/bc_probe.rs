//! Why the reactive clone fails, on the validation split only: a diagnostic beside the
//! `ceiling` example.
//!
//! ```text
//! cargo run --release -p dagger --example bc_probe -- [--seed S] [--demos N]
//!     [--epochs E] [--lr LR]
//! ```
//!
//! It does what the chapter's BC step does with `--r-max 0.24` (N expert demos from the
//! whole start annulus, the same normaliser, network, initialisation, shuffles, batch and
//! cosine-decayed Adam), but prints what the chapter's binary does not: the training loss
//! as it falls, the loss the expert's own labels leave (how much a state-only fit must
//! average), and, for each validation episode the clone fails, where it got stuck. It never
//! looks at the test split. `--epochs` and `--lr` vary the training to see whether the
//! ceiling is the training's or the data's.

use nn::{Mlp, Trainer};
use pusht::{Action, Expert, Obs, PushTEnv, ACT_DIM, ANG_TOL, OBS_DIM, POS_TOL};
use rand::{seq::SliceRandom, SeedableRng};
use rand_pcg::Pcg64;
use rayon::prelude::*;

const BATCH: usize = 256;
const HIDDEN: usize = 256;
/// The chapter's validation starts: `VAL_STARTS + suite * 1000 + episode`, 20 x 10.
const VAL_STARTS: u64 = 1 << 40;

struct Config {
    seed: u64,
    demos: usize,
    epochs: usize,
    lr: f32,
}

fn main() {
    let mut c = Config {
        seed: 0,
        demos: 400,
        epochs: 300,
        lr: 1e-3,
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let value = args.next().unwrap_or_default();
        let bad = |what: &str| -> ! {
            eprintln!("error: {a} takes {what}\nusage: bc_probe [--seed S] [--demos N] [--epochs E] [--lr LR]");
            std::process::exit(2)
        };
        match a.as_str() {
            "--seed" => c.seed = value.parse().unwrap_or_else(|_| bad("a number")),
            "--demos" => {
                c.demos = value
                    .parse()
                    .ok()
                    .filter(|&n| n > 0)
                    .unwrap_or_else(|| bad("a count >= 1"))
            }
            "--epochs" => {
                c.epochs = value
                    .parse()
                    .ok()
                    .filter(|&n| n > 0)
                    .unwrap_or_else(|| bad("a count >= 1"))
            }
            "--lr" => {
                c.lr = value
                    .parse()
                    .ok()
                    .filter(|&x: &f32| x > 0.0)
                    .unwrap_or_else(|| bad("a positive number"))
            }
            _ => bad("nothing: unknown argument"),
        }
    }
    let starts: Vec<u64> = (0..c.demos as u64)
        .map(|i| c.seed * 1_000_000 + i)
        .collect();
    let data: Vec<(Obs, Action)> = starts
        .par_iter()
        .map(|&s| demo(s))
        .collect::<Vec<_>>()
        .concat();
    println!(
        "seed {} demos {} frames {} epochs {} lr {} ({} Adam steps)",
        c.seed,
        c.demos,
        data.len(),
        c.epochs,
        c.lr,
        c.epochs * data.len().div_ceil(BATCH)
    );
    println!(
        "label variance (MSE of predicting the mean action): {:.5}",
        label_variance(&data)
    );
    let (norm_lo, norm_range) = fit_norm(&data);
    let norm = |o: &Obs| -> Obs {
        std::array::from_fn(|d| 2.0 * (o[d] - norm_lo[d]) / norm_range[d] - 1.0)
    };
    let net = train(&data, &norm, &c);
    let x: Vec<f32> = data.iter().flat_map(|(o, _)| norm(o)).collect();
    let y = net.forward(&x, data.len());
    let mse = data
        .iter()
        .zip(y.chunks_exact(ACT_DIM))
        .map(|((_, a), p)| ((a[0] - p[0]).powi(2) + (a[1] - p[1]).powi(2)) / 2.0)
        .sum::<f32>()
        / data.len() as f32;
    println!("final training MSE over all frames: {mse:.5}");

    let val: Vec<u64> = (0..20u64)
        .flat_map(|s| (0..10u64).map(move |e| VAL_STARTS + s * 1000 + e))
        .collect();
    let outcomes: Vec<Outcome> = val.par_iter().map(|&s| rollout(&net, &norm, s)).collect();
    let wins = outcomes.iter().filter(|o| o.success).count();
    println!("validation: {wins}/{}", val.len());
    let mut counts = std::collections::BTreeMap::<&str, usize>::new();
    for o in outcomes.iter().filter(|o| !o.success) {
        *counts.entry(o.phase()).or_default() += 1;
    }
    println!("failures by where the episode ended:");
    for (phase, n) in counts {
        println!("  {phase:<44} {n:>4}");
    }
    let min_pos = outcomes
        .iter()
        .filter(|o| !o.success && o.min_both_pos < 0.03)
        .count();
    println!("failures that were within 3 cm at some step: {min_pos}");
    let touching = outcomes
        .iter()
        .filter(|o| !o.success && o.stalled && o.touching)
        .count();
    println!("stalled failures with the pusher against the block at the end: {touching}");
    let was_in = outcomes.iter().filter(|o| !o.success && o.entered).count();
    println!("failures that entered both tolerances at some step but did not hold 5: {was_in}");
}

/// One expert episode from `reset(start)`: its (observation, label) pairs.
fn demo(start: u64) -> Vec<(Obs, Action)> {
    let (mut env, mut expert) = (PushTEnv::new(), Expert::new());
    let mut obs = env.reset(start);
    let mut out = Vec::new();
    loop {
        let a = expert.act(&obs).map(|v| v.clamp(-1.0, 1.0));
        out.push((obs, a));
        let step = env.step(a);
        if step.done {
            return out;
        }
        obs = step.obs;
    }
}

fn label_variance(data: &[(Obs, Action)]) -> f32 {
    let n = data.len() as f32;
    let mean = [0, 1].map(|d| data.iter().map(|(_, a)| a[d]).sum::<f32>() / n);
    data.iter()
        .map(|(_, a)| ((a[0] - mean[0]).powi(2) + (a[1] - mean[1]).powi(2)) / 2.0)
        .sum::<f32>()
        / n
}

fn fit_norm(data: &[(Obs, Action)]) -> ([f32; OBS_DIM], [f32; OBS_DIM]) {
    let (mut lo, mut hi) = ([f32::INFINITY; OBS_DIM], [f32::NEG_INFINITY; OBS_DIM]);
    for (o, _) in data {
        for d in 0..OBS_DIM {
            (lo[d], hi[d]) = (lo[d].min(o[d]), hi[d].max(o[d]));
        }
    }
    let range = std::array::from_fn(|d| {
        if hi[d] - lo[d] > 1e-6 {
            hi[d] - lo[d]
        } else {
            1.0
        }
    });
    (lo, range)
}

/// The chapter's `train`, printing the mean batch loss at ten points along the way.
fn train(data: &[(Obs, Action)], norm: &dyn Fn(&Obs) -> Obs, c: &Config) -> Mlp {
    let mut trainer = Trainer::new(Mlp::new(&[OBS_DIM, HIDDEN, HIDDEN, ACT_DIM], c.seed), BATCH);
    let x: Vec<Obs> = data.iter().map(|(o, _)| norm(o)).collect();
    let mut order: Vec<usize> = (0..data.len()).collect();
    let mut rng = Pcg64::seed_from_u64(!c.seed);
    let total = (c.epochs * data.len().div_ceil(BATCH)) as f32;
    let mut step = 0.0;
    for epoch in 0..c.epochs {
        order.shuffle(&mut rng);
        let (mut sum, mut batches) = (0.0f32, 0);
        for batch in order.chunks(BATCH) {
            let bx: Vec<Obs> = batch.iter().map(|&i| x[i]).collect();
            let by: Vec<Action> = batch.iter().map(|&i| data[i].1).collect();
            let lr = c.lr * 0.5 * (1.0 + (std::f32::consts::PI * step / total).cos());
            sum += trainer.step(bx.as_flattened(), by.as_flattened(), lr);
            batches += 1;
            step += 1.0;
        }
        if (epoch + 1) % (c.epochs / 10).max(1) == 0 || epoch == 0 {
            println!(
                "  epoch {:>4}: mean batch loss {:.5}",
                epoch + 1,
                sum / batches as f32
            );
        }
    }
    trainer.into_mlp()
}

struct Outcome {
    success: bool,
    final_pos: f32,
    final_yaw: f32,
    /// The block moved less than 5 mm over the last 50 steps.
    stalled: bool,
    /// The pusher ended within 5 mm of the block's surface.
    touching: bool,
    min_both_pos: f32,
    entered: bool,
}

impl Outcome {
    fn phase(&self) -> &'static str {
        let still = if self.stalled { "stalled" } else { "moving" };
        match (self.final_pos < POS_TOL, self.final_yaw < ANG_TOL, still) {
            (true, false, "stalled") => "at the goal, yaw off (stalled)",
            (true, false, _) => "at the goal, yaw off (moving)",
            (true, true, _) => "inside both tolerances at the end",
            _ if self.final_pos < 0.045 => {
                if self.stalled {
                    "3-4.5 cm off (stalled)"
                } else {
                    "3-4.5 cm off (moving)"
                }
            }
            _ if self.stalled => "far from the goal (stalled)",
            _ => "far from the goal (moving)",
        }
    }
}

fn rollout(net: &Mlp, norm: &dyn Fn(&Obs) -> Obs, start: u64) -> Outcome {
    let mut env = PushTEnv::new();
    let mut obs = env.reset(start);
    let mut trail = Vec::new();
    let (mut min_both_pos, mut entered) = (f32::INFINITY, false);
    loop {
        let y = net.forward(&norm(&obs), 1);
        let step = env.step([y[0], y[1]]);
        let b = env.block_pose();
        trail.push([b.x, b.y]);
        min_both_pos = min_both_pos.min(step.pos_err);
        entered |= step.pos_err < POS_TOL && step.ang_err < ANG_TOL;
        if step.done {
            let back = trail[trail.len().saturating_sub(50)];
            let moved = (b.x - back[0]).hypot(b.y - back[1]);
            return Outcome {
                success: step.success,
                final_pos: step.pos_err,
                final_yaw: step.ang_err,
                stalled: moved < 0.005,
                touching: pusht::geom::distance_to_block(b, env.pusher_pos())
                    < pusht::geom::PUSHER_RADIUS + 0.005,
                min_both_pos,
                entered,
            };
        }
        obs = step.obs;
    }
}
