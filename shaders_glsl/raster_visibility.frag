#version 460
// Rasterized primary visibility, fragment stage: the nearest fragment of each pixel wins by one
// 64-bit atomic max of (1/w) << 32 | draw triangle (1/w is positive, so its bits order like the
// value; equal depths keep the larger triangle id, the same every run).
#extension GL_EXT_shader_atomic_int64 : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"

layout(set = 0, binding = 0, std430) buffer RasterVisibility { uint64_t raster_hits[]; };
layout(location = 0) flat in uint v_triangle;

void main() {
    uvec2 p = uvec2(gl_FragCoord.xy);
    if (any(greaterThanEqual(p, pc.cam.size))) return;
    uint64_t key = (uint64_t(floatBitsToUint(gl_FragCoord.w)) << 32) | uint64_t(v_triangle);
    atomicMax(raster_hits[p.y * pc.cam.size.x + p.x], key);
}
