//! os-htex end to end on lavapipe with synchronization validation: prez marking against its
//! Rust twin, the allocator's invariants, remap on a pool that is too small, the previous page
//! table, and direct lighting against the CPU reference.
mod common;

use shadel::engine::object_space::OsHtexOptions;
use shadel::engine::options::DirectLight;
use shadel::engine::render::Renderer;
use shadel::engine::scene::Scene;

fn cornell() -> Scene {
    Scene::load(common::repo("scenes/cornell.toml")).unwrap()
}

/// Every scene in the repository renders with finite pixels, nothing sanitized (ReSTIR GI on, two
/// bounces, three frames so temporal and spatial reuse run) and no texel the gather needed left
/// unshaded.
#[test]
fn every_scene_renders_clean() {
    let ctx = common::gpu();
    let mut scenes: Vec<_> = std::fs::read_dir(common::repo("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    for path in scenes {
        let scene = Scene::load(&path).unwrap();
        let mut r = common::os_htex(&ctx, &scene, 32, 32, |o| {
            o.samples = 1;
            o.bounces = 2;
        });
        let mut f = r.render_frame().unwrap();
        for _ in 0..2 {
            let next = r.render_frame().unwrap();
            assert_eq!(next.stats.sanitized, 0, "{}", path.display());
            f = next;
        }
        eprintln!("{}: {:?}", path.display(), f.stats);
        assert!(f.stats.covered_pixels > 0, "{}", path.display());
        assert_eq!((f.stats.sanitized, f.stats.gather_misses), (0, 0), "{}", path.display());
        assert!(
            f.image.iter().all(|p| p.iter().all(|c| c.is_finite() && *c >= 0.0)),
            "{}",
            path.display()
        );
    }
    common::finish(ctx);
}

#[test]
fn direct_lighting_matches_cpu_reference() {
    use shadel::engine::reference::{rel_mse, render_direct, CpuScene};
    let ctx = common::gpu();
    let scene = cornell();
    let mut r = common::os_htex(&ctx, &scene, 64, 64, |o| {
        o.samples = 4;
    });
    let frames = 16;
    let mut accum = vec![[0.0f32; 4]; 64 * 64];
    for _ in 0..frames {
        let f = r.render_frame().unwrap();
        assert_eq!(f.stats.gather_misses, 0);
        for (a, p) in accum.iter_mut().zip(&f.image) {
            for c in 0..3 {
                a[c] += p[c] / frames as f32;
            }
        }
    }
    let frame = scene.camera.frame(64, 64);
    let reference =
        render_direct(&scene, &CpuScene::new(&scene), &r.scene_data.lights, &frame, 512, 1);
    let e = rel_mse(&accum, &reference);
    eprintln!("relMSE {e:.5}");
    common::finish(ctx);
    assert!(e <= 0.01, "relMSE {e}");
}

fn page_table(r: &Renderer, previous: bool) -> Vec<(u32, u64)> {
    let raw: Vec<[u32; 4]> =
        bytemuck::pod_collect_to_vec(&r.read_graph_buffer("page table", previous).unwrap());
    raw.iter().map(|e| (e[0], e[1] as u64 | (e[2] as u64) << 32)).collect()
}

/// The page table's masks are exactly the Rust twin's footprint marks of prez's visibility
/// buffer, plus the persistent layer; no remap work without overflow.
#[test]
fn prez_marking_matches_rust_twin() {
    use shadel::engine::frame::pixel_random;
    use shadel::engine::htex::chart::triangle_to_halfedge;
    use shadel::engine::virtual_texture::{
        footprint, htex_rects, persistent_occupancy, used_groups,
    };
    let ctx = common::gpu();
    for scene in [cornell(), Scene::load(common::repo("scenes/table.toml")).unwrap()] {
        let mut r = common::os_htex(&ctx, &scene, 48, 40, |_| {});
        let f = r.render_frame().unwrap();
        assert_eq!(
            (f.stats.bias, f.stats.overflows, f.stats.remap_work),
            (0, 0, 0),
            "no overflow, no remap work"
        );
        let vis = r.visibility().unwrap();
        let mut occ = persistent_occupancy(
            &htex_rects(&r.os_htex().unwrap().baked.atlas),
            &r.os_htex().unwrap().vt,
        );
        let mut lods = 0.0f64;
        for (i, v) in vis.iter().enumerate().filter(|(_, v)| v.is_hit()) {
            let o = &r.os_htex().unwrap().baked.objects[v.instance as usize];
            let Some(p) =
                triangle_to_halfedge(&o.mesh, v.triangle, [1.0 - v.b1 - v.b2, v.b1, v.b2])
            else {
                continue;
            };
            assert!(v.lod.is_finite());
            lods += v.lod as f64;
            let u = pixel_random([i as u32 % 48, i as u32 / 48], 48, r.frame_seed());
            footprint(
                &o.mesh,
                shadel::engine::object_space::OsHtexOptions::default().pixel_filter(),
                &o.layout,
                &r.os_htex().unwrap().vt,
                p,
                v.lod,
                u,
                |g, b| occ[g as usize] |= 1 << b,
            );
        }
        let gpu = page_table(&r, false);
        // The allocator visits the groups of the atlas's rows; the others hold nothing.
        let used =
            used_groups(&htex_rects(&r.os_htex().unwrap().baked.atlas), &r.os_htex().unwrap().vt)
                as usize;
        assert!(0 < used && used < gpu.len(), "{used} of {} groups", gpu.len());
        let mut differ = 0;
        for (g, (&want, &(base, mask))) in occ.iter().zip(&gpu).enumerate() {
            if want != mask {
                differ += 1;
                eprintln!("group {g}: rust {want:#x} gpu {mask:#x}");
            }
            if g < used {
                assert_eq!(base == u32::MAX, mask == 0);
            }
        }
        eprintln!(
            "{}: {} groups, mean lod {:.2}, {} marked",
            scene.name,
            gpu.len(),
            lods / f.stats.covered_pixels as f64,
            f.stats.marked_shadels
        );
        assert_eq!(differ, 0);
        assert_eq!(f.stats.marked_shadels, occ.iter().map(|m| m.count_ones()).sum::<u32>());
    }
    common::finish(ctx);
}

/// The GPU allocator on random occupancy: every marked shadel gets a unique slot, runs never
/// overlap, the slot list maps back, the total equals the twin's, each slot's texel mask is its
/// shadel's footprint mask (all ones with whole shadels, none for the persistent layer's alone)
/// and the footprint mask is left zero; too small a pool overflows cleanly (no page-table entry,
/// occupancy and footprint mask cleared, the bias raised as its twin says, the next round
/// scheduled, none after the last).
#[test]
fn allocator_on_random_occupancy() {
    use rand::{Rng, SeedableRng};
    use shadel::engine::frame::FramePush;
    use shadel::engine::gpu::{vk, Binding, BindingKind, ComputePipeline};
    use shadel::engine::object_space::REMAP_ROUNDS;
    use shadel::engine::virtual_texture::{
        allocate, class_of, finer_fits, finer_hold, remap_bias, slot_of, REMAP_FINAL_BIAS,
    };
    use shadel::engine::visibility::GpuCameraFrame;
    let ctx = common::gpu();
    let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
    let pipelines = [0, 1].map(|whole| {
        ComputePipeline::new(
            &ctx,
            "allocate",
            shadel::engine::shaders::ALLOCATE,
            &[BindingKind::StorageBuffer; 10],
            std::mem::size_of::<FramePush>() as u32,
            &[("WHOLE_SHADELS", whole)],
        )
        .unwrap()
    });
    let mut rng = rand::rngs::SmallRng::seed_from_u64(42);
    let groups = 4096u32;
    let (mut jumps, mut finer) = (Vec::new(), Vec::new());
    for (trial, density) in [0.002f64, 0.05, 0.5].into_iter().enumerate() {
        let occ: Vec<u64> = (0..groups)
            .map(|_| {
                if rng.gen_bool((density * 20.0).min(1.0)) {
                    (0..64).filter(|_| rng.gen_bool(density)).fold(0u64, |m, b| m | 1 << b)
                        | if rng.gen_bool(0.1) { u64::MAX } else { 0 }
                } else {
                    0
                }
            })
            .collect();
        let persistent: Vec<u64> =
            (0..groups).map(|g| if g % 97 == 0 { 1 << (g % 64) } else { 0 }).collect();
        let union: Vec<u64> = occ.iter().zip(&persistent).map(|(a, b)| a | b).collect();
        // Prez's texel bits: some for every shadel in the occupancy, none elsewhere.
        let footprint: Vec<u64> = (0..64 * groups as usize)
            .map(|i| {
                if occ[i / 64] >> (i % 64) & 1 == 1 {
                    rng.gen::<u64>() | 1 << rng.gen_range(0..64)
                } else {
                    0
                }
            })
            .collect();
        let twin = allocate(&union, u32::MAX);
        let whole = trial == 1;
        let pipeline = &pipelines[whole as usize];
        let persistent_slots = allocate(&persistent, u32::MAX).total;
        // (capacity, allocation round): a fit and a fit with room for a level finer, overflows by
        // one slot and by twentyfold in the first round, and by one slot in the later rounds.
        let small = persistent_slots + (twin.total - persistent_slots) / 20;
        let over = twin.total.saturating_sub(1).max(1);
        let roomy = persistent_slots + 4 * (twin.total - persistent_slots) + 1;
        for (capacity, round) in [
            (twin.total + 5, 0),
            (roomy, 0),
            (over, 0),
            (small.max(1), 0),
            (over, 1),
            (over, REMAP_ROUNDS),
        ] {
            let up = |name: &str, bytes: &[u8]| ctx.upload_buffer(name, storage, bytes).unwrap();
            let b_occ = up("occupancy", bytemuck::cast_slice(&occ));
            let b_per = up("persistent", bytemuck::cast_slice(&persistent));
            let b_scr = up("scratch", &vec![0u8; 4 * groups as usize]);
            let b_pt = up("page table", &vec![0xabu8; 16 * groups as usize]);
            let b_slots = up("slots", &vec![0xcdu8; 4 * capacity as usize + 4]);
            let bias = 3 * round;
            let b_fs = up("frame state", bytemuck::cast_slice(&[bias, round, 0, 0]));
            let b_args = up("args", &vec![0u8; 4 * (6 * REMAP_ROUNDS as usize + 4)]);
            let b_stats = up("stats", &[0u8; 64]);
            let b_foot = up("footprint mask", bytemuck::cast_slice(&footprint));
            let b_mask = up("texel mask", &vec![0xefu8; 8 * capacity as usize]);
            let bufs = [
                &b_occ, &b_per, &b_scr, &b_pt, &b_slots, &b_fs, &b_args, &b_stats, &b_foot, &b_mask,
            ];
            let set = pipeline
                .descriptor_set(&bufs.iter().map(|b| Binding::Storage(b)).collect::<Vec<_>>())
                .unwrap();
            let cam = GpuCameraFrame {
                origin: [0.0; 4],
                forward: [0.0; 4],
                right: [0.0; 4],
                up: [0.0; 4],
                size: [64, 32],
                jitter: [0.0; 2],
            };
            let push = FramePush {
                cam,
                frame: 0,
                capacity,
                extent: 4096,
                light_count: 1,
                samples: 1,
                group_count: groups,
                rounds: REMAP_ROUNDS,
                flags: 0,
                bounces: 0,
                crease_cos: -1.0,
                offset_scale: 1.0,
            };
            ctx.submit_once(|cmd| {
                pipeline.dispatch(cmd, set, bytemuck::bytes_of(&push), [1, 1, 1]);
                ctx.full_barrier(cmd);
            })
            .unwrap();
            let pt: Vec<[u32; 4]> = ctx.read_pod(&b_pt).unwrap();
            let slots: Vec<u32> = ctx.read_pod(&b_slots).unwrap();
            let args: Vec<u32> = ctx.read_pod(&b_args).unwrap();
            let fs: Vec<u32> = ctx.read_pod(&b_fs).unwrap();
            let stats: Vec<u32> = ctx.read_pod(&b_stats).unwrap();
            let texel_mask: Vec<u64> = ctx.read_pod(&b_mask).unwrap();
            assert!(
                ctx.read_pod::<u64>(&b_foot).unwrap().iter().all(|&m| m == 0),
                "trial {trial}: footprint mask left zero"
            );
            let shade = &args[6 * REMAP_ROUNDS as usize..6 * REMAP_ROUNDS as usize + 3];
            if capacity >= twin.total {
                assert_eq!(shade, &[twin.total, 1, 1], "trial {trial}: shade dispatch");
                let want = finer_fits(twin.total, persistent_slots, capacity);
                assert_eq!(
                    fs[2], want as u32,
                    "trial {trial}, capacity {capacity}: whether a level finer would fit"
                );
                finer.push(want);
                assert_eq!(args[0], 0, "no remap scheduled");
                let mut owner = vec![u32::MAX; twin.total as usize];
                let (mut marked, mut marked_texels) = (0u32, 0u32);
                for (g, e) in pt.iter().enumerate() {
                    let mask = e[1] as u64 | (e[2] as u64) << 32;
                    assert_eq!(mask, union[g], "group {g}: mask");
                    if mask == 0 {
                        assert_eq!(e[0], u32::MAX);
                        continue;
                    }
                    let run = 1u32 << class_of(mask.count_ones());
                    assert!(e[0] + run <= twin.total, "group {g}: run leaves the allocation");
                    for k in 0..run {
                        assert_eq!(
                            owner[(e[0] + k) as usize],
                            u32::MAX,
                            "group {g}: slot {} taken twice",
                            e[0] + k
                        );
                        owner[(e[0] + k) as usize] = g as u32;
                    }
                    for bit in 0..64 {
                        if let Some(s) = slot_of((e[0], mask), bit) {
                            assert_eq!(
                                slots[s as usize],
                                (g as u32) << 6 | bit,
                                "slot list maps back"
                            );
                            let f = footprint[g * 64 + bit as usize];
                            let want = if whole && f != 0 { u64::MAX } else { f };
                            assert_eq!(
                                texel_mask[s as usize], want,
                                "group {g} bit {bit}: texel mask (whole shadels {whole})"
                            );
                            marked_texels += want.count_ones();
                            marked += 1;
                        }
                    }
                }
                assert_eq!(marked, union.iter().map(|m| m.count_ones()).sum::<u32>());
                let valid =
                    slots[..twin.total as usize].iter().filter(|&&s| s != u32::MAX).count() as u32;
                assert_eq!(valid, marked, "padding slots are marked invalid");
                assert_eq!(
                    stats[shadel::engine::frame::Stat::MarkedTexels as usize],
                    marked_texels,
                    "marked texels counted"
                );
            } else {
                assert_eq!(shade[0], 0, "trial {trial}: nothing shaded on overflow");
                assert!(pt.iter().all(|e| e[0] == u32::MAX));
                assert!(
                    ctx.read_pod::<u64>(&b_occ).unwrap().iter().all(|&m| m == 0),
                    "occupancy cleared for remap"
                );
                let want =
                    remap_bias(bias, round, REMAP_ROUNDS, twin.total, persistent_slots, capacity);
                assert_eq!((fs[0], fs[1]), (want, round + 1), "trial {trial}, capacity {capacity}, round {round}: bias raised as the twin does");
                // A frame's first allocation that overflows holds its start bias off.
                assert_eq!(
                    fs[3],
                    if round == 0 { finer_hold(bias) } else { 0 },
                    "trial {trial}, round {round}: hold"
                );
                assert!(
                    want > bias && (round + 1 < REMAP_ROUNDS || want == REMAP_FINAL_BIAS),
                    "round {round}: bias {bias} → {want}"
                );
                jumps.push(want - bias);
                for (r, a) in args[..6 * REMAP_ROUNDS as usize].chunks(6).enumerate() {
                    let r = r as u32;
                    // Earlier rounds are left as they were (zero here); remap round `round` is
                    // scheduled over the 64×32 pixels (8×4 workgroups), later ones stay off.
                    let expected: &[u32] = if r < round {
                        &[0; 6]
                    } else if r == round {
                        &[8, 4, 1, 1, 1, 1]
                    } else {
                        &[0, 1, 1, 0, 1, 1]
                    };
                    assert_eq!(
                        a, expected,
                        "trial {trial}, round {round}: remap round {r}'s dispatches"
                    );
                }
            }
        }
    }
    // The first round's estimate took more than one level for the twentyfold overflows.
    assert!(jumps.iter().any(|&j| (2..REMAP_FINAL_BIAS).contains(&j)), "jumps {jumps:?}");
    assert!(finer.contains(&true) && finer.contains(&false), "finer {finer:?}");
    common::finish(ctx);
}

fn mean_image(
    r: &mut Renderer,
    frames: usize,
) -> (Vec<[f32; 4]>, shadel::engine::frame::FrameStats) {
    let (mean, stats, _) = common::render_mean(r, frames);
    (mean, stats)
}

/// A pool too small for the request: remap raises the mip bias until it fits (in the first frame;
/// the later ones start at that bias and do not overflow), every covered pixel still gets
/// shading, and the image (against the reference and against the full-pool image) differs by no
/// more than the coarser texel spacing allows.
///
/// The bound: the gather interpolates irradiance from texels of spacing h; for smooth irradiance
/// the interpolation error is O(h²), so in squared-error terms (relMSE) a bias of b levels
/// (spacing 2^b·h) allows (4^b)² = 16^b times the full-pool error, plus the shading noise,
/// which the bias does not raise (each texel gets the same samples).
#[test]
fn remap_fits_a_small_pool() {
    use shadel::engine::reference::{rel_mse, render_direct, CpuScene};
    let ctx = common::gpu();
    let scene = cornell();
    let (w, h) = (64, 64);
    let frames = 8;
    let mut full = common::os_htex(&ctx, &scene, w, h, |o| {
        o.samples = 4;
    });
    let (img_full, s_full) = mean_image(&mut full, frames);
    assert_eq!((s_full.bias, s_full.remap_work), (0, 0));
    // Allocate zeroes the footprint mask it moved into the slots (or, on overflow, cleared).
    let footprint_left = |r: &Renderer| {
        bytemuck::pod_collect_to_vec::<u8, u64>(
            &r.read_graph_buffer("footprint mask", false).unwrap(),
        )
        .iter()
        .filter(|&&m| m != 0)
        .count()
    };
    assert_eq!(footprint_left(&full), 0, "footprint mask left set after a frame");
    // Just the persistent layer plus a quarter of what the full request needs.
    let small = full.os_htex().unwrap().pool.persistent_slots
        + (s_full.allocated - full.os_htex().unwrap().pool.persistent_slots) / 4;
    drop(full);
    let mut r = common::os_htex(&ctx, &scene, w, h, |o| {
        o.samples = 4;
        o.os_htex.pool_slots = Some(small);
    });
    // A quarter of the request fits one or two levels up: the first frame overflows once, to the
    // first round's estimate (not the last round's fall back to the coarsest level).
    let first = r.render_frame().unwrap().stats;
    assert!(
        first.overflows == 1 && first.remap_work > 0 && (1..=2).contains(&first.bias),
        "remap did not run as expected: {first:?}"
    );
    let mut log = shadel::engine::report::RenderLog::new(r.options());
    let mut later = Vec::new();
    for _ in 0..frames {
        let f = r.render_frame().unwrap();
        later.push(f.stats);
        log.push(&f);
    }
    let (img_small, s) = (log.mean_image(), *later.last().unwrap());
    eprintln!(
        "full: {s_full:?}\nsmall pool {small}, first frame: {first:?}\nlater: {:?}",
        later.iter().map(|s| (s.bias, s.overflows)).collect::<Vec<_>>()
    );
    // The later frames start at that bias: no overflow, no remap work.
    assert!(
        later.iter().all(|l| (l.bias, l.overflows, l.remap_work) == (first.bias, 0, 0)),
        "later frames overflow again"
    );
    assert!(s.allocated <= small, "allocation exceeds the pool");
    assert_eq!(footprint_left(&r), 0, "footprint mask left set after remap");
    assert_eq!(s.gather_misses, 0, "a covered pixel was left without shading");
    assert_eq!(s.covered_pixels, s_full.covered_pixels);
    let vis = r.visibility().unwrap();
    for (p, v) in img_small.iter().zip(&vis) {
        assert!(p.iter().all(|c| c.is_finite()));
        if v.is_hit() {
            assert!(p[0] + p[1] + p[2] >= 0.0);
        }
    }
    let frame = scene.camera.frame(w, h);
    let reference =
        render_direct(&scene, &CpuScene::new(&scene), &r.scene_data.lights, &frame, 512, 1);
    let (e_full, e_small, e_between) = (
        rel_mse(&img_full, &reference),
        rel_mse(&img_small, &reference),
        rel_mse(&img_small, &img_full),
    );
    let bound = 16f64.powi(s.bias as i32) * e_full;
    eprintln!("relMSE full {e_full:.5}, small {e_small:.5}, small vs full {e_between:.5}, bound {bound:.5}");
    assert!(e_small <= bound, "{e_small} > {bound}");
    // The same argument between the two images: both carry the full pool's noise and the biased
    // one the coarser interpolation error.
    assert!(
        e_between <= bound,
        "the small-pool image differs from the full-pool one by {e_between} > {bound}"
    );
    common::finish(ctx);
}

/// A pool of the persistent layer and one slot: every frame still shades every covered pixel;
/// a frame whose allocation would have fit a level finer makes the next start a level finer
/// (`virtual_texture::start_bias`, from the coarsest level after a fall back to it), so the bias
/// steps down frame by frame to where the pool holds it, and stays there.
#[test]
fn a_tiny_pool_steps_down_to_the_bias_it_holds() {
    use shadel::engine::virtual_texture::{start_bias, MAX_LEVELS};
    let ctx = common::gpu();
    let scene = cornell();
    let probe = common::os_htex(&ctx, &scene, 64, 64, |_| {});
    let tiny = probe.os_htex().unwrap().pool.persistent_slots + 1;
    drop(probe);
    let mut r = common::os_htex(&ctx, &scene, 64, 64, |o| {
        o.samples = 1;
        o.os_htex.pool_slots = Some(tiny);
    });
    let stats: Vec<_> = (0..16).map(|_| r.render_frame().unwrap().stats).collect();
    eprintln!(
        "pool {tiny}: {:?}",
        stats.iter().map(|s| (s.bias, s.overflows, s.allocated)).collect::<Vec<_>>()
    );
    for (f, s) in stats.iter().enumerate() {
        assert_eq!(s.gather_misses, 0, "frame {f}: a covered pixel was left without shading");
        assert!(s.allocated <= tiny, "frame {f}: allocation exceeds the pool");
    }
    // Each frame starts where start_bias says, from the last one's final bias: a level finer
    // only while one more would have fit (the bias then never rises again without an overflow).
    for w in stats.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b.overflows == 0 {
            assert!(
                b.bias == a.bias || b.bias == start_bias(a.bias, true, 0).0,
                "bias {} → {} without an overflow",
                a.bias,
                b.bias
            );
        }
    }
    // A start that overflowed is held off for FINER_HOLD frames: at most one overflow in the
    // frames after the first ones.
    let overflowing = stats[4..].iter().filter(|s| s.overflows > 0).count();
    assert!(overflowing <= 1, "{overflowing} overflowing frames of {}", stats.len() - 4);
    assert!(
        stats.last().unwrap().bias < MAX_LEVELS,
        "stepped back from the fall back to the coarsest level"
    );
    common::finish(ctx);
}

