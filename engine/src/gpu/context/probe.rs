//! What a physical device offers and lacks for shadel: extensions, features, limits.

use std::ffi::CStr;
use std::fmt;

use ash::{khr, vk};

use super::instance::{create_instance, cstr_array, load_entry};
use super::{GpuError, VkResultExt};
use crate::gpu::canary::Canary;

/// Device features shadel needs enabled (Vulkan 1.0 `shaderInt64`, `fragmentStoresAndAtomics`;
/// 1.2 `bufferDeviceAddress`, `scalarBlockLayout`, `hostQueryReset`, `shaderBufferInt64Atomics`;
/// 1.3 `synchronization2`, `maintenance4`, `dynamicRendering`; `accelerationStructure`;
/// `rayQuery`), by their Vulkan names. The rasterized visibility needs the fragment stores,
/// 64-bit atomics and dynamic rendering.
pub const REQUIRED_FEATURES: [&str; 11] = [
    "shaderInt64",
    "fragmentStoresAndAtomics",
    "bufferDeviceAddress",
    "scalarBlockLayout",
    "hostQueryReset",
    "shaderBufferInt64Atomics",
    "synchronization2",
    "maintenance4",
    "dynamicRendering",
    "accelerationStructure",
    "rayQuery",
];

/// What `physical_device` offers, or an error naming everything shadel needs that it lacks
/// (Vulkan 1.3, [`REQUIRED_DEVICE_EXTENSIONS`], [`REQUIRED_FEATURES`]).
pub fn check_physical_device(
    instance: &ash::Instance,
    physical_device: vk::PhysicalDevice,
) -> Result<DeviceReport, GpuError> {
    let report = probe(instance, physical_device);
    if report.qualifies() {
        Ok(report)
    } else {
        Err(GpuError::Invalid(format!(
            "{} cannot run shadel: it lacks {}",
            report.name,
            report.missing.join(", ")
        )))
    }
}

/// Device extensions shadel cannot run without.
pub const REQUIRED_DEVICE_EXTENSIONS: [&CStr; 3] =
    [khr::acceleration_structure::NAME, khr::ray_query::NAME, khr::deferred_host_operations::NAME];

/// What one physical device offers, and what it lacks for shadel.
#[derive(Clone, Debug)]
pub struct DeviceReport {
    pub name: String,
    pub device_type: String,
    pub driver: String,
    pub api_version: (u32, u32, u32),
    pub ray_query: bool,
    pub acceleration_structure: bool,
    /// Extensions and features this device lacks; empty when it qualifies.
    pub missing: Vec<String>,
    pub limits: DeviceLimits,
}

impl DeviceReport {
    /// Whether shadel can run on this device.
    pub fn qualifies(&self) -> bool {
        self.missing.is_empty()
    }
}

impl fmt::Display for DeviceReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (a, b, c) = self.api_version;
        write!(f, "{} ({}, {}, Vulkan {a}.{b}.{c})", self.name, self.device_type, self.driver)?;
        if self.missing.is_empty() {
            write!(f, ": ok")
        } else {
            write!(f, ": lacks {}", self.missing.join(", "))
        }
    }
}

/// The limits that matter to shadel.
#[derive(Clone, Debug, Default)]
pub struct DeviceLimits {
    pub max_compute_workgroup_count: [u32; 3],
    pub max_compute_workgroup_invocations: u32,
    pub max_compute_shared_memory: u32,
    pub max_storage_buffer_range: u32,
    pub max_push_constants: u32,
    pub timestamp_period_ns: f32,
    pub max_instance_count: u64,
    pub max_primitive_count: u64,
    pub min_scratch_alignment: u32,
    pub device_local_bytes: u64,
    pub host_visible_device_local: bool,
}
/// Features shadel enables, chained for querying and for device creation.
pub(super) struct FeatureChain {
    pub(super) f2: vk::PhysicalDeviceFeatures2<'static>,
    v12: vk::PhysicalDeviceVulkan12Features<'static>,
    v13: vk::PhysicalDeviceVulkan13Features<'static>,
    accel: vk::PhysicalDeviceAccelerationStructureFeaturesKHR<'static>,
    ray_query: vk::PhysicalDeviceRayQueryFeaturesKHR<'static>,
}

