// Engine-owned scene data: set 1 (acceleration structure, objects, render meshes, materials,
// lights, textures) for every method, set 2 (Htex topology, virtual-texture tables) for Htex
// methods. Mirrors `shadel_engine::scene_data`. Defines the HTEX_* macros through `g_obj`.
#ifndef SHADEL_OBJECTS_GLSL
#define SHADEL_OBJECTS_GLSL

#include "scene.glsl"
#include "octahedral.glsl"

struct ObjectInfo {
    mat4 to_world;
    mat4 normal_to_world;
    uint he_offset;        // halfedges (vert, twin, edge)
    uint vertex_offset;    // Htex positions
    uint edge_offset;      // edge owners
    uint source_offset;    // per render triangle: source face and corner slots
    uint face_offset;      // per Htex face: flip flag
    uint tri_offset;       // render triangles (indices, material)
    uint rvertex_offset;   // render positions
    uint edge_count;
    uint quad_log2;
    uint levels;
    uint cols;
    float winding;         // −1 under a mirroring transform: world-edge normals point backwards
    uvec2 level_origin[8]; // (x, y) of levels 0..7
    uint normals;          // 1: the render mesh has vertex normals (RenderNormals, HeNormals)
    float offset_scale;    // the scale of offsets of rays that leave it (`shading::RayOffsets`)
    uint pad1, pad2;
};

// Mirrors `shadel_engine::shading::lights::GpuLight`.
struct Light {
    vec4 p0_cdf;
    vec4 e1_pmf;
    vec4 e2_area;
    vec4 le_two_sided;
};

struct MaterialInfo {
    vec4 base_color;
    vec4 emission_two_sided;
    uvec4 textures;        // base colour, emission texture ids (0xffffffff: none)
};

struct TextureInfo {
    uint offset;           // first texel in `texels`
    uint width;
    uint height;
    uint pad;
};

// Set 1: the scene, shared by every method (`shadel_engine::scene_data::SCENE_BINDINGS`).
layout(set = 1, binding = 0) uniform accelerationStructureEXT tlas;
layout(set = 1, binding = 1, std430) readonly buffer TrianglePerm { uint triangle_perm[]; };
layout(set = 1, binding = 2, std430) readonly buffer Instances { InstanceInfo instances[]; };
layout(set = 1, binding = 3, std430) readonly buffer Objects { ObjectInfo objects[]; };
layout(set = 1, binding = 4, std430) readonly buffer RenderIndices { uint render_indices[]; };
layout(set = 1, binding = 5, std430) readonly buffer RenderPositions { vec4 render_positions[]; };
layout(set = 1, binding = 6, std430) readonly buffer TriMaterial { uint tri_material[]; };
layout(set = 1, binding = 7, std430) readonly buffer Materials { MaterialInfo materials[]; };
layout(set = 1, binding = 8, std430) readonly buffer Lights { Light lights[]; };
layout(set = 1, binding = 9, std430) readonly buffer RenderUvs { vec2 render_uvs[]; };
layout(set = 1, binding = 10, std430) readonly buffer Textures { TextureInfo textures[]; };
layout(set = 1, binding = 11, std430) readonly buffer Texels { uint texels[]; };
layout(set = 1, binding = 12, std430) readonly buffer PrevTransforms { mat4 prev_transforms[]; };
layout(set = 1, binding = 13, std430) readonly buffer TriLight { uint tri_light[]; };
// Per instance, the faces the raster culls this frame (`raster::cull_modes`): RASTER_CULL_*.
layout(set = 1, binding = 14, std430) readonly buffer RasterCull { uint raster_cull[]; };
// Per render vertex its shading normal (object space, octahedral; objects with `normals` only).
layout(set = 1, binding = 15, std430) readonly buffer RenderNormals { uint render_normals[]; };
// The sky's environment map, where it has one (`shadel_engine::scene_data`; one zero entry
// otherwise): per texel radiance × scale and the probability sampling picks it; the marginal
// CDF over rows, then each row's conditional CDF.
layout(set = 1, binding = 16, std430) readonly buffer EnvTexels { vec4 env_texels[]; };
layout(set = 1, binding = 17, std430) readonly buffer EnvCdf { float env_cdf[]; };
const uint RASTER_CULL_NONE = 0u;
const uint RASTER_CULL_BACK = 1u;
const uint RASTER_CULL_FRONT = 2u;
const uint NO_LIGHT = 0xffffffffu;

