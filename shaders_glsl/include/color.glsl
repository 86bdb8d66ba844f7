// Colour helpers shared by light sampling and the reservoirs (Rust: shading::lights::luminance).
#ifndef SHADEL_COLOR_GLSL
#define SHADEL_COLOR_GLSL

// Rec. 709 luminance.
float luminance(vec3 c) { return dot(c, vec3(0.2126, 0.7152, 0.0722)); }

#endif