impl FeatureChain {
    pub(super) fn new() -> Box<Self> {
        let mut c = Box::new(FeatureChain {
            f2: Default::default(),
            v12: Default::default(),
            v13: Default::default(),
            accel: Default::default(),
            ray_query: Default::default(),
        });
        // The chain points into the box, which never moves.
        c.f2.p_next = &mut c.v12 as *mut _ as *mut _;
        c.v12.p_next = &mut c.v13 as *mut _ as *mut _;
        c.v13.p_next = &mut c.accel as *mut _ as *mut _;
        c.accel.p_next = &mut c.ray_query as *mut _ as *mut _;
        c
    }

    /// (name, available) for every feature shadel needs, in [`REQUIRED_FEATURES`] order.
    fn required(&self) -> Vec<(&'static str, bool)> {
        let t = |b: vk::Bool32| b == vk::TRUE;
        let have = [
            t(self.f2.features.shader_int64),
            t(self.f2.features.fragment_stores_and_atomics),
            t(self.v12.buffer_device_address),
            t(self.v12.scalar_block_layout),
            t(self.v12.host_query_reset),
            t(self.v12.shader_buffer_int64_atomics),
            t(self.v13.synchronization2),
            t(self.v13.maintenance4),
            t(self.v13.dynamic_rendering),
            t(self.accel.acceleration_structure),
            t(self.ray_query.ray_query),
        ];
        REQUIRED_FEATURES.iter().copied().zip(have).collect()
    }

    /// Turns on exactly the features shadel needs.
    pub(super) fn enable_required(&mut self) {
        let on = vk::TRUE;
        self.f2.features = vk::PhysicalDeviceFeatures {
            shader_int64: on,
            fragment_stores_and_atomics: on,
            ..Default::default()
        };
        let (p12, p13, pa, pr) =
            (self.v12.p_next, self.v13.p_next, self.accel.p_next, self.ray_query.p_next);
        self.v12 = vk::PhysicalDeviceVulkan12Features {
            buffer_device_address: on,
            scalar_block_layout: on,
            host_query_reset: on,
            shader_buffer_int64_atomics: on,
            p_next: p12,
            ..Default::default()
        };
        self.v13 = vk::PhysicalDeviceVulkan13Features {
            synchronization2: on,
            maintenance4: on,
            dynamic_rendering: on,
            p_next: p13,
            ..Default::default()
        };
        self.accel = vk::PhysicalDeviceAccelerationStructureFeaturesKHR {
            acceleration_structure: on,
            p_next: pa,
            ..Default::default()
        };
        self.ray_query = vk::PhysicalDeviceRayQueryFeaturesKHR {
            ray_query: on,
            p_next: pr,
            ..Default::default()
        };
    }
}

