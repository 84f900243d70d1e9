//! The deformation passes (`shaders/deform.wgsl`, `shaders/normals.wgsl`): each vertex moved by
//! the factors, p'[v] = p[v] + Σ_k f_k B[v][k] (its occlusion with it, as the fourth coordinate),
//! the lower lip drawn onto the upper teeth ([`Tuck`]), then carried by the eyes, lids and head
//! ([`Carry`], [`Pose`]), then its normal gathered from
//! the deformed triangles around it.

use bytemuck::{Pod, Zeroable};
use wgpu::util::DeviceExt;

use super::Gpu;
use super::renderer::FaceBuffers;
use super::resources::{self, Slot, storage};

/// Invocations per workgroup of both compute passes.
const WORKGROUP: u32 = 64;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct DeformParams {
    vertex_count: u32,
    factor_count: u32,
    _pad: [u32; 2],
}

/// How a vertex is carried besides the factors (see `appearance::carriage`, which makes them).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Carry {
    /// 0: not an eye's; 1, 2: the eyeball of eye slot 0, 1; with `0x100` set, a lid of that eye.
    pub eye: u32,
    /// How far a lid vertex turns down about its eye's lateral axis at a full blink (radians).
    pub lid: f32,
    /// How far it turns per radian of its eye's pitch (negative: up as the eye looks up).
    pub follow: f32,
    /// How far it follows the head's motion (1 above the neck, 0 at the shoulders).
    pub head: f32,
}

/// How a vertex follows the labiodental contact (see `appearance::labiodental`, which makes them):
/// it moves by w·`reach`·(g − d), g the `goal` of its `anchor` (an edge vertex of the lower lip)
/// and d where the factors have moved that anchor.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct Tuck {
    /// For an anchor: its displacement from rest onto the upper incisors' edge.
    pub goal: [f32; 3],
    /// The share of the contact the vertex follows (0: none).
    pub reach: f32,
    /// The anchor whose motion the vertex follows (a vertex index).
    pub anchor: u32,
    /// 1: an upper lip's vertex, which only rises, as far as its anchor is below its goal's height;
    /// 2: a front tooth's, whose occlusion goes to `goal[0]` (it is not moved).
    pub lift: u32,
    /// Pads the struct to the WGSL layout's 16-byte stride.
    pub _pad: [u32; 2],
}

/// Where the eyes, lids and head are for one frame, in mesh coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// The head's rigid motion (column-major; identity at rest).
    pub head: glam::Mat4,
    /// Each eye slot's rigid turn about its centre.
    pub eyes: [glam::Mat4; 2],
    /// Each eye slot's centre.
    pub centres: [glam::Vec3; 2],
    /// Each eye slot's closure (0 … 1).
    pub blink: [f32; 2],
    /// Each eye slot's pitch (radians, up positive), which its lids follow.
    pub pitch: [f32; 2],
    /// Each eye slot's radius that its lids keep clear of.
    pub clear_radius: [f32; 2],
    /// Each eye slot's cornea: how far it stands out of `clear_radius`, the cosine of its angular
    /// radius, and the way it looks.
    pub cornea: [(f32, f32, glam::Vec3); 2],
    /// How far the lower lip is drawn onto the upper incisors (0 … 1).
    pub labiodental: f32,
}

