//! CPU twins of GPU passes, on obvhs BVHs: the ground truth the GPU tests compare against.

mod direct;
mod path;
mod visibility;

pub use direct::{mse, rel_mse, render_direct};
pub use path::{cache_key, cosine_hemisphere, render_path, PathSettings};
pub use visibility::{trace_visibility, CpuScene};
