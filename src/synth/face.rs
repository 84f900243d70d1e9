//! The default face: a procedurally built mask of the synthetic speaker's face (mm, +y up, +z out
//! of the face), on the same surface the marker layout sits on, with a mouth slit that opens,
//! recessed eyes with eyeballs, teeth and a dark mouth cavity; and its binding to the layout.
//!
//! The skin is a height field over a fine grid cut to a face outline, so the features are sums of
//! smooth bumps placed where a face has them (brow, eye sockets, nose, cheekbones, lips, chin).

use crate::rig::{Binding, BoundMarker, JawBinding, Mesh, Part, Still, Units};

use super::layout::{self, MOUTH_HALF_WIDTH, MOUTH_Z, surface_depth};

/// Grid spacing of the skin (mm): fine across the mouth's band, coarse elsewhere. lavapipe's time
/// goes by the triangle, so detail is spent only where the lips need it.
const FINE: [f64; 2] = [0.8, 0.9];
const COARSE: [f64; 2] = [1.6, 1.8];
/// Half-widths of the fine bands: columns |x| < 32, rows within 14 mm of the slit.
const FINE_BAND: [f64; 2] = [32.0, 14.0];
/// Above this height the skin is skull-fixed (held still).
const FOREHEAD_Y: f64 = 56.0;
/// Half the lips' resting gap at the slit (mm).
const LIP_GAP: f64 = 0.25;
const EYE: [f64; 3] = [32.0, 40.0, 55.0];
const EYE_RADIUS: f64 = 11.5;

/// Grid lines from `from` to `to` (either direction): `fine` spacing between `band.0` and `band.1`,
/// `coarse` outside, each stretch evenly divided so the band's edges are lines.
fn grid_lines(from: f64, to: f64, band: (f64, f64), fine: f64, coarse: f64) -> Vec<f64> {
    let mut lines = vec![from];
    for (end, step) in [(band.0, coarse), (band.1, fine), (to, coarse)] {
        let start = *lines.last().expect("starts with `from`");
        let n = ((end - start).abs() / step).ceil().max(1.0) as usize;
        lines.extend((1..=n).map(|k| start + (end - start) * k as f64 / n as f64));
    }
    lines
}

fn bump(x: f64, y: f64, cx: f64, cy: f64, sx: f64, sy: f64) -> f64 {
    (-((x - cx) / sx).powi(2) / 2.0 - ((y - cy) / sy).powi(2) / 2.0).exp()
}

