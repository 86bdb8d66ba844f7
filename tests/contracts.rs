//! GPU ↔ Rust contracts: every number shared with GLSL is named once on each side, and these
//! tests hold the two sides together; a node whose declared bindings disagree with its shader
//! fails at pipeline creation with an error naming both.

mod common;

use shadel::engine::frame::{args, flags, shade_list, Stat};
use shadel::engine::scene_data::{HTEX_BINDINGS, SCENE_BINDINGS, UV_BINDINGS};
use shadel::engine::{shaders, test_shaders};
use shadel::rg::pipeline::{check_bindings, spec_entries, ExtraSet, PipelineDesc};
use shadel::rg::{compile, BufferDesc, Executor, GraphBuilder, Lifetime, Shader};

fn glsl(path: &str) -> String {
    std::fs::read_to_string(common::repo(path)).unwrap()
}

/// The value of `const uint NAME = V;` in GLSL source.
fn glsl_const(src: &str, name: &str) -> u32 {
    let line = src
        .lines()
        .find(|l| l.contains(&format!("const uint {name} =")))
        .unwrap_or_else(|| panic!("frame.glsl has no {name}"));
    let v = line.split('=').nth(1).unwrap().split(';').next().unwrap().trim().trim_end_matches('u');
    if let Some(hex) = v.strip_prefix("0x") {
        u32::from_str_radix(hex, 16).unwrap()
    } else {
        v.parse().unwrap()
    }
}

#[test]
fn frame_glsl_names_the_numbers_frame_rs_names() {
    let src = glsl("shaders_glsl/include/frame.glsl");
    for (stat, name) in Stat::ALL {
        assert_eq!(glsl_const(&src, name), stat as u32, "{name}");
    }
    assert!(
        src.contains("uint bounces;"),
        "the push block carries the bounce count in a word of its own"
    );
    assert_eq!(glsl_const(&src, "FLAG_NO_FALLBACK"), flags::NO_FALLBACK);
    // Light kinds and the shadow ray to infinity (sampling.glsl).
    let sampling = glsl("shaders_glsl/include/sampling.glsl");
    use shadel::engine::shading::{LightKind, SHADOW_TO_INFINITY};
    for (name, kind) in [
        ("LIGHT_TRIANGLE", LightKind::Triangle),
        ("LIGHT_TWO_SIDED_TRIANGLE", LightKind::TwoSidedTriangle),
        ("LIGHT_SUN", LightKind::Sun),
        ("LIGHT_SKY", LightKind::Sky),
        ("LIGHT_POINT", LightKind::Point),
        ("LIGHT_SPOT", LightKind::Spot),
    ] {
        assert_eq!(glsl_const(&sampling, name), kind as u32, "{name}");
    }
    assert!(
        sampling.contains(&format!("const float SHADOW_TO_INFINITY = {SHADOW_TO_INFINITY:e};")),
        "SHADOW_TO_INFINITY differs between sampling.glsl and shading"
    );
    assert_eq!(glsl_const(&src, "FLAG_BIAS_BASIC"), flags::BIAS_BASIC);
    assert_eq!(glsl_const(&src, "FLAG_SHADE_ALL"), flags::SHADE_ALL);
    assert_eq!(glsl_const(&src, "FLAG_RETRACE_CHOSEN"), flags::RETRACE_CHOSEN);
    assert_eq!(glsl_const(&src, "FLAG_COARSE_STOCHASTIC"), flags::COARSE_STOCHASTIC);
    assert_eq!(glsl_const(&src, "FLAG_PIXEL_DIRECT"), flags::PIXEL_DIRECT);
    assert_eq!(glsl_const(&src, "FLAG_DENOISE_RESET"), flags::DENOISE_RESET);
    assert_eq!(glsl_const(&src, "FLAG_DENOISE_FRAMES_MASK"), flags::DENOISE_FRAMES_MASK);
    assert_eq!(glsl_const(&src, "FLAG_SPATIAL_SHIFT"), flags::SPATIAL_SHIFT);
    assert_eq!(glsl_const(&src, "FLAG_RADIUS_SHIFT"), flags::RADIUS_SHIFT);
    assert_eq!(glsl_const(&src, "ARGS_WORDS_PER_ROUND"), args::WORDS_PER_ROUND);
    assert_eq!(args::allocate(0), 12, "the allocate dispatch follows the mark dispatch");
    // The raster's list header and per-instance cull words (raster.glsl, objects.glsl).
    let raster = glsl("shaders_glsl/include/raster.glsl");
    assert_eq!(
        glsl_const(&raster, "RASTER_LIST_HEADER") as u64,
        shadel::engine::raster::RASTER_LIST_HEADER
    );
    let objects = glsl("shaders_glsl/include/objects.glsl");
    for (name, cull) in [
        ("RASTER_CULL_NONE", shadel::rg::FaceCull::None),
        ("RASTER_CULL_BACK", shadel::rg::FaceCull::Back),
        ("RASTER_CULL_FRONT", shadel::rg::FaceCull::Front),
    ] {
        assert_eq!(glsl_const(&objects, name), shadel::engine::raster::cull_word(cull), "{name}");
    }
    // No shader packs flags or argument offsets by hand.
    let sources: Vec<String> = std::fs::read_dir(common::repo("shaders_glsl"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "comp" || x == "vert" || x == "frag"))
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect();
    for (name, _) in shaders::ALL {
        // The shader's own file, or the one that declares it as a variant.
        let own = match (name.strip_suffix("_vert"), name.strip_suffix("_frag")) {
            (Some(stem), _) => format!("shaders_glsl/{stem}.vert"),
            (_, Some(stem)) => format!("shaders_glsl/{stem}.frag"),
            _ => format!("shaders_glsl/{name}.comp"),
        };
        let s = sources
            .iter()
            .find(|s| s.contains(&format!("// variant: {name} ")))
            .cloned()
            .unwrap_or_else(|| glsl(&own));
        let file = name;
        assert!(
            !s.contains("pc.flags"),
            "{file}.comp reads pc.flags directly; use the frame_* accessors"
        );
        assert!(!s.contains("6u * r"), "{file}.comp spells the argument layout out");
    }
}

