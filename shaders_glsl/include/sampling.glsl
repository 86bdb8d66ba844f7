// Random numbers, robust ray offsets, cosine and cone directions, and light sampling by power: the GLSL twin of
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


// Light kinds (`Light.le_two_sided.w`; `shading::LightKind`), and the length of a shadow ray
// to a light at infinity (`shading::SHADOW_TO_INFINITY`).
const uint LIGHT_TRIANGLE = 0u;
const uint LIGHT_TWO_SIDED_TRIANGLE = 1u;
const uint LIGHT_SUN = 2u;
const uint LIGHT_SKY = 3u;
const uint LIGHT_POINT = 4u;
const uint LIGHT_SPOT = 5u;
const float SHADOW_TO_INFINITY = 1e30;

bool all_finite(vec3 v) { return !any(isnan(v)) && !any(isinf(v)); }

// glam's `any_orthonormal_pair` (Duff et al.), so the CPU twin samples the same directions. The
// sign is the sign bit, like Rust's `signum` (−0.0 gives −1: axis-aligned surfaces hit it).
void orthonormal_pair(vec3 n, out vec3 t, out vec3 b) {
    float s = (floatBitsToUint(n.z) & 0x80000000u) != 0u ? -1.0 : 1.0;
    float a = -1.0 / (s + n.z);
    float c = n.x * n.y * a;
    t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
    b = vec3(c, s + n.y * n.y * a, -n.y);
}

vec3 cosine_hemisphere(vec3 n, float u1, float u2) {
    float r = sqrt(u1);
    float phi = 6.28318530717958647 * u2;
    vec3 t, b;
    orthonormal_pair(n, t, b);
    vec3 d = t * (r * cos(phi)) + b * (r * sin(phi)) + n * sqrt(max(1.0 - u1, 0.0));
    float l = length(d);
    return l > 0.0 ? d / l : n;
}

// The light u0 picks by power (binary search of the CDF); count > 0. Twin: `LightList::pick`.
uint pick_light(uint count, float u0) {
    uint lo = 0u, hi = count - 1u;
    while (lo < hi) {
        uint mid = (lo + hi) / 2u;
        if (u0 < lights[mid].p0_cdf.w) hi = mid; else lo = mid + 1u;
    }
    return lo;
}

uint light_kind(Light l) { return uint(l.le_two_sided.w + 0.5); }

// An environment map (a sky light with e1_pmf.x = 1: width, height and rotation in p0_cdf.xyz;
// EnvTexels: radiance × scale and probability per texel; EnvCdf: the marginal CDF over rows,
// then each row's conditional CDF). Twin: `shadel_scene::envmap`.
bool sky_has_map(Light l) { return l.e1_pmf.x > 0.5; }
bool sky_by_importance(Light l) { return l.e1_pmf.x > 0.5 && l.e1_pmf.y < 0.5; }

uint env_texel_of(Light l, vec3 d) {
    uint w = uint(l.p0_cdf.x), h = uint(l.p0_cdf.y);
    float theta = acos(clamp(d.y, -1.0, 1.0));
    float tau = 6.28318530717958647;
    float phi = atan(d.z, d.x) - l.p0_cdf.z;
    phi -= tau * floor(phi / tau);
    uint x = min(uint(min(phi / tau, 1.0) * float(w)), w - 1u);
    uint y = min(uint(theta / 3.14159265358979 * float(h)), h - 1u);
    return y * w + x;
}

// The bin of the CDF at env_cdf[o .. o + n] that u falls in (the last entry not above u), and
// where within it. Twin: `shadel_scene::envmap::invert`.
uint env_invert(uint o, uint n, float u, out float f) {
    uint lo = 0u, hi = n - 1u;
    while (lo < hi) {
        uint mid = (lo + hi + 1u) / 2u;
        if (env_cdf[o + mid] <= u) lo = mid; else hi = mid - 1u;
    }
    float width = env_cdf[o + lo + 1u] - env_cdf[o + lo];
    f = width > 0.0 ? clamp((u - env_cdf[o + lo]) / width, 0.0, 0.9999999) : 0.5;
    return lo;
}

// Texel i's probability over its solid angle at d (i: the texel d looks up). Twin:
// `EnvMap::texel_pdf`.
float env_texel_pdf(Light l, uint i, vec3 d) {
    float s = length(d.xz); // not sqrt(1 - y²): no cancellation near the poles
    if (s <= 0.0) return 0.0;
    return env_texels[i].w * (l.p0_cdf.x * l.p0_cdf.y) / (2.0 * 3.14159265358979 * 3.14159265358979 * s);
}

