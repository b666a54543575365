//! Episodes read back through `vtla::episode` equal independently recomputed
//! values (regenerated records, fresh renders, camera models, task graphs),
//! and bad or truncated files give errors naming the file and offset.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use vtla::camera::{ImageProjection, PandaView, TokenGrid};
use vtla::episode::{Dataset, EpisodeError, EpisodeReader};
use vtla::palette::Palette;
use vtla::stl::TaskGraph;
use vtla_datagen::episode::{self, DatasetConfig, PaletteChoice, Shard, panda_aps};
use vtla_datagen::panda::{self, PandaSolver, Skeleton};
use vtla_sim::render::{PandaRenderConfig, PandaRenderer, TableScene};

pub(crate) fn fast_panda(records: u64) -> DatasetConfig {
    let mut cfg = DatasetConfig {
        records,
        seed: 3,
        records_per_file: 2,
        resolution: 64,
        palette: PaletteChoice::Both,
        ..DatasetConfig::default()
    };
    cfg.panda.solver.iterations = 100;
    cfg.panda.solver.restarts = 0;
    cfg
}

/// Two AntMaze records of seed 9 with 64-pixel rasters.
pub(crate) fn fast_antmaze() -> DatasetConfig {
    DatasetConfig {
        domain: vtla::episode::Domain::Antmaze,
        records: 2,
        seed: 9,
        resolution: 64,
        ..DatasetConfig::default()
    }
}

pub(crate) fn make(dir: &Path, cfg: &DatasetConfig, jobs: usize) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .unwrap();
    let r = pool
        .install(|| episode::generate(dir, cfg, Shard::default(), &|_| {}))
        .unwrap();
    assert!(r.complete);
}

#[test]
fn panda_episodes_read_back_equal_regenerated_records() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = fast_panda(4);
    make(tmp.path(), &cfg, 2);
    let ds = Dataset::open(tmp.path()).unwrap();
    assert!(!ds.is_empty());
    let solver = PandaSolver::new().unwrap();
    let skeleton = Skeleton::panda_q0().unwrap();
    let mut renderer = PandaRenderer::new(PandaRenderConfig {
        width: 64,
        height: 64,
        ..Default::default()
    })
    .unwrap();
    for k in 0..ds.len() {
        let ep = ds.get(k).unwrap();
        let src = panda::generate_record(&solver, &skeleton, &cfg.panda, cfg.seed, ep.index())
            .record
            .unwrap();
        // Task.
        assert_eq!(ep.record.formula, src.formula);
        assert_eq!(ep.record.formula_json, src.formula_json);
        assert_eq!(ep.record.formula_id, src.formula_id);
        assert_eq!(ep.record.objects, src.objects);
        assert_eq!(ep.record.family_code, u32::from(src.family_code));
        assert_eq!(ds.entries()[k].formula_id, src.formula_id);
        // Demonstrations, bit-exact.
        assert_eq!(ep.demos.len(), src.demos.len());
        for (d, s) in ep.demos.iter().zip(&src.demos) {
            assert_eq!(d.q().unwrap(), s.q);
            assert_eq!(d.u().unwrap(), s.u);
            assert_eq!(d.q().unwrap().len(), 65);
            assert_eq!(d.u().unwrap().len(), 64);
            assert_eq!(d.robustness.to_bits(), s.robustness.to_bits());
            assert_eq!(d.scalars["clearance"].to_bits(), s.clearance.to_bits());
        }
        // Per-step robustness: 65 values, t = 0 equals the demonstration's.
        assert_eq!(ep.robustness.len(), 65);
        assert!((ep.robustness[0] - src.demos[0].robustness).abs() < 1e-12);
        // Graph: stored features equal a graph rebuilt from the task.
        let g = TaskGraph::new(&src.formula_json, &panda_aps(&src.objects)).unwrap();
        assert_eq!(ep.record.graph.features, g.features());
        assert_eq!(ep.graph().unwrap().features(), g.features());
        assert_eq!(ep.record.graph.edges, g.edges());
        // Images: PNGs decode to a fresh render of the same scene.
        for palette in [Palette::Unique, Palette::Legacy] {
            let fresh = renderer
                .render(&TableScene {
                    objects: src.objects.clone(),
                    palette,
                    floor: false,
                })
                .unwrap();
            for (view, img) in PandaView::ALL.iter().zip(&fresh) {
                let got = ep
                    .image(view.name(), palette.name())
                    .unwrap()
                    .decode(ep.index())
                    .unwrap();
                assert_eq!(got.dimensions(), (64, 64));
                assert!(got == *img, "{} {} differs", view.name(), palette.name());
            }
        }
        // Calibrations: protobuf message == record JSON == camera model.
        for view in PandaView::ALL {
            let cam = view.camera(64, 64).unwrap();
            let want = cam.calibration(&format!("camera_{}", view.name()));
            assert_eq!(ep.calibrations[view.name()], want);
            let v = ep
                .record
                .views
                .iter()
                .find(|v| v.name == view.name())
                .unwrap();
            assert_eq!(v.calibration.as_ref().unwrap(), &want);
        }
        // Token indices on the 16 x 16 grid.
        let grid = TokenGrid::square(16).unwrap();
        for o in &src.objects {
            let t = ep
                .record
                .tokens
                .iter()
                .find(|t| t.id == o.id && t.grid == 16)
                .unwrap();
            let want: Vec<Option<usize>> = PandaView::ALL
                .iter()
                .map(|v| v.camera(64, 64).unwrap().token_index(o.centre, grid))
                .collect();
            assert_eq!(t.per_view, want);
        }
    }
    // Random access by record index agrees with access by position.
    let last = ds.entries().last().unwrap().record;
    assert_eq!(ds.record(last).unwrap().index(), last);
    assert!(matches!(
        ds.record(10_000),
        Err(EpisodeError::MissingRecord { .. })
    ));
}

