//! `reservoir.glsl` against `object_space::restir` at random inputs: packing into 32 bytes (bit for
//! bit, and the unpacked values), the target function, the reconnection Jacobian and streaming.
mod common;

use glam::{Vec3, Vec4};
use rand::{Rng, SeedableRng};
use shadel::engine::object_space::restir::{add, jacobian, pack, target, unpack, Reservoir};
use shadel::engine::test_shaders;

#[test]
fn glsl_reservoir_matches_rust() {
    let ctx = common::gpu();
    let mut rng = rand::rngs::SmallRng::seed_from_u64(77);
    let n = 4096usize;
    let mut inp: Vec<Vec4> = Vec::with_capacity(8 * n);
    for _ in 0..n {
        let p =
            Vec3::new(rng.gen_range(-2.0..2.0), rng.gen_range(-2.0..2.0), rng.gen_range(-2.0..2.0));
        let x2 = p + common::unit(&mut rng) * rng.gen_range(0.05..3.0);
        inp.push(p.extend(0.0));
        inp.push(common::unit(&mut rng).extend(0.0));
        inp.push(x2.extend(0.0));
        inp.push(common::unit(&mut rng).extend(0.0));
        // Some radiance beyond the f16 range, to exercise the clamp.
        let bright = if rng.gen_bool(0.05) { 1e6 } else { 1.0 };
        inp.push(
            (Vec3::new(rng.gen_range(0.0..20.0), rng.gen_range(0.0..5.0), rng.gen_range(0.0..1.0))
                * bright)
                .extend(rng.gen_range(1..21) as f32),
        );
        inp.push((p + common::unit(&mut rng) * 0.1).extend(rng.gen_range(0.0..10.0)));
        inp.push(Vec4::new(
            rng.gen_range(0.0..2.0),
            if rng.gen_bool(0.2) { 0.0 } else { rng.gen_range(0.0..2.0) },
            rng.gen_range(0.0..2.0),
            rng.gen_range(0.0..2.0),
        ));
        inp.push(Vec4::new(rng.gen(), rng.gen(), rng.gen(), rng.gen()));
    }
    let reservoir_of = |v: &[Vec4]| Reservoir {
        position: v[2].truncate(),
        normal: v[3].truncate(),
        radiance: v[4].truncate(),
        m: v[4].w,
        w: v[5].w,
        receiver_normal: v[1].truncate(),
    };
    let packed: Vec<[u32; 8]> =
        (0..n).map(|q| pack(&reservoir_of(&inp[8 * q..8 * q + 8]))).collect();
    let got: Vec<[u32; 4]> = common::run_test_kernel(
        &ctx,
        "reservoir_test",
        test_shaders::RESERVOIR_TEST,
        &[bytemuck::cast_slice(&inp), bytemuck::cast_slice(&packed)],
        (n * 128) as u64,
        n,
    );
    let mut worst = 0.0f32;
    let mut packed_bits_differ = 0;
    for q in 0..n {
        let v = &inp[8 * q..8 * q + 8];
        let g = &got[8 * q..8 * q + 8];
        let r = reservoir_of(v);
        let gp: [u32; 8] = [g[0][0], g[0][1], g[0][2], g[0][3], g[1][0], g[1][1], g[1][2], g[1][3]];
        let cp = packed[q];
        packed_bits_differ += (gp != cp) as u32;
        // Packing: the GPU's bits decode to the same values, to the encodings' precision.
        let (a, b) = (unpack(&gp), unpack(&cp));
        assert_eq!(a.position, b.position);
        assert!(
            (a.normal - b.normal).length() < 1e-4
                && (a.receiver_normal - b.receiver_normal).length() < 1e-4
        );
        assert!(
            (a.radiance - b.radiance).abs().max_element()
                <= 1e-3 * b.radiance.abs().max_element().max(1.0)
                && a.m == b.m
                && a.w == b.w
        );
        assert!(
            (b.normal - r.normal).length() < 2e-4,
            "oct encoding loses too much: {} vs {}",
            b.normal,
            r.normal
        );
        // Unpacking: the GPU reads the CPU's bits as the CPU does.
        let f4 = |k: usize| {
            Vec4::new(
                f32::from_bits(g[k][0]),
                f32::from_bits(g[k][1]),
                f32::from_bits(g[k][2]),
                f32::from_bits(g[k][3]),
            )
        };
        assert_eq!(
            (f4(4).truncate(), f4(4).w, f4(5).w, f4(6).truncate()),
            (b.position, b.m, b.w, b.radiance),
            "query {q}: unpack"
        );
        assert!(
            (f4(5).truncate() - b.normal).length() < 1e-6
                && (f4(7).truncate() - b.receiver_normal).length() < 1e-6
        );
        // Target, Jacobian, streaming.
        let f = |k: usize| f32::from_bits(g[2][k]);
        let (t, j) = (
            target(v[0].truncate(), v[1].truncate(), r.position, r.normal, r.radiance),
            jacobian(v[5].truncate(), v[0].truncate(), v[2].truncate(), v[3].truncate()),
        );
        let rel = |x: f32, y: f32| (x - y).abs() / y.abs().max(1e-3);
        worst = worst.max(rel(f(0), t)).max(rel(f(1), j));
        let mut s = Reservoir::EMPTY;
        let mut w_sum = 0.0;
        for (k, (weight, u)) in v[6].to_array().into_iter().zip(v[7].to_array()).enumerate() {
            let c = Reservoir { position: Vec3::new(k as f32 + 1.0, 0.0, 0.0), ..Reservoir::EMPTY };
            add(&mut s, &mut w_sum, &c, weight, k as f32 + 1.0, u);
        }
        worst = worst.max(rel(f(2), w_sum));
        assert_eq!(f(3), s.m);
        assert_eq!(f32::from_bits(g[3][0]), s.position.x, "query {q}: a different candidate won");
    }
    eprintln!("{n} queries: max relative difference {worst:.1e}, packed bits differ in {packed_bits_differ}");
    assert!(worst <= 1e-5, "{worst}");
    common::finish(ctx);
}
