// What a physical texel holds: slot + local texel → virtual texel → (object, level, quad, texel)
// → Htex chart point → world position and normal. Shared by shade and spatial.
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
    vec3 normal;
};

// The surface point at the centre of texel (i, j) of quad e at `level` of g_obj.
void texel_surface(uint level, uint e, uvec2 ij, inout TexelPoint tp) {
    uint r = htex_level_resolution(g_obj.quad_log2, level);
    vec2 xy = (vec2(ij) + 0.5) / float(r);
    htex_quad_to_halfedge(e, xy, tp.h, tp.uv);
    tp.position = (g_obj.to_world * vec4(htex_position(tp.h, tp.uv), 1.0)).xyz;
    tp.normal = obj_face_normal(tp.h / 3u);
}

// Decodes virtual texel t; sets g_obj. valid = false for padding and texels outside any quad.
TexelPoint decode_texel(uvec2 t) {
    TexelPoint tp;
    tp.valid = false;
    tp.virtual_texel = t;
    uint spr = pc.extent / 8u;
    uvec2 s = t / 8u;
    uint owner = shadel_owner[s.y * spr + s.x];
    if (owner == VT_INVALID) return tp;
    tp.object = owner >> 4;
    tp.level = owner & 15u;
    g_obj = objects[tp.object];
    uint r = htex_level_resolution(g_obj.quad_log2, tp.level);
    uvec2 d = t - obj_level_origin(tp.level);
    uint quad = (d.y / r) * g_obj.cols + d.x / r;
    if (d.x >= g_obj.cols * r || quad >= g_obj.edge_count) return tp;
    texel_surface(tp.level, quad, d % r, tp);
    tp.valid = true;
    return tp;
}

// Virtual texel of slot `slot`'s local texel l through a slot-list entry.
uvec2 slot_texel(uint entry, uvec2 l) {
    uint g = entry >> 6, bit = entry & 63u;
    uint gpr = pc.extent / 64u;
    uvec2 s = uvec2((g % gpr) * 8u + bit % 8u, (g / gpr) * 8u + bit / 8u);
    return s * 8u + l;
}
#endif