#[test]
fn scene_sets_are_declared_in_the_order_scene_data_binds_them() {
    let all = glsl("shaders_glsl/include/objects.glsl");
    // Set 2 is os-uv's under `#ifdef UV_ATLAS` and Htex's in the `#else` branch.
    let uv_start = all.find("#ifdef UV_ATLAS").expect("objects.glsl has os-uv's set 2");
    let htex_start = uv_start + all[uv_start..].find("#else").expect("and Htex's after #else");
    let htex_end = htex_start + all[htex_start..].find("#endif").unwrap();
    let (uv, htex) = (all[uv_start..htex_start].to_string(), all[htex_start..htex_end].to_string());
    let rest = format!("{}{}", &all[..uv_start], &all[htex_end..]);
    for (set, names, src) in [
        (1, &SCENE_BINDINGS[..], &rest),
        (2, &HTEX_BINDINGS[..], &htex),
        (2, &UV_BINDINGS[..], &uv),
    ] {
        for (b, name) in names.iter().enumerate() {
            let decl = format!("layout(set = {set}, binding = {b}");
            let line = src
                .lines()
                .find(|l| l.starts_with(&decl))
                .unwrap_or_else(|| panic!("objects.glsl declares no set {set} binding {b}"));
            assert!(
                line.contains(&format!(" {name} ")) || line.ends_with(&format!(" {name};")),
                "set {set} binding {b}: `{line}` is not `{name}`"
            );
        }
        assert!(
            !src.contains(&format!("layout(set = {set}, binding = {}", names.len())),
            "set {set} has more bindings than the Rust side binds"
        );
    }
}

#[test]
fn production_shaders_reflect_and_test_kernels_are_not_among_them() {
    for (name, spirv) in shaders::ALL {
        let b = shadel::rg::reflect::descriptor_bindings(spirv)
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(!b.is_empty(), "{name} binds nothing");
        // Only the object-space methods' shaders read set 2.
        if ["pt", "visibility", "to_image"].contains(name) || name.starts_with("ss_") {
            assert!(b.keys().all(|(set, _)| *set < 2), "{name} reads Htex tables");
        }
    }
    assert!(test_shaders::ALL.iter().all(|(n, _)| n.contains("test")));
    assert!(
        shaders::ALL.iter().all(|(n, _)| !n.contains("test")),
        "a test kernel is in the production set"
    );
    // The direct-lighting shade variants bind no reservoirs: shade binds slots, pool, stats and
    // the shade list; its selection also last frame's page table and pool (for carried texels),
    // the texel mask and the persistent layer.
    let count = |spirv| {
        shadel::rg::reflect::descriptor_bindings(spirv)
            .unwrap()
            .keys()
            .filter(|(s, _)| *s == 0)
            .count()
    };
    assert_eq!(count(shaders::SHADE_DIRECT), 4);
    assert_eq!(count(shaders::SHADE_SELECT_DIRECT), 8);
    assert_eq!(count(shaders::SHADE), 7);
    assert_eq!(count(shaders::SHADE_SELECT), 10);
    // The remap's constants and the shade list's header are alike on both sides.
    let vt = glsl("shaders_glsl/include/vt.glsl");
    assert_eq!(glsl_const(&vt, "VT_MAX_LEVELS"), shadel::engine::virtual_texture::MAX_LEVELS);
    assert_eq!(
        glsl_const(&vt, "VT_REMAP_FINAL_BIAS"),
        shadel::engine::virtual_texture::REMAP_FINAL_BIAS
    );
    assert_eq!(glsl_const(&vt, "VT_FINER_HOLD"), shadel::engine::virtual_texture::FINER_HOLD);
    assert_eq!(glsl_const(&vt, "SHADE_LIST_HEADER"), shade_list::HEADER_WORDS);
    assert_eq!(glsl_const(&vt, "SHADE_LIST_SEEN"), shade_list::SEEN);
    assert_eq!(glsl_const(&vt, "SHADE_LIST_UNSEEN"), shade_list::UNSEEN);
    assert_eq!(4 * glsl_const(&vt, "SHADE_LIST_SHADE_ARGS") as u64, shade_list::SHADE_ARGS);
    assert_eq!(4 * glsl_const(&vt, "SHADE_LIST_SPATIAL_ARGS") as u64, shade_list::SPATIAL_ARGS);
    use shadel::engine::frame::denoise_list;
    assert_eq!(glsl_const(&vt, "DENOISE_LIST_HEADER"), denoise_list::HEADER_WORDS);
    assert_eq!(glsl_const(&vt, "DENOISE_LIST_COUNT"), denoise_list::COUNT);
    assert_eq!(4 * glsl_const(&vt, "DENOISE_LIST_ARGS") as u64, denoise_list::ARGS);
}

