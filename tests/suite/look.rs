//! How faces look: materials from MTL and glTF files (colours, opacity, textures, blending order),
//! the key light's shadow, the ICT head's eyes and lips, the baked occlusion, and the camera's
//! angles.

use std::path::{Path, PathBuf};

use facefactor::appearance::{self, Tissue};
use facefactor::gpu::{Background, Camera, Canvas, FaceRenderer, Gpu, Overlay, View};
use facefactor::rig::{self, AlphaMode, Binding, Rig};
use facefactor::scene::{self, Scene};

use crate::gpu::{default_scene, gpu, speaker};
use crate::util::{ict_dir, tempdir};

const BACKGROUND: Background = Background::Color([0.0, 0.0, 0.0]);

/// Where a mesh point lands in an image of `size` seen by `camera`.
pub fn project(camera: &Camera, size: (u32, u32), p: glam::Vec3) -> (u32, u32) {
    let clip = camera.view_proj(size.0 as f32 / size.1 as f32, 10.0) * p.extend(1.0);
    let ndc = clip.truncate() / clip.w;
    let x = (ndc.x * 0.5 + 0.5) * size.0 as f32;
    let y = (0.5 - ndc.y * 0.5) * size.1 as f32;
    (x.clamp(0.0, size.0 as f32 - 1.0) as u32, y.clamp(0.0, size.1 as f32 - 1.0) as u32)
}

/// Renders a mesh without factors, seen from the front, framed on a sphere of `radius` at the origin.
fn render_plain(gpu: &Gpu, mesh: &rig::Mesh, radius: f32, size: (u32, u32)) -> (image::RgbaImage, Camera) {
    render_lit(gpu, mesh, radius, size, false)
}

/// [`render_plain`], with the key light's shadow on or off.
fn render_lit(gpu: &Gpu, mesh: &rig::Mesh, radius: f32, size: (u32, u32), shadows: bool) -> (image::RgbaImage, Camera) {
    let look = appearance::look(mesh, None, std::slice::from_ref(&mesh.positions));
    let mut renderer = FaceRenderer::new(gpu, &scene::face_buffers(mesh, &look, &[], &[], 0, &[], &[]), 1);
    renderer.set_key_shadow(gpu, shadows);
    let camera = Camera::framing(
        View::Front,
        facefactor::gpu::Shot::Face,
        glam::Vec3::ZERO,
        radius,
        f32::NEG_INFINITY,
        size.0 as f32 / size.1 as f32,
    );
    (renderer.render(gpu, &camera, Canvas { size, background: BACKGROUND }, &Overlay::default()).unwrap(), camera)
}

fn luminance(p: image::Rgba<u8>) -> f32 {
    (0.2126 * p[0] as f32 + 0.7152 * p[1] as f32 + 0.0722 * p[2] as f32) / 255.0
}

#[test]
fn mtl_colours_and_opacity_are_read() {
    let dir = tempdir();
    let path = dir.path().join("m.mtl");
    std::fs::write(&path, "newmtl a\nKd 0.1 0.2 0.3\nd 0.25\nnewmtl b # grey\nKd 0.5\nTr 0.0\nnewmtl c\n").unwrap();
    let m = rig::read_mtl(&path).unwrap();
    assert_eq!(m.len(), 3);
    assert_eq!(m[0].base_color, Some([0.1, 0.2, 0.3, 0.25]));
    assert_eq!(m[0].alpha_mode, AlphaMode::Blend);
    assert_eq!(m[1].base_color, Some([0.5, 0.5, 0.5, 1.0]));
    assert_eq!(m[1].alpha_mode, AlphaMode::Opaque);
    assert_eq!(m[2].base_color, None);
    std::fs::write(&path, "newmtl a\nKd 0.1 x 0.3\n").unwrap();
    let err = rig::read_mtl(&path).unwrap_err().to_string();
    assert!(err.contains("m.mtl:2") && err.contains("Kd"), "{err}");
}

/// Two unit quads facing +z: a half-transparent red one at z = 1, listed first, and an opaque
/// blue one behind it at z = 0.
fn glass_over_wall(dir: &Path) -> PathBuf {
    std::fs::write(dir.join("g.mtl"), "newmtl glass\nKd 1 0 0\nd 0.5\nnewmtl wall\nKd 0 0 1\n").unwrap();
    let obj = "mtllib g.mtl\n\
        v -1 -1 1\nv 1 -1 1\nv 1 1 1\nv -1 1 1\n\
        v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n\
        usemtl glass\nf 1 2 3 4\nusemtl wall\nf 5 6 7 8\n";
    std::fs::write(dir.join("g.obj"), obj).unwrap();
    dir.join("g.obj")
}

