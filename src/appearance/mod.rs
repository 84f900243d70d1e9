//! How a rigged mesh looks: each part's colour, opacity and gloss, from the file's material where
//! it says something and from the part's name where it does not (ICT's grey placeholders); the
//! lips' vermilion from the binding's lip contour on meshes without a lip material; irises with a
//! pupil and a limbal ring; and ambient occlusion baked once per vertex. Plain data out, for the
//! renderer; nothing here knows wgpu.

#![warn(missing_docs)]

pub mod carriage;
pub mod eyes;
pub mod labiodental;
pub mod occlusion;

use glam::{Vec2, Vec3};

use crate::gpu::{Blending, MaterialDesc, PartDraw, Pattern, SurfaceVertex, linear_to_srgb};
use crate::rig::{AlphaMode, Mesh, ResolvedBinding};

/// What a part of a face is, as far as its look goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tissue {
    /// Skin, the default.
    Skin,
    /// The lips' vermilion.
    Lips,
    /// The eyeball's white.
    Sclera,
    /// Iris, pupil and cornea.
    Iris,
    /// Scalp hair, brows and lashes.
    Hair,
    /// Teeth.
    Teeth,
    /// Gums and tongue.
    Gums,
    /// The mouth's walls and floor.
    Mouth,
    /// Clothes (the default bust's shirt).
    Cloth,
    /// Helper shells a renderer of the mesh's authors blends with textures we do not have (ICT's
    /// eye occlusion, eye blend and lacrimal fluid): left out.
    Hidden,
}

impl Tissue {
    /// The tissue a material's name says, if it says one.
    pub fn from_name(name: &str) -> Option<Tissue> {
        let m = name.to_lowercase();
        let has = |words: &[&str]| words.iter().any(|w| m.contains(w));
        Some(if has(&["occlusion", "eyeblend", "eye_blend", "lacrimal", "tearline", "tear_line"]) {
            Tissue::Hidden
        } else if has(&["iris", "pupil", "cornea"]) {
            Tissue::Iris
        } else if has(&["lash", "brow", "hair"]) {
            Tissue::Hair
        } else if has(&["sclera", "eye"]) {
            Tissue::Sclera
        } else if has(&["teeth", "tooth"]) {
            Tissue::Teeth
        } else if has(&["gum", "tongue"]) {
            Tissue::Gums
        } else if has(&["mouth", "socket", "cavity"]) {
            Tissue::Mouth
        } else if has(&["shirt", "cloth", "garment"]) {
            Tissue::Cloth
        } else if has(&["lip"]) {
            Tissue::Lips
        } else if has(&["skin", "face", "head", "neck", "body"]) {
            Tissue::Skin
        } else {
            return None;
        })
    }

    /// Linear RGB albedo, GGX roughness and specular strength (F0).
    pub fn look(self) -> ([f32; 3], f32, f32) {
        match self {
            Tissue::Skin => ([0.60, 0.37, 0.28], 0.55, 0.028),
            Tissue::Lips => ([0.52, 0.12, 0.115], 0.38, 0.03),
            Tissue::Sclera => ([0.78, 0.74, 0.70], 0.12, 0.05),
            Tissue::Iris => ([0.16, 0.08, 0.035], 0.12, 0.05),
            Tissue::Hair => ([0.025, 0.018, 0.012], 0.6, 0.02),
            Tissue::Teeth => ([0.80, 0.75, 0.63], 0.3, 0.04),
            Tissue::Gums => ([0.55, 0.17, 0.17], 0.35, 0.03),
            Tissue::Mouth => ([0.32, 0.07, 0.07], 0.4, 0.02),
            Tissue::Cloth => ([0.055, 0.065, 0.085], 0.85, 0.02),
            Tissue::Hidden => ([0.0; 3], 1.0, 0.0),
        }
    }
}

