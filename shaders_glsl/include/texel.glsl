// What a physical texel holds: slot + local texel → virtual texel → (object, level, quad, texel)
// → Htex chart point → world position and normal; the persistent layer's co-located texel and
// spatial neighbours. Shared by shade and spatial (os-uv's counterpart: uv_surface.glsl).
#ifndef SHADEL_TEXEL_GLSL
#define SHADEL_TEXEL_GLSL

struct TexelPoint {
    bool valid;
    uvec2 virtual_texel;
    uint object;
    uint level;
    uint h;
    vec2 uv;
    vec3 position;
    vec3 normal;           // shading normal (world, unit)
    vec3 geometric;        // the face's normal: ray offsets, the horizon
};

// The surface point at the centre of texel (i, j) of quad e at `level` of g_obj.
void texel_surface(uint level, uint e, uvec2 ij, inout TexelPoint tp) {
    uint r = htex_level_resolution(g_obj.quad_log2, level);
    vec2 xy = (vec2(ij) + 0.5) / float(r);
    htex_quad_to_halfedge(e, xy, tp.h, tp.uv);
    tp.position = (g_obj.to_world * vec4(htex_position(tp.h, tp.uv), 1.0)).xyz;
    tp.geometric = obj_face_normal(tp.h / 3u);
    tp.normal = obj_htex_shading_normal(tp.h, tp.uv, tp.geometric);
}

// Where virtual texel t lies: its object (bound to g_obj), level, quad and texel in the quad.
// False for padding and texels outside any quad.
bool texel_quad(uvec2 t, out uint object, out uint level, out uint quad, out uvec2 ij) {
    uint owner = shadel_owner[vt_shadel_index(t, pc.extent)];
    object = owner >> 4;
    level = owner & 15u;
    quad = 0u;
    ij = uvec2(0u);
    if (owner == VT_INVALID) return false;
    obj_bind(object);
    uint r = htex_level_resolution(g_obj.quad_log2, level);
    uvec2 d = t - obj_level_origin(level);
    quad = (d.y / r) * g_obj.cols + d.x / r;
    ij = d % r;
    return d.x < g_obj.cols * r && quad < g_obj.edge_count;
}

// Decodes virtual texel t; sets g_obj. valid = false for padding and texels outside any quad.
TexelPoint decode_texel(uvec2 t) {
    TexelPoint tp;
    tp.virtual_texel = t;
    uint quad;
    uvec2 ij;
    tp.valid = texel_quad(t, tp.object, tp.level, quad, ij);
    if (tp.valid) texel_surface(tp.level, quad, ij, tp);
    return tp;
}

// One level of g_obj as texel_step needs it: where it starts in the virtual texture and its
// quads' resolution (read once per texel, not per step: each read is a gather per lane on a CPU
// driver).
struct TexelLevel {
    uvec2 origin;
    uint r;
};

TexelLevel texel_level(uint level) {
    return TexelLevel(obj_level_origin(level), htex_level_resolution(g_obj.quad_log2, level));
}

// The virtual texel of texel ij of quad e at level `l`.
uvec2 texel_address(TexelLevel l, uint e, uvec2 ij) {
    return htex_texel_address(l.origin, g_obj.cols, l.r, e, ij.x, ij.y);
}

// The virtual texel of g_obj at level `l` that texel ij of quad e reaches when stepping `offset`
// texels across its quad, through the chart transitions where the step leaves the quad
// (htex_texel_step), so neighbours lie on the surface whatever the quad (no seams). False where
// the step leaves the mesh across a boundary edge.
bool texel_step(TexelLevel l, uint e, uvec2 ij, ivec2 offset, out uvec2 tq) {
    uint eq;
    uvec2 iq;
    bool ok = htex_texel_step(l.r, e, ij, offset, eq, iq);
    tq = texel_address(l, eq, iq);
    return ok;
}

// The persistent layer's texel co-located with tp (the coarsest level of its object): its
// virtual texel and surface point. Shade's fallback where tp has no history.
bool persistent_texel(TexelPoint tp, out uvec2 tc, out TexelPoint q) {
    uint lc = g_obj.levels - 1u;
    uint e;
    vec2 xy;
    htex_halfedge_to_quad(tp.h, tp.uv, e, xy);
    uint rc = htex_level_resolution(g_obj.quad_log2, lc);
    uvec2 ij = uvec2(clamp(xy * float(rc), vec2(0.0), vec2(float(rc) - 1.0)));
    tc = obj_texel_address(lc, e, ij.x, ij.y);
    texel_surface(lc, e, ij, q);
    return true;
}

// A spatial neighbour of tp: a random walk of up to the spatial radius (texels of tp's level)
// across Htex charts, so neighbours lie on the surface whatever the quad (no seams). g_obj must
// be tp's object (decode_texel set it; spatial reuse traces no path that would move it): loading
// the object again per neighbour is a 240-byte gather per lane on a CPU driver.
bool spatial_neighbour(TexelPoint tp, inout uint seed, out uvec2 tq, out TexelPoint qp) {
    uint r_level = htex_level_resolution(g_obj.quad_log2, tp.level);
    float a = 6.28318530717958647 * rng_next(seed);
    float radius = float(frame_spatial_radius()) * sqrt(rng_next(seed)) / float(r_level);
    uint h = tp.h;
    vec2 uv = tp.uv;
    htex_walk(h, uv, radius * vec2(cos(a), sin(a)));
    uint e;
    vec2 xy;
    htex_halfedge_to_quad(h, uv, e, xy);
    uvec2 ij = uvec2(clamp(xy * float(r_level), vec2(0.0), vec2(float(r_level) - 1.0)));
    tq = obj_texel_address(tp.level, e, ij.x, ij.y);
    texel_surface(tp.level, e, ij, qp);
    return true;
}
#endif
