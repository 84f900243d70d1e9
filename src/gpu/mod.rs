//! The GPU side: a wgpu device (a real GPU when there is one, else Mesa's lavapipe), the compute
//! passes that deform the face and recompute its normals, and the render pass that draws it with
//! its overlays into an offscreen target read back as an image. Takes plain buffers; knows nothing
//! of markers or models.

mod camera;
mod renderer;

pub use camera::{Camera, View};
pub use renderer::{Background, FaceBuffers, FaceRenderer, Overlay, PendingFrame, SAMPLE_COUNTS, incident_triangles};

/// The shaders, embedded so the binary stands alone; `shaders/*.wgsl` is where they are edited.
pub const SHADERS: [(&str, &str); 4] = [
    ("deform.wgsl", include_str!("../../shaders/deform.wgsl")),
    ("normals.wgsl", include_str!("../../shaders/normals.wgsl")),
    ("face.wgsl", include_str!("../../shaders/face.wgsl")),
    ("overlay.wgsl", include_str!("../../shaders/overlay.wgsl")),
];

fn shader(name: &str) -> &'static str {
    SHADERS.iter().find(|s| s.0 == name).map(|s| s.1).expect("a shader of SHADERS")
}

#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    #[error(
        "no GPU adapter found: install a Vulkan driver (for software rendering, Mesa's lavapipe: apt-get install mesa-vulkan-drivers libvulkan1)"
    )]
    NoAdapter,
    #[error("the GPU device could not be created: {0}")]
    Device(String),
    #[error("reading back from the GPU failed: {0}")]
    Readback(String),
    #[error("a {0}×{1} image is beyond this GPU's largest texture ({2})")]
    TooLarge(u32, u32, u32),
}

/// A device and its queue.
pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter: wgpu::AdapterInfo,
}

impl Gpu {
    /// Prefers a discrete, then an integrated GPU; falls back to a CPU implementation (lavapipe).
    pub fn new() -> Result<Gpu, GpuError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle());
        let adapters = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
        let rank = |t: wgpu::DeviceType| match t {
            wgpu::DeviceType::DiscreteGpu => 0,
            wgpu::DeviceType::IntegratedGpu => 1,
            wgpu::DeviceType::VirtualGpu => 2,
            wgpu::DeviceType::Cpu => 3,
            wgpu::DeviceType::Other => 4,
        };
        let adapter = adapters.into_iter().min_by_key(|a| rank(a.get_info().device_type)).ok_or(GpuError::NoAdapter)?;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("facefactor"),
            required_features: wgpu::Features::empty(),
            required_limits: wgpu::Limits::default(),
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device(e.to_string()))?;
        Ok(Gpu { device, queue, adapter: adapter.get_info() })
    }

    /// "llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu)".
    pub fn describe(&self) -> String {
        format!("{} ({:?}, {:?})", self.adapter.name, self.adapter.backend, self.adapter.device_type)
    }
}
