//! A uniform grid over a point set, for nearest-first neighbour scans (the role of
//! PythonRobotics' KD-tree in its PRM).

/// Points bucketed into square cells (row-major), each cell's indices stored contiguously.
#[derive(Debug, Clone)]
pub(crate) struct Grid {
    origin: [f32; 2],
    cell: f32,
    dims: [usize; 2],
    /// The points of cell `c` are `items[starts[c]..starts[c + 1]]`.
    starts: Vec<u32>,
    items: Vec<u32>,
}

/// Points per cell on average (ours): about one ring of cells then holds `k` neighbours.
const POINTS_PER_CELL: f32 = 2.0;

impl Grid {
    /// The grid of `points`, sized to their bounding box.
    pub(crate) fn new(points: &[[f32; 2]]) -> Grid {
        let mut min = [f32::INFINITY; 2];
        let mut max = [f32::NEG_INFINITY; 2];
        for p in points {
            for k in 0..2 {
                min[k] = min[k].min(p[k]);
                max[k] = max[k].max(p[k]);
            }
        }
        let width = (max[0] - min[0]).max(max[1] - min[1]);
        if points.is_empty() || width.is_nan() || width <= 0.0 {
            // No points, or all at one place: one cell holds them all.
            let origin = if points.is_empty() { [0.0; 2] } else { min };
            return Grid {
                origin,
                cell: 1.0,
                dims: [1, 1],
                starts: vec![0, points.len() as u32],
                items: (0..points.len() as u32).collect(),
            };
        }
        let per_side = (points.len() as f32 / POINTS_PER_CELL)
            .sqrt()
            .ceil()
            .max(1.0);
        let cell = width / per_side;
        let dims = [0, 1].map(|k| ((max[k] - min[k]) / cell) as usize + 1);
        let mut grid = Grid {
            origin: min,
            cell,
            dims,
            starts: vec![0; dims[0] * dims[1] + 1],
            items: vec![0; points.len()],
        };
        // Counting sort of the points by cell.
        let cells: Vec<usize> = points.iter().map(|&p| grid.index_of(p)).collect();
        for &c in &cells {
            grid.starts[c + 1] += 1;
        }
        for c in 0..grid.starts.len() - 1 {
            grid.starts[c + 1] += grid.starts[c];
        }
        let mut next = grid.starts.clone();
        for (i, &c) in cells.iter().enumerate() {
            grid.items[next[c] as usize] = i as u32;
            next[c] += 1;
        }
        grid
    }

    /// Integer cell coordinates of `p` (outside `0..dims` for points off the grid).
    fn cell_of(&self, p: [f32; 2]) -> [isize; 2] {
        [0, 1].map(|k| ((p[k] - self.origin[k]) / self.cell).floor() as isize)
    }

    /// Row-major index of a point of the grid's own set (clamped against rounding).
    fn index_of(&self, p: [f32; 2]) -> usize {
        let c = self.cell_of(p);
        let x = (c[0].max(0) as usize).min(self.dims[0] - 1);
        let y = (c[1].max(0) as usize).min(self.dims[1] - 1);
        y * self.dims[0] + x
    }

    /// The indices of the points in cell `(x, y)`; empty off the grid.
    fn cell_items(&self, x: isize, y: isize) -> &[u32] {
        if x < 0 || y < 0 || x as usize >= self.dims[0] || y as usize >= self.dims[1] {
            return &[];
        }
        let c = y as usize * self.dims[0] + x as usize;
        &self.items[self.starts[c] as usize..self.starts[c + 1] as usize]
    }

    /// Calls `visit(j, ‖x_j − p‖)` for the points `points[j]` of the grid, plus `extra`
    /// (an index and point not in the grid), that lie strictly closer than `radius` to
    /// `p`, nearest first (ties by index), until `visit` returns `false`.
    ///
    /// Rings of cells are gathered outwards. After ring `R` every point within `R·cell`
    /// of `p` has been gathered (`p` lies inside the centre cell), so the gathered points
    /// that close are final and are visited in order. `pending` is scratch space.
    pub(crate) fn for_each_nearest(
        &self,
        points: &[[f32; 2]],
        p: [f32; 2],
        radius: f32,
        extra: Option<(usize, [f32; 2])>,
        pending: &mut Vec<(f32, u32)>,
        mut visit: impl FnMut(usize, f32) -> bool,
    ) {
        let squared = |q: [f32; 2]| (q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2);
        let radius_sq = radius * radius;
        pending.clear();
        if let Some((j, q)) = extra {
            let d2 = squared(q);
            if d2 < radius_sq {
                pending.push((d2, j as u32));
            }
        }
        let centre = self.cell_of(p);
        // Beyond this ring the grid has no cells.
        let last_ring = (0..2)
            .map(|k| {
                centre[k]
                    .abs()
                    .max((self.dims[k] as isize - 1 - centre[k]).abs())
            })
            .max()
            .unwrap_or(0);
        for ring in 0..=last_ring {
            for (x, y) in ring_cells(centre, ring) {
                for &j in self.cell_items(x, y) {
                    let d2 = squared(points[j as usize]);
                    if d2 < radius_sq {
                        pending.push((d2, j));
                    }
                }
            }
            // Points within `ring·cell` are final (shrunk a little for rounding); all of
            // them are once the rings cover the radius or the grid.
            let complete = ring == last_ring || ring as f32 * self.cell >= radius;
            let safe = ring as f32 * self.cell * (1.0 - 1e-5);
            let safe_sq = if complete { f32::INFINITY } else { safe * safe };
            // Nearest last, so that the final ones pop off the end in order.
            pending.sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(b.1.cmp(&a.1)));
            while let Some(&(d2, j)) = pending.last() {
                if d2 > safe_sq {
                    break;
                }
                pending.pop();
                if !visit(j as usize, d2.sqrt()) {
                    return;
                }
            }
            if complete {
                return;
            }
        }
    }
}

