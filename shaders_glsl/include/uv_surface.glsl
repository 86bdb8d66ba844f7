// os-uv: shading in each object's UV atlas (set 2 with UV_ATLAS). Texel addressing and surface
// points (the counterpart of texel.glsl), the pixel's mip level from ray differentials, the
// bilinear taps prez marks and gather reads, the persistent layer's co-located texel and spatial
// neighbours at random offsets in UV. Twins: `shadel_engine::os_uv`, `shadel_uv::charts`.
#ifndef SHADEL_UV_SURFACE_GLSL
#define SHADEL_UV_SURFACE_GLSL

#include "closest_point.glsl"

const uint UV_EMPTY = 0xffffffffu;
const uint UV_GUTTER = 0x80000000u;

// The atlas of g_obj (set together with it).
UvObjectInfo g_uv;

void uv_bind(uint object) {
    obj_bind(object);
    g_uv = uv_objects[object];
}

uvec2 uv_level_size(uint level) {
    uint d = 1u << level;
    return max((g_uv.size.xy + d - 1u) / d, uvec2(1u));
}

// Surface-table entry of texel d of `level` (UV_EMPTY outside the level).
uint uv_entry(uint level, ivec2 d) {
    uvec2 s = uv_level_size(level);
    if (any(lessThan(d, ivec2(0))) || any(greaterThanEqual(uvec2(d), s))) return UV_EMPTY;
    uvec4 o = g_uv.table_offset[level / 4u];
    return uv_surface(o[level % 4u] + uint(d.y) * s.x + uint(d.x));
}

vec2 uv_corner(uint tri, uint k) {
    return uv_corners[3u * (g_obj.tri_offset + tri) + k];
}

// Level-0 texel coordinates of render triangle `tri` at barycentrics (1 − b1 − b2, b1, b2).
vec2 uv_at(uint tri, vec2 bary) {
    vec2 c0 = uv_corner(tri, 0u);
    return c0 + bary.x * (uv_corner(tri, 1u) - c0) + bary.y * (uv_corner(tri, 2u) - c0);
}

vec3 uv_object_vertex(uint tri, uint k) {
    return render_positions[g_obj.rvertex_offset + render_indices[3u * (g_obj.tri_offset + tri) + k]].xyz;
}

#ifndef UV_NO_TEXELS
struct TexelPoint {
    bool valid;
    uvec2 virtual_texel;
    uint object;
    uint level;
    uvec2 texel;           // within the level
    vec3 position;
    vec3 normal;           // shading normal (world, unit)
    vec3 geometric;        // the triangle's normal: ray offsets, the horizon
};

// The surface point of texel d of `level` with surface-table entry `entry` of g_obj: the point
// of its triangle nearest to the texel centre in UV, and the triangle's front normal.
void uv_texel_surface(uint level, uvec2 d, uint entry, inout TexelPoint tp) {
    uint tri = entry & ~UV_GUTTER;
    vec2 centre = (vec2(d) + 0.5) * float(1u << level);
    vec2 b = uv_closest_barycentric(uv_corner(tri, 0u), uv_corner(tri, 1u), uv_corner(tri, 2u), centre);
    vec3 pa = uv_object_vertex(tri, 0u), pb = uv_object_vertex(tri, 1u), pc_ = uv_object_vertex(tri, 2u);
    tp.position = (g_obj.to_world * vec4(pa + b.x * (pb - pa) + b.y * (pc_ - pa), 1.0)).xyz;
    vec3 n = mat3(g_obj.normal_to_world) * cross(pb - pa, pc_ - pa);
    float l = length(n);
    tp.geometric = l > 0.0 ? n / l : vec3(0.0, 1.0, 0.0);
    tp.normal = obj_shading_normal(tri, b, tp.geometric);
    tp.level = level;
    tp.texel = d;
}

// Decodes virtual texel t; binds its object. valid = false outside any level and for empty texels.
TexelPoint decode_texel(uvec2 t) {
    TexelPoint tp;
    tp.valid = false;
    tp.virtual_texel = t;
    uint owner = shadel_owner[vt_shadel_index(t, pc.extent)];
    if (owner == VT_INVALID) return tp;
    tp.object = owner >> 4;
    tp.level = owner & 15u;
    uv_bind(tp.object);
    ivec2 d = ivec2(t - obj_level_origin(tp.level));
    uint entry = uv_entry(tp.level, d);
    if (entry == UV_EMPTY) return tp;
    uv_texel_surface(tp.level, uvec2(d), entry, tp);
    tp.valid = true;
    return tp;
}

