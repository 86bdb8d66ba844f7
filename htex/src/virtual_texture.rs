//! The virtual texture (ARCHITECTURE §1): shadels (8×8 texels) in shadel groups (8×8 shadels, one
//! 64-bit occupancy mask each), the footprint marking of the prez node, the binned chunk
//! allocator that builds the page table, and the tables the shaders need (shadel owners,
//! persistent layer). Every function here is the CPU twin of `shaders_glsl/include/vt.glsl`,
//! `prez.comp` and `allocate.comp`.

use crate::chart::ChartPoint;
use crate::texture::PixelFilter;
use crate::{AtlasLayout, HalfedgeMesh, ObjectLayout};
use glam::{Vec2, Vec3};

/// Texels per shadel side.
pub const SHADEL: u32 = 8;
/// Shadels per group side.
pub const GROUP: u32 = 8;
/// No slot / no owner.
pub const INVALID: u32 = u32::MAX;
/// Size classes of the allocator: 1, 2, 4, …, 64 slots.
pub const CLASSES: usize = 7;

/// The virtual texture's geometry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct VtGeometry {
    /// Side in texels (a multiple of 64).
    pub extent: u32,
}

impl VtGeometry {
    pub fn shadels_per_row(&self) -> u32 {
        self.extent / SHADEL
    }
    pub fn groups_per_row(&self) -> u32 {
        self.extent / (SHADEL * GROUP)
    }
    pub fn group_count(&self) -> u32 {
        self.groups_per_row() * self.groups_per_row()
    }
    /// (group index, bit) of the shadel holding texel (tx, ty).
    #[inline]
    pub fn locate(&self, tx: u32, ty: u32) -> (u32, u32) {
        let (sx, sy) = (tx / SHADEL, ty / SHADEL);
        ((sy / GROUP) * self.groups_per_row() + sx / GROUP, (sy % GROUP) * GROUP + sx % GROUP)
    }
    /// Shadel coordinates of (group, bit).
    #[inline]
    pub fn shadel_of(&self, group: u32, bit: u32) -> (u32, u32) {
        let g = self.groups_per_row();
        ((group % g) * GROUP + bit % GROUP, (group / g) * GROUP + bit / GROUP)
    }
}

/// The size class of a group with `count` marked shadels: slots = 1 << class.
#[inline]
pub fn class_of(count: u32) -> u32 {
    count.max(1).next_power_of_two().trailing_zeros()
}

/// The mip bias past every object's coarsest level for any pixel (prez's levels are at least
/// −27 plus the lod bias, which is at most [`MAX_LOD_BIAS`] levels): marking there touches only
/// the persistent layer, which always fits (`VT_REMAP_FINAL_BIAS` in `vt.glsl`).
pub const REMAP_FINAL_BIAS: u32 = 64;

/// The largest lod bias, either way, that [`REMAP_FINAL_BIAS`] still covers.
pub const MAX_LOD_BIAS: f32 = 16.0;

/// (need, room): the slots of an allocation of `total` beyond the persistent layer's
/// `persistent`, and the slots of `capacity` beside it; what [`remap_bias`] and [`finer_fits`]
/// weigh. Twin of `vt_beside_persistent`.
fn beside_persistent(total: u32, persistent: u32, capacity: u32) -> (u32, u32) {
    (total - persistent.min(total), capacity - persistent.min(capacity))
}

/// The mip bias of the remap round after allocation round `round` (0: the allocation at prez's
/// levels, r + 1: remap round r) overflowed at `bias`, asking `total` slots of `capacity`,
/// `persistent` of them the persistent layer's: [`REMAP_FINAL_BIAS`] if that round is the last of
/// `rounds`; else the bias raised by the fewest levels j ≥ 1 for which the rest of the request,
/// shrunk 4^j-fold, fits beside the persistent layer. Mostly a lower bound (quads smaller than a
/// shadel shrink less, so the last round may still be needed); where the request reaches the
/// coarsest levels it shrinks faster, all the way to the persistent layer, and j can be a level
/// more than needed (the next frame steps back: [`start_bias`]). Twin of `vt_remap_bias`.
///
/// ```
/// use shadel_htex::virtual_texture::{remap_bias, REMAP_FINAL_BIAS};
/// assert_eq!(remap_bias(0, 0, 2, 150, 50, 120), 1); // 100 slots into 70: one level
/// assert_eq!(remap_bias(0, 0, 2, 1050, 50, 120), 2); // 1 000 into 70: two (÷16)
/// assert_eq!(remap_bias(1, 1, 2, 150, 50, 120), REMAP_FINAL_BIAS); // the last round
/// ```
pub fn remap_bias(
    bias: u32,
    round: u32,
    rounds: u32,
    total: u32,
    persistent: u32,
    capacity: u32,
) -> u32 {
    if round + 1 >= rounds {
        return REMAP_FINAL_BIAS;
    }
    let (need, room) = beside_persistent(total, persistent, capacity);
    let room = room.max(1);
    let mut j = 1;
    while j < 15 && (need.max(1) - 1) >> (2 * j) >= room {
        j += 1;
    }
    (bias + j).min(REMAP_FINAL_BIAS)
}

