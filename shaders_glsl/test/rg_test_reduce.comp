#version 460
// Render-graph test node: gathers every intermediate result into the output.
layout(local_size_x = 1) in;
layout(constant_id = 0) const uint N = 4096;
layout(set = 0, binding = 0, std430) readonly buffer Values { uint values[]; };
layout(set = 0, binding = 1, std430) readonly buffer Sums { uint sums[]; };
layout(set = 0, binding = 2, std430) readonly buffer Args { uint args[]; };
layout(set = 0, binding = 3, std430) readonly buffer Acc { uint acc[]; };
layout(set = 0, binding = 4, std430) readonly buffer Tick { uint tick[]; };
layout(set = 0, binding = 5, std430) writeonly buffer Result { uint result[]; };

void main() {
    uint s = 0u;
    for (uint i = 0u; i < N; ++i) s += values[i];
    result[0] = s;
    result[1] = acc[0];
    result[2] = sums[N - 1u] + values[N - 1u];
    result[3] = args[0];
    result[4] = tick[0];
    result[5] = 0u;
    result[6] = sums[N / 2u];
    result[7] = 0u;
}
