//! Pictures of Navigation scenes: the `64 × 64 × 3` image an image-conditioned field reads
//! (App. D.4: "an image `O_t ∈ R^{64×64×3}`"), rasterised from the scene's parameters.
//!
//! What a picture shows (row 0 at the top, `+y` up, `+x` to the right; RGB, `u8`):
//!
//! - the floor of the arena, white `(255, 255, 255)`, 60 pixels across
//!   ([`ARENA_PIXELS`]): the arena's side `2 · arena_half_extent` (0.25 m, 4.2 mm a pixel);
//! - the walls, dark grey `(64, 64, 64)`, a band of 2 pixels around it;
//! - each box, blue `(31, 119, 180)`, at its pose and side;
//! - the goal (only in [`Picture::WithGoal`], the target field's picture), a green
//!   `(44, 160, 44)` disc of the agent's radius at the goal, drawn over the boxes;
//! - the agent (only when asked: [`render_scene`]'s `agent`, the Gymnasium picture), an
//!   orange `(255, 127, 14)` disc. The fields' pictures leave it out, so a picture changes
//!   only when the scene does and is encoded once per scene.
//!
//! Edges are anti-aliased from each shape's signed distance at the pixel centre (coverage
//! `clamp(0.5 − d, 0, 1)`, `d` in pixels): a box's pose moves the picture continuously, and a
//! goal's position is readable to a fraction of a pixel. Shapes are composited in the order
//! above. Deterministic: no randomness, the same scene gives the same bytes.

use super::encoding::{AGENT_DIM, GOAL_DIM, OBSTACLE_WIDTH, decode};
use super::{BoxObstacle, NavigationConfig, Scene};
use crate::error::check_finite;
use crate::{SimError, SimResult};

/// Side of a picture, in pixels. D.4: 64.
pub const IMAGE_SIZE: usize = 64;
/// Channels of a picture (RGB). D.4: 3.
pub const CHANNELS: usize = 3;
/// Bytes of one picture.
pub const IMAGE_BYTES: usize = IMAGE_SIZE * IMAGE_SIZE * CHANNELS;
/// Pixels across the arena's floor (ours): the rest, 2 pixels a side, shows the walls.
pub const ARENA_PIXELS: usize = 60;

/// The floor's colour.
pub const FLOOR: [u8; 3] = [255, 255, 255];
/// The walls' colour.
pub const WALL: [u8; 3] = [64, 64, 64];
/// The boxes' colour.
pub const BOX: [u8; 3] = [31, 119, 180];
/// The goal's colour.
pub const GOAL: [u8; 3] = [44, 160, 44];
/// The agent's colour.
pub const AGENT: [u8; 3] = [255, 127, 14];

/// What a picture shows besides the walls and boxes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Picture {
    /// The goal too: the target field's picture.
    WithGoal,
    /// The walls and boxes only: the support field's picture.
    WithoutGoal,
}

impl Picture {
    /// `WithGoal` if `goal`, else `WithoutGoal`.
    pub fn with_goal(goal: bool) -> Self {
        if goal {
            Picture::WithGoal
        } else {
            Picture::WithoutGoal
        }
    }
}

/// Where the pixels lie in the world: metres per pixel and the picture's half side.
#[derive(Debug, Clone, Copy)]
struct View {
    /// Metres per pixel.
    pixel: f32,
    /// Half the side the picture covers, in metres.
    half: f32,
}

impl View {
    fn new(config: &NavigationConfig) -> Self {
        let pixel = 2.0 * config.arena_half_extent / ARENA_PIXELS as f32;
        View {
            pixel,
            half: 0.5 * pixel * IMAGE_SIZE as f32,
        }
    }

    /// Centre of pixel `(row, col)` in metres.
    fn center(&self, row: usize, col: usize) -> [f32; 2] {
        [
            -self.half + (col as f32 + 0.5) * self.pixel,
            self.half - (row as f32 + 0.5) * self.pixel,
        ]
    }

