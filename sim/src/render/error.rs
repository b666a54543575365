//! [`RenderError`]: everything that can go wrong while rendering.

/// Errors of the render subsystem.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// No wgpu adapter (Vulkan or GL) could be found.
    #[error(
        "no graphics adapter found (tried backends: {tried}); on a machine without a GPU install \
         Mesa's CPU Vulkan driver, Debian/Ubuntu package `mesa-vulkan-drivers` (lavapipe), \
         e.g. with `tools/install-system-deps`"
    )]
    NoAdapter {
        /// The backends that were searched.
        tried: String,
    },
    /// The adapter refused to create a device.
    #[error("could not create a wgpu device")]
    RequestDevice(#[from] wgpu::RequestDeviceError),
    /// Waiting for the GPU failed.
    #[error("waiting for the GPU failed")]
    Poll(#[from] wgpu::PollError),
    /// Mapping the readback buffer failed.
    #[error("reading the rendered image back failed")]
    Map(#[from] wgpu::BufferAsyncError),
    /// The mapped readback range was not accessible.
    #[error("readback buffer range not accessible")]
    MapRange(#[from] wgpu::MapRangeError),
    /// The requested image size is zero or larger than the device allows.
    #[error("image size {width} x {height} is not renderable (max {max} per side)")]
    BadSize {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// Device limit per side.
        max: u32,
    },
    /// More views in one call than the renderer supports.
    #[error("{got} views in one call, at most {max} are supported")]
    TooManyViews {
        /// Views requested.
        got: usize,
        /// Supported maximum.
        max: usize,
    },
    /// The views of one call differ in size.
    #[error("all views of one call must have the same size")]
    MixedSizes,
    /// A draw item refers to a mesh this renderer does not hold.
    #[error("unknown mesh id {0}")]
    UnknownMesh(usize),
    /// The MSAA sample count is not supported by the adapter.
    #[error("MSAA sample count {0} is not supported (use 1 or 4)")]
    SampleCount(u32),
    /// A camera could not be built.
    #[error(transparent)]
    Camera(#[from] vtla::camera::CameraError),
    /// The robot model could not be posed.
    #[error("robot: {0}")]
    Robot(String),
    /// A stored episode's view is not one that datagen draws (unknown name,
    /// other size, calibration or raster rectangle).
    #[error("record {record}, view {view:?}: {reason}")]
    EpisodeView {
        /// Record index.
        record: u64,
        /// View name.
        view: String,
        /// What differs.
        reason: String,
    },
    /// PNG encoding or decoding failed.
    #[error("PNG encoding failed")]
    Png(#[from] image::ImageError),
    /// Writing a file failed.
    #[error("I/O error")]
    Io(#[from] std::io::Error),
}

/// Result alias of the render subsystem.
pub type Result<T> = std::result::Result<T, RenderError>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn missing_adapter_names_the_package_to_install() {
        let msg = RenderError::NoAdapter {
            tried: "Vulkan, GL".into(),
        }
        .to_string();
        assert!(
            msg.contains("mesa-vulkan-drivers") && msg.contains("Vulkan, GL"),
            "{msg}"
        );
    }

    #[test]
    fn regress_os_error_printed_once() {
        let e = RenderError::Io(std::io::Error::from_raw_os_error(17));
        let os = std::io::Error::from_raw_os_error(17).to_string();
        let chain = format!("{e}: {}", std::error::Error::source(&e).unwrap());
        assert_eq!(chain.matches(&os).count(), 1, "{chain}");
    }
}
