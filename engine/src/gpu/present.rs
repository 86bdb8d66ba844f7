//! Presenting to a window (feature `present`, for `shadel view`): a [`GpuContext`] made for a
//! window's surface, its swapchain, egui drawn into each swapchain image, and screenshots of
//! exactly what was presented (the panel included).
//!
//! The caller renders with a `render::Renderer` on [`Presenter::context`] as usual and
//! shows the result as an egui texture; the presenter owns everything about the swapchain:
//! sizing, recreation when the window changes, and the frame's synchronization (one frame in
//! flight: [`Presenter::draw`] waits for the previous frame before it records the next).
//!
//! ```no_run
//! # fn window_handles() -> (raw_window_handle::RawDisplayHandle, raw_window_handle::RawWindowHandle) { unimplemented!() }
//! use shadel_engine::gpu::{GpuConfig, Presenter};
//! let (display, window) = window_handles(); // from winit: window.display_handle()?.as_raw(), …
//! let mut presenter = Presenter::new(&GpuConfig::from_env(), display, window, [800, 600]).unwrap();
//! let egui_ctx = egui::Context::default();
//! let out = egui_ctx.run_ui(egui::RawInput::default(), |root| {
//!     egui::CentralPanel::default().show(root, |ui| ui.label("hello"));
//! });
//! let primitives = egui_ctx.tessellate(out.shapes, out.pixels_per_point);
//! let shot = presenter.draw(out.textures_delta, &primitives, out.pixels_per_point, true).unwrap();
//! assert!(shot.is_some_and(|s| s.rgba.len() == 4 * (s.width * s.height) as usize));
//! ```

use std::ffi::c_char;
use std::sync::Arc;

use ash::{khr, vk};
use egui_ash_renderer::{DynamicRendering, Options, RenderMode, Renderer as EguiRenderer};
use raw_window_handle::{RawDisplayHandle, RawWindowHandle};

use super::buffer::{BufferDesc, MemoryLocationKey};
use super::context::{GpuConfig, GpuContext, GpuError, VkResultExt, WindowRequest};

/// The pixels of a presented frame: RGBA8 (sRGB-encoded), row 0 at the top.
pub struct Screenshot {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}

/// A window's swapchain and the egui renderer that draws into it.
pub struct Presenter {
    // Dropped before the context (declaration order), which outlives everything made from it.
    egui: EguiRenderer<egui_ash_renderer::allocator::GpuAllocator>,
    swapchain: Swapchain,
    pool: vk::CommandPool,
    cmd: vk::CommandBuffer,
    acquired: vk::Semaphore,
    fence: vk::Fence,
    /// egui textures to free once the frame that last drew them has completed.
    pending_free: Vec<egui::TextureId>,
    /// The window's size in pixels, and whether the swapchain must be remade before drawing.
    wanted: [u32; 2],
    stale: bool,
    ctx: GpuContext,
}

struct Swapchain {
    loader: khr::swapchain::Device,
    raw: vk::SwapchainKHR,
    images: Vec<vk::Image>,
    views: Vec<vk::ImageView>,
    /// One per image: signalled by the frame's submission, waited on by its present.
    rendered: Vec<vk::Semaphore>,
    format: vk::Format,
    extent: vk::Extent2D,
    /// Whether the images can be copied from (screenshots).
    copyable: bool,
}

