//! PNG figures (plotters): loss curves of training runs (`metrics.jsonl`,
//! the trainer's [`MetricsRecord`] lines; one line per run), and the evaluation figures: Success@K curves with seed
//! bands, per-family bars, AP-to-object attention matrices and attention
//! heatmaps over the views.

use std::path::Path;

use plotters::prelude::*;

use crate::error::{LearnError, Result};
use crate::train::metrics::{self, MetricsRecord};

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
    /// Reads `RUN/metrics.jsonl` ([`MetricsRecord`] lines).
    pub fn read(run: &Path) -> Result<Curves> {
        let records = metrics::read_records(&run.join(metrics::METRICS_FILE))?;
        let mut c = Curves::default();
        for r in records {
            match r {
                MetricsRecord::Step(m) => {
                    let step = m.step as f64;
                    c.flow.push((step, m.flow_loss));
                    if m.ground_loss > 0.0 {
                        c.ground.push((step, m.ground_loss));
                    }
                }
                // A pass without validation demonstrations has no loss.
                MetricsRecord::Validation(e) if !e.val_flow_loss.is_nan() => {
                    c.val.push((e.step as f64, e.val_flow_loss));
                }
                MetricsRecord::Validation(_) => {}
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
    let err = plot_err(out);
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
        .y_label_formatter(&|v| tick_label(*v))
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

/// A tick label with three significant digits and no trailing zeros, so
/// that distinct ticks of the log loss axis print distinct labels
/// (plotters' default prints one decimal: 9.96 and 10.04 both as "10.0").
pub fn tick_label(v: f64) -> String {
    if !(v.is_finite() && v > 0.0) {
        return format!("{v}");
    }
    let decimals = (2 - v.log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        s
    }
}

/// Tick positions of the Success@K axis (log2 of K): every integer from 0
/// to `ceil(log2 kmax)`, labelled `1, 2, 4, ...`.
pub fn log2_ticks(kmax: f64) -> Vec<f64> {
    (0..=kmax.max(1.0).log2().ceil() as u32)
        .map(f64::from)
        .collect()
}

fn plot_err(out: &Path) -> impl Fn(String) -> LearnError + '_ {
    move |e| LearnError::Run {
        path: out.to_owned(),
        reason: format!("plotting: {e}"),
    }
}

/// One curve: a label and its `(k, mean %, std %)` points.
pub type Curve = (String, Vec<(usize, f64, f64)>);

/// One matrix panel: a title, the matrix and the marked column of each row.
pub type MatrixPanel = (String, Vec<Vec<f64>>, Vec<usize>);

/// Success@K curves: one line per `(label, [(k, mean %, std %)])`, with a
/// band of one sample std over seeds; K on a log2 axis.
pub fn success_curves(runs: &[Curve], title: &str, out: &Path) -> Result<()> {
    let err = plot_err(out);
    let root = BitMapBackend::new(out, (820, 520)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let kmax = runs
        .iter()
        .flat_map(|(_, c)| c.iter().map(|p| p.0))
        .max()
        .unwrap_or(1)
        .max(2) as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0f64..kmax.log2().ceil(), 0f64..100f64)
        .map_err(|e| err(e.to_string()))?;
    // One label per power of two (`log2_ticks`); a tick plotters puts between
    // two integers stays unlabelled, so no label repeats.
    let ticks = log2_ticks(kmax);
    chart
        .configure_mesh()
        .x_labels(ticks.len())
        .x_desc("K (candidates, log2)")
        .y_desc("Success@K (%)")
        .x_label_formatter(&|x| {
            if ticks.iter().any(|t| (t - x).abs() < 1e-9) {
                format!("{}", 2f64.powf(*x).round() as u64)
            } else {
                String::new()
            }
        })
        .draw()
        .map_err(|e| err(e.to_string()))?;
    for (i, (label, c)) in runs.iter().enumerate() {
        let colour = Palette99::pick(i).to_rgba();
        let pts: Vec<(f64, f64, f64)> = c
            .iter()
            .map(|&(k, m, s)| ((k as f64).log2(), m, s))
            .collect();
        let mut band: Vec<(f64, f64)> = pts.iter().map(|p| (p.0, (p.1 + p.2).min(100.0))).collect();
        band.extend(pts.iter().rev().map(|p| (p.0, (p.1 - p.2).max(0.0))));
        chart
            .draw_series(std::iter::once(Polygon::new(
                band,
                colour.mix(0.2).filled(),
            )))
            .map_err(|e| err(e.to_string()))?;
        chart
            .draw_series(LineSeries::new(
                pts.iter().map(|p| (p.0, p.1)),
                colour.stroke_width(2),
            ))
            .map_err(|e| err(e.to_string()))?
            .label(label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
            });
        chart
            .draw_series(
                pts.iter()
                    .map(|p| Circle::new((p.0, p.1), 3, colour.filled())),
            )
            .map_err(|e| err(e.to_string()))?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))
}