#ifdef UV_ATLAS
// Set 2 of os-uv: the UV atlases (`shadel_engine::scene_data::UV_BINDINGS`). Level origins and
// counts are the objects' (`level_origin`, `levels`); here the level-0 size and the first
// surface-table entry of each level.
struct UvObjectInfo {
    uvec4 size;            // level-0 width, height
    uvec4 table_offset[2]; // first entry of levels 0..7 in `uv_surface`
};
layout(set = 2, binding = 0, std430) readonly buffer UvObjects { UvObjectInfo uv_objects[]; };
layout(set = 2, binding = 1, std430) readonly buffer UvCorners { vec2 uv_corners[]; };
layout(set = 2, binding = 2, std430) readonly buffer UvChart { uint uv_chart[]; };
// The texel → surface table in chunks of 2^25 entries: 128 MiB each, the least
// maxStorageBufferRange Vulkan guarantees (a scene's table can exceed one buffer's range).
layout(set = 2, binding = 3, std430) readonly buffer UvSurface0 { uint uv_surface0[]; };
layout(set = 2, binding = 4, std430) readonly buffer UvSurface1 { uint uv_surface1[]; };
layout(set = 2, binding = 5, std430) readonly buffer UvSurface2 { uint uv_surface2[]; };
layout(set = 2, binding = 6, std430) readonly buffer UvSurface3 { uint uv_surface3[]; };
layout(set = 2, binding = 7, std430) readonly buffer ShadelOwner { uint shadel_owner[]; };
const uint UV_CHUNK_LOG2 = 25u;
uint uv_surface(uint i) {
    uint c = i >> UV_CHUNK_LOG2, k = i & ((1u << UV_CHUNK_LOG2) - 1u);
    if (c == 0u) return uv_surface0[k];
    if (c == 1u) return uv_surface1[k];
    if (c == 2u) return uv_surface2[k];
    return uv_surface3[k];
}
#else
// Set 2: Htex topology and virtual-texture tables, bound for Htex methods only (`HTEX_BINDINGS`).
layout(set = 2, binding = 0, std430) readonly buffer HeVert { uint he_vert[]; };
layout(set = 2, binding = 1, std430) readonly buffer HeTwin { uint he_twin[]; };
layout(set = 2, binding = 2, std430) readonly buffer HeEdge { uint he_edge[]; };
layout(set = 2, binding = 3, std430) readonly buffer EdgeOwner { uint edge_owner[]; };
layout(set = 2, binding = 4, std430) readonly buffer HePositions { vec4 he_positions[]; };
layout(set = 2, binding = 5, std430) readonly buffer SourceFace { uint source_face[]; };
layout(set = 2, binding = 6, std430) readonly buffer SourceCorner { uint source_corner[]; };
layout(set = 2, binding = 7, std430) readonly buffer FaceFlip { uint face_flip[]; };
layout(set = 2, binding = 8, std430) readonly buffer ShadelOwner { uint shadel_owner[]; };
layout(set = 2, binding = 9, std430) readonly buffer EdgeCos { float edge_cos[]; };
// Per halfedge the shading normal of its face at its origin vertex (object space, octahedral).
layout(set = 2, binding = 10, std430) readonly buffer HeNormals { uint he_normals[]; };

#endif

// The object the HTEX_* macros read (its fields as loaded by obj_bind), and its index.
ObjectInfo g_obj;
uint g_inst;

// The offset scale of the rays that leave the surface being shaded: its object's, set by
// obj_bind (or, for a G-buffer pixel, from the pixel).
float g_offset_scale = 1.0;

void obj_bind(uint inst) {
    g_inst = inst;
    g_obj = objects[inst];
    g_offset_scale = g_obj.offset_scale;
}

