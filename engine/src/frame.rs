//! The per-frame contract between Rust and every method's shaders
//! (`shaders_glsl/include/frame.glsl`): the push-constant block, its packed flags, the stats
//! words and the layout of the indirect dispatch arguments. Each number is named once here and
//! once in `frame.glsl`; `tests/contracts.rs` checks that the two agree.

use crate::visibility::GpuCameraFrame;

/// Workgroups of 64 that the clear nodes (`clear.comp`: os-htex's clear, the raster's) run at
/// most, each invocation clearing a strided run of words: lavapipe pays per workgroup (512 of
/// them for the occupancy took 0.25–0.35 ms).
pub const CLEAR_WORKGROUPS: u32 = 16;

/// Push constants of every node. Mirrors `Frame` in `frame.glsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct FramePush {
    pub cam: GpuCameraFrame,
    pub frame: u32,
    /// Physical shadel slots in the pool (Htex methods).
    pub capacity: u32,
    /// Virtual texture side in texels (Htex methods).
    pub extent: u32,
    pub light_count: u32,
    /// Light samples per texel (os-htex) or paths per pixel (pt) per frame.
    pub samples: u32,
    /// Shadel groups the atlas uses (`VtFrame::groups`): the clear and the allocator visit these.
    pub group_count: u32,
    /// Remap rounds in the graph.
    pub rounds: u32,
    /// [`FrameFlags`], packed.
    pub flags: u32,
    /// Indirect bounces after direct light ([`crate::shading::BOUNCES_UNBOUNDED`]: no limit).
    pub bounces: u32,
    /// Cosine of the crease angle of the Htex filter ([`shadel_htex::CreaseRule`]; os-htex).
    pub crease_cos: f32,
    /// The scene's diagonal ([`crate::shading::RayOffsets::scene`]): how far a sky sample lies.
    /// Rays take their object's offset scale (`ObjectInfo::offset_scale`).
    pub offset_scale: f32,
}

const _: () = {
    assert!(std::mem::size_of::<GpuCameraFrame>() == 80);
    assert!(std::mem::size_of::<FramePush>() == 124);
    assert!(std::mem::offset_of!(FramePush, flags) == 108);
};

/// Bit layout of [`FramePush::flags`] (`FLAG_*` in `frame.glsl`).
pub mod flags {
    /// Bits 0–7: frames the denoiser's average spans at most this frame (object-space methods).
    pub const DENOISE_FRAMES_MASK: u32 = 0xff;
    /// Bit 8: no persistent-layer fallback for texels without history.
    pub const NO_FALLBACK: u32 = 1 << 8;
    /// Bit 9: `basic` bias correction (else `none`).
    pub const BIAS_BASIC: u32 = 1 << 9;
    /// Bit 10: shade every shadel this frame, carrying nothing from the last (set by the
    /// renderer for the frame after instances were moved or removed through its API).
    pub const SHADE_ALL: u32 = 1 << 10;
    /// Bit 11: the `basic` correction traces the chosen candidate's visibility too.
    pub const RETRACE_CHOSEN: u32 = 1 << 11;
    /// Bit 12: a pixel past an object's coarsest level reads one tap drawn by the filter's
    /// weights (os-htex).
    pub const COARSE_STOCHASTIC: u32 = 1 << 12;
    /// Bit 13: the gather takes direct light per pixel; shade gives seen texels none
    /// (object-space methods, `DirectLight::Pixel`).
    pub const PIXEL_DIRECT: u32 = 1 << 13;
    /// Bit 14: the denoiser's histories start over (object-space methods: set by the renderer for
    /// the frame whose texels switch between holding direct light and not).
    pub const DENOISE_RESET: u32 = 1 << 14;
    /// Bits 16–23: spatial neighbours.
    pub const SPATIAL_SHIFT: u32 = 16;
    /// Bits 24–31: spatial radius in texels.
    pub const RADIUS_SHIFT: u32 = 24;
}

