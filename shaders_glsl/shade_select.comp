#version 460
// os-htex shade, first half: which texels of each slot shade traces rays for this frame. One
// 64-invocation workgroup per allocated slot decides for each texel (the rule below, twin
// virtual_texture::texel_action): shaded now, carried from last frame (written here, no rays)
// or waiting (written never shaded). The texels to shade go to the shade list — seen texels
// from its front, the persistent layer's unseen ones from its back — and the list's header
// counts the 64-texel blocks of each, the indirect dispatches of shade (both) and spatial (the
// seen). So shade and spatial run on full lanes however few texels of a slot have work: a CPU
// driver runs 8 lanes at a time, a GPU 32 or 64.
//
// Only texels a pixel reads are shaded for pixels: *seen* texels, their bits in the slot's texel
// mask (allocate moved them there from prez's footprint mask). With a shade interval N > 1 a seen texel is shaded once every N frames
// (staggered per shadel, vt_shaded_in_frame), a texel of the persistent layer no pixel reads
// every P frames (its reservoirs only: w = 3, no direct light, no spatial reuse); in the other
// frames a texel that was resident last frame carries its final irradiance and reservoir from
// last frame's pool through last frame's page table, traces nothing, and is flagged (pool w = 2)
// so that spatial reuse leaves it alone. A new texel no pixel reads waits (w = 0: never shaded).
// A seen texel without final irradiance (never shaded, or reservoirs only) is shaded at once.
// An unseen texel outside the persistent layer is never shaded: on its shadel's turn its
// irradiance stops counting as final (w = 3), so none a pixel reads is older than N frames.
// variant: shade_select_direct -DSHADE_DIRECT_ONLY
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "vt.glsl"

layout(local_size_x = 64) in;
layout(set = 0, binding = 0, std430) readonly buffer SlotList { uint slot_list[]; };
layout(set = 0, binding = 1, std430) writeonly buffer Pool { vec4 pool[]; };
layout(set = 0, binding = 2, std430) buffer Stats { uint stats[]; };
#ifndef SHADE_DIRECT_ONLY
layout(set = 0, binding = 3, std430) writeonly buffer Reservoirs { uvec4 reservoirs[]; };
layout(set = 0, binding = 4, std430) readonly buffer PrevReservoirs { uvec4 prev_reservoirs[]; };
layout(set = 0, binding = 5, std430) readonly buffer PrevPageTable { uvec4 prev_page_table[]; };
layout(set = 0, binding = 6, std430) readonly buffer PrevPool { vec4 prev_pool[]; };
layout(set = 0, binding = 7, std430) readonly buffer TexelMask { uint texel_mask[]; };
layout(set = 0, binding = 8, std430) readonly buffer PersistentLayer { uint persistent_layer[]; };
layout(set = 0, binding = 9, std430) buffer ShadeList { uint shade_list[]; };
#else
layout(set = 0, binding = 3, std430) readonly buffer PrevPageTable { uvec4 prev_page_table[]; };
layout(set = 0, binding = 4, std430) readonly buffer PrevPool { vec4 prev_pool[]; };
layout(set = 0, binding = 5, std430) readonly buffer TexelMask { uint texel_mask[]; };
layout(set = 0, binding = 6, std430) readonly buffer PersistentLayer { uint persistent_layer[]; };
layout(set = 0, binding = 7, std430) buffer ShadeList { uint shade_list[]; };
#endif

#include "reservoir.glsl"

// Frames between two shadings of a texel a pixel reads (1: every frame), and of a texel of the
// persistent layer no pixel reads (unseen).
layout(constant_id = 0) const uint SHADE_INTERVAL = 1u;
layout(constant_id = 1) const uint PERSISTENT_INTERVAL = 1u;

// Whether a pixel's filter reads pool texel `index` this frame (allocate set its bit).
bool texel_seen(uint index) {
    return ((texel_mask[index >> 5] >> (index & 31u)) & 1u) != 0u;
}

// Whether the shadel with slot-list entry `entry` belongs to the persistent layer.
bool in_persistent_layer(uint entry) {
    uint g = entry >> 6, bit = entry & 63u;
    return ((persistent_layer[2u * g + (bit >> 5)] >> (bit & 31u)) & 1u) != 0u;
}

// What shade does with a texel this frame.
const uint SHADE_NOW = 0u, CARRY = 1u, WAIT = 2u;

