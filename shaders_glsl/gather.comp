#version 460
// os-htex gather: per pixel, the seamless Htex filter (trilinear, the level prez chose plus the
// remap bias; where that level is past the coarsest, one tap drawn by weight, with
// FLAG_COARSE_STOCHASTIC) reads shaded texels through the page table, each texel translated on
// its own so the filter crosses shadel boundaries; non-resident texels get no weight (and are
// counted).
// Pixel = Le + albedo / π · E on the front of a surface (and on both sides of a two-sided one,
// which then shows its front's irradiance on its back too). With FLAG_PIXEL_DIRECT the texels
// hold indirect irradiance only and E adds next-event samples taken at the pixel's own surface
// point (the same `direct_irradiance` shade and ss-restir use): shadows as sharp as a pixel.
// The `gather_uv` variant (os-uv) filters bilinearly/trilinearly in the objects' UV atlases and
// writes the seam mask: pixels whose footprint touches a chart boundary (counted).
// The `gather_denoised` variant reads the denoiser's last iteration (`denoised b`) for the pool.
// variant: gather_uv -DUV_ATLAS
// variant: gather_denoised -DDENOISED
#extension GL_EXT_ray_query : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "scene.glsl"
#include "vt.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, std430) readonly buffer Visibility { VisHit hits[]; };
layout(set = 0, binding = 1, std430) readonly buffer PageTable { uvec4 page_table[]; };
#ifdef DENOISED
layout(set = 0, binding = 2, std430) readonly buffer DenoisedB { vec4 pool[]; };
#else
layout(set = 0, binding = 2, std430) readonly buffer Pool { vec4 pool[]; };
#endif
layout(set = 0, binding = 3, std430) readonly buffer FrameState { uint frame_state[]; };
layout(set = 0, binding = 4, std430) writeonly buffer Image { vec4 image[]; };
layout(set = 0, binding = 5, std430) buffer Stats { uint stats[]; };
#ifdef UV_ATLAS
layout(set = 0, binding = 6, std430) writeonly buffer SeamMask { uint seam_mask[]; };
#endif

vec4 fetch_texel(uint l, uint e, uint i, uint j);
#define HTEX_TEXEL(l, e, i, j) fetch_texel(l, e, i, j)
#include "objects.glsl"
#include "path.glsl"

// w = 1 marks residency (not what shade wrote), so the filter can tell missing texels.
vec4 fetch_virtual(uvec2 t) {
    uint k = VT_POOL_INDEX(page_table, t, pc.extent, pc.capacity);
    return k == VT_INVALID ? vec4(0.0) : vec4(pool[k].xyz, 1.0);
}

#ifdef UV_ATLAS
#define UV_NO_TEXELS
#include "uv_surface.glsl"

// One level of the UV filter: (Σ w·E, Σ w·resident) / Σ w over the taps with a surface point.
vec4 uv_filter_level(uint level, vec2 p0, uint chart, inout bool seam) {
    ivec2 texel[4];
    float weight[4];
    uint n = uv_bilinear_taps(level, p0, chart, texel, weight, seam);
    vec4 sum = vec4(0.0);
    float total = 0.0;
    for (uint k = 0u; k < n; ++k) {
        sum += weight[k] * fetch_virtual(obj_level_origin(level) + uvec2(texel[k]));
        total += weight[k];
    }
    return total > 0.0 ? sum / total : vec4(0.0);
}