#[test]
fn blended_parts_are_drawn_after_the_opaque_ones() {
    let dir = tempdir();
    let mesh = rig::read_mesh(&glass_over_wall(dir.path())).unwrap();
    let gpu = gpu();
    let (image, _) = render_plain(&gpu, &mesh, 1.5, (64, 64));
    let centre = image.get_pixel(32, 32);
    // Drawn in file order the wall would cover the glass (which writes no depth): pure blue.
    assert!(centre[0] > 60 && centre[2] > 60, "red glass over the blue wall, both seen: {centre:?}");
    assert!(centre[1] < 40, "no green but the specular sheen: {centre:?}");
}

/// A wall (2 × 2, facing +z, a 40 × 40 grid: the shadow is found per vertex) and, 0.6 in front of
/// its centre, a 0.4 × 0.4 plate.
fn plate_before_wall(dir: &Path) -> PathBuf {
    let mut obj = String::new();
    let n = 40;
    for j in 0..=n {
        for i in 0..=n {
            obj += &format!("v {} {} 0\n", 2.0 * i as f32 / n as f32 - 1.0, 2.0 * j as f32 / n as f32 - 1.0);
        }
    }
    for j in 0..n {
        for i in 0..n {
            let v = |di: usize, dj: usize| (j + dj) * (n + 1) + i + di + 1;
            obj += &format!("f {} {} {} {}\n", v(0, 0), v(1, 0), v(1, 1), v(0, 1));
        }
    }
    let first = (n + 1) * (n + 1) + 1;
    obj += "v -0.2 -0.2 0.6\nv 0.2 -0.2 0.6\nv 0.2 0.2 0.6\nv -0.2 0.2 0.6\n";
    obj += &format!("f {} {} {} {}\n", first, first + 1, first + 2, first + 3);
    let path = dir.join("plate.obj");
    std::fs::write(&path, obj).unwrap();
    path
}

#[test]
fn the_key_light_casts_a_shadow_when_asked() {
    let dir = tempdir();
    let mesh = rig::read_mesh(&plate_before_wall(dir.path())).unwrap();
    let gpu = gpu();
    let size = (200, 200);
    // Where the plate's centre falls on the wall along the key light, and its mirror image in x
    // (as open to the sky, and out of every light's shadow).
    let key = facefactor::gpu::KEY_LIGHT;
    let shaded = glam::Vec3::new(0.0, 0.0, 0.6) - key * (0.6 / key.z);
    let mirror = glam::Vec3::new(-shaded.x, shaded.y, 0.0);
    let ratio = |shadows: bool| {
        let (image, camera) = render_lit(&gpu, &mesh, 1.5, size, shadows);
        let at = |p: glam::Vec3| {
            let (x, y) = project(&camera, size, p);
            luminance(*image.get_pixel(x, y))
        };
        (at(shaded), at(mirror))
    };
    let (shaded_on, mirror_on) = ratio(true);
    assert!(shaded_on < 0.7 * mirror_on, "the plate's shadow on the wall: {shaded_on} vs {mirror_on} beside it");
    let (shaded_off, mirror_off) = ratio(false);
    assert!((shaded_off / mirror_off - 1.0).abs() < 0.1, "no shadow when off: {shaded_off} vs {mirror_off}");
    assert!((mirror_on / mirror_off - 1.0).abs() < 0.05, "lit wall alike: {mirror_on} vs {mirror_off}");
}