impl Presenter {
    /// Makes a context for the window (see [`GpuContext::new`] for device choice; here the
    /// device must also present to the window), its swapchain at `size` pixels and the egui
    /// renderer.
    pub fn new(
        config: &GpuConfig,
        display: RawDisplayHandle,
        window: RawWindowHandle,
        size: [u32; 2],
    ) -> Result<Self, GpuError> {
        let extensions: Vec<*const c_char> = ash_window::enumerate_required_extensions(display)
            .map_err(|e| {
                GpuError::Invalid(format!("this window system has no Vulkan surface support: {e}"))
            })?
            .to_vec();
        let create_surface = |entry: &ash::Entry, instance: &ash::Instance| {
            // SAFETY: the handles come from a live window that outlives the presenter (the
            // caller's contract in `shadel view`: the window is dropped after the presenter).
            unsafe { ash_window::create_surface(entry, instance, display, window, None) }
                .vk("vkCreateSurfaceKHR")
        };
        let request =
            WindowRequest { instance_extensions: &extensions, create_surface: &create_surface };
        let (ctx, surface) = GpuContext::create(config, Some(&request))?;
        let d = ctx.device().clone();
        let family = ctx.shared.queue_family;
        // SAFETY: the parent device (or instance) is live and the create info is complete and
        // outlives the call; the new object is owned and destroyed by the value made here.
        unsafe {
            let pool = d
                .create_command_pool(
                    &vk::CommandPoolCreateInfo::default()
                        .queue_family_index(family)
                        .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER),
                    None,
                )
                .vk("vkCreateCommandPool")?;
            let cmd = d
                .allocate_command_buffers(
                    &vk::CommandBufferAllocateInfo::default()
                        .command_pool(pool)
                        .level(vk::CommandBufferLevel::PRIMARY)
                        .command_buffer_count(1),
                )
                .vk("vkAllocateCommandBuffers")?[0];
            let acquired = d
                .create_semaphore(&vk::SemaphoreCreateInfo::default(), None)
                .vk("vkCreateSemaphore")?;
            let fence = d
                .create_fence(
                    &vk::FenceCreateInfo::default().flags(vk::FenceCreateFlags::SIGNALED),
                    None,
                )
                .vk("vkCreateFence")?;
            let swapchain = Swapchain::new(&ctx, surface, size, vk::SwapchainKHR::null())?;
            let egui = EguiRenderer::with_gpu_allocator(
                Arc::clone(&*ctx.shared.allocator),
                d.clone(),
                RenderMode::DynamicRendering(DynamicRendering {
                    color_attachment_format: swapchain.format,
                    depth_attachment_format: None,
                    stencil_attachment_format: None,
                }),
                Options {
                    in_flight_frames: 1,
                    srgb_framebuffer: is_srgb(swapchain.format),
                    ..Default::default()
                },
            )
            .map_err(|e| GpuError::Invalid(format!("egui renderer: {e}")))?;
            log::info!(
                "window: {}×{} {:?} swapchain, {} images",
                swapchain.extent.width,
                swapchain.extent.height,
                swapchain.format,
                swapchain.images.len()
            );
            Ok(Presenter {
                egui,
                swapchain,
                pool,
                cmd,
                acquired,
                fence,
                pending_free: Vec::new(),
                wanted: size,
                stale: false,
                ctx,
            })
        }
    }

    /// The context to render on (shared with the swapchain).
    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    /// The swapchain's size in pixels.
    pub fn extent(&self) -> [u32; 2] {
        [self.swapchain.extent.width, self.swapchain.extent.height]
    }

    /// The window changed size: the swapchain is remade before the next frame.
    pub fn resize(&mut self, size: [u32; 2]) {
        if size != self.wanted {
            self.wanted = size;
            self.stale = true;
        }
    }

    /// Applies egui's texture changes, draws `primitives` into the next swapchain image and
    /// presents it; with `capture`, also returns the presented pixels. Returns `Ok(None)` when
    /// no frame was presented (a minimized window, or a swapchain that went out of date and is
    /// remade for the next call).
    pub fn draw(
        &mut self,
        mut textures: egui::TexturesDelta,
        primitives: &[egui::ClippedPrimitive],
        pixels_per_point: f32,
        capture: bool,
    ) -> Result<Option<Screenshot>, GpuError> {
        let d = self.ctx.device().clone();
        let applied = self.apply_textures(&mut textures);
        // egui asks that every delta be consumed, even when applying failed.
        textures.clear();
        applied?;
        if self.stale {
            self.recreate()?;
        }
        if self.wanted.contains(&0)
            || self.swapchain.extent.width == 0
            || self.swapchain.extent.height == 0
        {
            return Ok(None);
        }
        let sc = &self.swapchain;
        // SAFETY: the swapchain and semaphore belong to this device, and the semaphore is
        // unsignaled (the frame that used it was waited on).
        let index = match unsafe {
            sc.loader.acquire_next_image(sc.raw, u64::MAX, self.acquired, vk::Fence::null())
        } {
            Ok((i, suboptimal)) => {
                self.stale |= suboptimal;
                i as usize
            }
            // The semaphore is not signalled on failure: nothing to undo.
            Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => {
                self.stale = true;
                return Ok(None);
            }
            Err(e) => return Err(GpuError::Vk { call: "vkAcquireNextImageKHR", result: e }),
        };
        let capture = capture && sc.copyable;
        let extent = sc.extent;
        let readback = if capture {
            Some(self.ctx.create_buffer(
                "screenshot",
                BufferDesc {
                    size: 4 * extent.width as u64 * extent.height as u64,
                    usage: vk::BufferUsageFlags::TRANSFER_DST,
                    location: MemoryLocationKey::GpuToCpu,
                },
            )?)
        } else {
            None
        };
        let (image, view, rendered) = (sc.images[index], sc.views[index], sc.rendered[index]);
        // SAFETY: the command buffer's fence was waited on, so the device no longer executes it;
        // its pool allows resets.
        unsafe {
            d.reset_command_buffer(self.cmd, vk::CommandBufferResetFlags::empty())
                .vk("vkResetCommandBuffer")?;
            d.begin_command_buffer(
                self.cmd,
                &vk::CommandBufferBeginInfo::default()
                    .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
            )
            .vk("vkBeginCommandBuffer")?;
            // The acquire semaphore is waited on at the attachment-output stage, so the layout
            // change is ordered after it by starting there.
            image_barrier(
                &d,
                self.cmd,
                image,
                (
                    vk::ImageLayout::UNDEFINED,
                    vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
                    vk::AccessFlags2::NONE,
                ),
                (
                    vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                    vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
                    vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
                ),
            );
            let attachments = [vk::RenderingAttachmentInfo::default()
                .image_view(view)
                .image_layout(vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL)
                .load_op(vk::AttachmentLoadOp::CLEAR)
                .store_op(vk::AttachmentStoreOp::STORE)
                .clear_value(vk::ClearValue {
                    color: vk::ClearColorValue { float32: [0.02, 0.02, 0.02, 1.0] },
                })];
            let rendering = vk::RenderingInfo::default()
                .render_area(vk::Rect2D { offset: vk::Offset2D::default(), extent })
                .layer_count(1)
                .color_attachments(&attachments);
            d.cmd_begin_rendering(self.cmd, &rendering);
            let drawn = self.egui.cmd_draw(self.cmd, extent, pixels_per_point, primitives);
            d.cmd_end_rendering(self.cmd);
            drawn.map_err(|e| GpuError::Invalid(format!("egui draw: {e}")))?;
            let attachment = (
                vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
                vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT,
                vk::AccessFlags2::COLOR_ATTACHMENT_WRITE,
            );
            let present = (
                vk::ImageLayout::PRESENT_SRC_KHR,
                vk::PipelineStageFlags2::NONE,
                vk::AccessFlags2::NONE,
            );
            match &readback {
                Some(buffer) => {
                    let copy = (
                        vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                        vk::PipelineStageFlags2::COPY,
                        vk::AccessFlags2::TRANSFER_READ,
                    );
                    image_barrier(&d, self.cmd, image, attachment, copy);
                    let region = [vk::BufferImageCopy::default()
                        .image_subresource(vk::ImageSubresourceLayers {
                            aspect_mask: vk::ImageAspectFlags::COLOR,
                            mip_level: 0,
                            base_array_layer: 0,
                            layer_count: 1,
                        })
                        .image_extent(vk::Extent3D {
                            width: extent.width,
                            height: extent.height,
                            depth: 1,
                        })];
                    d.cmd_copy_image_to_buffer(
                        self.cmd,
                        image,
                        vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
                        buffer.raw(),
                        &region,
                    );
                    image_barrier(&d, self.cmd, image, copy, present);
                    self.ctx.memory_barrier(
                        self.cmd,
                        (vk::PipelineStageFlags2::COPY, vk::AccessFlags2::TRANSFER_WRITE),
                        (vk::PipelineStageFlags2::HOST, vk::AccessFlags2::HOST_READ),
                    );
                }
                None => image_barrier(&d, self.cmd, image, attachment, present),
            }
            d.end_command_buffer(self.cmd).vk("vkEndCommandBuffer")?;
            d.reset_fences(&[self.fence]).vk("vkResetFences")?;
            let waits = [vk::SemaphoreSubmitInfo::default()
                .semaphore(self.acquired)
                .stage_mask(vk::PipelineStageFlags2::COLOR_ATTACHMENT_OUTPUT)];
            let signals = [vk::SemaphoreSubmitInfo::default()
                .semaphore(rendered)
                .stage_mask(vk::PipelineStageFlags2::ALL_COMMANDS)];
            let cmds = [vk::CommandBufferSubmitInfo::default().command_buffer(self.cmd)];
            let submit = [vk::SubmitInfo2::default()
                .wait_semaphore_infos(&waits)
                .command_buffer_infos(&cmds)
                .signal_semaphore_infos(&signals)];
            let queue = *self.ctx.shared.queue.lock().unwrap();
            d.queue_submit2(queue, &submit, self.fence).vk("vkQueueSubmit2")?;
            let (swapchains, indices, wait) = ([sc.raw], [index as u32], [rendered]);
            let info = vk::PresentInfoKHR::default()
                .wait_semaphores(&wait)
                .swapchains(&swapchains)
                .image_indices(&indices);
            match sc.loader.queue_present(queue, &info) {
                Ok(suboptimal) => self.stale |= suboptimal,
                Err(vk::Result::ERROR_OUT_OF_DATE_KHR) => self.stale = true,
                Err(e) => return Err(GpuError::Vk { call: "vkQueuePresentKHR", result: e }),
            }
        }
        let Some(buffer) = readback else { return Ok(None) };
        // SAFETY: the fence and queue belong to this live device; waiting has no other effect.
        unsafe { d.wait_for_fences(&[self.fence], true, u64::MAX).vk("vkWaitForFences")? };
        let mut rgba = self.ctx.read_buffer(&buffer)?;
        if matches!(self.swapchain.format, vk::Format::B8G8R8A8_UNORM | vk::Format::B8G8R8A8_SRGB) {
            rgba.chunks_exact_mut(4).for_each(|p| p.swap(0, 2));
        }
        Ok(Some(Screenshot { width: extent.width, height: extent.height, rgba }))
    }

    /// Waits for the previous frame, then frees the textures it was the last to draw and
    /// uploads this frame's changes.
    fn apply_textures(&mut self, textures: &mut egui::TexturesDelta) -> Result<(), GpuError> {
        let d = self.ctx.device();
        // One frame in flight: the previous one is done with its image, textures and buffers.
        // SAFETY: the objects were created on this live device by this owner, are destroyed once,
        // and the device no longer uses them (the owner waits for its work before it drops).
        unsafe { d.wait_for_fences(&[self.fence], true, u64::MAX).vk("vkWaitForFences")? };
        for id in self.pending_free.drain(..) {
            self.egui
                .free_texture(id)
                .map_err(|e| GpuError::Invalid(format!("egui texture: {e}")))?;
        }
        let queue = self.ctx.shared.queue.lock().unwrap();
        // egui 0.36 may queue several changes of one texture in a frame: applied in order.
        for (id, deltas) in &textures.set {
            for delta in deltas {
                self.egui
                    .set_texture(*queue, self.pool, *id, delta)
                    .map_err(|e| GpuError::Invalid(format!("egui texture: {e}")))?;
            }
        }
        self.pending_free.extend(textures.free.iter().copied());
        Ok(())
    }

    fn recreate(&mut self) -> Result<(), GpuError> {
        // SAFETY: the fence and queue belong to this live device; waiting has no other effect.
        unsafe { self.ctx.device().device_wait_idle().vk("vkDeviceWaitIdle")? };
        let surface = self
            .ctx
            .shared
            .surface
            .as_ref()
            .map(|(_, s)| *s)
            .expect("a presenter's context has a surface");
        let next = Swapchain::new(&self.ctx, surface, self.wanted, self.swapchain.raw)?;
        let old = std::mem::replace(&mut self.swapchain, next);
        old.destroy(self.ctx.device());
        self.stale = false;
        Ok(())
    }
}

