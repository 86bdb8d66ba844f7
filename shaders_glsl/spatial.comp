#version 460
// os-htex ReSTIR GI spatial reuse: each texel combines its (temporally reused) reservoir with
// k neighbours found by random walks of up to r texels in Htex space, crossing quads through the
// chart transitions (no seams); the combination (reconnection, visibility, bias correction) is
// restir.glsl's. Adds the resulting irradiance to the pool. The `spatial_uv` variant (os-uv) takes
// neighbours at random offsets in the UV atlas instead (uv_surface.glsl): across a chart seam
// they land wherever the atlas put them.
// variant: spatial_uv -DUV_ATLAS
#extension GL_EXT_ray_query : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "scene.glsl"
#include "vt.glsl"

layout(local_size_x = 64) in;
layout(set = 0, binding = 0, std430) readonly buffer SlotList { uint slot_list[]; };
layout(set = 0, binding = 1, std430) readonly buffer Reservoirs { uvec4 reservoirs[]; };
layout(set = 0, binding = 2, std430) readonly buffer PageTable { uvec4 page_table[]; };
layout(set = 0, binding = 3, std430) buffer Pool { vec4 pool[]; };
layout(set = 0, binding = 4, std430) buffer Stats { uint stats[]; };
layout(set = 0, binding = 5, std430) readonly buffer ShadeList { uint shade_list[]; };

#include "objects.glsl"
#include "path.glsl"
#include "reservoir.glsl"
#ifdef UV_ATLAS
#include "uv_surface.glsl"
#else
#include "texel.glsl"
#endif
#include "restir.glsl"

bool current_reservoir(uvec2 t, out Reservoir r) {
    uint k = VT_POOL_INDEX(page_table, t, pc.extent, pc.capacity);
    if (k == VT_INVALID) return false;
    k *= 2u;
    r = reservoir_unpack(reservoirs[k], reservoirs[k + 1u]);
    return r.m > 0.0;
}

void main() {
    // The shade list's seen texels (shade_select), one per invocation: each was just shaded for a
    // pixel (w = 1); a carried one (w = 2) already holds GI and one no pixel reads needs none, so
    // neither is listed.
    uint i = gl_GlobalInvocationID.x;
    if (i >= shade_list[SHADE_LIST_SEEN]) return;
    uint index = shade_list[SHADE_LIST_HEADER + i];
    uint entry = slot_list[index / 64u];
    uvec2 l = uvec2(index % 8u, (index % 64u) / 8u);
    TexelPoint tp = decode_texel(slot_texel(entry, l));
    if (!tp.valid) return;
    vec3 p = tp.position, n = tp.normal;
    uvec2 t = tp.virtual_texel;
    Reservoir own = reservoir_unpack(reservoirs[2u * index], reservoirs[2u * index + 1u]);
    uint seed = rng_seed(t.y * pc.extent + t.x, pc.frame, 0x59a7u);
    uint k_count = min(frame_spatial(), RESTIR_MAX_NEIGHBOURS);
    bool basic = frame_bias_basic();

    SpatialReuse s;
    spatial_begin(s, p, n, own, seed);
    for (uint k = 0u; k < k_count; ++k) {
        uvec2 tq;
        TexelPoint qp;
        if (!spatial_neighbour(tp, seed, tq, qp)) continue;
        Reservoir q;
        if (!current_reservoir(tq, q)) continue;
        if (dot(qp.normal, n) < 0.9) continue;
        spatial_add(s, p, n, q, qp.position, qp.normal, seed);
    }
    vec3 e_gi = spatial_irradiance(s, p, n, basic, frame_retrace_chosen());
    if (!all_finite(e_gi)) {
        atomicAdd(stats[STAT_SANITIZED], 1u);
        e_gi = vec3(0.0);
    }
    pool[index].xyz += e_gi;
    COUNT_RAYS();
}