/// A GLB with one square (2 m, facing +z) textured with an n × n black-and-white checker.
pub fn checker_glb(n: u32) -> Vec<u8> {
    let checker = image::RgbaImage::from_fn(n, n, |i, j| {
        if (i + j) % 2 == 0 { image::Rgba([255, 255, 255, 255]) } else { image::Rgba([0, 0, 0, 255]) }
    });
    let mut png = Vec::new();
    checker.write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
    let mut bin: Vec<u8> = Vec::new();
    for p in [[-1f32, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]] {
        p.iter().for_each(|c| bin.extend(c.to_le_bytes()));
    }
    for uv in [[0f32, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]] {
        uv.iter().for_each(|c| bin.extend(c.to_le_bytes()));
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        bin.extend(i.to_le_bytes());
    }
    bin.extend([0, 0]);
    let image_offset = bin.len();
    bin.extend(&png);
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let json = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "indices": 2, "material": 0}]}],
        "materials": [{"name": "checker", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9728, "minFilter": 9728}],
        "images": [{"bufferView": 3, "mimeType": "image/png"}],
        "buffers": [{"byteLength": bin.len()}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 48},
            {"buffer": 0, "byteOffset": 48, "byteLength": 32},
            {"buffer": 0, "byteOffset": 80, "byteLength": 12},
            {"buffer": 0, "byteOffset": image_offset, "byteLength": png.len()}
        ],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, -1, 0], "max": [1, 1, 0]},
            {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
            {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"}
        ]
    });
    let mut json = serde_json::to_vec(&json).unwrap();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let mut glb = Vec::new();
    glb.extend(b"glTF");
    glb.extend(2u32.to_le_bytes());
    glb.extend((12 + 8 + json.len() as u32 + 8 + bin.len() as u32).to_le_bytes());
    glb.extend((json.len() as u32).to_le_bytes());
    glb.extend(b"JSON");
    glb.extend(&json);
    glb.extend((bin.len() as u32).to_le_bytes());
    glb.extend(b"BIN\0");
    glb.extend(&bin);
    glb
}

/// An `n` × `n` checker quad read back from a GLB file, and its render at 160 × 160.
fn checker_mesh_and_render(gpu: &Gpu, n: u32) -> (rig::Mesh, image::RgbaImage, Camera) {
    let dir = tempdir();
    let path = dir.path().join("checker.glb");
    std::fs::write(&path, checker_glb(n)).unwrap();
    let mesh = rig::read_mesh(&path).unwrap();
    let (image, camera) = render_plain(gpu, &mesh, 1.5, CHECKER_SIZE);
    (mesh, image, camera)
}

const CHECKER_SIZE: (u32, u32) = (160, 160);

#[test]
fn a_gltf_base_colour_texture_is_rendered() {
    let gpu = gpu();
    let (mesh, image, camera) = checker_mesh_and_render(&gpu, 4);
    assert_eq!(mesh.uvs.len(), 4);
    let material = mesh.material("checker").unwrap();
    assert!(material.texture.is_some() && material.double_sided == Some(false));
    let size = CHECKER_SIZE;
    let (mut white, mut black) = (Vec::new(), Vec::new());
    for j in 0..4 {
        for i in 0..4 {
            // Texel (i, j) (row j from the image's top) covers u in [i/4, (i+1)/4], v likewise.
            let (u, v) = ((i as f32 + 0.5) / 4.0, (j as f32 + 0.5) / 4.0);
            let (x, y) = project(&camera, size, glam::Vec3::new(2.0 * u - 1.0, 1.0 - 2.0 * v, 0.0));
            let l = luminance(*image.get_pixel(x, y));
            if (i + j) % 2 == 0 { white.push(l) } else { black.push(l) }
        }
    }
    let darkest_white = white.iter().copied().fold(1.0, f32::min);
    let brightest_black = black.iter().copied().fold(0.0, f32::max);
    assert!(darkest_white > 0.35, "white texels lit: {white:?}");
    // Black texels still show the specular sheen of a dielectric.
    assert!(brightest_black < 0.35 * darkest_white, "black texels stay dark: {black:?} vs {white:?}");
}

/// A square (2 units, facing +z) of two triangles that meet on the diagonal from (−1, −1) to
/// (1, 1), textured from a 2 × 2 image (red, green on top; blue, white below): the lower-right
/// triangle straight, the upper-left one mirrored left to right, so the diagonal's two corners
/// have two texture coordinates each (a seam).
fn seamed_obj(dir: &Path, map: &str) -> PathBuf {
    let texture = image::RgbaImage::from_fn(2, 2, |i, j| {
        image::Rgba(match (i, j) {
            (0, 0) => [255, 0, 0, 255],
            (1, 0) => [0, 255, 0, 255],
            (0, 1) => [0, 0, 255, 255],
            _ => [255, 255, 255, 255],
        })
    });
    texture.save(dir.join("quad.png")).unwrap();
    std::fs::write(dir.join("t.mtl"), format!("newmtl painted\nKd 1 1 1\n{map}\n")).unwrap();
    let obj = "mtllib t.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n\
        vt 0 0\nvt 1 0\nvt 1 1\nvt 1 0\nvt 0 1\nvt 1 1\n\
        usemtl painted\nf 1/1 2/2 3/3\nf 1/4 3/5 4/6\n";
    std::fs::write(dir.join("t.obj"), obj).unwrap();
    dir.join("t.obj")
}

