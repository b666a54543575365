//! Throughput check of the Panda renderer: renders `N` placeholder records
//! (both 128 x 128 views, PNG-encoded) and prints frames per second.
//!
//! `cargo run --release -p vtla-sim --example render_fps -- 500`
//! Wrap it in `time` to see CPU seconds per frame on a loaded machine.

use std::time::Instant;

use vtla_sim::render::{DemoScene, PandaRenderConfig, PandaRenderer, TableScene, encode_png};

fn main() -> anyhow::Result<()> {
    let n: u64 = std::env::args().nth(1).map_or(Ok(300), |a| a.parse())?;
    let mut panda = PandaRenderer::new(PandaRenderConfig::default())?;
    let scenes: Vec<TableScene> = (0..n)
        .map(|r| TableScene::new(DemoScene::panda(0, r).objects))
        .collect();
    let t0 = Instant::now();
    let mut frames = 0u64;
    let mut png_s = 0.0;
    let mut bytes = 0usize;
    for scene in &scenes {
        let views = panda.render(scene)?;
        frames += views.len() as u64;
        let t = Instant::now();
        for v in &views {
            bytes += encode_png(v)?.len();
        }
        png_s += t.elapsed().as_secs_f64();
    }
    let total = t0.elapsed().as_secs_f64();
    let render_s = total - png_s;
    eprintln!(
        "{frames} frames: render+readback {:.1} frames/s ({:.3} ms/frame), PNG {:.3} ms/frame \
         ({} bytes/frame), total {:.3} ms/record",
        frames as f64 / render_s,
        1e3 * render_s / frames as f64,
        1e3 * png_s / frames as f64,
        bytes / frames.max(1) as usize,
        1e3 * total / n.max(1) as f64,
    );
    Ok(())
}