/// Inspects one physical device: name, driver, API version, extensions, features and limits.
pub(super) fn probe(instance: &ash::Instance, pd: vk::PhysicalDevice) -> DeviceReport {
    // SAFETY: a live instance and one of its own physical devices; the query only writes into
    // Rust-owned memory.
    unsafe {
        let mut driver = vk::PhysicalDeviceDriverProperties::default();
        let mut accel_props = vk::PhysicalDeviceAccelerationStructurePropertiesKHR::default();
        let props = {
            let mut p2 = vk::PhysicalDeviceProperties2::default()
                .push_next(&mut driver)
                .push_next(&mut accel_props);
            instance.get_physical_device_properties2(pd, &mut p2);
            p2.properties
        };
        let exts: Vec<String> = instance
            .enumerate_device_extension_properties(pd)
            .unwrap_or_default()
            .iter()
            .map(|e| cstr_array(&e.extension_name))
            .collect();
        let has = |n: &CStr| exts.iter().any(|e| e.as_bytes() == n.to_bytes());
        let api = props.api_version;
        let api_version =
            (vk::api_version_major(api), vk::api_version_minor(api), vk::api_version_patch(api));

        let mut missing = Vec::new();
        if api < vk::API_VERSION_1_3 {
            missing.push(format!("Vulkan 1.3 (has {}.{})", api_version.0, api_version.1));
        }
        for e in REQUIRED_DEVICE_EXTENSIONS {
            if !has(e) {
                missing.push(e.to_string_lossy().into_owned());
            }
        }
        let mut chain = FeatureChain::new();
        if api >= vk::API_VERSION_1_3 {
            instance.get_physical_device_features2(pd, &mut chain.f2);
        }
        let features = chain.required();
        for (name, ok) in &features {
            if !ok {
                missing.push(name.to_string());
            }
        }
        let feature = |n: &str| features.iter().any(|(f, ok)| *f == n && *ok);

        let mem = instance.get_physical_device_memory_properties(pd);
        let heaps = &mem.memory_heaps[..mem.memory_heap_count as usize];
        let device_local_bytes = heaps
            .iter()
            .filter(|h| h.flags.contains(vk::MemoryHeapFlags::DEVICE_LOCAL))
            .map(|h| h.size)
            .sum();
        let host_visible_device_local =
            mem.memory_types[..mem.memory_type_count as usize].iter().any(|t| {
                t.property_flags.contains(
                    vk::MemoryPropertyFlags::DEVICE_LOCAL | vk::MemoryPropertyFlags::HOST_VISIBLE,
                )
            });
        let l = &props.limits;
        DeviceReport {
            name: cstr_array(&props.device_name),
            device_type: format!("{:?}", props.device_type).to_lowercase().replace('_', " "),
            driver: format!(
                "{} {}",
                cstr_array(&driver.driver_name),
                cstr_array(&driver.driver_info)
            )
            .trim()
            .to_string(),
            api_version,
            ray_query: has(khr::ray_query::NAME) && feature("rayQuery"),
            acceleration_structure: has(khr::acceleration_structure::NAME)
                && feature("accelerationStructure"),
            missing,
            limits: DeviceLimits {
                max_compute_workgroup_count: l.max_compute_work_group_count,
                max_compute_workgroup_invocations: l.max_compute_work_group_invocations,
                max_compute_shared_memory: l.max_compute_shared_memory_size,
                max_storage_buffer_range: l.max_storage_buffer_range,
                max_push_constants: l.max_push_constants_size,
                timestamp_period_ns: l.timestamp_period,
                max_instance_count: accel_props.max_instance_count,
                max_primitive_count: accel_props.max_primitive_count,
                min_scratch_alignment: accel_props
                    .min_acceleration_structure_scratch_offset_alignment,
                device_local_bytes,
                host_visible_device_local,
            },
        }
    }
}

/// Every physical device with what it offers and lacks (for `shadel info` and for error messages).
pub fn probe_devices() -> Result<Vec<DeviceReport>, GpuError> {
    let entry = load_entry()?;
    let (instance, _) = create_instance(&entry, false, &Canary::default(), &[])?;
    // SAFETY: a live instance and one of its own physical devices; the query only writes into
    // Rust-owned memory.
    let reports = unsafe { instance.enumerate_physical_devices() }
        .vk("vkEnumeratePhysicalDevices")
        .map(|pds| pds.into_iter().map(|pd| probe(&instance, pd)).collect());
    // SAFETY: the object was created by this owner on a live device (or instance) and is destroyed
    // once, after the work that used it completed (submissions are waited on).
    unsafe { instance.destroy_instance(None) };
    reports
}
