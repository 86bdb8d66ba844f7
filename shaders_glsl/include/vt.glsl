// Virtual-texture addressing: shadels, groups, page table, footprint marking. The GLSL twin of
// `shadel_htex::virtual_texture`. Needs frame.glsl (`pc`).
#ifndef SHADEL_VT_GLSL
#define SHADEL_VT_GLSL

const uint VT_SHADEL = 8u;
const uint VT_GROUP = 8u;
const uint VT_INVALID = 0xffffffffu;

// (group, bit) of the shadel holding texel t, for a virtual texture of `extent` texels.
uvec2 vt_locate(uvec2 t, uint extent) {
    uint gpr = extent / (VT_SHADEL * VT_GROUP);
    uvec2 s = t / VT_SHADEL;
    return uvec2((s.y / VT_GROUP) * gpr + s.x / VT_GROUP, (s.y % VT_GROUP) * VT_GROUP + s.x % VT_GROUP);
}

// Row-major index of the shadel holding texel t (the shadel-owner table's order).
uint vt_shadel_index(uvec2 t, uint extent) {
    uvec2 s = t / VT_SHADEL;
    return s.y * (extent / VT_SHADEL) + s.x;
}

uint vt_class_of(uint count) {
    return count <= 1u ? 0u : uint(findMSB(count - 1u)) + 1u;
}

// The mip bias past every object's coarsest level for any pixel (prez's levels are at least
// −27 + the lod bias, which is at most 16 levels): marking there touches only the persistent
// layer, which always fits.
const uint VT_REMAP_FINAL_BIAS = 64u;

// (need, room): the slots of an allocation of `total` beyond the persistent layer's
// `persistent`, and the slots of `capacity` beside it. Twin: `virtual_texture::beside_persistent`.
uvec2 vt_beside_persistent(uint total, uint persistent, uint capacity) {
    return uvec2(total - min(persistent, total), capacity - min(persistent, capacity));
}

// The mip bias the remap round after an overflowing allocation round `round` (0: the one at
// prez's levels, r + 1: remap round r) marks with, when `total` slots at `bias` were asked of
// `capacity`, `persistent` of them the persistent layer's: past the coarsest level if it is the
// last of `rounds`; else raised by the fewest levels j ≥ 1 for which the rest of the request,
// shrunk 4^j-fold, fits beside the persistent layer. Mostly a lower bound (quads smaller than a
// shadel shrink less, so the next round may overflow again); where the request reaches the
// coarsest levels it shrinks faster, all the way to the persistent layer, and j can be a level
// more than needed (the next frame steps back: vt_start_bias). Twin: `virtual_texture::remap_bias`.
uint vt_remap_bias(uint bias, uint round, uint rounds, uint total, uint persistent, uint capacity) {
    if (round + 1u >= rounds) return VT_REMAP_FINAL_BIAS;
    uvec2 b = vt_beside_persistent(total, persistent, capacity);
    uint need = b.x, room = max(b.y, 1u);
    // need > room·4^j exactly as integers: (need − 1) >> 2j ≥ room.
    uint j = 1u;
    while (j < 15u && ((max(need, 1u) - 1u) >> (2u * j)) >= room) j += 1u;
    return min(bias + j, VT_REMAP_FINAL_BIAS);
}

// Levels an object's mip chain has at most (`shadel_engine::scene_data` refuses more).
const uint VT_MAX_LEVELS = 8u;

// Whether an allocation that fit, `total` slots of `capacity` with `persistent` of them the
// persistent layer's, would still fit one level finer: the rest of the request grown fourfold
// (at most what a level finer asks) beside the persistent layer. Twin:
// `virtual_texture::finer_fits`.
bool vt_finer_fits(uint total, uint persistent, uint capacity) {
    uvec2 b = vt_beside_persistent(total, persistent, capacity);
    return b.x <= b.y / 4u;
}

// Frames a start bias that overflowed is not tried again (`virtual_texture::FINER_HOLD`).
const uint VT_FINER_HOLD = 16u;

// The hold the allocator leaves when a frame's start bias `bias` overflowed (vt_start_bias reads
// it). Twin: `virtual_texture::finer_hold`.
uint vt_finer_hold(uint bias) {
    return (bias << 8) | VT_FINER_HOLD;
}

// The mip bias a frame's prez marks with, from the last frame's final bias, whether that
// allocation would have fit one level finer, and `hold` ((bias that last overflowed at the
// frame's start) << 8 | frames left to avoid it): one level finer (from at most the deepest
// chain's coarsest, VT_MAX_LEVELS − 1) when it would fit and is not held, else the same. A pool
// too small for the view so overflows when the view needs more, not every frame, and where the
// estimate is wrong (a request that is all persistent layer says nothing of the level below) at
// most once per VT_FINER_HOLD frames. Returns the bias; `hold` counts down. Twin:
// `virtual_texture::start_bias`.
uint vt_start_bias(uint last, bool finer_fits, inout uint hold) {
    uint failed = hold >> 8, frames = hold & 0xffu;
    frames = frames > 0u ? frames - 1u : 0u;
    hold = (failed << 8) | frames;
    if (!finer_fits || last == 0u) return last;
    uint finer = min(last, VT_MAX_LEVELS) - 1u;
    return (frames > 0u && finer <= failed) ? last : finer;
}

