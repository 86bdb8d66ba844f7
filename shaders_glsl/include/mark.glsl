// Footprint marking: every texel the seamless filter will read at (h, uv) with `lod` — the quads
// of h, next(h), prev(h) on both trilinear levels, only the face's own half across a crease —
// gets its bit in the footprint mask and its shadel's bit in the occupancy, skipping the atomic
// when the bit is already set; where the pixel's level is past the coarsest
// (`htex_coarse_one_tap`, with FLAG_COARSE_STOCHASTIC), only the one texel its stochastic filter
// draws. Twins: `virtual_texture::footprint`, `footprint_texels`.
#ifndef SHADEL_MARK_GLSL
#define SHADEL_MARK_GLSL

// The texel's bit in its shadel's footprint mask (two words per virtual shadel, group-major as
// the occupancy: allocate moves them into the slots' texel masks and zeroes them again), and the
// shadel's occupancy bit, set by the one invocation that sees the mask word leave zero.
void mark_texel(uvec2 t) {
    uvec2 gb = vt_locate(t, pc.extent);
    uint local = (t.y % 8u) * 8u + t.x % 8u;
    uint word = 2u * (gb.x * 64u + gb.y) + (local >> 5);
    uint bit = 1u << (local & 31u);
    if ((footprint_mask[word] & bit) != 0u) return;
    if (atomicOr(footprint_mask[word], bit) == 0u) atomicOr(occupancy[2u * gb.x + (gb.y >> 5)], 1u << (gb.y & 31u));
}

#ifdef UV_ATLAS
// os-uv: the bilinear taps of both trilinear levels in g_obj's atlas (twin: `os_uv::footprint`).
void uv_mark_footprint(uint tri, vec2 bary, float lod) {
    uint l0, l1;
    vt_filter_levels(lod, g_obj.levels, l0, l1);
    vec2 p0 = uv_at(tri, bary);
    uint chart = uv_chart[g_obj.tri_offset + tri];
    for (uint k = 0u; k < 2u; ++k) {
        uint level = k == 0u ? l0 : l1;
        if (level == VT_INVALID) break;
        ivec2 texel[4];
        float weight[4];
        bool seam = false;
        uint n = uv_bilinear_taps(level, p0, chart, texel, weight, seam);
        for (uint i = 0u; i < n; ++i) mark_texel(obj_level_origin(level) + uvec2(texel[i]));
    }
}
#else
uint mark_quad(uvec2 origin, uint r, uint e, vec2 xy, uint half_) {
    HtexTaps q = htex_quad_taps(r, xy, half_);
    uvec2 quad = htex_texel_address(origin, g_obj.cols, r, e, 0u, 0u);
    uint n = 0u;
    for (uint k = 0u; k < 4u; ++k) {
        if (htex_tap_weight(q, k) <= 0.0) continue;
        mark_texel(quad + htex_tap_texel(q, k));
        n += 1u;
    }
    return n;
}

void mark_footprint(uint h, vec2 uv, float lod, uvec2 pixel) {
    if (frame_coarse_stochastic() && htex_coarse_one_tap(g_obj.levels, lod)) {
        uint lc = g_obj.levels - 1u, e;
        uvec2 ij;
        if (htex_stochastic_tap(g_obj.quad_log2, lc, h, uv, frame_pixel_random(pixel), e, ij)) {
            mark_texel(obj_texel_address(lc, e, ij.x, ij.y));
        }
        return;
    }
    uint l0, l1;
    vt_filter_levels(lod, g_obj.levels, l0, l1);
    for (uint k = 0u; k < 2u; ++k) {
        uint level = k == 0u ? l0 : l1;
        if (level == VT_INVALID) break;
        uint r = htex_level_resolution(g_obj.quad_log2, level);
        uvec2 origin = obj_level_origin(level);
        // As the filter: both halves where the face's own have no tap (a point on a crease).
        uint taps = 0u;
        for (uint pass_ = 0u; pass_ < 2u && taps == 0u; ++pass_) {
            for (uint c = 0u; c < 3u; ++c) {
                if (!htex_chart_reaches(r, uv, c)) continue;
                uint e, half_;
                vec2 xy;
                htex_chart(h, uv, c, e, xy, half_);
                taps += mark_quad(origin, r, e, xy, pass_ == 0u ? half_ : HTEX_HALF_BOTH);
            }
        }
    }
}
#endif
#endif
