//! [`EpisodeViews`]: the views of a stored episode drawn again, exactly as
//! datagen drew them when it wrote the episode, for any palette and with the
//! objects' identities optionally relabelled.
//!
//! A relabelling `k -> pi(k)` draws every object as if its id were `pi(k)`,
//! geometry unchanged; with the `unique` palette (colour `UNIQUE[id]`) that is
//! a permutation of the identity colours, the intervention an evaluation
//! needs to test whether a policy reads identities from colour.
//!
//! The episode writers (`vtla_datagen::episode::{PandaEpisodes, AntEpisodes}`)
//! draw their images with the same functions, so an identity relabelling
//! reproduces the stored pixels (and PNG bytes):
//! - Panda: [`episode_panda_renderer`] (the views of
//!   [`vtla::camera::PandaView::ALL`], robot at `PANDA_Q0`, the start pose
//!   of every record) and [`panda_record_views`] (table and objects, no floor).
//! - AntMaze: [`episode_maze_raster`] (the large maze) with
//!   [`MazeRaster::map`] and [`MazeRaster::targets`]; [`raster_rect`] is the
//!   world rectangle the record stores per view.
//!
//! Before drawing, [`EpisodeViews::render`] checks that the episode's views
//! are the ones these functions draw (names, sizes, Panda calibrations,
//! AntMaze raster rectangles), so an episode made with other cameras is an
//! error rather than a silently different image.
//!
//! ```no_run
//! use std::collections::BTreeMap;
//! use vtla::episode::Dataset;
//! use vtla::palette::Palette;
//! use vtla_sim::render::EpisodeViews;
//!
//! let ds = Dataset::open("data/panda")?;
//! let mut views = EpisodeViews::new(); // the wgpu device is made on first use
//! let ep = ds.record(0)?;
//! // Swap the colours of O0 and O1.
//! let swap = BTreeMap::from([(0, 1), (1, 0)]);
//! let images = views.render(&ep, Palette::Unique, &swap)?; // one per ep.record.views
//! assert_eq!(images.len(), ep.record.views.len());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Limitations: the relabelled ids take part in everything the id decides,
//! not only the colour: where AntMaze discs overlap the higher relabelled id
//! is drawn on top, and ids past `O10` wrap around the unique palette. The
//! `legacy` Panda palette colours by role, so relabelling leaves it unchanged.

use std::collections::BTreeMap;

use image::RgbImage;
use vtla::camera::{CameraCalibration, ImageProjection, PandaView, RasterFrame};
use vtla::episode::Episode;
use vtla::episode::format::{Domain, ViewMsg, camera_frame};
use vtla::palette::Palette;
use vtla::scene::SceneObject;

use super::{
    MazeLayout, MazeRaster, PandaRenderConfig, PandaRenderer, RenderError, Result, TableScene,
    encode_png,
};
use crate::antmaze::Maze;

/// Relative tolerance of the calibration and raster-rectangle checks (the
/// record stores them as JSON numbers).
const TOLERANCE: f64 = 1e-9;

/// The Panda renderer of the episode writer: `width` x `height` views of
/// [`PandaView::ALL`], the robot at `PANDA_Q0`, default device options.
pub fn episode_panda_renderer(width: u32, height: u32) -> Result<PandaRenderer> {
    PandaRenderer::new(PandaRenderConfig {
        width,
        height,
        ..PandaRenderConfig::default()
    })
}

/// The Panda views of a record as the episode writer stores them, in
/// [`PandaView::ALL`] order: table and `objects` in `palette`, no floor.
pub fn panda_record_views(
    renderer: &mut PandaRenderer,
    objects: &[SceneObject],
    palette: Palette,
) -> Result<Vec<RgbImage>> {
    renderer.render(&TableScene {
        objects: objects.to_vec(),
        palette,
        floor: false,
    })
}

/// The AntMaze rasters of the episode writer: the large maze
/// ([`Maze::large`]) at `resolution` x `resolution` pixels.
pub fn episode_maze_raster(resolution: u32) -> Result<MazeRaster> {
    MazeRaster::new(Maze::large(), MazeLayout::default(), resolution)
}

/// World rectangle `[x_min, x_max, y_min, y_max]` covered by the pixels of
/// `frame` (the `raster_rect` of an AntMaze view).
pub fn raster_rect(frame: &RasterFrame) -> [f64; 4] {
    let (width, height) = frame.image_size();
    let [sx, sy] = frame.pixel_size();
    let c0 = frame.pixel_centre(0, 0);
    [
        c0[0] - sx / 2.0,
        c0[0] - sx / 2.0 + sx * f64::from(width),
        c0[1] + sy / 2.0 - sy * f64::from(height),
        c0[1] + sy / 2.0,
    ]
}

