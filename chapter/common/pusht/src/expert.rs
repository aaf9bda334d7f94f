//! The scripted expert: a deterministic two-phase pushing controller that acts from the
//! observation alone.
//!
//! Every control step it re-plans from the observation:
//!
//! - **Choose a stroke.** Far from the goal (position error above [`FAR_DIST`]) it pushes
//!   the block's centre of friction (the bar's centre, where the block's axes are) straight
//!   toward the goal, with the push line shifted sideways in proportion to the yaw error so
//!   the translation also turns the block the right way. Close to the goal it pushes
//!   perpendicular to the bar near one of its tips, which spins the block about the bar's
//!   centre. Inside 90% of both tolerances it holds still. When the block lies against a
//!   wall so that no push at the goal can be staged behind it, it picks the push that best
//!   works the block clear (see `plan_unjam`).
//! - **APPROACH**: go to a staging point a few centimetres behind the stroke's contact point,
//!   going around a safety circle about the block's centre of mass when the straight way is
//!   blocked (counter-clockwise unless a wall shuts that way: always the same way round, so
//!   that nearly equal states never get opposite commands), and never commanding the pusher
//!   into a wall. A pusher touching the block slides along its surface, counter-clockwise,
//!   instead of backing off it (backing off is the opposite of the push next to it, and a
//!   clone averages the two into resting against the block). Turns push the bar's flat top,
//!   not its underside by the stem, unless the goal lies on the stem's side: from below,
//!   the pusher ends up in the notch between bar and stem, where strokes end and begin in
//!   nearly the same state.
//! - **PUSH** when the pusher is on the push's line just behind its contact point, or
//!   already touching the block within a few centimetres of that line: move along the line
//!   at a speed matched to the distance (or angle) still to go, with a proportional
//!   correction back onto the line.
//!
//! It has no memory: the action is a function of the observation alone (a policy
//! `pi*(s)`), so the same observation always gets the same label, whoever asks and when,
//! which is what DAgger's relabelling assumes. What a stroke memory would carry (that a push
//! is under way) is read off the state instead: a pusher touching the block on the push's
//! line is pushing, and one pressing a tip the right way is turning.

use core::f32::consts::{FRAC_PI_2, PI};

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rapier2d::na::Vector2;

use crate::env::{clip_action, CONTROL_DT};
use crate::geom::{self, BAR_HALF, BLOCK_COM, PUSHER_RADIUS, STEM_CENTER, STEM_HALF, WALL_INNER};
use crate::{Action, Obs, ANG_TOL, POS_TOL};

/// Above this position error (m) the expert translates the block toward the goal.
pub const FAR_DIST: f32 = 0.045;
/// The expert holds still once both errors are below these (m, rad), a margin inside the
/// tolerances.
const HOLD_POS: f32 = 0.9 * POS_TOL;
const HOLD_YAW: f32 = 0.9 * ANG_TOL;
/// A pusher this close (m) to the block's surface, beyond its radius, touches it.
const CONTACT_TOL: f32 = 0.004;
/// A pusher touching the block this far (m) off the push's line still pushes.
const PRESS_DRIFT: f32 = 0.015;
/// A turn under way goes on down to this yaw error (rad)...
const TURN_DONE: f32 = 0.04;
/// ...and while the block is within this distance (m) of the goal.
const TURN_REACH: f32 = 1.6 * FAR_DIST;
/// Fastest commanded approach speed (m/s).
const V_APPROACH: f32 = 0.9;
/// Fastest commanded translating push (m/s).
const V_PUSH_FAR: f32 = 0.4;
/// Fastest commanded push close to the goal (m/s).
const V_PUSH_CLOSE: f32 = 0.3;
/// Slowest commanded translating push (m/s), and turning push. Well above the 0.06 m/s
/// below which a pusher stalls against the block's dry friction: a network imitating these
/// labels tends to answer a little slower than the expert, and near that threshold its
/// slower push would leave block and pusher at rest for good.
const V_PUSH_MIN: f32 = 0.14;
const V_TURN_MIN: f32 = 0.1;
/// A turn pushes the bar from the stem's side only when the goal lies at least this far
/// (m) beyond the bar's centre on that side (see [`below_allowed`]).
const BELOW_GOAL_Y: f32 = 0.025;
/// Radius of the safety circle about the block's centre of mass (m).
const SAFETY_RADIUS: f32 = 0.11;
/// Speed (m/s) of a pusher sliding along the block's surface to leave it.
const SLIDE_SPEED: f32 = 0.2;
/// The gap (m) a sliding pusher keeps from the block's surface, and the fastest (m/s) it
/// moves out to keep it.
const SLIDE_GAP: f32 = 0.003;
const SLIDE_OUT_MAX: f32 = 0.05;
/// How far behind the contact the approach stops (m).
const STANDOFF: f32 = 0.025;
/// Sideways shift of the translating push line per radian of yaw error (m/rad).
const STEER_GAIN: f32 = 0.006;
/// Largest sideways shift of the translating push line (m).
const STEER_MAX: f32 = 0.012;
/// Distance from the bar's centre to the rotating pushes' contact line (m).
const TIP_LEVER: f32 = 0.045;
/// The pusher is at the staging point when within this distance (m).
const ARRIVE_TOL: f32 = 0.008;
/// Keep the pusher's centre this far inside the walls' inner faces (m).
const WALL_MARGIN: f32 = PUSHER_RADIUS + 0.008;
/// Slack (m) for rounding when a distance to the block vouches for nearby points (a
/// distance changes no faster than the point moves): far above f32's rounding here.
const LIPSCHITZ_MARGIN: f32 = 1e-4;
/// Block axis friction (N) and damping (N·s/m), plus pusher damping: the quasi-static model
/// the push speed is matched with (`force = 20 · (u − v)` must beat `1.2 + 4.5 v`).
const BLOCK_FRICTION: f32 = 1.2;
const PUSH_RESISTANCE: f32 = 4.5;
const PUSHER_KV: f32 = 20.0;

