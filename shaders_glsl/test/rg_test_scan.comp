#version 460
// Render-graph test node: exclusive prefix sum of `values` into `sums` (one workgroup).
layout(local_size_x = 256) in;
layout(constant_id = 0) const uint N = 4096;
layout(set = 0, binding = 0, std430) readonly buffer Values { uint values[]; };
layout(set = 0, binding = 1, std430) writeonly buffer Sums { uint sums[]; };
shared uint partial[256];

void main() {
    uint t = gl_LocalInvocationID.x;
    uint chunk = (N + 255u) / 256u;
    uint begin = min(t * chunk, N), end = min(begin + chunk, N);
    uint s = 0u;
    for (uint i = begin; i < end; ++i) s += values[i];
    partial[t] = s;
    barrier();
    if (t == 0u) {
        uint run = 0u;
        for (uint i = 0u; i < 256u; ++i) { uint v = partial[i]; partial[i] = run; run += v; }
    }
    barrier();
    uint run = partial[t];
    for (uint i = begin; i < end; ++i) { sums[i] = run; run += values[i]; }
}
