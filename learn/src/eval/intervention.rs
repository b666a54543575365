//! [`Intervention`]: changes to a task's model input at evaluation time, with
//! no retraining (the paper's visual-input, identity and syntax
//! interventions). The task itself (formula, scene, initial state) and its
//! scoring never change: only what the model is shown does.
//!
//! | name | what the model sees |
//! |---|---|
//! | `dual` | the episode as stored (both views) |
//! | `custom-only`, `birds-eye-only` | Panda: the other view's image is all zeros |
//! | `map-only`, `targets-only` | AntMaze: the other raster is all zeros |
//! | `zero-images` | every image is all zeros |
//! | `id-swap` | graph only: the first two referenced object ids exchanged |
//! | `colour-perm` | views re-rendered with object colours permuted (graph unchanged) |
//! | `id-perm` | graph ids permuted by the same permutation (images unchanged) |
//! | `joint-perm` | both, consistently: a relabelled but equivalent scene |
//! | `branches-K` | `K` semantically redundant syntax branches added to the graph |
//!
//! Permutations are derangements of the scene's object ids drawn from
//! `(seed, record)`, so every seed and task has its own and reruns agree.
//! Graph interventions rebuild the episode's graph message; view masks act on
//! the image tensor; colour permutations need a [`ViewRenderer`].

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

use rand::SeedableRng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};
use vtla::episode::format::GraphMsg;
use vtla::episode::{Domain, Episode};
use vtla::palette::Palette;
use vtla::stl::TaskGraph;

/// An evaluation-time intervention.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
pub enum Intervention {
    /// No change.
    #[default]
    Dual,
    /// Keep only view `0` (Panda custom camera, AntMaze map).
    FirstViewOnly,
    /// Keep only view `1` (Panda bird's-eye camera, AntMaze targets).
    SecondViewOnly,
    /// All images zero.
    ZeroImages,
    /// Graph-only exchange of two object ids.
    IdSwap,
    /// Colours permuted in re-rendered views.
    ColourPerm,
    /// Graph ids permuted.
    IdPerm,
    /// Colours and graph ids permuted consistently.
    JointPerm,
    /// `K` redundant syntax branches.
    Branches(u32),
}

/// The names `FromStr` accepts, for messages.
pub const NAMES: &str = "dual, custom-only, birds-eye-only, map-only, targets-only, first-view-only, second-view-only, zero-images, id-swap, colour-perm, id-perm, joint-perm, branches-K";

impl FromStr for Intervention {
    type Err = String;
    fn from_str(s: &str) -> Result<Intervention, String> {
        Ok(match s {
            "dual" | "none" => Intervention::Dual,
            "first-view-only" | "custom-only" | "map-only" => Intervention::FirstViewOnly,
            "second-view-only" | "birds-eye-only" | "targets-only" => Intervention::SecondViewOnly,
            "zero-images" => Intervention::ZeroImages,
            "id-swap" => Intervention::IdSwap,
            "colour-perm" | "color-perm" => Intervention::ColourPerm,
            "id-perm" => Intervention::IdPerm,
            "joint-perm" => Intervention::JointPerm,
            other => match other.strip_prefix("branches-").map(str::parse::<u32>) {
                Some(Ok(k)) if k >= 1 => Intervention::Branches(k),
                _ => return Err(format!("unknown intervention {other:?} (one of: {NAMES})")),
            },
        })
    }
}

impl fmt::Display for Intervention {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Intervention::Dual => f.write_str("dual"),
            Intervention::FirstViewOnly => f.write_str("first-view-only"),
            Intervention::SecondViewOnly => f.write_str("second-view-only"),
            Intervention::ZeroImages => f.write_str("zero-images"),
            Intervention::IdSwap => f.write_str("id-swap"),
            Intervention::ColourPerm => f.write_str("colour-perm"),
            Intervention::IdPerm => f.write_str("id-perm"),
            Intervention::JointPerm => f.write_str("joint-perm"),
            Intervention::Branches(k) => write!(f, "branches-{k}"),
        }
    }
}

impl From<Intervention> for String {
    fn from(i: Intervention) -> String {
        i.to_string()
    }
}

impl TryFrom<String> for Intervention {
    type Error = String;
    fn try_from(s: String) -> Result<Intervention, String> {
        match s.as_str() {
            "first-view-only" => Ok(Intervention::FirstViewOnly),
            "second-view-only" => Ok(Intervention::SecondViewOnly),
            _ => s.parse(),
        }
    }
}

