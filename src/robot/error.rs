//! [`RobotError`]: everything that can go wrong loading or using a robot model.

use std::path::PathBuf;

/// Errors of the robot subsystem (URDF import, kinematics, collision, IK).
///
/// Messages name the file, the URDF element and the link or joint concerned;
/// paths come last.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RobotError {
    /// A file could not be read.
    #[error("cannot read {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The URDF XML could not be parsed.
    #[error("invalid URDF: {message}: {path}")]
    Parse {
        /// The URDF file (or `<string>`).
        path: PathBuf,
        /// What the parser said.
        message: String,
    },
    /// The URDF is well-formed XML but describes no valid kinematic tree.
    #[error("invalid URDF: {element} '{name}': {message}: {path}")]
    Invalid {
        /// The URDF file (or `<string>`).
        path: PathBuf,
        /// The element: `joint`, `link`, `mimic`, `visual`, `collision`, `material`.
        element: &'static str,
        /// The joint or link name.
        name: String,
        /// What is wrong.
        message: String,
    },
    /// A mesh referenced by a link could not be located.
    #[error("mesh '{uri}' of link '{link}' ({element}) not found (searched {searched:?}): {path}")]
    MeshNotFound {
        /// The URDF file.
        path: PathBuf,
        /// The link.
        link: String,
        /// `visual` or `collision`.
        element: &'static str,
        /// The filename attribute as written.
        uri: String,
        /// The candidate paths that were tried.
        searched: Vec<PathBuf>,
    },
    /// A mesh file exists but could not be read as a mesh.
    #[error("cannot read mesh of link '{link}' ({element}): {message}: {mesh}")]
    Mesh {
        /// The link.
        link: String,
        /// `visual` or `collision`.
        element: &'static str,
        /// The mesh file.
        mesh: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A `--package-path NAME=DIR` mapping is malformed.
    #[error("package mapping '{0}' is not of the form NAME=DIR")]
    PackageMapping(String),
    /// No link of that name.
    #[error("no link named '{0}'")]
    UnknownLink(String),
    /// No joint of that name (or it is not an active joint of the chain).
    #[error("no joint named '{0}'")]
    UnknownJoint(String),
    /// A configuration has the wrong number of joint values.
    #[error("configuration has {got} values, the chain has {expected} degrees of freedom")]
    DofMismatch {
        /// Degrees of freedom of the chain.
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// A joint value is outside its limits.
    #[error("joint '{joint}' at {value} is outside [{lower}, {upper}]")]
    JointLimit {
        /// The joint.
        joint: String,
        /// The value.
        value: f64,
        /// Lower limit.
        lower: f64,
        /// Upper limit.
        upper: f64,
    },
    /// A joint moves faster than its velocity limit between two trajectory steps.
    #[error("joint '{joint}' moves at {velocity} (limit {limit}) between steps {step} and {}", step + 1)]
    VelocityLimit {
        /// The joint.
        joint: String,
        /// Index of the first of the two steps.
        step: usize,
        /// |dq| / dt.
        velocity: f64,
        /// The limit.
        limit: f64,
    },
    /// A geometric query is not supported by parry for this shape pair.
    #[error("collision query unsupported for link '{0}'")]
    Unsupported(String),
}

/// Result of the robot subsystem.
pub type Result<T> = std::result::Result<T, RobotError>;
