//! [`Palette`]: object identity -> colour.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::scene::{MAX_OBJECTS, ObjectRole, SceneObject};

/// An 8-bit sRGB-coded colour, written to images as is (no colour management).
pub type Rgb = [u8; 3];

/// The unique palette: colour of object `O<id>` in both domains.
pub const UNIQUE: [Rgb; MAX_OBJECTS] = [
    [230, 25, 75],
    [60, 180, 75],
    [0, 130, 200],
    [255, 225, 25],
    [240, 50, 230],
    [70, 240, 240],
    [64, 0, 255],
    [0, 255, 0],
    [255, 106, 0],
    [143, 64, 255],
    [149, 255, 0],
];

/// Legacy AntMaze colours, indexed by `id % 6` (equal to `UNIQUE[0..6]`).
pub const LEGACY_ANTMAZE: [Rgb; 6] = [
    UNIQUE[0], UNIQUE[1], UNIQUE[2], UNIQUE[3], UNIQUE[4], UNIQUE[5],
];

/// Legacy Panda colour of every target cube (green).
pub const LEGACY_PANDA_TARGET: Rgb = [40, 170, 60];

/// Legacy Panda colour of every obstacle sphere (red).
pub const LEGACY_PANDA_OBSTACLE: Rgb = [200, 40, 40];

/// Which identity-colour relation the renderer uses.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Palette {
    /// Colours by class (Panda) or `id mod 6` (AntMaze), as in the original studies.
    Legacy,
    /// One fixed colour per identity `O0..O10` in both domains (default).
    #[default]
    Unique,
}

impl Palette {
    /// Colour of a Panda object: legacy by role (targets, keys and doors take
    /// the target colour), unique by id.
    pub fn panda_colour(self, object: &SceneObject) -> Rgb {
        match self {
            Palette::Legacy => match object.role {
                ObjectRole::Obstacle => LEGACY_PANDA_OBSTACLE,
                ObjectRole::Target | ObjectRole::Key | ObjectRole::Door => LEGACY_PANDA_TARGET,
            },
            Palette::Unique => unique(object.id),
        }
    }

    /// Colour of AntMaze object `O<id>`.
    pub fn antmaze_colour(self, id: u32) -> Rgb {
        match self {
            Palette::Legacy => LEGACY_ANTMAZE[id as usize % LEGACY_ANTMAZE.len()],
            Palette::Unique => unique(id),
        }
    }

    /// Stable name (`legacy`, `unique`).
    pub fn name(self) -> &'static str {
        match self {
            Palette::Legacy => "legacy",
            Palette::Unique => "unique",
        }
    }
}

/// `UNIQUE[id]`; ids past `O10` (never produced by the samplers) wrap around.
fn unique(id: u32) -> Rgb {
    UNIQUE[id as usize % MAX_OBJECTS]
}

impl fmt::Display for Palette {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A palette name that is neither `legacy` nor `unique`.
#[derive(Debug, thiserror::Error)]
#[error("unknown palette {0:?} (expected \"legacy\" or \"unique\")")]
pub struct ParsePaletteError(String);

impl FromStr for Palette {
    type Err = ParsePaletteError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "legacy" => Ok(Palette::Legacy),
            "unique" => Ok(Palette::Unique),
            other => Err(ParsePaletteError(other.to_owned())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::palette::scene_colours;
    use crate::scene::Shape;

    /// Smallest residual of fitting `a` as a positive multiple of `b` (0..=1
    /// brightness), i.e. how far apart two colours stay under any shading.
    fn shade_residual(a: Rgb, b: Rgb) -> f64 {
        let a = a.map(f64::from);
        let b = b.map(f64::from);
        let bb: f64 = b.iter().map(|x| x * x).sum();
        let s = (a.iter().zip(&b).map(|(x, y)| x * y).sum::<f64>() / bb).clamp(0.0, 1.0);
        a.iter()
            .zip(&b)
            .map(|(x, y)| (x - s * y).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    #[test]
    fn unique_colours_stay_apart_under_shading() {
        let mut others: Vec<Rgb> = UNIQUE.to_vec();
        others.extend([
            scene_colours::TABLE,
            scene_colours::ROBOT,
            scene_colours::FLOOR,
        ]);
        for (i, &a) in UNIQUE.iter().enumerate() {
            for (j, &b) in others.iter().enumerate() {
                if i != j {
                    // Shading a by 0.5..1 must not make it look like b shaded.
                    for k in [0.5, 0.75, 1.0] {
                        let a_k = a.map(|x| (f64::from(x) * k).round() as u8);
                        assert!(shade_residual(a_k, b) > 30.0, "O{i} x {k} vs colour {j}");
                    }
                }
            }
        }
    }

    #[test]
    fn legacy_antmaze_is_unique_prefix_and_panda_is_by_role() {
        for id in 0..11u32 {
            assert_eq!(Palette::Legacy.antmaze_colour(id), UNIQUE[id as usize % 6]);
            assert_eq!(Palette::Unique.antmaze_colour(id), UNIQUE[id as usize]);
        }
        let mut o = SceneObject {
            id: 3,
            role: ObjectRole::Obstacle,
            shape: Shape::Sphere,
            centre: [0.0; 3],
            size: 0.1,
        };
        assert_eq!(Palette::Legacy.panda_colour(&o), LEGACY_PANDA_OBSTACLE);
        assert_eq!(Palette::Unique.panda_colour(&o), UNIQUE[3]);
        o.role = ObjectRole::Target;
        assert_eq!(Palette::Legacy.panda_colour(&o), LEGACY_PANDA_TARGET);
        assert_eq!("legacy".parse::<Palette>().unwrap(), Palette::Legacy);
        assert!("x".parse::<Palette>().is_err());
    }
}
