// The key light's shadow map: the deformed mesh's depth seen along the key light (orthographic),
// then, per vertex, how much of the light reaches it.

// Light comes from common.wgsl.
@group(0) @binding(0) var<uniform> light: Light;

@vertex
fn vs_main(@location(0) position: vec4<f32>) -> @builtin(position) vec4<f32> {
    return light.view_proj * vec4<f32>(position.xyz, 1.0);
}

@group(0) @binding(1) var<storage, read> positions: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> normals: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> seen: array<f32>;
@group(0) @binding(4) var depth: texture_depth_2d;
@group(0) @binding(5) var compare: sampler_comparison;

// A 4 × 4 grid of bilinear comparisons a texel apart: a soft edge about five texels wide, the
// penumbra of a lamp of some size, and wider than the mesh's spacing, so looking it up per
// vertex loses nothing (per pixel it cost a quarter of a lavapipe frame). The lookup moves off
// the surface along the normal on the lamp's side, further as the light grazes it: a plane's
// depth changes by tan θ per texel across the taps, and an offset d along the normal clears it
// by d / cos θ, so d ≥ 3 sin θ texels keeps a plane from shadowing itself; a curved surface
// needs more (acne, and a dark band before the terminator).
@compute @workgroup_size(64)
fn cs_visibility(@builtin(global_invocation_id) id: vec3<u32>) {
    let v = id.x;
    if v >= arrayLength(&seen) {
        return;
    }
    let length_ = length(normals[v].xyz);
    let normal = select(vec3<f32>(0.0, 0.0, 1.0), normals[v].xyz / length_, length_ > 0.0);
    let cos_signed = dot(normal, light.direction.xyz);
    let n = select(-normal, normal, cos_signed >= 0.0);
    let cos_theta = min(abs(cos_signed), 1.0);
    let offset = light.params.x * (0.5 + 6.0 * sqrt(1.0 - cos_theta * cos_theta));
    let clip = light.view_proj * vec4<f32>(positions[v].xyz + n * offset, 1.0);
    let uv = vec2<f32>(0.5 + 0.5 * clip.x, 0.5 - 0.5 * clip.y);
    var sum = 0.0;
    for (var i = 0; i < 4; i++) {
        for (var j = 0; j < 4; j++) {
            let tap = vec2<f32>(f32(i) - 1.5, f32(j) - 1.5);
            sum += textureSampleCompareLevel(depth, compare, uv + light.params.y * tap, clip.z);
        }
    }
    seen[v] = sum / 16.0;
}