/// A point or a direction in the plane (m, or a unit vector).
type Vec2 = Vector2<f32>;

/// `v` turned by the rotation whose sine and cosine are given.
fn rotate(v: Vec2, sin: f32, cos: f32) -> Vec2 {
    Vec2::new(cos * v.x - sin * v.y, sin * v.x + cos * v.y)
}

/// `v` turned a quarter turn counter-clockwise.
fn perp(v: Vec2) -> Vec2 {
    Vec2::new(-v.y, v.x)
}

/// What a push does.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// Push through the centre of friction toward the goal.
    Translate,
    /// Push near a bar tip to spin the block; `+1` turns counter-clockwise, `-1` clockwise.
    Rotate(i8),
}

/// A planned push: where the pusher's centre touches the block, and which way it moves.
#[derive(Clone, Copy, Debug)]
struct Plan {
    kind: Kind,
    /// Pusher centre at first contact (world).
    contact: Vec2,
    /// Unit push direction (world).
    dir: Vec2,
    /// A push used while walls leave no room behind the block for a straight push at the
    /// goal: it works the block clear rather than toward the goal.
    unjam: bool,
    /// How far behind the contact the approach stops (m): [`STANDOFF`], or less where a
    /// wall leaves less room.
    standoff: f32,
}

impl Plan {
    /// Where the approach stops: `standoff` behind the contact.
    fn staging(&self) -> Vec2 {
        self.contact - self.dir * self.standoff
    }
}

/// What the last action was chosen to do. Only reported ([`Expert::phase`]), never read
/// back: the next action does not depend on it.
#[derive(Clone, Copy, Debug)]
enum Phase {
    Hold,
    Approach,
    Push,
}

/// The state the expert reads from an observation.
#[derive(Clone, Copy, Debug)]
struct View {
    pusher: Vec2,
    /// The block's origin (the bar's centre) and the goal's.
    block: Vec2,
    goal: Vec2,
    /// Sine and cosine of the block's yaw, as observed.
    sin: f32,
    cos: f32,
    pos_err: f32,
    /// Wrapped yaw error, block minus goal.
    yaw_err: f32,
}

impl View {
    fn from_obs(obs: &Obs) -> Option<View> {
        if obs.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let norm = Vec2::new(obs[4], obs[5]).norm();
        if norm < 1e-6 {
            return None;
        }
        let (sin, cos) = (obs[4] / norm, obs[5] / norm);
        let yaw = libm::atan2f(sin, cos);
        let goal_yaw = libm::atan2f(obs[8], obs[9]);
        let (block, goal) = (Vec2::new(obs[2], obs[3]), Vec2::new(obs[6], obs[7]));
        Some(View {
            pusher: Vec2::new(obs[0], obs[1]),
            block,
            goal,
            sin,
            cos,
            pos_err: (goal - block).norm(),
            yaw_err: geom::wrap_angle(yaw - goal_yaw),
        })
    }

    /// A direction of the block's frame, in the world.
    fn world_dir(&self, v: Vec2) -> Vec2 {
        rotate(v, self.sin, self.cos)
    }

    /// A point of the block's frame, in the world.
    fn world_point(&self, p: Vec2) -> Vec2 {
        self.block + self.world_dir(p)
    }

