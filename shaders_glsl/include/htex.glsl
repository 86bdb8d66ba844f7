// Htex coordinates and the seamless filter: the GLSL twin of `shadel_htex::{chart, texture}`.
//
// The including shader defines how topology and texels are read:
//   HTEX_VERT(h)             origin vertex of halfedge h           (uint)
//   HTEX_TWIN(h)             twin of h, or HTEX_NONE               (uint)
//   HTEX_EDGE(h)             edge of h                             (uint)
//   HTEX_EDGE_OWNER(e)       larger-id halfedge of edge e          (uint)
//   HTEX_IS_OWNER(h)         optional: whether h owns its edge     (bool; else from the two above)
//   HTEX_POSITION(v)         object-space position of vertex v     (vec3)
//   HTEX_EDGE_COS(e)         cosine between edge e's face normals  (float; 1 on a boundary)
//   HTEX_TEXEL(l, e, i, j)   texel (i, j) of quad e at level l     (vec4)
//   HTEX_CREASE_COS          cosine of the crease angle            (float; −1: no creases)
#ifndef SHADEL_HTEX_GLSL
#define SHADEL_HTEX_GLSL

const uint HTEX_NONE = 0xffffffffu;

uint htex_next(uint h) { return 3u * (h / 3u) + (h + 1u) % 3u; }
uint htex_prev(uint h) { return 3u * (h / 3u) + (h + 2u) % 3u; }

vec2 htex_to_next(vec2 uv) { return vec2(uv.y, -uv.x); }
vec2 htex_to_prev(vec2 uv) { return vec2(-uv.y, uv.x); }
vec2 htex_to_twin(vec2 uv) { return vec2(1.0) - uv; }

#ifndef HTEX_IS_OWNER
#define HTEX_IS_OWNER(h) (HTEX_EDGE_OWNER(HTEX_EDGE(h)) == (h))
#endif
bool htex_is_owner(uint h) { return HTEX_IS_OWNER(h); }

// (h, uv) → (edge, xy): the owner keeps (u, v), the other halfedge gets (1 − u, 1 − v).
void htex_halfedge_to_quad(uint h, vec2 uv, out uint e, out vec2 xy) {
    e = HTEX_EDGE(h);
    xy = htex_is_owner(h) ? uv : htex_to_twin(uv);
}

// (edge, xy) → (h, uv); a boundary edge's missing half mirrors across the diagonal.
void htex_quad_to_halfedge(uint e, vec2 xy, out uint h, out vec2 uv) {
    h = HTEX_EDGE_OWNER(e);
    uv = xy;
    if (xy.x + xy.y <= 1.0) return;
    uint t = HTEX_TWIN(h);
    if (t == HTEX_NONE) {
        uv = vec2(1.0 - xy.y, 1.0 - xy.x);
    } else {
        h = t;
        uv = htex_to_twin(xy);
    }
}

vec3 htex_centroid(uint f) {
    return (HTEX_POSITION(HTEX_VERT(3u * f)) + HTEX_POSITION(HTEX_VERT(3u * f + 1u)) + HTEX_POSITION(HTEX_VERT(3u * f + 2u))) / 3.0;
}

vec3 htex_position(uint h, vec2 uv) {
    vec3 c = htex_centroid(h / 3u);
    vec3 a = HTEX_POSITION(HTEX_VERT(h));
    vec3 b = HTEX_POSITION(HTEX_VERT(htex_next(h)));
    return c + uv.x * (a - c) + uv.y * (b - c);
}

// Triangle (face f, corner k starts at halfedge slot corner[k]) at barycentrics b → (h, uv).
void htex_triangle_to_halfedge(uint f, uvec3 corner, vec3 b, out uint h, out vec2 uv) {
    vec3 w;
    w[corner.x] = b.x;
    w[corner.y] = b.y;
    w[corner.z] = b.z;
    uint m = (w.x <= w.y && w.x <= w.z) ? 0u : ((w.y <= w.z) ? 1u : 2u);
    uint a = (m + 1u) % 3u, c = (m + 2u) % 3u;
    h = 3u * f + a;
    uv = vec2(w[a] - w[m], w[c] - w[m]);
}

// Barycentrics of (h, uv) per halfedge slot of its face.
vec3 htex_halfedge_to_face_weights(uint h, vec2 uv) {
    uint slot = h % 3u;
    float w_min = (1.0 - uv.x - uv.y) / 3.0;
    vec3 w = vec3(w_min);
    w[slot] += uv.x;
    w[(slot + 1u) % 3u] += uv.y;
    return w;
}

