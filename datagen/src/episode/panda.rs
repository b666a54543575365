//! [`PandaEpisodes`]: turns [`PandaRecord`]s into episode messages: both
//! camera views per palette, calibrations, scene, robot link frames over the
//! 65 steps of demonstration 0, task, demonstrations and per-step robustness.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use foxglove::messages::{CameraCalibration as FoxCalibration, FrameTransforms, SceneUpdate};
use nalgebra::Vector3;
use vtla::camera::{ImageProjection, PandaView, TokenGrid};
use vtla::episode::format::{
    DemoMsg, Domain, FORMAT_VERSION, GraphMsg, NdArray, RecordMsg, TOPIC_DEMO, TOPIC_ROBOT,
    TOPIC_SCENE, TOPIC_TF, TokenMsg, ViewMsg, WORLD_FRAME, calibration_topic, camera_frame,
    image_topic, split_of,
};
use vtla::eval::PandaScorer;
use vtla::palette::{Palette, scene_colours};
use vtla::robot::{Chain, PANDA_Q0, Pose, Robot, panda_base};
use vtla::scene::{ObjectRole, Shape};
use vtla::stl::TaskGraph;

use super::error::Result;
use super::fox;
use super::writer::EpisodeWriter;
use crate::panda::{PandaRecord, panda_aps};
use vtla_sim::render::{
    PandaRenderer, TABLE_TOP_Z, TABLE_X, TABLE_Y, encode_png, episode_panda_renderer,
    panda_record_views,
};

/// Token grids stored per object: 4 x 4, 8 x 8, 16 x 16.
pub const GRIDS: [u32; 3] = [4, 8, 16];
/// One simulation step in ns (0.05 s).
pub const STEP_NS: u64 = 50_000_000;

/// Wall-clock time spent per stage (for the binary's report).
#[derive(Clone, Copy, Debug, Default)]
pub struct StageTimes {
    /// Rendering and PNG encoding.
    pub render: Duration,
    /// Building and writing messages.
    pub write: Duration,
}

/// The Panda episode builder: renderer, kinematics and robot geometry, made once.
pub struct PandaEpisodes {
    renderer: PandaRenderer,
    /// The core scorer: the stored per-step predicate values and robustness.
    scorer: PandaScorer,
    robot: Robot,
    chain: Chain,
    link7: usize,
    link8: usize,
    palettes: Vec<Palette>,
}

/// The graph message of a formula and predicate table.
pub fn graph_msg(g: &TaskGraph) -> GraphMsg {
    GraphMsg::from_graph(g)
}

/// Serde name of an enum value (`"reach_stay"`).
pub fn serde_name<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_value(v)
        .ok()
        .and_then(|v| v.as_str().map(str::to_owned))
        .unwrap_or_default()
}

impl PandaEpisodes {
    /// Creates the renderer (`resolution` x `resolution` views) and the robot model.
    pub fn new(resolution: u32, palettes: Vec<Palette>) -> Result<Self> {
        let renderer = episode_panda_renderer(resolution, resolution)?;
        let robot = Robot::panda()?;
        let chain = robot.panda_arm_chain()?;
        Ok(PandaEpisodes {
            scorer: PandaScorer::new()?,
            link7: chain.link_index("panda_link7")?,
            link8: chain.link_index("panda_link8")?,
            renderer,
            robot,
            chain,
            palettes,
        })
    }

    /// Writes the robot's link geometry on [`TOPIC_ROBOT`] (entities attached
    /// to the link frames), once per file at `ns`.
    pub fn write_robot(&self, w: &mut EpisodeWriter, ns: u64) -> Result<()> {
        let mut update = SceneUpdate::default();
        let fallback = {
            let c = scene_colours::ROBOT;
            [
                f32::from(c[0]) / 255.0,
                f32::from(c[1]) / 255.0,
                f32::from(c[2]) / 255.0,
                1.0,
            ]
        };
        for link in &self.robot.links {
            if link.visuals.is_empty() {
                continue;
            }
            let mut e = fox::entity(ns, &link.name, &format!("robot/{}", link.name));
            for v in &link.visuals {
                fox::add_visual(&mut e, v, fallback);
            }
            update.entities.push(e);
        }
        w.proto(TOPIC_ROBOT, "scene", ns, &update)
    }