    /// Rows and columns whose pixels a disc of `radius` metres around `center` may touch.
    fn span(
        &self,
        center: [f32; 2],
        radius: f32,
    ) -> (std::ops::Range<usize>, std::ops::Range<usize>) {
        let to_index = |v: f32| ((v + self.half) / self.pixel).floor();
        let clip = |v: f32| v.clamp(0.0, IMAGE_SIZE as f32) as usize;
        let reach = radius + self.pixel;
        let cols = clip(to_index(center[0] - reach))..clip(to_index(center[0] + reach) + 1.0);
        // Rows grow downwards.
        let rows = clip(to_index(-center[1] - reach))..clip(to_index(-center[1] + reach) + 1.0);
        (rows, cols)
    }
}

/// Blends `colour` into pixel `p` (3 bytes) with weight `alpha` in `[0, 1]`.
fn blend(p: &mut [u8], colour: [u8; 3], alpha: f32) {
    for (v, c) in p.iter_mut().zip(colour) {
        *v = (f32::from(*v) + alpha * (f32::from(c) - f32::from(*v))).round() as u8;
    }
}

/// Coverage of a pixel whose centre is `d` metres outside a shape (negative inside).
fn coverage(d: f32, pixel: f32) -> f32 {
    (0.5 - d / pixel).clamp(0.0, 1.0)
}

/// Signed distance from `p` to a square box (positive outside), metres.
fn box_distance(b: &BoxObstacle, p: [f32; 2]) -> f32 {
    let (sin, cos) = b.yaw.sin_cos();
    let (dx, dy) = (p[0] - b.center[0], p[1] - b.center[1]);
    let half = 0.5 * b.side;
    let qx = (cos * dx + sin * dy).abs() - half;
    let qy = (-sin * dx + cos * dy).abs() - half;
    let outside = qx.max(0.0).hypot(qy.max(0.0));
    outside + qx.max(qy).min(0.0)
}

fn fill_walls(view: &View, config: &NavigationConfig, out: &mut [u8]) {
    let h = config.arena_half_extent;
    for row in 0..IMAGE_SIZE {
        for col in 0..IMAGE_SIZE {
            let [x, y] = view.center(row, col);
            // Outside the floor by the distance to the arena's square (negative inside).
            let qx = x.abs() - h;
            let qy = y.abs() - h;
            let d = qx.max(0.0).hypot(qy.max(0.0)) + qx.max(qy).min(0.0);
            let i = (row * IMAGE_SIZE + col) * CHANNELS;
            let p = &mut out[i..i + CHANNELS];
            p.copy_from_slice(&FLOOR);
            blend(p, WALL, coverage(-d, view.pixel));
        }
    }
}

fn draw_box(view: &View, b: &BoxObstacle, out: &mut [u8]) {
    let (rows, cols) = view.span(b.center, std::f32::consts::FRAC_1_SQRT_2 * b.side);
    for row in rows {
        for col in cols.clone() {
            let alpha = coverage(box_distance(b, view.center(row, col)), view.pixel);
            if alpha > 0.0 {
                let i = (row * IMAGE_SIZE + col) * CHANNELS;
                blend(&mut out[i..i + CHANNELS], BOX, alpha);
            }
        }
    }
}

fn draw_disc(view: &View, center: [f32; 2], radius: f32, colour: [u8; 3], out: &mut [u8]) {
    let (rows, cols) = view.span(center, radius);
    for row in rows {
        for col in cols.clone() {
            let [x, y] = view.center(row, col);
            let d = (x - center[0]).hypot(y - center[1]) - radius;
            let alpha = coverage(d, view.pixel);
            if alpha > 0.0 {
                let i = (row * IMAGE_SIZE + col) * CHANNELS;
                blend(&mut out[i..i + CHANNELS], colour, alpha);
            }
        }
    }
}

/// A renderer of one configuration: the walls drawn once, copied into every picture.
#[derive(Debug, Clone)]
pub struct Renderer {
    config: NavigationConfig,
    view: View,
    walls: Vec<u8>,
}

impl Renderer {
    /// A renderer for scenes of `config`.
    pub fn new(config: &NavigationConfig) -> Self {
        let view = View::new(config);
        let mut walls = vec![0u8; IMAGE_BYTES];
        fill_walls(&view, config, &mut walls);
        Renderer {
            config: config.clone(),
            view,
            walls,
        }
    }

