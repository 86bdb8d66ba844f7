#version 460
// Test kernel: evaluates every htex.glsl function at random queries, for comparison with the
// Rust implementation (tests/htex_gpu.rs).
#extension GL_GOOGLE_include_directive : require

layout(local_size_x = 64) in;

layout(set = 0, binding = 0, std430) readonly buffer Vert { uint he_vert[]; };
layout(set = 0, binding = 1, std430) readonly buffer Twin { uint he_twin[]; };
layout(set = 0, binding = 2, std430) readonly buffer Edge { uint he_edge[]; };
layout(set = 0, binding = 3, std430) readonly buffer Owner { uint edge_owner[]; };
layout(set = 0, binding = 4, std430) readonly buffer Pos { vec4 positions[]; };
layout(set = 0, binding = 5, std430) readonly buffer Texels { vec4 texels[]; };
// Per query: (source face, packed corner slots, level, lod bits) and (b0, b1, b2, 0).
layout(set = 0, binding = 6, std430) readonly buffer Queries { uvec4 q_face[]; };
layout(set = 0, binding = 7, std430) readonly buffer QueryBary { vec4 q_bary[]; };
// Per query, 8 vec4: (h, e, the stochastic tap's e, i | j << 16 at u = delta.z) bits, (u, v, x, y), position, bilinear, trilinear,
// round-trip weights, quad→halfedge (h bits, u, v, 0), walk end (h bits, u, v, boundary), texel
// step of floor(5 · delta.xy) texels from the query's texel at its level (ok, quad, i, j bits).
layout(set = 0, binding = 8, std430) writeonly buffer Out { vec4 outv[]; };
layout(set = 0, binding = 9, std430) readonly buffer Deltas { vec4 q_delta[]; };
layout(set = 0, binding = 10, std430) readonly buffer EdgeCos { float edge_cos[]; };

layout(push_constant) uniform Push {
    uvec4 origin[4];     // level origins (xy) for up to 8 levels, two per uvec4
    uint query_count;
    uint quad_log2;
    uint levels;
    uint cols;
    uint extent;
    float crease_cos;
} pc;

uvec2 level_origin(uint l) {
    uvec4 o = pc.origin[l / 2u];
    return (l % 2u == 0u) ? o.xy : o.zw;
}

vec4 fetch_texel(uint l, uint e, uint i, uint j) {
    uint r = 1u << max(int(pc.quad_log2) - int(l), 1);
    uvec2 a = level_origin(l) + uvec2((e % pc.cols) * r + i, (e / pc.cols) * r + j);
    return texels[a.y * pc.extent + a.x];
}

#define HTEX_VERT(h) he_vert[h]
#define HTEX_TWIN(h) he_twin[h]
#define HTEX_EDGE(h) he_edge[h]
#define HTEX_EDGE_OWNER(e) edge_owner[e]
#define HTEX_EDGE_COS(e) edge_cos[e]
#define HTEX_POSITION(v) positions[v].xyz
#define HTEX_TEXEL(l, e, i, j) fetch_texel(l, e, i, j)
#define HTEX_CREASE_COS pc.crease_cos
#include "htex.glsl"

void main() {
    uint q = gl_GlobalInvocationID.x;
    if (q >= pc.query_count) return;
    uvec4 qf = q_face[q];
    uint f = qf.x;
    uvec3 corner = uvec3(qf.y & 3u, (qf.y >> 2) & 3u, (qf.y >> 4) & 3u);
    uint level = qf.z;
    float lod = uintBitsToFloat(qf.w);
    vec3 b = q_bary[q].xyz;

    uint h;
    vec2 uv;
    htex_triangle_to_halfedge(f, corner, b, h, uv);
    uint e;
    vec2 xy;
    htex_halfedge_to_quad(h, uv, e, xy);
    uint h2;
    vec2 uv2;
    htex_quad_to_halfedge(e, xy, h2, uv2);

    uint o = 9u * q;
    uint ne;
    uvec2 nij;
    bool near = htex_stochastic_tap(pc.quad_log2, level, h, uv, q_delta[q].z, ne, nij);
    outv[o + 0u] = vec4(uintBitsToFloat(h), uintBitsToFloat(e), uintBitsToFloat(near ? ne : 0xffffffffu), uintBitsToFloat(nij.x | nij.y << 16));
    outv[o + 1u] = vec4(uv, xy);
    outv[o + 2u] = vec4(htex_position(h, uv), 0.0);
    outv[o + 3u] = htex_filter_bilinear(pc.quad_log2, level, h, uv);
    outv[o + 4u] = htex_filter_trilinear(pc.quad_log2, pc.levels, h, uv, lod);
    outv[o + 5u] = vec4(htex_halfedge_to_face_weights(h, uv), 0.0);
    outv[o + 6u] = vec4(uintBitsToFloat(h2), uv2, 0.0);
    uint hw = h;
    vec2 uvw = uv;
    bool stopped = htex_walk(hw, uvw, q_delta[q].xy);
    outv[o + 7u] = vec4(uintBitsToFloat(hw), uvw, stopped ? 1.0 : 0.0);
    uint r = htex_level_resolution(pc.quad_log2, level);
    uvec2 ij = uvec2(clamp(xy * float(r), vec2(0.0), vec2(float(r) - 1.0)));
    uint se;
    uvec2 sij;
    bool sok = htex_texel_step(r, e, ij, ivec2(floor(5.0 * q_delta[q].xy)), se, sij);
    outv[o + 8u] = uintBitsToFloat(uvec4(sok ? 1u : 0u, se, sij));
}
