//! Times `Monitor::robustness_batch` on traces read from a file (used by
//! `tools/bench-stl`, which compares the result with rtamt and stljax).
//!
//! ```text
//! cargo run --release --example bench_stl -- --formula TEXT --signals FILE.json \
//!     [--precision f64|f32] [--min-seconds S]
//! ```
//! FILE is the `vtla-eval robustness` signals format,
//! `{"traces": [{"<pred>": [h0, h1, ...], ...}, ...]}`.  After three warm-up
//! batches it repeats the batch until `--min-seconds` (default 2) have passed
//! (at least 10 times) and prints one JSON line with the median and minimum
//! seconds per batch, the thread count and a checksum of the robustness values.

use std::collections::BTreeMap;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use vtla::stl::{Formula, Monitor, Real, Trace};

struct Args {
    formula: String,
    signals: String,
    precision: String,
    min_seconds: f64,
}

fn parse_args() -> anyhow::Result<Args> {
    let mut a = Args {
        formula: String::new(),
        signals: String::new(),
        precision: "f64".into(),
        min_seconds: 2.0,
    };
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().with_context(|| format!("{flag} needs a value"));
        match flag.as_str() {
            "--formula" => a.formula = value()?,
            "--signals" => a.signals = value()?,
            "--precision" => a.precision = value()?,
            "--min-seconds" => a.min_seconds = value()?.parse().context("--min-seconds")?,
            other => bail!("unknown argument {other}"),
        }
    }
    if a.formula.is_empty() || a.signals.is_empty() {
        bail!(
            "usage: bench_stl --formula TEXT --signals FILE.json [--precision f64|f32] [--min-seconds S]"
        );
    }
    Ok(a)
}

fn bench<T: Real>(
    formula: &Formula,
    columns: &[BTreeMap<String, Vec<f64>>],
    args: &Args,
) -> anyhow::Result<String> {
    let m = Monitor::<T>::new(formula);
    let traces = columns
        .iter()
        .map(|c| {
            let c: BTreeMap<String, Vec<T>> = c
                .iter()
                .map(|(k, v)| (k.clone(), v.iter().map(|&x| T::of(x)).collect()))
                .collect();
            m.trace_from_columns(&c)
        })
        .collect::<Result<Vec<Trace<T>>, _>>()
        .context("building traces")?;
    for _ in 0..3 {
        std::hint::black_box(m.robustness_batch(std::hint::black_box(&traces)));
    }
    let mut times = Vec::new();
    let start = Instant::now();
    let mut checksum = 0.0;
    while times.len() < 10 || start.elapsed().as_secs_f64() < args.min_seconds {
        let t0 = Instant::now();
        let out = std::hint::black_box(m.robustness_batch(std::hint::black_box(&traces)));
        times.push(t0.elapsed().as_secs_f64());
        checksum = out
            .iter()
            .map(|v| v.to_f64().unwrap_or(f64::NAN))
            .filter(|v| v.is_finite())
            .sum::<f64>();
    }
    times.sort_by(f64::total_cmp);
    let steps = columns
        .first()
        .and_then(|c| c.values().next())
        .map_or(0, Vec::len);
    Ok(serde_json::json!({
        "engine": "vtla",
        "precision": args.precision,
        "traces": traces.len(),
        "steps": steps,
        "threads": rayon::current_num_threads(),
        "reps": times.len(),
        "median_s": times[times.len() / 2],
        "min_s": times[0],
        "checksum": checksum,
    })
    .to_string())
}

fn run() -> anyhow::Result<()> {
    let args = parse_args()?;
    let formula: Formula = args
        .formula
        .parse()
        .map_err(|e| anyhow::anyhow!("{e}"))
        .context("--formula")?;
    let text = std::fs::read_to_string(&args.signals)
        .with_context(|| format!("reading {}", args.signals))?;
    #[derive(serde::Deserialize)]
    struct File {
        traces: Vec<BTreeMap<String, Vec<f64>>>,
    }
    let file: File =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", args.signals))?;
    let line = match args.precision.as_str() {
        "f64" => bench::<f64>(&formula, &file.traces, &args)?,
        "f32" => bench::<f32>(&formula, &file.traces, &args)?,
        other => bail!("--precision must be f64 or f32, not {other}"),
    };
    println!("{line}");
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bench_stl: {e:#}");
            ExitCode::FAILURE
        }
    }
}
