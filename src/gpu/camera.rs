//! An orbit camera around the face, the preset views of the method's figures, and any other angle.

use glam::{Mat4, Vec3};

/// Where the camera looks from: a preset, or any yaw and pitch around the face.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum View {
    /// Straight on.
    Front,
    /// From the face's left (+x).
    Profile,
    /// 35° toward the left, slightly from above.
    ThreeQuarter,
    /// From behind.
    Back,
    /// Degrees about the vertical (0 = front, 90 = the face's left) and up.
    Angles {
        /// About the vertical.
        yaw_deg: f32,
        /// Up from the horizontal.
        pitch_deg: f32,
    },
}

impl View {
    /// Yaw and pitch in degrees.
    pub fn angles(self) -> (f32, f32) {
        match self {
            View::Front => (0.0, 0.0),
            View::Profile => (90.0, 0.0),
            View::ThreeQuarter => (35.0, 8.0),
            View::Back => (180.0, 0.0),
            View::Angles { yaw_deg, pitch_deg } => (yaw_deg, pitch_deg),
        }
    }
}

impl std::str::FromStr for View {
    type Err = String;

    /// `front`, `profile`, `three-quarter`, `back`, or `yaw=DEG,pitch=DEG` (either may be left out).
    fn from_str(text: &str) -> Result<View, String> {
        Ok(match text {
            "front" => View::Front,
            "profile" => View::Profile,
            "three-quarter" => View::ThreeQuarter,
            "back" => View::Back,
            _ => {
                let (mut yaw_deg, mut pitch_deg) = (0.0, 0.0);
                for item in text.split(',').map(str::trim) {
                    let (key, value) = item.split_once('=').ok_or_else(|| {
                        format!("view `{text}`: expected front, profile, three-quarter, back or yaw=DEG,pitch=DEG")
                    })?;
                    let value: f32 = value
                        .trim()
                        .parse()
                        .ok()
                        .filter(|v: &f32| v.is_finite())
                        .ok_or_else(|| format!("view `{text}`: `{value}` is not a number of degrees"))?;
                    match key.trim() {
                        "yaw" => yaw_deg = value,
                        "pitch" if value.abs() < 90.0 => pitch_deg = value,
                        "pitch" => return Err(format!("view `{text}`: pitch must lie strictly between -90 and 90")),
                        other => return Err(format!("view `{text}`: unknown angle `{other}` (yaw or pitch)")),
                    }
                }
                View::Angles { yaw_deg, pitch_deg }
            }
        })
    }
}

impl std::fmt::Display for View {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            View::Front => f.write_str("front"),
            View::Profile => f.write_str("profile"),
            View::ThreeQuarter => f.write_str("three-quarter"),
            View::Back => f.write_str("back"),
            View::Angles { yaw_deg, pitch_deg } => write!(f, "yaw={yaw_deg},pitch={pitch_deg}"),
        }
    }
}

impl TryFrom<String> for View {
    type Error = String;
    fn try_from(text: String) -> Result<View, String> {
        text.parse()
    }
}

impl From<View> for String {
    fn from(view: View) -> String {
        view.to_string()
    }
}

/// How much of the person a preset camera frames.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Shot {
    /// The head fills the frame: a close-up of the face.
    #[default]
    Face,
    /// Head and shoulders, as interview-style stimuli are shot: the head about a third of the
    /// frame's height, its centre on the upper third line; closer where the mesh ends higher up
    /// (a bust cut at the chest), so that its cut stays below the frame.
    Portrait,
}

/// Looks at `target` from `distance`, rotated `yaw` about +y (0 = from +z) and `pitch` up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// The point looked at (mesh coordinates).
    pub target: Vec3,
    /// How far the eye is from the target (mesh units).
    pub distance: f32,
    /// Radians about +y; 0 looks from +z (the face's front).
    pub yaw: f32,
    /// Radians up from the horizontal.
    pub pitch: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

impl Camera {
    /// A preset view of the head's sphere (`center`, `radius`) in an image of `aspect` = w / h:
    /// the sphere fits the image ([`Shot::Face`]) or a third of it ([`Shot::Portrait`]), a
    /// portrait showing nothing below `floor` (the mesh's lowest height; −∞ for none).
    pub fn framing(view: View, shot: Shot, center: Vec3, radius: f32, floor: f32, aspect: f32) -> Camera {
        let (yaw, pitch) = view.angles();
        let (yaw, pitch) = (yaw.to_radians(), pitch.to_radians());
        let fov_y = 25f32.to_radians();
        let half = (fov_y / 2.0).tan().min((fov_y / 2.0).tan() * aspect).atan();
        let close = radius / half.sin();
        match shot {
            Shot::Face => Camera { target: center, distance: close, yaw, pitch, fov_y },
            Shot::Portrait => {
                // The image's half-height at the head, the head's centre a third of it down from
                // the top, so the image's bottom is 4/3 of it below that centre (and kept a tenth
                // of the way above the floor, which a camera from above sees past).
                // A short mesh is framed closer, and shifted less, down to the face's framing.
                let tan = (fov_y / 2.0).tan();
                let above_floor = 0.9 * (center.y - floor).max(0.0);
                let distance = (2.0 * close).min(0.75 * above_floor / tan).max(close);
                let half_height = distance * tan;
                let shift = (half_height / 3.0).min(above_floor - half_height).max(0.0);
                Camera { target: center - Vec3::Y * shift, distance, yaw, pitch, fov_y }
            }
        }
    }

    /// Where the camera is (mesh coordinates).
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
