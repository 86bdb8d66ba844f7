//! The compiled schedule as Graphviz dot and as JSON: nodes in order, culled nodes with reasons,
//! barriers, resources with sizes and aliasing slots.

use std::fmt::Write;

use crate::compile::CompiledGraph;
use crate::desc::{Lifetime, ResourceDesc};

fn lifetime_name(l: Lifetime) -> &'static str {
    match l {
        Lifetime::Transient => "transient",
        Lifetime::Persistent { history: true } => "persistent+history",
        Lifetime::Persistent { history: false } => "persistent",
        Lifetime::Imported { .. } => "imported",
    }
}

fn escape(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

/// Graphviz dot: live nodes as boxes in order, culled nodes dashed, resources as ellipses, edges
/// for reads and writes labelled with the version.
pub fn to_dot(c: &CompiledGraph) -> String {
    let g = &c.graph;
    let mut s =
        String::from("digraph render_graph {\n  rankdir=LR;\n  node [fontname=\"monospace\"];\n");
    for (pos, &n) in c.order.iter().enumerate() {
        let barriers = c.sync.before[pos].len();
        let _ = writeln!(
            s,
            "  n{n} [shape=box, label=\"{}. {}\\n{barriers} barrier(s)\"];",
            pos,
            escape(&g.nodes[n].name)
        );
    }
    for (n, why) in &c.culling.culled {
        let _ = writeln!(
            s,
            "  n{n} [shape=box, style=dashed, color=gray, label=\"{}\\nculled: {}\"];",
            escape(&g.nodes[*n].name),
            escape(&why.to_string())
        );
    }
    for (i, r) in g.resources.iter().enumerate() {
        let style = if c.aliasing.unused.contains(&i) { ", style=dashed, color=gray" } else { "" };
        let slot = c.aliasing.slot[i].map(|s| format!(" slot {s}")).unwrap_or_default();
        let _ = writeln!(
            s,
            "  r{i} [shape=ellipse{style}, label=\"{}\\n{} B {}{slot}\"];",
            escape(&r.name),
            r.desc.bytes(),
            lifetime_name(r.lifetime)
        );
    }
    for (n, node) in g.nodes.iter().enumerate() {
        for u in &node.uses {
            let r = u.resource.0;
            if u.access.reads() {
                let _ = writeln!(s, "  r{r} -> n{n} [label=\"v{}\"];", u.version);
            }
            if u.access.writes() {
                let _ = writeln!(s, "  n{n} -> r{r} [label=\"v{}\"];", u.version + 1);
            }
        }
    }
    s.push_str("}\n");
    s
}

/// JSON with the schedule: `nodes` (in order, with barriers), `culled` (with reasons),
/// `resources` (size, lifetime, slot), `memory` (bytes with and without aliasing).
pub fn to_json(c: &CompiledGraph) -> serde_json::Value {
    use serde_json::json;
    let g = &c.graph;
    let barrier = |b: &crate::compile::Barrier| {
        json!({
            "resource": g.resource(b.resource).name,
            "hazard": format!("{:?}", b.hazard),
            "src_stage": format!("{:?}", b.src_stage),
            "src_access": format!("{:?}", b.src_access),
            "dst_stage": format!("{:?}", b.dst_stage),
            "dst_access": format!("{:?}", b.dst_access),
            "layouts": b.layouts.map(|(a, z)| [format!("{a:?}"), format!("{z:?}")]),
        })
    };
    let nodes: Vec<_> = c
        .order
        .iter()
        .enumerate()
        .map(|(pos, &n)| {
            let node = &g.nodes[n];
            json!({
                "name": node.name,
                "shader": node.shader.name,
                "feature": node.feature,
                "dispatch": format!("{:?}", node.dispatch),
                "uses": node.uses.iter().map(|u| json!({
                    "resource": g.resource(u.resource).name, "version": u.version, "access": format!("{:?}", u.access)
                })).collect::<Vec<_>>(),
                "barriers": c.sync.before[pos].iter().map(barrier).collect::<Vec<_>>(),
            })
        })
        .collect();
    let resources: Vec<_> = g
        .resources
        .iter()
        .enumerate()
        .map(|(i, r)| {
            json!({
                "name": r.name,
                "kind": match r.desc { ResourceDesc::Buffer(_) => "buffer", ResourceDesc::Image(_) => "image" },
                "bytes": r.desc.bytes(),
                "lifetime": lifetime_name(r.lifetime),
                "allocated": c.allocates_id(i),
                "slot": c.aliasing.slot[i],
            })
        })
        .collect();
    json!({
        "features": c.features,
        "nodes": nodes,
        "culled": c.culling.culled.iter().map(|(n, why)| json!({"name": g.nodes[*n].name, "reason": why.to_string()})).collect::<Vec<_>>(),
        "final_barriers": c.sync.after_all.iter().map(barrier).collect::<Vec<_>>(),
        "resources": resources,
        "memory": {
            "transient_bytes_unaliased": c.aliasing.bytes_unaliased,
            "transient_bytes_aliased": c.aliasing.bytes_aliased,
            "bytes_saved_by_aliasing": c.aliasing.bytes_saved(),
            "slots": c.aliasing.slots.len(),
        },
    })
}
