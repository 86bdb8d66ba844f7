//! The context's pipeline cache on disk: written where `SHADEL_PIPELINE_CACHE` says, framed and
//! checksummed, loaded by the next context; a damaged file is ignored (the context still renders)
//! and replaced by a whole one.
mod common;

use shadel::engine::scene::Scene;

fn framed_length(bytes: &[u8]) -> Option<u64> {
    (bytes.len() >= 24 && &bytes[..8] == b"SHDLPCv2")
        .then(|| u64::from_le_bytes(bytes[8..16].try_into().unwrap()))
}

#[test]
fn pipeline_cache_is_saved_reloaded_and_a_damaged_file_ignored() {
    let dir = std::env::temp_dir().join(format!("shadel-pipeline-cache-{}", std::process::id()));
    // This test's own process (nextest runs one per test): no other context reads the variable.
    std::env::set_var("SHADEL_PIPELINE_CACHE", &dir);
    let scene = Scene::load(common::repo("scenes/cornell.toml")).unwrap();
    let render = |ctx: &shadel::engine::gpu::GpuContext| {
        let mut r = common::os_htex(ctx, &scene, 16, 16, |_| {});
        let f = r.render_frame().unwrap();
        assert!(f.stats.covered_pixels > 0);
    };

    let ctx = common::gpu();
    let path = ctx.pipeline_cache_path().expect("a cache file").to_path_buf();
    assert!(path.starts_with(&dir), "{}", path.display());
    render(&ctx);
    ctx.save_pipeline_cache();
    let saved = std::fs::read(&path).unwrap();
    let len = framed_length(&saved).expect("a framed cache file");
    // Vulkan's own header (32 bytes) at least, and exactly the framed length.
    assert!(len >= 32 && len as usize == saved.len() - 24, "{len} vs {}", saved.len());
    common::finish(ctx);

    // A damaged file: ignored, the context works, and on drop a whole file replaces it.
    let mut damaged = saved.clone();
    *damaged.last_mut().unwrap() ^= 0x55;
    std::fs::write(&path, &damaged).unwrap();
    let ctx = common::gpu();
    render(&ctx);
    common::finish(ctx);
    let rewritten = std::fs::read(&path).unwrap();
    assert_ne!(rewritten, damaged);
    assert_eq!(framed_length(&rewritten).map(|l| l as usize), Some(rewritten.len() - 24));

    // Memory only when asked.
    std::env::set_var("SHADEL_PIPELINE_CACHE", "off");
    let ctx = common::gpu();
    assert!(ctx.pipeline_cache_path().is_none());
    common::finish(ctx);
    std::fs::remove_dir_all(&dir).unwrap();
}
