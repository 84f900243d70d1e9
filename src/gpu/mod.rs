//! The GPU side: a wgpu device (a real GPU when there is one, else Mesa's lavapipe), the compute
//! passes that deform the face and recompute its normals, and the render pass that draws it with
//! its overlays into an offscreen target read back as an image. Takes plain buffers; knows nothing
//! of markers or models.

#![warn(missing_docs)]

mod blit;
mod camera;
mod deform;
mod fxaa;
mod material;
mod renderer;
mod resources;
mod shadow;

pub use blit::Blit;
pub use camera::{Camera, Shot, View};
pub use deform::{Carry, Pose, Tuck, incident_triangles};
pub use material::{Blending, MaterialDesc, PartDraw, Pattern, SurfaceVertex, linear_to_srgb, srgb_to_linear};
pub use renderer::{
    Background, Canvas, Deformed, DrawnFace, FaceBuffers, FaceRenderer, Overlay, PendingFrame, SAMPLE_COUNTS,
    max_factors,
};
pub use shadow::KEY_LIGHT;

/// What the shaders share (`shaders/common.wgsl`), prepended to each when it is loaded.
pub const COMMON: &str = include_str!("../../shaders/common.wgsl");

/// The shaders, embedded so the binary stands alone; `shaders/*.wgsl` is where they are edited.
pub const SHADERS: [(&str, &str); 7] = [
    ("deform.wgsl", include_str!("../../shaders/deform.wgsl")),
    ("normals.wgsl", include_str!("../../shaders/normals.wgsl")),
    ("face.wgsl", include_str!("../../shaders/face.wgsl")),
    ("overlay.wgsl", include_str!("../../shaders/overlay.wgsl")),
    ("blit.wgsl", include_str!("../../shaders/blit.wgsl")),
    ("fxaa.wgsl", include_str!("../../shaders/fxaa.wgsl")),
    ("shadow.wgsl", include_str!("../../shaders/shadow.wgsl")),
];

/// Shader `name` as it is compiled: [`COMMON`] and then the file's own source.
pub fn shader(name: &str) -> &'static str {
    static COMPOSED: std::sync::OnceLock<Vec<String>> = std::sync::OnceLock::new();
    let composed = COMPOSED.get_or_init(|| SHADERS.iter().map(|(_, source)| format!("{COMMON}\n{source}")).collect());
    let index = SHADERS.iter().position(|s| s.0 == name).expect("a shader of SHADERS");
    &composed[index]
}

/// The byte size and the member offsets of struct `name` in shader `source` as naga lays it
/// out: what a Rust mirror of a uniform must match.
#[cfg(test)]
fn wgsl_layout(source: &str, name: &str) -> (u32, Vec<(String, u32)>) {
    let module = naga::front::wgsl::parse_str(source).expect("the shader parses");
    let (_, ty) = module.types.iter().find(|(_, t)| t.name.as_deref() == Some(name)).expect("the struct is declared");
    let naga::TypeInner::Struct { members, span } = &ty.inner else { panic!("{name} is not a struct") };
    (*span, members.iter().map(|m| (m.name.clone().unwrap_or_default(), m.offset)).collect())
}

/// What can go wrong on the GPU side.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// wgpu found no adapter at all, not even a CPU one.
    #[error(
        "no GPU adapter found: install a Vulkan driver (for software rendering, Mesa's lavapipe: apt-get install mesa-vulkan-drivers libvulkan1)"
    )]
    NoAdapter,
    /// The adapter refused the device (the driver's words).
    #[error("the GPU device could not be created: {0}")]
    Device(String),
    /// Mapping a readback buffer failed.
    #[error("reading back from the GPU failed: {0}")]
    Readback(String),
    /// An image wider or taller than the device's largest 2D texture (width, height, limit).
    #[error("a {0}×{1} image is beyond this GPU's largest texture ({2})")]
    TooLarge(u32, u32, u32),
}

/// A device and its queue.
pub struct Gpu {
    /// The device every buffer, texture and pipeline is made on.
    pub device: wgpu::Device,
    /// Its queue, that every pass is submitted to.
    pub queue: wgpu::Queue,
    /// Kept for a window's surface capabilities.
    pub adapter: wgpu::Adapter,
}

