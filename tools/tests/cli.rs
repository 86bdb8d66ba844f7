//! The `shadel` binary end to end: `bake --verify` on every scene in the repository reports
//! `max_discontinuity` ≤ 1e-4; `inspect` reads what `bake` wrote; bad input fails cleanly.

use std::path::PathBuf;
use std::process::Command;

fn shadel() -> Command {
    Command::new(env!("CARGO_BIN_EXE_shadel"))
}

fn repo(p: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..").join(p)
}

/// A fresh folder, removed with everything in it when the returned guard drops.
fn tmpdir(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("shadel-cli-{name}-")).tempdir().unwrap()
}

fn value(stdout: &str, key: &str) -> f64 {
    let line = stdout
        .lines()
        .find(|l| l.starts_with(&format!("{key}=")))
        .unwrap_or_else(|| panic!("no {key}= in:\n{stdout}"));
    line[key.len() + 1..].trim().parse().unwrap()
}

#[test]
fn bake_verify_every_scene_is_seamless() {
    let dir_guard = tmpdir("bake");
    let dir = dir_guard.path();
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(repo("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 5);
    for scene in scenes {
        let out = dir.join(format!("{}.htexl", scene.file_stem().unwrap().to_string_lossy()));
        let o =
            shadel().arg("bake").arg(&scene).arg("-o").arg(&out).arg("--verify").output().unwrap();
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{}: {}", scene.display(), String::from_utf8_lossy(&o.stderr));
        let max = value(&stdout, "max_discontinuity");
        eprintln!("{}: max_discontinuity={max:.3e}", scene.display());
        assert!(max <= 1e-4, "{}: {max}", scene.display());
        // Every level was checked: coarser levels appear in the per-level lines.
        assert!(stdout.contains("level 0") && stdout.contains("quad resolution 2)"), "{stdout}");
        let i = shadel()
            .arg("inspect")
            .arg(&out)
            .arg("--png")
            .arg(dir.join("atlas.png"))
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&i.stdout);
        assert!(
            i.status.success()
                && text.contains("packing efficiency")
                && text.contains("fully resident atlas"),
            "{text}"
        );
    }
}

/// What the library bakes (`shadel_htex::bake`, as `shadel-htex`'s `examples/bake.rs` calls it,
/// with no Vulkan linked) is byte for byte what `shadel bake` writes.
#[test]
fn the_library_bakes_what_the_cli_writes() {
    use shadel_engine::htex::bake::{bake, BakeSettings};
    let dir_guard = tmpdir("library");
    let dir = dir_guard.path();
    for mesh in
        ["scenes/spot/spot.obj", "scenes/cornell/CornellBox-Original.obj", "scenes/table.toml"]
    {
        let out = dir.join("cli.htexl");
        let o = shadel().arg("bake").arg(repo(mesh)).arg("-o").arg(&out).output().unwrap();
        assert!(o.status.success(), "{mesh}: {}", String::from_utf8_lossy(&o.stderr));
        let scene = shadel_engine::scene::Scene::load(repo(mesh)).unwrap();
        let baked = bake(&scene, &BakeSettings::default(), |_, _, _| {}).unwrap();
        assert!(
            baked.to_bytes() == std::fs::read(&out).unwrap(),
            "{mesh}: the library's bytes differ from the CLI's"
        );
    }
}

/// `docs/cli.md` is what the binary prints of its own flags (`shadel cli-reference`): a flag
/// added, renamed or re-documented without regenerating it fails here.
#[test]
fn cli_reference_matches_the_code() {
    let o = shadel().arg("cli-reference").output().unwrap();
    assert!(o.status.success());
    let printed = String::from_utf8(o.stdout).unwrap();
    let committed = std::fs::read_to_string(repo("docs/cli.md")).unwrap();
    assert!(
        printed.trim_end() == committed.trim_end(),
        "docs/cli.md is stale: run `shadel cli-reference > docs/cli.md`"
    );
    for flag in ["--lod-bias", "--primary", "--weld", "--trilinear", "--uv-layout"] {
        assert!(committed.contains(&format!("`{flag}`")), "{flag} is not in docs/cli.md");
    }
}

/// A weld tolerance that is negative or not a number is refused, naming the flag, before any work.
/// `--smooth-angle` reaches the scene loader of every command: out of range it is refused by
/// name, and 0 (flat) renders the torus otherwise than the default (smooth).
#[test]
fn smooth_angle_is_checked_and_changes_the_shading() {
    let dir_guard = tmpdir("smooth");
    let dir = dir_guard.path();
    let render = |angle: &str, out: &std::path::Path| {
        shadel()
            .args(["--smooth-angle", angle, "reference"])
            .arg(repo("scenes/torus.toml"))
            .args(["--spp", "2", "--size", "16x16", "--no-cache", "-o"])
            .arg(out)
            .output()
            .unwrap()
    };
    let o = render("200", &dir.join("bad.exr"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--smooth-angle 200"), "{err}");
    assert!(!dir.join("bad.exr").exists());
    let (flat, smooth) = (dir.join("flat.exr"), dir.join("smooth.exr"));
    for (angle, out) in [("0", &flat), ("60", &smooth)] {
        let o = render(angle, out);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    assert_ne!(std::fs::read(flat).unwrap(), std::fs::read(smooth).unwrap());
}

#[test]
fn bake_refuses_a_negative_or_nan_weld() {
    let dir_guard = tmpdir("weld");
    let dir = dir_guard.path();
    for weld in ["-1", "NaN", "inf"] {
        let out = dir.join("w.htexl");
        let o = shadel()
            .arg("bake")
            .arg(repo("scenes/torus.toml"))
            .arg("-o")
            .arg(&out)
            .arg("--weld")
            .arg(weld)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains("--weld"), "--weld {weld}: {err}");
        assert!(!out.exists(), "--weld {weld} wrote a layout");
    }
}

#[test]
fn bad_input_fails_with_a_message_and_leaves_no_output() {
    let dir_guard = tmpdir("bad");
    let dir = dir_guard.path();
    let obj = dir.join("broken.obj");
    std::fs::write(&obj, "v 0 0 0\nv 1 0 0\nf 1 2 7\n").unwrap();
    let out = dir.join("broken.htexl");
    let o = shadel().arg("bake").arg(&obj).arg("-o").arg(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("broken.obj") && err.contains("line 3"), "{err}");
    assert!(!out.exists(), "a failed bake left a file");
    // A damaged layout is rejected by inspect.
    let good = dir.join("good.htexl");
    assert!(shadel()
        .arg("bake")
        .arg(repo("scenes/torus.toml"))
        .arg("-o")
        .arg(&good)
        .status()
        .unwrap()
        .success());
    let mut bytes = std::fs::read(&good).unwrap();
    let n = bytes.len();
    bytes[n / 2] ^= 0x10;
    std::fs::write(&good, &bytes).unwrap();
    let o = shadel().arg("inspect").arg(&good).output().unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("checksum"));
    // An option out of range names the flag and writes nothing.
    let render_out = dir.join("biased");
    let o = shadel()
        .args([
            "render",
            "--method",
            "os-htex",
            "--lod-bias",
            "40",
            "--frames",
            "1",
            "--size",
            "8x8",
            "--out",
        ])
        .arg(&render_out)
        .arg(repo("scenes/torus.toml"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("--lod-bias 40"), "{err}");
    assert!(!render_out.exists(), "a refused render left its folder");
}

#[test]
fn graph_export_shows_culled_nodes() {
    // 100 k triangles at 256²: the default traces the primary hits, so ask for the draw.
    let o = shadel()
        .arg("graph")
        .arg(repo("scenes/blob.toml"))
        .args(["--primary", "raster"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let culled: Vec<&str> =
        json["culled"].as_array().unwrap().iter().map(|c| c["name"].as_str().unwrap()).collect();
    assert!(culled.contains(&"shade"), "a scene without lights shades nothing: {culled:?}");
    let nodes: Vec<&str> =
        json["nodes"].as_array().unwrap().iter().map(|n| n["name"].as_str().unwrap()).collect();
    assert_eq!(nodes.first(), Some(&"clear raster"), "the rasterized visibility comes first");
    assert!(nodes.contains(&"rasterize") && nodes.contains(&"prez"));
    assert_eq!(nodes.last(), Some(&"gather"));
    let dot = shadel().arg("graph").arg(repo("scenes/cornell.toml")).arg("--dot").output().unwrap();
    assert!(String::from_utf8_lossy(&dot.stdout).starts_with("digraph"));
}

#[test]
fn reference_is_cached() {
    let dir_guard = tmpdir("reference");
    let dir = dir_guard.path();
    let run = |out: &str| {
        shadel()
            .env("SHADEL_CACHE_DIR", dir.join("cache"))
            .args(["reference", "--spp", "4", "--size", "16x16", "-o"])
            .arg(dir.join(out))
            .arg(repo("scenes/cornell.toml"))
            .output()
            .unwrap()
    };
    let first = run("a.exr");
    assert!(first.status.success(), "{}", String::from_utf8_lossy(&first.stderr));
    assert!(
        String::from_utf8_lossy(&first.stderr).contains("wrote"),
        "the first run renders and says so"
    );
    let second = run("b.exr");
    assert!(String::from_utf8_lossy(&second.stderr).contains("from the cache"));
    assert_eq!(
        std::fs::read(dir.join("a.exr")).unwrap(),
        std::fs::read(dir.join("b.exr")).unwrap()
    );
    assert!(dir.join("b.png").exists());
    // The reference is EXR: another extension is refused before anything is rendered or cached.
    let png = run("c.png");
    assert!(
        !png.status.success()
            && String::from_utf8_lossy(&png.stderr).contains("name the output *.exr"),
        "{}",
        String::from_utf8_lossy(&png.stderr)
    );
    // A truncated cache entry is not copied out: it is rendered again.
    let entry = std::fs::read_dir(dir.join("cache")).unwrap().next().unwrap().unwrap().path();
    let bytes = std::fs::read(&entry).unwrap();
    std::fs::write(&entry, &bytes[..bytes.len() / 2]).unwrap();
    let third = run("d.exr");
    let err = String::from_utf8_lossy(&third.stderr);
    assert!(
        third.status.success() && err.contains("damaged cache entry") && err.contains("wrote"),
        "{err}"
    );
    assert_eq!(
        std::fs::read(dir.join("a.exr")).unwrap(),
        std::fs::read(dir.join("d.exr")).unwrap()
    );
}

fn json_file(p: &std::path::Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
        .unwrap()
}

fn names(v: &serde_json::Value, key: &str) -> Vec<String> {
    v[key]
        .as_array()
        .unwrap_or_else(|| panic!("no `{key}` array"))
        .iter()
        .map(|n| n.as_str().map_or_else(|| n["name"].as_str().unwrap().to_string(), String::from))
        .collect()
}

/// `shadel graph` and `shadel render` resolve options in one place: for every scene (at its own
/// bounces) they agree on the live nodes, and `render`'s stats follow the one schema —
/// warm-up out of the means, nothing reported that the method does not have, no reservoirs
/// without GI, no Htex bytes for pt, no TLAS rebuild for a static scene.
#[test]
fn graph_and_render_agree_and_stats_leave_out_what_a_scene_does_not_need() {
    let dir_guard = tmpdir("agree");
    let dir = dir_guard.path();
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(repo("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    let mut runs: Vec<(PathBuf, &str, Vec<&str>)> = scenes
        .iter()
        .flat_map(|s| [(s.clone(), "os-htex", vec![]), (s.clone(), "ss-restir", vec![])])
        .collect();
    runs.push((repo("scenes/cornell.toml"), "ss-restir", vec!["--bounces", "0"]));
    runs.push((repo("scenes/cornell.toml"), "os-htex", vec!["--bounces", "0"]));
    runs.push((repo("scenes/cornell.toml"), "pt", vec![]));
    runs.push((repo("scenes/moving.toml"), "pt", vec![]));
    runs.push((repo("scenes/cornell.toml"), "os-uv", vec![]));
    runs.push((repo("scenes/cornell.toml"), "os-uv", vec!["--bounces", "0"]));
    runs.push((repo("scenes/moving.toml"), "os-uv", vec![]));
    runs.push((repo("scenes/moving.toml"), "os-htex", vec!["--primary", "ray"]));
    runs.push((repo("scenes/moving.toml"), "ss-restir", vec!["--primary", "ray"]));
    let mut keys_seen = std::collections::BTreeSet::new();
    for (k, (scene, method, extra)) in runs.iter().enumerate() {
        let what = format!("{} {method} {extra:?}", scene.display());
        let g = shadel()
            .arg("graph")
            .arg(scene)
            .args(["--method", method, "--size", "16x16"])
            .args(extra)
            .output()
            .unwrap();
        assert!(g.status.success(), "{what}: {}", String::from_utf8_lossy(&g.stderr));
        let graph: serde_json::Value = serde_json::from_slice(&g.stdout).unwrap();
        let out = dir.join(format!("run{k}"));
        let r = shadel()
            .arg("--validation")
            .arg("render")
            .arg(scene)
            .args(["--method", method, "--size", "16x16", "--frames", "2", "--out"])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap();
        assert!(r.status.success(), "{what}: {}", String::from_utf8_lossy(&r.stderr));
        let stats = json_file(&out.join("stats.json"));
        keys_seen.extend(stats.as_object().unwrap().keys().cloned());
        // The options echoed as the render resolved them, under the flags' names.
        assert_eq!(stats["options"]["size"], serde_json::json!([16, 16]), "{what}");
        assert!(stats["options"]["primary"].as_str().is_some(), "{what}");
        assert_eq!(names(&stats["graph"], "nodes"), names(&graph, "nodes"), "{what}: live nodes");
        assert_eq!(stats["method"], *method);
        assert_eq!(stats["sanitized"], 0, "{what}: nothing non-finite");
        // An unlit scene shades nothing, and prez reads the rasterized visibility: no ray at all.
        // The default rasterizes where the scene has at most 16 triangles per pixel (of 256).
        let loaded = shadel_engine::scene::Scene::load(scene).unwrap();
        let auto = shadel_engine::raster::Primary::Auto
            .resolve(
                loaded.triangle_count() as u64,
                16 * 16,
                shadel_engine::raster::SMALL_TRIANGLE_PIXELS,
            )
            .name();
        let primary = if *method == "pt" || extra.contains(&"ray") { "ray" } else { auto };
        assert_eq!(stats["primary"], primary, "{what}");
        assert_eq!(
            names(&stats["graph"], "nodes").contains(&"rasterize".to_string()),
            primary == "raster",
            "{what}: the raster node runs"
        );
        let unlit = scene.ends_with("blob.toml") && primary == "raster";
        assert_eq!(
            stats["rays_per_frame"].as_f64().unwrap() > 0.0,
            !unlit,
            "{what}: rays are counted"
        );
        assert_eq!(stats["warmup_frames"], 1, "{what}");
        assert!(
            stats["warmup_ms"].as_f64().unwrap() > 0.0
                && stats["frame_ms_mean"].as_f64().unwrap() > 0.0,
            "{what}"
        );
        // Timed by phase (the default): the phases' times add up to the frame, the draw's phase
        // exactly when it rasterizes, and no per-node times.
        assert_eq!(stats["timing"], "phases", "{what}");
        let phases = stats["phases_ms_mean"].as_object().unwrap();
        use shadel_engine::report::{DENOISE_PHASE, DRAW_PHASE, FRONT_PHASE, SHADING_PHASE};
        assert!(
            phases
                .keys()
                .all(|k| [DRAW_PHASE, FRONT_PHASE, SHADING_PHASE, DENOISE_PHASE]
                    .contains(&k.as_str())),
            "{what}: {phases:?}"
        );
        // `render` shows os-htex denoised where the scene has light, and only os-htex.
        let denoised = *method == "os-htex" && !scene.ends_with("blob.toml");
        assert_eq!(phases.contains_key(DENOISE_PHASE), denoised, "{what}: {phases:?}");
        assert_eq!(phases.contains_key(DRAW_PHASE), primary == "raster", "{what}: {phases:?}");
        let sum: f64 = phases.values().map(|v| v.as_f64().unwrap()).sum();
        let frame = stats["frame_ms_mean"].as_f64().unwrap();
        assert!((sum - frame).abs() <= 1e-6 * frame, "{what}: {sum} vs {frame}");
        assert!(
            stats.get("nodes_ms_mean").is_none() && stats.get("between_nodes_ms_mean").is_none(),
            "{what}"
        );
        if let Some(share) = stats.get("prez_allocate_remap_share") {
            let front = phases.get(DRAW_PHASE).map_or(0.0, |v| v.as_f64().unwrap())
                + phases[FRONT_PHASE].as_f64().unwrap();
            assert!(
                (share.as_f64().unwrap() - front / frame).abs() < 1e-9,
                "{what}: the front is the draw and prez + allocate + remap"
            );
        }
        let animated = std::fs::read_to_string(scene).unwrap().contains("\nanimation = ");
        assert_eq!(
            stats["tlas_builds"],
            if animated { 2 } else { 1 },
            "{what}: a static scene never rebuilds its TLAS"
        );
        let htex_bytes = stats["memory_bytes"]["scene"]["htex"].as_u64().unwrap();
        let textures = stats["memory_bytes"]["scene"]["textures"].as_u64().unwrap();
        assert_eq!(textures, 0, "{what}: no scene here has textures, so none take memory");
        if *method == "pt" {
            assert_eq!(htex_bytes, 0, "{what}: pt bakes and uploads nothing of Htex");
            for absent in
                ["reservoir_bytes", "pool_capacity", "page_table_bytes", "covered_pixels", "restir"]
            {
                assert!(stats.get(absent).is_none(), "{what}: `{absent}` does not apply to pt");
            }
            assert_eq!(
                stats["memory_bytes"]["graph"].as_object().unwrap().len(),
                2,
                "{what}: pt's graph holds the image and the stats only"
            );
        } else if *method == "ss-restir" {
            assert_eq!(htex_bytes, 0, "{what}: screen space needs no Htex");
            let gi = names(&graph, "nodes").iter().any(|n| n == "ss spatial");
            assert_eq!(
                stats["reservoir_bytes"].as_u64().unwrap() > 0,
                gi,
                "{what}: reservoirs exactly when ReSTIR GI runs"
            );
            assert!(
                stats["disoccluded_pixels_last_frame"].is_u64()
                    && stats.get("pool_capacity").is_none(),
                "{what}"
            );
        } else {
            let uv_bytes = stats["memory_bytes"]["scene"]["uv"].as_u64().unwrap();
            if *method == "os-uv" {
                assert!(
                    htex_bytes == 0 && uv_bytes > 0,
                    "{what}: os-uv uploads UV tables, no Htex"
                );
                assert!(
                    stats["seam_pixels_last_frame"].is_u64()
                        && stats["uv_atlas"]["charts"].as_u64().unwrap() > 0,
                    "{what}"
                );
                assert!(out.join("seam.png").exists(), "{what}: the seam mask is written");
            } else {
                assert!(
                    htex_bytes > 0
                        && uv_bytes == 0
                        && stats.get("seam_pixels_last_frame").is_none(),
                    "{what}"
                );
            }
            // Texels are shaded, and over-shading reported, only where shade runs.
            assert_eq!(
                stats.get("overshading").is_some(),
                names(&graph, "nodes").iter().any(|n| n == "shade"),
                "{what}: over-shading"
            );
            let gi = names(&graph, "nodes").iter().any(|n| n == "spatial");
            let reservoirs = stats["reservoir_bytes"].as_u64().unwrap();
            assert_eq!(
                reservoirs > 0,
                gi,
                "{what}: reservoirs exactly when ReSTIR GI runs ({reservoirs} B)"
            );
            assert_eq!(stats.get("restir").is_some(), gi, "{what}");
            let graph_bytes: u64 = graph["resources"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|r| r["name"] == "reservoirs")
                .map(|r| r["bytes"].as_u64().unwrap())
                .sum();
            // The plan's pool is the first frame's; the default follows the request after.
            let (first, now) = match (stats.get("pool_capacity_first"), stats.get("pool_capacity"))
            {
                (Some(f), Some(n)) => (f.as_u64().unwrap(), n.as_u64().unwrap()),
                _ => (1, 1),
            };
            assert_eq!(
                graph_bytes * 2 * now,
                reservoirs * first,
                "{what}: `graph` shows the bytes `render` allocates (pool {first} → {now} slots)"
            );
        }
    }
    // docs/stats.md lists exactly the keys these renders wrote (every method, with and without
    // GI, rasterized and traced; `--timing nodes` adds the per-node keys, checked below).
    let doc = std::fs::read_to_string(repo("docs/stats.md")).unwrap();
    let documented: std::collections::BTreeSet<String> = doc
        .lines()
        .filter_map(|l| l.strip_prefix("| `"))
        .filter_map(|l| l.split('`').next())
        .map(String::from)
        .collect();
    let timed_by_node = ["nodes_ms_mean", "nodes_ms_median", "between_nodes_ms_mean"];
    let r = shadel()
        .arg("render")
        .arg(repo("scenes/cornell.toml"))
        .args(["--method", "pt", "--size", "8x8", "--frames", "2", "--timing", "nodes", "--out"])
        .arg(dir.join("nodes"))
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    keys_seen.extend(
        json_file(&dir.join("nodes/stats.json"))
            .as_object()
            .unwrap()
            .keys()
            .filter(|k| timed_by_node.contains(&k.as_str()))
            .cloned(),
    );
    let undocumented: Vec<&String> = keys_seen.difference(&documented).collect();
    let unseen: Vec<&String> = documented.difference(&keys_seen).collect();
    assert!(undocumented.is_empty() && unseen.is_empty(), "docs/stats.md: keys written but not documented {undocumented:?}; documented but never written {unseen:?}");
}

/// Outputs never replace something that is not a regular file, and two writers of one output
/// do not collide on a shared temporary name.
#[test]
fn outputs_are_written_atomically_and_only_over_regular_files() {
    let dir_guard = tmpdir("atomic");
    let dir = dir_guard.path();
    let scene = repo("scenes/torus.toml");
    // A folder where the layout file should go is refused, and left alone.
    let blocker = dir.join("layout.htexl");
    std::fs::create_dir_all(&blocker).unwrap();
    let o = shadel().arg("bake").arg(&scene).arg("-o").arg(&blocker).output().unwrap();
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("not a regular file"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(blocker.is_dir());
    // Two bakes to one file at once both succeed and leave one valid file and no temporary files.
    let out = dir.join("twice.htexl");
    let a = shadel().arg("bake").arg(&scene).arg("-o").arg(&out).spawn().unwrap();
    let b = shadel().arg("bake").arg(&scene).arg("-o").arg(&out).spawn().unwrap();
    assert!(
        a.wait_with_output().unwrap().status.success()
            && b.wait_with_output().unwrap().status.success()
    );
    let i = shadel().arg("inspect").arg(&out).output().unwrap();
    assert!(i.status.success(), "{}", String::from_utf8_lossy(&i.stderr));
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".tmp") || n.contains(".tmp."))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

/// Progress goes through indicatif, which draws nothing into a log: piped stderr carries no
/// carriage returns or terminal escape codes.
#[test]
fn progress_writes_no_escape_codes_into_logs() {
    let dir_guard = tmpdir("progress");
    let dir = dir_guard.path();
    let out = dir.join("t.htexl");
    let o = shadel()
        .arg("bake")
        .arg(repo("scenes/torus.toml"))
        .arg("-o")
        .arg(&out)
        .arg("--verify")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains('\u{1b}') && !err.contains('\r'), "escape codes in a log: {err:?}");
}

/// `--out` is written as a unit: a render killed half-way leaves the previous run's outputs
/// untouched (no stray temporary files), and the next run cleans up what the killed one staged
/// and removes the earlier run's outputs that it does not write itself.
#[test]
fn output_folder_is_written_as_a_unit() {
    let dir_guard = tmpdir("unit");
    let dir = dir_guard.path();
    let out = dir.join("out");
    let scene = repo("scenes/torus.toml");
    let run = |args: &[&str]| {
        shadel()
            .arg("render")
            .arg(&scene)
            .args(["--size", "16x16", "--out"])
            .arg(&out)
            .args(args)
            .output()
            .unwrap()
    };
    let o = run(&["--method", "pt", "--frames", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let before = std::fs::read(out.join("accum.exr")).unwrap();
    let mut child = shadel()
        .arg("render")
        .arg(&scene)
        .args(["--size", "16x16", "--method", "pt", "--frames", "100000", "--out"])
        .arg(&out)
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(3000));
    child.kill().unwrap();
    child.wait().unwrap();
    assert_eq!(
        std::fs::read(out.join("accum.exr")).unwrap(),
        before,
        "the killed run changed the outputs"
    );
    let names = |d: &std::path::Path| {
        std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect::<Vec<_>>()
    };
    assert!(
        names(&out).iter().all(|n| !n.starts_with('.')),
        "temporary files inside the folder: {:?}",
        names(&out)
    );
    // The visibility pass writes visibility.png and stats.json only: the pt images go.
    let o = run(&["--method", "visibility"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut now = names(&out);
    now.sort();
    assert_eq!(now, ["stats.json", "visibility.png"]);
    assert!(
        names(dir).iter().all(|n| !n.contains("staging")),
        "the killed run's staging folder stayed: {:?}",
        names(dir)
    );
}

/// Two renders with the same arguments write the same EXR bytes (os-htex with ReSTIR GI, whose
/// compute work runs on several threads; the EXR encoder, compressing its six 64×64 blocks in parallel, stores them in order).
#[test]
fn renders_are_reproducible_byte_for_byte() {
    let dir_guard = tmpdir("reproducible");
    let dir = dir_guard.path();
    let files: Vec<(Vec<u8>, Vec<u8>)> = (0..3)
        .map(|k| {
            let out = dir.join(format!("out{k}"));
            let o = shadel()
                .arg("render")
                .arg(repo("scenes/cornell.toml"))
                .args(["--method", "os-htex", "--size", "160x96", "--frames", "3", "--out"])
                .arg(&out)
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            (
                std::fs::read(out.join("frame.exr")).unwrap(),
                std::fs::read(out.join("accum.exr")).unwrap(),
            )
        })
        .collect();
    assert!(files.iter().all(|f| *f == files[0]), "the same render wrote different EXR bytes");
}

/// Output that cannot be written is an error, not a panic: a full disk (`/dev/full`) on stdout
/// exits 1 with a message; standard error on a full disk does not stop a render.
#[test]
fn a_full_disk_is_an_error_not_a_panic() {
    let dir_guard = tmpdir("full");
    let dir = dir_guard.path();
    let out = dir.join("t.htexl");
    let o =
        shadel().arg("bake").arg(repo("scenes/torus.toml")).arg("-o").arg(&out).output().unwrap();
    assert!(o.status.success());
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let o = shadel().arg("inspect").arg(&out).stdout(full).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("cannot write to standard output") && !err.contains("panicked"), "{err}");
    let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
    let o = shadel()
        .arg("render")
        .arg(repo("scenes/torus.toml"))
        .args(["--method", "pt", "--frames", "1", "--size", "8x8", "--out"])
        .arg(dir.join("r"))
        .stderr(full)
        .output()
        .unwrap();
    assert!(o.status.success() && dir.join("r/stats.json").exists());
}

/// `bake --param uv` writes a UV layout that `inspect` describes and `render --method os-uv
/// --uv-layout` uses; a damaged one is refused naming the file, and a layout baked from
/// another scene is refused naming the object.
#[test]
fn uv_layouts_bake_inspect_and_render() {
    let dir_guard = tmpdir("uv");
    let dir = dir_guard.path();
    let layout = dir.join("cornell.uvl");
    let o = shadel()
        .arg("bake")
        .arg(repo("scenes/cornell.toml"))
        .args(["--param", "uv", "-o"])
        .arg(&layout)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let i = shadel().arg("inspect").arg(&layout).output().unwrap();
    let text = String::from_utf8_lossy(&i.stdout);
    assert!(
        i.status.success()
            && text.contains("UV layout")
            && text.contains("charts:")
            && text.contains("gutter share"),
        "{text}"
    );
    let out = dir.join("render");
    let r = shadel()
        .arg("--validation")
        .arg("render")
        .arg(repo("scenes/cornell.toml"))
        .args(["--method", "os-uv", "--size", "16x16", "--frames", "2", "--uv-layout"])
        .arg(&layout)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    assert_eq!(json_file(&out.join("stats.json"))["sanitized"], 0);
    let mut bytes = std::fs::read(&layout).unwrap();
    let n = bytes.len();
    bytes[n - 3] ^= 0xff;
    let damaged = dir.join("damaged.uvl");
    std::fs::write(&damaged, &bytes).unwrap();
    let r = shadel()
        .arg("render")
        .arg(repo("scenes/cornell.toml"))
        .args(["--method", "os-uv", "--size", "16x16", "--uv-layout"])
        .arg(&damaged)
        .arg("--out")
        .arg(dir.join("bad"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        !r.status.success() && err.contains("damaged.uvl") && err.contains("checksum"),
        "{err}"
    );
    let r = shadel()
        .arg("render")
        .arg(repo("scenes/torus.toml"))
        .args(["--method", "os-uv", "--size", "16x16", "--uv-layout"])
        .arg(&layout)
        .arg("--out")
        .arg(dir.join("other"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && err.contains("bake it from this scene"), "{err}");
}

/// Several inputs bake into a folder in one process, one file per input, byte for byte the
/// files a single-input bake writes; two runs write identical bytes (Htex and UV layouts).
#[test]
fn many_inputs_bake_into_a_folder_deterministically() {
    let dir_guard = tmpdir("many");
    let dir = dir_guard.path();
    let inputs = [repo("scenes/torus.toml"), repo("scenes/cornell.toml")];
    for (param, ext) in [("htex", "htexl"), ("uv", "uvl")] {
        let mut runs = Vec::new();
        for run in 0..2 {
            let out = dir.join(format!("{param}{run}"));
            let o = shadel()
                .arg("bake")
                .args(&inputs)
                .args(["--param", param, "-o"])
                .arg(&out)
                .output()
                .unwrap();
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            runs.push(
                ["torus", "cornell"]
                    .map(|n| std::fs::read(out.join(format!("{n}.{ext}"))).unwrap()),
            );
        }
        assert!(runs[0] == runs[1], "{param}: two runs differ");
        let single = dir.join(format!("single.{ext}"));
        let o = shadel()
            .arg("bake")
            .arg(&inputs[0])
            .args(["--param", param, "-o"])
            .arg(&single)
            .output()
            .unwrap();
        assert!(o.status.success());
        assert!(
            std::fs::read(&single).unwrap() == runs[0][0],
            "{param}: the folder's file equals a single bake"
        );
    }
    // Two inputs with one name would overwrite each other: refused, naming the input.
    let o = shadel()
        .arg("bake")
        .arg(&inputs[0])
        .arg(&inputs[0])
        .arg("-o")
        .arg(dir.join("dup"))
        .output()
        .unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("torus"));
}

/// `bench --shard` out of range and `bench merge` of a folder that is not a shard's fail with a
/// message naming what is wrong, and write no output folder; `bench` without a suite asks for one.
#[test]
fn bench_shards_and_merge_refuse_bad_input() {
    let dir_guard = tmpdir("shards");
    let dir = dir_guard.path();
    let out = dir.join("out");
    for shard in ["3/2", "0/2", "two"] {
        let o = shadel()
            .arg("bench")
            .arg(repo("benches/suite.toml"))
            .args(["--quick", "--shard", shard, "--out"])
            .arg(&out)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains("I/N"), "--shard {shard}: {err}");
    }
    let o = shadel().args(["bench", "merge"]).arg(dir).arg("--out").arg(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("not a shard folder"), "{err}");
    std::fs::write(dir.join("shard.json"), "{\"format\": \"something else\"}").unwrap();
    let o = shadel().args(["bench", "merge"]).arg(dir).arg("--out").arg(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("shard.json"), "{err}");
    assert!(!out.exists(), "a refused merge left its folder");
    let o = shadel().arg("bench").output().unwrap();
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("<SUITE>"));
}

/// `scripts/gpu-check.sh --tiny` (what a GPU machine runs, on lavapipe at its quick size) writes
/// summary.json naming the device, with every method's cost and error on both scenes, and
/// report.md; an unknown argument is refused.
#[test]
fn gpu_check_runs_tiny_on_lavapipe() {
    let dir_guard = tmpdir("gpu-check");
    let out = dir_guard.path().join("check");
    let t0 = std::time::Instant::now();
    let o = Command::new("bash")
        .arg(repo("scripts/gpu-check.sh"))
        .arg("--tiny")
        .arg("--out")
        .arg(&out)
        .env("SHADEL_BIN", env!("CARGO_BIN_EXE_shadel"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(t0.elapsed().as_secs() < 60, "--tiny must stay under a minute");
    let summary = json_file(&out.join("summary.json"));
    assert!(summary["device"].as_str().unwrap().contains("llvmpipe"), "{summary}");
    let scenes = summary["scenes"].as_array().unwrap();
    let scene_names: Vec<&str> = scenes.iter().map(|s| s["scene"].as_str().unwrap()).collect();
    assert_eq!(scene_names, ["cornell-720p", "moving-720p"]);
    for s in scenes {
        let methods: Vec<&str> = s["methods"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["method"].as_str().unwrap())
            .collect();
        assert_eq!(methods, ["os-htex", "ss-restir", "os-uv", "pt"], "{s}");
        for m in s["methods"].as_array().unwrap() {
            for key in ["ms_per_frame", "rays_per_pixel", "relmse"] {
                let v = m[key].as_f64().unwrap_or(f64::NAN);
                assert!(v.is_finite() && v > 0.0, "{} {key}: {m}", s["scene"]);
            }
        }
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("Device: llvmpipe"), "the report names the device");
    let o = Command::new("bash").arg(repo("scripts/gpu-check.sh")).arg("--fast").output().unwrap();
    assert_eq!(o.status.code(), Some(2));
}