    /// Draws `scene` into `out` ([`IMAGE_BYTES`], row-major `(row, col, channel)`), with the
    /// goal if `picture` says so and the agent disc at `agent` (metres) if given.
    pub fn render_scene(
        &self,
        scene: &Scene,
        picture: Picture,
        agent: Option<[f32; 2]>,
        out: &mut [u8],
    ) {
        out.copy_from_slice(&self.walls);
        for b in &scene.obstacles {
            draw_box(&self.view, b, out);
        }
        let radius = self.config.agent_radius;
        if picture == Picture::WithGoal {
            draw_disc(&self.view, scene.goal, radius, GOAL, out);
        }
        if let Some(agent) = agent {
            draw_disc(&self.view, agent, radius, AGENT, out);
        }
    }

    /// Draws the scene of each normalised state (rows of [`state_dim`] values, the layout
    /// of [`super::encoding`]) into consecutive pictures of `out` ([`IMAGE_BYTES`] each);
    /// the agent is not drawn. Refuses non-finite states and mismatched lengths.
    pub fn render_states(&self, states: &[f32], picture: Picture, out: &mut [u8]) -> SimResult<()> {
        let dim = state_dim(&self.config);
        if !states.len().is_multiple_of(dim) || out.len() != states.len() / dim * IMAGE_BYTES {
            return Err(SimError::shape(
                "render_states",
                format!("whole states of {dim} values, {IMAGE_BYTES} bytes of picture each"),
                format!("{} values and {} bytes", states.len(), out.len()),
            ));
        }
        check_finite("states", states)?;
        for (state, image) in states
            .chunks_exact(dim)
            .zip(out.chunks_exact_mut(IMAGE_BYTES))
        {
            let scene = decode(&self.config, state);
            self.render_scene(&scene, picture, None, image);
        }
        Ok(())
    }
}

/// A floor pixel's smallest channel at least this (ours: a pixel less than about half covered
/// by a wall or a box, whose colours' smallest channels are 64 and 31, stays floor).
pub const FLOOR_THRESHOLD: u8 = 160;

/// The clearance map of a picture ([`IMAGE_BYTES`]): for each pixel, the distance in
/// metres from its centre to the nearest pixel that is not floor (smallest channel below
/// [`FLOOR_THRESHOLD`]: a wall or a box, or the goal in a picture with one), less half a
/// pixel (the edge between the two), at least 0; written into `out` (`IMAGE_SIZE²`,
/// row-major). Read from the pixels alone: the exact Euclidean distance transform
/// (Felzenszwalb and Huttenlocher, 2012), by columns then rows.
pub fn clearance_map(config: &NavigationConfig, image: &[u8], out: &mut [f32]) {
    const FAR: f32 = 1e20;
    let n = IMAGE_SIZE;
    let pixel = 2.0 * config.arena_half_extent / ARENA_PIXELS as f32;
    let mut squared: Vec<f32> = image
        .chunks_exact(CHANNELS)
        .map(|p| {
            let darkest = p.iter().copied().min().unwrap_or(0);
            if darkest < FLOOR_THRESHOLD { 0.0 } else { FAR }
        })
        .collect();
    let mut line = vec![0.0f32; n];
    let mut result = vec![0.0f32; n];
    let mut hull = vec![0usize; n];
    let mut bounds = vec![0.0f32; n + 1];
    for col in 0..n {
        for row in 0..n {
            line[row] = squared[row * n + col];
        }
        distance_1d(&line, &mut result, &mut hull, &mut bounds);
        for row in 0..n {
            squared[row * n + col] = result[row];
        }
    }
    for row in 0..n {
        line.copy_from_slice(&squared[row * n..(row + 1) * n]);
        distance_1d(&line, &mut result, &mut hull, &mut bounds);
        for (o, d) in out[row * n..(row + 1) * n].iter_mut().zip(&result) {
            *o = ((d.sqrt() - 0.5) * pixel).max(0.0);
        }
    }
}

