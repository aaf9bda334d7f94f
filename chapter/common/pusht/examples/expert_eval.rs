//! Measures the scripted expert: success rate and episode lengths over a range of seeds.
//!
//! ```text
//! cargo run --release -p pusht --example expert_eval -- [--seeds N] [--noise STD]
//!     [--random-prefix K] [--anywhere HALF] [--trace SEED] [--start X,Y,YAW,PX,PY]
//! ```
//!
//! Episode `s` resets the env with seed `s`; a noisy expert is seeded with `s` too. With
//! `--random-prefix K` a uniformly random policy (seeded with `s`) drives the first `K`
//! control steps and the expert takes over from wherever that left the block, as when
//! DAgger asks the expert about a learner's states; the expert still sees those states.
//! With `--anywhere HALF` episode `s` instead starts from `reset_to` with a block drawn
//! (from a `Pcg64` seeded with `s`) uniformly in `[-HALF, HALF]²` with any yaw, and the
//! pusher uniformly within 0.15 m of it (`reset_to` clamps both to a valid start, moving
//! the pusher off the block).
//! `--trace` prints every step of one episode; with `--start` that episode starts from
//! `reset_to` with the given block pose and pusher position instead of `reset(SEED)`.

use pusht::{env, Expert, PushTEnv};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

fn main() {
    let mut seeds = 50u64;
    let mut noise = 0.0f32;
    let mut trace: Option<u64> = None;
    let mut prefix = 0usize;
    let mut start: Option<[f32; 5]> = None;
    let mut anywhere: Option<f32> = None;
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
            "--start" => {
                let v: Vec<f32> = value("--start")
                    .split(',')
                    .map(|x| {
                        x.trim().parse().unwrap_or_else(|_| usage("--start takes X,Y,YAW,PX,PY"))
                    })
                    .collect();
                if v.len() != 5 {
                    usage("--start takes five numbers: X,Y,YAW,PX,PY");
                }
                start = Some([v[0], v[1], v[2], v[3], v[4]]);
            }
            "--anywhere" => {
                let half: f32 = value("--anywhere")
                    .parse()
                    .unwrap_or_else(|_| usage("--anywhere takes a half-width in m"));
                if !(half > 0.0 && half <= 0.39) {
                    usage("--anywhere takes a half-width in (0, 0.39] m");
                }
                anywhere = Some(half);
            }
            "--trace" => {
                trace =
                    Some(value("--trace").parse().unwrap_or_else(|_| usage("--trace takes a seed")))
            }
            other => usage(&format!("unknown argument {other}")),
        }
    }
    if let Some(seed) = trace {
        run(seed, noise, prefix, start, true);
        return;
    }
    let mut lengths = Vec::new();
    let (mut ok, mut near_ok, mut near_n, mut far_ok, mut far_n) = (0, 0, 0, 0, 0);
    let mut failed = Vec::new();
    for seed in 0..seeds {
        let begin = anywhere.map(|half| anywhere_start(seed, half));
        let (block, _) = match begin {
            Some([x, y, yaw, px, py]) => (pusht::Pose { x, y, yaw }, [px, py]),
            None => env::sample_start(seed),
        };
        let near = (block.x * block.x + block.y * block.y).sqrt() <= 0.13;
        let (success, len) = run(seed, noise, prefix, begin, false);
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

fn run(
    seed: u64,
    noise: f32,
    prefix: usize,
    start: Option<[f32; 5]>,
    trace: bool,
) -> (bool, usize) {
    let mut env = PushTEnv::new();
    let mut expert = if noise > 0.0 { Expert::with_noise(noise, seed) } else { Expert::new() };
    let mut obs = match start {
        Some([x, y, yaw, px, py]) => env.reset_to(pusht::Pose { x, y, yaw }, [px, py]),
        None => env.reset(seed),
    };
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

/// A block anywhere in `[-half, half]²` with any yaw, the pusher within 0.15 m of it.
fn anywhere_start(seed: u64, half: f32) -> [f32; 5] {
    let mut rng = Pcg64::seed_from_u64(seed);
    let x = rng.gen_range(-half..half);
    let y = rng.gen_range(-half..half);
    let yaw = rng.gen_range(-std::f32::consts::PI..std::f32::consts::PI);
    let a = rng.gen_range(-std::f32::consts::PI..std::f32::consts::PI);
    let r = rng.gen_range(0.0..0.15f32);
    [x, y, yaw, x + r * libm::cosf(a), y + r * libm::sinf(a)]
}

fn usage(msg: &str) -> ! {
    eprintln!("error: {msg}\nusage: expert_eval [--seeds N] [--noise STD] [--random-prefix K] [--anywhere HALF] [--trace SEED] [--start X,Y,YAW,PX,PY]");
    std::process::exit(2)
}
