//! CPU tests of every compile step, including each error variant and the barrier lists for
//! read-after-write, write-after-read, write-after-write and read-after-read on buffers and images.

use std::collections::HashSet;

use ash::vk;
use shadel_rg::compile::{
    alias, cull, descriptor_layouts, order, synchronize, validate, CullReason,
};
use shadel_rg::*;

static NO_SPIRV: [u8; 0] = [];
fn sh(name: &'static str) -> Shader {
    Shader { name, spirv: &NO_SPIRV }
}
fn buf(size: u64) -> BufferDesc {
    BufferDesc { size }
}
const IMG: ImageDesc = ImageDesc { width: 8, height: 8, format: vk::Format::R32G32B32A32_SFLOAT };

fn err(g: &Graph) -> CompileError {
    validate(g).expect_err("graph should not validate")
}

#[test]
fn valid_chain_validates_and_orders_stably() {
    let mut g = GraphBuilder::new();
    let mut a = g.buffer("a", buf(64), Lifetime::Transient);
    let mut b = g.buffer("b", buf(64), Lifetime::Transient);
    g.node("first", sh("x")).write(&mut a);
    g.node("second", sh("x")).read(&a).write(&mut b);
    g.output(&b);
    let graph = g.build();
    validate(&graph).unwrap();
    let c = compile(&graph, &[]).unwrap();
    assert_eq!(c.order, vec![0, 1]);
}

#[test]
fn order_is_topological_and_stable() {
    // 0 → 2, 1 independent: stable order keeps declaration order where free.
    assert_eq!(order::topological(3, &[(0, 2)], |_| true).unwrap(), vec![0, 1, 2]);
    // 2 → 0: 2 must come first; 1 still before 2 would be fine, stable picks smallest ready.
    assert_eq!(order::topological(3, &[(2, 0)], |_| true).unwrap(), vec![1, 2, 0]);
    // Filtered nodes are left out and their edges ignored.
    assert_eq!(order::topological(3, &[(0, 1), (1, 2)], |n| n != 1).unwrap(), vec![0, 2]);
    assert_eq!(order::topological(2, &[(0, 1), (1, 0)], |_| true).unwrap_err(), vec![0, 1]);
}

#[test]
fn error_duplicate_names() {
    let mut g = GraphBuilder::new();
    g.buffer("a", buf(4), Lifetime::Transient);
    g.buffer("a", buf(4), Lifetime::Transient);
    assert!(matches!(err(&g.build()), CompileError::DuplicateName { what: "resource", .. }));
    let mut g = GraphBuilder::new();
    let mut a = g.buffer("a", buf(4), Lifetime::Transient);
    g.node("n", sh("x")).write(&mut a);
    g.node("n", sh("x")).write(&mut a);
    assert!(matches!(err(&g.build()), CompileError::DuplicateName { what: "node", .. }));
}

#[test]
fn error_unknown_resource_and_bad_access() {
    let mut g = GraphBuilder::new();
    let mut a = g.buffer("a", buf(4), Lifetime::Transient);
    g.node("n", sh("x")).write(&mut a);
    let mut graph = g.build();
    graph.nodes[0].uses.push(Use {
        resource: ResourceId(9),
        version: 0,
        access: Access::ShaderRead,
    });
    assert_eq!(err(&graph), CompileError::UnknownResource { node: "n".into(), index: 9 });
    graph.nodes[0].uses[1] = Use { resource: ResourceId(0), version: 0, access: Access::Transfer };
    assert!(matches!(err(&graph), CompileError::BadAccess { access: Access::Transfer, .. }));
}

#[test]
fn error_read_without_writer() {
    let mut g = GraphBuilder::new();
    let a = g.buffer("a", buf(4), Lifetime::Transient);
    let mut b = g.buffer("b", buf(4), Lifetime::Transient);
    g.node("reader", sh("x")).read(&a).write(&mut b);
    g.output(&b);
    let e = err(&g.build());
    assert_eq!(
        e,
        CompileError::ReadWithoutWriter { node: "reader".into(), resource: "a".into(), version: 0 }
    );
    assert!(e.to_string().contains("`reader`") && e.to_string().contains("`a`"));
    // Persistent and imported resources have a version 0: reading it is fine.
    let mut g = GraphBuilder::new();
    let p = g.buffer("p", buf(4), Lifetime::Persistent { history: false });
    let i = g.buffer(
        "i",
        buf(4),
        Lifetime::Imported { before: Access::ShaderWrite, after: Access::None },
    );
    let mut b = g.buffer("b", buf(4), Lifetime::Transient);
    g.node("reader", sh("x")).read(&p).read(&i).write(&mut b);
    g.output(&b);
    validate(&g.build()).unwrap();
}