/// The squared distance transform of the sampled function `f` in one dimension (the lower
/// envelope of parabolas; Felzenszwalb and Huttenlocher, Algorithm 1).
fn distance_1d(f: &[f32], out: &mut [f32], hull: &mut [usize], bounds: &mut [f32]) {
    let n = f.len();
    let intersection = |q: usize, p: usize| {
        let (q2, p2) = ((q * q) as f32, (p * p) as f32);
        ((f[q] + q2) - (f[p] + p2)) / (2.0 * q as f32 - 2.0 * p as f32)
    };
    let mut k = 0;
    hull[0] = 0;
    bounds[0] = f32::NEG_INFINITY;
    bounds[1] = f32::INFINITY;
    for q in 1..n {
        let mut s = intersection(q, hull[k]);
        while s <= bounds[k] {
            k -= 1;
            s = intersection(q, hull[k]);
        }
        k += 1;
        hull[k] = q;
        bounds[k] = s;
        bounds[k + 1] = f32::INFINITY;
    }
    k = 0;
    for (q, o) in out.iter_mut().enumerate().take(n) {
        while bounds[k + 1] < q as f32 {
            k += 1;
        }
        let d = q as f32 - hull[k] as f32;
        *o = d * d + f[hull[k]];
    }
}

/// Half the side of the square a picture covers, in metres (the arena and its walls' band).
pub fn view_half_extent(config: &NavigationConfig) -> f32 {
    View::new(config).half
}

