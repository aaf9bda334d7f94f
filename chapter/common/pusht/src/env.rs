//! The PushT environment: a T-block, a velocity-driven disc pusher and four walls on rapier2d.
//!
//! The physical set-up reproduces the course's original MuJoCo scene:
//!
//! - The T-block's three planar degrees of freedom (x, y, yaw, about the bar's centre) carry
//!   dry friction ("friction loss") and viscous damping. The friction is a rapier joint from
//!   the ground to the block whose free axes carry stiff velocity-0 motors bounded by the
//!   friction force, so a block that is no longer pushed stops instead of coasting (plain
//!   damping alone would let it coast). The damping is a force against the velocity of the
//!   bar's centre and a torque against the yaw rate, applied every physics step.
//! - The pusher is a disc on two velocity-actuated axes: each physics step it gets the force
//!   `20 · (commanded velocity − velocity)`, clamped to ±30 N, plus axis damping 0.5 N·s/m.
//! - One control step is [`PHYSICS_STEPS_PER_CONTROL`] physics steps of [`PHYSICS_DT`] s.

use core::f32::consts::PI;

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rapier2d::prelude::*;

use crate::geom::{
    self, BAR_HALF, BAR_MASS, GOAL, PUSHER_RADIUS, STEM_CENTER, STEM_HALF, STEM_MASS, WALL_INNER,
    WALL_THICKNESS,
};
use crate::{Action, Obs, Pose, Step, ANG_TOL, MAX_STEPS, POS_TOL, SPAWN_R_MAX, SPAWN_R_MIN};

/// Length of one physics step (s).
pub const PHYSICS_DT: f32 = 0.01;
/// Physics steps per control step (so the controller runs at 10 Hz).
pub const PHYSICS_STEPS_PER_CONTROL: usize = 10;
/// Length of one control step (s).
pub const CONTROL_DT: f32 = PHYSICS_DT * PHYSICS_STEPS_PER_CONTROL as f32;
/// Actions are clipped to `[-MAX_ACTION, MAX_ACTION]` per axis (m/s).
pub const MAX_ACTION: f32 = 1.0;
/// Consecutive control steps inside both tolerances needed for success to latch.
pub const SUCCESS_HOLD_STEPS: usize = 5;
/// Bonus reward paid once, on the step at which success latches.
pub const SUCCESS_BONUS: f32 = 1.0;
/// Pusher spawn square: `[-PUSHER_SPAWN_HALF, PUSHER_SPAWN_HALF]²`.
pub const PUSHER_SPAWN_HALF: f32 = 0.32;
/// Minimum spawn distance between the pusher and the block's origin (m).
pub const PUSHER_SPAWN_CLEARANCE: f32 = 0.13;

/// Pusher mass (kg).
const PUSHER_MASS: f32 = 0.2;
/// Velocity-actuator gain of each pusher axis (N per m/s of velocity error).
const PUSHER_KV: f32 = 20.0;
/// Force limit of each pusher axis (N).
const PUSHER_FORCE_MAX: f32 = 30.0;
/// Viscous damping of each pusher axis (N·s/m).
const PUSHER_DAMPING: f32 = 0.5;
/// Viscous damping of the block's x and y axes (N·s/m).
const BLOCK_LIN_DAMPING: f32 = 4.0;
/// Viscous damping of the block's yaw axis (N·m·s/rad).
const BLOCK_ANG_DAMPING: f32 = 0.02;
/// Dry friction of the block's x and y axes (N).
const BLOCK_LIN_FRICTION: f32 = 1.2;
/// Dry friction of the block's yaw axis (N·m).
const BLOCK_ANG_FRICTION: f32 = 0.006;
/// Damping of the friction motors: large enough that, below the friction bound, they hold
/// the axis velocity at zero like a rigid constraint.
const FRICTION_MOTOR_STIFFNESS: f32 = 1.0e6;
/// Coulomb friction coefficient of every contact (MuJoCo's default sliding friction).
const CONTACT_FRICTION: f32 = 1.0;
/// Constraint-solver iterations per physics step.
const SOLVER_ITERATIONS: usize = 2;