/// After two frames, the shadels of frame 1 are found again through the previous page table, in
/// the previous pool, unchanged; this frame's table points into this frame's pool.
#[test]
fn previous_page_table_finds_last_frame() {
    use shadel::engine::virtual_texture::slot_of;
    let ctx = common::gpu();
    let mut r = common::os_htex(&ctx, &cornell(), 32, 32, |_| {});
    r.render_frame().unwrap();
    let pt1 = page_table(&r, false);
    let pool1: Vec<[f32; 4]> =
        bytemuck::pod_collect_to_vec(&r.read_graph_buffer("pool", false).unwrap());
    r.render_frame().unwrap();
    let prev_pt = page_table(&r, true);
    let prev_pool: Vec<[f32; 4]> =
        bytemuck::pod_collect_to_vec(&r.read_graph_buffer("pool", true).unwrap());
    let pt2 = page_table(&r, false);
    let pool2: Vec<[f32; 4]> =
        bytemuck::pod_collect_to_vec(&r.read_graph_buffer("pool", false).unwrap());
    assert_eq!(prev_pt, pt1, "the history view is last frame's page table");
    let mut found = 0;
    for (g, (&e1, &e2)) in pt1.iter().zip(&pt2).enumerate() {
        for bit in 0..64 {
            let (Some(s1), Some(s2)) = (slot_of(e1, bit), slot_of(e2, bit)) else { continue };
            for t in 0..64 {
                assert_eq!(
                    prev_pool[(s1 * 64 + t) as usize],
                    pool1[(s1 * 64 + t) as usize],
                    "last frame's texel moved"
                );
                // Shaded this frame for a pixel (w = 1) or for the persistent layer alone (w = 3,
                // no irradiance), carried from last frame's texel unchanged (final irradiance
                // w = 2), or carried as it was: never shaded (w = 0) or reservoirs only (w = 3).
                let (now, before) =
                    (pool2[(s2 * 64 + t) as usize], prev_pool[(s1 * 64 + t) as usize]);
                let as_it_was = (before[3] == 0.0 || before[3] == 3.0) && now == before;
                assert!(
                    now[3] == 1.0
                        || now == [0.0, 0.0, 0.0, 3.0]
                        || now == [before[0], before[1], before[2], 2.0]
                        || as_it_was,
                    "texel {t} of shadel ({g}, {bit}): {now:?} (last frame {before:?})"
                );
            }
            found += 1;
        }
    }
    assert!(found > 10, "only {found} shadels resident in both frames");
    common::finish(ctx);
}