/// Levels an object's mip chain has at most (`VT_MAX_LEVELS`; `scene_data` refuses more).
pub const MAX_LEVELS: u32 = 8;

/// Whether an allocation that fit, `total` slots of `capacity` with `persistent` of them the
/// persistent layer's, would still fit one level finer: the rest of the request grown fourfold
/// (at most what a level finer asks) beside the persistent layer. Twin of `vt_finer_fits`.
///
/// ```
/// use shadel_htex::virtual_texture::finer_fits;
/// assert!(finer_fits(60, 50, 100)); // 10 slots, 4 × 10 ≤ 50 free
/// assert!(!finer_fits(70, 50, 100)); // 20 slots: 80 would not fit
/// ```
pub fn finer_fits(total: u32, persistent: u32, capacity: u32) -> bool {
    let (need, room) = beside_persistent(total, persistent, capacity);
    need <= room / 4
}

/// Frames a start bias that overflowed is not tried again ([`start_bias`]).
pub const FINER_HOLD: u32 = 16;

/// The hold the allocator leaves when a frame's start bias `bias` overflowed: `bias` << 8 |
/// [`FINER_HOLD`] frames ([`start_bias`] reads it). Twin of `vt_finer_hold`.
pub fn finer_hold(bias: u32) -> u32 {
    bias << 8 | FINER_HOLD
}

/// The mip bias a frame's prez marks with, from the last frame's final bias, whether that
/// allocation would have fit a level finer ([`finer_fits`]), and `hold`: (the start bias that
/// last overflowed) << 8 | frames left to avoid it, as [`finer_hold`] sets it when a frame's
/// first allocation overflows. One level finer (from at most
/// [`MAX_LEVELS`]` − 1`, so that [`REMAP_FINAL_BIAS`] steps back at once) when it would fit and
/// is not held, else the same. A pool too small for the view thus overflows when the view needs
/// more, not every frame; where the estimate is wrong (a request that is all persistent layer
/// says nothing of the level below) at most once per [`FINER_HOLD`] frames. Returns the bias and
/// the hold counted down. Twin of `vt_start_bias`.
///
/// ```
/// use shadel_htex::virtual_texture::{finer_hold, start_bias, REMAP_FINAL_BIAS};
/// assert_eq!(start_bias(0, true, 0), (0, 0));
/// assert_eq!(start_bias(3, false, 0), (3, 0));
/// assert_eq!(start_bias(3, true, 0), (2, 0));
/// assert_eq!(start_bias(REMAP_FINAL_BIAS, true, 0), (7, 0));
/// // Bias 2 overflowed 16 frames ago at most: 3 stays, 4 may still step to 3.
/// assert_eq!(start_bias(3, true, finer_hold(2)), (3, 2 << 8 | 15));
/// assert_eq!(start_bias(4, true, finer_hold(2)), (3, 2 << 8 | 15));
/// assert_eq!(start_bias(3, true, 2 << 8 | 1), (2, 2 << 8));
/// ```
pub fn start_bias(last: u32, finer_fits: bool, hold: u32) -> (u32, u32) {
    let (failed, frames) = (hold >> 8, (hold & 0xff).saturating_sub(1));
    let hold = failed << 8 | frames;
    if !finer_fits || last == 0 {
        return (last, hold);
    }
    let finer = last.min(MAX_LEVELS) - 1;
    (if frames > 0 && finer <= failed { last } else { finer }, hold)
}

