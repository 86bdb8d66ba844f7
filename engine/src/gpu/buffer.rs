//! Buffers: creation through gpu-allocator, device addresses, and uploads/readbacks that go
//! through a staging buffer whenever memory is not host-visible (or staging is forced).

use std::sync::Arc;

use ash::vk;
use gpu_allocator::vulkan::Allocation;
use gpu_allocator::MemoryLocation;

use super::context::{GpuContext, GpuError, Shared, VkResultExt};

/// What a buffer is: size, usage and where its memory lives. `Copy + Hash + Eq`, so it doubles as
/// a cache key.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct BufferDesc {
    pub size: u64,
    pub usage: vk::BufferUsageFlags,
    pub location: MemoryLocationKey,
}

/// [`MemoryLocation`] with `Hash`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MemoryLocationKey {
    GpuOnly,
    CpuToGpu,
    GpuToCpu,
}

impl From<MemoryLocationKey> for MemoryLocation {
    fn from(k: MemoryLocationKey) -> Self {
        match k {
            MemoryLocationKey::GpuOnly => MemoryLocation::GpuOnly,
            MemoryLocationKey::CpuToGpu => MemoryLocation::CpuToGpu,
            MemoryLocationKey::GpuToCpu => MemoryLocation::GpuToCpu,
        }
    }
}

impl BufferDesc {
    /// A device-local buffer (storage + transfer, with a device address).
    pub fn gpu(size: u64, usage: vk::BufferUsageFlags) -> Self {
        BufferDesc { size, usage, location: MemoryLocationKey::GpuOnly }
    }
}

/// A Vulkan buffer with its memory. Freed on drop.
pub struct Buffer {
    shared: Arc<Shared>,
    raw: vk::Buffer,
    allocation: Option<Allocation>,
    desc: BufferDesc,
    address: vk::DeviceAddress,
    name: String,
}

impl Buffer {
    pub fn raw(&self) -> vk::Buffer {
        self.raw
    }
    pub fn size(&self) -> u64 {
        self.desc.size
    }
    pub fn desc(&self) -> BufferDesc {
        self.desc
    }
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The buffer's device address (0 when it was made without `SHADER_DEVICE_ADDRESS`).
    pub fn address(&self) -> vk::DeviceAddress {
        self.address
    }
    /// Whether the CPU can write and read this buffer's memory directly.
    pub fn is_mapped(&self) -> bool {
        self.allocation.as_ref().is_some_and(|a| a.mapped_ptr().is_some())
    }
    fn mapped(&mut self) -> Option<&mut [u8]> {
        let size = self.desc.size as usize;
        self.allocation.as_mut().and_then(|a| a.mapped_slice_mut()).map(|s| &mut s[..size])
    }
}

impl Drop for Buffer {
    fn drop(&mut self) {
        // SAFETY: the object was created by this owner on a live device (or instance) and is
        // destroyed once, after the work that used it completed (submissions are waited on).
        unsafe { self.shared.device.destroy_buffer(self.raw, None) };
        if let Some(a) = self.allocation.take() {
            let _ = self.shared.allocator.lock().unwrap().free(a);
        }
    }
}