#[test]
fn error_multiple_writers_and_cycle() {
    // Two nodes claim to make version 1 of `a`.
    let mut g = GraphBuilder::new();
    let mut a = g.buffer("a", buf(4), Lifetime::Transient);
    g.node("w1", sh("x")).write(&mut a);
    let mut graph = g.build();
    let mut second = graph.nodes[0].clone();
    second.name = "w2".into();
    graph.nodes.push(second);
    assert_eq!(
        err(&graph),
        CompileError::MultipleWriters {
            resource: "a".into(),
            version: 1,
            first: "w1".into(),
            second: "w2".into()
        }
    );

    // A cycle written as data: A reads y@1 and makes x@1; B reads x@1 and makes y@1.
    let mut graph = Graph::default();
    for name in ["x", "y"] {
        graph.resources.push(Resource {
            name: name.into(),
            desc: ResourceDesc::Buffer(buf(4)),
            lifetime: Lifetime::Transient,
            history_of: None,
        });
    }
    let node = |name: &str, read: u32, write: u32| Node {
        name: name.into(),
        shader: sh("x"),
        fragment: None,
        entry_point: "main".into(),
        spec_constants: vec![],
        push_constants: vec![],
        uses: vec![
            Use { resource: ResourceId(read), version: 1, access: Access::ShaderRead },
            Use { resource: ResourceId(write), version: 0, access: Access::ShaderWrite },
        ],
        dispatch: Dispatch::Fixed([1, 1, 1]),
        feature: None,
        external: false,
        phase: None,
    };
    graph.nodes = vec![node("A", 1, 0), node("B", 0, 1)];
    graph.outputs = vec![(ResourceId(0), 1)];
    let e = err(&graph);
    assert_eq!(e, CompileError::Cycle { nodes: vec!["A".into(), "B".into()] });
    assert!(e.to_string().contains("A → B"));
}

#[test]
fn error_kind_mismatch_and_indirect_checks() {
    let mut g = GraphBuilder::new();
    let mut img = g.image("img", IMG, Lifetime::Transient);
    let mut out = g.buffer("out", buf(16), Lifetime::Transient);
    g.node("w", sh("x")).write(&mut img);
    let mut graph = {
        g.node("indirect", sh("x")).write(&mut out);
        g.output(&out);
        g.build()
    };
    graph.nodes[1].uses.push(Use { resource: img.id, version: 1, access: Access::IndirectRead });
    assert!(matches!(
        err(&graph),
        CompileError::KindMismatch {
            expected: ResourceKind::Buffer,
            found: ResourceKind::Image,
            ..
        }
    ));

    // Indirect arguments too small for the offset.
    let mut g = GraphBuilder::new();
    let mut args = g.buffer("args", buf(16), Lifetime::Transient);
    let mut out = g.buffer("out", buf(16), Lifetime::Transient);
    g.node("write args", sh("x")).write(&mut args);
    g.node("run", sh("x")).write(&mut out).dispatch_indirect(&args, 8);
    g.output(&out);
    assert_eq!(
        err(&g.build()),
        CompileError::IndirectTooSmall {
            node: "run".into(),
            resource: "args".into(),
            offset: 8,
            needed: 20,
            size: 16
        }
    );
    // An indirect draw needs a whole VkDrawIndirectCommand (16 bytes) and its barrier names the
    // indirect stage.
    for (offset, fits) in [(0u64, true), (4, false)] {
        let mut g = GraphBuilder::new();
        let mut args = g.buffer("args", buf(16), Lifetime::Transient);
        let mut out = g.buffer("out", buf(16), Lifetime::Transient);
        g.node("write args", sh("x")).write(&mut args);
        g.node("draw", sh("v")).write(&mut out).draw_indirect(sh("f"), &args, offset, [4, 4]);
        g.output(&out);
        match compile(&g.build(), &[]) {
            Ok(c) if fits => {
                let indirect = c
                    .sync
                    .before
                    .iter()
                    .flatten()
                    .find(|b| b.dst_access.contains(vk::AccessFlags2::INDIRECT_COMMAND_READ));
                assert!(
                    indirect.is_some_and(|b| b
                        .dst_stage
                        .contains(vk::PipelineStageFlags2::DRAW_INDIRECT)),
                    "the draw waits for its arguments"
                );
            }
            Err(e) if !fits => assert_eq!(
                e,
                CompileError::IndirectTooSmall {
                    node: "draw".into(),
                    resource: "args".into(),
                    offset: 4,
                    needed: 20,
                    size: 16
                }
            ),
            other => panic!("offset {offset}: {:?}", other.map(|_| ())),
        }
    }
    // Indirect dispatch without declaring the read.
    let mut g = GraphBuilder::new();
    let mut args = g.buffer("args", buf(16), Lifetime::Transient);
    let mut out = g.buffer("out", buf(16), Lifetime::Transient);
    g.node("write args", sh("x")).write(&mut args);
    g.node("run", sh("x"))
        .write(&mut out)
        .dispatch(Dispatch::Indirect { buffer: args.id, offset: 0 });
    g.output(&out);
    assert!(matches!(err(&g.build()), CompileError::IndirectNotDeclared { .. }));
}

