//! The benchmark harness on lavapipe with validation on: the quick suite's outputs (CSV schema,
//! regions, relMSE recomputed from the saved EXRs), the disocclusion mask from the GPU's
//! visibility against its CPU twin, and the seam mask on a cube against the cube's edges.

use std::path::{Path, PathBuf};

use shadel_bench::image_io::read_exr;
use shadel_bench::masks;
use shadel_bench::report::CSV_HEADER;
use shadel_bench::run::{image_path, run_suite, METRICS};
use shadel_bench::suite::Suite;
use shadel_engine::gpu::{GpuConfig, GpuContext};
use shadel_engine::reference::{rel_mse, CpuScene};
use shadel_engine::render::{Method, RenderOptions, Renderer};
use shadel_engine::scene::Scene;

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(p)
}

fn gpu() -> GpuContext {
    GpuContext::new(&GpuConfig { validation: true, ..GpuConfig::from_env() })
        .expect("a Vulkan device (run scripts/setup.sh)")
}

/// `--quick` on the default suite: every (scene, method, seed) has rows for every frame, the
/// columns and names are the documented ones, the dynamic scene has disoccluded rows, and the
/// CSV's last relMSE of each method equals relMSE recomputed from the EXRs the report saved.
#[test]
fn quick_suite_writes_a_consistent_report() {
    let ctx = gpu();
    let suite = Suite::load(&repo("benches/suite.toml"), true).unwrap();
    let dir = std::env::temp_dir().join(format!("shadel-bench-quick-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let t0 = std::time::Instant::now();
    let results = run_suite(&ctx, &suite, &mut |_, _, _| {}).unwrap();
    shadel_bench::report::write(&dir, &suite, &results, &ctx.report().name).unwrap();
    eprintln!("quick suite in {:.1} s", t0.elapsed().as_secs_f64());
    ctx.canary().assert_clean();

    let csv = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(CSV_HEADER));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let regions = ["all", "disoccluded", "seams", "rest"];
    let metrics: Vec<&str> = METRICS
        .iter()
        .copied()
        .chain(["ms", "front_ms", "draw_ms", "rays", "cum_ms", "cum_rays"])
        .collect();
    for r in &rows {
        assert_eq!(r.len(), 7, "{r:?}");
        assert!(regions.contains(&r[4]) && metrics.contains(&r[5]), "{r:?}");
        let v: f64 = r[6].parse().unwrap();
        assert!(v.is_finite() && v >= 0.0, "{r:?}");
        r[2].parse::<u32>().unwrap();
        r[3].parse::<u32>().unwrap();
    }
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        report.contains("| warm-up ms | warm-up / steady |"),
        "the cost table sets the first frame against the steady ones"
    );
    assert!(
        suite.methods.len() > 1
            && report.contains("| method | frame pairs | ms / frame ratio | front ms ratio |"),
        "the methods are set against the first frame by frame"
    );
    for s in &results {
        assert!(report.contains(&format!("## {}", s.name)));
        let first: Vec<&shadel_bench::run::Run> =
            s.runs.iter().filter(|r| r.label == s.runs[0].label).collect();
        for other in
            s.runs.iter().filter(|r| r.label != s.runs[0].label && r.seed == s.runs[0].seed)
        {
            let (pairs, ms, _) = shadel_bench::report::paired_ratios(
                &first,
                &s.runs.iter().filter(|r| r.label == other.label).collect::<Vec<_>>(),
            );
            let want: usize = s
                .runs
                .iter()
                .filter(|r| r.label == other.label)
                .map(|o| {
                    first
                        .iter()
                        .find(|b| b.seed == o.seed)
                        .map_or(0, |b| b.frames.len().min(o.frames.len()) - 1)
                })
                .sum();
            assert!(
                pairs == want && pairs > 0,
                "{} {}: {pairs} pairs, one per steady frame both ran ({want})",
                s.name,
                other.label
            );
            assert!(
                ms.is_some_and(|m| m.is_finite() && m > 0.0),
                "{} {}: {ms:?}",
                s.name,
                other.label
            );
        }
        for run in &s.runs {
            let mine: Vec<&Vec<&str>> = rows
                .iter()
                .filter(|r| r[0] == s.name && r[1] == run.label && r[2] == run.seed.to_string())
                .collect();
            let frames: std::collections::BTreeSet<u32> =
                mine.iter().map(|r| r[3].parse().unwrap()).collect();
            assert_eq!(
                frames.len(),
                run.frames.len(),
                "{} {} seed {}: a row set per frame",
                s.name,
                run.label,
                run.seed
            );
            for region in ["all", "seams", "rest"] {
                assert!(
                    mine.iter().any(|r| r[4] == region && r[5] == "relmse"),
                    "{} {}: region {region}",
                    s.name,
                    run.label
                );
            }
            if s.dynamic {
                assert!(mine.iter().any(|r| r[4] == "disoccluded"), "{}: disoccluded rows", s.name);
            }
            // The first frame's own time, which the report sets against the steady mean.
            assert!(
                run.warmup_ms.is_finite() && run.warmup_ms > 0.0,
                "{} {}: warm-up {} ms",
                s.name,
                run.label,
                run.warmup_ms
            );
            // The front: prez and the allocator for the object-space methods (and the draw where
            // they rasterize), the draw alone for ss-restir, nothing for the path tracer.
            let (front, draw) = run.front_share();
            match run.label.as_str() {
                "pt" => assert_eq!((front, draw), (0.0, 0.0), "{}: pt has no front", s.name),
                "ss-restir" => assert_eq!(front, draw, "{}: ss-restir's front is its draw", s.name),
                _ => assert!(
                    front > draw && front < 1.0,
                    "{} {}: front {front}, draw {draw}",
                    s.name,
                    run.label
                ),
            }
        }
        // Recompute from the EXRs: the first seed's final image against the saved reference.
        let (_, _, reference) = read_exr(&dir.join(format!("{}_reference.exr", s.name))).unwrap();
        for label in ["os-htex", "ss-restir", "os-uv", "pt"] {
            let (_, _, image) = read_exr(&image_path(&dir, &s.name, label)).unwrap();
            let run = s.runs.iter().find(|r| r.label == label).unwrap();
            let last = run.frames.len() - 1;
            let metric = if s.dynamic { "relmse" } else { "relmse_accum" };
            let row = rows
                .iter()
                .find(|r| {
                    r[0] == s.name
                        && r[1] == label
                        && r[2] == run.seed.to_string()
                        && r[3] == last.to_string()
                        && r[4] == "all"
                        && r[5] == metric
                })
                .unwrap();
            let csv_value: f64 = row[6].parse().unwrap();
            let recomputed = rel_mse(&image, &reference);
            assert!(
                (recomputed - csv_value).abs() <= 1e-6 * csv_value.max(1e-12),
                "{} {label}: CSV {csv_value}, from the EXRs {recomputed}",
                s.name
            );
        }
    }
    for f in [
        "cornell_error_vs_time.svg",
        "cornell_error_vs_rays.svg",
        "moving_error_per_frame.svg",
        "moving_strip_disoccluded.png",
    ] {
        assert!(std::fs::metadata(dir.join(f)).is_ok_and(|m| m.len() > 100), "{f}");
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(t0.elapsed().as_secs() < 60, "the quick suite must stay under a minute");
}

/// The disocclusion mask from the GPU's visibility buffer (os-htex's prez) equals the mask
/// from CPU-traced primary hits (its twin) on the moving-object and moving-camera scenes.
#[test]
fn disocclusion_mask_matches_its_cpu_twin() {
    let ctx = gpu();
    for name in ["moving", "cornell-camera"] {
        let scene = Scene::load(repo(&format!("scenes/{name}.toml"))).unwrap();
        let size = (48, 48);
        let o = RenderOptions {
            width: size.0,
            height: size.1,
            bounces: 0,
            samples: 1,
            ..RenderOptions::for_scene(&scene, Method::OsHtex)
        };
        let mut r = Renderer::new(&ctx, &scene, &o).unwrap();
        let mut previous = CpuScene::at_frame(&scene, 0);
        let (mut disoccluded, mut differ, mut covered) = (0, 0, 0);
        for f in 0..6 {
            r.render_frame().unwrap();
            let gpu_hits = r.visibility().unwrap();
            let cpu = CpuScene::at_frame(&scene, f);
            let cpu_hits = masks::primary_hits(&scene, f, size, &cpu);
            let a = masks::disocclusion(&scene, f, size, &gpu_hits, &previous);
            let b = masks::disocclusion(&scene, f, size, &cpu_hits, &previous);
            if f > 0 {
                disoccluded += b.iter().filter(|&&x| x).count();
                differ += a.iter().zip(&b).filter(|(x, y)| x != y).count();
                covered += cpu_hits.iter().filter(|h| h.is_hit()).count();
            }
            previous = cpu;
        }
        eprintln!("{name}: {covered} covered pixels, {disoccluded} disoccluded, {differ} differ");
        assert!(disoccluded > 10, "{name}: motion uncovers surface");
        assert!(disoccluded * 5 < covered, "{name}: most of the surface stays visible");
        // GPU and CPU primary hits differ only at float noise (a pixel on an edge).
        assert!(differ * 200 <= covered, "{name}: {differ} of {covered} differ");
    }
    ctx.canary().assert_clean();
}

/// On a cube, whose UV charts are its faces, the seam mask marks only pixels next to a cube
/// edge (within the bilinear footprint: 1.5 texels of the pixel's coarser mip level), none
/// farther than 2.5 texels, and most of those within half a texel; os-uv's GPU gather writes
/// the same mask.
#[test]
fn seam_mask_marks_the_pixels_next_to_a_cubes_edges() {
    let dir = std::env::temp_dir().join(format!("shadel-bench-cube-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("cube.toml");
    std::fs::write(
        &path,
        "[camera]\neye = [2.2, 1.8, 2.6]\ntarget = [0.0, 0.0, 0.0]\nfov_y = 40.0\n\n[render]\nsize = [64, 64]\nbounces = 0\n\n\
         [[object]]\ngenerator = { kind = \"cube\" }\n\n[[object]]\ngenerator = { kind = \"plane\", resolution = 1 }\nrotate_x = 180.0\ntranslate = [0.0, 4.0, 0.0]\nemission = [5.0, 5.0, 5.0]\n",
    )
    .unwrap();
    let scene = Scene::load(&path).unwrap();
    let size = (64, 64);
    let ctx = gpu();
    let o = RenderOptions {
        width: size.0,
        height: size.1,
        bounces: 0,
        samples: 1,
        ..RenderOptions::for_scene(&scene, Method::OsUv)
    };
    let mut r = Renderer::new(&ctx, &scene, &o).unwrap();
    r.render_frame().unwrap();
    let layout = r.os_uv().unwrap().layout.clone();
    let gpu_seams: Vec<u32> = r.read_output(shadel_engine::object_space::SEAM_MASK).unwrap();
    let cpu = CpuScene::new(&scene);
    let hits = masks::primary_hits(&scene, 0, size, &cpu);
    let marks = masks::seam_footprints(&scene, &layout, 0, size, &hits, &o.os_htex);
    let (mut near, mut near_marked, mut far, mut gpu_differ, mut covered) = (0, 0, 0, 0, 0);
    for (i, (h, m)) in hits.iter().zip(&marks).enumerate() {
        let Some((seam, lod)) = *m else { continue };
        if h.instance != 0 {
            continue; // the light
        }
        covered += 1;
        gpu_differ += (seam != (gpu_seams[i] != 0)) as usize;
        let mesh = &scene.meshes[scene.instances[0].mesh as usize];
        let [a, b, c] = mesh.triangles[h.triangle as usize].map(|k| mesh.positions[k as usize]);
        let p = a + h.b1 * (b - a) + h.b2 * (c - a);
        // Distance to the face's rim: the face is the square of the two coordinates that vary.
        let n = (b - a).cross(c - a).normalize().abs();
        let along: Vec<f32> = (0..3).filter(|&k| n[k] < 0.5).map(|k| 1.0 - p[k].abs()).collect();
        let d = along.iter().fold(f32::MAX, |m, &x| m.min(x));
        // World size of a texel of the coarser and the finer trilinear level.
        let tpu = layout.objects[0].atlas.texels_per_unit;
        let (coarse, fine) =
            (2f32.powf(lod.max(0.0).ceil()) / tpu, 2f32.powf(lod.max(0.0).floor()) / tpu);
        // A bilinear tap lies less than one texel (plus the gutter's rounding) from the point.
        if seam {
            assert!(
                d < 1.5 * coarse,
                "pixel {i}: marked {d} from the nearest edge (texel {coarse})"
            );
        }
        if d > 2.5 * coarse {
            far += 1;
            assert!(!seam, "pixel {i}: {d} from an edge, texel {coarse}: marked");
        } else if d < 0.5 * fine {
            // The outer tap lies beyond the edge unless the point sits just past a texel centre.
            near += 1;
            near_marked += seam as usize;
        }
    }
    eprintln!("{covered} cube pixels: {near} within half a texel of an edge ({near_marked} marked), {far} far from every edge, {gpu_differ} differ from the GPU's mask");
    assert!(near > 20 && far > 200, "{near} near, {far} far");
    assert!(
        near_marked * 5 >= near * 3,
        "only {near_marked} of {near} pixels next to an edge are marked"
    );
    assert!(gpu_differ * 100 <= covered, "{gpu_differ} of {covered} differ from the GPU's mask");
    ctx.canary().assert_clean();
    let _ = std::fs::remove_dir_all(&dir);
}

/// `same_frames = true`: on a static scene a method four times cheaper per frame runs the suite's
/// frame count, not the probe's equal-time count; without it, it runs more.
#[test]
fn same_frames_runs_every_method_the_suites_frames() {
    let ctx = gpu();
    let dir = std::env::temp_dir().join(format!("shadel-bench-same-frames-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = repo("scenes/cornell.toml");
    let frame_counts = |same: bool| {
        let path = dir.join(format!("same-{same}.toml"));
        let text = format!(
            "size = [24, 24]\nframes = 3\nseeds = [1]\nreference_spp = 4\nsame_frames = {same}\n\n[[scene]]\npath = {scene:?}\n\n[[method]]\nmethod = \"os-htex\"\nshade_interval = 1\n\n[[method]]\nmethod = \"pt\"\nlabel = \"pt\"\nsamples = 1\n"
        );
        std::fs::write(&path, text).unwrap();
        let suite = Suite::load(&path, false).unwrap();
        assert_eq!(suite.same_frames, same);
        let results = run_suite(&ctx, &suite, &mut |_, _, _| {}).unwrap();
        results[0].runs.iter().map(|r| (r.label.clone(), r.frames.len())).collect::<Vec<_>>()
    };
    let same = frame_counts(true);
    assert!(same.iter().all(|(_, n)| *n == 3), "{same:?}");
    let equal_time = frame_counts(false);
    let pt = equal_time.iter().find(|(l, _)| l == "pt").unwrap().1;
    assert!(pt > 3, "pt (one path per pixel) is cheaper than os-htex, so equal time gives it more frames: {equal_time:?}");
    ctx.canary().assert_clean();
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every committed suite loads: its methods' keys are the engine's option names
/// (`RenderOverrides`), and each method's options apply to each of its scenes. A key the engine
/// does not know, or a per-method `size`, is refused naming the method.
#[test]
fn every_committed_suite_loads_with_the_engines_option_names() {
    let mut suites: Vec<PathBuf> = std::fs::read_dir(repo("benches"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    suites.sort();
    assert!(suites.len() >= 10, "{suites:?}");
    for path in &suites {
        let suite =
            Suite::load(path, false).unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
        let scene = Scene::load(&suite.scenes[0].path).unwrap();
        for m in &suite.methods {
            m.options(&scene, suite.size, suite.frames, suite.bounces, 1)
                .unwrap_or_else(|e| panic!("{}: {e:#}", path.display()));
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let scene = repo("scenes/cornell.toml");
    for (method, wanted) in [
        ("lod_bais = 1.0", "lod_bais"),
        ("size = [8, 8]", "`size` is set for the whole suite"),
        ("primary = \"sideways\"", "sideways"),
    ] {
        let path = dir.path().join("bad.toml");
        std::fs::write(&path, format!("size = [8, 8]\nframes = 2\nseeds = [1]\nreference_spp = 1\n\n[[scene]]\npath = {scene:?}\n\n[[method]]\nmethod = \"os-htex\"\n{method}\n")).unwrap();
        let err = format!("{:#}", Suite::load(&path, false).map(|_| ()).unwrap_err());
        assert!(err.contains(wanted) && err.contains("os-htex"), "{method}: {err}");
    }
}

/// `--shard 1/2` and `--shard 2/2` of the quick suite, merged, give the unsharded run's error
/// rows exactly (the quick table has `same_frames`, so no timing decides a frame count) and its
/// run set, scene order and images; a folder given twice, a missing shard and a shard of another
/// suite are refused.
#[test]
fn shards_merge_into_the_unsharded_quick_run() {
    use shadel_bench::run::run_selected;
    use shadel_bench::shard::{merge, write, Shard};
    let ctx = gpu();
    let suite = Suite::load(&repo("benches/suite.toml"), true).unwrap();
    let dir = std::env::temp_dir().join(format!("shadel-bench-shards-{}", std::process::id()));
    let whole = run_suite(&ctx, &suite, &mut |_, _, _| {}).unwrap();
    let mut folders = Vec::new();
    let mut counts = Vec::new();
    for index in 1..=2 {
        let shard = Shard { index, count: 2 };
        let runs = shard.runs(&suite);
        counts.push(runs.len());
        let results =
            run_selected(&ctx, &suite, &|k| runs.contains(&k), &mut |_, _, _| {}).unwrap();
        assert_eq!(results.iter().map(|r| r.runs.len()).sum::<usize>(), runs.len());
        let folder = dir.join(format!("shard{index}"));
        std::fs::create_dir_all(&folder).unwrap();
        write(&folder, &suite, shard, &results, "lavapipe").unwrap();
        folders.push(folder);
    }
    ctx.canary().assert_clean();
    assert!(counts.iter().all(|&n| n > 0), "both shards get runs: {counts:?}");
    folders.reverse(); // any order
    let (merged_suite, merged, device) = merge(&folders).unwrap();
    assert_eq!(device, "lavapipe");
    assert_eq!(merged_suite.text, suite.text);
    // Error rows (every metric but the times) equal, row for row and bit for bit.
    let errors = |results: &[shadel_bench::run::SceneResult]| -> Vec<String> {
        shadel_bench::report::csv(results)
            .lines()
            .filter(|l| {
                let metric = l.split(',').nth(5).unwrap_or("");
                !["ms", "front_ms", "draw_ms", "cum_ms"].contains(&metric)
            })
            .map(String::from)
            .collect()
    };
    let (a, b) = (errors(&whole), errors(&merged));
    assert!(a.len() > 100, "{} rows", a.len());
    assert_eq!(a, b, "the merged error rows are the unsharded run's");
    for (w, m) in whole.iter().zip(&merged) {
        assert_eq!(
            (&w.name, w.dynamic, &w.disoccluded, &w.seams),
            (&m.name, m.dynamic, &m.disoccluded, &m.seams)
        );
        assert_eq!(w.disoccluded_share, m.disoccluded_share);
        let first = |r: &shadel_bench::run::SceneResult| {
            r.runs
                .iter()
                .filter(|x| x.seed == suite.seeds[0])
                .map(|x| x.image.iter().map(|p| [p[0], p[1], p[2]]).collect::<Vec<_>>())
                .collect::<Vec<_>>()
        };
        assert_eq!(first(w), first(m), "{}: the first seed's images", w.name);
    }
    let out = dir.join("merged");
    std::fs::create_dir_all(&out).unwrap();
    shadel_bench::report::write(&out, &merged_suite, &merged, &device).unwrap();
    assert!(std::fs::read_to_string(out.join("report.md")).unwrap().contains("## moving"));
    // Refused: a shard twice, a shard missing, a shard of another suite.
    let twice = merge(&[folders[0].clone(), folders[0].clone()]).unwrap_err().to_string();
    assert!(twice.contains("given twice"), "{twice}");
    let missing = merge(&folders[..1]).unwrap_err().to_string();
    assert!(missing.contains("is missing"), "{missing}");
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    let full = Suite::load(&repo("benches/suite.toml"), false).unwrap();
    write(&other, &full, Shard { index: 1, count: 2 }, &[], "lavapipe").unwrap();
    let foreign = merge(&[folders[0].clone(), other]).unwrap_err().to_string();
    assert!(foreign.contains("not shards of one run"), "{foreign}");
    let _ = std::fs::remove_dir_all(&dir);
}
