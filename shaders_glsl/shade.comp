#version 460
// os-htex shade: one 8×8 workgroup per allocated slot. Each texel maps back to (object, level,
// quad, texel) → (halfedge, u, v) → world position and normal, and gets direct irradiance by
// next-event estimation to the emissive triangles (sampled by power) with shadow ray queries.
// With bounces > 0 it also builds the texel's ReSTIR GI reservoir: one cosine-sampled initial
// path, the same virtual texel's reservoir from last frame (found through last frame's page
// table: no motion vectors), or, where the texel was not resident, the co-located reservoir of
// the persistent layer. Stores irradiance without albedo (the gather applies it), sanitized.
// The `shade_direct` variant (ReSTIR GI off) has no reservoir bindings, so a graph without GI
// allocates no reservoirs.
// The `_uv` variants shade os-uv's atlas texels (uv_surface.glsl) with the same code.
// Only texels a pixel reads are shaded for pixels: *seen* texels, their bits in the slot's texel
// mask (mark_texels). With a shade interval N > 1 a seen texel is shaded once every N frames
// (staggered per shadel, vt_shaded_in_frame), a texel of the persistent layer no pixel reads
// every P frames (its reservoirs only: w = 3, no direct light, no spatial reuse); in the other
// frames a texel that was resident last frame carries its final irradiance and reservoir from
// last frame's pool through last frame's page table, traces nothing, and is flagged (pool w = 2)
// so that spatial reuse leaves it alone. A new texel no pixel reads waits (w = 0: never shaded).
// A seen texel without final irradiance (never shaded, or reservoirs only) is shaded at once.
// An unseen texel outside the persistent layer is never shaded; on its shadel's turn its
// irradiance stops counting as final (w = 3), so none a pixel reads is older than N frames.
// The texels to shade are compacted to the first invocations of the workgroup: a CPU driver runs
// 8 lanes at a time, and a lane group with nothing to shade then costs nothing.
// Twin of the rule: virtual_texture::texel_action.
// variant: shade_direct -DSHADE_DIRECT_ONLY
// variant: shade_uv -DUV_ATLAS
// variant: shade_direct_uv -DSHADE_DIRECT_ONLY -DUV_ATLAS
#extension GL_EXT_ray_query : require
#extension GL_GOOGLE_include_directive : require
#include "frame.glsl"
#include "scene.glsl"
#include "vt.glsl"

layout(local_size_x = 8, local_size_y = 8) in;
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
#else
layout(set = 0, binding = 3, std430) readonly buffer PrevPageTable { uvec4 prev_page_table[]; };
layout(set = 0, binding = 4, std430) readonly buffer PrevPool { vec4 prev_pool[]; };
layout(set = 0, binding = 5, std430) readonly buffer TexelMask { uint texel_mask[]; };
layout(set = 0, binding = 6, std430) readonly buffer PersistentLayer { uint persistent_layer[]; };
#endif

#include "objects.glsl"
#include "path.glsl"
#include "reservoir.glsl"
#ifdef UV_ATLAS
#include "uv_surface.glsl"
#else
#include "texel.glsl"
#endif
#include "restir.glsl"

// Temporal M cap (specialization constant; 20 by default).
layout(constant_id = 0) const uint M_CAP = 20u;
// Frames between two shadings of a texel a pixel reads (1: every frame), and of a texel of the
// persistent layer no pixel reads (unseen).
layout(constant_id = 1) const uint SHADE_INTERVAL = 1u;
layout(constant_id = 2) const uint PERSISTENT_INTERVAL = 1u;

// Whether a pixel's filter reads pool texel `index` this frame (mark_texels set its bit).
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