    /// World-frame flange and link7 positions of `q`.
    fn flange_link7(&self, q: &[f64; 7]) -> Result<(Vector3<f64>, Vector3<f64>, Vec<Pose>)> {
        let frames = self.chain.fk(q)?;
        let f = (panda_base() * frames[self.link8]).translation.vector;
        let l7 = (panda_base() * frames[self.link7]).translation.vector;
        Ok((f, l7, frames))
    }

    /// Per step of `qs`: the world-frame flange (`panda_link8` origin) and the
    /// hand axis `u = (link7 - flange) / ||link7 - flange||`, the two vectors
    /// the predicates read (`vtla::stl::predicate::PandaGoal`, `panda_obstacle`); stored so that a
    /// reader re-scores a demonstration without forward kinematics.
    #[allow(clippy::type_complexity)]
    fn ee_hand_axis(&self, qs: &[[f64; 7]]) -> Result<(Vec<[f64; 3]>, Vec<[f64; 3]>)> {
        let mut ee = Vec::with_capacity(qs.len());
        let mut axis = Vec::with_capacity(qs.len());
        for q in qs {
            let (f, l7, _) = self.flange_link7(q)?;
            let d = l7 - f;
            let u = d / d.norm();
            ee.push([f.x, f.y, f.z]);
            axis.push([u.x, u.y, u.z]);
        }
        Ok((ee, axis))
    }

    /// Writes record `rec` of a dataset with `seed` into its time window.
    pub fn write_record(
        &mut self,
        w: &mut EpisodeWriter,
        rec: &PandaRecord,
        seed: u64,
    ) -> Result<StageTimes> {
        let family = serde_name(&rec.family);
        self.write_labelled(w, rec, seed, &family, u32::from(rec.family_code))
    }

