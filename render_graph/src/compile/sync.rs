//! Step 4: synchronization. Walks the ordered nodes, tracks each resource's last write and the
//! reads since, and emits synchronization2 barriers: read-after-write, write-after-read and
//! write-after-write get one; read-after-read gets none. Images also get layout transitions.

use ash::vk;

use super::alias::Aliasing;
use crate::desc::{Access, Graph, Lifetime, ResourceDesc, ResourceId};

/// The hazard a barrier resolves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Hazard {
    ReadAfterWrite,
    WriteAfterRead,
    WriteAfterWrite,
    /// Only an image layout change (first use of a transient image).
    Layout,
    /// Hands an imported resource back in the state the engine declared.
    Release,
}

/// One buffer or image barrier.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Barrier {
    pub resource: ResourceId,
    pub hazard: Hazard,
    pub src_stage: vk::PipelineStageFlags2,
    pub src_access: vk::AccessFlags2,
    pub dst_stage: vk::PipelineStageFlags2,
    pub dst_access: vk::AccessFlags2,
    /// Image layouts (None for buffers).
    pub layouts: Option<(vk::ImageLayout, vk::ImageLayout)>,
}

/// Stage and access mask of an access.
pub fn stage_access(a: Access) -> (vk::PipelineStageFlags2, vk::AccessFlags2) {
    use vk::{AccessFlags2 as A, PipelineStageFlags2 as S};
    match a {
        Access::ShaderRead => (S::COMPUTE_SHADER, A::SHADER_STORAGE_READ),
        Access::ShaderWrite => (S::COMPUTE_SHADER, A::SHADER_STORAGE_WRITE),
        Access::ShaderReadWrite => {
            (S::COMPUTE_SHADER, A::SHADER_STORAGE_READ | A::SHADER_STORAGE_WRITE)
        }
        Access::IndirectRead => (S::DRAW_INDIRECT, A::INDIRECT_COMMAND_READ),
        Access::Transfer => (S::ALL_TRANSFER, A::TRANSFER_READ | A::TRANSFER_WRITE),
        Access::None => (S::NONE, A::NONE),
    }
}

/// The image layout an access needs: storage images stay in GENERAL.
pub fn image_layout(a: Access) -> vk::ImageLayout {
    match a {
        Access::None => vk::ImageLayout::UNDEFINED,
        _ => vk::ImageLayout::GENERAL,
    }
}

#[derive(Clone, Copy)]
struct State {
    write: Option<(vk::PipelineStageFlags2, vk::AccessFlags2)>,
    read_stages: vk::PipelineStageFlags2,
    /// Stages that already saw the last write through a barrier.
    visible: vk::PipelineStageFlags2,
    visible_access: vk::AccessFlags2,
    layout: vk::ImageLayout,
}

/// Barriers to record before each node of `order`, and after the last one (releases of imports).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Synchronization {
    pub before: Vec<Vec<Barrier>>,
    pub after_all: Vec<Barrier>,
}

