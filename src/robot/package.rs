//! [`PackageMap`]: resolution of `package://NAME/rest` mesh URIs to files.

use std::path::{Path, PathBuf};

use super::error::{Result, RobotError};

/// How `package://NAME/rest` URIs are turned into files.
///
/// Candidates are tried in this order and the first existing file wins:
/// 1. explicit mappings `NAME=DIR` (from `--package-path`), giving `DIR/rest`;
/// 2. each directory `D` of `ROS_PACKAGE_PATH` (if [`PackageMap::use_ros_package_path`]):
///    `D/NAME/rest`, and `D/rest` when `D` itself is named `NAME`;
/// 3. the URDF's own folder and each of its parents `P`: `P/NAME/rest`, then
///    `P/rest` (pybullet-style files write `package://meshes/...` relative to
///    the URDF, which the first form finds).
///
/// Plain relative filenames resolve against the URDF's folder, `file://` URIs
/// are absolute paths.
#[derive(Debug, Clone, Default)]
pub struct PackageMap {
    mappings: Vec<(String, PathBuf)>,
    ros_package_path: Vec<PathBuf>,
}

impl PackageMap {
    /// No mappings; `ROS_PACKAGE_PATH` is not consulted.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a mapping `name -> dir`.
    pub fn with(mut self, name: impl Into<String>, dir: impl Into<PathBuf>) -> Self {
        self.mappings.push((name.into(), dir.into()));
        self
    }

    /// Parses `NAME=DIR`.
    pub fn with_mapping(self, spec: &str) -> Result<Self> {
        match spec.split_once('=') {
            Some((name, dir)) if !name.is_empty() && !dir.is_empty() => Ok(self.with(name, dir)),
            _ => Err(RobotError::PackageMapping(spec.to_owned())),
        }
    }

    /// Also searches the directories of the `ROS_PACKAGE_PATH` environment
    /// variable (colon-separated), if set.
    pub fn use_ros_package_path(self) -> Self {
        match std::env::var_os("ROS_PACKAGE_PATH") {
            Some(v) => self.with_ros_dirs(std::env::split_paths(&v)),
            None => self,
        }
    }

    /// Searches these directories as if they were `ROS_PACKAGE_PATH` entries.
    pub fn with_ros_dirs(mut self, dirs: impl IntoIterator<Item = PathBuf>) -> Self {
        self.ros_package_path
            .extend(dirs.into_iter().filter(|p| !p.as_os_str().is_empty()));
        self
    }

    /// Candidate files for `uri`, referenced from a URDF in `urdf_dir`, in search order.
    pub fn candidates(&self, uri: &str, urdf_dir: &Path) -> Vec<PathBuf> {
        if let Some(rest) = uri.strip_prefix("package://") {
            let (name, rel) = rest.split_once('/').unwrap_or((rest, ""));
            let mut out = Vec::new();
            for (n, dir) in &self.mappings {
                if n == name {
                    out.push(dir.join(rel));
                }
            }
            for d in &self.ros_package_path {
                out.push(d.join(name).join(rel));
                if d.file_name().is_some_and(|f| f == name) {
                    out.push(d.join(rel));
                }
            }
            for p in urdf_dir.ancestors() {
                out.push(p.join(name).join(rel));
                out.push(p.join(rel));
            }
            out
        } else if let Some(abs) = uri.strip_prefix("file://") {
            vec![PathBuf::from(abs)]
        } else {
            vec![urdf_dir.join(uri)]
        }
    }

    /// The first existing candidate, or all candidates tried.
    pub fn resolve(
        &self,
        uri: &str,
        urdf_dir: &Path,
    ) -> std::result::Result<PathBuf, Vec<PathBuf>> {
        let cands = self.candidates(uri, urdf_dir);
        match cands.iter().find(|p| p.is_file()) {
            Some(p) => Ok(p.clone()),
            None => Err(cands),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mapping_parses_and_rejects() {
        assert!(PackageMap::new().with_mapping("a=b").is_ok());
        assert!(PackageMap::new().with_mapping("ab").is_err());
        assert!(PackageMap::new().with_mapping("=b").is_err());
    }

    #[test]
    fn search_order_is_mapping_then_ros_then_urdf_folders() {
        let m = PackageMap::new()
            .with("pkg", "/map")
            .with_ros_dirs([PathBuf::from("/ros"), PathBuf::from("/ws/pkg")]);
        let c = m.candidates("package://pkg/m/a.stl", Path::new("/u/urdf"));
        let pos = |p: &str| {
            c.iter()
                .position(|x| x == Path::new(p))
                .unwrap_or(usize::MAX)
        };
        assert!(pos("/map/m/a.stl") < pos("/ros/pkg/m/a.stl"));
        assert!(pos("/ros/pkg/m/a.stl") < pos("/ws/pkg/m/a.stl"));
        assert!(pos("/ws/pkg/m/a.stl") < pos("/u/urdf/pkg/m/a.stl"));
        assert!(pos("/u/urdf/pkg/m/a.stl") < pos("/u/pkg/m/a.stl"));
        assert!(pos("/u/pkg/m/a.stl") < usize::MAX);
        // pybullet style: package://meshes/x.stl next to the URDF.
        let c = m.candidates("package://meshes/x.stl", Path::new("/u/urdf"));
        assert!(c.contains(&PathBuf::from("/u/urdf/meshes/x.stl")));
        // Relative and file:// names.
        assert_eq!(
            m.candidates("m/a.stl", Path::new("/u")),
            vec![PathBuf::from("/u/m/a.stl")]
        );
        assert_eq!(
            m.candidates("file:///abs/a.stl", Path::new("/u")),
            vec![PathBuf::from("/abs/a.stl")]
        );
    }

    #[test]
    fn explicit_mapping_comes_first() {
        let m = PackageMap::new().with("pkg", "/x");
        let c = m.candidates("package://pkg/meshes/a.stl", Path::new("/u/urdf"));
        assert_eq!(c[0], PathBuf::from("/x/meshes/a.stl"));
        assert!(c.contains(&PathBuf::from("/u/meshes/a.stl")));
        assert!(c.contains(&PathBuf::from("/u/pkg/meshes/a.stl")));
    }
}
