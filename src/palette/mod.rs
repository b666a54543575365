//! Identity palettes and scene colours: the one place where every colour the
//! renderer draws is defined.
//!
//! Principal type: [`Palette`] (`legacy` or `unique`), which maps an object to
//! its colour in either domain. [`scene_colours`] holds the colours of
//! everything that is not an identified object (table, robot, floor, maze).
//!
//! | palette | Panda | AntMaze |
//! |---|---|---|
//! | `legacy` | [`LEGACY_PANDA_TARGET`] for every target, [`LEGACY_PANDA_OBSTACLE`] for every obstacle | [`LEGACY_ANTMAZE`]`[id % 6]` |
//! | `unique` | [`UNIQUE`]`[id]` | [`UNIQUE`]`[id]` |
//!
//! [`UNIQUE`] is one fixed 11-colour table for `O0..O10`, shared by both
//! domains; its first six entries *are* [`LEGACY_ANTMAZE`] (the paper's
//! requirement that O0..O5 keep their legacy AntMaze colours). The RGB values
//! are this project's choice (the paper does not list them). O0..O5 are six
//! of Sasha Trubetskoy's "20 simple, distinct colours"; O6..O10 were picked
//! greedily from saturated HSV colours to maximise the smallest
//! shading-invariant difference (the residual of fitting one colour, dimmed to
//! 50..100%, as a multiple of another) to all earlier colours and to the table,
//! robot and floor colours. Every pair differs by more than 30 under that
//! measure (tested in `colours.rs`), so Lambert shading cannot turn one
//! identity into another.
//!
//! | id | name | RGB |
//! |---|---|---|
//! | O0 | red | (230, 25, 75) |
//! | O1 | green | (60, 180, 75) |
//! | O2 | blue | (0, 130, 200) |
//! | O3 | yellow | (255, 225, 25) |
//! | O4 | magenta | (240, 50, 230) |
//! | O5 | cyan | (70, 240, 240) |
//! | O6 | violet | (64, 0, 255) |
//! | O7 | bright green | (0, 255, 0) |
//! | O8 | orange | (255, 106, 0) |
//! | O9 | purple | (143, 64, 255) |
//! | O10 | chartreuse | (149, 255, 0) |
//!
//! ```
//! use vtla::palette::{Palette, UNIQUE};
//! assert_eq!(Palette::Unique.antmaze_colour(7), UNIQUE[7]);
//! assert_eq!(Palette::Legacy.antmaze_colour(7), UNIQUE[1]); // 7 mod 6
//! ```

mod colours;
pub mod scene_colours;

pub use colours::{
    LEGACY_ANTMAZE, LEGACY_PANDA_OBSTACLE, LEGACY_PANDA_TARGET, Palette, ParsePaletteError, Rgb,
    UNIQUE,
};
