//! The face on the GPU: buffers, the deform and normals compute passes, the key light's shadow
//! map, the lit render pass with 4× MSAA and depth, the overlays, and the readback of the
//! resolved image.

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::deform::{Carry, Deformation, Pose, Tuck};
use super::material::{self, Blending, MaterialDesc, PartDraw, SurfaceVertex};
use super::resources::{self, Slot, storage};
use super::shadow::KeyShadow;
use super::{Camera, Gpu, GpuError, map_read, shader};

/// Up to this many factors fit the deform pass's parameter block.
/// The most factors a mesh of `vertices` can be deformed with on `gpu`: its basis (a vec4 per
/// vertex and factor) must fit one storage binding.
pub fn max_factors(gpu: &Gpu, vertices: usize) -> usize {
    let binding = gpu.device.limits().max_storage_buffer_binding_size as usize;
    binding / (vertices.max(1) * 16)
}
/// The sample counts every adapter supports for these formats: 1, or 4× MSAA.
pub const SAMPLE_COUNTS: [u32; 2] = [1, 4];
const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// The colour target viewed without sRGB decoding.
const ENCODED_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// What the renderer draws: the rest mesh, its surface, its parts and its factor basis.
pub struct FaceBuffers<'a> {
    /// The rest positions.
    pub positions: &'a [[f32; 3]],
    /// Vertex indices, counter-clockwise seen from outside.
    pub triangles: &'a [[u32; 3]],
    /// The vertices that the last ones copy at texture seams (see `rig::Mesh::copied_from`).
    pub copied_from: &'a [u32],
    /// Each vertex's surface: albedo, occlusion, texture coordinates, roughness, specular.
    pub surface: &'a [SurfaceVertex],
    /// The materials `parts` refer to.
    pub materials: &'a [MaterialDesc],
    /// Runs of triangles and their materials; triangles in no part are not drawn.
    pub parts: &'a [PartDraw],
    /// `basis[v * factors + k]`.
    pub basis: &'a [[f32; 3]],
    /// The change of each vertex's occlusion per σ of each factor, as `basis` (empty: none).
    pub occlusion_motion: &'a [f32],
    /// How many factors `basis` holds per vertex.
    pub factors: usize,
    /// How each vertex moves with the eyes, lids and head (empty: it does not).
    pub carriage: &'a [Carry],
    /// How each vertex follows the labiodental contact (empty: none does).
    pub tucks: &'a [Tuck],
}

/// The deformation as the GPU computed it, per vertex.
#[derive(Clone, Debug)]
pub struct Deformed {
    /// Deformed positions (mesh coordinates).
    pub positions: Vec<[f32; 3]>,
    /// Their unit normals, recomputed from the deformed triangles.
    pub normals: Vec<[f32; 3]>,
    /// Each vertex's occlusion at the factors' values.
    pub occlusion: Vec<f32>,
}

/// Things drawn over the face: dots (markers) and line segments, in mesh coordinates.
#[derive(Clone, Debug, Default)]
pub struct Overlay {
    /// Position and linear RGBA colour.
    pub dots: Vec<([f32; 3], [f32; 4])>,
    /// Segments as pairs of consecutive (position, colour) entries.
    pub lines: Vec<([f32; 3], [f32; 4])>,
    /// Dot diameter in pixels.
    pub dot_px: f32,
    /// How far overlays are lifted toward the eye (mesh units), so the skin does not cover them.
    pub lift: f32,
}

/// What shows where the face does not.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Background {
    /// Linear RGB.
    Color([f32; 3]),
    /// Alpha 0 (PNGs keep it; a video has none).
    Transparent,
}

/// The picture a frame is drawn into, the same for every frame of a sequence: its size in
/// pixels and what shows where the face does not.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Canvas {
    /// Width and height in pixels.
    pub size: (u32, u32),
    /// What shows where the face does not.
    pub background: Background,
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct CameraUniform {
    view_proj: [[f32; 4]; 4],
    eye: [f32; 4],
    viewport: [f32; 4],
}

