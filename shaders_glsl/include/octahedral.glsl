// Unit vectors in 32 bits: the octahedral map in two 16-bit snorms. Reservoir normals, vertex
// and corner shading normals. Twin: `shadel_engine::shading::octahedral`.
#ifndef SHADEL_OCTAHEDRAL_GLSL
#define SHADEL_OCTAHEDRAL_GLSL

vec2 oct_wrap(vec2 v) { return (1.0 - abs(v.yx)) * vec2(v.x >= 0.0 ? 1.0 : -1.0, v.y >= 0.0 ? 1.0 : -1.0); }
uint oct_encode(vec3 n) {
    n /= (abs(n.x) + abs(n.y) + abs(n.z) + 1e-30);
    vec2 e = n.z >= 0.0 ? n.xy : oct_wrap(n.xy);
    return packSnorm2x16(e);
}
vec3 oct_decode(uint u) {
    vec2 e = unpackSnorm2x16(u);
    vec3 n = vec3(e, 1.0 - abs(e.x) - abs(e.y));
    if (n.z < 0.0) n.xy = oct_wrap(n.xy);
    return normalize(n);
}

#endif