/// prez's mip level against its Rust twin (`virtual_texture::pixel_lod`) on the hits prez saw.
#[test]
fn prez_lod_matches_rust_twin() {
    use shadel::engine::htex::chart::triangle_to_halfedge;
    use shadel::engine::virtual_texture::{pixel_lod, stored_lod, PixelHit};
    let ctx = common::gpu();
    let scene = Scene::load(common::repo("scenes/torus.toml")).unwrap();
    // Large enough that most pixels' levels lie inside the mip chain (at 40×36 nearly every
    // pixel of the torus is past its coarsest level).
    let (w, h) = (160, 144);
    for trilinear in [true, false] {
        let mut r = common::os_htex(&ctx, &scene, w, h, |o| o.os_htex.trilinear = trilinear);
        r.render_frame().unwrap();
        let vis = r.visibility().unwrap();
        let frame = scene.camera.frame(w, h);
        // The ray through a pixel position given in pixel units (centre = +0.5).
        let dir_at = |px: f32, py: f32| {
            let sx = 2.0 * px / w as f32 - 1.0;
            let sy = 1.0 - 2.0 * py / h as f32;
            (frame.forward + sx * frame.right + sy * frame.up).normalize()
        };
        let mut worst = 0.0f32;
        let (mut n, mut coarse, mut inside) = (0, 0, 0);
        for (i, v) in vis.iter().enumerate().filter(|(_, v)| v.is_hit()) {
            let o = &r.os_htex().unwrap().baked.objects[v.instance as usize];
            let t = scene.instances[v.instance as usize].transform;
            let mesh = &scene.meshes[scene.instances[v.instance as usize].mesh as usize];
            let tri = mesh.triangles[v.triangle as usize]
                .map(|k| t.transform_point3(mesh.positions[k as usize]));
            let p =
                triangle_to_halfedge(&o.mesh, v.triangle, [1.0 - v.b1 - v.b2, v.b1, v.b2]).unwrap();
            let m = &o.mesh;
            let cf = t.transform_point3(m.centroid(m.face(p.h)));
            let (a, b) =
                (t.transform_point3(m.origin(p.h)), t.transform_point3(m.origin(m.next(p.h))));
            let (x, y) = ((i % w as usize) as f32 + 0.5, (i / w as usize) as f32 + 0.5);
            let d = dir_at(x, y);
            let hit = frame.origin + d * v.t;
            let px = PixelHit {
                triangle: tri,
                chart: [cf, a, b],
                origin: frame.origin,
                hit,
                neighbours: [dir_at(x + 1.0, y), dir_at(x, y + 1.0)],
            };
            let bias = OsHtexOptions::default().lod_bias;
            let (raw, minor) = pixel_lod(
                &px,
                o.layout.quad_log2,
                o.layout.levels,
                OsHtexOptions::default().max_anisotropy,
            );
            let (raw, minor) = (raw + bias, minor + bias);
            let lod = stored_lod(
                (raw, minor),
                o.layout.levels,
                trilinear,
                OsHtexOptions::default().coarse_stochastic,
            );
            // The minor axis within rounding of the coarse-stochastic threshold may go either way.
            if (minor - (o.layout.levels as f32 - 1.0)).abs() < 1e-3 {
                continue;
            }
            coarse += u32::from(lod == o.layout.levels as f32);
            inside += u32::from(lod > 0.0 && lod < o.layout.levels as f32 - 1.0);
            // Nearest level: whole levels only, and a raw level within rounding of a half level may
            // round either way, so only the others are compared.
            if !trilinear {
                assert_eq!(v.lod, v.lod.round(), "nearest level: whole levels only");
                if ((raw + 0.5).rem_euclid(1.0) - 0.5).abs() > 0.499 {
                    continue;
                }
            }
            worst = worst.max((lod - v.lod).abs());
            n += 1;
        }
        eprintln!("trilinear {trilinear}: {n} hits ({coarse} past the coarsest level, {inside} inside the chain), max |lod GPU − Rust| {worst:.2e}");
        assert!(n > 200 && worst <= 1e-3, "{worst}");
        assert!(
            coarse > 20 && inside > 200,
            "the levels cover both rules: {coarse} coarse, {inside} inside"
        );
    }
    common::finish(ctx);
}

