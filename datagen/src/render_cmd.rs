//! `datagen render`: writes a contact sheet of one record's views, labelled
//! with the view names, each object's id at its centre and (under the row)
//! the seed, record, family, palette and formula.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};
use vtla::camera::{ImageProjection, PandaView};
use vtla::palette::Palette;
use vtla::scene::SceneObject;
use vtla_datagen::antmaze::{Family as AntFamily, GenerateConfig, Maze, TaskPlan, generate_record};
use vtla_datagen::episode::serde_name;
use vtla_datagen::panda::{PandaSolver, SceneConfig, Skeleton, sample_record_task};
use vtla_datagen::seed::record_rng;
use vtla_sim::render::{
    ContactSheet, Mark, MazeLayout, MazeRaster, PandaRenderConfig, PandaRenderer, RASTER_SIZE,
    TableScene, write_png,
};

use crate::generate_cmd::Domain;

/// Palette names for the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PaletteArg {
    /// Class colours (Panda) / id mod 6 (AntMaze).
    Legacy,
    /// One colour per identity O0..O10.
    Unique,
}

/// Arguments of `datagen render`.
#[derive(Debug, Args)]
pub struct RenderArgs {
    /// Domain of the record.
    #[arg(long, value_enum)]
    domain: Domain,
    /// Dataset seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Record index within the dataset.
    #[arg(long, default_value_t = 0)]
    record: u64,
    /// Output PNG (contact sheet of the record's views).
    #[arg(long)]
    out: PathBuf,
    /// Identity palette.
    #[arg(long, value_enum, default_value = "unique")]
    palette: PaletteArg,
    /// Panda image side (width and height) in pixels, as `datagen --resolution`.
    #[arg(long, default_value_t = 128, value_parser = clap::value_parser!(u32).range(8..=4096))]
    resolution: u32,
    /// Panda: draw a floor plane at z = 0.
    #[arg(long)]
    floor: bool,
}

/// Each object's id `O<id>` at the pixel of its centre (objects outside the
/// image are left out).
fn marks(projection: &dyn ImageProjection, objects: &[SceneObject]) -> Vec<Mark> {
    objects
        .iter()
        .filter_map(|o| {
            projection.pixel(o.centre).map(|_| Mark {
                pixel: projection.project(o.centre).unwrap_or_default(),
                text: o.label(),
            })
        })
        .collect()
}

/// The sheet's caption: which record, family, palette, and the formula.
fn caption(args: &RenderArgs, family: &str, formula: &str) -> String {
    let palette = match args.palette {
        PaletteArg::Legacy => "legacy",
        PaletteArg::Unique => "unique",
    };
    format!(
        "seed {} record {} | {family} | palette {palette} | {formula}",
        args.seed, args.record
    )
}

/// Runs `datagen render`.
pub fn run(args: RenderArgs) -> anyhow::Result<()> {
    let palette = match args.palette {
        PaletteArg::Legacy => Palette::Legacy,
        PaletteArg::Unique => Palette::Unique,
    };
    let mut sheet = ContactSheet::new();
    // The objects are those of record `record` of a dataset with `seed`: the
    // same RNG stream and the same first draws as the generators.
    let mut rng = record_rng(args.seed, args.record);
    let tile = match args.domain {
        Domain::Panda => {
            let skeleton = Skeleton::panda_q0().context("building the arm skeleton at q0")?;
            let solver = PandaSolver::new().context("building the Panda solver")?;
            let task = sample_record_task(&solver, &skeleton, &SceneConfig::default(), &mut rng)
                .context("sampling the Panda scene")?
                .task;
            tracing::info!(formula = %task.text(), "record");
            let config = PandaRenderConfig {
                width: args.resolution,
                height: args.resolution,
                ..Default::default()
            };
            let mut renderer = PandaRenderer::new(config).context("creating the renderer")?;
            let objects = task.scene.objects.clone();
            let scene = TableScene {
                objects: task.scene.objects.clone(),
                palette,
                floor: args.floor,
            };
            let images = renderer
                .render(&scene)
                .context("rendering the Panda views")?;
            for ((img, view), cam) in images
                .into_iter()
                .zip(PandaView::ALL)
                .zip(renderer.cameras())
            {
                sheet.push_labelled(img, view.name(), marks(cam, &objects));
            }
            sheet.set_caption(&caption(&args, &serde_name(&task.family), &task.text()));
            args.resolution.max(256)
        }
        Domain::Antmaze => {
            let maze = Maze::large();
            // The record as the generator makes it (rollout and calibrated
            // formula); its task plan alone when no rollout verifies.
            let config = GenerateConfig {
                seed: args.seed,
                records: args.record + 1,
                ..GenerateConfig::default()
            };
            let (objects, family, formula) =
                match generate_record(&maze, &config, args.record).record {
                    Some(r) => (r.objects, serde_name(&r.family), r.formula),
                    None => {
                        let family = AntFamily::ALL[(args.record % 4) as usize];
                        let plan = TaskPlan::sample(&maze, family, &mut rng)
                            .context("sampling the AntMaze task (no plan)")?;
                        (
                            plan.objects,
                            serde_name(&family),
                            "(no verified rollout)".to_owned(),
                        )
                    }
                };
            let raster = MazeRaster::new(maze.clone(), MazeLayout::default(), RASTER_SIZE)?;
            let m = marks(raster.frame(), &objects);
            sheet.push_labelled(raster.map(), "map", m.clone());
            sheet.push_labelled(raster.targets(&objects, palette), "targets", m);
            sheet.set_caption(&caption(&args, &family, &formula));
            256
        }
    };
    write_png(&sheet.compose(tile), &args.out)
        .with_context(|| format!("writing {}", args.out.display()))?;
    tracing::info!(out = %args.out.display(), "contact sheet written");
    Ok(())
}