#ifndef UV_ATLAS
#define HTEX_VERT(h) he_vert[g_obj.he_offset + (h)]
#define HTEX_TWIN(h) he_twin[g_obj.he_offset + (h)]
// he_edge holds the edge in bits 0..30 and whether h owns it in bit 31 (`shadel_engine::scene_data`): one read
// for both, where the owner table would be a second, dependent one.
#define HTEX_EDGE(h) (he_edge[g_obj.he_offset + (h)] & 0x7fffffffu)
#define HTEX_IS_OWNER(h) ((he_edge[g_obj.he_offset + (h)] >> 31) != 0u)
#define HTEX_EDGE_OWNER(e) edge_owner[g_obj.edge_offset + (e)]
#define HTEX_EDGE_COS(e) edge_cos[g_obj.edge_offset + (e)]
#define HTEX_POSITION(v) he_positions[g_obj.vertex_offset + (v)].xyz
#define HTEX_CREASE_COS pc.crease_cos
#ifndef HTEX_TEXEL
#define HTEX_TEXEL(l, e, i, j) vec4(0.0)
#endif
#include "htex.glsl"
#endif
#define SHADEL_OFFSET_SCALE g_offset_scale
#include "sampling.glsl"

// A shading normal `n` (object space, not unit) of g_obj in world space, on the side of the
// geometric normal ng (world, unit): ng itself where n vanishes or points to the other side.
// Twin: `shadel_engine::shading::world_shading_normal`.
vec3 obj_world_shading_normal(vec3 n, vec3 ng) {
    n = mat3(g_obj.normal_to_world) * n;
    float l = length(n);
    if (!(l > 0.0) || isinf(l)) return ng;
    n /= l;
    return dot(n, ng) > 0.0 ? n : ng;
}

// The shading normal of render triangle `tri` of g_obj at barycentrics (1 − b1 − b2, b1, b2):
// its vertices' normals interpolated; ng (world, unit, the front face's) without them.
// Twin: `shadel_scene::Mesh::normal_at`.
vec3 obj_shading_normal(uint tri, vec2 bary, vec3 ng) {
    if (g_obj.normals == 0u) return ng;
    uint base = 3u * (g_obj.tri_offset + tri);
    vec3 a = oct_decode(render_normals[g_obj.rvertex_offset + render_indices[base]]);
    vec3 b = oct_decode(render_normals[g_obj.rvertex_offset + render_indices[base + 1u]]);
    vec3 c = oct_decode(render_normals[g_obj.rvertex_offset + render_indices[base + 2u]]);
    return obj_world_shading_normal(a * (1.0 - bary.x - bary.y) + b * bary.x + c * bary.y, ng);
}

// Virtual texel of the top-left texel of `level` of g_obj.
uvec2 obj_level_origin(uint level) {
    // From the buffer, not g_obj's copy: an array indexed at run time in a copy lives on a CPU
    // driver's per-invocation stack.
    return objects[g_inst].level_origin[level];
}

#ifndef UV_ATLAS

// Virtual texel of texel (i, j) of quad e at `level` of g_obj.
uvec2 obj_texel_address(uint level, uint e, uint i, uint j) {
    uint r = 1u << max(int(g_obj.quad_log2) - int(level), 1);
    return obj_level_origin(level) + uvec2((e % g_obj.cols) * r + i, (e / g_obj.cols) * r + j);
}

// The Htex chart point of render triangle `tri` of g_obj at barycentrics (1 − b1 − b2, b1, b2),
// and the face slot of each of the triangle's corners (`slots`: 2 bits each). False when the
// triangle was dropped (degenerate) from the Htex mesh.
bool obj_chart_point(uint tri, vec2 bary, out uint h, out vec2 uv, out uint slots) {
    uint f = source_face[g_obj.source_offset + tri];
    slots = 0u;
    if (f == 0xffffffffu) return false;
    slots = source_corner[g_obj.source_offset + tri];
    htex_triangle_to_halfedge(f, uvec3(slots & 3u, (slots >> 2) & 3u, (slots >> 4) & 3u), vec3(1.0 - bary.x - bary.y, bary.x, bary.y), h, uv);
    return true;
}

