#version 460
// os-htex prez: one primary ray query per pixel writes the visibility buffer (with the Htex mip
// level from ray differentials in `lod`), and marks the texels the gather's filter will read
// (mark.glsl: their shadels in the occupancy, the texels in the footprint mask).
// The `prez_uv` variant (os-uv) does the same in the objects' UV atlases. The `_raster` variants
// read the pixel's hit from the rasterized visibility (raster.glsl) instead of tracing it.
// variant: prez_uv -DUV_ATLAS
// variant: prez_raster -DRASTER_PRIMARY
// variant: prez_uv_raster -DUV_ATLAS -DRASTER_PRIMARY
#extension GL_EXT_ray_query : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "scene.glsl"
#include "vt.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
// Added to every pixel's mip level (`OsHtexOptions::lod_bias`): 0 shades one texel per pixel
// footprint, −1 two along each axis.
layout(constant_id = 0) const float LOD_BIAS = 0.0;
// The level follows max(major / MAX_ANISOTROPY, minor) of the footprint's axes, so a grazing view
// does not pick a level coarse enough to blend across the surface's edges (twin: `pixel_lod`).
layout(constant_id = 1) const float MAX_ANISOTROPY = 1.0;
// 0: the pixel's level is rounded to the nearest whole level, so marking and gather read one
// level instead of two (twin: `virtual_texture::texel_lod`).
layout(constant_id = 2) const uint TRILINEAR = 1u;
float texel_lod(float lod) {
    return TRILINEAR != 0u ? lod : floor(lod + 0.5);
}
layout(set = 0, binding = 0, std430) writeonly buffer Visibility { VisHit hits[]; };
layout(set = 0, binding = 1, std430) buffer Occupancy { uint occupancy[]; };
layout(set = 0, binding = 2, std430) buffer FootprintMask { uint footprint_mask[]; };
layout(set = 0, binding = 3, std430) buffer Stats { uint stats[]; };
// frame_state[0]: the mip bias this frame marks with (the last frame's, or a level finer:
// vt_start_bias in clear.comp); the stored levels stay unbiased, as remap and gather add it.
layout(set = 0, binding = 4, std430) readonly buffer FrameState { uint frame_state[]; };
#ifdef RASTER_PRIMARY
layout(set = 0, binding = 5, std430) readonly buffer RasterVisibility { uint64_t raster_hits[]; };
layout(set = 0, binding = 6, std430) readonly buffer RasterCorners { uvec4 raster_corners[]; };
#endif

#include "objects.glsl"
#include "raster.glsl"
#ifdef UV_ATLAS
#include "uv_surface.glsl"
#endif
#include "mark.glsl"

// The direction (not unit length) of the ray through pixel position p: the footprint's rays
// only meet a plane, which does not care for their length.
vec3 ray_dir_at(vec2 p) {
    float sx = 2.0 * p.x / float(pc.cam.size.x) - 1.0;
    float sy = 1.0 - 2.0 * p.y / float(pc.cam.size.y);
    return pc.cam.forward.xyz + sx * pc.cam.right.xyz + sy * pc.cam.up.xyz;
}

#ifndef UV_ATLAS
// The hit triangle's corner that sits in face slot `slot` (`slots`: 2 bits per corner). Selects
// rather than a slot-indexed array, which a CPU driver would keep on the stack.
vec3 corner_at_slot(vec3 corner[3], uint slots, uint slot) {
    return (slots & 3u) == slot ? corner[0] : (((slots >> 2) & 3u) == slot ? corner[1] : corner[2]);
}