/// The cells at Chebyshev distance exactly `ring` from `centre`.
fn ring_cells(centre: [isize; 2], ring: isize) -> impl Iterator<Item = (isize, isize)> {
    let [cx, cy] = centre;
    (-ring..=ring).flat_map(move |dy| {
        // Full rows at the top and bottom of the ring, the two end cells in between.
        let step = if dy.abs() == ring {
            1
        } else {
            (2 * ring).max(1)
        };
        (-ring..=ring)
            .step_by(step as usize)
            .map(move |dx| (cx + dx, cy + dy))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn brute_force(points: &[[f32; 2]], p: [f32; 2], radius: f32) -> Vec<usize> {
        let mut all: Vec<(f32, usize)> = points
            .iter()
            .enumerate()
            .map(|(j, &q)| ((q[0] - p[0]).powi(2) + (q[1] - p[1]).powi(2), j))
            .filter(|&(d2, _)| d2 < radius * radius)
            .collect();
        all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        all.into_iter().map(|x| x.1).collect()
    }

    #[test]
    fn rings_are_the_cells_at_chebyshev_distance() {
        assert_eq!(ring_cells([3, 3], 0).collect::<Vec<_>>(), vec![(3, 3)]);
        let ring: Vec<_> = ring_cells([0, 0], 2).collect();
        assert_eq!(ring.len(), 16);
        assert!(ring.iter().all(|&(x, y)| x.abs().max(y.abs()) == 2));
    }

    #[test]
    fn scans_match_brute_force_for_any_query() {
        // A low-discrepancy cloud in the unit square.
        let points: Vec<[f32; 2]> = (0..500)
            .map(|i| {
                [
                    (i as f32 * 0.618_034).fract(),
                    (i as f32 * 0.414_214).fract(),
                ]
            })
            .collect();
        let grid = Grid::new(&points);
        let mut pending = Vec::new();
        for (p, radius) in [
            ([0.5, 0.5], 0.3),
            ([0.01, 0.99], 2.0),
            ([-0.5, 0.2], 0.8), // off the grid
            (points[17], 0.05),
        ] {
            let mut seen = Vec::new();
            grid.for_each_nearest(&points, p, radius, None, &mut pending, |j, d| {
                let exact = (points[j][0] - p[0]).hypot(points[j][1] - p[1]);
                assert!((d - exact).abs() < 1e-6);
                seen.push(j);
                true
            });
            assert_eq!(seen, brute_force(&points, p, radius), "{p:?} {radius}");
            // Stopping early visits exactly the nearest ones.
            let mut first = Vec::new();
            grid.for_each_nearest(&points, p, radius, None, &mut pending, |j, _| {
                first.push(j);
                first.len() < 7
            });
            assert_eq!(first, seen[..7.min(seen.len())]);
        }
    }

    #[test]
    fn the_extra_point_takes_its_place_in_the_order() {
        let points = [[0.0, 0.0], [1.0, 0.0], [3.0, 0.0]];
        let grid = Grid::new(&points);
        let mut order = Vec::new();
        grid.for_each_nearest(
            &points,
            [0.0, 0.0],
            10.0,
            Some((9, [2.0, 0.0])),
            &mut Vec::new(),
            |j, _| {
                order.push(j);
                true
            },
        );
        assert_eq!(order, vec![0, 1, 9, 2]);
        let empty = Grid::new(&[]);
        let mut order = Vec::new();
        empty.for_each_nearest(
            &[],
            [0.0, 0.0],
            1.0,
            Some((0, [0.5, 0.0])),
            &mut Vec::new(),
            |j, _| {
                order.push(j);
                true
            },
        );
        assert_eq!(order, vec![0]);
    }
}
