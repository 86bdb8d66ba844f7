//! `shadel bake` and `shadel inspect`.

use std::path::Path;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use shadel_engine::htex::bake::{self as htex_bake, BakeSettings};
use shadel_engine::htex::verify::{verify_layout, SeamStats};
use shadel_engine::htex::{densities, BakedLayout};
use shadel_engine::os_uv::{UvLayout, UvLayoutOptions, UvObject};
use shadel_engine::scene::Scene;

use crate::BakeArgs;

/// Loads an OBJ (every group an object, identity transform), a glTF file or a TOML scene.
fn load_input(path: &Path) -> Result<Scene> {
    match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
        Some("obj") | Some("toml") | Some("gltf") | Some("glb") => {
            Ok(Scene::load_with(path, &crate::load_options())?)
        }
        _ => bail!("{}: expected a mesh (.obj, .gltf, .glb) or a scene (.toml)", path.display()),
    }
}

/// `shadel bake`: one input to one file, or several inputs into a folder (one process, one file
/// per input, each written atomically; the first failure stops the run and names its input).
pub fn bake(args: &BakeArgs) -> Result<()> {
    // One input goes to the file named (an existing folder there is refused, not written into,
    // unless the path says it is a folder with a trailing `/`).
    let folder = args.inputs.len() > 1 || args.out.as_os_str().to_string_lossy().ends_with('/');
    if !folder {
        return bake_one(args, &args.inputs[0], &args.out);
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create {}", args.out.display()))?;
    let ext = if args.param == crate::Param::Uv { "uvl" } else { "htexl" };
    let mut names: Vec<String> = Vec::new();
    for input in &args.inputs {
        let stem = input
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "layout".into());
        anyhow::ensure!(
            !names.contains(&stem),
            "{}: a second input named `{stem}` would overwrite the first's layout",
            input.display()
        );
        names.push(stem.clone());
        bake_one(args, input, &args.out.join(format!("{stem}.{ext}")))
            .with_context(|| format!("baking {}", input.display()))?;
    }
    Ok(())
}

fn bake_one(args: &BakeArgs, input: &Path, out: &Path) -> Result<()> {
    let args = &BakeArgs { out: out.to_path_buf(), ..args.clone() };
    let t0 = Instant::now();
    let scene = load_input(input)?;
    let t_load = t0.elapsed().as_secs_f64();
    let settings = BakeSettings {
        virtual_extent: args.extent,
        texel_density: args.density,
        max_quad_resolution: args.max_res,
        weld_tolerance: args.weld,
    };
    let density = densities(&scene, &settings.atlas_config(), settings.density_rule());
    let total_tris = scene.triangle_count();
    let bar = crate::progress(scene.instances.len() as u64, "bake");
    let baked = htex_bake::bake(&scene, &settings, |done, _, name| {
        bar.set_position(done as u64);
        bar.set_message(name.to_string());
    })
    .with_context(|| format!("{}", input.display()))?;
    bar.finish_and_clear();
    if args.param == crate::Param::Uv {
        return bake_uv(args, input, &scene, &baked, t0);
    }
    let t_build = t0.elapsed().as_secs_f64() - t_load;
    for (o, d) in baked.objects.iter().zip(&density) {
        let r = &o.report;
        outln!(
            "object `{}`: texel density {d:.4} per unit (before any fit scaling), {} faces, {} quads, quad resolution {}, {} levels; welded {}, dropped {} degenerate + {} duplicate + {} invalid faces, {} flipped, {} non-manifold edges, {} boundary edges, {} isolated vertices",
            o.name, r.faces, r.edges, 1 << o.layout.quad_log2, o.layout.levels, r.welded_vertices, r.degenerate_faces,
            r.duplicate_faces, r.invalid_faces, r.flipped_faces, r.non_manifold_edges, r.boundary_edges, r.isolated_vertices
        )?;
    }
    baked.save(&args.out)?;
    let secs = t0.elapsed().as_secs_f64();
    outln!(
        "wrote {}: {} objects, {total_tris} triangles in {secs:.2} s ({:.0} triangles/s; load {t_load:.2} s, halfedges and layout {t_build:.2} s, write {:.2} s), packing efficiency {:.1} %",
        args.out.display(),
        baked.objects.len(),
        total_tris as f64 / secs.max(1e-9),
        secs - t_load - t_build,
        100.0 * baked.atlas.packing_efficiency
    )?;
    if args.verify {
        verify(&baked)?;
    }
    Ok(())
}

