//! [`EpisodeTensors`]: a dataset's episodes decoded once into dense tensors
//! (named for what it holds; it was `TensorCache`, the mechanism: it is
//! cached on disk, below).
//!
//! Built in parallel from [`vtla::episode::Dataset`] (each file opened once,
//! lock-free random access), then kept in memory and, when the dataset
//! directory is writable, saved beside it as
//! `DIR/cache/<key>.safetensors` (`key` = SHA-256 of `index.json` and the
//! [`CacheSpec`]) so later runs skip decoding.
//!
//! Per record (`R` rows): coordinate-free node features, oracle-state
//! features, adjacency, node mask, the object id of each object-referenced
//! predicate node, per object the view-major token set `R_k` of the model's
//! grid, and the images. Per demonstration (`M` rows): its record row, the
//! initial ego state and the raw trajectory in the domain's
//! [`TrajectoryLayout`] (Panda `[64, 14]` rows `[q_{t+1}, u_t]`, AntMaze
//! `[512, 10]` rows `[x_t, y_t, a_t]`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use tch::{Kind, Tensor};
use vtla::episode::{Dataset, Domain, Episode, Split};
use vtla::palette::Palette;

use super::TrajectoryLayout;
use crate::error::{LearnError, Result};
use crate::tensor_io;

/// What the cache holds (part of its key).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CacheSpec {
    /// Domain.
    pub domain: Domain,
    /// Token grid side.
    pub grid: i64,
    /// Image side.
    pub image_size: u32,
    /// Palette.
    pub palette: Palette,
    /// Object ids `0..max_objects`.
    pub max_objects: i64,
}

/// Cache layout version (part of the key).
const CACHE_VERSION: u32 = 1;

/// Decoded tensors of one dataset (CPU).
#[derive(Debug)]
pub struct EpisodeTensors {
    /// The spec it was built for.
    pub spec: CacheSpec,
    /// Record index per row.
    pub records: Vec<u64>,
    /// Formula id per row.
    pub formula_ids: Vec<String>,
    /// Split per row.
    pub splits: Vec<Split>,
    /// Family code per row.
    pub families: Vec<u32>,
    /// `[R, N, 7]` f32.
    pub features: Tensor,
    /// `[R, N, 8]` f32 (exact geometry; read only by the oracle model).
    pub oracle: Tensor,
    /// `[R, N, N]` f32, `[r, parent, child] = 1`.
    pub adjacency: Tensor,
    /// `[R, N]` f32.
    pub node_mask: Tensor,
    /// `[R, N]` i64: object id of object-referenced predicate nodes, -1 elsewhere.
    pub node_object: Tensor,
    /// `[R, W, L]` u8: 1 on object `k`'s view-major token indices.
    pub object_tokens: Tensor,
    /// `[R, C, 3, S, S]` u8.
    pub images: Tensor,
    /// `[M]` i64: record row of each demonstration.
    pub demo_record: Tensor,
    /// `[M, ego]` f32.
    pub ego: Tensor,
    /// `[M, T, D]` f32 (raw units).
    pub traj: Tensor,
}

/// One record decoded, before stacking.
struct Decoded {
    features: Vec<[f32; 7]>,
    oracle: Vec<[f32; 8]>,
    edges: Vec<[usize; 2]>,
    node_object: Vec<(usize, u32)>,
    tokens: Vec<(u32, Vec<usize>)>,
    images: Vec<u8>,
    views: usize,
    ego: Vec<Vec<f32>>,
    traj: Vec<Vec<f32>>,
    split: Split,
}

fn bad(dir: &Path, reason: String) -> LearnError {
    LearnError::Dataset {
        path: dir.to_owned(),
        reason,
    }
}

/// Per demonstration: the ego state and the flattened trajectory rows.
pub type DemoArrays = (Vec<Vec<f32>>, Vec<Vec<f32>>);

