//! The state layout: which entries of a state vector the planner moves.

use crate::{SimError, SimResult};

/// What a segment of the state is to the planner (§4.4 of the paper).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Role {
    /// Part of `s_a`: moved by the planner, returned a gradient by the score fields.
    Agent,
    /// Part of `s_c`: observed, fixed during planning (goal, obstacles, class labels).
    Condition,
    /// One entry, 1 where the object it closes is in the scene and 0 where its slot is
    /// padding: it gates the agent segments since the previous presence segment. Scenes of
    /// different object counts then share one layout of the largest count, and a batch mixes
    /// them (see [`StateLayout::mask_agent`]). Part of `s_c`.
    Presence,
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

    /// A presence entry (width 1) gating the agent segments before it.
    pub fn presence(name: impl Into<String>) -> Self {
        Segment {
            name: name.into(),
            width: 1,
            role: Role::Presence,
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
        if let Some(s) = segments
            .iter()
            .find(|s| s.role == Role::Presence && s.width != 1)
        {
            return Err(SimError::InvalidScene(format!(
                "invalid state layout: presence segment {:?} must have width 1",
                s.name
            )));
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

    /// For each entry of the agent part `s_a`, the state column of the presence entry that
    /// gates it (`None`: always present).
    pub fn agent_gates(&self) -> Vec<Option<usize>> {
        let mut gates = Vec::with_capacity(self.agent_dim());
        let mut open = 0; // agent entries since the last presence segment
        let mut column = 0;
        for s in &self.segments {
            match s.role {
                Role::Agent => {
                    gates.extend(std::iter::repeat_n(None, s.width));
                    open += s.width;
                }
                Role::Presence => {
                    let n = gates.len();
                    for g in &mut gates[n - open..] {
                        *g = Some(column);
                    }
                    open = 0;
                }
                Role::Condition => {}
            }
            column += s.width;
        }
        gates
    }

    /// Whether some agent entries are gated by a presence entry (states of this layout may
    /// carry padding slots).
    pub fn has_presence(&self) -> bool {
        self.segments.iter().any(|s| s.role == Role::Presence)
    }

    /// Zeroes the entries of `values` (`B × d_a`, agent-part order: scores, steps,
    /// velocities) that belong to absent objects of the matching rows of `states`
    /// (`B × d`), so that a padding slot is never moved and never counts in a norm.
    /// `gates` is [`agent_gates`](Self::agent_gates).
    pub fn mask_agent(&self, gates: &[Option<usize>], states: &[f32], values: &mut [f32]) {
        let (d, da) = (self.dim(), gates.len());
        for (row, out) in states.chunks_exact(d).zip(values.chunks_exact_mut(da)) {
            for (v, gate) in out.iter_mut().zip(gates) {
                if let Some(c) = gate
                    && row[*c] < 0.5
                {
                    *v = 0.0;
                }
            }
        }
    }

    /// A compact, stable description such as `*agent:2,goal:2,obstacle0:5,...` (`*` marks
    /// agent segments, `?` presence entries), stored with examples and exported fields so
    /// that files made for another layout are refused.
    pub fn signature(&self) -> String {
        self.segments
            .iter()
            .map(|s| {
                let mark = match s.role {
                    Role::Agent => "*",
                    Role::Presence => "?",
                    Role::Condition => "",
                };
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
    fn presence_entries_gate_the_agent_segments_before_them() {
        let mut segments = vec![Segment::condition("wall", 2)];
        for i in 0..2 {
            segments.push(Segment::agent(format!("obj{i}"), 3));
            segments.push(Segment::condition(format!("size{i}"), 2));
            segments.push(Segment::presence(format!("present{i}")));
        }
        segments.push(Segment::agent("free", 1));
        let layout = StateLayout::new(segments, 2).unwrap();
        assert_eq!(layout.dim(), 2 + 2 * 6 + 1);
        let gates = layout.agent_gates();
        assert_eq!(
            gates,
            vec![
                Some(7),
                Some(7),
                Some(7),
                Some(13),
                Some(13),
                Some(13),
                None
            ]
        );
        assert!(layout.has_presence());
        assert_eq!(
            layout.signature(),
            "wall:2,*obj0:3,size0:2,?present0:1,*obj1:3,size1:2,?present1:1,*free:1"
        );
        // Row 0 has both objects, row 1 only the first.
        let mut states = vec![0.0; 2 * layout.dim()];
        states[7] = 1.0;
        states[13] = 1.0;
        states[layout.dim() + 7] = 1.0;
        let mut values = vec![1.0; 2 * 7];
        layout.mask_agent(&gates, &states, &mut values);
        assert_eq!(&values[..7], &[1.0; 7]);
        assert_eq!(&values[7..], &[1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
        assert!(!interleaved().has_presence());
        assert!(
            StateLayout::new(
                vec![
                    Segment::agent("a", 1),
                    Segment {
                        name: "p".into(),
                        width: 2,
                        role: Role::Presence
                    }
                ],
                1
            )
            .is_err()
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