/// Width of a normalised Navigation state of `config` (for [`Renderer::render_states`]).
pub fn state_dim(config: &NavigationConfig) -> usize {
    AGENT_DIM + GOAL_DIM + config.num_obstacles * OBSTACLE_WIDTH
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(obstacles: Vec<BoxObstacle>, goal: [f32; 2]) -> Scene {
        Scene {
            obstacles,
            agent: [0.0, 0.0],
            goal,
        }
    }

    fn pixel(image: &[u8], row: usize, col: usize) -> [u8; 3] {
        let i = (row * IMAGE_SIZE + col) * CHANNELS;
        [image[i], image[i + 1], image[i + 2]]
    }

    /// Pixel of the world point `p` (metres).
    fn index_of(config: &NavigationConfig, p: [f32; 2]) -> (usize, usize) {
        let view = View::new(config);
        let col = ((p[0] + view.half) / view.pixel) as usize;
        let row = ((view.half - p[1]) / view.pixel) as usize;
        (row, col)
    }

    #[test]
    fn walls_frame_a_white_floor() {
        let config = NavigationConfig::default();
        let renderer = Renderer::new(&config);
        let mut image = vec![0u8; IMAGE_BYTES];
        renderer.render_scene(
            &scene(vec![], [0.0, 0.0]),
            Picture::WithoutGoal,
            None,
            &mut image,
        );
        assert_eq!(pixel(&image, 32, 32), FLOOR);
        for (row, col) in [(0, 0), (0, 32), (63, 32), (32, 0), (32, 63), (1, 1)] {
            assert_eq!(pixel(&image, row, col), WALL, "({row}, {col})");
        }
        assert_eq!(pixel(&image, 2, 2), FLOOR);
    }

    #[test]
    fn boxes_goal_and_agent_land_where_the_scene_puts_them() {
        let config = NavigationConfig::default();
        let renderer = Renderer::new(&config);
        let b = BoxObstacle {
            center: [0.06, -0.05],
            yaw: 0.3,
            side: 0.05,
        };
        let mut image = vec![0u8; IMAGE_BYTES];
        let s = scene(vec![b], [-0.07, 0.08]);
        renderer.render_scene(&s, Picture::WithGoal, Some([0.0, 0.07]), &mut image);
        let (r, c) = index_of(&config, b.center);
        assert_eq!(pixel(&image, r, c), BOX);
        let (r, c) = index_of(&config, [-0.07, 0.08]);
        assert_eq!(pixel(&image, r, c), GOAL);
        let (r, c) = index_of(&config, [0.0, 0.07]);
        assert_eq!(pixel(&image, r, c), AGENT);
        // The rotated box's corner region and its far side are floor.
        let (r, c) = index_of(&config, [0.06, 0.02]);
        assert_eq!(pixel(&image, r, c), FLOOR);
        let mut without = vec![0u8; IMAGE_BYTES];
        renderer.render_scene(&s, Picture::WithoutGoal, None, &mut without);
        let (r, c) = index_of(&config, [-0.07, 0.08]);
        assert_eq!(pixel(&without, r, c), FLOOR);
    }

    #[test]
    fn states_render_as_their_scenes_do() {
        let config = NavigationConfig::default();
        let renderer = Renderer::new(&config);
        let s = scene(
            vec![
                BoxObstacle {
                    center: [0.02, 0.03],
                    yaw: 0.7,
                    side: 0.04,
                };
                config.num_obstacles
            ],
            [0.05, -0.04],
        );
        let dim = state_dim(&config);
        let mut state = vec![0.0f32; dim];
        super::super::encoding::encode(&config, &s, [0.01, 0.0], &mut state);
        let mut from_state = vec![0u8; IMAGE_BYTES];
        renderer
            .render_states(&state, Picture::WithGoal, &mut from_state)
            .unwrap();
        let mut from_scene = vec![0u8; IMAGE_BYTES];
        renderer.render_scene(&s, Picture::WithGoal, None, &mut from_scene);
        let differing = from_state
            .iter()
            .zip(&from_scene)
            .filter(|(a, b)| a.abs_diff(**b) > 1)
            .count();
        // Encoding rounds positions to float32 after a division: at most a rounding step.
        assert_eq!(differing, 0);
        state[7] = f32::NAN;
        assert!(
            renderer
                .render_states(&state, Picture::WithGoal, &mut from_state)
                .is_err()
        );
        assert!(
            renderer
                .render_states(&state[1..], Picture::WithGoal, &mut from_state)
                .is_err()
        );
    }

    #[test]
    fn the_clearance_map_measures_to_the_nearest_wall_or_box() {
        let config = NavigationConfig::default();
        let renderer = Renderer::new(&config);
        let b = BoxObstacle {
            center: [0.04, 0.0],
            yaw: 0.0,
            side: 0.04,
        };
        let mut image = vec![0u8; IMAGE_BYTES];
        renderer.render_scene(
            &scene(vec![b], [0.0, 0.0]),
            Picture::WithoutGoal,
            None,
            &mut image,
        );
        let mut map = vec![0.0f32; IMAGE_SIZE * IMAGE_SIZE];
        clearance_map(&config, &image, &mut map);
        let pixel = 2.0 * config.arena_half_extent / ARENA_PIXELS as f32;
        let at = |p: [f32; 2]| {
            let (r, c) = index_of(&config, p);
            map[r * IMAGE_SIZE + c]
        };
        assert_eq!(at(b.center), 0.0, "inside the box");
        // The box's left face is at x = 0.02; the left wall at x = -0.125.
        for (p, exact) in [
            ([-0.01, 0.0], 0.03),
            ([-0.10, 0.0], 0.025),
            ([0.0, 0.1], 0.025),
        ] {
            let got = at(p);
            assert!(
                (got - exact).abs() < 1.01 * pixel,
                "{p:?}: {got} vs {exact}"
            );
        }
    }

    #[test]
    fn a_moving_goal_moves_the_picture_continuously() {
        let config = NavigationConfig::default();
        let renderer = Renderer::new(&config);
        let mut a = vec![0u8; IMAGE_BYTES];
        let mut b = vec![0u8; IMAGE_BYTES];
        renderer.render_scene(&scene(vec![], [0.0, 0.0]), Picture::WithGoal, None, &mut a);
        // A tenth of a pixel.
        renderer.render_scene(
            &scene(vec![], [0.00042, 0.0]),
            Picture::WithGoal,
            None,
            &mut b,
        );
        assert_ne!(a, b, "sub-pixel moves show");
        let largest = a.iter().zip(&b).map(|(x, y)| x.abs_diff(*y)).max().unwrap();
        assert!(
            largest < 40,
            "a tenth of a pixel changes a pixel by {largest}"
        );
    }
}
