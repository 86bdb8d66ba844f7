#version 460
// Test kernel: sampling.glsl against its Rust twin (tests/sampling_gpu.rs) at random inputs.
#extension GL_GOOGLE_include_directive : require
layout(local_size_x = 64) in;

struct Light {
    vec4 p0_cdf;
    vec4 e1_pmf;
    vec4 e2_area;
    vec4 le_two_sided;
};
layout(set = 0, binding = 0, std430) readonly buffer Lights { Light lights[]; };
// Per query: (seed, x, y, z) bits as uvec4, point p (xyz), normal n (xyz).
layout(set = 0, binding = 1, std430) readonly buffer Queries { uvec4 q_seed[]; };
layout(set = 0, binding = 2, std430) readonly buffer Points { vec4 q_p[]; };
layout(set = 0, binding = 3, std430) readonly buffer Normals { vec4 q_n[]; };
// Per query, 4 vec4: (hash bits, rng0, rng1, rng2), offset_ray(p, n), NEE contribution (w = ok),
// shadow ray direction (w = tmax).
layout(set = 0, binding = 4, std430) writeonly buffer Out { vec4 outv[]; };
layout(set = 0, binding = 5, std430) readonly buffer EnvTexels { vec4 env_texels[]; };
layout(set = 0, binding = 6, std430) readonly buffer EnvCdf { float env_cdf[]; };
layout(push_constant) uniform Push { uint count; uint light_count; float offset_scale; } pc;

#define SHADEL_OFFSET_SCALE pc.offset_scale
#include "sampling.glsl"

void main() {
    uint q = gl_GlobalInvocationID.x;
    if (q >= pc.count) return;
    uvec4 s = q_seed[q];
    uint seed = rng_seed(s.x, s.y, s.z);
    float r0 = rng_next(seed), r1 = rng_next(seed), r2 = rng_next(seed);
    vec3 p = q_p[q].xyz, n = q_n[q].xyz;
    // A shading normal tilted off the geometric one (as `shading_normal_of` in the test).
    vec3 ns = normalize(n + 0.5 * n.yzx);
    vec3 c, o, d;
    float tmax, pdf;
    bool ok = nee_sample(pc.light_count, p, n, ns, vec3(r0, r1, r2), c, o, d, tmax, pdf);
    outv[4u * q] = vec4(uintBitsToFloat(pcg_hash(s.w)), r0, r1, r2);
    outv[4u * q + 1u] = vec4(offset_ray(p, n), ok ? pdf : 0.0);
    outv[4u * q + 2u] = ok ? vec4(c, 1.0) : vec4(0.0);
    outv[4u * q + 3u] = ok ? vec4(d, tmax) : vec4(0.0);
}