    /// A world point, in the block's frame.
    fn local_point(&self, p: Vec2) -> Vec2 {
        rotate(p - self.block, -self.sin, self.cos)
    }

    /// A world direction, in the block's frame.
    fn local_dir(&self, d: Vec2) -> Vec2 {
        rotate(d, -self.sin, self.cos)
    }

    fn com(&self) -> Vec2 {
        self.world_point(BLOCK_COM.into())
    }

    /// Distance from a world point to the block's surface.
    fn clearance(&self, p: Vec2) -> f32 {
        local_distance(self.local_point(p))
    }
}

/// The scripted expert. See the module docs for how it decides.
#[derive(Clone, Debug)]
pub struct Expert {
    phase: Phase,
    noise_std: f32,
    rng: Pcg64,
}

impl Default for Expert {
    fn default() -> Self {
        Expert::new()
    }
}

impl Expert {
    /// An expert without action noise.
    pub fn new() -> Expert {
        Expert::with_noise(0.0, 0)
    }

    /// An expert whose actions get independent Gaussian noise of standard deviation `std`
    /// (m/s) per axis, drawn from its own `Pcg64` seeded with `seed`. The noisy action is
    /// clipped to the action range like any other.
    pub fn with_noise(std: f32, seed: u64) -> Expert {
        Expert {
            phase: Phase::Hold,
            noise_std: if std.is_finite() { std.max(0.0) } else { 0.0 },
            rng: Pcg64::seed_from_u64(seed),
        }
    }

    /// What the last action was chosen to do: `"hold"` (holding still), `"approach"` or
    /// `"push"`. A report only: the expert's actions never depend on it.
    pub fn phase(&self) -> &'static str {
        match self.phase {
            Phase::Hold => "hold",
            Phase::Approach => "approach",
            Phase::Push => "push",
        }
    }

    /// Starts an episode. The clean action depends on the observation alone, so this only
    /// clears the reported phase. (The noise stream goes on: build a new expert with the
    /// same seed to replay the same noise.)
    pub fn reset(&mut self) {
        self.phase = Phase::Hold;
    }

    /// The action for this observation (the pusher's target velocity, m/s).
    ///
    /// A non-finite observation gets the action `[0, 0]` (plus noise).
    pub fn act(&mut self, obs: &Obs) -> Action {
        let (clean, phase) = match View::from_obs(obs) {
            Some(view) => decide(&view),
            None => (Vec2::zeros(), Phase::Hold),
        };
        self.phase = phase;
        if self.noise_std > 0.0 {
            let n = Vec2::new(self.gaussian(), self.gaussian());
            clip_action((clean + n * self.noise_std).into())
        } else {
            clean.into()
        }
    }

    /// A standard normal draw (Box–Muller, through `libm`).
    fn gaussian(&mut self) -> f32 {
        // u1 in (0, 1] so the logarithm is finite.
        let u1: f32 = 1.0 - self.rng.gen::<f32>();
        let u2: f32 = self.rng.gen::<f32>();
        libm::sqrtf(-2.0 * libm::logf(u1)) * libm::cosf(2.0 * PI * u2)
    }
}

/// The action range's clip, for a velocity.
fn clip(a: Vec2) -> Vec2 {
    clip_action(a.into()).into()
}

/// The expert's decision, from the view alone: hold inside the tolerances; otherwise plan
/// the push the state calls for, and push if the pusher is on it, else approach it.
fn decide(v: &View) -> (Vec2, Phase) {
    if v.pos_err < HOLD_POS && v.yaw_err.abs() < HOLD_YAW {
        return (Vec2::zeros(), Phase::Hold);
    }
    let kind = wanted_kind(v);
    // No reachable push of that kind (block jammed against walls): try the other.
    let other = match kind {
        Kind::Translate => Kind::Rotate(if v.yaw_err > 0.0 { -1 } else { 1 }),
        Kind::Rotate(_) => Kind::Translate,
    };
    let Some(plan) = plan_stroke(v, kind).or_else(|| plan_stroke(v, other)) else {
        return (Vec2::zeros(), Phase::Hold);
    };
    let margin = wall_margin_for(plan.staging());
    let w = if pressing(v, &plan) { 1.0 } else { start_weight(v, &plan) };
    if w >= 1.0 {
        return (guard_walls(v.pusher, push_action(v, &plan), margin), Phase::Push);
    }
    let approach = approach_action(v, &plan);
    if w <= 0.0 {
        return (approach, Phase::Approach);
    }
    // On the edge of the push's start: hand over gradually, so that a millimetre more or
    // less does not switch the command from one to the other.
    let push = guard_walls(v.pusher, push_action(v, &plan), margin);
    let a = push * w + approach * (1.0 - w);
    (clip(a), if w >= 0.5 { Phase::Push } else { Phase::Approach })
}

