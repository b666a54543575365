//! URDF import: the franka_ros Panda with meshes, package resolution, mesh
//! formats and scale, tolerated tags, and error messages for broken files.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use vtla::robot::{Geometry, JointKind, PackageMap, Robot, RobotError};

fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join("robot_urdf")
        .join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A binary STL of the unit cube [0,1]^3 (12 triangles).
fn write_cube_stl(path: &Path) {
    let v = |x: f32, y: f32, z: f32| stl_io::Vector::new([x, y, z]);
    let mut tris = Vec::new();
    let faces: [[[f32; 3]; 4]; 6] = [
        [[0., 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]],
        [[0., 0., 1.], [1., 0., 1.], [1., 1., 1.], [0., 1., 1.]],
        [[0., 0., 0.], [1., 0., 0.], [1., 0., 1.], [0., 0., 1.]],
        [[0., 1., 0.], [1., 1., 0.], [1., 1., 1.], [0., 1., 1.]],
        [[0., 0., 0.], [0., 1., 0.], [0., 1., 1.], [0., 0., 1.]],
        [[1., 0., 0.], [1., 1., 0.], [1., 1., 1.], [1., 0., 1.]],
    ];
    for f in faces {
        let p: Vec<_> = f.iter().map(|c| v(c[0], c[1], c[2])).collect();
        let n = stl_io::Normal::new([0.0, 0.0, 0.0]);
        tris.push(stl_io::Triangle {
            normal: n,
            vertices: [p[0], p[1], p[2]],
        });
        tris.push(stl_io::Triangle {
            normal: n,
            vertices: [p[0], p[2], p[3]],
        });
    }
    let mut f = std::fs::File::create(path).unwrap();
    stl_io::write_stl(&mut f, tris.iter()).unwrap();
}

#[test]
fn franka_ros_panda_loads_with_meshes() {
    let Some(erd) = super::shared::example_robot_data(Path::new(env!("CARGO_MANIFEST_DIR"))) else {
        return;
    };
    let urdf = erd.join("robots/panda_description/urdf/panda.urdf");
    let r =
        Robot::from_urdf_file(&urdf, &PackageMap::new().with("example-robot-data", &erd)).unwrap();
    assert_eq!(r.links[0].name, "panda_link0");
    assert_eq!(r.links.len(), 13); // link0..8, hand, hand_tcp, two fingers... and nothing else
    let j4 = &r.joints[r.joint_index("panda_joint4").unwrap()];
    assert_eq!(j4.kind, JointKind::Revolute);
    assert_eq!(
        (j4.limits.lower, j4.limits.upper, j4.limits.velocity),
        (-3.0718, -0.0698, 2.175)
    );
    let f2 = &r.joints[r.joint_index("panda_finger_joint2").unwrap()];
    let m = f2.mimic.unwrap();
    assert_eq!(r.joints[m.leader].name, "panda_finger_joint1");
    assert_eq!((m.multiplier, m.offset), (1.0, 0.0));
    // Every arm link has a Collada visual mesh (read, not replaced) and an STL collision mesh.
    for i in 0..8 {
        let l = &r.links[r.link_index(&format!("panda_link{i}")).unwrap()];
        let Geometry::Mesh(v) = &l.visuals[0].geometry else {
            panic!("{} visual is not a mesh", l.name)
        };
        assert!(
            v.source.extension().unwrap() == "dae",
            "{}",
            v.source.display()
        );
        assert!(v.parts.iter().map(|p| p.triangles.len()).sum::<usize>() > 100);
        let Geometry::Mesh(c) = &l.collisions[0].geometry else {
            panic!()
        };
        assert!(c.source.extension().unwrap() == "stl");
    }
    // The Collada files carry diffuse colours.
    let l1 = &r.links[r.link_index("panda_link1").unwrap()];
    let Geometry::Mesh(v) = &l1.visuals[0].geometry else {
        panic!()
    };
    assert!(v.parts.iter().any(|p| p.colour.is_some()));
    // Fingers: four collision boxes each (franka_ros' screw mount, sledge, finger, tip).
    let lf = &r.links[r.link_index("panda_leftfinger").unwrap()];
    assert_eq!(lf.collisions.len(), 4);
    let Geometry::Box { half_extents } = lf.collisions[0].geometry else {
        panic!()
    };
    assert!((half_extents[0] - 0.011).abs() < 1e-12);
    // The summary names every link and joint.
    let s = r.summary();
    for l in &r.links {
        assert!(s.contains(&l.name));
    }
}

const TWO_LINKS: &str = r#"<robot name="t">
  <material name="red"><color rgba="1 0 0 1"/></material>
  <link name="a"><visual><geometry><mesh filename="package://meshes/cube.stl" scale="0.1 0.2 0.3"/></geometry><material name="red"/></visual></link>
  <link name="b"><collision><geometry><capsule radius="0.1" length="0.5"/></geometry></collision></link>
  <joint name="j" type="continuous">
    <parent link="a"/><child link="b"/><axis xyz="0 0 2"/>
    <dynamics D="1" K="7000" damping="0.003"/>
    <safety_controller k_position="100.0" k_velocity="40.0" soft_lower_limit="-2" soft_upper_limit="2"/>
  </joint>
  <transmission name="tr"><type>transmission_interface/SimpleTransmission</type>
    <joint name="j"><hardwareInterface>EffortJointInterface</hardwareInterface></joint></transmission>
  <gazebo reference="a"><material>Gazebo/White</material></gazebo>
</robot>"#;

