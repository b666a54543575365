//! [`PinholeCamera`] and its Foxglove export [`CameraCalibration`].

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::{CameraError, ImageProjection, Result};

/// An ideal pinhole camera: intrinsics `K = [fx 0 cx; 0 fy cy; 0 0 1]` and the
/// pose of its optical frame (`x` right, `y` down, `z` forward) in the world.
///
/// Square pixels; the vertical field of view spans the full image height, so
/// `fy = (height / 2) / tan(fov_y / 2)`, `fx = fy`, and the principal point is
/// the image centre `cx = (width - 1) / 2`, `cy = (height - 1) / 2` (pixel
/// centres at integers, see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct PinholeCamera {
    width: u32,
    height: u32,
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    world_from_camera: Isometry3<f64>,
}

/// Foxglove's `foxglove.CameraCalibration` message, less its timestamp (the
/// MCAP writer stamps it with the simulation clock). Field names and layouts
/// follow the schema: `K` 3 x 3 and `R` 3 x 3 row-major, `P` 3 x 4 row-major.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[allow(non_snake_case)]
pub struct CameraCalibration {
    /// Frame of reference of the camera (its optical frame).
    pub frame_id: String,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Distortion model name: `"plumb_bob"` with all-zero `D` (no distortion).
    pub distortion_model: String,
    /// Distortion parameters (five zeros).
    pub D: Vec<f64>,
    /// Intrinsic matrix, row-major.
    pub K: [f64; 9],
    /// Rectification matrix, row-major (identity: monocular camera).
    pub R: [f64; 9],
    /// Projection matrix, row-major (`[K | 0]`).
    pub P: [f64; 12],
}

impl PinholeCamera {
    /// A camera at `eye` looking at `target`, with `up` the world direction that
    /// appears up in the image (it need not be orthogonal to the view direction,
    /// only not parallel to it). `fov_y_deg` is the vertical field of view.
    pub fn look_at(
        eye: [f64; 3],
        target: [f64; 3],
        up: [f64; 3],
        fov_y_deg: f64,
        width: u32,
        height: u32,
    ) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(CameraError::EmptyImage { width, height });
        }
        if !(fov_y_deg > 0.0 && fov_y_deg < 180.0) {
            return Err(CameraError::InvalidFov(fov_y_deg));
        }
        let degenerate = || CameraError::DegenerateLookAt { eye, target, up };
        let forward = (Vector3::from(target) - Vector3::from(eye))
            .try_normalize(1e-12)
            .ok_or_else(degenerate)?;
        let right = forward
            .cross(&Vector3::from(up))
            .try_normalize(1e-12)
            .ok_or_else(degenerate)?;
        let down = forward.cross(&right);
        // Columns: the optical axes expressed in the world frame.
        let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[right, down, forward]));
        let world_from_camera = Isometry3::from_parts(
            Translation3::from(Vector3::from(eye)),
            UnitQuaternion::from_rotation_matrix(&rot),
        );
        let fy = f64::from(height) / 2.0 / (fov_y_deg.to_radians() / 2.0).tan();
        Ok(Self::square_pixels(width, height, fy, world_from_camera))
    }

    /// A camera placed the way pybullet's `computeViewMatrixFromYawPitchRoll`
    /// places it (z up, roll 0), the convention of TeLoGraF's camera
    /// parameters: the eye sits at `distance` from `target` along
    /// `(cos p sin y, -cos p cos y, -sin p)` for yaw `y` and pitch `p`, and the
    /// image up direction is `(sin p sin y, -sin p cos y, cos p)`.
    pub fn from_yaw_pitch(
        target: [f64; 3],
        distance: f64,
        yaw_deg: f64,
        pitch_deg: f64,
        fov_y_deg: f64,
        width: u32,
        height: u32,
    ) -> Result<Self> {
        let (y, p) = (yaw_deg.to_radians(), pitch_deg.to_radians());
        let dir = [p.cos() * y.sin(), -p.cos() * y.cos(), -p.sin()];
        let eye = [
            target[0] + distance * dir[0],
            target[1] + distance * dir[1],
            target[2] + distance * dir[2],
        ];
        let up = [p.sin() * y.sin(), -p.sin() * y.cos(), p.cos()];
        Self::look_at(eye, target, up, fov_y_deg, width, height)
    }

    /// Focal length along `u`, in pixels.
    pub fn fx(&self) -> f64 {
        self.fx
    }

    /// Focal length along `v`, in pixels.
    pub fn fy(&self) -> f64 {
        self.fy
    }

    /// Principal point `(cx, cy)` in pixels.
    pub fn principal_point(&self) -> [f64; 2] {
        [self.cx, self.cy]
    }

    /// Camera position in the world.
    pub fn eye(&self) -> [f64; 3] {
        let t = self.world_from_camera.translation.vector;
        [t.x, t.y, t.z]
    }

    /// Pose of the optical frame in the world (the extrinsics).
    pub fn world_from_camera(&self) -> &Isometry3<f64> {
        &self.world_from_camera
    }

    /// A world point in the optical frame.
    pub fn to_camera(&self, world: [f64; 3]) -> [f64; 3] {
        let p = self
            .world_from_camera
            .inverse_transform_point(&Point3::from(world));
        [p.x, p.y, p.z]
    }

    /// The intrinsic matrix `K`, row-major.
    pub fn k(&self) -> [f64; 9] {
        [self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0]
    }

    /// Foxglove `CameraCalibration` fields of this camera, in frame `frame_id`.
    pub fn calibration(&self, frame_id: &str) -> CameraCalibration {
        CameraCalibration {
            frame_id: frame_id.to_owned(),
            width: self.width,
            height: self.height,
            distortion_model: "plumb_bob".to_owned(),
            D: vec![0.0; 5],
            K: self.k(),
            R: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            P: [
                self.fx, 0.0, self.cx, 0.0, 0.0, self.fy, self.cy, 0.0, 0.0, 0.0, 1.0, 0.0,
            ],
        }
    }

    /// The same camera at another resolution (same field of view and pose).
    pub fn with_size(&self, width: u32, height: u32) -> Result<Self> {
        if width == 0 || height == 0 {
            return Err(CameraError::EmptyImage { width, height });
        }
        let fy = self.fy * f64::from(height) / f64::from(self.height);
        Ok(Self::square_pixels(
            width,
            height,
            fy,
            self.world_from_camera,
        ))
    }

    /// Square pixels of focal length `f` (px), principal point at the image
    /// centre.
    fn square_pixels(width: u32, height: u32, f: f64, world_from_camera: Isometry3<f64>) -> Self {
        Self {
            width,
            height,
            fx: f,
            fy: f,
            cx: (f64::from(width) - 1.0) / 2.0,
            cy: (f64::from(height) - 1.0) / 2.0,
            world_from_camera,
        }
    }
}

