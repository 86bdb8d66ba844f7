#version 460
// Test kernel: raster.glsl's screen projection and coverage test (`raster_small.comp`'s) at
// random queries, for comparison with their Rust twins (`raster::screen_point`, `screen_area`,
// `covers`; tests/visibility.rs).
#extension GL_GOOGLE_include_directive : require
#include "scene.glsl"

layout(local_size_x = 64) in;
// raster.glsl's instance search needs the block, which this kernel does not use.
layout(set = 0, binding = 2, std430) readonly buffer Instances { InstanceInfo instances[]; };
// Per query, six vec4: (a, b), (c, p) on screen; d (w: jitter y); f (w: width); r (w: height);
// u (w: jitter x).
layout(set = 0, binding = 0, std430) readonly buffer Queries { vec4 queries[]; };
// Per query, two vec4: (RASTER_* coverage, l); (screen position and w of d, area of (a, b, c)).
layout(set = 0, binding = 1, std430) writeonly buffer Out { vec4 outv[]; };
layout(push_constant) uniform Push { uint count; } pc;

#define RASTER_PURE
#include "raster.glsl"

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.count) return;
    vec4 ab = queries[6u * i], cp = queries[6u * i + 1u];
    vec4 d = queries[6u * i + 2u], f = queries[6u * i + 3u], r = queries[6u * i + 4u], u = queries[6u * i + 5u];
    float area = raster_area(ab.xy, ab.zw, cp.xy);
    vec3 l = vec3(0.0);
    uint cover = area != 0.0 ? raster_covers(ab.xy, ab.zw, cp.xy, area, cp.zw, l) : RASTER_OUTSIDE;
    outv[2u * i] = vec4(float(cover), l);
    outv[2u * i + 1u] = vec4(raster_screen(d.xyz, f.xyz, r.xyz, u.xyz, vec2(f.w, r.w), vec2(u.w, d.w)), area);
}
