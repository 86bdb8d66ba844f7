//! Render-graph overheads: `compile` time for a 200-node graph (CPU only), and per-frame
//! recording time (CPU, `Executor::record`) for a 20-node graph on the default device.
//!
//! `cargo bench --bench render_graph`

use std::collections::HashMap;
use std::time::Instant;

use shadel::engine::gpu::{vk, GpuConfig, GpuContext};
use shadel::engine::test_shaders;
use shadel::rg::*;

/// A layered graph of `n` nodes, layers of 10: nine nodes that each read two buffers of the layer
/// above and write their own, and one feature-gated node that updates a buffer of its layer in
/// place (culled without the feature, its readers then see the buffer as it was).
fn layered(n: usize, shader: Shader) -> Graph {
    let mut g = GraphBuilder::new();
    let mut prev: Vec<BufferHandle> = Vec::new();
    for layer in 0..n / 10 {
        let mut cur = Vec::new();
        for k in 0..9 {
            let i = layer * 10 + k;
            let mut out =
                g.buffer(&format!("b{i}"), BufferDesc { size: 4096 }, Lifetime::Transient);
            let mut node = g.node(&format!("n{i}"), shader);
            if !prev.is_empty() {
                node = node.read(&prev[k % prev.len()]).read(&prev[(k + 3) % prev.len()]);
            }
            node.write(&mut out);
            cur.push(out);
        }
        g.node(&format!("optional{layer}"), shader)
            .read_write(&mut cur[layer % 9])
            .feature("optional");
        prev = cur;
    }
    for h in &prev {
        g.output(h);
    }
    g.build()
}

fn main() {
    let shader = Shader { name: "rg_test_bonus", spirv: test_shaders::RG_TEST_BONUS };
    let g200 = layered(200, shader);
    let reps = 200;
    let t = Instant::now();
    let mut compiled = None;
    for _ in 0..reps {
        compiled = Some(compile(&g200, &["optional"]).unwrap());
    }
    let per = t.elapsed().as_secs_f64() * 1e3 / reps as f64;
    let c = compiled.unwrap();
    println!("compile, 200 nodes: {per:.3} ms per compile (CPU, mean of {reps}); {} live, {} culled, {} barriers", c.order.len(), c.culling.culled.len(), c.barrier_count());

    let off = compile(&g200, &[]).unwrap();
    println!(
        "  with the feature off: {} live, {} culled",
        off.order.len(),
        off.culling.culled.len()
    );

    let ctx = GpuContext::new(&GpuConfig::from_env()).expect("no Vulkan device with ray queries");
    // 20 nodes, each updating one imported 32-byte buffer in place: recording cost dominates.
    let mut g = GraphBuilder::new();
    let mut result = g.buffer(
        "result",
        BufferDesc { size: 32 },
        Lifetime::Imported { before: Access::None, after: Access::Transfer },
    );
    for i in 0..20 {
        g.node(&format!("n{i}"), shader).read_write(&mut result);
    }
    g.output(&result);
    let compiled = compile(&g.build(), &[]).unwrap();
    let buf =
        ctx.upload_buffer("result", vk::BufferUsageFlags::STORAGE_BUFFER, &[0u8; 32]).unwrap();
    let imports = HashMap::from([("result".to_string(), Imported::Buffer(buf.raw()))]);
    // SAFETY: the context's device; the imports were made on it and outlive the executor, which
    // is dropped after the last `submit_once` has waited.
    let mut ex = unsafe { Executor::new(ctx.rg_device(), compiled, &imports, Vec::new()) }.unwrap();
    let frames = 50;
    let mut record_ms = Vec::new();
    let mut gpu_ms = Vec::new();
    for _ in 0..frames {
        ctx.submit_once(|cmd| {
            let t = Instant::now();
            // SAFETY: `submit_once` hands in a recording command buffer and waits for it.
            unsafe { ex.record(cmd) };
            record_ms.push(t.elapsed().as_secs_f64() * 1e3);
        })
        .unwrap();
        gpu_ms.push(ex.timings().unwrap().total_ms);
    }
    record_ms.sort_by(f64::total_cmp);
    gpu_ms.sort_by(f64::total_cmp);
    let got: Vec<u32> = ctx.read_pod(&buf).unwrap();
    assert_eq!(got[5], 20 * 1000 * frames as u32, "every node ran every frame");
    println!(
        "record, 20 nodes: {:.4} ms per frame (CPU, median of {frames}); GPU {:.3} ms per frame (median) on {}",
        record_ms[frames / 2],
        gpu_ms[frames / 2],
        ctx.report().name
    );
}