#[test]
fn error_history_write_format_empty_and_output() {
    let mut g = GraphBuilder::new();
    let p = g.buffer("p", buf(4), Lifetime::Persistent { history: true });
    let mut h = g.history(&p).unwrap();
    g.node("bad", sh("x")).write(&mut h);
    assert_eq!(
        err(&g.build()),
        CompileError::WriteToHistory { node: "bad".into(), resource: "p.history".into() }
    );

    let mut g = GraphBuilder::new();
    g.image(
        "i",
        ImageDesc { width: 4, height: 4, format: vk::Format::R8_SNORM },
        Lifetime::Transient,
    );
    assert!(matches!(err(&g.build()), CompileError::UnsupportedFormat { .. }));

    let mut g = GraphBuilder::new();
    g.buffer("empty", buf(0), Lifetime::Transient);
    assert_eq!(err(&g.build()), CompileError::EmptyResource { resource: "empty".into() });

    let mut g = GraphBuilder::new();
    let mut a = g.buffer("a", buf(4), Lifetime::Transient);
    g.output(&a);
    a.version += 0;
    g.node("w", sh("x")).write(&mut a);
    assert_eq!(
        err(&g.build()),
        CompileError::OutputNotProduced { resource: "a".into(), version: 0 }
    );
}

#[test]
fn cull_unused_outputs_and_missing_features() {
    let mut g = GraphBuilder::new();
    let mut a = g.buffer("a", buf(64), Lifetime::Transient);
    let mut b = g.buffer("b", buf(64), Lifetime::Transient);
    let mut dbg = g.buffer("debug", buf(64), Lifetime::Transient);
    let mut gi = g.buffer("gi", buf(64), Lifetime::Transient);
    let mut state = g.buffer("state", buf(64), Lifetime::Persistent { history: false });
    g.node("make a", sh("x")).write(&mut a); // 0
    g.node("make b", sh("x")).read(&a).write(&mut b); // 1
    g.node("debug view", sh("x")).read(&a).write(&mut dbg); // 2: nobody reads debug
    g.node("gi", sh("x")).read(&a).write(&mut gi).feature("gi"); // 3
    g.node("use gi", sh("x")).read(&gi).read_write(&mut b); // 4: reads a feature-culled output
    g.node("keep state", sh("x")).read(&a).read_write(&mut state); // 5: persistent: kept
    g.output(&b);
    let graph = g.build();
    let producers_ok = compile(&graph, &["gi"]).unwrap();
    assert_eq!(producers_ok.order, vec![0, 1, 3, 4, 5]);
    assert_eq!(producers_ok.culling.culled, vec![(2, CullReason::OutputUnused)]);

    let c = compile(&graph, &[]).unwrap();
    assert_eq!(c.order, vec![0, 1, 5]);
    assert_eq!(
        c.culling.culled,
        vec![
            (2, CullReason::OutputUnused),
            (3, CullReason::FeatureMissing("gi".into())),
            (4, CullReason::InputCulled { node: "gi".into() }),
        ]
    );
    assert!(!c.allocates("debug") && !c.allocates("gi") && c.allocates("a"));
    // The step on its own.
    let producers: std::collections::HashMap<_, _> = [
        ((a.id, 1), 0usize),
        ((b.id, 1), 1),
        ((dbg.id, 1), 2),
        ((gi.id, 1), 3),
        ((b.id, 2), 4),
        ((state.id, 1), 5),
    ]
    .into();
    let direct = cull(&graph, &producers, &HashSet::from(["gi".to_string()]));
    assert_eq!(direct.live, vec![true, true, false, true, true, true]);

    // A feature node that overwrites an output (not in place) takes the output with it.
    let mut g = GraphBuilder::new();
    let mut out = g.buffer("out", buf(64), Lifetime::Transient);
    g.node("base", sh("x")).write(&mut out);
    g.node("overwrite", sh("x")).write(&mut out).feature("fancy");
    g.output(&out);
    assert_eq!(
        compile(&g.build(), &[]).unwrap_err(),
        CompileError::OutputNotProduced { resource: "out".into(), version: 2 }
    );
}

