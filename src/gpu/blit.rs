//! Shows an offscreen image in a region of a window's frame, texel for texel: one triangle, one
//! texel fetch per pixel (on lavapipe far cheaper than a filtered, colour-converted UI image).

use super::{Gpu, shader};

pub struct Blit {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    params: wgpu::Buffer,
    group: Option<wgpu::BindGroup>,
    region: ([u32; 2], [u32; 2]),
}

impl Blit {
    /// A blit into targets of `format`. The source's values are written as they are: give an
    /// sRGB-decoding view for an sRGB target, the raw (encoded) view for a plain one.
    pub fn new(gpu: &Gpu, format: wgpu::TextureFormat) -> Blit {
        Blit::with_blend(gpu, format, None)
    }

    /// A blit that composites a premultiplied-alpha source over what the target holds (a layer
    /// painted once and shown over changing content).
    pub fn over(gpu: &Gpu, format: wgpu::TextureFormat) -> Blit {
        Blit::with_blend(gpu, format, Some(wgpu::BlendState::PREMULTIPLIED_ALPHA_BLENDING))
    }

    /// A blit that composites the source beneath what the target holds, by the target's alpha
    /// (a face shown through the holes of a layer of panels already copied into the frame).
    pub fn under(gpu: &Gpu, format: wgpu::TextureFormat) -> Blit {
        let under = wgpu::BlendComponent {
            src_factor: wgpu::BlendFactor::OneMinusDstAlpha,
            dst_factor: wgpu::BlendFactor::One,
            operation: wgpu::BlendOperation::Add,
        };
        Blit::with_blend(gpu, format, Some(wgpu::BlendState { color: under, alpha: under }))
    }

    fn with_blend(gpu: &Gpu, format: wgpu::TextureFormat, blend: Option<wgpu::BlendState>) -> Blit {
        let module = gpu.device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("blit.wgsl"),
            source: wgpu::ShaderSource::Wgsl(shader("blit.wgsl").into()),
        });
        let layout = gpu.device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("blit"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let pipeline_layout = gpu.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("blit"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = gpu.device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("blit"),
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
                targets: &[Some(wgpu::ColorTargetState { format, blend, write_mask: wgpu::ColorWrites::ALL })],
            }),
            multiview_mask: None,
            cache: None,
        });
        let params = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("blit params"),
            size: 16,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Blit { pipeline, layout, params, group: None, region: ([0; 2], [0; 2]) }
    }

    /// Shows `source` with its top-left texel at `origin` (target pixels) over `size` pixels.
    pub fn set_source(&mut self, gpu: &Gpu, source: &wgpu::TextureView, origin: [u32; 2], size: [u32; 2]) {
        gpu.queue.write_buffer(&self.params, 0, bytemuck::cast_slice(&[origin[0] as f32, origin[1] as f32, 0.0, 0.0]));
        self.group = Some(gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("blit"),
            layout: &self.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(source) },
                wgpu::BindGroupEntry { binding: 1, resource: self.params.as_entire_binding() },
            ],
        }));
        self.region = (origin, size);
    }

    /// Draws the source into its region of a target of `target` size (clipped to it).
    pub fn draw(&self, pass: &mut wgpu::RenderPass, target: [u32; 2]) {
        let Some(group) = &self.group else { return };
        let ([x, y], [w, h]) = self.region;
        let (w, h) = (w.min(target[0].saturating_sub(x)), h.min(target[1].saturating_sub(y)));
        if w == 0 || h == 0 {
            return;
        }
        pass.set_viewport(x as f32, y as f32, w as f32, h as f32, 0.0, 1.0);
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, group, &[]);
        pass.draw(0..3, 0..1);
    }
}
