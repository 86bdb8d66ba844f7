//! The Vulkan primitives both the graph's executor and the engine's `gpu` module need, written
//! once: buffer creation and memory allocation, descriptor writes, debug labels and object
//! names. (Timestamps: [`crate::timestamp_ms`]; pipelines: [`crate::pipeline`].)
//!
//! ```
//! use shadel_rg::vkutil::DescriptorResource;
//! use ash::vk;
//! let r = DescriptorResource::StorageBuffer(vk::Buffer::null());
//! assert_eq!(r.descriptor_type(), vk::DescriptorType::STORAGE_BUFFER);
//! ```

use std::ffi::CString;
use std::sync::Mutex;

use ash::{ext, vk};
use gpu_allocator::vulkan::{Allocation, AllocationCreateDesc, AllocationScheme, Allocator};
use gpu_allocator::MemoryLocation;

/// Creates a buffer of `size` bytes (no memory bound yet).
///
/// # Safety
/// `device` must be a valid device; the caller destroys the buffer.
pub unsafe fn create_buffer(
    device: &ash::Device,
    size: u64,
    usage: vk::BufferUsageFlags,
) -> Result<vk::Buffer, vk::Result> {
    // SAFETY: `device` is valid (this function's contract); the create info is complete.
    unsafe { device.create_buffer(&vk::BufferCreateInfo::default().size(size).usage(usage), None) }
}

/// Allocates memory for `requirements` at `location` (linear, allocator-managed).
pub fn allocate(
    allocator: &Mutex<Allocator>,
    name: &str,
    requirements: vk::MemoryRequirements,
    location: MemoryLocation,
) -> Result<Allocation, gpu_allocator::AllocationError> {
    allocator.lock().unwrap().allocate(&AllocationCreateDesc {
        name,
        requirements,
        location,
        linear: true,
        allocation_scheme: AllocationScheme::GpuAllocatorManaged,
    })
}

/// What one descriptor binding holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DescriptorResource {
    StorageBuffer(vk::Buffer),
    UniformBuffer(vk::Buffer),
    /// A storage image view, in `GENERAL` layout when used.
    StorageImage(vk::ImageView),
    AccelerationStructure(vk::AccelerationStructureKHR),
}

impl DescriptorResource {
    pub fn descriptor_type(self) -> vk::DescriptorType {
        match self {
            DescriptorResource::StorageBuffer(_) => vk::DescriptorType::STORAGE_BUFFER,
            DescriptorResource::UniformBuffer(_) => vk::DescriptorType::UNIFORM_BUFFER,
            DescriptorResource::StorageImage(_) => vk::DescriptorType::STORAGE_IMAGE,
            DescriptorResource::AccelerationStructure(_) => {
                vk::DescriptorType::ACCELERATION_STRUCTURE_KHR
            }
        }
    }
}

/// Writes `resources[k]` into binding k of `set` (whole buffers).
///
/// # Safety
/// `set` must be a valid set whose layout has these types at these bindings, not in use by the
/// GPU; the resources must be valid.
pub unsafe fn write_descriptor_set(
    device: &ash::Device,
    set: vk::DescriptorSet,
    resources: &[DescriptorResource],
) {
    let buffers: Vec<[vk::DescriptorBufferInfo; 1]> = resources
        .iter()
        .map(|r| match r {
            DescriptorResource::StorageBuffer(b) | DescriptorResource::UniformBuffer(b) => {
                [vk::DescriptorBufferInfo { buffer: *b, offset: 0, range: vk::WHOLE_SIZE }]
            }
            _ => [vk::DescriptorBufferInfo::default()],
        })
        .collect();
    let images: Vec<[vk::DescriptorImageInfo; 1]> = resources
        .iter()
        .map(|r| match r {
            DescriptorResource::StorageImage(v) => [vk::DescriptorImageInfo {
                sampler: vk::Sampler::null(),
                image_view: *v,
                image_layout: vk::ImageLayout::GENERAL,
            }],
            _ => [vk::DescriptorImageInfo::default()],
        })
        .collect();
    let accels: Vec<[vk::AccelerationStructureKHR; 1]> = resources
        .iter()
        .map(|r| match r {
            DescriptorResource::AccelerationStructure(a) => [*a],
            _ => [vk::AccelerationStructureKHR::null()],
        })
        .collect();
    let mut accel_writes: Vec<vk::WriteDescriptorSetAccelerationStructureKHR> = accels
        .iter()
        .map(|a| {
            vk::WriteDescriptorSetAccelerationStructureKHR::default().acceleration_structures(a)
        })
        .collect();
    let mut writes = Vec::with_capacity(resources.len());
    for (i, (r, aw)) in resources.iter().zip(accel_writes.iter_mut()).enumerate() {
        let w = vk::WriteDescriptorSet::default()
            .dst_set(set)
            .dst_binding(i as u32)
            .descriptor_type(r.descriptor_type());
        writes.push(match r {
            DescriptorResource::AccelerationStructure(_) => {
                // ash does not set the count when the acceleration-structure write is pushed
                // (ARCHITECTURE §3): without it every ray misses.
                let mut w = w.push_next(aw);
                w.descriptor_count = 1;
                w
            }
            DescriptorResource::StorageImage(_) => w.image_info(&images[i]),
            _ => w.buffer_info(&buffers[i]),
        });
    }
    // SAFETY: the set, its layout and the resources are valid and the set is idle (this
    // function's contract); the infos the writes point at live until the call returns.
    unsafe { device.update_descriptor_sets(&writes, &[]) };
}

fn c_name(name: &str) -> CString {
    CString::new(name.replace('\0', " ")).expect("NULs were replaced")
}

/// Opens a debug label (RenderDoc, Nsight, validation messages) on `cmd`; no-op without
/// `VK_EXT_debug_utils`.
pub fn begin_label(
    debug_utils: Option<&ext::debug_utils::Device>,
    cmd: vk::CommandBuffer,
    name: &str,
) {
    if let Some(du) = debug_utils {
        let name = c_name(name);
        let label = vk::DebugUtilsLabelEXT::default().label_name(&name).color([0.3, 0.6, 0.9, 1.0]);
        // SAFETY: `cmd` is recording (the caller's contract for every cmd_* call here).
        unsafe { du.cmd_begin_debug_utils_label(cmd, &label) };
    }
}

/// Closes the label opened by [`begin_label`].
pub fn end_label(debug_utils: Option<&ext::debug_utils::Device>, cmd: vk::CommandBuffer) {
    if let Some(du) = debug_utils {
        // SAFETY: as in `begin_label`.
        unsafe { du.cmd_end_debug_utils_label(cmd) };
    }
}

/// Names a Vulkan object for debuggers and validation messages; no-op without debug utils.
pub fn name_object<H: vk::Handle>(
    debug_utils: Option<&ext::debug_utils::Device>,
    handle: H,
    name: &str,
) {
    if let Some(du) = debug_utils {
        let name = c_name(name);
        let info =
            vk::DebugUtilsObjectNameInfoEXT::default().object_handle(handle).object_name(&name);
        // SAFETY: `handle` is a live object of this device; naming has no other effect.
        unsafe {
            let _ = du.set_debug_utils_object_name(&info);
        }
    }
}
