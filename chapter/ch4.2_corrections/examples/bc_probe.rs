//! Why the reactive clone fails, on the validation split only: a diagnostic beside the
//! `ceiling` example.
//!
//! ```text
//! cargo run --release -p dagger --example bc_probe -- [--seed S] [--demos N]
//!     [--epochs E] [--lr LR] [--val-episodes K]
//! ```
//!
//! It does what the chapter's BC step does with `--r-max 0.24` (N expert demos from the
//! whole start annulus, the same normaliser, network, initialisation, shuffles, batch and
//! cosine-decayed Adam), but prints what the chapter's binary does not: the training loss
//! as it falls, the loss the expert's own labels leave (how much a state-only fit must
//! average), and, for each validation episode the clone fails, where it got stuck. It never
//! looks at the test split. `--epochs` and `--lr` vary the training to see whether the
//! ceiling is the training's or the data's. `--val-episodes K` evaluates K episodes per
//! validation suite instead of the chapter's 10 (more validation starts of the same split,
//! for a finer comparison of experts). For the clone's stalls against the block it prints
//! what the expert would do there and what the clone does; with `BC_PROBE_LIST` set it lists
//! them, and with `BC_PROBE_CONTACT` set it tabulates the demos' labels where the pusher
//! touches the block (by 6 mm cell of the block's frame: how much they cancel).

use nn::{MinMax, Mlp, Trainer};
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
    /// Validation episodes per suite (the chapter uses 10).
    val_episodes: u64,
}

fn main() {
    let mut c = Config {
        seed: 0,
        demos: 400,
        epochs: 120,
        lr: 2e-3,
        val_episodes: 10,
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let value = args.next().unwrap_or_default();
        let bad = |what: &str| -> ! {
            eprintln!("error: {a} takes {what}\nusage: bc_probe [--seed S] [--demos N] [--epochs E] [--lr LR] [--val-episodes K]");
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
            "--val-episodes" => {
                c.val_episodes = value
                    .parse()
                    .ok()
                    .filter(|&n| n > 0 && n < 1000)
                    .unwrap_or_else(|| bad("a count in 1..1000"))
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
    if std::env::var_os("BC_PROBE_CONTACT").is_some() {
        contact_labels(&data);
    }
    let scale = MinMax::<OBS_DIM>::fit(data.iter().map(|(o, _)| o));
    let norm = |o: &Obs| -> Obs { scale.apply(o) };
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
        .flat_map(|s| (0..c.val_episodes).map(move |e| VAL_STARTS + s * 1000 + e))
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
    let stuck: Vec<&Outcome> = outcomes
        .iter()
        .filter(|o| !o.success && o.stalled && o.touching)
        .collect();
    println!(
        "stalled failures with the pusher against the block at the end: {}",
        stuck.len()
    );
    // What the clone answers where it stalls against the block, next to the expert.
    let mut by_phase = std::collections::BTreeMap::<&str, Vec<&Outcome>>::new();
    for o in &stuck {
        by_phase.entry(o.last_phase).or_default().push(o);
    }
    for (phase, os) in by_phase {
        let med = |f: &dyn Fn(&Outcome) -> f32| {
            let mut v: Vec<f32> = os.iter().map(|o| f(o)).collect();
            v.sort_by(f32::total_cmp);
            v[v.len() / 2]
        };
        let norm2 = |a: Action| a[0].hypot(a[1]);
        println!(
            "  stalled, expert would {phase:<8} {:>4}: median |expert| {:.3}, |clone| {:.3}, \
             clone along expert {:.3} m/s",
            os.len(),
            med(&|o| norm2(o.last_expert)),
            med(&|o| norm2(o.last_clone)),
            med(&|o| {
                let e = o.last_expert;
                (o.last_clone[0] * e[0] + o.last_clone[1] * e[1]) / norm2(e).max(1e-6)
            }),
        );
    }
    if std::env::var_os("BC_PROBE_LIST").is_some() {
        for o in stuck.iter().take(40) {
            let ob = o.last_obs;
            let pose = block_of(&ob);
            let l = pusht::geom::to_local(pose, [ob[0], ob[1]]);
            let g = pusht::geom::to_local(pose, [0.0, 0.0]);
            println!(
                "    block ({:+.3},{:+.3},{:+.2}) pusher local ({:+.3},{:+.3}) goal local ({:+.3},{:+.3}) expert {:<8} ({:+.2},{:+.2}) clone ({:+.3},{:+.3})",
                pose.x, pose.y, pose.yaw, l[0], l[1], g[0], g[1], o.last_phase,
                o.last_expert[0], o.last_expert[1], o.last_clone[0], o.last_clone[1]
            );
        }
    }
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
    /// At the last step: the expert's phase, its action, and the clone's.
    last_phase: &'static str,
    last_expert: Action,
    last_clone: Action,
    last_obs: Obs,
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
    let mut expert = Expert::new();
    loop {
        let y = net.forward(&norm(&obs), 1);
        let last_expert = expert.act(&obs);
        let (last_phase, last_clone) = (expert.phase(), [y[0], y[1]]);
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
                last_phase,
                last_expert,
                last_clone,
                last_obs: obs,
            };
        }
        obs = step.obs;
    }
}

/// The block's pose an observation shows.
fn block_of(o: &Obs) -> pusht::Pose {
    pusht::Pose {
        x: o[2],
        y: o[3],
        yaw: o[4].atan2(o[5]),
    }
}

/// Where the demos' pusher touches the block (block frame, 6 mm cells), and how much the
/// labels there cancel: |mean label| against mean |label|.
fn contact_labels(data: &[(Obs, Action)]) {
    let mut cells = std::collections::BTreeMap::<(i32, i32), (usize, [f32; 2], f32)>::new();
    for (o, a) in data {
        let pose = block_of(o);
        if pusht::geom::distance_to_block(pose, [o[0], o[1]]) > pusht::geom::PUSHER_RADIUS + 0.003 {
            continue;
        }
        let l = pusht::geom::to_local(pose, [o[0], o[1]]);
        let (s, c) = (-pose.yaw).sin_cos();
        let al = pusht::geom::rotate(*a, s, c);
        let key = ((l[0] / 0.006).round() as i32, (l[1] / 0.006).round() as i32);
        let e = cells.entry(key).or_insert((0, [0.0; 2], 0.0));
        e.0 += 1;
        e.1[0] += al[0];
        e.1[1] += al[1];
        e.2 += a[0].hypot(a[1]);
    }
    println!("contact frames by block-frame cell (6 mm): n, mean local label, mean |label|");
    for ((x, y), (n, m, norm)) in cells {
        if n < 30 {
            continue;
        }
        let k = n as f32;
        println!(
            "  ({:+.3},{:+.3}) {n:>5}  mean ({:+.3},{:+.3}) |mean| {:.3} mean| | {:.3}",
            x as f32 * 0.006,
            y as f32 * 0.006,
            m[0] / k,
            m[1] / k,
            (m[0] / k).hypot(m[1] / k),
            norm / k
        );
    }
}