/// The level prez stores for a pixel whose biased footprint level is `lod`: itself (trilinear:
/// the filter blends the two levels around it), or with `trilinear` off the nearest whole level,
/// so that marking and gather read one level (twin of prez's `texel_lod`).
#[inline]
pub fn texel_lod(lod: f32, trilinear: bool) -> f32 {
    if trilinear {
        lod
    } else {
        (lod + 0.5).floor()
    }
}

/// Calls `mark(group, bit)` for every shadel that a pixel at `p` with `lod` reads: the texels of
/// nonzero bilinear weight in the quads of h, next(h), prev(h), on both trilinear levels, only
/// the face's own half of a crease edge's quad (or, past the coarsest level, the one texel that
/// the pixel's draw `u` picks, [`PixelFilter`]). Mirrors `mark_footprint` in `mark.glsl`.
// The arguments are the GPU function's, one for one.
#[allow(clippy::too_many_arguments)]
pub fn footprint(
    mesh: &HalfedgeMesh,
    filter: PixelFilter,
    layout: &ObjectLayout,
    vt: &VtGeometry,
    p: ChartPoint,
    lod: f32,
    u: f32,
    mut mark: impl FnMut(u32, u32),
) {
    footprint_texels(mesh, filter, layout, p, lod, u, |tx, ty| {
        let (g, b) = vt.locate(tx, ty);
        mark(g, b)
    });
}

/// Calls `mark(x, y)` for every virtual texel a pixel at `p` with `lod` reads (the texels of
/// [`footprint`]'s shadels that it reads; a texel may come more than once). Mirrors prez's
/// `mark_footprint`, which sets these texels' bits in the footprint mask.
pub fn footprint_texels(
    mesh: &HalfedgeMesh,
    filter: PixelFilter,
    layout: &ObjectLayout,
    p: ChartPoint,
    lod: f32,
    u: f32,
    mut mark: impl FnMut(u32, u32),
) {
    filter.texels(mesh, layout.quad_log2, layout.levels, p, lod, u, |level, e, i, j| {
        let [tx, ty] = layout.texel_address(level, e, i, j);
        mark(tx, ty);
    });
}

/// One (object, level) rectangle of the virtual texture: what the shadel owner table and the
/// persistent layer are made of, for any parameterization (Htex quads or a UV atlas).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct VtRect {
    pub object: u32,
    pub level: u32,
    /// Top-left texel (a multiple of [`SHADEL`]).
    pub origin: [u32; 2],
    /// Texels.
    pub size: [u32; 2],
    /// The object's coarsest level (the persistent layer).
    pub coarsest: bool,
}

/// The rectangles of an Htex atlas.
pub fn htex_rects(atlas: &AtlasLayout) -> Vec<VtRect> {
    let mut rects = Vec::new();
    for (o, l) in atlas.objects.iter().enumerate() {
        for level in 0..l.levels {
            rects.push(VtRect {
                object: o as u32,
                level,
                origin: l.level_origin[level as usize],
                size: l.level_size(level),
                coarsest: level + 1 == l.levels,
            });
        }
    }
    rects
}

/// For every shadel of the virtual texture: `(object << 4) | level` of the rectangle it belongs
/// to, or [`INVALID`]. Lets the shade node find what a physical slot holds.
pub fn shadel_owners(rects: &[VtRect], vt: &VtGeometry) -> Vec<u32> {
    let spr = vt.shadels_per_row();
    let mut owner = vec![INVALID; (spr * spr) as usize];
    for r in rects {
        let ([ox, oy], [w, h]) = (r.origin, r.size);
        for sy in oy / SHADEL..(oy + h).div_ceil(SHADEL) {
            for sx in ox / SHADEL..(ox + w).div_ceil(SHADEL) {
                if sx < spr && sy < spr {
                    owner[(sy * spr + sx) as usize] = (r.object << 4) | r.level;
                }
            }
        }
    }
    owner
}