/// 0 below `a`, 1 above `b`, smooth in between.
fn smoothstep(a: f64, b: f64, t: f64) -> f64 {
    let s = ((t - a) / (b - a)).clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// How far the lips' bulge reaches at lateral position x (1 at the midline, 0 at the corners).
fn lip_taper(x: f64) -> f64 {
    (1.0 - (x / MOUTH_HALF_WIDTH).powi(2)).max(0.0)
}

/// Depth of the skin at (x, y).
fn skin_depth(x: f64, y: f64) -> f64 {
    let mut z = surface_depth(x, y);
    // The sides turn back like a head, the neck sits behind the chin.
    z -= 0.03 * (x.abs() - 58.0).max(0.0).powi(2);
    z -= 42.0 * smoothstep(-66.0, -84.0, y) * (1.0 - 0.3 * (x / 50.0).powi(2)).max(0.0);
    // Brow ridge, eye sockets, cheekbones.
    z += 4.0 * bump(x.abs(), y, 30.0, 53.0, 16.0, 4.5);
    z -= 13.0 * bump(x.abs(), y, EYE[0], EYE[1], 10.5, 7.5);
    z += 5.0 * bump(x.abs(), y, 46.0, 19.0, 11.0, 9.0);
    // Nose: a ridge from the bridge to the tip, and the wings.
    let ridge = smoothstep(48.0, 16.0, y) * (1.0 - smoothstep(16.0, 7.0, y));
    let width = 4.5 + 5.0 * smoothstep(45.0, 16.0, y);
    z += 22.0 * ridge * (-(x / width).powi(2) / 2.0).exp() + 3.0 * bump(x, y, 0.0, 40.0, 7.0, 9.0);
    z += 6.0 * bump(x.abs(), y, 12.0, 11.0, 4.5, 4.0);
    // Philtrum, lips (meeting in a crease at the slit), the groove below the lower lip, the chin.
    z -= 1.2 * bump(x, y, 0.0, -6.0, 2.5, 4.0);
    let t = lip_taper(x);
    z += 5.0 * t.sqrt() * bump(0.0, y, 0.0, MOUTH_Z + 4.0, 1.0, 3.2);
    z += 4.5 * t.sqrt() * bump(0.0, y, 0.0, MOUTH_Z - 4.5, 1.0, 3.6);
    z -= 3.0 * t * bump(0.0, y, 0.0, MOUTH_Z, 1.0, 1.0);
    z -= 2.5 * bump(x, y, 0.0, -36.0, 14.0, 3.0);
    z += 4.0 * bump(x, y, 0.0, -55.0, 14.0, 7.0);
    z
}

/// Half-width of the face outline at height y (the neck below the jaw).
fn outline(y: f64) -> f64 {
    let head = 76.0 * (1.0 - ((y - 2.0) / 98.0).powi(2)).max(0.0).sqrt();
    let neck = 46.0;
    let t = smoothstep(-62.0, -80.0, y);
    head * (1.0 - t) + neck * t
}

/// A grid patch `nx × ny` over `[x0, x1] × [y0, y1]` placed by `place`, appended as one part.
fn patch(mesh: &mut Mesh, name: &str, n: [usize; 2], range: [[f64; 2]; 2], place: impl Fn(f64, f64) -> [f64; 3]) {
    let base = mesh.positions.len() as u32;
    for j in 0..=n[1] {
        for i in 0..=n[0] {
            let u = range[0][0] + (range[0][1] - range[0][0]) * i as f64 / n[0] as f64;
            let v = range[1][0] + (range[1][1] - range[1][0]) * j as f64 / n[1] as f64;
            mesh.positions.push(place(u, v).map(|c| c as f32));
        }
    }
    let first = mesh.triangles.len();
    let row = n[0] as u32 + 1;
    for j in 0..n[1] as u32 {
        for i in 0..n[0] as u32 {
            let a = base + j * row + i;
            mesh.triangles.push([a, a + 1, a + row + 1]);
            mesh.triangles.push([a, a + row + 1, a + row]);
        }
    }
    mesh.parts.push(Part { name: name.into(), material: name.into(), first, count: mesh.triangles.len() - first });
}

/// A UV sphere (outward triangles) as one part.
fn sphere(mesh: &mut Mesh, name: &str, centre: [f64; 3], radius: f64) {
    let (rings, segments) = (16usize, 24usize);
    patch(mesh, name, [segments, rings], [[0.0, std::f64::consts::TAU], [std::f64::consts::PI, 0.0]], |u, v| {
        let (s, c) = v.sin_cos();
        [centre[0] + radius * s * u.sin(), centre[1] - radius * c, centre[2] + radius * s * u.cos()]
    });
}

/// The default face and the vertex count of its still forehead (vertices `0..forehead` are still).
struct Built {
    mesh: Mesh,
    forehead: usize,
    /// Still vertices after the skin: eyes, mouth cavity, upper teeth.
    still_parts: std::ops::Range<usize>,
    skin: std::ops::Range<usize>,
    /// The lower teeth: carried by the jaw.
    lower_teeth: std::ops::Range<usize>,
}

fn build() -> Built {
    let mut mesh = Mesh::new(Vec::new(), Vec::new(), Vec::new(), Some(Units::Mm));
    // Skin rows run from the top down, so the still forehead comes first. The slit's row is split
    // into an upper and a lower copy so the lips part.
    let (y_top, y_bottom) = (98.0, -112.0);
    let xs = grid_lines(-76.0, 76.0, (-FINE_BAND[0], FINE_BAND[0]), FINE[0], COARSE[0]);
    let ys = grid_lines(y_top, y_bottom, (MOUTH_Z + FINE_BAND[1], MOUTH_Z - FINE_BAND[1]), FINE[1], COARSE[1]);
    let (rows, cols) = (ys.len() - 1, xs.len() - 1);
    let grid_y = |j: usize| ys[j];
    let grid_x = |i: usize| xs[i];
    let slit_row = (0..=rows).min_by(|&a, &b| (ys[a] - MOUTH_Z).abs().total_cmp(&(ys[b] - MOUTH_Z).abs())).unwrap_or(0);
    let shift = MOUTH_Z - grid_y(slit_row);
    let y_at = |j: usize| grid_y(j) + shift * (1.0 - ((j as f64 - slit_row as f64) / 12.0).abs()).max(0.0);
    let inside = |i: usize, j: usize| i <= cols && grid_x(i).abs() <= outline(y_at(j)) + 0.5 * COARSE[0];
    let in_slit = |i: usize, j: usize| j == slit_row && grid_x(i).abs() < MOUTH_HALF_WIDTH - 0.1;
    // index[j][i] (upper copy), lower[i] for the slit row.
    let mut upper = vec![vec![u32::MAX; cols + 1]; rows + 1];
    let mut lower = vec![u32::MAX; cols + 1];
    let mut forehead = 0;
    for j in 0..=rows {
        for i in 0..=cols {
            if !inside(i, j) {
                continue;
            }
            // The outermost vertices of a row sit on the outline, so the silhouette is smooth.
            let edge = !inside(i.wrapping_sub(1), j) || i + 1 > cols || !inside(i + 1, j);
            let x = if edge { grid_x(i).signum() * outline(y_at(j)) } else { grid_x(i) };
            let y = y_at(j);
            let lift = if in_slit(i, j) { LIP_GAP * lip_taper(x).sqrt() } else { 0.0 };
            upper[j][i] = mesh.positions.len() as u32;
            mesh.positions.push([x as f32, (y + lift) as f32, skin_depth(x, y + lift) as f32]);
            if in_slit(i, j) {
                lower[i] = mesh.positions.len() as u32;
                mesh.positions.push([x as f32, (y - lift) as f32, skin_depth(x, y - lift) as f32]);
            }
        }
        if y_at(j) > FOREHEAD_Y {
            forehead = mesh.positions.len();
        }
    }
    let skin_end = mesh.positions.len();
    // Triangles: a cell below the slit row takes the row's lower copies. Lips first, then skin.
    let mut lips = Vec::new();
    let mut skin = Vec::new();
    for j in 0..rows {
        for i in 0..cols {
            let top = |i: usize| if j == slit_row && lower[i] != u32::MAX { lower[i] } else { upper[j][i] };
            // The cell's corners in winding order; at the outline a cell missing one corner is
            // the triangle of the other three, so the silhouette runs diagonally, not in steps.
            let corners = [top(i), upper[j + 1][i], upper[j + 1][i + 1], top(i + 1)];
            let present: Vec<u32> = corners.into_iter().filter(|&v| v != u32::MAX).collect();
            if present.len() < 3 {
                continue;
            }
            let (x, y) = ((grid_x(i) + grid_x(i + 1)) / 2.0, (y_at(j) + y_at(j + 1)) / 2.0);
            let on_lips = (y - MOUTH_Z).abs() < 9.0 * lip_taper(x).sqrt() && x.abs() < MOUTH_HALF_WIDTH;
            let out = if on_lips { &mut lips } else { &mut skin };
            out.push([present[0], present[1], present[2]]);
            if present.len() == 4 {
                out.push([present[0], present[2], present[3]]);
            }
        }
    }
    // Both are skin: the vermilion is painted from the lip contour, with a smooth border.
    for (name, tris) in [("lips", lips), ("skin", skin)] {
        let first = mesh.triangles.len();
        mesh.triangles.extend(tris);
        mesh.parts.push(Part {
            name: name.into(),
            material: "skin".into(),
            first,
            count: mesh.triangles.len() - first,
        });
    }
    // Still parts: eyeballs with irises, the mouth cavity, the upper teeth.
    let still_start = mesh.positions.len();
    for side in [-1.0, 1.0] {
        let c = [side * EYE[0], EYE[1], EYE[2]];
        sphere(&mut mesh, "eye", c, EYE_RADIUS);
        sphere(&mut mesh, "iris", [c[0], c[1], c[2] + EYE_RADIUS - 3.2], 4.2);
    }
    let cavity = |x: f64, y: f64| [x, y, skin_depth(x, MOUTH_Z) - 16.0 - 0.004 * x * x];
    patch(
        &mut mesh,
        "mouth",
        [24, 16],
        [[-MOUTH_HALF_WIDTH - 6.0, MOUTH_HALF_WIDTH + 6.0], [MOUTH_Z - 24.0, MOUTH_Z + 12.0]],
        cavity,
    );
    let teeth = |dy: f64, back: f64| {
        move |x: f64, y: f64| {
            [x, y + dy, skin_depth(x, MOUTH_Z) - back - 0.02 * x * x - 0.08 * (y.abs() - 2.0).max(0.0)]
        }
    };
    patch(&mut mesh, "teeth", [28, 6], [[-17.0, 17.0], [0.0, 5.0]], teeth(MOUTH_Z + 0.3, 7.0));
    let still_end = mesh.positions.len();
    // The lower teeth ride on the jaw.
    patch(&mut mesh, "teeth", [28, 6], [[-16.0, 16.0], [-5.0, 0.0]], teeth(MOUTH_Z - 0.3, 7.8));
    let lower_teeth = still_end..mesh.positions.len();
    Built { mesh, forehead, still_parts: still_start..still_end, skin: 0..skin_end, lower_teeth }
}

/// The default face mesh.
pub fn default_face() -> Mesh {
    build().mesh
}

/// The layout's markers on the jaw bone (the chin), whose motion carries the lower teeth.
const JAW_ON_LAYOUT: [&str; 5] = ["E5", "E6", "E7", "E8", "E9"];

/// The default face with its binding to the synthetic speaker's layout: each marker on the skin
/// vertex nearest its rest position (layout x, y, z → mesh −x, z, y: a rotation, not a mirror).
pub fn default_face_with_binding() -> (Mesh, Binding) {
    let built = build();
    let mesh = built.mesh;
    let skin = &mesh.positions[built.skin.clone()];
    let markers = layout::layout()
        .into_iter()
        .map(|spec| {
            let p = [-spec.rest[0], spec.rest[2], spec.rest[1]];
            let d2 = |q: &[f32; 3]| (0..3).map(|a| (q[a] as f64 - p[a]).powi(2)).sum::<f64>();
            let v = skin.iter().enumerate().min_by(|a, b| d2(a.1).total_cmp(&d2(b.1))).map(|(i, _)| i).unwrap_or(0);
            BoundMarker { name: spec.name, vertex: Some(v as u32), point: None, follow: Vec::new() }
        })
        .collect();
    let binding = Binding {
        description: "facefactor's default face, bound to the synthetic speaker's 65-marker layout".into(),
        mesh_units: Units::Mm,
        markers,
        still: vec![
            Still::Range([0, built.forehead.saturating_sub(1) as u32]),
            Still::Range([built.still_parts.start as u32, built.still_parts.end as u32 - 1]),
        ],
        face: Some([0, built.skin.end as u32 - 1]),
        jaw: Some(JawBinding {
            markers: JAW_ON_LAYOUT.iter().map(|m| m.to_string()).collect(),
            vertices: vec![Still::Range([built.lower_teeth.start as u32, built.lower_teeth.end as u32 - 1])],
        }),
    };
    (mesh, binding)
}

/// The sensors of the HPRC EMA recordings (`../shared/data/hprc-ema`) on the default face, each on
/// the layout marker at its place: upper and lower lip midline, left mouth corner, and the two jaw
/// sensors (lower incisors, left canine) on the skin in front of them. The model must put lateral x
/// toward the speaker's right, as the layout does (`--axes x=-y,y=x,z=z` for HPRC files); a
/// mirrored model cannot be registered onto the face.
pub const HPRC_ON_LAYOUT: [(&str, &str); 5] =
    [("UL", "L4"), ("LL", "L10"), ("ML", "L1"), ("JAW", "D5"), ("JAWL", "D3")];

/// The default face bound to the HPRC sensors (what `assets/bindings/default-face-hprc.json` holds).
pub fn default_face_hprc_binding() -> Binding {
    let (_, layout_binding) = default_face_with_binding();
    let markers = HPRC_ON_LAYOUT
        .iter()
        .map(|&(sensor, on)| {
            let at = layout_binding.markers.iter().find(|m| m.name == on).expect("a layout marker");
            BoundMarker { name: sensor.into(), ..at.clone() }
        })
        .collect();
    let jaw = layout_binding.jaw.clone().map(|jaw| JawBinding { markers: vec!["JAW".into(), "JAWL".into()], ..jaw });
    Binding {
        description: "facefactor's default face, bound to the HPRC EMA sensors UL, LL, ML, JAW, JAWL".into(),
        markers,
        jaw,
        ..layout_binding
    }
}
