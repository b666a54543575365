//! [`DeviceChoice`]: `--device cpu|cuda|auto` to a libtorch device.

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

impl DeviceChoice {
    /// The libtorch device, or why it is unavailable.
    pub fn resolve(self) -> Result<Device, String> {
        match self {
            DeviceChoice::Cpu => Ok(Device::Cpu),
            DeviceChoice::Cuda if tch::Cuda::is_available() => Ok(Device::Cuda(0)),
            DeviceChoice::Cuda => {
                Err("--device cuda: libtorch finds no CUDA GPU on this machine".into())
            }
            DeviceChoice::Auto => Ok(Device::cuda_if_available()),
        }
    }
}
