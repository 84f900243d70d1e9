//! The default head: the synthetic speaker's face on a whole head, built procedurally (mm, +y up,
//! +z out of the face), on the same surface the marker layout sits on; and its binding to the
//! layout. The face is a height field whose features are sums of smooth bumps placed where a face
//! has them (brow, eye sockets, nose and nostrils, cheekbones, lips, chin), closed into a cranium,
//! back of the head and neck by `head`. Around it: eyeballs with irises under upper and lower lids,
//! eyebrows, simplified ears, a mouth slit that opens onto a dark cavity, upper and lower teeth
//! with gums, and a tongue that the jaw carries.

use crate::rig::{Binding, BoundMarker, JawBinding, Mesh, Part, Still, Units};

use super::hair;
use super::head::{self, AXIS_Z, smoothstep};
use super::layout::{self, JAW_HALF_WIDTH, JAW_RISE, MOUTH_HALF_WIDTH, MOUTH_Z, surface_depth};

/// Grid spacing of the skin (mm): fine across the mouth's band, coarse elsewhere. lavapipe's time
/// goes by the triangle, so detail is spent only where the lips need it.
const FINE: [f64; 2] = [0.8, 0.9];
const COARSE: [f64; 2] = [1.6, 1.8];
/// Half-widths of the fine bands: columns |x| < 32, rows within 14 mm of the slit.
const FINE_BAND: [f64; 2] = [32.0, 14.0];
/// Above this height the skin is skull-fixed (held still).
const FOREHEAD_Y: f64 = 56.0;
/// The neck below this height (mm) is held still, well below the neck's markers (F1–F4), and the
/// face the cameras frame and the rig scores ends 10 mm above it: the neck goes on below the
/// frame, as in a portrait.
const NECK_STILL_Y: f64 = -110.0;
/// How far each lip's edge reaches past the slit at rest (mm): closed lips are sealed. A resting
/// gap (it was 0.5 mm) showed the upper incisors through the slit as a white line.
const LIP_SEAL: f64 = 0.1;
/// Toward the corners (from 6 to 14 mm out) each lip's edge reaches this far past the slit
/// instead. There the jaw parts the lips that the lip factors close mostly at the midline: held
/// at their contact in a bilabial, they stood 0.7 mm apart 17 mm out, a thin dark line.
const LIP_SEAL_SIDES: f64 = 0.35;
/// Over this length (mm) at each end of the slit the lips stay joined, as at a mouth's corners
/// (the commissures), so the opening ends inside the red. Open out to the contour's corner points,
/// its last millimetres drew a thin dark spike past the vermilion whenever the lips rounded or
/// nearly closed.
const CORNER_WELD: f64 = 2.5;
/// The right eyeball's centre (the left one mirrors it in x) and radius, mm.
pub const EYE: [f64; 3] = [32.0, 40.0, 55.0];
pub const EYE_RADIUS: f64 = 11.5;
/// How far outside the eyeball's surface the skin over it rounds (mm): the lids' mound.
const MOUND: f64 = 0.3;
/// The lids' shell: its radius over the eyeball's at the margin and where it has sunk under the
/// mound.
const LID_OFF: [f64; 2] = [0.6, 0.1];
/// The eye opening, on the lid shell: its half-width round the eyeball, and its edges' latitude
/// at the corners and (as a height on the shell) over the middle of the upper and lower lid: the
/// upper lid over the iris's top 2 mm, the lower one at its bottom edge (an 8 mm fissure).
const OPENING_SPREAD: f64 = 95.0;
const OPENING_CORNER: f64 = -4.0;
const OPENING_HEIGHT: [f64; 2] = [3.2, -5.0];
/// How full each lid's arch stays toward the corners (see `opening_edge`): the lower lid's is
/// flatter than the upper's.
const OPENING_FULLNESS: [f64; 2] = [0.3, 0.8];
/// The fine rows reach this far above the mouth's band, over the nostrils.
const NOSE_BAND: f64 = 22.0;
/// Skin spacing (mm) on the crown and the neck, across and between rows.
const COARSEST: f64 = 3.2;
/// How fast the lower face's sides turn back (mm⁻¹).
const LOWER_TAPER: f64 = 0.035;
/// How far the chin stands out (mm): with 4 mm it receded in profile, and the outside judge
/// (MediaPipe) found its lower edge less surely as the jaw moved.
const CHIN: f64 = 10.0;
/// The eyebrows' opacity over the skin along their middle (they thin out to their edges).
const BROW_OPACITY: f32 = 0.8;
/// How far behind the skin the mouth's side walls stay (mm), clear of the corners as they spread.
const CHEEK_CLEARANCE: f64 = 4.0;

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

/// How far the lips' bulge reaches at lateral position x (1 at the midline, 0 at the corners).
fn lip_taper(x: f64) -> f64 {
    (1.0 - (x / MOUTH_HALF_WIDTH).powi(2)).max(0.0)
}

