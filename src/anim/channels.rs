//! What a face does besides its factors: blinks, gaze, head pose and the lower lip's contact with
//! the upper teeth (/f v/), as named channels of a track
//! (JSON keys and CSV columns beside f1…fN) and of `render --set`.
//!
//! Angles are degrees in the head's frame (+y up, +z forward, as every view assumes): yaw turns
//! about +y (positive toward +x), pitch tilts the front up for positive values, roll turns about
//! +z (the top toward −x for positive values). The head's pose is R = R_yaw · R_pitch · R_roll
//! about the face's neck pivot, then its translation (mm). A missing channel is at rest.

use glam::{DMat3, DQuat, EulerRot};

/// The channels by name, with the range each value must lie in.
pub const CHANNELS: [(&str, f64, f64); 12] = [
    ("blink", 0.0, 1.0),
    ("blink_l", 0.0, 1.0),
    ("blink_r", 0.0, 1.0),
    ("gaze_yaw", -60.0, 60.0),
    ("gaze_pitch", -60.0, 60.0),
    ("head_yaw", -90.0, 90.0),
    ("head_pitch", -90.0, 90.0),
    ("head_roll", -90.0, 90.0),
    ("head_x", -1000.0, 1000.0),
    ("head_y", -1000.0, 1000.0),
    ("head_z", -1000.0, 1000.0),
    ("labiodental", 0.0, 1.0),
];

/// Whether `name` is a channel (not a factor).
pub fn is_channel(name: &str) -> bool {
    CHANNELS.iter().any(|(n, ..)| *n == name)
}

/// `name = value` checked against the channel's range: the message says the range.
pub fn check(name: &str, value: f64) -> Result<(), String> {
    match CHANNELS.iter().find(|(n, ..)| *n == name) {
        Some(&(_, lo, hi)) if !(lo..=hi).contains(&value) => {
            let unit = if name.starts_with("blink") {
                " (0 open … 1 shut)"
            } else if name == "labiodental" {
                " (0 apart … 1 the lower lip on the upper teeth)"
            } else if name.starts_with("head_") && name.len() == 6 {
                " mm"
            } else {
                "°"
            };
            Err(format!("{name} = {value} is outside {lo}…{hi}{unit}"))
        }
        _ => Ok(()),
    }
}

/// The channels' values at one moment.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Channels {
    /// Each eye's closure, 0 open … 1 shut: `[left, right]`, the head's own left being the eye at
    /// +x (on the viewer's right in a front view).
    pub blink: [f64; 2],
    /// Where both eyes look (yaw, pitch in degrees from straight ahead), converging on a point
    /// [`GAZE_DISTANCE_MM`] away; `None` leaves the gaze to `--gaze`.
    pub gaze: Option<[f64; 2]>,
    /// Where natural gaze moves the eyes from where `--gaze` aims them (yaw, pitch in degrees;
    /// see `behaviour`); not used where `gaze` says where they look.
    pub gaze_offset: [f64; 2],
    /// The head's yaw, pitch and roll (degrees).
    pub head_rotation: [f64; 3],
    /// The head's translation (mm).
    pub head_translation: [f64; 3],
    /// How far the lower lip is drawn onto the upper incisors, 0 … 1 (/f v/; see
    /// `appearance::labiodental`).
    pub labiodental: f64,
}

/// How far the point the eyes converge on is, when the channels say where they look (mm).
pub const GAZE_DISTANCE_MM: f64 = 1000.0;

impl Channels {
    /// The channels from named values (names that are no channel are skipped): `blink` closes
    /// both eyes, `blink_l`/`blink_r` one each (an eye takes the larger); gaze is set when either
    /// of its angles is.
    pub fn from_named<'a>(values: impl IntoIterator<Item = (&'a str, f64)>) -> Channels {
        let mut c = Channels::default();
        let (mut both, mut gaze) = (0.0f64, None::<[f64; 2]>);
        for (name, v) in values {
            match name {
                "blink" => both = both.max(v),
                "blink_l" => c.blink[0] = c.blink[0].max(v),
                "blink_r" => c.blink[1] = c.blink[1].max(v),
                "gaze_yaw" => gaze.get_or_insert([0.0; 2])[0] = v,
                "gaze_pitch" => gaze.get_or_insert([0.0; 2])[1] = v,
                "head_yaw" => c.head_rotation[0] = v,
                "head_pitch" => c.head_rotation[1] = v,
                "head_roll" => c.head_rotation[2] = v,
                "head_x" => c.head_translation[0] = v,
                "head_y" => c.head_translation[1] = v,
                "head_z" => c.head_translation[2] = v,
                "labiodental" => c.labiodental = v,
                _ => {}
            }
        }
        c.blink = c.blink.map(|b| b.max(both));
        c.gaze = gaze;
        c
    }

    /// Whether the head is away from its rest pose.
    pub fn moves_head(&self) -> bool {
        self.head_rotation != [0.0; 3] || self.head_translation != [0.0; 3]
    }

    /// The head's rotation as a matrix in the head's frame.
    pub fn head_matrix(&self) -> DMat3 {
        let [yaw, pitch, roll] = self.head_rotation.map(f64::to_radians);
        DMat3::from_quat(DQuat::from_euler(EulerRot::YXZ, yaw, -pitch, roll))
    }
}

