//! shadel inside an engine that owns its Vulkan device, as an engine would do it: this program
//! creates its own ash instance, device and queue (enabling what shadel needs), its own storage
//! image and command buffers; it hands shadel the device, lets it record each frame into its own
//! command buffer and write its own image, then copies the image back and writes a PNG and an
//! EXR of the last frame.
//!
//! ```sh
//! cargo run --release --example embed -- [SCENE] [OUT_DIR] [FRAMES] [SIZE]
//! # defaults: scenes/cornell.toml out/embed 3 64 (os-htex, the scene's bounces)
//! ```
//! With `SHADEL_VALIDATION=1` the instance gets the validation layers (synchronization
//! validation on) and the program fails if they report anything.

use std::ffi::{c_char, c_void, CStr};
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{bail, Context, Result};
use ash::vk;
use shadel::engine::gpu::{
    check_physical_device, ExternalDevice, GpuContext, REQUIRED_DEVICE_EXTENSIONS,
};
use shadel::engine::render::{Method, RenderOptions, Renderer, TargetImage};
use shadel::engine::scene::Scene;

static VALIDATION_MESSAGES: AtomicUsize = AtomicUsize::new(0);

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    _: *mut c_void,
) -> vk::Bool32 {
    if severity.intersects(
        vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
            | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
    ) {
        VALIDATION_MESSAGES.fetch_add(1, Ordering::SeqCst);
        let msg = unsafe { CStr::from_ptr((*data).p_message) };
        eprintln!("validation: {}", msg.to_string_lossy());
    }
    vk::FALSE
}

/// The engine's own image, memory and readback buffer.
struct Target {
    image: vk::Image,
    view: vk::ImageView,
    memory: vk::DeviceMemory,
    readback: vk::Buffer,
    readback_memory: vk::DeviceMemory,
}

