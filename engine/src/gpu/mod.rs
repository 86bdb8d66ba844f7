//! Everything that touches Vulkan directly: instance and device creation, memory, buffers,
//! acceleration structures, compute pipelines, submission, timestamps and debug labels.
//!
//! The rest of the engine speaks in the handles defined here ([`Buffer`], [`Blas`], [`Tlas`],
//! [`ComputePipeline`]) and never calls `unsafe` Vulkan itself. Resources hold a reference to the
//! device they were made on, so dropping them in any order is safe.
//!
//! ```no_run
//! use shadel_engine::gpu::{GpuConfig, GpuContext};
//! let ctx = GpuContext::new(&GpuConfig::from_env()).expect("no Vulkan device with ray queries");
//! let buf = ctx.upload_buffer("numbers", ash::vk::BufferUsageFlags::STORAGE_BUFFER, &[1u8, 2, 3, 4]).unwrap();
//! assert_eq!(ctx.read_buffer(&buf).unwrap(), vec![1, 2, 3, 4]);
//! assert!(ctx.canary().messages().is_empty());
//! ```

mod accel;
mod buffer;
mod canary;
mod context;
mod pipeline;
#[cfg(feature = "present")]
mod present;
mod timestamps;

pub use accel::{Blas, Tlas, TlasInstance};
pub use buffer::{Buffer, BufferDesc};
pub use canary::Canary;
pub use context::{
    check_physical_device, probe_devices, DeviceLimits, DeviceReport, ExternalDevice, GpuConfig,
    GpuContext, GpuError, REQUIRED_DEVICE_EXTENSIONS, REQUIRED_FEATURES,
};
pub use pipeline::{BindGroup, Binding, BindingKind, ComputePipeline};
#[cfg(feature = "present")]
pub use present::{Presenter, Screenshot};
pub use timestamps::TimestampPool;

pub use ash::vk;
pub use gpu_allocator::MemoryLocation;
