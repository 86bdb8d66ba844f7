#version 460
// Visibility pass: one primary ray query per pixel, writing instance, the mesh's own triangle id
// (mapped back through the Morton permutation), barycentrics and hit distance.
#extension GL_EXT_ray_query : require
#extension GL_GOOGLE_include_directive : require

#include "camera.glsl"
#include "scene.glsl"

layout(local_size_x = 8, local_size_y = 8, local_size_z = 1) in;

layout(set = 0, binding = 0) uniform accelerationStructureEXT tlas;
layout(set = 0, binding = 1, std430) readonly buffer TrianglePerm { uint triangle_perm[]; };
layout(set = 0, binding = 2, std430) readonly buffer Instances { InstanceInfo instances[]; };
layout(set = 0, binding = 3, std430) writeonly buffer Visibility { VisHit hits[]; };

layout(push_constant) uniform Push { CameraFrame cam; } pc;

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (any(greaterThanEqual(pixel, pc.cam.size))) return;

    rayQueryEXT rq;
    rayQueryInitializeEXT(rq, tlas, gl_RayFlagsOpaqueEXT, 0xff, pc.cam.origin.xyz, 0.0,
                          primary_ray_dir(pc.cam, pixel), 1e30);
    while (rayQueryProceedEXT(rq)) {}

    VisHit h;
    h.instance = NO_HIT;
    h.triangle = NO_HIT;
    h.b1 = 0.0;
    h.b2 = 0.0;
    h.t = -1.0;
    h.lod = 0.0;
    if (rayQueryGetIntersectionTypeEXT(rq, true) == gl_RayQueryCommittedIntersectionTriangleEXT) {
        uint inst = uint(rayQueryGetIntersectionInstanceCustomIndexEXT(rq, true));
        uint prim = uint(rayQueryGetIntersectionPrimitiveIndexEXT(rq, true));
        vec2 bary = rayQueryGetIntersectionBarycentricsEXT(rq, true);
        h.instance = inst;
        h.triangle = triangle_perm[instances[inst].perm_offset + prim];
        h.b1 = bary.x;
        h.b2 = bary.y;
        h.t = rayQueryGetIntersectionTEXT(rq, true);
    }
    hits[pixel.y * pc.cam.size.x + pixel.x] = h;
}