/// Which kind of push the state calls for. Far from the goal, translate. Near it, turn while
/// the yaw is out of tolerance; a pusher already pressing a tip the right way keeps turning
/// down to [`TURN_DONE`], and from up to [`TURN_REACH`] away, as a turn under way would:
/// where the pusher is says what it is doing, so no memory of it is needed.
fn wanted_kind(v: &View) -> Kind {
    let turn = if v.yaw_err > 0.0 { -1 } else { 1 };
    let turning = pressing_tip(v, turn);
    let (reach, done) = if turning { (TURN_REACH, TURN_DONE) } else { (FAR_DIST, HOLD_YAW) };
    if v.pos_err <= reach && v.yaw_err.abs() > done {
        Kind::Rotate(turn)
    } else {
        Kind::Translate
    }
}

/// Whether the pusher touches the bar near a tip, on the side from which a push turns the
/// block `turn` (see [`plan_rotate`]).
fn pressing_tip(v: &View, turn: i8) -> bool {
    let l = v.local_point(v.pusher);
    let tip: i8 = if l.x > 0.0 { 1 } else { -1 };
    let push_y = f32::from(turn) * f32::from(tip);
    if push_y > 0.0 && !below_allowed(v) {
        return false;
    }
    // Against the bar's face on that side (not the stem's), between the stem and the tip.
    let gap = -push_y * l.y - BAR_HALF[1];
    let on_face = gap > 0.0 && gap < PUSHER_RADIUS + CONTACT_TOL;
    on_face && l.x.abs() > STEM_HALF[0] + PUSHER_RADIUS && l.x.abs() < BAR_HALF[0] + 0.005
}

/// Whether a turn may push the bar from below, from the stem's side: only when that push
/// also carries the block toward the goal. Otherwise turns push from the bar's flat top.
/// Pushed from below, the bar slides over the pusher into the notch between bar and stem,
/// where one stroke ends and the next begins in nearly the same state: their labels
/// average out in a clone, which then rests in the notch.
fn below_allowed(v: &View) -> bool {
    v.local_point(v.goal).y > BELOW_GOAL_Y
}

/// Plans a push of `kind`. A turn uses the tip the pusher reaches soonest (with a bonus for
/// a push that also moves the block toward the goal). `None` when no push of this kind can
/// be staged inside the walls.
fn plan_stroke(v: &View, kind: Kind) -> Option<Plan> {
    match kind {
        Kind::Translate => plan_translate(v),
        Kind::Rotate(turn) => {
            let mut best: Option<(Plan, f32)> = None;
            for t in [1, -1] {
                if f32::from(turn) * f32::from(t) > 0.0 && !below_allowed(v) {
                    continue;
                }
                let Some(plan) = plan_rotate(v, turn, t) else {
                    continue;
                };
                let staging = plan.staging();
                let cost = (staging - v.pusher).norm()
                    + path_detour(v, staging)
                    + 0.5 * plan.dir.dot(&(v.block - v.goal));
                if best.is_none_or(|(_, c)| cost < c) {
                    best = Some((plan, cost));
                }
            }
            best.map(|(p, _)| p)
        }
    }
}

/// A translating stroke: through the bar's centre toward the goal, shifted sideways by the
/// yaw error. When the block is against a wall and the pusher cannot get behind it, the
/// best push that works it clear (see [`plan_unjam`]).
fn plan_translate(v: &View) -> Option<Plan> {
    translate_to_goal(v).or_else(|| plan_unjam(v))
}

/// The translating stroke straight at the goal, if it can be staged inside the walls.
fn translate_to_goal(v: &View) -> Option<Plan> {
    let dir = goal_dir(v)?;
    let shift = (STEER_GAIN * v.yaw_err).clamp(-STEER_MAX, STEER_MAX);
    let through = v.block + perp(dir) * shift;
    let contact = contact_on_line(v, through, dir)?;
    let plan = Plan { kind: Kind::Translate, contact, dir, unjam: false, standoff: STANDOFF };
    inside_walls(plan.staging(), WALL_MARGIN).then_some(plan)
}

/// Unit vector from the block's origin to the goal.
fn goal_dir(v: &View) -> Option<Vec2> {
    let to_goal = v.goal - v.block;
    let n = to_goal.norm();
    (n > 1e-6).then(|| to_goal / n)
}

