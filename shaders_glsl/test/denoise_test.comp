#version 460
// Test kernel: denoise.glsl against `shadel_engine::object_space::denoise` at random inputs.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x = 64) in;
// Per query, 7 vec4: (mean, max frames), (estimate, 0), (m1, m2, n, 0), (ep, var_p), (np, k),
// (eq, var_q), (nq, 0).
layout(set = 0, binding = 0, std430) readonly buffer In { vec4 inp[]; };
// Per query: (accumulated mean, variance), (m1, m2, n, tap weight).
layout(set = 0, binding = 1, std430) writeonly buffer Out { vec4 outv[]; };
layout(push_constant) uniform Push { uint count; } pc;

#include "denoise.glsl"

void main() {
    uint q = gl_GlobalInvocationID.x;
    if (q >= pc.count) return;
    uint i = 7u * q;
    vec3 mean = inp[i].xyz;
    DenoiseHistory h = DenoiseHistory(inp[i + 2u].x, inp[i + 2u].y, inp[i + 2u].z, 0u);
    denoise_accumulate(mean, h, inp[i + 1u].xyz, inp[i].w);
    float w = denoise_tap_weight(inp[i + 4u].w, inp[i + 3u].xyz, inp[i + 4u].xyz, inp[i + 3u].w, inp[i + 5u].xyz, inp[i + 6u].xyz, inp[i + 5u].w);
    outv[2u * q] = vec4(mean, denoise_variance(h));
    outv[2u * q + 1u] = vec4(h.m1, h.m2, h.n, w);
}
