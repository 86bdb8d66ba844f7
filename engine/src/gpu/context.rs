//! Instance, device and queue creation; one-shot submission; debug labels.

use std::ffi::{c_char, CStr, CString};
use std::fmt;
use std::mem::ManuallyDrop;
use std::sync::{Arc, Mutex};

use ash::{ext, khr, vk};
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};

use super::canary::{debug_callback, Canary};

/// Device extensions shadel cannot run without.
pub const REQUIRED_DEVICE_EXTENSIONS: [&CStr; 3] = [
    khr::acceleration_structure::NAME,
    khr::ray_query::NAME,
    khr::deferred_host_operations::NAME,
];

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// Errors from the GPU layer.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error("cannot load the Vulkan loader (libvulkan.so.1): {0}; run scripts/setup.sh or install libvulkan1")]
    Loader(String),
    #[error("{call} failed: {result}")]
    Vk { call: &'static str, result: vk::Result },
    #[error("validation was asked for but VK_LAYER_KHRONOS_validation is not installed (Debian: vulkan-validationlayers)")]
    NoValidationLayer,
    #[error("no Vulkan device qualifies for shadel{}:\n{}", filter_note(.filter), list_reports(.devices))]
    NoSuitableDevice { filter: Option<String>, devices: Vec<DeviceReport> },
    #[error("GPU memory allocation `{name}` failed: {source}")]
    Alloc { name: String, source: gpu_allocator::AllocationError },
    #[error("invalid SPIR-V for `{name}`: {reason}")]
    Spirv { name: String, reason: String },
    #[error("{0}")]
    Invalid(String),
}

fn filter_note(f: &Option<String>) -> String {
    f.as_ref().map(|f| format!(" (SHADEL_DEVICE={f:?})")).unwrap_or_default()
}

fn list_reports(devices: &[DeviceReport]) -> String {
    if devices.is_empty() {
        return "  (no Vulkan devices found; on Debian run scripts/setup.sh to install lavapipe)".into();
    }
    devices.iter().map(|d| format!("  {d}")).collect::<Vec<_>>().join("\n")
}

