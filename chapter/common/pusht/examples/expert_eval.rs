//! Measures the scripted expert: success rate and episode lengths over a range of seeds.
//!
//! ```text
//! cargo run --release -p pusht --example expert_eval -- [--seeds N] [--noise STD]
//!     [--random-prefix K] [--trace SEED]
//! ```
//!
//! Episode `s` resets the env with seed `s`; a noisy expert is seeded with `s` too. With
//! `--random-prefix K` a uniformly random policy (seeded with `s`) drives the first `K`
//! control steps and the expert takes over from wherever that left the block, as when
//! DAgger asks the expert about a learner's states; the expert still sees those states.

use pusht::{env, Expert, PushTEnv};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

fn main() {
    let mut seeds = 50u64;
    let mut noise = 0.0f32;
    let mut trace: Option<u64> = None;
    let mut prefix = 0usize;
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value =
            |name: &str| args.next().unwrap_or_else(|| usage(&format!("{name} needs a value")));
        match a.as_str() {
            "--seeds" => {
                seeds = value("--seeds").parse().unwrap_or_else(|_| usage("--seeds takes a count"))
            }
            "--noise" => {
                noise = value("--noise").parse().unwrap_or_else(|_| usage("--noise takes a number"))
            }
            "--random-prefix" => {
                prefix = value("--random-prefix")
                    .parse()
                    .unwrap_or_else(|_| usage("--random-prefix takes a step count"))
            }
            "--trace" => {
                trace =
                    Some(value("--trace").parse().unwrap_or_else(|_| usage("--trace takes a seed")))
            }
            other => usage(&format!("unknown argument {other}")),
        }
    }
    if let Some(seed) = trace {
        run(seed, noise, prefix, true);
        return;
    }
    let mut lengths = Vec::new();
    let (mut ok, mut near_ok, mut near_n, mut far_ok, mut far_n) = (0, 0, 0, 0, 0);
    let mut failed = Vec::new();
    for seed in 0..seeds {
        let (start, _) = env::sample_start(seed);
        let near = (start.x * start.x + start.y * start.y).sqrt() <= 0.13;
        let (success, len) = run(seed, noise, prefix, false);
        lengths.push(len);
        if near {
            near_n += 1;
        } else {
            far_n += 1;
        }
        if success {
            ok += 1;
            if near {
                near_ok += 1;
            } else {
                far_ok += 1;
            }
        } else {
            failed.push(seed);
        }
    }
    lengths.sort_unstable();
    let median = if lengths.is_empty() { 0 } else { lengths[lengths.len() / 2] };
    println!("noise {noise}: success {ok}/{seeds}");
    println!("episode length: median {median}, max {}", lengths.last().copied().unwrap_or(0));
    println!("near starts (<= 0.13 m): {near_ok}/{near_n}; far starts: {far_ok}/{far_n}");
    println!("failed seeds: {failed:?}");
}

fn run(seed: u64, noise: f32, prefix: usize, trace: bool) -> (bool, usize) {
    let mut env = PushTEnv::new();
    let mut expert = if noise > 0.0 { Expert::with_noise(noise, seed) } else { Expert::new() };
    let mut obs = env.reset(seed);
    expert.reset();
    let mut random = Pcg64::seed_from_u64(seed);
    loop {
        let label = expert.act(&obs);
        let a = if env.steps() < prefix {
            [random.gen_range(-1.0..1.0), random.gen_range(-1.0..1.0)]
        } else {
            label
        };
        let step = env.step(a);
        if trace {
            let b = env.block_pose();
            println!(
                "{:3} {:8} a=({:+.3},{:+.3}) pusher=({:+.3},{:+.3}) block=({:+.3},{:+.3},{:+.3}) err=({:.3},{:.3})",
                env.steps(), expert.phase(), a[0], a[1], obs[0], obs[1], b.x, b.y, b.yaw, step.pos_err, step.ang_err
            );
        }
        obs = step.obs;
        if step.done {
            return (step.success, env.steps());
        }
    }
}

fn usage(msg: &str) -> ! {
    eprintln!("error: {msg}\nusage: expert_eval [--seeds N] [--noise STD] [--random-prefix K] [--trace SEED]");
    std::process::exit(2)
}