// Decides for local texel `l` (pool index `out_index`) of the slot with entry `entry`; unless it
// is shaded now, writes it: carried from last frame (resident then) or waiting, never shaded.
uint carry_from_last_frame(uint entry, bool seen, bool persistent_, uint out_index, uvec2 l) {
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

#ifndef SHADE_DIRECT_ONLY
// Last frame's reservoir of virtual texel t, if it was resident.
bool previous_reservoir(uvec2 t, out Reservoir r) {
    uint k = VT_POOL_INDEX(prev_page_table, t, pc.extent, pc.capacity);
    if (k == VT_INVALID) return false;
    k *= 2u;
    r = reservoir_unpack(prev_reservoirs[k], prev_reservoirs[k + 1u]);
    return r.m > 0.0;
}
#endif

// The slot's texels to shade (a bit per local texel), and the k-th of them.
shared uint s_shade[2];
shared uint s_order[64];
shared uint s_carried;

void main() {
    uint slot = gl_WorkGroupID.x;
    uint local = gl_LocalInvocationIndex;
    uint entry = slot_list[slot];
    if (entry == VT_INVALID) return; // class padding (the whole workgroup)
    if (local < 2u) s_shade[local] = 0u;
    if (local == 0u) s_carried = 0u;
    barrier();
    uint here = slot * 64u + local;
    uint action = carry_from_last_frame(entry, texel_seen(here), in_persistent_layer(entry), here, gl_LocalInvocationID.xy);
    if (action == SHADE_NOW) atomicOr(s_shade[local >> 5], 1u << (local & 31u));
    if (action == CARRY) atomicAdd(s_carried, 1u);
    barrier();
    uint lo = s_shade[0], hi = s_shade[1];
    uint count = bitCount(lo) + bitCount(hi);
    if (action == SHADE_NOW) s_order[vt_rank64(lo, hi, local)] = local;
    barrier();
    if (local == 0u) {
        if (s_carried > 0u) atomicAdd(stats[STAT_CARRIED], s_carried);
        if (count > 0u) atomicAdd(stats[STAT_SHADED], 1u);
    }
    if (local >= count) return;
    uint texel = s_order[local];
    uvec2 l = uvec2(texel % 8u, texel / 8u);
    uint out_index = slot * 64u + texel;
    bool seen = texel_seen(out_index);
    TexelPoint tp = decode_texel(slot_texel(entry, l));
    vec3 e_sum = vec3(0.0);
    Reservoir res = reservoir_empty();
    uint bounces = frame_bounces();
    if (tp.valid) {
        vec3 p = tp.position, n = tp.normal;
        uvec2 t = tp.virtual_texel;
        uint seed = rng_seed(t.y * pc.extent + t.x, pc.frame, 0x5eedu);
        if (seen) e_sum = direct_irradiance(p, n, seed);
        atomicAdd(stats[STAT_SHADED_TEXELS], 1u);

#ifndef SHADE_DIRECT_ONLY
        if (bounces > 0u) {
            res.receiver_normal = n;
            float w_sum = 0.0;
            uint levels = g_obj.levels;
            restir_initial(res, w_sum, p, n, bounces, seed);
            // Temporal: this virtual texel last frame.
            Reservoir prev;
            bool have = previous_reservoir(t, prev) && dot(prev.receiver_normal, n) > 0.9;
            float reconnect = 1.0;
            if (!have && frame_fallback() && tp.level + 1u < levels) {
                // The path moved g_obj; loaded again only here (a 240-byte gather per lane on
                // a CPU driver), where the texel has no history.
                g_obj = objects[tp.object];
#ifdef UV_ATLAS
                g_uv = uv_objects[tp.object];
#endif
                // Persistent-layer fallback: the co-located texel of the coarsest level.
                uvec2 tc;
                TexelPoint q;
                if (persistent_texel(tp, tc, q) && previous_reservoir(tc, prev)) {
                    reconnect = reconnection_jacobian(q.position, p, prev.position, prev.normal);
                    have = reconnect >= 0.1 && reconnect <= 10.0 && dot(q.normal, n) > 0.9;
                }
            }
            if (have) restir_temporal(res, w_sum, prev, reconnect, p, n, M_CAP, seed);
            restir_finish(res, w_sum, p, n);
        }
#endif
    }
    if (!all_finite(e_sum)) {
        atomicAdd(stats[STAT_SANITIZED], 1u);
        e_sum = vec3(0.0);
    }
    if (!reservoir_finite(res)) {
        atomicAdd(stats[STAT_SANITIZED], 1u);
        res = reservoir_empty();
    }
    pool[out_index] = vec4(e_sum, seen ? POOL_SHADED : POOL_RESERVOIRS_ONLY);
#ifndef SHADE_DIRECT_ONLY
    uvec4 a, b;
    reservoir_pack(res, a, b);
    reservoirs[2u * out_index] = a;
    reservoirs[2u * out_index + 1u] = b;
#endif
    COUNT_RAYS();
}