// The persistent layer's texel under tp's centre (the coarsest level of its object).
bool persistent_texel(TexelPoint tp, out uvec2 tc, out TexelPoint q) {
    uint lc = g_obj.levels - 1u;
    vec2 centre = (vec2(tp.texel) + 0.5) * float(1u << tp.level);
    uvec2 size = uv_level_size(lc);
    ivec2 dc = ivec2(min(uvec2(centre / float(1u << lc)), size - 1u));
    uint entry = uv_entry(lc, dc);
    if (entry == UV_EMPTY) return false;
    tc = obj_level_origin(lc) + uvec2(dc);
    uv_texel_surface(lc, uvec2(dc), entry, q);
    return true;
}

// A spatial neighbour of tp: a random offset of up to the spatial radius (texels of tp's level)
// in UV, clamped to the level; its surface point from the table, wherever the atlas put it.
bool spatial_neighbour(TexelPoint tp, inout uint seed, out uvec2 tq, out TexelPoint qp) {
    float a = 6.28318530717958647 * rng_next(seed);
    float radius = float(frame_spatial_radius()) * sqrt(rng_next(seed));
    uv_bind(tp.object);
    vec2 size = vec2(uv_level_size(tp.level));
    vec2 q = clamp(vec2(tp.texel) + 0.5 + radius * vec2(cos(a), sin(a)), vec2(0.0), size - 1.0);
    ivec2 dq = ivec2(q);
    uint entry = uv_entry(tp.level, dq);
    if (entry == UV_EMPTY) return false;
    tq = obj_level_origin(tp.level) + uvec2(dq);
    uv_texel_surface(tp.level, uvec2(dq), entry, qp);
    return true;
}
#endif

// The bilinear taps of level-0 texel position p0 at `level`: texel, weight (> 0), surface entry.
// Taps outside the level or on empty texels are left out; `seam` is set when the footprint
// touches anything but chart texels of `chart` (gutter, empty, outside, another chart).
uint uv_bilinear_taps(uint level, vec2 p0, uint chart, out ivec2 texel[4], out float weight[4], inout bool seam) {
    vec2 p = p0 / float(1u << level) - 0.5;
    vec2 base = floor(p);
    vec2 f = p - base;
    uint n = 0u;
    for (uint k = 0u; k < 4u; ++k) {
        uint dx = k & 1u, dy = k >> 1;
        float w = (dx == 1u ? f.x : 1.0 - f.x) * (dy == 1u ? f.y : 1.0 - f.y);
        if (!(w > 0.0)) continue;
        ivec2 d = ivec2(base) + ivec2(dx, dy);
        uint e = uv_entry(level, d);
        if (e == UV_EMPTY) {
            seam = true;
            continue;
        }
        if ((e & UV_GUTTER) != 0u || uv_chart[g_obj.tri_offset + (e & ~UV_GUTTER)] != chart) seam = true;
        texel[n] = d;
        weight[n] = w;
        n += 1u;
    }
    return n;
}

// Mip level of a pixel hitting render triangle `tri` (world corners a, b, c) at `hit` from eye
// `o`: the footprint of the rays through the pixel's neighbours (`d1`, `d2`) on the triangle's
// plane, in barycentrics by least squares, mapped to level-0 texels by the triangle's UVs;
// max(major / max_anisotropy, minor), log2. Twin: `os_uv::pixel_lod`.
float uv_pixel_lod(uint tri, vec3 a, vec3 b, vec3 c, vec3 hit, vec3 o, vec3 d1, vec3 d2, float max_anisotropy) {
    vec3 e1 = b - a, e2 = c - a;
    vec3 n = cross(e1, e2);
    float g11 = dot(e1, e1), g12 = dot(e1, e2), g22 = dot(e2, e2);
    float det = g11 * g22 - g12 * g12;
    vec2 c0 = uv_corner(tri, 0u);
    vec2 t1 = uv_corner(tri, 1u) - c0, t2 = uv_corner(tri, 2u) - c0;
    float major = 0.0, minor = 1e38;
    for (int k = 0; k < 2; ++k) {
        vec3 d = k == 0 ? d1 : d2;
        float dn = dot(d, n);
        if (abs(dn) < 1e-30) return float(g_obj.levels);
        vec3 dp = o + d * (dot(hit - o, n) / dn) - hit;
        vec2 r = vec2(dot(e1, dp), dot(e2, dp));
        vec2 db = det > 0.0 ? vec2(g22 * r.x - g12 * r.y, g11 * r.y - g12 * r.x) / det : vec2(1e30);
        float l = length(db.x * t1 + db.y * t2);
        major = max(major, l);
        minor = min(minor, l);
    }
    float texels = max(major / max(max_anisotropy, 1.0), minor);
    return (isnan(texels) || texels > 1e30) ? float(g_obj.levels) : log2(max(texels, 1e-8));
}

#endif
