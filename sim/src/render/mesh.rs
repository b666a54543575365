//! [`TriMesh`]: an indexed triangle mesh, and the unit primitives the
//! renderer scales into boxes, spheres, cylinders and discs.

/// An indexed triangle mesh in a local frame: per-vertex positions and unit
/// normals (metres, `f32`), counter-clockwise triangles seen from outside.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions.
    pub positions: Vec<[f32; 3]>,
    /// Vertex normals (unit length; the shader renormalises after transforms).
    pub normals: Vec<[f32; 3]>,
    /// Triangle vertex indices, three per triangle.
    pub indices: Vec<u32>,
}

/// Sphere tessellation: latitude bands (default: 12).
pub const SPHERE_STACKS: u32 = 12;
/// Sphere and cylinder tessellation: longitude segments (default: 20).
pub const SEGMENTS: u32 = 20;
/// Coarse sphere tessellation: latitude bands (default: 6).
pub const COARSE_SPHERE_STACKS: u32 = 6;
/// Coarse sphere and cylinder tessellation: longitude segments (default: 10).
pub const COARSE_SEGMENTS: u32 = 10;

impl TriMesh {
    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Appends a vertex and returns its index.
    fn push(&mut self, p: [f32; 3], n: [f32; 3]) -> u32 {
        let i = self.positions.len() as u32;
        self.positions.push(p);
        self.normals.push(n);
        i
    }

    /// A triangle soup with flat normals, e.g. from a loaded mesh file:
    /// `triangles` lists vertex positions, three per triangle.
    pub fn from_triangles(triangles: &[[[f32; 3]; 3]]) -> Self {
        let mut m = Self::default();
        for t in triangles {
            let e1 = sub(t[1], t[0]);
            let e2 = sub(t[2], t[0]);
            let n = normalize(cross(e1, e2));
            for &p in t {
                let i = m.push(p, n);
                m.indices.push(i);
            }
        }
        m
    }

    /// The cube `[-1, 1]^3` with flat faces (24 vertices, 12 triangles);
    /// scaled by half-sizes it draws any box.
    pub fn unit_cube() -> Self {
        let mut m = Self::default();
        // For each axis and sign: the face normal and two in-face axes (u, v)
        // with u x v = n, so (0,0) (1,0) (1,1) (0,1) is counter-clockwise.
        for axis in 0..3 {
            for sign in [1.0f32, -1.0] {
                let mut n = [0.0; 3];
                n[axis] = sign;
                let mut u = [0.0; 3];
                u[(axis + 1) % 3] = 1.0;
                let mut v = [0.0; 3];
                v[(axis + 2) % 3] = sign;
                let base = m.positions.len() as u32;
                for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    let p = [
                        n[0] + a * u[0] + b * v[0],
                        n[1] + a * u[1] + b * v[1],
                        n[2] + a * u[2] + b * v[2],
                    ];
                    m.push(p, n);
                }
                m.indices
                    .extend([base, base + 1, base + 2, base, base + 2, base + 3]);
            }
        }
        m
    }

    /// The unit sphere (radius 1) as a UV sphere of `stacks` bands and
    /// `segments` slices.
    pub fn unit_sphere(stacks: u32, segments: u32) -> Self {
        let mut m = Self::default();
        let (stacks, segments) = (stacks.max(2), segments.max(3));
        for i in 0..=stacks {
            let theta = std::f32::consts::PI * i as f32 / stacks as f32;
            for j in 0..=segments {
                let phi = std::f32::consts::TAU * j as f32 / segments as f32;
                let p = [
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                ];
                m.push(p, p);
            }
        }
        let row = segments + 1;
        for i in 0..stacks {
            for j in 0..segments {
                let a = i * row + j;
                let b = a + row;
                // a (north) -> b (south) -> b+1 -> a+1 is counter-clockwise from outside.
                if i != 0 {
                    m.indices.extend([a, b, a + 1]);
                }
                if i != stacks - 1 {
                    m.indices.extend([a + 1, b, b + 1]);
                }
            }
        }
        m
    }

    /// The closed cylinder of radius 1 along `z`, `z` in `[-0.5, 0.5]`
    /// (length 1), with flat caps; scaled by `(r, r, length)` it draws any
    /// cylinder, and with a small length a disc.
    pub fn unit_cylinder(segments: u32) -> Self {
        let mut m = Self::default();
        let segments = segments.max(3);
        let ring = |j: u32| {
            let phi = std::f32::consts::TAU * j as f32 / segments as f32;
            (phi.cos(), phi.sin())
        };
        // Side.
        let base = m.positions.len() as u32;
        for j in 0..=segments {
            let (c, s) = ring(j);
            m.push([c, s, -0.5], [c, s, 0.0]);
            m.push([c, s, 0.5], [c, s, 0.0]);
        }
        for j in 0..segments {
            let a = base + 2 * j;
            m.indices.extend([a, a + 2, a + 1, a + 1, a + 2, a + 3]);
        }
        // Caps.
        for (z, nz) in [(0.5f32, 1.0f32), (-0.5, -1.0)] {
            let centre = m.push([0.0, 0.0, z], [0.0, 0.0, nz]);
            let first = m.positions.len() as u32;
            for j in 0..segments {
                let (c, s) = ring(j);
                m.push([c, s, z], [0.0, 0.0, nz]);
            }
            for j in 0..segments {
                let a = first + j;
                let b = first + (j + 1) % segments;
                if nz > 0.0 {
                    m.indices.extend([centre, a, b]);
                } else {
                    m.indices.extend([centre, b, a]);
                }
            }
        }
        m
    }
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn normalize(a: [f32; 3]) -> [f32; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    if n > 0.0 {
        [a[0] / n, a[1] / n, a[2] / n]
    } else {
        [0.0, 0.0, 1.0]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every triangle's geometric normal points away from the origin (outward)
    /// and agrees with its vertex normals.
    fn assert_outward(m: &TriMesh) {
        for t in m.indices.chunks(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| m.positions[i as usize]);
            let n = cross(sub(b, a), sub(c, a));
            let centroid = [
                (a[0] + b[0] + c[0]) / 3.0,
                (a[1] + b[1] + c[1]) / 3.0,
                (a[2] + b[2] + c[2]) / 3.0,
            ];
            let dot = n[0] * centroid[0] + n[1] * centroid[1] + n[2] * centroid[2];
            assert!(dot > 0.0, "inward triangle {t:?}");
            let vn = m.normals[t[0] as usize];
            assert!(n[0] * vn[0] + n[1] * vn[1] + n[2] * vn[2] > 0.0);
        }
    }

    #[test]
    fn primitives_are_closed_and_outward() {
        let cube = TriMesh::unit_cube();
        assert_eq!(cube.triangle_count(), 12);
        assert_outward(&cube);
        let sphere = TriMesh::unit_sphere(SPHERE_STACKS, SEGMENTS);
        assert_eq!(
            sphere.triangle_count() as u32,
            2 * SEGMENTS * (SPHERE_STACKS - 1)
        );
        assert_outward(&sphere);
        let cyl = TriMesh::unit_cylinder(SEGMENTS);
        assert_eq!(cyl.triangle_count() as u32, 4 * SEGMENTS);
        assert_outward(&cyl);
        for p in &cube.positions {
            assert!(p.iter().all(|x| x.abs() == 1.0));
        }
    }
}
