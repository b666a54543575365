//! Bakes libtorch's library directory into the rpath of this crate's
//! binaries and tests, so they run without `LD_LIBRARY_PATH`.
//!
//! `LIBTORCH` comes from `.cargo/config.toml` (the torch wheel that
//! `tools/install-libtorch` installs). The path is canonicalised: the CUDA
//! runtime libraries next to the wheel are found through libtorch's own
//! `$ORIGIN`-relative runpath, which must start from the real directory.
//!
//! It also links `libtorch_cuda.so` for real when the wheel has it. Rust
//! links with `--as-needed`, and a binary that calls no CUDA symbol would
//! drop `libtorch_cuda.so` from its dynamic section: libtorch's CUDA backend
//! is then never loaded and `Cuda::is_available()` reads false on a GPU
//! machine. As tch's README advises, the torch libraries are named again
//! between `-Wl,--no-as-needed` and `-Wl,--as-needed` (torch-sys' own build
//! script, whose link flags do not reach downstream binaries, explains why).

use std::path::PathBuf;

fn main() {
    git_revision();
    println!("cargo:rerun-if-env-changed=LIBTORCH");
    let Some(root) = std::env::var_os("LIBTORCH") else {
        return;
    };
    let lib = PathBuf::from(root).join("lib");
    match lib.canonicalize() {
        Ok(lib) => {
            // A wheel installed or replaced later relinks the binaries.
            println!("cargo:rerun-if-changed={}", lib.display());
            println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
            link_cuda_backend(&lib);
        }
        Err(e) => {
            println!(
                "cargo:warning=libtorch not found at {} ({e}); run tools/install-libtorch",
                lib.display()
            );
        }
    }
}

/// Keeps libtorch's CUDA libraries (those present in `lib`) in the dynamic
/// section of every binary and test of this crate (ELF targets only).
fn link_cuda_backend(lib: &std::path::Path) {
    let os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    if os != "linux" {
        return;
    }
    let cuda: Vec<&str> = ["torch_cuda", "torch_cuda_cu", "torch_cuda_cpp"]
        .into_iter()
        .filter(|name| lib.join(format!("lib{name}.so")).exists())
        .collect();
    if cuda.is_empty() {
        return;
    }
    println!("cargo:rustc-link-arg=-L{}", lib.display());
    println!("cargo:rustc-link-arg=-Wl,--no-as-needed");
    for name in cuda {
        println!("cargo:rustc-link-arg=-l{name}");
    }
    println!("cargo:rustc-link-arg=-ltorch");
    println!("cargo:rustc-link-arg=-Wl,--as-needed");
}

/// `VTLA_GIT_REVISION`: the checkout's `HEAD` commit, for run provenance.
fn git_revision() {
    println!("cargo:rerun-if-changed=../.git/HEAD");
    println!("cargo:rerun-if-changed=../.git/refs/heads");
    let rev = std::process::Command::new("git")
        .args(["rev-parse", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=VTLA_GIT_REVISION={rev}");
}
