// Path tracing shared by the pt baseline and ReSTIR GI's initial samples (objects.glsl data).
// Twin: `shadel_engine::reference::path`.
#ifndef SHADEL_PATH_GLSL
#define SHADEL_PATH_GLSL

bool occluded(vec3 origin, vec3 dir, float tmax) {
    g_rays += 1u;
    rayQueryEXT rq;
    rayQueryInitializeEXT(rq, tlas, gl_RayFlagsOpaqueEXT | gl_RayFlagsTerminateOnFirstHitEXT, 0xff, origin, 0.0, dir, tmax);
    while (rayQueryProceedEXT(rq)) {}
    return rayQueryGetIntersectionTypeEXT(rq, true) != gl_RayQueryCommittedIntersectionNoneEXT;
}

// Direct irradiance at receiver p (geometric normal ng, shading normal n) from `pc.samples`
// next-event samples, unweighted: a ReSTIR receiver's GI sample leaves its first vertex's
// emission out, so plain NEE counts every emitter once — but for a sky map sampled by
// importance, where `gi` (the receiver draws a GI candidate this frame) the candidate that
// leaves the scene is a sample of the sky too (`sky_escape`), and the two share it under
// the power heuristic (`pc.samples` NEE samples against one cosine-sampled candidate). Shared
// by os-htex's texels and ss-restir's pixels.
vec3 direct_irradiance(vec3 p, vec3 ng, vec3 n, bool gi, inout uint seed) {
    vec3 e_sum = vec3(0.0);
    for (uint k = 0u; k < pc.samples; ++k) {
        vec3 u = vec3(rng_next(seed), rng_next(seed), rng_next(seed));
        vec3 contribution, origin, dir;
        float tmax, pdf_light;
        if (nee_sample(pc.light_count, p, ng, n, u, contribution, origin, dir, tmax, pdf_light) && !occluded(origin, dir, tmax)) {
            // A finite pdf at infinity is the map's (a sun's is infinite: full weight).
            bool with_gi = gi && tmax >= SHADOW_TO_INFINITY && !isinf(pdf_light);
            e_sum += with_gi ? contribution * mis_power(float(pc.samples) * pdf_light, max(dot(n, dir), 0.0) / 3.14159265358979) : contribution;
        }
    }
    return e_sum / float(max(pc.samples, 1u));
}

// What a path (or a primary ray) needs of the surface it hit.
struct SurfaceHit {
    vec3 n;          // world-space unit front-face normal (counter-clockwise, or clockwise under a mirroring transform)
    vec3 ns;         // shading normal (interpolated vertex normals; n without them), on n's side
    vec3 albedo;
    vec3 emission;
    bool two_sided;
    bool front;      // the ray arrives on the side `n` points to
};

// The surface of render triangle `tri` of g_obj at barycentrics (1 − b1 − b2, b1, b2), seen
// along `dir`.
SurfaceHit surface_at(uint tri, vec2 bary, vec3 dir) {
    SurfaceHit s;
    uint base = 3u * (g_obj.tri_offset + tri);
    vec3 a = (g_obj.to_world * vec4(render_positions[g_obj.rvertex_offset + render_indices[base]].xyz, 1.0)).xyz;
    vec3 b = (g_obj.to_world * vec4(render_positions[g_obj.rvertex_offset + render_indices[base + 1u]].xyz, 1.0)).xyz;
    vec3 c = (g_obj.to_world * vec4(render_positions[g_obj.rvertex_offset + render_indices[base + 2u]].xyz, 1.0)).xyz;
    vec3 cr = cross(b - a, c - a) * g_obj.winding;
    s.n = length(cr) > 0.0 ? normalize(cr) : vec3(0.0, 1.0, 0.0);
    s.ns = obj_shading_normal(tri, bary, s.n);
    MaterialInfo m = materials[tri_material[g_obj.tri_offset + tri]];
    vec2 uv0 = render_uvs[g_obj.rvertex_offset + render_indices[base]];
    vec2 uv1 = render_uvs[g_obj.rvertex_offset + render_indices[base + 1u]];
    vec2 uv2 = render_uvs[g_obj.rvertex_offset + render_indices[base + 2u]];
    vec2 tuv = uv0 * (1.0 - bary.x - bary.y) + uv1 * bary.x + uv2 * bary.y;
    s.albedo = m.base_color.xyz * sample_texture(m.textures.x, tuv);
    s.emission = m.emission_two_sided.xyz * sample_texture(m.textures.y, tuv);
    s.two_sided = m.emission_two_sided.w > 0.5;
    s.front = dot(s.n, -dir) > 0.0;
    return s;
}

// Unbounded paths (bounces == BOUNCES_UNBOUNDED) end by Russian roulette from bounce RR_START on;
// twins: `plays_roulette`, `russian_roulette` in `shadel_engine::shading`.
const uint BOUNCES_UNBOUNDED = 0xffffffffu;
const uint RR_START = 3u;
bool plays_roulette(uint bounces, uint depth) { return bounces == BOUNCES_UNBOUNDED && depth >= RR_START; }
bool russian_roulette(inout vec3 throughput, float u) {
    float q = min(max(throughput.x, max(throughput.y, throughput.z)), 0.999);
    if (u >= q) return false;
    throughput /= q;
    return true;
}

