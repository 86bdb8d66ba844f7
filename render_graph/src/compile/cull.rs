//! Step 2: cull. Drops nodes whose feature the scene lacks, nodes that depend on those, and nodes
//! whose writes reach no graph output and no state that outlives the frame.

use std::collections::{HashMap, HashSet};

use crate::desc::{Access, Graph, Lifetime, ResourceId};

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
            CullReason::InputCulled { node } => {
                write!(f, "reads the output of culled node `{node}`")
            }
            CullReason::OutputUnused => {
                write!(f, "no output, persistent or imported resource depends on it")
            }
        }
    }
}

/// The live nodes (`live[n]`) and, for each culled one, why.
#[derive(Clone, Debug, PartialEq)]
pub struct Culling {
    pub live: Vec<bool>,
    pub culled: Vec<(usize, CullReason)>,
    /// Outputs that only culled nodes would have made.
    pub missing_outputs: Vec<(ResourceId, u32)>,
}

/// Where a version of a resource comes from once culling is known.
enum Source {
    /// The contents at the start of the frame.
    Initial,
    Node(usize),
    /// Overwritten by a culled node: not available.
    Culled(usize),
}

/// Follows version `v` of `r` back to the node that really makes it. A culled node that updated
/// `r` in place (read-write) passes its input through unchanged, so its output version is the
/// input version.
fn resolve(
    graph: &Graph,
    producers: &HashMap<(ResourceId, u32), usize>,
    culled: &[bool],
    r: ResourceId,
    mut v: u32,
) -> Source {
    loop {
        let Some(&p) = producers.get(&(r, v)) else { return Source::Initial };
        if !culled[p] {
            return Source::Node(p);
        }
        let in_place = graph.nodes[p]
            .uses
            .iter()
            .any(|u| u.resource == r && u.version + 1 == v && u.access == Access::ShaderReadWrite);
        if !in_place {
            return Source::Culled(p);
        }
        v -= 1;
    }
}

/// Culls `graph` (already validated) for `features`. Feature-culled nodes take their readers
/// with them, except where they only updated a resource in place: then readers see the version
/// before the update.
pub fn cull(
    graph: &Graph,
    producers: &HashMap<(ResourceId, u32), usize>,
    features: &HashSet<String>,
) -> Culling {
    let n = graph.nodes.len();
    let mut reason: Vec<Option<CullReason>> = vec![None; n];
    for (i, node) in graph.nodes.iter().enumerate() {
        if let Some(f) = &node.feature {
            if !features.contains(f) {
                reason[i] = Some(CullReason::FeatureMissing(f.clone()));
            }
        }
    }
    // Feature culling flows downstream to a fixed point.
    loop {
        let culled: Vec<bool> = reason.iter().map(Option::is_some).collect();
        let mut changed = false;
        for (i, node) in graph.nodes.iter().enumerate() {
            if reason[i].is_some() {
                continue;
            }
            for u in node.uses.iter().filter(|u| u.access.reads()) {
                if let Source::Culled(p) = resolve(graph, producers, &culled, u.resource, u.version)
                {
                    reason[i] = Some(CullReason::InputCulled { node: graph.nodes[p].name.clone() });
                    changed = true;
                    break;
                }
            }
        }
        if !changed {
            break;
        }
    }
    let culled: Vec<bool> = reason.iter().map(Option::is_some).collect();
    // Roots: the makers of the outputs, and live nodes that write state outliving the frame.
    let mut needed = vec![false; n];
    let mut stack = Vec::new();
    let mut missing_outputs = Vec::new();
    for &(r, v) in &graph.outputs {
        match resolve(graph, producers, &culled, r, v) {
            Source::Node(p) => stack.push(p),
            Source::Culled(_) => missing_outputs.push((r, v)),
            Source::Initial => {}
        }
    }
    for (i, node) in graph.nodes.iter().enumerate() {
        let keeps_state = node.uses.iter().filter(|u| u.access.writes()).any(|u| {
            match graph.resource(u.resource).lifetime {
                Lifetime::Persistent { .. } => true,
                Lifetime::Imported { after, .. } => after != Access::None,
                Lifetime::Transient => false,
            }
        });
        if keeps_state && !culled[i] {
            stack.push(i);
        }
    }
    while let Some(i) = stack.pop() {
        if std::mem::replace(&mut needed[i], true) {
            continue;
        }
        for u in graph.nodes[i].uses.iter().filter(|u| u.access.reads()) {
            if let Source::Node(p) = resolve(graph, producers, &culled, u.resource, u.version) {
                stack.push(p);
            }
        }
    }
    let mut out = Culling { live: vec![false; n], culled: Vec::new(), missing_outputs };
    for i in 0..n {
        match (&reason[i], needed[i]) {
            (None, true) => out.live[i] = true,
            (Some(r), _) => out.culled.push((i, r.clone())),
            (None, false) => out.culled.push((i, CullReason::OutputUnused)),
        }
    }
    out
}