uint htex_level_resolution(uint base_log2, uint level) {
    return 1u << max(int(base_log2) - int(level), 1);
}

// Which texels of a quad a chart reads (`htex::texture::QuadHalf`): all of them, or on a crease
// edge only its own face's half — the owner's x + y ≤ 1 (the diagonal's texels are shaded on the
// owner's face), the twin's x + y > 1 — so the filter never blends across a sharp edge.
const uint HTEX_HALF_BOTH = 0u;
const uint HTEX_HALF_OWNER = 1u;
const uint HTEX_HALF_TWIN = 2u;

// An interior edge whose faces' normals differ by more than the crease angle (object space):
// HTEX_EDGE_COS is the cosine between them, 1 on a boundary (its missing half mirrors the
// present one), tabled per edge at upload (twin: `htex::texture::edge_cos`).
bool htex_is_crease_edge(uint e) {
    // −1 (180°): no edge is a crease (an exactly folded pair's cosine may round below −1).
    if (HTEX_CREASE_COS <= -1.0) return false;
    return HTEX_EDGE_COS(e) < HTEX_CREASE_COS;
}

// Chart k of h's face — 0: h, 1: next(h), 2: prev(h) — at (h, uv): its quad e, the point xy in
// the quad, and the half the filter's first pass reads there. One function for the three so the
// halfedge's edge word is read once (a CPU driver pays per read, lane by lane); it does not
// call htex_halfedge_to_quad, whose owner test would be a second read of the same word
// (lavapipe does not merge them: prez 2.5 → 2.9 ms on the Cornell box at 128²).
void htex_chart(uint h, vec2 uv, uint k, out uint e, out vec2 xy, out uint half_) {
    uint hk = k == 0u ? h : (k == 1u ? htex_next(h) : htex_prev(h));
    vec2 uk = k == 0u ? uv : (k == 1u ? htex_to_next(uv) : htex_to_prev(uv));
    e = HTEX_EDGE(hk);
    bool owner = htex_is_owner(hk);
    xy = owner ? uk : htex_to_twin(uk);
    half_ = !htex_is_crease_edge(e) ? HTEX_HALF_BOTH : (owner ? HTEX_HALF_OWNER : HTEX_HALF_TWIN);
}

// Whether chart k at (h, uv) can hold a tap on a level of resolution r: next(h)'s quad only
// within half a texel of the edge it shares with h's (uv.x < 0.5 / r), prev(h)'s likewise
// (uv.y < 0.5 / r), h's own always. Exact (a skipped chart has no tap, in either half or
// orientation); it spares most points the other two charts' topology reads and taps.
bool htex_chart_reaches(uint r, vec2 uv, uint k) {
    return k == 0u || (k == 1u ? uv.x : uv.y) * float(r) < 0.5;
}

bool htex_in_half(uint r, uint half_, int i, int j) {
    return half_ == HTEX_HALF_BOTH || ((i + j <= int(r) - 1) == (half_ == HTEX_HALF_OWNER));
}

// The bilinear neighbourhood of xy on an r×r quad: tap k (0..3, the filter's order) is texel
// htex_tap_texel(q, k) with weight htex_tap_weight(q, k), 0 where the tap is off the quad, has
// no weight or lies outside `half_`. Shared by the filter, the stochastic tap and prez's
// marking. No arrays: with k a constant (the callers' loops unroll) a CPU driver keeps
// everything in registers instead of on a per-invocation stack.
struct HtexTaps {
    ivec2 base;  // texel of tap 0
    vec2 f;      // bilinear fraction towards tap 3
    uint r;
    uint half_;
};

HtexTaps htex_quad_taps(uint r, vec2 xy, uint half_) {
    vec2 s = xy * float(r) - 0.5;
    vec2 base = floor(s);
    return HtexTaps(ivec2(base), s - base, r, half_);
}

uvec2 htex_tap_texel(HtexTaps q, uint k) {
    return uvec2(q.base + ivec2(k & 1u, k >> 1));
}