/// Depth of the skin at (x, y).
fn skin_depth(x: f64, y: f64) -> f64 {
    let mut z = surface_depth(x, y);
    // The sides turn back like a head, the neck sits behind the chin.
    // The sides turn back like a head's, gently round the forehead and temples.
    let temple = smoothstep(20.0, 60.0, y);
    z -= (0.03 - 0.005 * temple) * (x.abs() - 58.0 + 2.0 * temple).max(0.0).powi(2);
    z -= 44.0 * smoothstep(-62.0, -92.0, y) * (1.0 - 0.3 * (x / 50.0).powi(2)).max(0.0);
    // Below the cheekbones the face narrows to the jaw's angles and the chin.
    z -= LOWER_TAPER * smoothstep(-5.0, -40.0, y) * (x.abs() - 36.0).max(0.0).powi(2);
    // Below the jaw line (through the layout's E markers) the skin turns under the jaw, more at
    // the sides. The line rises toward the ears with a finite slope, and the turn is
    // curvature-continuous and wider there: the markers' circle rises vertically at its ends,
    // which folded the skin as seen from the head's axis and drew a crease from the jaw's angle
    // back under the ear.
    let side = (x.abs() / JAW_HALF_WIDTH).min(1.0).powi(2);
    let jaw_line = -62.0 + 0.82 * JAW_RISE * (x.abs() / JAW_HALF_WIDTH).powf(2.75);
    z -= 0.02 * x * x * head::smootherstep(jaw_line - 2.0, jaw_line - 25.0 - 20.0 * side, y);
    // The forehead rounds into the vault more gently than the layout's surface.
    z += 0.0015 * (y - 40.0).max(0.0).powi(2) * smoothstep(55.0, 80.0, y);
    // Brow ridge, eye sockets, cheekbones.
    z += 4.0 * bump(x.abs(), y, 30.0, 53.0, 16.0, 4.5);
    z -= 17.0 * bump(x.abs(), y, EYE[0], EYE[1], 12.0, 8.0);
    z += 5.0 * bump(x.abs(), y, 46.0, 19.0, 11.0, 9.0);
    // Round the eye the skin rounds over the eyeball just outside its surface, so the lids lie on
    // a mound that flows into the socket instead of standing out of it as a ball; in the opening
    // between the lids it stays back in the socket, behind the eyeball. Past the sphere's rim the
    // mound falls steeply, so the blend stays continuous there.
    let (dx, dy) = (x.abs() - EYE[0], y - EYE[1]);
    let mound_radius = EYE_RADIUS + MOUND;
    let rho = (dx * dx + dy * dy).sqrt();
    let mound =
        EYE[2] + (mound_radius * mound_radius - rho * rho).max(0.0).sqrt() - 3.0 * (rho - mound_radius).max(0.0);
    z += smoothstep(0.3, 2.0, beyond_opening(dx, dy)) * (head::smax(z, mound, 6.0) - z);
    z += nose(x, y);
    // Philtrum, lips (meeting in a crease at the slit), the groove below the lower lip, the chin.
    z -= 1.2 * bump(x, y, 0.0, -6.0, 2.5, 4.0);
    // The lips' fullness fades smoothly (flat at its edge) a little beyond the corners, so their
    // outline shows no crease.
    let t = (1.0 - (x / (MOUTH_HALF_WIDTH + 4.0)).powi(2)).max(0.0).powf(1.5);
    z += 5.0 * t * bump(0.0, y, 0.0, MOUTH_Z + 4.0, 1.0, 3.2);
    z += 4.5 * t * bump(0.0, y, 0.0, MOUTH_Z - 4.5, 1.0, 3.6);
    z -= 3.0 * t * bump(0.0, y, 0.0, MOUTH_Z, 1.0, 1.0);
    z -= 2.5 * bump(x, y, 0.0, -36.0, 14.0, 3.0);
    z += CHIN * bump(x, y, 0.0, -55.0, 14.0, 7.0);
    z
}

