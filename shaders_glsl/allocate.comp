#version 460
// os-htex allocate: the binned chunk allocator. One workgroup: every non-empty shadel group
// (occupancy | persistent layer) gets a contiguous run of 1 << class slots (class = ⌈log2
// popcount⌉), runs of one class together, classes in increasing order. Writes the page table
// (group → base slot, mask), the slot list for shade, and the indirect arguments of shade and
// of the next remap round, and moves each marked shadel's footprint mask into its slot's texel
// mask (shade traces rays only for the texels a pixel reads: shade_select.comp), zeroing the
// footprint mask for the next frame, and records whether the next frame may start a level finer
// (vt_finer_fits). On overflow: raises the mip bias (vt_remap_bias), clears the occupancy and
// the footprint mask for the remap marking, and schedules the next round.
// Twin: `virtual_texture::allocate`.
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "vt.glsl"

layout(local_size_x = 256) in;
layout(set = 0, binding = 0, std430) buffer Occupancy { uint occupancy[]; };
layout(set = 0, binding = 1, std430) readonly buffer PersistentLayer { uint persistent_occ[]; };
layout(set = 0, binding = 2, std430) buffer GroupRanks { uint group_rank[]; };
layout(set = 0, binding = 3, std430) writeonly buffer PageTable { uvec4 page_table[]; };
layout(set = 0, binding = 4, std430) writeonly buffer SlotList { uint slot_list[]; };
layout(set = 0, binding = 5, std430) buffer FrameState { uint frame_state[]; };
// Rounds × (mark x, y, z, allocate x, y, z), then shade (x, y, z).
layout(set = 0, binding = 6, std430) buffer DispatchArgs { uint args[]; };
layout(set = 0, binding = 7, std430) buffer Stats { uint stats[]; };
layout(set = 0, binding = 8, std430) buffer FootprintMask { uint footprint_mask[]; };
layout(set = 0, binding = 9, std430) writeonly buffer TexelMask { uint texel_mask[]; };
// 1: every texel of a shadel a pixel reads is shaded (`OsHtexOptions::whole_shadels`).
layout(constant_id = 0) const uint WHOLE_SHADELS = 0u;


// The lowest set bit of the non-zero 64-bit mask (lo, hi), and the mask without it.
uint lowest_bit(uvec2 m) {
    return m.x != 0u ? uint(findLSB(m.x)) : 32u + uint(findLSB(m.y));
}
uvec2 next_bit(uvec2 m) {
    return m.x != 0u ? uvec2(m.x & (m.x - 1u), m.y) : uvec2(0u, m.y & (m.y - 1u));
}

shared uint counts[8];
shared uint bases[8];
shared uint marked;
shared uint marked_texels;
shared uint persistent_total;
shared uint total;
shared bool overflow;