float htex_tap_weight(HtexTaps q, uint k) {
    int i = q.base.x + int(k & 1u), j = q.base.y + int(k >> 1);
    float wy = (k >> 1) == 0u ? 1.0 - q.f.y : q.f.y;
    float wt = ((k & 1u) == 0u ? 1.0 - q.f.x : q.f.x) * wy;
    bool inside = i >= 0 && i < int(q.r) && j >= 0 && j < int(q.r) && wy > 0.0 && wt > 0.0;
    return inside && htex_in_half(q.r, q.half_, i, j) ? wt : 0.0;
}

// Bilinear weights of quad e at xy, restricted to its own texels in `half_`.
void htex_accumulate_quad(uint level, uint r, uint e, vec2 xy, uint half_, inout vec4 sum, inout float wsum) {
    HtexTaps q = htex_quad_taps(r, xy, half_);
    for (uint k = 0u; k < 4u; ++k) {
        float w = htex_tap_weight(q, k);
        if (w <= 0.0) continue;
        uvec2 ij = htex_tap_texel(q, k);
        sum += w * HTEX_TEXEL(level, e, ij.x, ij.y);
        wsum += w;
    }
}

// The seamless bilinear filter: quads of h, next(h), prev(h), normalized by the weight sum. A
// point exactly on a crease edge (on its twin's side) can have no weight in its own half; it
// then reads both, as the smooth filter does.
vec4 htex_filter_bilinear(uint base_log2, uint level, uint h, vec2 uv) {
    uint r = htex_level_resolution(base_log2, level);
    vec4 sum = vec4(0.0);
    float wsum = 0.0;
    for (uint pass_ = 0u; pass_ < 2u && wsum == 0.0; ++pass_) {
        for (uint k = 0u; k < 3u; ++k) {
            if (!htex_chart_reaches(r, uv, k)) continue;
            uint e, half_;
            vec2 xy;
            htex_chart(h, uv, k, e, xy, half_);
            htex_accumulate_quad(level, r, e, xy, pass_ == 0u ? half_ : HTEX_HALF_BOTH, sum, wsum);
        }
    }
    return wsum > 0.0 ? sum / wsum : vec4(0.0);
}

// Whether a pixel at `lod` (after every bias) reads one texel instead of filtering: prez stores
// `levels` where the pixel's footprint spans at least one of the coarsest texels along every
// axis, so that one tap drawn by weight each frame averages to the filter over frames. Twin:
// `htex::texture::coarse_one_tap`.
bool htex_coarse_one_tap(uint levels, float lod) {
    return lod >= float(max(levels, 1u));
}

// Walks the seamless filter's taps on a level of resolution r at (h, uv) in the filter's order
// (both halves where the face's own have no tap), summing their weights: the sum is returned,
// and (e_pick, ij_pick) is left at the first tap whose running weight exceeds `target`, else at
// the last.
float htex_walk_taps(uint r, uint h, vec2 uv, float target, out uint e_pick, out uvec2 ij_pick) {
    float running = 0.0;
    bool picked = false;
    e_pick = 0u;
    ij_pick = uvec2(0u);
    for (uint pass_ = 0u; pass_ < 2u && running == 0.0; ++pass_) {
        for (uint k = 0u; k < 3u; ++k) {
            if (!htex_chart_reaches(r, uv, k)) continue;
            uint e, half_;
            vec2 xy;
            htex_chart(h, uv, k, e, xy, half_);
            HtexTaps q = htex_quad_taps(r, xy, pass_ == 0u ? half_ : HTEX_HALF_BOTH);
            for (uint t = 0u; t < 4u; ++t) {
                float w = htex_tap_weight(q, t);
                if (w <= 0.0) continue;
                running += w;
                if (!picked) {
                    e_pick = e;
                    ij_pick = htex_tap_texel(q, t);
                    picked = target < running;
                }
            }
        }
    }
    return running;
}

// Stochastic filtering: the seamless filter's tap at (h, uv) on `level` that u in [0, 1) draws
// with probability proportional to its weight (the first whose running weight exceeds
// u · Σ weight, in the filter's order), so a pixel reads one texel and its mean over frames is
// the filter's. Twin: `Taps::pick`.
bool htex_stochastic_tap(uint base_log2, uint level, uint h, vec2 uv, float u, out uint e_pick, out uvec2 ij_pick) {
    uint r = htex_level_resolution(base_log2, level);
    float total = htex_walk_taps(r, h, uv, 1e38, e_pick, ij_pick);
    if (total <= 0.0) return false;
    htex_walk_taps(r, h, uv, u * total, e_pick, ij_pick);
    return true;
}

