//! The object-space denoiser's arithmetic: the CPU twin of `shaders_glsl/include/denoise.glsl`.
//!
//! Each virtual texel is its own history. A texel shaded this frame blends its new estimate
//! into the average of its earlier ones ([`accumulate`]), found at the same virtual address
//! through last frame's page table: nothing is reprojected, so a moving camera keeps every
//! history and only texels that became resident start over. The average spans at most
//! [`max_frames`] frames (fewer while anything moves) and is cut short where an estimate leaves the history's
//! luminance bounds (the lighting changed). Then [`ITERATIONS`] à-trous iterations filter across
//! texels in Htex space, their taps stepping through the halfedge adjacency into neighbouring
//! quads, weighted by [`tap_weight`]: object-space normals (creases keep their sides) and
//! luminance against the variance the moments give ([`variance`]).
//!
//! ```
//! use glam::Vec3;
//! use shadel_engine::object_space::denoise::{accumulate, History};
//! let mut mean = Vec3::ZERO;
//! let mut h = History::EMPTY;
//! for e in [1.0, 3.0, 2.0] {
//!     accumulate(&mut mean, &mut h, Vec3::splat(e), 32.0);
//! }
//! assert!((mean.x - 2.0).abs() < 1e-6 && h.n == 3.0); // the plain mean while the history is short
//! ```

use glam::Vec3;

use crate::shading::luminance;

/// Frames a texel's average spans at most while every instance holds still (the camera may
/// move: a texel's light does not depend on it): the lighting only changes where an estimate
/// says so.
pub const STILL_MAX_FRAMES: u32 = 32;
/// … and while an instance moves: none. The light on every surface may change a little each
/// frame (shadows and bounced light follow a moving object), too little for one estimate to
/// leave the history's bounds, and an average trails behind it: on `scenes/moving.toml` at 128²
/// the per-frame relMSE was 0.0076 with the spatial iterations alone, 0.016 averaging 2 shadings
/// and 0.026 averaging 4 (raw: 0.018). ReSTIR's own temporal reuse still runs.
pub const MOVING_MAX_FRAMES: u32 = 1;

/// Frames after an instance moved in which no history is kept yet: ReSTIR's reservoirs still
/// carry light from before the change for a frame or two, and an average that started then
/// would hold it (on `scenes/light-switch.toml` the lag after each switch was 4.3 frames
/// averaging from the first still frame; BENCHMARKS, "The object-space denoiser").
pub const SETTLE_FRAMES: u32 = 4;

/// Frames a texel's average spans at most in a frame whose instances have held still for
/// `still_frames` frames in a row, this one included (0: one moved this frame).
///
/// ```
/// use shadel_engine::object_space::denoise::{max_frames, SETTLE_FRAMES};
/// assert_eq!(max_frames(0), 1);
/// assert_eq!(max_frames(SETTLE_FRAMES - 1), 1);
/// assert!(max_frames(SETTLE_FRAMES) > 1);
/// ```
pub fn max_frames(still_frames: u32) -> u32 {
    if still_frames >= SETTLE_FRAMES {
        STILL_MAX_FRAMES
    } else {
        MOVING_MAX_FRAMES
    }
}

/// À-trous iterations; iteration i's taps lie 2^i texels apart (at most a quad's width). A third
/// (taps 4 apart) lowered the per-frame relMSE by under 7 % on the Cornell box, the moving
/// sphere and Spot at 128² and cost a third more; a 4-tap cross in 3 iterations was worse than
/// the 3 × 3 kernel in 2 and no cheaper (BENCHMARKS, "The object-space denoiser").
pub const ITERATIONS: u32 = 2;

/// Standard deviations of the history's estimates an estimate may lie from their mean before the
/// lighting counts as changed.
pub const BOUNDS_SIGMA: f32 = 3.0;
/// Histories shorter than this bound nothing (and count as spreading as far as their mean).
pub const BOUNDS_MIN_FRAMES: f32 = 4.0;
/// What a history is cut to where an estimate leaves its bounds.
pub const CUT_FRAMES: f32 = 3.0;
/// The normal edge stop: the taps' cosine to this power.
pub const NORMAL_POWER: f32 = 64.0;
/// The luminance edge stop: differences in units of this many standard deviations.
pub const LUMINANCE_SIGMA: f32 = 4.0;

/// A texel's history: the mean luminance and mean squared luminance of its estimates and the
/// frames they average (0: none). 16 bytes on the GPU with the texel's normal.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct History {
    pub m1: f32,
    pub m2: f32,
    pub n: f32,
}

impl History {
    pub const EMPTY: History = History { m1: 0.0, m2: 0.0, n: 0.0 };

    /// The spread of the estimates around the history's mean.
    pub fn sigma(&self) -> f32 {
        (self.m2 - self.m1 * self.m1).max(0.0).sqrt()
    }
}

