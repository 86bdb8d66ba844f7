//! The render graph on lavapipe with synchronization validation: a six-node compute graph
//! (scan → indirect arguments → indirect dispatch → tick with history → reduce, plus a feature
//! node and a dead node) gives the right numbers for random inputs; history holds last frame's
//! value; the dead node does not run and its resources are not allocated; the feature node
//! disappears when its feature is off.
mod common;

use std::collections::HashMap;

use rand::{Rng, SeedableRng};
use shadel::engine::gpu::{vk, GpuContext};
use shadel::engine::test_shaders;
use shadel::rg::*;

const N: u32 = 4096;

fn shader(name: &'static str, spirv: &'static [u8]) -> Shader {
    Shader { name, spirv }
}

fn graph() -> Graph {
    let mut g = GraphBuilder::new();
    let import = |before, after| Lifetime::Imported { before, after };
    let values = g.buffer(
        "values",
        BufferDesc { size: 4 * N as u64 },
        import(Access::Transfer, Access::None),
    );
    let mut counter =
        g.buffer("counter", BufferDesc { size: 16 }, import(Access::Transfer, Access::None));
    let mut result =
        g.buffer("result", BufferDesc { size: 32 }, import(Access::None, Access::Transfer));
    let mut sums = g.buffer("sums", BufferDesc { size: 4 * N as u64 }, Lifetime::Transient);
    let mut args = g.buffer("args", BufferDesc { size: 16 }, Lifetime::Transient);
    let mut acc = g.buffer("acc", BufferDesc { size: 16 }, Lifetime::Transient);
    let mut scratch = g.buffer("debug scratch", BufferDesc { size: 1 << 20 }, Lifetime::Transient);
    let mut tick =
        g.buffer("tick", BufferDesc { size: 16 }, Lifetime::Persistent { history: true });
    let tick_history = g.history(&tick).unwrap();

    // Two phases for `Timing::Phases`: the scan and the indirect arguments, then the rest
    // (left to the default phase).
    g.node("scan", shader("rg_test_scan", test_shaders::RG_TEST_SCAN))
        .read(&values)
        .write(&mut sums)
        .spec(&[("N", N)])
        .phase("prepare");
    g.node("args", shader("rg_test_args", test_shaders::RG_TEST_ARGS))
        .phase("prepare")
        .read(&values)
        .read(&sums)
        .write(&mut args)
        .write(&mut acc)
        .spec(&[("N", N)]);
    g.node("accumulate", shader("rg_test_accumulate", test_shaders::RG_TEST_ACCUMULATE))
        .read(&values)
        .read_write(&mut acc)
        .spec(&[("N", N)])
        .dispatch_indirect(&args, 0);
    g.node("debug", shader("rg_test_debug", test_shaders::RG_TEST_DEBUG))
        .read(&values)
        .read_write(&mut counter)
        .write(&mut scratch);
    g.node("tick", shader("rg_test_tick", test_shaders::RG_TEST_TICK))
        .read(&tick_history)
        .write(&mut tick);
    g.node("reduce", shader("rg_test_reduce", test_shaders::RG_TEST_REDUCE))
        .read(&values)
        .read(&sums)
        .read(&args)
        .read(&acc)
        .read(&tick)
        .write(&mut result)
        .spec(&[("N", N)]);
    g.node("bonus", shader("rg_test_bonus", test_shaders::RG_TEST_BONUS))
        .read_write(&mut result)
        .feature("bonus");
    g.output(&result);
    g.build()
}

fn shader_by_name(name: &str) -> Option<Shader> {
    let spirv: &'static [u8] = match name {
        "rg_test_scan" => test_shaders::RG_TEST_SCAN,
        "rg_test_args" => test_shaders::RG_TEST_ARGS,
        "rg_test_accumulate" => test_shaders::RG_TEST_ACCUMULATE,
        "rg_test_debug" => test_shaders::RG_TEST_DEBUG,
        "rg_test_tick" => test_shaders::RG_TEST_TICK,
        "rg_test_reduce" => test_shaders::RG_TEST_REDUCE,
        "rg_test_bonus" => test_shaders::RG_TEST_BONUS,
        _ => return None,
    };
    Some(Shader {
        name: [
            "rg_test_scan",
            "rg_test_args",
            "rg_test_accumulate",
            "rg_test_debug",
            "rg_test_tick",
            "rg_test_reduce",
            "rg_test_bonus",
        ]
        .into_iter()
        .find(|n| *n == name)?,
        spirv,
    })
}

