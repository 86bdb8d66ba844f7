#version 460
// os-htex gather: per pixel, the seamless Htex filter (trilinear, the level prez chose plus the
// remap bias) reads shaded texels through the page table, each texel translated on its own so
// the filter crosses shadel boundaries; non-resident texels get no weight (and are counted).
// Pixel = Le + albedo / π · E on the front of a surface (and on both sides of a two-sided one,
// which then shows its front's irradiance on its back too).
#extension GL_EXT_ray_query : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "scene.glsl"
#include "vt.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, std430) readonly buffer Visibility { VisHit hits[]; };
layout(set = 0, binding = 1, std430) readonly buffer PageTable { uvec4 page_table[]; };
layout(set = 0, binding = 2, std430) readonly buffer Pool { vec4 pool[]; };
layout(set = 0, binding = 3, std430) readonly buffer FrameState { uint frame_state[]; };
layout(set = 0, binding = 4, std430) writeonly buffer Image { vec4 image[]; };
layout(set = 0, binding = 5, std430) buffer Stats { uint stats[]; };

vec4 fetch_texel(uint l, uint e, uint i, uint j);
#define HTEX_TEXEL(l, e, i, j) fetch_texel(l, e, i, j)
#include "objects.glsl"

vec4 fetch_texel(uint l, uint e, uint i, uint j) {
    uint k = VT_POOL_INDEX(page_table, obj_texel_address(l, e, i, j), pc.extent, pc.capacity);
    // w = 1 marks residency (not what shade wrote), so the filter can tell missing texels.
    return k == VT_INVALID ? vec4(0.0) : vec4(pool[k].xyz, 1.0);
}

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (any(greaterThanEqual(pixel, pc.cam.size))) return;
    uint p = pixel.y * pc.cam.size.x + pixel.x;
    VisHit v = hits[p];
    vec3 color = vec3(0.0);
    if (v.instance != NO_HIT) {
        g_obj = objects[v.instance];
        MaterialInfo m = materials[tri_material[g_obj.tri_offset + v.triangle]];
        uint h;
        vec2 uv;
        vec3 e = vec3(0.0);
        if (obj_chart_point(v.triangle, vec2(v.b1, v.b2), h, uv)) {
            vec4 f = htex_filter_trilinear(g_obj.quad_log2, g_obj.levels, h, uv, v.lod + float(frame_state[0]));
            if (f.w < 0.999) atomicAdd(stats[STAT_GATHER_MISSES], 1u);
            e = f.w > 0.0 ? f.xyz / f.w : vec3(0.0);
        }
        // Emission is one-sided along the counter-clockwise normal unless double-sided.
        uint base = 3u * (g_obj.tri_offset + v.triangle);
        vec3 a = render_positions[g_obj.rvertex_offset + render_indices[base]].xyz;
        vec3 b = render_positions[g_obj.rvertex_offset + render_indices[base + 1u]].xyz;
        vec3 c = render_positions[g_obj.rvertex_offset + render_indices[base + 2u]].xyz;
        vec3 ng = mat3(g_obj.normal_to_world) * cross(b - a, c - a);
        bool front = dot(ng, -primary_ray_dir(pc.cam, pixel)) > 0.0;
        vec2 uv0 = render_uvs[g_obj.rvertex_offset + render_indices[base]];
        vec2 uv1 = render_uvs[g_obj.rvertex_offset + render_indices[base + 1u]];
        vec2 uv2 = render_uvs[g_obj.rvertex_offset + render_indices[base + 2u]];
        vec2 tuv = uv0 * (1.0 - v.b1 - v.b2) + uv1 * v.b1 + uv2 * v.b2;
        vec3 albedo = m.base_color.xyz * sample_texture(m.textures.x, tuv);
        vec3 emission = m.emission_two_sided.xyz * sample_texture(m.textures.y, tuv);
        // One-sided surfaces neither emit nor reflect on their back (as in pt and the reference):
        // the texels hold the front side's irradiance, which must not show through from inside
        // a closed mesh.
        bool two_sided = m.emission_two_sided.w > 0.5;
        vec3 le = (front || two_sided) ? emission : vec3(0.0);
        color = le + ((front || two_sided) ? albedo / 3.14159265358979 * e : vec3(0.0));
    }
    image[p] = vec4(color, 1.0);
}