/// Frames that may be in flight at once: one rendering while the one before is read back.
const READBACK_SLOTS: usize = 2;

/// Targets of one image size: multisampled colour and depth, the resolve texture and the readback
/// buffers (rows padded to 256 bytes), one per frame in flight.
struct Target {
    size: (u32, u32),
    /// The multisampled colour target; without MSAA the face is drawn into `resolve` itself.
    msaa: Option<wgpu::TextureView>,
    depth: wgpu::TextureView,
    resolve: wgpu::Texture,
    resolve_view: wgpu::TextureView,
    /// The resolved image as plain `Rgba8Unorm`: its sRGB-encoded bytes as they are.
    encoded_view: wgpu::TextureView,
    /// With FXAA: the face drawn (or resolved) here, sRGB and encoded views; the pass filters it
    /// into `resolve`.
    scene: Option<(wgpu::TextureView, wgpu::TextureView)>,
    readback: [wgpu::Buffer; READBACK_SLOTS],
    padded_row: u32,
}

/// A face drawn on the GPU ([`FaceRenderer::draw`]), viewed two ways.
pub struct DrawnFace<'a> {
    /// Reads linear values (sRGB-decoded): to show in an sRGB target.
    pub decoded: &'a wgpu::TextureView,
    /// Reads the stored sRGB-encoded values as they are: to show in a plain `Unorm` target.
    pub encoded: &'a wgpu::TextureView,
}

/// A frame submitted to the GPU and not yet read back ([`FaceRenderer::finish`] reads it).
#[must_use]
pub struct PendingFrame {
    slot: usize,
    submission: wgpu::SubmissionIndex,
    canvas: Canvas,
    mapped: std::sync::mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>,
}

/// The face on the GPU: its buffers, the deformation passes, the pipelines that draw it (with
/// its shadow, overlays and FXAA) and the target it draws into.
pub struct FaceRenderer {
    deformation: Deformation,
    surface: wgpu::Buffer,
    indices: wgpu::Buffer,
    camera: wgpu::Buffer,
    key_shadow: KeyShadow,
    /// Face pipelines by [blended][culled].
    face_pipelines: [[wgpu::RenderPipeline; 2]; 2],
    material_groups: Vec<wgpu::BindGroup>,
    /// Opaque and masked parts, drawn first.
    opaque: Vec<Draw>,
    /// Blended parts, drawn after, farthest first.
    blended: Vec<Draw>,
    dot_pipeline: wgpu::RenderPipeline,
    line_pipeline: wgpu::RenderPipeline,
    camera_group: wgpu::BindGroup,
    /// Diagonal of the rest mesh's bounds: the depth range around the camera's target.
    extent: f32,
    samples: u32,
    /// The post-process anti-aliasing pass, when on.
    fxaa: Option<super::fxaa::Fxaa>,
    target: Option<Target>,
    next_slot: usize,
}

/// Vertex attributes: positions and normals one vec4 each; the surface two; the key light seen one f32.
const VEC4_LAYOUTS: [[wgpu::VertexAttribute; 1]; 2] =
    [wgpu::vertex_attr_array![0 => Float32x4], wgpu::vertex_attr_array![1 => Float32x4]];
const SURFACE_LAYOUT: [wgpu::VertexAttribute; 2] = wgpu::vertex_attr_array![2 => Float32x4, 3 => Float32x4];
const SEEN_LAYOUT: [wgpu::VertexAttribute; 1] = wgpu::vertex_attr_array![4 => Float32];

/// One part's draw: its index range, material and pipeline, and where it sits (for sorting).
struct Draw {
    indices: std::ops::Range<u32>,
    material: usize,
    culled: bool,
    centroid: glam::Vec3,
}

