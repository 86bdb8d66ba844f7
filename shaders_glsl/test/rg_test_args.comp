#version 460
// Render-graph test node: indirect arguments from the total, and a zeroed accumulator.
layout(local_size_x = 1) in;
layout(constant_id = 0) const uint N = 4096;
layout(set = 0, binding = 0, std430) readonly buffer Values { uint values[]; };
layout(set = 0, binding = 1, std430) readonly buffer Sums { uint sums[]; };
layout(set = 0, binding = 2, std430) writeonly buffer Args { uint args[]; };
layout(set = 0, binding = 3, std430) writeonly buffer Acc { uint acc[]; };

void main() {
    uint total = sums[N - 1u] + values[N - 1u];
    args[0] = 1u + total % 5u;
    args[1] = 1u;
    args[2] = 1u;
    acc[0] = 0u;
}
