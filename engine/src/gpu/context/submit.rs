//! One-shot submission, barriers, debug labels and object names.

use ash::vk;

use super::{GpuContext, GpuError, VkResultExt};

impl GpuContext {
    /// Records `record` into a fresh command buffer, submits it and waits for completion.
    pub fn submit_once<R>(
        &self,
        record: impl FnOnce(vk::CommandBuffer) -> R,
    ) -> Result<R, GpuError> {
        let d = &self.shared.device;
        // SAFETY: the parent device (or instance) is live and the create info is complete and
        // outlives the call; the new object is owned and destroyed by the value made here.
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
                .begin_command_buffer(
                    cmd,
                    &vk::CommandBufferBeginInfo::default()
                        .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT),
                )
                .vk("vkBeginCommandBuffer")
            {
                free();
                return Err(e);
            }
            let out = record(cmd);
            let result = (|| {
                d.end_command_buffer(cmd).vk("vkEndCommandBuffer")?;
                let fence =
                    d.create_fence(&vk::FenceCreateInfo::default(), None).vk("vkCreateFence")?;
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

    /// Opens a debug label (shown by RenderDoc, Nsight, validation messages) on `cmd`.
    pub fn begin_label(&self, cmd: vk::CommandBuffer, name: &str) {
        shadel_rg::vkutil::begin_label(self.shared.debug_device.as_ref(), cmd, name);
    }

    /// Closes the label opened by [`GpuContext::begin_label`].
    pub fn end_label(&self, cmd: vk::CommandBuffer) {
        shadel_rg::vkutil::end_label(self.shared.debug_device.as_ref(), cmd);
    }

    /// Names a Vulkan object for debuggers and validation messages.
    pub(crate) fn name_object<H: vk::Handle>(&self, handle: H, name: &str) {
        shadel_rg::vkutil::name_object(self.shared.debug_device.as_ref(), handle, name);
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
        // SAFETY: `cmd` is a recording command buffer of this device (the one `submit_once` or the
        // caller's contract hands in); every handle recorded belongs to this context.
        unsafe {
            self.shared
                .device
                .cmd_pipeline_barrier2(cmd, &vk::DependencyInfo::default().memory_barriers(&b))
        };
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
                vk::AccessFlags2::MEMORY_READ
                    | vk::AccessFlags2::MEMORY_WRITE
                    | vk::AccessFlags2::HOST_READ,
            ),
        );
    }

    /// Deliberately makes an invalid Vulkan call (a buffer with no usage flags), so tests can
    /// check that the validation canary catches and reports it. Harmless to the driver.
    pub fn make_invalid_call_for_canary_test(&self) {
        // SAFETY: the parent device (or instance) is live and the create info is complete and
        // outlives the call; the new object is owned and destroyed by the value made here.
        unsafe {
            let info =
                vk::BufferCreateInfo::default().size(16).usage(vk::BufferUsageFlags::empty());
            if let Ok(b) = self.shared.device.create_buffer(&info, None) {
                self.shared.device.destroy_buffer(b, None);
            }
        }
    }
}
