//! Step 1: validate. Every way a graph can be wrong, as a typed error naming node and resource.

use std::collections::{HashMap, HashSet};

use crate::desc::{Access, Dispatch, Graph, Lifetime, ResourceDesc, ResourceId, ResourceKind};

/// Why a graph does not compile.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CompileError {
    #[error("two {what}s are named `{name}`")]
    DuplicateName { what: &'static str, name: String },
    #[error("node `{node}` uses resource #{index}, which does not exist")]
    UnknownResource { node: String, index: u32 },
    #[error("node `{node}` reads `{resource}` version {version}, which no node writes")]
    ReadWithoutWriter { node: String, resource: String, version: u32 },
    #[error("`{resource}` version {version} is written by both `{first}` and `{second}`")]
    MultipleWriters { resource: String, version: u32, first: String, second: String },
    #[error("the graph has a cycle through nodes {}", .nodes.join(" → "))]
    Cycle { nodes: Vec<String> },
    #[error("node `{node}` uses `{resource}` as {expected:?}, but it is {found:?}")]
    KindMismatch { node: String, resource: String, expected: ResourceKind, found: ResourceKind },
    #[error("node `{node}` dispatches indirectly from `{resource}` at offset {offset}: needs {needed} bytes, the buffer has {size}")]
    IndirectTooSmall { node: String, resource: String, offset: u64, needed: u64, size: u64 },
    #[error("node `{node}` dispatches indirectly from `{resource}` without declaring an IndirectRead use of it")]
    IndirectNotDeclared { node: String, resource: String },
    #[error("node `{node}` writes `{resource}`, which is a read-only history view")]
    WriteToHistory { node: String, resource: String },
    #[error("resource `{resource}` has format {format}, which the graph does not support")]
    UnsupportedFormat { resource: String, format: String },
    #[error("resource `{resource}` is empty (size or extent 0)")]
    EmptyResource { resource: String },
    #[error("output `{resource}` version {version} is never produced")]
    OutputNotProduced { resource: String, version: u32 },
    #[error("node `{node}` uses `{resource}` with access {access:?}, which a node cannot use")]
    BadAccess { node: String, resource: String, access: Access },
    /// A raster node needs a fragment shader and a draw; a compute node neither.
    #[error("node `{node}`: {message}")]
    BadRaster { node: String, message: String },
}

/// Which node produces version `v` of each resource (the node whose writing use reads `v − 1`).
pub(crate) fn producers(graph: &Graph) -> Result<HashMap<(ResourceId, u32), usize>, CompileError> {
    let mut out: HashMap<(ResourceId, u32), usize> = HashMap::new();
    for (n, node) in graph.nodes.iter().enumerate() {
        for u in node.uses.iter().filter(|u| u.access.writes()) {
            let key = (u.resource, u.version + 1);
            if let Some(&first) = out.get(&key) {
                if first != n {
                    return Err(CompileError::MultipleWriters {
                        resource: graph.resource(u.resource).name.clone(),
                        version: u.version + 1,
                        first: graph.nodes[first].name.clone(),
                        second: node.name.clone(),
                    });
                }
            }
            out.insert(key, n);
        }
    }
    Ok(out)
}

/// Dependency edges `(before, after)`: read-after-write, write-after-read, write-after-write.
pub(crate) fn dependency_edges(
    graph: &Graph,
    producers: &HashMap<(ResourceId, u32), usize>,
) -> Vec<(usize, usize)> {
    let mut edges = HashSet::new();
    for (n, node) in graph.nodes.iter().enumerate() {
        for u in &node.uses {
            // This use sees version u.version: after its producer.
            if let Some(&p) = producers.get(&(u.resource, u.version)) {
                if p != n {
                    edges.insert((p, n));
                }
            }
            // Whoever makes the next version must wait for this use (WAR / WAW).
            if let Some(&next) = producers.get(&(u.resource, u.version + 1)) {
                if next != n {
                    edges.insert((n, next));
                }
            }
        }
    }
    let mut v: Vec<_> = edges.into_iter().collect();
    v.sort_unstable();
    v
}