/// Eyelashes drawn as cards meant for a strand texture read as black bands when opaque, and as
/// grey panels round the eyes when blended evenly (ICT's lower card hid the lower lid as a bag).
/// Without their texture they are drawn as strands (`Pattern::Strands`, as untextured hair is):
/// this opaque at the root, thinning to nothing at the tip.
const LASH_ROOT_OPACITY: f32 = 0.85;
/// The pupil's and the limbal ring's radii as fractions of the iris radius.
const PUPIL: f32 = 0.38;
const LIMBUS: f32 = 0.86;
/// The iris's outer radius over the eyeball's (a 12 mm iris on a 24 mm eye, the limbus at 0.86 of it).
const IRIS_DISC: f32 = 0.55;
/// Width of the vermilion border's blend, in millimetres.
const VERMILION_EDGE_MM: f32 = 0.7;
/// How far the vermilion's corners reach past the contour's corner points along the mouth's width,
/// in millimetres: past the end of the opening and the soft border's half-width.
const CORNER_REACH_MM: f32 = 1.5;
/// How far behind the lip contour the vermilion reaches (the inner lip), in millimetres.
const VERMILION_DEPTH_MM: f32 = 9.0;

/// A mesh's look, ready for the renderer.
pub struct Look {
    /// Per vertex: albedo, occlusion, texture coordinates, roughness, specular.
    pub surface: Vec<SurfaceVertex>,
    /// The materials the parts are drawn with.
    pub materials: Vec<MaterialDesc>,
    /// The mesh's parts as the renderer draws them.
    pub parts: Vec<PartDraw>,
    /// The tissue of each material (as `materials`).
    pub tissues: Vec<Tissue>,
    /// Per baked pose, each vertex's occlusion as drawn; `surface` has the largest over the poses
    /// (so teeth baked with the mouth both closed and open are not black when it opens).
    pub pose_occlusion: Vec<Vec<f32>>,
}

impl Look {
    /// Each vertex's tissue, from the part that draws it (the first; `Hidden` for none).
    pub fn vertex_tissues(&self, mesh: &Mesh) -> Vec<Tissue> {
        let mut out = vec![Tissue::Hidden; mesh.vertex_count()];
        let mut seen = vec![false; mesh.vertex_count()];
        for part in &self.parts {
            let tissue = self.tissues[part.material];
            for t in &mesh.triangles[part.first as usize..(part.first + part.count) as usize] {
                for &v in t {
                    if !seen[v as usize] {
                        seen[v as usize] = true;
                        out[v as usize] = tissue;
                    }
                }
            }
        }
        out
    }
}

