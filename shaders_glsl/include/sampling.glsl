// Random numbers, robust ray offsets, and light sampling by power: the GLSL twin of
// `shadel_engine::shading::{random, lights}`. Expects `struct Light` (objects.glsl) and a `lights[]`
// buffer to be declared before it is included.
#ifndef SHADEL_SAMPLING_GLSL
#define SHADEL_SAMPLING_GLSL
#include "color.glsl"

uint pcg_hash(uint v) {
    uint state = v * 747796405u + 2891336453u;
    uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

uint rng_seed(uint a, uint b, uint c) { return pcg_hash(a ^ pcg_hash(b ^ pcg_hash(c))); }

float rng_next(inout uint s) {
    s = pcg_hash(s);
    return float(s >> 8) * (1.0 / 16777216.0);
}

// The scene's offset scale (`shading::offset_scale`); the including shader may define it.
#ifndef SHADEL_OFFSET_SCALE
#define SHADEL_OFFSET_SCALE 1.0
#endif

// Wächter & Binder's integer-ULP offset along n (Ray Tracing Gems, ch. 6), with the absolute
// near-origin offset scaled by the scene's size (twin: `shading::offset_ray`).
vec3 offset_ray(vec3 p, vec3 n) {
    float origin = (1.0 / 32.0) * SHADEL_OFFSET_SCALE;
    float float_scale = (1.0 / 65536.0) * SHADEL_OFFSET_SCALE;
    const float int_scale = 256.0;
    ivec3 of_i = ivec3(int_scale * n);
    vec3 p_i = vec3(intBitsToFloat(floatBitsToInt(p.x) + ((p.x < 0.0) ? -of_i.x : of_i.x)),
                    intBitsToFloat(floatBitsToInt(p.y) + ((p.y < 0.0) ? -of_i.y : of_i.y)),
                    intBitsToFloat(floatBitsToInt(p.z) + ((p.z < 0.0) ? -of_i.z : of_i.z)));
    return vec3(abs(p.x) < origin ? p.x + float_scale * n.x : p_i.x,
                abs(p.y) < origin ? p.y + float_scale * n.y : p_i.y,
                abs(p.z) < origin ? p.z + float_scale * n.z : p_i.z);
}


bool all_finite(vec3 v) { return !any(isnan(v)) && !any(isinf(v)); }

// Picks a light by power (binary search of the CDF) and a uniform point on it.
// Returns false when there are no lights.
bool sample_light(uint count, float u0, float u1, float u2, out vec3 pos, out vec3 nrm, out vec3 le, out bool two_sided, out float pdf_area) {
    if (count == 0u) return false;
    uint lo = 0u, hi = count - 1u;
    while (lo < hi) {
        uint mid = (lo + hi) / 2u;
        if (u0 < lights[mid].p0_cdf.w) hi = mid; else lo = mid + 1u;
    }
    Light l = lights[lo];
    float su = sqrt(u1);
    float b1 = su * (1.0 - u2), b2 = su * u2;
    pos = l.p0_cdf.xyz + b1 * l.e1_pmf.xyz + b2 * l.e2_area.xyz;
    vec3 c = cross(l.e1_pmf.xyz, l.e2_area.xyz);
    float cl = length(c);
    nrm = cl > 0.0 ? c / cl : vec3(0.0);
    le = l.le_two_sided.xyz;
    two_sided = l.le_two_sided.w > 0.5;
    pdf_area = l.e1_pmf.w / l.e2_area.w;
    return true;
}

// One next-event sample at p (normal n): the unshadowed contribution, the shadow ray, and the
// solid-angle pdf it was drawn with (for MIS).
bool nee_sample(uint count, vec3 p, vec3 n, vec3 u, out vec3 contribution, out vec3 origin, out vec3 dir, out float tmax, out float pdf_solid) {
    vec3 lp, ln, le;
    bool two;
    float pdf;
    if (!sample_light(count, u.x, u.y, u.z, lp, ln, le, two, pdf)) return false;
    vec3 d = lp - p;
    float dist2 = dot(d, d);
    if (!(dist2 > 0.0)) return false;
    float dist = sqrt(dist2);
    vec3 w = d / dist;
    float cos_x = dot(n, w);
    float cos_l = -dot(ln, w);
    if (two) cos_l = abs(cos_l);
    if (cos_x <= 0.0 || cos_l <= 0.0 || !(pdf > 0.0)) return false;
    contribution = le * (cos_x * cos_l / (dist2 * pdf));
    // Both ends offset off their surfaces (the light's towards p), and the direction and length
    // taken between the offset points: far from the origin an offset of a few ULPs is larger
    // than any fixed epsilon, and a ray aimed from the un-offset point would hit the light.
    origin = offset_ray(p, n);
    vec3 target = offset_ray(lp, dot(ln, w) < 0.0 ? ln : -ln);
    vec3 s = target - origin;
    tmax = length(s);
    if (!(tmax > 0.0)) return false;
    dir = s / tmax;
    pdf_solid = pdf * dist2 / cos_l;
    return true;
}

// The power heuristic's weight of a strategy with pdf a against one with pdf b (solid angle).
// Twin: `shadel_engine::shading::lights::mis_power`.
float mis_power(float a, float b) {
    float a2 = a * a, b2 = b * b;
    if (a2 + b2 > 0.0 && !isinf(a2 + b2)) return a2 / (a2 + b2);
    return isinf(a) ? 1.0 : 0.0;
}

// The solid-angle pdf with which next-event estimation would have picked the point at distance
// t along dir on light l (a BSDF-sampled ray that hit it). Twin: `LightList::pdf_solid`.
float light_pdf(uint l, vec3 dir, float t) {
    vec3 c = cross(lights[l].e1_pmf.xyz, lights[l].e2_area.xyz);
    float cl = length(c);
    float cos_l = cl > 0.0 ? abs(dot(c / cl, dir)) : 0.0;
    if (cos_l <= 0.0) return 1.0 / 0.0;
    return lights[l].e1_pmf.w / lights[l].e2_area.w * t * t / cos_l;
}

#endif
