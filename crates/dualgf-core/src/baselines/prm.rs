//! Probabilistic roadmap (PRM, Kavraki & Latombe 1994), the planning baseline of App. C.6.
//!
//! The paper uses PythonRobotics' `probabilistic_road_map.py` "with the default
//! configuration, properly rescaled". This is the same algorithm on the exact geometry:
//!
//! 1. **Sample** `N` collision-free points uniformly in the arena (rejection sampling with
//!    [`CollisionChecker::is_free`]).
//! 2. **Connect** each node to its `k` nearest nodes that a free straight edge reaches,
//!    looking at candidates nearest first, ignoring those farther than `max_edge_length`
//!    (PythonRobotics' rule: blocked neighbours do not count towards `k`). An edge is free
//!    when the agent disc swept along it, a capsule, touches nothing
//!    ([`CollisionChecker::is_segment_free`]).
//! 3. **Query**: connect start and goal by the same rule, then run Dijkstra on Euclidean
//!    edge lengths.
//!
//! Differences from PythonRobotics, all of them in its favour or neutral:
//! - edges are tested exactly (parry capsule against the boxes and walls) instead of by
//!   stepping a point along the edge against a point cloud of the obstacle outlines;
//! - the roadmap is an undirected graph (an edge found from either end serves both ways);
//!   PythonRobotics keeps each node's own list (a directed graph);
//! - the roadmap is built once and can answer several queries ([`Prm::plan`]); start and
//!   goal are linked to it at query time instead of being sampled with it.
//!
//! **Speed-ups (both exact).** Neighbours are scanned nearest first on a uniform grid (the
//! role of PythonRobotics' KD-tree). And the clearance `c(p)` of the disc is 1-Lipschitz in `p`, so along an
//! edge `a → b` of length `L` it never drops below `(c(a) + c(b) − L) / 2`. Every node is
//! free, so the checker's contact tolerance is below the smallest node clearance `c_min`.
//! An edge whose bound is at least `c_min` (plus a float margin) is therefore free without
//! a capsule query; only edges that pass close to a body are checked with parry.

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashSet};

use dualgf_sim::interrupt::Watch;
use dualgf_sim::navigation::{CollisionChecker, NavigationConfig};
use dualgf_sim::seeding::{self, Rng};
use rand::RngExt;

use super::grid::Grid;
use super::{ConfigError, check_positive};

/// Salt of the PRM sample streams (see [`dualgf_sim::seeding`]).
pub const PRM_SALT: u64 = 0x7072_6d5f_7361_6d70;

/// Float margin of the clearance certificate, in metres (ours). parry's capsule distance
/// and the point distances it is compared with are computed differently; the margin, far
/// above their rounding error and far below the node spacing, keeps the certificate sound.
const CERTIFICATE_MARGIN: f32 = 1e-5;

/// Settings of the roadmap; the defaults are PythonRobotics', rescaled as the paper says.
#[derive(Debug, Clone, PartialEq)]
pub struct PrmConfig {
    /// Number of roadmap samples `N`. Default 2000, the paper's "sampling budget" (§5.2);
    /// PythonRobotics' `N_SAMPLE` is 500.
    pub num_samples: usize,
    /// Edges per node `k`. Default 10, PythonRobotics' `N_KNN`.
    pub k_neighbours: usize,
    /// Longest edge, in metres. PythonRobotics' `MAX_EDGE_LEN` is 30 on its 60-unit map,
    /// half the map's width; rescaled to the 0.25 m arena that is 0.125 m.
    pub max_edge_length: f32,
    /// Rejection sampling stops after `num_samples · max_tries_per_sample` draws (ours); the
    /// roadmap then has fewer nodes. It is reached only when under ~1 % of the arena is free.
    pub max_tries_per_sample: usize,
    /// Seed of the sample stream. Default 0.
    pub seed: u64,
}

impl Default for PrmConfig {
    fn default() -> Self {
        PrmConfig {
            num_samples: 2000,
            k_neighbours: 10,
            max_edge_length: 0.125,
            max_tries_per_sample: 100,
            seed: 0,
        }
    }
}

impl PrmConfig {
    /// Checks that `k ≥ 1`, the edge length is positive and sampling may draw at all.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.k_neighbours == 0 {
            return Err(ConfigError::new("k_neighbours", ">= 1", 0));
        }
        if self.max_tries_per_sample == 0 {
            return Err(ConfigError::new("max_tries_per_sample", ">= 1", 0));
        }
        check_positive("max_edge_length", self.max_edge_length)
    }
}

