// Copies an image into a region of a render target texel for texel (no filtering, no colour
// conversion): how the window shows the offscreen face. The viewport is the region; `origin` is
// its top-left corner in target pixels, since fragment positions count from the target's corner.

struct Params {
    origin: vec4<f32>,
}

@group(0) @binding(0) var source: texture_2d<f32>;
@group(0) @binding(1) var<uniform> params: Params;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    return fullscreen_vertex(i);
}

@fragment
fn fs_main(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    let last = vec2<i32>(textureDimensions(source)) - vec2<i32>(1, 1);
    let texel = clamp(vec2<i32>(floor(position.xy - params.origin.xy)), vec2<i32>(0, 0), last);
    return textureLoad(source, texel, 0);
}
