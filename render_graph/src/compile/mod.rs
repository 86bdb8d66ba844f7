//! `compile(graph, features)`: named steps, each a plain function tested on its own —
//! [`validate`](fn@validate), [`cull`](fn@cull), [`order`](order::topological), [`alias`](fn@alias), [`synchronize`],
//! [`descriptor_layouts`].

pub mod alias;
pub mod cull;
pub mod layout;
pub mod order;
pub mod sync;
pub mod validate;

use std::collections::{BTreeSet, HashSet};

use ash::vk;

pub use alias::{alias, Aliasing, Slot};
pub use cull::{cull, CullReason, Culling};
pub use layout::descriptor_layouts;
pub use sync::{synchronize, Barrier, Hazard, Synchronization};
pub use validate::{validate, CompileError};

use crate::desc::Graph;

/// A graph ready to execute: the live nodes in order with their barriers, where every transient
/// lives, and each node's descriptor layout.
#[derive(Clone, Debug)]
pub struct CompiledGraph {
    pub graph: Graph,
    pub features: BTreeSet<String>,
    /// Live nodes in execution order (indices into `graph.nodes`).
    pub order: Vec<usize>,
    pub culling: Culling,
    pub aliasing: Aliasing,
    pub sync: Synchronization,
    /// Descriptor types of set 0, per entry of `order`.
    pub layouts: Vec<Vec<vk::DescriptorType>>,
}

impl CompiledGraph {
    /// Whether node `name` survived culling.
    pub fn runs(&self, name: &str) -> bool {
        self.order.iter().any(|&n| self.graph.nodes[n].name == name)
    }

    /// Whether resource `name` gets memory: a transient or persistent resource some live node
    /// uses (a persistent resource and its history count as one), or an import.
    pub fn allocates(&self, name: &str) -> bool {
        self.graph.resources.iter().enumerate().any(|(i, r)| r.name == name && self.allocates_id(i))
    }

    /// [`CompiledGraph::allocates`] by resource index.
    pub fn allocates_id(&self, r: usize) -> bool {
        use crate::desc::Lifetime;
        let res = &self.graph.resources[r];
        match res.lifetime {
            Lifetime::Transient => self.aliasing.slot[r].is_some(),
            Lifetime::Imported { .. } => true,
            Lifetime::Persistent { .. } => {
                let owner = res.history_of.map_or(r, |o| o.0 as usize);
                self.used(owner)
                    || self
                        .graph
                        .history_of(crate::desc::ResourceId(owner as u32))
                        .is_some_and(|h| self.used(h.0 as usize))
            }
        }
    }

    /// Whether a live node binds resource `r` or reads dispatch arguments from it.
    pub fn used(&self, r: usize) -> bool {
        self.order.iter().any(|&n| {
            let node = &self.graph.nodes[n];
            node.uses.iter().any(|u| u.resource.0 as usize == r)
                || node.dispatch.indirect_buffer().is_some_and(|b| b.0 as usize == r)
        })
    }

    /// Number of barriers in the frame.
    pub fn barrier_count(&self) -> usize {
        self.sync.before.iter().map(Vec::len).sum::<usize>() + self.sync.after_all.len()
    }
}

/// Validates, culls for `features`, orders, aliases transients, derives barriers and layouts.
pub fn compile(graph: &Graph, features: &[&str]) -> Result<CompiledGraph, CompileError> {
    validate(graph)?;
    let producers = validate::producers(graph)?;
    let features: HashSet<String> = features.iter().map(|s| s.to_string()).collect();
    let culling = cull(graph, &producers, &features);
    if let Some(&(r, version)) = culling.missing_outputs.first() {
        return Err(CompileError::OutputNotProduced {
            resource: graph.resource(r).name.clone(),
            version,
        });
    }
    let edges = validate::dependency_edges(graph, &producers);
    let order =
        order::topological(graph.nodes.len(), &edges, |n| culling.live[n]).map_err(|cycle| {
            CompileError::Cycle {
                nodes: cycle.into_iter().map(|n| graph.nodes[n].name.clone()).collect(),
            }
        })?;
    let aliasing = alias(graph, &order);
    let sync = synchronize(graph, &order, Some(&aliasing));
    let layouts = descriptor_layouts(graph, &order);
    Ok(CompiledGraph {
        graph: graph.clone(),
        features: features.into_iter().collect(),
        order,
        culling,
        aliasing,
        sync,
        layouts,
    })
}