/// The same graph declared in a file loads to exactly the data the builder makes.
#[test]
fn graph_file_matches_builder() {
    let text = std::fs::read_to_string(common::repo("tests/data/rg_test_graph.toml")).unwrap();
    let from_file = file::load_toml(&text, shader_by_name).unwrap();
    assert_eq!(from_file, graph());
    // Errors name the element.
    let bad = text.replace(
        "{ read = \"sums\" }, { write = \"args\" }",
        "{ read = \"sumz\" }, { write = \"args\" }",
    );
    let e = file::load_toml(&bad, shader_by_name).unwrap_err();
    assert!(e.to_string().contains("node[1] `args`") && e.to_string().contains("`sumz`"), "{e}");
    let e = file::load_toml(&text.replace("rg_test_tick", "nope"), shader_by_name).unwrap_err();
    assert!(e.to_string().contains("unknown shader `nope`"), "{e}");
    assert!(matches!(
        file::load_toml("[[node]]\nname = 1", shader_by_name),
        Err(file::FileError::Syntax(_))
    ));
}

struct Run {
    results: Vec<[u32; 8]>,
    counter: u32,
    allocations: usize,
    timings: FrameTimings,
}

/// `warm_up`: submit the executor's warm-up (zero-workgroup dispatches, persistent zeroing) first.
fn run(
    ctx: &GpuContext,
    features: &[&str],
    values: &[u32],
    frames: usize,
    warm_up: bool,
    timing: Timing,
) -> (CompiledGraph, Run) {
    let compiled = compile(&graph(), features).unwrap();
    let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
    let values_buf = ctx.upload_buffer("values", storage, bytemuck::cast_slice(values)).unwrap();
    let counter_buf = ctx.upload_buffer("counter", storage, &[0u8; 16]).unwrap();
    let result_buf = ctx.upload_buffer("result", storage, &[0u8; 32]).unwrap();
    let imports = HashMap::from([
        ("values".to_string(), Imported::Buffer(values_buf.raw())),
        ("counter".to_string(), Imported::Buffer(counter_buf.raw())),
        ("result".to_string(), Imported::Buffer(result_buf.raw())),
    ]);
    // SAFETY: the context's device; the imports were made on it and outlive the executor, which
    // is dropped after the last `submit_once` has waited.
    let mut ex =
        unsafe { Executor::new(ctx.rg_device(), compiled.clone(), &imports, Vec::new()) }.unwrap();
    ex.set_timing(timing);
    if warm_up {
        // SAFETY: a recording command buffer, waited for.
        ctx.submit_once(|cmd| unsafe { ex.record_warm_up(cmd) }).unwrap();
    }
    let mut results = Vec::new();
    let mut timings = FrameTimings::default();
    for _ in 0..frames {
        // SAFETY: a recording command buffer, waited for.
        ctx.submit_once(|cmd| unsafe { ex.record(cmd) }).unwrap();
        timings = ex.timings().unwrap();
        let r: Vec<u32> = ctx.read_pod(&result_buf).unwrap();
        results.push(r[..8].try_into().unwrap());
    }
    let counter = ctx.read_pod::<u32>(&counter_buf).unwrap()[0];
    let run = Run { results, counter, allocations: ex.allocation_count(), timings };
    drop(ex);
    (compiled, run)
}

