//! Writes the environment maps the repository carries (`scenes/sky/`), made in code: a clear
//! sky for the courtyard (its sun is a light of its own), and the same sky with a small bright
//! sun in the map, the case importance sampling is for (`benches/envmap.toml`).
//!
//! `cargo run --example sky_maps` (rewrites the files; they are committed).

use glam::Vec3;
use shadel::engine::scene::EnvMap;

fn main() -> anyhow::Result<()> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/sky");
    std::fs::create_dir_all(&dir)?;
    EnvMap::clear_sky(128, 64, None).save_hdr(&dir.join("clear.hdr"))?;
    let sun = (Vec3::new(0.5, 0.6, 0.62).normalize(), 4.0, Vec3::new(150.0, 135.0, 110.0));
    EnvMap::clear_sky(128, 64, Some(sun)).save_hdr(&dir.join("bright-spot.hdr"))?;
    println!("wrote {}/{{clear.hdr, bright-spot.hdr}}", dir.display());
    Ok(())
}
