//! [`DeviceChoice`]: `--device cpu|cuda|auto` to a libtorch device, saying
//! which one was chosen and why.
//!
//! Whether libtorch can use CUDA at all depends on `libtorch_cuda.so` being
//! loaded: `learn/build.rs` links it with `--no-as-needed`, so a binary that
//! calls no CUDA symbol still registers libtorch's CUDA backend. [`cuda_state`]
//! tells the two ways CUDA can be missing apart (backend not linked, or no
//! GPU visible to the driver).

use tch::Device;

/// Where the model runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum, Default)]
pub enum DeviceChoice {
    /// The CPU.
    Cpu,
    /// The first CUDA GPU (an error when libtorch finds none).
    Cuda,
    /// CUDA when libtorch finds a GPU, else the CPU.
    #[default]
    Auto,
}

/// `--device cuda` on a machine where libtorch finds no GPU.
#[derive(Debug, thiserror::Error)]
#[error("--device cuda: {reason}; use --device cpu or --device auto")]
pub struct DeviceError {
    /// Why CUDA is unavailable ([`CudaState::reason`]).
    pub reason: String,
}

/// What libtorch reports about CUDA in this process.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CudaState {
    /// libtorch's CUDA backend is not loaded (a CPU-only libtorch, or
    /// `libtorch_cuda.so` dropped by the linker).
    NotLinked,
    /// The backend is loaded but the driver shows no GPU.
    NoGpu,
    /// This many GPUs are visible.
    Gpus(i64),
}

impl CudaState {
    /// Why CUDA cannot be used, or `None` when it can.
    pub fn reason(self) -> Option<String> {
        match self {
            CudaState::NotLinked => Some(
                "this libtorch has no CUDA backend loaded (libtorch_cuda.so is not linked)".into(),
            ),
            CudaState::NoGpu => {
                Some("libtorch's CUDA backend is loaded but the driver shows no GPU".into())
            }
            CudaState::Gpus(_) => None,
        }
    }
}

/// What libtorch reports about CUDA in this process: the GPUs it sees, and
/// otherwise whether its CUDA backend is loaded at all (`libtorch_cuda.so`
/// mapped into the process, read from `/proc/self/maps`; libtorch's own
/// `hasCUDA` reads false without a GPU, so it cannot tell the two apart).
pub fn cuda_state() -> CudaState {
    match tch::Cuda::device_count() {
        n if n > 0 => CudaState::Gpus(n),
        _ => {
            let loaded = std::fs::read_to_string("/proc/self/maps")
                .map(|m| m.contains("libtorch_cuda"))
                .unwrap_or(true);
            if loaded {
                CudaState::NoGpu
            } else {
                CudaState::NotLinked
            }
        }
    }
}

impl DeviceChoice {
    /// The libtorch device, or why the requested one is unavailable. `auto`
    /// logs at warn level which device it chose and why.
    pub fn resolve(self) -> Result<Device, DeviceError> {
        let state = cuda_state();
        match (self, state) {
            (DeviceChoice::Cpu, _) => Ok(Device::Cpu),
            (DeviceChoice::Cuda, CudaState::Gpus(_)) => Ok(Device::Cuda(0)),
            (DeviceChoice::Cuda, s) => Err(DeviceError {
                reason: s.reason().unwrap_or_default(),
            }),
            (DeviceChoice::Auto, CudaState::Gpus(n)) => {
                tracing::warn!("--device auto: CUDA GPU 0 ({n} visible to libtorch)");
                Ok(Device::Cuda(0))
            }
            (DeviceChoice::Auto, s) => {
                tracing::warn!(
                    "--device auto: the CPU, because {}",
                    s.reason().unwrap_or_default()
                );
                Ok(Device::Cpu)
            }
        }
    }
}
