//! Bakes and verifies an Htex layout with no GPU and no Vulkan linked: what an asset pipeline or
//! a build farm runs. With the same settings it writes the same bytes as `shadel bake`.
//!
//! ```text
//! cargo run --release -p shadel-htex --example bake -- scenes/spot/spot.obj spot.htexl
//! shadel bake scenes/spot/spot.obj -o spot-cli.htexl && cmp spot.htexl spot-cli.htexl
//! ```

use std::path::PathBuf;
use std::process::ExitCode;

use shadel_htex::bake::{bake, BakeSettings};
use shadel_htex::verify::{verify_layout, SeamStats};
use shadel_scene::Scene;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [input, output] = &args[..] else {
        eprintln!("usage: bake MESH.obj|MESH.glb|SCENE.toml OUT.htexl");
        return ExitCode::from(2);
    };
    let (input, output) = (PathBuf::from(input), PathBuf::from(output));
    let scene = match Scene::load(&input) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    // `shadel bake`'s defaults: per-object density, the default virtual extent and welding.
    let baked = match bake(&scene, &BakeSettings::default(), |done, total, name| {
        eprint!("\rbaking {done}/{total} `{name}`   ")
    }) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("\nerror: {}: {e}", input.display());
            return ExitCode::FAILURE;
        }
    };
    eprintln!();
    if let Err(e) = baked.save(&output) {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    let seams = verify_layout(&baked, |_| {})
        .iter()
        .fold(SeamStats::default(), |all, o| all.merge(o.total()));
    println!(
        "wrote {}: {} objects, {} triangles; seams: max {:.3e}, mean {:.3e} over {} pairs",
        output.display(),
        baked.objects.len(),
        scene.triangle_count(),
        seams.max,
        seams.mean,
        seams.pairs
    );
    ExitCode::SUCCESS
}
