//! Geometry and identity of rendered images, checked against independently
//! computed closed-form pinhole projections (not the renderer's matrices).

use image::RgbImage;
use vtla::camera::{ImageProjection, PandaView, PinholeCamera, RasterFrame, TokenGrid};
use vtla::palette::{Palette, Rgb, UNIQUE};
use vtla::scene::{ObjectRole, SceneObject, Shape};
use vtla_sim::antmaze::Maze;
use vtla_sim::render::{DrawItem, MazeLayout, MazeRaster, Renderer, RendererConfig, TableScene};

const W: u32 = 128;
const H: u32 = 128;

/// Closed-form projection of the documented views, written out by hand:
/// pybullet yaw/pitch placement, look-at basis, `u = f X / Z + (W - 1) / 2`.
fn closed_form(view: PandaView, p: [f64; 3]) -> [f64; 2] {
    let f = 64.0 / (15f64.to_radians()).tan();
    match view {
        PandaView::BirdsEye => {
            // Eye (0.45, 0, 3.52) looking straight down; image right = +y,
            // image down = +x.
            let depth = 3.52 - p[2];
            [f * p[1] / depth + 63.5, f * (p[0] - 0.45) / depth + 63.5]
        }
        PandaView::Custom => {
            // Eye = (0.45, 0, 0.9) + 3.35 (cos 20, 0, sin 20), looking back at
            // the target: right = +y, forward = -(cos 20, 0, sin 20),
            // down = forward x right = (-sin 20, 0, cos 20) x ... written out:
            let (c, s) = (20f64.to_radians().cos(), 20f64.to_radians().sin());
            let eye = [0.45 + 3.35 * c, 0.0, 0.9 + 3.35 * s];
            let d = [p[0] - eye[0], p[1] - eye[1], p[2] - eye[2]];
            let z = -c * d[0] - s * d[2]; // along forward
            let x = d[1]; // along right (+y)
            let y = s * d[0] - c * d[2]; // along down = (sin 20, 0, -cos 20)
            [f * x / z + 63.5, f * y / z + 63.5]
        }
    }
}

fn renderer(sample_count: u32) -> Renderer {
    Renderer::new(RendererConfig {
        sample_count,
        ..Default::default()
    })
    .unwrap_or_else(|e| panic!("{e}"))
}

/// Intensity-weighted centroid of the pixels that differ from black.
fn centroid(img: &RgbImage) -> Option<[f64; 2]> {
    let (mut sw, mut su, mut sv) = (0.0, 0.0, 0.0);
    for (x, y, p) in img.enumerate_pixels() {
        let w = f64::from(p[0]) + f64::from(p[1]) + f64::from(p[2]);
        sw += w;
        su += w * f64::from(x);
        sv += w * f64::from(y);
    }
    (sw > 0.0).then(|| [su / sw, sv / sw])
}

