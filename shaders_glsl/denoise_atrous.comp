#version 460
// os-htex denoiser, spatial half: one à-trous iteration (a 3 × 3 kernel whose taps lie STEP
// texels apart) over the texels a pixel reads, one invocation per entry of the denoise list.
// Each tap steps across the texel's quad and, past its border, through the Htex chart
// transitions into the neighbouring quads (texel.glsl's texel_step): the filter crosses quad and
// triangle boundaries like the surface does, with no seams to stop at. Edge stops (denoise.glsl):
// object-space normals, so creases and split normals keep their sides, and luminance against
// the centre's variance, which the iteration filters too (weights squared), so each iteration
// stops at what the last left. A tap that is not resident or holds nothing final gets no
// weight; one no pixel reads keeps its unfiltered value in both buffers (denoise temporal wrote
// them). Input and output: (irradiance, variance),
// variance −1 for a texel holding nothing. The iterations alternate between two buffers: this
// one reads `denoised a` and writes `denoised b`, the `_ba` variant the other way.
// Twin: `object_space::denoise`.
// variant: denoise_atrous_ba -DFROM_B
#extension GL_EXT_ray_query : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "scene.glsl"
#include "vt.glsl"

layout(local_size_x = 64) in;
layout(set = 0, binding = 0, std430) readonly buffer SlotList { uint slot_list[]; };
layout(set = 0, binding = 1, std430) readonly buffer PageTable { uvec4 page_table[]; };
layout(set = 0, binding = 2, std430) readonly buffer DenoiseMoments { uvec4 moments[]; };
#ifndef FROM_B
layout(set = 0, binding = 3, std430) readonly buffer DenoisedA { vec4 source[]; };
layout(set = 0, binding = 4, std430) writeonly buffer DenoisedB { vec4 filtered[]; };
#else
layout(set = 0, binding = 3, std430) readonly buffer DenoisedB { vec4 source[]; };
layout(set = 0, binding = 4, std430) writeonly buffer DenoisedA { vec4 filtered[]; };
#endif
layout(set = 0, binding = 5, std430) readonly buffer DenoiseList { uint denoise_list[]; };

#include "objects.glsl"
#include "texel.glsl"
#include "denoise.glsl"

// Texels between the kernel's taps: 1, 2, … over the iterations.
layout(constant_id = 0) const uint STEP = 1u;

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= denoise_list[DENOISE_LIST_COUNT]) return;
    uint here = denoise_list[DENOISE_LIST_HEADER + i];
    uint local = here % 64u;
    vec4 c = source[here];
    uint object, level, e;
    uvec2 ij;
    uvec2 t = slot_texel(slot_list[here / 64u], uvec2(local % 8u, local / 8u));
    if (!texel_quad(t, object, level, e, ij)) {
        filtered[here] = c;
        return;
    }
    TexelLevel tl = texel_level(level);
    // At most a quad's width: on coarse levels, whose texels are large, a longer step walks
    // through several quads for taps far across the surface.
    int step = min(int(STEP), int(tl.r));
    vec3 np = oct_decode(moments[here].w);
    float k0 = denoise_kernel(0, 0);
    vec3 sum = k0 * c.xyz;
    float wsum = k0, vsum = k0 * k0 * c.w;
    for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
            if (dx == 0 && dy == 0) continue;
            uvec2 tq;
            if (!texel_step(tl, e, ij, ivec2(dx, dy) * step, tq)) continue;
            // A tap in the centre's shadel is in its slot: no page-table read.
            uint kq = all(equal(tq / VT_SHADEL, t / VT_SHADEL))
                ? here - local + (tq.y % VT_SHADEL) * VT_SHADEL + tq.x % VT_SHADEL
                : VT_POOL_INDEX(page_table, tq, pc.extent, pc.capacity);
            if (kq == VT_INVALID) continue;
            vec4 q = source[kq];
            if (q.w < 0.0) continue;
            float w = denoise_tap_weight(denoise_kernel(dx, dy), c.xyz, np, c.w, q.xyz, oct_decode(moments[kq].w), q.w);
            sum += w * q.xyz;
            wsum += w;
            vsum += w * w * q.w;
        }
    }
    filtered[here] = vec4(sum / wsum, vsum / (wsum * wsum));
}