#[test]
fn six_node_graph_computes_right_numbers_and_culls() {
    let ctx = common::gpu();
    let mut rng = rand::rngs::SmallRng::seed_from_u64(2024);
    for trial in 0..3 {
        let values: Vec<u32> = (0..N).map(|_| rng.gen_range(0..1000)).collect();
        let total: u32 = values.iter().sum();
        let groups = 1 + total % 5;
        let acc: u32 = (0..groups * 64).map(|i| values[(i % N) as usize]).sum();
        let half: u32 = values[..(N / 2) as usize].iter().sum();

        // Trials 1 and 2 warm up first: its dispatches run no workgroup (the history counter
        // still starts at 1) and leave every result as it is without them.
        // Trial 2 times phases of the frame instead of every node.
        let timing = if trial == 2 { Timing::Phases } else { Timing::EveryNode };
        let (compiled, r) = run(&ctx, &["bonus"], &values, 3, trial > 0, timing);
        for (frame, res) in r.results.iter().enumerate() {
            assert_eq!(res[0], total, "trial {trial} frame {frame}: reduce");
            assert_eq!(res[2], total, "prefix sum total");
            assert_eq!(res[6], half, "exclusive prefix sum at N/2");
            assert_eq!(res[3], groups, "indirect arguments");
            assert_eq!(res[1], acc, "indirect dispatch ran args.x groups");
            assert_eq!(res[4], frame as u32 + 1, "history holds last frame's counter");
            assert_eq!(res[5], 1000, "feature node ran");
        }
        // The dead node did not run, and its scratch buffer got no memory.
        assert!(!compiled.runs("debug"));
        assert_eq!(r.counter, 0, "a culled node ran");
        assert!(!compiled.allocates("debug scratch"));
        assert!(compiled
            .aliasing
            .unused
            .iter()
            .any(|&i| compiled.graph.resources[i].name == "debug scratch"));
        assert!(r.timings.nodes.iter().all(|(_, ms)| ms.is_finite() && *ms >= 0.0));
        // Node times run to the next node's start: they add up to the frame, which holds the
        // time between nodes too. A wrapped or reversed timestamp pair would break both.
        let sum: f64 = r.timings.nodes.iter().map(|(_, ms)| ms).sum();
        assert!(
            (sum - r.timings.total_ms).abs() <= 1e-9 * sum.max(1.0),
            "{sum} vs {}",
            r.timings.total_ms
        );
        assert!(r.timings.total_ms > 0.0 && r.timings.total_ms < 1e4, "{:?}", r.timings);
        if trial == 2 {
            // One entry per run of nodes in one phase, named as the phase, in execution order.
            let phases: Vec<&str> =
                compiled.order.iter().map(|&n| compiled.graph.nodes[n].phase()).collect();
            let mut runs = phases.clone();
            runs.dedup();
            assert_eq!(
                r.timings.nodes.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(),
                runs,
                "{phases:?}"
            );
            assert_eq!(r.timings.between_ms, None);
        }
        // Per phase, in every mode: the phases' times are the frame's, split as the nodes declared.
        let mut declared: Vec<&str> = r.timings.phases.iter().map(|(p, _)| p.as_str()).collect();
        declared.sort();
        assert_eq!(declared, ["frame", "prepare"]);
        let by_phase: f64 = r.timings.phases.iter().map(|(_, ms)| ms).sum();
        assert!(
            (by_phase - r.timings.total_ms).abs() <= 1e-9 * by_phase.max(1.0),
            "{:?}",
            r.timings
        );
        if trial != 2 {
            assert_eq!(r.timings.nodes.len(), 6);
            let prepare: f64 = r
                .timings
                .nodes
                .iter()
                .filter(|(n, _)| n == "scan" || n == "args")
                .map(|(_, ms)| ms)
                .sum();
            assert!(
                (r.timings.phase_ms("prepare") - prepare).abs() <= 1e-9 * prepare.max(1.0),
                "{:?}",
                r.timings
            );
            let between = r.timings.between_ms.expect("every node timed");
            assert!(between >= 0.0 && between <= r.timings.total_ms, "{:?}", r.timings);
        }
    }

    // Feature off: the bonus node disappears and result[5] keeps the reduce value.
    let values: Vec<u32> = (0..N).map(|i| i % 17).collect();
    let (compiled, r) = run(&ctx, &[], &values, 1, false, Timing::EveryNode);
    assert!(!compiled.runs("bonus"));
    assert_eq!(
        compiled
            .culling
            .culled
            .iter()
            .map(|(n, _)| compiled.graph.nodes[*n].name.as_str())
            .collect::<Vec<_>>(),
        ["debug", "bonus"]
    );
    assert_eq!(r.results[0][5], 0);
    assert_eq!(r.results[0][0], values.iter().sum::<u32>());
    assert_eq!(r.timings.nodes.len(), 5);
    // Memory: transients alias where lifetimes allow; every allocation is a slot or a persistent copy.
    assert_eq!(r.allocations, compiled.aliasing.slots.len() + 2);
    common::finish(ctx);
}
