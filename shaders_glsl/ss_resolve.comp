#version 460
// ss-restir resolve: per pixel, emitted radiance plus albedo/π times the irradiance (direct and,
// with GI, the spatially reused indirect).
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "gbuffer.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
layout(set = 0, binding = 0, std430) readonly buffer GBuffer { GPixel gbuffer[]; };
layout(set = 0, binding = 1, std430) readonly buffer Irradiance { vec4 irradiance[]; };
layout(set = 0, binding = 2, std430) writeonly buffer Image { vec4 image[]; };

void main() {
    uvec2 pixel = gl_GlobalInvocationID.xy;
    if (any(greaterThanEqual(pixel, pc.cam.size))) return;
    uint index = pixel.y * pc.cam.size.x + pixel.x;
    GPixel g = gbuffer[index];
    vec3 color = g.emission_tri.xyz;
    if (gpixel_shaded(g)) color += g.albedo_instance.xyz / 3.14159265358979 * irradiance[index].xyz;
    image[index] = vec4(color, 1.0);
}