/// Every shadel that holds a texel of one of `rects`, as group masks: what a frame would mark if
/// it read every level of every object at once.
///
/// ```
/// use shadel_htex::virtual_texture::{full_occupancy, VtGeometry, VtRect};
/// let vt = VtGeometry { extent: 1024 };
/// // 20 × 4 texels from (4, 0): shadel columns 0..=2 of the first row, all in group 0.
/// let r = VtRect { object: 0, level: 0, origin: [4, 0], size: [20, 4], coarsest: false };
/// assert_eq!(full_occupancy(&[r], &vt).iter().map(|m| m.count_ones()).sum::<u32>(), 3);
/// ```
pub fn full_occupancy(rects: &[VtRect], vt: &VtGeometry) -> Vec<u64> {
    let mut occ = vec![0u64; vt.group_count() as usize];
    let spr = vt.shadels_per_row();
    for r in rects {
        let ([ox, oy], [w, h]) = (r.origin, r.size);
        for sy in oy / SHADEL..(oy + h).div_ceil(SHADEL).min(spr) {
            for sx in ox / SHADEL..(ox + w).div_ceil(SHADEL).min(spr) {
                let (g, b) = vt.locate(sx * SHADEL, sy * SHADEL);
                occ[g as usize] |= 1 << b;
            }
        }
    }
    occ
}

/// The persistent layer: every shadel of every object's coarsest level, as group masks.
pub fn persistent_occupancy(rects: &[VtRect], vt: &VtGeometry) -> Vec<u64> {
    let coarsest: Vec<VtRect> = rects.iter().filter(|r| r.coarsest).copied().collect();
    full_occupancy(&coarsest, vt)
}

/// Groups of the first rows of groups that hold every rectangle: the per-group passes (clear,
/// allocate) stop there, since no shadel below the atlas's last row can be marked.
///
/// ```
/// use shadel_htex::virtual_texture::{used_groups, VtGeometry, VtRect};
/// let vt = VtGeometry { extent: 1024 }; // 16 × 16 groups of 64 × 64 texels
/// let r = VtRect { object: 0, level: 0, origin: [0, 64], size: [512, 80], coarsest: true };
/// assert_eq!(used_groups(&[r], &vt), 3 * 16); // rows 64..144 end in the third row of groups
/// assert_eq!(used_groups(&[], &vt), 0);
/// ```
pub fn used_groups(rects: &[VtRect], vt: &VtGeometry) -> u32 {
    let rows = rects.iter().map(|r| r.origin[1] + r.size[1]).max().unwrap_or(0);
    rows.div_ceil(SHADEL * GROUP).min(vt.groups_per_row()) * vt.groups_per_row()
}

/// What prez knows about a pixel's hit, in world space.
#[derive(Clone, Copy, Debug)]
pub struct PixelHit {
    /// The hit render triangle.
    pub triangle: [Vec3; 3],
    /// The Htex sub-triangle: centroid, v(h), v(next h) (prez takes them from the hit
    /// triangle's world-space corners, the same points).
    pub chart: [Vec3; 3],
    pub origin: Vec3,
    pub hit: Vec3,
    /// Rays through the pixel centre moved by one pixel in x and in y.
    pub neighbours: [Vec3; 2],
}