/// The nose's relief over the face (mm): a dorsum from the nasion to a rounded tip, the wings
/// (alae) beside it, each set off from the cheek by the alar groove round its top and outer side,
/// and the nostrils under the tip. A ridge that simply ended at the tip drew a wedge with a flat,
/// blocky underside and no wings.
fn nose(x: f64, y: f64) -> f64 {
    const TIP_Y: f64 = 13.0;
    const WING: [f64; 2] = [12.5, 9.5];
    // The dorsum rises from the nasion toward the tip and widens; it fades in below the brow and
    // hands over to the tip's bulb round the tip, which rounds the tip in profile.
    let t = ((45.0 - y) / (45.0 - TIP_Y)).clamp(0.0, 1.0);
    let (height, width) = (3.0 + 9.0 * t.powf(0.9), 4.0 + 3.0 * t);
    let dorsum = smoothstep(50.0, 40.0, y) * (1.0 - head::smootherstep(TIP_Y + 4.0, TIP_Y - 4.0, y));
    let mut z = height * dorsum * (-(x / width).powi(2) / 2.0).exp() + 3.0 * bump(x, y, 0.0, 40.0, 7.0, 9.0);
    // The tip's lobule: a bulb, steeper below (toward the columella) than above.
    z += 12.0 * bump(x, y, 0.0, TIP_Y, 6.5, if y > TIP_Y { 7.0 } else { 5.5 });
    // The wings, rounder above than below, and the alar groove: a trough on an arc round each.
    let (wx, wy) = (x.abs() - WING[0], y - WING[1]);
    z += 5.5 * bump(wx, wy, 0.0, 0.0, 4.8, if wy > 0.0 { 4.5 } else { 3.0 });
    let angle = wy.atan2(wx);
    let arc = smoothstep(-1.3, -0.3, angle) * (1.0 - smoothstep(1.9, 2.6, angle));
    z -= 1.2 * arc * (-((wx.hypot(wy) - 6.6) / 1.4).powi(2) / 2.0).exp();
    // Nostrils: pits under the tip, between the wings.
    z - 4.0 * bump(x.abs(), y, 5.5, 6.5, 2.2, 1.5)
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

/// A UV sphere (`rings × segments`) as one part, each point mapped by `shape` from the unit
/// sphere (x, y, z).
fn ellipsoid(mesh: &mut Mesh, name: &str, [rings, segments]: [usize; 2], shape: impl Fn([f64; 3]) -> [f64; 3]) {
    patch(mesh, name, [segments, rings], [[0.0, std::f64::consts::TAU], [std::f64::consts::PI, 0.0]], |u, v| {
        let (s, c) = v.sin_cos();
        shape([s * u.sin(), -c, s * u.cos()])
    });
}

fn sphere(mesh: &mut Mesh, name: &str, resolution: [usize; 2], centre: [f64; 3], radius: f64) {
    ellipsoid(mesh, name, resolution, |p| [0, 1, 2].map(|a| centre[a] + radius * p[a]));
}

/// The default head, with the vertex ranges its binding needs.
struct Built {
    mesh: Mesh,
    /// The skin (crown first, the neck's end last).
    skin: std::ops::Range<usize>,
    /// The skin down to the top of the neck: what the cameras frame.
    framed: std::ops::Range<usize>,
    /// Skin vertices held still: the forehead and crown, the back of the head.
    still_skin: Vec<u32>,
    /// Parts after the skin that do not move: eyes, lids, brows, ears, the mouth's upper walls,
    /// upper teeth and gums.
    still_parts: Vec<std::ops::Range<usize>>,
    /// What the jaw carries: the mouth's lower walls, the lower teeth and gums, the tongue.
    jaw: Vec<std::ops::Range<usize>>,
}

/// Skin spacing (mm) by height: fine around the mouth and nose, coarser on the face, coarsest on
/// the crown and the neck.
fn row_spacing(y: f64) -> f64 {
    if (MOUTH_Z - FINE_BAND[1]..=MOUTH_Z + FINE_BAND[1] + NOSE_BAND).contains(&y) {
        FINE[0]
    } else if y < BUST_ROWS_Y[1] {
        BUST_SPACING[1]
    } else if y < BUST_ROWS_Y[0] {
        BUST_SPACING[0]
    } else if !(-86.0..=98.0).contains(&y) {
        COARSEST
    } else {
        COARSE[0]
    }
}

/// The shirt's neckline (a crew neck, round the neck's base) and how far its cloth stands off
/// the skin (mm).
const NECKLINE_Y: f64 = -126.0;
const CLOTH: f64 = 1.5;

/// Below these heights the bust's rows and columns are this far apart (mm): round the shoulders,
/// and below them, where its chest and arms are broad and gently curved.
const BUST_ROWS_Y: [f64; 2] = [-150.0, -240.0];
const BUST_SPACING: [f64; 2] = [4.0, 8.0];

/// Azimuths beyond which the back of the head is held still (behind the ears).
const BACK_STILL: f64 = 1.9;
/// Columns: 0.8 mm apart across the mouth's width, 1.6 mm over the cheeks, 4 mm behind the ears.
const FRONT_U: f64 = 0.40;
const SIDE_U: f64 = 1.75;

fn build() -> Built {
    let mut mesh = Mesh::new(Vec::new(), Vec::new(), Vec::new(), Some(Units::Mm));
    // Rows from the crown down, so the still forehead comes first. The slit's row is split into an
    // upper and a lower copy so the lips part.
    let (y_top, y_neck, y_bottom) = (98.0, -90.0, -480.0);
    let mut ys = head::crown_rows(y_top, COARSEST);
    let mut face_rows =
        grid_lines(y_top, y_neck, (MOUTH_Z + FINE_BAND[1] + NOSE_BAND, MOUTH_Z - FINE_BAND[1]), FINE[1], COARSE[1]);
    // The neck's and the shoulders' rows are as far apart as their columns, the bust's farther:
    // nothing there needs finer rows.
    for (from, to, spacing) in [
        (y_neck, BUST_ROWS_Y[0], COARSEST),
        (BUST_ROWS_Y[0], BUST_ROWS_Y[1], BUST_SPACING[0]),
        (BUST_ROWS_Y[1], y_bottom, BUST_SPACING[1]),
    ] {
        let n = ((from - to) / spacing).ceil() as usize;
        face_rows.extend((1..=n).map(|k| from + (to - from) * k as f64 / n as f64));
    }
    let slit_row = ys.len()
        + (0..face_rows.len())
            .min_by(|&a, &b| (face_rows[a] - MOUTH_Z).abs().total_cmp(&(face_rows[b] - MOUTH_Z).abs()))
            .unwrap_or(0);
    ys.extend(face_rows);
    let shift = MOUTH_Z - ys[slit_row];
    let y_at = |j: usize| ys[j] + shift * (1.0 - ((j as f64 - slit_row as f64) / 12.0).abs()).max(0.0);
    let columns = head::columns(FRONT_U, SIDE_U, [FINE[0] / 90.0, COARSE[0] / 85.0, 4.0 / 85.0]);
    let n = columns.len();

    let mut upper: Vec<Vec<(usize, u32)>> = Vec::with_capacity(ys.len());
    let mut lower_slit: Vec<(usize, u32)> = Vec::new();
    let mut still_skin = Vec::new();
    // Each skin vertex's texture coordinate (the hair's map), and the vertex of each row at the
    // map's seam (straight back), which the triangles closing the row meet again at its far side.
    let mut uvs: Vec<[f32; 2]> = Vec::new();
    let mut seam: Vec<u32> = Vec::new();
    let apex = mesh.positions.len() as u32;
    let top = head::apex();
    mesh.positions.push(hair::over_scalp(top, 0.0, top[1]).map(|c| c as f32));
    uvs.push(hair::uv(0.0, top[1]));
    still_skin.push(apex);
    let mut framed_end = None;
    for j in 0..ys.len() {
        let y = y_at(j);
        if y < NECK_STILL_Y + 10.0 && framed_end.is_none() {
            framed_end = Some(mesh.positions.len());
        }
        let loop_radius = head::radius(std::f64::consts::FRAC_PI_2, y, &skin_depth).max(8.0);
        let spacing = row_spacing(y);
        let mut row = Vec::new();
        for (c, column) in columns.iter().enumerate() {
            if !head::keeps(column, loop_radius, spacing) {
                continue;
            }
            let u = column.u;
            let r = head::radius(u, y, &skin_depth);
            let x = r * u.sin();
            let slit = j == slit_row && x.abs() < MOUTH_HALF_WIDTH - CORNER_WELD && u.cos() > 0.0;
            let seal = (LIP_SEAL * lip_taper(x).sqrt()).max(LIP_SEAL_SIDES * head::smoothstep(6.0, 14.0, x.abs()));
            let lift = if slit { -seal } else { 0.0 };
            let at = |y: f64| head::point(u, y, head::radius(u, y, &skin_depth)).map(|c| c as f32);
            let v = mesh.positions.len() as u32;
            let clothed = if y < NECKLINE_Y { CLOTH } else { 0.0 };
            let skin = hair::over_scalp(head::point(u, y, r + clothed), u, y).map(|c| c as f32);
            mesh.positions.push(if slit { at(y + lift) } else { skin });
            uvs.push(hair::uv(u, y));
            if c == 0 {
                seam.push(v);
            }
            if !(NECK_STILL_Y..=FOREHEAD_Y).contains(&y) || u.abs() > BACK_STILL {
                still_skin.push(v);
            }
            row.push((c, v));
            if slit {
                let w = mesh.positions.len() as u32;
                mesh.positions.push(at(y - lift));
                uvs.push(hair::uv(u, y));
                lower_slit.push((c, w));
            } else if j == slit_row {
                lower_slit.push((c, v));
            }
        }
        upper.push(row);
    }
    let bottom = mesh.positions.len() as u32;
    let neck_end = y_at(ys.len() - 1);
    mesh.positions.push([0.0, neck_end as f32, head::neck_centre(neck_end) as f32]);
    uvs.push(hair::uv(0.0, neck_end));
    still_skin.push(bottom);
    let skin_end = mesh.positions.len();

    // Triangles: the crown's fan, the rows stitched pairwise (below the slit its lower copies),
    // the neck's end. Lips first, then skin (both skin: the vermilion is painted from the contour).
    let mut all = Vec::new();
    head::fan(&upper[0], apex, true, &mut all);
    for j in 0..ys.len() - 1 {
        let top = if j == slit_row { &lower_slit } else { &upper[j] };
        head::stitch(top, &upper[j + 1], n, &mut all);
    }
    head::fan(&upper[ys.len() - 1], bottom, false, &mut all);
    // The shirt: every triangle reaching below the neckline, so its collar's edge turns in to the neck.
    let (shirt, all): (Vec<[u32; 3]>, Vec<[u32; 3]>) =
        all.into_iter().partition(|t| t.iter().any(|&v| (mesh.positions[v as usize][1] as f64) < NECKLINE_Y));
    let (lips, skin): (Vec<[u32; 3]>, Vec<[u32; 3]>) = all.into_iter().partition(|t| {
        let centre = t.map(|v| mesh.positions[v as usize]);
        let (x, y, z) = (0..3).fold((0.0, 0.0, 0.0), |(x, y, z), k| {
            (x + centre[k][0] as f64 / 3.0, y + centre[k][1] as f64 / 3.0, z + centre[k][2] as f64 / 3.0)
        });
        z > AXIS_Z && (y - MOUTH_Z).abs() < 9.0 * lip_taper(x).sqrt() && x.abs() < MOUTH_HALF_WIDTH
    });
    for (name, material, tris) in [("lips", "skin", lips), ("skin", "skin", skin), ("shirt", "shirt", shirt)] {
        let first = mesh.triangles.len();
        mesh.triangles.extend(tris);
        mesh.parts.push(Part {
            name: name.into(),
            material: material.into(),
            first,
            count: mesh.triangles.len() - first,
        });
    }
    let skin_triangles = mesh.triangles.len();

    let still_start = mesh.positions.len();
    for side in [-1.0, 1.0] {
        let c = [side * EYE[0], EYE[1], EYE[2]];
        sphere(&mut mesh, "eye", [20, 32], c, EYE_RADIUS);
        sphere(&mut mesh, "iris", [28, 48], [c[0], c[1], c[2] + EYE_RADIUS - 3.2], 4.2);
    }
    for side in [-1.0, 1.0] {
        eyelids(&mut mesh, [side * EYE[0], EYE[1], EYE[2]]);
    }
    brows(&mut mesh);
    for side in [-1.0, 1.0] {
        ear(&mut mesh, side);
    }
    // The mouth's back wall curls forward at the sides into cheeks, just behind the skin, so the
    // ends of the tooth arches sit in a closed, dark cavity (seen past an open corner they stood
    // against nothing and lit up).
    let cavity = |x: f64, y: f64| {
        let side = smoothstep(16.0, MOUTH_HALF_WIDTH + 5.0, x.abs());
        let back = skin_depth(x, MOUTH_Z) - 16.0 - 0.004 * x * x;
        let cheek = skin_depth(x, y).min(skin_depth(x, MOUTH_Z)) - CHEEK_CLEARANCE;
        [x, y, back + side * (cheek - back).max(0.0)]
    };
    // Its rows below the lower teeth's roots ride on the jaw: left still, their corners stood out
    // through the cheeks as the jaw opened and the skin went back with it.
    let mouth_start = mesh.positions.len();
    const MOUTH_GRID: [usize; 2] = [24, 16];
    const MOUTH_JAW_ROWS: usize = 8;
    patch(
        &mut mesh,
        "mouth",
        MOUTH_GRID,
        [[-MOUTH_HALF_WIDTH - 6.0, MOUTH_HALF_WIDTH + 6.0], [MOUTH_Z - 24.0, MOUTH_Z + 12.0]],
        cavity,
    );
    let mouth_split = mouth_start + (MOUTH_GRID[0] + 1) * (MOUTH_JAW_ROWS + 1);
    let arch = |dy: f64, back: f64| {
        move |x: f64, y: f64| {
            [x, y + dy, skin_depth(x, MOUTH_Z) - back - 0.035 * x * x - 0.08 * (y.abs() - 2.0).max(0.0)]
        }
    };
    let teeth = |dy: f64, back: f64, [edge, root]: [f64; 2], row: &'static TeethRow| {
        move |x: f64, v: f64| {
            let (lift, bulge) = row.relief(x, v, edge, root);
            let [x, y, z] = arch(dy, back)(x, v + lift);
            [x, y, z + bulge]
        }
    };
    // The upper central incisors' edges show 2.3 mm below the lip line (as at rest with the lips
    // apart) and overlap the lower ones in front (overbite and overjet of about 2 mm).
    patch(
        &mut mesh,
        "teeth",
        [96, 8],
        [[-17.0, 17.0], [-2.6, 3.2]],
        teeth(MOUTH_Z + 0.3, 5.6, [-2.6, 3.2], &UPPER_TEETH),
    );
    patch(&mut mesh, "gums", [28, 4], [[-18.5, 18.5], [2.6, 8.0]], arch(MOUTH_Z + 0.3, 5.0));
    let still_end = mesh.positions.len();
    // The jaw carries the lower teeth and gums and the tongue.
    patch(
        &mut mesh,
        "teeth",
        [96, 8],
        [[-16.0, 16.0], [-5.0, 0.0]],
        teeth(MOUTH_Z - 0.3, 7.8, [0.0, -5.0], &LOWER_TEETH),
    );
    patch(&mut mesh, "gums", [28, 4], [[-17.5, 17.5], [-9.0, -4.2]], arch(MOUTH_Z - 0.3, 7.2));
    patch(&mut mesh, "tongue", [20, 10], [[-15.0, 15.0], [-9.0, 1.0]], |x, y| {
        let dome = (1.0 - (x / 15.0).powi(2)).max(0.0) * (1.0 - ((y + 4.0) / 5.0).powi(2)).max(0.0);
        [x, MOUTH_Z - 6.0 + y + 3.0 * dome, skin_depth(x, MOUTH_Z) - 14.0 + 5.0 * dome - 0.01 * x * x]
    });
    let jaw = still_end..mesh.positions.len();
    // The other parts' coordinates on the map (the ears are skin).
    for p in &mesh.positions[uvs.len()..] {
        let (x, y, z) = (p[0] as f64, p[1] as f64, p[2] as f64);
        uvs.push(hair::uv(x.atan2(z - AXIS_Z), y));
    }
    // The seam: each row's vertex straight back is copied at the map's far side, and the triangles
    // that close the rows there take the copy, so no triangle spans the whole map.
    let first_copy = mesh.positions.len() as u32;
    for (k, &v) in seam.iter().enumerate() {
        mesh.positions.push(mesh.positions[v as usize]);
        uvs.push([1.0, uvs[v as usize][1]]);
        still_skin.push(first_copy + k as u32);
    }
    for t in &mut mesh.triangles[..skin_triangles] {
        if t.iter().any(|&v| uvs[v as usize][0] > 0.5) {
            for v in t.iter_mut() {
                if let Ok(k) = seam.binary_search(v) {
                    *v = first_copy + k as u32;
                }
            }
        }
    }
    mesh.copied_from = seam;
    mesh.uvs = uvs;
    let (skin_albedo, ..) = crate::appearance::Tissue::Skin.look();
    mesh.materials.push(crate::rig::Material {
        texture: Some(hair::texture(skin_albedo)),
        ..crate::rig::Material::named("skin")
    });
    mesh.materials.push(crate::rig::Material {
        name: "brows".into(),
        base_color: Some([0.09, 0.06, 0.045, BROW_OPACITY]),
        texture: None,
        alpha_mode: crate::rig::AlphaMode::Blend,
        double_sided: Some(true),
    });
    Built {
        mesh,
        skin: 0..skin_end,
        framed: 0..framed_end.unwrap_or(skin_end),
        still_skin,
        still_parts: vec![still_start..mouth_start, mouth_split..still_end],
        jaw: vec![mouth_start..mouth_split, jaw],
    }
}

