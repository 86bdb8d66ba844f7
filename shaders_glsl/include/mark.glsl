// Footprint marking: sets the occupancy bit of every shadel the seamless filter will read at
// (h, uv) with `lod` — the quads of h, next(h), prev(h) on both trilinear levels — skipping the
// atomic when the bit is already set. Twin: `virtual_texture::footprint`.
#ifndef SHADEL_MARK_GLSL
#define SHADEL_MARK_GLSL

void mark_texel(uvec2 t) {
    uvec2 gb = vt_locate(t, pc.extent);
    uint word = 2u * gb.x + (gb.y >> 5);
    uint bit = 1u << (gb.y & 31u);
    if ((occupancy[word] & bit) == 0u) atomicOr(occupancy[word], bit);
}

void mark_quad(uint level, uint r, uint e, vec2 xy) {
    vec2 s = xy * float(r) - 0.5;
    vec2 base = floor(s);
    vec2 f = s - base;
    int i0 = int(base.x), j0 = int(base.y);
    for (int dj = 0; dj < 2; ++dj) {
        int j = j0 + dj;
        float wy = dj == 0 ? 1.0 - f.y : f.y;
        if (j < 0 || j >= int(r) || wy <= 0.0) continue;
        for (int di = 0; di < 2; ++di) {
            int i = i0 + di;
            float w = (di == 0 ? 1.0 - f.x : f.x) * wy;
            if (i < 0 || i >= int(r) || w <= 0.0) continue;
            mark_texel(obj_texel_address(level, e, uint(i), uint(j)));
        }
    }
}

void mark_footprint(uint h, vec2 uv, float lod) {
    uint l0, l1;
    vt_filter_levels(lod, g_obj.levels, l0, l1);
    for (uint k = 0u; k < 2u; ++k) {
        uint level = k == 0u ? l0 : l1;
        if (level == VT_INVALID) break;
        uint r = htex_level_resolution(g_obj.quad_log2, level);
        uint e;
        vec2 xy;
        htex_halfedge_to_quad(h, uv, e, xy);
        mark_quad(level, r, e, xy);
        htex_halfedge_to_quad(htex_next(h), htex_to_next(uv), e, xy);
        mark_quad(level, r, e, xy);
        htex_halfedge_to_quad(htex_prev(h), htex_to_prev(uv), e, xy);
        mark_quad(level, r, e, xy);
    }
}
#endif
