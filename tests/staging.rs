//! The staging path (what a discrete GPU needs) uploads and reads back correctly when forced, and
//! a whole GPU pass gives the same result through it as through mapped memory.
mod common;

use rand::{Rng, SeedableRng};
use shadel::engine::accel::{GpuScene, TriangleOrder};
use shadel::engine::gpu::vk;
use shadel::engine::scene::Scene;
use shadel::engine::visibility::VisibilityPass;

#[test]
fn forced_staging_round_trips_random_bytes() {
    let ctx = common::gpu_staging();
    assert!(ctx.force_staging());
    let mut rng = rand::rngs::SmallRng::seed_from_u64(11);
    for len in [4usize, 1000, 1 << 20] {
        let data: Vec<u8> = (0..len).map(|_| rng.gen()).collect();
        let mut buf =
            ctx.upload_buffer("random", vk::BufferUsageFlags::STORAGE_BUFFER, &data).unwrap();
        assert_eq!(ctx.read_buffer(&buf).unwrap(), data, "round trip of {len} bytes");
        // A partial write at an offset lands where it should.
        let patch: Vec<u8> = (0..len / 2).map(|_| rng.gen()).collect();
        ctx.write_buffer(&mut buf, (len / 4) as u64, &patch).unwrap();
        let mut expect = data.clone();
        expect[len / 4..len / 4 + patch.len()].copy_from_slice(&patch);
        assert_eq!(ctx.read_buffer(&buf).unwrap(), expect);
    }
    // Out-of-range writes are refused, not performed.
    let mut small =
        ctx.upload_buffer("small", vk::BufferUsageFlags::STORAGE_BUFFER, &[0u8; 16]).unwrap();
    assert!(ctx.write_buffer(&mut small, 8, &[1u8; 16]).is_err());
    common::finish(ctx);
}

#[test]
fn visibility_is_identical_through_staging() {
    let scene = Scene::load(common::repo("scenes/cornell.toml")).unwrap();
    let frame = scene.camera.frame(48, 40);
    let run = |ctx: &shadel::engine::gpu::GpuContext| {
        let gs = GpuScene::build(ctx, &scene, TriangleOrder::Morton).unwrap();
        VisibilityPass::new(ctx).unwrap().run(ctx, &gs, &frame, [0.1, -0.2]).unwrap().hits
    };
    let staged_ctx = common::gpu_staging();
    let mapped_ctx = common::gpu();
    let staged = run(&staged_ctx);
    let mapped = run(&mapped_ctx);
    assert!(staged.iter().filter(|h| h.is_hit()).count() > 1000);
    assert_eq!(staged, mapped);
    common::finish(staged_ctx);
    common::finish(mapped_ctx);
}
