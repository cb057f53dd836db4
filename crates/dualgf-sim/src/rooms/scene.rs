//! One room: its walls and its objects, in metres and radians, centred on the room.

use crate::parry::math::{Pose, Vector};
use crate::parry::query::details::intersection_test_cuboid_cuboid;
use crate::parry::shape::Cuboid;

use super::Label;
use crate::{SimError, SimResult};

/// Slack, in metres, of the containment and overlap checks: f32 rounding of poses that
/// touch a wall or each other exactly (a nightstand against the bed) is not an overlap.
pub const TOLERANCE: f32 = 1e-4;

/// An angle in `(−π, π]`.
pub fn wrap_angle(angle: f32) -> f32 {
    use std::f32::consts::PI;
    let a = angle.rem_euclid(2.0 * PI);
    if a > PI { a - 2.0 * PI } else { a }
}

/// One object: a box of `width × depth` metres (its local x and y extents) at `(x, y)`,
/// turned by `yaw` radians. Its front is its local +y axis, `(−sin yaw, cos yaw)` in the
/// room: an object against the wall at `y = −half_depth` faces the room at `yaw = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoomObject {
    /// The object's class.
    pub label: Label,
    /// Centre, metres.
    pub x: f32,
    /// Centre, metres.
    pub y: f32,
    /// Heading, radians.
    pub yaw: f32,
    /// Extent along its local x axis (along the wall for wall furniture), metres.
    pub width: f32,
    /// Extent along its local y axis (from its back to its front), metres.
    pub depth: f32,
}

impl RoomObject {
    /// The box's centre and heading as a parry pose.
    pub fn pose(&self) -> Pose {
        Pose::new(Vector::new(self.x, self.y), self.yaw)
    }

    /// The box as a parry shape (half extents), grown by `margin` on every side.
    pub fn shape(&self, margin: f32) -> Cuboid {
        Cuboid::new(Vector::new(
            self.width / 2.0 + margin,
            self.depth / 2.0 + margin,
        ))
    }

    /// The four corners, metres.
    pub fn corners(&self) -> [(f32, f32); 4] {
        let (s, c) = self.yaw.sin_cos();
        let (hw, hd) = (self.width / 2.0, self.depth / 2.0);
        [(-hw, -hd), (hw, -hd), (hw, hd), (-hw, hd)]
            .map(|(u, v)| (self.x + c * u - s * v, self.y + s * u + c * v))
    }

    /// Floor area, square metres.
    pub fn area(&self) -> f32 {
        self.width * self.depth
    }

    /// Whether the two boxes overlap by more than [`TOLERANCE`].
    pub fn overlaps(&self, other: &RoomObject) -> bool {
        intersection_test_cuboid_cuboid(
            &self.pose().inv_mul(&other.pose()),
            &self.shape(-TOLERANCE),
            &other.shape(-TOLERANCE),
        )
    }
}

/// A rectangular room of `2 half_width × 2 half_depth` metres centred on the origin, walls
/// at `x = ±half_width` and `y = ±half_depth`, and its objects.
#[derive(Debug, Clone, PartialEq)]
pub struct Room {
    /// Half the room's extent along x, metres (the reference code's `bound_x`).
    pub half_width: f32,
    /// Half the room's extent along y, metres (`bound_y`).
    pub half_depth: f32,
    /// The objects.
    pub objects: Vec<RoomObject>,
}

impl Room {
    /// Floor area, square metres.
    pub fn area(&self) -> f32 {
        4.0 * self.half_width * self.half_depth
    }

    /// Whether `object` lies within the walls (to [`TOLERANCE`]).
    pub fn contains(&self, object: &RoomObject) -> bool {
        object.corners().iter().all(|&(x, y)| {
            x.abs() <= self.half_width + TOLERANCE && y.abs() <= self.half_depth + TOLERANCE
        })
    }

    /// Checks that every number is finite, the room and every object have positive sizes,
    /// every object lies within the walls and no two overlap; the error names the object.
    pub fn check(&self) -> SimResult<()> {
        let bad = |m: String| Err(SimError::InvalidScene(m));
        let positive = |v: f32| v.is_finite() && v > 0.0;
        if !(positive(self.half_width) && positive(self.half_depth)) {
            return bad(format!(
                "the room's half extents must be positive and finite, got {} × {}",
                self.half_width, self.half_depth
            ));
        }
        for (i, o) in self.objects.iter().enumerate() {
            if ![o.x, o.y, o.yaw].iter().all(|v| v.is_finite()) {
                return bad(format!("object {i}'s pose must be finite, got {o:?}"));
            }
            if !(positive(o.width) && positive(o.depth)) {
                return bad(format!("object {i}'s size must be positive, got {o:?}"));
            }
            if !self.contains(o) {
                return bad(format!(
                    "object {i} ({}) reaches past the walls",
                    o.label.name()
                ));
            }
        }
        for (i, a) in self.objects.iter().enumerate() {
            for (j, b) in self.objects.iter().enumerate().skip(i + 1) {
                if a.overlaps(b) {
                    return bad(format!(
                        "objects {i} ({}) and {j} ({}) overlap",
                        a.label.name(),
                        b.label.name()
                    ));
                }
            }
        }
        Ok(())
    }
}

/// [`Room::check`] on each of `rooms`; the error names the room by its index.
pub fn check_rooms(rooms: &[Room]) -> SimResult<()> {
    for (i, room) in rooms.iter().enumerate() {
        room.check().map_err(|e| match e {
            SimError::InvalidScene(m) => SimError::InvalidScene(format!("room {i}: {m}")),
            other => other,
        })?;
    }
    Ok(())
}
