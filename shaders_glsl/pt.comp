#version 460
// Baseline: plain path tracing, `samples` paths per pixel per frame, next-event estimation at
// every vertex, `bounces` indirect bounces (in `flags`). The GPU twin of
// `shadel_engine::reference::path` (same RNG streams, same order of random numbers).
#extension GL_EXT_ray_query : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "scene.glsl"
#include "vt.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, std430) writeonly buffer Image { vec4 image[]; };
layout(set = 0, binding = 1, std430) buffer Stats { uint stats[]; };

#include "objects.glsl"

#include "path.glsl"

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (any(greaterThanEqual(pixel, pc.cam.size))) return;
    uint index = pixel.y * pc.cam.size.x + pixel.x;
    // Frame f continues the CPU twin's stream: path k of pixel i uses seed (i, f·samples + k).
    vec3 sum = vec3(0.0);
    for (uint k = 0u; k < pc.samples; ++k) {
        uint seed = rng_seed(index, pc.frame * pc.samples + k, 0x9a7eu);
        PathVertex first;
        vec3 l = trace_path(pc.cam.origin.xyz, primary_ray_dir(pc.cam, pixel), frame_bounces(), true, seed, first);
        if (!all_finite(l)) {
            atomicAdd(stats[STAT_SANITIZED], 1u);
            l = vec3(0.0);
        }
        sum += l;
    }
    image[index] = vec4(sum / float(max(pc.samples, 1u)), 1.0);
    COUNT_RAYS();
}