/// Nodes the scene does not need are culled, and the compiled graph says why.
#[test]
fn graph_culls_what_the_scene_does_not_need() {
    use shadel::rg::CullReason;
    let ctx = common::gpu();
    // The blob has no emitters: nothing to shade.
    let blob = Scene::load(common::repo("scenes/blob.toml")).unwrap();
    let r = common::os_htex(&ctx, &blob, 16, 16, |_| {});
    let c = r.compiled();
    assert!(!c.runs("shade"));
    assert!(c.culling.culled.iter().any(|(n, why)| c.graph.nodes[*n].name == "shade"
        && *why == CullReason::FeatureMissing("lights".into())));
    // The Cornell box's mip chains have several levels: both remap rounds are in its graph.
    let r = common::os_htex(&ctx, &cornell(), 16, 16, |_| {});
    let levels = r.os_htex().unwrap().baked.objects.iter().map(|o| o.layout.levels).max().unwrap();
    let c = r.compiled();
    let rounds = (0..shadel::engine::object_space::REMAP_ROUNDS)
        .filter(|k| c.runs(&format!("remap{k} allocate")))
        .count() as u32;
    assert!(levels > 1);
    assert_eq!(rounds, shadel::engine::object_space::REMAP_ROUNDS);
    assert!(c.runs("shade"));
    // A pool that holds every shadel of every level cannot overflow: the remap rounds go, and
    // one slot fewer brings them back.
    use shadel::engine::virtual_texture::{allocate, full_occupancy, htex_rects};
    let plan = r.os_htex().unwrap();
    let everything =
        allocate(&full_occupancy(&htex_rects(&plan.baked.atlas), &plan.vt), u32::MAX).total;
    assert!(
        everything > plan.pool.capacity,
        "the 16×16 default pool is smaller than the whole texture"
    );
    for (slots, remap) in [(everything, false), (everything - 1, true)] {
        let mut r =
            common::os_htex(&ctx, &cornell(), 16, 16, |o| o.os_htex.pool_slots = Some(slots));
        let c = r.compiled();
        assert_eq!(
            c.runs("remap0 mark") && c.runs("remap1 allocate"),
            remap,
            "pool of {slots} slots"
        );
        if !remap {
            assert!(c
                .culling
                .culled
                .iter()
                .any(|(n, why)| c.graph.nodes[*n].name == "remap0 allocate"
                    && *why == CullReason::FeatureMissing("remap-round-0".into())));
        }
        for _ in 0..2 {
            let f = r.render_frame().unwrap();
            assert_eq!((f.stats.overflows, f.stats.gather_misses), (0, 0), "pool of {slots} slots");
        }
    }
    common::finish(ctx);
}

