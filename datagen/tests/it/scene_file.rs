//! Scene files (`docs/scene-file.md`): a stored record written as a scene
//! file and read back gives the same views pixel for pixel, the same task
//! graph and the same robustness of its stored demonstration; the shipped
//! examples pass every rule; every bad file in `tests/data/scenes/` is
//! refused with a message naming the file, the key or task column, the value
//! and what is allowed (each file's `# expect:` lines).

use std::path::{Path, PathBuf};

use vtla::episode::format::GraphMsg;
use vtla::episode::{Dataset, Domain, Episode};
use vtla::eval::{PandaScorer, antmaze_robustness};
use vtla::palette::Palette;
use vtla_datagen::antmaze::{Ant, Maze};
use vtla_datagen::scene_file::{Limits, Scene, SceneFile};
use vtla_sim::render::EpisodeViews;

use super::episode_roundtrip::{fast_antmaze, fast_panda, make};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Writes `ep` as a scene file, reads it back and checks it: the same
/// objects, predicate table and task graph as the record.
fn round_trip(ep: &Episode, dir: &Path) -> Scene {
    let file = SceneFile::from_episode(ep).unwrap();
    let path = dir.join(format!("record-{}.toml", ep.index()));
    std::fs::write(&path, file.to_toml().unwrap()).unwrap();
    let back = SceneFile::load(&path).unwrap();
    assert_eq!(back, file);
    let scene = back
        .check(&path, None, &Limits::of(back.domain))
        .unwrap_or_else(|e| panic!("record {}: {e}", ep.index()));
    assert_eq!(scene.objects, ep.record.objects);
    assert_eq!(scene.aps, ep.record.aps);
    assert_eq!(GraphMsg::from_graph(&scene.graph), ep.record.graph);
    scene
}

/// The scene's views equal the stored images of every palette, pixel for pixel.
fn assert_same_views(views: &mut EpisodeViews, ep: &Episode, scene: &Scene) -> usize {
    let mut compared = 0;
    for palette in [Palette::Unique, Palette::Legacy] {
        let drawn = views
            .render_objects(
                scene.domain,
                &scene.objects,
                palette,
                ep.record.views[0].width,
            )
            .unwrap();
        for (view, img) in ep.record.views.iter().zip(&drawn) {
            // The AntMaze map raster has the one palette `none`; a palette
            // the dataset did not store is skipped.
            let name = if view.images.contains_key(palette.name()) {
                palette.name()
            } else if view.images.contains_key("none") {
                "none"
            } else {
                continue;
            };
            let Some(stored) = ep.image(&view.name, name) else {
                continue;
            };
            let stored = stored.decode(ep.index()).unwrap();
            assert_eq!(
                stored.dimensions(),
                img.dimensions(),
                "record {} {}",
                ep.index(),
                view.name
            );
            assert!(
                stored.as_raw() == img.as_raw(),
                "record {} view {} palette {name}: pixels differ",
                ep.index(),
                view.name
            );
            compared += 1;
        }
    }
    compared
}

/// A freshly generated dataset of `cfg`.
fn dataset(cfg: &vtla_datagen::episode::DatasetConfig) -> (tempfile::TempDir, Dataset) {
    let tmp = tempfile::tempdir().unwrap();
    make(tmp.path(), cfg, 2);
    let ds = Dataset::open(tmp.path()).unwrap();
    assert!(!ds.is_empty());
    (tmp, ds)
}

#[test]
fn panda_records_round_trip_through_scene_files() {
    let (tmp, ds) = dataset(&fast_panda(2));
    let scorer = PandaScorer::new().unwrap();
    let mut views = EpisodeViews::new();
    for k in 0..ds.len() {
        let ep = ds.get(k).unwrap();
        let scene = round_trip(&ep, tmp.path());
        let q = ep.demos[0].q().unwrap();
        assert_eq!(scene.q0, q[0]);
        let rho = scorer.robustness(&scene.formula, &scene.aps, &q);
        assert_eq!(
            rho.to_bits(),
            ep.demos[0].robustness.to_bits(),
            "record {k}"
        );
        assert_eq!(
            assert_same_views(&mut views, &ep, &scene),
            4,
            "two views x two palettes"
        );
    }
}

#[test]
fn antmaze_records_round_trip_through_scene_files() {
    let (tmp, ds) = dataset(&fast_antmaze());
    let maze = Maze::large();
    let mut views = EpisodeViews::new();
    for k in 0..ds.len() {
        let ep = ds.get(k).unwrap();
        let scene = round_trip(&ep, tmp.path());
        let d = &ep.demos[0];
        let xy = d.arrays["xy"].rows::<2>().unwrap();
        let rho = antmaze_robustness(&scene.formula, &scene.aps, &xy);
        assert_eq!(rho.to_bits(), d.robustness.to_bits(), "record {k}");
        // The start state: the standing ant at the stored start position is
        // the stored observation 0 (the model's ego input).
        let obs0 = d.observations().unwrap()[0];
        let start = scene.start_xy.unwrap();
        assert_eq!(start, [obs0[0], obs0[1]]);
        assert_eq!(Ant::new(Some(&maze), start).observation(), obs0);
        let cell = scene.start_cell.unwrap();
        assert_eq!(
            ep.record.extra["start_cell"],
            serde_json::json!([cell.0, cell.1])
        );
        assert!(assert_same_views(&mut views, &ep, &scene) >= 2);
    }
}

