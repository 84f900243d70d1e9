// What several shaders share, prepended to each of them when it is loaded (`gpu::shader`): the
// camera and key light uniforms (their Rust mirrors are checked against these layouts by a test)
// and the full-screen triangle.

struct Camera {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    // x, y: target size in pixels; z: marker size in pixels; w: overlay lift toward the eye.
    viewport: vec4<f32>,
}

// The key light: `shadow.wgsl` renders its shadow map and computes how much of it reaches each
// vertex; `face.wgsl` lights with it.
struct Light {
    view_proj: mat4x4<f32>,
    // xyz: toward the light, unit length.
    direction: vec4<f32>,
    // x: one texel in mesh units; y: one texel of the map (0 … 1).
    params: vec4<f32>,
}

// Vertex i of one triangle that covers the viewport: (-1, -1), (3, -1), (-1, 3).
fn fullscreen_vertex(i: u32) -> vec4<f32> {
    let corner = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    return vec4<f32>(corner * 2.0 - 1.0, 0.0, 1.0);
}