/// Blends estimate `e` into the history (`mean`: the accumulated irradiance), an average over at
/// most `max_frames` frames: the plain mean while shorter, exponential once full. An estimate
/// whose luminance leaves the history's bounds cuts it to [`CUT_FRAMES`] first.
pub fn accumulate(mean: &mut Vec3, h: &mut History, e: Vec3, max_frames: f32) {
    let l = luminance(e);
    let mut n = h.n;
    if n >= BOUNDS_MIN_FRAMES && (l - h.m1).abs() > BOUNDS_SIGMA * h.sigma() + 1e-3 * h.m1.abs() {
        n = n.min(CUT_FRAMES);
    }
    n = (n + 1.0).min(max_frames.max(1.0));
    let a = 1.0 / n;
    // As GLSL's mix: x·(1 − a) + y·a.
    let mix = |x: f32, y: f32| x * (1.0 - a) + y * a;
    *mean = Vec3::new(mix(mean.x, e.x), mix(mean.y, e.y), mix(mean.z, e.z));
    h.m1 = mix(h.m1, l);
    h.m2 = mix(h.m2, l * l);
    h.n = n;
}

/// The variance of the accumulated mean's luminance: the estimates' over the frames averaged; a
/// history shorter than [`BOUNDS_MIN_FRAMES`] is taken to spread at least as far as its mean.
pub fn variance(h: &History) -> f32 {
    let mut v = (h.m2 - h.m1 * h.m1).max(0.0);
    if h.n < BOUNDS_MIN_FRAMES {
        v = v.max(h.m1 * h.m1);
    }
    v / h.n.max(1.0)
}

/// The weight of a tap (irradiance `eq`, unit normal `nq`, luminance variance `var_q`) against
/// the centre (`ep`, `np`, `var_p`) at kernel weight `k`. The luminance stop takes the larger
/// deviation of the two, so it is symmetric: against the centre's alone a young bright texel
/// took in dark neighbours more than a dark one bright neighbours, and the image darkened.
pub fn tap_weight(k: f32, ep: Vec3, np: Vec3, var_p: f32, eq: Vec3, nq: Vec3, var_q: f32) -> f32 {
    let wn = np.dot(nq).max(0.0).powf(NORMAL_POWER);
    let dl = (luminance(ep) - luminance(eq)).abs();
    let wl = (-dl / (LUMINANCE_SIGMA * var_p.max(var_q).max(0.0).sqrt() + 1e-6)).exp();
    k * wn * wl
}

/// The 3 × 3 kernel's weight at offset (dx, dy) ∈ {−1, 0, 1}²: (1/4, 1/2, 1/4) per axis.
///
/// ```
/// use shadel_engine::object_space::denoise::kernel;
/// let total: f32 = (-1..=1).flat_map(|y| (-1..=1).map(move |x| kernel(x, y))).sum();
/// assert_eq!(total, 1.0);
/// ```
pub fn kernel(dx: i32, dy: i32) -> f32 {
    let k = |d: i32| if d == 0 { 0.5 } else { 0.25 };
    k(dx) * k(dy)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A constant estimate converges at once and stays; a jump far outside the bounds is
    /// followed within a few frames, not after the full window.
    #[test]
    fn a_lighting_change_cuts_the_history() {
        let (mut mean, mut h) = (Vec3::ZERO, History::EMPTY);
        for _ in 0..40 {
            accumulate(&mut mean, &mut h, Vec3::ONE, 32.0);
        }
        assert_eq!((mean, h.n), (Vec3::ONE, 32.0));
        accumulate(&mut mean, &mut h, Vec3::ZERO, 32.0);
        assert_eq!(h.n, 4.0, "cut to {CUT_FRAMES} + 1");
        assert!((mean.x - 0.75).abs() < 1e-6);
        // After the cut the average is the plain mean of the frames since (1/n): 3/12 of the old
        // value 8 frames on, where the full window would still hold 24/41.
        for _ in 0..8 {
            accumulate(&mut mean, &mut h, Vec3::ZERO, 32.0);
        }
        assert!((mean.x - 0.25).abs() < 1e-5, "{mean}");
    }

    /// Noise inside the bounds keeps the history growing: the average's variance falls as 1/n.
    #[test]
    fn noise_within_the_bounds_accumulates() {
        let (mut mean, mut h) = (Vec3::ZERO, History::EMPTY);
        for i in 0..64 {
            accumulate(&mut mean, &mut h, Vec3::splat(if i % 2 == 0 { 0.8 } else { 1.2 }), 32.0);
        }
        assert_eq!(h.n, 32.0);
        assert!((mean.x - 1.0).abs() < 0.02 && (h.sigma() - 0.2).abs() < 0.01);
        assert!((variance(&h) - 0.04 / 32.0).abs() < 1e-4);
    }

    /// Opposite normals and luminance far outside the centre's spread give (almost) no weight.
    #[test]
    fn the_edge_stops_stop() {
        let (e, n) = (Vec3::ONE, Vec3::Z);
        assert_eq!(tap_weight(0.25, e, n, 0.01, e, n, 0.01), 0.25);
        assert_eq!(tap_weight(0.25, e, n, 0.01, e, -n, 0.01), 0.0);
        assert!(tap_weight(0.25, e, n, 1e-4, e * 3.0, n, 1e-4) < 1e-6);
        assert!(tap_weight(0.25, e, n, 1.0, e * 1.1, n, 0.0) > 0.2);
        // Symmetric: either texel's deviation opens the stop.
        assert_eq!(
            tap_weight(0.25, e, n, 0.0, e * 1.1, n, 1.0),
            tap_weight(0.25, e * 1.1, n, 1.0, e, n, 0.0)
        );
    }
}
