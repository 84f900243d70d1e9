// The face: lit skin with a soft wrap-around key light, a cool fill, a rim light and a faint
// sheen, so the surface's shape reads without texture.

struct Camera {
    view_proj: mat4x4<f32>,
    eye: vec4<f32>,
    // x, y: target size in pixels; z: marker size in pixels; w: overlay lift toward the eye.
    viewport: vec4<f32>,
}

@group(0) @binding(0) var<uniform> camera: Camera;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) albedo: vec3<f32>,
}

@vertex
fn vs_main(@location(0) position: vec4<f32>, @location(1) normal: vec4<f32>, @location(2) albedo: vec4<f32>) -> VertexOut {
    var out: VertexOut;
    out.clip = camera.view_proj * vec4<f32>(position.xyz, 1.0);
    out.world = position.xyz;
    out.normal = normal.xyz;
    out.albedo = albedo.rgb;
    return out;
}

fn wrap(n: vec3<f32>, l: vec3<f32>, w: f32) -> f32 {
    return max((dot(n, l) + w) / (1.0 + w), 0.0);
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    let view = normalize(camera.eye.xyz - in.world);
    var n = normalize(in.normal);
    if !front {
        n = -n;
    }
    let key = normalize(vec3<f32>(-0.45, 0.55, 0.70));
    let fill = normalize(vec3<f32>(0.70, 0.05, 0.55));
    let rim = normalize(vec3<f32>(0.20, 0.40, -0.90));
    let sky = mix(vec3<f32>(0.22, 0.18, 0.17), vec3<f32>(0.34, 0.36, 0.42), 0.5 + 0.5 * n.y);
    var light = sky;
    light += vec3<f32>(1.00, 0.95, 0.88) * 0.95 * wrap(n, key, 0.35);
    light += vec3<f32>(0.55, 0.62, 0.75) * 0.35 * wrap(n, fill, 0.2);
    // Light scattered under the skin reddens the terminator a little.
    let scatter = wrap(n, key, 0.9) - wrap(n, key, 0.0);
    var color = in.albedo * light + in.albedo * vec3<f32>(0.35, 0.08, 0.04) * scatter;
    let rim_amount = pow(1.0 - max(dot(n, view), 0.0), 3.0) * max(dot(n, rim) + 0.6, 0.0);
    color += vec3<f32>(0.30, 0.28, 0.27) * rim_amount;
    let h = normalize(key + view);
    color += vec3<f32>(0.10) * pow(max(dot(n, h), 0.0), 40.0);
    return vec4<f32>(color, 1.0);
}