/// Checks names, resource references, kinds, versions, indirect arguments and acyclicity.
pub fn validate(graph: &Graph) -> Result<(), CompileError> {
    let mut names = HashSet::new();
    for r in &graph.resources {
        if !names.insert(r.name.as_str()) {
            return Err(CompileError::DuplicateName { what: "resource", name: r.name.clone() });
        }
        match r.desc {
            ResourceDesc::Buffer(b) if b.size == 0 => {
                return Err(CompileError::EmptyResource { resource: r.name.clone() })
            }
            ResourceDesc::Image(i) if i.width == 0 || i.height == 0 => {
                return Err(CompileError::EmptyResource { resource: r.name.clone() })
            }
            ResourceDesc::Image(i) if i.texel_bytes().is_none() => {
                return Err(CompileError::UnsupportedFormat {
                    resource: r.name.clone(),
                    format: format!("{:?}", i.format),
                })
            }
            _ => {}
        }
    }
    let mut names = HashSet::new();
    for n in &graph.nodes {
        if !names.insert(n.name.as_str()) {
            return Err(CompileError::DuplicateName { what: "node", name: n.name.clone() });
        }
    }
    let count = graph.resources.len() as u32;
    for node in &graph.nodes {
        let res_ids = node.uses.iter().map(|u| u.resource).chain(match node.dispatch {
            Dispatch::FromExtent { resource, .. } => Some(resource),
            other => other.indirect_buffer(),
        });
        for r in res_ids {
            if r.0 >= count {
                return Err(CompileError::UnknownResource { node: node.name.clone(), index: r.0 });
            }
        }
        let bad_raster = |message: &str| {
            Err(CompileError::BadRaster { node: node.name.clone(), message: message.into() })
        };
        match (node.fragment.is_some(), node.dispatch.draw_extent()) {
            (true, Some(extent)) if extent.contains(&0) => {
                return bad_raster("its draw has an empty render area")
            }
            (true, Some(_)) | (false, None) => {}
            (true, None) => {
                return bad_raster("it has a fragment shader but dispatches instead of drawing")
            }
            (false, Some(_)) => return bad_raster("it draws but has no fragment shader"),
        }
        for u in &node.uses {
            let res = graph.resource(u.resource);
            // Barriers across frames and imports assume compute work on either side.
            if node.fragment.is_some()
                && (res.lifetime != Lifetime::Transient || res.desc.kind() != ResourceKind::Buffer)
            {
                return bad_raster(&format!(
                    "a raster node may use transient buffers only, and `{}` is not one",
                    res.name
                ));
            }
            if u.access == Access::None || u.access == Access::Transfer {
                return Err(CompileError::BadAccess {
                    node: node.name.clone(),
                    resource: res.name.clone(),
                    access: u.access,
                });
            }
            if u.access.writes() && res.history_of.is_some() {
                return Err(CompileError::WriteToHistory {
                    node: node.name.clone(),
                    resource: res.name.clone(),
                });
            }
            if u.access == Access::IndirectRead && res.desc.kind() != ResourceKind::Buffer {
                return Err(CompileError::KindMismatch {
                    node: node.name.clone(),
                    resource: res.name.clone(),
                    expected: ResourceKind::Buffer,
                    found: res.desc.kind(),
                });
            }
        }
        if let Dispatch::Indirect { buffer, offset }
        | Dispatch::DrawIndirect { buffer, offset, .. } = node.dispatch
        {
            let res = graph.resource(buffer);
            let ResourceDesc::Buffer(b) = res.desc else {
                return Err(CompileError::KindMismatch {
                    node: node.name.clone(),
                    resource: res.name.clone(),
                    expected: ResourceKind::Buffer,
                    found: ResourceKind::Image,
                });
            };
            // VkDispatchIndirectCommand: 3 words; VkDrawIndirectCommand: 4.
            let needed = offset
                + if matches!(node.dispatch, Dispatch::DrawIndirect { .. }) { 16 } else { 12 };
            if b.size < needed {
                return Err(CompileError::IndirectTooSmall {
                    node: node.name.clone(),
                    resource: res.name.clone(),
                    offset,
                    needed,
                    size: b.size,
                });
            }
            if !node.uses.iter().any(|u| u.resource == buffer && u.access == Access::IndirectRead) {
                return Err(CompileError::IndirectNotDeclared {
                    node: node.name.clone(),
                    resource: res.name.clone(),
                });
            }
        }
    }

    let producers = producers(graph)?;
    // Version 0 is the contents at the start of the frame: only resources that outlive a frame
    // have any. Every later version needs its producer.
    let has_initial = |r: ResourceId| !matches!(graph.resource(r).lifetime, Lifetime::Transient);
    for node in &graph.nodes {
        for u in node.uses.iter().filter(|u| u.access.reads()) {
            let ok = if u.version == 0 {
                has_initial(u.resource)
            } else {
                producers.contains_key(&(u.resource, u.version))
            };
            if !ok {
                return Err(CompileError::ReadWithoutWriter {
                    node: node.name.clone(),
                    resource: graph.resource(u.resource).name.clone(),
                    version: u.version,
                });
            }
        }
    }
    for &(r, v) in &graph.outputs {
        if r.0 >= count {
            return Err(CompileError::UnknownResource { node: "<outputs>".into(), index: r.0 });
        }
        let initial = v == 0 && has_initial(r);
        if !initial && !producers.contains_key(&(r, v)) {
            return Err(CompileError::OutputNotProduced {
                resource: graph.resource(r).name.clone(),
                version: v,
            });
        }
    }
    let edges = dependency_edges(graph, &producers);
    if let Err(cycle) = super::order::topological(graph.nodes.len(), &edges, |_| true) {
        return Err(CompileError::Cycle {
            nodes: cycle.into_iter().map(|n| graph.nodes[n].name.clone()).collect(),
        });
    }
    Ok(())
}
