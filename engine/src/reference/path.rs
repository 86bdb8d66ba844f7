//! The CPU reference path tracer (obvhs BVH, all cores): per pixel centre, Le at the first hit,
//! then at each of 1 + `bounces` vertices next-event estimation to the emitters (sampled by
//! power, as on the GPU) and a cosine-sampled continuation. Emitters hit by continuation rays add
//! nothing: next-event estimation already counted them (ARCHITECTURE §6), so every emitter is counted
//! once. `bounces` = indirect bounces after direct lighting (0: direct only). Surfaces are
//! one-sided along their counter-clockwise normal unless double-sided, as in os-htex; they shade
//! with their interpolated vertex normals where the mesh has them (`path.glsl`'s rule).
//! The reference's cache key covers the normals.

use glam::Vec3;

use super::CpuScene;
use crate::shading::{mis_power, plays_roulette, russian_roulette, LightList, Rng, NO_LIGHT};
use shadel_scene::{CameraFrame, Scene};

/// Settings of a reference render; `Copy + Hash + Eq`, part of the cache key.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PathSettings {
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub bounces: u32,
    pub seed: u32,
    /// The animation frame the scene is rendered at.
    pub frame: u32,
}

pub use crate::shading::cosine_hemisphere;

/// What every path of one render shares.
struct Tracer<'a> {
    scene: &'a Scene,
    cpu: CpuScene,
    lights: LightList,
    frame: CameraFrame,
    bounces: u32,
}

/// Radiance along the primary ray through pixel `(x, y)`'s centre, one path.
fn trace_path(tr: &Tracer<'_>, x: u32, y: u32, rng: &mut Rng) -> Vec3 {
    let (scene, cpu, lights, frame, bounces) =
        (tr.scene, &tr.cpu, &tr.lights, &tr.frame, tr.bounces);
    let mut origin = frame.origin;
    let mut dir = frame.ray_dir(x, y, [0.0, 0.0]);
    let mut throughput = Vec3::ONE;
    let mut radiance = Vec3::ZERO;
    // Solid-angle pdf of the direction that reached the current vertex (for MIS).
    let mut pdf_bsdf = 0.0f32;
    // The shading normal of the vertex the current direction left (for the sky's MIS).
    let mut prev_ns = Vec3::Y;
    for depth in 0..=bounces {
        let hit = cpu.closest_hit(origin, dir);
        if !hit.is_hit() {
            // A camera ray that leaves the scene sees the sky; later ones do not (NEE at every
            // vertex counted the sky's light).
            if depth == 0 {
                radiance += lights.sky_radiance(dir);
            } else {
                // A map sampled by importance is found by these rays too, under MIS.
                radiance += throughput * lights.sky_escape(dir, prev_ns, pdf_bsdf, 1);
            }
            break;
        }
        let s = cpu.surface(scene, &hit, origin, dir);
        let (n, p, albedo, emission, two_sided) = (s.n, s.p, s.albedo, s.emission, s.two_sided);
        let front = n.dot(-dir) > 0.0;
        if depth == 0 && (front || two_sided) {
            radiance += emission;
        }
        if depth > 0 && (front || two_sided) && emission.max_element() > 0.0 {
            // A BSDF-sampled ray hit an emitter: MIS against next-event estimation.
            let light = cpu.triangle_index(&hit).map_or(NO_LIGHT, |k| lights.triangle_light[k]);
            let w_b = if light == NO_LIGHT {
                1.0
            } else {
                mis_power(pdf_bsdf, lights.pdf_solid(light, dir, hit.t))
            };
            radiance += throughput * emission * w_b;
        }
        // Surfaces are one-sided along the counter-clockwise normal (as os-htex shades them),
        // unless the material is double-sided: a back face reflects nothing.
        if !front && !two_sided {
            break;
        }
        let (n, ns) = if front { (n, s.ns) } else { (-n, -s.ns) };
        let u = [rng.next_f32(), rng.next_f32(), rng.next_f32()];
        let scale = lights.offsets.object(hit.instance);
        if let Some(s) = lights.nee(p, n, ns, u, scale) {
            if !cpu.occluded(s.origin, s.dir, s.tmax) {
                // The last vertex has no continuation to find the light by: full weight there.
                let w_l = if depth < bounces {
                    mis_power(s.pdf, ns.dot(s.dir).max(0.0) / std::f32::consts::PI)
                } else {
                    1.0
                };
                radiance += throughput * albedo / std::f32::consts::PI * s.contribution * w_l;
            }
        }
        if depth == bounces {
            break;
        }
        // BRDF · cos / pdf = albedo for a cosine-sampled Lambertian bounce.
        throughput *= albedo;
        if throughput.max_element() <= 0.0 {
            break;
        }
        if plays_roulette(bounces, depth) && !russian_roulette(&mut throughput, rng.next_f32()) {
            break;
        }
        // Around the shading normal; a direction below the geometric surface ends the path.
        dir = cosine_hemisphere(ns, rng.next_f32(), rng.next_f32());
        if dir.dot(n) <= 0.0 {
            break;
        }
        prev_ns = ns;
        pdf_bsdf = ns.dot(dir).max(0.0) / std::f32::consts::PI;
        origin = crate::shading::offset_ray(p, n, scale);
    }
    if radiance.is_finite() {
        radiance
    } else {
        Vec3::ZERO
    }
}