impl ImageProjection for PinholeCamera {
    fn image_size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    fn project(&self, world: [f64; 3]) -> Option<[f64; 2]> {
        let [x, y, z] = self.to_camera(world);
        if z <= 1e-9 {
            return None;
        }
        Some([self.fx * x / z + self.cx, self.fy * y / z + self.cy])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn telograf_custom_camera_sits_in_front_of_the_table() {
        // yaw 90, pitch -20, distance 4.5 from (-0.5, 0, 0.4):
        // eye = target + 4.5 (cos 20, 0, sin 20).
        let cam = PinholeCamera::from_yaw_pitch([-0.5, 0.0, 0.4], 4.5, 90.0, -20.0, 30.0, 128, 128)
            .unwrap();
        let e = cam.eye();
        let c = 20f64.to_radians().cos();
        let s = 20f64.to_radians().sin();
        assert!((e[0] - (-0.5 + 4.5 * c)).abs() < 1e-12);
        assert!(e[1].abs() < 1e-12);
        assert!((e[2] - (0.4 + 4.5 * s)).abs() < 1e-12);
        // The target projects to the principal point; +y appears to the right.
        let uv = cam.project([-0.5, 0.0, 0.4]).unwrap();
        assert!((uv[0] - 63.5).abs() < 1e-9 && (uv[1] - 63.5).abs() < 1e-9);
        assert!(cam.project([-0.5, 0.5, 0.4]).unwrap()[0] > 63.5);
        assert!(cam.project([-0.5, 0.0, 0.9]).unwrap()[1] < 63.5);
    }

    #[test]
    fn focal_length_matches_fov() {
        let cam = PinholeCamera::look_at([0.0, 0.0, 5.0], [0.0; 3], [1.0, 0.0, 0.0], 90.0, 100, 50)
            .unwrap();
        assert!((cam.fy() - 25.0).abs() < 1e-12);
        let cal = cam.calibration("cam");
        assert_eq!(cal.K[2], 49.5);
        assert_eq!(cal.K[5], 24.5);
        assert_eq!(cal.P[3], 0.0);
        assert_eq!(cal.D.len(), 5);
        // Behind the camera: no projection.
        assert!(cam.project([0.0, 0.0, 6.0]).is_none());
    }

    #[test]
    fn calibration_serialises_with_foxglove_field_names() {
        let cam = PinholeCamera::look_at([0.0, 0.0, 5.0], [0.0; 3], [1.0, 0.0, 0.0], 30.0, 128, 96)
            .unwrap();
        let v = serde_json::to_value(cam.calibration("custom")).unwrap();
        for key in [
            "frame_id",
            "width",
            "height",
            "distortion_model",
            "D",
            "K",
            "R",
            "P",
        ] {
            assert!(v.get(key).is_some(), "{key}");
        }
        assert_eq!(v["K"].as_array().unwrap().len(), 9);
        assert_eq!(v["P"].as_array().unwrap().len(), 12);
        assert_eq!(v["height"], 96);
        // K maps a camera-frame point like project() does.
        let k = cam.k();
        let p = [0.3, -0.2, 0.0];
        let c = cam.to_camera(p);
        let u = (k[0] * c[0] + k[2] * c[2]) / c[2];
        let w = (k[4] * c[1] + k[5] * c[2]) / c[2];
        let uv = cam.project(p).unwrap();
        assert!((u - uv[0]).abs() < 1e-12 && (w - uv[1]).abs() < 1e-12);
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        assert!(PinholeCamera::look_at([0.0; 3], [0.0; 3], [0.0, 0.0, 1.0], 30.0, 8, 8).is_err());
        assert!(
            PinholeCamera::look_at([0.0, 0.0, 1.0], [0.0; 3], [0.0, 0.0, 1.0], 30.0, 8, 8).is_err()
        );
        assert!(
            PinholeCamera::look_at([1.0, 0.0, 0.0], [0.0; 3], [0.0, 0.0, 1.0], 0.0, 8, 8).is_err()
        );
        assert!(
            PinholeCamera::look_at([1.0, 0.0, 0.0], [0.0; 3], [0.0, 0.0, 1.0], 30.0, 0, 8).is_err()
        );
    }
}