/// `objects` with every id `k` in `relabel` replaced by `relabel[k]` (ids not
/// in the map keep their value).
pub fn relabel_objects(objects: &[SceneObject], relabel: &BTreeMap<u32, u32>) -> Vec<SceneObject> {
    objects
        .iter()
        .map(|o| SceneObject {
            id: relabel.get(&o.id).copied().unwrap_or(o.id),
            ..o.clone()
        })
        .collect()
}

/// Draws the views of stored episodes again. Create once and call
/// [`EpisodeViews::render`] per episode: the Panda renderer (wgpu device,
/// pipeline, posed robot) is made on the first Panda episode and reused, and
/// changes its image size when an episode's views are another size.
#[derive(Default)]
pub struct EpisodeViews {
    panda: Option<PandaRenderer>,
    raster: Option<MazeRaster>,
}

impl EpisodeViews {
    /// An empty renderer; nothing is created before the first episode.
    pub fn new() -> Self {
        Self::default()
    }

    /// The images of `ep`'s views ([`Episode::record`]`.views`, in that
    /// order) in `palette`, with the object ids relabelled by `relabel` (ids
    /// not in it unchanged; an empty map reproduces the stored images). Panda:
    /// the camera views; AntMaze: the map (the same in every palette) and the
    /// targets raster.
    pub fn render(
        &mut self,
        ep: &Episode,
        palette: Palette,
        relabel: &BTreeMap<u32, u32>,
    ) -> Result<Vec<RgbImage>> {
        let objects = relabel_objects(&ep.record.objects, relabel);
        match ep.record.domain {
            Domain::Panda => self.render_panda(ep, &objects, palette),
            Domain::Antmaze => self.render_antmaze(ep, &objects, palette),
        }
    }

    /// The views the episode writer stores for a record of `domain` whose
    /// objects are `objects`, at `resolution` pixels, in `palette`: Panda the
    /// views of [`PandaView::ALL`] (robot at `PANDA_Q0`), AntMaze the `map`
    /// and `targets` rasters. What a scene file's scene looks like to a model
    /// trained on the dataset; for a stored record's objects, its stored pixels.
    pub fn render_objects(
        &mut self,
        domain: Domain,
        objects: &[SceneObject],
        palette: Palette,
        resolution: u32,
    ) -> Result<Vec<RgbImage>> {
        match domain {
            Domain::Panda => {
                let renderer = match &mut self.panda {
                    Some(r) => {
                        r.set_image_size(resolution, resolution)?;
                        r
                    }
                    slot @ None => slot.insert(episode_panda_renderer(resolution, resolution)?),
                };
                panda_record_views(renderer, objects, palette)
            }
            Domain::Antmaze => {
                let raster = match &mut self.raster {
                    Some(r) if r.frame().image_size() == (resolution, resolution) => r,
                    slot => slot.insert(episode_maze_raster(resolution)?),
                };
                Ok(vec![raster.map(), raster.targets(objects, palette)])
            }
        }
    }

    /// [`EpisodeViews::render`], each image encoded as PNG the way the
    /// episode writer encodes it (an empty `relabel` gives the stored bytes).
    pub fn render_png(
        &mut self,
        ep: &Episode,
        palette: Palette,
        relabel: &BTreeMap<u32, u32>,
    ) -> Result<Vec<Vec<u8>>> {
        self.render(ep, palette, relabel)?
            .iter()
            .map(encode_png)
            .collect()
    }