// Mip levels from the pixel footprint in quad coordinates (ray differentials onto the triangle's
// plane, then into the sub-triangle's (u, v) basis by least squares): x the filter's, following
// max(major / MAX_ANISOTROPY, minor); y the minor axis's alone (twin: `pixel_lod`).
// The sub-triangle's corners come from the hit triangle's world-space corners (`slots`: the
// face slot of each, as obj_chart_point reads them) rather than from the Htex positions again.
vec2 htex_lod(vec3 corner[3], uint slots, uint h, vec3 hit, vec3 o, vec2 pixel_center) {
    vec3 n = cross(corner[1] - corner[0], corner[2] - corner[0]);
    vec3 cf = (corner[0] + corner[1] + corner[2]) / 3.0;
    vec3 e1 = corner_at_slot(corner, slots, h % 3u) - cf;
    vec3 e2 = corner_at_slot(corner, slots, (h % 3u + 1u) % 3u) - cf;
    float g11 = dot(e1, e1), g12 = dot(e1, e2), g22 = dot(e2, e2);
    float det = g11 * g22 - g12 * g12;
    float inv_det = det > 0.0 ? 1.0 / det : 0.0;
    float major = 0.0, minor = 1e38;
    for (int k = 0; k < 2; ++k) {
        vec3 d = ray_dir_at(pixel_center + (k == 0 ? vec2(1.0, 0.0) : vec2(0.0, 1.0)));
        float dn = dot(d, n);
        if (abs(dn) < 1e-30) return vec2(float(g_obj.levels));
        vec3 dp = o + d * (dot(hit - o, n) / dn) - hit;
        vec2 r = vec2(dot(e1, dp), dot(e2, dp));
        vec2 duv = det > 0.0 ? vec2(g22 * r.x - g12 * r.y, g11 * r.y - g12 * r.x) * inv_det : vec2(1e30);
        major = max(major, length(duv));
        minor = min(minor, length(duv));
    }
    vec2 texels = vec2(max(major / max(MAX_ANISOTROPY, 1.0), minor), minor) * float(1u << g_obj.quad_log2);
    return vec2((isnan(texels.x) || texels.x > 1e30) ? float(g_obj.levels) : log2(max(texels.x, 1e-8)),
                (isnan(texels.y) || texels.y > 1e30) ? float(g_obj.levels) : log2(max(texels.y, 1e-8)));
}

// The level prez stores from biased `lods` (htex_lod): `levels` where even the footprint's minor
// axis spans one or more of the coarsest texels (every axis is past the coarsest level: the
// pixel reads one tap drawn by the filter's weights, htex_coarse_one_tap, instead of taps its
// neighbours do not share); else the filter's level, at most the coarsest, so that the major
// axis alone (a grazing view) does not make the gather draw one tap (twin:
// `virtual_texture::stored_lod`).
float stored_lod(vec2 lods, uint levels) {
    if (frame_coarse_stochastic() && lods.y >= float(levels) - 1.0) return float(levels);
    return min(texel_lod(lods.x), float(max(levels, 1u) - 1u));
}
#endif

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (any(greaterThanEqual(pixel, pc.cam.size))) return;
    vec3 o = pc.cam.origin.xyz;
    vec3 dir = primary_ray_dir(pc.cam, pixel);
    uint inst;
    vec2 bary;
    vec3 corner[3];
    VisHit v;
    v.lod = 0.0;
    bool hit = primary_hit(pixel, o, dir, inst, v.triangle, bary, v.t, corner);
    v.instance = inst;
    v.b1 = bary.x;
    v.b2 = bary.y;
    if (hit) {
#ifdef UV_ATLAS
        uv_bind(inst);
        if (uv_chart[g_obj.tri_offset + v.triangle] != VT_INVALID) {
            vec2 pc_ = vec2(pixel) + 0.5;
            v.lod = uv_pixel_lod(v.triangle, corner[0], corner[1], corner[2], o + v.t * dir, o,
                                 ray_dir_at(pc_ + vec2(1.0, 0.0)), ray_dir_at(pc_ + vec2(0.0, 1.0)), MAX_ANISOTROPY) + LOD_BIAS;
            v.lod = texel_lod(v.lod);
            uv_mark_footprint(v.triangle, bary, v.lod + float(frame_state[0]));
        }
#else
        obj_bind(inst);
        uint h;
        vec2 uv;
        uint slots;
        if (obj_chart_point(v.triangle, bary, h, uv, slots)) {
            v.lod = stored_lod(htex_lod(corner, slots, h, o + v.t * dir, o, vec2(pixel) + 0.5) + LOD_BIAS, g_obj.levels);
            mark_footprint(h, uv, v.lod + float(frame_state[0]), pixel);
        }
#endif
    }
    hits[pixel.y * pc.cam.size.x + pixel.x] = v;
    COUNT_STAT(STAT_COVERED, hit ? 1u : 0u);
    COUNT_RAYS();
}
