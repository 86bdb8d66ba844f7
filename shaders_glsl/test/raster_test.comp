#version 460
// Test kernel: raster.glsl's instance search and hit resolve at random queries, for comparison
// with their Rust twins (`raster::instance_of`, `raster::resolve_hit`; tests/visibility.rs).
#extension GL_GOOGLE_include_directive : require
#include "scene.glsl"

layout(local_size_x = 64) in;
layout(set = 0, binding = 0, std430) readonly buffer Instances { InstanceInfo instances[]; };
// Per query, five vec4: corners a, b, c, ray origin, ray direction; a.w holds the draw triangle's
// bits.
layout(set = 0, binding = 1, std430) readonly buffer Queries { vec4 queries[]; };
// Per query: (b1, b2, t, instance bits).
layout(set = 0, binding = 2, std430) writeonly buffer Out { vec4 outv[]; };
layout(push_constant) uniform Push { uint count; } pc;

#define RASTER_PURE
#include "raster.glsl"

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.count) return;
    vec4 a = queries[5u * i];
    vec2 bary;
    float t;
    raster_resolve(a.xyz, queries[5u * i + 1u].xyz, queries[5u * i + 2u].xyz, queries[5u * i + 3u].xyz, queries[5u * i + 4u].xyz, bary, t);
    outv[i] = vec4(bary, t, uintBitsToFloat(raster_instance(floatBitsToUint(a.w))));
}
