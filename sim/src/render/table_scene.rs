//! [`TableScene`]: the table, the objects and the robot of one Panda record
//! as [`DrawItem`]s.

use vtla::palette::{Palette, scene_colours};
use vtla::scene::{SceneObject, Shape};

use super::{DrawItem, Geometry, draw::translation};

/// Table top height (m).
pub const TABLE_TOP_Z: f64 = vtla::robot::PANDA_TABLE_Z;
/// Table extent in x (m).
pub const TABLE_X: [f64; 2] = [0.0, 0.9];
/// Table extent in y (m).
pub const TABLE_Y: [f64; 2] = [-0.75, 0.75];
/// Table top thickness (m).
pub const TABLE_THICKNESS: f64 = 0.04;
/// Disc thickness when a `Shape::Disc` object is drawn in a Panda scene (m).
pub const DISC_THICKNESS: f64 = 0.004;

/// What a Panda view shows besides the robot.
#[derive(Clone, Debug, PartialEq)]
pub struct TableScene {
    /// Targets (cubes) and obstacles (spheres).
    pub objects: Vec<SceneObject>,
    /// Identity palette (default: unique).
    pub palette: Palette,
    /// Draw a floor plane at z = 0 (default: false; the background is white).
    pub floor: bool,
}

impl TableScene {
    /// A scene with the default palette and no floor.
    pub fn new(objects: Vec<SceneObject>) -> Self {
        Self {
            objects,
            palette: Palette::default(),
            floor: false,
        }
    }

    /// Draw items of the table (top and four legs), the optional floor and the
    /// objects. Objects come last, in the order given.
    pub fn items(&self) -> Vec<DrawItem> {
        let mut items = Vec::with_capacity(self.objects.len() + 6);
        if self.floor {
            items.push(DrawItem::cuboid(
                [0.45, 0.0, -0.01],
                [10.0, 10.0, 0.01],
                scene_colours::FLOOR,
            ));
        }
        let cx = (TABLE_X[0] + TABLE_X[1]) / 2.0;
        let cy = (TABLE_Y[0] + TABLE_Y[1]) / 2.0;
        let hx = (TABLE_X[1] - TABLE_X[0]) / 2.0;
        let hy = (TABLE_Y[1] - TABLE_Y[0]) / 2.0;
        items.push(DrawItem::cuboid(
            [cx, cy, TABLE_TOP_Z - TABLE_THICKNESS / 2.0],
            [hx, hy, TABLE_THICKNESS / 2.0],
            scene_colours::TABLE,
        ));
        let leg_h = (TABLE_TOP_Z - TABLE_THICKNESS) / 2.0;
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                items.push(DrawItem::cuboid(
                    [cx + sx * (hx - 0.05), cy + sy * (hy - 0.05), leg_h],
                    [0.025, 0.025, leg_h],
                    scene_colours::TABLE,
                ));
            }
        }
        for o in &self.objects {
            items.push(object_item(o, self.palette.panda_colour(o)));
        }
        items
    }
}

/// The draw item of one object in its colour.
pub fn object_item(o: &SceneObject, colour: vtla::palette::Rgb) -> DrawItem {
    match o.shape {
        Shape::Cube => DrawItem::cuboid(o.centre, [o.size; 3], colour),
        Shape::Sphere => DrawItem::sphere(o.centre, o.size, colour),
        Shape::Disc => DrawItem::new(
            Geometry::Cylinder {
                radius: o.size,
                length: DISC_THICKNESS,
            },
            translation(o.centre),
            colour,
        ),
    }
}