fn memory_type(
    instance: &ash::Instance,
    pd: vk::PhysicalDevice,
    bits: u32,
    flags: vk::MemoryPropertyFlags,
) -> Result<u32> {
    let props = unsafe { instance.get_physical_device_memory_properties(pd) };
    (0..props.memory_type_count)
        .find(|&i| {
            bits & (1 << i) != 0 && props.memory_types[i as usize].property_flags.contains(flags)
        })
        .context("no suitable memory type")
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene_path = args.first().map_or("scenes/cornell.toml", String::as_str);
    let out = std::path::PathBuf::from(args.get(1).map_or("out/embed", String::as_str));
    let frames: u32 =
        args.get(2).map_or(Ok(3), |s| s.parse()).context("FRAMES must be a number")?;
    let size: u32 = args.get(3).map_or(Ok(64), |s| s.parse()).context("SIZE must be a number")?;
    let validation = std::env::var("SHADEL_VALIDATION").is_ok_and(|v| !v.is_empty() && v != "0");
    let scene = Scene::load(scene_path)?;

    unsafe {
        // The engine's instance.
        let entry = ash::Entry::load().context("no Vulkan loader")?;
        let app = vk::ApplicationInfo::default().api_version(vk::API_VERSION_1_3);
        let layers = [c"VK_LAYER_KHRONOS_validation".as_ptr()];
        let extensions = [ash::ext::debug_utils::NAME.as_ptr()];
        let enables = [vk::ValidationFeatureEnableEXT::SYNCHRONIZATION_VALIDATION];
        let mut features =
            vk::ValidationFeaturesEXT::default().enabled_validation_features(&enables);
        let mut info = vk::InstanceCreateInfo::default().application_info(&app);
        if validation {
            info = info
                .enabled_layer_names(&layers)
                .enabled_extension_names(&extensions)
                .push_next(&mut features);
        }
        let instance = entry.create_instance(&info, None).context("vkCreateInstance")?;
        let messenger = if validation {
            let du = ash::ext::debug_utils::Instance::new(&entry, &instance);
            let mi = vk::DebugUtilsMessengerCreateInfoEXT::default()
                .message_severity(
                    vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                        | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
                )
                .message_type(
                    vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                        | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                        | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
                )
                .pfn_user_callback(Some(on_message));
            Some((du.create_debug_utils_messenger(&mi, None)?, du))
        } else {
            None
        };

        // The first physical device shadel can run on (shadel says what the others lack).
        let pds = instance.enumerate_physical_devices()?;
        let mut reasons = Vec::new();
        let Some(pd) = pds.iter().copied().find(|&pd| match check_physical_device(&instance, pd) {
            Ok(_) => true,
            Err(e) => {
                reasons.push(e.to_string());
                false
            }
        }) else {
            bail!("no device can run shadel:\n{}", reasons.join("\n"));
        };
        let family = instance
            .get_physical_device_queue_family_properties(pd)
            .iter()
            .position(|f| {
                f.queue_flags.contains(vk::QueueFlags::COMPUTE | vk::QueueFlags::GRAPHICS)
            })
            .context("no queue for compute and graphics")? as u32;

        // The engine's device, with the extensions and features shadel needs enabled.
        let mut f12 = vk::PhysicalDeviceVulkan12Features::default()
            .buffer_device_address(true)
            .scalar_block_layout(true)
            .host_query_reset(true)
            .shader_buffer_int64_atomics(true);
        let mut f13 = vk::PhysicalDeviceVulkan13Features::default()
            .synchronization2(true)
            .maintenance4(true)
            .dynamic_rendering(true);
        let mut accel = vk::PhysicalDeviceAccelerationStructureFeaturesKHR::default()
            .acceleration_structure(true);
        let mut ray_query = vk::PhysicalDeviceRayQueryFeaturesKHR::default().ray_query(true);
        let mut f2 = vk::PhysicalDeviceFeatures2::default().features(
            vk::PhysicalDeviceFeatures::default()
                .shader_int64(true)
                .fragment_stores_and_atomics(true),
        );
        let ext_names: Vec<*const c_char> =
            REQUIRED_DEVICE_EXTENSIONS.iter().map(|e| e.as_ptr()).collect();
        let priorities = [1.0f32];
        let queues = [vk::DeviceQueueCreateInfo::default()
            .queue_family_index(family)
            .queue_priorities(&priorities)];
        let device_info = vk::DeviceCreateInfo::default()
            .queue_create_infos(&queues)
            .enabled_extension_names(&ext_names)
            .push_next(&mut f2)
            .push_next(&mut f12)
            .push_next(&mut f13)
            .push_next(&mut accel)
            .push_next(&mut ray_query);
        let device = instance.create_device(pd, &device_info, None).context("vkCreateDevice")?;
        let queue = device.get_device_queue(family, 0);

        // The engine's output image (storage, RGBA f32) and a host-visible buffer to read it back.
        let (w, h) = (size, size);
        let image = device.create_image(
            &vk::ImageCreateInfo::default()
                .image_type(vk::ImageType::TYPE_2D)
                .format(vk::Format::R32G32B32A32_SFLOAT)
                .extent(vk::Extent3D { width: w, height: h, depth: 1 })
                .mip_levels(1)
                .array_layers(1)
                .samples(vk::SampleCountFlags::TYPE_1)
                .tiling(vk::ImageTiling::OPTIMAL)
                .usage(vk::ImageUsageFlags::STORAGE | vk::ImageUsageFlags::TRANSFER_SRC),
            None,
        )?;
        let req = device.get_image_memory_requirements(image);
        let memory = device.allocate_memory(
            &vk::MemoryAllocateInfo::default().allocation_size(req.size).memory_type_index(
                memory_type(
                    &instance,
                    pd,
                    req.memory_type_bits,
                    vk::MemoryPropertyFlags::DEVICE_LOCAL,
                )?,
            ),
            None,
        )?;
        device.bind_image_memory(image, memory, 0)?;
        let range = vk::ImageSubresourceRange {
            aspect_mask: vk::ImageAspectFlags::COLOR,
            base_mip_level: 0,
            level_count: 1,
            base_array_layer: 0,
            layer_count: 1,
        };
        let view = device.create_image_view(
            &vk::ImageViewCreateInfo::default()
                .image(image)
                .view_type(vk::ImageViewType::TYPE_2D)
                .format(vk::Format::R32G32B32A32_SFLOAT)
                .subresource_range(range),
            None,
        )?;
        let bytes = 16 * w as u64 * h as u64;
        let readback = device.create_buffer(
            &vk::BufferCreateInfo::default().size(bytes).usage(vk::BufferUsageFlags::TRANSFER_DST),
            None,
        )?;
        let req = device.get_buffer_memory_requirements(readback);
        let host = vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT;
        let readback_memory = device.allocate_memory(
            &vk::MemoryAllocateInfo::default()
                .allocation_size(req.size)
                .memory_type_index(memory_type(&instance, pd, req.memory_type_bits, host)?),
            None,
        )?;
        device.bind_buffer_memory(readback, readback_memory, 0)?;
        let target = Target { image, view, memory, readback, readback_memory };

        // shadel on the engine's device, writing the engine's image.
        let ctx = GpuContext::from_external(ExternalDevice {
            entry: entry.clone(),
            instance: instance.clone(),
            physical_device: pd,
            device: device.clone(),
            queue,
            queue_family: family,
            allocator: None,
            debug_utils: validation,
        })?;
        let options = RenderOptions {
            width: w,
            height: h,
            frames,
            ..RenderOptions::for_display(&scene, Method::OsHtex)
        };
        // with_target's contract: the image and view were made on this device above with the
        // target's format, usage and size, and are destroyed only after the renderer is dropped.
        let mut renderer = Renderer::with_target(
            &ctx,
            &scene,
            &options,
            TargetImage { image: target.image, view: target.view },
        )?;

        // The engine's frame loop: its own command pool, buffer and fence.
        let pool = device.create_command_pool(
            &vk::CommandPoolCreateInfo::default()
                .queue_family_index(family)
                .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
            None,
        )?;
        let cmd = device.allocate_command_buffers(
            &vk::CommandBufferAllocateInfo::default().command_pool(pool).command_buffer_count(1),
        )?[0];
        let fence = device.create_fence(&vk::FenceCreateInfo::default(), None)?;
        for frame in 0..frames {
            renderer.prepare_frame()?;
            device.begin_command_buffer(
                cmd,
                &vk::CommandBufferBeginInfo::default()
                    .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )?;
            // Sound (inside this block's `unsafe`): `cmd` is recording on the device the renderer
            // was made on, the last frame's fence was waited on, and the device is idle before the
            // renderer drops.
            renderer.record(cmd);
            if frame + 1 == frames {
                // shadel leaves the image in GENERAL, written by compute shaders; the engine moves
                // it to the layout its copy wants.
                let to_copy = [vk::ImageMemoryBarrier2::default()
                    .src_stage_mask(vk::PipelineStageFlags2::COMPUTE_SHADER)
                    .src_access_mask(vk::AccessFlags2::SHADER_STORAGE_WRITE)
                    .dst_stage_mask(vk::PipelineStageFlags2::ALL_TRANSFER)
                    .dst_access_mask(vk::AccessFlags2::TRANSFER_READ)
                    .old_layout(vk::ImageLayout::GENERAL)
                    .new_layout(vk::ImageLayout::TRANSFER_SRC_OPTIMAL)
                    .image(target.image)
                    .subresource_range(range)];
                device.cmd_pipeline_barrier2(
                    cmd,
                    &vk::DependencyInfo::default().image_memory_barriers(&to_copy),
                );
                let region = vk::BufferImageCopy::default()
                    .image_subresource(vk::ImageSubresourceLayers {
                        aspect_mask: vk::ImageAspectFlags::COLOR,
                        mip_level: 0,
                        base_array_layer: 0,
                        layer_count: 1,
                    })
                    .image_extent(vk::Extent3D { width: w, height: h, depth: 1 });
                device.cmd_copy_image_to_buffer(
                    cmd,
                    target.image,
                    vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                    target.readback,
                    &[region],
                );
                let to_host = [vk::MemoryBarrier2::default()
                    .src_stage_mask(vk::PipelineStageFlags2::ALL_TRANSFER)
                    .src_access_mask(vk::AccessFlags2::TRANSFER_WRITE)
                    .dst_stage_mask(vk::PipelineStageFlags2::HOST)
                    .dst_access_mask(vk::AccessFlags2::HOST_READ)];
                device.cmd_pipeline_barrier2(
                    cmd,
                    &vk::DependencyInfo::default().memory_barriers(&to_host),
                );
            }
            device.end_command_buffer(cmd)?;
            let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(cmd)];
            device.queue_submit2(
                queue,
                &[vk::SubmitInfo2::default().command_buffer_infos(&cmds)],
                fence,
            )?;
            device.wait_for_fences(&[fence], true, u64::MAX)?;
            device.reset_fences(&[fence])?;
            let done = renderer.finish_frame()?;
            eprintln!(
                "[embed] frame {}/{frames}: {:.1} ms GPU, {} shadels",
                frame + 1,
                done.timings.total_ms,
                done.stats.allocated
            );
        }
        let mapped =
            device.map_memory(target.readback_memory, 0, bytes, vk::MemoryMapFlags::empty())?
                as *const [f32; 4];
        let pixels: Vec<[f32; 4]> = std::slice::from_raw_parts(mapped, (w * h) as usize).to_vec();
        device.unmap_memory(target.readback_memory);

        std::fs::create_dir_all(&out)?;
        exr::prelude::write_rgb_file(out.join("frame.exr"), w as usize, h as usize, |x, y| {
            let p = pixels[y * w as usize + x];
            (p[0], p[1], p[2])
        })?;
        let srgb = |c: f32| {
            let c = if c.is_finite() { c.clamp(0.0, 1.0) } else { 0.0 };
            ((if c <= 0.0031308 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 }) * 255.0
                + 0.5) as u8
        };
        image::RgbImage::from_fn(w, h, |x, y| {
            let p = pixels[(y * w + x) as usize];
            image::Rgb([srgb(p[0]), srgb(p[1]), srgb(p[2])])
        })
        .save(out.join("frame.png"))?;

        // shadel first (it holds the device's objects), then the engine's own.
        drop(renderer);
        drop(ctx);
        device.device_wait_idle()?;
        device.destroy_fence(fence, None);
        device.destroy_command_pool(pool, None);
        device.destroy_image_view(target.view, None);
        device.destroy_image(target.image, None);
        device.free_memory(target.memory, None);
        device.destroy_buffer(target.readback, None);
        device.free_memory(target.readback_memory, None);
        device.destroy_device(None);
        if let Some((m, du)) = messenger {
            du.destroy_debug_utils_messenger(m, None);
        }
        instance.destroy_instance(None);
    }
    let n = VALIDATION_MESSAGES.load(Ordering::SeqCst);
    if n > 0 {
        bail!("{n} validation message(s)");
    }
    eprintln!(
        "[embed] wrote {}/frame.exr and frame.png ({frames} frames, {size}x{size})",
        out.display()
    );
    Ok(())
}