#[test]
fn an_obj_texture_is_rendered_across_its_seam() {
    let dir = tempdir();
    let path = seamed_obj(dir.path(), "map_Kd -s 1 1 1 -clamp off quad.png");
    let mesh = rig::read_mesh(&path).unwrap();
    assert!(mesh.material("painted").unwrap().texture.is_some());
    // The diagonal's corners (file vertices 1 and 3) are copied for the mirrored triangle.
    assert_eq!((mesh.vertex_count(), mesh.file_vertex_count()), (6, 4));
    assert_eq!(mesh.copied_from, vec![0, 2]);
    assert_eq!(mesh.positions[4], mesh.positions[0]);
    // OBJ's v grows upward, glTF's (and the renderer's) downward.
    assert_eq!((mesh.uvs[0], mesh.uvs[4]), ([0.0, 1.0], [1.0, 1.0]));
    assert_eq!(mesh.extend_to_copies(vec![10, 11, 12, 13]), vec![10, 11, 12, 13, 10, 12]);
    let gpu = gpu();
    let size = CHECKER_SIZE;
    let (image, camera) = render_plain(&gpu, &mesh, 1.5, size);
    let at = |x: f32, y: f32| {
        let (px, py) = project(&camera, size, glam::Vec3::new(x, y, 0.0));
        image.get_pixel(px, py).0.map(|c| c as f32)
    };
    // Texel centres: (0.5, −0.5) in the straight triangle is the white texel; (−0.5, 0.5) in the
    // mirrored one is the green texel (red, were the seam ignored).
    let white = at(0.5, -0.5);
    assert!(white[..3].iter().all(|&c| c > 90.0), "white texel: {white:?}");
    let green = at(-0.5, 0.5);
    assert!(green[1] > 2.0 * green[0] && green[1] > 2.0 * green[2], "green texel: {green:?}");
    // Without a texture the vertices are the file's, and carry no coordinates.
    std::fs::write(dir.path().join("t.mtl"), "newmtl painted\nKd 1 1 1\n").unwrap();
    let plain = rig::read_mesh(&path).unwrap();
    assert_eq!((plain.vertex_count(), plain.uvs.len()), (4, 0));
}

#[test]
fn a_missing_obj_texture_names_its_mtl_line() {
    let dir = tempdir();
    let path = seamed_obj(dir.path(), "map_Kd missing skin.png");
    let err = rig::read_mesh(&path).unwrap_err().to_string();
    assert!(err.contains("t.mtl:3") && err.contains("missing skin.png"), "{err}");
}

#[test]
fn a_texture_seen_small_is_its_average() {
    // A 256 × 256 checker drawn about 100 pixels wide: two to three texels a pixel, which sampled
    // without mipmaps land as a moiré of black and white.
    let gpu = gpu();
    let size = CHECKER_SIZE;
    let (_, image, camera) = checker_mesh_and_render(&gpu, 256);
    let (lo, hi) = (
        project(&camera, size, glam::Vec3::new(-0.6, 0.6, 0.0)),
        project(&camera, size, glam::Vec3::new(0.6, -0.6, 0.0)),
    );
    assert!(hi.0 - lo.0 > 50, "the quad's middle spans {} pixels", hi.0 - lo.0);
    let values: Vec<f32> = (lo.1..hi.1)
        .flat_map(|y| (lo.0..hi.0).map(move |x| (x, y)))
        .map(|(x, y)| luminance(*image.get_pixel(x, y)))
        .collect();
    let mean = values.iter().sum::<f32>() / values.len() as f32;
    let spread = (values.iter().map(|l| (l - mean).powi(2)).sum::<f32>() / values.len() as f32).sqrt();
    assert!(spread < 0.03 * mean.max(0.1) + 0.01, "pixels vary by {spread:.3} round {mean:.3}");
    // Averaged in linear light: half the light of a white texture (a one-texel checker), not the
    // darker mean of the sRGB codes (a fifth of it).
    let (_, plain, _) = checker_mesh_and_render(&gpu, 1);
    let white = luminance(*plain.get_pixel((lo.0 + hi.0) / 2, (lo.1 + hi.1) / 2));
    let linear = |l: f32| if l <= 0.04045 { l / 12.92 } else { ((l + 0.055) / 1.055).powf(2.4) };
    let share = linear(mean) / linear(white);
    assert!((0.4..0.65).contains(&share), "the checker seen small has {share:.2} of white's light");
}

