//! Geometry shared by every family's arena: a square or rectangular floor between four
//! fixed walls.

/// The four wall boxes outside a square arena `[−half_extent, half_extent]²`, as
/// `(centre, half-extents)` in metres, in the order `+x`, `−x`, `+y`, `−y`.
///
/// Each wall is `2·half_thickness` thick with its inner face on the arena's edge, and long
/// enough (`half_extent + 2·half_thickness` each way) to close the corners.
pub fn wall_boxes(half_extent: f32, half_thickness: f32) -> [([f32; 2], [f32; 2]); 4] {
    rectangle_walls(half_extent, half_extent, half_thickness)
}

/// The four wall boxes outside a rectangle `[−half_x, half_x] × [−half_y, half_y]`, as
/// [`wall_boxes`] gives them for a square.
pub fn rectangle_walls(half_x: f32, half_y: f32, half_thickness: f32) -> [([f32; 2], [f32; 2]); 4] {
    let t = half_thickness;
    [
        ([half_x + t, 0.0], [t, half_y + 2.0 * t]),
        ([-(half_x + t), 0.0], [t, half_y + 2.0 * t]),
        ([0.0, half_y + t], [half_x + 2.0 * t, t]),
        ([0.0, -(half_y + t)], [half_x + 2.0 * t, t]),
    ]
}

/// Inserts `walls` (as [`wall_boxes`] or [`rectangle_walls`] give them) into `world` as
/// fixed cuboids of `friction` and `restitution`, both combined by product as Bullet does.
pub fn insert_walls(
    world: &mut rapier2d::prelude::PhysicsWorld,
    walls: [([f32; 2], [f32; 2]); 4],
    friction: f32,
    restitution: f32,
) {
    use rapier2d::prelude::{CoefficientCombineRule, ColliderBuilder, Vector};
    for (center, half) in walls {
        world.insert_collider(
            ColliderBuilder::cuboid(half[0], half[1])
                .translation(Vector::new(center[0], center[1]))
                .friction(friction)
                .friction_combine_rule(CoefficientCombineRule::Multiply)
                .restitution(restitution)
                .restitution_combine_rule(CoefficientCombineRule::Multiply),
            None,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn walls_start_at_the_arena_edge_and_close_the_corners() {
        let walls = wall_boxes(0.3, 0.05);
        for (centre, half) in walls {
            // The inner face of each wall lies on the edge.
            let inner = (centre[0].abs() - half[0]).max(centre[1].abs() - half[1]);
            assert!((inner - 0.3).abs() < 1e-6, "{centre:?} {half:?}");
        }
        // The ±x walls reach past the ±y walls' outer faces.
        assert!(walls[0].1[1] >= 0.3 + 2.0 * 0.05);
    }
}