/// Animated instances move between frames: the TLAS, transforms and lights follow.
#[test]
fn animated_scene_moves() {
    let ctx = common::gpu();
    let scene = Scene::load(common::repo("scenes/moving.toml")).unwrap();
    let sphere = scene.animation[0].instance();
    let mut r = common::os_htex(&ctx, &scene, 32, 32, |o| {
        o.samples = 1;
    });
    let mut footprints = Vec::new();
    for _ in 0..3 {
        let f = r.render_frame().unwrap();
        assert_eq!((f.stats.sanitized, f.stats.gather_misses), (0, 0));
        let vis = r.visibility().unwrap();
        let pixels: Vec<usize> =
            vis.iter().enumerate().filter(|(_, v)| v.instance == sphere).map(|(i, _)| i).collect();
        assert!(!pixels.is_empty(), "the sphere is in view");
        footprints.push(pixels);
    }
    assert_ne!(footprints[0], footprints[1], "the sphere moved");
    assert_ne!(footprints[1], footprints[2]);
    common::finish(ctx);
}

/// Base-colour textures reach the gather: a checkered floor matches the CPU reference (which
/// samples the same texture) and clearly differs from the untextured floor.
#[test]
fn textured_floor_matches_reference() {
    use glam::{Mat4, Vec2, Vec3};
    use shadel::engine::reference::{rel_mse, render_direct, CpuScene};
    use shadel::engine::scene::{generate, Camera, Material, Mesh, Texture};
    let ctx = common::gpu();
    let n = 8u32;
    let rgba8: Vec<u8> = (0..n * n)
        .flat_map(|k| {
            if (k % n + k / n).is_multiple_of(2) {
                [230, 230, 230, 255]
            } else {
                [40, 90, 200, 255]
            }
        })
        .collect();
    let mut scene = Scene::default();
    let mut floor = generate::plane(4);
    floor.uvs =
        floor.positions.iter().map(|p| Vec2::new(p.x * 0.5 + 0.5, p.z * 0.5 + 0.5)).collect();
    let mut light = generate::plane(1);
    light.triangles.iter_mut().for_each(|t| t.swap(1, 2)); // facing down
    let mat = |base_color: Vec3, emission: Vec3, tex: Option<u32>| Material {
        base_color,
        emission,
        base_color_texture: tex,
        ..Default::default()
    };
    scene.add(
        vec![floor, light],
        vec![mat(Vec3::ONE, Vec3::ZERO, Some(0)), mat(Vec3::splat(0.5), Vec3::splat(8.0), None)],
        vec![Texture { name: "checker".into(), width: n, height: n, rgba8 }],
        vec![
            (0, Mat4::IDENTITY),
            (
                1,
                Mat4::from_translation(Vec3::new(0.0, 1.5, 0.0))
                    * Mat4::from_scale(Vec3::splat(0.4)),
            ),
        ],
    );
    scene.meshes[1].material = vec![1; 2];
    scene.camera =
        Camera { eye: Vec3::new(0.0, 2.2, 1.8), target: Vec3::ZERO, up: Vec3::Y, fov_y_deg: 50.0 };
    let (w, h) = (48, 48);
    let mut r = common::os_htex(&ctx, &scene, w, h, |o| {
        o.samples = 4;
    });
    let (img, s) = mean_image(&mut r, 8);
    assert_eq!((s.sanitized, s.gather_misses), (0, 0));
    let frame = scene.camera.frame(w, h);
    let cpu = CpuScene::new(&scene);
    let reference = render_direct(&scene, &cpu, &r.scene_data.lights, &frame, 128, 3);
    let mut plain = scene.clone();
    plain.materials[0].base_color_texture = None;
    let untextured = render_direct(&plain, &cpu, &r.scene_data.lights, &frame, 32, 3);
    let (e, e_plain) = (rel_mse(&img, &reference), rel_mse(&img, &untextured));
    eprintln!("relMSE vs textured reference {e:.4}, vs untextured {e_plain:.4}");
    assert!(e <= 0.02 && e_plain > 5.0 * e, "{e} / {e_plain}");
    let _ = Mesh::default();
    common::finish(ctx);
}

