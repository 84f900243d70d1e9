//! The key light's shadow (`shaders/shadow.wgsl`): each frame, the deformed mesh's depth seen
//! from the key light, then for each vertex how much of that light reaches it, so that the lips,
//! teeth and cheeks shade the inside of an open mouth, and the nose and jaw cast their shadows,
//! as a lamp would. Baked occlusion only dims a cavity by how much sky it sees; it cannot tell
//! which side the lamp is on.

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::resources::{self, Slot};
use super::{Gpu, shader};

/// The key light's direction toward the light, in mesh coordinates (+y up, +z out of the face):
/// above and to the face's right, as a portrait's main lamp.
pub const KEY_LIGHT: glam::Vec3 = glam::Vec3::new(-0.45, 0.55, 0.70);
/// Texels along each side of the map. A texel is about 0.4 mm on the default head: the filtered
/// edge, about five texels, is the penumbra of a lamp of some size.
const SIZE: u32 = 1024;
const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// How far the mesh may move out of its rest bounds (jaw, lips, eyes), as a share of their radius.
const MARGIN: f32 = 1.15;
const WORKGROUP: u32 = 64;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct LightUniform {
    view_proj: [[f32; 4]; 4],
    /// xyz: toward the light, unit length.
    direction: [f32; 4],
    /// x: one texel in mesh units (receivers look the map up a few texels off their surface, so
    /// a surface does not shadow itself); y: one texel in the map's coordinates (0 … 1).
    params: [f32; 4],
}

/// The key light's shadow map: the pass that casts it and what the face pass reads it with.
pub struct KeyShadow {
    cast_pipeline: wgpu::RenderPipeline,
    cast_group: wgpu::BindGroup,
    visibility_pipeline: wgpu::ComputePipeline,
    visibility_group: wgpu::BindGroup,
    depth: wgpu::TextureView,
    vertex_count: u32,
    /// Whether the map is drawn; off, every vertex sees all of the light.
    pub(super) on: bool,
    /// How much of the key light reaches each vertex (f32): a vertex buffer of the face pass.
    pub(super) seen: wgpu::Buffer,
    /// The light's uniform, for the face pass (its direction).
    pub(super) light_layout: wgpu::BindGroupLayout,
    pub(super) light_group: wgpu::BindGroup,
}

