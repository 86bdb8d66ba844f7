//! The GLSL Htex functions (`shaders_glsl/include/htex.glsl`) against their Rust twins at random
//! points on random meshes: chart mapping, quad mapping both ways, positions, texel addressing
//! through the atlas, and the seamless bilinear and trilinear filters, with and without creases
//! (≤ 1e-5).
mod common;

use glam::{Vec2, Vec3, Vec4};
use rand::{seq::SliceRandom, Rng, SeedableRng};
use shadel::engine::gpu::{vk, Binding, BindingKind, BufferDesc, ComputePipeline};
use shadel::engine::htex::atlas::{layout, AtlasConfig};
use shadel::engine::htex::chart::{
    halfedge_to_face_weights, halfedge_to_quad, position, quad_to_halfedge, triangle_to_halfedge,
};
use shadel::engine::htex::verify::smooth_random;
use shadel::engine::htex::{
    filter_bilinear, filter_trilinear, CreaseRule, HalfedgeMesh, HtexTexture, MeshOptions, NONE,
};
use shadel::engine::scene::generate;
use shadel::engine::test_shaders;

#[repr(C)]
#[derive(Clone, Copy, bytemuck::Pod, bytemuck::Zeroable)]
struct Push {
    origin: [[u32; 4]; 4],
    query_count: u32,
    quad_log2: u32,
    levels: u32,
    cols: u32,
    extent: u32,
    crease_cos: f32,
}

