// ss-restir's per-pixel G-buffer and camera reprojection. Mirrors `shadel_engine::ss_restir`
// (`GPixel`, `reproject`).
#ifndef SHADEL_GBUFFER_GLSL
#define SHADEL_GBUFFER_GLSL
#include "camera.glsl"
#include "octahedral.glsl"

struct GPixel {
    vec4 position_depth;  // world position; w: distance along the primary ray (−1: miss)
    uvec4 normals_shaded; // x: shading, y: geometric normal facing the camera (octahedral); z: 1 where the surface reflects (front or two-sided); w: its object's ray offset scale (bits)
    vec4 albedo_instance; // albedo; w: instance id (bits)
    vec4 emission_tri;    // radiance emitted towards the camera; w: triangle id (bits)
};

bool gpixel_covered(GPixel g) { return g.position_depth.w >= 0.0; }
bool gpixel_shaded(GPixel g) { return g.position_depth.w >= 0.0 && g.normals_shaded.z != 0u; }
vec3 gpixel_normal(GPixel g) { return oct_decode(g.normals_shaded.x); }
vec3 gpixel_geometric(GPixel g) { return oct_decode(g.normals_shaded.y); }
float gpixel_offset_scale(GPixel g) { return uintBitsToFloat(g.normals_shaded.w); }

// Continuous pixel coordinates (pixel centres at +0.5) where camera `cam` sees world point x;
// false behind the camera or outside the image.
bool camera_project(CameraFrame cam, vec3 x, out vec2 pixel) {
    vec3 d = x - cam.origin.xyz;
    float z = dot(d, cam.forward.xyz);
    if (!(z > 0.0) || cam.size.x == 0u) return false;
    float sx = dot(d, cam.right.xyz) / (z * dot(cam.right.xyz, cam.right.xyz));
    float sy = dot(d, cam.up.xyz) / (z * dot(cam.up.xyz, cam.up.xyz));
    pixel = vec2((sx + 1.0) * 0.5 * float(cam.size.x), (1.0 - sy) * 0.5 * float(cam.size.y)) - cam.jitter;
    return all(greaterThanEqual(pixel, vec2(0.0))) && all(lessThan(pixel, vec2(cam.size)));
}

// RTXDI's rejection of a reprojected history pixel: relative depth and normal agreement.
const float REPROJECT_DEPTH = 0.1;
const float REPROJECT_NORMAL = 0.6;

bool history_matches(GPixel prev, float expected_depth, vec3 n) {
    return gpixel_shaded(prev) && abs(prev.position_depth.w - expected_depth) <= REPROJECT_DEPTH * expected_depth
        && dot(gpixel_normal(prev), n) >= REPROJECT_NORMAL;
}

#endif
