// Pass 1: p'[v] = p[v] + Σ_k f_k B[v][k], the occlusion (w) deformed with the position: it
// follows how far the lips are apart, which is linear in the factors too.

struct Params {
    vertex_count: u32,
    factor_count: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
// xyz: position; w: occlusion.
@group(0) @binding(1) var<storage, read> rest: array<vec4<f32>>;
// basis[v * factor_count + k]: displacement of vertex v per σ of factor k (xyz), and the change of
// its occlusion (w).
@group(0) @binding(2) var<storage, read> basis: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> deformed: array<vec4<f32>>;
// The factor values in σ units, factor_count of them.
@group(0) @binding(4) var<storage, read> values: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let v = id.x;
    if v >= params.vertex_count {
        return;
    }
    var p = rest[v];
    let first = v * params.factor_count;
    for (var k = 0u; k < params.factor_count; k++) {
        p += values[k] * basis[first + k];
    }
    deformed[v] = vec4<f32>(p.xyz, clamp(p.w, 0.0, 1.0));
}