/// One node per access, in order, all on one resource: returns the barriers before each.
fn barriers_for(desc: ResourceDesc, accesses: &[Access]) -> Vec<Vec<Barrier>> {
    let mut graph = Graph::default();
    graph.resources.push(Resource {
        name: "r".into(),
        desc,
        lifetime: Lifetime::Transient,
        history_of: None,
    });
    let mut version = 0;
    for (i, &access) in accesses.iter().enumerate() {
        graph.nodes.push(Node {
            name: format!("n{i}"),
            shader: sh("x"),
            fragment: None,
            entry_point: "main".into(),
            spec_constants: vec![],
            push_constants: vec![],
            uses: vec![Use { resource: ResourceId(0), version, access }],
            dispatch: Dispatch::Fixed([1, 1, 1]),
            feature: None,
            external: false,
            phase: None,
        });
        if access.writes() {
            version += 1;
        }
    }
    let order: Vec<usize> = (0..accesses.len()).collect();
    synchronize(&graph, &order, None).before
}

#[test]
fn barriers_raw_war_waw_rar_on_buffers() {
    use Access::*;
    let b = barriers_for(
        ResourceDesc::Buffer(buf(64)),
        &[ShaderWrite, ShaderRead, ShaderRead, ShaderWrite, ShaderWrite, IndirectRead],
    );
    let hazards: Vec<Vec<Hazard>> =
        b.iter().map(|v| v.iter().map(|b| b.hazard).collect()).collect();
    assert_eq!(
        hazards,
        vec![
            vec![],                        // first write of a transient buffer: nothing to wait for
            vec![Hazard::ReadAfterWrite],  // RAW
            vec![],                        // RAR: no barrier
            vec![Hazard::WriteAfterRead],  // WAR
            vec![Hazard::WriteAfterWrite], // WAW
            vec![Hazard::ReadAfterWrite],  // indirect read after write
        ]
    );
    let raw = b[1][0];
    assert_eq!(
        (raw.src_stage, raw.src_access),
        (vk::PipelineStageFlags2::COMPUTE_SHADER, vk::AccessFlags2::SHADER_STORAGE_WRITE)
    );
    assert_eq!(raw.dst_access, vk::AccessFlags2::SHADER_STORAGE_READ);
    assert!(raw.layouts.is_none());
    let war = b[3][0];
    assert_eq!(war.src_access, vk::AccessFlags2::NONE, "WAR needs only an execution dependency");
    let indirect = b[5][0];
    assert_eq!(indirect.dst_stage, vk::PipelineStageFlags2::DRAW_INDIRECT);
    assert_eq!(indirect.dst_access, vk::AccessFlags2::INDIRECT_COMMAND_READ);
}

#[test]
fn barriers_raw_war_waw_rar_on_images_with_layouts() {
    use Access::*;
    let b = barriers_for(
        ResourceDesc::Image(IMG),
        &[ShaderWrite, ShaderRead, ShaderRead, ShaderReadWrite, ShaderWrite],
    );
    let hazards: Vec<Vec<Hazard>> =
        b.iter().map(|v| v.iter().map(|b| b.hazard).collect()).collect();
    assert_eq!(
        hazards,
        vec![
            vec![Hazard::Layout],
            vec![Hazard::ReadAfterWrite],
            vec![],
            vec![Hazard::WriteAfterRead],
            vec![Hazard::WriteAfterWrite]
        ]
    );
    assert_eq!(b[0][0].layouts, Some((vk::ImageLayout::UNDEFINED, vk::ImageLayout::GENERAL)));
    assert!(b[1..].iter().flatten().all(|b| b.layouts.is_none()), "storage images stay in GENERAL");
}

