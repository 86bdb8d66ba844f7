//! Bottom- and top-level acceleration structures, built on the device.
//!
//! The caller decides the order of triangles and instances (see the engine's `accel` module for the Morton
//! ordering that lavapipe's builder needs); this module only builds what it is given.

use std::sync::Arc;

use ash::vk;

use super::buffer::{Buffer, BufferDesc};
use super::context::{GpuContext, GpuError, Shared, VkResultExt};

/// A built acceleration structure and the buffer that holds it.
struct AccelStructure {
    shared: Arc<Shared>,
    raw: vk::AccelerationStructureKHR,
    address: vk::DeviceAddress,
    _storage: Buffer,
}

impl Drop for AccelStructure {
    fn drop(&mut self) {
        // SAFETY: the object was created by this owner on a live device (or instance) and is
        // destroyed once, after the work that used it completed (submissions are waited on).
        unsafe { self.shared.accel.destroy_acceleration_structure(self.raw, None) };
    }
}

/// A bottom-level acceleration structure over one mesh's triangles.
pub struct Blas {
    inner: AccelStructure,
    pub triangle_count: u32,
}

impl Blas {
    pub fn address(&self) -> vk::DeviceAddress {
        self.inner.address
    }

    /// Bytes of the structure's storage.
    pub fn bytes(&self) -> u64 {
        self.inner._storage.size()
    }
}

/// A top-level acceleration structure.
pub struct Tlas {
    inner: AccelStructure,
    pub instance_count: u32,
}

impl Tlas {
    pub fn raw(&self) -> vk::AccelerationStructureKHR {
        self.inner.raw
    }

    /// Bytes of the structure's storage.
    pub fn bytes(&self) -> u64 {
        self.inner._storage.size()
    }
}

/// One TLAS instance: a BLAS, a row-major 3×4 object-to-world transform, and the 24-bit custom
/// index the shader reads back as `rayQueryGetIntersectionInstanceCustomIndexEXT`.
#[derive(Clone, Copy, Debug)]
pub struct TlasInstance {
    pub blas_address: vk::DeviceAddress,
    pub transform: [[f32; 4]; 3],
    pub custom_index: u32,
}

impl GpuContext {
    fn build_accel(
        &self,
        name: &str,
        ty: vk::AccelerationStructureTypeKHR,
        geometry: vk::AccelerationStructureGeometryKHR<'_>,
        primitive_count: u32,
    ) -> Result<AccelStructure, GpuError> {
        let geometries = [geometry];
        let mut build = vk::AccelerationStructureBuildGeometryInfoKHR::default()
            .ty(ty)
            .flags(vk::BuildAccelerationStructureFlagsKHR::PREFER_FAST_TRACE)
            .mode(vk::BuildAccelerationStructureModeKHR::BUILD)
            .geometries(&geometries);
        let mut sizes = vk::AccelerationStructureBuildSizesInfoKHR::default();
        // SAFETY: a size query on the live device; the geometry infos point at Rust-owned data that
        // outlives the call.
        unsafe {
            self.shared.accel.get_acceleration_structure_build_sizes(
                vk::AccelerationStructureBuildTypeKHR::DEVICE,
                &build,
                &[primitive_count],
                &mut sizes,
            )
        };
        let storage = self.create_buffer(
            &format!("{name} storage"),
            BufferDesc::gpu(
                sizes.acceleration_structure_size.max(256),
                vk::BufferUsageFlags::ACCELERATION_STRUCTURE_STORAGE_KHR,
            ),
        )?;
        let align = self.shared.report.limits.min_scratch_alignment.max(1) as u64;
        let scratch = self.create_buffer(
            &format!("{name} scratch"),
            BufferDesc::gpu(
                sizes.build_scratch_size.max(1) + align,
                vk::BufferUsageFlags::STORAGE_BUFFER,
            ),
        )?;
        let scratch_address = scratch.address().div_ceil(align) * align;
        // SAFETY: the parent device (or instance) is live and the create info is complete and
        // outlives the call; the new object is owned and destroyed by the value made here.
        let raw = unsafe {
            self.shared.accel.create_acceleration_structure(
                &vk::AccelerationStructureCreateInfoKHR::default()
                    .buffer(storage.raw())
                    .size(sizes.acceleration_structure_size)
                    .ty(ty),
                None,
            )
        }
        .vk("vkCreateAccelerationStructureKHR")?;
        let accel = AccelStructure {
            shared: self.shared.clone(),
            raw,
            // SAFETY: the buffer or structure is live on this device and was created with
            // device-address usage.
            address: unsafe {
                self.shared.accel.get_acceleration_structure_device_address(
                    &vk::AccelerationStructureDeviceAddressInfoKHR::default()
                        .acceleration_structure(raw),
                )
            },
            _storage: storage,
        };
        self.name_object(raw, name);
        build = build
            .dst_acceleration_structure(raw)
            .scratch_data(vk::DeviceOrHostAddressKHR { device_address: scratch_address });
        let range =
            [vk::AccelerationStructureBuildRangeInfoKHR::default()
                .primitive_count(primitive_count)];
        self.submit_once(|cmd| {
            self.begin_label(cmd, name);
            // SAFETY: `cmd` is a recording command buffer of this device; the structure, scratch
            // and input buffers are live, sized by the build-size query, and kept until the
            // submission completes.
            unsafe {
                self.shared.accel.cmd_build_acceleration_structures(cmd, &[build], &[&range[..]])
            };
            self.memory_barrier(
                cmd,
                (
                    vk::PipelineStageFlags2::ACCELERATION_STRUCTURE_BUILD_KHR,
                    vk::AccessFlags2::ACCELERATION_STRUCTURE_WRITE_KHR,
                ),
                (
                    vk::PipelineStageFlags2::ACCELERATION_STRUCTURE_BUILD_KHR
                        | vk::PipelineStageFlags2::COMPUTE_SHADER,
                    vk::AccessFlags2::ACCELERATION_STRUCTURE_READ_KHR,
                ),
            );
            self.end_label(cmd);
        })?;
        drop(scratch);
        Ok(accel)
    }