impl KeyShadow {
    /// A map that covers the sphere round the rest mesh's bounds `lo`–`hi`, with some room to move;
    /// `positions` and `normals` are the deformed mesh's (vec4 per vertex).
    pub fn new(
        gpu: &Gpu,
        (lo, hi): (glam::Vec3, glam::Vec3),
        positions: &wgpu::Buffer,
        normals: &wgpu::Buffer,
        vertex_count: u32,
    ) -> KeyShadow {
        let centre = 0.5 * (lo + hi);
        let radius = (0.5 * (hi - lo).length() * MARGIN).max(f32::MIN_POSITIVE);
        let key = KEY_LIGHT.normalize();
        let view = glam::camera::rh::view::look_at_mat4(centre + 2.0 * radius * key, centre, glam::Vec3::Y);
        let proj = glam::camera::rh::proj::directx::orthographic(-radius, radius, -radius, radius, 0.0, 4.0 * radius);
        let uniform = LightUniform {
            view_proj: (proj * view).to_cols_array_2d(),
            direction: key.extend(0.0).to_array(),
            params: [2.0 * radius / SIZE as f32, 1.0 / SIZE as f32, 0.0, 0.0],
        };
        let light = gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("key light"),
            contents: bytemuck::bytes_of(&uniform),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let seen = gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("key light seen"),
            contents: bytemuck::cast_slice(&vec![1.0f32; vertex_count.max(1) as usize]),
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_DST,
        });
        let depth = gpu
            .device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some("key shadow"),
                size: wgpu::Extent3d { width: SIZE, height: SIZE, depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            })
            .create_view(&Default::default());
        // Bilinear comparison: each lookup is already a 2 × 2 percentage-closer filter.
        let sampler = gpu.device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("key shadow"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        let cast_layout = resources::layout(gpu, "key shadow cast", wgpu::ShaderStages::VERTEX, &[Slot::Uniform]);
        let light_layout = resources::layout(gpu, "key light", wgpu::ShaderStages::FRAGMENT, &[Slot::Uniform]);
        let visibility_layout = resources::layout(
            gpu,
            "key light seen",
            wgpu::ShaderStages::COMPUTE,
            &[
                Slot::Uniform,
                Slot::Storage,
                Slot::Storage,
                Slot::StorageWritable,
                Slot::DepthTexture,
                Slot::ComparisonSampler,
            ],
        );
        let cast_group = resources::buffer_group(gpu, "key shadow cast", &cast_layout, &[&light]);
        let light_group = resources::buffer_group(gpu, "key light", &light_layout, &[&light]);
        let seen_resources = [
            light.as_entire_binding(),
            positions.as_entire_binding(),
            normals.as_entire_binding(),
            seen.as_entire_binding(),
            wgpu::BindingResource::TextureView(&depth),
            wgpu::BindingResource::Sampler(&sampler),
        ];
        let visibility_group = resources::bind_group(gpu, "key light seen", &visibility_layout, &seen_resources);
        let module = gpu.device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("shadow.wgsl"),
            source: wgpu::ShaderSource::Wgsl(shader("shadow.wgsl").into()),
        });
        let pipeline_layout = |label, layout: &wgpu::BindGroupLayout| {
            gpu.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(label),
                bind_group_layouts: &[Some(layout)],
                immediate_size: 0,
            })
        };
        let cast_pipeline = gpu.device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("key shadow cast"),
            layout: Some(&pipeline_layout("key shadow cast", &cast_layout)),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: 16,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x4],
                })],
            },
            // Both sides cast: shells such as the lids and lips are open surfaces.
            primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
            depth_stencil: Some(wgpu::DepthStencilState {
                format: FORMAT,
                depth_write_enabled: Some(true),
                depth_compare: Some(wgpu::CompareFunction::LessEqual),
                stencil: Default::default(),
                bias: wgpu::DepthBiasState { constant: 0, slope_scale: 1.5, clamp: 0.0 },
            }),
            multisample: Default::default(),
            fragment: None,
            multiview_mask: None,
            cache: None,
        });
        let visibility_pipeline = gpu.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("key light seen"),
            layout: Some(&pipeline_layout("key light seen", &visibility_layout)),
            module: &module,
            entry_point: Some("cs_visibility"),
            compilation_options: Default::default(),
            cache: None,
        });
        KeyShadow {
            cast_pipeline,
            cast_group,
            visibility_pipeline,
            visibility_group,
            depth,
            vertex_count,
            on: false,
            seen,
            light_layout,
            light_group,
        }
    }

    /// Turns the shadow on or off; off, every vertex sees all of the light.
    pub fn set(&mut self, gpu: &Gpu, on: bool) {
        if self.on && !on {
            gpu.queue.write_buffer(&self.seen, 0, bytemuck::cast_slice(&vec![1.0f32; self.vertex_count as usize]));
        }
        self.on = on;
    }

    /// Draws the depth of the triangles in `ranges` (index ranges of the opaque parts) into the
    /// map, then finds how much light each vertex receives. Runs after the deformation.
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        positions: &wgpu::Buffer,
        indices: &wgpu::Buffer,
        ranges: impl Iterator<Item = std::ops::Range<u32>>,
    ) {
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("key shadow cast"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.depth,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(&self.cast_pipeline);
            pass.set_bind_group(0, &self.cast_group, &[]);
            pass.set_vertex_buffer(0, positions.slice(..));
            pass.set_index_buffer(indices.slice(..), wgpu::IndexFormat::Uint32);
            for range in ranges {
                pass.draw_indexed(range, 0, 0..1);
            }
        }
        let mut pass = encoder
            .begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("key light seen"), timestamp_writes: None });
        pass.set_pipeline(&self.visibility_pipeline);
        pass.set_bind_group(0, &self.visibility_group, &[]);
        pass.dispatch_workgroups(self.vertex_count.div_ceil(WORKGROUP), 1, 1);
    }
}

#[cfg(test)]
mod tests {
    use std::mem::{offset_of, size_of};

    use super::super::{shader, wgsl_layout};
    use super::LightUniform;

    #[test]
    fn the_light_uniform_matches_its_wgsl_layout() {
        let light = wgsl_layout(shader("shadow.wgsl"), "Light");
        let rust = [
            ("view_proj", offset_of!(LightUniform, view_proj)),
            ("direction", offset_of!(LightUniform, direction)),
            ("params", offset_of!(LightUniform, params)),
        ];
        assert_eq!(light.0 as usize, size_of::<LightUniform>());
        assert_eq!(light.1, rust.map(|(n, o)| (n.to_string(), o as u32)));
    }
}
