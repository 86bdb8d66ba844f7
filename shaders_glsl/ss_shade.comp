#version 460
// ss-restir shade: per pixel, direct irradiance by next-event estimation (the same code and
// light samples per receiver as os-htex's shade per texel). With bounces > 0 it also builds the
// pixel's ReSTIR GI reservoir: the initial path sample (restir.glsl), and last frame's reservoir
// at the reprojected pixel where the G-buffer kept it (motion vectors, RTXDI's rejection).
// The `ss_shade_direct` variant (GI off) binds no reservoirs. Irradiance without albedo.
// variant: ss_shade_direct -DSHADE_DIRECT_ONLY
#extension GL_EXT_ray_query : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "scene.glsl"
#include "gbuffer.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, std430) readonly buffer GBuffer { GPixel gbuffer[]; };
layout(set = 0, binding = 1, std430) writeonly buffer Irradiance { vec4 irradiance[]; };
layout(set = 0, binding = 2, std430) buffer Stats { uint stats[]; };
#ifndef SHADE_DIRECT_ONLY
layout(set = 0, binding = 3, std430) readonly buffer Motion { vec2 motion[]; };
layout(set = 0, binding = 4, std430) readonly buffer Disocclusion { uint disoccluded[]; };
layout(set = 0, binding = 5, std430) writeonly buffer Reservoirs { uvec4 reservoirs[]; };
layout(set = 0, binding = 6, std430) readonly buffer PrevReservoirs { uvec4 prev_reservoirs[]; };
layout(set = 0, binding = 7, std430) readonly buffer PrevGBuffer { GPixel gbuffer_prev[]; };
#endif

#include "objects.glsl"
#include "path.glsl"
#include "reservoir.glsl"
#include "restir.glsl"

layout(constant_id = 0) const uint M_CAP = 20u;

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (any(greaterThanEqual(pixel, pc.cam.size))) return;
    uint index = pixel.y * pc.cam.size.x + pixel.x;
    GPixel g = gbuffer[index];
    vec3 e_sum = vec3(0.0);
    Reservoir res = reservoir_empty();
    if (gpixel_shaded(g)) {
        vec3 p = g.position_depth.xyz, n = gpixel_normal(g), ng = gpixel_geometric(g);
        g_offset_scale = gpixel_offset_scale(g);
        uint seed = rng_seed(index, pc.frame, 0x55eedu);
#ifdef SHADE_DIRECT_ONLY
        e_sum = direct_irradiance(p, ng, n, false, seed);
#else
        uint bounces = frame_bounces();
        e_sum = direct_irradiance(p, ng, n, bounces > 0u, seed);
        if (bounces > 0u) {
            res.receiver_normal = n;
            float w_sum = 0.0;
            restir_initial(res, w_sum, p, ng, n, bounces, seed);
            if (disoccluded[index] == 0u) {
                // The history pixel the motion vector points at (validated by the G-buffer pass).
                uvec2 q = uvec2(vec2(pixel) + 0.5 - motion[index]);
                uint qi = q.y * pc.cam.size.x + q.x;
                Reservoir prev = reservoir_unpack(prev_reservoirs[2u * qi], prev_reservoirs[2u * qi + 1u]);
                // Made for last frame's receiver point: reconnected to this one (the Jacobian
                // is 1 for a static surface and rejected outside [0.1, 10] like every reconnection).
                float jac = reconnection_jacobian(gbuffer_prev[qi].position_depth.xyz, p, prev.position, prev.normal);
                if (prev.m > 0.0 && jac >= 0.1 && jac <= 10.0) restir_temporal(res, w_sum, prev, jac, p, n, M_CAP, seed);
            }
            restir_finish(res, w_sum, p, n);
        }
#endif
    }
    if (!all_finite(e_sum)) {
        atomicAdd(stats[STAT_SANITIZED], 1u);
        e_sum = vec3(0.0);
    }
    irradiance[index] = vec4(e_sum, 1.0);
#ifndef SHADE_DIRECT_ONLY
    if (!reservoir_finite(res)) {
        atomicAdd(stats[STAT_SANITIZED], 1u);
        res = reservoir_empty();
    }
    uvec4 a, b;
    reservoir_pack(res, a, b);
    reservoirs[2u * index] = a;
    reservoirs[2u * index + 1u] = b;
#endif
    COUNT_RAYS();
}
