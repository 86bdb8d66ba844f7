#version 460
// Render-graph test node that nothing depends on: it must be culled. Were it to run, it would
// bump the counter the test reads.
layout(local_size_x = 1) in;
layout(set = 0, binding = 0, std430) readonly buffer Values { uint values[]; };
layout(set = 0, binding = 1, std430) buffer Counter { uint counter[]; };
layout(set = 0, binding = 2, std430) writeonly buffer Scratch { uint scratch[]; };

void main() {
    atomicAdd(counter[0], 1u);
    scratch[0] = values[0];
}