/// Derives the barriers for the nodes of `order` (indices into `graph.nodes`). With `aliasing`,
/// the first use of a transient that reuses a slot waits for the slot's earlier residents.
pub fn synchronize(graph: &Graph, order: &[usize], aliasing: Option<&Aliasing>) -> Synchronization {
    use vk::{AccessFlags2 as A, PipelineStageFlags2 as S};
    let is_image = |r: ResourceId| matches!(graph.resource(r).desc, ResourceDesc::Image(_));
    let mut state: Vec<State> = graph
        .resources
        .iter()
        .map(|r| match r.lifetime {
            Lifetime::Transient => State {
                write: None,
                read_stages: S::NONE,
                visible: S::NONE,
                visible_access: A::NONE,
                layout: vk::ImageLayout::UNDEFINED,
            },
            // Written and read by earlier frames' compute work.
            Lifetime::Persistent { .. } => State {
                write: Some((S::COMPUTE_SHADER, A::SHADER_STORAGE_WRITE)),
                read_stages: S::COMPUTE_SHADER,
                visible: S::NONE,
                visible_access: A::NONE,
                layout: vk::ImageLayout::GENERAL,
            },
            Lifetime::Imported { before, .. } => {
                let (s, a) = stage_access(before);
                State {
                    write: before
                        .writes()
                        .then_some((s, a & (A::SHADER_STORAGE_WRITE | A::TRANSFER_WRITE))),
                    // A transfer-written import (`Transfer` reads and writes) counts as written:
                    // its first user needs the write made available, not just an execution wait.
                    read_stages: if before.reads() && !before.writes() { s } else { S::NONE },
                    visible: S::NONE,
                    visible_access: A::NONE,
                    layout: image_layout(before),
                }
            }
        })
        .collect();

    let slot_of = |r: ResourceId| aliasing.and_then(|a| a.slot[r.0 as usize]);
    let nslots = aliasing.map_or(0, |a| a.slots.len());
    // Stages and writes of every earlier resident of each aliasing slot.
    let mut slot_use = vec![(S::NONE, A::NONE); nslots];
    let mut touched = vec![false; graph.resources.len()];

    let mut sync = Synchronization::default();
    for &n in order {
        let mut barriers: Vec<Barrier> = Vec::new();
        let node = &graph.nodes[n];
        for u in &node.uses {
            let (mut stage, access) = stage_access(u.access);
            if stage == S::COMPUTE_SHADER {
                stage = node.pipeline_stages();
            }
            let first_use = !std::mem::replace(&mut touched[u.resource.0 as usize], true);
            if let (true, Some(slot)) = (first_use, slot_of(u.resource)) {
                let (prev_stages, prev_writes) = slot_use[slot];
                if prev_stages != S::NONE {
                    // The memory was someone else's: wait for them before reusing it.
                    let st = &mut state[u.resource.0 as usize];
                    st.write = Some((prev_stages, prev_writes));
                    st.read_stages = S::NONE;
                }
            }
            if let Some(slot) = slot_of(u.resource) {
                slot_use[slot].0 |= stage;
                if u.access.writes() {
                    slot_use[slot].1 |= access & (A::SHADER_STORAGE_WRITE | A::TRANSFER_WRITE);
                }
            }
            let st = &mut state[u.resource.0 as usize];
            let layouts = if is_image(u.resource) {
                let want = image_layout(u.access);
                (st.layout != want).then_some((st.layout, want))
            } else {
                None
            };
            let barrier = |hazard, src: (vk::PipelineStageFlags2, vk::AccessFlags2)| Barrier {
                resource: u.resource,
                hazard,
                src_stage: src.0,
                src_access: src.1,
                dst_stage: stage,
                dst_access: access,
                layouts,
            };
            let unseen_write = |st: &State| {
                st.write.filter(|_| {
                    !(st.visible.contains(stage)
                        && st.visible_access.contains(access & A::SHADER_STORAGE_READ))
                })
            };
            let b = if u.access.writes() {
                if let (true, Some(w)) = (u.access.reads(), unseen_write(st)) {
                    // A read-write after a write this stage has not seen: wait for the write
                    // (and for any reads since, which also guards against WAR).
                    Some(barrier(Hazard::ReadAfterWrite, (w.0 | st.read_stages, w.1)))
                } else if st.read_stages != S::NONE {
                    Some(barrier(Hazard::WriteAfterRead, (st.read_stages, A::NONE)))
                } else if let Some(w) = st.write {
                    Some(barrier(Hazard::WriteAfterWrite, w))
                } else {
                    layouts.map(|_| barrier(Hazard::Layout, (S::NONE, A::NONE)))
                }
            } else {
                match st.write {
                    Some(w)
                        if !(st.visible.contains(stage) && st.visible_access.contains(access))
                            || layouts.is_some() =>
                    {
                        Some(barrier(Hazard::ReadAfterWrite, w))
                    }
                    None if layouts.is_some() => Some(barrier(Hazard::Layout, (S::NONE, A::NONE))),
                    _ => None,
                }
            };
            if let Some(b) = b {
                barriers.push(b);
            }
            if let Some((_, new)) = layouts {
                st.layout = new;
            }
            if u.access.writes() {
                st.write = Some((stage, access & (A::SHADER_STORAGE_WRITE | A::TRANSFER_WRITE)));
                st.read_stages = S::NONE;
                st.visible = S::NONE;
                st.visible_access = A::NONE;
            } else {
                st.read_stages |= stage;
                if st.write.is_some() {
                    st.visible |= stage;
                    st.visible_access |= access;
                }
            }
        }
        sync.before.push(barriers);
    }
    for (i, r) in graph.resources.iter().enumerate() {
        if let Lifetime::Imported { after, .. } = r.lifetime {
            let st = &state[i];
            if after == Access::None {
                continue;
            }
            let (stage, access) = stage_access(after);
            let src = match st.write {
                Some(w) => (w.0 | st.read_stages, w.1),
                None => (st.read_stages, A::NONE),
            };
            let want = image_layout(after);
            let layouts =
                (is_image(ResourceId(i as u32)) && st.layout != want).then_some((st.layout, want));
            if src.0 != S::NONE || layouts.is_some() {
                sync.after_all.push(Barrier {
                    resource: ResourceId(i as u32),
                    hazard: Hazard::Release,
                    src_stage: src.0,
                    src_access: src.1,
                    dst_stage: stage,
                    dst_access: access,
                    layouts,
                });
            }
        }
    }
    sync
}