void main() {
    uint lid = gl_LocalInvocationID.x;
    // This allocator's round (0: the first allocation after prez, r + 1: remap round r, which runs
    // only after round r overflowed) and the mip bias its marking used. Read before the first
    // barrier, written (on overflow) only after the last; one pipeline serves every round.
    uint bias = frame_state[0];
    uint round = frame_state[1];
    if (lid == 0u && round > 0u) atomicAdd(stats[STAT_REMAP_WORK], 1u);
    if (lid < 8u) counts[lid] = 0u;
    if (lid == 0u) {
        marked = 0u;
        marked_texels = 0u;
        persistent_total = 0u;
    }
    barrier();
    for (uint g = lid; g < pc.group_count; g += 256u) {
        uvec2 p = uvec2(persistent_occ[2u * g], persistent_occ[2u * g + 1u]);
        uvec2 m = uvec2(occupancy[2u * g], occupancy[2u * g + 1u]) | p;
        uint n = bitCount(m.x) + bitCount(m.y);
        // The slots the persistent layer alone would take (vt_remap_bias keeps them).
        uint np = bitCount(p.x) + bitCount(p.y);
        if (np > 0u) atomicAdd(persistent_total, 1u << vt_class_of(np));
        if (n > 0u) {
            uint c = vt_class_of(n);
            uint idx = atomicAdd(counts[c], 1u);
            group_rank[g] = (c << 24) | idx;
            atomicAdd(marked, n);
        } else {
            group_rank[g] = VT_INVALID;
        }
    }
    barrier();
    if (lid == 0u) {
        uint running = 0u;
        for (uint c = 0u; c < 7u; ++c) {
            bases[c] = running;
            running += counts[c] << c;
        }
        total = running;
        overflow = running > pc.capacity;
    }
    barrier();
    uint shade_at = args_shade();
    if (!overflow) {
        for (uint g = lid; g < pc.group_count; g += 256u) {
            uint rank_class = group_rank[g];
            if (rank_class == VT_INVALID) {
                page_table[g] = uvec4(VT_INVALID, 0u, 0u, 0u);
                continue;
            }
            uint c = rank_class >> 24;
            uint base = bases[c] + ((rank_class & 0xffffffu) << c);
            uvec2 m = uvec2(occupancy[2u * g] | persistent_occ[2u * g], occupancy[2u * g + 1u] | persistent_occ[2u * g + 1u]);
            page_table[g] = uvec4(base, m.x, m.y, 0u);
            uint rank = 0u, texels = 0u;
            // The set bits in increasing order, one iteration each (not 64 per group: a CPU
            // driver runs a group's lanes until the fullest is done).
            for (uvec2 left = m; (left.x | left.y) != 0u; left = next_bit(left)) {
                uint bit = lowest_bit(left);
                uint slot = base + rank;
                slot_list[slot] = (g << 6) | bit;
                // Only a shadel in the occupancy has footprint bits (a persistent-only one is
                // unseen: all zero).
                uint f = 2u * (g * 64u + bit);
                uvec2 mask = uvec2(footprint_mask[f], footprint_mask[f + 1u]);
                if (WHOLE_SHADELS != 0u && (mask.x | mask.y) != 0u) mask = uvec2(~0u);
                texel_mask[2u * slot] = mask.x;
                texel_mask[2u * slot + 1u] = mask.y;
                footprint_mask[f] = 0u;
                footprint_mask[f + 1u] = 0u;
                texels += bitCount(mask.x) + bitCount(mask.y);
                rank += 1u;
            }
            for (uint k = rank; k < (1u << c); ++k) slot_list[base + k] = VT_INVALID;
            if (texels > 0u) atomicAdd(marked_texels, texels);
        }
        barrier();
        if (lid == 0u) {
            args[shade_at] = total;
            args[shade_at + 1u] = 1u;
            args[shade_at + 2u] = 1u;
            for (uint r = round; r < pc.rounds; ++r) {
                args[args_mark(r)] = 0u; args[args_mark(r) + 1u] = 1u; args[args_mark(r) + 2u] = 1u;
                args[args_allocate(r)] = 0u; args[args_allocate(r) + 1u] = 1u; args[args_allocate(r) + 2u] = 1u;
            }
            stats[STAT_MARKED] = marked;
            // What shade will trace rays for: nothing in a scene without lights (shade is culled).
            stats[STAT_MARKED_TEXELS] = pc.light_count > 0u ? marked_texels : 0u;
            stats[STAT_ALLOCATED] = total;
            stats[STAT_BIAS] = bias;
            // Tells the next frame's clear whether to try a level finer (vt_start_bias).
            frame_state[2] = vt_finer_fits(total, persistent_total, pc.capacity) ? 1u : 0u;
        }
    } else {
        for (uint g = lid; g < pc.group_count; g += 256u) {
            page_table[g] = uvec4(VT_INVALID, 0u, 0u, 0u);
            uvec2 m = uvec2(occupancy[2u * g], occupancy[2u * g + 1u]);
            for (uvec2 left = m; (left.x | left.y) != 0u; left = next_bit(left)) {
                uint f = 2u * (g * 64u + lowest_bit(left));
                footprint_mask[f] = 0u;
                footprint_mask[f + 1u] = 0u;
            }
            occupancy[2u * g] = 0u;
            occupancy[2u * g + 1u] = 0u;
        }
        if (lid == 0u) {
            uint next_bias = vt_remap_bias(bias, round, pc.rounds, total, persistent_total, pc.capacity);
            frame_state[0] = next_bias;
            frame_state[1] = round + 1u;
            // The frame's start bias did not fit: later frames avoid it for a while.
            if (round == 0u) frame_state[3] = vt_finer_hold(bias);
            args[shade_at] = 0u;
            args[shade_at + 1u] = 1u;
            args[shade_at + 2u] = 1u;
            for (uint r = round; r < pc.rounds; ++r) {
                bool next = r == round;
                args[args_mark(r)] = next ? (pc.cam.size.x + 7u) / 8u : 0u;
                args[args_mark(r) + 1u] = next ? (pc.cam.size.y + 7u) / 8u : 1u;
                args[args_mark(r) + 2u] = 1u;
                args[args_allocate(r)] = next ? 1u : 0u;
                args[args_allocate(r) + 1u] = 1u;
                args[args_allocate(r) + 2u] = 1u;
            }
            stats[STAT_OVERFLOWS] += 1u;
            stats[STAT_BIAS] = next_bias;
            stats[STAT_MARKED] = marked;
            stats[STAT_ALLOCATED] = 0u;
        }
    }
}