/// One arch's front teeth from the midline outward (central and lateral incisor, canine, first
/// premolar): their widths across (mm, Wheeler's averages) and how much shorter each one's edge is
/// than the central incisor's.
struct TeethRow {
    widths: [f64; 4],
    shorter: [f64; 4],
}

const UPPER_TEETH: TeethRow = TeethRow { widths: [8.5, 6.5, 7.5, 7.0], shorter: [0.0, 0.8, 0.3, 0.6] };
const LOWER_TEETH: TeethRow = TeethRow { widths: [5.0, 5.5, 7.0, 7.0], shorter: [0.0, 0.0, 0.3, 0.8] };

impl TeethRow {
    /// The relief of the row at (x, v) of a patch whose incisal edge is at v = `edge` and whose
    /// other end is at `root`: each crown's face bulges forward and its edge rounds off toward the
    /// gaps between the teeth, so the row reads as teeth, not as a band. Returns how far to move
    /// toward the root and forward (mm).
    fn relief(&self, x: f64, v: f64, edge: f64, root: f64) -> (f64, f64) {
        let mut start = 0.0;
        let mut tooth = self.widths.len() - 1;
        for (i, w) in self.widths.iter().enumerate() {
            if x.abs() < start + w {
                tooth = i;
                break;
            }
            start += w;
        }
        let across = ((x.abs() - start) / self.widths[tooth]).clamp(0.0, 1.0);
        // 1 mid-crown, 0 in the gaps.
        let crown = (std::f64::consts::PI * across).sin();
        let near_edge = ((v - root) / (edge - root)).clamp(0.0, 1.0);
        let lift = (self.shorter[tooth] + 0.9 * (1.0 - crown).powi(2)) * near_edge.powi(3);
        (lift * (root - edge).signum(), 0.55 * crown.sqrt() - 0.3)
    }
}