/// Resolves the mesh's materials, colours its vertices and bakes occlusion over `poses` (vertex
/// positions of the mesh in the poses to bake, e.g. mouth closed and open). A binding with the lip
/// contour gives a mesh without a lip material its vermilion.
pub fn look(mesh: &Mesh, binding: Option<&ResolvedBinding>, poses: &[Vec<[f32; 3]>]) -> Look {
    let mut materials = Vec::new();
    let mut tissues = Vec::new();
    // Per material: the albedo, roughness and specular its vertices get.
    let mut looks: Vec<([f32; 3], f32, f32)> = Vec::new();
    let mut names: Vec<String> = Vec::new();
    let mut parts = Vec::new();
    let n = mesh.vertex_count();
    // Open sky until a pose is baked.
    let mut surface = vec![SurfaceVertex { occlusion: 1.0, ..SurfaceVertex::default() }; n];
    for (i, uv) in mesh.uvs.iter().enumerate() {
        surface[i].uv = *uv;
    }
    let mut vertex_tissue = vec![None; n];
    for part in &mesh.parts {
        let index = match names.iter().position(|m| *m == part.material) {
            Some(i) => i,
            None => {
                let file = mesh.material(&part.material);
                let tissue = Tissue::from_name(&part.material);
                let (mut color, roughness, specular) = tissue.unwrap_or(Tissue::Skin).look();
                let textured = file.is_some_and(|m| m.texture.is_some());
                if let Some(c) = file.and_then(|m| m.base_color)
                    && (textured || tissue.is_none())
                {
                    color = [c[0], c[1], c[2]];
                }
                let mut opacity = file.and_then(|m| m.base_color).map_or(1.0, |c| c[3]);
                let lashes = !textured && is_lash(&part.material);
                if lashes {
                    opacity = opacity.min(LASH_ROOT_OPACITY);
                }
                let blending = match file.map_or(AlphaMode::Opaque, |m| m.alpha_mode) {
                    _ if tissue == Some(Tissue::Hidden) => Blending::Hidden,
                    _ if lashes => Blending::Blend,
                    AlphaMode::Opaque => Blending::Opaque,
                    AlphaMode::Mask(cutoff) => Blending::Mask(cutoff),
                    AlphaMode::Blend => Blending::Blend,
                };
                materials.push(MaterialDesc {
                    opacity,
                    blending,
                    double_sided: file.and_then(|m| m.double_sided).unwrap_or(true),
                    texture: file.and_then(|m| m.texture.clone()),
                    pattern: if !textured && tissue == Some(Tissue::Hair) { Pattern::Strands } else { Pattern::Plain },
                });
                looks.push((color, roughness, specular));
                tissues.push(tissue.unwrap_or(Tissue::Skin));
                names.push(part.material.clone());
                names.len() - 1
            }
        };
        parts.push(PartDraw { first: part.first as u32, count: part.count as u32, material: index });
        for t in &mesh.triangles[part.first..part.first + part.count] {
            for &v in t {
                let s = &mut surface[v as usize];
                (s.albedo, s.roughness, s.specular) = looks[index];
                vertex_tissue[v as usize] = Some(tissues[index]);
            }
        }
    }
    if let Some(binding) = binding
        && !tissues.contains(&Tissue::Lips)
    {
        paint_vermilion(mesh, binding, &vertex_tissue, &mut surface);
    }
    let irises: Vec<usize> =
        (0..tissues.len()).filter(|&i| tissues[i] == Tissue::Iris && materials[i].texture.is_none()).collect();
    if !irises.is_empty() {
        // The eyeballs' shells in front of an iris show it too (a cornea drawn as sclera, as ICT's
        // is): sclera and irises alike draw the ramp, white wherever no iris is painted.
        let ramp = iris_ramp();
        for (i, m) in materials.iter_mut().enumerate() {
            if matches!(tissues[i], Tissue::Iris | Tissue::Sclera) && m.texture.is_none() {
                m.pattern = Pattern::Radial(ramp.clone());
                for v in part_vertices(mesh, &parts, i) {
                    surface[v as usize].uv = [OUTSIDE_IRIS, 0.0];
                }
            }
        }
        for index in irises {
            paint_iris(mesh, &parts, index, &tissues, &mut surface);
        }
    }
    for (i, m) in materials.iter().enumerate() {
        if m.pattern == Pattern::Strands {
            let vertices = part_vertices(mesh, &parts, i);
            if is_lash(&names[i]) {
                place_lashes(mesh, &vertices, &parts, &tissues, &mut surface);
            } else {
                feather(mesh, &vertices, &mut surface);
            }
        }
    }
    let mut occluders = vec![true; mesh.triangles.len()];
    for p in &parts {
        if materials[p.material].blending != Blending::Opaque {
            occluders[p.first as usize..(p.first + p.count) as usize].fill(false);
        }
    }
    let mut pose_occlusion = occlusion::bake(poses, &mesh.triangles, &occluders);
    for ao in &mut pose_occlusion {
        for (a, t) in ao.iter_mut().zip(&vertex_tissue) {
            if matches!(t, Some(Tissue::Gums | Tissue::Mouth)) {
                *a = a.powf(INTERIOR_FALLOFF);
            }
        }
    }
    if let Some((first, rest)) = pose_occlusion.split_first() {
        for (v, s) in surface.iter_mut().enumerate() {
            s.occlusion = rest.iter().fold(first[v], |best, ao| best.max(ao[v]));
        }
    }
    Look { surface, materials, parts, tissues, pose_occlusion }
}

