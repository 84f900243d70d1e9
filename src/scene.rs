//! A driven face ready for the GPU: the rig's mesh and basis as plain buffers with its look (see
//! `appearance`), the camera framing of the face, and the overlays of the method's figures
//! (markers, ±kσ vectors).

#![warn(missing_docs)]

use glam::{Mat4, Vec3};

use crate::anim::Channels;
use crate::appearance::carriage::{self, Carriage};
use crate::appearance::eyes::{self, Gaze};
use crate::appearance::labiodental::{self, Labiodental};
use crate::appearance::{self, Look};
use crate::gpu::{
    Camera, Canvas, Carry, DrawnFace, FaceBuffers, FaceRenderer, Gpu, GpuError, Overlay, PendingFrame, Pose, Shot,
    Tuck, View,
};
use crate::rig::{FaceBasis, Mesh, Rig};

/// The jaw opening the occlusion is also baked at (σ of the first factor; negative opens), so
/// the teeth and the mouth's walls are lit as they are when the mouth is open.
pub const OPEN_JAW_SD: f32 = -2.5;

/// Above this share of the contact's `c·c`, the open jaw holds the lips apart enough to blend the
/// occlusion between the closed and the open pose by how far apart they are.
const MIN_OPENING: f32 = 0.05;

/// What to draw over the face.
#[derive(Clone, Debug, PartialEq)]
pub enum OverlayKind {
    /// The bound markers where the model puts them.
    Markers,
    /// The ±kσ displacement vectors of factor index k (0-based).
    Vectors(usize),
}

impl OverlayKind {
    /// `markers` or `vectors:NAME`, NAME one of `factors`.
    pub fn parse(text: &str, factors: &[String]) -> Result<OverlayKind, String> {
        if text == "markers" {
            return Ok(OverlayKind::Markers);
        }
        let name = text
            .strip_prefix("vectors:")
            .ok_or_else(|| format!("overlay `{text}`: expected markers or vectors:NAME"))?;
        let k = factors
            .iter()
            .position(|f| f == name)
            .ok_or_else(|| format!("the model has no factor `{name}` (it has {})", factors.join(", ")))?;
        Ok(OverlayKind::Vectors(k))
    }
}

/// A mesh, its look and its basis (`factors` per vertex; empty for none) as the renderer takes
/// them; `occlusion_motion` (as `basis`, or empty) is the change of each vertex's occlusion per σ;
/// `carriage` and `tucks` are per vertex, or empty.
#[allow(clippy::too_many_arguments)]
pub fn face_buffers<'a>(
    mesh: &'a Mesh,
    look: &'a Look,
    basis: &'a [[f32; 3]],
    occlusion_motion: &'a [f32],
    factors: usize,
    carriage: &'a [Carry],
    tucks: &'a [Tuck],
) -> FaceBuffers<'a> {
    FaceBuffers {
        positions: &mesh.positions,
        triangles: &mesh.triangles,
        copied_from: &mesh.copied_from,
        surface: &look.surface,
        materials: &look.materials,
        parts: &look.parts,
        basis,
        occlusion_motion,
        factors,
        carriage,
        tucks,
    }
}

/// The poses the occlusion is baked over: with the lips just meeting (where the rig knows that
/// posture; at rest otherwise), and with the jaw open.
pub fn occlusion_poses(rig: &Rig, basis: &FaceBasis) -> Vec<Vec<[f32; 3]>> {
    let closed = match &basis.lip_contact {
        Some(contact) => basis.deform(&rig.mesh.positions, contact.closure()),
        None => rig.mesh.positions.clone(),
    };
    let mut poses = vec![closed];
    if basis.factors > 0 {
        poses.push(basis.deform(&rig.mesh.positions, &[OPEN_JAW_SD]));
    }
    poses
}

/// Makes the occlusion follow the mouth: between the closed and the open pose it moves with how
/// far the lips are apart (linear in the scores, so per σ of each factor, as the basis moves the
/// vertices), so the teeth and the mouth darken as the lips close round them. Sets `look`'s
/// occlusion to the one at rest and returns the change per σ (`[v * factors + k]`), or nothing
/// (the largest over the poses, as baked) where the lips have no contact or the open jaw does not
/// part them.
pub fn occlusion_motion(look: &mut Look, basis: &FaceBasis) -> Vec<f32> {
    // Two poses are baked only where there are factors (`occlusion_poses`).
    let (Some(contact), [closed, open]) = (&basis.lip_contact, look.pose_occlusion.as_slice()) else {
        return Vec::new();
    };
    let k = basis.factors;
    // `apart` is 0 at the closed pose (missing values are 0); scaled so that it is 1 at the open one.
    let opening = contact.apart(&[OPEN_JAW_SD]);
    let at_rest = contact.apart(&[]);
    if opening < MIN_OPENING * at_rest {
        return Vec::new();
    }
    let per_sigma: Vec<f32> = contact.closure().iter().map(|c| -c / opening).collect();
    let mut motion = vec![0.0; closed.len() * k];
    for (v, s) in look.surface.iter_mut().enumerate() {
        let change = open[v] - closed[v];
        s.occlusion = (closed[v] + change * at_rest / opening).clamp(0.0, 1.0);
        for (m, d) in motion[v * k..(v + 1) * k].iter_mut().zip(&per_sigma) {
            *m = change * d;
        }
    }
    motion
}