/// Trajectory rows and ego state of each demonstration of an episode.
pub fn demo_arrays(ep: &Episode, domain: Domain) -> vtla::episode::Result<DemoArrays> {
    let layout = TrajectoryLayout::of(domain);
    let mut ego = Vec::with_capacity(ep.demos.len());
    let mut traj = Vec::with_capacity(ep.demos.len());
    for d in &ep.demos {
        match domain {
            Domain::Panda => {
                let q = d.q()?;
                let u = d.u()?;
                ego.push(
                    q.first()
                        .map(|r| r.iter().map(|&v| v as f32).collect())
                        .unwrap_or_default(),
                );
                // Row t = [q_{t+1}, u_t].
                let mut t = Vec::with_capacity(layout.len());
                for (k, uk) in u.iter().enumerate() {
                    let qn = q.get(k + 1).unwrap_or(&q[q.len() - 1]);
                    t.extend(qn.iter().chain(uk.iter()).map(|&v| v as f32));
                }
                traj.push(t);
            }
            Domain::Antmaze => {
                let obs = d.observations()?;
                let a = d.actions()?;
                let xy = d
                    .arrays
                    .get("xy")
                    .and_then(|x| x.rows::<2>())
                    .ok_or_else(|| vtla::episode::EpisodeError::Array {
                        name: "xy".into(),
                        reason: "missing or not [_, 2]".into(),
                    })?;
                ego.push(
                    obs.first()
                        .map(|r| r.iter().map(|&v| v as f32).collect())
                        .unwrap_or_default(),
                );
                // Row t = [x_t, y_t, a_t].
                let mut t = Vec::with_capacity(layout.len());
                for (p, ak) in xy.iter().zip(&a) {
                    t.extend(p.iter().chain(ak.iter()).map(|&v| v as f32));
                }
                traj.push(t);
            }
        }
    }
    Ok((ego, traj))
}

/// The image of view `view` in `palette`; a view drawn without identity
/// colours (the AntMaze map) stores palette `none` and serves every palette.
/// A missing palette is an error naming the palettes the view has.
pub fn view_image<'e>(
    ep: &'e Episode,
    view: &str,
    palette: Palette,
) -> std::result::Result<&'e vtla::episode::EpisodeImage, String> {
    ep.image(view, palette.name())
        .or_else(|| ep.image(view, "none"))
        .ok_or_else(|| {
            let have: Vec<&str> = ep
                .images
                .iter()
                .filter(|i| i.view == view)
                .map(|i| i.palette.as_str())
                .collect();
            format!(
                "record {}: view {view} has no {palette} image (it has: {})",
                ep.index(),
                if have.is_empty() {
                    "none".to_owned()
                } else {
                    have.join(", ")
                }
            )
        })
}

/// The images of an episode's views in view order, `[C, 3, S, S]` u8 bytes.
pub fn view_images(
    ep: &Episode,
    palette: Palette,
    size: u32,
) -> std::result::Result<Vec<u8>, String> {
    let mut out = Vec::new();
    for v in &ep.record.views {
        let img = view_image(ep, &v.name, palette)?;
        let rgb = img.decode(ep.index()).map_err(|e| e.to_string())?;
        let rgb = if rgb.width() == size && rgb.height() == size {
            rgb
        } else {
            image::imageops::resize(&rgb, size, size, image::imageops::FilterType::Triangle)
        };
        let s = size as usize;
        let mut chw = vec![0u8; 3 * s * s];
        for (x, y, p) in rgb.enumerate_pixels() {
            for ch in 0..3 {
                chw[ch * s * s + y as usize * s + x as usize] = p.0[ch];
            }
        }
        out.extend(chw);
    }
    Ok(out)
}