impl GpuContext {
    /// Creates a buffer. Every buffer gets `TRANSFER_SRC | TRANSFER_DST` so it can be staged, and
    /// `SHADER_DEVICE_ADDRESS` when it is a storage buffer or acceleration-structure input.
    pub fn create_buffer(&self, name: &str, desc: BufferDesc) -> Result<Buffer, GpuError> {
        if desc.size == 0 {
            return Err(GpuError::Invalid(format!("buffer `{name}` has size 0")));
        }
        let mut usage =
            desc.usage | vk::BufferUsageFlags::TRANSFER_SRC | vk::BufferUsageFlags::TRANSFER_DST;
        let wants_address = usage.intersects(
            vk::BufferUsageFlags::STORAGE_BUFFER
                | vk::BufferUsageFlags::ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_KHR
                | vk::BufferUsageFlags::ACCELERATION_STRUCTURE_STORAGE_KHR
                | vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS,
        );
        if wants_address {
            usage |= vk::BufferUsageFlags::SHADER_DEVICE_ADDRESS;
        }
        let d = &self.shared.device;
        // SAFETY: the parent device (or instance) is live and the create info is complete and
        // outlives the call; the new object is owned and destroyed by the value made here.
        unsafe {
            let raw = shadel_rg::vkutil::create_buffer(d, desc.size, usage).vk("vkCreateBuffer")?;
            let requirements = d.get_buffer_memory_requirements(raw);
            let allocation = match shadel_rg::vkutil::allocate(
                &self.shared.allocator,
                name,
                requirements,
                desc.location.into(),
            ) {
                Ok(a) => a,
                Err(source) => {
                    d.destroy_buffer(raw, None);
                    return Err(GpuError::Alloc { name: name.to_string(), source });
                }
            };
            if let Err(e) = d
                .bind_buffer_memory(raw, allocation.memory(), allocation.offset())
                .vk("vkBindBufferMemory")
            {
                d.destroy_buffer(raw, None);
                let _ = self.shared.allocator.lock().unwrap().free(allocation);
                return Err(e);
            }
            let address = if wants_address {
                d.get_buffer_device_address(&vk::BufferDeviceAddressInfo::default().buffer(raw))
            } else {
                0
            };
            self.name_object(raw, name);
            Ok(Buffer {
                shared: self.shared.clone(),
                raw,
                allocation: Some(allocation),
                desc: BufferDesc { usage, ..desc },
                address,
                name: name.to_string(),
            })
        }
    }

    /// Creates a device-local buffer holding `data`.
    pub fn upload_buffer(
        &self,
        name: &str,
        usage: vk::BufferUsageFlags,
        data: &[u8],
    ) -> Result<Buffer, GpuError> {
        let mut buf = self.create_buffer(name, BufferDesc::gpu(data.len().max(4) as u64, usage))?;
        self.write_buffer(&mut buf, 0, data)?;
        Ok(buf)
    }

    /// Records a fill of `buf` with zeros into `cmd` (transfer stage; the reader's barrier is the
    /// caller's, e.g. a render-graph import declared with `before: Transfer`).
    pub fn cmd_zero_buffer(&self, cmd: vk::CommandBuffer, buf: &Buffer) {
        // SAFETY: `cmd` is a recording command buffer of this device (the one `submit_once` or the
        // caller's contract hands in); every handle recorded belongs to this context.
        unsafe { self.shared.device.cmd_fill_buffer(cmd, buf.raw, 0, vk::WHOLE_SIZE, 0) };
    }

    /// Creates a device-local buffer of `size` zero bytes.
    pub fn zeroed_buffer(
        &self,
        name: &str,
        usage: vk::BufferUsageFlags,
        size: u64,
    ) -> Result<Buffer, GpuError> {
        let buf = self.create_buffer(name, BufferDesc::gpu(size, usage))?;
        self.submit_once(|cmd| {
            // SAFETY: `cmd` is a recording command buffer of this device (the one `submit_once` or
            // the caller's contract hands in); every handle recorded belongs to this context.
            unsafe { self.shared.device.cmd_fill_buffer(cmd, buf.raw, 0, vk::WHOLE_SIZE, 0) };
            self.full_barrier(cmd);
        })?;
        Ok(buf)
    }