    /// [`Self::write_record`] with the record's family name and code given
    /// (a scene file's task has no dataset family: `user`, 255).
    pub fn write_labelled(
        &mut self,
        w: &mut EpisodeWriter,
        rec: &PandaRecord,
        seed: u64,
        family: &str,
        family_code: u32,
    ) -> Result<StageTimes> {
        let mut times = StageTimes::default();
        let domain = Domain::Panda;
        let t0 = rec.index * domain.window_ns();
        // Rendering.
        let t_render = Instant::now();
        let mut pngs: Vec<(String, String, Vec<u8>)> = Vec::new();
        for &palette in &self.palettes {
            let imgs = panda_record_views(&mut self.renderer, &rec.objects, palette)?;
            for (view, img) in PandaView::ALL.iter().zip(imgs) {
                pngs.push((
                    view.name().to_owned(),
                    palette.name().to_owned(),
                    encode_png(&img)?,
                ));
            }
        }
        times.render = t_render.elapsed();
        let t_write = Instant::now();
        let cameras = self.renderer.cameras().to_vec();

        // Record message.
        let aps = panda_aps(&rec.objects);
        let graph = TaskGraph::new(&rec.formula_json, &aps)?;
        let mut palettes = BTreeMap::new();
        for &p in &self.palettes {
            palettes.insert(
                p.name().to_owned(),
                rec.objects
                    .iter()
                    .map(|o| (o.label(), p.panda_colour(o)))
                    .collect(),
            );
        }
        let views: Vec<ViewMsg> = PandaView::ALL
            .iter()
            .zip(&cameras)
            .map(|(v, cam)| {
                let (width, height) = cam.image_size();
                ViewMsg {
                    name: v.name().to_owned(),
                    width,
                    height,
                    calibration: Some(cam.calibration(&camera_frame(v.name()))),
                    raster_rect: None,
                    images: self
                        .palettes
                        .iter()
                        .map(|p| (p.name().to_owned(), image_topic(domain, v.name(), p.name())))
                        .collect(),
                }
            })
            .collect();
        let projections: Vec<&dyn ImageProjection> =
            cameras.iter().map(|c| c as &dyn ImageProjection).collect();
        let mut tokens = Vec::new();
        for o in &rec.objects {
            for g in GRIDS {
                let grid = TokenGrid::square(g)?;
                tokens.push(TokenMsg {
                    id: o.id,
                    grid: g,
                    per_view: cameras
                        .iter()
                        .map(|c| c.token_index(o.centre, grid))
                        .collect(),
                    view_major: grid.view_major_indices(&projections, o.centre),
                });
            }
        }
        let record = RecordMsg {
            format_version: FORMAT_VERSION,
            domain,
            index: rec.index,
            seed,
            start_ns: t0,
            end_ns: t0 + domain.window_ns(),
            family: family.to_owned(),
            family_code,
            formula: rec.formula.clone(),
            formula_json: rec.formula_json.clone(),
            formula_id: rec.formula_id.clone(),
            split: split_of(&rec.formula_id).to_owned(),
            objects: rec.objects.clone(),
            aps: aps.clone(),
            graph: graph_msg(&graph),
            palettes,
            views,
            tokens,
            demos: rec.demos.len() as u32,
            extra: BTreeMap::new(),
        };
        fox::write_record_header(w, t0, &record)?;
        for (k, d) in rec.demos.iter().enumerate() {
            let (ee, hand_axis) = self.ee_hand_axis(&d.q)?;
            let msg = DemoMsg {
                format_version: FORMAT_VERSION,
                index: rec.index,
                demo: k as u32,
                robustness: d.robustness,
                arrays: BTreeMap::from([
                    ("q".to_owned(), NdArray::from_rows(&d.q)),
                    ("u".to_owned(), NdArray::from_rows(&d.u)),
                    ("ee".to_owned(), NdArray::from_rows(&ee)),
                    ("hand_axis".to_owned(), NdArray::from_rows(&hand_axis)),
                ]),
                scalars: BTreeMap::from([("clearance".to_owned(), d.clearance)]),
                route: Vec::new(),
            };
            w.json(TOPIC_DEMO, "demo", t0, &msg)?;
        }

        // Images and calibrations.
        fox::write_images(w, domain, t0, pngs, camera_frame)?;
        for (v, cam) in PandaView::ALL.iter().zip(&cameras) {
            let c = cam.calibration(&camera_frame(v.name()));
            w.proto(
                &calibration_topic(v.name()),
                "calibration",
                t0,
                &FoxCalibration {
                    timestamp: Some(fox::stamp(t0)),
                    frame_id: c.frame_id,
                    width: c.width,
                    height: c.height,
                    distortion_model: c.distortion_model,
                    d: c.D,
                    k: c.K.to_vec(),
                    r: c.R.to_vec(),
                    p: c.P.to_vec(),
                },
            )?;
        }

        // Kinematics of demonstration 0 (or q0 when there is none).
        let q0 = [PANDA_Q0];
        let qs: &[[f64; 7]] = rec.demos.first().map_or(&q0[..], |d| &d.q[..]);
        let mut flange_path = Vec::with_capacity(qs.len());
        // Per-step predicate values: the core scorer's, the ones evaluation reads.
        let cols = self.scorer.signals(&panda_aps(&rec.objects), qs);
        let mut all_frames = Vec::with_capacity(qs.len());
        for q in qs {
            let (f, _, frames) = self.flange_link7(q)?;
            flange_path.push([f.x, f.y, f.z]);
            all_frames.push(frames);
        }

        // Scene: clear the previous record's entities, then table, objects, path.
        let shown = self.palettes.first().copied().unwrap_or(Palette::Unique);
        let mut update = fox::clearing_update(t0);
        let mut table = fox::entity(t0, WORLD_FRAME, "table");
        let (cx, cy) = (
            (TABLE_X[0] + TABLE_X[1]) / 2.0,
            (TABLE_Y[0] + TABLE_Y[1]) / 2.0,
        );
        table.cubes.push(fox::cube(
            [cx, cy, TABLE_TOP_Z - 0.02],
            [
                (TABLE_X[1] - TABLE_X[0]) / 2.0,
                (TABLE_Y[1] - TABLE_Y[0]) / 2.0,
                0.02,
            ],
            fox::colour(scene_colours::TABLE, 1.0),
        ));
        update.entities.push(table);
        for o in &rec.objects {
            let mut e = fox::entity(t0, WORLD_FRAME, &o.label());
            let col = fox::colour(
                shown.panda_colour(o),
                if o.role == ObjectRole::Obstacle {
                    0.6
                } else {
                    1.0
                },
            );
            match o.shape {
                Shape::Cube => e.cubes.push(fox::cube(o.centre, [o.size; 3], col)),
                _ => e.spheres.push(fox::sphere(fox::at(o.centre), o.size, col)),
            }
            e.texts.push(fox::label(
                [o.centre[0], o.centre[1], o.centre[2] + o.size + 0.05],
                &o.label(),
                14.0,
            ));
            update.entities.push(e);
        }
        let mut path = fox::entity(t0, WORLD_FRAME, "ee_path");
        path.lines.push(fox::line_strip(
            &flange_path,
            0.006,
            fox::colour([20, 20, 20], 1.0),
        ));
        update.entities.push(path);
        w.proto(TOPIC_SCENE, "scene", t0, &update)?;

        // Frames: world -> link0 and cameras once, static links once, moving links per step.
        let names = self.chain.link_names().to_vec();
        let rel = |frames: &[Pose], i: usize| -> Option<(usize, Pose)> {
            self.chain
                .parent(i)
                .map(|p| (p, frames[p].inverse() * frames[i]))
        };
        let moving: Vec<bool> = (0..names.len())
            .map(|i| {
                let Some((_, a)) = rel(&all_frames[0], i) else {
                    return false;
                };
                all_frames.iter().any(|fr| {
                    rel(fr, i).is_some_and(|(_, b)| {
                        (a.translation.vector - b.translation.vector).norm() > 1e-12
                            || a.rotation.angle_to(&b.rotation) > 1e-12
                    })
                })
            })
            .collect();
        for (t, frames) in all_frames.iter().enumerate() {
            let ns = t0 + t as u64 * STEP_NS;
            let mut tf = FrameTransforms::default();
            if t == 0 {
                tf.transforms.push(fox::transform(
                    ns,
                    WORLD_FRAME,
                    &names[0],
                    &(panda_base() * frames[0]),
                ));
                for (v, cam) in PandaView::ALL.iter().zip(&cameras) {
                    tf.transforms.push(fox::transform(
                        ns,
                        WORLD_FRAME,
                        &camera_frame(v.name()),
                        cam.world_from_camera(),
                    ));
                }
            }
            for i in 1..names.len() {
                if (moving[i] || t == 0)
                    && let Some((p, r)) = rel(frames, i)
                {
                    tf.transforms
                        .push(fox::transform(ns, &names[p], &names[i], &r));
                }
            }
            w.proto(TOPIC_TF, "tf", ns, &tf)?;
        }

        // Per-step exact robustness of demonstration 0.
        if !rec.demos.is_empty() {
            fox::write_robustness(w, t0, rec.index, &rec.formula_json, &cols)?;
        }
        w.add_record(rec.index);
        times.write = t_write.elapsed();
        Ok(times)
    }
}