// Decides for local texel `l` (pool index `out_index`) of the slot with entry `entry` (twin:
// virtual_texture::texel_action); unless it is shaded now, writes it: carried from last frame
// (resident then) or waiting, never shaded.
uint texel_action(uint entry, bool seen, bool persistent_, uint out_index, uvec2 l) {
    if (frame_shade_all()) return SHADE_NOW;
    bool turn = vt_shaded_in_frame(entry, pc.frame, (seen || !persistent_) ? SHADE_INTERVAL : PERSISTENT_INTERVAL);
    if (turn && (seen || persistent_)) return SHADE_NOW;
    uint prev = vt_slot(prev_page_table[entry >> 6], entry & 63u);
    bool resident = prev != VT_INVALID && prev < pc.capacity;
    uint k = prev * 64u + l.y * 8u + l.x;
    vec4 last = resident ? prev_pool[k] : vec4(vec3(0.0), POOL_NEVER_SHADED);
    bool final_ = last.w == POOL_SHADED || last.w == POOL_CARRIED;
    if (seen && !final_) return SHADE_NOW;
    pool[out_index] = vec4(last.xyz, final_ ? (turn ? POOL_RESERVOIRS_ONLY : POOL_CARRIED) : last.w);
#ifndef SHADE_DIRECT_ONLY
    if (resident) {
        reservoirs[2u * out_index] = prev_reservoirs[2u * k];
        reservoirs[2u * out_index + 1u] = prev_reservoirs[2u * k + 1u];
    } else {
        uvec4 a, b;
        reservoir_pack(reservoir_empty(), a, b);
        reservoirs[2u * out_index] = a;
        reservoirs[2u * out_index + 1u] = b;
    }
#endif
    return resident ? CARRY : WAIT;
}

// 64-texel blocks that start in [base, base + n).
uint blocks_started(uint base, uint n) {
    return (base + n + 63u) / 64u - (base + 63u) / 64u;
}

// The slot's texels to shade, seen (0) and unseen (1), a bit per local texel; where each run
// starts in the list; the texels carried.
shared uint s_shade[2][2];
shared uint s_base[2];
shared uint s_carried;

void main() {
    uint slot = gl_WorkGroupID.x;
    uint local = gl_LocalInvocationIndex;
    uint entry = slot_list[slot];
    if (entry == VT_INVALID) return; // class padding (the whole workgroup)
    if (local < 4u) s_shade[local >> 1][local & 1u] = 0u;
    if (local == 0u) s_carried = 0u;
    barrier();
    uint here = slot * 64u + local;
    bool seen = texel_seen(here);
    uint action = texel_action(entry, seen, in_persistent_layer(entry), here, uvec2(local % 8u, local / 8u));
    uint which = seen ? 0u : 1u;
    if (action == SHADE_NOW) atomicOr(s_shade[which][local >> 5], 1u << (local & 31u));
    if (action == CARRY) atomicAdd(s_carried, 1u);
    barrier();
    if (local == 0u) {
        uint n0 = bitCount(s_shade[0][0]) + bitCount(s_shade[0][1]);
        uint n1 = bitCount(s_shade[1][0]) + bitCount(s_shade[1][1]);
        uint b0 = n0 > 0u ? atomicAdd(shade_list[SHADE_LIST_SEEN], n0) : 0u;
        uint b1 = n1 > 0u ? atomicAdd(shade_list[SHADE_LIST_UNSEEN], n1) : 0u;
        s_base[0] = b0;
        s_base[1] = b1;
        uint seen_blocks = blocks_started(b0, n0), blocks = seen_blocks + blocks_started(b1, n1);
        if (blocks > 0u) atomicAdd(shade_list[SHADE_LIST_SHADE_ARGS], blocks);
        if (seen_blocks > 0u) atomicAdd(shade_list[SHADE_LIST_SPATIAL_ARGS], seen_blocks);
        if (s_carried > 0u) atomicAdd(stats[STAT_CARRIED], s_carried);
        if (n0 + n1 > 0u) atomicAdd(stats[STAT_SHADED], 1u);
    }
    barrier();
    if (action != SHADE_NOW) return;
    uint k = s_base[which] + vt_rank64(s_shade[which][0], s_shade[which][1], local);
    shade_list[SHADE_LIST_HEADER + (seen ? k : 64u * pc.capacity - 1u - k)] = here;
}