/// The skin's point at (x, y) in front: where the row at height y reaches x.
fn skin_point(x: f64, y: f64) -> [f64; 3] {
    let (mut lo, mut hi) = (0.0, std::f64::consts::FRAC_PI_2 * x.signum());
    let x_at = |u: f64| head::radius(u, y, &skin_depth) * u.sin();
    for _ in 0..40 {
        let mid = (lo + hi) / 2.0;
        if (x_at(mid) < x) == (x >= 0.0) { lo = mid } else { hi = mid }
    }
    let u = (lo + hi) / 2.0;
    head::point(u, y, head::radius(u, y, &skin_depth))
}

/// The latitude (radians, on the lid shell) of the eye opening's upper (`lid` 0) or lower (1)
/// edge at longitude `phi` round the eyeball.
fn opening_edge(phi: f64, lid: usize) -> f64 {
    let r = EYE_RADIUS + LID_OFF[0];
    let middle = (OPENING_HEIGHT[lid] / r).asin();
    let corner = OPENING_CORNER.to_radians();
    // Seen from the front, an edge's height over the corner falls as (1 − u²)(1 + f u²) in
    // u = x / radius: the lids meet at a point at the eyeball's side, almond-shaped. Falling
    // with the angle round the eyeball instead, it fell over the last millimetre of x, where
    // the shell turns away, and the opening's ends were blunt, a pill's.
    let u2 = phi.abs().min(std::f64::consts::FRAC_PI_2).sin().powi(2);
    corner + (middle - corner) * (1.0 - u2) * (1.0 + OPENING_FULLNESS[lid] * u2)
}

