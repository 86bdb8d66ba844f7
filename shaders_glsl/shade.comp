#version 460
// os-htex shade: one 8×8 workgroup per allocated slot. Each texel maps back to (object, level,
// quad, texel) → (halfedge, u, v) → world position and normal, and gets direct irradiance by
// next-event estimation to the emissive triangles (sampled by power) with shadow ray queries.
// Stores irradiance without albedo (DESIGN §6), sanitized.
#extension GL_EXT_ray_query : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "scene.glsl"
#include "vt.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, std430) readonly buffer SlotList { uint slot_list[]; };
layout(set = 0, binding = 1, std430) writeonly buffer Pool { vec4 pool[]; };
layout(set = 0, binding = 2, std430) buffer Stats { uint stats[]; };

#include "objects.glsl"

bool occluded(vec3 origin, vec3 dir, float tmax) {
    rayQueryEXT rq;
    rayQueryInitializeEXT(rq, tlas, gl_RayFlagsOpaqueEXT | gl_RayFlagsTerminateOnFirstHitEXT, 0xff, origin, 0.0, dir, tmax);
    while (rayQueryProceedEXT(rq)) {}
    return rayQueryGetIntersectionTypeEXT(rq, true) != gl_RayQueryCommittedIntersectionNoneEXT;
}

void main() {
    uint slot = gl_WorkGroupID.x;
    uvec2 l = gl_LocalInvocationID.xy;
    uint out_index = slot * 64u + l.y * 8u + l.x;
    uint entry = slot_list[slot];
    if (entry == VT_INVALID) return; // class padding
    uint g = entry >> 6, bit = entry & 63u;
    uint gpr = pc.extent / 64u, spr = pc.extent / 8u;
    uvec2 s = uvec2((g % gpr) * 8u + bit % 8u, (g / gpr) * 8u + bit / 8u);
    uvec2 t = s * 8u + l;
    uint owner = shadel_owner[s.y * spr + s.x];
    vec3 e_sum = vec3(0.0);
    if (owner != VT_INVALID) {
        g_obj = objects[owner >> 4];
        uint level = owner & 15u;
        uint r = htex_level_resolution(g_obj.quad_log2, level);
        uvec2 d = t - obj_level_origin(level);
        uint quad = (d.y / r) * g_obj.cols + d.x / r;
        if (d.x < g_obj.cols * r && quad < g_obj.edge_count) {
            vec2 xy = (vec2(d % r) + 0.5) / float(r);
            uint h;
            vec2 uv;
            htex_quad_to_halfedge(quad, xy, h, uv);
            vec3 p = (g_obj.to_world * vec4(htex_position(h, uv), 1.0)).xyz;
            vec3 n = obj_face_normal(h / 3u);
            uint seed = rng_seed(t.y * pc.extent + t.x, pc.frame, 0x5eedu);
            for (uint k = 0u; k < pc.samples; ++k) {
                vec3 u = vec3(rng_next(seed), rng_next(seed), rng_next(seed));
                vec3 contribution, origin, dir;
                float tmax;
                if (nee_sample(pc.light_count, p, n, u, contribution, origin, dir, tmax) && !occluded(origin, dir, tmax)) {
                    e_sum += contribution;
                }
            }
            e_sum /= float(max(pc.samples, 1u));
            if (l == uvec2(0u)) atomicAdd(stats[STAT_SHADED], 1u);
        }
    }
    if (any(isnan(e_sum)) || any(isinf(e_sum))) {
        atomicAdd(stats[STAT_SANITIZED], 1u);
        e_sum = vec3(0.0);
    }
    pool[out_index] = vec4(e_sum, 1.0);
}