/// The axis-aligned rectangle roadmap samples are drawn from, in metres.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SampleBounds {
    /// Lower corner `[x, y]`.
    pub min: [f32; 2],
    /// Upper corner `[x, y]`.
    pub max: [f32; 2],
}

impl SampleBounds {
    /// The square `|x|, |y| ≤ position_scale` that the agent centre can reach.
    pub fn arena(config: &NavigationConfig) -> Self {
        let s = config.position_scale();
        SampleBounds {
            min: [-s, -s],
            max: [s, s],
        }
    }

    /// A uniform point of the rectangle.
    pub fn sample(&self, rng: &mut Rng) -> [f32; 2] {
        [
            rng.random_range(self.min[0]..=self.max[0]),
            rng.random_range(self.min[1]..=self.max[1]),
        ]
    }

    fn validate(&self) -> Result<(), ConfigError> {
        for k in 0..2 {
            if !(self.min[k].is_finite() && self.max[k].is_finite() && self.min[k] <= self.max[k]) {
                return Err(ConfigError::new(
                    "bounds",
                    "finite with min <= max",
                    format!("{:?}..{:?}", self.min, self.max),
                ));
            }
        }
        Ok(())
    }
}

/// Counts that describe a built roadmap.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RoadmapStats {
    /// Roadmap nodes (collision-free samples).
    pub num_nodes: usize,
    /// Undirected edges.
    pub num_edges: usize,
    /// Uniform draws made by rejection sampling.
    pub draws: usize,
    /// Edges tested with parry's capsule query.
    pub capsule_checks: usize,
    /// Edges accepted by the clearance certificate alone.
    pub certified_edges: usize,
    /// The build stopped early on an interrupt ([`dualgf_sim::interrupt`]): the roadmap
    /// holds the nodes and edges made before it (the rollout that asked for it stops too).
    pub interrupted: bool,
}

/// A collision-free path found by [`Prm::plan`].
#[derive(Debug, Clone, PartialEq)]
pub struct PrmPath {
    /// The waypoints from the start to the goal, in metres.
    pub waypoints: Vec<[f32; 2]>,
    /// Length of the polyline, in metres.
    pub length: f32,
}

/// Why [`Prm::plan`] found no path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NoPathReason {
    /// The agent disc at the start touches an obstacle or a wall.
    StartInCollision,
    /// The agent disc at the goal touches an obstacle or a wall.
    GoalInCollision,
    /// The roadmap joins no path from the start to the goal.
    Disconnected,
}

/// The answer to one PRM query: a path, or the reason there is none.
#[derive(Debug, Clone, PartialEq)]
pub enum PrmOutcome {
    /// A collision-free path.
    Found(PrmPath),
    /// No path was found.
    NoPath(NoPathReason),
}

impl PrmOutcome {
    /// The path, if one was found.
    pub fn path(&self) -> Option<&PrmPath> {
        match self {
            PrmOutcome::Found(path) => Some(path),
            PrmOutcome::NoPath(_) => None,
        }
    }

    /// Whether a path was found.
    pub fn is_found(&self) -> bool {
        matches!(self, PrmOutcome::Found(_))
    }
}

/// A roadmap of one scene: collision-free nodes joined by collision-free edges.
#[derive(Debug, Clone)]
pub struct Prm {
    config: PrmConfig,
    /// Node positions, in metres.
    nodes: Vec<[f32; 2]>,
    /// Clearance of the agent disc at each node, in metres.
    clearance: Vec<f32>,
    /// `adjacency[i]`: `(j, ‖x_i − x_j‖)` for every edge `i — j`.
    adjacency: Vec<Vec<(u32, f32)>>,
    /// The nodes bucketed for neighbour scans.
    grid: Grid,
    stats: RoadmapStats,
}