/// Why [`PushTEnv::try_reset_to`] refused a start state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ResetError {
    /// A coordinate of the block pose or the pusher position is NaN or infinite.
    NotFinite {
        /// The block pose that was asked for.
        block: Pose,
        /// The pusher position that was asked for.
        pusher: [f32; 2],
    },
    /// Part of the T-block would lie outside the walls' inner faces (`±0.39` m).
    BlockOutsideWalls {
        /// The block pose that was asked for.
        block: Pose,
        /// The shift (m) that would bring the block back inside.
        shift: [f32; 2],
    },
    /// The pusher disc would lie (partly) outside the walls.
    PusherOutsideWalls {
        /// The pusher position that was asked for.
        pusher: [f32; 2],
    },
    /// The pusher disc would overlap the T-block.
    Overlap {
        /// The pusher position that was asked for.
        pusher: [f32; 2],
        /// Distance from the pusher's centre to the block's surface (m), less than the radius.
        distance: f32,
    },
}

impl core::fmt::Display for ResetError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let lim = WALL_INNER - PUSHER_RADIUS;
        match self {
            ResetError::NotFinite { block, pusher } => write!(
                f,
                "start state has a non-finite coordinate (block {block:?}, pusher {pusher:?}); \
                 pass finite numbers"
            ),
            ResetError::BlockOutsideWalls { block, shift } => write!(
                f,
                "the T-block at {block:?} crosses the walls at ±{WALL_INNER} m; move it by \
                 ({:.4}, {:.4}) m, or use reset_to, which clamps it inside",
                shift[0], shift[1]
            ),
            ResetError::PusherOutsideWalls { pusher } => write!(
                f,
                "the pusher at ({:.4}, {:.4}) is outside the walls; keep both coordinates \
                 within ±{lim} m, or use reset_to, which clamps it inside",
                pusher[0], pusher[1]
            ),
            ResetError::Overlap { pusher, distance } => write!(
                f,
                "the pusher at ({:.4}, {:.4}) overlaps the T-block (its centre is {distance:.4} m \
                 from the block, the radius is {PUSHER_RADIUS} m); move it away, or use \
                 reset_to, which moves it to the nearest free spot",
                pusher[0], pusher[1]
            ),
        }
    }
}

impl std::error::Error for ResetError {}

/// The rapier state of one scene. Built afresh at every reset, so a reset env carries no
/// history (contact caches, broad-phase tree) and replays bit for bit like a new one.
struct Scene {
    pipeline: PhysicsPipeline,
    params: IntegrationParameters,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    bodies: RigidBodySet,
    colliders: ColliderSet,
    impulse_joints: ImpulseJointSet,
    multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd_solver: CCDSolver,
    block: RigidBodyHandle,
    pusher: RigidBodyHandle,
}

fn rotation(yaw: f32) -> Rotation {
    let (s, c) = geom::sin_cos(yaw);
    Rotation { re: c, im: s }
}

