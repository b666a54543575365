//! Golden images, determinism and the `datagen render` command.
//!
//! Goldens live in `datagen/tests/data/render/`. Regenerate them after an
//! intended change of the renderer, cameras, palette or robot model with
//! `tools/update-render-goldens` (which runs
//! `UPDATE_GOLDENS=1 cargo test -p vtla-datagen --test it render_images`), look
//! at the new PNGs, and commit them.

use std::path::{Path, PathBuf};

use image::RgbImage;
use vtla::palette::Palette;
use vtla::scene::{ObjectRole, SceneObject, Shape};
use vtla_sim::antmaze::Maze;
use vtla_sim::render::{
    DemoScene, MazeLayout, MazeRaster, PandaRenderConfig, PandaRenderer, TableScene, encode_png,
};

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/render")
}

fn obj(id: u32, shape: Shape, centre: [f64; 3], size: f64) -> SceneObject {
    let role = if shape == Shape::Cube {
        ObjectRole::Target
    } else {
        ObjectRole::Obstacle
    };
    SceneObject {
        id,
        role,
        shape,
        centre,
        size,
    }
}

/// The golden Panda scene: three cubes on the table, one sphere on it and two
/// floating (fixed numbers, independent of any sampler).
fn golden_panda_scene(palette: Palette) -> TableScene {
    TableScene {
        objects: vec![
            obj(0, Shape::Cube, [0.35, -0.3, 0.66], 0.04),
            obj(1, Shape::Cube, [0.55, 0.25, 0.655], 0.035),
            obj(2, Shape::Cube, [0.3, 0.4, 0.67], 0.05),
            obj(3, Shape::Sphere, [0.5, -0.05, 0.7], 0.08),
            obj(4, Shape::Sphere, [0.4, 0.1, 1.05], 0.06),
            obj(5, Shape::Sphere, [0.6, -0.4, 0.9], 0.1),
        ],
        palette,
        floor: false,
    }
}

fn golden_antmaze_objects() -> Vec<SceneObject> {
    // (row, col) free cells of the large maze.
    [(1, 1), (3, 4), (5, 9), (7, 2), (1, 10), (5, 6), (7, 10)]
        .iter()
        .enumerate()
        .map(|(id, &(r, c))| {
            obj(
                id as u32,
                Shape::Disc,
                [
                    4.0 * (c as f64 + 0.5) - 24.0,
                    18.0 - 4.0 * (r as f64 + 0.5),
                    0.0,
                ],
                1.0,
            )
        })
        .collect()
}

/// Compares with the committed golden (or rewrites it under UPDATE_GOLDENS=1).
/// Tolerance: mean absolute difference <= 1.5 per channel and at most 1.5% of
/// pixels off by more than 48 in some channel (other Mesa versions or GPUs
/// rasterise edges slightly differently).
fn check_golden(name: &str, img: &RgbImage) {
    let path = data_dir().join(name);
    if std::env::var_os("UPDATE_GOLDENS").is_some() {
        let png = encode_png(img).unwrap_or_else(|e| panic!("{name}: {e}"));
        std::fs::create_dir_all(data_dir())
            .and_then(|()| std::fs::write(&path, png))
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        return;
    }
    let golden = image::open(&path)
        .unwrap_or_else(|e| {
            panic!(
                "{}: {e} (regenerate with tools/update-render-goldens)",
                path.display()
            )
        })
        .to_rgb8();
    assert_eq!(golden.dimensions(), img.dimensions(), "{name}");
    let (mut sum, mut bad) = (0u64, 0usize);
    for (a, b) in golden.pixels().zip(img.pixels()) {
        let d: Vec<u32> = (0..3).map(|k| u32::from(a[k].abs_diff(b[k]))).collect();
        sum += d.iter().map(|&x| u64::from(x)).sum::<u64>();
        if d.iter().any(|&x| x > 48) {
            bad += 1;
        }
    }
    let n = golden.pixels().len();
    let mean = sum as f64 / (3 * n) as f64;
    let bad_frac = bad as f64 / n as f64;
    assert!(
        mean <= 1.5 && bad_frac <= 0.015,
        "{name}: mean diff {mean:.3}, {:.2}% pixels off",
        100.0 * bad_frac
    );
}

fn panda_renderer() -> PandaRenderer {
    PandaRenderer::new(PandaRenderConfig::default()).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn panda_views_match_goldens() {
    let mut r = panda_renderer();
    for palette in [Palette::Unique, Palette::Legacy] {
        let views = r.render(&golden_panda_scene(palette)).unwrap();
        assert_eq!(views.len(), 2);
        for (img, view) in views.iter().zip(["custom", "birds_eye"]) {
            assert_eq!(img.dimensions(), (128, 128));
            check_golden(&format!("panda_{view}_{palette}.png"), img);
        }
    }
}

#[test]
fn antmaze_rasters_match_goldens() {
    let grid = Maze::large();
    let raster = MazeRaster::new(grid, MazeLayout::default(), 64).unwrap();
    check_golden("antmaze_map.png", &raster.map());
    for palette in [Palette::Unique, Palette::Legacy] {
        check_golden(
            &format!("antmaze_targets_{palette}.png"),
            &raster.targets(&golden_antmaze_objects(), palette),
        );
    }
}

#[test]
fn fixed_seed_renders_are_byte_identical() {
    let scene = DemoScene::panda(42, 3);
    let scene = TableScene::new(scene.objects);
    let mut a = panda_renderer();
    let first = a.render(&scene).unwrap();
    // Same renderer again (reused targets), then a fresh device.
    let again = a.render(&scene).unwrap();
    let mut b = panda_renderer();
    let fresh = b.render(&scene).unwrap();
    for ((x, y), z) in first.iter().zip(&again).zip(&fresh) {
        assert_eq!(x.as_raw(), y.as_raw());
        assert_eq!(x.as_raw(), z.as_raw());
        assert_eq!(encode_png(x).unwrap(), encode_png(z).unwrap());
    }
    // A different record gives a different image.
    let other = a
        .render(&TableScene::new(DemoScene::panda(42, 4).objects))
        .unwrap();
    assert_ne!(first[0].as_raw(), other[0].as_raw());
}

#[test]
fn render_command_writes_contact_sheets() {
    use vtla_sim::render::{LINE_HEIGHT, SHEET_GAP};
    let dir = std::env::temp_dir().join(format!("vtla-render-cmd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for domain in ["panda", "antmaze"] {
        let out = dir.join(format!("{domain}.png"));
        let status = std::process::Command::new(env!("CARGO_BIN_EXE_datagen"))
            .args([
                "render", "--domain", domain, "--seed", "3", "--record", "1", "--out",
            ])
            .arg(&out)
            .status()
            .unwrap();
        assert!(status.success(), "{domain}");
        let img = image::open(&out).unwrap().to_rgb8();
        // Two 256 px tiles under a title line, a caption of whole lines below.
        assert_eq!(img.width(), 2 * 256 + 3 * SHEET_GAP, "{domain}");
        let caption = img.height() - (256 + 2 * SHEET_GAP + LINE_HEIGHT);
        assert!(
            caption >= LINE_HEIGHT && caption.is_multiple_of(LINE_HEIGHT),
            "{domain}: {:?}",
            img.dimensions()
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