// The solid-angle pdf of next-event estimation's direction d (looking up texel i) on a map
// sampled by importance from a receiver with normal n: half cosine, half the map. Twin:
// `LightList::sky_mixture_pdf`.
float sky_mixture_pdf(Light l, uint i, vec3 n, vec3 d) {
    return 0.5 * max(dot(n, d), 0.0) / 3.14159265358979 + 0.5 * env_texel_pdf(l, i, d);
}

// A direction by (u1, u2) in proportion to the map's luminance × solid angle. Its pdf and
// radiance are those of the texel it looks up (`env_texel_of`: rounding can carry a far edge into
// the next texel). Twin: `EnvMap::sample_direction`.
vec3 env_sample(Light l, float u1, float u2) {
    uint w = uint(l.p0_cdf.x), h = uint(l.p0_cdf.y);
    float fv, fu;
    uint r = env_invert(0u, h, u1, fv);
    uint c = env_invert(h + 1u + r * (w + 1u), w, u2, fu);
    float theta = (float(r) + fv) / float(h) * 3.14159265358979;
    float phi = (float(c) + fu) / float(w) * 6.28318530717958647 + l.p0_cdf.z;
    return vec3(sin(theta) * cos(phi), cos(theta), sin(theta) * sin(phi));
}

// The sky's radiance from unit direction d (the light list keeps it last), or 0 without a sky:
// what a camera ray that leaves the scene sees. Twin: `LightList::sky_radiance`.
vec3 sky_radiance(uint count, vec3 d) {
    if (count == 0u || light_kind(lights[count - 1u]) != LIGHT_SKY) return vec3(0.0);
    Light l = lights[count - 1u];
    return sky_has_map(l) ? env_texels[env_texel_of(l, d)].xyz : l.le_two_sided.xyz;
}


// How much of a spot light's intensity leaves it along unit w (from the light): glTF's falloff,
// the square of a linear ramp in the cosine. Twin: `shading::lights::spot_falloff`.
float spot_falloff(Light l, vec3 w) {
    float cos_outer = l.e2_area.x, cos_inner = l.e2_area.y;
    float ramp = clamp((dot(l.e1_pmf.xyz, w) - cos_outer) / max(cos_inner - cos_outer, 1e-3), 0.0, 1.0);
    return ramp * ramp;
}

// A unit direction uniformly in the cone of cos_max around unit axis (1 − cos θ and sin² θ
// without the cancellation of 1 − cos² for a small cone). Twin: `shading::cone_direction`.
vec3 cone_direction(vec3 axis, float cos_max, float u1, float u2) {
    float one_minus = u1 * (1.0 - cos_max);
    float s = sqrt(max(one_minus * (2.0 - one_minus), 0.0));
    float phi = 6.28318530717958647 * u2;
    vec3 t, b;
    orthonormal_pair(axis, t, b);
    vec3 d = t * (s * cos(phi)) + b * (s * sin(phi)) + axis * (1.0 - one_minus);
    float l = length(d);
    return l > 0.0 ? d / l : axis;
}