// Object-space normal (not unit) of Htex face f of g_obj, on the side of its source triangle's
// counter-clockwise normal.
vec3 obj_face_object_normal(uint f) {
    vec3 a = HTEX_POSITION(HTEX_VERT(3u * f));
    vec3 b = HTEX_POSITION(HTEX_VERT(3u * f + 1u));
    vec3 c = HTEX_POSITION(HTEX_VERT(3u * f + 2u));
    vec3 n = cross(b - a, c - a);
    return face_flip[g_obj.face_offset + f] != 0u ? -n : n;
}

// World-space unit normal of Htex face f of g_obj.
vec3 obj_face_normal(uint f) {
    vec3 n = mat3(g_obj.normal_to_world) * obj_face_object_normal(f);
    float l = length(n);
    return l > 0.0 ? n / l : vec3(0.0, 1.0, 0.0);
}

// The corner normals of g_obj's Htex mesh (it has them: g_obj.normals != 0) at chart point
// (h, uv), object space, not unit: interpolated as htex_position interpolates positions (the
// centroid's the mean of the three).
vec3 obj_htex_corner_normal(uint h, vec2 uv) {
    uint f = 3u * (h / 3u);
    uint o = g_obj.he_offset;
    vec3 na = oct_decode(he_normals[o + h]), nb = oct_decode(he_normals[o + htex_next(h)]);
    vec3 nc = (oct_decode(he_normals[o + f]) + oct_decode(he_normals[o + f + 1u]) + oct_decode(he_normals[o + f + 2u])) / 3.0;
    return nc + uv.x * (na - nc) + uv.y * (nb - nc);
}

// The shading normal at chart point (h, uv) of g_obj's Htex mesh: the corner normals
// interpolated; ng (world, unit) without them. Twin: `shadel_engine::shading::htex_shading_normal`.
vec3 obj_htex_shading_normal(uint h, vec2 uv, vec3 ng) {
    if (g_obj.normals == 0u) return ng;
    return obj_world_shading_normal(obj_htex_corner_normal(h, uv), ng);
}

// The unit object-space shading normal at chart point (h, uv) (the face's without corner
// normals): what the denoiser's edge stops compare, the same whatever the instance's transform.
vec3 obj_htex_object_normal(uint h, vec2 uv) {
    vec3 n = g_obj.normals != 0u ? obj_htex_corner_normal(h, uv) : obj_face_object_normal(h / 3u);
    float l = length(n);
    return l > 0.0 && !isinf(l) ? n / l : vec3(0.0, 1.0, 0.0);
}

#endif

float srgb_to_linear(float c) {
    return c <= 0.04045 ? c / 12.92 : pow((c + 0.055) / 1.055, 2.4);
}

vec3 texel_linear(TextureInfo t, int x, int y) {
    int w = int(max(t.width, 1u)), h = int(max(t.height, 1u));
    x = ((x % w) + w) % w;
    y = ((y % h) + h) % h;
    vec4 c = unpackUnorm4x8(texels[t.offset + uint(y * w + x)]);
    return vec3(srgb_to_linear(c.x), srgb_to_linear(c.y), srgb_to_linear(c.z));
}

// Linear RGB of texture `id` at uv (wrapping, bilinear, sRGB decoded per texel); 1 without a
// texture. Twin: `Texture::sample`.
vec3 sample_texture(uint id, vec2 uv) {
    if (id == 0xffffffffu) return vec3(1.0);
    TextureInfo t = textures[id];
    vec2 s = vec2(fract(uv.x) * float(t.width), fract(uv.y) * float(t.height)) - 0.5;
    if (any(isnan(s)) || any(isinf(s))) s = vec2(0.0);
    vec2 base = floor(s);
    vec2 f = s - base;
    int x0 = int(base.x), y0 = int(base.y);
    vec3 a = mix(texel_linear(t, x0, y0), texel_linear(t, x0 + 1, y0), f.x);
    vec3 b = mix(texel_linear(t, x0, y0 + 1), texel_linear(t, x0 + 1, y0 + 1), f.x);
    return mix(a, b, f.y);
}

#endif