impl Prm {
    /// Samples and connects the roadmap of the scene that `checker` describes.
    ///
    /// The same checker, config and bounds always give the same roadmap.
    pub fn build(
        checker: &CollisionChecker,
        config: &PrmConfig,
        bounds: SampleBounds,
    ) -> Result<Prm, ConfigError> {
        config.validate()?;
        bounds.validate()?;
        let mut stats = RoadmapStats::default();

        // 1. Sample: uniform collision-free points (rejection sampling).
        let mut rng = seeding::stream(config.seed, PRM_SALT, 0);
        let max_draws = config
            .num_samples
            .saturating_mul(config.max_tries_per_sample);
        let mut nodes = Vec::with_capacity(config.num_samples);
        let watch = Watch::start();
        while nodes.len() < config.num_samples && stats.draws < max_draws {
            if watch.interrupted() {
                stats.interrupted = true;
                break;
            }
            stats.draws += 1;
            let p = bounds.sample(&mut rng);
            if checker.is_free(p) {
                nodes.push(p);
            }
        }
        let clearance: Vec<f32> = nodes.iter().map(|&p| checker.clearance(p)).collect();
        let min_clearance = clearance.iter().copied().fold(f32::INFINITY, f32::min);

        // 2. Connect each node to its k nearest free neighbours. An edge found from its
        // other end counts towards this node's k without a second check; so does a known
        // blocked pair.
        let mut adjacency: Vec<Vec<(u32, f32)>> = vec![Vec::new(); nodes.len()];
        let mut blocked: HashSet<(u32, u32)> = HashSet::new();
        let grid = Grid::new(&nodes);
        let mut scratch = Vec::new();
        for i in 0..nodes.len() {
            if watch.interrupted() {
                stats.interrupted = true;
                break;
            }
            let mut found = 0;
            grid.for_each_nearest(
                &nodes,
                nodes[i],
                config.max_edge_length,
                None,
                &mut scratch,
                |j, length| {
                    if j == i {
                        return true;
                    }
                    let pair = (i.min(j) as u32, i.max(j) as u32);
                    let known = adjacency[i].iter().any(|&(m, _)| m as usize == j);
                    if known {
                        found += 1;
                    } else if !blocked.contains(&pair) {
                        let edge =
                            Edge::new((nodes[i], clearance[i]), (nodes[j], clearance[j]), length);
                        if edge.is_free(checker, min_clearance, &mut stats) {
                            adjacency[i].push((j as u32, length));
                            adjacency[j].push((i as u32, length));
                            stats.num_edges += 1;
                            found += 1;
                        } else {
                            blocked.insert(pair);
                        }
                    }
                    found < config.k_neighbours
                },
            );
        }
        stats.num_nodes = nodes.len();
        Ok(Prm {
            config: config.clone(),
            nodes,
            clearance,
            adjacency,
            grid,
            stats,
        })
    }

    /// The configuration the roadmap was built with.
    pub fn config(&self) -> &PrmConfig {
        &self.config
    }

    /// Node positions, in metres.
    pub fn nodes(&self) -> &[[f32; 2]] {
        &self.nodes
    }

    /// The undirected edges `(i, j)`, `i < j`, as node indices.
    pub fn edges(&self) -> impl Iterator<Item = (usize, usize)> + '_ {
        self.adjacency.iter().enumerate().flat_map(|(i, links)| {
            links
                .iter()
                .filter(move |&&(j, _)| i < j as usize)
                .map(move |&(j, _)| (i, j as usize))
        })
    }

    /// Counts of the build (nodes, edges, draws, checks).
    pub fn stats(&self) -> RoadmapStats {
        self.stats
    }

    /// The shortest roadmap path from `start` to `goal` (metres), or why there is none.
    ///
    /// `checker` must be the one the roadmap was built with. Start and goal are linked to
    /// their `k` nearest free neighbours (each other included) by the rule of the build.
    pub fn plan(&self, checker: &CollisionChecker, start: [f32; 2], goal: [f32; 2]) -> PrmOutcome {
        if !checker.is_free(start) {
            return PrmOutcome::NoPath(NoPathReason::StartInCollision);
        }
        if !checker.is_free(goal) {
            return PrmOutcome::NoPath(NoPathReason::GoalInCollision);
        }
        // Query nodes: the roadmap, then the start (index n) and the goal (index n + 1).
        let n = self.nodes.len();
        let (s, g) = (n, n + 1);
        let point = |i: usize| match i {
            i if i < n => self.nodes[i],
            i if i == s => start,
            _ => goal,
        };
        let (start_clearance, goal_clearance) = (checker.clearance(start), checker.clearance(goal));
        let clearance = |i: usize| match i {
            i if i < n => self.clearance[i],
            i if i == s => start_clearance,
            _ => goal_clearance,
        };
        let min_clearance = self
            .clearance
            .iter()
            .fold(start_clearance.min(goal_clearance), |m, &c| m.min(c));

        // Link start and goal as the build links a node; each is the other's candidate too.
        let mut stats = RoadmapStats::default();
        let mut scratch = Vec::new();
        let mut link = |i: usize, other: usize| {
            let mut links: Vec<(u32, f32)> = Vec::new();
            self.grid.for_each_nearest(
                &self.nodes,
                point(i),
                self.config.max_edge_length,
                Some((other, point(other))),
                &mut scratch,
                |j, length| {
                    let edge =
                        Edge::new((point(i), clearance(i)), (point(j), clearance(j)), length);
                    if edge.is_free(checker, min_clearance, &mut stats) {
                        links.push((j as u32, length));
                    }
                    links.len() < self.config.k_neighbours
                },
            );
            links
        };
        let mut start_links = link(s, g);
        let goal_links = link(g, s);
        // Dijkstra runs from the start and stops at the goal, so it needs the start's own
        // edges, the roadmap's, and the goal's edges read backwards (into the goal).
        let mut into_goal = vec![f32::INFINITY; n];
        for &(j, length) in &goal_links {
            match j as usize {
                j if j < n => into_goal[j] = length,
                j if j == s && !start_links.iter().any(|&(m, _)| m as usize == g) => {
                    start_links.push((g as u32, length));
                }
                _ => {}
            }
        }

        // 3. Dijkstra on Euclidean edge lengths (PythonRobotics' `dijkstra_planning`).
        let neighbours = |u: usize, visit: &mut dyn FnMut(usize, f32)| {
            if u == s {
                start_links
                    .iter()
                    .for_each(|&(v, length)| visit(v as usize, length));
            } else {
                self.adjacency[u]
                    .iter()
                    .for_each(|&(v, length)| visit(v as usize, length));
                if into_goal[u].is_finite() {
                    visit(g, into_goal[u]);
                }
            }
        };
        match dijkstra(n + 2, s, g, neighbours) {
            Some((order, length)) => PrmOutcome::Found(PrmPath {
                waypoints: order.into_iter().map(point).collect(),
                length,
            }),
            None => PrmOutcome::NoPath(NoPathReason::Disconnected),
        }
    }
}