#[test]
fn views_parse_and_angles_equal_the_presets() {
    for (text, view) in [("front", View::Front), ("back", View::Back), ("three-quarter", View::ThreeQuarter)] {
        assert_eq!(text.parse::<View>().unwrap(), view);
        assert_eq!(view.to_string(), text);
    }
    assert_eq!("yaw=-30,pitch=12.5".parse::<View>().unwrap(), View::Angles { yaw_deg: -30.0, pitch_deg: 12.5 });
    assert_eq!("pitch=5".parse::<View>().unwrap(), View::Angles { yaw_deg: 0.0, pitch_deg: 5.0 });
    for bad in ["sideways", "yaw=abc", "pitch=90", "roll=3", "yaw=inf"] {
        assert!(bad.parse::<View>().is_err(), "{bad}");
    }
    let gpu = gpu();
    let model = speaker();
    let mut scene = default_scene(&gpu, &model);
    let mut render = |view: View| {
        scene.render(&gpu, &[0.0; 5], view, Canvas { size: (96, 96), background: BACKGROUND }, None).unwrap()
    };
    assert_eq!(render(View::Profile), render("yaw=90,pitch=0".parse().unwrap()));
    assert_ne!(render(View::Front), render(View::Back));
}

#[test]
fn the_ict_head_shows_its_eyes_and_red_lips() {
    let Some(ict) = ict_dir() else { return };
    let gpu = gpu();
    let binding_path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/bindings/ict-facekit.json");
    let mesh = rig::read_mesh(&ict.join("generic_neutral_mesh.obj")).unwrap();
    assert!(mesh.material("M_EyeOcclusion").is_some(), "the MTL beside the OBJ is read");
    let rig = Rig::new(mesh, &Binding::read(&binding_path).unwrap(), &binding_path).unwrap();
    let basis = rig.drive(&speaker()).unwrap();
    let mut scene = Scene::new(&gpu, rig, basis, 4);
    let size = (600, 600);
    let image = scene.render(&gpu, &[0.0; 5], View::Front, Canvas { size, background: BACKGROUND }, None).unwrap();
    let camera = scene.camera(View::Front, size);
    let mesh = &scene.rig.mesh;
    let material_of = |name: &str| {
        scene.look.tissues[scene
            .look
            .parts
            .iter()
            .find(|p| {
                let part = mesh.parts.iter().find(|q| q.first as u32 == p.first).unwrap();
                part.material == name
            })
            .unwrap()
            .material]
    };
    assert_eq!(material_of("M_EyeOcclusion"), Tissue::Hidden);
    assert_eq!(material_of("M_IrisLeft"), Tissue::Iris);
    // The eyes: every pixel of the eyeball's front half, which the occlusion shells covered black.
    for sclera in ["M_ScleraLeft", "M_ScleraRight"] {
        let part = mesh.parts.iter().find(|p| p.material == sclera).unwrap();
        let vertices: Vec<glam::Vec3> = mesh.triangles[part.first..part.first + part.count]
            .iter()
            .flatten()
            .map(|&v| glam::Vec3::from(mesh.positions[v as usize]))
            .collect();
        let centre = vertices.iter().sum::<glam::Vec3>() / vertices.len() as f32;
        let front: Vec<glam::Vec3> =
            vertices.iter().copied().filter(|p| p.z > centre.z + 0.6 * (p - centre).length()).collect();
        let mean = front
            .iter()
            .map(|p| {
                let (x, y) = project(&camera, size, *p);
                luminance(*image.get_pixel(x, y))
            })
            .sum::<f32>()
            / front.len() as f32;
        assert!(mean > 0.12, "{sclera}: the eye's mean luminance {mean:.3} (black shells: below 0.05)");
    }
    let marker = |name: &str| {
        glam::Vec3::from(mesh.positions[scene.rig.binding.vertices[scene.rig.binding.index_of(name).unwrap()] as usize])
    };
    let redness = |p: glam::Vec3| {
        let (x, y) = project(&camera, size, p);
        let c = image.get_pixel(x, y);
        c[0] as f32 / (c[1] as f32 + 1.0)
    };
    let (upper, lower) = (marker("L4"), marker("L10"));
    // The upper lip just below its border, the lower lip between the slit and its border.
    let lips = 0.5 * (redness(upper.lerp(lower, 0.1)) + redness(upper.lerp(lower, 0.7)));
    let cheek = redness(marker("G2"));
    assert!(lips > 1.15 * cheek, "the lips ({lips:.2}) are redder than the cheek ({cheek:.2})");
    // Baked occlusion: the mouth socket (ICT vertices 11248–13293) and the tongue are dark.
    let ao = |pick: &dyn Fn(usize, glam::Vec3) -> bool| {
        let values: Vec<f32> = (0..mesh.vertex_count())
            .filter(|&v| pick(v, glam::Vec3::from(mesh.positions[v])))
            .map(|v| scene.look.surface[v].occlusion)
            .collect();
        values.iter().sum::<f32>() / values.len() as f32
    };
    let g2 = marker("G2");
    let socket = ao(&|v, _| (11_248..=13_293).contains(&v));
    let tongue = ao(&|v, _| (14_062..=17_038).contains(&v));
    let cheek = ao(&|v, p| v <= 9_408 && p.distance(g2) < 1.0);
    assert!(cheek > 0.8, "the cheek sees most of the sky: {cheek}");
    assert!(socket < 0.5 * cheek && tongue < 0.5 * cheek, "mouth socket {socket}, tongue {tongue}, cheek {cheek}");
    // The untextured lash cards are drawn as strands, placed from root (uv.y = 0, opaque) to tip
    // (1, clear): the roots lie on the lids' skin (face vertices 0–9408), the tips stand off it.
    let lashes = scene
        .look
        .parts
        .iter()
        .find(|p| mesh.parts.iter().any(|q| q.first as u32 == p.first && q.material == "M_EyeLashes"));
    let lashes = lashes.expect("ICT has a lash part");
    assert_eq!(scene.look.materials[lashes.material].pattern, facefactor::gpu::Pattern::Strands);
    let mut cards: Vec<u32> = mesh.triangles[lashes.first as usize..(lashes.first + lashes.count) as usize]
        .iter()
        .flatten()
        .copied()
        .collect();
    cards.sort_unstable();
    cards.dedup();
    let at = |v: u32| glam::Vec3::from(mesh.positions[v as usize]);
    let off_skin = |v: u32| (0..=9_408u32).map(|s| at(s).distance(at(v))).fold(f32::MAX, f32::min);
    let mean_off_skin = |range: std::ops::Range<f32>| {
        let picked: Vec<f32> = cards
            .iter()
            .filter(|&&v| range.contains(&scene.look.surface[v as usize].uv[1]))
            .map(|&v| off_skin(v))
            .collect();
        assert!(!picked.is_empty(), "lash vertices with uv.y in {range:?}");
        picked.iter().sum::<f32>() / picked.len() as f32
    };
    let (roots, tips) = (mean_off_skin(0.0..0.15), mean_off_skin(0.85..1.01));
    assert!(roots < 0.5 * tips, "lash roots {roots:.3} cm off the skin, tips {tips:.3} cm");
}

