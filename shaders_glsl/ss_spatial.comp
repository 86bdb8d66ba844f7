#version 460
// ss-restir spatial reuse: each pixel combines its (temporally reused) reservoir with k
// neighbours at random offsets within r pixels (flags), rejected by RTXDI's depth and normal
// test against this pixel; the combination (reconnection, visibility, bias correction) is
// restir.glsl's, as in os-htex. Adds the resulting irradiance.
#extension GL_EXT_ray_query : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "scene.glsl"
#include "gbuffer.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, std430) readonly buffer GBuffer { GPixel gbuffer[]; };
layout(set = 0, binding = 1, std430) readonly buffer Reservoirs { uvec4 reservoirs[]; };
layout(set = 0, binding = 2, std430) buffer Irradiance { vec4 irradiance[]; };
layout(set = 0, binding = 3, std430) buffer Stats { uint stats[]; };

#include "objects.glsl"
#include "path.glsl"
#include "reservoir.glsl"
#include "restir.glsl"

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (any(greaterThanEqual(pixel, pc.cam.size))) return;
    uint index = pixel.y * pc.cam.size.x + pixel.x;
    GPixel g = gbuffer[index];
    if (!gpixel_shaded(g)) return;
    vec3 p = g.position_depth.xyz, n = gpixel_normal(g);
    // Neighbours' visibility rays (basic bias correction) leave at the receiver's scale too.
    g_offset_scale = gpixel_offset_scale(g);
    Reservoir own = reservoir_unpack(reservoirs[2u * index], reservoirs[2u * index + 1u]);
    uint seed = rng_seed(index, pc.frame, 0x5a7au);
    uint k_count = min(frame_spatial(), RESTIR_MAX_NEIGHBOURS);
    SpatialReuse s;
    spatial_begin(s, p, n, own, seed);
    for (uint k = 0u; k < k_count; ++k) {
        float a = 6.28318530717958647 * rng_next(seed);
        float radius = float(frame_spatial_radius()) * sqrt(rng_next(seed));
        ivec2 q = ivec2(vec2(pixel) + 0.5 + radius * vec2(cos(a), sin(a)));
        if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, ivec2(pc.cam.size))) || q == ivec2(pixel)) continue;
        uint qi = uint(q.y) * pc.cam.size.x + uint(q.x);
        GPixel h = gbuffer[qi];
        if (!history_matches(h, g.position_depth.w, n)) continue;
        Reservoir r = reservoir_unpack(reservoirs[2u * qi], reservoirs[2u * qi + 1u]);
        if (r.m <= 0.0) continue;
        spatial_add(s, p, n, r, h.position_depth.xyz, gpixel_normal(h), seed);
    }
    vec3 e_gi = spatial_irradiance(s, p, n, frame_bias_basic(), frame_retrace_chosen());
    if (!all_finite(e_gi)) {
        atomicAdd(stats[STAT_SANITIZED], 1u);
        e_gi = vec3(0.0);
    }
    irradiance[index].xyz += e_gi;
    COUNT_RAYS();
}