// One next-event sample at p (geometric normal ng, shading normal n; both on the side the light
// must be on, and a light below either horizon gives nothing): the unshadowed contribution, the shadow ray, and the
// solid-angle pdf it was drawn with (for MIS). A triangle is sampled by area; a sun in its cone,
// the sky by cosine around n, both with a shadow ray to infinity; a point or spot light towards it.
// No BSDF-sampled ray finds the last three, so their pdf is infinite (full weight under MIS).
// Twin: `LightList::nee`.
bool nee_sample(uint count, vec3 p, vec3 ng, vec3 n, vec3 u, out vec3 contribution, out vec3 origin, out vec3 dir, out float tmax, out float pdf_solid) {
    if (count == 0u) return false;
    Light l = lights[pick_light(count, u.x)];
    uint kind = light_kind(l);
    float pmf = l.e1_pmf.w;
    vec3 le = l.le_two_sided.xyz;
    if (kind == LIGHT_SKY && sky_by_importance(l)) {
        // The map by importance, mixed half and half with cosine sampling (a smooth sky is
        // mostly its cosine; a bright spot mostly the map): a finite pdf, MIS against rays
        // that leave the scene.
        vec3 w = u.y < 0.5 ? cosine_hemisphere(n, 2.0 * u.y, u.z) : env_sample(l, 2.0 * u.y - 1.0, u.z);
        uint i = env_texel_of(l, w);
        vec3 radiance = env_texels[i].xyz;
        float pdf_dir = sky_mixture_pdf(l, i, n, w);
        float cos_x = dot(n, w);
        if (cos_x <= 0.0 || dot(ng, w) <= 0.0 || !(pmf > 0.0) || !(pdf_dir > 0.0)) return false;
        contribution = radiance * (cos_x / (pmf * pdf_dir));
        origin = offset_ray(p, ng);
        dir = w;
        tmax = SHADOW_TO_INFINITY;
        pdf_solid = pmf * pdf_dir;
        return true;
    }
    if (kind == LIGHT_SUN || kind == LIGHT_SKY) {
        vec3 w = kind == LIGHT_SUN ? cone_direction(l.p0_cdf.xyz, l.e1_pmf.x, u.y, u.z) : cosine_hemisphere(n, u.y, u.z);
        float cos_x = dot(n, w);
        if (cos_x <= 0.0 || dot(ng, w) <= 0.0 || !(pmf > 0.0)) return false;
        contribution = kind == LIGHT_SUN
            ? le * (cos_x * 6.28318530717958647 * (1.0 - l.e1_pmf.x) / pmf)
            : (sky_has_map(l) ? env_texels[env_texel_of(l, w)].xyz : le) * (3.14159265358979 / pmf);
        origin = offset_ray(p, ng);
        dir = w;
        tmax = SHADOW_TO_INFINITY;
        pdf_solid = 1.0 / 0.0;
        return true;
    }
    if (kind == LIGHT_POINT || kind == LIGHT_SPOT) {
        vec3 d = l.p0_cdf.xyz - p;
        float dist2 = dot(d, d);
        float cos_x = dot(n, d) / sqrt(dist2);
        if (kind == LIGHT_SPOT) le *= spot_falloff(l, -d / sqrt(dist2));
        if (!(dist2 > 0.0) || cos_x <= 0.0 || dot(ng, d) <= 0.0 || !(pmf > 0.0) || max(le.x, max(le.y, le.z)) <= 0.0) return false;
        contribution = le * (cos_x / (dist2 * pmf));
        origin = offset_ray(p, ng);
        vec3 s = l.p0_cdf.xyz - origin;
        tmax = length(s);
        if (!(tmax > 0.0)) return false;
        dir = s / tmax;
        pdf_solid = 1.0 / 0.0;
        return true;
    }
    // A triangle: a uniform point on it.
    float su = sqrt(u.y);
    float b1 = su * (1.0 - u.z), b2 = su * u.z;
    vec3 lp = l.p0_cdf.xyz + b1 * l.e1_pmf.xyz + b2 * l.e2_area.xyz;
    vec3 c = cross(l.e1_pmf.xyz, l.e2_area.xyz);
    float cl = length(c);
    vec3 ln = cl > 0.0 ? c / cl : vec3(0.0);
    bool two = kind == LIGHT_TWO_SIDED_TRIANGLE;
    float pdf = pmf / l.e2_area.w;
    vec3 d = lp - p;
    float dist2 = dot(d, d);
    if (!(dist2 > 0.0)) return false;
    float dist = sqrt(dist2);
    vec3 w = d / dist;
    float cos_x = dot(n, w);
    float cos_l = -dot(ln, w);
    if (two) cos_l = abs(cos_l);
    if (cos_x <= 0.0 || dot(ng, w) <= 0.0 || cos_l <= 0.0 || !(pdf > 0.0)) return false;
    contribution = le * (cos_x * cos_l / (dist2 * pdf));
    // Both ends offset off their surfaces (the light's towards p), and the direction and length
    // taken between the offset points: far from the origin an offset of a few ULPs is larger
    // than any fixed epsilon, and a ray aimed from the un-offset point would hit the light.
    origin = offset_ray(p, ng);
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

// What a BSDF-sampled ray (pdf pdf_bsdf) that leaves the scene along d from a vertex with
// shading normal n brings of the sky, under the power heuristic against the vertex's
// `nee_samples` NEE samples: only a map sampled by importance is found this way (else the
// vertex's NEE alone counts the sky). A path vertex draws one NEE sample; a ReSTIR receiver's GI
// candidate (cosine-sampled) shares the sky with its receiver's `pc.samples`
// (`direct_irradiance`). Twin: `LightList::sky_escape`.
vec3 sky_escape(uint count, vec3 d, vec3 n, float pdf_bsdf, uint nee_samples) {
    if (count == 0u || light_kind(lights[count - 1u]) != LIGHT_SKY) return vec3(0.0);
    Light l = lights[count - 1u];
    if (!sky_by_importance(l)) return vec3(0.0);
    uint i = env_texel_of(l, d);
    float p_nee = float(nee_samples) * l.e1_pmf.w * sky_mixture_pdf(l, i, n, d);
    return env_texels[i].xyz * mis_power(pdf_bsdf, p_nee);
}

#endif