impl Scene {
    fn new(block: Pose, pusher: [f32; 2]) -> Scene {
        let params = IntegrationParameters {
            dt: PHYSICS_DT,
            num_solver_iterations: SOLVER_ITERATIONS,
            // No CCD: nothing here moves more than a fraction of its size per step.
            max_ccd_substeps: 0,
            // Recycled contacts keep points up to 5 cm stale, which lets a pusher gliding past
            // the block push it from a distance: always recompute them.
            contact_recycling: false,
            ..IntegrationParameters::default()
        };

        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut impulse_joints = ImpulseJointSet::new();

        // The walls, on a fixed body that is also the ground the block's joints hang from.
        let ground = bodies.insert(RigidBodyBuilder::fixed());
        let c = WALL_INNER + WALL_THICKNESS / 2.0;
        let long = WALL_INNER + WALL_THICKNESS;
        let half_t = WALL_THICKNESS / 2.0;
        for (pos, half) in [
            ([c, 0.0], [half_t, long]),
            ([-c, 0.0], [half_t, long]),
            ([0.0, c], [long, half_t]),
            ([0.0, -c], [long, half_t]),
        ] {
            colliders.insert_with_parent(
                ColliderBuilder::cuboid(half[0], half[1])
                    .translation(Vector::new(pos[0], pos[1]))
                    .friction(CONTACT_FRICTION),
                ground,
                &mut bodies,
            );
        }

        // The T-block: bar and stem welded into one body whose origin is the bar's centre.
        let block_handle = bodies.insert(
            RigidBodyBuilder::dynamic()
                .pose(Pose2::from_parts(Vector::new(block.x, block.y), rotation(block.yaw)))
                .can_sleep(false)
                .ccd_enabled(false),
        );
        colliders.insert_with_parent(
            ColliderBuilder::cuboid(BAR_HALF[0], BAR_HALF[1])
                .mass(BAR_MASS)
                .friction(CONTACT_FRICTION),
            block_handle,
            &mut bodies,
        );
        colliders.insert_with_parent(
            ColliderBuilder::cuboid(STEM_HALF[0], STEM_HALF[1])
                .translation(Vector::new(STEM_CENTER[0], STEM_CENTER[1]))
                .mass(STEM_MASS)
                .friction(CONTACT_FRICTION),
            block_handle,
            &mut bodies,
        );

        // Dry friction on the block's x, y and yaw axes (about the bar's centre): a stiff
        // velocity-0 motor per axis whose force is bounded by the friction force. The axes'
        // viscous damping is applied as a force in `physics_step`.
        let mut friction = GenericJointBuilder::new(JointAxesMask::empty());
        for (axis, f) in [
            (JointAxis::LinX, BLOCK_LIN_FRICTION),
            (JointAxis::LinY, BLOCK_LIN_FRICTION),
            (JointAxis::AngX, BLOCK_ANG_FRICTION),
        ] {
            friction = friction
                .motor_model(axis, MotorModel::ForceBased)
                .motor_velocity(axis, 0.0, FRICTION_MOTOR_STIFFNESS)
                .motor_max_force(axis, f);
        }
        impulse_joints.insert(ground, block_handle, friction.contacts_enabled(true), true);

        // The pusher: a disc that cannot spin; its axis damping is rapier's per-mass damping.
        let pusher_handle = bodies.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(pusher[0], pusher[1]))
                .lock_rotations()
                .linear_damping(PUSHER_DAMPING / PUSHER_MASS)
                .can_sleep(false)
                .ccd_enabled(false),
        );
        colliders.insert_with_parent(
            ColliderBuilder::ball(PUSHER_RADIUS).mass(PUSHER_MASS).friction(CONTACT_FRICTION),
            pusher_handle,
            &mut bodies,
        );

        Scene {
            pipeline: PhysicsPipeline::new(),
            params,
            islands: IslandManager::new(),
            broad_phase: DefaultBroadPhase::default(),
            narrow_phase: NarrowPhase::new(),
            bodies,
            colliders,
            impulse_joints,
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd_solver: CCDSolver::new(),
            block: block_handle,
            pusher: pusher_handle,
        }
    }

    /// One physics step with the pusher commanded to velocity `cmd` (already clipped).
    fn physics_step(&mut self, cmd: [f32; 2]) {
        let pusher = &mut self.bodies[self.pusher];
        let v = pusher.linvel();
        let force = Vector::new(
            (PUSHER_KV * (cmd[0] - v.x)).clamp(-PUSHER_FORCE_MAX, PUSHER_FORCE_MAX),
            (PUSHER_KV * (cmd[1] - v.y)).clamp(-PUSHER_FORCE_MAX, PUSHER_FORCE_MAX),
        );
        pusher.reset_forces(false);
        pusher.add_force(force, true);

        // Viscous damping of the block's axes, on the velocity of the bar's centre.
        let block = &mut self.bodies[self.block];
        let origin = block.translation();
        let v = block.velocity_at_point(origin);
        let w = block.angvel();
        block.reset_forces(false);
        block.reset_torques(false);
        block.add_force_at_point(v * -BLOCK_LIN_DAMPING, origin, true);
        block.add_torque(-BLOCK_ANG_DAMPING * w, true);
        self.pipeline.step(
            Vector::ZERO,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd_solver,
            &(),
            &(),
        );
    }

    fn block_pose(&self) -> Pose {
        let b = &self.bodies[self.block];
        let t = b.translation();
        let r = b.rotation();
        Pose { x: t.x, y: t.y, yaw: geom::wrap_angle(libm::atan2f(r.im, r.re)) }
    }

    fn block_sin_cos(&self) -> (f32, f32) {
        let r = self.bodies[self.block].rotation();
        (r.im, r.re)
    }

    fn pusher_pos(&self) -> [f32; 2] {
        let t = self.bodies[self.pusher].translation();
        [t.x, t.y]
    }

    fn block_velocity(&self) -> ([f32; 2], f32) {
        let b = &self.bodies[self.block];
        let v = b.linvel();
        ([v.x, v.y], b.angvel())
    }
}