struct RasterSpec<'a> {
    module: &'a wgpu::ShaderModule,
    vs: &'a str,
    fs: &'a str,
    buffers: &'a [Option<wgpu::VertexBufferLayout<'a>>],
    topology: wgpu::PrimitiveTopology,
    depth_write: bool,
    samples: u32,
    blend: Option<wgpu::BlendState>,
    cull: Option<wgpu::Face>,
}

fn raster_pipeline(gpu: &Gpu, layout: &wgpu::PipelineLayout, spec: RasterSpec) -> wgpu::RenderPipeline {
    gpu.device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(spec.vs),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module: spec.module,
            entry_point: Some(spec.vs),
            compilation_options: Default::default(),
            buffers: spec.buffers,
        },
        primitive: wgpu::PrimitiveState { topology: spec.topology, cull_mode: spec.cull, ..Default::default() },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(spec.depth_write),
            depth_compare: Some(wgpu::CompareFunction::LessEqual),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: wgpu::MultisampleState { count: spec.samples, ..Default::default() },
        fragment: Some(wgpu::FragmentState {
            module: spec.module,
            entry_point: Some(spec.fs),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: COLOR_FORMAT,
                blend: spec.blend,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// The face's pipelines by [blended][culled]: opaque parts write depth, blended ones are drawn
/// over them; double-sided parts are not culled.
fn face_pipelines(gpu: &Gpu, face_layout: &wgpu::PipelineLayout, samples: u32) -> [[wgpu::RenderPipeline; 2]; 2] {
    let module = |name: &str| {
        gpu.device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(name),
            source: wgpu::ShaderSource::Wgsl(shader(name).into()),
        })
    };
    let face_module = module("face.wgsl");
    let vertex =
        |i: usize, step_mode| wgpu::VertexBufferLayout { array_stride: 16, step_mode, attributes: &VEC4_LAYOUTS[i] };
    let per_vertex = wgpu::VertexStepMode::Vertex;
    let surface_layout =
        wgpu::VertexBufferLayout { array_stride: 32, step_mode: per_vertex, attributes: &SURFACE_LAYOUT };
    let seen_layout = wgpu::VertexBufferLayout { array_stride: 4, step_mode: per_vertex, attributes: &SEEN_LAYOUT };
    let face_pipeline = |blended: bool, culled: bool| {
        raster_pipeline(
            gpu,
            face_layout,
            RasterSpec {
                module: &face_module,
                vs: "vs_main",
                fs: "fs_main",
                buffers: &[
                    Some(vertex(0, per_vertex)),
                    Some(vertex(1, per_vertex)),
                    Some(surface_layout.clone()),
                    Some(seen_layout.clone()),
                ],
                topology: wgpu::PrimitiveTopology::TriangleList,
                depth_write: !blended,
                samples,
                blend: blended.then_some(wgpu::BlendState {
                    color: wgpu::BlendComponent {
                        src_factor: wgpu::BlendFactor::SrcAlpha,
                        dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
                        operation: wgpu::BlendOperation::Add,
                    },
                    alpha: wgpu::BlendComponent {
                        src_factor: wgpu::BlendFactor::One,
                        dst_factor: wgpu::BlendFactor::OneMinusSrcAlpha,
                        operation: wgpu::BlendOperation::Add,
                    },
                }),
                cull: culled.then_some(wgpu::Face::Back),
            },
        )
    };
    [[face_pipeline(false, false), face_pipeline(false, true)], [face_pipeline(true, false), face_pipeline(true, true)]]
}

