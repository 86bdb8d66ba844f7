//! Step 6: descriptor set layouts. Each node's set 0 has one binding per bound use, in order:
//! storage buffers and storage images.

use ash::vk;

use crate::desc::{Graph, ResourceDesc};

/// The descriptor types of set 0 of each node of `order`.
pub fn descriptor_layouts(graph: &Graph, order: &[usize]) -> Vec<Vec<vk::DescriptorType>> {
    order
        .iter()
        .map(|&n| {
            graph.nodes[n]
                .bound_uses()
                .map(|u| match graph.resource(u.resource).desc {
                    ResourceDesc::Buffer(_) => vk::DescriptorType::STORAGE_BUFFER,
                    ResourceDesc::Image(_) => vk::DescriptorType::STORAGE_IMAGE,
                })
                .collect()
        })
        .collect()
}
