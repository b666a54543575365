//! Precision choices of the robot module in one place: everything is `f64`.
//!
//! Kinematics use nalgebra ([`Pose`] = `Isometry3<f64>`); parry 0.31 and rapier
//! 0.36 use glam-based types, converted here.

use parry3d_f64::math as pm;

/// Scalar type of kinematics and collision.
pub type Real = f64;
/// A rigid transform (rotation + translation).
pub type Pose = nalgebra::Isometry3<Real>;
/// A 3-vector.
pub type Vec3 = nalgebra::Vector3<Real>;
/// A 3-point.
pub type Point3 = nalgebra::Point3<Real>;

/// nalgebra pose -> parry pose.
pub(crate) fn to_parry(p: &Pose) -> pm::Pose {
    let q = p.rotation.quaternion();
    pm::Pose::from_parts(
        pm::Vector::new(p.translation.x, p.translation.y, p.translation.z),
        pm::Rotation::from_xyzw(q.i, q.j, q.k, q.w),
    )
}

/// nalgebra vector -> parry vector.
pub(crate) fn to_parry_vec(v: &Vec3) -> pm::Vector {
    pm::Vector::new(v.x, v.y, v.z)
}

/// parry vector -> nalgebra vector.
pub(crate) fn from_parry_vec(v: pm::Vector) -> Vec3 {
    Vec3::new(v.x, v.y, v.z)
}

/// Row-major 4x4 homogeneous matrix of a pose (16 numbers).
pub fn pose_to_row_major(p: &Pose) -> [Real; 16] {
    let m = p.to_homogeneous();
    let mut out = [0.0; 16];
    for r in 0..4 {
        for c in 0..4 {
            out[4 * r + c] = m[(r, c)];
        }
    }
    out
}

/// Pose from URDF `xyz` and `rpy` (fixed-axis roll about x, pitch about y, yaw about z:
/// R = Rz(yaw) Ry(pitch) Rx(roll)).
pub fn pose_from_xyz_rpy(xyz: [Real; 3], rpy: [Real; 3]) -> Pose {
    Pose::from_parts(
        nalgebra::Translation3::new(xyz[0], xyz[1], xyz[2]),
        nalgebra::UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    )
}