/// The silhouette on a transparent background: its bounding box's width over height, and the
/// share of that box it covers.
fn silhouette(image: &image::RgbaImage) -> (f64, f64) {
    let covered: Vec<(u32, u32)> =
        image.enumerate_pixels().filter(|(_, _, p)| p.0[3] > 127).map(|(x, y, _)| (x, y)).collect();
    let (x0, x1) = covered.iter().fold((u32::MAX, 0), |(a, b), &(x, _)| (a.min(x), b.max(x)));
    let (y0, y1) = covered.iter().fold((u32::MAX, 0), |(a, b), &(_, y)| (a.min(y), b.max(y)));
    let (w, h) = ((x1 - x0 + 1) as f64, (y1 - y0 + 1) as f64);
    (w / h, covered.len() as f64 / (w * h))
}

#[test]
fn the_default_head_is_a_head_in_profile() {
    let gpu = gpu();
    let model = speaker();
    let mut scene = default_scene(&gpu, &model);
    let zero = [0.0; 5];
    let profile = scene
        .render(&gpu, &zero, View::Profile, Canvas { size: (400, 400), background: Background::Transparent }, None)
        .unwrap();
    let (aspect, fill) = silhouette(&profile);
    eprintln!("default head in profile: aspect {aspect:.2}, fill {:.0} %", fill * 100.0);
    assert!(aspect >= 0.6 && fill >= 0.55, "profile silhouette: aspect {aspect:.2}, fill {:.0} %", fill * 100.0);
    // From behind it is a closed head too: no background shows through the middle.
    let back = scene
        .render(&gpu, &zero, View::Back, Canvas { size: (200, 200), background: Background::Transparent }, None)
        .unwrap();
    assert!((60..140).all(|x| back.get_pixel(x, 100).0[3] == 255), "the back of the head is closed");
}

