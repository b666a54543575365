//! Renderer benchmarks: Panda render + readback at 128 x 128 (one view, and
//! both views in one submission), PNG encoding, AntMaze rasters.
//!
//! Run: `cargo bench -p vtla-datagen --bench render`. Frames per second =
//! views per iteration / time per iteration.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use vtla::palette::{Palette, scene_colours};
use vtla_sim::antmaze::Maze;
use vtla_sim::render::{
    DemoScene, MazeLayout, MazeRaster, PandaRenderConfig, PandaRenderer, RendererConfig,
    TableScene, encode_png,
};

fn scene() -> TableScene {
    // A record with several objects (seed chosen for 3 targets + obstacles).
    let mut best = DemoScene::panda(0, 0);
    for r in 0..32 {
        let s = DemoScene::panda(0, r);
        if s.objects.len() > best.objects.len() {
            best = s;
        }
    }
    TableScene {
        objects: best.objects,
        palette: Palette::Unique,
        floor: false,
    }
}

fn bench_panda(c: &mut Criterion) {
    let mut group = c.benchmark_group("panda_128");
    group
        .sample_size(30)
        .measurement_time(Duration::from_secs(4))
        .warm_up_time(Duration::from_secs(1));
    let scene = scene();
    for samples in [4u32, 1] {
        let config = PandaRenderConfig {
            renderer: RendererConfig {
                sample_count: samples,
                ..Default::default()
            },
            ..Default::default()
        };
        let mut panda = match PandaRenderer::new(config) {
            Ok(p) => p,
            Err(e) => panic!("{e}"),
        };
        group.throughput(Throughput::Elements(2));
        group.bench_function(format!("two_views_msaa{samples}"), |b| {
            b.iter(|| black_box(panda.render(&scene).map(|v| v.len())))
        });
        // One view per submission (same renderer, robot items included).
        let items = panda.items(&scene);
        let cam = panda.cameras()[1].clone();
        group.throughput(Throughput::Elements(1));
        group.bench_function(format!("one_view_msaa{samples}"), |b| {
            b.iter(|| {
                black_box(
                    panda
                        .renderer_mut()
                        .render(&cam, &items, scene_colours::BACKGROUND)
                        .map(|i| i.len()),
                )
            })
        });
    }
    group.finish();

    let mut panda = match PandaRenderer::new(PandaRenderConfig::default()) {
        Ok(p) => p,
        Err(e) => panic!("{e}"),
    };
    let views = match panda.render(&scene) {
        Ok(v) => v,
        Err(e) => panic!("{e}"),
    };
    let mut group = c.benchmark_group("png_encode");
    group
        .sample_size(30)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));
    group.bench_function("panda_view_128", |b| {
        b.iter(|| black_box(encode_png(&views[0]).map(|v| v.len())))
    });
    let grid = Maze::large();
    let raster = match MazeRaster::new(grid.clone(), MazeLayout::default(), 64) {
        Ok(r) => r,
        Err(e) => panic!("{e}"),
    };
    let objects = DemoScene::antmaze(&grid, 0, 0).objects;
    group.bench_function("antmaze_rasters_64_render_and_encode", |b| {
        b.iter(|| {
            let map = raster.map();
            let targets = raster.targets(&objects, Palette::Unique);
            black_box((
                encode_png(&map).map(|v| v.len()),
                encode_png(&targets).map(|v| v.len()),
            ))
        })
    });
    group.finish();
}

criterion_group!(benches, bench_panda);
criterion_main!(benches);