/// Grouped bars: for each family (x), one bar per run (`(label, [(family,
/// value %)])`).
pub fn family_bars(runs: &[(String, Vec<(String, f64)>)], title: &str, out: &Path) -> Result<()> {
    let err = plot_err(out);
    let families: Vec<String> = {
        let mut f: Vec<String> = runs
            .iter()
            .flat_map(|(_, v)| v.iter().map(|p| p.0.clone()))
            .collect();
        f.sort();
        f.dedup();
        f
    };
    let root = BitMapBackend::new(out, (820, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let n = families.len().max(1) as f64;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(0f64..n, 0f64..100f64)
        .map_err(|e| err(e.to_string()))?;
    let names = families.clone();
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(families.len().max(1) * 2 + 1)
        .x_label_formatter(&move |x| {
            let i = x.floor() as usize;
            if (x - x.floor() - 0.5).abs() < 0.26 {
                names.get(i).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        })
        .y_desc("Success (%)")
        .draw()
        .map_err(|e| err(e.to_string()))?;
    let w = 0.8 / runs.len().max(1) as f64;
    for (r, (label, vals)) in runs.iter().enumerate() {
        let colour = Palette99::pick(r).to_rgba();
        chart
            .draw_series(vals.iter().filter_map(|(f, v)| {
                let i = families.iter().position(|x| x == f)? as f64;
                let x0 = i + 0.1 + r as f64 * w;
                Some(Rectangle::new(
                    [(x0, 0.0), (x0 + w * 0.95, *v)],
                    colour.filled(),
                ))
            }))
            .map_err(|e| err(e.to_string()))?
            .label(label.clone())
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 14, y + 5)], colour.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))
}

