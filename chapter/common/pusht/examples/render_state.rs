//! Writes an SVG picture of a PushT start state to stdout.
//!
//! ```text
//! cargo run -p pusht --example render_state -- [SEED] > state.svg
//! ```

use pusht::{render_svg, PushTEnv, SvgOptions};

fn main() {
    let seed = match std::env::args().nth(1) {
        None => 0,
        Some(s) => s.parse().unwrap_or_else(|_| {
            eprintln!(
                "error: the seed must be a whole number, got {s:?}\nusage: render_state [SEED]"
            );
            std::process::exit(2)
        }),
    };
    let mut env = PushTEnv::new();
    env.reset(seed);
    let opts = SvgOptions {
        start_circle: Some(pusht::SPAWN_R_MAX),
        title: format!("PushT start state, seed {seed}"),
        ..SvgOptions::default()
    };
    println!("{}", render_svg(env.block_pose(), env.pusher_pos(), &opts));
}
