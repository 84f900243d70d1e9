//! The deformation passes (`shaders/deform.wgsl`, `shaders/normals.wgsl`): each vertex moved by
//! the factors, p'[v] = p[v] + Σ_k f_k B[v][k] (its occlusion with it, as the fourth coordinate),
//! then its normal gathered from the deformed triangles around it.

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

/// For each vertex, the triangles that use it: `incident[offsets[v]..offsets[v + 1]]`.
pub fn incident_triangles(vertices: usize, triangles: &[[u32; 3]]) -> (Vec<u32>, Vec<u32>) {
    let mut offsets = vec![0u32; vertices + 1];
    for t in triangles {
        for &v in t {
            offsets[v as usize + 1] += 1;
        }
    }
    for v in 0..vertices {
        offsets[v + 1] += offsets[v];
    }
    let mut fill = offsets.clone();
    let mut incident = vec![0u32; offsets[vertices] as usize];
    for (i, t) in triangles.iter().enumerate() {
        for &v in t {
            incident[fill[v as usize] as usize] = i as u32;
            fill[v as usize] += 1;
        }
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
    /// The rest positions the deformation starts from (rewritten when the eyes turn), each with
    /// its occlusion at rest (kept here for the rewrite).
    rest: wgpu::Buffer,
    rest_occlusion: Vec<f32>,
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
        let rest = storage(gpu, "rest", bytemuck::cast_slice(&rest_data), wgpu::BufferUsages::COPY_DST);
        let basis_data = match (face.basis.is_empty(), face.occlusion_motion.is_empty()) {
            (true, _) => vec![[0.0; 4]],
            (false, true) => vec4s(face.basis, std::iter::repeat(0.0)),
            (false, false) => vec4s(face.basis, face.occlusion_motion.iter().copied()),
        };
        let basis = storage(gpu, "basis", bytemuck::cast_slice(&basis_data), wgpu::BufferUsages::empty());
        let both = wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_SRC;
        let deformed = storage(gpu, "deformed", bytemuck::cast_slice(&rest_data), both);
        let normals = storage(gpu, "normals", &vec![0u8; n * 16], both);
        let (offsets, incident) = incident_triangles(n, face.triangles);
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
        let deform_layout =
            resources::layout(gpu, "deform", cs, &[Uniform, Storage, Storage, StorageWritable, Storage]);
        let normals_layout =
            resources::layout(gpu, "normals", cs, &[Uniform, Storage, Storage, Storage, Storage, StorageWritable]);
        let deform_group = resources::buffer_group(
            gpu,
            "deform",
            &deform_layout,
            &[&deform_params, &rest, &basis, &deformed, &factor_values],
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
            rest,
            rest_occlusion,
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

    /// Replaces the rest positions (as many as the mesh has), e.g. with the eyes turned.
    pub(super) fn set_rest(&self, gpu: &Gpu, positions: &[[f32; 3]]) {
        assert_eq!(positions.len(), self.vertex_count as usize);
        let rest = vec4s(positions, self.rest_occlusion.iter().copied());
        gpu.queue.write_buffer(&self.rest, 0, bytemuck::cast_slice(&rest));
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
    use super::DeformParams;

    #[test]
    fn the_deformation_parameters_match_their_wgsl_layout() {
        let params = wgsl_layout(shader("deform.wgsl"), "Params");
        assert_eq!(params.0 as usize, std::mem::size_of::<DeformParams>());
        assert_eq!(params.1[..2], [("vertex_count".into(), 0), ("factor_count".into(), 4)]);
    }
}
