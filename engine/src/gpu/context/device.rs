//! Device, queue and allocator: created by shadel ([`GpuContext::new`]) or wrapped from an
//! engine that owns them ([`GpuContext::from_external`]).

use std::ffi::c_char;
use std::mem::ManuallyDrop;
use std::sync::{Arc, Mutex};

use ash::{ext, khr, vk};
use gpu_allocator::vulkan::{Allocator, AllocatorCreateDesc};

use super::instance::{create_instance, load_entry, messenger_info, scopeguard};
use super::probe::{probe, FeatureChain, REQUIRED_DEVICE_EXTENSIONS};
use super::{DeviceReport, GpuConfig, GpuContext, GpuError, Shared, VkResultExt};
use crate::gpu::canary::Canary;

impl GpuContext {
    /// Creates an instance and a device on the first qualifying Vulkan 1.3 device (or the one
    /// `config.device_filter` names). When none qualifies, the error lists every device found
    /// and what each lacks.
    pub fn new(config: &GpuConfig) -> Result<Self, GpuError> {
        Self::create(config, None).map(|(ctx, _)| ctx)
    }

    /// [`GpuContext::new`], optionally for a window: the instance gets the window's surface
    /// extensions, the surface is made (and owned by the context, destroyed with it), and only a
    /// device with one queue family for graphics, compute and presenting to it qualifies; the
    /// device gets `VK_KHR_swapchain` and dynamic rendering.
    pub(crate) fn create(
        config: &GpuConfig,
        window: Option<&WindowRequest<'_>>,
    ) -> Result<(Self, vk::SurfaceKHR), GpuError> {
        let entry = load_entry()?;
        let canary = Canary::default();
        let extra = window.map_or(&[][..], |w| w.instance_extensions);
        let (instance, has_debug_utils) =
            create_instance(&entry, config.validation, &canary, extra)?;
        // From here on, failures must destroy the instance.
        let guard = scopeguard(instance.clone());
        let debug = if config.validation && has_debug_utils {
            let loader = ext::debug_utils::Instance::new(&entry, &instance);
            // SAFETY: the parent device (or instance) is live and the create info is complete and
            // outlives the call; the new object is owned and destroyed by the value made here.
            let m = unsafe { loader.create_debug_utils_messenger(&messenger_info(&canary), None) }
                .vk("vkCreateDebugUtilsMessengerEXT")?;
            Some((loader, m))
        } else {
            None
        };
        let surface = match window {
            Some(w) => match (w.create_surface)(&entry, &instance) {
                Ok(s) => Some((khr::surface::Instance::new(&entry, &instance), s)),
                Err(e) => {
                    destroy_debug(&debug);
                    return Err(e);
                }
            },
            None => None,
        };
        // Undoes the messenger and surface on an early return (the guard takes the instance).
        let cleanup =
            |debug: &Option<(ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
             surface: &Option<(khr::surface::Instance, vk::SurfaceKHR)>| {
                if let Some((l, s)) = surface {
                    // SAFETY: the object was created by this owner on a live device (or instance)
                    // and is destroyed once, after the work that used it completed (submissions are
                    // waited on).
                    unsafe { l.destroy_surface(*s, None) };
                }
                destroy_debug(debug);
            };

        // SAFETY: a live instance and one of its own physical devices; the query only writes into
        // Rust-owned memory.
        let pds = match unsafe { instance.enumerate_physical_devices() }
            .vk("vkEnumeratePhysicalDevices")
        {
            Ok(p) => p,
            Err(e) => {
                cleanup(&debug, &surface);
                return Err(e);
            }
        };
        // The queue family shadel uses: compute and graphics (the rasterized visibility), and for
        // a window presenting.
        let family_of = |pd: vk::PhysicalDevice| -> Option<u32> {
            // SAFETY: a live instance and one of its own physical devices; the query only writes
            // into Rust-owned memory.
            let families = unsafe { instance.get_physical_device_queue_family_properties(pd) };
            families
                .iter()
                .enumerate()
                .position(|(i, f)| match &surface {
                    None => {
                        f.queue_flags.contains(vk::QueueFlags::COMPUTE | vk::QueueFlags::GRAPHICS)
                    }
                    Some((loader, s)) => {
                        f.queue_flags.contains(vk::QueueFlags::COMPUTE | vk::QueueFlags::GRAPHICS)
                            // SAFETY: a live instance and one of its own physical devices; the
                            // query only writes into Rust-owned memory.
                            && unsafe {
                                loader.get_physical_device_surface_support(pd, i as u32, *s)
                            }
                            .unwrap_or(false)
                    }
                })
                .map(|i| i as u32)
        };
        let mut reports: Vec<(vk::PhysicalDevice, DeviceReport)> =
            pds.into_iter().map(|pd| (pd, probe(&instance, pd))).collect();
        if surface.is_some() {
            for (pd, r) in &mut reports {
                if r.qualifies() && family_of(*pd).is_none() {
                    r.missing.push(
                        "a queue family with graphics and compute that presents to the window"
                            .into(),
                    );
                }
            }
        }
        let filter = config.device_filter.as_ref().map(|f| f.to_lowercase());
        let chosen = reports.iter().find(|(_, r)| {
            r.qualifies() && filter.as_ref().is_none_or(|f| r.name.to_lowercase().contains(f))
        });
        let Some((physical, report)) = chosen.cloned() else {
            cleanup(&debug, &surface);
            return Err(GpuError::NoSuitableDevice {
                filter: config.device_filter.clone(),
                devices: reports.into_iter().map(|(_, r)| r).collect(),
            });
        };

        let Some(queue_family) = family_of(physical) else {
            cleanup(&debug, &surface);
            return Err(GpuError::Invalid(format!(
                "{} has no queue for both compute and graphics",
                report.name
            )));
        };
        let priorities = [1.0f32];
        let queue_info = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(queue_family)
            .queue_priorities(&priorities)];
        let mut ext_ptrs: Vec<*const c_char> =
            REQUIRED_DEVICE_EXTENSIONS.iter().map(|e| e.as_ptr()).collect();
        let mut chain = FeatureChain::new();
        chain.enable_required();
        if surface.is_some() {
            ext_ptrs.push(khr::swapchain::NAME.as_ptr());
        }
        let mut info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queue_info)
            .enabled_extension_names(&ext_ptrs);
        info.p_next = &chain.f2 as *const _ as *const _;
        let device =
            // SAFETY: the parent device (or instance) is live and the create info is complete and
            // outlives the call; the new object is owned and destroyed by the value made here.
            match unsafe { instance.create_device(physical, &info, None) }.vk("vkCreateDevice") {
                Ok(d) => d,
                Err(e) => {
                    cleanup(&debug, &surface);
                    return Err(e);
                }
            };
        // SAFETY: the device was created with one queue of this family.
        let queue = unsafe { device.get_device_queue(queue_family, 0) };
        let raw_surface = surface.as_ref().map_or(vk::SurfaceKHR::null(), |(_, s)| *s);
        let parts = DeviceParts {
            entry,
            instance,
            physical,
            device,
            queue,
            queue_family,
            report,
            debug,
            has_debug_utils,
            allocator: None,
            surface,
        };
        match Self::finish(parts, canary, config.force_staging, true) {
            Ok(ctx) => {
                guard.defuse();
                Ok((ctx, raw_surface))
            }
            Err(failed) => {
                let (e, parts) = *failed;
                // The allocator (if made) is gone; the device, surface and messenger are ours.
                // SAFETY: the object was created by this owner on a live device (or instance) and
                // is destroyed once, after the work that used it completed (submissions are waited
                // on).
                unsafe { parts.device.destroy_device(None) };
                cleanup(&parts.debug, &parts.surface);
                Err(e)
            }
        }
    }

    /// Wraps a device an engine created and owns. shadel makes its own command pool and (unless
    /// given one) its own allocator on it, submits one-shot work (uploads, acceleration-structure
    /// builds) to `queue`, and destroys nothing of the engine's. Returns an error naming every
    /// extension and feature the physical device lacks ([`REQUIRED_DEVICE_EXTENSIONS`],
    /// [`super::REQUIRED_FEATURES`]).
    ///
    /// # Safety
    /// The handles must be valid and stay valid while the context or anything made from it
    /// lives; `device` must have been created from `physical_device` with every extension in
    /// [`REQUIRED_DEVICE_EXTENSIONS`] and every feature in [`super::REQUIRED_FEATURES`] enabled;
    /// `queue` must belong to `queue_family`, which must support compute (and graphics, for the
    /// default rasterized visibility: [`crate::raster::Primary`]); and the engine must
    /// not use `queue` from another thread while shadel submits to it (shadel locks it only
    /// against itself).
    pub unsafe fn from_external(external: ExternalDevice) -> Result<Self, GpuError> {
        let report =
            super::probe::check_physical_device(&external.instance, external.physical_device)?;
        // SAFETY: a live instance and one of its own physical devices; the query only writes into
        // Rust-owned memory.
        let families = unsafe {
            external.instance.get_physical_device_queue_family_properties(external.physical_device)
        };
        let family = families.get(external.queue_family as usize).ok_or_else(|| {
            GpuError::Invalid(format!(
                "queue family {} does not exist on {}",
                external.queue_family, report.name
            ))
        })?;
        if !family.queue_flags.contains(vk::QueueFlags::COMPUTE) {
            return Err(GpuError::Invalid(format!(
                "queue family {} of {} has no compute support",
                external.queue_family, report.name
            )));
        }
        let has_debug_utils = external.debug_utils;
        let parts = DeviceParts {
            entry: external.entry,
            instance: external.instance,
            physical: external.physical_device,
            device: external.device,
            queue: external.queue,
            queue_family: external.queue_family,
            report,
            debug: None,
            has_debug_utils,
            allocator: external.allocator,
            surface: None,
        };
        Self::finish(parts, Canary::default(), false, false).map_err(|failed| failed.0)
    }

    /// Makes the allocator (unless given) and command pool, and the context around them.
    fn finish(
        p: DeviceParts,
        canary: Canary,
        force_staging: bool,
        owns_device: bool,
    ) -> Result<Self, Box<(GpuError, DeviceParts)>> {
        let families =
            // SAFETY: a live instance and one of its own physical devices; the query only writes
            // into Rust-owned memory.
            unsafe { p.instance.get_physical_device_queue_family_properties(p.physical) };
        let timestamp_valid_bits = families[p.queue_family as usize].timestamp_valid_bits;
        let allocator = match &p.allocator {
            Some(a) => Ok(Arc::clone(a)),
            None => Allocator::new(&AllocatorCreateDesc {
                instance: p.instance.clone(),
                device: p.device.clone(),
                physical_device: p.physical,
                debug_settings: Default::default(),
                buffer_device_address: true,
                allocation_sizes: Default::default(),
            })
            .map(|a| Arc::new(Mutex::new(a)))
            .map_err(|source| GpuError::Alloc { name: "allocator".into(), source }),
        };
        let allocator = match allocator {
            Ok(a) => a,
            Err(e) => return Err(Box::new((e, p))),
        };
        // SAFETY: the parent device (or instance) is live and the create info is complete and
        // outlives the call; the new object is owned and destroyed by the value made here.
        let pool = unsafe {
            p.device.create_command_pool(
                &vk::CommandPoolCreateInfo::default()
                    .queue_family_index(p.queue_family)
                    .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
                None,
            )
        }
        .vk("vkCreateCommandPool");
        let command_pool = match pool {
            Ok(c) => c,
            Err(e) => {
                // The allocator must go before the device.
                drop(allocator);
                return Err(Box::new((e, p)));
            }
        };
        log::info!("shadel: using {}", p.report);
        // SAFETY: a live instance and one of its own physical devices; the query only writes into
        // Rust-owned memory.
        let props = unsafe { p.instance.get_physical_device_properties(p.physical) };
        let pipeline_cache_path = super::pipeline_cache::cache_path(&props);
        let pipeline_cache =
            super::pipeline_cache::create(&p.device, &props, pipeline_cache_path.as_deref());
        let accel = khr::acceleration_structure::Device::new(&p.instance, &p.device);
        let debug_device =
            p.has_debug_utils.then(|| ext::debug_utils::Device::new(&p.instance, &p.device));
        Ok(GpuContext {
            shared: Arc::new(Shared {
                _entry: p.entry,
                instance: p.instance,
                debug: p.debug,
                debug_device,
                physical: p.physical,
                device: p.device,
                queue: Mutex::new(p.queue),
                queue_family: p.queue_family,
                accel,
                allocator: ManuallyDrop::new(allocator),
                command_pool: Mutex::new(command_pool),
                report: p.report,
                canary,
                force_staging,
                timestamp_valid_bits,
                owns_device,
                pipeline_cache,
                pipeline_cache_path,
                surface: p.surface,
            }),
        })
    }
}

