//! os-htex: object-space shading on Htex. What the method decides before any GPU work
//! ([`Plan`]: the layout, the virtual texture, the pool); its frame is the object-space frame
//! ([`crate::object_space`]) over Htex's kernels.

use shadel_htex::virtual_texture::{htex_rects, used_groups, VtGeometry};
use shadel_htex::BakedLayout;
use shadel_scene::Scene;

use crate::object_space::{features_for, PoolPlan, Surface, VtFrame};
use crate::options::{OptionsError, OsHtexOptions};

/// Everything os-htex decides before touching the GPU: the layout, the virtual texture, the pool
/// and whether ReSTIR GI runs.
#[derive(Clone)]
pub struct Plan {
    pub baked: BakedLayout,
    pub vt: VtGeometry,
    /// The persistent layer, the pool's first capacity (the renderer's may follow the
    /// request after) and the slots of the atlas fully resident.
    pub pool: PoolPlan,
    /// ReSTIR GI runs: bounces > 0 and the scene has lights.
    pub gi: bool,
    /// The denoiser runs: asked for, and the scene has lights.
    pub denoise: bool,
}

impl Plan {
    /// Bakes (or takes) the layout and sizes the pool for a `width`×`height` image; `gi`: ReSTIR
    /// GI runs, `denoise`: the denoiser does (`render::RenderPlan` decides both).
    pub fn new(
        scene: &Scene,
        options: &OsHtexOptions,
        (width, height): (u32, u32),
        gi: bool,
        denoise: bool,
    ) -> Result<Self, OptionsError> {
        let baked = options.layout_for(scene).map_err(|e| OptionsError(format!("os-htex: {e}")))?;
        baked.check_scene(scene).map_err(|e| OptionsError(format!("os-htex: {e}")))?;
        // Loaded layouts are validated on load; this also covers layouts built in memory.
        baked.atlas.config.validate().map_err(|e| OptionsError(format!("os-htex: {e}")))?;
        let extent = baked.atlas.config.virtual_extent;
        let vt = VtGeometry { extent };
        let pool =
            PoolPlan::new(&htex_rects(&baked.atlas), &vt, options, (width, height), "os-htex")?;
        Ok(Plan { baked, vt, pool, gi, denoise })
    }

    /// The compile features the scene needs: lights, GI, and the remap rounds where a frame can
    /// overflow the pool.
    pub fn features(&self, lights: usize) -> Vec<String> {
        features_for(self.pool.can_overflow(), lights, self.gi)
    }

    /// Bytes a fully resident atlas would take at the pool's 16 B per texel.
    pub fn resident_bytes(&self) -> u64 {
        self.baked
            .objects
            .iter()
            .map(|o| {
                (0..o.layout.levels)
                    .map(|l| {
                        (o.layout.cols * o.layout.rows) as u64
                            * (o.layout.resolution(l) as u64).pow(2)
                    })
                    .sum::<u64>()
            })
            .sum::<u64>()
            * 16
    }
}

impl Plan {
    /// The frame this plan declares.
    pub fn frame(&self) -> VtFrame {
        VtFrame {
            vt: self.vt,
            groups: used_groups(&htex_rects(&self.baked.atlas), &self.vt),
            capacity: self.pool.capacity,
            persistent_shadels: self.pool.persistent.iter().map(|m| m.count_ones()).sum(),
            gi: self.gi,
            denoise: self.denoise,
            surface: Surface::Htex,
        }
    }
}