/// A candidate edge `a → b` and a lower bound of the disc's clearance along it.
struct Edge {
    a: [f32; 2],
    b: [f32; 2],
    /// `(c(a) + c(b) − L) / 2`: clearance is 1-Lipschitz, so no point of the edge has less.
    bound: f32,
}

impl Edge {
    /// The edge between two points given with their clearances, `length` apart.
    fn new(a: ([f32; 2], f32), b: ([f32; 2], f32), length: f32) -> Edge {
        Edge {
            a: a.0,
            b: b.0,
            bound: 0.5 * (a.1 + b.1 - length),
        }
    }

    /// Whether the swept disc touches nothing: by the certificate when it applies, else by
    /// parry's exact capsule test. `min_clearance` is the smallest node clearance.
    fn is_free(
        &self,
        checker: &CollisionChecker,
        min_clearance: f32,
        stats: &mut RoadmapStats,
    ) -> bool {
        if self.bound >= min_clearance + CERTIFICATE_MARGIN {
            stats.certified_edges += 1;
            return true;
        }
        stats.capsule_checks += 1;
        checker.is_segment_free(self.a, self.b)
    }
}

/// An entry of Dijkstra's open set, ordered so that `BinaryHeap` pops the lowest cost
/// (ties by the lower node index, for determinism).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Open {
    cost: f32,
    node: usize,
}

impl Eq for Open {}

impl Ord for Open {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .cost
            .total_cmp(&self.cost)
            .then(other.node.cmp(&self.node))
    }
}

