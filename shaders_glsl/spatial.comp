#version 460
// os-htex ReSTIR GI spatial reuse: each texel combines its (temporally reused) reservoir with
// k neighbours found by random walks of up to r texels (flags bits 24–31) in Htex space, crossing
// quads through the chart transitions (no seams). Neighbour samples are reconnected to this
// receiver (Jacobian rejected outside [0.1, 10], visibility traced). Bias correction: `none`
// divides by the total M (1/M), `basic` only by the M of candidates whose receiver could have
// produced the chosen sample. Adds the resulting irradiance to the pool.
#extension GL_EXT_ray_query : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "scene.glsl"
#include "vt.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, std430) readonly buffer SlotList { uint slot_list[]; };
layout(set = 0, binding = 1, std430) readonly buffer Reservoirs { uvec4 reservoirs[]; };
layout(set = 0, binding = 2, std430) readonly buffer PageTable { uvec4 page_table[]; };
layout(set = 0, binding = 3, std430) buffer Pool { vec4 pool[]; };
layout(set = 0, binding = 4, std430) buffer Stats { uint stats[]; };

#include "objects.glsl"
#include "path.glsl"
#include "reservoir.glsl"
#include "texel.glsl"

const uint MAX_NEIGHBOURS = 8u;

bool current_reservoir(uvec2 t, out Reservoir r) {
    uint k = VT_POOL_INDEX(page_table, t, pc.extent, pc.capacity);
    if (k == VT_INVALID) return false;
    k *= 2u;
    r = reservoir_unpack(reservoirs[k], reservoirs[k + 1u]);
    return r.m > 0.0;
}

void main() {
    uint slot = gl_WorkGroupID.x;
    uvec2 l = gl_LocalInvocationID.xy;
    uint index = slot * 64u + l.y * 8u + l.x;
    uint entry = slot_list[slot];
    if (entry == VT_INVALID) return;
    TexelPoint tp = decode_texel(slot_texel(entry, l));
    if (!tp.valid) return;
    vec3 p = tp.position, n = tp.normal;
    uvec2 t = tp.virtual_texel;
    Reservoir own = reservoir_unpack(reservoirs[2u * index], reservoirs[2u * index + 1u]);
    uint seed = rng_seed(t.y * pc.extent + t.x, pc.frame, 0x59a7u);
    uint k_count = min(frame_spatial(), MAX_NEIGHBOURS);
    bool basic = frame_bias_basic();

    Reservoir r = reservoir_empty();
    float w_sum = 0.0;
    reservoir_add(r, w_sum, own, reservoir_target(p, n, own.position, own.normal, own.radiance) * own.w * own.m, own.m, rng_next(seed));
    // The receivers that contributed, for the basic normalization.
    vec3 rq[MAX_NEIGHBOURS + 1u];
    vec3 rn[MAX_NEIGHBOURS + 1u];
    float rm[MAX_NEIGHBOURS + 1u];
    rq[0] = p;
    rn[0] = n;
    rm[0] = own.m;
    uint used = 1u;
    uint r_level = htex_level_resolution(g_obj.quad_log2, tp.level);
    for (uint k = 0u; k < k_count; ++k) {
        float a = 6.28318530717958647 * rng_next(seed);
        // The walk radius in texels of this level (push flags bits 24–31).
        float radius = float(frame_spatial_radius()) * sqrt(rng_next(seed)) / float(r_level);
        uint h = tp.h;
        vec2 uv = tp.uv;
        g_obj = objects[tp.object];
        htex_walk(h, uv, radius * vec2(cos(a), sin(a)));
        uint e;
        vec2 xy;
        htex_halfedge_to_quad(h, uv, e, xy);
        uvec2 ij = uvec2(clamp(xy * float(r_level), vec2(0.0), vec2(float(r_level) - 1.0)));
        uvec2 tq = obj_texel_address(tp.level, e, ij.x, ij.y);
        Reservoir q;
        if (!current_reservoir(tq, q)) continue;
        TexelPoint qp;
        texel_surface(tp.level, e, ij, qp);
        if (dot(qp.normal, n) < 0.9) continue;
        float jac = reconnection_jacobian(qp.position, p, q.position, q.normal);
        if (jac < 0.1 || jac > 10.0) continue;
        float target = reservoir_target(p, n, q.position, q.normal, q.radiance);
        if (target > 0.0) {
            vec3 o = offset_ray(p, n);
            vec3 d = q.position - o;
            float dl = length(d);
            if (occluded(o, d / dl, dl * (1.0 - 1e-3))) target = 0.0;
        }
        reservoir_add(r, w_sum, q, target * q.w * q.m * jac, q.m, rng_next(seed));
        rq[used] = qp.position;
        rn[used] = qp.normal;
        rm[used] = q.m;
        used += 1u;
    }
    float target = reservoir_target(p, n, r.position, r.normal, r.radiance);
    float z = r.m;
    if (basic) {
        z = 0.0;
        for (uint i = 0u; i < used; ++i) {
            if (reservoir_target(rq[i], rn[i], r.position, r.normal, r.radiance) <= 0.0) continue;
            if (i > 0u) {
                // Could receiver i have produced the sample? It must see it, too.
                vec3 o = offset_ray(rq[i], rn[i]);
                vec3 dd = r.position - o;
                float dl = length(dd);
                if (occluded(o, dd / dl, dl * (1.0 - 1e-3))) continue;
            }
            z += rm[i];
        }
    }
    float w = (target > 1e-20 && z > 0.0) ? w_sum / (z * target) : 0.0;
    vec3 d = r.position - p;
    float cos_r = max(dot(n, normalize(d)), 0.0);
    vec3 e_gi = r.radiance * cos_r * w;
    if (any(isnan(e_gi)) || any(isinf(e_gi))) {
        atomicAdd(stats[STAT_SANITIZED], 1u);
        e_gi = vec3(0.0);
    }
    pool[index].xyz += e_gi;
}
