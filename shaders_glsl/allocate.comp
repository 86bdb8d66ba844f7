#version 460
// os-htex allocate: the binned chunk allocator. One workgroup: every non-empty shadel group
// (occupancy | persistent layer) gets a contiguous run of 1 << class slots (class = ⌈log2
// popcount⌉), runs of one class together, classes in increasing order. Writes the page table
// (group → base slot, mask), the slot list for shade, and the indirect arguments of shade and
// of the next remap round. On overflow: raises the mip bias, clears the occupancy for the
// remap marking, and schedules the next round. Twin: `virtual_texture::allocate`.
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "vt.glsl"

layout(local_size_x = 256) in;
layout(set = 0, binding = 0, std430) buffer Occupancy { uint occupancy[]; };
layout(set = 0, binding = 1, std430) readonly buffer Persistent { uint persistent_occ[]; };
layout(set = 0, binding = 2, std430) buffer Scratch { uint group_rank[]; };
layout(set = 0, binding = 3, std430) writeonly buffer PageTable { uvec4 page_table[]; };
layout(set = 0, binding = 4, std430) writeonly buffer SlotList { uint slot_list[]; };
layout(set = 0, binding = 5, std430) buffer FrameState { uint frame_state[]; };
// Rounds × (mark x, y, z, allocate x, y, z), then shade (x, y, z).
layout(set = 0, binding = 6, std430) buffer Args { uint args[]; };
layout(set = 0, binding = 7, std430) buffer Stats { uint stats[]; };


shared uint counts[8];
shared uint bases[8];
shared uint marked;
shared uint total;
shared bool overflow;

void main() {
    uint lid = gl_LocalInvocationID.x;
    // This allocator's round (0: the first allocation after prez): round r runs only after r
    // overflows, each of which raised the bias in frame_state[0] by one. Read before the first
    // barrier, written (on overflow) only after the last; one pipeline serves every round.
    uint round = frame_state[0];
    if (lid == 0u && round > 0u) atomicAdd(stats[STAT_REMAP_WORK], 1u);
    if (lid < 8u) counts[lid] = 0u;
    if (lid == 0u) marked = 0u;
    barrier();
    for (uint g = lid; g < pc.group_count; g += 256u) {
        uvec2 m = uvec2(occupancy[2u * g] | persistent_occ[2u * g], occupancy[2u * g + 1u] | persistent_occ[2u * g + 1u]);
        uint n = bitCount(m.x) + bitCount(m.y);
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
            uint rank = 0u;
            for (uint bit = 0u; bit < 64u; ++bit) {
                bool set = bit < 32u ? ((m.x >> bit) & 1u) != 0u : ((m.y >> (bit - 32u)) & 1u) != 0u;
                if (set) {
                    slot_list[base + rank] = (g << 6) | bit;
                    rank += 1u;
                }
            }
            for (uint k = rank; k < (1u << c); ++k) slot_list[base + k] = VT_INVALID;
        }
        if (lid == 0u) {
            args[shade_at] = total;
            args[shade_at + 1u] = 1u;
            args[shade_at + 2u] = 1u;
            for (uint r = round; r < pc.rounds; ++r) {
                args[args_mark(r)] = 0u; args[args_mark(r) + 1u] = 1u; args[args_mark(r) + 2u] = 1u;
                args[args_allocate(r)] = 0u; args[args_allocate(r) + 1u] = 1u; args[args_allocate(r) + 2u] = 1u;
            }
            stats[STAT_MARKED] = marked;
            stats[STAT_ALLOCATED] = total;
            stats[STAT_BIAS] = frame_state[0];
        }
    } else {
        for (uint g = lid; g < pc.group_count; g += 256u) {
            page_table[g] = uvec4(VT_INVALID, 0u, 0u, 0u);
            occupancy[2u * g] = 0u;
            occupancy[2u * g + 1u] = 0u;
        }
        if (lid == 0u) {
            frame_state[0] += 1u;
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
            stats[STAT_BIAS] = frame_state[0];
            stats[STAT_MARKED] = marked;
            stats[STAT_ALLOCATED] = 0u;
        }
    }
}
