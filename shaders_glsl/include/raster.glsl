// Rasterized primary visibility (`raster_visibility.vert` / `.frag`, `shadel_engine::raster`): each
// pixel keeps its nearest fragment as one 64-bit word, (1/w) << 32 | draw triangle, where the
// draw's triangles are every instance's in instance order (`InstanceInfo::draw_offset`). Needs
// objects.glsl (or, with RASTER_PURE, only an `instances` buffer: the test kernel's twins).
#ifndef SHADEL_RASTER_GLSL
#define SHADEL_RASTER_GLSL

// Words before the listed triangles in `raster_list`: the draw's VkDrawIndirectCommand.
const uint RASTER_LIST_HEADER = 4u;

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

// Triangles the draw leaves to `raster_small.comp` (`shadel_engine::raster`, "Small triangles"):
// the framebuffer position of a camera-relative point `d` (pixel centres at k + 0.5, x right, y
// down, the jitter taken out as the vertex stage does) and its distance w along the view axis
// (twin: `raster::screen_point`).
vec3 raster_screen(vec3 d, vec3 f, vec3 r, vec3 u, vec2 size, vec2 jitter) {
    float w = dot(d, f) / dot(f, f);
    vec2 s = vec2(dot(d, r) / dot(r, r), -dot(d, u) / dot(u, u)) / w;
    return vec3((s + 1.0) * 0.5 * size - jitter, w);
}

// Twice the signed area of a screen triangle, positive where it turns clockwise on screen (y
// down), the faces Vulkan's counter-clockwise front face calls back faces.
float raster_area(vec2 a, vec2 b, vec2 c) {
    return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x);
}

// Edge function of (a, b) at p, evaluated from the lesser endpoint so that a shared edge gives
// exactly opposite values to its two triangles: a pixel centre on it is never missed by both.
float raster_edge(vec2 a, vec2 b, vec2 p) {
    bool swap_ = a.x > b.x || (a.x == b.x && a.y > b.y);
    vec2 lo = swap_ ? b : a, hi = swap_ ? a : b;
    float e = (hi.x - lo.x) * (p.y - lo.y) - (hi.y - lo.y) * (p.x - lo.x);
    return swap_ ? -e : e;
}

// How screen triangle (a, b, c), of signed double area `area` (non-zero), covers pixel centre p:
// RASTER_INSIDE where every edge function is ≥ 0, RASTER_NEAR_EDGE where it is not but p is
// inside with each edge moved out by 1/64 pixel (L1 length; more than the draw's 1/256-pixel
// vertex snapping can move an edge, so that a pixel centre on an edge this pass shares with a
// drawn triangle is never missed by both), else RASTER_OUTSIDE. `l`: p's barycentric weights of
// a, b, c, clamped to the triangle (twin: `raster::covers`).
const uint RASTER_OUTSIDE = 0u;
const uint RASTER_NEAR_EDGE = 1u;
const uint RASTER_INSIDE = 2u;
uint raster_covers(vec2 a, vec2 b, vec2 c, float area, vec2 p, out vec3 l) {
    float sgn = area > 0.0 ? 1.0 : -1.0;
    vec3 e = vec3(raster_edge(b, c, p), raster_edge(c, a, p), raster_edge(a, b, p)) * sgn;
    vec2 bc = abs(c - b), ca = abs(a - c), ab = abs(b - a);
    vec3 slack = vec3(bc.x + bc.y, ca.x + ca.y, ab.x + ab.y) * (-1.0 / 64.0);
    l = max(e, vec3(0.0));
    l /= max(l.x + l.y + l.z, 1e-30);
    if (all(greaterThanEqual(e, vec3(0.0)))) return RASTER_INSIDE;
    return all(greaterThanEqual(e, slack)) ? RASTER_NEAR_EDGE : RASTER_OUTSIDE;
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
// nothing covers it, and `raster_corners`, three uvec4 per draw triangle that `raster small`
// wrote for every triangle that can keep a pixel: each corner's bits, then the instance and the
// triangle id, raster::RasterVisibility); else from one ray query (counted in g_rays).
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
    uvec4 c0 = raster_corners[3u * g], c1 = raster_corners[3u * g + 1u], c2 = raster_corners[3u * g + 2u];
    inst = c0.w;
    tri = c1.w;
    corner = vec3[3](uintBitsToFloat(c0.xyz), uintBitsToFloat(c1.xyz), uintBitsToFloat(c2.xyz));
    raster_resolve(corner[0], corner[1], corner[2], o, dir, bary, t);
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
    for (uint k = 0u; k < 3u; ++k) corner[k] = raster_corner(inst, tri, k);
#endif
    return true;
}
#endif

#endif