#[test]
fn camera_model_matches_the_closed_form() {
    for view in PandaView::ALL {
        let cam = view.camera(W, H).unwrap();
        for p in [
            [0.45, 0.0, 0.62],
            [0.0, -0.75, 0.62],
            [0.9, 0.75, 0.62],
            [0.3, 0.4, 1.2],
        ] {
            let a = cam.project(p).unwrap();
            let b = closed_form(view, p);
            assert!(
                (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9,
                "{view:?} {p:?}"
            );
        }
    }
}

#[test]
fn rendered_marker_lands_on_its_projected_point() {
    let points = [
        [0.45, 0.0, 0.62],
        [0.1, -0.6, 0.62],
        [0.8, 0.6, 0.62],
        [0.3, 0.35, 1.1],
        [0.6, -0.3, 0.8],
    ];
    for samples in [1, 4] {
        let mut r = renderer(samples);
        for view in PandaView::ALL {
            let cam = view.camera(W, H).unwrap();
            for p in points {
                let marker = DrawItem::sphere(p, 0.02, [255, 255, 255]).unlit();
                let img = r.render(&cam, &[marker], [0, 0, 0]).unwrap();
                let c = centroid(&img).expect("marker visible");
                let e = closed_form(view, p);
                let err = ((c[0] - e[0]).powi(2) + (c[1] - e[1]).powi(2)).sqrt();
                // 1 sample: a disc of ~2 px radius sampled at pixel centres,
                // centroid error < 0.5 px; 4x MSAA: < 0.25 px.
                let tol = if samples == 1 { 0.5 } else { 0.25 };
                assert!(
                    err < tol,
                    "{view:?} {p:?} samples {samples}: centroid {c:?}, expected {e:?}"
                );
                // The pixel of the projected point is the marker's colour.
                let (col, row) = cam.pixel(p).unwrap();
                assert_eq!(img.get_pixel(col, row).0, [255, 255, 255]);
            }
        }
    }
}

/// Least-squares brightness fit of `px` as `s * colour`: the residual.
fn shade_residual(px: [u8; 3], colour: Rgb) -> f64 {
    let a = px.map(f64::from);
    let b = colour.map(f64::from);
    let s = (a.iter().zip(&b).map(|(x, y)| x * y).sum::<f64>()
        / b.iter().map(|y| y * y).sum::<f64>())
    .clamp(0.0, 1.0);
    a.iter()
        .zip(&b)
        .map(|(x, y)| (x - s * y).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The unique-palette colour closest to `px` under any shading.
fn nearest_identity(px: [u8; 3]) -> usize {
    let mut best = (f64::INFINITY, usize::MAX);
    for (i, &c) in UNIQUE.iter().enumerate() {
        let r = shade_residual(px, c);
        if r < best.0 {
            best = (r, i);
        }
    }
    best.1
}

fn eleven_objects() -> Vec<SceneObject> {
    // A staggered 3 x 4 grid over the table (one cell left empty), rows
    // 0.3 m apart so that no object hides another's centre in the oblique
    // view, alternating cubes and spheres; off token boundaries.
    let mut objects = Vec::new();
    for (k, (x, y)) in [(0.16, 0.0), (0.46, 0.13), (0.76, 0.0)]
        .iter()
        .flat_map(|&(x, dy)| [-0.39, -0.13, 0.13, 0.39].map(move |y| (x, y + dy)))
        .take(11)
        .enumerate()
    {
        let cube = k % 2 == 0;
        let size = if cube { 0.045 } else { 0.06 };
        objects.push(SceneObject {
            id: k as u32,
            role: if cube {
                ObjectRole::Target
            } else {
                ObjectRole::Obstacle
            },
            shape: if cube { Shape::Cube } else { Shape::Sphere },
            centre: [x, y, 0.62 + size],
            size,
        });
    }
    objects
}

#[test]
fn unique_palette_colours_appear_where_their_objects_project() {
    let mut r = renderer(4);
    let scene = TableScene {
        objects: eleven_objects(),
        palette: Palette::Unique,
        floor: true,
    };
    let items = scene.items();
    for view in PandaView::ALL {
        let cam = view.camera(W, H).unwrap();
        let img = r.render(&cam, &items, [255, 255, 255]).unwrap();
        for o in &scene.objects {
            let [u, v] = closed_form(view, o.centre);
            let (col, row) = ((u + 0.5).floor() as i64, (v + 0.5).floor() as i64);
            // The projected centre and its 4-neighbours show O<id>'s colour.
            for (dc, dr) in [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)] {
                let px = img.get_pixel((col + dc) as u32, (row + dr) as u32).0;
                assert_eq!(
                    nearest_identity(px),
                    o.id as usize,
                    "{view:?} O{} at ({col}+{dc}, {row}+{dr}): pixel {px:?}",
                    o.id
                );
                assert!(shade_residual(px, UNIQUE[o.id as usize]) < 12.0, "{px:?}");
            }
        }
    }
}

#[test]
fn legacy_palette_shows_class_not_identity() {
    let mut r = renderer(1);
    let scene = TableScene {
        objects: eleven_objects(),
        palette: Palette::Legacy,
        floor: false,
    };
    let cam = PandaView::BirdsEye.camera(W, H).unwrap();
    let img = r.render(&cam, &scene.items(), [255, 255, 255]).unwrap();
    for o in &scene.objects {
        let (col, row) = cam.pixel(o.centre).unwrap();
        let want = Palette::Legacy.panda_colour(o);
        assert!(
            shade_residual(img.get_pixel(col, row).0, want) < 12.0,
            "O{}",
            o.id
        );
    }
}

#[test]
fn antmaze_target_colours_sit_on_their_cells_and_tokens() {
    let grid = Maze::large();
    let raster = MazeRaster::new(grid.clone(), MazeLayout::default(), 64).unwrap();
    // Eleven discs on the first eleven free cells, row-major.
    let free: Vec<(usize, usize)> = (0..9)
        .flat_map(|r| (0..12).map(move |c| (r, c)))
        .filter(|&(r, c)| !grid.is_wall(r, c))
        .take(11)
        .collect();
    let objects: Vec<SceneObject> = free
        .iter()
        .enumerate()
        .map(|(id, &(row, col))| SceneObject {
            id: id as u32,
            role: ObjectRole::Target,
            shape: Shape::Disc,
            // docs/reference.md section 4: x = 4 (col + 0.5) - 24, y = 18 - 4 (row + 0.5).
            centre: [
                4.0 * (col as f64 + 0.5) - 24.0,
                18.0 - 4.0 * (row as f64 + 0.5),
                0.0,
            ],
            size: 1.0,
        })
        .collect();
    let frame = RasterFrame::antmaze(64, 64).unwrap();
    let grid16 = TokenGrid::square(16).unwrap();
    for palette in [Palette::Unique, Palette::Legacy] {
        let img = raster.targets(&objects, palette);
        let map = raster.map();
        for o in &objects {
            // Closed form: u = (x + 24) / 48 * 64 - 0.5, v = (18 - y) / 36 * 64 - 0.5.
            let u = (o.centre[0] + 24.0) / 48.0 * 64.0 - 0.5;
            let v = (18.0 - o.centre[1]) / 36.0 * 64.0 - 0.5;
            let (col, row) = ((u + 0.5).floor() as u32, (v + 0.5).floor() as u32);
            assert_eq!(
                img.get_pixel(col, row).0,
                palette.antmaze_colour(o.id),
                "O{}",
                o.id
            );
            assert_eq!(
                map.get_pixel(col, row).0,
                [0, 0, 0],
                "region on a free cell"
            );
            // Token index: 16 x 16 tokens of 4 x 4 pixels.
            let token = (row / 4) as usize * 16 + (col / 4) as usize;
            assert_eq!(frame.token_index(o.centre, grid16), Some(token));
            // A pixel 1.5 m away (outside the 1 m disc) is background.
            let far_col = ((o.centre[0] + 1.5 + 24.0) / 48.0 * 64.0).floor() as u32;
            assert_eq!(img.get_pixel(far_col, row).0, [0, 0, 0]);
        }
        // Exactly the drawn colours appear.
        let count = |c: Rgb| img.pixels().filter(|p| p.0 == c).count();
        if palette == Palette::Unique {
            for (i, &c) in UNIQUE.iter().enumerate() {
                assert!(count(c) >= 4, "O{i} covers {} pixels", count(c));
            }
        }
    }
}

#[test]
fn panda_token_indices_follow_the_projection() {
    let cam: PinholeCamera = PandaView::BirdsEye.camera(W, H).unwrap();
    for n in [4u32, 8, 16] {
        let grid = TokenGrid::square(n).unwrap();
        for o in eleven_objects() {
            let [u, v] = closed_form(PandaView::BirdsEye, o.centre);
            let cell = 128.0 / f64::from(n);
            let expect = ((v + 0.5) / cell).floor() as usize * n as usize
                + ((u + 0.5) / cell).floor() as usize;
            assert_eq!(cam.token_index(o.centre, grid), Some(expect));
        }
        let custom = PandaView::Custom.camera(W, H).unwrap();
        let views: [&dyn ImageProjection; 2] = [&custom, &cam];
        let idx = grid.view_major_indices(&views, [0.45, 0.0, 0.62]);
        assert_eq!(idx.len(), 2);
        assert!(idx[0] < grid.len() && idx[1] >= grid.len());
    }
}

#[test]
fn robot_is_drawn_at_its_reference_start_pose() {
    use vtla_sim::render::{PandaRenderConfig, PandaRenderer};
    // docs/reference.md section 3: at q0 with the base at (0, 0, 0.6), link8 (the
    // flange) is at (0.5391, 0, 1.0465); the base column stands at (0, 0, 0.6+).
    let mut r = PandaRenderer::new(PandaRenderConfig::default()).unwrap_or_else(|e| panic!("{e}"));
    let empty = TableScene {
        objects: Vec::new(),
        palette: Palette::Unique,
        floor: false,
    };
    let views = r.render(&empty).unwrap();
    let mut no_robot = PandaRenderer::new(PandaRenderConfig {
        robot: false,
        ..Default::default()
    })
    .unwrap_or_else(|e| panic!("{e}"));
    let bare = no_robot.render(&empty).unwrap();
    for (k, view) in PandaView::ALL.iter().enumerate() {
        for p in [[0.5391, 0.0, 1.0465], [0.0, 0.0, 0.9]] {
            let [u, v] = closed_form(*view, p);
            let (col, row) = ((u + 0.5).floor() as u32, (v + 0.5).floor() as u32);
            assert_ne!(
                views[k].get_pixel(col, row).0,
                bare[k].get_pixel(col, row).0,
                "{view:?}: robot not drawn at {p:?}"
            );
        }
        // Far from the arm the robot changes nothing.
        let [u, v] = closed_form(*view, [0.85, 0.7, 0.62]);
        let (col, row) = ((u + 0.5).floor() as u32, (v + 0.5).floor() as u32);
        assert_eq!(
            views[k].get_pixel(col, row).0,
            bare[k].get_pixel(col, row).0
        );
    }
}

#[test]
fn robot_mesh_visuals_are_drawn_in_their_material_colour() {
    use vtla::robot::{PackageMap, Pose, Robot};
    use vtla_sim::render::RobotDrawer;
    // A one-link robot whose visual is an OBJ cube of side 0.2 m, offset by
    // its visual origin to (0.3, 0.2, 0) in the link frame, coloured pure red
    // by its URDF material; the root sits at (0, 0, 0.62).
    let dir = std::env::temp_dir().join(format!("vtla-render-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut obj = String::new();
    for v in 0..8 {
        let c = |bit: i32| if v & bit != 0 { 0.1 } else { -0.1 };
        obj.push_str(&format!("v {} {} {}\n", c(1), c(2), c(4)));
    }
    // Faces (1-based), outward winding.
    for f in [
        "1 3 4 2", "5 6 8 7", "1 2 6 5", "3 7 8 4", "1 5 7 3", "2 4 8 6",
    ] {
        obj.push_str(&format!("f {f}\n"));
    }
    std::fs::write(dir.join("cube.obj"), obj).unwrap();
    let urdf = r#"<robot name="box_bot">
      <material name="red"><color rgba="1 0 0 1"/></material>
      <link name="base">
        <visual>
          <origin xyz="0.3 0.2 0" rpy="0 0 0"/>
          <geometry><mesh filename="cube.obj"/></geometry>
          <material name="red"/>
        </visual>
      </link>
    </robot>"#;
    let robot = Robot::from_urdf_str(urdf, &dir, &PackageMap::new()).unwrap();
    let chain = robot.chain();
    let mut r = renderer(1);
    let drawer = RobotDrawer::new(&mut r, &robot, chain, Pose::translation(0.0, 0.0, 0.62));
    assert!(drawer.part_count() >= 1);
    let items: Vec<DrawItem> = drawer
        .items(&[])
        .unwrap()
        .into_iter()
        .map(DrawItem::unlit)
        .collect();
    let cam = PandaView::BirdsEye.camera(W, H).unwrap();
    let img = r.render(&cam, &items, [0, 0, 0]).unwrap();
    let centre = [0.3, 0.2, 0.62];
    let [u, v] = closed_form(PandaView::BirdsEye, centre);
    assert_eq!(
        img.get_pixel((u + 0.5) as u32, (v + 0.5) as u32).0,
        [255, 0, 0]
    );
    // The top face (z = 0.72) spans 0.2 m: +-0.1 m around the centre in x and y.
    let [u_edge, _] = closed_form(PandaView::BirdsEye, [0.3, 0.35, 0.72]);
    assert_eq!(
        img.get_pixel((u_edge + 0.5) as u32, (v + 0.5) as u32).0,
        [0, 0, 0]
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
