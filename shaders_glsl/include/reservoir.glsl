// ReSTIR GI reservoirs, 32 bytes per texel (two uvec4), in the physical pool's slot order:
//   x: sample position (xyz, f32), sample normal (oct, 2×16-bit snorm)
//   y: radiance toward the receiver (rgb, 3×f16) and M (f16), W (f32), receiver normal (oct)
// Mirrors engine/src/os_htex/restir.rs (tests/reservoir_gpu.rs compares them).
#ifndef SHADEL_RESERVOIR_GLSL
#define SHADEL_RESERVOIR_GLSL
#include "color.glsl"
#include "octahedral.glsl"

struct Reservoir {
    vec3 position;   // the reconnection vertex x2
    vec3 normal;     // its normal, on the side the sample arrived from
    vec3 radiance;   // leaving x2 towards the receiver
    float m;         // candidates seen (capped)
    float w;         // unbiased contribution weight W
    vec3 receiver_normal;
};


Reservoir reservoir_empty() {
    Reservoir r;
    r.position = vec3(0.0);
    r.normal = vec3(0.0, 1.0, 0.0);
    r.radiance = vec3(0.0);
    r.m = 0.0;
    r.w = 0.0;
    r.receiver_normal = vec3(0.0, 1.0, 0.0);
    return r;
}

// Largest finite f16: brighter radiance is clamped rather than stored as infinity.
const float RESERVOIR_RADIANCE_MAX = 65504.0;

void reservoir_pack(Reservoir r, out uvec4 a, out uvec4 b) {
    a = uvec4(floatBitsToUint(r.position), oct_encode(r.normal));
    vec3 rad = min(r.radiance, vec3(RESERVOIR_RADIANCE_MAX));
    b = uvec4(packHalf2x16(rad.xy), packHalf2x16(vec2(rad.z, r.m)), floatBitsToUint(r.w), oct_encode(r.receiver_normal));
}

Reservoir reservoir_unpack(uvec4 a, uvec4 b) {
    Reservoir r;
    r.position = uintBitsToFloat(a.xyz);
    r.normal = oct_decode(a.w);
    vec2 rg = unpackHalf2x16(b.x), bm = unpackHalf2x16(b.y);
    r.radiance = vec3(rg, bm.x);
    r.m = bm.y;
    r.w = uintBitsToFloat(b.z);
    r.receiver_normal = oct_decode(b.w);
    return r;
}

// Target function at receiver (p, n) for a sample: luminance of the irradiance integrand.
float reservoir_target(vec3 p, vec3 n, vec3 x2, vec3 n2, vec3 radiance) {
    vec3 d = x2 - p;
    float l = length(d);
    if (!(l > 0.0)) return 0.0;
    d /= l;
    float cos_r = dot(n, d);
    float cos_s = dot(n2, -d);
    if (cos_r <= 0.0 || cos_s <= 0.0) return 0.0;
    return luminance(radiance) * cos_r;
}

// Solid-angle Jacobian of moving a reconnection from receiver q to receiver r: dω_r / dω_q.
float reconnection_jacobian(vec3 q, vec3 r, vec3 x2, vec3 n2) {
    vec3 dq = q - x2, dr = r - x2;
    float lq = length(dq), lr = length(dr);
    if (!(lq > 0.0) || !(lr > 0.0)) return 0.0;
    float cq = abs(dot(n2, dq / lq)), cr = abs(dot(n2, dr / lr));
    if (!(cq > 0.0)) return 0.0;
    return (cr / cq) * (lq * lq) / (lr * lr);
}

// Streams candidate `c` with resampling weight `weight` into (r, w_sum).
bool reservoir_add(inout Reservoir r, inout float w_sum, Reservoir c, float weight, float m, float u) {
    if (!(weight > 0.0) || isinf(weight)) {
        r.m += m;
        return false;
    }
    w_sum += weight;
    r.m += m;
    if (u * w_sum < weight) {
        r.position = c.position;
        r.normal = c.normal;
        r.radiance = c.radiance;
        return true;
    }
    return false;
}
// Whether every field a shader reads back is finite (else the reservoir is sanitized).
bool reservoir_finite(Reservoir r) {
    return !isnan(r.w) && !isinf(r.w) && !any(isnan(r.radiance)) && !any(isinf(r.radiance)) && !any(isnan(r.position));
}

#endif
