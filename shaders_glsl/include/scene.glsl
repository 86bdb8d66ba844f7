// Scene tables shared by every pass that traces rays.
#ifndef SHADEL_SCENE_GLSL
#define SHADEL_SCENE_GLSL

// Mirrors `shadel_engine::accel::GpuInstanceInfo`.
struct InstanceInfo {
    uint perm_offset;     // offset of this instance's mesh in the triangle permutation
    uint mesh;
    uint triangle_count;  // triangles the raster draws of it: its mesh's, 0 while hidden
    uint draw_offset;     // its first triangle in the raster draw (raster.glsl)
};

// Mirrors `shadel_engine::visibility::VisHit`. instance == NO_HIT marks a miss.
struct VisHit {
    uint instance;
    uint triangle;        // the mesh's own triangle id
    float b1;             // barycentric weight of the triangle's second vertex
    float b2;             // ... and of its third
    float t;              // hit distance along the unit-length ray
    float lod;            // Htex mip level of the pixel footprint (prez; 0 from visibility)
};

const uint NO_HIT = 0xffffffffu;

#endif
