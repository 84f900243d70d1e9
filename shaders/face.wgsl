// The face, lit in linear light (the target is sRGB): a hemisphere sky scaled by the baked
// ambient occlusion, a warm key (shadowed through its shadow map), a cool fill and a rim light,
// each with a wrapped diffuse term (light scattered under the skin softens and reddens the
// terminator) and a GGX specular lobe.

// Camera and Light come from common.wgsl.

struct Material {
    // x: opacity; y: alpha cutoff (0 = none); z: 1 when textured; w: pattern (0 plain, 1 lash
    // strands, 2 radial iris ramp).
    params: vec4<f32>,
}

@group(0) @binding(0) var<uniform> camera: Camera;
@group(1) @binding(0) var<uniform> material: Material;
@group(1) @binding(1) var base_color: texture_2d<f32>;
@group(1) @binding(2) var base_sampler: sampler;

// The key light (`shadow.wgsl` computes how much of it reaches each vertex).
@group(2) @binding(0) var<uniform> key_light: Light;

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) normal: vec3<f32>,
    // rgb: albedo; a: ambient occlusion (as deformed).
    @location(2) surface: vec4<f32>,
    // xy: uv; z: roughness; w: specular reflectance.
    @location(3) gloss: vec4<f32>,
    // How much of the key light reaches the vertex (through its shadow map).
    @location(4) key_seen: f32,
}

@vertex
fn vs_main(
    @location(0) position: vec4<f32>,
    @location(1) normal: vec4<f32>,
    @location(2) surface: vec4<f32>,
    @location(3) gloss: vec4<f32>,
    @location(4) key_seen: f32,
) -> VertexOut {
    var out: VertexOut;
    out.clip = camera.view_proj * vec4<f32>(position.xyz, 1.0);
    out.world = position.xyz;
    out.normal = normal.xyz;
    // The occlusion is the deformed position's w (`deform.wgsl`); the surface's own a is unused.
    out.surface = vec4<f32>(surface.rgb, position.w);
    out.gloss = gloss;
    out.key_seen = key_seen;
    return out;
}

const PI: f32 = 3.14159265;

fn wrap(n: vec3<f32>, l: vec3<f32>, w: f32) -> f32 {
    return max((dot(n, l) + w) / (1.0 + w), 0.0);
}

// GGX (Trowbridge–Reitz) with Smith–Schlick visibility and Schlick's Fresnel, times n·l.
fn ggx(n: vec3<f32>, v: vec3<f32>, l: vec3<f32>, roughness: f32, f0: f32) -> f32 {
    let h = normalize(v + l);
    let nl = max(dot(n, l), 0.0);
    let nv = max(dot(n, v), 1e-3);
    let nh = max(dot(n, h), 0.0);
    let a = max(roughness * roughness, 0.002);
    let a2 = a * a;
    let d = a2 / (PI * pow(nh * nh * (a2 - 1.0) + 1.0, 2.0));
    let k = a / 2.0;
    let vis = 1.0 / ((nl * (1.0 - k) + k) * (nv * (1.0 - k) + k));
    let f = f0 + (1.0 - f0) * pow(1.0 - max(dot(v, h), 0.0), 5.0);
    return d * vis * f * nl / 4.0;
}