#[test]
fn fxaa_softens_the_silhouette_as_multisampling_does() {
    let gpu = gpu();
    let model = speaker();
    let zero = [0.0; 5];
    // Pixels of partial coverage on a transparent background: the silhouette's anti-aliasing.
    let soft = |image: &image::RgbaImage| image.pixels().filter(|p| p.0[3] > 8 && p.0[3] < 247).count();
    let mut one = default_scene(&gpu, &model);
    let render = |scene: &mut Scene| {
        scene
            .render(&gpu, &zero, View::Profile, Canvas { size: (240, 240), background: Background::Transparent }, None)
            .unwrap()
    };
    let mut single = Scene::new(&gpu, one.rig.clone(), one.basis.clone(), 1);
    let (msaa, hard) = (render(&mut one), render(&mut single));
    single.renderer.set_fxaa(&gpu, true);
    let fxaa = render(&mut single);
    let (msaa, hard, fxaa) = (soft(&msaa), soft(&hard), soft(&fxaa));
    assert_eq!(hard, 0, "one sample: every pixel is in or out");
    assert!(fxaa > 100 && msaa > 100, "partial pixels: 4× MSAA {msaa}, FXAA {fxaa}");
}

#[test]
fn the_eyes_turn_in_their_sockets_to_look_at_the_camera() {
    use facefactor::appearance::eyes::{self, Gaze, MAX_TURN};
    let (mesh, _) = facefactor::synth::default_face_with_binding();
    let look = appearance::look(&mesh, None, &[]);
    let found = eyes::eyes(&mesh, &look);
    // The default head's two eyeballs, where the construction put them.
    assert_eq!(found.len(), 2);
    for eye in &found {
        let [x, y, z] = facefactor::synth::EYE.map(|c| c as f32);
        let expected = glam::Vec3::new(x.copysign(eye.centre.x), y, z);
        assert!(eye.centre.distance(expected) < 0.05, "centre {} against {expected}", eye.centre);
        assert!((eye.radius - facefactor::synth::EYE_RADIUS as f32).abs() < 0.05, "radius {}", eye.radius);
        assert!(eye.forward.angle_between(glam::Vec3::Z) < 0.02, "forward {}", eye.forward);
    }
    // Turned toward a point 20° off axis, each iris's centre lies on the line to it; toward one
    // 60° off, the turn stops at the limit.
    for (degrees, expected) in [(20f32, 20f32.to_radians()), (60.0, MAX_TURN)] {
        let eye = &found[0];
        let a = degrees.to_radians();
        let target = eye.centre + 500.0 * glam::Vec3::new(a.sin(), 0.0, a.cos());
        let turned = eyes::aimed(&found, &mesh.positions, target);
        let iris: Vec<u32> =
            eye.vertices.iter().copied().filter(|&v| look.surface[v as usize].albedo[0] < 0.2).collect();
        let centroid = |positions: &[[f32; 3]]| {
            iris.iter().map(|&v| glam::Vec3::from(positions[v as usize])).sum::<glam::Vec3>() / iris.len() as f32
        };
        let (before, after) = (centroid(&mesh.positions) - eye.centre, centroid(&turned) - eye.centre);
        let angle = before.angle_between(after);
        assert!((angle - expected).abs() < 0.01, "turned {angle} rad, expected {expected}");
        // Rigid: every distance to the centre kept; the lids and skin do not move.
        for &v in &eye.vertices {
            let d = |p: [f32; 3]| glam::Vec3::from(p).distance(eye.centre);
            assert!((d(turned[v as usize]) - d(mesh.positions[v as usize])).abs() < 1e-3);
        }
        let moved: std::collections::HashSet<u32> = found.iter().flat_map(|e| e.vertices.iter().copied()).collect();
        assert!(
            (0..mesh.vertex_count() as u32)
                .filter(|v| !moved.contains(v))
                .all(|v| turned[v as usize] == mesh.positions[v as usize])
        );
    }
    // A scene that looks at the camera draws the eyes differently in three-quarter view, and only the eyes.
    let gpu = gpu();
    let model = speaker();
    let mut scene = default_scene(&gpu, &model);
    let zero = [0.0; 5];
    let shot = |scene: &mut Scene| {
        scene
            .render(
                &gpu,
                &zero,
                View::ThreeQuarter,
                Canvas { size: (320, 240), background: Background::Transparent },
                None,
            )
            .unwrap()
    };
    let ahead = shot(&mut scene);
    scene.gaze = Gaze::Camera;
    let at_camera = shot(&mut scene);
    scene.gaze = Gaze::Ahead;
    assert!(ahead == shot(&mut scene), "turning back restores the modelled eyes");
    let changed: Vec<(u32, u32)> = ahead
        .enumerate_pixels()
        .filter(|(x, y, p)| at_camera.get_pixel(*x, *y) != *p)
        .map(|(x, y, _)| (x, y))
        .collect();
    assert!(changed.len() > 20, "{} pixels changed", changed.len());
    let camera = scene.camera(View::ThreeQuarter, (320, 240));
    let eye_px: Vec<(u32, u32)> = found.iter().map(|e| project(&camera, (320, 240), e.centre)).collect();
    assert!(
        changed.iter().all(|&(x, y)| eye_px.iter().any(|&(ex, ey)| x.abs_diff(ex) < 20 && y.abs_diff(ey) < 20)),
        "only pixels round the eyes change"
    );
}

