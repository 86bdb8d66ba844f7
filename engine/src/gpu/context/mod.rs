//! The Vulkan context, split by concern: [`probe`] (what a device offers and lacks),
//! [`instance`] (loader, instance, validation messenger), [`device`] (device, queue and allocator
//! creation, or wrapping an engine's own), [`submit`] (one-shot submission, barriers, labels).

mod device;
mod instance;
mod pipeline_cache;
mod probe;
mod submit;

use std::mem::ManuallyDrop;
use std::sync::{Arc, Mutex};

use ash::{ext, khr, vk};
use gpu_allocator::vulkan::Allocator;

use super::canary::Canary;

pub use device::ExternalDevice;
#[cfg_attr(not(feature = "present"), allow(unused_imports))]
pub(crate) use device::WindowRequest;
pub use probe::{
    check_physical_device, probe_devices, DeviceLimits, DeviceReport, REQUIRED_DEVICE_EXTENSIONS,
    REQUIRED_FEATURES,
};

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
        return "  (no Vulkan devices found; on Debian run scripts/setup.sh to install lavapipe)"
            .into();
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

pub(crate) struct Shared {
    /// Keeps the loader library mapped while the instance lives.
    pub _entry: ash::Entry,
    pub instance: ash::Instance,
    pub debug: Option<(ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    pub debug_device: Option<ext::debug_utils::Device>,
    pub physical: vk::PhysicalDevice,
    pub device: ash::Device,
    pub queue: Mutex<vk::Queue>,
    pub queue_family: u32,
    pub accel: khr::acceleration_structure::Device,
    pub allocator: ManuallyDrop<Arc<Mutex<Allocator>>>,
    pub command_pool: Mutex<vk::CommandPool>,
    pub report: DeviceReport,
    pub canary: Canary,
    pub force_staging: bool,
    pub timestamp_valid_bits: u32,
    /// Whether shadel created the instance and device (and destroys them), or wraps an engine's.
    pub owns_device: bool,
    /// Shared by every pipeline made on this context; written back to its file on drop.
    pub pipeline_cache: vk::PipelineCache,
    pub pipeline_cache_path: Option<std::path::PathBuf>,
    /// The window surface of a context made for one (destroyed after the device).
    pub surface: Option<(khr::surface::Instance, vk::SurfaceKHR)>,
}

impl Drop for Shared {
    fn drop(&mut self) {
        // SAFETY: the fence and queue belong to this live device; waiting has no other effect.
        unsafe {
            let _ = self.device.device_wait_idle();
            self.device.destroy_command_pool(*self.command_pool.get_mut().unwrap(), None);
            pipeline_cache::save(
                &self.device,
                self.pipeline_cache,
                self.pipeline_cache_path.as_deref(),
            );
            self.device.destroy_pipeline_cache(self.pipeline_cache, None);
            ManuallyDrop::drop(&mut self.allocator);
            if !self.owns_device {
                return;
            }
            self.device.destroy_device(None);
            if let Some((loader, surface)) = self.surface.take() {
                loader.destroy_surface(surface, None);
            }
            if let Some((loader, messenger)) = self.debug.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.instance.destroy_instance(None);
        }
    }
}

/// Cheap to clone (all clones share the device). Resources made from it keep it alive.
#[derive(Clone)]
pub struct GpuContext {
    pub(crate) shared: Arc<Shared>,
}

impl GpuContext {
    /// The device's description and limits.
    pub fn report(&self) -> &DeviceReport {
        &self.shared.report
    }

    /// Whether the queue shadel submits to runs graphics work (the rasterized visibility draws;
    /// an engine's compute-only queue needs [`crate::raster::Primary::Ray`]).
    pub fn queue_has_graphics(&self) -> bool {
        let s = &self.shared;
        let families =
            // SAFETY: a live instance and one of its own physical devices; the query only writes
            // into Rust-owned memory.
            unsafe { s.instance.get_physical_device_queue_family_properties(s.physical) };
        families
            .get(s.queue_family as usize)
            .is_some_and(|f| f.queue_flags.contains(vk::QueueFlags::GRAPHICS))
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

    /// The file the pipeline cache is loaded from and saved to (None: memory only).
    pub fn pipeline_cache_path(&self) -> Option<&std::path::Path> {
        self.shared.pipeline_cache_path.as_deref()
    }

    /// Writes the pipeline cache to its file now (it is also written when the context goes).
    pub fn save_pipeline_cache(&self) {
        pipeline_cache::save(
            &self.shared.device,
            self.shared.pipeline_cache,
            self.pipeline_cache_path(),
        );
    }

    /// Waits until the device has finished everything submitted to it (`vkDeviceWaitIdle`).
    pub fn wait_idle(&self) -> Result<(), GpuError> {
        // vkDeviceWaitIdle needs every queue externally synchronized: hold the one queue's lock.
        let _queue = self
            .shared
            .queue
            .lock()
            .map_err(|_| GpuError::Invalid("the queue's lock is poisoned".into()))?;
        // SAFETY: the device is live while the context is, and its queue is held (above).
        unsafe { self.shared.device.device_wait_idle() }.vk("vkDeviceWaitIdle")
    }

    /// Whether the queue writes timestamps.
    pub fn has_timestamps(&self) -> bool {
        self.shared.timestamp_valid_bits > 0
    }

    /// What the render graph needs of this device. The graph's executor keeps the device alive.
    pub fn rg_device(&self) -> shadel_rg::RgDevice {
        shadel_rg::RgDevice {
            device: self.shared.device.clone(),
            allocator: Arc::clone(&self.shared.allocator),
            debug_utils: self.shared.debug_device.clone(),
            timestamp_period_ns: self.shared.report.limits.timestamp_period_ns,
            timestamp_valid_bits: self.shared.timestamp_valid_bits,
            pipeline_cache: self.shared.pipeline_cache,
            keepalive: self.shared.clone(),
        }
    }
}
