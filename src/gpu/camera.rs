//! An orbit camera around the face, and the three preset views of the method's figures.

use glam::{Mat4, Vec3};

/// A preset view direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum View {
    Front,
    /// From the face's left (+x).
    Profile,
    /// 35° toward the left, slightly from above.
    ThreeQuarter,
}

/// Looks at `target` from `distance`, rotated `yaw` about +y (0 = from +z) and `pitch` up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub target: Vec3,
    pub distance: f32,
    pub yaw: f32,
    pub pitch: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

impl Camera {
    /// A preset view that fits a sphere (`center`, `radius`) into an image of `aspect` = w / h.
    pub fn framing(view: View, center: Vec3, radius: f32, aspect: f32) -> Camera {
        let (yaw, pitch) = match view {
            View::Front => (0.0, 0.0),
            View::Profile => (90f32.to_radians(), 0.0),
            View::ThreeQuarter => (35f32.to_radians(), 8f32.to_radians()),
        };
        let fov_y = 25f32.to_radians();
        let half = (fov_y / 2.0).tan().min((fov_y / 2.0).tan() * aspect).atan();
        Camera { target: center, distance: radius / half.sin(), yaw, pitch, fov_y }
    }

    pub fn eye(&self) -> Vec3 {
        let dir = Vec3::new(self.yaw.sin() * self.pitch.cos(), self.pitch.sin(), self.yaw.cos() * self.pitch.cos());
        self.target + dir * self.distance
    }

    /// Projection × view, depth 0..1 (WebGPU's clip space).
    pub fn view_proj(&self, aspect: f32, depth_range: f32) -> Mat4 {
        let near = (self.distance - depth_range).max(self.distance * 0.05);
        let far = self.distance + depth_range;
        let proj = glam::camera::rh::proj::directx::perspective(self.fov_y, aspect, near, far);
        proj * glam::camera::rh::view::look_at_mat4(self.eye(), self.target, Vec3::Y)
    }
}
