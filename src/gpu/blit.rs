//! Shows an offscreen image in a region of a window's frame, texel for texel: one triangle, one
//! texel fetch per pixel (on lavapipe far cheaper than a filtered, colour-converted UI image).

use super::Gpu;
use super::resources::{self, Slot};

/// The pass that copies the face's image into its region of the window (see the module).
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
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let layout = resources::layout(gpu, "blit", fragment, &[Slot::Texture { filterable: false }, Slot::Uniform]);
        let target = wgpu::ColorTargetState { format, blend, write_mask: wgpu::ColorWrites::ALL };
        let pipeline = resources::fullscreen_pipeline(gpu, "blit.wgsl", &layout, target);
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
        let resources = [wgpu::BindingResource::TextureView(source), self.params.as_entire_binding()];
        self.group = Some(resources::bind_group(gpu, "blit", &self.layout, &resources));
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