impl Intervention {
    /// Parses `s` for a run of `domain`, refusing the view names of the other
    /// domain (`map-only` / `targets-only` are AntMaze's, `custom-only` /
    /// `birds-eye-only` Panda's; `first-view-only` / `second-view-only` fit both).
    pub fn parse_for(s: &str, domain: Domain) -> Result<Intervention, String> {
        let iv = Intervention::try_from(s.to_owned())?;
        let owner = match s {
            "custom-only" | "birds-eye-only" => Some(Domain::Panda),
            "map-only" | "targets-only" => Some(Domain::Antmaze),
            _ => None,
        };
        match owner {
            Some(d) if d != domain => Err(format!(
                "--intervention {s} is a {d:?} view; on {domain:?} use {} (first view) or {} \
                 (second view)",
                Intervention::FirstViewOnly.label(domain),
                Intervention::SecondViewOnly.label(domain)
            )),
            _ => Ok(iv),
        }
    }

    /// The domain-specific name (`custom-only` vs `map-only`).
    pub fn label(self, domain: Domain) -> String {
        match (self, domain) {
            (Intervention::FirstViewOnly, Domain::Panda) => "custom-only".into(),
            (Intervention::FirstViewOnly, Domain::Antmaze) => "map-only".into(),
            (Intervention::SecondViewOnly, Domain::Panda) => "birds-eye-only".into(),
            (Intervention::SecondViewOnly, Domain::Antmaze) => "targets-only".into(),
            _ => self.to_string(),
        }
    }

    /// Views kept (1) or zeroed (0), for `views` views.
    pub fn view_mask(self, views: usize) -> Vec<f32> {
        (0..views)
            .map(|v| match self {
                Intervention::FirstViewOnly => (v == 0) as u8 as f32,
                Intervention::SecondViewOnly => (v == 1) as u8 as f32,
                Intervention::ZeroImages => 0.0,
                _ => 1.0,
            })
            .collect()
    }
}

/// Re-renders an episode's views with object ids relabelled (`relabel[k]` is
/// the id whose colour object `k` is drawn in), in the episode's view order,
/// as PNG bytes of the episode's size.
pub trait ViewRenderer {
    /// The re-rendered views of `ep` for `palette`.
    fn render(
        &mut self,
        ep: &Episode,
        palette: Palette,
        relabel: &BTreeMap<u32, u32>,
    ) -> Result<Vec<Vec<u8>>, String>;
}

/// Datagen's renderer: re-renders exactly as the episode writer did.
impl ViewRenderer for vtla_sim::render::EpisodeViews {
    fn render(
        &mut self,
        ep: &Episode,
        palette: Palette,
        relabel: &BTreeMap<u32, u32>,
    ) -> Result<Vec<Vec<u8>>, String> {
        self.render_png(ep, palette, relabel)
            .map_err(|e| e.to_string())
    }
}

/// A derangement of the scene's object ids drawn from `(seed, record)` (the
/// identity for a scene of one object).
pub fn permutation(ep: &Episode, seed: u64) -> BTreeMap<u32, u32> {
    let mut ids: Vec<u32> = ep.record.objects.iter().map(|o| o.id).collect();
    ids.sort_unstable();
    ids.dedup();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(crate::mix(seed, ep.index()));
    let mut image = ids.clone();
    if ids.len() > 1 {
        // Rejection sampling of a uniform derangement (expected e tries).
        loop {
            image.shuffle(&mut rng);
            if ids.iter().zip(&image).all(|(a, b)| a != b) {
                break;
            }
        }
    }
    ids.into_iter().zip(image).collect()
}

/// The pair `id-swap` exchanges: the first two distinct object ids the graph
/// references (node order), or the first referenced id and the smallest
/// other scene id; `None` when the scene has one object.
pub fn swap_pair(ep: &Episode) -> Option<(u32, u32)> {
    let mut refs: Vec<u32> = Vec::new();
    for &(_, id) in &ep.record.graph.object_nodes {
        if !refs.contains(&id) {
            refs.push(id);
        }
    }
    let first = *refs.first()?;
    let second = refs.get(1).copied().or_else(|| {
        let mut others: Vec<u32> = ep
            .record
            .objects
            .iter()
            .map(|o| o.id)
            .filter(|&id| id != first)
            .collect();
        others.sort_unstable();
        others.first().copied()
    })?;
    Some((first, second))
}

