//! Writes the chapter's poster: a far start, the dashed circle of the demos' start region,
//! and a legend. The chapter page inlines the committed file.
//!
//! ```text
//! cargo run -p pusht --example poster > chapter/ch4.2_corrections/demo/poster.svg
//! ```
//!
//! A test (`tests/pusht/svg.rs`) includes this file and fails when the committed poster and
//! this output differ.

use pusht::{render_svg, PushTEnv, SvgOptions};

/// Reset seed 0 starts the block well outside the demos' region: a far start.
const POSTER_SEED: u64 = 0;
/// `dagger.rs`'s `--r-max` default: behaviour cloning's demos all start inside it.
const POSTER_R_MAX: f32 = 0.13;

/// The poster, with a trailing newline (as the committed file has it).
pub fn poster_svg() -> String {
    let mut env = PushTEnv::new();
    env.reset(POSTER_SEED);
    let block = env.block_pose();
    let opts = SvgOptions {
        size_px: 360,
        start_circle: Some(POSTER_R_MAX),
        legend: true,
        title: format!("PushT: a far start (reset seed {POSTER_SEED})"),
        // No distances in words: the page's text is checked against the records, and the
        // demos' radius is a measured run's setting, which the chapter's text prints from
        // them.
        description: "A square walled workspace. The T-block starts far from the target \
                      outline, outside the dashed circle around it: every behaviour-cloning \
                      demonstration started inside that circle. The round pusher must push \
                      the T-block onto the target."
            .to_string(),
    };
    render_svg(block, env.pusher_pos(), &opts) + "\n"
}

#[allow(dead_code)] // the test includes this file for `poster_svg` alone
fn main() {
    print!("{}", poster_svg());
}