#[test]
fn shipped_example_scenes_pass_every_rule() {
    for (name, domain) in [
        ("panda.toml", Domain::Panda),
        ("antmaze.toml", Domain::Antmaze),
    ] {
        let path = root().join("assets/scenes").join(name);
        let file = SceneFile::load(&path).unwrap();
        assert_eq!(file.domain, domain);
        let scene = file
            .check(&path, None, &Limits::of(domain))
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(!scene.graph.nodes.is_empty());
        // A task on the command line replaces the file's.
        let other = match domain {
            Domain::Panda => format!("F[0,30] goal_{}", scene.objects[0].label()),
            Domain::Antmaze => format!("F[0,300] {}", scene.objects[0].label()),
        };
        let s2 = file
            .check(&path, Some(&other), &Limits::of(domain))
            .unwrap();
        assert_eq!(s2.formula.to_string(), other);
    }
}

/// The `# expect: TEXT` lines of a bad file.
fn expectations(text: &str) -> Vec<&str> {
    text.lines()
        .filter_map(|l| l.strip_prefix("# expect: "))
        .collect()
}

#[test]
fn every_bad_scene_file_is_refused_with_a_clear_message() {
    let dir = root().join("tests/data/scenes");
    let mut names: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.extension().is_some_and(|e| e == "toml")
                && p.file_name()
                    .is_some_and(|n| n.to_string_lossy().starts_with("bad-"))
        })
        .collect();
    names.sort();
    assert!(names.len() >= 20, "{} bad files", names.len());
    for path in &names {
        let text = std::fs::read_to_string(path).unwrap();
        let want = expectations(&text);
        assert!(!want.is_empty(), "{}: no # expect: line", path.display());
        let task = text.lines().find_map(|l| l.strip_prefix("# task: "));
        let err = SceneFile::load(path).and_then(|f| f.check(path, task, &Limits::of(f.domain)));
        let msg = match err {
            Ok(_) => panic!("{}: accepted", path.display()),
            Err(e) => e.to_string(),
        };
        let file_name = path.file_name().unwrap().to_string_lossy();
        if task.is_none() {
            assert!(
                msg.contains(&*file_name),
                "{file_name}: message does not name the file: {msg}"
            );
        }
        for w in want {
            assert!(msg.contains(w), "{file_name}: message lacks {w:?}: {msg}");
        }
    }
}

#[test]
fn scene_episodes_are_written_by_the_dataset_writers() {
    use vtla_datagen::scene_file::{SceneDemos, USER_FAMILY, write_scene_episode};
    let tmp = tempfile::tempdir().unwrap();
    let mut views = EpisodeViews::new();
    for domain in [Domain::Panda, Domain::Antmaze] {
        let path = root()
            .join("assets/scenes")
            .join(format!("{}.toml", domain.name()));
        let scene = SceneFile::load(&path)
            .unwrap()
            .check(&path, None, &Limits::of(domain))
            .unwrap();
        let out = tmp.path().join(format!("{}.mcap", domain.name()));
        let demos = SceneDemos::start_state(&scene);
        write_scene_episode(&out, &scene, &[Palette::Unique], 32, 7, demos).unwrap();
        let ep = vtla::episode::EpisodeReader::open(&out)
            .unwrap()
            .episode(0)
            .unwrap();
        assert_eq!(
            (ep.record.family.as_str(), ep.record.family_code),
            (USER_FAMILY, 255)
        );
        assert_eq!(ep.record.objects, scene.objects);
        assert_eq!(GraphMsg::from_graph(&scene.graph), ep.record.graph);
        assert_eq!(ep.demos.len(), 1);
        // Every stored view equals the scene's drawing (the map counts once per palette).
        assert!(assert_same_views(&mut views, &ep, &scene) >= ep.record.views.len());
        // The start state the model reads: q0, or the standing ant at the start.
        match domain {
            Domain::Panda => assert_eq!(ep.demos[0].q().unwrap()[0], scene.q0),
            Domain::Antmaze => {
                let o = ep.demos[0].observations().unwrap()[0];
                assert_eq!([o[0], o[1]], scene.start_xy.unwrap());
            }
        }
        // Never replaces a file.
        let again = write_scene_episode(
            &out,
            &scene,
            &[Palette::Unique],
            32,
            7,
            SceneDemos::start_state(&scene),
        );
        assert!(again.is_err());
    }
}