#[test]
fn antmaze_episodes_keep_observations_and_actions() {
    let tmp = tempfile::tempdir().unwrap();
    make(tmp.path(), &fast_antmaze(), 2);
    let ds = Dataset::open(tmp.path()).unwrap();
    assert!(!ds.is_empty());
    let maze = vtla_datagen::antmaze::Maze::large();
    let gcfg = vtla_datagen::antmaze::GenerateConfig {
        seed: 9,
        records: 2,
        ..Default::default()
    };
    for k in 0..ds.len() {
        let ep = ds.get(k).unwrap();
        let src = vtla_datagen::antmaze::generate_record(&maze, &gcfg, ep.index())
            .record
            .unwrap();
        assert_eq!(ep.record.formula, src.formula);
        let d = &ep.demos[0];
        assert_eq!(d.observations().unwrap(), src.demos[0].observations);
        assert_eq!(d.actions().unwrap(), src.demos[0].actions);
        assert_eq!(d.observations().unwrap().len(), 513);
        assert_eq!(d.actions().unwrap().len(), 512);
        let map = ep.image("map", "none").unwrap().decode(ep.index()).unwrap();
        assert_eq!(map.dimensions(), (64, 64));
        assert_eq!(ep.robustness.len(), 512);
        assert!((ep.robustness[0] - src.demos[0].robustness).abs() < 1e-12);
        let frame = vtla::camera::RasterFrame::antmaze(64, 64).unwrap();
        for o in &src.objects {
            let t = ep
                .record
                .tokens
                .iter()
                .find(|t| t.id == o.id && t.grid == 16)
                .unwrap();
            assert_eq!(
                t.per_view[0],
                frame.token_index(o.centre, TokenGrid::square(16).unwrap())
            );
        }
    }
}

#[test]
fn truncated_and_corrupt_files_give_errors_with_file_and_offset() {
    let tmp = tempfile::tempdir().unwrap();
    let mut cfg = fast_panda(2);
    cfg.palette = PaletteChoice::Unique;
    make(tmp.path(), &cfg, 1);
    let src = tmp.path().join("episodes-00000.mcap");
    let bytes = std::fs::read(&src).unwrap();
    let ok = EpisodeReader::open(&src).unwrap();
    assert!(!ok.records().is_empty());
    let bad = tmp.path().join("bad.mcap");
    // Truncation anywhere: an error naming the file, with an offset inside it.
    let n = bytes.len();
    let mut cuts: Vec<usize> = (0..60).map(|i| i * n / 60).collect();
    cuts.extend([1, 7, 8, 9, 17, n - 1, n - 8, n - 9]);
    for cut in cuts {
        std::fs::write(&bad, &bytes[..cut]).unwrap();
        let err = EpisodeReader::open(&bad).expect_err("truncated file opened");
        let msg = err.to_string();
        assert!(msg.contains("bad.mcap"), "{msg}");
        match err {
            EpisodeError::Truncated { offset, len, .. } => {
                assert_eq!(len, cut as u64);
                assert!(offset <= cut as u64, "offset {offset} past the cut {cut}");
            }
            EpisodeError::Malformed { offset, .. } => assert!(offset <= cut as u64),
            e => panic!("unexpected error at cut {cut}: {e}"),
        }
    }
    // A cut exactly after the data section's last record: offset = the cut point.
    std::fs::write(&bad, &bytes[..n / 2]).unwrap();
    if let Err(EpisodeError::Truncated { offset, .. }) = EpisodeReader::open(&bad) {
        assert!(offset > 8 && offset <= (n / 2) as u64);
    }
    // Flipped bytes: open or read fails cleanly (chunk CRCs), never panics.
    for at in (16..n - 16).step_by(n / 40) {
        let mut b = bytes.clone();
        b[at] ^= 0x5a;
        std::fs::write(&bad, &b).unwrap();
        if let Ok(r) = EpisodeReader::open(&bad) {
            for &rec in r.records().to_vec().iter() {
                if let Err(e) = r.episode(rec) {
                    assert!(
                        e.to_string().contains("bad.mcap")
                            || matches!(e, EpisodeError::MissingRecord { .. }),
                        "{e}"
                    );
                }
            }
        }
    }
    // Not an MCAP file at all.
    std::fs::write(&bad, b"hello, world").unwrap();
    let err = EpisodeReader::open(&bad).unwrap_err();
    assert!(err.to_string().contains("bad.mcap"));
}