/// Removing an instance rebuilds only the TLAS and the lights: it disappears from view, its
/// emitters stop lighting the scene, and putting it back restores both.
#[test]
fn instances_are_removed_and_put_back_without_a_rebuild() {
    let ctx = common::gpu();
    let scene = Scene::load(common::repo("scenes/moving.toml")).unwrap();
    let (sphere, light) = (3usize, 2usize);
    let mut r = common::os_htex(&ctx, &scene, 32, 32, |_| {});
    let seen = |r: &Renderer, i: usize| {
        r.visibility().unwrap().iter().filter(|h| h.instance as usize == i).count()
    };
    r.render_frame().unwrap();
    assert!(seen(&r, sphere) > 0, "the sphere is in view");
    r.set_instance_visible(sphere, false).unwrap();
    r.render_frame().unwrap();
    assert_eq!(seen(&r, sphere), 0, "a removed instance is not hit");
    r.set_instance_visible(light, false).unwrap();
    let dark = r.render_frame().unwrap();
    assert!(
        dark.image.iter().all(|p| p[..3] == [0.0; 3]),
        "without its only emitter the scene is black"
    );
    r.set_instance_visible(sphere, true).unwrap();
    r.set_instance_visible(light, true).unwrap();
    let lit = r.render_frame().unwrap();
    assert!(seen(&r, sphere) > 0 && lit.image.iter().any(|p| p[0] > 0.0), "both are back");
    assert!(r.set_instance_visible(99, false).is_err());
    common::finish(ctx);
}

/// A mirrored instance (negative determinant) is lit like its mirror image: os-htex takes the
/// normal of the transformed winding, as pt does.
#[test]
fn mirrored_instances_are_lit_like_their_mirror_image() {
    let ctx = common::gpu();
    let scene = Scene::load(common::repo("scenes/cornell.toml")).unwrap();
    let mut mirrored = scene.clone();
    for inst in &mut mirrored.instances {
        inst.transform = glam::Mat4::from_scale(glam::Vec3::new(-1.0, 1.0, 1.0)) * inst.transform;
    }
    let lum = |img: &[[f32; 4]]| img.iter().map(|p| (p[0] + p[1] + p[2]) as f64).sum::<f64>();
    let mean = |s: &Scene, pt: bool| {
        let mut r = if pt {
            common::pt(&ctx, s, 32, 32, 0, 4)
        } else {
            common::os_htex(&ctx, s, 32, 32, |o| o.samples = 4)
        };
        lum(&common::render_mean(&mut r, 8).0)
    };
    let (plain, mirror, pt_mirror) =
        (mean(&scene, false), mean(&mirrored, false), mean(&mirrored, true));
    let settings = shadel::engine::reference::PathSettings {
        width: 32,
        height: 32,
        spp: 32,
        bounces: 0,
        seed: 3,
        frame: 0,
    };
    let cpu_mirror = lum(&shadel::engine::reference::render_path(&mirrored, &settings, |_, _| {}));
    eprintln!("os-htex plain {plain:.1}, mirrored {mirror:.1}; pt mirrored {pt_mirror:.1}; CPU reference mirrored {cpu_mirror:.1}");
    assert!(
        (cpu_mirror / pt_mirror - 1.0).abs() < 0.05,
        "the CPU reference {cpu_mirror} against pt {pt_mirror}"
    );
    // The box is symmetric under x → −x up to its two blocks: the totals agree within noise.
    assert!((mirror / plain - 1.0).abs() < 0.05, "mirrored os-htex {mirror} against {plain}");
    assert!(
        (mirror / pt_mirror - 1.0).abs() < 0.05,
        "mirrored os-htex {mirror} against pt {pt_mirror}"
    );
    common::finish(ctx);
}

/// Each object gets its own texel density: a huge object far away leaves the others' quad
/// resolutions, and so their error against the reference, as they are without it.
#[test]
fn a_large_distant_object_does_not_coarsen_the_others() {
    use shadel::engine::reference::{rel_mse, render_direct, CpuScene};
    let ctx = common::gpu();
    let scene = cornell();
    let mut with_far = scene.clone();
    let far = shadel::engine::scene::generate::plane(2);
    let grey = shadel::engine::scene::Material {
        name: "grey".into(),
        base_color: glam::Vec3::splat(0.5),
        ..Default::default()
    };
    // 2 km wide, 1 km below the box, facing down: it neither shows nor lights nor shadows anything.
    let transform = glam::Mat4::from_translation(glam::Vec3::new(0.0, -1000.0, 0.0))
        * glam::Mat4::from_rotation_x(std::f32::consts::PI)
        * glam::Mat4::from_scale(glam::Vec3::splat(1000.0));
    with_far.add(vec![far], vec![grey], Vec::new(), vec![(0, transform)]);
    let (w, h) = (48u32, 48u32);
    let error = |s: &Scene| {
        let mut r = common::os_htex(&ctx, s, w, h, |o| o.samples = 4);
        let quads: Vec<u32> =
            r.os_htex().unwrap().baked.objects.iter().map(|o| o.layout.quad_log2).collect();
        let (img, _) = mean_image(&mut r, 8);
        let reference = render_direct(
            s,
            &CpuScene::new(s),
            &r.scene_data.lights,
            &s.camera.frame(w, h),
            256,
            1,
        );
        (rel_mse(&img, &reference), quads)
    };
    let (e_plain, q_plain) = error(&scene);
    let (e_far, q_far) = error(&with_far);
    eprintln!("relMSE without the far object {e_plain:.4} (quads {q_plain:?}), with it {e_far:.4} (quads {q_far:?})");
    assert_eq!(
        q_far[..q_plain.len()],
        q_plain[..],
        "the box's quad resolutions do not depend on the far object"
    );
    assert!(e_far <= 1.1 * e_plain + 1e-4, "with a far object {e_far} against {e_plain}");
    common::finish(ctx);
}