impl PartialOrd for Open {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

/// Dijkstra's shortest path from `source` to `target` over `num_nodes` nodes, with
/// `neighbours(u, visit)` calling `visit(v, length)` for each edge `u → v`.
///
/// Returns the nodes from `source` to `target` and the path length, or `None`.
fn dijkstra(
    num_nodes: usize,
    source: usize,
    target: usize,
    neighbours: impl Fn(usize, &mut dyn FnMut(usize, f32)),
) -> Option<(Vec<usize>, f32)> {
    let mut cost = vec![f32::INFINITY; num_nodes];
    let mut parent = vec![usize::MAX; num_nodes];
    let mut open = BinaryHeap::new();
    cost[source] = 0.0;
    open.push(Open {
        cost: 0.0,
        node: source,
    });
    while let Some(Open { cost: c, node: u }) = open.pop() {
        if c > cost[u] {
            continue; // a stale entry: u was reached more cheaply since
        }
        if u == target {
            let mut order = vec![target];
            while let Some(&last) = order.last() {
                if last == source {
                    break;
                }
                order.push(parent[last]);
            }
            order.reverse();
            return Some((order, c));
        }
        neighbours(u, &mut |v, length| {
            let through_u = c + length;
            if through_u < cost[v] {
                cost[v] = through_u;
                parent[v] = u;
                open.push(Open {
                    cost: through_u,
                    node: v,
                });
            }
        });
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::baselines::distance;
    use dualgf_sim::navigation::{BoxObstacle, NavigationTask, samplers};

    fn nav() -> NavigationConfig {
        NavigationConfig::default()
    }

    #[test]
    fn dijkstra_finds_the_shortest_of_two_routes() {
        // 0 → 1 → 3 costs 2; 0 → 2 → 3 costs 1.5.
        let edges = [(0, 1, 1.0), (1, 3, 1.0), (0, 2, 0.5), (2, 3, 1.0)];
        let neighbours = |u: usize, visit: &mut dyn FnMut(usize, f32)| {
            for &(a, b, w) in &edges {
                if a == u {
                    visit(b, w);
                } else if b == u {
                    visit(a, w);
                }
            }
        };
        let (order, length) = dijkstra(5, 0, 3, neighbours).unwrap();
        assert_eq!(order, vec![0, 2, 3]);
        assert_eq!(length, 1.5);
        assert!(
            dijkstra(5, 0, 4, neighbours).is_none(),
            "node 4 is isolated"
        );
        assert_eq!(dijkstra(5, 2, 2, neighbours).unwrap(), (vec![2], 0.0));
    }

    #[test]
    fn every_roadmap_edge_passes_the_exact_capsule_test() {
        // The clearance certificate must never accept an edge that parry rejects.
        let cfg = nav();
        let scenes =
            samplers::initial_scenes(&cfg, NavigationTask::NavigationDynamic, 6, 3).unwrap();
        let config = PrmConfig {
            num_samples: 500,
            ..PrmConfig::default()
        };
        for scene in &scenes {
            let checker = CollisionChecker::new(&cfg, &scene.obstacles);
            let prm = Prm::build(&checker, &config, SampleBounds::arena(&cfg)).unwrap();
            let stats = prm.stats();
            assert_eq!(stats.num_nodes, 500);
            assert!(
                stats.certified_edges > 0 && stats.capsule_checks > 0,
                "{stats:?}"
            );
            assert_eq!(prm.edges().count(), stats.num_edges);
            for (i, j) in prm.edges() {
                let (a, b) = (prm.nodes()[i], prm.nodes()[j]);
                assert!(checker.is_segment_free(a, b), "edge {a:?} → {b:?}");
                assert!(distance(a, b) < config.max_edge_length);
            }
        }
    }

    #[test]
    fn every_node_has_at_least_k_edges_when_space_allows() {
        let cfg = nav();
        let checker = CollisionChecker::new(&cfg, &[]);
        let config = PrmConfig {
            num_samples: 300,
            ..PrmConfig::default()
        };
        let prm = Prm::build(&checker, &config, SampleBounds::arena(&cfg)).unwrap();
        let mut degree = vec![0; prm.nodes().len()];
        for (i, j) in prm.edges() {
            degree[i] += 1;
            degree[j] += 1;
        }
        assert!(
            degree.iter().all(|&d| d >= config.k_neighbours),
            "{:?}",
            degree.iter().min()
        );
    }

    #[test]
    fn invalid_configs_are_refused() {
        let cfg = nav();
        let checker = CollisionChecker::new(&cfg, &[]);
        let bounds = SampleBounds::arena(&cfg);
        let bad_k = PrmConfig {
            k_neighbours: 0,
            ..PrmConfig::default()
        };
        assert_eq!(
            Prm::build(&checker, &bad_k, bounds).unwrap_err().what,
            "k_neighbours"
        );
        let bad_len = PrmConfig {
            max_edge_length: f32::NAN,
            ..PrmConfig::default()
        };
        assert!(Prm::build(&checker, &bad_len, bounds).is_err());
        let flipped = SampleBounds {
            min: [0.1, 0.0],
            max: [0.0, 0.1],
        };
        assert!(Prm::build(&checker, &PrmConfig::default(), flipped).is_err());
    }

    #[test]
    fn a_full_arena_gives_an_empty_roadmap_not_a_hang() {
        let cfg = nav();
        let wall = BoxObstacle {
            center: [0.0, 0.0],
            yaw: 0.0,
            side: 1.0,
        };
        let checker = CollisionChecker::new(&cfg, &[wall]);
        let config = PrmConfig {
            num_samples: 50,
            max_tries_per_sample: 10,
            ..PrmConfig::default()
        };
        let prm = Prm::build(&checker, &config, SampleBounds::arena(&cfg)).unwrap();
        assert_eq!(prm.stats().num_nodes, 0);
        assert_eq!(prm.stats().draws, 500);
        assert_eq!(
            prm.plan(&checker, [0.0, 0.0], [0.1, 0.1]),
            PrmOutcome::NoPath(NoPathReason::StartInCollision)
        );
    }
}
