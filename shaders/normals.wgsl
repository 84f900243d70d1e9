// Pass 2: vertex normals of the deformed surface, gathered over each vertex's incident triangles
// (area-weighted face normals; WGSL has no float atomics to scatter with).

struct Params {
    vertex_count: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> params: Params;
@group(0) @binding(1) var<storage, read> positions: array<vec4<f32>>;
// Triangle corners, three per triangle.
@group(0) @binding(2) var<storage, read> corners: array<u32>;
// incident[offsets[v] .. offsets[v + 1]] are the triangles around vertex v.
@group(0) @binding(3) var<storage, read> offsets: array<u32>;
@group(0) @binding(4) var<storage, read> incident: array<u32>;
@group(0) @binding(5) var<storage, read_write> normals: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) id: vec3<u32>) {
    let v = id.x;
    if v >= params.vertex_count {
        return;
    }
    var n = vec3<f32>(0.0);
    for (var i = offsets[v]; i < offsets[v + 1u]; i++) {
        let t = incident[i] * 3u;
        let a = positions[corners[t]].xyz;
        let b = positions[corners[t + 1u]].xyz;
        let c = positions[corners[t + 2u]].xyz;
        n += cross(b - a, c - a);
    }
    let len = length(n);
    normals[v] = select(vec4<f32>(0.0, 0.0, 1.0, 0.0), vec4<f32>(n / len, 0.0), len > 0.0);
}