    /// Builds a BLAS over `triangles` (indices into `positions`), in the order given.
    pub fn build_blas(
        &self,
        name: &str,
        positions: &[[f32; 3]],
        triangles: &[[u32; 3]],
    ) -> Result<Blas, GpuError> {
        if triangles.is_empty() || positions.is_empty() {
            return Err(GpuError::Invalid(format!("BLAS `{name}` has no triangles")));
        }
        let input = vk::BufferUsageFlags::ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_KHR;
        let vb = self.upload_buffer(
            &format!("{name} vertices"),
            input,
            bytemuck::cast_slice(positions),
        )?;
        let ib =
            self.upload_buffer(&format!("{name} indices"), input, bytemuck::cast_slice(triangles))?;
        let tris = vk::AccelerationStructureGeometryTrianglesDataKHR::default()
            .vertex_format(vk::Format::R32G32B32_SFLOAT)
            .vertex_data(vk::DeviceOrHostAddressConstKHR { device_address: vb.address() })
            .vertex_stride(12)
            .max_vertex(positions.len() as u32 - 1)
            .index_type(vk::IndexType::UINT32)
            .index_data(vk::DeviceOrHostAddressConstKHR { device_address: ib.address() });
        let geometry = vk::AccelerationStructureGeometryKHR::default()
            .geometry_type(vk::GeometryTypeKHR::TRIANGLES)
            .geometry(vk::AccelerationStructureGeometryDataKHR { triangles: tris })
            .flags(vk::GeometryFlagsKHR::OPAQUE);
        let inner = self.build_accel(
            name,
            vk::AccelerationStructureTypeKHR::BOTTOM_LEVEL,
            geometry,
            triangles.len() as u32,
        )?;
        Ok(Blas { inner, triangle_count: triangles.len() as u32 })
    }

    /// Builds a TLAS over `instances`, in the order given.
    pub fn build_tlas(&self, name: &str, instances: &[TlasInstance]) -> Result<Tlas, GpuError> {
        if instances.is_empty() {
            return Err(GpuError::Invalid(format!("TLAS `{name}` has no instances")));
        }
        if let Some(bad) = instances.iter().find(|i| i.custom_index >= 1 << 24) {
            return Err(GpuError::Invalid(format!(
                "instance custom index {} does not fit 24 bits",
                bad.custom_index
            )));
        }
        let raw: Vec<vk::AccelerationStructureInstanceKHR> = instances
            .iter()
            .map(|i| vk::AccelerationStructureInstanceKHR {
                transform: vk::TransformMatrixKHR {
                    matrix: [
                        i.transform[0][0],
                        i.transform[0][1],
                        i.transform[0][2],
                        i.transform[0][3],
                        i.transform[1][0],
                        i.transform[1][1],
                        i.transform[1][2],
                        i.transform[1][3],
                        i.transform[2][0],
                        i.transform[2][1],
                        i.transform[2][2],
                        i.transform[2][3],
                    ],
                },
                instance_custom_index_and_mask: vk::Packed24_8::new(i.custom_index, 0xff),
                instance_shader_binding_table_record_offset_and_flags: vk::Packed24_8::new(
                    0,
                    vk::GeometryInstanceFlagsKHR::TRIANGLE_FACING_CULL_DISABLE.as_raw() as u8,
                ),
                acceleration_structure_reference: vk::AccelerationStructureReferenceKHR {
                    device_handle: i.blas_address,
                },
            })
            .collect();
        // SAFETY: a byte view of a live Vec of `repr(C)` instance records (no padding reads: the
        // struct is 64 packed bytes), for exactly its length, borrowed while `raw` lives.
        let bytes = unsafe {
            std::slice::from_raw_parts(
                raw.as_ptr() as *const u8,
                raw.len() * std::mem::size_of::<vk::AccelerationStructureInstanceKHR>(),
            )
        };
        let ib = self.upload_buffer(
            &format!("{name} instances"),
            vk::BufferUsageFlags::ACCELERATION_STRUCTURE_BUILD_INPUT_READ_ONLY_KHR,
            bytes,
        )?;
        let data = vk::AccelerationStructureGeometryInstancesDataKHR::default()
            .array_of_pointers(false)
            .data(vk::DeviceOrHostAddressConstKHR { device_address: ib.address() });
        let geometry = vk::AccelerationStructureGeometryKHR::default()
            .geometry_type(vk::GeometryTypeKHR::INSTANCES)
            .geometry(vk::AccelerationStructureGeometryDataKHR { instances: data })
            .flags(vk::GeometryFlagsKHR::OPAQUE);
        let inner = self.build_accel(
            name,
            vk::AccelerationStructureTypeKHR::TOP_LEVEL,
            geometry,
            instances.len() as u32,
        )?;
        Ok(Tlas { inner, instance_count: instances.len() as u32 })
    }
}
