#version 460
// Render-graph test node behind a feature: adds 1000 to result[5] in place.
layout(local_size_x = 1) in;
layout(set = 0, binding = 0, std430) buffer Result { uint result[]; };

void main() {
    result[5] += 1000u;
}