type TestMesh = (&'static str, Vec<Vec3>, Vec<Vec<u32>>);

fn meshes() -> Vec<TestMesh> {
    let mut rng = rand::rngs::SmallRng::seed_from_u64(3);
    let as_faces = |m: &shadel::engine::scene::Mesh| {
        m.triangles.iter().map(|t| t.to_vec()).collect::<Vec<_>>()
    };
    let blob = generate::blob(12);
    let mut blob_faces = as_faces(&blob);
    blob_faces.shuffle(&mut rng);
    // Rotate some faces' corners and flip a few: the corner maps must follow.
    for f in blob_faces.iter_mut().step_by(5) {
        f.rotate_left(1);
    }
    for f in blob_faces.iter_mut().skip(2).step_by(17) {
        f.swap(1, 2);
    }
    let plane = generate::plane(3);
    let mut plane_faces = as_faces(&plane);
    plane_faces.push(plane_faces[0].clone()); // a duplicate
    let sphere = generate::sphere("s", 4, 6, |_| 1.0);
    vec![
        ("blob", blob.positions.clone(), blob_faces),
        ("plane", plane.positions.clone(), plane_faces),
        ("sphere", sphere.positions.clone(), as_faces(&sphere)),
    ]
}

#[test]
fn glsl_htex_matches_rust() {
    let ctx = common::gpu();
    let storage = vk::BufferUsageFlags::STORAGE_BUFFER;
    let kinds = [BindingKind::StorageBuffer; 11];
    let pipeline = ComputePipeline::new(
        &ctx,
        "htex_test",
        test_shaders::HTEX_TEST,
        &kinds,
        std::mem::size_of::<Push>() as u32,
        &[],
    )
    .unwrap();
    let mut rng = rand::rngs::SmallRng::seed_from_u64(99);
    let mut creased_queries = 0;
    for ((name, positions, faces), crease) in meshes()
        .into_iter()
        .flat_map(|m| [(m.clone(), CreaseRule::SMOOTH), (m, CreaseRule::from_degrees(30.0))])
    {
        let (mesh, report) = HalfedgeMesh::build(&positions, &faces, &MeshOptions::default());
        mesh.check().unwrap();
        assert!(name != "blob" || report.flipped_faces > 0);
        let quad_log2 = 3;
        let config = AtlasConfig { virtual_extent: 512, ..Default::default() };
        let atlas = layout(&[(&mesh, quad_log2)], &config).unwrap();
        let ol = &atlas.objects[0];
        let tex = HtexTexture::bake(&mesh, quad_log2, smooth_random(7, 2.0));
        // The texels laid out in the virtual texture through the atlas addressing.
        let extent = config.virtual_extent;
        let mut vt = vec![Vec4::splat(f32::NAN); (extent * extent) as usize];
        for l in 0..ol.levels {
            let r = ol.resolution(l);
            for e in 0..mesh.edge_count() as u32 {
                for j in 0..r {
                    for i in 0..r {
                        let [x, y] = ol.texel_address(l, e, i, j);
                        vt[(y * extent + x) as usize] = tex.texel(l, e, i, j);
                    }
                }
            }
        }
        let fetch = |l: u32, e: u32, i: u32, j: u32| {
            let [x, y] = ol.texel_address(l, e, i, j);
            vt[(y * extent + x) as usize]
        };

        let n = 2000usize;
        let live: Vec<u32> =
            (0..faces.len() as u32).filter(|&t| mesh.source_face[t as usize] != NONE).collect();
        let mut q_face = Vec::with_capacity(n);
        let mut q_bary = Vec::with_capacity(n);
        let mut q_delta: Vec<[f32; 4]> = Vec::with_capacity(n);
        for _ in 0..n {
            let t = live[rng.gen_range(0..live.len())];
            let (r1, r2): (f32, f32) = (rng.gen(), rng.gen());
            let s = r1.sqrt();
            let b = [1.0 - s, s * (1.0 - r2), s * r2];
            let c = mesh.source_corner[t as usize];
            let level = rng.gen_range(0..ol.levels);
            let lod: f32 = rng.gen_range(-0.5..ol.levels as f32 + 0.5);
            q_face.push([
                mesh.source_face[t as usize],
                c[0] as u32 | (c[1] as u32) << 2 | (c[2] as u32) << 4,
                level,
                lod.to_bits(),
            ]);
            q_bary.push([b[0], b[1], b[2], t as f32]);
            q_delta.push([rng.gen_range(-0.8..0.8), rng.gen_range(-0.8..0.8), rng.gen(), 0.0]);
        }
        let buf = |label: &str, bytes: &[u8]| ctx.upload_buffer(label, storage, bytes).unwrap();
        let pos4: Vec<[f32; 4]> = mesh.positions.iter().map(|p| p.extend(0.0).to_array()).collect();
        let bufs = [
            buf("vert", bytemuck::cast_slice(&mesh.vert)),
            buf("twin", bytemuck::cast_slice(&mesh.twin)),
            buf("edge", bytemuck::cast_slice(&mesh.edge)),
            buf("owner", bytemuck::cast_slice(&mesh.edge_halfedge)),
            buf("positions", bytemuck::cast_slice(&pos4)),
            buf("texels", bytemuck::cast_slice(&vt)),
            buf("queries", bytemuck::cast_slice(&q_face)),
            buf("bary", bytemuck::cast_slice(&q_bary)),
        ];
        let out = ctx.create_buffer("out", BufferDesc::gpu((n * 9 * 16) as u64, storage)).unwrap();
        let mut bindings: Vec<Binding> = bufs.iter().map(Binding::Storage).collect();
        bindings.push(Binding::Storage(&out));
        let deltas = buf("deltas", bytemuck::cast_slice(&q_delta));
        bindings.push(Binding::Storage(&deltas));
        let edge_cos = buf(
            "edge cos",
            bytemuck::cast_slice(&shadel::engine::htex::texture::edge_cos_table(&mesh)),
        );
        bindings.push(Binding::Storage(&edge_cos));
        let set = pipeline.descriptor_set(&bindings).unwrap();
        let mut origin = [[0u32; 4]; 4];
        for (l, o) in ol.level_origin.iter().enumerate() {
            origin[l / 2][2 * (l % 2)] = o[0];
            origin[l / 2][2 * (l % 2) + 1] = o[1];
        }
        let push = Push {
            origin,
            query_count: n as u32,
            quad_log2,
            levels: ol.levels,
            cols: ol.cols,
            extent,
            crease_cos: crease.cos,
        };
        ctx.submit_once(|cmd| {
            pipeline.dispatch(
                cmd,
                set,
                bytemuck::bytes_of(&push),
                pipeline.workgroups([n as u32, 1, 1]),
            );
            ctx.full_barrier(cmd);
        })
        .unwrap();
        let got: Vec<Vec4> = ctx.read_pod(&out).unwrap();

        let mut worst = [0.0f32; 6];
        let mut pick_differ = 0usize;
        let (mut step_differ, mut stepped_out) = (0usize, 0usize);
        for k in 0..n {
            let g = &got[9 * k..9 * k + 9];
            let t = q_bary[k][3] as u32;
            let b = [q_bary[k][0], q_bary[k][1], q_bary[k][2]];
            let p = triangle_to_halfedge(&mesh, t, b).unwrap();
            let (e, xy) = halfedge_to_quad(&mesh, p);
            let p2 = quad_to_halfedge(&mesh, e, xy);
            assert_eq!(
                (g[0].x.to_bits(), g[0].y.to_bits()),
                (p.h, e),
                "{name} query {k}: halfedge / edge"
            );
            assert_eq!(g[6].x.to_bits(), p2.h, "{name} query {k}: quad → halfedge");
            let level = q_face[k][2];
            let lod = f32::from_bits(q_face[k][3]);
            // The stochastic tap at u = delta.z: the same texel unless u falls within rounding of
            // a boundary between two taps' weights.
            let pick = shadel::engine::htex::texture::filter_taps(
                &mesh,
                &shadel::engine::htex::texture::face_charts(&mesh, crease, p),
                ol.resolution(level),
            )
            .pick(q_delta[k][2]);
            let gpu_pick = (g[0].z.to_bits() != u32::MAX)
                .then(|| (g[0].z.to_bits(), g[0].w.to_bits() & 0xffff, g[0].w.to_bits() >> 16));
            assert_eq!(
                pick.is_some(),
                gpu_pick.is_some(),
                "{name} query {k}: a stochastic tap on one side only"
            );
            pick_differ += usize::from(pick != gpu_pick);
            let bil = filter_bilinear(
                &mesh,
                crease,
                ol.resolution(level),
                |e, i, j| fetch(level, e, i, j),
                p,
            );
            let tri = filter_trilinear(&mesh, crease, quad_log2, ol.levels, fetch, p, lod);
            if (bil
                - filter_bilinear(
                    &mesh,
                    CreaseRule::SMOOTH,
                    ol.resolution(level),
                    |e, i, j| fetch(level, e, i, j),
                    p,
                ))
            .abs()
            .max_element()
                > 1e-4
            {
                creased_queries += 1;
            }
            let errs = [
                (Vec2::new(g[1].x, g[1].y) - p.uv)
                    .abs()
                    .max_element()
                    .max((Vec2::new(g[1].z, g[1].w) - xy).abs().max_element()),
                (g[2].truncate() - position(&mesh, p)).abs().max_element(),
                (g[3] - bil).abs().max_element(),
                (g[4] - tri).abs().max_element(),
                (g[5].truncate() - Vec3::from(halfedge_to_face_weights(p)))
                    .abs()
                    .max_element()
                    .max((Vec2::new(g[6].y, g[6].z) - p2.uv).abs().max_element()),
            ];
            let wend =
                shadel::engine::htex::walk::walk(&mesh, p, Vec2::new(q_delta[k][0], q_delta[k][1]));
            assert_eq!(g[7].x.to_bits(), wend.point.h, "{name} query {k}: walk end halfedge");
            assert_eq!(g[7].w == 1.0, wend.hit_boundary, "{name} query {k}: walk boundary stop");
            // The denoiser's texel step: the same texel, but where a walk ends within rounding
            // of a texel's border.
            let r = ol.resolution(level);
            let ij = (xy * r as f32).clamp(Vec2::ZERO, Vec2::splat(r as f32 - 1.0));
            let offset =
                [(5.0 * q_delta[k][0]).floor() as i32, (5.0 * q_delta[k][1]).floor() as i32];
            let step = shadel::engine::htex::walk::texel_step(
                &mesh,
                r,
                e,
                [ij.x as u32, ij.y as u32],
                offset,
            );
            let gs = g[8].to_array().map(f32::to_bits);
            let gpu_step = (gs[0] == 1).then_some((gs[1], [gs[2], gs[3]]));
            step_differ += (gpu_step != step) as usize;
            stepped_out += step.is_some_and(|(eq, _)| eq != e) as usize;
            let errs = [
                errs[0],
                errs[1],
                errs[2],
                errs[3],
                errs[4],
                (Vec2::new(g[7].y, g[7].z) - wend.point.uv).abs().max_element(),
            ];
            for (w, e) in worst.iter_mut().zip(errs) {
                assert!(e.is_finite(), "{name} query {k}: non-finite result");
                *w = w.max(e);
            }
            // The round trip back to the triangle recovers the barycentrics.
            let back = shadel::engine::htex::chart::halfedge_to_triangle(&mesh, t, p);
            assert!((Vec3::from(back) - Vec3::from(b)).abs().max_element() < 1e-5);
        }
        eprintln!("{name} (crease cos {:.2}): max |GPU − CPU| uv/xy {:.1e}, position {:.1e}, bilinear {:.1e}, trilinear {:.1e}, weights {:.1e}, walk {:.1e}", crease.cos, worst[0], worst[1], worst[2], worst[3], worst[4], worst[5]);
        assert!(worst.iter().all(|&w| w <= 1e-5), "{name}: {worst:?}");
        assert!(
            pick_differ * 200 <= n,
            "{name}: stochastic tap differs on {pick_differ} of {n} queries"
        );
        assert!(step_differ * 200 <= n, "{name}: texel step differs on {step_differ} of {n}");
        assert!(stepped_out * 10 >= n, "{name}: only {stepped_out} steps left their quad");
    }
    assert!(
        creased_queries > 100,
        "the 30° crease rule should change the filter near many edges: {creased_queries} queries"
    );
    common::finish(ctx);
}