impl EpisodeTensors {
    /// Where the cache of `spec` lives for the dataset in `dir`.
    pub fn path(dir: &Path, spec: &CacheSpec) -> Result<PathBuf> {
        let index = dir.join(vtla::episode::INDEX_FILE);
        let bytes = std::fs::read(&index).map_err(|source| LearnError::Io {
            path: index,
            source,
        })?;
        let mut h = Sha256::new();
        h.update(&bytes);
        h.update(format!(
            "{CACHE_VERSION}{}",
            serde_json::to_string(spec).unwrap_or_default()
        ));
        let key: String = h
            .finalize()
            .iter()
            .take(12)
            .map(|b| format!("{b:02x}"))
            .collect();
        Ok(dir.join("cache").join(format!("{key}.safetensors")))
    }

    /// Loads the cache of `dir` for `spec`, building (and saving, where the
    /// directory is writable) it first if needed. `progress` is called with
    /// (done, total) while decoding.
    pub fn open(
        dir: &Path,
        spec: &CacheSpec,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<EpisodeTensors> {
        let path = Self::path(dir, spec)?;
        if path.exists() {
            return Self::load(&path, spec.clone());
        }
        let cache = Self::build(dir, spec, progress)?;
        let saved = path
            .parent()
            .map(std::fs::create_dir_all)
            .transpose()
            .map_err(|source| LearnError::Io {
                path: path.clone(),
                source,
            })
            .and_then(|_| cache.save(&path));
        if let Err(e) = saved {
            tracing::warn!("dataset cache not saved ({e}); it stays in memory for this run");
        }
        Ok(cache)
    }

    /// Decodes every record of the dataset in `dir`.
    pub fn build(
        dir: &Path,
        spec: &CacheSpec,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<EpisodeTensors> {
        let ds = Dataset::open(dir)?;
        if ds.index().domain != spec.domain {
            return Err(bad(
                dir,
                format!("domain {:?}, expected {:?}", ds.index().domain, spec.domain),
            ));
        }
        if ds.is_empty() {
            return Err(bad(dir, "no record with a demonstration".into()));
        }
        let total = ds.len();
        let done = std::sync::atomic::AtomicUsize::new(0);
        let decoded: Vec<(Episode, Decoded)> = (0..total)
            .into_par_iter()
            .map(|k| {
                let ep = ds.get(k)?;
                let d = decode(&ep, spec).map_err(|r| bad(dir, r))?;
                progress(
                    done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                    total,
                );
                Ok((ep, d))
            })
            .collect::<Result<_>>()?;
        stack(dir, spec, decoded)
    }

    /// Decodes episodes already read (in their order).
    pub fn from_episodes(episodes: Vec<Episode>, spec: &CacheSpec) -> Result<EpisodeTensors> {
        let origin = Path::new("<episodes>");
        if episodes.is_empty() {
            return Err(bad(origin, "no episode".into()));
        }
        let decoded = episodes
            .into_par_iter()
            .map(|ep| {
                let d = decode(&ep, spec).map_err(|r| bad(origin, r))?;
                Ok((ep, d))
            })
            .collect::<Result<Vec<_>>>()?;
        stack(origin, spec, decoded)
    }

    fn save(&self, path: &Path) -> Result<()> {
        let mut t = BTreeMap::new();
        for (name, x) in [
            ("features", &self.features),
            ("oracle", &self.oracle),
            ("adjacency", &self.adjacency),
            ("node_mask", &self.node_mask),
            ("node_object", &self.node_object),
            ("object_tokens", &self.object_tokens),
            ("images", &self.images),
            ("demo_record", &self.demo_record),
            ("ego", &self.ego),
            ("traj", &self.traj),
        ] {
            t.insert(name.to_owned(), x.shallow_clone());
        }
        let mut m = BTreeMap::new();
        m.insert("spec".into(), json(&self.spec));
        m.insert("records".into(), json(&self.records));
        m.insert("formula_ids".into(), json(&self.formula_ids));
        m.insert("splits".into(), json(&self.splits));
        m.insert("families".into(), json(&self.families));
        tensor_io::write(path, &t, &m)
    }

    fn load(path: &Path, spec: CacheSpec) -> Result<EpisodeTensors> {
        let (mut t, m) = tensor_io::read(path)?;
        let ck = |reason: String| LearnError::Checkpoint {
            path: path.to_owned(),
            reason,
        };
        let mut take = |name: &str| {
            t.remove(name)
                .ok_or_else(|| ck(format!("missing tensor {name}")))
        };
        fn meta<T: serde::de::DeserializeOwned>(
            m: &BTreeMap<String, String>,
            key: &str,
        ) -> std::result::Result<T, String> {
            let v = m
                .get(key)
                .ok_or_else(|| format!("missing header field {key}"))?;
            serde_json::from_str(v).map_err(|e| format!("header field {key}: {e}"))
        }
        Ok(EpisodeTensors {
            spec,
            features: take("features")?,
            oracle: take("oracle")?,
            adjacency: take("adjacency")?,
            node_mask: take("node_mask")?,
            node_object: take("node_object")?,
            object_tokens: take("object_tokens")?,
            images: take("images")?,
            demo_record: take("demo_record")?,
            ego: take("ego")?,
            traj: take("traj")?,
            records: meta(&m, "records").map_err(ck)?,
            formula_ids: meta(&m, "formula_ids").map_err(ck)?,
            splits: meta(&m, "splits").map_err(ck)?,
            families: meta(&m, "families").map_err(ck)?,
        })
    }

    /// Record rows of a split.
    pub fn rows_of(&self, split: Split) -> Vec<i64> {
        (0..self.records.len() as i64)
            .filter(|&r| self.splits[r as usize] == split)
            .collect()
    }

    /// Demonstration rows whose record is in `split`.
    pub fn demos_of(&self, split: Split) -> Vec<i64> {
        let rec: Vec<i64> = Vec::<i64>::try_from(&self.demo_record).unwrap_or_default();
        rec.iter()
            .enumerate()
            .filter(|(_, r)| self.splits[**r as usize] == split)
            .map(|(m, _)| m as i64)
            .collect()
    }

    /// Row of record index `record`.
    pub fn row_of(&self, record: u64) -> Option<i64> {
        self.records.binary_search(&record).ok().map(|r| r as i64)
    }

    /// Number of visual tokens `L` per record.
    pub fn tokens(&self) -> i64 {
        self.object_tokens.size()[2]
    }
}

/// JSON text of a cache header field.
fn json<T: Serialize>(v: &T) -> String {
    serde_json::to_string(v).unwrap_or_default()
}

fn decode(ep: &Episode, spec: &CacheSpec) -> std::result::Result<Decoded, String> {
    let g = &ep.record.graph;
    let oracle = ep
        .graph()
        .map_err(|e| format!("record {}: {e}", ep.index()))?
        .oracle_features();
    let tokens = ep
        .record
        .tokens
        .iter()
        .filter(|t| t.grid as i64 == spec.grid)
        .map(|t| (t.id, t.view_major.clone()))
        .collect();
    if let Some(&(_, id)) = g
        .object_nodes
        .iter()
        .find(|(_, id)| *id as i64 >= spec.max_objects)
    {
        return Err(format!(
            "record {}: object id {id} >= max_objects {}",
            ep.index(),
            spec.max_objects
        ));
    }
    let (ego, traj) =
        demo_arrays(ep, spec.domain).map_err(|e| format!("record {}: {e}", ep.index()))?;
    let split = ep
        .record
        .split
        .parse()
        .map_err(|e| format!("record {}: {e}", ep.index()))?;
    Ok(Decoded {
        features: g.features.clone(),
        oracle,
        edges: g.edges.clone(),
        node_object: g.object_nodes.clone(),
        tokens,
        images: view_images(ep, spec.palette, spec.image_size)?,
        views: ep.record.views.len(),
        ego,
        traj,
        split,
    })
}

fn stack(dir: &Path, spec: &CacheSpec, decoded: Vec<(Episode, Decoded)>) -> Result<EpisodeTensors> {
    let r = decoded.len();
    let n = decoded
        .iter()
        .map(|(_, d)| d.features.len())
        .max()
        .unwrap_or(1)
        .max(1);
    let views = decoded[0].1.views;
    if let Some((ep, _)) = decoded.iter().find(|(_, d)| d.views != views) {
        return Err(bad(
            dir,
            format!("record {} has a different number of views", ep.index()),
        ));
    }
    let g = spec.grid as usize;
    let l = views * g * g;
    let w = spec.max_objects as usize;
    let s = spec.image_size as usize;
    let mut features = vec![0f32; r * n * 7];
    let mut oracle = vec![0f32; r * n * 8];
    let mut adjacency = vec![0f32; r * n * n];
    let mut node_mask = vec![0f32; r * n];
    let mut node_object = vec![-1i64; r * n];
    let mut object_tokens = vec![0u8; r * w * l];
    let mut images = Vec::with_capacity(r * views * 3 * s * s);
    let (mut demo_record, mut ego, mut traj) = (Vec::new(), Vec::new(), Vec::new());
    let (mut records, mut formula_ids, mut splits, mut families) = (vec![], vec![], vec![], vec![]);
    for (row, (ep, d)) in decoded.into_iter().enumerate() {
        for (i, f) in d.features.iter().enumerate() {
            features[(row * n + i) * 7..][..7].copy_from_slice(f);
            node_mask[row * n + i] = 1.0;
        }
        for (i, f) in d.oracle.iter().enumerate().take(n) {
            oracle[(row * n + i) * 8..][..8].copy_from_slice(f);
        }
        for &[child, parent] in &d.edges {
            if child < n && parent < n {
                adjacency[(row * n + parent) * n + child] = 1.0;
            }
        }
        for &(node, id) in &d.node_object {
            if node < n {
                node_object[row * n + node] = id as i64;
            }
        }
        for (id, idx) in &d.tokens {
            for &j in idx {
                if (*id as usize) < w && j < l {
                    object_tokens[(row * w + *id as usize) * l + j] = 1;
                }
            }
        }
        images.extend_from_slice(&d.images);
        for (e, t) in d.ego.into_iter().zip(d.traj) {
            demo_record.push(row as i64);
            ego.extend(e);
            traj.extend(t);
        }
        records.push(ep.index());
        formula_ids.push(ep.record.formula_id.clone());
        splits.push(d.split);
        families.push(ep.record.family_code);
    }
    let m = demo_record.len() as i64;
    let (r64, n64) = (r as i64, n as i64);
    let (t, dd, e) = TrajectoryLayout::of(spec.domain).shape();
    let f32s = |v: &[f32], shape: &[i64]| Tensor::from_slice(v).reshape(shape);
    if traj.len() as i64 != m * t * dd || ego.len() as i64 != m * e {
        return Err(bad(
            dir,
            format!("demonstration arrays do not have the domain's shape [{t}, {dd}] / [{e}]"),
        ));
    }
    Ok(EpisodeTensors {
        spec: spec.clone(),
        records,
        formula_ids,
        splits,
        families,
        features: f32s(&features, &[r64, n64, 7]),
        oracle: f32s(&oracle, &[r64, n64, 8]),
        adjacency: f32s(&adjacency, &[r64, n64, n64]),
        node_mask: f32s(&node_mask, &[r64, n64]),
        node_object: Tensor::from_slice(&node_object).reshape([r64, n64]),
        object_tokens: Tensor::from_slice(&object_tokens).reshape([r64, w as i64, l as i64]),
        images: Tensor::from_slice(&images).reshape([r64, views as i64, 3, s as i64, s as i64]),
        demo_record: Tensor::from_slice(&demo_record),
        ego: f32s(&ego, &[m, e]),
        traj: f32s(&traj, &[m, t, dd]).to_kind(Kind::Float),
    })
}