/// The mouth's soft tissue (gums, tongue, walls) takes its baked occlusion to this power. Each
/// bake sees only the sky that reaches a vertex directly, which suits the teeth but leaves the
/// tongue and floor as open as the opening lets them be; light that gets in is lost on the wet
/// walls at every bounce. With the shader's cavity light (direct light as often seen as the sky),
/// squared keeps a faint tongue and a gradient into depth; cubed turned the inside black.
const INTERIOR_FALLOFF: f32 = 2.0;

/// Millimetres in mesh units.
fn mm(binding: &ResolvedBinding) -> f32 {
    match binding.units {
        crate::rig::Units::Mm => 1.0,
        crate::rig::Units::Cm => 0.1,
        crate::rig::Units::M => 0.001,
    }
}

/// The lips' outline seen from the front, through the contour's points: round along each lip
/// (a Catmull–Rom curve, not a polygon) and pointed at the two corners (the points furthest left
/// and right), where the upper and lower lip meet at an angle. Each corner reaches `reach` past
/// its point along the mouth's width, so the red runs to the end of the opening instead of
/// fading (by its soft border) just short of it: round there, the opening's last millimetre showed
/// as a dark cut in the skin.
fn lip_outline(points: &[Vec2], per: usize, reach: f32) -> Vec<Vec2> {
    let n = points.len();
    let by_x = |a: &usize, b: &usize| points[*a].x.total_cmp(&points[*b].x);
    let (Some(left), Some(right)) = ((0..n).min_by(by_x), (0..n).max_by(by_x)) else {
        return Vec::new();
    };
    let mut tips = points.to_vec();
    tips[left].x -= reach;
    tips[right].x += reach;
    // The two lips, each from one corner round to the other.
    let chain = |from: usize, to: usize| -> Vec<Vec2> {
        let len = (to + n - from) % n;
        (0..=len).map(|k| tips[(from + k) % n]).collect()
    };
    let mut out = open_spline(&chain(left, right), per);
    out.pop();
    let mut other = open_spline(&chain(right, left), per);
    other.pop();
    out.extend(other);
    out
}

/// A Catmull–Rom curve through `points` from the first to the last (included), `per` samples a
/// segment; its ends leave along their chords (the phantom end points are mirrored).
fn open_spline(points: &[Vec2], per: usize) -> Vec<Vec2> {
    let n = points.len();
    if n < 2 {
        return points.to_vec();
    }
    let at = |i: isize| -> Vec2 {
        match i {
            -1 => 2.0 * points[0] - points[1],
            i if i as usize >= n => 2.0 * points[n - 1] - points[n - 2],
            i => points[i as usize],
        }
    };
    let mut out = Vec::with_capacity((n - 1) * per + 1);
    for i in 0..n as isize - 1 {
        let [p0, p1, p2, p3] = [i - 1, i, i + 1, i + 2].map(at);
        for s in 0..per {
            let t = s as f32 / per as f32;
            let (t2, t3) = (t * t, t * t * t);
            out.push(
                0.5 * ((2.0 * p1)
                    + (p2 - p0) * t
                    + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * t2
                    + (3.0 * p1 - p0 - 3.0 * p2 + p3) * t3),
            );
        }
    }
    out.push(points[n - 1]);
    out
}