impl Default for Pose {
    fn default() -> Pose {
        Pose {
            head: glam::Mat4::IDENTITY,
            eyes: [glam::Mat4::IDENTITY; 2],
            centres: [glam::Vec3::ZERO; 2],
            blink: [0.0; 2],
            pitch: [0.0; 2],
            clear_radius: [0.0; 2],
            cornea: [(0.0, 1.0, glam::Vec3::Z); 2],
            labiodental: 0.0,
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct PoseUniform {
    head: [[f32; 4]; 4],
    eyes: [[[f32; 4]; 4]; 2],
    centres: [[f32; 4]; 2],
    lids: [[f32; 4]; 2],
    forwards: [[f32; 4]; 2],
    contact: [f32; 4],
}

impl From<&Pose> for PoseUniform {
    fn from(p: &Pose) -> PoseUniform {
        PoseUniform {
            head: p.head.to_cols_array_2d(),
            eyes: p.eyes.map(|m| m.to_cols_array_2d()),
            centres: [0, 1].map(|i| p.centres[i].extend(p.clear_radius[i]).to_array()),
            lids: [0, 1].map(|i| [p.blink[i], p.pitch[i], p.cornea[i].0, p.cornea[i].1]),
            forwards: p.cornea.map(|c| c.2.extend(0.0).to_array()),
            contact: [p.labiodental, 0.0, 0.0, 0.0],
        }
    }
}

/// For each vertex, the triangles around it: `incident[offsets[v]..offsets[v + 1]]`. The last
/// `copied_from.len()` vertices copy the vertices it names at a texture seam (see
/// [`crate::rig::Mesh::copied_from`]): a vertex and its copies share all their triangles, so the
/// seam has one normal and does not show in the shading.
pub fn incident_triangles(vertices: usize, triangles: &[[u32; 3]], copied_from: &[u32]) -> (Vec<u32>, Vec<u32>) {
    let first_copy = vertices - copied_from.len();
    let welded = |v: u32| if (v as usize) < first_copy { v } else { copied_from[v as usize - first_copy] };
    let mut around: Vec<Vec<u32>> = vec![Vec::new(); first_copy];
    for (i, t) in triangles.iter().enumerate() {
        for &v in t {
            around[welded(v) as usize].push(i as u32);
        }
    }
    let mut offsets = Vec::with_capacity(vertices + 1);
    let mut incident = Vec::new();
    offsets.push(0);
    for v in 0..vertices as u32 {
        incident.extend_from_slice(&around[welded(v) as usize]);
        offsets.push(incident.len() as u32);
    }
    (offsets, incident)
}

/// Positions (or displacements) with the occlusion (or its change) as the fourth coordinate.
fn vec4s(v: &[[f32; 3]], w: impl IntoIterator<Item = f32>) -> Vec<[f32; 4]> {
    v.iter().zip(w).map(|(p, w)| [p[0], p[1], p[2], w]).collect()
}

/// The deformed positions and normals of a face, and the passes that compute them.
pub(super) struct Deformation {
    pub(super) vertex_count: u32,
    factor_count: u32,
    factor_values: wgpu::Buffer,
    pose: wgpu::Buffer,
    /// xyz: position; w: occlusion (as deformed). Also the face's vertex buffer.
    pub(super) deformed: wgpu::Buffer,
    pub(super) normals: wgpu::Buffer,
    deform_pipeline: wgpu::ComputePipeline,
    deform_group: wgpu::BindGroup,
    normals_pipeline: wgpu::ComputePipeline,
    normals_group: wgpu::BindGroup,
}

impl Deformation {
    /// The buffers and passes for `face`, whose triangles' corners `indices` holds.
    pub(super) fn new(gpu: &Gpu, face: &FaceBuffers, indices: &wgpu::Buffer) -> Deformation {
        let n = face.positions.len();
        // The occlusion is deformed with the positions, as their fourth coordinate.
        let rest_occlusion: Vec<f32> = face.surface.iter().map(|s| s.occlusion).collect();
        let rest_data = vec4s(face.positions, rest_occlusion.iter().copied());
        let rest = storage(gpu, "rest", bytemuck::cast_slice(&rest_data), wgpu::BufferUsages::empty());
        let carry_data =
            if face.carriage.is_empty() { vec![Carry::default(); n.max(1)] } else { face.carriage.to_vec() };
        assert_eq!(carry_data.len(), n.max(1), "one carriage per vertex");
        let carry = storage(gpu, "carry", bytemuck::cast_slice(&carry_data), wgpu::BufferUsages::empty());
        let tuck_data = if face.tucks.is_empty() { vec![Tuck::default(); n.max(1)] } else { face.tucks.to_vec() };
        assert_eq!(tuck_data.len(), n.max(1), "one tuck per vertex");
        let tucks = storage(gpu, "tucks", bytemuck::cast_slice(&tuck_data), wgpu::BufferUsages::empty());
        let pose = gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("pose"),
            contents: bytemuck::bytes_of(&PoseUniform::from(&Pose::default())),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        let basis_data = match (face.basis.is_empty(), face.occlusion_motion.is_empty()) {
            (true, _) => vec![[0.0; 4]],
            (false, true) => vec4s(face.basis, std::iter::repeat(0.0)),
            (false, false) => vec4s(face.basis, face.occlusion_motion.iter().copied()),
        };
        let basis = storage(gpu, "basis", bytemuck::cast_slice(&basis_data), wgpu::BufferUsages::empty());
        let both = wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_SRC;
        let deformed = storage(gpu, "deformed", bytemuck::cast_slice(&rest_data), both);
        let normals = storage(gpu, "normals", &vec![0u8; n * 16], both);
        let (offsets, incident) = incident_triangles(n, face.triangles, face.copied_from);
        let offsets = storage(gpu, "offsets", bytemuck::cast_slice(&offsets), wgpu::BufferUsages::empty());
        let incident_data = if incident.is_empty() { vec![0] } else { incident };
        let incident = storage(gpu, "incident", bytemuck::cast_slice(&incident_data), wgpu::BufferUsages::empty());

        let deform_params = gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("deform params"),
            contents: bytemuck::bytes_of(&DeformParams {
                vertex_count: n as u32,
                factor_count: face.factors as u32,
                _pad: [0; 2],
            }),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        // The factor values, read from a buffer so that a model may have any number of them.
        let factor_values =
            storage(gpu, "factor values", &vec![0u8; 4 * face.factors.max(1)], wgpu::BufferUsages::COPY_DST);
        let normals_params = gpu.device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("normals params"),
            contents: bytemuck::cast_slice(&[n as u32, 0, 0, 0]),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        use Slot::{Storage, StorageWritable, Uniform};
        let cs = wgpu::ShaderStages::COMPUTE;
        let deform_layout = resources::layout(
            gpu,
            "deform",
            cs,
            &[Uniform, Storage, Storage, StorageWritable, Storage, Storage, Uniform, Storage],
        );
        let normals_layout =
            resources::layout(gpu, "normals", cs, &[Uniform, Storage, Storage, Storage, Storage, StorageWritable]);
        let deform_group = resources::buffer_group(
            gpu,
            "deform",
            &deform_layout,
            &[&deform_params, &rest, &basis, &deformed, &factor_values, &carry, &pose, &tucks],
        );
        let normals_group = resources::buffer_group(
            gpu,
            "normals",
            &normals_layout,
            &[&normals_params, &deformed, indices, &offsets, &incident, &normals],
        );
        let deformation = Deformation {
            vertex_count: n as u32,
            factor_count: face.factors as u32,
            factor_values,
            pose,
            deformed,
            normals,
            deform_pipeline: resources::compute_pipeline(gpu, "deform.wgsl", &deform_layout),
            deform_group,
            normals_pipeline: resources::compute_pipeline(gpu, "normals.wgsl", &normals_layout),
            normals_group,
        };
        deformation.set_factors(gpu, &[]);
        deformation
    }

    /// Sets where the eyes, lids and head are for the next deformation.
    pub(super) fn set_pose(&self, gpu: &Gpu, pose: &Pose) {
        gpu.queue.write_buffer(&self.pose, 0, bytemuck::bytes_of(&PoseUniform::from(pose)));
    }

    /// Sets the factor values (σ units) for the next deformation; missing values are 0.
    pub(super) fn set_factors(&self, gpu: &Gpu, values: &[f32]) {
        let mut all = vec![0.0f32; (self.factor_count as usize).max(1)];
        for (dst, src) in all.iter_mut().zip(values) {
            *dst = *src;
        }
        gpu.queue.write_buffer(&self.factor_values, 0, bytemuck::cast_slice(&all));
    }

    pub(super) fn encode(&self, encoder: &mut wgpu::CommandEncoder) {
        let groups = self.vertex_count.div_ceil(WORKGROUP);
        let mut pass =
            encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("deform"), timestamp_writes: None });
        pass.set_pipeline(&self.deform_pipeline);
        pass.set_bind_group(0, &self.deform_group, &[]);
        pass.dispatch_workgroups(groups, 1, 1);
        pass.set_pipeline(&self.normals_pipeline);
        pass.set_bind_group(0, &self.normals_group, &[]);
        pass.dispatch_workgroups(groups, 1, 1);
    }
}

#[cfg(test)]
mod tests {
    use super::super::{shader, wgsl_layout};
    use super::{Carry, DeformParams, PoseUniform, Tuck};

