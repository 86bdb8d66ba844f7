// The closest point of a 2D triangle to a point, as barycentrics: os-uv's texel → surface point.
#ifndef SHADEL_CLOSEST_POINT_GLSL
#define SHADEL_CLOSEST_POINT_GLSL

// Barycentrics (b1, b2) of the point of triangle (a, b, c) nearest to p (Ericson). Twin:
// `uv_atlas::closest_barycentric`.
vec2 uv_closest_barycentric(vec2 a, vec2 b, vec2 c, vec2 p) {
    vec2 ab = b - a, ac = c - a, ap = p - a;
    float d1 = dot(ab, ap), d2 = dot(ac, ap);
    if (d1 <= 0.0 && d2 <= 0.0) return vec2(0.0);
    vec2 bp = p - b;
    float d3 = dot(ab, bp), d4 = dot(ac, bp);
    if (d3 >= 0.0 && d4 <= d3) return vec2(1.0, 0.0);
    float vc = d1 * d4 - d3 * d2;
    if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
        float v = d1 / (d1 - d3);
        return (isnan(v) || isinf(v)) ? vec2(0.0) : vec2(v, 0.0);
    }
    vec2 cp = p - c;
    float d5 = dot(ab, cp), d6 = dot(ac, cp);
    if (d6 >= 0.0 && d5 <= d6) return vec2(0.0, 1.0);
    float vb = d5 * d2 - d1 * d6;
    if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
        float w = d2 / (d2 - d6);
        return (isnan(w) || isinf(w)) ? vec2(0.0) : vec2(0.0, w);
    }
    float va = d3 * d6 - d5 * d4;
    if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0) {
        float w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (isnan(w) || isinf(w)) ? vec2(0.0) : vec2(1.0 - w, w);
    }
    float denom = va + vb + vc;
    if (!(denom > 0.0) || isinf(denom)) return vec2(0.0);
    return vec2(vb, vc) / denom;
}

#endif