/// `shadel bake --param uv`: UV atlases at the texel density of the Htex layout just baked.
fn bake_uv(
    args: &BakeArgs,
    input: &Path,
    scene: &Scene,
    htex: &BakedLayout,
    t0: Instant,
) -> Result<()> {
    anyhow::ensure!(!args.verify, "--verify checks Htex seams; it does not apply to --param uv");
    let options = UvLayoutOptions {
        source: args.uv_source,
        gutter: args.gutter,
        virtual_extent: args.extent,
    };
    let bar = crate::progress(scene.instances.len() as u64, "unwrap");
    let layout = UvLayout::build(scene, htex, &options, |done, _| {
        bar.set_position(done as u64);
        bar.set_message(scene.meshes[scene.instances[done].mesh as usize].name.clone());
    })
    .with_context(|| format!("{}", input.display()))?;
    bar.finish_and_clear();
    let secs = t0.elapsed().as_secs_f64();
    for o in &layout.objects {
        print_uv_object(o)?;
    }
    layout.save(&args.out)?;
    outln!(
        "wrote {}: {} objects, {} triangles in {secs:.2} s, {} texels in all levels",
        args.out.display(),
        layout.objects.len(),
        scene.triangle_count(),
        layout.table_texels()
    )?;
    Ok(())
}

fn print_uv_object(o: &UvObject) -> Result<()> {
    let (a, u) = (&o.atlas, o.summary());
    outln!(
        "object `{}`: {}×{} texels at {:.2} per unit, {} charts ({}), utilisation {:.1} %, gutter share {:.1} %, {} levels, level 0 at {:?}",
        o.name,
        a.width,
        a.height,
        a.texels_per_unit,
        u.charts,
        if a.from_mesh_uvs { "the mesh's UVs" } else { "unwrapped" },
        100.0 * u.utilization(),
        100.0 * u.gutter_share(),
        o.levels(),
        o.level_origin[0]
    )
}

/// `shadel inspect` on a UV layout file.
fn inspect_uv(path: &Path) -> Result<()> {
    let layout = UvLayout::load(path)?;
    outln!(
        "{}: UV layout, {} objects, virtual extent {2}×{2} texels, gutter {3}",
        path.display(),
        layout.objects.len(),
        layout.extent,
        layout.gutter
    )?;
    for o in &layout.objects {
        print_uv_object(o)?;
    }
    let u = layout.summary();
    outln!(
        "charts: {}, level-0 texels: {}, utilisation: {:.1} %, gutter share: {:.1} %, all levels: {} texels = {:.1} MiB of surface table",
        u.charts,
        u.page_texels,
        100.0 * u.utilization(),
        100.0 * u.gutter_share(),
        layout.table_texels(),
        layout.table_texels() as f64 * 4.0 / (1024.0 * 1024.0)
    )?;
    Ok(())
}

/// Bakes test signals at a resolution small enough to fit memory and prints the seam metrics.
fn verify(baked: &BakedLayout) -> Result<()> {
    let bar = crate::progress(baked.objects.len() as u64, "verify");
    let objects = verify_layout(baked, |done| bar.set_position(done as u64));
    bar.finish_and_clear();
    let mut all = SeamStats::default();
    for o in &objects {
        for (level, s) in o.levels.iter().enumerate() {
            outln!("verify `{}` level {level} (quad resolution {}): max {:.3e} mean {:.3e} over {} pairs", o.name, 1 << (o.base_log2 - level as u32).max(1), s.max, s.mean, s.pairs)?;
        }
        all = all.merge(o.total());
    }
    outln!("max_discontinuity={:.3e}", all.max)?;
    outln!("mean_discontinuity={:.3e}", all.mean)?;
    Ok(())
}

