#version 460
// Test kernel: closest_point.glsl against its Rust twin (tests/os_uv.rs) at random inputs.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x = 64) in;

// Per query: triangle corners (a.xy, b.xy), (c.xy, p.xy).
layout(set = 0, binding = 0, std430) readonly buffer Queries { vec4 q[]; };
layout(set = 0, binding = 1, std430) writeonly buffer Out { vec2 outv[]; };
layout(push_constant) uniform Push { uint count; } pc;

#include "closest_point.glsl"

void main() {
    uint k = gl_GlobalInvocationID.x;
    if (k >= pc.count) return;
    vec4 ab = q[2u * k], cp = q[2u * k + 1u];
    outv[k] = uv_closest_barycentric(ab.xy, ab.zw, cp.xy, cp.zw);
}
