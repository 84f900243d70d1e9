// Overlays drawn over the face: markers as round dots of a fixed pixel size, and line segments
// (the ±kσ displacement vectors). Both are lifted toward the eye so the skin does not hide them.

// Camera comes from common.wgsl.
@group(0) @binding(0) var<uniform> camera: Camera;

fn lifted(p: vec3<f32>) -> vec4<f32> {
    let toward = normalize(camera.eye.xyz - p);
    return camera.view_proj * vec4<f32>(p + toward * camera.viewport.w, 1.0);
}

struct DotOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) offset: vec2<f32>,
    @location(1) color: vec4<f32>,
}

// One instance per marker, six vertices (two triangles) per instance.
@vertex
fn vs_dot(@builtin(vertex_index) corner: u32, @location(0) center: vec4<f32>, @location(1) color: vec4<f32>) -> DotOut {
    var quad = array<vec2<f32>, 6>(
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, -1.0), vec2<f32>(1.0, 1.0),
        vec2<f32>(-1.0, -1.0), vec2<f32>(1.0, 1.0), vec2<f32>(-1.0, 1.0),
    );
    let q = quad[corner];
    var clip = lifted(center.xyz);
    clip += vec4<f32>(q * camera.viewport.z / camera.viewport.xy * clip.w, 0.0, 0.0);
    var out: DotOut;
    out.clip = clip;
    out.offset = q;
    out.color = color;
    return out;
}

@fragment
fn fs_dot(in: DotOut) -> @location(0) vec4<f32> {
    let r = length(in.offset);
    if r > 1.0 {
        discard;
    }
    // A dark ring around a bright centre reads on skin of any shade.
    let ring = smoothstep(0.62, 0.78, r);
    return vec4<f32>(mix(in.color.rgb, vec3<f32>(0.05), ring), 1.0);
}

struct LineOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) color: vec4<f32>,
}

@vertex
fn vs_line(@location(0) position: vec4<f32>, @location(1) color: vec4<f32>) -> LineOut {
    var out: LineOut;
    out.clip = lifted(position.xyz);
    out.color = color;
    return out;
}

@fragment
fn fs_line(in: LineOut) -> @location(0) vec4<f32> {
    return in.color;
}
