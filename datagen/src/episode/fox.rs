//! Small constructors of Foxglove well-known messages (poses, colours,
//! primitives, transforms) in the simulation clock.

use foxglove::messages::{
    Color, CubePrimitive, CylinderPrimitive, FrameTransform, LinePrimitive, Point3,
    Pose as FoxPose, Quaternion, SceneEntity, SpherePrimitive, TextPrimitive, Timestamp,
    TriangleListPrimitive, Vector3,
};
use vtla::robot::{Geometry, Pose, Visual};

/// Simulation time (ns) as a Foxglove timestamp.
pub fn stamp(ns: u64) -> Timestamp {
    Timestamp::new((ns / 1_000_000_000) as u32, (ns % 1_000_000_000) as u32)
}

/// RGB bytes + alpha as a Foxglove colour.
pub fn colour(rgb: [u8; 3], a: f64) -> Color {
    Color {
        r: f64::from(rgb[0]) / 255.0,
        g: f64::from(rgb[1]) / 255.0,
        b: f64::from(rgb[2]) / 255.0,
        a,
    }
}

/// A pose from a translation (identity rotation).
pub fn at(p: [f64; 3]) -> FoxPose {
    FoxPose {
        position: Some(Vector3 {
            x: p[0],
            y: p[1],
            z: p[2],
        }),
        orientation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }),
    }
}

/// A nalgebra pose as a Foxglove pose.
pub fn pose(p: &Pose) -> FoxPose {
    let q = p.rotation.quaternion();
    FoxPose {
        position: Some(Vector3 {
            x: p.translation.x,
            y: p.translation.y,
            z: p.translation.z,
        }),
        orientation: Some(Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        }),
    }
}

/// A transform `parent -> child` at `ns`.
pub fn transform(ns: u64, parent: &str, child: &str, p: &Pose) -> FrameTransform {
    let q = p.rotation.quaternion();
    FrameTransform {
        timestamp: Some(stamp(ns)),
        parent_frame_id: parent.to_owned(),
        child_frame_id: child.to_owned(),
        translation: Some(Vector3 {
            x: p.translation.x,
            y: p.translation.y,
            z: p.translation.z,
        }),
        rotation: Some(Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        }),
    }
}

/// An axis-aligned box of half extents `h` centred at `c`.
pub fn cube(c: [f64; 3], h: [f64; 3], col: Color) -> CubePrimitive {
    CubePrimitive {
        pose: Some(at(c)),
        size: Some(Vector3 {
            x: 2.0 * h[0],
            y: 2.0 * h[1],
            z: 2.0 * h[2],
        }),
        color: Some(col),
    }
}

/// A sphere of radius `r` at `c`.
pub fn sphere(pose: FoxPose, r: f64, col: Color) -> SpherePrimitive {
    let d = 2.0 * r;
    SpherePrimitive {
        pose: Some(pose),
        size: Some(Vector3 { x: d, y: d, z: d }),
        color: Some(col),
    }
}

/// A cylinder along the pose's z.
pub fn cylinder(pose: FoxPose, r: f64, length: f64, col: Color) -> CylinderPrimitive {
    CylinderPrimitive {
        pose: Some(pose),
        size: Some(Vector3 {
            x: 2.0 * r,
            y: 2.0 * r,
            z: length,
        }),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: Some(col),
    }
}

/// A billboard text label.
pub fn label(p: [f64; 3], text: &str, size: f64) -> TextPrimitive {
    TextPrimitive {
        pose: Some(at(p)),
        billboard: true,
        font_size: size,
        scale_invariant: true,
        color: Some(colour([0, 0, 0], 1.0)),
        text: text.to_owned(),
    }
}