/// The sphere around the face region (mesh units): what the preset cameras frame.
pub fn face_sphere(rig: &Rig) -> (Vec3, f32) {
    let face = &rig.mesh.positions[rig.binding.face.clone()];
    let (lo, hi) = face.iter().fold((Vec3::MAX, Vec3::MIN), |(lo, hi), p| {
        let p = Vec3::from(*p);
        (lo.min(p), hi.max(p))
    });
    ((lo + hi) / 2.0, (hi - lo).length() / 2.0 * 0.92)
}

/// The mesh's lowest height, below which a portrait shows nothing.
pub fn floor(mesh: &Mesh) -> f32 {
    mesh.positions.iter().map(|p| p[1]).fold(f32::INFINITY, f32::min)
}

/// How `rig`'s vertices are carried besides the factors, for its `look`.
pub fn carriage_of(rig: &Rig, look: &Look) -> Carriage {
    let (center, radius) = face_sphere(rig);
    carriage::carriage(&rig.mesh, look, &eyes::eyes(&rig.mesh, look), center, radius)
}

/// A rigged, model-driven face on the GPU.
pub struct Scene {
    /// The mesh and its binding to the model's markers.
    pub rig: Rig,
    /// The model's factors as vertex displacements on the mesh.
    pub basis: FaceBasis,
    /// The face's buffers and passes on the GPU.
    pub renderer: FaceRenderer,
    /// What each part of the mesh is and how it is coloured.
    pub look: Look,
    /// Sphere around the face region: what the preset cameras frame (its centre and radius).
    pub center: Vec3,
    /// See `center`.
    pub radius: f32,
    /// The mesh's lowest height (see [`floor`]).
    pub floor: f32,
    /// How much of the person the preset cameras frame (the face unless set).
    pub shot: Shot,
    /// Where the eyes look (straight ahead unless set), unless the channels say.
    pub gaze: Gaze,
    /// Blinks, gaze and head pose for the next frame (rest unless set).
    pub channels: Channels,
    carriage: Carriage,
    /// Where the lower lip meets the upper teeth at /f v/, where the mesh shows both.
    pub labiodental: Option<Labiodental>,
}

impl Scene {
    /// `samples`: 4 (4× MSAA) or 1.
    pub fn new(gpu: &Gpu, rig: Rig, basis: FaceBasis, samples: u32) -> Scene {
        let mesh = &rig.mesh;
        let mut look = appearance::look(mesh, Some(&rig.binding), &occlusion_poses(&rig, &basis));
        let motion = occlusion_motion(&mut look, &basis);
        let (center, radius) = face_sphere(&rig);
        let carriage = carriage_of(&rig, &look);
        let labiodental = labiodental::labiodental(mesh, &look, &rig.binding);
        let tucks = labiodental.as_ref().map_or(&[][..], |l| &l.tucks);
        let buffers = face_buffers(mesh, &look, &basis.basis, &motion, basis.factors, &carriage.vertices, tucks);
        let renderer = FaceRenderer::new(gpu, &buffers, samples);
        let channels = Channels::default();
        let floor = floor(mesh);
        Scene {
            rig,
            basis,
            renderer,
            look,
            center,
            radius,
            floor,
            shot: Shot::Face,
            gaze: Gaze::Ahead,
            channels,
            carriage,
            labiodental,
        }
    }

    /// The head's rigid motion for the channels (mesh coordinates; see [`Carriage::head_motion`]).
    pub fn head_motion(&self) -> Mat4 {
        self.carriage.head_motion(&self.channels, self.rig.binding.units.per_mm())
    }

    /// Where the eyes, lids and head are for the channels, the eyes turned to the camera when
    /// the gaze is the camera's and the channels do not say where they look.
    pub fn pose(&self, camera: &Camera) -> Pose {
        let camera = (self.gaze == Gaze::Camera).then(|| camera.eye());
        self.carriage.pose(&self.channels, self.rig.binding.units.per_mm(), camera)
    }

    /// How the vertices are carried besides the factors (eyes, lids, head).
    pub fn carriage(&self) -> &Carriage {
        &self.carriage
    }