#[test]
fn binding_checks_name_the_node_the_shader_and_the_binding() {
    use ash::vk::DescriptorType as T;
    let desc = |bindings: &'static [T], names: &'static [&'static str]| PipelineDesc {
        name: "scan",
        spirv: test_shaders::RG_TEST_SCAN,
        raster: None,
        entry: "main",
        bindings,
        binding_names: names,
        extra_sets: &[],
        push_size: 0,
        spec: &[],
        shader: "rg_test_scan",
    };
    check_bindings(&desc(&[T::STORAGE_BUFFER, T::STORAGE_BUFFER], &["values", "sums"])).unwrap();
    let missing = check_bindings(&desc(&[T::STORAGE_BUFFER], &["values"])).unwrap_err().to_string();
    assert!(
        missing.contains("`scan`")
            && missing.contains("`rg_test_scan`")
            && missing.contains("binding 1"),
        "{missing}"
    );
    let extra = check_bindings(&desc(
        &[T::STORAGE_BUFFER, T::STORAGE_BUFFER, T::STORAGE_BUFFER],
        &["values", "sums", "spare"],
    ))
    .unwrap_err()
    .to_string();
    assert!(extra.contains("binding 2") && extra.contains("`spare`"), "{extra}");
    let wrong = check_bindings(&desc(&[T::STORAGE_BUFFER, T::STORAGE_IMAGE], &["values", "sums"]))
        .unwrap_err()
        .to_string();
    assert!(wrong.contains("storage image") && wrong.contains("`sums`"), "{wrong}");
    // Two buffers of one type bound the wrong way round: the names tell them apart.
    let swapped =
        check_bindings(&desc(&[T::STORAGE_BUFFER, T::STORAGE_BUFFER], &["sums", "values"]))
            .unwrap_err()
            .to_string();
    assert!(swapped.contains("binding 0") && swapped.contains("`sums`"), "{swapped}");
    // A shader that reads scene set 1 needs it.
    let pt = PipelineDesc {
        name: "pt",
        spirv: shaders::PT,
        shader: "pt",
        binding_names: &["image", "stats"],
        ..desc(&[T::STORAGE_BUFFER, T::STORAGE_BUFFER], &[])
    };
    let no_scene = check_bindings(&pt).unwrap_err().to_string();
    assert!(no_scene.contains("set 1"), "{no_scene}");
    // The scene's set by name: as the engine declares it, and with two buffers exchanged.
    let mut types = vec![T::STORAGE_BUFFER; SCENE_BINDINGS.len()];
    types[0] = T::ACCELERATION_STRUCTURE_KHR;
    let scene = |names: &'static [&'static str]| ExtraSet {
        layout: ash::vk::DescriptorSetLayout::null(),
        types: types.clone().leak(),
        names,
    };
    let with_scene = |set: ExtraSet<'static>| PipelineDesc { extra_sets: vec![set].leak(), ..pt };
    check_bindings(&with_scene(scene(&SCENE_BINDINGS))).unwrap();
    let mut exchanged = SCENE_BINDINGS;
    exchanged.swap(4, 5);
    let exchanged: &'static [&'static str] = Vec::from(exchanged).leak();
    let err = check_bindings(&with_scene(scene(exchanged))).unwrap_err().to_string();
    assert!(err.contains("set 1, binding 4") && err.contains(SCENE_BINDINGS[4]), "{err}");
}

