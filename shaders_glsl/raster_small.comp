#version 460
// Rasterized primary visibility, before the draw: one invocation per draw triangle. It culls the
// triangle's back faces where its instance asks (`raster_cull`), rasterizes it here if its
// bounds hold at most SMALL_PIXELS pixel centres (64-bit atomic max of the same key the
// fragment stage writes), and else lists it for the draw (`raster_list`: a
// VkDrawIndirectCommand, then the listed draw triangles), as it does a triangle reaching behind
// the eye, which the draw clips. On lavapipe the draw costs about 1 µs per triangle on one
// thread, and most of a dense mesh's triangles cover a few pixels (`shadel_engine::raster`).
#extension GL_EXT_ray_query : require
#extension GL_EXT_shader_atomic_int64 : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "objects.glsl"
#include "raster.glsl"

layout(local_size_x = 64) in;
// Pixel centres in a triangle's bounds above which the draw rasterizes it (0: every triangle).
layout(constant_id = 0) const uint SMALL_PIXELS = 16u;
layout(set = 0, binding = 0, std430) buffer RasterVisibility { uint64_t raster_hits[]; };
layout(set = 0, binding = 1, std430) buffer RasterList { uint raster_list[]; };
// Per draw triangle that can keep a pixel, its corners for the first pass (`raster_corners` in
// raster.glsl): written for every triangle listed for the draw or rasterized here.
layout(set = 0, binding = 2, std430) writeonly buffer RasterCorners { uvec4 raster_corners[]; };

void keep_corners(uint g, uint inst, uint tri, vec3 c[3]) {
    raster_corners[3u * g] = uvec4(floatBitsToUint(c[0]), inst);
    raster_corners[3u * g + 1u] = uvec4(floatBitsToUint(c[1]), tri);
    raster_corners[3u * g + 2u] = uvec4(floatBitsToUint(c[2]), 0u);
}

void list_for_draw(uint g, uint inst, uint tri, vec3 c[3]) {
    keep_corners(g, inst, tri, c);
    uint k = atomicAdd(raster_list[0], 3u) / 3u;
    raster_list[RASTER_LIST_HEADER + k] = g;
}

void main() {
    uint g = gl_GlobalInvocationID.x;
    uint inst = raster_instance(g);
    uint tri = g - instances[inst].draw_offset;
    if (tri >= instances[inst].triangle_count) return;
    vec3 f = pc.cam.forward.xyz, r = pc.cam.right.xyz, u = pc.cam.up.xyz, o = pc.cam.origin.xyz;
    vec2 size = vec2(pc.cam.size);
    vec3 c[3] = vec3[3](raster_corner(inst, tri, 0u), raster_corner(inst, tri, 1u), raster_corner(inst, tri, 2u));
    vec3 p0 = raster_screen(c[0] - o, f, r, u, size, pc.cam.jitter);
    vec3 p1 = raster_screen(c[1] - o, f, r, u, size, pc.cam.jitter);
    vec3 p2 = raster_screen(c[2] - o, f, r, u, size, pc.cam.jitter);
    vec3 w = vec3(p0.z, p1.z, p2.z);
    vec2 lo = min(min(p0.xy, p1.xy), p2.xy), hi = max(max(p0.xy, p1.xy), p2.xy);
    // Behind or beside the eye, or not finite: the draw clips it.
    if (!all(greaterThan(w, vec3(0.0))) || any(isnan(lo)) || any(isinf(lo)) || any(isnan(hi)) || any(isinf(hi))) {
        list_for_draw(g, inst, tri, c);
        return;
    }
    float area = raster_area(p0.xy, p1.xy, p2.xy);
    uint cull = raster_cull[inst];
    // The draw covers nothing of a triangle of no area; a culled face is behind a front face.
    if (area == 0.0 || (cull == RASTER_CULL_BACK && area > 0.0) || (cull == RASTER_CULL_FRONT && area < 0.0)) return;
    // The pixel centres k + 0.5 inside the bounds.
    vec2 first = clamp(ceil(lo - 0.5), vec2(0.0), size);
    vec2 last = clamp(floor(hi - 0.5), vec2(-1.0), size - 1.0);
    if (any(greaterThan(first, last))) return;
    vec2 span = last - first + 1.0;
    if (span.x * span.y > float(SMALL_PIXELS)) {
        list_for_draw(g, inst, tri, c);
        return;
    }
    keep_corners(g, inst, tri, c);
    vec3 inv_w = 1.0 / w;
    uvec2 a = uvec2(first), b = uvec2(last);
    for (uint y = a.y; y <= b.y; ++y) {
        for (uint x = a.x; x <= b.x; ++x) {
            vec3 l;
            uint cover = raster_covers(p0.xy, p1.xy, p2.xy, area, vec2(x, y) + 0.5, l);
            if (cover == RASTER_OUTSIDE) continue;
            // 1/w is linear on screen, as the fragment stage's gl_FragCoord.w. A pixel centre
            // just outside the edges is kept at half of it (exact): it fills a pixel no triangle
            // covers, but loses to any that does at less than twice its distance, so that it
            // does not take a neighbour's pixel (on a dense mesh, a fifth of them).
            float depth = dot(l, inv_w) * (cover == RASTER_INSIDE ? 1.0 : 0.5);
            uint64_t key = (uint64_t(floatBitsToUint(depth)) << 32) | uint64_t(g);
            atomicMax(raster_hits[y * pc.cam.size.x + x], key);
        }
    }
}
