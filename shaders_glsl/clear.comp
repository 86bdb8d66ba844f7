#version 460
// os-htex: clears the occupancy and the stats at the start of a frame, and starts the frame state
// (kept across frames) from the last frame's.
// `clear_shade_list`: the shade list's header, before shade select.
// variant: clear_shade_list -DSHADE_LIST
// `clear_shade_lists`: also the denoise list's header (empty, a dispatch of zero workgroups),
// where the denoiser runs.
// variant: clear_shade_lists -DSHADE_LIST -DDENOISE_LIST
// `clear_raster`: the rasterized visibility (two words per pixel) and the draw's list of
// triangles (empty: an indirect draw of no vertices), before the raster draw.
// variant: clear_raster -DRASTER
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
layout(local_size_x = 64) in;
// Each invocation clears every (workgroups · 64)-th element (a word; for the raster words, two
// pixels' 16 bytes): a few workgroups, since a CPU driver pays per workgroup (CLEAR_WORKGROUPS in
// os_htex::declare).
#if defined(RASTER)
layout(set = 0, binding = 0, std430) writeonly buffer RasterVisibility { uvec4 raster_hits[]; };
layout(set = 0, binding = 1, std430) writeonly buffer RasterList { uint raster_list[]; };

void main() {
    uint stride = gl_NumWorkGroups.x * 64u;
    // Two pixels' words per store (the buffer is rounded up to them).
    uint n = (pc.cam.size.x * pc.cam.size.y + 1u) / 2u;
    for (uint k = gl_GlobalInvocationID.x; k < n; k += stride) raster_hits[k] = uvec4(0u);
    // VkDrawIndirectCommand: no vertices, one instance.
    if (gl_GlobalInvocationID.x < 4u) raster_list[gl_GlobalInvocationID.x] = gl_GlobalInvocationID.x == 1u ? 1u : 0u;
}
#elif defined(SHADE_LIST)
#include "vt.glsl"
layout(set = 0, binding = 0, std430) writeonly buffer ShadeList { uint shade_list[]; };
#ifdef DENOISE_LIST
layout(set = 0, binding = 1, std430) writeonly buffer DenoiseList { uint denoise_list[]; };
#endif

void main() {
    // Empty, both dispatches of zero workgroups.
    uint i = gl_GlobalInvocationID.x;
    if (i < SHADE_LIST_HEADER) {
        bool x = i == SHADE_LIST_SHADE_ARGS || i == SHADE_LIST_SPATIAL_ARGS;
        shade_list[i] = (i < SHADE_LIST_SHADE_ARGS || x) ? 0u : 1u;
    }
#ifdef DENOISE_LIST
    if (i < DENOISE_LIST_HEADER) denoise_list[i] = i == DENOISE_LIST_ARGS + 1u || i == DENOISE_LIST_ARGS + 2u ? 1u : 0u;
#endif
}
#else
#include "vt.glsl"
layout(set = 0, binding = 0, std430) writeonly buffer Occupancy { uint occupancy[]; };
layout(set = 0, binding = 1, std430) buffer FrameState { uint frame_state[]; };
layout(set = 0, binding = 2, std430) writeonly buffer Stats { uint stats[]; };

void main() {
    uint i = gl_GlobalInvocationID.x;
    uint stride = gl_NumWorkGroups.x * 64u;
    for (uint k = i; k < 2u * pc.group_count; k += stride) occupancy[k] = 0u;
    // The frame state lives across frames: this frame starts at a bias derived from the last
    // one's (vt_start_bias), in allocation round 0.
    if (i == 0u) {
        uint hold = frame_state[3];
        frame_state[0] = vt_start_bias(frame_state[0], frame_state[2] != 0u, hold);
        frame_state[1] = 0u;
        frame_state[2] = 0u;
        frame_state[3] = hold;
    }
    if (i < 16u) stats[i] = 0u;
}
#endif