// The first vertex a path reached (for ReSTIR GI's reconnection).
struct PathVertex {
    bool hit;
    vec3 position;
    vec3 normal;      // on the side the path arrived from
};

// Radiance arriving along (origin, dir): next-event estimation at each of 1 + bounces vertices,
// cosine-sampled continuations (around the shading normal; a direction below the geometric
// surface ends the path, light from below it does not count), one-sided surfaces unless
// double-sided, the two strategies for
// light reaching a vertex combined by MIS (power heuristic). The first vertex's emission counts
// only with `first_emission` (a camera ray; not a GI sample, whose emitter the receiver's
// unweighted direct lighting already counted).
vec3 trace_path(vec3 origin, vec3 dir, uint bounces, bool first_emission, inout uint seed, out PathVertex first) {
    // Each vertex offsets its rays by its own object's scale; the caller's is restored after.
    float caller_offset_scale = g_offset_scale;
    first.hit = false;
    first.position = vec3(0.0);
    first.normal = vec3(0.0, 1.0, 0.0);
    vec3 throughput = vec3(1.0);
    vec3 radiance = vec3(0.0);
    float pdf_bsdf = 0.0; // solid-angle pdf of the direction that reached the current vertex
    vec3 prev_ns = vec3(0.0, 1.0, 0.0); // the shading normal it left
    for (uint depth = 0u; depth <= bounces; ++depth) {
        g_rays += 1u;
        rayQueryEXT rq;
        rayQueryInitializeEXT(rq, tlas, gl_RayFlagsOpaqueEXT, 0xff, origin, 0.0, dir, 1e30);
        while (rayQueryProceedEXT(rq)) {}
        if (rayQueryGetIntersectionTypeEXT(rq, true) != gl_RayQueryCommittedIntersectionTriangleEXT) {
            // A camera ray that leaves the scene sees the sky. A later one finds only a map
            // sampled by importance, under MIS (NEE at every vertex counted the rest of the
            // sky's light); the first segment of a GI sample none (its receiver's NEE did).
            if (depth == 0u) {
                if (first_emission) radiance += sky_radiance(pc.light_count, dir);
            } else {
                radiance += throughput * sky_escape(pc.light_count, dir, prev_ns, pdf_bsdf, 1u);
            }
            break;
        }
        uint inst = uint(rayQueryGetIntersectionInstanceCustomIndexEXT(rq, true));
        uint tri = triangle_perm[instances[inst].perm_offset + uint(rayQueryGetIntersectionPrimitiveIndexEXT(rq, true))];
        vec2 bary = rayQueryGetIntersectionBarycentricsEXT(rq, true);
        float t = rayQueryGetIntersectionTEXT(rq, true);
        obj_bind(inst);
        vec3 p = origin + dir * t;
        SurfaceHit s = surface_at(tri, bary, dir);
        vec3 n = s.n, ns = s.ns, albedo = s.albedo, emission = s.emission;
        bool two_sided = s.two_sided, front = s.front;
        if (depth == 0u && first_emission && (front || two_sided)) radiance += emission;
        if (depth > 0u && (front || two_sided) && any(greaterThan(emission, vec3(0.0)))) {
            // A BSDF-sampled ray hit an emitter: MIS against next-event estimation.
            uint li = tri_light[g_obj.tri_offset + tri];
            float w_b = li == NO_LIGHT ? 1.0 : mis_power(pdf_bsdf, light_pdf(li, dir, t));
            radiance += throughput * emission * w_b;
        }
        if (!front && !two_sided) break;
        if (!front) {
            n = -n;
            ns = -ns;
        }
        if (depth == 0u) {
            first.hit = true;
            first.position = p;
            first.normal = n;
        }
        vec3 u = vec3(rng_next(seed), rng_next(seed), rng_next(seed));
        vec3 contribution, o, w;
        float tmax, pdf_light;
        if (nee_sample(pc.light_count, p, n, ns, u, contribution, o, w, tmax, pdf_light) && !occluded(o, w, tmax)) {
            // The last vertex has no continuation to find the light by: full weight there.
            float w_l = depth < bounces ? mis_power(pdf_light, max(dot(ns, w), 0.0) / 3.14159265358979) : 1.0;
            radiance += throughput * albedo / 3.14159265358979 * contribution * w_l;
        }
        if (depth == bounces) break;
        throughput *= albedo;
        if (max(throughput.x, max(throughput.y, throughput.z)) <= 0.0) break;
        if (plays_roulette(bounces, depth) && !russian_roulette(throughput, rng_next(seed))) break;
        float u1 = rng_next(seed);
        float u2 = rng_next(seed);
        dir = cosine_hemisphere(ns, u1, u2);
        if (dot(dir, n) <= 0.0) break;
        prev_ns = ns;
        pdf_bsdf = max(dot(ns, dir), 0.0) / 3.14159265358979;
        origin = offset_ray(p, n);
    }
    g_offset_scale = caller_offset_scale;
    return radiance;
}

#endif