/// The PushT environment: push the T-block onto the fixed goal pose `(0, 0, yaw 0)`.
///
/// Gym-style: [`reset`](PushTEnv::reset) starts an episode and returns the first observation,
/// [`step`](PushTEnv::step) applies one action for one control step (0.1 s). The episode
/// ends when success latches or after [`MAX_STEPS`] control steps. Stepping after the end
/// is allowed: the physics goes on, `done` stays true and the success bonus is never paid
/// twice.
pub struct PushTEnv {
    scene: Scene,
    steps: usize,
    streak: usize,
    success: bool,
}

impl Default for PushTEnv {
    fn default() -> Self {
        PushTEnv::new()
    }
}

impl PushTEnv {
    /// A new environment, with the block at the goal and the pusher in the lower-left corner.
    /// Call [`reset`](PushTEnv::reset) to start a random episode.
    pub fn new() -> PushTEnv {
        PushTEnv { scene: Scene::new(GOAL, [-0.25, -0.25]), steps: 0, streak: 0, success: false }
    }

    /// Starts an episode from a start state drawn from `seed` (and nothing else).
    ///
    /// The block's origin is uniform (by area) in the annulus [`SPAWN_R_MIN`]..[`SPAWN_R_MAX`]
    /// around the goal, its yaw uniform in `[-pi, pi)`; the pusher is uniform in
    /// `[-0.32, 0.32]²`, redrawn until it is at least 0.13 m from the block's origin.
    pub fn reset(&mut self, seed: u64) -> Obs {
        let (block, pusher) = sample_start(seed);
        self.start(block, pusher)
    }

    /// Starts an episode from an explicit start state, made valid by clamping:
    ///
    /// - a non-finite coordinate is replaced by 0;
    /// - the block is shifted (its yaw kept) until the whole T lies inside the walls;
    /// - the pusher is clamped inside the walls, then, if it overlaps the block, moved to the
    ///   nearest free spot (clear of the block and the walls).
    ///
    /// Use [`try_reset_to`](PushTEnv::try_reset_to) to get an error instead.
    pub fn reset_to(&mut self, block: Pose, pusher: [f32; 2]) -> Obs {
        let (block, pusher) = clamp_start(block, pusher);
        self.start(block, pusher)
    }

    /// Starts an episode from an explicit start state, or says why it is not a valid one
    /// (non-finite, outside the walls, or pusher overlapping the block). The env is left
    /// unchanged on error.
    pub fn try_reset_to(&mut self, block: Pose, pusher: [f32; 2]) -> Result<Obs, ResetError> {
        validate_start(block, pusher)?;
        Ok(self.start(block, pusher))
    }

