#version 460
// ss-restir G-buffer: one primary ray query per pixel writes position, depth, normal (facing the
// camera), albedo, emission and ids; then the pixel's motion (where last frame's camera saw the
// same object-space point, through last frame's instance transform) and whether that history
// pixel is usable (RTXDI's depth and normal test) — else the pixel is disoccluded. The
// `ss_gbuffer_raster` variant reads the hit from the rasterized visibility (raster.glsl).
// variant: ss_gbuffer_raster -DRASTER_PRIMARY
#extension GL_EXT_ray_query : require
#extension GL_EXT_shader_explicit_arithmetic_types_int64 : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "scene.glsl"
#include "gbuffer.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, std430) writeonly buffer GBuffer { GPixel gbuffer[]; };
layout(set = 0, binding = 1, std430) writeonly buffer Camera { CameraFrame camera_now; };
layout(set = 0, binding = 2, std430) readonly buffer PrevCamera { CameraFrame camera_prev; };
layout(set = 0, binding = 3, std430) readonly buffer PrevGBuffer { GPixel gbuffer_prev[]; };
layout(set = 0, binding = 4, std430) writeonly buffer Motion { vec2 motion[]; };
layout(set = 0, binding = 5, std430) writeonly buffer Disocclusion { uint disoccluded[]; };
layout(set = 0, binding = 6, std430) buffer Stats { uint stats[]; };
#ifdef RASTER_PRIMARY
layout(set = 0, binding = 7, std430) readonly buffer RasterVisibility { uint64_t raster_hits[]; };
layout(set = 0, binding = 8, std430) readonly buffer RasterCorners { uvec4 raster_corners[]; };
#endif

#include "objects.glsl"
#include "path.glsl"
#include "raster.glsl"

// No history: a motion the reprojection never lands on.
const vec2 NO_MOTION = vec2(1e30);

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (pixel == uvec2(0u)) camera_now = pc.cam;
    if (any(greaterThanEqual(pixel, pc.cam.size))) return;
    uint index = pixel.y * pc.cam.size.x + pixel.x;
    vec3 o = pc.cam.origin.xyz;
    vec3 dir = primary_ray_dir(pc.cam, pixel);
    uint inst, tri;
    vec2 bary;
    float t;
    vec3 corner[3];
    bool hit = primary_hit(pixel, o, dir, inst, tri, bary, t, corner);
    GPixel g;
    g.position_depth = vec4(0.0, 0.0, 0.0, -1.0);
    g.normals_shaded = uvec4(0u);
    g.albedo_instance = vec4(0.0, 0.0, 0.0, uintBitsToFloat(NO_HIT));
    // A pixel that sees no surface sees the sky (the resolve adds emission only).
    g.emission_tri = vec4(sky_radiance(pc.light_count, dir), uintBitsToFloat(NO_HIT));
    vec2 m = NO_MOTION;
    uint lost = 0u;
    if (hit) {
        obj_bind(inst);
        SurfaceHit s = surface_at(tri, bary, dir);
        vec3 p = o + dir * t;
        bool reflects = s.front || s.two_sided;
        vec3 n = s.front ? s.ns : -s.ns;
        g.position_depth = vec4(p, t);
        g.normals_shaded = uvec4(oct_encode(n), oct_encode(s.front ? s.n : -s.n), reflects ? 1u : 0u, floatBitsToUint(g_offset_scale));
        g.albedo_instance = vec4(s.albedo, uintBitsToFloat(inst));
        g.emission_tri = vec4(reflects ? s.emission : vec3(0.0), uintBitsToFloat(tri));
        // The same object-space point last frame.
        uint base = 3u * (g_obj.tri_offset + tri);
        vec3 la = render_positions[g_obj.rvertex_offset + render_indices[base]].xyz;
        vec3 lb = render_positions[g_obj.rvertex_offset + render_indices[base + 1u]].xyz;
        vec3 lc = render_positions[g_obj.rvertex_offset + render_indices[base + 2u]].xyz;
        vec3 local = la * (1.0 - bary.x - bary.y) + lb * bary.x + lc * bary.y;
        vec3 p_prev = (prev_transforms[inst] * vec4(local, 1.0)).xyz;
        vec2 q;
        lost = 1u;
        if (camera_project(camera_prev, p_prev, q)) {
            m = vec2(pixel) + 0.5 - q;
            uvec2 qp = uvec2(q);
            GPixel h = gbuffer_prev[qp.y * camera_prev.size.x + qp.x];
            if (reflects && history_matches(h, length(p_prev - camera_prev.origin.xyz), n)) lost = 0u;
        }
        COUNT_STAT(STAT_DISOCCLUDED, lost);
        COUNT_STAT(STAT_COVERED, 1u);
    }
    gbuffer[index] = g;
    motion[index] = m;
    disoccluded[index] = lost;
    COUNT_RAYS();
}