/// A rotation in the head's frame as yaw, pitch and roll (degrees), the inverse of
/// [`Channels::head_matrix`].
pub fn head_angles(rotation: DMat3) -> [f64; 3] {
    let (yaw, x, roll) = DQuat::from_mat3(&rotation).to_euler(EulerRot::YXZ);
    [yaw.to_degrees(), (-x).to_degrees(), roll.to_degrees()]
}

/// The model's axes (x toward the speaker's right, y forward, z up; see `mocap`) in the head's
/// frame: mesh = A · model. A is its own inverse.
pub const MODEL_TO_HEAD: DMat3 = DMat3::from_cols(
    glam::DVec3::new(-1.0, 0.0, 0.0),
    glam::DVec3::new(0.0, 0.0, 1.0),
    glam::DVec3::new(0.0, 1.0, 0.0),
);

/// The head's channels, in the order [`head_channels`] gives them.
pub const HEAD_CHANNELS: [&str; 6] = ["head_yaw", "head_pitch", "head_roll", "head_x", "head_y", "head_z"];

/// The head channels (yaw, pitch, roll in degrees; x, y, z in mm: [`HEAD_CHANNELS`]) of a head's
/// rotation and shift measured in the model's axes.
pub fn head_channels(rotation: DMat3, shift_mm: [f64; 3]) -> [f64; 6] {
    let [yaw, pitch, roll] = head_angles(MODEL_TO_HEAD * rotation * MODEL_TO_HEAD);
    let [x, y, z] = (MODEL_TO_HEAD * glam::DVec3::from(shift_mm)).to_array();
    [yaw, pitch, roll, x, y, z]
}

/// The direction (unit, head frame) of a gaze of `yaw`, `pitch` degrees from straight ahead (+z).
pub fn gaze_direction([yaw, pitch]: [f64; 2]) -> glam::DVec3 {
    let (yaw, pitch) = (yaw.to_radians(), pitch.to_radians());
    glam::DVec3::new(yaw.sin() * pitch.cos(), pitch.sin(), yaw.cos() * pitch.cos())
}

#[cfg(test)]
mod tests {
    /// Turned about the model's axes, the head turns as its channels name: about the vertical
    /// (z) from the speaker's right toward the front is a yaw toward the head's left (+x); about
    /// the speaker's right (x), the front rising, a pitch up; about the front (y), the top toward
    /// the speaker's right (the head's −x), a positive roll.
    #[test]
    fn the_models_turns_are_the_heads_channels() {
        let (a, deg) = (0.1f64, 0.1f64.to_degrees());
        let close = |got: [f64; 6], want: [f64; 6]| got.iter().zip(&want).all(|(g, w)| (g - w).abs() < 1e-9);
        assert!(close(head_channels(DMat3::from_rotation_z(a), [0.0; 3]), [deg, 0.0, 0.0, 0.0, 0.0, 0.0]));
        assert!(close(head_channels(DMat3::from_rotation_x(a), [0.0; 3]), [0.0, deg, 0.0, 0.0, 0.0, 0.0]));
        assert!(close(head_channels(DMat3::from_rotation_y(a), [0.0; 3]), [0.0, 0.0, deg, 0.0, 0.0, 0.0]));
        // 1 mm to the speaker's right, 2 forward, 3 up: the head's −x, +z, +y.
        assert!(close(head_channels(DMat3::IDENTITY, [1.0, 2.0, 3.0]), [0.0, 0.0, 0.0, -1.0, 3.0, 2.0]));
    }

    use super::*;

    #[test]
    fn angles_round_trip_and_mean_what_the_docs_say() {
        let c = Channels { head_rotation: [20.0, -10.0, 5.0], ..Default::default() };
        let back = head_angles(c.head_matrix());
        for (a, b) in back.iter().zip(c.head_rotation) {
            assert!((a - b).abs() < 1e-9, "{back:?}");
        }
        let forward = glam::DVec3::Z;
        let turned = |r: [f64; 3]| Channels { head_rotation: r, ..Default::default() }.head_matrix() * forward;
        assert!(turned([30.0, 0.0, 0.0]).x > 0.4, "yaw turns the face toward +x");
        assert!(turned([0.0, 30.0, 0.0]).y > 0.4, "positive pitch turns the face up");
        let up = Channels { head_rotation: [0.0, 0.0, 30.0], ..Default::default() }.head_matrix() * glam::DVec3::Y;
        assert!(up.x < -0.4, "positive roll turns the top toward −x");
        let g = gaze_direction([30.0, 20.0]);
        assert!(g.x > 0.4 && g.y > 0.3 && (g.length() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn blinks_combine_and_ranges_are_checked() {
        let c = Channels::from_named([("blink", 0.5), ("blink_r", 0.8), ("f1", 3.0)]);
        assert_eq!(c.blink, [0.5, 0.8]);
        assert_eq!(c.gaze, None);
        assert_eq!(Channels::from_named([("gaze_pitch", 5.0)]).gaze, Some([0.0, 5.0]));
        assert!(check("blink", 1.2).unwrap_err().contains("0…1"));
        assert!(check("head_x", 2000.0).unwrap_err().contains("mm"));
        assert!(check("gaze_yaw", 15.0).is_ok());
        assert!(check("f1", 1e6).is_ok());
    }
}