/// Uniform in [0, 1) per pixel and frame (`frame_pixel_random` in `frame.glsl`): the tap a
/// coarse pixel's stochastic filter reads (`htex::texture::Taps::pick`). `frame` is
/// [`FramePush::frame`], `width` the image's.
///
/// ```
/// use shadel_engine::frame::pixel_random;
/// let u = pixel_random([3, 5], 64, 7);
/// assert!((0.0..1.0).contains(&u) && u != pixel_random([3, 5], 64, 8));
/// ```
pub fn pixel_random([x, y]: [u32; 2], width: u32, frame: u32) -> f32 {
    let mut v = (y.wrapping_mul(width).wrapping_add(x)).wrapping_mul(0x9e37_79b9)
        ^ frame.wrapping_mul(0x85eb_ca6b).wrapping_add(0x68e3_1da4);
    v ^= v >> 16;
    v = v.wrapping_mul(0x7feb_352d);
    v ^= v >> 15;
    v = v.wrapping_mul(0x846c_a68b);
    v ^= v >> 16;
    (v >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// The unpacked [`FramePush::flags`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct FrameFlags {
    pub fallback: bool,
    pub bias_basic: bool,
    pub retrace_chosen: bool,
    pub coarse_stochastic: bool,
    pub pixel_direct: bool,
    pub spatial: u32,
    pub spatial_radius: u32,
    /// Frames the denoiser's average spans at most (1..=255).
    pub denoise_frames: u32,
}

impl FrameFlags {
    /// Packs the flags; each field must already be in its range (see `RenderOptions::validate`).
    pub fn pack(self) -> u32 {
        debug_assert!(self.spatial <= 0xff && self.spatial_radius <= 0xff);
        debug_assert!(self.denoise_frames <= flags::DENOISE_FRAMES_MASK);
        (if self.fallback { 0 } else { flags::NO_FALLBACK })
            | if self.bias_basic { flags::BIAS_BASIC } else { 0 }
            | if self.retrace_chosen { flags::RETRACE_CHOSEN } else { 0 }
            | if self.coarse_stochastic { flags::COARSE_STOCHASTIC } else { 0 }
            | if self.pixel_direct { flags::PIXEL_DIRECT } else { 0 }
            | (self.spatial & 0xff) << flags::SPATIAL_SHIFT
            | (self.spatial_radius & 0xff) << flags::RADIUS_SHIFT
            | (self.denoise_frames & flags::DENOISE_FRAMES_MASK)
    }
}

/// Words of the stats buffer (`STAT_*` in `frame.glsl`), written by the shaders each frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum Stat {
    Covered = 0,
    Marked = 1,
    Allocated = 2,
    Bias = 3,
    Overflows = 4,
    Sanitized = 5,
    GatherMisses = 6,
    Shaded = 7,
    RemapWork = 8,
    Rays = 9,
    Disoccluded = 10,
    Seam = 11,
    Carried = 12,
    ShadedTexels = 13,
    MarkedTexels = 14,
}

impl Stat {
    /// Every word, in index order, with the name `frame.glsl` gives it.
    pub const ALL: [(Stat, &'static str); 15] = [
        (Stat::Covered, "STAT_COVERED"),
        (Stat::Marked, "STAT_MARKED"),
        (Stat::Allocated, "STAT_ALLOCATED"),
        (Stat::Bias, "STAT_BIAS"),
        (Stat::Overflows, "STAT_OVERFLOWS"),
        (Stat::Sanitized, "STAT_SANITIZED"),
        (Stat::GatherMisses, "STAT_GATHER_MISSES"),
        (Stat::Shaded, "STAT_SHADED"),
        (Stat::RemapWork, "STAT_REMAP_WORK"),
        (Stat::Rays, "STAT_RAYS"),
        (Stat::Disoccluded, "STAT_DISOCCLUDED"),
        (Stat::Seam, "STAT_SEAM"),
        (Stat::Carried, "STAT_CARRIED"),
        (Stat::ShadedTexels, "STAT_SHADED_TEXELS"),
        (Stat::MarkedTexels, "STAT_MARKED_TEXELS"),
    ];
}

/// Bytes of the stats buffer.
pub const STATS_BYTES: u64 = 64;

/// What the shaders count per frame (the stats words, read back).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FrameStats {
    pub covered_pixels: u32,
    pub marked_shadels: u32,
    /// Slots allocated, class padding included.
    pub allocated: u32,
    /// Mip levels every pixel was raised by: the bias the frame started at (the last frame's, or a
    /// level finer: [`shadel_htex::virtual_texture::start_bias`]) or the remap's after an overflow; 0
    /// while the pool never overflowed; [`shadel_htex::virtual_texture::REMAP_FINAL_BIAS`]: every pixel
    /// at its object's coarsest level.
    pub bias: u32,
    /// Allocation rounds that overflowed (at most os-htex's `REMAP_ROUNDS`).
    pub overflows: u32,
    pub sanitized: u32,
    pub gather_misses: u32,
    /// Slots with at least one texel shaded this frame.
    pub shaded_shadels: u32,
    /// Workgroups the remap nodes ran: 0 unless something overflowed.
    pub remap_work: u32,
    /// Ray queries traced (primary, shadow, path and visibility rays).
    pub rays: u32,
    /// Covered pixels whose reprojection was rejected (ss-restir).
    pub disoccluded: u32,
    /// Covered pixels whose gather footprint touches a UV chart boundary (os-uv's seam mask).
    pub seam_pixels: u32,
    /// Texels carried from last frame instead of shaded (shade interval > 1, or no pixel reads
    /// them).
    pub carried: u32,
    /// Texels shade traced rays for (on some object's surface).
    pub shaded_texels: u32,
    /// Texels the pixels' filters read this frame (every texel of a read shadel with
    /// `whole_shadels`): what is shaded once per shade interval.
    pub marked_texels: u32,
}

