#version 460
// os-htex: the shade list's header, before shade select (both of its dispatches start empty).
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "vt.glsl"
layout(local_size_x = 64) in;
layout(set = 0, binding = 0, std430) writeonly buffer ShadeList { uint shade_list[]; };

void main() {
    // Empty, both dispatches of zero workgroups.
    uint i = gl_GlobalInvocationID.x;
    if (i < SHADE_LIST_HEADER) {
        bool x = i == SHADE_LIST_SHADE_ARGS || i == SHADE_LIST_SPATIAL_ARGS;
        shade_list[i] = (i < SHADE_LIST_SHADE_ARGS || x) ? 0u : 1u;
    }
}