/// Two AP-to-object attention matrices side by side (e.g. before and after
/// an id swap): rows = AP nodes (`rows` labels), columns = objects (`cols`
/// labels), cells shaded by mass in [0, 1] with the value printed; `marks`
/// outlines the graph-consistent cell of each row, per matrix.
pub fn attention_matrices(
    panels: &[MatrixPanel],
    rows: &[String],
    cols: &[String],
    out: &Path,
) -> Result<()> {
    let err = plot_err(out);
    let cell = 44i32;
    let (w0, h0) = (110i32, 40i32);
    let pw = w0 + cell * cols.len().max(1) as i32 + 20;
    let height = (h0 + cell * rows.len().max(1) as i32 + 30) as u32;
    let root = BitMapBackend::new(out, ((pw * panels.len().max(1) as i32) as u32, height))
        .into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let font = ("sans-serif", 14).into_font();
    for (p, (title, m, marks)) in panels.iter().enumerate() {
        let x0 = p as i32 * pw;
        root.draw(&Text::new(title.clone(), (x0 + 10, 8), font.clone()))
            .map_err(|e| err(e.to_string()))?;
        for (j, c) in cols.iter().enumerate() {
            root.draw(&Text::new(
                c.clone(),
                (x0 + w0 + j as i32 * cell + 10, h0 - 16),
                font.clone(),
            ))
            .map_err(|e| err(e.to_string()))?;
        }
        for (i, row) in m.iter().enumerate() {
            let y = h0 + i as i32 * cell;
            if let Some(r) = rows.get(i) {
                root.draw(&Text::new(
                    r.clone(),
                    (x0 + 6, y + cell / 2 - 7),
                    font.clone(),
                ))
                .map_err(|e| err(e.to_string()))?;
            }
            for (j, v) in row.iter().enumerate() {
                let x = x0 + w0 + j as i32 * cell;
                let shade = (255.0 * (1.0 - v.clamp(0.0, 1.0))) as u8;
                root.draw(&Rectangle::new(
                    [(x, y), (x + cell - 2, y + cell - 2)],
                    RGBColor(255, shade, shade).filled(),
                ))
                .map_err(|e| err(e.to_string()))?;
                if marks.get(i) == Some(&j) {
                    root.draw(&Rectangle::new(
                        [(x, y), (x + cell - 2, y + cell - 2)],
                        BLACK.stroke_width(3),
                    ))
                    .map_err(|e| err(e.to_string()))?;
                }
                root.draw(&Text::new(
                    format!("{v:.2}"),
                    (x + 6, y + cell / 2 - 7),
                    font.clone(),
                ))
                .map_err(|e| err(e.to_string()))?;
            }
        }
    }
    root.present().map_err(|e| err(e.to_string()))
}

/// Attention heatmaps over the views: one row per `(label, per-view
/// [grid * grid] attention)`, each view's image (RGB, `size` x `size`)
/// blended with its attention (red, normalised per row).
pub fn attention_heatmaps(
    images: &[image::RgbImage],
    rows: &[(String, Vec<Vec<f64>>)],
    grid: usize,
    out: &Path,
) -> Result<()> {
    let err = plot_err(out);
    let tile = 192u32;
    let label_w = 140u32;
    let width = label_w + tile * images.len().max(1) as u32;
    let height = tile * rows.len().max(1) as u32;
    let mut canvas = image::RgbImage::from_pixel(width, height, image::Rgb([255, 255, 255]));
    for (r, (_, maps)) in rows.iter().enumerate() {
        let hi = maps.iter().flatten().copied().fold(1e-12, f64::max);
        for (v, img) in images.iter().enumerate() {
            let img =
                image::imageops::resize(img, tile, tile, image::imageops::FilterType::Nearest);
            let map = maps.get(v);
            for (x, y, p) in img.enumerate_pixels() {
                let (gx, gy) = (
                    (x as usize * grid) / tile as usize,
                    (y as usize * grid) / tile as usize,
                );
                let a = map
                    .and_then(|m| m.get(gy * grid + gx))
                    .copied()
                    .unwrap_or(0.0)
                    / hi;
                let a = a.clamp(0.0, 1.0) * 0.75;
                let blend = |c: u8, t: f64| ((1.0 - a) * c as f64 * 0.7 + a * t) as u8;
                canvas.put_pixel(
                    label_w + v as u32 * tile + x,
                    r as u32 * tile + y,
                    image::Rgb([blend(p.0[0], 255.0), blend(p.0[1], 0.0), blend(p.0[2], 0.0)]),
                );
            }
        }
    }
    canvas.save(out).map_err(|e| err(e.to_string()))?;
    // Labels through plotters on the saved bitmap.
    let root = BitMapBackend::with_buffer(canvas.as_mut(), (width, height)).into_drawing_area();
    let font = ("sans-serif", 15).into_font();
    for (r, (label, _)) in rows.iter().enumerate() {
        root.draw(&Text::new(
            label.clone(),
            (6, r as i32 * tile as i32 + tile as i32 / 2 - 8),
            font.clone(),
        ))
        .map_err(|e| err(e.to_string()))?;
    }
    root.present().map_err(|e| err(e.to_string()))?;
    drop(root);
    canvas.save(out).map_err(|e| err(e.to_string()))
}