/// Pushes for a block the pusher cannot get behind (it lies against a wall). Candidates,
/// each staged as far back as the walls allow: pushes through the bar's centre up to
/// 1 rad off the goal direction; lever pushes on the stem's end and the bar's tips, which
/// swing the block about its wall contact and so lift it off the wall; and slides along the
/// wall. The one whose direction best agrees with the goal direction wins (through-centre
/// pushes first, slides last on a tie, and one the pusher already presses well ahead);
/// pushes toward the wall are never chosen.
fn plan_unjam(v: &View) -> Option<Plan> {
    let base = goal_dir(v)?;
    let turned = |off: f32| {
        let (s, c) = geom::sin_cos(off);
        rotate(base, s, c)
    };
    // (point on the line, direction, preference bonus)
    let mut lines = [(Vec2::zeros(), Vec2::zeros(), 0.0f32); 12];
    for (i, off) in [0.5f32, -0.5, 1.0, -1.0].into_iter().enumerate() {
        lines[i] = (v.block, turned(off), 0.2);
    }
    let levers = [
        ([0.0, -0.09], [1.0, 0.0]),
        ([0.0, -0.09], [-1.0, 0.0]),
        ([TIP_LEVER, 0.0], [0.0, 1.0]),
        ([TIP_LEVER, 0.0], [0.0, -1.0]),
        ([-TIP_LEVER, 0.0], [0.0, 1.0]),
        ([-TIP_LEVER, 0.0], [0.0, -1.0]),
    ];
    for (i, (p, d)) in levers.into_iter().enumerate() {
        lines[4 + i] = (v.world_point(p.into()), v.world_dir(d.into()), 0.1);
    }
    for (i, off) in [FRAC_PI_2, -FRAC_PI_2].into_iter().enumerate() {
        lines[10 + i] = (v.block, turned(off), 0.0);
    }
    let mut best: Option<(Plan, f32)> = None;
    for (through, dir, bonus) in lines {
        let along = dir.dot(&base);
        if along < -0.2 {
            continue;
        }
        let Some(contact) = contact_on_line(v, through, dir) else {
            continue;
        };
        // The largest standoff (down to 4 mm) whose staging point fits inside the walls.
        let fits = |d: &f32| inside_walls(contact - dir * *d, PUSHER_RADIUS + 0.004);
        let Some(standoff) = [STANDOFF, 0.015, 0.008, 0.004].into_iter().find(fits) else {
            continue;
        };
        let plan = Plan { kind: Kind::Translate, contact, dir, unjam: true, standoff };
        // A push the pusher is already pressing goes on: what keeps a lever push going
        // until the block is clear, read off the state.
        let pressed = if pressing(v, &plan) { 0.5 } else { 0.0 };
        let score = along + bonus + pressed;
        if best.is_none_or(|(_, b)| score > b) {
            best = Some((plan, score));
        }
    }
    best.map(|(p, _)| p)
}

/// A rotating stroke on one tip (`tip` = +1 right, -1 left) turning the block `turn`
/// (+1 counter-clockwise).
fn plan_rotate(v: &View, turn: i8, tip: i8) -> Option<Plan> {
    // Torque about the bar's centre = x_contact · F_y (local): to turn counter-clockwise at
    // the right tip push +y (from below the bar), at the left tip push −y (from above).
    let x = f32::from(tip) * TIP_LEVER;
    let push_y = f32::from(turn) * f32::from(tip);
    let dir = v.world_dir(Vec2::new(0.0, push_y));
    let through = v.world_point(Vec2::new(x, 0.0));
    let contact = contact_on_line(v, through, dir)?;
    let plan = Plan { kind: Kind::Rotate(turn), contact, dir, unjam: false, standoff: STANDOFF };
    inside_walls(plan.staging(), WALL_MARGIN).then_some(plan)
}