/// Signed distance to a closed polygon: positive inside.
fn signed_distance(polygon: &[Vec2], q: Vec2) -> f32 {
    let mut inside = false;
    let mut nearest = f32::MAX;
    for i in 0..polygon.len() {
        let (a, b) = (polygon[i], polygon[(i + 1) % polygon.len()]);
        let ab = b - a;
        let t = ((q - a).dot(ab) / ab.length_squared().max(f32::MIN_POSITIVE)).clamp(0.0, 1.0);
        nearest = nearest.min((a + ab * t - q).length());
        if (a.y > q.y) != (b.y > q.y) && q.x < a.x + (q.y - a.y) / (b.y - a.y) * ab.x {
            inside = !inside;
        }
    }
    if inside { nearest } else { -nearest }
}

/// Colours the skin inside the binding's lip contour (seen from the front) with vermilion, with a
/// soft border; the inner lip behind the contour too, down to a few millimetres' depth.
fn paint_vermilion(mesh: &Mesh, binding: &ResolvedBinding, tissue: &[Option<Tissue>], surface: &mut [SurfaceVertex]) {
    let Some(contour) = &binding.lip_contour else {
        return;
    };
    let contour: Vec<Vec3> = contour.iter().map(|&v| Vec3::from(mesh.positions[v as usize])).collect();
    let outline =
        lip_outline(&contour.iter().map(|p| p.truncate()).collect::<Vec<_>>(), 8, CORNER_REACH_MM * mm(binding));
    let front = contour.iter().map(|p| p.z).fold(f32::MAX, f32::min);
    let unit = mm(binding);
    let (lips, lips_roughness, lips_specular) = Tissue::Lips.look();
    for (v, p) in mesh.positions.iter().enumerate() {
        if tissue[v] != Some(Tissue::Skin) || p[2] < front - VERMILION_DEPTH_MM * unit {
            continue;
        }
        let d = signed_distance(&outline, Vec2::new(p[0], p[1])) / (VERMILION_EDGE_MM * unit);
        let w = smoothstep(-1.0, 1.0, d);
        if w > 0.0 {
            let s = &mut surface[v];
            for c in 0..3 {
                s.albedo[c] += (lips[c] - s.albedo[c]) * w;
            }
            s.roughness += (lips_roughness - s.roughness) * w;
            s.specular += (lips_specular - s.specular) * w;
        }
    }
}

