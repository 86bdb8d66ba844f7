#version 460
// Rasterized primary visibility, vertex stage: vertex k of the i-th listed triangle
// (i = gl_VertexIndex / 3; `raster_small.comp` lists, for one indirect draw, the triangles it
// leaves to the draw, none of them a hidden instance's) is corner k of its draw triangle g (no
// vertex buffers: it pulls the render mesh), placed where the pixel's primary ray
// (`primary_ray_dir`, jitter included) would meet it. Clip z is 0 and w the distance along the
// view axis, so everything in front of the eye is kept (no near or far plane) and the fragment
// stage compares depth by 1/w.
#extension GL_EXT_ray_query : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "objects.glsl"
#include "raster.glsl"

layout(location = 0) flat out uint v_triangle;
layout(set = 0, binding = 1, std430) readonly buffer RasterList { uint raster_list[]; };

void main() {
    uint g = raster_list[RASTER_LIST_HEADER + uint(gl_VertexIndex) / 3u];
    uint inst = raster_instance(g);
    uint tri = g - instances[inst].draw_offset;
    v_triangle = g;
    vec3 d = raster_corner(inst, tri, uint(gl_VertexIndex) % 3u) - pc.cam.origin.xyz;
    vec3 f = pc.cam.forward.xyz, r = pc.cam.right.xyz, u = pc.cam.up.xyz;
    // Camera coordinates: a point on the ray through screen (sx, sy) has x = sx·w, y = sy·w.
    float w = dot(d, f) / dot(f, f);
    float x = dot(d, r) / dot(r, r);
    float y = dot(d, u) / dot(u, u);
    // Pixel centres sample the raster; the ray goes through the centre plus the jitter.
    vec2 j = 2.0 * pc.cam.jitter / vec2(pc.cam.size);
    gl_Position = vec4(x - j.x * w, -y - j.y * w, 0.0, w);
}
