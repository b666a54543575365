//! [`AntEpisodes`]: turns [`AntRecord`]s into episode messages: the two
//! semantic rasters (map, targets per palette), scene (walls, regions with
//! labels, torso path), torso frames over the 513 steps of demonstration 0,
//! task, demonstrations and per-step robustness.

use std::collections::BTreeMap;
use std::time::Instant;

use foxglove::messages::{FrameTransforms, SceneUpdate};
use nalgebra::{Quaternion, Translation3, UnitQuaternion};
use vtla::camera::{ImageProjection, TokenGrid};
use vtla::episode::format::{
    DemoMsg, Domain, FORMAT_VERSION, NdArray, RecordMsg, TOPIC_DEMO, TOPIC_RECORD, TOPIC_ROBOT,
    TOPIC_SCENE, TOPIC_TF, TokenMsg, ViewMsg, WORLD_FRAME, image_topic, split_of,
};
use vtla::episode::formula_id;
use vtla::eval::antmaze_signals;
use vtla::palette::{Palette, scene_colours};
use vtla::robot::Pose;
use vtla::stl::{ApTable, Formula, TaskGraph};

use super::error::{EpisodeWriteError, Result};
use super::fox;
use super::panda::{GRIDS, STEP_NS, StageTimes, graph_msg, serde_name};
use super::writer::EpisodeWriter;
use crate::antmaze::ant::LEG_SIGNS;
use crate::antmaze::calibrate::{LAST_STEP, antmaze_aps};
use crate::antmaze::{AntRecord, Maze};
use vtla_sim::render::{MazeRaster, encode_png, episode_maze_raster, raster_rect};

/// A capsule of radius 0.08 from the entity origin to `p`: a cylinder and two spheres.
fn capsule(e: &mut foxglove::messages::SceneEntity, p: [f64; 3], col: foxglove::messages::Color) {
    let v = nalgebra::Vector3::from(p);
    let len = v.norm();
    let rot = UnitQuaternion::rotation_between(&nalgebra::Vector3::z(), &v)
        .unwrap_or_else(UnitQuaternion::identity);
    let mid = Pose::from_parts(Translation3::from(v / 2.0), rot);
    e.cylinders
        .push(fox::cylinder(fox::pose(&mid), 0.08, len, col));
    e.spheres.push(fox::sphere(fox::at([0.0; 3]), 0.08, col));
    e.spheres.push(fox::sphere(fox::at(p), 0.08, col));
}

/// The AntMaze episode builder.
pub struct AntEpisodes {
    maze: Maze,
    raster: MazeRaster,
    palettes: Vec<Palette>,
}

impl AntEpisodes {
    /// Rasters of `resolution` x `resolution` pixels (default 64).
    pub fn new(resolution: u32, palettes: Vec<Palette>) -> Result<Self> {
        Ok(AntEpisodes {
            maze: Maze::large(),
            raster: episode_maze_raster(resolution)?,
            palettes,
        })
    }

    /// Writes the ant's bodies on [`TOPIC_ROBOT`]: the torso sphere and its
    /// four aux capsules in frame `torso`, each leg's hip capsule in `hip_<k>`
    /// and ankle capsule in `ankle_<k>` (k = 1..4), as in `antmaze::ant`.
    pub fn write_robot(&self, w: &mut EpisodeWriter, ns: u64) -> Result<()> {
        let col = fox::colour(scene_colours::ROBOT, 1.0);
        let mut torso = fox::entity(ns, "torso", "robot/torso");
        torso
            .spheres
            .push(fox::sphere(fox::at([0.0; 3]), 0.25, col));
        let mut entities = Vec::new();
        for (k, [sx, sy]) in LEG_SIGNS.into_iter().enumerate() {
            let d = [0.2 * sx, 0.2 * sy, 0.0];
            capsule(&mut torso, d, col);
            let mut hip = fox::entity(
                ns,
                &format!("hip_{}", k + 1),
                &format!("robot/hip_{}", k + 1),
            );
            capsule(&mut hip, d, col);
            let mut ankle = fox::entity(
                ns,
                &format!("ankle_{}", k + 1),
                &format!("robot/ankle_{}", k + 1),
            );
            capsule(&mut ankle, [2.0 * d[0], 2.0 * d[1], 0.0], col);
            entities.push(hip);
            entities.push(ankle);
        }
        entities.insert(0, torso);
        w.proto(
            TOPIC_ROBOT,
            "scene",
            ns,
            &SceneUpdate {
                deletions: Vec::new(),
                entities,
            },
        )
    }