#[test]
fn imported_resources_are_acquired_and_released() {
    let mut g = GraphBuilder::new();
    let mut img = g.image(
        "target",
        IMG,
        Lifetime::Imported { before: Access::None, after: Access::Transfer },
    );
    g.node("draw", sh("x")).write(&mut img);
    let c = compile(&g.build(), &[]).unwrap();
    assert_eq!(
        c.sync.before[0][0].layouts,
        Some((vk::ImageLayout::UNDEFINED, vk::ImageLayout::GENERAL))
    );
    let release = c.sync.after_all[0];
    assert_eq!(release.hazard, Hazard::Release);
    assert_eq!(release.dst_stage, vk::PipelineStageFlags2::ALL_TRANSFER);
    assert_eq!(release.src_access, vk::AccessFlags2::SHADER_STORAGE_WRITE);
}

#[test]
fn persistent_resources_wait_for_last_frame() {
    let mut g = GraphBuilder::new();
    let mut p = g.buffer("p", buf(64), Lifetime::Persistent { history: true });
    let h = g.history(&p).unwrap();
    g.node("update", sh("x")).read(&h).write(&mut p);
    let c = compile(&g.build(), &[]).unwrap();
    let hz: Vec<Hazard> = c.sync.before[0].iter().map(|b| b.hazard).collect();
    // The history was written last frame (RAW); the current copy was read last frame (WAR).
    assert_eq!(hz, vec![Hazard::ReadAfterWrite, Hazard::WriteAfterRead]);
}

#[test]
fn transients_with_disjoint_lifetimes_alias() {
    let mut g = GraphBuilder::new();
    let mut a = g.buffer("a", buf(1000), Lifetime::Transient);
    let mut b = g.buffer("b", buf(600), Lifetime::Transient);
    let mut c = g.buffer("c", buf(800), Lifetime::Transient);
    let mut d = g.buffer("d", buf(100), Lifetime::Transient);
    let mut i1 = g.image("i1", IMG, Lifetime::Transient);
    g.node("0", sh("x")).write(&mut a);
    g.node("1", sh("x")).read(&a).write(&mut b);
    g.node("2", sh("x")).read(&b).write(&mut c).write(&mut i1); // a is dead here
    g.node("3", sh("x")).read(&c).read(&i1).write(&mut d);
    g.output(&d);
    let graph = g.build();
    let order = vec![0, 1, 2, 3];
    let al = alias(&graph, &order);
    // a [0,1] and c [2,3] share a slot; b [1,2] overlaps both; d [3,end] can reuse a/c? No: c
    // lives to 3. d goes with b (b ends at 2).
    assert_eq!(al.slot[a.id.0 as usize], al.slot[c.id.0 as usize]);
    assert_ne!(al.slot[a.id.0 as usize], al.slot[b.id.0 as usize]);
    assert_eq!(al.slot[d.id.0 as usize], al.slot[b.id.0 as usize]);
    assert_ne!(
        al.slots[al.slot[i1.id.0 as usize].unwrap()].kind,
        ResourceKind::Buffer,
        "images alias only images"
    );
    assert_eq!(al.bytes_unaliased, 1000 + 600 + 800 + 100 + IMG.bytes());
    assert_eq!(al.bytes_aliased, 1000 + 600 + IMG.bytes());
    assert_eq!(al.bytes_saved(), 900);
    // Reusing a's memory for c gets a barrier against a's readers and writers.
    let sync = synchronize(&graph, &order, Some(&al));
    assert!(sync.before[2]
        .iter()
        .any(|b| b.resource == c.id && b.hazard == Hazard::WriteAfterWrite));
    let sync_plain = synchronize(&graph, &order, None);
    assert!(!sync_plain.before[2].iter().any(|b| b.resource == c.id));
}