/// How far (mm over the eyeball, negative inside) a point seen from the front at (dx, dy) from the
/// eye's centre lies beyond the opening between the lids.
fn beyond_opening(dx: f64, dy: f64) -> f64 {
    let r = EYE_RADIUS + LID_OFF[0];
    let theta = (dy / r).clamp(-1.0, 1.0).asin();
    let phi = (dx / (r * theta.cos()).max(1e-6)).clamp(-1.0, 1.0).asin();
    r * (theta - opening_edge(phi, 0)).max(opening_edge(phi, 1) - theta)
}

/// Upper and lower lids over an eyeball at `c`: shells just outside it whose free edges arch over
/// the iris (the upper one covering its top, as at rest) and meet at the corners; away from the
/// edges they sink under the skin's mound over the eyeball, which folds into the socket.
fn eyelids(mesh: &mut Mesh, c: [f64; 3]) {
    // The margin stands off the eyeball, clear of the skin until the skin has risen from the
    // socket onto the mound; then the lid sinks under it, so the two cross where both are smooth
    // (crossing the skin's rise drew its facets as steps along the lower lid).
    let on_shell = |phi: f64, theta: f64, t: f64, lid: usize| {
        let sink = if lid == 0 { smoothstep(0.15, 0.7, t) } else { smoothstep(0.25, 0.55, t) };
        let r = EYE_RADIUS + LID_OFF[0] + (LID_OFF[1] - LID_OFF[0]) * sink;
        [c[0] + r * theta.cos() * phi.sin(), c[1] + r * theta.sin(), c[2] + r * theta.cos() * phi.cos()]
    };
    let spread = OPENING_SPREAD.to_radians();
    patch(mesh, "eyelids", [64, 12], [[-spread, spread], [0.0, 1.0]], |phi, t| {
        let from = opening_edge(phi, 0);
        on_shell(phi, from + (75f64.to_radians() - from) * t, t, 0)
    });
    patch(mesh, "eyelids", [64, 12], [[-spread, spread], [0.0, 1.0]], |phi, t| {
        let from = opening_edge(phi, 1);
        on_shell(phi, from + (-75f64.to_radians() - from) * t, t, 1)
    });
    for part in mesh.parts.iter_mut().rev().take(2) {
        part.material = "skin".into();
    }
}

