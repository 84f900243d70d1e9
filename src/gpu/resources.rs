//! The building blocks every pass shares: bind-group layouts and bind groups written as short
//! lists (binding i is the list's i-th entry, as the shaders number them), storage buffers, and
//! the pipeline of a full-screen pass (one triangle, no vertex buffers).

use wgpu::util::DeviceExt;

use super::{Gpu, shader};

/// What a binding holds, as the shader declares it.
#[derive(Clone, Copy, Debug)]
pub(super) enum Slot {
    Uniform,
    Storage,
    StorageWritable,
    /// A 2D float texture, filterable or not.
    Texture {
        filterable: bool,
    },
    /// A 2D depth texture, sampled with a comparison sampler.
    DepthTexture,
    Sampler,
    ComparisonSampler,
}

impl Slot {
    fn binding_type(self) -> wgpu::BindingType {
        let buffer = |ty| wgpu::BindingType::Buffer { ty, has_dynamic_offset: false, min_binding_size: None };
        let texture = |sample_type| wgpu::BindingType::Texture {
            sample_type,
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        };
        match self {
            Slot::Uniform => buffer(wgpu::BufferBindingType::Uniform),
            Slot::Storage => buffer(wgpu::BufferBindingType::Storage { read_only: true }),
            Slot::StorageWritable => buffer(wgpu::BufferBindingType::Storage { read_only: false }),
            Slot::Texture { filterable } => texture(wgpu::TextureSampleType::Float { filterable }),
            Slot::DepthTexture => texture(wgpu::TextureSampleType::Depth),
            Slot::Sampler => wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
            Slot::ComparisonSampler => wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
        }
    }
}

/// A layout of `slots`, each seen by the `visibility` stages.
pub(super) fn layout(gpu: &Gpu, label: &str, visibility: wgpu::ShaderStages, slots: &[Slot]) -> wgpu::BindGroupLayout {
    let entries: Vec<wgpu::BindGroupLayoutEntry> = slots
        .iter()
        .enumerate()
        .map(|(i, slot)| wgpu::BindGroupLayoutEntry {
            binding: i as u32,
            visibility,
            ty: slot.binding_type(),
            count: None,
        })
        .collect();
    gpu.device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some(label), entries: &entries })
}

/// A bind group of `resources` in the layout's order.
pub(super) fn bind_group(
    gpu: &Gpu,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    resources: &[wgpu::BindingResource],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = resources
        .iter()
        .enumerate()
        .map(|(i, resource)| wgpu::BindGroupEntry { binding: i as u32, resource: resource.clone() })
        .collect();
    gpu.device.create_bind_group(&wgpu::BindGroupDescriptor { label: Some(label), layout, entries: &entries })
}

/// A bind group of whole buffers in the layout's order.
pub(super) fn buffer_group(
    gpu: &Gpu,
    label: &str,
    layout: &wgpu::BindGroupLayout,
    buffers: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    let resources: Vec<wgpu::BindingResource> = buffers.iter().map(|b| b.as_entire_binding()).collect();
    bind_group(gpu, label, layout, &resources)
}

/// A storage buffer holding `contents`, with `extra` usages.
pub(super) fn storage(gpu: &Gpu, label: &str, contents: &[u8], extra: wgpu::BufferUsages) -> wgpu::Buffer {
    gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents,
        usage: wgpu::BufferUsages::STORAGE | extra,
    })
}

/// Shader `shaders/NAME` (with the common prelude) as a module, and a pipeline layout of one
/// bind group of `layout`: what a single-group pass is built from.
fn module_and_layout(
    gpu: &Gpu,
    name: &str,
    layout: &wgpu::BindGroupLayout,
) -> (wgpu::ShaderModule, wgpu::PipelineLayout) {
    let module = gpu.device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(name),
        source: wgpu::ShaderSource::Wgsl(shader(name).into()),
    });
    let pipeline_layout = gpu.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(name),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    (module, pipeline_layout)
}

/// The compute pipeline of `shaders/NAME`'s `main`, one bind group of `layout`.
pub(super) fn compute_pipeline(gpu: &Gpu, name: &str, layout: &wgpu::BindGroupLayout) -> wgpu::ComputePipeline {
    let (module, pipeline_layout) = module_and_layout(gpu, name, layout);
    gpu.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(name),
        layout: Some(&pipeline_layout),
        module: &module,
        entry_point: Some("main"),
        compilation_options: Default::default(),
        cache: None,
    })
}

/// The pipeline of a full-screen pass: `shaders/NAME` with `vs_main` (the full-screen triangle)
/// and `fs_main`, one bind group of `layout`, drawing into `target`.
pub(super) fn fullscreen_pipeline(
    gpu: &Gpu,
    name: &str,
    layout: &wgpu::BindGroupLayout,
    target: wgpu::ColorTargetState,
) -> wgpu::RenderPipeline {
    let (module, pipeline_layout) = module_and_layout(gpu, name, layout);
    gpu.device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(name),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: Default::default(),
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[Some(target)],
        }),
        multiview_mask: None,
        cache: None,
    })
}