/// With a shade interval N (and P for the persistent layer's texels no pixel reads) each frame
/// shades the texels a pixel reads whose shadel's turn it is, and carries every other texel that
/// was resident last frame; a new texel no pixel reads waits, and one a pixel reads that holds no
/// final irradiance is shaded at once. Every pool texel's state (w) after each frame, with and
/// without GI and with the whole-shadel rule, equals the Rust twin's (`texel_action` over this and last frame's page tables,
/// the texels the footprint twin reads, the persistent layer and last frame's states), and so do
/// the carried and marked texel counts; the first frame shades fewer texels than are resident;
/// the shading rays fall by about N; and direct lighting still converges to the reference.
#[test]
fn shade_interval_carries_exactly_the_twins_texels() {
    use shadel::engine::htex::chart::triangle_to_halfedge;
    use shadel::engine::reference::{rel_mse, render_direct, CpuScene};
    use shadel::engine::virtual_texture::{
        footprint_texels, htex_rects, persistent_occupancy, slot_of, texel_action, TexelAction,
        TexelState, INVALID,
    };
    use std::collections::{HashMap, HashSet};
    let ctx = common::gpu();
    let scene = cornell();
    let (interval, persistent) = (3, 5);
    // (The whole-shadel rule marks every texel of a shadel a pixel reads.)
    for (bounces, whole) in [(0, false), (1, false), (1, true)] {
        let mut rays = [0u64; 2];
        let mut images = Vec::new();
        for (k, n) in [1, interval].into_iter().enumerate() {
            let p = if n == 1 { 1 } else { persistent };
            let mut r = common::os_htex(&ctx, &scene, 64, 64, |o| {
                o.samples = 4;
                o.bounces = bounces;
                o.os_htex.shade_interval = n;
                o.os_htex.persistent_interval = p;
                o.os_htex.whole_shadels = whole;
                // The texels' direct light is what the interval spreads over frames.
                o.os_htex.direct_light = DirectLight::Texel;
            });
            let capacity = r.os_htex().unwrap().pool.capacity;
            let layer = persistent_occupancy(
                &htex_rects(&r.os_htex().unwrap().baked.atlas),
                &r.os_htex().unwrap().vt,
            );
            // The interval the frame runs with (longer where the layer is large for the image).
            let p = r
                .options()
                .os_htex
                .persistent_interval_at(layer.iter().map(|m| m.count_ones()).sum(), 64 * 64);
            let frames = 12u32;
            let mut accum = vec![[0.0f32; 4]; 64 * 64];
            // The twin's state of every resident virtual texel after the last frame.
            let mut states: HashMap<(u32, u32), TexelState> = HashMap::new();
            for frame in 0..frames {
                let f = r.render_frame().unwrap();
                assert_eq!((f.stats.gather_misses, f.stats.sanitized, f.stats.bias), (0, 0, 0));
                let (now, before) = (page_table(&r, false), page_table(&r, true));
                let pool: Vec<[f32; 4]> =
                    bytemuck::pod_collect_to_vec(&r.read_graph_buffer("pool", false).unwrap());
                // This frame's reads: the footprint twin over prez's visibility buffer.
                let plan = r.os_htex().unwrap();
                let mut seen = HashSet::new();
                for (i, v) in r.visibility().unwrap().iter().enumerate().filter(|(_, v)| v.is_hit())
                {
                    let o = &plan.baked.objects[v.instance as usize];
                    let u = shadel::engine::frame::pixel_random(
                        [i as u32 % 64, i as u32 / 64],
                        64,
                        r.frame_seed(),
                    );
                    if let Some(at) =
                        triangle_to_halfedge(&o.mesh, v.triangle, [1.0 - v.b1 - v.b2, v.b1, v.b2])
                    {
                        footprint_texels(
                            &o.mesh,
                            r.options().os_htex.pixel_filter(),
                            &o.layout,
                            at,
                            v.lod,
                            u,
                            |x, y| {
                                if whole {
                                    let (sx, sy) = (x / 8 * 8, y / 8 * 8);
                                    seen.extend((0..64).map(|t| (sx + t % 8, sy + t / 8)));
                                } else {
                                    seen.insert((x, y));
                                }
                            },
                        );
                    }
                }
                let gpr = plan.vt.extent / 64;
                let (mut want, mut resident, mut shaded, mut marked, mut differ) = (0, 0, 0, 0, 0);
                let mut next = HashMap::new();
                for (g, &(base, mask)) in now.iter().enumerate() {
                    for bit in (0..64u32).filter(|b| base != INVALID && mask >> b & 1 == 1) {
                        let entry = (g as u32) << 6 | bit;
                        let slot = slot_of((base, mask), bit).unwrap();
                        let was_resident = slot_of(before[g], bit).is_some_and(|s| s < capacity);
                        let in_layer = layer[g] >> bit & 1 == 1;
                        let (sx, sy) =
                            ((g as u32 % gpr) * 8 + bit % 8, (g as u32 / gpr) * 8 + bit / 8);
                        for texel in 0..64u32 {
                            let t = (sx * 8 + texel % 8, sy * 8 + texel / 8);
                            let is_seen = seen.contains(&t);
                            let last = was_resident.then(|| states[&t]);
                            let (action, state) =
                                texel_action(entry, frame, is_seen, in_layer, last, (n, p), false);
                            // What the gather reads always holds final irradiance.
                            assert!(
                                !is_seen || state.is_final(),
                                "a texel a pixel reads is left {state:?}"
                            );
                            resident += 1;
                            marked += u32::from(is_seen);
                            match action {
                                TexelAction::Shade => shaded += 1,
                                TexelAction::Carry => want += 1,
                                TexelAction::Wait => {}
                            }
                            let gpu =
                                TexelState::from_pool_w(pool[(slot * 64 + texel) as usize][3]);
                            if gpu != Some(state) {
                                differ += 1;
                                if differ <= 5 {
                                    eprintln!("frame {frame}: texel {t:?} (seen {is_seen}, persistent {in_layer}, last {last:?}): twin {state:?}, gpu {gpu:?}");
                                }
                            }
                            next.insert(t, state);
                        }
                    }
                }
                states = next;
                assert_eq!(differ, 0, "bounces {bounces}, whole shadels {whole}, interval {n}, frame {frame}: texel states differ");
                assert_eq!(f.stats.carried, want, "bounces {bounces}, interval {n}, frame {frame}");
                assert_eq!(f.stats.marked_texels, marked, "the texels the pixels read");
                if frame == 0 {
                    // (The GPU counts the texels on some object's surface.)
                    assert!(
                        f.stats.shaded_texels <= shaded && f.stats.shaded_texels > 0,
                        "interval {n}: {} shaded on the GPU, {shaded} by the twin",
                        f.stats.shaded_texels
                    );
                    if n > 1 {
                        assert!(
                            shaded < resident,
                            "the first frame leaves texels to their turns ({shaded} of {resident})"
                        );
                    }
                }
                if n > 1 && frame > 0 {
                    assert!(want > 0, "a static view carries texels");
                }
                if frame > 0 {
                    // Shading rays only: prez reads the rasterized visibility.
                    rays[k] += f.stats.rays as u64;
                }
                for (a, p) in accum.iter_mut().zip(&f.image) {
                    for c in 0..3 {
                        a[c] += p[c] / frames as f32;
                    }
                }
            }
            images.push(accum);
        }
        let ratio = rays[1] as f64 / rays[0] as f64;
        eprintln!(
            "bounces {bounces}: shading rays at interval {interval} / every frame = {ratio:.3}"
        );
        assert!(ratio < 1.5 / interval as f64, "rays ratio {ratio}");
        if bounces == 0 {
            let lights = shadel::engine::shading::LightList::build(&scene, &scene.at_frame(0));
            let reference = render_direct(
                &scene,
                &CpuScene::new(&scene),
                &lights,
                &scene.camera.frame(64, 64),
                512,
                1,
            );
            let (e1, en) = (rel_mse(&images[0], &reference), rel_mse(&images[1], &reference));
            eprintln!("direct relMSE: every frame {e1:.5}, interval {interval} {en:.5}");
            assert!(en <= 0.02, "relMSE {en} at interval {interval}");
        }
    }
    common::finish(ctx);
}