/// The handles a context is made of, before it exists.
struct DeviceParts {
    entry: ash::Entry,
    instance: ash::Instance,
    physical: vk::PhysicalDevice,
    device: ash::Device,
    queue: vk::Queue,
    queue_family: u32,
    report: DeviceReport,
    debug: Option<(ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    has_debug_utils: bool,
    allocator: Option<Arc<Mutex<Allocator>>>,
    surface: Option<(khr::surface::Instance, vk::SurfaceKHR)>,
}

fn destroy_debug(debug: &Option<(ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT)>) {
    if let Some((l, m)) = debug {
        // SAFETY: the object was created by this owner on a live device (or instance) and is
        // destroyed once, after the work that used it completed (submissions are waited on).
        unsafe { l.destroy_debug_utils_messenger(*m, None) };
    }
}

/// What [`GpuContext::create`] needs for a window: its instance extensions and a way to make its
/// surface on the new instance.
pub(crate) struct WindowRequest<'a> {
    pub instance_extensions: &'a [*const c_char],
    pub create_surface: &'a dyn Fn(&ash::Entry, &ash::Instance) -> Result<vk::SurfaceKHR, GpuError>,
}

/// An engine's own Vulkan objects, for [`GpuContext::from_external`].
pub struct ExternalDevice {
    pub entry: ash::Entry,
    pub instance: ash::Instance,
    pub physical_device: vk::PhysicalDevice,
    pub device: ash::Device,
    pub queue: vk::Queue,
    pub queue_family: u32,
    /// The engine's allocator, to share memory blocks with it (else shadel makes its own).
    pub allocator: Option<Arc<Mutex<Allocator>>>,
    /// Whether the instance has `VK_EXT_debug_utils` enabled (labels and object names).
    pub debug_utils: bool,
}
