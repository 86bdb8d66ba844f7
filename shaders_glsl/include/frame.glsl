// Per-frame push constants shared by every node of the os-htex graph. Mirrors `FramePush` in
// engine/src/os_htex/mod.rs.
#ifndef SHADEL_FRAME_GLSL
#define SHADEL_FRAME_GLSL
#include "camera.glsl"

layout(push_constant) uniform Frame {
    CameraFrame cam;
    uint frame;
    uint capacity;      // physical shadel slots in the pool
    uint extent;        // virtual texture side in texels
    uint light_count;
    uint samples;       // light samples per texel per frame
    uint group_count;   // shadel groups of the virtual texture
    uint rounds;        // remap rounds in the graph
    uint flags;
} pc;

// Stats words (`stats[]`), mirrored by `FrameStats`.
const uint STAT_COVERED = 0u;
const uint STAT_MARKED = 1u;
const uint STAT_ALLOCATED = 2u;
const uint STAT_BIAS = 3u;
const uint STAT_OVERFLOWS = 4u;
const uint STAT_SANITIZED = 5u;
const uint STAT_GATHER_MISSES = 6u;
const uint STAT_SHADED = 7u;
const uint STAT_REMAP_WORK = 8u;  // workgroups the remap nodes ran (0 without overflow)
#endif