/// The Htex mip level of a pixel (prez's `htex_lod`): the pixel footprint, by ray differentials
/// onto the hit triangle's plane, expressed in the sub-triangle basis by least squares, in
/// level-0 texels (2^`quad_log2` per unit); log2 of that. Degenerate cases give `levels` (the
/// coarsest).
///
/// `max_anisotropy` clamps how much the footprint's major axis may coarsen the level beyond its
/// minor axis: the level follows max(major / max_anisotropy, minor), so a grazing view of a
/// surface does not pick a level coarse enough to blend across the surface's edges (1: the
/// major axis, as before). The second value is the minor axis's level alone.
pub fn pixel_lod(p: &PixelHit, quad_log2: u32, levels: u32, max_anisotropy: f32) -> (f32, f32) {
    let (tri, [cf, a, b], origin, hit) = (p.triangle, p.chart, p.origin, p.hit);
    let n = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
    let (e1, e2) = (a - cf, b - cf);
    let (g11, g12, g22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let det = g11 * g22 - g12 * g12;
    let (mut major, mut minor) = (0.0f32, f32::INFINITY);
    for d in p.neighbours {
        let dn = d.dot(n);
        if dn.abs() < 1e-30 {
            return (levels as f32, levels as f32);
        }
        let dp = origin + d * ((hit - origin).dot(n) / dn) - hit;
        let r = Vec2::new(e1.dot(dp), e2.dot(dp));
        let duv = if det > 0.0 {
            Vec2::new(g22 * r.x - g12 * r.y, g11 * r.y - g12 * r.x) / det
        } else {
            Vec2::splat(1e30)
        };
        major = major.max(duv.length());
        minor = minor.min(duv.length());
    }
    let scale = (1u32 << quad_log2) as f32;
    let level = |texels: f32| {
        if texels.is_nan() || texels > 1e30 {
            levels as f32
        } else {
            texels.max(1e-8).log2()
        }
    };
    (level((major / max_anisotropy.max(1.0)).max(minor) * scale), level(minor * scale))
}

/// The level prez stores for a pixel from its biased [`pixel_lod`] pair: `levels` where
/// `coarse_stochastic` and even the footprint's minor axis spans one or more of the coarsest
/// texels (every axis is past the coarsest level: the pixel reads one texel drawn by the
/// filter's weights, `htex::texture::coarse_one_tap`, instead of taps its neighbours do not
/// share); else the filter's level ([`texel_lod`]), at most the coarsest, so that the major axis
/// alone (a grazing view) does not make the gather draw one tap. Mirrors prez's `stored_lod`.
///
/// ```
/// use shadel_htex::virtual_texture::stored_lod;
/// assert_eq!(stored_lod((5.2, 3.0), 4, false, true), 4.0);
/// assert_eq!(stored_lod((5.2, 2.9), 4, false, true), 3.0);
/// assert_eq!(stored_lod((5.2, 3.0), 4, false, false), 3.0);
/// assert_eq!(stored_lod((1.4, 0.2), 4, false, true), 1.0);
/// ```
pub fn stored_lod(
    (lod, minor): (f32, f32),
    levels: u32,
    trilinear: bool,
    coarse_stochastic: bool,
) -> f32 {
    if coarse_stochastic && minor >= levels as f32 - 1.0 {
        return levels as f32;
    }
    texel_lod(lod, trilinear).min(levels.max(1) as f32 - 1.0)
}

/// The result of allocating physical slots for an occupancy.
#[derive(Clone, Debug, PartialEq)]
pub struct Allocation {
    /// Per group: (base slot, mask); base = [`INVALID`] for empty groups.
    pub page_table: Vec<(u32, u64)>,
    /// Per slot: `(group << 6) | bit`, or [`INVALID`] for padding.
    pub slots: Vec<u32>,
    /// Slots used including class padding.
    pub total: u32,
    pub overflow: bool,
}

/// The binned chunk allocator (CPU twin of `allocate.comp`): each non-empty group gets a
/// contiguous run of `1 << class_of(popcount)` slots; runs of one class lie together, classes in
/// increasing order; within a class, groups in index order (the GPU's order within a class
/// depends on scheduling, so tests compare properties, not placement).
pub fn allocate(occupancy: &[u64], capacity: u32) -> Allocation {
    let mut count = [0u32; CLASSES];
    for &m in occupancy {
        if m != 0 {
            count[class_of(m.count_ones()) as usize] += 1;
        }
    }
    let mut base = [0u32; CLASSES];
    let mut total = 0u32;
    for c in 0..CLASSES {
        base[c] = total;
        total += count[c] << c;
    }
    let overflow = total > capacity;
    let mut page_table = vec![(INVALID, 0u64); occupancy.len()];
    let mut slots = vec![INVALID; if overflow { 0 } else { total as usize }];
    if !overflow {
        let mut next = base;
        for (g, &m) in occupancy.iter().enumerate() {
            if m == 0 {
                continue;
            }
            let c = class_of(m.count_ones()) as usize;
            let b = next[c];
            next[c] += 1 << c;
            page_table[g] = (b, m);
            let mut rank = 0;
            for bit in 0..64 {
                if m >> bit & 1 == 1 {
                    slots[(b + rank) as usize] = ((g as u32) << 6) | bit;
                    rank += 1;
                }
            }
        }
    }
    Allocation { page_table, slots, total, overflow }
}

/// Whether the shadel with slot-list entry `entry` (`(group << 6) | bit`) is shaded in frame
/// `frame` (the push constants' frame number) when each shadel is shaded once per `interval`
/// frames, staggered by a hash of the shadel (twin of `vt_shaded_in_frame`).
#[inline]
pub fn shaded_in_frame(entry: u32, frame: u32, interval: u32) -> bool {
    if interval <= 1 {
        return true;
    }
    let mut h = entry.wrapping_mul(0x9e37_79b9);
    h ^= h >> 16;
    h = h.wrapping_mul(0x85eb_ca6b);
    h ^= h >> 13;
    frame.wrapping_add(h).is_multiple_of(interval)
}

/// What a pool texel holds (its w; `POOL_*` in `vt.glsl`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TexelState {
    /// No reservoir, no irradiance: waiting for its first shading.
    NeverShaded = 0,
    /// Shaded this frame for a pixel: final irradiance, resampled by spatial reuse.
    Shaded = 1,
    /// Final irradiance and reservoir carried from last frame.
    Carried = 2,
    /// A reservoir, but no irradiance a pixel may show (shaded while no pixel read it).
    ReservoirsOnly = 3,
}

