//! What every method's `declare` shares with the frame it joins: the frame's inputs and outputs
//! ([`FrameIo`]), the graph features and the phases its nodes declare (the phases are what
//! `stats.json` and the harness time: [`DRAW_PHASE`], [`FRONT_PHASE`], [`SHADING_PHASE`],
//! [`DENOISE_PHASE`]).
//! It sits below the methods and below `render`, which assembles them.
//!
//! ```
//! use shadel_engine::method::{is_front_phase, DRAW_PHASE, FRONT_PHASE, SHADING_PHASE};
//! assert!(is_front_phase(DRAW_PHASE) && is_front_phase(FRONT_PHASE) && !is_front_phase(SHADING_PHASE));
//! ```

use shadel_rg::{BufferHandle, NodeBuilder};

/// Feature of the ReSTIR GI spatial nodes (both methods): bounces > 0 and the scene has lights.
pub const FEATURE_GI: &str = "gi";

/// Bytes of one ReSTIR GI reservoir, in both methods that run ReSTIR (`reservoir.glsl`: two
/// uvec4 words per receiver).
pub const RESERVOIR_BYTES: u64 = 32;

/// The phase of the rasterized visibility's nodes: the clear of its words, `raster small` and
/// the draw. ss-restir runs the same nodes.
pub const DRAW_PHASE: &str = "draw";

/// The phase of an object-space frame's front after the draw: the clear of the occupancy prez
/// marks, prez, the allocation and the remap rounds' marking and allocation. With the draw it
/// is what `prez_allocate_remap_share` in `stats.json` sums.
pub const FRONT_PHASE: &str = "prez, allocate, remap";

/// The phase of everything else: shading, reuse, the gather (or a method's whole frame).
pub const SHADING_PHASE: &str = "shading";

/// The phase of the denoiser's nodes (`--denoise`): its temporal accumulation and spatial
/// iterations, timed apart from the shading they filter.
pub const DENOISE_PHASE: &str = "denoise";

/// Whether `phase` is part of an object-space frame's front (the draw or the rest of the front).
pub fn is_front_phase(phase: &str) -> bool {
    phase == DRAW_PHASE || phase == FRONT_PHASE
}

/// The frame's inputs and outputs that every method shares: the image it writes (linear RGBA
/// f32 per pixel, row 0 at the top), the stats words it counts into, and the rasterized
/// visibility its first pass reads (when the frame rasterizes: the `raster` module declares its nodes).
pub struct FrameIo {
    pub size: (u32, u32),
    pub image: BufferHandle,
    pub stats: BufferHandle,
    pub raster: Option<RasterVisibility>,
}

/// What the rasterized visibility leaves for the methods' first pass (`raster.glsl`'s
/// `primary_hit` reads both).
#[derive(Debug)]
pub struct RasterVisibility {
    /// One 64-bit word per pixel: (1/w) << 32 | draw triangle, 0 where nothing covers it.
    pub hits: BufferHandle,
    /// Per draw triangle that can keep a pixel, its world-space corners as three 16-byte words
    /// (x, y, z bits, then its instance, its mesh's triangle id, 0), written by `raster small`
    /// from the same arithmetic the draw places them by: the first pass reads three words per
    /// pixel where it would otherwise search the instances and read and transform the corners
    /// (on lavapipe about 25 reads, each done lane by lane).
    pub corners: BufferHandle,
}

impl RasterVisibility {
    /// Has the methods' first pass read both, as the two bindings after its own that
    /// `raster.glsl` expects (`raster_hits`, then `raster_corners`).
    pub fn read_by<'g>(&self, node: NodeBuilder<'g>) -> NodeBuilder<'g> {
        node.read(&self.hits).read(&self.corners)
    }
}