/// The parts to draw: opaque and masked ones first, blended ones after (sorted far to near each
/// frame by their centroids); hidden ones not at all.
fn draws(face: &FaceBuffers) -> (Vec<Draw>, Vec<Draw>) {
    let (mut opaque, mut blended) = (Vec::new(), Vec::new());
    for part in face.parts {
        let m = &face.materials[part.material];
        let tris = &face.triangles[part.first as usize..(part.first + part.count) as usize];
        let centroid = tris.iter().flatten().map(|&v| glam::Vec3::from(face.positions[v as usize])).sum::<glam::Vec3>()
            / (3 * tris.len()).max(1) as f32;
        let draw = Draw {
            indices: part.first * 3..(part.first + part.count) * 3,
            material: part.material,
            culled: !m.double_sided,
            centroid,
        };
        match m.blending {
            Blending::Hidden => {}
            Blending::Blend => blended.push(draw),
            Blending::Opaque | Blending::Mask(_) => opaque.push(draw),
        }
    }
    (opaque, blended)
}

/// The overlays' pipelines: markers as dots (one instance each), displacement vectors as lines.
fn overlay_pipelines(
    gpu: &Gpu,
    raster_layout: &wgpu::PipelineLayout,
    samples: u32,
) -> (wgpu::RenderPipeline, wgpu::RenderPipeline) {
    let overlay_module = gpu.device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("overlay.wgsl"),
        source: wgpu::ShaderSource::Wgsl(shader("overlay.wgsl").into()),
    });
    let per_vertex = wgpu::VertexStepMode::Vertex;
    // Overlays: (position, colour) interleaved, 32 bytes per entry.
    let paired = [wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4]];
    let overlay_buffer = |step_mode| wgpu::VertexBufferLayout { array_stride: 32, step_mode, attributes: &paired[0] };
    let dot_pipeline = raster_pipeline(
        gpu,
        raster_layout,
        RasterSpec {
            module: &overlay_module,
            vs: "vs_dot",
            fs: "fs_dot",
            buffers: &[Some(overlay_buffer(wgpu::VertexStepMode::Instance))],
            topology: wgpu::PrimitiveTopology::TriangleList,
            depth_write: false,
            samples,
            blend: None,
            cull: None,
        },
    );
    let line_pipeline = raster_pipeline(
        gpu,
        raster_layout,
        RasterSpec {
            module: &overlay_module,
            vs: "vs_line",
            fs: "fs_line",
            buffers: &[Some(overlay_buffer(per_vertex))],
            topology: wgpu::PrimitiveTopology::LineList,
            depth_write: false,
            samples,
            blend: None,
            cull: None,
        },
    );
    (dot_pipeline, line_pipeline)
}