#[test]
fn the_default_mouth_opens_inside_the_red() {
    // Every vertex on the edge of the default head's mouth opening is painted vermilion (the
    // opening's two ends, where the red narrows to its points, 0.7 of the way from skin; the rest
    // above 0.9), and the opening stops short of the lip contour's corners (L1, L7): the lips stay
    // joined there, as at a mouth's commissures, so no dark cut runs past the red.
    let (mesh, binding) = facefactor::synth::default_face_with_binding();
    let rig = Rig::new(mesh, &binding, Path::new("default")).unwrap();
    let look = appearance::look(&rig.mesh, Some(&rig.binding), &[]);
    let skin_parts: Vec<_> = rig.mesh.parts.iter().filter(|p| p.material == "skin").collect();
    let mut edges = std::collections::HashMap::new();
    for part in skin_parts {
        for t in &rig.mesh.triangles[part.first..part.first + part.count] {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
            }
        }
    }
    let mouth_z = facefactor::synth::MOUTH_Z as f32;
    let mut opening: Vec<u32> = edges
        .iter()
        .filter(|(_, n)| **n == 1)
        .flat_map(|((a, b), _)| [*a, *b])
        .filter(|&v| {
            let p = rig.mesh.positions[v as usize];
            (p[1] - mouth_z).abs() < 5.0 && p[2] > 0.0 && p[0].abs() < 40.0
        })
        .collect();
    opening.sort_unstable();
    opening.dedup();
    assert!(opening.len() > 60, "{} vertices on the opening's edge", opening.len());
    let (skin, lips) = (Tissue::Skin.look().0, Tissue::Lips.look().0);
    // How far each vertex's albedo has gone from skin to lips (by green, where they differ most).
    let red = |v: u32| (look.surface[v as usize].albedo[1] - skin[1]) / (lips[1] - skin[1]);
    let palest = opening.iter().map(|&v| red(v)).fold(f32::MAX, f32::min);
    assert!(palest > 0.6, "a vertex on the opening's edge is only {palest:.2} of the way to vermilion");
    let corner = |name: &str| rig.mesh.positions[rig.binding.vertices[rig.binding.index_of(name).unwrap()] as usize][0];
    let widest = opening.iter().map(|&v| rig.mesh.positions[v as usize][0].abs()).fold(0.0, f32::max);
    let contour = corner("L1").abs().min(corner("L7").abs());
    assert!(widest < contour - 0.5, "the opening reaches {widest} mm, the contour's corners {contour} mm");
}
