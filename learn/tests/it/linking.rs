//! The crate's binaries keep libtorch's CUDA backend in their dynamic
//! section (`learn/build.rs` links it with `--no-as-needed`), so CUDA is seen
//! on a GPU machine; and `--device` says what it chose.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

/// The wheel's `lib/` directory (`LIBTORCH` from `.cargo/config.toml`).
fn wheel_lib() -> PathBuf {
    let root = std::env::var_os("LIBTORCH")
        .map(PathBuf::from)
        .or_else(|| option_env!("LIBTORCH").map(PathBuf::from))
        .expect("LIBTORCH is set by .cargo/config.toml");
    root.join("lib")
}

/// DT_NEEDED entries of an ELF file.
fn needed(path: &Path) -> Vec<String> {
    let bytes = std::fs::read(path).unwrap();
    let elf = goblin::elf::Elf::parse(&bytes).unwrap();
    elf.libraries.iter().map(|s| (*s).to_owned()).collect()
}

/// `vtla-train ARGS --data <the Panda fixture> --out OUT`: its exit code and standard error.
fn train_on_fixture(args: &[&str], out: &Path) -> (Option<i32>, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_vtla-train"))
        .args(args)
        .arg("--data")
        .arg(crate::fixture::panda())
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    (
        o.status.code(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// The first line of `err` containing `needle`.
fn line_with<'a>(err: &'a str, needle: &str) -> &'a str {
    err.lines()
        .find(|l| l.contains(needle))
        .unwrap_or_else(|| panic!("no {needle:?} in {err}"))
}

fn check_binary(bin: &str) {
    let libs = needed(Path::new(bin));
    // The parse itself is checked: every binary needs libtorch's CPU part.
    assert!(
        libs.iter().any(|l| l == "libtorch_cpu.so"),
        "{bin} needs {libs:?}"
    );
    if wheel_lib().join("libtorch_cuda.so").exists() {
        assert!(
            libs.iter().any(|l| l == "libtorch_cuda.so"),
            "{bin}: the wheel has libtorch_cuda.so but the binary does not need it: {libs:?}"
        );
    }
}

#[cfg(target_os = "linux")]
#[test]
fn vtla_train_needs_libtorch_cuda() {
    check_binary(env!("CARGO_BIN_EXE_vtla-train"));
}

#[cfg(target_os = "linux")]
#[test]
fn vtla_eval_needs_libtorch_cuda() {
    check_binary(env!("CARGO_BIN_EXE_vtla-eval"));
}

/// In this process (linked like the binaries), libtorch's CUDA backend is
/// loaded exactly when the wheel ships it.
#[cfg(target_os = "linux")]
#[test]
fn cuda_backend_loaded_iff_wheel_has_it() {
    let has = wheel_lib().join("libtorch_cuda.so").exists();
    let state = vtla_learn::cuda_state();
    if has {
        assert_ne!(state, vtla_learn::CudaState::NotLinked);
    } else {
        assert_eq!(state, vtla_learn::CudaState::NotLinked);
    }
}

/// `--device cuda` without a GPU: exit 2 and one line naming the cause.
#[test]
fn device_cuda_without_gpu_exits_2() {
    if matches!(vtla_learn::cuda_state(), vtla_learn::CudaState::Gpus(_)) {
        return; // a GPU machine: the request is valid there
    }
    let out = tempfile::tempdir().unwrap();
    let (code, err) = train_on_fixture(
        &["--device", "cuda", "--preset", "small"],
        &out.path().join("run"),
    );
    assert_eq!(code, Some(2), "{err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "{err}");
    assert!(lines[0].starts_with("error: --device cuda: "), "{err}");
    assert!(lines[0].contains("--device cpu"), "{err}");
    assert!(!out.path().join("run").exists(), "nothing is written");
}

/// The `paper` preset started on the CPU says so, with the measured time a
/// step and the `--preset small` alternative (a shrunken model that keeps
/// the preset's name, so the test stays fast).
#[test]
fn paper_preset_on_the_cpu_warns_with_the_time_a_step() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tmp.path().join("shrunk.toml");
    std::fs::write(
        &cfg,
        "[model]\nd_model = 32\ngcn_width = 32\ngcn_layers = 2\nd_obj = 8\ngrid = 4\ncnn_channels = [8]\n\
         cnn_strides = [2]\nunet_base = 16\nunet_mults = [1, 2]\n[data]\nimage_size = 32\n\
         [train]\nbatch_size = 4\nthreads = 2\n[[train.stages]]\nname = \"main\"\nsteps = 2\n\
         grounding_weight = 0.0\ncondition_time_only = false\n",
    )
    .unwrap();
    let cfg = cfg.to_str().unwrap();
    let args = ["--device", "cpu", "--preset", "paper", "--config", cfg];
    let (code, err) = train_on_fixture(&args, &tmp.path().join("run"));
    assert_eq!(code, Some(0), "{err}");
    let line = line_with(&err, "the paper preset on the CPU: ");
    assert!(line.contains("WARN"), "{line}");
    assert!(line.contains("--preset small"), "{line}");
    // "<seconds> s a step": a positive measured number.
    let secs: f64 = line
        .split("the paper preset on the CPU: ")
        .nth(1)
        .and_then(|r| r.split(" s a step").next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no time a step in {line}"));
    assert!(secs >= 0.0, "{line}");
    assert!(line.contains("1 steps left"), "{line}");
}

/// `--device auto` says at warn level which device it chose and why.
#[test]
fn device_auto_says_which_device_and_why() {
    let tmp = tempfile::tempdir().unwrap();
    let args = ["--device", "auto", "--preset", "small", "--stop-after", "0"];
    let (code, err) = train_on_fixture(&args, &tmp.path().join("run"));
    assert_eq!(code, Some(0), "{err}");
    let line = line_with(&err, "--device auto: ");
    assert!(line.contains("WARN"), "{line}");
    match vtla_learn::cuda_state() {
        vtla_learn::CudaState::Gpus(_) => assert!(line.contains("CUDA GPU 0"), "{line}"),
        state => {
            assert!(line.contains("the CPU, because "), "{line}");
            assert!(line.contains(&state.reason().unwrap()), "{line}");
        }
    }
}
