//! The workspace's dependency floors, read from `cargo tree`:
//!
//! ```text
//! vtla (core)  <-  vtla-sim (rapier ant, renderer)  <-  vtla-datagen  <-  vtla-plan
//!                                                   <-  vtla-learn    <-  vtla-plan
//! ```
//!
//! Only `vtla-learn` links libtorch (`torch-sys`), and it stands on the
//! simulation crate, never on the generator; `vtla-plan`, the top floor,
//! joins the two (and links libtorch through the learning crate). Build dependencies count, dev
//! dependencies do not (the learning crate's tests make their tiny datasets
//! with the generator).

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

/// Package names in the normal and build dependency tree of `package`.
fn dependencies(package: &str) -> BTreeSet<String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(env!("CARGO"))
        .current_dir(root)
        .args([
            "tree",
            "--offline",
            "--locked",
            "-e",
            "normal,build",
            "--prefix",
            "none",
        ])
        .args(["--format", "{p}", "-p", package])
        .output()
        .expect("running cargo tree");
    assert!(
        out.status.success(),
        "cargo tree -p {package} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).expect("cargo tree prints UTF-8");
    let names: BTreeSet<String> = text
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .map(str::to_owned)
        .collect();
    assert!(
        names.contains(package),
        "{package} not in its own tree:\n{text}"
    );
    names
}

#[test]
fn the_learning_crate_stands_on_the_simulation_crate_not_the_generator() {
    let learn = dependencies("vtla-learn");
    assert!(learn.contains("vtla-sim"), "{learn:?}");
    assert!(learn.contains("torch-sys"), "{learn:?}");
    assert!(
        !learn.contains("vtla-datagen"),
        "vtla-learn depends on vtla-datagen again"
    );
}

#[test]
fn only_the_learning_crate_links_libtorch() {
    for package in ["vtla", "vtla-sim", "vtla-datagen"] {
        let deps = dependencies(package);
        assert!(
            !deps.contains("torch-sys"),
            "{package} depends on torch-sys"
        );
        assert!(!deps.contains("tch"), "{package} depends on tch");
    }
}

#[test]
fn the_planner_stands_on_both_and_nothing_stands_on_it() {
    let plan = dependencies("vtla-plan");
    assert!(
        plan.contains("vtla-learn") && plan.contains("vtla-datagen"),
        "{plan:?}"
    );
    for package in ["vtla", "vtla-sim", "vtla-datagen", "vtla-learn"] {
        assert!(
            !dependencies(package).contains("vtla-plan"),
            "{package} depends on vtla-plan"
        );
    }
}

#[test]
fn the_simulation_crate_does_not_depend_on_the_generator() {
    let sim = dependencies("vtla-sim");
    assert!(
        sim.contains("rapier3d-f64") && sim.contains("wgpu"),
        "{sim:?}"
    );
    assert!(
        !sim.contains("vtla-datagen") && !sim.contains("vtla-learn"),
        "{sim:?}"
    );
    let core = dependencies("vtla");
    assert!(
        !core.contains("vtla-sim") && !core.contains("wgpu"),
        "{core:?}"
    );
}
