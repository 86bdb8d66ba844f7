// Primary-ray rule shared with the CPU twin (`shadel_scene::camera::CameraFrame::ray_dir`).
#ifndef SHADEL_CAMERA_GLSL
#define SHADEL_CAMERA_GLSL

// Mirrors `shadel_engine::visibility::GpuCameraFrame` (std430 / push-constant layout).
struct CameraFrame {
    vec4 origin;       // xyz
    vec4 forward;      // xyz
    vec4 right;        // xyz, scaled by tan(fov/2)·aspect
    vec4 up;           // xyz, scaled by tan(fov/2)
    uvec2 size;        // width, height
    vec2 jitter;       // sub-pixel offset in [-0.5, 0.5)²
};

vec3 primary_ray_dir(CameraFrame cam, uvec2 pixel) {
    float sx = 2.0 * (float(pixel.x) + 0.5 + cam.jitter.x) / float(cam.size.x) - 1.0;
    float sy = 1.0 - 2.0 * (float(pixel.y) + 0.5 + cam.jitter.y) / float(cam.size.y);
    return normalize(cam.forward.xyz + sx * cam.right.xyz + sy * cam.up.xyz);
}

#endif