pub fn inspect(path: &Path, png: Option<&Path>) -> Result<()> {
    let mut magic = [0u8; 8];
    if std::fs::File::open(path)
        .and_then(|mut f| std::io::Read::read_exact(&mut f, &mut magic))
        .is_ok()
        && magic == shadel_engine::os_uv::layout::MAGIC
    {
        anyhow::ensure!(png.is_none(), "--png draws Htex layouts only");
        return inspect_uv(path);
    }
    let baked = BakedLayout::load(path)?;
    let c = &baked.atlas.config;
    outln!("{}: {} objects", path.display(), baked.objects.len())?;
    outln!(
        "virtual extent: {0}×{0} texels ({1}×{1} shadels), used height {2}",
        c.virtual_extent,
        c.virtual_extent / 8,
        baked.atlas.used_height
    )?;
    outln!(
        "texel density: {} per unit, quad resolution {}..={}",
        c.texel_density,
        c.min_quad_resolution,
        c.max_quad_resolution
    )?;
    outln!("packing efficiency: {:.1} %", 100.0 * baked.atlas.packing_efficiency)?;
    let mut resident_texels = 0u64;
    for o in &baked.objects {
        let l = &o.layout;
        let texels: u64 = (0..l.levels)
            .map(|lv| (l.cols * l.rows) as u64 * (l.resolution(lv) as u64).pow(2))
            .sum();
        resident_texels += texels;
        outln!(
            "  `{}`: {} faces, {} quads ({}×{}), quad resolution {}, levels {}, level-0 rectangle at {:?}, {} texels",
            o.name, o.mesh.face_count(), o.mesh.edge_count(), l.cols, l.rows, 1 << l.quad_log2, l.levels, l.level_origin[0], texels
        )?;
    }
    outln!(
        "fully resident atlas: {resident_texels} texels = {:.1} MiB at 8 B/texel (RGBA16F)",
        resident_texels as f64 * 8.0 / (1024.0 * 1024.0)
    )?;
    if let Some(png) = png {
        draw_atlas(&baked, png)?;
        outln!("wrote {}", png.display())?;
    }
    Ok(())
}

/// Draws every quad of every level of the used part of the atlas, coloured by object and edge,
/// scaled to at most 1024 px.
fn draw_atlas(baked: &BakedLayout, path: &Path) -> Result<()> {
    // The used part of the virtual texture only.
    let extent = baked
        .objects
        .iter()
        .flat_map(|o| {
            (0..o.layout.levels)
                .map(|l| o.layout.level_origin[l as usize][0] + o.layout.level_size(l)[0])
        })
        .max()
        .unwrap_or(8)
        .max(8);
    let height = baked.atlas.used_height.max(8);
    let scale = (extent.max(height) as f64 / 1024.0).max(1.0);
    let (w, h) = ((extent as f64 / scale).ceil() as u32, (height as f64 / scale).ceil() as u32);
    let mut img = image::RgbImage::from_pixel(w, h, image::Rgb([24, 24, 24]));
    for (k, o) in baked.objects.iter().enumerate() {
        let l = &o.layout;
        for level in 0..l.levels {
            let r = l.resolution(level);
            for e in 0..o.mesh.edge_count() as u32 {
                let [x0, y0] = l.texel_address(level, e, 0, 0);
                let hash = (k as u32).wrapping_mul(2654435761) ^ e.wrapping_mul(40503);
                let shade = 1.0 - 0.5 * level as f32 / l.levels.max(1) as f32;
                let rgb = [hash & 255, (hash >> 8) & 255, (hash >> 16) & 255]
                    .map(|c| ((80 + c % 176) as f32 * shade) as u8);
                let (px0, py0) = ((x0 as f64 / scale) as u32, (y0 as f64 / scale) as u32);
                let (px1, py1) = (
                    ((x0 + r) as f64 / scale).ceil() as u32,
                    ((y0 + r) as f64 / scale).ceil() as u32,
                );
                for y in py0..py1.min(h) {
                    for x in px0..px1.min(w) {
                        img.put_pixel(x, y, image::Rgb(rgb));
                    }
                }
            }
        }
    }
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .context("encoding the atlas PNG")?;
    crate::write_atomic(path, &bytes)
}