impl FrameStats {
    /// Over-shading: texels the pixels' filters read (what is shaded once per shade interval)
    /// per covered pixel; None when nothing is shaded (no lights) or no pixel is covered.
    pub fn over_shading(&self) -> Option<f64> {
        (self.covered_pixels > 0 && self.marked_texels > 0)
            .then(|| self.marked_texels as f64 / self.covered_pixels as f64)
    }

    /// Texels of the shadels the pixels' footprints marked (resident for them) per covered pixel.
    pub fn resident_texels_per_pixel(&self) -> Option<f64> {
        (self.covered_pixels > 0)
            .then(|| 64.0 * self.marked_shadels as f64 / self.covered_pixels as f64)
    }

    /// Decodes the stats words.
    pub fn from_words(s: &[u32]) -> Self {
        let w = |k: Stat| s.get(k as usize).copied().unwrap_or(0);
        FrameStats {
            covered_pixels: w(Stat::Covered),
            marked_shadels: w(Stat::Marked),
            allocated: w(Stat::Allocated),
            bias: w(Stat::Bias),
            overflows: w(Stat::Overflows),
            sanitized: w(Stat::Sanitized),
            gather_misses: w(Stat::GatherMisses),
            shaded_shadels: w(Stat::Shaded),
            remap_work: w(Stat::RemapWork),
            rays: w(Stat::Rays),
            disoccluded: w(Stat::Disoccluded),
            seam_pixels: w(Stat::Seam),
            carried: w(Stat::Carried),
            shaded_texels: w(Stat::ShadedTexels),
            marked_texels: w(Stat::MarkedTexels),
        }
    }
}

/// Layout of the denoise list (`DENOISE_LIST_*` in `vt.glsl`): denoise temporal lists the texels
/// the à-trous iterations filter (those a pixel reads that hold final irradiance) after a header
/// with their count and the iterations' indirect dispatch.
pub mod denoise_list {
    /// u32 words before the entries.
    pub const HEADER_WORDS: u32 = 4;
    /// Word of the count.
    pub const COUNT: u32 = 0;
    /// Byte offset of the iterations' `VkDispatchIndirectCommand` (blocks of 64 texels).
    pub const ARGS: u64 = 4;

    /// Bytes of the list for a pool of `capacity` slots (one entry per pool texel).
    pub const fn bytes(capacity: u32) -> u64 {
        4 * (HEADER_WORDS as u64 + 64 * capacity as u64)
    }
}

/// Layout of os-htex's shade list (`SHADE_LIST_*` in `vt.glsl`): shade_select lists the texels
/// shade traces rays for — seen texels from the front, the persistent layer's unseen ones from
/// the back — after a header with both counts and the indirect dispatches of shade and spatial.
pub mod shade_list {
    /// u32 words before the entries.
    pub const HEADER_WORDS: u32 = 8;
    /// Word of the seen texels' count.
    pub const SEEN: u32 = 0;
    /// Word of the unseen texels' count.
    pub const UNSEEN: u32 = 1;
    /// Byte offset of shade's `VkDispatchIndirectCommand` (64-texel blocks of both lists).
    pub const SHADE_ARGS: u64 = 8;
    /// Byte offset of spatial's (blocks of the seen list).
    pub const SPATIAL_ARGS: u64 = 20;

    /// Bytes of the list for a pool of `capacity` slots (one entry per pool texel).
    pub const fn bytes(capacity: u32) -> u64 {
        4 * (HEADER_WORDS as u64 + 64 * capacity as u64)
    }
}

/// Layout of os-htex's indirect dispatch arguments (`ARGS_*` in `frame.glsl`): per remap round
/// r, the mark dispatch at word `ARGS_PER_ROUND·r` and its allocate dispatch 3 words later; the
/// dispatch of a workgroup per allocated slot (shade select) after the last round; shade and
/// spatial dispatch from the [`shade_list`] instead.
pub mod args {
    /// u32 words per remap round (two `VkDispatchIndirectCommand`s).
    pub const WORDS_PER_ROUND: u32 = 6;
    /// Bytes of one `VkDispatchIndirectCommand`.
    pub const DISPATCH_BYTES: u64 = 12;

    /// Byte offset of remap round `r`'s mark dispatch.
    pub const fn mark(r: u32) -> u64 {
        4 * (WORDS_PER_ROUND * r) as u64
    }
    /// Byte offset of remap round `r`'s allocate dispatch.
    pub const fn allocate(r: u32) -> u64 {
        mark(r) + DISPATCH_BYTES
    }
    /// Byte offset of the per-slot dispatch (shade select), after `rounds` remap rounds.
    pub const fn shade(rounds: u32) -> u64 {
        mark(rounds)
    }
    /// Bytes of the whole argument buffer.
    pub const fn bytes(rounds: u32) -> u64 {
        shade(rounds) + 16
    }
}