#[test]
fn descriptor_layouts_follow_bindings() {
    let mut g = GraphBuilder::new();
    let mut args = g.buffer("args", buf(12), Lifetime::Transient);
    let mut img = g.image("img", IMG, Lifetime::Transient);
    g.node("args", sh("x")).write(&mut args);
    g.node("draw", sh("x")).write(&mut img).dispatch_indirect(&args, 0);
    g.output(&img);
    let graph = g.build();
    let layouts = descriptor_layouts(&graph, &[0, 1]);
    assert_eq!(
        layouts,
        vec![vec![vk::DescriptorType::STORAGE_BUFFER], vec![vk::DescriptorType::STORAGE_IMAGE]]
    );
}

#[test]
fn export_names_nodes_culled_barriers_and_memory() {
    let mut g = GraphBuilder::new();
    let mut a = g.buffer("a", buf(64), Lifetime::Transient);
    let mut b = g.buffer("b", buf(64), Lifetime::Transient);
    let mut x = g.buffer("x", buf(64), Lifetime::Transient);
    g.node("make", sh("x")).write(&mut a);
    g.node("use", sh("x")).read(&a).write(&mut b);
    g.node("dead", sh("x")).read(&a).write(&mut x);
    g.output(&b);
    let c = compile(&g.build(), &[]).unwrap();
    let dot = export::to_dot(&c);
    assert!(dot.starts_with("digraph") && dot.contains("culled") && dot.contains("\"1. use"));
    let json = export::to_json(&c);
    assert_eq!(json["nodes"].as_array().unwrap().len(), 2);
    assert_eq!(json["culled"][0]["name"], "dead");
    assert_eq!(json["nodes"][1]["barriers"][0]["hazard"], "ReadAfterWrite");
    assert_eq!(json["resources"][2]["allocated"], false);
    assert!(json["memory"]["transient_bytes_aliased"].as_u64().unwrap() >= 64);
}

#[test]
fn file_graphs_can_express_cycles_and_validation_catches_them() {
    let text = r#"
outputs = ["x@1"]
[[resource]]
name = "x"
buffer = { size = 16 }
[[resource]]
name = "y"
buffer = { size = 16 }
[[node]]
name = "A"
shader = "s"
uses = [{ read = "y@1" }, { write = "x@0" }]
[[node]]
name = "B"
shader = "s"
uses = [{ read = "x@1" }, { write = "y@0" }]
"#;
    let g = file::load_toml(text, |_| Some(sh("s"))).unwrap();
    assert_eq!(
        compile(&g, &[]).unwrap_err(),
        CompileError::Cycle { nodes: vec!["A".into(), "B".into()] }
    );
    let bad = text.replace("buffer = { size = 16 }\n[[resource]]", "[[resource]]");
    assert!(matches!(
        file::load_toml(&bad, |_| Some(sh("s"))),
        Err(file::FileError::Invalid { .. })
    ));
}

#[test]
fn read_write_after_indirect_read_still_waits_for_the_write() {
    // allocate writes args; the next node reads them as dispatch arguments and updates them.
    let mut g = GraphBuilder::new();
    let mut args = g.buffer("args", buf(64), Lifetime::Transient);
    let mut out = g.buffer("out", buf(64), Lifetime::Transient);
    g.node("write", sh("x")).write(&mut args);
    g.node("update", sh("x")).write(&mut out).dispatch_indirect(&args, 0).read_write(&mut args);
    g.output(&out);
    g.output(&args);
    let c = compile(&g.build(), &[]).unwrap();
    let b = &c.sync.before[1];
    let hz: Vec<(Hazard, vk::PipelineStageFlags2)> =
        b.iter().filter(|b| b.resource == args.id).map(|b| (b.hazard, b.dst_stage)).collect();
    assert_eq!(
        hz,
        vec![
            (Hazard::ReadAfterWrite, vk::PipelineStageFlags2::DRAW_INDIRECT),
            (Hazard::ReadAfterWrite, vk::PipelineStageFlags2::COMPUTE_SHADER)
        ]
    );
    let shader_raw = b
        .iter()
        .find(|b| b.resource == args.id && b.dst_stage == vk::PipelineStageFlags2::COMPUTE_SHADER)
        .unwrap();
    assert_eq!(shader_raw.src_access, vk::AccessFlags2::SHADER_STORAGE_WRITE);
    assert!(
        shader_raw.src_stage.contains(vk::PipelineStageFlags2::DRAW_INDIRECT),
        "also orders after the indirect read"
    );
}

