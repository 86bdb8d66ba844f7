#version 460
// Baseline: plain path tracing, `samples` paths per pixel per frame, next-event estimation at
// every vertex, `bounces` indirect bounces (in `flags`). The GPU twin of
// engine/src/reference/path.rs (same RNG streams, same order of random numbers).
#extension GL_EXT_ray_query : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "scene.glsl"
#include "vt.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, std430) writeonly buffer Image { vec4 image[]; };
layout(set = 0, binding = 1, std430) buffer Stats { uint stats[]; };

#include "objects.glsl"

bool occluded(vec3 origin, vec3 dir, float tmax) {
    rayQueryEXT rq;
    rayQueryInitializeEXT(rq, tlas, gl_RayFlagsOpaqueEXT | gl_RayFlagsTerminateOnFirstHitEXT, 0xff, origin, 0.0, dir, tmax);
    while (rayQueryProceedEXT(rq)) {}
    return rayQueryGetIntersectionTypeEXT(rq, true) != gl_RayQueryCommittedIntersectionNoneEXT;
}

// glam's `any_orthonormal_pair` (Duff et al.), so the CPU twin samples the same directions.
void orthonormal_pair(vec3 n, out vec3 t, out vec3 b) {
    float s = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (s + n.z);
    float c = n.x * n.y * a;
    t = vec3(1.0 + s * n.x * n.x * a, s * c, -s * n.x);
    b = vec3(c, s + n.y * n.y * a, -n.y);
}

vec3 cosine_hemisphere(vec3 n, float u1, float u2) {
    float r = sqrt(u1);
    float phi = 6.28318530717958647 * u2;
    vec3 t, b;
    orthonormal_pair(n, t, b);
    vec3 d = t * (r * cos(phi)) + b * (r * sin(phi)) + n * sqrt(max(1.0 - u1, 0.0));
    float l = length(d);
    return l > 0.0 ? d / l : n;
}

vec3 trace_path(vec3 origin, vec3 dir, uint bounces, inout uint seed) {
    vec3 throughput = vec3(1.0);
    vec3 radiance = vec3(0.0);
    for (uint depth = 0u; depth <= bounces; ++depth) {
        rayQueryEXT rq;
        rayQueryInitializeEXT(rq, tlas, gl_RayFlagsOpaqueEXT, 0xff, origin, 0.0, dir, 1e30);
        while (rayQueryProceedEXT(rq)) {}
        if (rayQueryGetIntersectionTypeEXT(rq, true) != gl_RayQueryCommittedIntersectionTriangleEXT) break;
        uint inst = uint(rayQueryGetIntersectionInstanceCustomIndexEXT(rq, true));
        uint tri = triangle_perm[instances[inst].perm_offset + uint(rayQueryGetIntersectionPrimitiveIndexEXT(rq, true))];
        vec2 bary = rayQueryGetIntersectionBarycentricsEXT(rq, true);
        float t = rayQueryGetIntersectionTEXT(rq, true);
        g_obj = objects[inst];
        uint base = 3u * (g_obj.tri_offset + tri);
        vec3 a = (g_obj.to_world * vec4(render_positions[g_obj.rvertex_offset + render_indices[base]].xyz, 1.0)).xyz;
        vec3 b = (g_obj.to_world * vec4(render_positions[g_obj.rvertex_offset + render_indices[base + 1u]].xyz, 1.0)).xyz;
        vec3 c = (g_obj.to_world * vec4(render_positions[g_obj.rvertex_offset + render_indices[base + 2u]].xyz, 1.0)).xyz;
        vec3 cr = cross(b - a, c - a);
        vec3 n = length(cr) > 0.0 ? normalize(cr) : vec3(0.0, 1.0, 0.0);
        vec3 p = origin + dir * t;
        MaterialInfo m = materials[tri_material[g_obj.tri_offset + tri]];
        vec2 uv0 = render_uvs[g_obj.rvertex_offset + render_indices[base]];
        vec2 uv1 = render_uvs[g_obj.rvertex_offset + render_indices[base + 1u]];
        vec2 uv2 = render_uvs[g_obj.rvertex_offset + render_indices[base + 2u]];
        vec2 tuv = uv0 * (1.0 - bary.x - bary.y) + uv1 * bary.x + uv2 * bary.y;
        vec3 albedo = m.base_color.xyz * sample_texture(m.textures.x, tuv);
        vec3 emission = m.emission_two_sided.xyz * sample_texture(m.textures.y, tuv);
        bool two_sided = m.emission_two_sided.w > 0.5;
        bool front = dot(n, -dir) > 0.0;
        if (depth == 0u && (front || two_sided)) radiance += emission;
        if (!front && !two_sided) break;
        if (!front) n = -n;
        vec3 u = vec3(rng_next(seed), rng_next(seed), rng_next(seed));
        vec3 contribution, o, w;
        float tmax;
        if (nee_sample(pc.light_count, p, n, u, contribution, o, w, tmax) && !occluded(o, w, tmax)) {
            radiance += throughput * albedo / 3.14159265358979 * contribution;
        }
        if (depth == bounces) break;
        throughput *= albedo;
        if (max(throughput.x, max(throughput.y, throughput.z)) <= 0.0) break;
        float u1 = rng_next(seed);
        float u2 = rng_next(seed);
        dir = cosine_hemisphere(n, u1, u2);
        origin = offset_ray(p, n);
    }
    return radiance;
}

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (any(greaterThanEqual(pixel, pc.cam.size))) return;
    uint index = pixel.y * pc.cam.size.x + pixel.x;
    // Frame f continues the CPU twin's stream: path k of pixel i uses seed (i, f·samples + k).
    vec3 sum = vec3(0.0);
    for (uint k = 0u; k < pc.samples; ++k) {
        uint seed = rng_seed(index, pc.frame * pc.samples + k, 0x9a7eu);
        vec3 l = trace_path(pc.cam.origin.xyz, primary_ray_dir(pc.cam, pixel), pc.flags, seed);
        if (any(isnan(l)) || any(isinf(l))) {
            atomicAdd(stats[STAT_SANITIZED], 1u);
            l = vec3(0.0);
        }
        sum += l;
    }
    image[index] = vec4(sum / float(max(pc.samples, 1u)), 1.0);
}
