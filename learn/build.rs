//! Bakes libtorch's library directory into the rpath of this crate's
//! binaries and tests, so they run without `LD_LIBRARY_PATH`.
//!
//! `LIBTORCH` comes from `.cargo/config.toml` (the torch wheel that
//! `tools/install-libtorch` installs). The path is canonicalised: the CUDA
//! runtime libraries next to the wheel are found through libtorch's own
//! `$ORIGIN`-relative runpath, which must start from the real directory.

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
            println!("cargo:rustc-link-arg=-Wl,-rpath,{}", lib.display());
        }
        Err(e) => {
            println!(
                "cargo:warning=libtorch not found at {} ({e}); run tools/install-libtorch",
                lib.display()
            );
        }
    }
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