// Trilinear in UV (twin: `os_uv::filter`), blending levels as the Htex filter does.
vec4 uv_filter_trilinear(uint tri, vec2 bary, float lod, out bool seam) {
    seam = false;
    uint levels = g_obj.levels;
    float maxl = float(max(levels, 1u) - 1u);
    lod = (isnan(lod) || isinf(lod)) ? 0.0 : clamp(lod, 0.0, maxl);
    uint l0 = uint(floor(lod));
    float t = lod - float(l0);
    vec2 p0 = uv_at(tri, bary);
    uint chart = uv_chart[g_obj.tri_offset + tri];
    vec4 a = uv_filter_level(l0, p0, chart, seam);
    if (t <= 0.0 || l0 + 1u >= levels) return a;
    vec4 b = uv_filter_level(l0 + 1u, p0, chart, seam);
    return a + t * (b - a);
}
#else
vec4 fetch_texel(uint l, uint e, uint i, uint j) {
    return fetch_virtual(obj_texel_address(l, e, i, j));
}
#endif

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (any(greaterThanEqual(pixel, pc.cam.size))) return;
    uint p = pixel.y * pc.cam.size.x + pixel.x;
    VisHit v = hits[p];
    vec3 dir = primary_ray_dir(pc.cam, pixel);
    // A pixel that sees no surface sees the sky.
    vec3 color = v.instance == NO_HIT ? sky_radiance(pc.light_count, dir) : vec3(0.0);
    if (v.instance != NO_HIT) {
        obj_bind(v.instance);
        vec3 e = vec3(0.0);
#ifdef UV_ATLAS
        g_uv = uv_objects[v.instance];
        bool seam = true;
        if (uv_chart[g_obj.tri_offset + v.triangle] != VT_INVALID) {
            vec4 f = uv_filter_trilinear(v.triangle, vec2(v.b1, v.b2), v.lod + float(frame_state[0]), seam);
            if (f.w < 0.999) atomicAdd(stats[STAT_GATHER_MISSES], 1u);
            e = f.w > 0.0 ? f.xyz / f.w : vec3(0.0);
        }
        if (seam) atomicAdd(stats[STAT_SEAM], 1u);
        seam_mask[p] = seam ? 1u : 0u;
#else
        uint h, slots;
        vec2 uv;
        if (obj_chart_point(v.triangle, vec2(v.b1, v.b2), h, uv, slots)) {
            float lod = v.lod + float(frame_state[0]);
            vec4 f = vec4(0.0);
            uint qe, lc = g_obj.levels - 1u;
            uvec2 ij;
            if (!frame_coarse_stochastic() || !htex_coarse_one_tap(g_obj.levels, lod)) {
                f = htex_filter_trilinear(g_obj.quad_log2, g_obj.levels, h, uv, lod);
            } else if (htex_stochastic_tap(g_obj.quad_log2, lc, h, uv, frame_pixel_random(pixel), qe, ij)) {
                f = fetch_texel(lc, qe, ij.x, ij.y);
            }
            if (f.w < 0.999) atomicAdd(stats[STAT_GATHER_MISSES], 1u);
            e = f.w > 0.0 ? f.xyz / f.w : vec3(0.0);
        }
#endif
        SurfaceHit s = surface_at(v.triangle, vec2(v.b1, v.b2), dir);
        // One-sided surfaces neither emit nor reflect on their back (as in pt and the reference):
        // the texels hold the front side's irradiance, which must not show through from inside
        // a closed mesh.
        if (s.front || s.two_sided) {
            if (frame_pixel_direct()) {
                // The receiver as ss-restir's G-buffer sees it: the ray's point, normals facing
                // the eye.
                vec3 x = pc.cam.origin.xyz + dir * v.t;
                vec3 n = s.front ? s.ns : -s.ns, ng = s.front ? s.n : -s.n;
                uint seed = rng_seed(p, pc.frame, 0x9a7eu);
                vec3 d = direct_irradiance(x, ng, n, frame_bounces() > 0u, seed);
                if (all_finite(d)) {
                    e += d;
                } else {
                    atomicAdd(stats[STAT_SANITIZED], 1u);
                }
            }
            color = s.emission + s.albedo / 3.14159265358979 * e;
        }
    }
#ifdef UV_ATLAS
    else {
        seam_mask[p] = 0u;
    }
#endif
    image[p] = vec4(color, 1.0);
    COUNT_RAYS();
}