vec4 htex_filter_trilinear(uint base_log2, uint levels, uint h, vec2 uv, float lod) {
    float maxl = float(max(levels, 1u) - 1u);
    lod = (isnan(lod) || isinf(lod)) ? 0.0 : clamp(lod, 0.0, maxl);
    uint l0 = uint(floor(lod));
    float t = lod - float(l0);
    vec4 a = htex_filter_bilinear(base_log2, l0, h, uv);
    if (t <= 0.0 || l0 + 1u >= levels) return a;
    vec4 b = htex_filter_bilinear(base_log2, l0 + 1u, h, uv);
    return a + t * (b - a);
}

// Walks from (h, uv) by delta in chart units, through the chart transitions; stops on a boundary
// edge (returns true there). Twin: `htex::walk::walk`.
bool htex_walk(inout uint h, inout vec2 uv, vec2 delta) {
    vec2 d = delta;
    for (uint crossings = 0u; crossings < 64u; ++crossings) {
        vec2 end = uv + d;
        float t_exit = 1e30;
        uint side = 3u;
        if (end.x < 0.0 && d.x < 0.0) { float t = -uv.x / d.x; if (t < t_exit) { t_exit = t; side = 0u; } }
        if (end.y < 0.0 && d.y < 0.0) { float t = -uv.y / d.y; if (t < t_exit) { t_exit = t; side = 1u; } }
        float s = d.x + d.y;
        if (end.x + end.y > 1.0 && s > 0.0) { float t = (1.0 - uv.x - uv.y) / s; if (t < t_exit) { t_exit = t; side = 2u; } }
        if (side == 3u) { uv = end; return false; }
        float t = clamp(t_exit, 0.0, 1.0);
        vec2 at = uv + t * d;
        vec2 rest = (1.0 - t) * d;
        if (side == 0u) {
            h = htex_next(h); uv = htex_to_next(vec2(0.0, at.y)); d = vec2(rest.y, -rest.x);
        } else if (side == 1u) {
            h = htex_prev(h); uv = htex_to_prev(vec2(at.x, 0.0)); d = vec2(-rest.y, rest.x);
        } else {
            uint tw = HTEX_TWIN(h);
            vec2 on_edge = vec2(at.x, 1.0 - at.x);
            if (tw == HTEX_NONE) { uv = on_edge; return true; }
            h = tw; uv = htex_to_twin(on_edge); d = -rest;
        }
    }
    uv = clamp(uv, vec2(0.0), vec2(1.0));
    return false;
}

// The texel (quad eq, texel iq) of a quad of resolution r that texel ij of quad e reaches when
// stepping `offset` texels in quad coordinates: inside the quad, that texel; past its border, the
// texel under the end of a walk from ij's centre through the chart transitions. False where the
// step leaves the mesh across a boundary edge. Twin: `htex::walk::texel_step`.
bool htex_texel_step(uint r, uint e, uvec2 ij, ivec2 offset, out uint eq, out uvec2 iq) {
    ivec2 to = ivec2(ij) + offset;
    eq = e;
    iq = uvec2(0u);
    if (all(greaterThanEqual(to, ivec2(0))) && all(lessThan(to, ivec2(int(r))))) {
        iq = uvec2(to);
        return true;
    }
    float rf = float(r);
    vec2 xy = (vec2(ij) + 0.5) / rf;
    vec2 delta = vec2(offset) / rf;
    uint h;
    vec2 uv;
    htex_quad_to_halfedge(e, xy, h, uv);
    // The quad's coordinates in h's chart: the owner's are its own, the twin's turned half a
    // turn, a boundary edge's missing half mirrored across the diagonal.
    if (h != HTEX_EDGE_OWNER(e)) {
        delta = -delta;
    } else if (xy.x + xy.y > 1.0) {
        delta = -delta.yx;
    }
    if (htex_walk(h, uv, delta)) return false;
    vec2 xq;
    htex_halfedge_to_quad(h, uv, eq, xq);
    iq = uvec2(clamp(xq * rf, vec2(0.0), vec2(rf - 1.0)));
    return true;
}

// Virtual-texture texel of texel (i, j) of quad e at a level whose rectangle starts at `origin`.
uvec2 htex_texel_address(uvec2 origin, uint cols, uint r, uint e, uint i, uint j) {
    return origin + uvec2((e % cols) * r + i, (e / cols) * r + j);
}

#endif
