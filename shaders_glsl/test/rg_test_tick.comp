#version 460
// Render-graph test node: counter = last frame's counter + 1 (persistent resource with history).
layout(local_size_x = 1) in;
layout(set = 0, binding = 0, std430) readonly buffer PrevTick { uint history[]; };
layout(set = 0, binding = 1, std430) writeonly buffer Tick { uint current[]; };

void main() {
    current[0] = history[0] + 1u;
}