pub(crate) trait VkResultExt<T> {
    fn vk(self, call: &'static str) -> Result<T, GpuError>;
}
impl<T> VkResultExt<T> for Result<T, vk::Result> {
    fn vk(self, call: &'static str) -> Result<T, GpuError> {
        self.map_err(|result| GpuError::Vk { call, result })
    }
}

/// How to create a [`GpuContext`].
#[derive(Clone, Debug, Default)]
pub struct GpuConfig {
    /// Enable `VK_LAYER_KHRONOS_validation` with synchronization validation and the canary.
    pub validation: bool,
    /// Pick the first qualifying device whose name contains this substring (case-insensitive).
    pub device_filter: Option<String>,
    /// Route every upload and readback through staging buffers even where memory is host-visible
    /// (exercises the discrete-GPU path on lavapipe).
    pub force_staging: bool,
}

impl GpuConfig {
    /// Reads `SHADEL_VALIDATION=1`, `SHADEL_DEVICE=<substring>` and `SHADEL_FORCE_STAGING=1`.
    pub fn from_env() -> Self {
        let flag = |k: &str| std::env::var(k).is_ok_and(|v| !v.is_empty() && v != "0");
        GpuConfig {
            validation: flag("SHADEL_VALIDATION"),
            device_filter: std::env::var("SHADEL_DEVICE").ok().filter(|s| !s.is_empty()),
            force_staging: flag("SHADEL_FORCE_STAGING"),
        }
    }
}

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

pub(crate) struct Shared {
    /// Keeps the loader library mapped while the instance lives.
    pub _entry: ash::Entry,
    pub instance: ash::Instance,
    pub debug: Option<(ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    pub debug_device: Option<ext::debug_utils::Device>,
    #[allow(dead_code)]
    pub physical: vk::PhysicalDevice,
    pub device: ash::Device,
    pub queue: Mutex<vk::Queue>,
    #[allow(dead_code)]
    pub queue_family: u32,
    pub accel: khr::acceleration_structure::Device,
    pub allocator: ManuallyDrop<Arc<Mutex<Allocator>>>,
    pub command_pool: Mutex<vk::CommandPool>,
    pub report: DeviceReport,
    pub canary: Canary,
    pub force_staging: bool,
    pub timestamp_valid_bits: u32,
}

impl Drop for Shared {
    fn drop(&mut self) {
        unsafe {
            let _ = self.device.device_wait_idle();
            self.device.destroy_command_pool(*self.command_pool.get_mut().unwrap(), None);
            ManuallyDrop::drop(&mut self.allocator);
            self.device.destroy_device(None);
            if let Some((loader, messenger)) = self.debug.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

/// A Vulkan 1.3 device with ray queries, its queue, memory allocator and validation canary.
///
/// Cheap to clone (all clones share the device). Resources made from it keep it alive.
#[derive(Clone)]
pub struct GpuContext {
    pub(crate) shared: Arc<Shared>,
}

/// Features shadel enables, chained for querying and for device creation.
struct FeatureChain {
    f2: vk::PhysicalDeviceFeatures2<'static>,
    v12: vk::PhysicalDeviceVulkan12Features<'static>,
    v13: vk::PhysicalDeviceVulkan13Features<'static>,
    accel: vk::PhysicalDeviceAccelerationStructureFeaturesKHR<'static>,
    ray_query: vk::PhysicalDeviceRayQueryFeaturesKHR<'static>,
}

impl FeatureChain {
    fn new() -> Box<Self> {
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

    /// (name, available) for every feature shadel needs.
    fn required(&self) -> Vec<(&'static str, bool)> {
        let t = |b: vk::Bool32| b == vk::TRUE;
        vec![
            ("shaderInt64", t(self.f2.features.shader_int64)),
            ("bufferDeviceAddress", t(self.v12.buffer_device_address)),
            ("scalarBlockLayout", t(self.v12.scalar_block_layout)),
            ("hostQueryReset", t(self.v12.host_query_reset)),
            ("synchronization2", t(self.v13.synchronization2)),
            ("maintenance4", t(self.v13.maintenance4)),
            ("accelerationStructure", t(self.accel.acceleration_structure)),
            ("rayQuery", t(self.ray_query.ray_query)),
        ]
    }

    /// Turns on exactly the features shadel needs.
    fn enable_required(&mut self) {
        let on = vk::TRUE;
        self.f2.features = vk::PhysicalDeviceFeatures { shader_int64: on, ..Default::default() };
        let (p12, p13, pa, pr) = (self.v12.p_next, self.v13.p_next, self.accel.p_next, self.ray_query.p_next);
        self.v12 = vk::PhysicalDeviceVulkan12Features {
            buffer_device_address: on,
            scalar_block_layout: on,
            host_query_reset: on,
            p_next: p12,
            ..Default::default()
        };
        self.v13 = vk::PhysicalDeviceVulkan13Features {
            synchronization2: on,
            maintenance4: on,
            p_next: p13,
            ..Default::default()
        };
        self.accel = vk::PhysicalDeviceAccelerationStructureFeaturesKHR {
            acceleration_structure: on,
            p_next: pa,
            ..Default::default()
        };
        self.ray_query = vk::PhysicalDeviceRayQueryFeaturesKHR { ray_query: on, p_next: pr, ..Default::default() };
    }
}

fn cstr_array(raw: &[c_char]) -> String {
    unsafe { CStr::from_ptr(raw.as_ptr()) }.to_string_lossy().into_owned()
}

/// Inspects one physical device: name, driver, API version, extensions, features and limits.
fn probe(instance: &ash::Instance, pd: vk::PhysicalDevice) -> DeviceReport {
    unsafe {
        let mut driver = vk::PhysicalDeviceDriverProperties::default();
        let mut accel_props = vk::PhysicalDeviceAccelerationStructurePropertiesKHR::default();
        let props = {
            let mut p2 = vk::PhysicalDeviceProperties2::default().push_next(&mut driver).push_next(&mut accel_props);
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
        let api_version = (vk::api_version_major(api), vk::api_version_minor(api), vk::api_version_patch(api));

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
        let host_visible_device_local = mem.memory_types[..mem.memory_type_count as usize].iter().any(|t| {
            t.property_flags.contains(vk::MemoryPropertyFlags::DEVICE_LOCAL | vk::MemoryPropertyFlags::HOST_VISIBLE)
        });
        let l = &props.limits;
        DeviceReport {
            name: cstr_array(&props.device_name),
            device_type: format!("{:?}", props.device_type).to_lowercase().replace('_', " "),
            driver: format!("{} {}", cstr_array(&driver.driver_name), cstr_array(&driver.driver_info)).trim().to_string(),
            api_version,
            ray_query: has(khr::ray_query::NAME) && feature("rayQuery"),
            acceleration_structure: has(khr::acceleration_structure::NAME) && feature("accelerationStructure"),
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
                min_scratch_alignment: accel_props.min_acceleration_structure_scratch_offset_alignment,
                device_local_bytes,
                host_visible_device_local,
            },
        }
    }
}

fn load_entry() -> Result<ash::Entry, GpuError> {
    unsafe { ash::Entry::load() }.map_err(|e| GpuError::Loader(e.to_string()))
}

fn create_instance(entry: &ash::Entry, validation: bool, canary: &Canary) -> Result<(ash::Instance, bool), GpuError> {
    unsafe {
        let layers = entry.enumerate_instance_layer_properties().vk("vkEnumerateInstanceLayerProperties")?;
        let has_validation = layers.iter().any(|l| cstr_array(&l.layer_name).as_bytes() == VALIDATION_LAYER.to_bytes());
        if validation && !has_validation {
            return Err(GpuError::NoValidationLayer);
        }
        let inst_exts = entry.enumerate_instance_extension_properties(None).vk("vkEnumerateInstanceExtensionProperties")?;
        let has_debug_utils = inst_exts.iter().any(|e| cstr_array(&e.extension_name).as_bytes() == ext::debug_utils::NAME.to_bytes());

        let app = vk::ApplicationInfo::default()
            .application_name(c"shadel")
            .engine_name(c"shadel")
            .api_version(vk::API_VERSION_1_3);
        let layer_ptrs: Vec<*const c_char> = if validation { vec![VALIDATION_LAYER.as_ptr()] } else { vec![] };
        let ext_ptrs: Vec<*const c_char> = if has_debug_utils { vec![ext::debug_utils::NAME.as_ptr()] } else { vec![] };
        let enables = [
            vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION,
        ];
        let mut vfeatures = vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
        let mut messenger_info = messenger_info(canary);
        let mut info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layer_ptrs)
            .enabled_extension_names(&ext_ptrs);
        if validation {
            // Chained so that instance creation itself is validated too.
            info = info.push_next(&mut vfeatures).push_next(&mut messenger_info);
        }
        let instance = entry.create_instance(&info, None).vk("vkCreateInstance")?;
        Ok((instance, has_debug_utils))
    }
}

fn messenger_info(canary: &Canary) -> vk::DebugUtilsMessengerCreateInfoEXT<'static> {
    vk::DebugUtilsMessengerCreateInfoEXT::default()
        .message_severity(
            vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                | vk::DebugUtilsMessageSeverityFlagsEXT::INFO,
        )
        .message_type(
            vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
        )
        .pfn_user_callback(Some(debug_callback))
        .user_data(canary.as_user_data())
}

/// Every physical device with what it offers and lacks (for `shadel info` and for error messages).
pub fn probe_devices() -> Result<Vec<DeviceReport>, GpuError> {
    let entry = load_entry()?;
    let (instance, _) = create_instance(&entry, false, &Canary::default())?;
    let reports = unsafe { instance.enumerate_physical_devices() }
        .vk("vkEnumeratePhysicalDevices")
        .map(|pds| pds.into_iter().map(|pd| probe(&instance, pd)).collect());
    unsafe { instance.destroy_instance(None) };
    reports
}

impl GpuContext {
    /// Creates an instance and a device on the first qualifying Vulkan 1.3 device (or the one
    /// `config.device_filter` names). When none qualifies, the error lists every device found
    /// and what each lacks.
    pub fn new(config: &GpuConfig) -> Result<Self, GpuError> {
        let entry = load_entry()?;
        let canary = Canary::default();
        let (instance, has_debug_utils) = create_instance(&entry, config.validation, &canary)?;
        // From here on, failures must destroy the instance.
        let guard = scopeguard(instance.clone());
        let debug = if config.validation && has_debug_utils {
            let loader = ext::debug_utils::Instance::new(&entry, &instance);
            let m = unsafe { loader.create_debug_utils_messenger(&messenger_info(&canary), None) }
                .vk("vkCreateDebugUtilsMessengerEXT")?;
            Some((loader, m))
        } else {
            None
        };
        let destroy_debug = |debug: &Option<(ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>| {
            if let Some((l, m)) = debug {
                unsafe { l.destroy_debug_utils_messenger(*m, None) };
            }
        };

        let pds = match unsafe { instance.enumerate_physical_devices() }.vk("vkEnumeratePhysicalDevices") {
            Ok(p) => p,
            Err(e) => {
                destroy_debug(&debug);
                return Err(e);
            }
        };
        let reports: Vec<(vk::PhysicalDevice, DeviceReport)> = pds.into_iter().map(|pd| (pd, probe(&instance, pd))).collect();
        let filter = config.device_filter.as_ref().map(|f| f.to_lowercase());
        let chosen = reports.iter().find(|(_, r)| {
            r.qualifies() && filter.as_ref().is_none_or(|f| r.name.to_lowercase().contains(f))
        });
        let Some((physical, report)) = chosen.cloned() else {
            destroy_debug(&debug);
            return Err(GpuError::NoSuitableDevice {
                filter: config.device_filter.clone(),
                devices: reports.into_iter().map(|(_, r)| r).collect(),
            });
        };

        let families = unsafe { instance.get_physical_device_queue_family_properties(physical) };
        let Some(queue_family) = families.iter().position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE)) else {
            destroy_debug(&debug);
            return Err(GpuError::Invalid(format!("{} has no compute queue", report.name)));
        };
        let timestamp_valid_bits = families[queue_family].timestamp_valid_bits;
        let priorities = [1.0f32];
        let queue_info = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family as u32)
            .queue_priorities(&priorities)];
        let ext_ptrs: Vec<*const c_char> = REQUIRED_DEVICE_EXTENSIONS.iter().map(|e| e.as_ptr()).collect();
        let mut chain = FeatureChain::new();
        chain.enable_required();
        let mut info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_info)
            .enabled_extension_names(&ext_ptrs);
        info.p_next = &chain.f2 as *const _ as *const _;
        let device = match unsafe { instance.create_device(physical, &info, None) }.vk("vkCreateDevice") {
            Ok(d) => d,
            Err(e) => {
                destroy_debug(&debug);
                return Err(e);
            }
        };
        let queue = unsafe { device.get_device_queue(queue_family as u32, 0) };
        let accel = khr::acceleration_structure::Device::new(&instance, &device);
        let debug_device = has_debug_utils.then(|| ext::debug_utils::Device::new(&instance, &device));
        let allocator = Allocator::new(&AllocatorCreateDesc {
            instance: instance.clone(),
            device: device.clone(),
            physical_device: physical,
            debug_settings: Default::default(),
            buffer_device_address: true,
            allocation_sizes: Default::default(),
        })
        ; 
        let pool = unsafe {
            device.create_command_pool(
                &vk::CommandPoolCreateInfo::default()
                    .queue_family_index(queue_family as u32)
                    .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
                None,
            )
        }
        .vk("vkCreateCommandPool");
        let (allocator, command_pool) = match (allocator, pool) {
            (Ok(a), Ok(p)) => (a, p),
            (a, p) => {
                let pool_err = match p {
                    Ok(p) => {
                        unsafe { device.destroy_command_pool(p, None) };
                        None
                    }
                    Err(e) => Some(e),
                };
                // The allocator must go before the device.
                let err = match a {
                    Ok(a) => {
                        drop(a);
                        pool_err.expect("one of the two failed")
                    }
                    Err(source) => GpuError::Alloc { name: "allocator".into(), source },
                };
                unsafe { device.destroy_device(None) };
                destroy_debug(&debug);
                return Err(err);
            }
        };
        guard.defuse();
        log::info!("shadel: using {report}");
        Ok(GpuContext {
            shared: Arc::new(Shared {
                _entry: entry,
                instance,
                debug,
                debug_device,
                physical,
                device,
                queue: Mutex::new(queue),
                queue_family: queue_family as u32,
                accel,
                allocator: ManuallyDrop::new(Arc::new(Mutex::new(allocator))),
                command_pool: Mutex::new(command_pool),
                report,
                canary,
                force_staging: config.force_staging,
                timestamp_valid_bits,
            }),
        })
    }

