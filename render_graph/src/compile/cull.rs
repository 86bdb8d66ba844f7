//! Step 2: cull. Drops nodes whose feature the scene lacks, nodes that depend on those, and nodes
//! whose writes reach no graph output and no state that outlives the frame.

use std::collections::{HashMap, HashSet};

use crate::desc::{Graph, Lifetime, ResourceId};

/// Why a node was culled.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CullReason {
    /// The node runs only with this feature, which the compile features lack.
    FeatureMissing(String),
    /// The node reads what a culled node would have written.
    InputCulled { node: String },
    /// Nothing the node writes reaches a graph output, a persistent resource or an import.
    OutputUnused,
}

impl std::fmt::Display for CullReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CullReason::FeatureMissing(x) => write!(f, "feature `{x}` is off"),
            CullReason::InputCulled { node } => write!(f, "reads the output of culled node `{node}`"),
            CullReason::OutputUnused => write!(f, "no output, persistent or imported resource depends on it"),
        }
    }
}

/// The live nodes (`live[n]`) and, for each culled one, why.
#[derive(Clone, Debug, PartialEq)]
pub struct Culling {
    pub live: Vec<bool>,
    pub culled: Vec<(usize, CullReason)>,
}

/// Culls `graph` (already validated) for `features`.
pub fn cull(graph: &Graph, producers: &HashMap<(ResourceId, u32), usize>, features: &HashSet<String>) -> Culling {
    let n = graph.nodes.len();
    let mut reason: Vec<Option<CullReason>> = vec![None; n];
    for (i, node) in graph.nodes.iter().enumerate() {
        if let Some(f) = &node.feature {
            if !features.contains(f) {
                reason[i] = Some(CullReason::FeatureMissing(f.clone()));
            }
        }
    }
    // Feature culling flows downstream: a reader of a culled node's output cannot run either.
    // Producers come before readers in any valid order, so a fixed point is reached quickly.
    loop {
        let mut changed = false;
        for (i, node) in graph.nodes.iter().enumerate() {
            if reason[i].is_some() {
                continue;
            }
            for u in node.uses.iter().filter(|u| u.access.reads()) {
                if let Some(&p) = producers.get(&(u.resource, u.version)) {
                    if reason[p].is_some() {
                        reason[i] = Some(CullReason::InputCulled { node: graph.nodes[p].name.clone() });
                        changed = true;
                        break;
                    }
                }
            }
        }
        if !changed {
            break;
        }
    }
    // Roots: nodes that write an output version or any state that outlives the frame.
    let outputs: HashSet<(ResourceId, u32)> = graph.outputs.iter().copied().collect();
    let mut needed = vec![false; n];
    let mut stack = Vec::new();
    for (i, node) in graph.nodes.iter().enumerate() {
        if reason[i].is_some() {
            continue;
        }
        let root = node.uses.iter().filter(|u| u.access.writes()).any(|u| {
            let lifetime = graph.resource(u.resource).lifetime;
            outputs.contains(&(u.resource, u.version + 1))
                || matches!(lifetime, Lifetime::Persistent { .. })
                || matches!(lifetime, Lifetime::Imported { after, .. } if after != crate::desc::Access::None)
        });
        if root {
            needed[i] = true;
            stack.push(i);
        }
    }
    while let Some(i) = stack.pop() {
        for u in graph.nodes[i].uses.iter().filter(|u| u.access.reads()) {
            if let Some(&p) = producers.get(&(u.resource, u.version)) {
                if !needed[p] && reason[p].is_none() {
                    needed[p] = true;
                    stack.push(p);
                }
            }
        }
    }
    let mut culled = Vec::new();
    let mut live = vec![false; n];
    for i in 0..n {
        match (&reason[i], needed[i]) {
            (None, true) => live[i] = true,
            (Some(r), _) => culled.push((i, r.clone())),
            (None, false) => culled.push((i, CullReason::OutputUnused)),
        }
    }
    Culling { live, culled }
}
