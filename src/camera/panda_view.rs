//! [`PandaView`]: the two Panda camera views and their framing.

use serde::{Deserialize, Serialize};

use super::{PinholeCamera, Result};

/// The two Panda views of every record.
///
/// Both keep TeLoGraF's viewing *directions* and field of view (pybullet
/// convention, z up, vertical FOV 30 deg; see
/// [`PinholeCamera::from_yaw_pitch`]) but move the camera closer so that the
/// table (top z = 0.62, x in [0, 0.9], y in [-0.75, 0.75]) fills the image:
///
/// | view | target | distance | yaw | pitch | eye |
/// |---|---|---|---|---|---|
/// | `custom` | (0.45, 0, 0.9) | 3.35 m | 90 | -20 | (3.598, 0, 2.046) |
/// | `birds_eye` | (0.45, 0, 0.62) | 2.9 m | 90 | -90 | (0.45, 0, 3.52) |
///
/// TeLoGraF's originals ([`PandaView::telograf_camera`]) are target
/// (-0.5, 0, 0.4) at 4.5 m (custom) and (0, 0, 0.6) at 5 m (bird's-eye); at
/// 5 m the bird's-eye table covers only 56% of the image width.
///
/// Resulting intrinsics at the default 128 x 128: `fx = fy = 64 / tan 15 deg
/// = 238.85` px, `cx = cy = 63.5`. In the custom view the robot faces the
/// camera (image right = world +y, up ~ world +z) and the table's near edge
/// spans ~93% of the width; in the bird's-eye view image right = +y and image
/// up = -x (the robot base at the top), and the table spans ~97% of the width.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PandaView {
    /// Oblique front view (yaw 90, pitch -20).
    Custom,
    /// Top-down view (yaw 90, pitch -90).
    BirdsEye,
}

/// Vertical field of view of both views (degrees).
pub const PANDA_FOV_Y_DEG: f64 = 30.0;

impl PandaView {
    /// Both views, in the order images are stored (view index `c`).
    pub const ALL: [PandaView; 2] = [PandaView::Custom, PandaView::BirdsEye];

    /// Stable name, used in file and topic names (`custom`, `birds_eye`).
    pub fn name(self) -> &'static str {
        match self {
            PandaView::Custom => "custom",
            PandaView::BirdsEye => "birds_eye",
        }
    }

    /// `(target, distance, yaw_deg, pitch_deg)` of this project's framing.
    pub fn framing(self) -> ([f64; 3], f64, f64, f64) {
        match self {
            PandaView::Custom => ([0.45, 0.0, 0.9], 3.35, 90.0, -20.0),
            PandaView::BirdsEye => ([0.45, 0.0, 0.62], 2.9, 90.0, -90.0),
        }
    }

    /// The camera of this view at `width x height` (default 128 x 128).
    pub fn camera(self, width: u32, height: u32) -> Result<PinholeCamera> {
        let (target, distance, yaw, pitch) = self.framing();
        PinholeCamera::from_yaw_pitch(target, distance, yaw, pitch, PANDA_FOV_Y_DEG, width, height)
    }

    /// TeLoGraF's original camera for this view (for comparison only).
    pub fn telograf_camera(self, width: u32, height: u32) -> Result<PinholeCamera> {
        match self {
            PandaView::Custom => PinholeCamera::from_yaw_pitch(
                [-0.5, 0.0, 0.4],
                4.5,
                90.0,
                -20.0,
                PANDA_FOV_Y_DEG,
                width,
                height,
            ),
            PandaView::BirdsEye => PinholeCamera::from_yaw_pitch(
                [0.0, 0.0, 0.6],
                5.0,
                90.0,
                -90.0,
                PANDA_FOV_Y_DEG,
                width,
                height,
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::ImageProjection;

    fn corners() -> [[f64; 3]; 4] {
        [
            [0.0, -0.75, 0.62],
            [0.0, 0.75, 0.62],
            [0.9, -0.75, 0.62],
            [0.9, 0.75, 0.62],
        ]
    }

    #[test]
    fn table_fills_both_views() {
        for view in PandaView::ALL {
            let cam = view.camera(128, 128).unwrap();
            let uv: Vec<[f64; 2]> = corners().iter().map(|&c| cam.project(c).unwrap()).collect();
            for p in &uv {
                assert!(
                    p[0] > -0.5 && p[0] < 127.5 && p[1] > -0.5 && p[1] < 127.5,
                    "{view:?} {p:?}"
                );
            }
            let min_u = uv.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
            let max_u = uv.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
            assert!(
                max_u - min_u > 0.9 * 128.0,
                "{view:?} spans {min_u}..{max_u}"
            );
        }
    }

    #[test]
    fn framing_keeps_telograf_directions() {
        for view in PandaView::ALL {
            let a = view.camera(64, 64).unwrap();
            let b = view.telograf_camera(64, 64).unwrap();
            let ra = a.world_from_camera().rotation;
            let rb = b.world_from_camera().rotation;
            assert!(ra.angle_to(&rb) < 1e-9, "{view:?}");
        }
        let eye = PandaView::Custom.camera(128, 128).unwrap().eye();
        let (c, s) = (20f64.to_radians().cos(), 20f64.to_radians().sin());
        assert!((eye[0] - (0.45 + 3.35 * c)).abs() < 1e-12);
        assert!((eye[2] - (0.9 + 3.35 * s)).abs() < 1e-12);
    }
}