impl Drop for Presenter {
    fn drop(&mut self) {
        let d = self.ctx.device();
        // SAFETY: the fence and queue belong to this live device; waiting has no other effect.
        unsafe {
            let _ = d.device_wait_idle();
            self.swapchain.destroy(d);
            d.destroy_semaphore(self.acquired, None);
            d.destroy_fence(self.fence, None);
            d.destroy_command_pool(self.pool, None);
        }
    }
}

impl Swapchain {
    fn new(
        ctx: &GpuContext,
        surface: vk::SurfaceKHR,
        size: [u32; 2],
        old: vk::SwapchainKHR,
    ) -> Result<Self, GpuError> {
        let shared = &ctx.shared;
        let (surface_loader, _) =
            shared.surface.as_ref().expect("a presenter's context has a surface");
        let pd = shared.physical;
        // SAFETY: a live instance and one of its own physical devices; the query only writes into
        // Rust-owned memory.
        unsafe {
            let caps = surface_loader
                .get_physical_device_surface_capabilities(pd, surface)
                .vk("vkGetPhysicalDeviceSurfaceCapabilitiesKHR")?;
            let formats = surface_loader
                .get_physical_device_surface_formats(pd, surface)
                .vk("vkGetPhysicalDeviceSurfaceFormatsKHR")?;
            // 8-bit UNORM first: egui blends in gamma space and its shader encodes to sRGB itself.
            let format = [
                vk::Format::B8G8R8A8_UNORM,
                vk::Format::R8G8B8A8_UNORM,
                vk::Format::B8G8R8A8_SRGB,
                vk::Format::R8G8B8A8_SRGB,
            ]
            .iter()
            .find_map(|&f| {
                formats
                    .iter()
                    .find(|s| s.format == f && s.color_space == vk::ColorSpaceKHR::SRGB_NONLINEAR)
            })
            .or(formats.first())
            .copied()
            .ok_or_else(|| GpuError::Invalid("the window's surface offers no formats".into()))?;
            let extent = if caps.current_extent.width != u32::MAX {
                caps.current_extent
            } else {
                vk::Extent2D {
                    width: size[0].clamp(caps.min_image_extent.width, caps.max_image_extent.width),
                    height: size[1]
                        .clamp(caps.min_image_extent.height, caps.max_image_extent.height),
                }
            };
            let loader = khr::swapchain::Device::new(&shared.instance, &shared.device);
            let copyable = caps.supported_usage_flags.contains(vk::ImageUsageFlags::TRANSFER_SRC);
            if extent.width == 0 || extent.height == 0 {
                // Minimized: no swapchain until the window has an area again.
                return Ok(Swapchain {
                    loader,
                    raw: vk::SwapchainKHR::null(),
                    images: vec![],
                    views: vec![],
                    rendered: vec![],
                    format: format.format,
                    extent,
                    copyable,
                });
            }
            let mut count = caps.min_image_count + 1;
            if caps.max_image_count > 0 {
                count = count.min(caps.max_image_count);
            }
            let alpha = [
                vk::CompositeAlphaFlagsKHR::OPAQUE,
                vk::CompositeAlphaFlagsKHR::INHERIT,
                vk::CompositeAlphaFlagsKHR::PRE_MULTIPLIED,
                vk::CompositeAlphaFlagsKHR::POST_MULTIPLIED,
            ]
            .into_iter()
            .find(|&a| caps.supported_composite_alpha.contains(a))
            .unwrap_or(vk::CompositeAlphaFlagsKHR::OPAQUE);
            let mut usage = vk::ImageUsageFlags::COLOR_ATTACHMENT;
            if copyable {
                usage |= vk::ImageUsageFlags::TRANSFER_SRC;
            }
            let info = vk::SwapchainCreateInfoKHR::default()
                .surface(surface)
                .min_image_count(count)
                .image_format(format.format)
                .image_color_space(format.color_space)
                .image_extent(extent)
                .image_array_layers(1)
                .image_usage(usage)
                .image_sharing_mode(vk::SharingMode::EXCLUSIVE)
                .pre_transform(caps.current_transform)
                .composite_alpha(alpha)
                // FIFO is the one mode every driver has; it paces the viewer to the display.
                .present_mode(vk::PresentModeKHR::FIFO)
                .clipped(true)
                .old_swapchain(old);
            let raw = loader.create_swapchain(&info, None).vk("vkCreateSwapchainKHR")?;
            let mut sc = Swapchain {
                loader,
                raw,
                images: vec![],
                views: vec![],
                rendered: vec![],
                format: format.format,
                extent,
                copyable,
            };
            // From here `sc` owns what it holds: an early return destroys it.
            let fill = |sc: &mut Swapchain| -> Result<(), GpuError> {
                sc.images = sc.loader.get_swapchain_images(sc.raw).vk("vkGetSwapchainImagesKHR")?;
                for &image in &sc.images {
                    let range = vk::ImageSubresourceRange {
                        aspect_mask: vk::ImageAspectFlags::COLOR,
                        base_mip_level: 0,
                        level_count: 1,
                        base_array_layer: 0,
                        layer_count: 1,
                    };
                    let view_info = vk::ImageViewCreateInfo::default()
                        .image(image)
                        .view_type(vk::ImageViewType::TYPE_2D)
                        .format(sc.format)
                        .subresource_range(range);
                    sc.views.push(
                        shared
                            .device
                            .create_image_view(&view_info, None)
                            .vk("vkCreateImageView")?,
                    );
                    sc.rendered.push(
                        shared
                            .device
                            .create_semaphore(&vk::SemaphoreCreateInfo::default(), None)
                            .vk("vkCreateSemaphore")?,
                    );
                }
                Ok(())
            };
            if let Err(e) = fill(&mut sc) {
                sc.destroy(&shared.device);
                return Err(e);
            }
            Ok(sc)
        }
    }

