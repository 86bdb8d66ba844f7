#version 460
// os-htex shade: one invocation per texel of the shade list that shade_select wrote (seen texels
// first, then the persistent layer's unseen ones, which get no direct light). Each texel maps back to (object, level,
// quad, texel) → (halfedge, u, v) → world position and normal, and gets direct irradiance by
// next-event estimation to the emissive triangles (sampled by power) with shadow ray queries.
// With bounces > 0 it also builds the texel's ReSTIR GI reservoir: one cosine-sampled initial
// path, the same virtual texel's reservoir from last frame (found through last frame's page
// table: no motion vectors), or, where the texel was not resident, the co-located reservoir of
// the persistent layer. Stores irradiance without albedo (the gather applies it), sanitized.
// The `shade_direct` variant (ReSTIR GI off) has no reservoir bindings, so a graph without GI
// allocates no reservoirs.
// The `_uv` variants shade os-uv's atlas texels (uv_surface.glsl) with the same code.
// variant: shade_direct -DSHADE_DIRECT_ONLY
// variant: shade_uv -DUV_ATLAS
// variant: shade_direct_uv -DSHADE_DIRECT_ONLY -DUV_ATLAS
#extension GL_EXT_ray_query : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "scene.glsl"
#include "vt.glsl"

layout(local_size_x = 64) in;
layout(set = 0, binding = 0, std430) readonly buffer SlotList { uint slot_list[]; };
layout(set = 0, binding = 1, std430) writeonly buffer Pool { vec4 pool[]; };
layout(set = 0, binding = 2, std430) buffer Stats { uint stats[]; };
#ifndef SHADE_DIRECT_ONLY
layout(set = 0, binding = 3, std430) writeonly buffer Reservoirs { uvec4 reservoirs[]; };
layout(set = 0, binding = 4, std430) readonly buffer PrevReservoirs { uvec4 prev_reservoirs[]; };
layout(set = 0, binding = 5, std430) readonly buffer PrevPageTable { uvec4 prev_page_table[]; };
layout(set = 0, binding = 6, std430) readonly buffer ShadeList { uint shade_list[]; };
#else
layout(set = 0, binding = 3, std430) readonly buffer ShadeList { uint shade_list[]; };
#endif

#include "objects.glsl"
#include "path.glsl"
#include "reservoir.glsl"
#ifdef UV_ATLAS
#include "uv_surface.glsl"
#else
#include "texel.glsl"
#endif
#include "restir.glsl"

// Temporal M cap (specialization constant; 20 by default).
layout(constant_id = 0) const uint M_CAP = 20u;
#ifndef SHADE_DIRECT_ONLY
// Last frame's reservoir of virtual texel t, if it was resident.
bool previous_reservoir(uvec2 t, out Reservoir r) {
    uint k = VT_POOL_INDEX(prev_page_table, t, pc.extent, pc.capacity);
    if (k == VT_INVALID) return false;
    k *= 2u;
    r = reservoir_unpack(prev_reservoirs[k], prev_reservoirs[k + 1u]);
    return r.m > 0.0;
}
#endif

void main() {
    // Workgroups [0, seen blocks) take the list's seen texels, the rest its unseen ones.
    uint seen_count = shade_list[SHADE_LIST_SEEN];
    uint seen_blocks = (seen_count + 63u) / 64u;
    uint w = gl_WorkGroupID.x;
    bool seen = w < seen_blocks;
    uint i = (seen ? w : w - seen_blocks) * 64u + gl_LocalInvocationIndex;
    if (i >= (seen ? seen_count : shade_list[SHADE_LIST_UNSEEN])) return;
    uint out_index = shade_list[SHADE_LIST_HEADER + (seen ? i : 64u * pc.capacity - 1u - i)];
    uint entry = slot_list[out_index / 64u];
    uvec2 l = uvec2(out_index % 8u, (out_index % 64u) / 8u);
    TexelPoint tp = decode_texel(slot_texel(entry, l));
    vec3 e_sum = vec3(0.0);
    Reservoir res = reservoir_empty();
    uint bounces = frame_bounces();
    if (tp.valid) {
        vec3 p = tp.position, n = tp.normal, ng = tp.geometric;
        uvec2 t = tp.virtual_texel;
        uint seed = rng_seed(t.y * pc.extent + t.x, pc.frame, 0x5eedu);
#ifdef SHADE_DIRECT_ONLY
        bool gi = false;
#else
        bool gi = bounces > 0u;
#endif
        // With direct light per pixel the gather takes it; the texel carries indirect only.
        if (seen && !frame_pixel_direct()) e_sum = direct_irradiance(p, ng, n, gi, seed);
        COUNT_STAT(STAT_SHADED_TEXELS, 1u);

#ifndef SHADE_DIRECT_ONLY
        if (bounces > 0u) {
            res.receiver_normal = n;
            float w_sum = 0.0;
            uint levels = g_obj.levels;
            restir_initial(res, w_sum, p, ng, n, bounces, seed);
            // Temporal: this virtual texel last frame.
            Reservoir prev;
            bool have = previous_reservoir(t, prev) && dot(prev.receiver_normal, n) > 0.9;
            float reconnect = 1.0;
            if (!have && frame_fallback() && tp.level + 1u < levels) {
                // The path moved g_obj; loaded again only here (a 240-byte gather per lane on
                // a CPU driver), where the texel has no history.
                obj_bind(tp.object);
#ifdef UV_ATLAS
                g_uv = uv_objects[tp.object];
#endif
                // Persistent-layer fallback: the co-located texel of the coarsest level.
                uvec2 tc;
                TexelPoint q;
                if (persistent_texel(tp, tc, q) && previous_reservoir(tc, prev)) {
                    reconnect = reconnection_jacobian(q.position, p, prev.position, prev.normal);
                    have = reconnect >= 0.1 && reconnect <= 10.0 && dot(q.normal, n) > 0.9;
                }
            }
            if (have) restir_temporal(res, w_sum, prev, reconnect, p, n, M_CAP, seed);
            restir_finish(res, w_sum, p, n);
        }
#endif
    }
    if (!all_finite(e_sum)) {
        atomicAdd(stats[STAT_SANITIZED], 1u);
        e_sum = vec3(0.0);
    }
    if (!reservoir_finite(res)) {
        atomicAdd(stats[STAT_SANITIZED], 1u);
        res = reservoir_empty();
    }
    pool[out_index] = vec4(e_sum, seen ? POOL_SHADED : POOL_RESERVOIRS_ONLY);
#ifndef SHADE_DIRECT_ONLY
    uvec4 a, b;
    reservoir_pack(res, a, b);
    reservoirs[2u * out_index] = a;
    reservoirs[2u * out_index + 1u] = b;
#endif
    COUNT_RAYS();
}
