//! Which free positions of the agent centre can reach each other: a conservative grid test.
//!
//! The reachable square is cut into cells of side `h`. A cell is *free* when the disc at its
//! centre has a clearance above `tolerance + h/√2`, so the disc at every point of the cell
//! is collision-free; two free cells that share a side are joined, since the segment
//! between their centres stays inside them. So two points whose cells are joined by a chain
//! of free cells are connected in the true free space (the test is sound: it may call a
//! passage narrower than about `h` closed, never an obstacle open). A point in a cell that
//! is not free joins a free neighbouring cell when the swept disc from it to that cell's
//! centre is collision-free.

use super::{CollisionChecker, NavigationConfig};

/// Connected components of the free cells of one scene.
#[derive(Debug, Clone)]
pub struct FreeSpaceGrid {
    cells_per_side: usize,
    cell: f32,
    origin: f32,
    /// Component of each cell (row-major, `y` rows), `NONE` for cells that are not free.
    component: Vec<u32>,
}

const NONE: u32 = u32::MAX;

impl FreeSpaceGrid {
    /// The grid of the scene `checker` describes, with cells of `config.connectivity_cell`.
    pub fn new(config: &NavigationConfig, checker: &CollisionChecker) -> Self {
        let half = config.position_scale();
        let n = ((2.0 * half / config.connectivity_cell).ceil() as usize).max(1);
        let cell = 2.0 * half / n as f32;
        let margin = config.contact_tolerance + cell * std::f32::consts::FRAC_1_SQRT_2;
        let origin = -half;
        let center = |i: usize| origin + (i as f32 + 0.5) * cell;
        let free: Vec<bool> = (0..n * n)
            .map(|k| checker.clearance([center(k % n), center(k / n)]) > margin)
            .collect();
        let mut component = vec![NONE; n * n];
        let mut stack = Vec::new();
        let mut label = 0;
        for start in 0..n * n {
            if !free[start] || component[start] != NONE {
                continue;
            }
            component[start] = label;
            stack.push(start);
            while let Some(k) = stack.pop() {
                let (i, j) = (k % n, k / n);
                let neighbours = [
                    (i > 0).then(|| k - 1),
                    (i + 1 < n).then(|| k + 1),
                    (j > 0).then(|| k - n),
                    (j + 1 < n).then(|| k + n),
                ];
                for m in neighbours.into_iter().flatten() {
                    if free[m] && component[m] == NONE {
                        component[m] = label;
                        stack.push(m);
                    }
                }
            }
            label += 1;
        }
        FreeSpaceGrid {
            cells_per_side: n,
            cell,
            origin,
            component,
        }
    }

    fn cell_of(&self, p: [f32; 2]) -> (usize, usize) {
        let index = |c: f32| {
            (((c - self.origin) / self.cell).floor().max(0.0) as usize).min(self.cells_per_side - 1)
        };
        (index(p[0]), index(p[1]))
    }

    fn cell_center(&self, i: usize, j: usize) -> [f32; 2] {
        [
            self.origin + (i as f32 + 0.5) * self.cell,
            self.origin + (j as f32 + 0.5) * self.cell,
        ]
    }

    /// The components the point `p` joins: its own cell's, or those of the free cells
    /// around it that the swept disc reaches without touching anything.
    fn components_of(&self, checker: &CollisionChecker, p: [f32; 2]) -> Vec<u32> {
        let n = self.cells_per_side;
        let (i, j) = self.cell_of(p);
        let own = self.component[j * n + i];
        if own != NONE {
            return vec![own];
        }
        let mut found = Vec::new();
        for dj in -1i64..=1 {
            for di in -1i64..=1 {
                let (a, b) = (i as i64 + di, j as i64 + dj);
                if a < 0 || b < 0 || a >= n as i64 || b >= n as i64 {
                    continue;
                }
                let (a, b) = (a as usize, b as usize);
                let c = self.component[b * n + a];
                if c != NONE
                    && !found.contains(&c)
                    && checker.is_segment_free(p, self.cell_center(a, b))
                {
                    found.push(c);
                }
            }
        }
        found
    }

    /// Whether the grid proves that the agent can move from `a` to `b` without touching
    /// anything (`false` when it cannot prove it).
    pub fn connects(&self, checker: &CollisionChecker, a: [f32; 2], b: [f32; 2]) -> bool {
        let from = self.components_of(checker, a);
        let to = self.components_of(checker, b);
        from.iter().any(|c| to.contains(c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::navigation::BoxObstacle;

    fn checker(config: &NavigationConfig, obstacles: &[BoxObstacle]) -> CollisionChecker {
        CollisionChecker::new(config, obstacles)
    }

    #[test]
    fn an_empty_arena_is_one_component() {
        let config = NavigationConfig::default();
        let c = checker(&config, &[]);
        let grid = FreeSpaceGrid::new(&config, &c);
        let s = config.position_scale() * 0.99;
        assert!(grid.connects(&c, [-s, -s], [s, s]));
    }

    #[test]
    fn a_wall_of_boxes_separates_the_two_sides() {
        // Boxes stacked along x = 0 from wall to wall leave no passage for the disc.
        let config = NavigationConfig::default();
        let side = 0.05;
        let half = config.arena_half_extent;
        let mut wall = Vec::new();
        let mut y = -half;
        while y < half {
            wall.push(BoxObstacle {
                center: [0.0, y],
                yaw: 0.0,
                side,
            });
            y += side * 0.9;
        }
        let c = checker(&config, &wall);
        let grid = FreeSpaceGrid::new(&config, &c);
        assert!(!grid.connects(&c, [-0.08, 0.0], [0.08, 0.0]));
        assert!(grid.connects(&c, [-0.08, 0.05], [-0.08, -0.05]));
        // Take one box out of the middle: a gap of 2·side opens, wide enough for the disc.
        let gap: Vec<_> = wall
            .iter()
            .filter(|o| o.center[1].abs() > side)
            .copied()
            .collect();
        let c = checker(&config, &gap);
        let grid = FreeSpaceGrid::new(&config, &c);
        assert!(grid.connects(&c, [-0.08, 0.0], [0.08, 0.0]));
    }

    #[test]
    fn a_point_touching_an_edge_still_joins_its_side() {
        let config = NavigationConfig::default();
        let obstacle = BoxObstacle {
            center: [0.0, 0.0],
            yaw: 0.0,
            side: 0.04,
        };
        let c = checker(&config, &[obstacle]);
        let grid = FreeSpaceGrid::new(&config, &c);
        // Just outside the box's inflated edge: free, but its cell is not.
        let p = [
            0.02 + config.agent_radius + 2.0 * config.contact_tolerance,
            0.0,
        ];
        assert!(c.is_free(p));
        assert!(grid.connects(&c, p, [-0.08, -0.08]));
    }
}
