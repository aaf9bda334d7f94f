//! The PushT task on rapier2d, with a scripted expert.
//!
//! A T-shaped block lies on a table inside four walls; a disc pusher, driven by velocity
//! commands, must push it onto a fixed goal pose. This crate holds the environment
//! ([`PushTEnv`]), a scripted expert that acts from the observation alone ([`Expert`]), and
//! an SVG renderer of a state ([`render_svg`]).
//!
//! # Observation (`[f32; 10]`)
//!
//! | index | meaning |
//! |---|---|
//! | 0, 1 | pusher x, y (m) |
//! | 2, 3 | block x, y (m): the centre of the T's bar |
//! | 4, 5 | sin, cos of the block's yaw |
//! | 6, 7 | goal x, y (m), constant 0, 0 |
//! | 8, 9 | sin, cos of the goal yaw, constant 0, 1 |
//!
//! # Action (`[f32; 2]`)
//!
//! | index | meaning |
//! |---|---|
//! | 0, 1 | pusher target velocity x, y (m/s), clipped to `[-1, 1]`; NaN reads as 0 |
//!
//! # Example
//!
//! ```
//! use pusht::{Expert, PushTEnv};
//!
//! let mut env = PushTEnv::new();
//! let mut expert = Expert::new();
//! let mut obs = env.reset(0);
//! expert.reset();
//! loop {
//!     let step = env.step(expert.act(&obs));
//!     obs = step.obs;
//!     if step.done {
//!         break;
//!     }
//! }
//! ```

pub mod env;
pub mod expert;
pub mod geom;
pub mod svg;

pub use env::{PushTEnv, ResetError};
pub use expert::Expert;
pub use svg::{render_svg, SvgOptions};

/// Length of an observation.
pub const OBS_DIM: usize = 10;
/// Length of an action.
pub const ACT_DIM: usize = 2;
/// An observation; see the crate docs for the layout.
pub type Obs = [f32; OBS_DIM];
/// An action: the pusher's target velocity (m/s).
pub type Action = [f32; ACT_DIM];
/// Inner radius of the block's spawn annulus around the goal (m).
pub const SPAWN_R_MIN: f32 = 0.10;
/// Outer radius of the block's spawn annulus around the goal (m).
pub const SPAWN_R_MAX: f32 = 0.24;
/// Control steps after which an episode ends.
pub const MAX_STEPS: usize = 300;
/// Position tolerance for success (m).
pub const POS_TOL: f32 = 0.03;
/// Yaw tolerance for success (rad).
pub const ANG_TOL: f32 = 0.20;

/// A planar pose: position (m) and yaw (rad).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// x (m).
    pub x: f32,
    /// y (m).
    pub y: f32,
    /// Yaw (rad), counter-clockwise.
    pub yaw: f32,
}

/// What one control step returns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    /// The observation after the step.
    pub obs: Obs,
    /// `-0.5 · (pos_err / 0.5 + ang_err / pi)`, plus 1.0 on the step success latches.
    pub reward: f32,
    /// The episode is over: success latched, or [`MAX_STEPS`] steps were taken.
    pub done: bool,
    /// Success has latched (5 consecutive steps within both tolerances).
    pub success: bool,
    /// Distance of the block's origin from the goal (m).
    pub pos_err: f32,
    /// Absolute wrapped yaw error (rad).
    pub ang_err: f32,
}
