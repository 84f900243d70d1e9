// Pass 1: p'[v] = p[v] + Σ_k f_k B[v][k], the occlusion (w) deformed with the position: it
// follows how far the lips are apart, which is linear in the factors too. Then the lower lip is
// drawn onto the upper incisors as far as the labiodental contact says. Then the vertex is
// carried: an eyeball's vertex turns with its eye, a lid's turns about its eye's lateral axis as
// the lid closes and follows the eye's pitch, and everything turns with the head as far as the
// neck lets it.

struct Params {
    vertex_count: u32,
    factor_count: u32,
    _pad0: u32,
    _pad1: u32,
}

// eye: 0 none; 1, 2 the eyeball of slot 0, 1; with 0x100 set, a lid of that eye. lid: radians it
// turns down at a full blink; follow: radians per radian of the eye's pitch; head: how far it
// follows the head (1 above the neck, 0 at the shoulders).
struct Carry {
    eye: u32,
    lid: f32,
    follow: f32,
    head: f32,
}

struct Pose {
    head: mat4x4<f32>,
    eyes: array<mat4x4<f32>, 2>,
    // xyz: each eye's centre; w: the radius its lids keep clear of.
    centres: array<vec4<f32>, 2>,
    // x: each eye's closure (0 … 1); y: its pitch (radians, up positive); z: how far its cornea
    // stands out of that radius; w: the cosine of the cornea's angular radius.
    lids: array<vec4<f32>, 2>,
    // xyz: the way each eye looks.
    forwards: array<vec4<f32>, 2>,
    // x: the labiodental contact (0 … 1).
    contact: vec4<f32>,
}

// The labiodental contact of a vertex: it moves by contact · reach · (goal of its anchor − where
// the factors moved the anchor), so the anchor (a lower lip's edge vertex) lands on its goal; an
// upper lip's vertex (lift 1) only rises, as far as its anchor is below its goal's height; a front
// tooth (lift 2) is not moved, its occlusion goes to goal.x (as with the mouth open).
struct Tuck {
    goal: vec3<f32>,
    reach: f32,
    anchor: u32,
    lift: u32,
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
@group(0) @binding(5) var<storage, read> carry: array<Carry>;
@group(0) @binding(6) var<uniform> pose: Pose;
@group(0) @binding(7) var<storage, read> tucks: array<Tuck>;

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
    let tuck = tucks[v];
    if tuck.lift == 2u {
        p.w = mix(p.w, tuck.goal.x, pose.contact.x);
    } else if tuck.reach > 0.0 && pose.contact.x > 0.0 {
        let a = tuck.anchor;
        var moved = vec3<f32>(0.0);
        for (var k = 0u; k < params.factor_count; k++) {
            moved += values[k] * basis[a * params.factor_count + k].xyz;
        }
        var shift = tucks[a].goal - moved;
        if tuck.lift == 1u {
            shift = vec3<f32>(0.0, max(shift.y, 0.0), 0.0);
        }
        p = vec4<f32>(p.xyz + pose.contact.x * tuck.reach * shift, p.w);
    }
    let c = carry[v];
    var q = p.xyz;
    let slot = c.eye & 0xffu;
    if slot == 1u || slot == 2u {
        let i = slot - 1u;
        if (c.eye & 0x100u) != 0u {
            let eye = pose.lids[i];
            let a = eye.x * c.lid + eye.y * c.follow;
            let d = q - pose.centres[i].xyz;
            let s = sin(a);
            let co = cos(a);
            var turned = vec3<f32>(d.x, d.y * co - d.z * s, d.y * s + d.z * co);
            // A lid passing over the cornea rides over it.
            let r = length(turned);
            let facing = dot(turned, pose.forwards[i].xyz) / max(r, 1e-6);
            let clear = pose.centres[i].w + eye.z * sqrt(smoothstep(eye.w, 1.0, facing));
            if r < clear && r > 0.0 {
                turned *= clear / r;
            }
            q = pose.centres[i].xyz + turned;
        } else {
            q = (pose.eyes[i] * vec4<f32>(q, 1.0)).xyz;
        }
    }
    q = mix(q, (pose.head * vec4<f32>(q, 1.0)).xyz, c.head);
    deformed[v] = vec4<f32>(q, clamp(p.w, 0.0, 1.0));
}
