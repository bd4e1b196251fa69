//! Quad subdivision for coarse-to-fine optimisation (Catmull–Clark rules).

use super::InitError;
use crate::math::{Real, Vec3};
use crate::mesh::{Grid, PolyMesh};
use std::collections::HashMap;

/// One Catmull–Clark step on a quad mesh: every quad becomes four. Interior points use the
/// standard rules, boundary edges and vertices the cubic B-spline curve rule (so boundaries
/// stay smooth curves), and corners (boundary vertices of a single face) stay fixed. A
/// [`Grid`] is kept with twice the rows and columns in the same row-major convention.
pub fn subdivide(mesh: &PolyMesh) -> Result<PolyMesh, InitError> {
    if let Some((face, f)) = mesh.faces.iter().enumerate().find(|(_, f)| f.len() != 4) {
        return Err(InitError::NotQuad { face, n: f.len() });
    }
    mesh.validate()?;
    let nv = mesh.vertices.len();
    let key = |a: usize, b: usize| (a.min(b), a.max(b));
    let face_pts: Vec<Vec3> = mesh
        .faces
        .iter()
        .map(|f| f.iter().map(|&i| mesh.vertices[i]).sum::<Vec3>() / 4.0)
        .collect();
    let mut edge_faces: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    for (fi, f) in mesh.faces.iter().enumerate() {
        for k in 0..4 {
            edge_faces
                .entry(key(f[k], f[(k + 1) % 4]))
                .or_default()
                .push(fi);
        }
    }
    let edge_pt = |e: (usize, usize)| -> Vec3 {
        let (a, b) = (mesh.vertices[e.0], mesh.vertices[e.1]);
        match edge_faces[&e].as_slice() {
            [f1, f2] => (a + b + face_pts[*f1] + face_pts[*f2]) / 4.0,
            _ => (a + b) / 2.0,
        }
    };
    // Per vertex: incident faces, neighbours, boundary neighbours.
    let mut v_faces: Vec<Vec<usize>> = vec![Vec::new(); nv];
    let mut v_nbrs: Vec<Vec<usize>> = vec![Vec::new(); nv];
    let mut v_bnd: Vec<Vec<usize>> = vec![Vec::new(); nv];
    for (fi, f) in mesh.faces.iter().enumerate() {
        for &v in f {
            v_faces[v].push(fi);
        }
    }
    let mut edges: Vec<(usize, usize)> = edge_faces.keys().copied().collect();
    edges.sort_unstable();
    for &(a, b) in &edges {
        v_nbrs[a].push(b);
        v_nbrs[b].push(a);
        if edge_faces[&(a, b)].len() == 1 {
            v_bnd[a].push(b);
            v_bnd[b].push(a);
        }
    }
    let vertex_pt = |v: usize| -> Vec3 {
        let p = mesh.vertices[v];
        if v_faces[v].len() <= 1 || (!v_bnd[v].is_empty() && v_bnd[v].len() != 2) {
            return p; // corner, isolated or non-manifold boundary vertex: fixed
        }
        if v_bnd[v].len() == 2 {
            let (a, b) = (mesh.vertices[v_bnd[v][0]], mesh.vertices[v_bnd[v][1]]);
            return (a + 6.0 * p + b) / 8.0;
        }
        let n = v_nbrs[v].len() as Real;
        let q = v_faces[v].iter().map(|&f| face_pts[f]).sum::<Vec3>() / v_faces[v].len() as Real;
        let r = v_nbrs[v]
            .iter()
            .map(|&u| (p + mesh.vertices[u]) / 2.0)
            .sum::<Vec3>()
            / n;
        (q + 2.0 * r + (n - 3.0) * p) / n
    };

    if let Some(Grid { rows, cols }) = mesh
        .grid
        .filter(|g| g.rows * g.cols == mesh.faces.len() && (g.rows + 1) * (g.cols + 1) == nv)
    {
        // Regular grid: write the refined grid directly in row-major order.
        let old = |r: usize, c: usize| r * (cols + 1) + c;
        let (nr, nc) = (2 * rows, 2 * cols);
        let mut vertices = Vec::with_capacity((nr + 1) * (nc + 1));
        for r in 0..=nr {
            for c in 0..=nc {
                vertices.push(match (r % 2, c % 2) {
                    (0, 0) => vertex_pt(old(r / 2, c / 2)),
                    (0, _) => edge_pt(key(old(r / 2, c / 2), old(r / 2, c / 2 + 1))),
                    (_, 0) => edge_pt(key(old(r / 2, c / 2), old(r / 2 + 1, c / 2))),
                    _ => face_pts[(r / 2) * cols + c / 2],
                });
            }
        }
        return Ok(PolyMesh {
            vertices,
            faces: super::init::grid_faces(nr, nc),
            grid: Some(Grid { rows: nr, cols: nc }),
        });
    }

    let mut vertices: Vec<Vec3> = (0..nv).map(vertex_pt).collect();
    let mut edge_idx: HashMap<(usize, usize), usize> = HashMap::with_capacity(edges.len());
    for &e in &edges {
        edge_idx.insert(e, vertices.len());
        vertices.push(edge_pt(e));
    }
    let mut faces = Vec::with_capacity(4 * mesh.faces.len());
    for (fi, f) in mesh.faces.iter().enumerate() {
        let c = vertices.len();
        vertices.push(face_pts[fi]);
        for k in 0..4 {
            let (prev, v, next) = (f[(k + 3) % 4], f[k], f[(k + 1) % 4]);
            faces.push(vec![v, edge_idx[&key(v, next)], c, edge_idx[&key(prev, v)]]);
        }
    }
    Ok(PolyMesh::new(vertices, faces))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::param_grid;
    use crate::quality::planarity;
    use crate::surfaces::{Hypar, HyparParams, Torus, TorusParams};

    #[test]
    fn grid_stays_grid_and_valid() {
        let t = Torus::new(TorusParams::default()).unwrap();
        let m = param_grid(&t, 4, 6);
        let s = subdivide(&m).unwrap();
        s.validate_quads().unwrap();
        assert_eq!(s.grid, Some(Grid { rows: 8, cols: 12 }));
        assert_eq!(s.vertices.len(), 9 * 13);
        // Corners stay; even/even vertices come from old vertices, odd/odd from face centres.
        let id = |r: usize, c: usize| r * 13 + c;
        assert_eq!(s.vertices[id(0, 0)], m.vertices[0]);
        assert_eq!(s.vertices[id(8, 12)], m.vertices[4 * 7 + 6]);
        let fc = m.face_points(7).iter().sum::<Vec3>() / 4.0; // face (1, 1)
        assert!((s.vertices[id(3, 3)] - fc).norm() < 1e-9);
        // The general path gives the same surface as the grid path.
        let mut g = m.clone();
        g.grid = None;
        let s2 = subdivide(&g).unwrap();
        s2.validate_quads().unwrap();
        assert_eq!(s2.faces.len(), s.faces.len());
        let mut a: Vec<[i64; 3]> = s
            .vertices
            .iter()
            .map(|p| [0, 1, 2].map(|k| (p[k] * 1e3).round() as i64))
            .collect();
        let mut b: Vec<[i64; 3]> = s2
            .vertices
            .iter()
            .map(|p| [0, 1, 2].map(|k| (p[k] * 1e3).round() as i64))
            .collect();
        a.sort_unstable();
        b.sort_unstable();
        assert_eq!(a, b);
        // Orientation survives: faces still agree with the original normals.
        let n0 = crate::mesh::vector_area(&m.face_points(0));
        assert!(crate::mesh::vector_area(&s.face_points(0)).dot(&n0) > 0.0);
    }

    #[test]
    fn planar_grid_stays_planar_and_boundary_smooth() {
        let h = Hypar::new(HyparParams {
            rise: 0.0,
            ..Default::default()
        })
        .unwrap();
        let s = subdivide(&subdivide(&param_grid(&h, 3, 5)).unwrap()).unwrap();
        s.validate_quads().unwrap();
        assert!(planarity(&s).into_iter().fold(0.0, Real::max) < 1e-12);
        assert!(s.vertices.iter().all(|p| (p.z - 6000.0).abs() < 1e-9));
        // A straight boundary stays straight.
        let g = s.grid.unwrap();
        assert!((0..=g.cols).all(|c| (s.vertices[c].y + 12000.0).abs() < 1e-9));
    }

    #[test]
    fn non_quads_are_an_error() {
        let m = PolyMesh::new(
            vec![Vec3::zeros(), Vec3::x(), Vec3::y()],
            vec![vec![0, 1, 2]],
        );
        assert!(matches!(
            subdivide(&m),
            Err(InitError::NotQuad { face: 0, n: 3 })
        ));
    }
}