    #[test]
    fn the_deformation_parameters_match_their_wgsl_layout() {
        let params = wgsl_layout(shader("deform.wgsl"), "Params");
        assert_eq!(params.0 as usize, std::mem::size_of::<DeformParams>());
        assert_eq!(params.1[..2], [("vertex_count".into(), 0), ("factor_count".into(), 4)]);
        let carry = wgsl_layout(shader("deform.wgsl"), "Carry");
        assert_eq!(carry.0 as usize, std::mem::size_of::<Carry>());
        let offsets: Vec<u32> = carry.1.iter().map(|f| f.1).collect();
        assert_eq!(offsets, [0, 4, 8, 12]);
        let pose = wgsl_layout(shader("deform.wgsl"), "Pose");
        assert_eq!(pose.0 as usize, std::mem::size_of::<PoseUniform>());
        let offsets: Vec<u32> = pose.1.iter().map(|f| f.1).collect();
        assert_eq!(offsets, [0, 64, 192, 224, 256, 288]);
        let tuck = wgsl_layout(shader("deform.wgsl"), "Tuck");
        assert_eq!(tuck.0 as usize, std::mem::size_of::<Tuck>());
        let offsets: Vec<u32> = tuck.1.iter().map(|f| f.1).collect();
        assert_eq!(offsets, [0, 12, 16, 20]);
    }
}
