//! CPU twins of GPU passes, on obvhs BVHs: the ground truth the GPU tests compare against.

mod direct;
mod visibility;

pub use direct::{mse, rel_mse, render_direct};
pub use visibility::{trace_visibility, CpuScene};
