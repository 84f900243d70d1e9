//! Materials as mesh files declare them: an OBJ's MTL (`Kd`, `d`, `Tr`, `map_Kd`) and glTF's PBR base colour
//! (factor, texture), alpha mode and sidedness. What the renderer makes of a material that says
//! nothing useful (a grey placeholder) is decided later, by name (`appearance`).

use std::path::Path;

use super::RigError;

/// How a material's alpha is used (glTF's `alphaMode`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AlphaMode {
    /// Alpha ignored.
    Opaque,
    /// Drawn where alpha ≥ the cutoff, not at all elsewhere.
    Mask(f32),
    /// Blended over what is behind it.
    Blend,
}

/// One material of a mesh file.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Its name in the file.
    pub name: String,
    /// Linear RGBA base colour, when the file gives one (alpha: opacity).
    pub base_color: Option<[f32; 4]>,
    /// The base-colour texture (sRGB-encoded RGBA), sampled with the mesh's UVs.
    pub texture: Option<image::RgbaImage>,
    /// How its alpha is used.
    pub alpha_mode: AlphaMode,
    /// `None` where the format does not say (OBJ): drawn from both sides.
    pub double_sided: Option<bool>,
}

impl Material {
    /// A material with nothing but its name: opaque, the look's colours.
    pub fn named(name: &str) -> Material {
        Material {
            name: name.into(),
            base_color: None,
            texture: None,
            alpha_mode: AlphaMode::Opaque,
            double_sided: None,
        }
    }
}

/// Reads an MTL file: `newmtl`, `Kd` (diffuse colour), `d` (opacity), `Tr` (transparency,
/// 1 − d) and `map_Kd` (a diffuse texture beside the MTL, multiplied by `Kd` as the format says).
/// A material with opacity below 1 is blended. A texture that cannot be read is an error naming
/// the MTL's line and the image.
pub fn read_mtl(path: &Path) -> Result<Vec<Material>, RigError> {
    let text = crate::text::read(path).map_err(|e| RigError::Io { path: path.into(), error: e })?;
    let (mut materials, maps) = parse_mtl(&text, path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    for map in maps {
        let file = dir.join(&map.file);
        let image = image::open(&file).map_err(|e| {
            let why = match e {
                image::ImageError::Limits(_) => {
                    let size = image::image_dimensions(&file).map_or_else(|_| String::new(), |(w, h)| format!("{w}×{h}: "));
                    format!("{size}too large to decode within the image reader's memory limit; scale it down, e.g. to 4096×4096")
                }
                e => e.to_string(),
            };
            RigError::Mesh { path: path.into(), line: Some(map.line), message: format!("`map_Kd` {}: {why}", file.display()) }
        })?;
        materials[map.material].texture = Some(image.to_rgba8());
    }
    Ok(materials)
}

/// A `map_Kd` line: which material, the image's file name (relative to the MTL) and the line.
pub(crate) struct TextureMap {
    pub material: usize,
    pub file: String,
    pub line: usize,
}

/// The MTL's materials and their `map_Kd` images (to be read beside the MTL).
pub(crate) fn parse_mtl(text: &str, path: &Path) -> Result<(Vec<Material>, Vec<TextureMap>), RigError> {
    let err = |line: usize, message: String| RigError::Mesh { path: path.into(), line: Some(line), message };
    let mut out: Vec<Material> = Vec::new();
    let mut maps: Vec<TextureMap> = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line_no = n + 1;
        let line = line.split('#').next().unwrap_or("");
        let mut words = line.split_whitespace();
        let Some(tag) = words.next() else { continue };
        let numbers = |words: std::str::SplitWhitespace, want: usize| -> Result<Vec<f32>, RigError> {
            let values: Vec<f32> = words
                .take(want)
                .map(|w| w.parse::<f32>().ok().filter(|v| v.is_finite()))
                .collect::<Option<_>>()
                .ok_or_else(|| err(line_no, format!("`{tag}` needs numbers")))?;
            if values.is_empty() {
                return Err(err(line_no, format!("`{tag}` needs a value")));
            }
            Ok(values)
        };
        if tag == "newmtl" {
            out.push(Material::named(&words.collect::<Vec<_>>().join(" ")));
            continue;
        }
        let Some(current) = out.last_mut() else { continue };
        let opacity = |m: &mut Material, d: f32| {
            let d = d.clamp(0.0, 1.0);
            let mut c = m.base_color.unwrap_or([1.0; 4]);
            c[3] = d;
            m.base_color = Some(c);
            m.alpha_mode = if d < 1.0 { AlphaMode::Blend } else { AlphaMode::Opaque };
        };
        match tag {
            "Kd" => {
                let v = numbers(words, 3)?;
                // `Kd r` alone means grey.
                let [r, g, b] = if v.len() == 3 { [v[0], v[1], v[2]] } else { [v[0]; 3] };
                let a = current.base_color.map_or(1.0, |c| c[3]);
                current.base_color = Some([r, g, b, a]);
            }
            "d" => opacity(current, numbers(words, 1)?[0]),
            "Tr" => opacity(current, 1.0 - numbers(words, 1)?[0]),
            "map_Kd" => {
                let file = map_file(words).ok_or_else(|| err(line_no, "`map_Kd` needs an image file".into()))?;
                let material = out.len() - 1;
                maps.retain(|m| m.material != material);
                maps.push(TextureMap { material, file, line: line_no });
            }
            _ => {}
        }
    }
    Ok((out, maps))
}

/// The image file of a texture statement, after its options (`-s 1 1 1`, `-clamp on`, …: an
/// option takes the numbers and on/off words that follow it). File names may hold spaces.
fn map_file(words: std::str::SplitWhitespace) -> Option<String> {
    let mut rest: Vec<&str> = Vec::new();
    let mut in_option = false;
    for w in words {
        let option = rest.is_empty() && w.len() > 1 && w.starts_with('-') && w.as_bytes()[1].is_ascii_alphabetic();
        let argument = rest.is_empty() && in_option && (w.parse::<f32>().is_ok() || w == "on" || w == "off");
        if option {
            in_option = true;
        } else if !argument {
            in_option = false;
            rest.push(w);
        }
    }
    (!rest.is_empty()).then(|| rest.join(" "))
}

/// glTF materials (PBR metallic-roughness base colour, alpha, sidedness), in the file's order.
pub(crate) fn gltf_material(material: &gltf::Material, images: &[Option<image::RgbaImage>]) -> Material {
    let pbr = material.pbr_metallic_roughness();
    let texture = pbr
        .base_color_texture()
        .and_then(|info| images.get(info.texture().source().index()))
        .and_then(|image| image.clone());
    Material {
        name: material.name().unwrap_or("").to_string(),
        base_color: Some(pbr.base_color_factor()),
        texture,
        alpha_mode: match material.alpha_mode() {
            gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
            gltf::material::AlphaMode::Mask => AlphaMode::Mask(material.alpha_cutoff().unwrap_or(0.5)),
            gltf::material::AlphaMode::Blend => AlphaMode::Blend,
        },
        double_sided: Some(material.double_sided()),
    }
}
