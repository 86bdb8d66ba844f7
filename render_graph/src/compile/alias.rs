//! Step 5: transient allocation with lifetime-based aliasing. Each transient resource used by a
//! live node lives from its first to its last use in the order; resources whose lifetimes do not
//! overlap share one memory slot (first fit, largest first). Buffers and images use separate
//! slots.

use crate::desc::{Graph, Lifetime, ResourceKind};

/// A block of memory shared by transients with disjoint lifetimes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Slot {
    pub kind: ResourceKind,
    pub bytes: u64,
    /// Resources placed in this slot with their lifetimes (positions in the order).
    pub residents: Vec<(usize, (usize, usize))>,
}

/// Where each resource's memory comes from.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Aliasing {
    /// `slot[r]`: the slot of transient resource `r`, or None (not transient, or unused).
    pub slot: Vec<Option<usize>>,
    pub slots: Vec<Slot>,
    /// Transient resources no live node uses: not allocated at all.
    pub unused: Vec<usize>,
    /// Bytes the used transients would take without aliasing, and with it.
    pub bytes_unaliased: u64,
    pub bytes_aliased: u64,
}

impl Aliasing {
    pub fn bytes_saved(&self) -> u64 {
        self.bytes_unaliased - self.bytes_aliased
    }
}

/// Places the transients of `graph` used by the nodes of `order`.
pub fn alias(graph: &Graph, order: &[usize]) -> Aliasing {
    let nres = graph.resources.len();
    let mut span: Vec<Option<(usize, usize)>> = vec![None; nres];
    for (pos, &n) in order.iter().enumerate() {
        for u in &graph.nodes[n].uses {
            let s = &mut span[u.resource.0 as usize];
            *s = Some(s.map_or((pos, pos), |(a, b)| (a.min(pos), b.max(pos))));
        }
    }
    // Outputs are read after the frame: they live to its end.
    for &(r, _) in &graph.outputs {
        if let Some(s) = &mut span[r.0 as usize] {
            s.1 = usize::MAX;
        }
    }
    let mut out = Aliasing { slot: vec![None; nres], ..Default::default() };
    let mut transients: Vec<usize> = Vec::new();
    for (i, r) in graph.resources.iter().enumerate() {
        if r.lifetime != Lifetime::Transient {
            continue;
        }
        match span[i] {
            Some(_) => transients.push(i),
            None => out.unused.push(i),
        }
    }
    transients.sort_by_key(|&i| (std::cmp::Reverse(graph.resources[i].desc.bytes()), i));
    for i in transients {
        let desc = graph.resources[i].desc;
        let life = span[i].unwrap();
        out.bytes_unaliased += desc.bytes();
        let overlaps = |s: &Slot| s.residents.iter().any(|&(_, (a, b))| a <= life.1 && life.0 <= b);
        let found = out.slots.iter().position(|s| s.kind == desc.kind() && !overlaps(s));
        let slot = match found {
            Some(s) => s,
            None => {
                out.slots.push(Slot { kind: desc.kind(), bytes: 0, residents: Vec::new() });
                out.slots.len() - 1
            }
        };
        let s = &mut out.slots[slot];
        s.bytes = s.bytes.max(desc.bytes());
        s.residents.push((i, life));
        out.slot[i] = Some(slot);
    }
    out.bytes_aliased = out.slots.iter().map(|s| s.bytes).sum();
    out
}
