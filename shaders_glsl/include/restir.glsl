// ReSTIR GI steps shared by os-htex (receivers are texels) and ss-restir (receivers are pixels):
// the initial path sample, the temporal candidate, the spatial candidates with their
// reconnection Jacobian and visibility, and the bias-corrected irradiance estimate. Needs
// reservoir.glsl, path.glsl and sampling.glsl. Twin: `shadel_engine::object_space::restir`.
#ifndef SHADEL_RESTIR_GLSL
#define SHADEL_RESTIR_GLSL

const uint RESTIR_MAX_NEIGHBOURS = 8u;
// How far (in scene diagonals) a GI sample on the sky is put: far enough that every receiver
// sees it in one direction (1e-4 of a diagonal apart), near enough for f32.
const float SKY_SAMPLE_DISTANCE = 1e4;

// The initial candidate of receiver p (geometric normal ng, shading normal n): one path of
// `bounces` − 1 further bounces, cosine-sampled around n (none where the direction falls below
// the geometric surface); its source pdf is cos/π. The path moves g_obj: the caller restores it.
void restir_initial(inout Reservoir res, inout float w_sum, vec3 p, vec3 ng, vec3 n, uint bounces, inout uint seed) {
    float u1 = rng_next(seed), u2 = rng_next(seed);
    vec3 dir = cosine_hemisphere(n, u1, u2);
    PathVertex first;
    first.hit = false;
    first.position = vec3(0.0);
    first.normal = vec3(0.0, 1.0, 0.0);
    vec3 lo = vec3(0.0);
    if (dot(dir, ng) > 0.0) {
        lo = trace_path(offset_ray(p, ng), dir, bounces == BOUNCES_UNBOUNDED ? bounces : bounces - 1u, false, seed, first);
        if (!first.hit) {
            // The candidate left the scene: a sample on the sky (a map's, shared with the
            // receiver's NEE), as a point far along dir facing back — a direction, to every
            // receiver that reuses it (its reconnection Jacobian is 1 and its visibility a ray
            // out of the scene).
            vec3 sky = sky_escape(pc.light_count, dir, n, max(dot(n, dir), 0.0) / 3.14159265358979, pc.samples);
            if (max(sky.x, max(sky.y, sky.z)) > 0.0) {
                first.hit = true;
                first.position = p + dir * (SKY_SAMPLE_DISTANCE * pc.offset_scale);
                first.normal = -dir;
                lo = sky;
            }
        }
    }
    Reservoir c = reservoir_empty();
    c.position = first.position;
    c.normal = first.normal;
    c.radiance = lo;
    float cos_d = dot(n, dir);
    float w0 = first.hit && cos_d > 0.0 ? reservoir_target(p, n, c.position, c.normal, lo) / (cos_d / 3.14159265358979) : 0.0;
    reservoir_add(res, w_sum, c, w0, 1.0, rng_next(seed));
}

// Last frame's reservoir as a candidate, M capped at m_cap in total; `reconnect` is the
// Jacobian when it was made for another receiver point (1 for the same one).
void restir_temporal(inout Reservoir res, inout float w_sum, Reservoir prev, float reconnect, vec3 p, vec3 n, uint m_cap, inout uint seed) {
    float mp = min(prev.m, float(m_cap) - res.m);
    float w = reservoir_target(p, n, prev.position, prev.normal, prev.radiance) * prev.w * mp * reconnect;
    reservoir_add(res, w_sum, prev, w, mp, rng_next(seed));
}

// W of the streamed reservoir (1/M normalization).
void restir_finish(inout Reservoir res, float w_sum, vec3 p, vec3 n) {
    float target = reservoir_target(p, n, res.position, res.normal, res.radiance);
    res.w = target > 1e-20 ? w_sum / (res.m * target) : 0.0;
}

// Spatial reuse in progress: the combined reservoir and the receivers that contributed (for the
// basic normalization).
struct SpatialReuse {
    Reservoir r;
    float w_sum;
    uint used;
    uint chosen; // the candidate whose sample the reservoir holds (0: the texel's own)
    vec3 rq[RESTIR_MAX_NEIGHBOURS + 1u];
    vec3 rn[RESTIR_MAX_NEIGHBOURS + 1u];
    float rm[RESTIR_MAX_NEIGHBOURS + 1u];
};

void spatial_begin(out SpatialReuse s, vec3 p, vec3 n, Reservoir own, inout uint seed) {
    s.r = reservoir_empty();
    s.w_sum = 0.0;
    reservoir_add(s.r, s.w_sum, own, reservoir_target(p, n, own.position, own.normal, own.radiance) * own.w * own.m, own.m, rng_next(seed));
    s.rq[0] = p;
    s.rn[0] = n;
    s.rm[0] = own.m;
    s.used = 1u;
    s.chosen = 0u;
}

// Neighbour reservoir q, made for receiver (qp, qn), reconnected to receiver (p, n): rejected
// (false) when the Jacobian leaves [0.1, 10]; its target is 0 when (p, n) does not see the sample.
bool spatial_add(inout SpatialReuse s, vec3 p, vec3 n, Reservoir q, vec3 qp, vec3 qn, inout uint seed) {
    float jac = reconnection_jacobian(qp, p, q.position, q.normal);
    if (jac < 0.1 || jac > 10.0) return false;
    float target = reservoir_target(p, n, q.position, q.normal, q.radiance);
    if (target > 0.0) {
        vec3 o = offset_ray(p, n);
        vec3 d = q.position - o;
        float dl = length(d);
        if (occluded(o, d / dl, dl * (1.0 - 1e-3))) target = 0.0;
    }
    if (reservoir_add(s.r, s.w_sum, q, target * q.w * q.m * jac, q.m, rng_next(seed))) s.chosen = s.used;
    s.rq[s.used] = qp;
    s.rn[s.used] = qn;
    s.rm[s.used] = q.m;
    s.used += 1u;
    return true;
}

// The irradiance the combined reservoir estimates at (p, n). `basic` divides by the M of the
// candidates whose receiver could have produced the chosen sample (it must see it), `none` by
// the total M. The chosen sample is the chosen candidate's own, which its receiver saw when it
// was made: its visibility is traced again only with `retrace_chosen`.
vec3 spatial_irradiance(SpatialReuse s, vec3 p, vec3 n, bool basic, bool retrace_chosen) {
    Reservoir r = s.r;
    float target = reservoir_target(p, n, r.position, r.normal, r.radiance);
    float z = r.m;
    if (basic) {
        z = 0.0;
        for (uint i = 0u; i < s.used; ++i) {
            if (reservoir_target(s.rq[i], s.rn[i], r.position, r.normal, r.radiance) <= 0.0) continue;
            if (i > 0u && (i != s.chosen || retrace_chosen)) {
                vec3 o = offset_ray(s.rq[i], s.rn[i]);
                vec3 dd = r.position - o;
                float dl = length(dd);
                if (occluded(o, dd / dl, dl * (1.0 - 1e-3))) continue;
            }
            z += s.rm[i];
        }
    }
    float w = (target > 1e-20 && z > 0.0) ? s.w_sum / (z * target) : 0.0;
    vec3 d = r.position - p;
    float cos_r = max(dot(n, normalize(d)), 0.0);
    return r.radiance * cos_r * w;
}

#endif
