// Rasterized primary visibility (`raster_visibility.vert` / `.frag`, engine/src/raster.rs): each
// pixel keeps its nearest fragment as one 64-bit word, (1/w) << 32 | draw triangle, where the
// draw's triangles are every instance's in instance order (`InstanceInfo::draw_offset`). Needs
// objects.glsl (or, with RASTER_PURE, only an `instances` buffer: the test kernel's twins).
#ifndef SHADEL_RASTER_GLSL
#define SHADEL_RASTER_GLSL

// The instance whose run of the draw holds draw triangle `g`: the last one starting at or before
// it (twin: `raster::instance_of`).
uint raster_instance(uint g) {
    uint lo = 0u, hi = uint(instances.length());
    while (hi - lo > 1u) {
        uint mid = (lo + hi) / 2u;
        if (instances[mid].draw_offset <= g) lo = mid; else hi = mid;
    }
    return lo;
}

// The hit a ray query would report for the ray o + t·dir (dir unit length) on the triangle the
// raster kept: barycentrics of the second and third corner, clamped into the triangle (the
// raster's edge rule and the ray's can pick different neighbours at a shared edge), and the
// distance to the triangle's plane (twin: `raster::resolve_hit`).
void raster_resolve(vec3 a, vec3 b, vec3 c, vec3 o, vec3 dir, out vec2 bary, out float t) {
    vec3 e1 = b - a, e2 = c - a, s = o - a;
    vec3 p = cross(dir, e2), q = cross(s, e1);
    float inv = 1.0 / dot(e1, p);
    vec2 uv = vec2(dot(s, p), dot(dir, q)) * inv;
    t = dot(e2, q) * inv;
    if (any(isnan(uv)) || any(isinf(uv)) || isnan(t) || isinf(t)) {
        // Seen exactly edge-on: its centroid.
        uv = vec2(1.0 / 3.0);
        t = length((a + b + c) / 3.0 - o);
    }
    uv = max(uv, vec2(0.0));
    float sum = uv.x + uv.y;
    bary = sum > 1.0 ? uv / sum : uv;
}

#ifndef RASTER_PURE
// World-space corner k of an instance's triangle.
vec3 raster_corner(uint inst, uint tri, uint k) {
    uint v = render_indices[3u * (objects[inst].tri_offset + tri) + k];
    return (objects[inst].to_world * vec4(render_positions[objects[inst].rvertex_offset + v].xyz, 1.0)).xyz;
}

// The pixel's primary hit, with its instance, the mesh's own triangle id, barycentrics, hit
// distance and the triangle's world-space corners; false on a miss. RASTER_PRIMARY: from the
// rasterized visibility (the including shader declares `raster_hits`, uint64_t per pixel, 0:
// nothing covers it); else from one ray query (counted in g_rays).
bool primary_hit(uvec2 pixel, vec3 o, vec3 dir, out uint inst, out uint tri, out vec2 bary, out float t, out vec3 corner[3]) {
    inst = NO_HIT;
    tri = NO_HIT;
    bary = vec2(0.0);
    t = -1.0;
    corner = vec3[3](vec3(0.0), vec3(0.0), vec3(0.0));
#ifdef RASTER_PRIMARY
    uint64_t key = raster_hits[pixel.y * pc.cam.size.x + pixel.x];
    if (key == 0ul) return false;
    uint g = uint(key & 0xfffffffful);
    inst = raster_instance(g);
    tri = g - instances[inst].draw_offset;
#else
    g_rays += 1u;
    rayQueryEXT rq;
    rayQueryInitializeEXT(rq, tlas, gl_RayFlagsOpaqueEXT, 0xff, o, 0.0, dir, 1e30);
    while (rayQueryProceedEXT(rq)) {}
    if (rayQueryGetIntersectionTypeEXT(rq, true) != gl_RayQueryCommittedIntersectionTriangleEXT) return false;
    inst = uint(rayQueryGetIntersectionInstanceCustomIndexEXT(rq, true));
    tri = triangle_perm[instances[inst].perm_offset + uint(rayQueryGetIntersectionPrimitiveIndexEXT(rq, true))];
    bary = rayQueryGetIntersectionBarycentricsEXT(rq, true);
    t = rayQueryGetIntersectionTEXT(rq, true);
#endif
    for (uint k = 0u; k < 3u; ++k) corner[k] = raster_corner(inst, tri, k);
#ifdef RASTER_PRIMARY
    raster_resolve(corner[0], corner[1], corner[2], o, dir, bary, t);
#endif
    return true;
}
#endif

#endif
