//! CPU twins of GPU passes, on obvhs BVHs: the ground truth the GPU tests compare against.

mod direct;
mod disocclusion;
mod path;
mod visibility;

pub use direct::{mse, rel_mse, render_direct};
pub use disocclusion::{disocclusion, disocclusion_since};
pub use path::{cache_key, cosine_hemisphere, render_path, PathSettings};
pub use visibility::{trace_visibility, CpuScene};

/// Evaluates `pixel(x, y)` for every pixel of a `w`×`h` image on all cores (rows handed out one
/// at a time, so uneven rows balance), row-major; `progress(rows_done, h)` after each row.
pub(crate) fn parallel_pixels<T: Copy + Send>(
    w: u32,
    h: u32,
    fill: T,
    progress: impl Fn(u32, u32) + Sync,
    pixel: impl Fn(u32, u32) -> T + Sync,
) -> Vec<T> {
    let mut out = vec![fill; (w as usize) * (h as usize)];
    let rows = std::sync::Mutex::new(out.chunks_mut(w.max(1) as usize).enumerate());
    let done = std::sync::atomic::AtomicU32::new(0);
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    std::thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| loop {
                let Some((y, row)) = rows.lock().unwrap().next() else { break };
                for (x, px) in row.iter_mut().enumerate() {
                    *px = pixel(x as u32, y as u32);
                }
                progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, h);
            });
        }
    });
    out
}