/// Renders the reference on all cores; `progress(rows_done, rows)` after each row.
pub fn render_path(
    scene: &Scene,
    settings: &PathSettings,
    progress: impl Fn(u32, u32) + Sync,
) -> Vec<[f32; 4]> {
    let tracer = Tracer {
        scene,
        cpu: CpuScene::at_frame(scene, settings.frame),
        lights: LightList::build(scene, &scene.at_frame(settings.frame)),
        frame: scene.camera_at(settings.frame).frame(settings.width, settings.height),
        bounces: settings.bounces,
    };
    let w = settings.width;
    super::parallel_pixels(w, settings.height, [0.0f32; 4], progress, |x, y| {
        let mut sum = Vec3::ZERO;
        // Path k of pixel i draws from stream (i, seed·2^16 + k): the GPU path tracer (`pt.comp`)
        // uses the same streams, frame by frame.
        for k in 0..settings.spp {
            let mut rng =
                Rng::new(y * w + x, settings.seed.wrapping_mul(1 << 16).wrapping_add(k), 0x9a7e);
            sum += trace_path(&tracer, x, y, &mut rng);
        }
        let c = sum / settings.spp.max(1) as f32;
        [c.x, c.y, c.z, 1.0]
    })
}

/// A 64-bit key of everything a reference depends on: geometry, materials, textures, camera,
/// animation at frame 0, settings and the renderer's version.
pub fn cache_key(scene: &Scene, settings: &PathSettings) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h ^= b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    };
    // v2: per-object ray offsets (`RayOffsets`).
    eat(b"shadel-reference-v2");
    for t in scene.at_frame(settings.frame) {
        eat(bytemuck::cast_slice(&t.to_cols_array()));
    }
    for i in &scene.instances {
        let m = &scene.meshes[i.mesh as usize];
        eat(bytemuck::cast_slice(&m.positions.iter().map(|p| p.to_array()).collect::<Vec<_>>()));
        eat(bytemuck::cast_slice(&m.triangles));
        eat(bytemuck::cast_slice(&m.material));
        eat(bytemuck::cast_slice(&m.uvs.iter().map(|p| p.to_array()).collect::<Vec<_>>()));
        // Left out without normals, so that the keys of earlier flat references stay valid.
        if !m.normals.is_empty() {
            eat(bytemuck::cast_slice(&m.normals.iter().map(|p| p.to_array()).collect::<Vec<_>>()));
        }
    }
    for m in &scene.materials {
        eat(bytemuck::cast_slice(&[m.base_color.to_array(), m.emission.to_array()]));
        eat(&[
            m.double_sided as u8,
            m.base_color_texture.is_some() as u8,
            m.emission_texture.is_some() as u8,
        ]);
        eat(&m.base_color_texture.unwrap_or(u32::MAX).to_le_bytes());
        eat(&m.emission_texture.unwrap_or(u32::MAX).to_le_bytes());
    }
    for t in &scene.textures {
        eat(&t.width.to_le_bytes());
        eat(&t.rgba8);
    }
    // Lights beyond the emissive triangles (left out when there are none, so that the keys of
    // earlier references stay valid).
    if let Some(sky) = &scene.sky {
        eat(b"sky");
        eat(bytemuck::cast_slice(&sky.radiance.to_array()));
        // How the map is sampled is left out: both ways converge to one image.
        if let Some(m) = &sky.map {
            eat(bytemuck::cast_slice(&[m.width, m.height]));
            eat(bytemuck::cast_slice(&[m.rotate_y_deg, m.scale]));
            eat(bytemuck::cast_slice(&m.texels.iter().map(|t| t.to_array()).collect::<Vec<_>>()));
        }
    }
    if !scene.lights.is_empty() {
        eat(format!("{:?}", scene.lights).as_bytes());
    }
    let c = scene.camera_at(settings.frame);
    eat(bytemuck::cast_slice(&[c.eye.to_array(), c.target.to_array(), c.up.to_array()]));
    eat(&c.fov_y_deg.to_le_bytes());
    for v in [
        settings.width,
        settings.height,
        settings.spp,
        settings.bounces,
        settings.seed,
        settings.frame,
    ] {
        eat(&v.to_le_bytes());
    }
    h
}
