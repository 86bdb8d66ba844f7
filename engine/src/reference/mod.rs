//! CPU twins of GPU passes, on obvhs BVHs: the ground truth the GPU tests compare against.

mod visibility;

pub use visibility::{trace_visibility, CpuScene};