// The skin's response to one light: wrapped diffuse with a reddened terminator, plus specular.
fn lit(n: vec3<f32>, v: vec3<f32>, l: vec3<f32>, albedo: vec3<f32>, roughness: f32, f0: f32) -> vec3<f32> {
    let soft = wrap(n, l, 0.35);
    let scatter = wrap(n, l, 0.9) - wrap(n, l, 0.0);
    return albedo * soft + albedo * vec3<f32>(0.30, 0.06, 0.03) * scatter + vec3<f32>(ggx(n, v, l, roughness, f0));
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> @location(0) vec4<f32> {
    var albedo = in.surface.rgb;
    var alpha = material.params.x;
    if material.params.z > 0.5 {
        let texel = textureSample(base_color, base_sampler, in.gloss.xy);
        albedo *= texel.rgb;
        alpha *= texel.a;
    }
    if material.params.w > 1.5 {
        // An iris: the ramp's colour at this fragment's radius in its plane (r = 0 … 2 across).
        let r = min(length(in.gloss.xy), 1.9);
        albedo = textureSample(base_color, base_sampler, vec2<f32>(0.5 * r, 0.5)).rgb;
    } else if material.params.w > 0.5 {
        // Lash strands thin out from the root to the tip.
        let tip = clamp(in.gloss.y, 0.0, 1.0);
        alpha *= (1.0 - tip) * (1.0 - tip);
    }
    if material.params.y > 0.0 && alpha < material.params.y {
        discard;
    }
    let ao = in.surface.a;
    let roughness = in.gloss.z;
    let f0 = in.gloss.w;
    let view = normalize(camera.eye.xyz - in.world);
    var n = normalize(in.normal);
    if !front {
        n = -n;
    }
    let key = key_light.direction.xyz;
    let fill = normalize(vec3<f32>(0.70, 0.05, 0.55));
    let rim = normalize(vec3<f32>(0.25, 0.45, -0.85));
    // Sky above, warm bounce below; occluded where the surface sees little of either.
    let sky = mix(vec3<f32>(0.16, 0.12, 0.11), vec3<f32>(0.30, 0.32, 0.38), 0.5 + 0.5 * n.y);
    // Direct light reaches into cavities less than the eye does. On open skin occlusion darkens it
    // softly (to a quarter at most); deep in a cavity (ao below 0.1) a light is seen about as often
    // as the sky is, so the tongue and the molars are not lit through the lips.
    let shadow = mix(ao, mix(0.25, 1.0, ao), smoothstep(0.1, 0.4, ao));
    // Light bounced inside a cavity takes the colour of its walls: the multi-bounce fit of
    // Jimenez et al. (2016) lifts occlusion toward the surface's own albedo, so teeth in the
    // mouth's shadow stay ivory rather than the sky's grey.
    let a = 2.0404 * albedo - 0.3324;
    let b = -4.7951 * albedo + 0.6417;
    let c = 2.7552 * albedo + 0.6903;
    let bounced = max(vec3<f32>(ao), ((a * ao + b) * ao + c) * ao);
    var color = albedo * sky * bounced;
    // Where open skin turns from the key, its wrapped diffuse already fades the light out, and the
    // map (the surface shadowing itself) would cut that soft terminator to a hard line: there it
    // yields, but not in cavities (low occlusion), where the walls facing away are truly shaded.
    let terminator = (1.0 - smoothstep(0.0, 0.3, dot(n, key))) * smoothstep(0.6, 0.85, ao);
    let seen = max(in.key_seen, terminator);
    // Light entering the lit skin beside a shadow travels under its edge, red farthest: the
    // penumbra warms (green and blue fall off first), so a shadow on skin is not grey.
    let key_seen = shadow * pow(vec3<f32>(seen), vec3<f32>(0.6, 1.0, 1.15));
    color += vec3<f32>(1.00, 0.94, 0.86) * 1.05 * key_seen * lit(n, view, key, albedo, roughness, f0);
    color += vec3<f32>(0.50, 0.58, 0.72) * 0.35 * shadow * lit(n, view, fill, albedo, roughness, f0);
    // The rim light catches only the last few degrees before the silhouette (a high power of the
    // grazing term, no wrap): broader, it drew a bright line down every fold that turns from the
    // camera. It has no shadow map, so it reaches only skin that sees nearly all the sky (baked
    // occlusion 0.85 to 1): the crown's outline, not the jaw's back edge over the neck, which
    // the ear, the skull and the neck half hide and where it drew a thin grey line.
    let rim_amount = pow(1.0 - max(dot(n, view), 0.0), 6.0) * max(dot(n, rim) + 0.2, 0.0);
    color += vec3<f32>(0.45, 0.43, 0.42) * rim_amount * smoothstep(0.85, 1.0, ao);
    return vec4<f32>(color, alpha);
}
