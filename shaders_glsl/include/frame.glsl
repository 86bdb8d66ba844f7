// Per-frame push constants shared by every node of every method's graph, the stats words and the
// indirect-argument layout. Mirrors `shadel_engine::frame` (checked by tests/contracts.rs).
#ifndef SHADEL_FRAME_GLSL
#define SHADEL_FRAME_GLSL
#extension GL_KHR_shader_subgroup_arithmetic : require
#include "camera.glsl"

layout(push_constant) uniform Frame {
    CameraFrame cam;
    uint frame;
    uint capacity;      // physical shadel slots in the pool
    uint extent;        // virtual texture side in texels
    uint light_count;
    uint samples;       // light samples per texel per frame
    uint group_count;   // shadel groups the atlas uses (its first rows of groups)
    uint rounds;        // remap rounds in the graph
    uint flags;         // FLAG_*
    uint bounces;       // indirect bounces after direct light; 0xffffffff: unbounded (Russian roulette)
    float crease_cos;   // the Htex filter does not blend across edges sharper than this (os-htex)
    float offset_scale; // scale of the rays' absolute near-origin offsets (`shading::offset_scale`)
} pc;

// Bits of `pc.flags` (`frame::flags`).
const uint FLAG_DENOISE_FRAMES_MASK = 0xffu;
const uint FLAG_NO_FALLBACK = 0x100u;
const uint FLAG_BIAS_BASIC = 0x200u;
const uint FLAG_SHADE_ALL = 0x400u;
const uint FLAG_RETRACE_CHOSEN = 0x800u;
const uint FLAG_COARSE_STOCHASTIC = 0x1000u;
const uint FLAG_PIXEL_DIRECT = 0x2000u;
const uint FLAG_DENOISE_RESET = 0x4000u;
const uint FLAG_SPATIAL_SHIFT = 16u;
const uint FLAG_RADIUS_SHIFT = 24u;

uint frame_bounces() { return pc.bounces; }
bool frame_fallback() { return (pc.flags & FLAG_NO_FALLBACK) == 0u; }
bool frame_bias_basic() { return (pc.flags & FLAG_BIAS_BASIC) != 0u; }
bool frame_shade_all() { return (pc.flags & FLAG_SHADE_ALL) != 0u; }
bool frame_retrace_chosen() { return (pc.flags & FLAG_RETRACE_CHOSEN) != 0u; }
bool frame_coarse_stochastic() { return (pc.flags & FLAG_COARSE_STOCHASTIC) != 0u; }
bool frame_pixel_direct() { return (pc.flags & FLAG_PIXEL_DIRECT) != 0u; }
bool frame_denoise_reset() { return (pc.flags & FLAG_DENOISE_RESET) != 0u; }
uint frame_denoise_frames() { return pc.flags & FLAG_DENOISE_FRAMES_MASK; }
uint frame_spatial() { return (pc.flags >> FLAG_SPATIAL_SHIFT) & 0xffu; }
uint frame_spatial_radius() { return (pc.flags >> FLAG_RADIUS_SHIFT) & 0xffu; }

// Uniform in [0, 1) per pixel and frame, the same in every node that asks: the tap a coarse
// pixel's stochastic filter reads (prez and remap mark it, the gather reads it; htex.glsl's
// htex_stochastic_tap). Twin: `frame::pixel_random`.
float frame_pixel_random(uvec2 pixel) {
    uint v = (pixel.y * pc.cam.size.x + pixel.x) * 0x9e3779b9u ^ (pc.frame * 0x85ebca6bu + 0x68e31da4u);
    v ^= v >> 16;
    v *= 0x7feb352du;
    v ^= v >> 15;
    v *= 0x846ca68bu;
    v ^= v >> 16;
    return float(v >> 8) * (1.0 / 16777216.0);
}

// Indirect arguments (`frame::args`): per remap round r, the mark dispatch at word
// ARGS_WORDS_PER_ROUND·r and the allocate dispatch 3 words later; the per-slot dispatch (shade
// select) after the last round.
const uint ARGS_WORDS_PER_ROUND = 6u;
uint args_mark(uint r) { return ARGS_WORDS_PER_ROUND * r; }
uint args_allocate(uint r) { return ARGS_WORDS_PER_ROUND * r + 3u; }
uint args_shade() { return ARGS_WORDS_PER_ROUND * pc.rounds; }

// Adds n to stats word w, one atomic per subgroup (the including shader declares `stats`).
#define COUNT_STAT(w, n) { uint n_ = subgroupAdd(n); if (subgroupElect() && n_ > 0u) atomicAdd(stats[w], n_); }

// Stats words (`stats[]`), mirrored by `frame::Stat`.
const uint STAT_COVERED = 0u;
const uint STAT_MARKED = 1u;
const uint STAT_ALLOCATED = 2u;
const uint STAT_BIAS = 3u;
const uint STAT_OVERFLOWS = 4u;
const uint STAT_SANITIZED = 5u;
const uint STAT_GATHER_MISSES = 6u;
const uint STAT_SHADED = 7u;
const uint STAT_REMAP_WORK = 8u;  // workgroups the remap nodes ran (0 without overflow)
const uint STAT_RAYS = 9u;        // ray queries traced this frame
const uint STAT_DISOCCLUDED = 10u; // covered pixels whose reprojection was rejected (ss-restir)
const uint STAT_SEAM = 11u;        // covered pixels whose footprint touches a UV chart boundary (os-uv)
const uint STAT_CARRIED = 12u;     // texels carried from last frame, not shaded (shade interval > 1)
const uint STAT_SHADED_TEXELS = 13u; // texels shade traced rays for (os-htex, os-uv)
const uint STAT_MARKED_TEXELS = 14u; // texels the pixels' filters read (their bits in the texel masks)

// Ray queries this invocation traced; COUNT_RAYS() adds them to the stats once, at the end:
// one atomic per subgroup (a CPU driver pays for each, and they all hit one word).
uint g_rays = 0u;
#define COUNT_RAYS() COUNT_STAT(STAT_RAYS, g_rays)
#endif
