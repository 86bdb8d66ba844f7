//! Light transport shared by the GPU kernels and their CPU twins (ARCHITECTURE §6): emissive-triangle
//! light lists sampled by power, next-event estimation, random numbers, robust ray offsets.
//! `shaders_glsl/include/sampling.glsl` mirrors every function here.

mod lights;
mod random;

pub use lights::{luminance, GpuLight, LightList, LightSample};
pub use random::{offset_ray, pcg_hash, Rng};