/// An image whose buffers exceed the device's largest storage buffer is refused before anything
/// is allocated, naming the buffer (4K: the 24-byte-per-pixel visibility buffer); the pool stops
/// at the slots any device can dispatch and bind, and at the atlas fully resident, so 1080p plans
/// within the limits.
#[test]
fn buffers_beyond_the_device_limits_are_refused_by_name() {
    use shadel::engine::object_space::MAX_POOL_SLOTS;
    let ctx = common::gpu();
    let scene = cornell();
    let limit = ctx.report().limits.max_storage_buffer_range as u64;
    let o = common::os_htex_options(&scene, 3840, 2160, |_| {});
    if 24 * 3840 * 2160 > limit {
        let e = Renderer::new(&ctx, &scene, &o)
            .err()
            .expect("a 4K visibility buffer exceeds this device's maxStorageBufferRange");
        let msg = e.to_string();
        assert!(msg.contains("`visibility`") && msg.contains("maxStorageBufferRange"), "{msg}");
    }
    let plan = shadel::engine::render::RenderPlan::new(
        &scene,
        &common::os_htex_options(&scene, 1920, 1080, |_| {}),
    )
    .unwrap();
    let space = plan.method.object_space().unwrap();
    // The pixels ask for more than any device can bind; the atlas fully resident for less still.
    let shadel::engine::render::MethodPlan::OsHtex(p) = &plan.method else { unreachable!() };
    let rects = shadel::engine::htex::virtual_texture::htex_rects(&p.baked.atlas);
    let resident = shadel::engine::object_space::resident_slots(&rects, &p.vt);
    assert_eq!(space.frame.capacity, MAX_POOL_SLOTS.min(resident));
    assert!(
        !p.features(1).iter().any(|f| f.starts_with("remap")),
        "a pool of the whole atlas never overflows"
    );
    assert!(
        64 * 32 * space.frame.capacity as u64 <= 1 << 27,
        "the reservoirs fit the least maxStorageBufferRange"
    );
    common::finish(ctx);
}

/// The default pool follows what the frames allocate. On a still view it shrinks until the
/// window's peak fills most of it, and since every slot's contents travel with it (the history's
/// slots lie below the last allocation) each frame equals, bit for bit, that of a renderer whose
/// pool stays at the first size (GI on: reservoirs and the previous page table travel too).
/// Looking away it shrinks to its floor; turned back, the request outgrows it, and it doubles
/// until a frame fits again. Validation stays silent through every resize.
#[test]
fn the_default_pool_follows_the_request_and_carries_its_contents() {
    use shadel::engine::object_space::PoolDemand;
    let ctx = common::gpu();
    let scene = cornell();
    // 128²: the box takes under a third of the default pool.
    let (w, h) = (128, 128);
    let mut auto = common::os_htex(&ctx, &scene, w, h, |o| o.bounces = 1);
    let first = auto.pool_capacity();
    let mut fixed = common::os_htex(&ctx, &scene, w, h, |o| {
        o.bounces = 1;
        o.os_htex.pool_slots = Some(first);
    });
    let mut allocated = 0;
    for f in 0..PoolDemand::WINDOW + 2 {
        let a = auto.render_frame().unwrap();
        let b = fixed.render_frame().unwrap();
        assert!(a.image == b.image, "frame {f}: the resized pool's image differs");
        allocated = a.stats.allocated;
    }
    let shrunk = auto.pool_capacity();
    assert!(shrunk < first, "a still view at {allocated} slots kept the pool at {first}");
    assert!(allocated as f64 >= 0.5 * shrunk as f64, "{allocated} of {shrunk} slots in use");
    assert!(auto.memory().resource("reservoirs") < fixed.memory().resource("reservoirs"));
    // Far from the box: a few pixels of it, little asked for beyond the persistent layer.
    let view = scene.camera_at(0);
    let far = view.target + 30.0 * (view.eye - view.target);
    let away = shadel::engine::scene::Camera { eye: far, ..view };
    auto.set_camera(&away);
    // (The window under way when the camera moved has the near frames' peak: two windows.)
    for _ in 0..2 * PoolDemand::WINDOW {
        auto.render_frame().unwrap();
    }
    let floor = auto.pool_capacity();
    assert!(floor < shrunk, "far away it kept {floor} slots");
    auto.set_camera(&view);
    let mut overflowed = 0;
    let mut last = None;
    for _ in 0..8 {
        let out = auto.render_frame().unwrap();
        overflowed += (out.stats.overflows > 0) as u32;
        assert!(out.image.iter().all(|p| p.iter().all(|c| c.is_finite())));
        last = Some(out);
    }
    let last = last.unwrap();
    assert!(overflowed > 0, "the floor held the box's request: the test shows no growth");
    assert_eq!(last.stats.overflows, 0, "after growing, a frame fits");
    assert!(auto.pool_capacity() > floor && auto.pool_capacity() >= last.stats.allocated);
    common::finish(ctx);
}