    fn start(&mut self, block: Pose, pusher: [f32; 2]) -> Obs {
        self.scene = Scene::new(block, pusher);
        self.steps = 0;
        self.streak = 0;
        self.success = false;
        self.obs()
    }

    /// Applies `action` (the pusher's target velocity in m/s; NaN read as 0, then clipped to
    /// `[-1, 1]` per axis) for one control step.
    pub fn step(&mut self, action: Action) -> Step {
        let cmd = clip_action(action);
        for _ in 0..PHYSICS_STEPS_PER_CONTROL {
            self.scene.physics_step(cmd);
        }
        self.steps += 1;

        let (pos_err, ang_err) = self.errors();
        if pos_err < POS_TOL && ang_err < ANG_TOL {
            self.streak += 1;
        } else {
            self.streak = 0;
        }
        let mut reward = -0.5 * (pos_err / 0.5 + ang_err / PI);
        if !self.success && self.streak >= SUCCESS_HOLD_STEPS {
            self.success = true;
            reward += SUCCESS_BONUS;
        }
        Step {
            obs: self.obs(),
            reward,
            done: self.success || self.steps >= MAX_STEPS,
            success: self.success,
            pos_err,
            ang_err,
        }
    }

    /// The current observation (see the crate docs for the layout).
    pub fn obs(&self) -> Obs {
        let b = self.scene.block_pose();
        let (s, c) = self.scene.block_sin_cos();
        let p = self.scene.pusher_pos();
        let (gs, gc) = geom::sin_cos(GOAL.yaw);
        [p[0], p[1], b.x, b.y, s, c, GOAL.x, GOAL.y, gs, gc]
    }

    /// The block's pose: its origin (the bar's centre) and yaw wrapped to `[-pi, pi)`.
    pub fn block_pose(&self) -> Pose {
        self.scene.block_pose()
    }

    /// The pusher's centre.
    pub fn pusher_pos(&self) -> [f32; 2] {
        self.scene.pusher_pos()
    }

    /// The block's velocity: the linear velocity of its centre of mass (m/s) and its yaw
    /// rate (rad/s).
    pub fn block_velocity(&self) -> ([f32; 2], f32) {
        self.scene.block_velocity()
    }

    /// Control steps since the last reset.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Whether success has latched in this episode.
    pub fn is_success(&self) -> bool {
        self.success
    }

    /// Position error (m, block origin to goal) and absolute wrapped yaw error (rad).
    pub fn errors(&self) -> (f32, f32) {
        errors(self.scene.block_pose())
    }
}

/// Position error (m) and absolute wrapped yaw error (rad) of a block pose from the goal.
pub fn errors(block: Pose) -> (f32, f32) {
    let dx = block.x - GOAL.x;
    let dy = block.y - GOAL.y;
    let pos_err = (dx * dx + dy * dy).sqrt();
    let ang_err = libm::fabsf(geom::wrap_angle(block.yaw - GOAL.yaw));
    (pos_err, ang_err)
}

/// NaN becomes 0, everything else is clipped to `[-MAX_ACTION, MAX_ACTION]`.
pub fn clip_action(action: Action) -> [f32; 2] {
    action.map(|a| if a.is_nan() { 0.0 } else { a.clamp(-MAX_ACTION, MAX_ACTION) })
}

/// A random stream of an episode's own, for choices made alongside the environment (a
/// learner's coin flips, say): derived from the start seed, so the same seed always gives the
/// same numbers whichever thread runs the episode, but scrambled first (splitmix64), so it is
/// not the stream `reset(seed)` draws the start state from.
pub fn side_stream(seed: u64) -> Pcg64 {
    let mut z = seed ^ 0x9e37_79b9_7f4a_7c15;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    Pcg64::seed_from_u64(z ^ (z >> 31))
}