pub(super) fn smoothstep(a: f32, b: f32, t: f32) -> f32 {
    let s = ((t - a) / (b - a)).clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

/// The connected pieces of the parts drawn with `tissue` (each eyeball, each iris).
fn tissue_pieces(mesh: &Mesh, parts: &[PartDraw], tissues: &[Tissue], tissue: Tissue) -> Vec<Vec<u32>> {
    (0..tissues.len())
        .filter(|&i| tissues[i] == tissue)
        .flat_map(|i| components(mesh, &part_vertices(mesh, parts, i)))
        .collect()
}

/// Vertices of the parts drawn with material `index`.
fn part_vertices(mesh: &Mesh, parts: &[PartDraw], index: usize) -> Vec<u32> {
    let mut vertices: Vec<u32> = parts
        .iter()
        .filter(|p| p.material == index)
        .flat_map(|p| mesh.triangles[p.first as usize..(p.first + p.count) as usize].iter().flatten().copied())
        .collect();
    vertices.sort_unstable();
    vertices.dedup();
    vertices
}

/// Whether a material's name says eyelashes (grown from the lid, unlike brows and hair).
pub(super) fn is_lash(name: &str) -> bool {
    name.to_lowercase().contains("lash")
}

/// An iris's radius in its plane where no iris is painted (the sclera's white on the ramp).
const OUTSIDE_IRIS: f32 = 1.9;
/// Samples of `iris_ramp` over r = 0 … 2 iris radii.
const RAMP_SAMPLES: u32 = 512;

/// The albedo at `r` iris radii from an iris's centre: black in the pupil, lighter fibres round
/// it, a dark limbal ring at the rim, fading into the sclera's white just past it.
fn iris_albedo(r: f32) -> [f32; 3] {
    let (base, _, _) = Tissue::Iris.look();
    let (white, _, _) = Tissue::Sclera.look();
    let pupil = 1.0 - smoothstep(PUPIL - 0.06, PUPIL + 0.04, r);
    let ring = smoothstep(LIMBUS - 0.1, LIMBUS + 0.06, r);
    let fibre = 1.0 + 0.6 * (1.0 - smoothstep(PUPIL, LIMBUS, r));
    let w = 1.0 - smoothstep(0.95, 1.05, r);
    [0, 1, 2].map(|k| {
        let iris = base[k] * fibre * (1.0 - 0.7 * ring) * (1.0 - pupil) + 0.006 * pupil;
        white[k] + (iris - white[k]) * w
    })
}

/// `iris_albedo` over r = 0 … 2 as one sRGB row, which the shader reads per fragment.
fn iris_ramp() -> image::RgbaImage {
    image::RgbaImage::from_fn(RAMP_SAMPLES, 1, |x, _| {
        let r = 2.0 * (x as f32 + 0.5) / RAMP_SAMPLES as f32;
        let [red, green, blue] = iris_albedo(r).map(|c| (linear_to_srgb(c) * 255.0).round() as u8);
        image::Rgba([red, green, blue, 255])
    })
}

/// Gives an untextured iris a pupil and a darker limbal ring: each vertex's uv becomes its place
/// in the iris's plane (in iris radii), drawn per fragment from `iris_ramp`, and its albedo the
/// ramp's colour there (what an exported mesh carries). Each connected iris (an eye) looks along
/// the line from the nearest eyeball's centre through its own centre; the eyeball's shell in front
/// of it shows the same iris.
fn paint_iris(mesh: &Mesh, parts: &[PartDraw], index: usize, tissues: &[Tissue], surface: &mut [SurfaceVertex]) {
    let p = |v: u32| Vec3::from(mesh.positions[v as usize]);
    let centroid = |vs: &[u32]| vs.iter().map(|&v| p(v)).sum::<Vec3>() / vs.len().max(1) as f32;
    let eyeballs: Vec<(Vec3, Vec<u32>)> =
        tissue_pieces(mesh, parts, tissues, Tissue::Sclera).into_iter().map(|c| (centroid(&c), c)).collect();
    for iris in components(mesh, &part_vertices(mesh, parts, index)) {
        let c = centroid(&iris);
        let Some((eye, shell)) = eyeballs.iter().min_by(|a, b| a.0.distance(c).total_cmp(&b.0.distance(c))) else {
            continue;
        };
        let axis = (c - *eye).normalize_or(Vec3::Z);
        let (across, up) = axis.any_orthonormal_pair();
        let planar = |v: u32| {
            let d = p(v) - c;
            Vec2::new(d.dot(across), d.dot(up))
        };
        // An iris drawn as a whole eyeball-sized shell (ICT's, textured upstream) is painted only
        // as far round as a real iris reaches: about half the eyeball's radius.
        let eyeball = shell.iter().map(|&v| planar(v).length()).fold(0.0, f32::max);
        let radius = iris.iter().map(|&v| planar(v).length()).fold(0.0, f32::max).min(IRIS_DISC * eyeball);
        if radius <= 0.0 {
            continue;
        }
        // Behind the eyeball's equator the radius goes on growing (to twice the equator's at the
        // back), so that no triangle's uv runs back across the iris.
        for &v in iris.iter().chain(shell) {
            let q = planar(v);
            let q =
                if (p(v) - *eye).dot(axis) >= 0.0 { q } else { q.normalize_or(Vec2::X) * (2.0 * eyeball - q.length()) };
            let s = &mut surface[v as usize];
            s.uv = (q / radius).to_array();
            s.albedo = iris_albedo(q.length() / radius);
        }
    }
}

/// Gives each vertex of a lash card its place from root to tip (uv.y, 0 … 1 over each connected
/// card): its height over the nearest eyeball, as lashes grow from the lid's rim on the eye
/// outward.
fn place_lashes(mesh: &Mesh, lashes: &[u32], parts: &[PartDraw], tissues: &[Tissue], surface: &mut [SurfaceVertex]) {
    let p = |v: u32| Vec3::from(mesh.positions[v as usize]);
    let balls: Vec<(Vec3, f32)> = tissue_pieces(mesh, parts, tissues, Tissue::Sclera)
        .iter()
        .filter_map(|piece| eyes::sphere_fit(&piece.iter().map(|&v| p(v)).collect::<Vec<_>>()))
        .collect();
    if balls.is_empty() {
        return;
    }
    for card in components(mesh, lashes) {
        let height: Vec<f32> =
            card.iter().map(|&v| balls.iter().map(|(c, r)| p(v).distance(*c) - r).fold(f32::MAX, f32::min)).collect();
        let (low, high) = height.iter().fold((f32::MAX, f32::MIN), |(l, h), &x| (l.min(x), h.max(x)));
        for (&v, h) in card.iter().zip(height) {
            surface[v as usize].uv = [0.0, (h - low) / (high - low).max(f32::MIN_POSITIVE)];
        }
    }
}

/// Gives each vertex of a hair band (an eyebrow) its place from the band's middle (uv.y = 0) to
/// its edges and ends (1): its distance from the nearest open edge of its piece, so the band thins
/// out all round instead of ending in a drawn line.
fn feather(mesh: &Mesh, hair: &[u32], surface: &mut [SurfaceVertex]) {
    let inside: std::collections::HashSet<u32> = hair.iter().copied().collect();
    let mut edges: std::collections::HashMap<(u32, u32), u32> = Default::default();
    for t in mesh.triangles.iter().filter(|t| t.iter().all(|v| inside.contains(v))) {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            *edges.entry((a.min(b), a.max(b))).or_default() += 1;
        }
    }
    let p = |v: u32| Vec3::from(mesh.positions[v as usize]);
    let rim: Vec<Vec3> = edges.iter().filter(|e| *e.1 == 1).flat_map(|(&(a, b), _)| [p(a), p(b)]).collect();
    for band in components(mesh, hair) {
        let depth: Vec<f32> =
            band.iter().map(|&v| rim.iter().map(|q| p(v).distance(*q)).fold(f32::MAX, f32::min)).collect();
        let deepest = depth.iter().copied().fold(0.0, f32::max).max(f32::MIN_POSITIVE);
        for (&v, d) in band.iter().zip(depth) {
            // Full over the middle half, thinning fast at the rim.
            surface[v as usize].uv = [0.0, (1.0 - d / deepest).powi(3)];
        }
    }
}

/// The connected pieces of a set of vertices (joined by the mesh's triangles).
fn components(mesh: &Mesh, vertices: &[u32]) -> Vec<Vec<u32>> {
    let mut parent: std::collections::HashMap<u32, u32> = vertices.iter().map(|&v| (v, v)).collect();
    fn find(parent: &mut std::collections::HashMap<u32, u32>, v: u32) -> u32 {
        let mut r = v;
        while parent[&r] != r {
            r = parent[&r];
        }
        let mut x = v;
        while parent[&x] != r {
            let next = parent[&x];
            parent.insert(x, r);
            x = next;
        }
        r
    }
    for t in &mesh.triangles {
        if t.iter().all(|v| parent.contains_key(v)) {
            for k in 1..3 {
                let (a, b) = (find(&mut parent, t[0]), find(&mut parent, t[k]));
                if a != b {
                    parent.insert(a, b);
                }
            }
        }
    }
    let mut groups: std::collections::BTreeMap<u32, Vec<u32>> = Default::default();
    for &v in vertices {
        let r = find(&mut parent, v);
        groups.entry(r).or_default().push(v);
    }
    groups.into_values().collect()
}