/// The pusher's centre when, moving along `dir` on the line through `through`, it first
/// touches the block. `None` if that line misses the block.
fn contact_on_line(v: &View, through: Vec2, dir: Vec2) -> Option<Vec2> {
    // March from well behind the block toward it, in the block's frame.
    let (o, d) = (v.local_point(through), v.local_dir(dir));
    let start = 0.2f32;
    let step = 0.002f32;
    let at = |t: f32| o + d * t;
    let touches = |t: f32| local_distance(at(t)) <= PUSHER_RADIUS;
    let mut t = -start;
    let first = local_distance(at(t));
    if first <= PUSHER_RADIUS {
        return None;
    }
    // The distance to the block changes no faster than the point moves, so a point less
    // than `free` along the line from `from` cannot touch: it is skipped unasked, which
    // finds the same first touching step as asking at every one.
    let (mut from, mut free) = (t, first - PUSHER_RADIUS - LIPSCHITZ_MARGIN);
    while t < start {
        let next = t + step;
        if next - from < free {
            t = next;
            continue;
        }
        let dist = local_distance(at(next));
        (from, free) = (next, dist - PUSHER_RADIUS - LIPSCHITZ_MARGIN);
        if dist <= PUSHER_RADIUS {
            // Bisect between t (free) and next (touching).
            let (mut lo, mut hi) = (t, next);
            for _ in 0..12 {
                let mid = 0.5 * (lo + hi);
                if touches(mid) {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return Some(v.world_point(at(lo)));
        }
        t = next;
    }
    None
}

/// How far the pusher is into the push's start: 1 on the line (within [`ARRIVE_TOL`])
/// behind the contact and close enough, falling linearly to 0 one more [`ARRIVE_TOL`] off
/// the line or further back.
fn start_weight(v: &View, plan: &Plan) -> f32 {
    let rel = v.pusher - plan.contact;
    let along = rel.dot(&plan.dir); // negative behind the contact
    let lateral = rel.dot(&perp(plan.dir)).abs();
    if along >= 0.004 {
        return 0.0;
    }
    let on_line = (2.0 - lateral / ARRIVE_TOL).clamp(0.0, 1.0);
    let close = ((along + plan.standoff) / ARRIVE_TOL + 2.0).clamp(0.0, 1.0);
    on_line * close
}

/// The pusher touches the block on the push's line (within [`PRESS_DRIFT`] of it), with
/// the block ahead: it is pushing, and goes on pushing while the state still calls for this
/// push. (Touching is part of the state: this is what a stroke under way would do, without
/// remembering one.)
fn pressing(v: &View, plan: &Plan) -> bool {
    let rel = v.pusher - plan.contact;
    let ahead = (v.com() - v.pusher).dot(&plan.dir) > 0.0;
    v.clearance(v.pusher) < PUSHER_RADIUS + CONTACT_TOL
        && rel.dot(&perp(plan.dir)).abs() < PRESS_DRIFT
        && rel.dot(&plan.dir).abs() < 0.03
        && ahead
}

/// The command that pushes along the stroke.
fn push_action(v: &View, plan: &Plan) -> Vec2 {
    let side = perp(plan.dir);
    let lateral = (v.pusher - plan.contact).dot(&side);
    // Gap still to close before touching the block (0 once in contact).
    let gap = (v.clearance(v.pusher) - PUSHER_RADIUS).max(0.0);
    let speed = match plan.kind {
        Kind::Translate if plan.unjam => V_PUSH_CLOSE,
        Kind::Translate => {
            let remaining = (v.goal - v.block).dot(&plan.dir).max(0.0);
            // Command that moves the block `0.7 · remaining` in one control step.
            let block_speed = 0.7 * remaining / CONTROL_DT;
            let u = (PUSH_RESISTANCE * block_speed + BLOCK_FRICTION) / PUSHER_KV;
            let cap = if v.pos_err > FAR_DIST { V_PUSH_FAR } else { V_PUSH_CLOSE };
            (u + gap / CONTROL_DT).clamp(V_PUSH_MIN, cap)
        }
        Kind::Rotate(_) => {
            let lever = v.local_point(v.pusher).x.abs().max(0.02);
            let u = 0.6 * lever * v.yaw_err.abs() / CONTROL_DT;
            (u + gap / CONTROL_DT).clamp(V_TURN_MIN, V_PUSH_CLOSE)
        }
    };
    let correction = -0.5 * lateral / CONTROL_DT;
    plan.dir * speed + side * correction
}

/// Extra path length when the straight way to `target` is blocked by the block.
fn path_detour(v: &View, target: Vec2) -> f32 {
    if segment_clear(v, v.pusher, target) {
        0.0
    } else {
        SAFETY_RADIUS
    }
}

/// Whether a pusher moving straight from `a` to `b` stays clear of the block (by 4 mm, or
/// by as much as `b` itself is clear when that is less: a staging point a wall crowds may
/// lie closer).
fn segment_clear(v: &View, a: Vec2, b: Vec2) -> bool {
    let need = (PUSHER_RADIUS + 0.004).min(v.clearance(b) - 0.0005);
    let n = 24;
    let gap = (b - a).norm() / n as f32;
    // A sample whose clearance exceeds `need` by more than its distance from the last one
    // asked is clear too (clearance changes no faster than the point moves): skipped.
    let mut spare = f32::NEG_INFINITY;
    for i in 0..=n {
        if spare > gap {
            spare -= gap;
            continue;
        }
        let t = i as f32 / n as f32;
        let c = v.clearance(a + (b - a) * t);
        if c < need {
            return false;
        }
        spare = c - need - LIPSCHITZ_MARGIN;
    }
    true
}

/// The command that brings the pusher to the stroke's staging point.
fn approach_action(v: &View, plan: &Plan) -> Vec2 {
    let staging = plan.staging();
    let p = v.pusher;
    // Keep off the walls, but let the pusher reach a staging point a wall crowds.
    let margin = wall_margin_for(staging);

    // Touching (or nearly) the block: slide along its surface, counter-clockwise, keeping a
    // few millimetres off it, until the surface falls away and the way is clear. Backing
    // straight off would be the opposite of the push a millimetre away on the push's line,
    // and sliding toward the staging point flips direction where the staging point is
    // straight behind: a network imitating either averages the labels into resting against
    // the block. A slide is square to any push into the surface and always the same way
    // round, so what survives the average still moves. Only where a wall shuts the
    // counter-clockwise way does it slide the other way. A block against a wall, though, is
    // left by backing off (see `back_off`): sliding between block and wall drags the block.
    let clearance = v.clearance(p);
    if clearance < PUSHER_RADIUS + 0.006 && plan.unjam {
        return back_off(v, staging);
    }
    if clearance < PUSHER_RADIUS + 0.006 {
        let n = surface_normal(v, p);
        let gap = clearance - PUSHER_RADIUS;
        let out = (0.5 * (SLIDE_GAP - gap) / CONTROL_DT).clamp(0.0, SLIDE_OUT_MAX);
        let slide = |t: Vec2| guard_walls(p, n * out + t * SLIDE_SPEED, PUSHER_RADIUS + 0.001);
        let ccw = slide(perp(n));
        if ccw.dot(&perp(n)) > 0.5 * SLIDE_SPEED {
            return ccw;
        }
        return slide(-perp(n));
    }

    if segment_clear(v, p, staging) {
        return guard_walls(p, toward(p, staging, V_APPROACH), margin);
    }

    // Blocked: go around the safety circle toward where the stroke's line enters it.
    let c = v.com();
    let entry = line_circle_entry(plan, c, SAFETY_RADIUS).unwrap_or(staging);
    let angle = |q: Vec2| libm::atan2f(q.y - c.y, q.x - c.x);
    let (ap, ae) = (angle(p), angle(entry));
    let mut delta = geom::wrap_angle(ae - ap);
    // Counter-clockwise, even when clockwise is shorter. Taking the short way flips the
    // direction where both ways are equal, opposite the entry point: two nearly equal
    // states get opposite commands there, and a network imitating the expert averages
    // them into standing still. One way round has no such flip.
    if delta < 0.0 && arc_passable(v, c, ap, delta + 2.0 * PI) {
        delta += 2.0 * PI;
    }
    // The way round may be shut where the block touches a wall: then go the other way.
    if !arc_passable(v, c, ap, delta) {
        let long = delta - (2.0 * PI).copysign(delta);
        if arc_passable(v, c, ap, long) {
            delta = long;
        }
    }
    let step = delta.abs().min(0.6);
    let a = ap + step.copysign(delta);
    // Aim outside the circle far enough that the chord stays outside it.
    let r = SAFETY_RADIUS / libm::cosf(0.5 * step);
    let (s, co) = geom::sin_cos(a);
    let target = Vec2::new(c.x + r * co, c.y + r * s);
    guard_walls(p, toward(p, target, V_APPROACH), margin)
}

/// Leaves a touched block that lies against a wall: back off from the surface and sideways
/// toward the staging point, if need be into the last millimetres before a wall. A pusher
/// pinned between block and wall, which cannot back off, only slides out sideways.
fn back_off(v: &View, staging: Vec2) -> Vec2 {
    let p = v.pusher;
    let n = surface_normal(v, p);
    let mut t = perp(n);
    if t.dot(&(staging - p)) < 0.0 {
        t = -t;
    }
    let back = guard_walls(p, n * 0.2 + t * 0.1, PUSHER_RADIUS + 0.001);
    if back.dot(&n) > 0.05 {
        return back;
    }
    guard_walls(p, t * 0.2, PUSHER_RADIUS + 0.001)
}

/// Whether a pusher can follow the safety circle about `c` from angle `from` through
/// `delta` radians: where the circle runs past a wall the pusher is squeezed inside the
/// walls, and that squeezed path must stay clear of the block.
fn arc_passable(v: &View, c: Vec2, from: f32, delta: f32) -> bool {
    let lim = WALL_INNER - WALL_MARGIN;
    let n = (delta.abs() / 0.1) as usize + 1;
    // Neighbouring samples are at most this far apart (the clamp to the walls only brings
    // them closer): one with spare clearance beyond that vouches for the next.
    let gap = SAFETY_RADIUS * (delta.abs() / n as f32);
    let mut spare = f32::NEG_INFINITY;
    for i in 1..=n {
        if spare > gap {
            spare -= gap;
            continue;
        }
        let a = from + delta * (i as f32 / n as f32);
        let (s, co) = geom::sin_cos(a);
        let p = Vec2::new(
            (c.x + SAFETY_RADIUS * co).clamp(-lim, lim),
            (c.y + SAFETY_RADIUS * s).clamp(-lim, lim),
        );
        let clear = v.clearance(p) - (PUSHER_RADIUS + 0.003);
        if clear < 0.0 {
            return false;
        }
        spare = clear - LIPSCHITZ_MARGIN;
    }
    true
}

/// The wall margin that still lets the pusher reach `target`: [`WALL_MARGIN`], or the
/// target's own distance from the nearest wall when that is smaller.
fn wall_margin_for(target: Vec2) -> f32 {
    let room = WALL_INNER - target.x.abs().max(target.y.abs());
    WALL_MARGIN.min(room - 0.001).max(PUSHER_RADIUS + 0.001)
}

/// Where the stroke's line, coming from behind, crosses the circle about `c` of radius `r`.
fn line_circle_entry(plan: &Plan, c: Vec2, r: f32) -> Option<Vec2> {
    // Points contact - t·dir, t ≥ 0; solve |contact - t·dir - c| = r for the largest t.
    let m = plan.contact - c;
    let b = m.dot(&plan.dir);
    let disc = b * b - (m.dot(&m) - r * r);
    if disc < 0.0 {
        return None;
    }
    let t = b + disc.sqrt();
    (t >= 0.0).then(|| plan.contact - plan.dir * t)
}

/// The way out from the block's surface near world point `p`: the outward normal of the
/// nearest face, or, in the notch between bar and stem where both faces are near, the sum
/// of both normals (so the pusher leaves the notch instead of bouncing between its faces).
fn surface_normal(v: &View, p: Vec2) -> Vec2 {
    let l = v.local_point(p);
    let near = local_distance(l) + 0.006;
    let mut n = Vec2::zeros();
    for (c, h) in [([0.0, 0.0], BAR_HALF), (STEM_CENTER, STEM_HALF)] {
        let away = l - nearest_on_box(l, c.into(), h.into());
        let d = away.norm();
        if d <= near && d > 1e-6 {
            n += away / d;
        }
    }
    if n.norm() < 1e-6 {
        // On (or inside) the surface: leave away from the centre of mass.
        n = l - Vec2::from(BLOCK_COM);
    }
    let len = n.norm().max(1e-6);
    v.world_dir(n / len)
}

fn nearest_on_box(p: Vec2, c: Vec2, h: Vec2) -> Vec2 {
    Vec2::new(p.x.clamp(c.x - h.x, c.x + h.x), p.y.clamp(c.y - h.y, c.y + h.y))
}

/// Distance from a block-frame point to the T (0 inside).
fn local_distance(p: Vec2) -> f32 {
    let d1 = (p - nearest_on_box(p, Vec2::zeros(), BAR_HALF.into())).norm();
    let d2 = (p - nearest_on_box(p, STEM_CENTER.into(), STEM_HALF.into())).norm();
    d1.min(d2)
}

/// Velocity that reaches `target` in one control step, capped at `vmax`.
fn toward(p: Vec2, target: Vec2, vmax: f32) -> Vec2 {
    let d = target - p;
    let speed = d.norm() / CONTROL_DT;
    if speed <= vmax {
        d / CONTROL_DT
    } else {
        d * (vmax / speed) / CONTROL_DT
    }
}

/// Cuts the part of a command that would carry the pusher's centre closer than `margin` to a
/// wall within one control step.
fn guard_walls(p: Vec2, a: Vec2, margin: f32) -> Vec2 {
    let lim = WALL_INNER - margin;
    let mut out = a;
    for i in 0..2 {
        let next = p[i] + a[i] * CONTROL_DT;
        if next > lim {
            out[i] = ((lim - p[i]) / CONTROL_DT).min(a[i]).max(-1.0);
        } else if next < -lim {
            out[i] = ((-lim - p[i]) / CONTROL_DT).max(a[i]).min(1.0);
        }
    }
    clip(out)
}

fn inside_walls(p: Vec2, margin: f32) -> bool {
    let lim = WALL_INNER - margin;
    p.x.abs() <= lim && p.y.abs() <= lim
}