impl TexelState {
    /// The state pool w `w` encodes.
    pub fn from_pool_w(w: f32) -> Option<TexelState> {
        [
            TexelState::NeverShaded,
            TexelState::Shaded,
            TexelState::Carried,
            TexelState::ReservoirsOnly,
        ]
        .into_iter()
        .find(|s| *s as u32 as f32 == w)
    }

    /// Whether a pixel may show the texel's irradiance without shading it first.
    pub fn is_final(self) -> bool {
        matches!(self, TexelState::Shaded | TexelState::Carried)
    }
}

/// What shade does with a texel in a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TexelAction {
    /// Traces its rays (direct light only when seen).
    Shade,
    /// Copies last frame's texel (no rays).
    Carry,
    /// Not resident last frame and not shaded: written never shaded.
    Wait,
}

/// The shading rule for one texel of the shadel with slot-list entry `entry` in frame `frame`
/// (twin of shade_select.comp's `texel_action`): `seen` when a pixel's filter reads it,
/// `persistent` when its shadel is in the persistent layer, `last` its state last frame (None:
/// not resident then). Returns the action and the state it leaves.
///
/// A seen texel is shaded on its shadel's turn (once per `shade_interval` frames) and whenever it
/// holds no final irradiance; an unseen one of the persistent layer gets its reservoirs on its
/// turn (once per `persistent_interval`); any other is carried or waits. An unseen texel outside
/// the persistent layer is never shaded: on its shadel's turn its irradiance stops being final,
/// so no pixel ever shows irradiance older than `shade_interval` frames.
///
/// ```
/// use shadel_htex::virtual_texture::{texel_action, TexelAction, TexelState};
/// // Every frame is every shadel's turn at interval 1: a seen texel is shaded.
/// assert_eq!(texel_action(7, 3, true, false, Some(TexelState::Carried), (1, 8), false), (TexelAction::Shade, TexelState::Shaded));
/// // A texel nobody reads outside the persistent layer is carried, its irradiance no longer final.
/// assert_eq!(texel_action(7, 3, false, false, Some(TexelState::Shaded), (1, 8), false), (TexelAction::Carry, TexelState::ReservoirsOnly));
/// ```
pub fn texel_action(
    entry: u32,
    frame: u32,
    seen: bool,
    persistent: bool,
    last: Option<TexelState>,
    (shade_interval, persistent_interval): (u32, u32),
    shade_all: bool,
) -> (TexelAction, TexelState) {
    let shaded = if seen { TexelState::Shaded } else { TexelState::ReservoirsOnly };
    let turn = shaded_in_frame(
        entry,
        frame,
        if seen || !persistent { shade_interval } else { persistent_interval },
    );
    let held = last.unwrap_or(TexelState::NeverShaded);
    if shade_all || (turn && (seen || persistent)) || (seen && !held.is_final()) {
        return (TexelAction::Shade, shaded);
    }
    let state = match (held.is_final(), turn) {
        (true, true) => TexelState::ReservoirsOnly,
        (true, false) => TexelState::Carried,
        (false, _) => held,
    };
    (if last.is_some() { TexelAction::Carry } else { TexelAction::Wait }, state)
}

/// The physical slot of (group, bit) through a page-table entry, if resident.
#[inline]
pub fn slot_of(entry: (u32, u64), bit: u32) -> Option<u32> {
    let (base, mask) = entry;
    (base != INVALID && mask >> bit & 1 == 1)
        .then(|| base + (mask & ((1u64 << bit) - 1)).count_ones())
}