// Levels the trilinear filter reads at `lod`; l1 = VT_INVALID when only one.
void vt_filter_levels(float lod, uint levels, out uint l0, out uint l1) {
    float maxl = float(max(levels, 1u) - 1u);
    lod = (isnan(lod) || isinf(lod)) ? 0.0 : clamp(lod, 0.0, maxl);
    l0 = uint(floor(lod));
    float t = lod - float(l0);
    l1 = (t > 0.0 && l0 + 1u < levels) ? l0 + 1u : VT_INVALID;
}

// Physical slot of (group, bit) through a page-table entry (base, mask lo, mask hi), or VT_INVALID.
uint vt_slot(uvec4 entry, uint bit) {
    if (entry.x == VT_INVALID) return VT_INVALID;
    uint lo = entry.y, hi = entry.z;
    bool set = bit < 32u ? ((lo >> bit) & 1u) != 0u : ((hi >> (bit - 32u)) & 1u) != 0u;
    if (!set) return VT_INVALID;
    uint rank = bit < 32u ? bitCount(lo & ((1u << bit) - 1u)) : bitCount(lo) + bitCount(hi & ((1u << (bit - 32u)) - 1u));
    return entry.x + rank;
}

// Index of virtual texel t in the physical pool (slot · 64 + texel within the shadel) through
// a page table entry lookup, or VT_INVALID when t is not resident (or the slot is out of range).
// `PT` is the page table array to read.
#define VT_POOL_INDEX(PT, t, extent, capacity) vt_pool_index_of(PT[vt_locate(t, extent).x], t, extent, capacity)
uint vt_pool_index_of(uvec4 entry, uvec2 t, uint extent, uint capacity) {
    uint slot = vt_slot(entry, vt_locate(t, extent).y);
    if (slot == VT_INVALID || slot >= capacity) return VT_INVALID;
    return slot * (VT_SHADEL * VT_SHADEL) + (t.y % VT_SHADEL) * VT_SHADEL + t.x % VT_SHADEL;
}

// Pool w: what a texel holds (shade select and shade write it; virtual_texture::TexelState). A
// texel no pixel reads needs only its reservoirs (the persistent layer's fallback): no direct
// light, no spatial reuse.
const float POOL_NEVER_SHADED = 0.0, POOL_SHADED = 1.0, POOL_CARRIED = 2.0, POOL_RESERVOIRS_ONLY = 3.0;

// Whether the shadel with slot-list entry `entry` ((group << 6) | bit) is shaded in frame `frame`
// when every shadel is shaded once per `interval` frames, the frames staggered by a hash of the
// shadel so that each frame shades about 1/interval of them (Rust twin:
// virtual_texture::shaded_in_frame).
bool vt_shaded_in_frame(uint entry, uint frame, uint interval) {
    if (interval <= 1u) return true;
    uint h = entry * 0x9e3779b9u;
    h ^= h >> 16;
    h *= 0x85ebca6bu;
    h ^= h >> 13;
    return (frame + h) % interval == 0u;
}

// The shade list (shade_select writes it, shade and spatial run over it): a header, then one pool
// index per texel to shade, the seen texels from the front, the persistent layer's unseen ones
// from the back (64 · capacity entries). Header words: the two counts, then the indirect
// dispatches of shade (blocks of 64 of both) and spatial (of the seen). Rust: frame::shade_list.
const uint SHADE_LIST_SEEN = 0u;
const uint SHADE_LIST_UNSEEN = 1u;
const uint SHADE_LIST_SHADE_ARGS = 2u;
const uint SHADE_LIST_SPATIAL_ARGS = 5u;
const uint SHADE_LIST_HEADER = 8u;

// The denoise list (denoise temporal writes it, the à-trous iterations run over it): the pool
// index of every texel a pixel reads that holds final irradiance, after a header with the count
// and the iterations' indirect dispatch (blocks of 64). Rust: frame::denoise_list.
const uint DENOISE_LIST_COUNT = 0u;
const uint DENOISE_LIST_ARGS = 1u;
const uint DENOISE_LIST_HEADER = 4u;

// Place of bit `i` among the set bits of the 64-bit mask (lo, hi): where shade select puts a
// slot's texel to shade within the slot's run of the shade list.
uint vt_rank64(uint lo, uint hi, uint i) {
    return i < 32u ? bitCount(lo & ((1u << i) - 1u)) : bitCount(lo) + bitCount(hi & ((1u << (i - 32u)) - 1u));
}

// Virtual texel of local texel l of the slot with slot-list entry `entry` ((group << 6) | bit).
uvec2 slot_texel(uint entry, uvec2 l) {
    uint g = entry >> 6, bit = entry & 63u;
    uint gpr = pc.extent / (VT_SHADEL * VT_GROUP);
    uvec2 s = uvec2((g % gpr) * VT_GROUP + bit % VT_GROUP, (g / gpr) * VT_GROUP + bit / VT_GROUP);
    return s * VT_SHADEL + l;
}

#endif
