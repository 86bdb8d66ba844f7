#version 460
// os-htex denoiser, temporal half: one 64-invocation workgroup per allocated slot, one
// invocation per texel. A texel shaded this frame (pool w = shaded) blends its new estimate into
// its own history: the same virtual texel last frame, found through last frame's page table, so
// nothing is reprojected and a camera move keeps every history (denoise.glsl's rule: an average
// over at most frame_denoise_frames() frames, fewer while anything moves, cut short where the
// estimate leaves the history's luminance bounds). The pool keeps the average, so a carried texel carries it and the next frame blends
// into it; a carried texel keeps its moments. Each texel's (average, variance) goes to the
// spatial iterations' two buffers; a texel holding no final irradiance is marked invalid there
// (−1).
// The texels a pixel reads that hold final irradiance go to the denoise list, so the
// iterations run on full lanes (a slot's texels are mostly unseen).
// Twin: `object_space::denoise`.
#extension GL_EXT_ray_query : require
#extension GL_GOOGLE_include_directive : require
#extension GL_KHR_shader_subgroup_ballot : require
#include "frame.glsl"
#include "scene.glsl"
#include "vt.glsl"

layout(local_size_x = 64) in;
layout(set = 0, binding = 0, std430) readonly buffer SlotList { uint slot_list[]; };
layout(set = 0, binding = 1, std430) buffer Pool { vec4 pool[]; };
layout(set = 0, binding = 2, std430) readonly buffer PrevPageTable { uvec4 prev_page_table[]; };
layout(set = 0, binding = 3, std430) readonly buffer PrevPool { vec4 prev_pool[]; };
layout(set = 0, binding = 4, std430) writeonly buffer DenoiseMoments { uvec4 moments[]; };
layout(set = 0, binding = 5, std430) readonly buffer PrevDenoiseMoments { uvec4 prev_moments[]; };
layout(set = 0, binding = 6, std430) writeonly buffer DenoisedA { vec4 filtered[]; };
layout(set = 0, binding = 7, std430) writeonly buffer DenoisedB { vec4 filtered_b[]; };
layout(set = 0, binding = 8, std430) readonly buffer TexelMask { uint texel_mask[]; };
layout(set = 0, binding = 9, std430) buffer DenoiseList { uint denoise_list[]; };

#include "objects.glsl"
#include "texel.glsl"
#include "denoise.glsl"

void main() {
    uint slot = gl_WorkGroupID.x;
    uint local = gl_LocalInvocationIndex;
    uint entry = slot_list[slot];
    if (entry == VT_INVALID) return; // class padding (the whole workgroup)
    uint here = slot * 64u + local;
    bool listed = false;
    vec4 now = pool[here];
    uint prev = vt_slot(prev_page_table[entry >> 6], entry & 63u);
    bool resident = prev != VT_INVALID && prev < pc.capacity;
    uint k = prev * 64u + local;
    DenoiseHistory h = DenoiseHistory(0.0, 0.0, 0.0, 0u);
    vec4 out_ = vec4(0.0, 0.0, 0.0, -1.0);
    if (now.w == POOL_SHADED) {
        vec3 mean = vec3(0.0);
        vec4 last = resident ? prev_pool[k] : vec4(0.0);
        if (resident && !frame_denoise_reset() && (last.w == POOL_SHADED || last.w == POOL_CARRIED)) {
            h = denoise_history_unpack(prev_moments[k]);
            mean = last.xyz;
        }
        if (h.n <= 0.0) {
            // No history: the texel's normal, once.
            uvec2 l = uvec2(local % 8u, local / 8u);
            TexelPoint tp = decode_texel(slot_texel(entry, l));
            h = DenoiseHistory(0.0, 0.0, 0.0, tp.valid ? oct_encode(obj_htex_object_normal(tp.h, tp.uv)) : 0u);
        }
        denoise_accumulate(mean, h, now.xyz, float(frame_denoise_frames()));
        pool[here].xyz = mean;
        out_ = vec4(mean, denoise_variance(h));
        listed = true;
    } else if (now.w == POOL_CARRIED && resident) {
        h = denoise_history_unpack(prev_moments[k]);
        // A frame that keeps no history (an instance moved: the light may have changed
        // anywhere) drops the carried texels' too, so that their next estimate starts over
        // rather than blending into light from before the change.
        if (frame_denoise_frames() <= 1u) h.n = 0.0;
        listed = true;
        out_ = vec4(now.xyz, denoise_variance(h));
    }
    moments[here] = denoise_history_pack(h);
    // Both buffers: the iterations read either, and overwrite only the listed texels.
    filtered[here] = out_;
    filtered_b[here] = out_;
    listed = listed && ((texel_mask[here >> 5] >> (here & 31u)) & 1u) != 0u;
    // One run of the list per subgroup: no barrier (a CPU driver pays dearly for each).
    uvec4 ballot = subgroupBallot(listed);
    uint n = subgroupBallotBitCount(ballot);
    uint base = 0u;
    if (subgroupElect() && n > 0u) {
        base = atomicAdd(denoise_list[DENOISE_LIST_COUNT], n);
        // 64-texel blocks that start in [base, base + n).
        uint blocks = (base + n + 63u) / 64u - (base + 63u) / 64u;
        if (blocks > 0u) atomicAdd(denoise_list[DENOISE_LIST_ARGS], blocks);
    }
    base = subgroupBroadcastFirst(base);
    if (listed) denoise_list[DENOISE_LIST_HEADER + base + subgroupBallotExclusiveBitCount(ballot)] = here;
}
