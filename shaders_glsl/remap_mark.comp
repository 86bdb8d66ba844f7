#version 460
// os-htex remap (runs only after an overflow): marks the footprints again with the mip bias the
// allocator raised, from the visibility buffer prez wrote (the overflowing allocator cleared
// the occupancy and the footprint mask). `remap_mark_uv`: os-uv's.
// variant: remap_mark_uv -DUV_ATLAS
#extension GL_EXT_ray_query : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "scene.glsl"
#include "vt.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, std430) readonly buffer Visibility { VisHit hits[]; };
layout(set = 0, binding = 1, std430) readonly buffer FrameState { uint frame_state[]; };
layout(set = 0, binding = 2, std430) buffer Occupancy { uint occupancy[]; };
layout(set = 0, binding = 3, std430) buffer FootprintMask { uint footprint_mask[]; };
layout(set = 0, binding = 4, std430) buffer Stats { uint stats[]; };

#include "objects.glsl"
#ifdef UV_ATLAS
#include "uv_surface.glsl"
#endif
#include "mark.glsl"

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (gl_LocalInvocationIndex == 0u) atomicAdd(stats[STAT_REMAP_WORK], 1u);
    if (any(greaterThanEqual(pixel, pc.cam.size))) return;
    VisHit v = hits[pixel.y * pc.cam.size.x + pixel.x];
    if (v.instance == NO_HIT) return;
#ifdef UV_ATLAS
    uv_bind(v.instance);
    if (uv_chart[g_obj.tri_offset + v.triangle] != VT_INVALID) uv_mark_footprint(v.triangle, vec2(v.b1, v.b2), v.lod + float(frame_state[0]));
#else
    obj_bind(v.instance);
    uint h, slots;
    vec2 uv;
    if (obj_chart_point(v.triangle, vec2(v.b1, v.b2), h, uv, slots)) {
        mark_footprint(h, uv, v.lod + float(frame_state[0]), pixel);
    }
#endif
}