    /// The ant's frames at one observation: `world -> torso`, `torso -> hip_k`
    /// (about +z at the aux end) and `hip_k -> ankle_k` (about the leg's ankle axis).
    pub fn ant_frames(ns: u64, o: &[f64; 29]) -> Vec<foxglove::messages::FrameTransform> {
        let rot = UnitQuaternion::from_quaternion(Quaternion::new(o[3], o[4], o[5], o[6]));
        let mut out = vec![fox::transform(
            ns,
            WORLD_FRAME,
            "torso",
            &Pose::from_parts(Translation3::new(o[0], o[1], o[2]), rot),
        )];
        for (k, [sx, sy]) in LEG_SIGNS.into_iter().enumerate() {
            let d = Translation3::new(0.2 * sx, 0.2 * sy, 0.0);
            let hip = UnitQuaternion::from_axis_angle(&nalgebra::Vector3::z_axis(), o[7 + 2 * k]);
            let axis = if k % 2 == 0 {
                nalgebra::Vector3::new(-1.0, 1.0, 0.0)
            } else {
                nalgebra::Vector3::new(1.0, 1.0, 0.0)
            };
            let ankle =
                UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(axis), o[8 + 2 * k]);
            out.push(fox::transform(
                ns,
                "torso",
                &format!("hip_{}", k + 1),
                &Pose::from_parts(d, hip),
            ));
            out.push(fox::transform(
                ns,
                &format!("hip_{}", k + 1),
                &format!("ankle_{}", k + 1),
                &Pose::from_parts(d, ankle),
            ));
        }
        out
    }

    /// Writes record `rec` into its time window.
    pub fn write_record(&mut self, w: &mut EpisodeWriter, rec: &AntRecord) -> Result<StageTimes> {
        let family = serde_name(&rec.family);
        self.write_labelled(w, rec, &family, u32::from(rec.family_code))
    }

    /// [`Self::write_record`] with the record's family name and code given
    /// (a scene file's task has no dataset family: `user`, 255).
    pub fn write_labelled(
        &mut self,
        w: &mut EpisodeWriter,
        rec: &AntRecord,
        family: &str,
        family_code: u32,
    ) -> Result<StageTimes> {
        let mut times = StageTimes::default();
        let domain = Domain::Antmaze;
        let t0 = rec.index * domain.window_ns();
        let t_render = Instant::now();
        let mut pngs = vec![(
            "map".to_owned(),
            "none".to_owned(),
            encode_png(&self.raster.map())?,
        )];
        for &p in &self.palettes {
            pngs.push((
                "targets".into(),
                p.name().into(),
                encode_png(&self.raster.targets(&rec.objects, p))?,
            ));
        }
        times.render = t_render.elapsed();
        let t_write = Instant::now();
        let formula: Formula =
            rec.formula
                .parse()
                .map_err(|e: vtla::stl::ParseError| EpisodeWriteError::Encode {
                    topic: TOPIC_RECORD.into(),
                    reason: e.to_string(),
                })?;
        let aps: ApTable = antmaze_aps(&rec.objects);
        let graph = TaskGraph::new(&formula, &aps)?;
        let frame = *self.raster.frame();
        let (width, height) = frame.image_size();
        let rect = raster_rect(&frame);
        let mut views = vec![ViewMsg {
            name: "map".into(),
            width,
            height,
            calibration: None,
            raster_rect: Some(rect),
            images: BTreeMap::from([("none".to_owned(), image_topic(domain, "map", "none"))]),
        }];
        views.push(ViewMsg {
            name: "targets".into(),
            width,
            height,
            calibration: None,
            raster_rect: Some(rect),
            images: self
                .palettes
                .iter()
                .map(|p| {
                    (
                        p.name().to_owned(),
                        image_topic(domain, "targets", p.name()),
                    )
                })
                .collect(),
        });
        let projections: Vec<&dyn ImageProjection> = vec![&frame, &frame];
        let mut tokens = Vec::new();
        for o in &rec.objects {
            for g in GRIDS {
                let grid = TokenGrid::square(g)?;
                tokens.push(TokenMsg {
                    id: o.id,
                    grid: g,
                    per_view: vec![frame.token_index(o.centre, grid); 2],
                    view_major: grid.view_major_indices(&projections, o.centre),
                });
            }
        }
        let mut palettes = BTreeMap::new();
        for &p in &self.palettes {
            palettes.insert(
                p.name().to_owned(),
                rec.objects
                    .iter()
                    .map(|o| (o.label(), p.antmaze_colour(o.id)))
                    .collect(),
            );
        }
        let fid = formula_id(&rec.formula);
        let record = RecordMsg {
            format_version: FORMAT_VERSION,
            domain,
            index: rec.index,
            seed: rec.seed,
            start_ns: t0,
            end_ns: t0 + domain.window_ns(),
            family: family.to_owned(),
            family_code,
            formula: rec.formula.clone(),
            formula_json: formula.clone(),
            split: split_of(&fid).to_owned(),
            formula_id: fid,
            objects: rec.objects.clone(),
            aps,
            graph: graph_msg(&graph),
            palettes,
            views,
            tokens,
            demos: rec.demos.len() as u32,
            extra: BTreeMap::from([
                ("start_cell".to_owned(), serde_json::json!(rec.start_cell)),
                ("goal_cell".to_owned(), serde_json::json!(rec.goal_cell)),
            ]),
        };
        fox::write_record_header(w, t0, &record)?;
        for (k, d) in rec.demos.iter().enumerate() {
            w.json(
                TOPIC_DEMO,
                "demo",
                t0,
                &DemoMsg {
                    format_version: FORMAT_VERSION,
                    index: rec.index,
                    demo: k as u32,
                    robustness: d.robustness,
                    arrays: BTreeMap::from([
                        (
                            "observations".to_owned(),
                            NdArray::from_rows(&d.observations),
                        ),
                        ("actions".to_owned(), NdArray::from_rows(&d.actions)),
                        ("xy".to_owned(), NdArray::from_rows(&d.xy)),
                    ]),
                    scalars: BTreeMap::from([("final_distance".to_owned(), d.final_distance)]),
                    route: d.route.clone(),
                },
            )?;
        }
        fox::write_images(w, domain, t0, pngs, |view| format!("raster_{view}"))?;
        // Scene: walls, regions, torso path of demonstration 0.
        let shown = self.palettes.first().copied().unwrap_or(Palette::Unique);
        let mut update = fox::clearing_update(t0);
        let mut walls = fox::entity(t0, WORLD_FRAME, "maze");
        for r in 0..self.maze.rows() {
            for c in 0..self.maze.cols() {
                if !self.maze.is_free((r, c)) {
                    let [x, y] = self.maze.cell_centre((r, c));
                    walls.cubes.push(fox::cube(
                        [x, y, 0.5],
                        [2.0, 2.0, 0.5],
                        fox::colour([120, 120, 120], 1.0),
                    ));
                }
            }
        }
        update.entities.push(walls);
        for o in &rec.objects {
            let mut e = fox::entity(t0, WORLD_FRAME, &o.label());
            e.cylinders.push(fox::cylinder(
                fox::at([o.centre[0], o.centre[1], 0.01]),
                o.size,
                0.02,
                fox::colour(shown.antmaze_colour(o.id), 0.8),
            ));
            e.texts.push(fox::label(
                [o.centre[0], o.centre[1], 0.8],
                &o.label(),
                14.0,
            ));
            update.entities.push(e);
        }
        let obs = rec
            .demos
            .first()
            .map(|d| d.observations.clone())
            .unwrap_or_default();
        let path: Vec<[f64; 3]> = obs.iter().map(|o| [o[0], o[1], o[2]]).collect();
        let mut pe = fox::entity(t0, WORLD_FRAME, "torso_path");
        pe.lines
            .push(fox::line_strip(&path, 0.08, fox::colour([20, 20, 20], 1.0)));
        update.entities.push(pe);
        w.proto(TOPIC_SCENE, "scene", t0, &update)?;
        for (t, o) in obs.iter().enumerate() {
            let ns = t0 + t as u64 * STEP_NS;
            w.proto(
                TOPIC_TF,
                "tf",
                ns,
                &FrameTransforms {
                    transforms: Self::ant_frames(ns, o),
                },
            )?;
        }
        if let Some(d) = rec.demos.first() {
            let xy = &d.xy[..d.xy.len().min(LAST_STEP as usize + 1)];
            fox::write_robustness(
                w,
                t0,
                rec.index,
                &formula,
                &antmaze_signals(&antmaze_aps(&rec.objects), xy),
            )?;
        }
        w.add_record(rec.index);
        times.write = t_write.elapsed();
        Ok(times)
    }
}
