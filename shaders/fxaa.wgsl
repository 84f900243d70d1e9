// A post-process anti-aliasing pass in the manner of FXAA (Lottes 2009): find the local edge's
// direction from the luma of the four diagonal neighbours, blend samples along it, and keep the
// wider blend only if its luma stays within the neighbourhood's range. It reads and writes the
// sRGB-encoded bytes (perceptual luma), so one sample per pixel gets smooth edges at a fraction
// of 4× MSAA's cost on a CPU rasteriser.

@group(0) @binding(0) var source: texture_2d<f32>;
@group(0) @binding(1) var bilinear: sampler;

const SPAN_MAX: f32 = 8.0;
const REDUCE_MUL: f32 = 0.125;
const REDUCE_MIN: f32 = 1.0 / 128.0;

@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    return fullscreen_vertex(i);
}

fn luma(c: vec4<f32>) -> f32 {
    return dot(c.rgb, vec3<f32>(0.299, 0.587, 0.114)) + c.a * 0.1;
}

fn at(uv: vec2<f32>) -> vec4<f32> {
    return textureSampleLevel(source, bilinear, uv, 0.0);
}

@fragment
fn fs_main(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    let texel = 1.0 / vec2<f32>(textureDimensions(source));
    let uv = position.xy * texel;
    let centre = at(uv);
    let nw = luma(at(uv + vec2<f32>(-1.0, -1.0) * texel));
    let ne = luma(at(uv + vec2<f32>(1.0, -1.0) * texel));
    let sw = luma(at(uv + vec2<f32>(-1.0, 1.0) * texel));
    let se = luma(at(uv + vec2<f32>(1.0, 1.0) * texel));
    let m = luma(centre);
    let lo = min(m, min(min(nw, ne), min(sw, se)));
    let hi = max(m, max(max(nw, ne), max(sw, se)));
    // The edge runs across the luma gradient.
    var dir = vec2<f32>(-((nw + ne) - (sw + se)), (nw + sw) - (ne + se));
    let reduce = max((nw + ne + sw + se) * 0.25 * REDUCE_MUL, REDUCE_MIN);
    let scale = 1.0 / (min(abs(dir.x), abs(dir.y)) + reduce);
    dir = clamp(dir * scale, vec2<f32>(-SPAN_MAX), vec2<f32>(SPAN_MAX)) * texel;
    let near = 0.5 * (at(uv + dir * (1.0 / 3.0 - 0.5)) + at(uv + dir * (2.0 / 3.0 - 0.5)));
    let wide = near * 0.5 + 0.25 * (at(uv - dir * 0.5) + at(uv + dir * 0.5));
    let l = luma(wide);
    if l < lo || l > hi {
        return near;
    }
    return wide;
}
