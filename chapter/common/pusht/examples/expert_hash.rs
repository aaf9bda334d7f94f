//! A fingerprint of the expert's behaviour: the bits of its actions over 50,742 states (its
//! own episodes on seeds 0..300, every other one after a 30-step random prefix, and 20,000
//! random states), folded into one FNV-1a hash. A rewrite that keeps the hash keeps every
//! label bit for bit.
//!
//! ```text
//! cargo run --release -p pusht --example expert_hash
//! ```

use pusht::{Expert, Pose, PushTEnv};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
fn main() {
    let mut h: u64 = 0xcbf29ce484222325;
    let mut feed = |a: [f32; 2]| {
        for v in a {
            h ^= v.to_bits() as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    };
    let mut n = 0usize;
    for seed in 0..300u64 {
        let mut env = PushTEnv::new();
        let mut rng = Pcg64::seed_from_u64(7000 + seed);
        let mut expert = Expert::new();
        let mut obs = env.reset(seed);
        for step in 0..300 {
            let a = expert.act(&obs);
            feed(a);
            n += 1;
            let ex = if step < 30 && seed % 2 == 0 {
                [rng.gen_range(-1.0..1.0), rng.gen_range(-1.0..1.0)]
            } else {
                a
            };
            let s = env.step(ex);
            if s.done {
                break;
            }
            obs = s.obs;
        }
    }
    let mut rng = Pcg64::seed_from_u64(5);
    let mut env = PushTEnv::new();
    let mut expert = Expert::new();
    for _ in 0..20000 {
        let block = Pose {
            x: rng.gen_range(-0.4..0.4),
            y: rng.gen_range(-0.4..0.4),
            yaw: rng.gen_range(-4.0..4.0),
        };
        let obs = env.reset_to(block, [rng.gen_range(-0.4..0.4), rng.gen_range(-0.4..0.4)]);
        feed(expert.act(&obs));
        n += 1;
    }
    println!("{n} actions, hash {h:016x}");
}