impl FaceRenderer {
    /// `samples`: 4 for 4× MSAA, 1 for none (a third of lavapipe's work at 1080p).
    pub fn new(gpu: &Gpu, face: &FaceBuffers, samples: u32) -> FaceRenderer {
        assert!(SAMPLE_COUNTS.contains(&samples), "samples must be 1 or 4");
        let n = face.positions.len();
        assert!(face.factors <= max_factors(gpu, n), "at most {} factors on this mesh", max_factors(gpu, n));
        assert_eq!(face.basis.len(), n * face.factors);
        assert_eq!(face.surface.len(), n);
        assert!(face.occlusion_motion.is_empty() || face.occlusion_motion.len() == face.basis.len());
        let flat: Vec<u32> = face.triangles.iter().flatten().copied().collect();
        let indices = storage(gpu, "corners", bytemuck::cast_slice(&flat), wgpu::BufferUsages::INDEX);
        let deformation = Deformation::new(gpu, face, &indices);
        let surface = gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("surface"),
            contents: bytemuck::cast_slice(face.surface),
            usage: wgpu::BufferUsages::VERTEX,
        });

        let uniform = wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST;
        let camera = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("camera"),
            size: std::mem::size_of::<CameraUniform>() as u64,
            usage: uniform,
            mapped_at_creation: false,
        });

        let camera_layout = resources::layout(gpu, "camera", wgpu::ShaderStages::VERTEX_FRAGMENT, &[Slot::Uniform]);
        let camera_group = resources::buffer_group(gpu, "camera", &camera_layout, &[&camera]);

        let raster_layout = gpu.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("raster"),
            bind_group_layouts: &[Some(&camera_layout)],
            immediate_size: 0,
        });
        let material_layout = material::layout(gpu);
        let (lo, hi) = face.positions.iter().fold(([f32::MAX; 3], [f32::MIN; 3]), |(lo, hi), p| {
            ([0, 1, 2].map(|a| lo[a].min(p[a])), [0, 1, 2].map(|a| hi[a].max(p[a])))
        });
        let key_shadow =
            KeyShadow::new(gpu, (lo.into(), hi.into()), &deformation.deformed, &deformation.normals, n as u32);
        let face_layout = gpu.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("face"),
            bind_group_layouts: &[Some(&camera_layout), Some(&material_layout), Some(&key_shadow.light_layout)],
            immediate_size: 0,
        });
        let face_pipelines = face_pipelines(gpu, &face_layout, samples);
        let material_groups = material::bind_groups(gpu, &material_layout, face.materials);
        let (opaque, blended) = draws(face);
        let (dot_pipeline, line_pipeline) = overlay_pipelines(gpu, &raster_layout, samples);
        let extent = (0..3).map(|a| (hi[a] - lo[a]).powi(2)).sum::<f32>().sqrt();
        FaceRenderer {
            deformation,
            surface,
            indices,
            camera,
            key_shadow,
            face_pipelines,
            material_groups,
            opaque,
            blended,
            dot_pipeline,
            line_pipeline,
            camera_group,
            extent,
            samples,
            fxaa: None,
            next_slot: 0,
            target: None,
        }
    }

    /// Turns the post-process anti-aliasing pass on or off (see `gpu::fxaa`); with one sample per
    /// pixel it is the fast smooth option on a CPU renderer.
    pub fn set_fxaa(&mut self, gpu: &Gpu, on: bool) {
        if on != self.fxaa.is_some() {
            self.fxaa = on.then(|| super::fxaa::Fxaa::new(gpu, ENCODED_FORMAT));
            self.target = None;
        }
    }

    /// Turns the key light's shadow on or off (see `gpu::shadow`; off, the key reaches every
    /// vertex, softened in cavities by the baked occlusion only).
    pub fn set_key_shadow(&mut self, gpu: &Gpu, on: bool) {
        self.key_shadow.set(gpu, on);
    }

    /// Sets where the eyes, lids and head are for the next deformation.
    pub fn set_pose(&self, gpu: &Gpu, pose: &Pose) {
        self.deformation.set_pose(gpu, pose);
    }

    /// Sets the factor values (σ units) for the next deformation; missing values are 0.
    pub fn set_factors(&self, gpu: &Gpu, values: &[f32]) {
        self.deformation.set_factors(gpu, values);
    }

    /// Runs the two compute passes and waits for them (the compute-only benchmark).
    pub fn deform(&self, gpu: &Gpu) -> Result<(), GpuError> {
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        self.deformation.encode(&mut encoder);
        gpu.queue.submit([encoder.finish()]);
        gpu.device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| GpuError::Readback(e.to_string()))?;
        Ok(())
    }

    /// The deformed positions, normals and occlusion as the GPU computed them (for checking
    /// against the CPU).
    pub fn read_deformed(&self, gpu: &Gpu) -> Result<Deformed, GpuError> {
        let size = self.deformation.vertex_count as u64 * 16;
        let staging = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("deformed readback"),
            size: size * 2,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        self.deformation.encode(&mut encoder);
        encoder.copy_buffer_to_buffer(&self.deformation.deformed, 0, &staging, 0, size);
        encoder.copy_buffer_to_buffer(&self.deformation.normals, 0, &staging, size, size);
        gpu.queue.submit([encoder.finish()]);
        let bytes = map_read(gpu, &staging)?;
        let all: &[[f32; 4]] = bytemuck::cast_slice(&bytes);
        let (p, n) = all.split_at(self.deformation.vertex_count as usize);
        Ok(Deformed {
            positions: p.iter().map(|v| [v[0], v[1], v[2]]).collect(),
            normals: n.iter().map(|v| [v[0], v[1], v[2]]).collect(),
            occlusion: p.iter().map(|v| v[3]).collect(),
        })
    }

    fn ensure_target(&mut self, gpu: &Gpu, width: u32, height: u32) -> Result<(), GpuError> {
        let max = gpu.device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(GpuError::TooLarge(width, height, max));
        }
        if self.target.as_ref().is_none_or(|t| t.size != (width, height)) {
            let texture = |label, format, samples, usage| {
                gpu.device.create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
                    mip_level_count: 1,
                    sample_count: samples,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: if format == COLOR_FORMAT { &[ENCODED_FORMAT] } else { &[] },
                })
            };
            let attach = wgpu::TextureUsages::RENDER_ATTACHMENT;
            let samples = self.samples;
            let msaa =
                (samples > 1).then(|| texture("msaa", COLOR_FORMAT, samples, attach).create_view(&Default::default()));
            let depth = texture("depth", DEPTH_FORMAT, samples, attach).create_view(&Default::default());
            let resolve_usage = attach | wgpu::TextureUsages::COPY_SRC | wgpu::TextureUsages::TEXTURE_BINDING;
            let resolve = texture("resolve", COLOR_FORMAT, 1, resolve_usage);
            let padded_row =
                (width * 4).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
            let readback = std::array::from_fn(|_| {
                gpu.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("readback"),
                    size: padded_row as u64 * height as u64,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                })
            });
            let resolve_view = resolve.create_view(&Default::default());
            let scene = self.fxaa.is_some().then(|| {
                let texture = texture("fxaa source", COLOR_FORMAT, 1, attach | wgpu::TextureUsages::TEXTURE_BINDING);
                let encoded = texture
                    .create_view(&wgpu::TextureViewDescriptor { format: Some(ENCODED_FORMAT), ..Default::default() });
                (texture.create_view(&Default::default()), encoded)
            });
            let encoded_view = resolve
                .create_view(&wgpu::TextureViewDescriptor { format: Some(ENCODED_FORMAT), ..Default::default() });
            self.target = Some(Target {
                size: (width, height),
                msaa,
                depth,
                resolve,
                resolve_view,
                encoded_view,
                scene,
                readback,
                padded_row,
            });
        }
        Ok(())
    }

    /// Deforms, renders and reads back one image (RGBA8, sRGB, straight alpha).
    pub fn render(
        &mut self,
        gpu: &Gpu,
        camera: &Camera,
        canvas: Canvas,
        overlay: &Overlay,
    ) -> Result<image::RgbaImage, GpuError> {
        let pending = self.submit(gpu, camera, canvas, overlay)?;
        self.finish(gpu, pending)
    }

    /// Deforms and renders one image and queues its readback, without waiting: the caller may set
    /// the next frame's factors and submit it before finishing this one (at most two frames of
    /// one size in flight), so the GPU renders while the CPU copies.
    pub fn submit(
        &mut self,
        gpu: &Gpu,
        camera: &Camera,
        canvas: Canvas,
        overlay: &Overlay,
    ) -> Result<PendingFrame, GpuError> {
        let (width, height) = canvas.size;
        let mut encoder = self.encode_frame(gpu, camera, canvas, overlay)?;
        let target = self.target.as_ref().expect("encode_frame made the target");
        let slot = self.next_slot;
        self.next_slot = (slot + 1) % READBACK_SLOTS;
        encoder.copy_texture_to_buffer(
            target.resolve.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &target.readback[slot],
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(target.padded_row),
                    rows_per_image: Some(height),
                },
            },
            wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        );
        let submission = gpu.queue.submit([encoder.finish()]);
        let (tx, mapped) = std::sync::mpsc::channel();
        target.readback[slot].map_async(wgpu::MapMode::Read, .., move |r| {
            let _ = tx.send(r);
        });
        Ok(PendingFrame { slot, submission, canvas, mapped })
    }

    /// Deforms and renders one image into the target of `size` and leaves it on the GPU for a
    /// window to show; nothing is read back.
    pub fn draw(
        &mut self,
        gpu: &Gpu,
        camera: &Camera,
        canvas: Canvas,
        overlay: &Overlay,
    ) -> Result<DrawnFace<'_>, GpuError> {
        let encoder = self.encode_frame(gpu, camera, canvas, overlay)?;
        gpu.queue.submit([encoder.finish()]);
        let target = self.target.as_ref().expect("encode_frame made the target");
        Ok(DrawnFace { decoded: &target.resolve_view, encoded: &target.encoded_view })
    }

    /// Records the deform passes and the face pass into a target of the canvas's size.
    fn encode_frame(
        &mut self,
        gpu: &Gpu,
        camera: &Camera,
        Canvas { size: (width, height), background }: Canvas,
        overlay: &Overlay,
    ) -> Result<wgpu::CommandEncoder, GpuError> {
        self.ensure_target(gpu, width, height)?;
        let aspect = width as f32 / height as f32;
        let uniform = CameraUniform {
            view_proj: camera.view_proj(aspect, self.extent).to_cols_array_2d(),
            eye: camera.eye().extend(1.0).to_array(),
            viewport: [width as f32, height as f32, overlay.dot_px * 0.5, overlay.lift],
        };
        gpu.queue.write_buffer(&self.camera, 0, bytemuck::bytes_of(&uniform));
        // A recorded pass keeps its buffers alive until the GPU is done, so these may drop here.
        let overlay_data = |entries: &[([f32; 3], [f32; 4])]| -> Option<wgpu::Buffer> {
            let data: Vec<[f32; 8]> =
                entries.iter().map(|(p, c)| [p[0], p[1], p[2], 1.0, c[0], c[1], c[2], c[3]]).collect();
            (!data.is_empty()).then(|| {
                gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("overlay"),
                    contents: bytemuck::cast_slice(&data),
                    usage: wgpu::BufferUsages::VERTEX,
                })
            })
        };
        let dots = overlay_data(&overlay.dots);
        let lines = overlay_data(&overlay.lines);
        let clear = match background {
            Background::Color(c) => wgpu::Color { r: c[0] as f64, g: c[1] as f64, b: c[2] as f64, a: 1.0 },
            Background::Transparent => wgpu::Color::TRANSPARENT,
        };
        let target = self.target.as_ref().expect("ensured above");
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        self.deformation.encode(&mut encoder);
        if self.key_shadow.on {
            let opaque = self.opaque.iter().map(|d| d.indices.clone());
            self.key_shadow.encode(&mut encoder, &self.deformation.deformed, &self.indices, opaque);
        }
        {
            // The face's image: the frame itself, or FXAA's source.
            let image = target.scene.as_ref().map_or(&target.resolve_view, |s| &s.0);
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("face"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: target.msaa.as_ref().unwrap_or(image),
                    depth_slice: None,
                    resolve_target: target.msaa.as_ref().map(|_| image),
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(clear),
                        store: if target.msaa.is_some() { wgpu::StoreOp::Discard } else { wgpu::StoreOp::Store },
                    },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &target.depth,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.camera_group, &[]);
            pass.set_bind_group(2, &self.key_shadow.light_group, &[]);
            pass.set_vertex_buffer(0, self.deformation.deformed.slice(..));
            pass.set_vertex_buffer(1, self.deformation.normals.slice(..));
            pass.set_vertex_buffer(2, self.surface.slice(..));
            pass.set_vertex_buffer(3, self.key_shadow.seen.slice(..));
            pass.set_index_buffer(self.indices.slice(..), wgpu::IndexFormat::Uint32);
            // Opaque parts first; blended ones after, the farthest first, over what they cover.
            let eye = camera.eye();
            let mut blended: Vec<&Draw> = self.blended.iter().collect();
            blended.sort_by(|a, b| b.centroid.distance(eye).total_cmp(&a.centroid.distance(eye)));
            for (is_blended, draw) in
                self.opaque.iter().map(|d| (false, d)).chain(blended.into_iter().map(|d| (true, d)))
            {
                pass.set_pipeline(&self.face_pipelines[is_blended as usize][draw.culled as usize]);
                pass.set_bind_group(1, &self.material_groups[draw.material], &[]);
                pass.draw_indexed(draw.indices.clone(), 0, 0..1);
            }
            if let Some(lines) = &lines {
                pass.set_pipeline(&self.line_pipeline);
                pass.set_vertex_buffer(0, lines.slice(..));
                pass.draw(0..overlay.lines.len() as u32, 0..1);
            }
            if let Some(dots) = &dots {
                pass.set_pipeline(&self.dot_pipeline);
                pass.set_vertex_buffer(0, dots.slice(..));
                pass.draw(0..6, 0..overlay.dots.len() as u32);
            }
        }
        if let (Some(fxaa), Some((_, source))) = (&self.fxaa, &target.scene) {
            fxaa.encode(gpu, &mut encoder, source, &target.encoded_view);
        }
        Ok(encoder)
    }

    /// Waits for a submitted frame and reads its pixels back.
    pub fn finish(&mut self, gpu: &Gpu, pending: PendingFrame) -> Result<image::RgbaImage, GpuError> {
        let (width, height) = pending.canvas.size;
        let target = self.target.as_ref().filter(|t| t.size == pending.canvas.size).ok_or_else(|| {
            GpuError::Readback(format!("the {width}×{height} target was replaced before its frame was read"))
        })?;
        let readback = &target.readback[pending.slot];
        let readback_error = |e: &dyn std::fmt::Display| GpuError::Readback(e.to_string());
        gpu.device
            .poll(wgpu::PollType::Wait { submission_index: Some(pending.submission), timeout: None })
            .map_err(|e| readback_error(&e))?;
        pending.mapped.recv().map_err(|e| readback_error(&e))?.map_err(|e| readback_error(&e))?;
        let row = width as usize * 4;
        let mut pixels = Vec::with_capacity(row * height as usize);
        {
            let bytes = readback.get_mapped_range(..).map_err(|e| readback_error(&e))?;
            for r in bytes.chunks_exact(target.padded_row as usize) {
                pixels.extend_from_slice(&r[..row]);
            }
        }
        readback.unmap();
        if pending.canvas.background == Background::Transparent {
            unpremultiply(&mut pixels);
        }
        Ok(image::RgbaImage::from_raw(width, height, pixels).expect("width × height × 4 bytes"))
    }
}

/// Edge pixels resolved against a transparent clear hold colour × coverage; PNG wants straight alpha.
fn unpremultiply(pixels: &mut [u8]) {
    for p in pixels.chunks_exact_mut(4) {
        let a = p[3] as f32 / 255.0;
        if a > 0.0 && a < 1.0 {
            for c in &mut p[..3] {
                // sRGB-encoded: undo the weighting in linear light.
                let linear = (*c as f32 / 255.0).powf(2.2) / a;
                *c = (linear.min(1.0).powf(1.0 / 2.2) * 255.0).round() as u8;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use std::mem::{offset_of, size_of};

    use super::super::{shader, wgsl_layout};
    use super::CameraUniform;

    #[test]
    fn the_uniforms_match_their_wgsl_layouts() {
        let camera = wgsl_layout(shader("face.wgsl"), "Camera");
        let rust = [
            ("view_proj", offset_of!(CameraUniform, view_proj)),
            ("eye", offset_of!(CameraUniform, eye)),
            ("viewport", offset_of!(CameraUniform, viewport)),
        ];
        assert_eq!(camera.0 as usize, size_of::<CameraUniform>());
        assert_eq!(camera.1, rust.map(|(n, o)| (n.to_string(), o as u32)));
    }
}
