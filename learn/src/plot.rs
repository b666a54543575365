//! PNG figures of training runs (plotters): loss curves from
//! `metrics.jsonl` files, one line per run.

use std::path::Path;

use plotters::prelude::*;

use crate::error::{LearnError, Result};

/// The step metrics of one run, read from its `metrics.jsonl`.
#[derive(Debug, Default)]
pub struct Curves {
    /// `(step, flow loss)` per step.
    pub flow: Vec<(f64, f64)>,
    /// `(step, grounding loss)` per step (where used).
    pub ground: Vec<(f64, f64)>,
    /// `(step, validation flow loss)` per evaluation.
    pub val: Vec<(f64, f64)>,
}

impl Curves {
    /// Reads `RUN/metrics.jsonl`.
    pub fn read(run: &Path) -> Result<Curves> {
        let path = run.join("metrics.jsonl");
        let text = std::fs::read_to_string(&path).map_err(|source| LearnError::Io {
            path: path.clone(),
            source,
        })?;
        let mut c = Curves::default();
        for (i, line) in text.lines().enumerate() {
            let v: serde_json::Value = serde_json::from_str(line).map_err(|e| LearnError::Run {
                path: path.clone(),
                reason: format!("line {}: {e}", i + 1),
            })?;
            let step = v.get("step").and_then(|s| s.as_f64()).unwrap_or(0.0);
            let get = |k: &str| v.get(k).and_then(|x| x.as_f64());
            if let Some(f) = get("flow_loss") {
                c.flow.push((step, f));
            }
            if let Some(g) = get("ground_loss").filter(|g| *g > 0.0) {
                c.ground.push((step, g));
            }
            if let Some(f) = get("val_flow_loss") {
                c.val.push((step, f));
            }
        }
        Ok(c)
    }
}

/// Moving average over `w` points.
fn smooth(xs: &[(f64, f64)], w: usize) -> Vec<(f64, f64)> {
    let w = w.max(1);
    let mut out = Vec::with_capacity(xs.len());
    let mut sum = 0.0;
    for i in 0..xs.len() {
        sum += xs[i].1;
        if i >= w {
            sum -= xs[i - w].1;
        }
        out.push((xs[i].0, sum / (i + 1).min(w) as f64));
    }
    out
}

/// Writes a PNG of the flow loss (training, smoothed, and validation; log
/// scale) of each `(label, run)` to `out`.
pub fn loss_curves(runs: &[(String, Curves)], title: &str, out: &Path) -> Result<()> {
    let err = |e: String| LearnError::Run {
        path: out.to_owned(),
        reason: format!("plotting: {e}"),
    };
    let root = BitMapBackend::new(out, (900, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let max_step = runs
        .iter()
        .flat_map(|(_, c)| c.flow.iter().map(|p| p.0))
        .fold(1.0, f64::max);
    let vals: Vec<f64> = runs
        .iter()
        .flat_map(|(_, c)| c.flow.iter().chain(&c.val).map(|p| p.1))
        .filter(|v| v.is_finite() && *v > 0.0)
        .collect();
    let lo = vals.iter().copied().fold(f64::MAX, f64::min).max(1e-6);
    let hi = vals.iter().copied().fold(f64::MIN, f64::max).max(lo * 10.0);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0f64..max_step, (lo * 0.8..hi * 1.2).log_scale())
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc("step")
        .y_desc("flow-matching loss")
        .draw()
        .map_err(|e| err(e.to_string()))?;
    for (i, (label, c)) in runs.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        let w = (c.flow.len() / 50).max(1);
        chart
            .draw_series(LineSeries::new(smooth(&c.flow, w), colour.stroke_width(2)))
            .map_err(|e| err(e.to_string()))?
            .label(format!("{label} train"))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
            });
        chart
            .draw_series(c.val.iter().map(|&p| Circle::new(p, 4, colour.filled())))
            .map_err(|e| err(e.to_string()))?
            .label(format!("{label} val"))
            .legend(move |(x, y)| Circle::new((x + 9, y), 4, colour.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}
