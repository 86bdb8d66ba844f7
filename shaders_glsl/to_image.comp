#version 460
// Copies the frame's image buffer (linear RGBA f32 per pixel, row 0 at the top) into the
// caller's storage image, for renderers embedded in an engine (`Renderer::with_target`).
layout(local_size_x = 8, local_size_y = 8) in;
layout(constant_id = 0) const uint WIDTH = 1u;
layout(constant_id = 1) const uint HEIGHT = 1u;
layout(set = 0, binding = 0, std430) readonly buffer Image { vec4 image[]; };
layout(set = 0, binding = 1, rgba32f) uniform writeonly image2D target_image;

void main() {
    uvec2 p = gl_GlobalInvocationID.xy;
    if (p.x >= WIDTH || p.y >= HEIGHT) return;
    imageStore(target_image, ivec2(p), image[p.y * WIDTH + p.x]);
}
