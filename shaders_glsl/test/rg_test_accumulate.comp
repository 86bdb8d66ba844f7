#version 460
// Render-graph test node (dispatched indirectly): every invocation adds one value.
layout(local_size_x = 64) in;
layout(constant_id = 0) const uint N = 4096;
layout(set = 0, binding = 0, std430) readonly buffer Values { uint values[]; };
layout(set = 0, binding = 1, std430) buffer Acc { uint acc[]; };

void main() {
    atomicAdd(acc[0], values[gl_GlobalInvocationID.x % N]);
}
