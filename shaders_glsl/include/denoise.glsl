// The object-space denoiser's arithmetic (Rust twin: `shadel_engine::object_space::denoise`):
// per virtual texel, temporal accumulation with luminance moments (the texel is its own history,
// no reprojection), and the edge-stopped weights of the à-trous iterations that filter across
// texels. denoise_temporal.comp and denoise_atrous.comp run them; a test kernel checks them
// against the twin at random inputs.
#ifndef SHADEL_DENOISE_GLSL
#define SHADEL_DENOISE_GLSL
#include "color.glsl"

// A texel's history (16 bytes in the `denoise moments` buffer): the mean luminance and mean
// squared luminance of its estimates, the frames they average (0: no history) and the texel's
// object-space normal (octahedral), which the spatial iterations compare.
struct DenoiseHistory {
    float m1;
    float m2;
    float n;
    uint normal;
};

DenoiseHistory denoise_history_unpack(uvec4 v) {
    return DenoiseHistory(uintBitsToFloat(v.x), uintBitsToFloat(v.y), uintBitsToFloat(v.z), v.w);
}

uvec4 denoise_history_pack(DenoiseHistory h) {
    return uvec4(floatBitsToUint(h.m1), floatBitsToUint(h.m2), floatBitsToUint(h.n), h.normal);
}

// The estimate leaves the history's bounds where its luminance is more than this many standard
// deviations of the history's estimates from their mean: the lighting changed.
const float DENOISE_BOUNDS_SIGMA = 3.0;
// Histories shorter than this have moments too young to bound anything.
const float DENOISE_BOUNDS_MIN_FRAMES = 4.0;
// What a history is cut to where the estimate leaves its bounds (the estimate then weighs 1/4).
const float DENOISE_CUT_FRAMES = 3.0;

// The spread of the estimates around the history's mean.
float denoise_sigma(DenoiseHistory h) {
    return sqrt(max(h.m2 - h.m1 * h.m1, 0.0));
}

// Blends estimate `e` into the history (`mean`: the accumulated irradiance, `h`: its moments),
// an average over at most `max_frames` frames: exponential once full, the plain mean before.
// A history with n = 0 starts at e.
void denoise_accumulate(inout vec3 mean, inout DenoiseHistory h, vec3 e, float max_frames) {
    float l = luminance(e);
    float n = h.n;
    if (n >= DENOISE_BOUNDS_MIN_FRAMES
        && abs(l - h.m1) > DENOISE_BOUNDS_SIGMA * denoise_sigma(h) + 1e-3 * abs(h.m1)) {
        n = min(n, DENOISE_CUT_FRAMES);
    }
    n = min(n + 1.0, max(max_frames, 1.0));
    float a = 1.0 / n;
    mean = mix(mean, e, a);
    h.m1 = mix(h.m1, l, a);
    h.m2 = mix(h.m2, l * l, a);
    h.n = n;
}

// The variance of the accumulated mean's luminance: the estimates' over the frames averaged.
// A young history (fewer than DENOISE_BOUNDS_MIN_FRAMES) is taken to spread as far as its mean,
// so the spatial iterations blur it more.
float denoise_variance(DenoiseHistory h) {
    float v = max(h.m2 - h.m1 * h.m1, 0.0);
    if (h.n < DENOISE_BOUNDS_MIN_FRAMES) v = max(v, h.m1 * h.m1);
    return v / max(h.n, 1.0);
}

// Edge stops: normals (object space, unit) as a power of their cosine, luminance against the
// larger standard deviation of the two: symmetric, so a bright texel takes in a dark neighbour
// exactly as much as the other way round (against the centre's alone, young bright texels were
// pulled down more than dark ones up: the image darkened by 2 %).
const float DENOISE_NORMAL_POWER = 64.0;
const float DENOISE_LUMINANCE_SIGMA = 4.0;

// The weight of a tap (irradiance `eq`, normal `nq`, luminance variance `var_q`) against the
// centre (`ep`, `np`, `var_p`) at kernel weight `k`.
float denoise_tap_weight(float k, vec3 ep, vec3 np, float var_p, vec3 eq, vec3 nq, float var_q) {
    float wn = pow(max(dot(np, nq), 0.0), DENOISE_NORMAL_POWER);
    float dl = abs(luminance(ep) - luminance(eq));
    float wl = exp(-dl / (DENOISE_LUMINANCE_SIGMA * sqrt(max(max(var_p, var_q), 0.0)) + 1e-6));
    return k * wn * wl;
}

// The 3 × 3 à-trous kernel's weight at offset (dx, dy) ∈ {−1, 0, 1}²: (1/4, 1/2, 1/4) per axis.
float denoise_kernel(int dx, int dy) {
    float kx = dx == 0 ? 0.5 : 0.25, ky = dy == 0 ? 0.5 : 0.25;
    return kx * ky;
}

#endif