    /// The preset camera for `view` and the scene's shot, in an image of `width` × `height`.
    pub fn camera(&self, view: View, (width, height): (u32, u32)) -> Camera {
        Camera::framing(view, self.shot, self.center, self.radius, self.floor, width as f32 / height as f32)
    }

    /// The overlay for factor values `values`: the markers where the model puts them, or one
    /// factor's vectors from there to ±kσ (k sized so the longest is a tenth of the face).
    pub fn overlay(&self, kind: &OverlayKind, values: &[f32], height: u32) -> Overlay {
        let head = self.head_motion();
        let at: Vec<[f32; 3]> =
            self.basis.markers_at(values).iter().map(|p| head.transform_point3(Vec3::from(*p)).to_array()).collect();
        let mut overlay =
            Overlay { dot_px: (height as f32 / 110.0).max(3.0), lift: 0.012 * self.radius, ..Default::default() };
        match kind {
            OverlayKind::Markers => {
                overlay.dots = at.iter().map(|p| (*p, [1.0, 0.85, 0.1, 1.0])).collect();
            }
            &OverlayKind::Vectors(k) => {
                let f = self.basis.factors;
                let motion = |m: usize| head.transform_vector3(Vec3::from(self.basis.marker_motion[m * f + k]));
                let longest = (0..at.len()).map(|m| motion(m).length()).fold(0.0, f32::max);
                let scale = if longest > 0.0 { 0.2 * self.radius / longest } else { 0.0 };
                let (plus, minus) = ([0.85, 0.08, 0.05, 1.0], [0.05, 0.25, 0.9, 1.0]);
                for (m, p) in at.iter().enumerate() {
                    let p = Vec3::from(*p);
                    let d = motion(m) * scale;
                    if d.length() < 1e-6 * self.radius {
                        continue;
                    }
                    overlay.lines.extend([(p.to_array(), plus), ((p + d).to_array(), plus)]);
                    overlay.lines.extend([(p.to_array(), minus), ((p - d).to_array(), minus)]);
                }
                overlay.dots = at.iter().map(|p| (*p, [0.95, 0.95, 0.95, 1.0])).collect();
                overlay.dot_px *= 0.6;
            }
        }
        overlay
    }

    /// Sets the factors, deforms, renders and reads back one still.
    pub fn render(
        &mut self,
        gpu: &Gpu,
        values: &[f32],
        view: View,
        canvas: Canvas,
        overlay: Option<&OverlayKind>,
    ) -> Result<image::RgbaImage, GpuError> {
        let pending = self.submit(gpu, values, view, canvas, overlay)?;
        self.renderer.finish(gpu, pending)
    }

    /// Sets the factors and submits the frame without waiting for it (see [`FaceRenderer::submit`]).
    pub fn submit(
        &mut self,
        gpu: &Gpu,
        values: &[f32],
        view: View,
        canvas: Canvas,
        overlay: Option<&OverlayKind>,
    ) -> Result<PendingFrame, GpuError> {
        let camera = self.camera(view, canvas.size);
        self.submit_from(gpu, values, &camera, canvas, overlay)
    }

    /// As [`Scene::submit`], seen by any camera (the viewer's orbit).
    pub fn submit_from(
        &mut self,
        gpu: &Gpu,
        values: &[f32],
        camera: &Camera,
        canvas: Canvas,
        overlay: Option<&OverlayKind>,
    ) -> Result<PendingFrame, GpuError> {
        let overlay = self.set_frame(gpu, values, camera, canvas, overlay);
        self.renderer.submit(gpu, camera, canvas, &overlay)
    }

    /// Sets the factors and draws the face into a GPU texture, for a window to show.
    pub fn draw(
        &mut self,
        gpu: &Gpu,
        values: &[f32],
        camera: &Camera,
        canvas: Canvas,
        overlay: Option<&OverlayKind>,
    ) -> Result<DrawnFace<'_>, GpuError> {
        let overlay = self.set_frame(gpu, values, camera, canvas, overlay);
        self.renderer.draw(gpu, camera, canvas, &overlay)
    }

    /// Hands the pose for `camera` and the factor values as drawn (the lips held at their
    /// contact, [`FaceBasis::held`]) to the renderer and builds the overlay drawn at them.
    fn set_frame(
        &self,
        gpu: &Gpu,
        values: &[f32],
        camera: &Camera,
        canvas: Canvas,
        overlay: Option<&OverlayKind>,
    ) -> Overlay {
        self.renderer.set_pose(gpu, &self.pose(camera));
        let values = self.basis.held(values);
        self.renderer.set_factors(gpu, &values);
        overlay.map(|k| self.overlay(k, &values, canvas.size.1)).unwrap_or_default()
    }
}