/// What applying an intervention did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Applied {
    /// Whether the input changed at all (e.g. `id-swap` on a one-object scene does not).
    pub changed: bool,
    /// Ids exchanged or permuted (`k -> pi(k)`), when any.
    pub relabel: BTreeMap<u32, u32>,
}

/// Why an intervention could not be applied.
#[derive(Debug, thiserror::Error)]
pub enum InterventionError {
    /// The graph could not be rebuilt.
    #[error("record {record}: {reason}")]
    Graph {
        /// Record.
        record: u64,
        /// What failed.
        reason: String,
    },
    /// Colour permutations need a renderer.
    #[error("intervention {0} re-renders the views and needs a renderer")]
    NoRenderer(Intervention),
    /// Re-rendering failed.
    #[error("record {record}: re-rendering failed: {reason}")]
    Render {
        /// Record.
        record: u64,
        /// What failed.
        reason: String,
    },
}

fn set_graph(ep: &mut Episode, g: &TaskGraph) {
    ep.record.graph = GraphMsg::from_graph(g);
}

/// Applies the graph and image parts of `iv` to `ep` in place (view masks are
/// applied to the image tensor by the caller, see [`Intervention::view_mask`]).
/// `palette` is the palette whose images the model reads.
pub fn apply<'r>(
    iv: Intervention,
    ep: &mut Episode,
    seed: u64,
    palette: Palette,
    renderer: Option<&mut (dyn ViewRenderer + 'r)>,
) -> Result<Applied, InterventionError> {
    let record = ep.index();
    let graph_err = |e: vtla::stl::StlError| InterventionError::Graph {
        record,
        reason: e.to_string(),
    };
    match iv {
        Intervention::Dual => Ok(Applied::default()),
        Intervention::FirstViewOnly | Intervention::SecondViewOnly | Intervention::ZeroImages => {
            Ok(Applied {
                changed: true,
                relabel: BTreeMap::new(),
            })
        }
        Intervention::IdSwap => {
            let Some((a, b)) = swap_pair(ep) else {
                return Ok(Applied::default());
            };
            let g = ep.graph().map_err(graph_err)?.swap_object_ids(a, b);
            set_graph(ep, &g);
            Ok(Applied {
                changed: true,
                relabel: BTreeMap::from([(a, b), (b, a)]),
            })
        }
        Intervention::Branches(k) => {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(crate::mix(seed, record));
            let f =
                vtla::stl::add_redundant_branches(&ep.record.formula_json, k as usize, &mut rng)
                    .map_err(graph_err)?;
            let g = TaskGraph::new(&f, &ep.record.aps).map_err(graph_err)?;
            set_graph(ep, &g);
            Ok(Applied {
                changed: true,
                relabel: BTreeMap::new(),
            })
        }
        Intervention::IdPerm | Intervention::ColourPerm | Intervention::JointPerm => {
            let pi = permutation(ep, seed);
            let changed = pi.iter().any(|(a, b)| a != b);
            if matches!(iv, Intervention::IdPerm | Intervention::JointPerm) {
                let g = ep
                    .graph()
                    .map_err(graph_err)?
                    .relabel_object_ids(|id| pi.get(&id).copied().unwrap_or(id));
                set_graph(ep, &g);
            }
            if matches!(iv, Intervention::ColourPerm | Intervention::JointPerm) && changed {
                let r = renderer.ok_or(InterventionError::NoRenderer(iv))?;
                let pngs = r
                    .render(ep, palette, &pi)
                    .map_err(|reason| InterventionError::Render { record, reason })?;
                let views: Vec<String> = ep.record.views.iter().map(|v| v.name.clone()).collect();
                for (view, png) in views.iter().zip(pngs) {
                    // A view without identity colours (the AntMaze map) stores "none".
                    let at = |p: &str| {
                        ep.images
                            .iter()
                            .position(|i| &i.view == view && i.palette == p)
                    };
                    let k = at(palette.name()).or_else(|| at("none")).ok_or_else(|| {
                        InterventionError::Render {
                            record,
                            reason: crate::data::view_image(ep, view, palette)
                                .err()
                                .unwrap_or_else(|| format!("view {view} has no {palette} image")),
                        }
                    })?;
                    ep.images[k].png = png;
                }
            }
            Ok(Applied {
                changed,
                relabel: pi,
            })
        }
    }
}

#[cfg(test)]
#[path = "intervention_tests.rs"]
mod tests;