    /// The device's description and limits.
    pub fn report(&self) -> &DeviceReport {
        &self.shared.report
    }

    /// The validation messages recorded so far (empty unless validation is on).
    pub fn canary(&self) -> &Canary {
        &self.shared.canary
    }

    /// Whether validation layers are on for this context.
    pub fn validation(&self) -> bool {
        self.shared.debug.is_some()
    }

    /// Whether uploads and readbacks always go through staging buffers.
    pub fn force_staging(&self) -> bool {
        self.shared.force_staging
    }

    /// The raw device, for code inside `gpu` and `render_graph`.
    pub fn device(&self) -> &ash::Device {
        &self.shared.device
    }

    /// The acceleration-structure entry points.
    pub fn accel_loader(&self) -> &khr::acceleration_structure::Device {
        &self.shared.accel
    }

    /// Whether the queue writes timestamps.
    pub fn has_timestamps(&self) -> bool {
        self.shared.timestamp_valid_bits > 0
    }

    /// Records `record` into a fresh command buffer, submits it and waits for completion.
    pub fn submit_once<R>(&self, record: impl FnOnce(vk::CommandBuffer) -> R) -> Result<R, GpuError> {
        let d = &self.shared.device;
        unsafe {
            let pool = self.shared.command_pool.lock().unwrap();
            let cmd = d
                .allocate_command_buffers(
                    &vk::CommandBufferAllocateInfo::default()
                        .command_pool(*pool)
                        .level(vk::CommandBufferLevel::PRIMARY)
                        .command_buffer_count(1),
                )
                .vk("vkAllocateCommandBuffers")?[0];
            drop(pool);
            let free = || d.free_command_buffers(*self.shared.command_pool.lock().unwrap(), &[cmd]);
            if let Err(e) = d
                .begin_command_buffer(cmd, &vk::CommandBufferBeginInfo::default().flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT))
                .vk("vkBeginCommandBuffer")
            {
                free();
                return Err(e);
            }
            let out = record(cmd);
            let result = (|| {
                d.end_command_buffer(cmd).vk("vkEndCommandBuffer")?;
                let fence = d.create_fence(&vk::FenceCreateInfo::default(), None).vk("vkCreateFence")?;
                let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
                let submit = [vk::SubmitInfo2::default().command_buffer_infos(&cmds)];
                let r = {
                    let q = self.shared.queue.lock().unwrap();
                    d.queue_submit2(*q, &submit, fence).vk("vkQueueSubmit2")
                }
                .and_then(|_| d.wait_for_fences(&[fence], true, u64::MAX).vk("vkWaitForFences"));
                d.destroy_fence(fence, None);
                r
            })();
            free();
            result.map(|_| out)
        }
    }

    /// What the render graph needs of this device. The graph's executor keeps the device alive.
    pub fn rg_device(&self) -> shadel_rg::RgDevice {
        shadel_rg::RgDevice {
            device: self.shared.device.clone(),
            allocator: Arc::clone(&self.shared.allocator),
            debug_utils: self.shared.debug_device.clone(),
            timestamp_period_ns: self.shared.report.limits.timestamp_period_ns,
            keepalive: self.shared.clone(),
        }
    }

    /// Opens a debug label (shown by RenderDoc, Nsight, validation messages) on `cmd`.
    pub fn begin_label(&self, cmd: vk::CommandBuffer, name: &str) {
        if let Some(du) = &self.shared.debug_device {
            let name = CString::new(name.replace('\0', " ")).unwrap();
            let label = vk::DebugUtilsLabelEXT::default().label_name(&name).color([0.3, 0.6, 0.9, 1.0]);
            unsafe { du.cmd_begin_debug_utils_label(cmd, &label) };
        }
    }

    /// Closes the label opened by [`GpuContext::begin_label`].
    pub fn end_label(&self, cmd: vk::CommandBuffer) {
        if let Some(du) = &self.shared.debug_device {
            unsafe { du.cmd_end_debug_utils_label(cmd) };
        }
    }

    /// Names a Vulkan object for debuggers and validation messages.
    pub(crate) fn name_object<H: vk::Handle>(&self, handle: H, name: &str) {
        if let Some(du) = &self.shared.debug_device {
            let name = CString::new(name.replace('\0', " ")).unwrap();
            let info = vk::DebugUtilsObjectNameInfoEXT::default().object_handle(handle).object_name(&name);
            unsafe {
                let _ = du.set_debug_utils_object_name(&info);
            }
        }
    }

    /// A global memory barrier between two compute (or transfer / build) stages.
    pub fn memory_barrier(
        &self,
        cmd: vk::CommandBuffer,
        src: (vk::PipelineStageFlags2, vk::AccessFlags2),
        dst: (vk::PipelineStageFlags2, vk::AccessFlags2),
    ) {
        let b = [vk::MemoryBarrier2::default()
            .src_stage_mask(src.0)
            .src_access_mask(src.1)
            .dst_stage_mask(dst.0)
            .dst_access_mask(dst.1)];
        unsafe { self.shared.device.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().memory_barriers(&b)) };
    }

    /// Makes every earlier write visible to every later command and to the host. Used at the
    /// edges of one-shot work (uploads, readbacks, standalone passes) where a finer barrier buys
    /// nothing; the render graph derives precise barriers instead.
    pub fn full_barrier(&self, cmd: vk::CommandBuffer) {
        self.memory_barrier(
            cmd,
            (vk::PipelineStageFlags2::ALL_COMMANDS, vk::AccessFlags2::MEMORY_WRITE),
            (
                vk::PipelineStageFlags2::ALL_COMMANDS | vk::PipelineStageFlags2::HOST,
                vk::AccessFlags2::MEMORY_READ | vk::AccessFlags2::MEMORY_WRITE | vk::AccessFlags2::HOST_READ,
            ),
        );
    }

    /// Deliberately makes an invalid Vulkan call (a buffer with no usage flags), so tests can
    /// check that the validation canary catches and reports it. Harmless to the driver.
    pub fn make_invalid_call_for_canary_test(&self) {
        unsafe {
            let info = vk::BufferCreateInfo::default().size(16).usage(vk::BufferUsageFlags::empty());
            if let Ok(b) = self.shared.device.create_buffer(&info, None) {
                self.shared.device.destroy_buffer(b, None);
            }
        }
    }
}

/// Destroys an instance on drop unless defused (for early returns during creation).
struct InstanceGuard(Option<ash::Instance>);
fn scopeguard(i: ash::Instance) -> InstanceGuard {
    InstanceGuard(Some(i))
}
impl InstanceGuard {
    fn defuse(mut self) {
        self.0 = None;
    }
}
impl Drop for InstanceGuard {
    fn drop(&mut self) {
        if let Some(i) = self.0.take() {
            unsafe { i.destroy_instance(None) };
        }
    }
}
