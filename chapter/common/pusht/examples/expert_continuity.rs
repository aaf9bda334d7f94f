//! How smoothly the expert's action follows the state, and whether it depends on anything
//! else.
//!
//! ```text
//! cargo run --release -p pusht --example expert_continuity -- [--seeds N] [--every K]
//! ```
//!
//! The sampled states are every `K`-th frame (default 3) of the expert's own episodes on
//! seeds `0..N` (default 50). At each one the expert as it runs (its clone, so the episode
//! is not disturbed) is asked again with the observation perturbed: the pusher or the block
//! moved 1 mm along x or y (either sign), or the block turned by 1° (either way): ten
//! perturbations. A state counts as **sensitive** when any of them changes the action by
//! more than 0.1 m/s (Euclidean norm of the difference). It also counts the states where a
//! freshly built expert, asked about the same observation, answers more than 0.1 m/s away
//! from the running one: zero for an expert whose action depends on the observation alone.
//! The sensitive states are also counted by the phase of the action and of the perturbed
//! action that moved most (a phase change is a decision boundary).

use pusht::{Expert, Obs, PushTEnv};

fn main() {
    let (mut seeds, mut every) = (50u64, 3usize);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let value = args.next().and_then(|v| v.parse::<u64>().ok());
        match (a.as_str(), value) {
            ("--seeds", Some(v)) if v > 0 => seeds = v,
            ("--every", Some(v)) if v > 0 => every = v as usize,
            _ => {
                eprintln!("usage: expert_continuity [--seeds N] [--every K] (N, K >= 1)");
                std::process::exit(2);
            }
        }
    }
    let (mut sampled, mut sensitive, mut unlike_fresh) = (0usize, 0usize, 0usize);
    // Sensitive states by the phase of the action and of the perturbed action that moved most.
    let mut by_phase = std::collections::BTreeMap::new();
    for seed in 0..seeds {
        let mut env = PushTEnv::new();
        let mut expert = Expert::new();
        let mut obs = env.reset(seed);
        for frame in 0.. {
            if frame % every == 0 {
                sampled += 1;
                let mut asked = expert.clone();
                let action = asked.act(&obs);
                let phase = asked.phase();
                let (mut moved, mut to) = (0.0f32, phase);
                for p in perturbations(&obs) {
                    let mut other = expert.clone();
                    let d = distance(other.act(&p), action);
                    if d > moved {
                        (moved, to) = (d, other.phase());
                    }
                }
                sensitive += usize::from(moved > 0.1);
                if moved > 0.1 {
                    *by_phase.entry((phase, to)).or_insert(0usize) += 1;
                }
                unlike_fresh += usize::from(distance(Expert::new().act(&obs), action) > 0.1);
            }
            let step = env.step(expert.act(&obs));
            if step.done {
                break;
            }
            obs = step.obs;
        }
    }
    let pct = |k: usize| 100.0 * k as f64 / sampled as f64;
    println!("states sampled: {sampled} (one frame in {every} of the expert on seeds 0..{seeds})");
    println!(
        "sensitive (a 1 mm / 1 deg perturbation moves the action > 0.1 m/s): {sensitive} ({:.1}%)",
        pct(sensitive)
    );
    for ((from, to), k) in &by_phase {
        println!("  {from:>8} -> {to:<8} {k:>5} ({:.1}%)", pct(*k));
    }
    println!(
        "a fresh expert answers > 0.1 m/s away from the running one: {unlike_fresh} ({:.1}%)",
        pct(unlike_fresh)
    );
}

/// The ten perturbed observations: pusher and block 1 mm along each axis, block yaw 1°.
fn perturbations(obs: &Obs) -> Vec<Obs> {
    let mut out = Vec::new();
    for index in [0, 1, 2, 3] {
        for sign in [-1.0f32, 1.0] {
            let mut o = *obs;
            o[index] += sign * 0.001;
            out.push(o);
        }
    }
    let yaw = obs[4].atan2(obs[5]);
    for sign in [-1.0f32, 1.0] {
        let turned = yaw + sign * 1f32.to_radians();
        let mut o = *obs;
        (o[4], o[5]) = (turned.sin(), turned.cos());
        out.push(o);
    }
    out
}

fn distance(a: [f32; 2], b: [f32; 2]) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}
