//! Unit tests of the TOML override merge.

use vtla::episode::Domain;

use super::{ModelKind, Preset, RunConfig};

fn small() -> RunConfig {
    RunConfig::preset(Preset::Small, Domain::Panda, ModelKind::Vtla)
}

/// An override document changes exactly the keys it names, nested tables
/// merged key by key (not replaced).
#[test]
fn overrides_change_only_the_keys_they_name() {
    let base = small();
    let merged = base
        .clone()
        .merge_toml("[train]\nlr = 0.001\n[model]\nheads = 2\n", "over.toml")
        .unwrap();
    assert_eq!(merged.train.lr, 0.001);
    assert_eq!(merged.model.heads, 2);
    let mut expected = base;
    expected.train.lr = 0.001;
    expected.model.heads = 2;
    assert_eq!(merged, expected);
}

#[test]
fn unknown_keys_and_bad_values_name_the_origin_and_the_key() {
    let err = small()
        .merge_toml("[train]\nlrr = 0.001\n", "over.toml")
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("config over.toml:") && err.contains("lrr"),
        "{err}"
    );
    let err = small()
        .merge_toml("[model]\nheads = 0\n", "over.toml")
        .unwrap_err()
        .to_string();
    assert!(err.contains("model.heads = 0: must be > 0"), "{err}");
    // d_model must be a multiple of heads.
    let d = small().model.d_model;
    let err = small()
        .merge_toml("[model]\nheads = 7\n", "over.toml")
        .unwrap_err()
        .to_string();
    assert_eq!(
        d % 7 != 0,
        err.contains("a multiple of model.heads"),
        "{err}"
    );
    let err = small()
        .merge_toml("[train\n", "bad.toml")
        .unwrap_err()
        .to_string();
    assert!(err.starts_with("config bad.toml:"), "{err}");
}

/// The small Panda preset generates the 7 controls; the paper preset the
/// 14-channel `[q_{t+1}, u_t]` rows; a document that names only the plan
/// gets the plan's width, one that names both keeps its own (and a wrong
/// width is refused).
#[test]
fn plan_defaults_and_plan_only_overrides() {
    use super::Plan;
    assert_eq!(
        (small().data.plan, small().model.traj_dim),
        (Plan::Controls, 7)
    );
    let paper = RunConfig::preset(Preset::Paper, Domain::Panda, ModelKind::Vtla);
    assert_eq!((paper.data.plan, paper.model.traj_dim), (Plan::States, 14));
    let ant = RunConfig::preset(Preset::Small, Domain::Antmaze, ModelKind::Vtla);
    assert_eq!((ant.data.plan, ant.model.traj_dim), (Plan::States, 10));
    let states = small()
        .merge_toml("[data]\nplan = \"states\"\n", "s.toml")
        .unwrap();
    assert_eq!(
        (states.data.plan, states.model.traj_dim),
        (Plan::States, 14)
    );
    let controls = paper
        .clone()
        .merge_toml("[data]\nplan = \"controls\"\n", "c.toml")
        .unwrap();
    assert_eq!(controls.model.traj_dim, 7);
    let err = paper
        .merge_toml(
            "[data]\nplan = \"controls\"\n[model]\ntraj_dim = 14\n",
            "w.toml",
        )
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("model.traj_dim") && err.contains("w.toml"),
        "{err}"
    );
}