    fn render_panda(
        &mut self,
        ep: &Episode,
        objects: &[SceneObject],
        palette: Palette,
    ) -> Result<Vec<RgbImage>> {
        let record = ep.record.index;
        let Some(first) = ep.record.views.first() else {
            return Ok(Vec::new());
        };
        let (width, height) = (first.width, first.height);
        let renderer = match &mut self.panda {
            Some(r) => {
                r.set_image_size(width, height)?;
                r
            }
            slot @ None => slot.insert(episode_panda_renderer(width, height)?),
        };
        let mut order = Vec::with_capacity(ep.record.views.len());
        for v in &ep.record.views {
            let Some(k) = PandaView::ALL.iter().position(|p| p.name() == v.name) else {
                return Err(mismatch(record, v, "not a Panda view".to_owned()));
            };
            let cam = &renderer.cameras()[k];
            if cam.image_size() != (v.width, v.height) {
                return Err(mismatch(
                    record,
                    v,
                    format!(
                        "{} x {} pixels, the record's first view has {width} x {height}",
                        v.width, v.height
                    ),
                ));
            }
            let want = cam.calibration(&camera_frame(&v.name));
            match &v.calibration {
                Some(c) if same_calibration(c, &want) => {}
                Some(_) => {
                    return Err(mismatch(
                        record,
                        v,
                        "calibration differs from this datagen's camera".to_owned(),
                    ));
                }
                None => return Err(mismatch(record, v, "no calibration".to_owned())),
            }
            order.push((k, v));
        }
        let images = panda_record_views(renderer, objects, palette)?;
        let mut out = Vec::with_capacity(order.len());
        for (k, v) in order {
            let img = images.get(k).cloned();
            out.push(img.ok_or_else(|| mismatch(record, v, "not drawn".to_owned()))?);
        }
        Ok(out)
    }

    fn render_antmaze(
        &mut self,
        ep: &Episode,
        objects: &[SceneObject],
        palette: Palette,
    ) -> Result<Vec<RgbImage>> {
        let record = ep.record.index;
        let mut out = Vec::with_capacity(ep.record.views.len());
        for v in &ep.record.views {
            if v.width != v.height {
                return Err(mismatch(
                    record,
                    v,
                    format!("{} x {} pixels, rasters are square", v.width, v.height),
                ));
            }
            let raster = match &mut self.raster {
                Some(r) if r.frame().image_size() == (v.width, v.height) => r,
                slot => slot.insert(episode_maze_raster(v.width)?),
            };
            let want = raster_rect(raster.frame());
            match v.raster_rect {
                Some(rect) if rect.iter().zip(&want).all(|(a, b)| close(*a, *b)) => {}
                Some(rect) => {
                    return Err(mismatch(
                        record,
                        v,
                        format!("raster rectangle {rect:?}, this datagen's maze covers {want:?}"),
                    ));
                }
                None => return Err(mismatch(record, v, "no raster rectangle".to_owned())),
            }
            out.push(match v.name.as_str() {
                "map" => raster.map(),
                "targets" => raster.targets(objects, palette),
                _ => return Err(mismatch(record, v, "not an AntMaze view".to_owned())),
            });
        }
        Ok(out)
    }
}

/// `a` and `b` agree to [`TOLERANCE`] (relative, absolute near zero).
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= TOLERANCE * a.abs().max(b.abs()).max(1.0)
}

/// Calibrations equal up to the JSON round trip of their numbers.
fn same_calibration(a: &CameraCalibration, b: &CameraCalibration) -> bool {
    let nums =
        |x: &[f64], y: &[f64]| x.len() == y.len() && x.iter().zip(y).all(|(p, q)| close(*p, *q));
    a.frame_id == b.frame_id
        && a.width == b.width
        && a.height == b.height
        && a.distortion_model == b.distortion_model
        && nums(&a.D, &b.D)
        && nums(&a.K, &b.K)
        && nums(&a.R, &b.R)
        && nums(&a.P, &b.P)
}

fn mismatch(record: u64, view: &ViewMsg, reason: String) -> RenderError {
    RenderError::EpisodeView {
        record,
        view: view.name.clone(),
        reason,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use vtla::scene::{ObjectRole, Shape};

    fn obj(id: u32) -> SceneObject {
        SceneObject {
            id,
            role: ObjectRole::Target,
            shape: Shape::Disc,
            centre: [f64::from(id), 0.0, 0.0],
            size: 1.0,
        }
    }

    #[test]
    fn relabelling_changes_only_the_ids_in_the_map() {
        let objects = [obj(0), obj(3), obj(5)];
        let out = relabel_objects(&objects, &BTreeMap::from([(3, 5), (5, 3), (9, 1)]));
        let ids: Vec<u32> = out.iter().map(|o| o.id).collect();
        assert_eq!(ids, [0, 5, 3]);
        let centres: Vec<f64> = out.iter().map(|o| o.centre[0]).collect();
        assert_eq!(centres, [0.0, 3.0, 5.0]);
    }

    #[test]
    fn raster_rect_of_the_large_maze_spans_its_cells() {
        // 12 columns and 9 rows of 4 m cells, centred on the origin.
        let raster = episode_maze_raster(64).unwrap();
        let rect = raster_rect(raster.frame());
        for (got, want) in rect.iter().zip([-24.0, 24.0, -18.0, 18.0]) {
            assert!((got - want).abs() < 1e-12, "{rect:?}");
        }
    }
}
