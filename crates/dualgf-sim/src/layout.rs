//! The state layout: which entries of a state vector the planner moves.

use crate::{SimError, SimResult};

/// What a segment of the state is to the planner (§4.4 of the paper).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    /// Part of `s_a`: moved by the planner, returned a gradient by the score fields.
    Agent,
    /// Part of `s_c`: observed, fixed during planning (goal, obstacles, class labels).
    Condition,
}

/// One named, contiguous run of entries of a state vector.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Segment {
    /// Name, unique within the layout (e.g. `agent`, `goal`, `obstacle0`, `ball3`).
    pub name: String,
    /// Number of entries.
    pub width: usize,
    /// Agent or condition.
    pub role: Role,
}

impl Segment {
    /// An agent segment.
    pub fn agent(name: impl Into<String>, width: usize) -> Self {
        Segment {
            name: name.into(),
            width,
            role: Role::Agent,
        }
    }

    /// A condition segment.
    pub fn condition(name: impl Into<String>, width: usize) -> Self {
        Segment {
            name: name.into(),
            width,
            role: Role::Condition,
        }
    }
}

/// How a flat state vector `s` splits into the agent part `s_a` and the condition `s_c`.
///
/// The agent part need not lead: in Ball Rearrangement each ball's position (agent) is
/// followed by its class label (condition). `s_a` is the concatenation of the agent
/// segments in order; score fields return gradients and actions are velocities in that
/// order. `objects` is the number of objects (obstacles, balls) the scene holds, so that
/// families whose fields accept any object count can say how many a state carries.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct StateLayout {
    /// The segments, in state order.
    pub segments: Vec<Segment>,
    /// Number of objects in the scene.
    pub objects: usize,
}

impl StateLayout {
    /// A layout from its segments (names must be unique, widths ≥ 1, at least one agent
    /// segment).
    pub fn new(segments: Vec<Segment>, objects: usize) -> SimResult<Self> {
        let mut names = std::collections::HashSet::new();
        for s in &segments {
            if s.width == 0 || s.name.is_empty() || !names.insert(s.name.as_str()) {
                return Err(SimError::InvalidScene(format!(
                    "invalid state layout: segment {:?} (names must be unique and non-empty, \
                     widths >= 1)",
                    s.name
                )));
            }
        }
        if !segments.iter().any(|s| s.role == Role::Agent) {
            return Err(SimError::InvalidScene(
                "invalid state layout: no agent segment".to_string(),
            ));
        }
        Ok(StateLayout { segments, objects })
    }

    /// Full state dimension `d`.
    pub fn dim(&self) -> usize {
        self.segments.iter().map(|s| s.width).sum()
    }

    /// Dimension `d_a` of the agent part.
    pub fn agent_dim(&self) -> usize {
        self.agent_segments().map(|r| r.len()).sum()
    }

    /// Dimension of the condition part.
    pub fn condition_dim(&self) -> usize {
        self.dim() - self.agent_dim()
    }

    /// The column ranges of the agent segments, in order.
    pub fn agent_segments(&self) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
        let mut start = 0;
        self.segments.iter().filter_map(move |s| {
            let range = start..start + s.width;
            start += s.width;
            (s.role == Role::Agent).then_some(range)
        })
    }

    /// Every agent column, in `s_a` order.
    pub fn agent_columns(&self) -> Vec<usize> {
        self.agent_segments().flatten().collect()
    }

    /// Whether the agent part is exactly the leading `d_a` entries.
    pub fn agent_leads(&self) -> bool {
        self.agent_columns()
            .iter()
            .enumerate()
            .all(|(i, c)| i == *c)
    }

    /// Copies the agent part of every row of `states` (`B × d`) into `out` (`B × d_a`).
    pub fn gather_agent(&self, states: &[f32], out: &mut [f32]) {
        let (d, da) = (self.dim(), self.agent_dim());
        let ranges: Vec<_> = self.agent_segments().collect();
        for (row, dest) in states.chunks_exact(d).zip(out.chunks_exact_mut(da)) {
            let mut k = 0;
            for r in &ranges {
                dest[k..k + r.len()].copy_from_slice(&row[r.clone()]);
                k += r.len();
            }
        }
    }

    /// A compact, stable description such as `*agent:2,goal:2,obstacle0:5,...` (`*` marks
    /// agent segments), stored with examples and exported fields so that files made for
    /// another layout are refused.
    pub fn signature(&self) -> String {
        self.segments
            .iter()
            .map(|s| {
                let mark = if s.role == Role::Agent { "*" } else { "" };
                format!("{mark}{}:{}", s.name, s.width)
            })
            .collect::<Vec<_>>()
            .join(",")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn interleaved() -> StateLayout {
        let mut segments = Vec::new();
        for i in 0..3 {
            segments.push(Segment::agent(format!("ball{i}"), 2));
            segments.push(Segment::condition(format!("class{i}"), 1));
        }
        StateLayout::new(segments, 3).unwrap()
    }

    #[test]
    fn agent_columns_need_not_lead() {
        let layout = interleaved();
        assert_eq!((layout.dim(), layout.agent_dim()), (9, 6));
        assert_eq!(layout.agent_columns(), vec![0, 1, 3, 4, 6, 7]);
        assert!(!layout.agent_leads());
        let states: Vec<f32> = (0..18).map(|v| v as f32).collect();
        let mut agents = vec![0.0; 12];
        layout.gather_agent(&states, &mut agents);
        assert_eq!(
            agents,
            vec![0., 1., 3., 4., 6., 7., 9., 10., 12., 13., 15., 16.]
        );
        assert_eq!(
            layout.signature(),
            "*ball0:2,class0:1,*ball1:2,class1:1,*ball2:2,class2:1"
        );
    }

    #[test]
    fn bad_layouts_are_refused() {
        assert!(StateLayout::new(vec![Segment::condition("goal", 2)], 0).is_err());
        assert!(StateLayout::new(vec![Segment::agent("a", 0)], 0).is_err());
        assert!(
            StateLayout::new(vec![Segment::agent("a", 1), Segment::condition("a", 1)], 0).is_err()
        );
    }
}