    /// Writes `data` at `offset`: directly when the memory is mapped, else through a staging buffer.
    pub fn write_buffer(&self, buf: &mut Buffer, offset: u64, data: &[u8]) -> Result<(), GpuError> {
        if offset + data.len() as u64 > buf.size() {
            return Err(GpuError::Invalid(format!(
                "write of {} bytes at {offset} overflows buffer `{}` of {} bytes",
                data.len(),
                buf.name,
                buf.size()
            )));
        }
        if data.is_empty() {
            return Ok(());
        }
        if !self.shared.force_staging {
            if let Some(m) = buf.mapped() {
                m[offset as usize..offset as usize + data.len()].copy_from_slice(data);
                return Ok(());
            }
        }
        let mut staging = self.create_buffer(
            &format!("{} (staging upload)", buf.name),
            BufferDesc {
                size: data.len() as u64,
                usage: vk::BufferUsageFlags::TRANSFER_SRC,
                location: MemoryLocationKey::CpuToGpu,
            },
        )?;
        let m = staging
            .mapped()
            .ok_or_else(|| GpuError::Invalid("staging memory is not host-visible".into()))?;
        m.copy_from_slice(data);
        let region =
            [vk::BufferCopy { src_offset: 0, dst_offset: offset, size: data.len() as u64 }];
        self.submit_once(|cmd| {
            // SAFETY: `cmd` is a recording command buffer of this device (the one `submit_once` or
            // the caller's contract hands in); every handle recorded belongs to this context.
            unsafe { self.shared.device.cmd_copy_buffer(cmd, staging.raw, buf.raw, &region) };
            self.full_barrier(cmd);
        })
    }

    /// Reads the whole buffer back: directly when mapped, else through a staging buffer.
    pub fn read_buffer(&self, buf: &Buffer) -> Result<Vec<u8>, GpuError> {
        let size = buf.size() as usize;
        if !self.shared.force_staging {
            if let Some(s) = buf.allocation.as_ref().and_then(|a| a.mapped_slice()) {
                return Ok(s[..size].to_vec());
            }
        }
        let staging = self.create_buffer(
            &format!("{} (staging readback)", buf.name),
            BufferDesc {
                size: size as u64,
                usage: vk::BufferUsageFlags::TRANSFER_DST,
                location: MemoryLocationKey::GpuToCpu,
            },
        )?;
        let region = [vk::BufferCopy { src_offset: 0, dst_offset: 0, size: size as u64 }];
        self.submit_once(|cmd| {
            self.full_barrier(cmd);
            // SAFETY: `cmd` is a recording command buffer of this device (the one `submit_once` or
            // the caller's contract hands in); every handle recorded belongs to this context.
            unsafe { self.shared.device.cmd_copy_buffer(cmd, buf.raw, staging.raw, &region) };
            self.full_barrier(cmd);
        })?;
        let s = staging
            .allocation
            .as_ref()
            .and_then(|a| a.mapped_slice())
            .ok_or_else(|| GpuError::Invalid("readback memory is not host-visible".into()))?;
        Ok(s[..size].to_vec())
    }

    /// Reads `size` bytes of a buffer made elsewhere (e.g. one the render graph owns) through a
    /// staging copy.
    pub fn read_raw(&self, buffer: vk::Buffer, size: u64) -> Result<Vec<u8>, GpuError> {
        let staging = self.create_buffer(
            "raw readback",
            BufferDesc {
                size,
                usage: vk::BufferUsageFlags::TRANSFER_DST,
                location: MemoryLocationKey::GpuToCpu,
            },
        )?;
        let region = [vk::BufferCopy { src_offset: 0, dst_offset: 0, size }];
        self.submit_once(|cmd| {
            self.full_barrier(cmd);
            // SAFETY: `cmd` is a recording command buffer of this device (the one `submit_once` or
            // the caller's contract hands in); every handle recorded belongs to this context.
            unsafe { self.shared.device.cmd_copy_buffer(cmd, buffer, staging.raw, &region) };
            self.full_barrier(cmd);
        })?;
        let s = staging
            .allocation
            .as_ref()
            .and_then(|a| a.mapped_slice())
            .ok_or_else(|| GpuError::Invalid("readback memory is not host-visible".into()))?;
        Ok(s[..size as usize].to_vec())
    }

    /// Reads the buffer back as a slice of plain-old-data values.
    pub fn read_pod<T: bytemuck::Pod>(&self, buf: &Buffer) -> Result<Vec<T>, GpuError> {
        let bytes = self.read_buffer(buf)?;
        let n = bytes.len() / std::mem::size_of::<T>();
        Ok(bytemuck::pod_collect_to_vec(&bytes[..n * std::mem::size_of::<T>()]))
    }
}