    fn destroy(&self, d: &ash::Device) {
        // SAFETY: the objects were created on this live device by this owner, are destroyed once,
        // and the device no longer uses them (the owner waits for its work before it drops).
        unsafe {
            for &v in &self.views {
                d.destroy_image_view(v, None);
            }
            for &s in &self.rendered {
                d.destroy_semaphore(s, None);
            }
            if self.raw != vk::SwapchainKHR::null() {
                self.loader.destroy_swapchain(self.raw, None);
            }
        }
    }
}

fn is_srgb(format: vk::Format) -> bool {
    matches!(format, vk::Format::B8G8R8A8_SRGB | vk::Format::R8G8B8A8_SRGB)
}

/// One image layout transition: (layout, stage, access) before and after.
fn image_barrier(
    d: &ash::Device,
    cmd: vk::CommandBuffer,
    image: vk::Image,
    src: (vk::ImageLayout, vk::PipelineStageFlags2, vk::AccessFlags2),
    dst: (vk::ImageLayout, vk::PipelineStageFlags2, vk::AccessFlags2),
) {
    let range = vk::ImageSubresourceRange {
        aspect_mask: vk::ImageAspectFlags::COLOR,
        base_mip_level: 0,
        level_count: 1,
        base_array_layer: 0,
        layer_count: 1,
    };
    let b = [vk::ImageMemoryBarrier2::default()
        .image(image)
        .subresource_range(range)
        .old_layout(src.0)
        .src_stage_mask(src.1)
        .src_access_mask(src.2)
        .new_layout(dst.0)
        .dst_stage_mask(dst.1)
        .dst_access_mask(dst.2)];
    // SAFETY: `cmd` is a recording command buffer of this device (the one `submit_once` or the
    // caller's contract hands in); every handle recorded belongs to this context.
    unsafe {
        d.cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().image_memory_barriers(&b))
    };
}
