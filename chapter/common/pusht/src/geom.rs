//! The scene's fixed geometry: the T-block's two boxes, the pusher disc, the walls, and the
//! small planar helpers (rotation, angle wrapping, point-to-T distance) that the environment,
//! the expert and the SVG renderer share.
//!
//! All trigonometry goes through `libm`, so the same inputs give the same bits on every
//! platform.

use core::f32::consts::PI;

use crate::Pose;

/// Half-extents (x, y) of the T's bar, centred at the block's origin.
pub const BAR_HALF: [f32; 2] = [0.06, 0.015];
/// Half-extents (x, y) of the T's stem.
pub const STEM_HALF: [f32; 2] = [0.015, 0.045];
/// Centre of the stem in the block frame.
pub const STEM_CENTER: [f32; 2] = [0.0, -0.06];
/// Mass of the bar (kg).
pub const BAR_MASS: f32 = 0.06;
/// Mass of the stem (kg).
pub const STEM_MASS: f32 = 0.045;
/// Centre of mass of the whole T in the block frame (the bar's centre is the origin).
pub const BLOCK_COM: [f32; 2] = [0.0, STEM_CENTER[1] * STEM_MASS / (BAR_MASS + STEM_MASS)];
/// Radius of the pusher disc (m).
pub const PUSHER_RADIUS: f32 = 0.015;
/// The walls' inner faces are at `±WALL_INNER` on both axes (m).
pub const WALL_INNER: f32 = 0.39;
/// Thickness of each wall (m); the walls are centred at `±(WALL_INNER + WALL_THICKNESS / 2)`.
pub const WALL_THICKNESS: f32 = 0.04;
/// The goal pose of the block: the origin, yaw 0.
pub const GOAL: Pose = Pose { x: 0.0, y: 0.0, yaw: 0.0 };

/// The T's outline in the block frame, counter-clockwise, starting at the bar's top-left
/// corner.
pub const T_OUTLINE: [[f32; 2]; 8] = [
    [-BAR_HALF[0], BAR_HALF[1]],
    [-BAR_HALF[0], -BAR_HALF[1]],
    [-STEM_HALF[0], -BAR_HALF[1]],
    [-STEM_HALF[0], STEM_CENTER[1] - STEM_HALF[1]],
    [STEM_HALF[0], STEM_CENTER[1] - STEM_HALF[1]],
    [STEM_HALF[0], -BAR_HALF[1]],
    [BAR_HALF[0], -BAR_HALF[1]],
    [BAR_HALF[0], BAR_HALF[1]],
];

/// Wraps an angle to `[-pi, pi)`. Non-finite input is returned unchanged.
pub fn wrap_angle(a: f32) -> f32 {
    if !a.is_finite() {
        return a;
    }
    let two_pi = 2.0 * PI;
    let mut w = a - two_pi * libm::floorf((a + PI) / two_pi);
    // Rounding can land exactly on +pi (or a hair outside); fold it back.
    if w >= PI {
        w -= two_pi;
    }
    if w < -PI {
        w += two_pi;
    }
    w
}

/// `(sin, cos)` of an angle, through `libm`.
pub fn sin_cos(a: f32) -> (f32, f32) {
    (libm::sinf(a), libm::cosf(a))
}

/// Rotates `v` by the rotation whose sine and cosine are given.
pub fn rotate(v: [f32; 2], sin: f32, cos: f32) -> [f32; 2] {
    [cos * v[0] - sin * v[1], sin * v[0] + cos * v[1]]
}

/// Maps a point from the block frame to the world.
pub fn to_world(pose: Pose, local: [f32; 2]) -> [f32; 2] {
    let (s, c) = sin_cos(pose.yaw);
    let r = rotate(local, s, c);
    [pose.x + r[0], pose.y + r[1]]
}

/// Maps a world point into the block frame.
pub fn to_local(pose: Pose, world: [f32; 2]) -> [f32; 2] {
    let (s, c) = sin_cos(pose.yaw);
    rotate([world[0] - pose.x, world[1] - pose.y], -s, c)
}

/// The T's outline in the world for a block pose.
pub fn t_outline_world(pose: Pose) -> [[f32; 2]; 8] {
    T_OUTLINE.map(|p| to_world(pose, p))
}

/// Distance from a point in the block frame to an axis-aligned box (0 inside).
fn box_distance(p: [f32; 2], center: [f32; 2], half: [f32; 2]) -> f32 {
    let dx = (libm::fabsf(p[0] - center[0]) - half[0]).max(0.0);
    let dy = (libm::fabsf(p[1] - center[1]) - half[1]).max(0.0);
    (dx * dx + dy * dy).sqrt()
}

/// Distance from a world point to the T-block's surface (0 on or inside the block).
pub fn distance_to_block(pose: Pose, point: [f32; 2]) -> f32 {
    let p = to_local(pose, point);
    box_distance(p, [0.0, 0.0], BAR_HALF).min(box_distance(p, STEM_CENTER, STEM_HALF))
}

/// How far the T sticks out past the walls' inner faces, per axis, as the shift that would
/// bring it back inside (`[0, 0]` when it fits).
pub fn block_wall_excess(pose: Pose) -> [f32; 2] {
    let mut shift = [0.0f32; 2];
    for axis in 0..2 {
        let mut lo = f32::INFINITY;
        let mut hi = f32::NEG_INFINITY;
        for p in t_outline_world(pose) {
            lo = lo.min(p[axis]);
            hi = hi.max(p[axis]);
        }
        if hi > WALL_INNER {
            shift[axis] = WALL_INNER - hi;
        } else if lo < -WALL_INNER {
            shift[axis] = -WALL_INNER - lo;
        }
    }
    shift
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_lands_in_half_open_range() {
        for a in [-10.0f32, -PI, -3.0, 0.0, 3.0, PI, 7.0, 100.0] {
            let w = wrap_angle(a);
            assert!((-PI..PI).contains(&w), "wrap({a}) = {w}");
            // Same angle: sine and cosine agree.
            assert!((libm::sinf(w) - libm::sinf(a)).abs() < 1e-4);
            assert!((libm::cosf(w) - libm::cosf(a)).abs() < 1e-4);
        }
        assert_eq!(wrap_angle(PI), -PI);
    }

    #[test]
    fn centre_of_mass_sits_on_the_stem_axis_below_the_bar() {
        assert_eq!(BLOCK_COM[0], 0.0);
        assert!((BLOCK_COM[1] - (-0.06 * 0.045 / 0.105)).abs() < 1e-7);
    }

    #[test]
    fn distance_to_block_is_zero_inside_and_exact_outside() {
        let pose = Pose { x: 0.1, y: -0.05, yaw: 0.0 };
        assert_eq!(distance_to_block(pose, [0.1, -0.05]), 0.0);
        assert_eq!(distance_to_block(pose, [0.1, -0.05 - 0.1]), 0.0);
        // 5 cm above the bar's top face.
        assert!((distance_to_block(pose, [0.1, -0.05 + 0.065]) - 0.05).abs() < 1e-6);
        // Below the stem's end.
        assert!((distance_to_block(pose, [0.1, -0.05 - 0.115]) - 0.01).abs() < 1e-6);
    }

    #[test]
    fn wall_excess_pushes_the_block_back_inside() {
        let pose = Pose { x: 0.36, y: 0.0, yaw: 0.0 };
        let s = block_wall_excess(pose);
        assert!((s[0] - (0.39 - 0.42)).abs() < 1e-6, "{s:?}");
        assert_eq!(s[1], 0.0);
    }
}