impl Gpu {
    /// Prefers a discrete, then an integrated GPU; falls back to a CPU implementation (lavapipe).
    pub fn new() -> Result<Gpu, GpuError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle());
        Gpu::choose(&instance, None)
    }

    /// The same choice among the adapters that can present to `surface` (a window).
    pub fn for_surface(instance: &wgpu::Instance, surface: &wgpu::Surface) -> Result<Gpu, GpuError> {
        Gpu::choose(instance, Some(surface))
    }

    /// Whether the adapter [`Gpu::new`] would choose is a CPU implementation (lavapipe, SwiftShader),
    /// found without opening a device.
    pub fn preferred_is_cpu() -> Result<bool, GpuError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle());
        let adapter = Gpu::preferred(&instance, None)?;
        Ok(adapter.get_info().device_type == wgpu::DeviceType::Cpu)
    }

    fn choose(instance: &wgpu::Instance, surface: Option<&wgpu::Surface>) -> Result<Gpu, GpuError> {
        Gpu::open(Gpu::preferred(instance, surface)?)
    }

    fn preferred(instance: &wgpu::Instance, surface: Option<&wgpu::Surface>) -> Result<wgpu::Adapter, GpuError> {
        let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
        let rank = |t: wgpu::DeviceType| match t {
            wgpu::DeviceType::DiscreteGpu => 0,
            wgpu::DeviceType::IntegratedGpu => 1,
            wgpu::DeviceType::VirtualGpu => 2,
            wgpu::DeviceType::Cpu => 3,
            wgpu::DeviceType::Other => 4,
        };
        adapters
            .into_iter()
            .filter(|a| surface.is_none_or(|s| a.is_surface_supported(s)))
            .min_by_key(|a| rank(a.get_info().device_type))
            .ok_or(GpuError::NoAdapter)
    }

    fn open(adapter: wgpu::Adapter) -> Result<Gpu, GpuError> {
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("facefactor"),
            required_features: wgpu::Features::empty(),
            // The adapter's own limits: lavapipe and GPUs allow larger textures than the defaults
            // (8192), and `--size` goes up to 16384.
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device(e.to_string()))?;
        Ok(Gpu { device, queue, adapter })
    }

    /// Whether this is a CPU implementation (lavapipe, SwiftShader).
    pub fn is_cpu(&self) -> bool {
        self.info().device_type == wgpu::DeviceType::Cpu
    }

    /// The adapter's name, driver and kind.
    pub fn info(&self) -> wgpu::AdapterInfo {
        self.adapter.get_info()
    }

    /// "llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu)".
    pub fn describe(&self) -> String {
        let info = self.info();
        format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type)
    }
}

/// Maps `buffer` for reading, waits, and copies its bytes out.
pub(crate) fn map_read(gpu: &Gpu, buffer: &wgpu::Buffer) -> Result<Vec<u8>, GpuError> {
    let (tx, rx) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    gpu.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| GpuError::Readback(e.to_string()))?;
    rx.recv().map_err(|e| GpuError::Readback(e.to_string()))?.map_err(|e| GpuError::Readback(e.to_string()))?;
    let bytes = buffer.get_mapped_range(..).map_err(|e| GpuError::Readback(e.to_string()))?.to_vec();
    buffer.unmap();
    Ok(bytes)
}

/// Copies an RGBA8 or BGRA8 texture (one sample, `COPY_SRC`) back as RGBA: what a window shows,
/// for screenshots.
pub fn read_texture(gpu: &Gpu, texture: &wgpu::Texture) -> Result<image::RgbaImage, GpuError> {
    use wgpu::TextureFormat as F;
    let swap = match texture.format() {
        F::Rgba8Unorm | F::Rgba8UnormSrgb => false,
        F::Bgra8Unorm | F::Bgra8UnormSrgb => true,
        other => return Err(GpuError::Readback(format!("cannot read back a {other:?} texture"))),
    };
    let (width, height) = (texture.width(), texture.height());
    let row = width * 4;
    let padded_row = row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("texture readback"),
        size: padded_row as u64 * height as u64,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(padded_row), rows_per_image: None },
        },
        texture.size(),
    );
    gpu.queue.submit([encoder.finish()]);
    let bytes = map_read(gpu, &buffer)?;
    let mut pixels = Vec::with_capacity((row * height) as usize);
    for r in bytes.chunks_exact(padded_row as usize) {
        pixels.extend_from_slice(&r[..row as usize]);
    }
    if swap {
        pixels.chunks_exact_mut(4).for_each(|p| p.swap(0, 2));
    }
    Ok(image::RgbaImage::from_raw(width, height, pixels).expect("width × height × 4 bytes"))
}
