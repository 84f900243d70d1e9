//! The post-process anti-aliasing pass (`shaders/fxaa.wgsl`): one sample per pixel, then edges
//! blended along their direction. On lavapipe it is the smooth option that costs little more
//! than no anti-aliasing; 4× MSAA costs about three times as much.

use super::Gpu;
use super::resources::{self, Slot};

/// The FXAA pass: its pipeline and the sampler it reads the frame with.
pub struct Fxaa {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
}

impl Fxaa {
    /// A pass writing targets of `format` (the encoded view of the frame).
    pub fn new(gpu: &Gpu, format: wgpu::TextureFormat) -> Fxaa {
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let layout = resources::layout(gpu, "fxaa", fragment, &[Slot::Texture { filterable: true }, Slot::Sampler]);
        let pipeline = resources::fullscreen_pipeline(gpu, "fxaa.wgsl", &layout, format.into());
        let sampler = gpu.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("fxaa"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        Fxaa { pipeline, layout, sampler }
    }

    /// Filters `source` (encoded bytes as they are) into `target`.
    pub fn encode(
        &self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        source: &wgpu::TextureView,
        target: &wgpu::TextureView,
    ) {
        let resources = [wgpu::BindingResource::TextureView(source), wgpu::BindingResource::Sampler(&self.sampler)];
        let group = resources::bind_group(gpu, "fxaa", &self.layout, &resources);
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("fxaa"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &group, &[]);
        pass.draw(0..3, 0..1);
    }
}