#[test]
fn workgroup_sizes_are_read_from_the_shaders() {
    use shadel::rg::reflect::local_size;
    assert_eq!(local_size(shaders::PT).unwrap(), Some([8, 8, 1]));
    assert_eq!(local_size(shaders::RASTER_SMALL).unwrap(), Some([64, 1, 1]));
    assert_eq!(local_size(shaders::RASTER_VISIBILITY_FRAG).unwrap(), None);
    for (name, spirv) in
        shaders::ALL.iter().filter(|(n, _)| !n.ends_with("_vert") && !n.ends_with("_frag"))
    {
        let size = local_size(spirv).unwrap().unwrap_or_else(|| panic!("{name} has no local size"));
        assert!(
            size.iter().all(|&s| s > 0) && size.iter().product::<u32>() <= 1024,
            "{name}: {size:?}"
        );
    }
}

#[test]
fn specialization_constants_are_matched_by_name() {
    let constants = shadel::rg::reflect::spec_constants(shaders::PREZ).unwrap();
    let ids: Vec<(&str, u32, bool)> =
        constants.iter().map(|(n, c)| (n.as_str(), c.id, c.float)).collect();
    assert_eq!(
        ids,
        [("LOD_BIAS", 0, true), ("MAX_ANISOTROPY", 1, true), ("TRILINEAR", 2, false)],
        "prez.comp's constants as reflected"
    );
    let desc = |spec: &'static [(&'static str, u32)]| PipelineDesc {
        name: "prez",
        spirv: shaders::PREZ,
        raster: None,
        entry: "main",
        bindings: &[],
        binding_names: &[],
        extra_sets: &[],
        push_size: 0,
        spec,
        shader: "prez",
    };
    // Given in another order than their ids, each lands at its own id.
    let (entries, bytes) = spec_entries(&desc(&[("TRILINEAR", 7), ("LOD_BIAS", 9)])).unwrap();
    let at = |id: u32| {
        let e = entries.iter().find(|e| e.constant_id == id).unwrap();
        u32::from_ne_bytes(bytes[e.offset as usize..e.offset as usize + 4].try_into().unwrap())
    };
    assert_eq!((entries.len(), at(2), at(0)), (2, 7, 9));
    // A name the shader lacks (a typo, or a constant renamed in GLSL only) is an error.
    let err = spec_entries(&desc(&[("TRILINEAR", 1), ("LOD_BIAS_", 0)])).unwrap_err().to_string();
    assert!(err.contains("`LOD_BIAS_`") && err.contains("MAX_ANISOTROPY"), "{err}");
}

/// The same check through a graph on the GPU: the executor refuses the node before Vulkan sees it.
#[test]
fn a_graph_node_with_a_binding_its_shader_lacks_fails_to_build() {
    let ctx = common::gpu();
    let mut g = GraphBuilder::new();
    // Filled by the host (a transfer) before the graph runs.
    let values = g.buffer(
        "values",
        BufferDesc { size: 1024 },
        Lifetime::Imported {
            before: shadel::rg::Access::Transfer,
            after: shadel::rg::Access::None,
        },
    );
    let mut sums = g.buffer(
        "sums",
        BufferDesc { size: 1024 },
        Lifetime::Imported {
            before: shadel::rg::Access::None,
            after: shadel::rg::Access::Transfer,
        },
    );
    let mut junk = g.buffer("junk", BufferDesc { size: 64 }, Lifetime::Transient);
    g.node("scan", Shader { name: "rg_test_scan", spirv: test_shaders::RG_TEST_SCAN })
        .read(&values)
        .write(&mut sums)
        .write(&mut junk)
        .spec(&[("N", 256)]);
    g.output(&sums);
    let compiled = compile(&g.build(), &[]).unwrap();
    let buf = ctx.zeroed_buffer("sums", ash::vk::BufferUsageFlags::STORAGE_BUFFER, 1024).unwrap();
    let input =
        ctx.zeroed_buffer("values", ash::vk::BufferUsageFlags::STORAGE_BUFFER, 1024).unwrap();
    let imports = std::collections::HashMap::from([
        ("sums".to_string(), shadel::rg::Imported::Buffer(buf.raw())),
        ("values".to_string(), shadel::rg::Imported::Buffer(input.raw())),
    ]);
    // SAFETY: the context's device; the import was made on it and outlives the attempt.
    let err = unsafe { Executor::new(ctx.rg_device(), compiled, &imports, Vec::new()) }
        .err()
        .expect("a mismatched node must not build")
        .to_string();
    assert!(
        err.contains("`scan`")
            && err.contains("`rg_test_scan`")
            && err.contains("binding 2")
            && err.contains("`junk`"),
        "{err}"
    );
    common::finish(ctx);
}