/// The ant's frames on `/tf`, composed, put each foot tip where the rapier
/// simulation has it.
#[test]
fn ant_frames_put_the_feet_where_the_simulation_has_them() {
    use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion};
    use vtla_datagen::antmaze::Ant;
    let mut ant = Ant::new(None, [0.0, 0.0]);
    for t in 0..30 {
        let a =
            [0.6, -0.4, 0.3, 0.8, -0.7, 0.2, 0.5, -0.9].map(|x: f64| x * ((t as f64) * 0.3).sin());
        ant.step(&a);
    }
    let o = ant.observation();
    let tfs = vtla_datagen::episode::AntEpisodes::ant_frames(0, &o);
    let pose = |child: &str| -> Isometry3<f64> {
        let f = tfs.iter().find(|f| f.child_frame_id == child).unwrap();
        let t = f.translation.as_ref().unwrap();
        let r = f.rotation.as_ref().unwrap();
        Isometry3::from_parts(
            Translation3::new(t.x, t.y, t.z),
            UnitQuaternion::from_quaternion(Quaternion::new(r.w, r.x, r.y, r.z)),
        )
    };
    let feet = ant.foot_positions();
    let signs = [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]];
    for k in 0..4 {
        let world =
            pose("torso") * pose(&format!("hip_{}", k + 1)) * pose(&format!("ankle_{}", k + 1));
        let tip = world * Point3::new(0.4 * signs[k][0], 0.4 * signs[k][1], 0.0);
        let want = feet[k];
        let err =
            ((tip.x - want[0]).powi(2) + (tip.y - want[1]).powi(2) + (tip.z - want[2]).powi(2))
                .sqrt();
        assert!(
            err < 1e-6,
            "leg {}: frames give {tip:?}, simulation {want:?} (error {err} m)",
            k + 1
        );
    }
}

/// Every message of a Panda file lies in its record's window, and the `/tf`
/// chain composed at each step puts `panda_link8` where FK of the stored `q`
/// puts the flange.
#[test]
fn panda_tf_follows_the_demonstration_and_times_stay_in_windows() {
    use std::collections::BTreeMap;

    use foxglove::Decode as _;
    use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};
    use vtla::robot::{Robot, panda_base};

    let tmp = tempfile::tempdir().unwrap();
    let mut cfg = fast_panda(2);
    cfg.palette = PaletteChoice::Unique;
    make(tmp.path(), &cfg, 2);
    let ds = Dataset::open(tmp.path()).unwrap();
    let entry = ds.entries()[0].clone();
    let ep = ds.get(0).unwrap();
    let bytes = std::fs::read(tmp.path().join(&entry.file)).unwrap();
    let window = vtla::episode::Domain::Panda.window_ns();
    let records: Vec<u64> = ds.entries().iter().map(|e| e.record).collect();
    // step -> child -> (parent, pose), for the first record's window.
    let mut tf: BTreeMap<u64, BTreeMap<String, (String, Isometry3<f64>)>> = BTreeMap::new();
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let rec = m.log_time / window;
        assert!(
            records.contains(&rec),
            "{} at {} outside every record window",
            m.channel.topic,
            m.log_time
        );
        if m.channel.topic == "/tf" && rec == entry.record {
            let step = (m.log_time - entry.start_ns) / 50_000_000;
            assert_eq!(m.log_time, entry.start_ns + step * 50_000_000);
            let msg = foxglove::messages::FrameTransforms::decode(&m.data[..]).unwrap();
            for f in msg.transforms {
                let t = f.translation.unwrap();
                let r = f.rotation.unwrap();
                let p = Isometry3::from_parts(
                    Translation3::new(t.x, t.y, t.z),
                    UnitQuaternion::from_quaternion(Quaternion::new(r.w, r.x, r.y, r.z)),
                );
                tf.entry(step)
                    .or_default()
                    .insert(f.child_frame_id, (f.parent_frame_id, p));
            }
        }
    }
    assert_eq!(tf.len(), 65, "one FrameTransforms per step");
    let robot = Robot::panda().unwrap();
    let chain = robot.panda_arm_chain().unwrap();
    let i8 = chain.link_index("panda_link8").unwrap();
    let q = ep.demos[0].q().unwrap();
    // Latest transform of each frame at or before `step` (static ones come at step 0).
    let lookup = |step: u64, child: &str| -> (String, Isometry3<f64>) {
        (0..=step)
            .rev()
            .find_map(|s| tf.get(&s).and_then(|m| m.get(child)).cloned())
            .unwrap()
    };
    for step in [0u64, 17, 40, 64] {
        let mut frame = "panda_link8".to_owned();
        let mut pose = Isometry3::identity();
        while frame != "world" {
            let (parent, p) = lookup(step, &frame);
            pose = p * pose;
            frame = parent;
        }
        let want = panda_base() * chain.fk(&q[step as usize]).unwrap()[i8];
        let err = (pose.translation.vector - want.translation.vector).norm();
        assert!(err < 1e-9, "step {step}: /tf puts link8 {err} m from FK");
    }
}