/// The start state `reset(seed)` uses.
pub fn sample_start(seed: u64) -> (Pose, [f32; 2]) {
    let mut rng = Pcg64::seed_from_u64(seed);
    // Uniform by area in the annulus: the radius goes as the square root.
    let r2 = rng.gen_range(SPAWN_R_MIN * SPAWN_R_MIN..SPAWN_R_MAX * SPAWN_R_MAX);
    let r = r2.sqrt();
    let theta = rng.gen_range(-PI..PI);
    let yaw = rng.gen_range(-PI..PI);
    let (s, c) = geom::sin_cos(theta);
    let block = Pose { x: GOAL.x + r * c, y: GOAL.y + r * s, yaw };
    loop {
        let p = [
            rng.gen_range(-PUSHER_SPAWN_HALF..PUSHER_SPAWN_HALF),
            rng.gen_range(-PUSHER_SPAWN_HALF..PUSHER_SPAWN_HALF),
        ];
        let dx = p[0] - block.x;
        let dy = p[1] - block.y;
        if dx * dx + dy * dy >= PUSHER_SPAWN_CLEARANCE * PUSHER_SPAWN_CLEARANCE {
            return (block, p);
        }
    }
}

fn validate_start(block: Pose, pusher: [f32; 2]) -> Result<(), ResetError> {
    let finite = [block.x, block.y, block.yaw, pusher[0], pusher[1]].iter().all(|v| v.is_finite());
    if !finite {
        return Err(ResetError::NotFinite { block, pusher });
    }
    let shift = geom::block_wall_excess(block);
    if shift != [0.0, 0.0] {
        return Err(ResetError::BlockOutsideWalls { block, shift });
    }
    let lim = WALL_INNER - PUSHER_RADIUS;
    if pusher.iter().any(|v| v.abs() > lim) {
        return Err(ResetError::PusherOutsideWalls { pusher });
    }
    let distance = geom::distance_to_block(block, pusher);
    if distance < PUSHER_RADIUS {
        return Err(ResetError::Overlap { pusher, distance });
    }
    Ok(())
}

fn finite_or_zero(v: f32) -> f32 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

/// The clamping [`PushTEnv::reset_to`] documents.
fn clamp_start(block: Pose, pusher: [f32; 2]) -> (Pose, [f32; 2]) {
    let mut block = Pose {
        x: finite_or_zero(block.x),
        y: finite_or_zero(block.y),
        yaw: finite_or_zero(block.yaw),
    };
    // Bring far-away poses near the walls first so one shift suffices.
    block.x = block.x.clamp(-WALL_INNER, WALL_INNER);
    block.y = block.y.clamp(-WALL_INNER, WALL_INNER);
    let shift = geom::block_wall_excess(block);
    block.x += shift[0];
    block.y += shift[1];

    let lim = WALL_INNER - PUSHER_RADIUS;
    let pusher = pusher.map(|v| finite_or_zero(v).clamp(-lim, lim));
    if geom::distance_to_block(block, pusher) >= PUSHER_RADIUS {
        return (block, pusher);
    }
    // The nearest free spot: search rings of growing radius around the asked-for point,
    // 64 directions each; the T is at most 0.21 m long, so a free spot is always found.
    let margin = 0.002;
    for ring in 1..=200 {
        let r = ring as f32 * 0.002;
        let mut best: Option<([f32; 2], f32)> = None;
        for k in 0..64 {
            let (s, c) = geom::sin_cos(k as f32 * (2.0 * PI / 64.0));
            let p = [pusher[0] + r * c, pusher[1] + r * s];
            if p[0].abs() > lim || p[1].abs() > lim {
                continue;
            }
            let d = geom::distance_to_block(block, p);
            if d >= PUSHER_RADIUS + margin && best.is_none_or(|(_, bd)| d < bd) {
                best = Some((p, d));
            }
        }
        if let Some((p, _)) = best {
            return (block, p);
        }
    }
    // Not reached for any block inside the walls; kept so no input can panic: the corner
    // of the workspace farthest from the block is always free.
    let corner = [-lim.copysign(block.x), -lim.copysign(block.y)];
    (block, corner)
}