#[test]
fn pybullet_style_package_uri_resolves_next_to_urdf_and_scale_applies() {
    let d = scratch("pybullet");
    std::fs::create_dir_all(d.join("meshes")).unwrap();
    write_cube_stl(&d.join("meshes/cube.stl"));
    std::fs::create_dir_all(d.join("urdf")).unwrap();
    std::fs::write(d.join("urdf/t.urdf"), TWO_LINKS).unwrap();
    // The URDF lives in urdf/, the meshes in its parent's meshes/.
    let r = Robot::from_urdf_file(d.join("urdf/t.urdf"), &PackageMap::new()).unwrap();
    let Geometry::Mesh(m) = &r.links[0].visuals[0].geometry else {
        panic!()
    };
    let max = m.parts[0].vertices.iter().fold([0.0f64; 3], |a, v| {
        [a[0].max(v[0]), a[1].max(v[1]), a[2].max(v[2])]
    });
    assert!(
        (max[0] - 0.1).abs() < 1e-7 && (max[1] - 0.2).abs() < 1e-7 && (max[2] - 0.3).abs() < 1e-7,
        "{max:?}"
    );
    assert_eq!(m.parts[0].triangles.len(), 12);
    // Material by reference to the robot-level definition.
    assert_eq!(
        r.links[0].visuals[0].material.as_ref().unwrap().colour,
        Some([1.0, 0.0, 0.0, 1.0])
    );
    // Continuous joint: unlimited, axis normalised.
    let j = &r.joints[0];
    assert_eq!(j.kind, JointKind::Continuous);
    assert!(j.limits.lower.is_infinite() && j.limits.upper.is_infinite());
    assert!((j.axis.z - 1.0).abs() < 1e-15);
    assert!(
        matches!(r.links[1].collisions[0].geometry, Geometry::Capsule { radius, length } if radius == 0.1 && length == 0.5)
    );
}

#[test]
fn explicit_package_mapping_wins_and_obj_colours_are_read() {
    let d = scratch("mapping");
    std::fs::create_dir_all(d.join("pkgroot/m")).unwrap();
    std::fs::write(d.join("pkgroot/m/tri.mtl"), "newmtl green\nKd 0 1 0\n").unwrap();
    std::fs::write(
        d.join("pkgroot/m/tri.obj"),
        "mtllib tri.mtl\no t\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl green\nf 1 2 3\n",
    )
    .unwrap();
    let xml = r#"<robot name="t"><link name="a"><visual><geometry><mesh filename="package://mypkg/m/tri.obj"/></geometry></visual></link></robot>"#;
    let r = Robot::from_urdf_str(
        xml,
        &d,
        &PackageMap::new()
            .with_mapping(&format!("mypkg={}", d.join("pkgroot").display()))
            .unwrap(),
    )
    .unwrap();
    let Geometry::Mesh(m) = &r.links[0].visuals[0].geometry else {
        panic!()
    };
    assert_eq!(m.parts[0].triangles.len(), 1);
    assert_eq!(m.parts[0].colour, Some([0.0, 1.0, 0.0, 1.0]));
}

fn load_err(xml: &str) -> (RobotError, String) {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let d = scratch(&format!(
        "broken{}",
        N.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    let p = d.join("broken.urdf");
    std::fs::write(&p, xml).unwrap();
    let e = Robot::from_urdf_file(&p, &PackageMap::new()).unwrap_err();
    let s = e.to_string();
    assert!(s.contains("broken.urdf"), "error names the file: {s}");
    (e, s)
}

#[test]
fn missing_file_names_the_path() {
    let e = Robot::from_urdf_file("/nonexistent/dir/x.urdf", &PackageMap::new())
        .unwrap_err()
        .to_string();
    assert!(e.contains("x.urdf"), "{e}");
}

#[test]
fn unknown_parent_link_names_joint_and_link() {
    let (_, s) = load_err(
        r#"<robot name="t"><link name="a"/><link name="b"/>
        <joint name="j1" type="fixed"><parent link="nope"/><child link="b"/></joint></robot>"#,
    );
    assert!(s.contains("joint 'j1'") && s.contains("'nope'"), "{s}");
}

#[test]
fn cycle_is_reported_with_its_joint() {
    let (_, s) = load_err(
        r#"<robot name="t"><link name="a"/><link name="b"/><link name="c"/>
        <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
        <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint>
        <joint name="cb" type="fixed"><parent link="c"/><child link="b"/></joint></robot>"#,
    );
    assert!(s.contains("cycle") && s.contains("joint 'cb'"), "{s}");
    let (_, s) = load_err(
        r#"<robot name="t"><link name="a"/><link name="b"/>
        <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
        <joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#,
    );
    assert!(s.contains("cycle"), "{s}");
}

#[test]
fn missing_mesh_names_link_and_uri() {
    let (e, s) = load_err(
        r#"<robot name="t"><link name="base"><collision><geometry>
        <mesh filename="package://ghost/meshes/none.stl"/></geometry></collision></link></robot>"#,
    );
    assert!(matches!(e, RobotError::MeshNotFound { .. }));
    assert!(
        s.contains("link 'base'")
            && s.contains("collision")
            && s.contains("package://ghost/meshes/none.stl"),
        "{s}"
    );
}

#[test]
fn unsupported_joint_and_bad_mimic_are_errors() {
    let (_, s) = load_err(
        r#"<robot name="t"><link name="a"/><link name="b"/>
        <joint name="free" type="floating"><parent link="a"/><child link="b"/></joint></robot>"#,
    );
    assert!(s.contains("joint 'free'") && s.contains("Floating"), "{s}");
    let (_, s) = load_err(
        r#"<robot name="t"><link name="a"/><link name="b"/>
        <joint name="m" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/>
        <limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="ghost"/></joint></robot>"#,
    );
    assert!(s.contains("mimic 'm'") && s.contains("'ghost'"), "{s}");
}