#[test]
fn an_import_written_by_transfers_is_waited_for_with_its_write_made_available() {
    let mut g = GraphBuilder::new();
    let mut counters = g.buffer(
        "counters",
        buf(64),
        Lifetime::Imported { before: Access::Transfer, after: Access::Transfer },
    );
    g.node("clear", sh("x")).write(&mut counters);
    let c = compile(&g.build(), &[]).unwrap();
    let b = c.sync.before[0][0];
    // A plain write after the engine's fill: a write-after-write with a memory dependency, not
    // only an execution wait (synchronization validation reports the latter as a hazard).
    assert_eq!(b.hazard, Hazard::WriteAfterWrite);
    assert_eq!(b.src_stage, vk::PipelineStageFlags2::ALL_TRANSFER);
    assert_eq!(b.src_access, vk::AccessFlags2::TRANSFER_WRITE);
}

#[test]
fn timestamps_wrap_at_their_valid_bits() {
    // A 36-bit counter that wrapped between the two writes: 16 ticks, not 2^64 − 2^36 + 16.
    let (begin, end) = ((1u64 << 36) - 6, 10u64);
    assert!((shadel_rg::timestamp_ms(begin, end, 36, 1e6) - 16.0).abs() < 1e-9);
    // Bits above the valid ones are ignored.
    assert!(
        (shadel_rg::timestamp_ms(0xff00_0000_0000_0000, 0xff00_0000_0000_0004, 56, 1e6) - 4.0)
            .abs()
            < 1e-9
    );
    assert!((shadel_rg::timestamp_ms(5, 9, 64, 0.5) - 2e-6).abs() < 1e-12);
}

#[test]
fn raster_nodes_sync_at_the_graphics_stages_and_use_transient_buffers_only() {
    use vk::PipelineStageFlags2 as S;
    let mut g = GraphBuilder::new();
    let mut hits = g.buffer("hits", buf(64), Lifetime::Transient);
    let mut out = g.buffer("out", buf(64), Lifetime::Transient);
    g.node("clear", sh("x")).write(&mut hits);
    g.node("draw", sh("vert")).read_write(&mut hits).draw(sh("frag"), 3, [4, 4]);
    g.node("resolve", sh("x")).read(&hits).write(&mut out);
    g.output(&out);
    let graph = g.build();
    let c = compile(&graph, &[]).unwrap();
    assert_eq!(c.order, vec![0, 1, 2]);
    let graphics = S::VERTEX_SHADER | S::FRAGMENT_SHADER;
    let into_draw = &c.sync.before[1];
    assert_eq!(into_draw.len(), 1);
    assert_eq!((into_draw[0].src_stage, into_draw[0].dst_stage), (S::COMPUTE_SHADER, graphics));
    let into_resolve: Vec<&Barrier> =
        c.sync.before[2].iter().filter(|b| b.resource == hits.id).collect();
    assert_eq!(into_resolve.len(), 1);
    assert_eq!(
        (into_resolve[0].src_stage, into_resolve[0].dst_stage),
        (graphics, S::COMPUTE_SHADER)
    );
    assert_eq!(
        graph.nodes[1].shader_stages(),
        vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT
    );

    // A draw without a fragment shader, a fragment shader that dispatches, an empty area, and a
    // persistent resource in a raster node are refused by name.
    let bad = |edit: &dyn Fn(&mut Node)| {
        let mut gr = graph.clone();
        edit(&mut gr.nodes[1]);
        match err(&gr) {
            CompileError::BadRaster { node, message } => {
                assert_eq!(node, "draw");
                message
            }
            other => panic!("{other}"),
        }
    };
    assert!(bad(&|n| n.fragment = None).contains("no fragment shader"));
    assert!(bad(&|n| n.dispatch = Dispatch::Fixed([1, 1, 1])).contains("dispatches"));
    assert!(bad(&|n| n.dispatch = Dispatch::Draw { vertices: 3, extent: [0, 4] }).contains("empty"));
    let mut g = GraphBuilder::new();
    let mut kept = g.buffer("kept", buf(64), Lifetime::Persistent { history: false });
    g.node("draw", sh("vert")).read_write(&mut kept).draw(sh("frag"), 3, [4, 4]);
    g.output(&kept);
    assert!(
        matches!(err(&g.build()), CompileError::BadRaster { message, .. } if message.contains("`kept`"))
    );
}
