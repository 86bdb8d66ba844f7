//! Shared helpers for the GPU integration tests: every context has validation (with
//! synchronization validation) on, and [`finish`] fails the test on any validation message.
#![allow(dead_code)]

use std::path::PathBuf;

use shadel::engine::gpu::{GpuConfig, GpuContext};

/// A validated context on the default device (lavapipe in CI).
pub fn gpu() -> GpuContext {
    gpu_with(GpuConfig { validation: true, ..GpuConfig::from_env() })
}

/// A validated context whose uploads and readbacks always go through staging buffers.
pub fn gpu_staging() -> GpuContext {
    gpu_with(GpuConfig { validation: true, force_staging: true, ..GpuConfig::from_env() })
}

fn gpu_with(config: GpuConfig) -> GpuContext {
    GpuContext::new(&config).unwrap_or_else(|e| panic!("cannot create a Vulkan context (run scripts/setup.sh): {e}"))
}

/// Fails the test if the validation layers reported anything.
pub fn finish(ctx: GpuContext) {
    ctx.canary().assert_clean();
}

/// A path inside the repository.
pub fn repo(path: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(path)
}
