//! What the face pass needs to know of a surface: per-vertex albedo, occlusion and gloss, and per
//! part a material (opacity, alpha mode, sidedness, base-colour texture or procedural pattern)
//! bound as group 1.

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::Gpu;
use super::resources::{self, Slot};

/// Per-vertex surface attributes, as the face shader reads them (locations 2 and 3).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct SurfaceVertex {
    /// Linear RGB.
    pub albedo: [f32; 3],
    /// Baked ambient occlusion: 1 = open sky.
    pub occlusion: f32,
    /// Texture coordinates (0..1; the texture's top row at v = 0).
    pub uv: [f32; 2],
    /// GGX roughness (perceptual, 0..1).
    pub roughness: f32,
    /// Specular reflectance at normal incidence (F0).
    pub specular: f32,
}
const _: () = assert!(std::mem::size_of::<SurfaceVertex>() == 32);

/// How a part is composited.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Blending {
    /// Drawn whole, depth-tested and written.
    Opaque,
    /// Drawn where alpha ≥ the cutoff.
    Mask(f32),
    /// Blended over what is behind, after every opaque part, back to front.
    Blend,
    /// Not drawn.
    Hidden,
}

/// One material as the renderer takes it.
#[derive(Clone, Debug)]
pub struct MaterialDesc {
    /// Multiplied into the texture's alpha (1: as the texture says).
    pub opacity: f32,
    /// How the part is composited.
    pub blending: Blending,
    /// Drawn from both sides (no back-face culling).
    pub double_sided: bool,
    /// sRGB-encoded RGBA, multiplied into the albedo.
    pub texture: Option<image::RgbaImage>,
    /// What an untextured part draws per fragment from its vertices' uv.
    pub pattern: Pattern,
}

/// A look drawn per fragment from the vertices' uv, where per-vertex colour would show the
/// triangles: a coarse shell's pupil painted per vertex is a ragged polygon.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum Pattern {
    /// The vertices' albedo as it is.
    #[default]
    Plain,
    /// Lash cards without their strand texture: opacity falls from the root (uv.y = 0) to the
    /// tip (uv.y = 1) as the strands thin out, so a card reads as lashes, not as a grey panel.
    Strands,
    /// An iris: uv is the position in the iris's plane in iris radii (linear over a triangle, so
    /// its length is exact per fragment) and the albedo is `ramp` at that radius, left to right
    /// r = 0 … 2 (sRGB, one row).
    Radial(image::RgbaImage),
}

impl Pattern {
    /// The code the shader branches on (`params.w`).
    fn code(&self) -> f32 {
        match self {
            Pattern::Plain => 0.0,
            Pattern::Strands => 1.0,
            Pattern::Radial(_) => 2.0,
        }
    }
}

/// Triangles `first..first + count` drawn with material `material`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PartDraw {
    /// The first triangle.
    pub first: u32,
    /// How many triangles.
    pub count: u32,
    /// An index into the renderer's materials.
    pub material: usize,
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct MaterialUniform {
    /// opacity, alpha cutoff (0 = none), textured (0/1), pattern (`Pattern::code`).
    params: [f32; 4],
}

pub(super) fn layout(gpu: &Gpu) -> wgpu::BindGroupLayout {
    let slots = [Slot::Uniform, Slot::Texture { filterable: true }, Slot::Sampler];
    resources::layout(gpu, "material", wgpu::ShaderStages::FRAGMENT, &slots)
}

/// The sRGB transfer function's inverse: a code in 0 … 1 as linear light.
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.040_45 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }
}

/// Linear light (clamped to 0 … 1) as an sRGB code in 0 … 1.
pub fn linear_to_srgb(c: f32) -> f32 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 }
}

/// `image` and its mipmaps down to one texel, each level a 2 × 2 box filter of the one above in
/// linear light (averaging sRGB codes would darken fine detail), so that a texture seen small is
/// its average rather than a moiré of the texels a pixel happens to hit.
fn mip_chain(image: &image::RgbaImage) -> Vec<image::RgbaImage> {
    let to_linear = |c: u8| srgb_to_linear(c as f32 / 255.0);
    let to_srgb = |c: f32| (linear_to_srgb(c) * 255.0).round() as u8;
    let mut chain = vec![image.clone()];
    while let Some(above) = chain.last().filter(|m| m.width() > 1 || m.height() > 1) {
        let (w, h) = ((above.width() / 2).max(1), (above.height() / 2).max(1));
        let level = image::RgbaImage::from_fn(w, h, |x, y| {
            let texels = [(0, 0), (1, 0), (0, 1), (1, 1)].map(|(dx, dy)| {
                above.get_pixel((2 * x + dx).min(above.width() - 1), (2 * y + dy).min(above.height() - 1))
            });
            let mean = |k: usize, f: &dyn Fn(u8) -> f32| texels.iter().map(|t| f(t[k])).sum::<f32>() / 4.0;
            let alpha = mean(3, &|a| a as f32);
            image::Rgba([
                to_srgb(mean(0, &to_linear)),
                to_srgb(mean(1, &to_linear)),
                to_srgb(mean(2, &to_linear)),
                alpha.round() as u8,
            ])
        });
        chain.push(level);
    }
    chain
}

fn upload(gpu: &Gpu, image: &image::RgbaImage) -> wgpu::TextureView {
    let size = wgpu::Extent3d { width: image.width(), height: image.height(), depth_or_array_layers: 1 };
    let chain = mip_chain(image);
    let data: Vec<u8> = chain.iter().flat_map(|m| m.as_raw().iter().copied()).collect();
    let texture = gpu.device.create_texture_with_data(
        &gpu.queue,
        &wgpu::TextureDescriptor {
            label: Some("base colour"),
            size,
            mip_level_count: chain.len() as u32,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8UnormSrgb,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        },
        wgpu::util::TextureDataOrder::LayerMajor,
        &data,
    );
    texture.create_view(&Default::default())
}

/// The bind group of each material (an untextured one samples a white texel).
pub(super) fn bind_groups(
    gpu: &Gpu,
    layout: &wgpu::BindGroupLayout,
    materials: &[MaterialDesc],
) -> Vec<wgpu::BindGroup> {
    let white = upload(gpu, &image::RgbaImage::from_pixel(1, 1, image::Rgba([255; 4])));
    let sampler = gpu.device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("base colour"),
        address_mode_u: wgpu::AddressMode::Repeat,
        address_mode_v: wgpu::AddressMode::Repeat,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Linear,
        ..Default::default()
    });
    materials
        .iter()
        .map(|m| {
            let cutoff = if let Blending::Mask(c) = m.blending { c } else { 0.0 };
            let uniform =
                MaterialUniform { params: [m.opacity, cutoff, m.texture.is_some() as u32 as f32, m.pattern.code()] };
            let buffer = gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("material"),
                contents: bytemuck::bytes_of(&uniform),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let image = match &m.pattern {
                Pattern::Radial(ramp) => Some(ramp),
                _ => m.texture.as_ref(),
            };
            let view = image.map(|t| upload(gpu, t));
            let resources = [
                buffer.as_entire_binding(),
                wgpu::BindingResource::TextureView(view.as_ref().unwrap_or(&white)),
                wgpu::BindingResource::Sampler(&sampler),
            ];
            resources::bind_group(gpu, "material", layout, &resources)
        })
        .collect()
}