/// Eyebrows: a band along each brow ridge, a little above the skin, blended dark over it. Its
/// ends are rounded (an elliptical cap, longer at the broad inner end): cut square, the feathering
/// that thins the band toward its rim drew the inner end as a straight vertical edge.
fn brows(mesh: &mut Mesh) {
    for side in [-1.0f64, 1.0] {
        patch(mesh, "brows", [32, 8], [[0.0, 1.0], [-1.0, 1.0]], |s, t| {
            let x = 14.0 + 36.0 * s;
            let centre = 53.5 + 3.5 * (1.0 - ((s - 0.4) / 0.6).powi(2));
            let cap = |u: f64| (1.0 - (1.0 - u.min(1.0)).powi(2)).sqrt().max(0.08);
            let half = (3.6 * (1.0 - 0.6 * s) + 0.5) * cap(s / 0.16) * cap((1.0 - s) / 0.08);
            let p = skin_point(side * x, centre + half * t);
            [p[0], p[1], p[2] + 0.45]
        });
    }
}

/// A simplified ear on the side `side` (+1 right): a flattened ellipsoid 60 mm long with a cupped
/// outer face, its back edge standing out from the head and its top leaning back, its front edge
/// in the skin.
fn ear(mesh: &mut Mesh, side: f64) {
    let y0 = 14.0;
    let r = head::radius(side * std::f64::consts::FRAC_PI_2, y0, &skin_depth);
    let (flare, tilt) = (22f64.to_radians(), 14f64.to_radians());
    ellipsoid(mesh, "ears", [16, 28], |[a, b, c]| {
        // The unit sphere in the ear's frame: thickness (out), length (up), width (forward).
        let cup = if a > 0.0 { 1.0 - 0.75 * (-(b / 0.45).powi(2) - (c / 0.5).powi(2)).exp() } else { 1.0 };
        let (t, l, w) = (3.2 * a * cup, 30.0 * b, 16.0 * c);
        let (t, w) = (t * flare.cos() - w * flare.sin(), w * flare.cos() + t * flare.sin());
        let (l, w) = (l * tilt.cos() + w * tilt.sin(), w * tilt.cos() - l * tilt.sin());
        [side * (r + 2.0 + t), y0 + l, AXIS_Z - 10.0 + w]
    });
    let last = mesh.parts.len() - 1;
    mesh.parts[last].material = "skin".into();
}

