#version 460
// Test kernel: reservoir.glsl against `shadel_engine::object_space::restir` at random inputs.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x = 64) in;
// Per query, 8 vec4: p, n, x2, n2, (radiance, m), (q, w), candidate weights, candidate u.
layout(set = 0, binding = 0, std430) readonly buffer In { vec4 inp[]; };
// Per query: a reservoir packed by the CPU twin, to unpack here (2 uvec4).
layout(set = 0, binding = 1, std430) readonly buffer Packed { uvec4 packed_in[]; };
// Per query: packed reservoir (2 uvec4), (target, jacobian, w_sum, m), (selected x2, 0), then
// the CPU-packed reservoir unpacked: (position, m), (normal, w), (radiance, 0), (receiver normal).
layout(set = 0, binding = 2, std430) writeonly buffer Out { uvec4 outv[]; };
layout(push_constant) uniform Push { uint count; } pc;

#include "reservoir.glsl"

void main() {
    uint q = gl_GlobalInvocationID.x;
    if (q >= pc.count) return;
    uint i = 8u * q;
    vec3 p = inp[i].xyz, n = inp[i + 1u].xyz, x2 = inp[i + 2u].xyz, n2 = inp[i + 3u].xyz;
    Reservoir r = reservoir_empty();
    r.position = x2;
    r.normal = n2;
    r.radiance = inp[i + 4u].xyz;
    r.m = inp[i + 4u].w;
    r.w = inp[i + 5u].w;
    r.receiver_normal = n;
    uvec4 a, b;
    reservoir_pack(r, a, b);
    // Unpack what the CPU packed (a round trip inside one shader would be folded away).
    Reservoir back = reservoir_unpack(packed_in[2u * q], packed_in[2u * q + 1u]);
    float t = reservoir_target(p, n, x2, n2, r.radiance);
    float j = reconnection_jacobian(inp[i + 5u].xyz, p, x2, n2);
    Reservoir s = reservoir_empty();
    float w_sum = 0.0;
    for (uint k = 0u; k < 4u; ++k) {
        Reservoir c = reservoir_empty();
        c.position = vec3(float(k + 1u), 0.0, 0.0);
        reservoir_add(s, w_sum, c, inp[i + 6u][k], float(k + 1u), inp[i + 7u][k]);
    }
    uint o = 8u * q;
    outv[o] = a;
    outv[o + 1u] = b;
    outv[o + 2u] = floatBitsToUint(vec4(t, j, w_sum, s.m));
    outv[o + 3u] = floatBitsToUint(vec4(s.position, 0.0));
    outv[o + 4u] = floatBitsToUint(vec4(back.position, back.m));
    outv[o + 5u] = floatBitsToUint(vec4(back.normal, back.w));
    outv[o + 6u] = floatBitsToUint(vec4(back.radiance, 0.0));
    outv[o + 7u] = floatBitsToUint(vec4(back.receiver_normal, 0.0));
}