/// A line strip through `points`.
pub fn line_strip(points: &[[f64; 3]], thickness: f64, col: Color) -> LinePrimitive {
    LinePrimitive {
        r#type: foxglove::messages::line_primitive::Type::LineStrip as i32,
        pose: Some(at([0.0; 3])),
        thickness,
        scale_invariant: false,
        points: points
            .iter()
            .map(|p| Point3 {
                x: p[0],
                y: p[1],
                z: p[2],
            })
            .collect(),
        color: Some(col),
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

/// An empty entity in `frame` with `id`.
pub fn entity(ns: u64, frame: &str, id: &str) -> SceneEntity {
    SceneEntity {
        timestamp: Some(stamp(ns)),
        frame_id: frame.to_owned(),
        id: id.to_owned(),
        lifetime: None,
        frame_locked: true,
        ..SceneEntity::default()
    }
}

/// Adds the primitives of one URDF visual (in its link frame) to `e`.
/// Capsules become a cylinder and two spheres; meshes a triangle list.
pub fn add_visual(e: &mut SceneEntity, v: &Visual, fallback: [f32; 4]) {
    let c = v.colour_of(None, fallback);
    let col = Color {
        r: f64::from(c[0]),
        g: f64::from(c[1]),
        b: f64::from(c[2]),
        a: f64::from(c[3]),
    };
    let o = &v.origin;
    match &v.geometry {
        Geometry::Box { half_extents: h } => e.cubes.push(CubePrimitive {
            pose: Some(pose(o)),
            size: Some(Vector3 {
                x: 2.0 * h[0],
                y: 2.0 * h[1],
                z: 2.0 * h[2],
            }),
            color: Some(col),
        }),
        Geometry::Cylinder { radius, length } => {
            e.cylinders.push(cylinder(pose(o), *radius, *length, col))
        }
        Geometry::Capsule { radius, length } => {
            e.cylinders.push(cylinder(pose(o), *radius, *length, col));
            for s in [-0.5, 0.5] {
                let end = o * Pose::translation(0.0, 0.0, s * length);
                e.spheres.push(sphere(pose(&end), *radius, col));
            }
        }
        Geometry::Sphere { radius } => e.spheres.push(sphere(pose(o), *radius, col)),
        Geometry::Mesh(m) => {
            for part in &m.parts {
                let pc = v.colour_of(Some(part), fallback);
                let mut t = TriangleListPrimitive {
                    pose: Some(pose(o)),
                    color: Some(Color {
                        r: f64::from(pc[0]),
                        g: f64::from(pc[1]),
                        b: f64::from(pc[2]),
                        a: f64::from(pc[3]),
                    }),
                    ..TriangleListPrimitive::default()
                };
                for tri in &part.triangles {
                    for &i in tri {
                        if let Some(p) = part.vertices.get(i as usize) {
                            t.points.push(Point3 {
                                x: p[0],
                                y: p[1],
                                z: p[2],
                            });
                        }
                    }
                }
                e.triangles.push(t);
            }
        }
        _ => {}
    }
}

/// Writes a record's `/vtla/record` message and its one-line `/vtla/task` log
/// (record, family, formula id and text) at `t0`.
pub fn write_record_header(
    w: &mut super::writer::EpisodeWriter,
    t0: u64,
    record: &vtla::episode::format::RecordMsg,
) -> super::error::Result<()> {
    use vtla::episode::format::{TOPIC_RECORD, TOPIC_TASK};
    w.json(TOPIC_RECORD, "record", t0, record)?;
    w.proto(
        TOPIC_TASK,
        "log",
        t0,
        &foxglove::messages::Log {
            timestamp: Some(stamp(t0)),
            level: foxglove::messages::log::Level::Info as i32,
            message: format!(
                "record {} | family {} ({}) | formula {} | {}",
                record.index, record.family, record.family_code, record.formula_id, record.formula
            ),
            name: "vtla".into(),
            file: String::new(),
            line: 0,
        },
    )
}

/// Writes the per-step exact robustness of `trace` under `formula` on
/// `/vtla/robustness`, one message per step from `t0` (nothing when the
/// trace does not fit the formula).
pub fn write_robustness(
    w: &mut super::writer::EpisodeWriter,
    t0: u64,
    index: u64,
    formula: &vtla::stl::Formula,
    columns: &std::collections::BTreeMap<String, Vec<f64>>,
) -> super::error::Result<()> {
    use vtla::episode::format::{RobustnessMsg, TOPIC_ROBUSTNESS};
    let m = vtla::stl::Monitor::<f64>::new(formula);
    let Ok(trace) = m.trace_from_columns(columns) else {
        return Ok(());
    };
    for msg in RobustnessMsg::trace(index, &m.robustness_trace(&trace)) {
        let ns = t0 + u64::from(msg.t) * super::STEP_NS;
        w.json(TOPIC_ROBUSTNESS, "robustness", ns, &msg)?;
    }
    Ok(())
}

/// A scene update that first deletes every entity (the previous record's) at
/// `ns`; the caller adds this record's entities.
pub fn clearing_update(ns: u64) -> foxglove::messages::SceneUpdate {
    use foxglove::messages::{SceneEntityDeletion, SceneUpdate, scene_entity_deletion::Type};
    SceneUpdate {
        deletions: vec![SceneEntityDeletion {
            timestamp: Some(stamp(ns)),
            r#type: Type::All as i32,
            id: String::new(),
        }],
        entities: Vec::new(),
    }
}

/// Writes each `(view, palette, png)` as a compressed image on its image
/// topic at `t0`, in the frame `frame_of(view)`.
pub fn write_images(
    w: &mut super::writer::EpisodeWriter,
    domain: vtla::episode::format::Domain,
    t0: u64,
    pngs: Vec<(String, String, Vec<u8>)>,
    frame_of: impl Fn(&str) -> String,
) -> super::error::Result<()> {
    for (view, palette, png) in pngs {
        w.proto(
            &vtla::episode::format::image_topic(domain, &view, &palette),
            "image",
            t0,
            &foxglove::messages::CompressedImage {
                timestamp: Some(stamp(t0)),
                frame_id: frame_of(&view),
                data: png.into(),
                format: "png".into(),
            },
        )?;
    }
    Ok(())
}
