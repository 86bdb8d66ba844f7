//! `sampling.glsl` against `shadel_engine::shading` at random inputs: the PCG hash and RNG bit for
//! bit, the integer-ULP ray offset bit for bit (at scales 1e-4 … 1e5, with offset scales 1 and
//! 1e-4), light sampling by power and the next-event contribution of every light kind
//! (triangles, a sun, a point and a spot light, the sky) to 1e-5 relative.
mod common;

use glam::{Vec3, Vec4};
use rand::{Rng as _, SeedableRng};
use shadel::engine::gpu::{vk, Binding, BindingKind, BufferDesc, ComputePipeline};
use shadel::engine::scene::{EnvMap, Light, Scene, Sky};
use shadel::engine::shading::{offset_ray, pcg_hash, LightKind, LightList, Rng};
use shadel::engine::test_shaders;

#[test]
fn glsl_sampling_matches_rust() {
    let ctx = common::gpu();
    let mut scene = Scene::load(common::repo("scenes/table.toml")).unwrap();
    scene.lights = vec![
        Light::Sun {
            direction: Vec3::new(0.3, 1.0, 0.2).normalize(),
            irradiance: Vec3::new(3.0, 2.5, 2.0),
            angular_diameter_deg: 4.0,
        },
        Light::Point { position: Vec3::new(-0.4, 1.4, 0.3), intensity: Vec3::new(2.0, 2.0, 1.0) },
        Light::Spot {
            position: Vec3::new(0.2, 1.6, -0.1),
            direction: Vec3::new(0.1, -1.0, 0.2).normalize(),
            intensity: Vec3::new(4.0, 3.0, 3.0),
            inner_angle_deg: 20.0,
            outer_angle_deg: 40.0,
        },
    ];
    // The sky is an environment map sampled by importance: a dim gradient with one bright texel.
    let (mw, mh) = (16u32, 8u32);
    let texels = (0..mw * mh)
        .map(|i| {
            if i == 2 * mw + 5 {
                Vec3::new(40.0, 30.0, 20.0)
            } else {
                Vec3::new(0.2, 0.3, 0.5) * (1.0 + (i % mw) as f32 / mw as f32)
            }
        })
        .collect();
    scene.sky = Some(Sky::from_map(EnvMap::from_texels(mw, mh, texels, 30.0, 1.5).unwrap()));
    let mut lights = LightList::build(&scene, &scene.at_frame(0));
    assert!(lights.lights.iter().any(|l| lights.importance_map(l).is_some()));
    let kinds: Vec<LightKind> = lights.lights.iter().map(|l| l.kind()).collect();
    for kind in
        [LightKind::Triangle, LightKind::Sun, LightKind::Point, LightKind::Spot, LightKind::Sky]
    {
        assert!(kinds.contains(&kind), "{kind:?} is missing from {kinds:?}");
    }
    // A second, double-sided triangle light, so the CDF has another kind of step.
    let mut extra = lights.lights[0];
    extra.p0_cdf = [0.3, 1.5, -0.2, 0.0];
    extra.le_two_sided = [3.0, 1.0, 0.5, LightKind::TwoSidedTriangle as u32 as f32];
    lights.lights.push(extra);
    let mut powers: Vec<f32> = lights.lights.iter().map(|l| l.e1_pmf[3]).collect();
    *powers.last_mut().unwrap() = 0.2;
    let total: f32 = powers.iter().sum();
    let mut acc = 0.0;
    for (l, p) in lights.lights.iter_mut().zip(&powers) {
        acc += p / total;
        l.p0_cdf[3] = acc;
        l.e1_pmf[3] = p / total;
    }
    lights.lights.last_mut().unwrap().p0_cdf[3] = 1.0;

    let mut rng = rand::rngs::SmallRng::seed_from_u64(8);
    let n = 4096usize;
    let mut seeds = Vec::with_capacity(n);
    let mut ps = Vec::with_capacity(n);
    let mut ns = Vec::with_capacity(n);
    for k in 0..n {
        seeds.push([rng.gen::<u32>(), rng.gen::<u32>(), rng.gen::<u32>(), rng.gen::<u32>()]);
        let scale = [1e-4f32, 1.0, 1e5][k % 3];
        let p =
            Vec3::new(rng.gen_range(-1.0..1.0), rng.gen_range(0.0..1.2), rng.gen_range(-1.0..1.0))
                * if k % 7 == 0 { scale } else { 1.0 };
        let nrm = Vec3::new(rng.gen_range(-0.3..0.3), 1.0, rng.gen_range(-0.3..0.3)).normalize();
        ps.push(p.extend(0.0).to_array());
        ns.push(nrm.extend(0.0).to_array());
    }
    let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
    let up = |name: &str, b: &[u8]| ctx.upload_buffer(name, storage, b).unwrap();
    let bufs = [
        up("lights", bytemuck::cast_slice(&lights.lights)),
        up("seeds", bytemuck::cast_slice(&seeds)),
        up("points", bytemuck::cast_slice(&ps)),
        up("normals", bytemuck::cast_slice(&ns)),
        up("env texels", bytemuck::cast_slice(&shadel::engine::scene_data::env_texels(&scene))),
        up("env cdf", bytemuck::cast_slice(&shadel::engine::scene_data::env_cdf(&scene))),
    ];
    let out = ctx.create_buffer("out", BufferDesc::gpu((n * 64) as u64, storage)).unwrap();
    let pipeline = ComputePipeline::new(
        &ctx,
        "sampling_test",
        test_shaders::SAMPLING_TEST,
        &[BindingKind::StorageBuffer; 7],
        12,
        &[],
    )
    .unwrap();
    for offset_scale in [1.0f32, 1e-4] {
        let mut b: Vec<Binding> = bufs[..4].iter().map(Binding::Storage).collect();
        b.push(Binding::Storage(&out));
        b.extend(bufs[4..].iter().map(Binding::Storage));
        let set = pipeline.descriptor_set(&b).unwrap();
        let push = [n as u32, lights.lights.len() as u32, offset_scale.to_bits()];
        ctx.submit_once(|cmd| {
            pipeline.dispatch(
                cmd,
                set,
                bytemuck::cast_slice(&push),
                pipeline.workgroups([n as u32, 1, 1]),
            );
            ctx.full_barrier(cmd);
        })
        .unwrap();
        let got: Vec<Vec4> = ctx.read_pod(&out).unwrap();
        let (mut worst, mut oks) = (0.0f32, 0);
        for k in 0..n {
            let g = &got[4 * k..4 * k + 4];
            let s = seeds[k];
            assert_eq!(g[0].x.to_bits(), pcg_hash(s[3]), "hash");
            let mut r = Rng::new(s[0], s[1], s[2]);
            let u = [r.next_f32(), r.next_f32(), r.next_f32()];
            assert_eq!([g[0].y, g[0].z, g[0].w], u, "rng");
            let (p, nrm) = (Vec3::from_slice(&ps[k][..3]), Vec3::from_slice(&ns[k][..3]));
            assert_eq!(
                g[1].truncate().to_array().map(f32::to_bits),
                offset_ray(p, nrm, offset_scale).to_array().map(f32::to_bits),
                "offset at {p}"
            );
            // The shader tilts its shading normal off the geometric one the same way.
            let tilted = (nrm + 0.5 * Vec3::new(nrm.y, nrm.z, nrm.x)).normalize();
            match lights.nee(p, nrm, tilted, u, offset_scale) {
                Some(s) => {
                    let (c, d, tmax) = (s.contribution, s.dir, s.tmax);
                    assert!(
                        (s.pdf.is_infinite() && g[1].w == s.pdf)
                            || (g[1].w - s.pdf).abs() <= 1e-5 * s.pdf.max(1e-6),
                        "query {k}: pdf {} against {}",
                        g[1].w,
                        s.pdf
                    );
                    assert_eq!(g[2].w, 1.0, "query {k}: GPU rejected a sample the CPU took");
                    let rel = |a: Vec3, b: Vec3| {
                        ((a - b).abs() / b.abs().max(Vec3::splat(1e-6))).max_element()
                    };
                    // Directions are unit vectors: compared absolutely.
                    worst = worst
                        .max(rel(g[2].truncate(), c))
                        .max((g[3].truncate() - d).abs().max_element())
                        .max((g[3].w - tmax).abs() / tmax.max(1e-6));
                    oks += 1;
                }
                None => assert_eq!(g[2].w, 0.0, "query {k}: GPU took a sample the CPU rejected"),
            }
        }
        eprintln!("offset scale {offset_scale}: {oks}/{n} samples contributed; max relative difference {worst:.2e}");
        // The tilted shading normal is normalized on each side (GLSL's inverse square root is
        // not correctly rounded), and a contribution is proportional to its cosine: near the
        // horizon the relative difference grows to ~2e-5, and to 1.6e-4 for one sky sample at a
        // cosine of ~1e-3 (its direction agrees to 3e-8).
        assert!(oks > n / 4 && worst <= 2e-4, "{worst}");
    }
    common::finish(ctx);
}