/// The head, built once per process (placing its skin takes a moment).
fn built() -> &'static Built {
    static BUILT: std::sync::OnceLock<Built> = std::sync::OnceLock::new();
    BUILT.get_or_init(build)
}

/// The default face mesh.
pub fn default_face() -> Mesh {
    built().mesh.clone()
}

/// The layout's markers on the jaw bone (the chin), whose motion carries the lower teeth.
const JAW_ON_LAYOUT: [&str; 5] = ["E5", "E6", "E7", "E8", "E9"];

/// The default face with its binding to the synthetic speaker's layout: each marker on the skin
/// vertex nearest its rest position (layout x, y, z → mesh −x, z, y: a rotation, not a mirror).
pub fn default_face_with_binding() -> (Mesh, Binding) {
    let built = built();
    let mesh = built.mesh.clone();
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
        still: Still::runs(
            built.still_skin.iter().copied().chain(built.still_parts.iter().flat_map(|r| r.start as u32..r.end as u32)),
        ),
        face: Some([0, built.framed.end as u32 - 1]),
        jaw: Some(JawBinding {
            markers: JAW_ON_LAYOUT.iter().map(|m| m.to_string()).collect(),
            vertices: built.jaw.iter().map(|r| Still::Range([r.start as u32, r.end as u32 - 1])).collect(),
        }),
        lip_contour: None,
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
    hprc_binding(&layout_binding, "facefactor's default face, bound to the HPRC EMA sensors UL, LL, ML, JAW, JAWL")
}

/// How much of the jaw's and the lips' motion a layout marker may follow and still count as
/// staying with the skull: the forehead row and the nose and cheekbones' (B row, 3 %) do.
const SKULL_FIXED: f64 = 0.03;

/// A binding to the synthetic speaker's layout turned into one for the HPRC sensors: each sensor
/// on its layout marker's vertex ([`HPRC_ON_LAYOUT`]), the jaw fitted to JAW and JAWL and carrying
/// the layout's chin markers on the bone (E5–E9, which the sensors do not measure), and the layout's
/// lip contour kept for the vermilion (the five sensors do not outline the lips). The vertices of
/// the layout's skull-fixed markers (`SKULL_FIXED`) are held still: the sensors, corrected
/// for head motion, say nothing of the upper face, and interpolated from the lips alone the nose
/// and cheekbones moved with the upper lip.
pub fn hprc_binding(layout_binding: &Binding, description: &str) -> Binding {
    let on = |name: &str| layout_binding.markers.iter().find(|m| m.name == name).expect("a layout marker");
    let mut markers: Vec<BoundMarker> =
        HPRC_ON_LAYOUT.iter().map(|&(sensor, at)| BoundMarker { name: sensor.into(), ..on(at).clone() }).collect();
    markers.extend(JAW_ON_LAYOUT.iter().map(|name| on(name).clone()));
    let jaw = layout_binding.jaw.clone().map(|jaw| JawBinding {
        markers: ["JAW", "JAWL"].iter().chain(&JAW_ON_LAYOUT).map(|m| m.to_string()).collect(),
        ..jaw
    });
    let lip_contour = layout_binding
        .lip_contour
        .clone()
        .or_else(|| crate::rig::LIP_CONTOUR.iter().map(|name| on(name).vertex).collect::<Option<Vec<u32>>>());
    let mut still = layout_binding.still.clone();
    let skull_fixed = layout::layout().into_iter().filter(|m| m.jaw_weight.max(m.lip_weight) <= SKULL_FIXED);
    still.extend(skull_fixed.filter_map(|m| on(&m.name).vertex).map(Still::Vertex));
    Binding { description: description.into(), markers, jaw, lip_contour, still, ..layout_binding.clone() }
}
