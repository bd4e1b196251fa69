//! Polygon mesh: the plain data type passed between stages.

use crate::math::{Aabb, Real, Vec3};
use std::collections::HashMap;

/// One side of a face: `(smaller vertex, larger vertex, face)`.
type Side = (usize, usize, usize);

/// Row/column structure of a mesh laid out as a regular grid of quads.
///
/// Vertices are row-major with `cols + 1` per row, faces row-major with `cols` per row,
/// face `(r, c)` = `[v(r,c), v(r,c+1), v(r+1,c+1), v(r+1,c)]`. Used for `P-<row>-<col>` IDs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Grid {
    /// Number of face rows.
    pub rows: usize,
    /// Number of face columns.
    pub cols: usize,
}

impl Grid {
    /// The faces of this grid as vertex index loops, row-major.
    pub fn faces(&self) -> Vec<Vec<usize>> {
        let (rows, cols) = (self.rows, self.cols);
        let id = |r: usize, c: usize| r * (cols + 1) + c;
        let mut faces = Vec::with_capacity(rows * cols);
        for r in 0..rows {
            for c in 0..cols {
                faces.push(vec![id(r, c), id(r, c + 1), id(r + 1, c + 1), id(r + 1, c)]);
            }
        }
        faces
    }
}

/// A polygon mesh with 0-based vertex indices; faces are ordered loops.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PolyMesh {
    /// Vertex positions.
    pub vertices: Vec<Vec3>,
    /// Faces as vertex index loops.
    pub faces: Vec<Vec<usize>>,
    /// Present when the mesh is a regular quad grid (see [`Grid`]).
    pub grid: Option<Grid>,
}

/// A structural problem found by [`PolyMesh::validate`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MeshError {
    /// A face has fewer than 3 vertices.
    #[error("face {face} has {n} vertices; a face needs at least 3")]
    TooFewVertices { face: usize, n: usize },
    /// A face refers to a vertex that does not exist.
    #[error("face {face} refers to vertex {vertex}, but the mesh has {count} vertices")]
    IndexOutOfRange {
        face: usize,
        vertex: usize,
        count: usize,
    },
    /// A face repeats a vertex.
    #[error("face {face} uses vertex {vertex} twice")]
    RepeatedVertex { face: usize, vertex: usize },
    /// A vertex coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate")]
    NonFinite { vertex: usize },
    /// A face has (near) zero area or a zero-length edge.
    #[error("face {face} is degenerate (zero-length edge or zero area)")]
    Degenerate { face: usize },
    /// An edge is shared by more than two faces, or twice in the same direction.
    #[error(
        "edge {a}-{b} is non-manifold (used by faces {faces:?}); every edge may border at most two faces with opposite orientation"
    )]
    NonManifoldEdge {
        a: usize,
        b: usize,
        faces: Vec<usize>,
    },
    /// A face is not a quad where the model needs quads.
    #[error("face {face} has {n} vertices; this model needs quadrilaterals only")]
    NotQuad { face: usize, n: usize },
    /// The mesh has no faces.
    #[error("the mesh has no faces")]
    Empty,
}

impl PolyMesh {
    /// Regular `rows × cols` quad grid with vertex `(r, c)` at `point(r, c)`, laid out as
    /// documented on [`Grid`].
    pub fn from_grid(rows: usize, cols: usize, point: impl Fn(usize, usize) -> Vec3) -> PolyMesh {
        let mut vertices = Vec::with_capacity((rows + 1) * (cols + 1));
        for r in 0..=rows {
            for c in 0..=cols {
                vertices.push(point(r, c));
            }
        }
        let grid = Grid { rows, cols };
        PolyMesh {
            vertices,
            faces: grid.faces(),
            grid: Some(grid),
        }
    }

    /// New mesh without grid structure.
    pub fn new(vertices: Vec<Vec3>, faces: Vec<Vec<usize>>) -> Self {
        PolyMesh {
            vertices,
            faces,
            grid: None,
        }
    }

    /// Bounding box of the vertices (a unit box at the origin for an empty mesh).
    pub fn bbox(&self) -> Aabb {
        Aabb::from_points(&self.vertices).unwrap_or(Aabb {
            min: Vec3::zeros(),
            max: Vec3::zeros(),
        })
    }

    /// Vertex positions of one face.
    pub fn face_points(&self, f: usize) -> Vec<Vec3> {
        self.faces[f].iter().map(|&i| self.vertices[i]).collect()
    }

    /// True when every face has four vertices.
    pub fn is_quad(&self) -> bool {
        self.faces.iter().all(|f| f.len() == 4)
    }

    /// Undirected edges, each once, as `(min, max)` sorted by index pair.
    pub fn edges(&self) -> Vec<(usize, usize)> {
        let mut e: Vec<(usize, usize)> = self
            .faces
            .iter()
            .flat_map(|f| {
                (0..f.len()).map(move |k| {
                    let (a, b) = (f[k], f[(k + 1) % f.len()]);
                    (a.min(b), a.max(b))
                })
            })
            .collect();
        e.sort_unstable();
        e.dedup();
        e
    }

    /// Total area, each face counted by the norm of its vector area (exact for planar faces).
    pub fn area(&self) -> Real {
        (0..self.faces.len())
            .map(|f| vector_area(&self.face_points(f)).norm())
            .sum()
    }

    /// Mean length over all undirected edges.
    pub fn mean_edge_length(&self) -> Real {
        let e = self.edges();
        if e.is_empty() {
            return 0.0;
        }
        e.iter()
            .map(|&(a, b)| (self.vertices[a] - self.vertices[b]).norm())
            .sum::<Real>()
            / e.len() as Real
    }

    /// Every face side as [`Side`], sorted: the sides of one edge are neighbours.
    /// Sorting one flat vector is several times faster on large meshes than hashing each side
    /// into a map of vectors, and the order is the same every run.
    fn sorted_sides(&self) -> Vec<Side> {
        let mut sides: Vec<Side> = Vec::with_capacity(self.faces.iter().map(Vec::len).sum());
        for (fi, f) in self.faces.iter().enumerate() {
            for k in 0..f.len() {
                let (a, b) = (f[k], f[(k + 1) % f.len()]);
                sides.push((a.min(b), a.max(b), fi));
            }
        }
        sides.sort_unstable();
        sides
    }

    /// Runs of [`sorted_sides`](Self::sorted_sides) with the same edge: `(edge, faces)`.
    fn edge_runs(sides: &[Side]) -> impl Iterator<Item = ((usize, usize), &[Side])> {
        sides
            .chunk_by(|x, y| (x.0, x.1) == (y.0, y.1))
            .map(|run| ((run[0].0, run[0].1), run))
    }

    /// Map from undirected edge to the faces that use it.
    pub fn edge_faces(&self) -> HashMap<(usize, usize), Vec<usize>> {
        let sides = self.sorted_sides();
        let mut m: HashMap<(usize, usize), Vec<usize>> =
            HashMap::with_capacity(sides.len() / 2 + 1);
        for (edge, run) in Self::edge_runs(&sides) {
            m.insert(edge, run.iter().map(|s| s.2).collect());
        }
        m
    }

    /// Boundary edges (edges with one face) as `(smaller, larger)` vertex pairs, sorted, so
    /// whatever is built from them comes out in the same order every run.
    pub fn boundary_edges(&self) -> Vec<(usize, usize)> {
        let sides = self.sorted_sides();
        Self::edge_runs(&sides)
            .filter(|(_, run)| run.len() == 1)
            .map(|(e, _)| e)
            .collect()
    }

    /// Per vertex: true when it lies on a boundary edge (an edge with one face).
    pub fn boundary_vertices(&self) -> Vec<bool> {
        let mut on = vec![false; self.vertices.len()];
        for ((a, b), _) in Self::edge_runs(&self.sorted_sides()).filter(|(_, r)| r.len() == 1) {
            on[a] = true;
            on[b] = true;
        }
        on
    }

    /// Checks indices, finiteness, degeneracy and manifoldness; the first problem found is returned.
    pub fn validate(&self) -> Result<(), MeshError> {
        if self.faces.is_empty() {
            return Err(MeshError::Empty);
        }
        for (v, p) in self.vertices.iter().enumerate() {
            if !p.iter().all(|c| c.is_finite()) {
                return Err(MeshError::NonFinite { vertex: v });
            }
        }
        let scale = self.bbox().diagonal().max(Real::MIN_POSITIVE);
        for (fi, f) in self.faces.iter().enumerate() {
            if f.len() < 3 {
                return Err(MeshError::TooFewVertices {
                    face: fi,
                    n: f.len(),
                });
            }
            for (k, &v) in f.iter().enumerate() {
                if v >= self.vertices.len() {
                    return Err(MeshError::IndexOutOfRange {
                        face: fi,
                        vertex: v,
                        count: self.vertices.len(),
                    });
                }
                if f[..k].contains(&v) {
                    return Err(MeshError::RepeatedVertex {
                        face: fi,
                        vertex: v,
                    });
                }
            }
            let pts = self.face_points(fi);
            let min_edge = (0..pts.len())
                .map(|k| (pts[(k + 1) % pts.len()] - pts[k]).norm())
                .fold(Real::INFINITY, Real::min);
            if min_edge <= 1e-12 * scale || vector_area(&pts).norm() <= 1e-14 * scale * scale {
                return Err(MeshError::Degenerate { face: fi });
            }
        }
        // An edge walked twice in the same direction: the one found first in face order
        // (the smallest second face) is named.
        let mut directed: Vec<(usize, usize, usize)> = Vec::with_capacity(self.faces.len() * 4);
        for (fi, f) in self.faces.iter().enumerate() {
            for k in 0..f.len() {
                directed.push((f[k], f[(k + 1) % f.len()], fi));
            }
        }
        directed.sort_unstable();
        let twice = directed
            .windows(2)
            .filter(|w| (w[0].0, w[0].1) == (w[1].0, w[1].1))
            .min_by_key(|w| (w[1].2, w[0].2));
        if let Some(w) = twice {
            let (a, b) = (w[0].0, w[0].1);
            return Err(MeshError::NonManifoldEdge {
                a: a.min(b),
                b: a.max(b),
                faces: vec![w[0].2, w[1].2],
            });
        }
        // An edge with more than two faces: the first in index order is named.
        let sides = self.sorted_sides();
        if let Some(((a, b), run)) = Self::edge_runs(&sides).find(|(_, run)| run.len() > 2) {
            let faces = run.iter().map(|s| s.2).collect();
            return Err(MeshError::NonManifoldEdge { a, b, faces });
        }
        Ok(())
    }

    /// Like [`validate`](Self::validate), and additionally every face must be a quad.
    pub fn validate_quads(&self) -> Result<(), MeshError> {
        self.validate()?;
        match self.faces.iter().enumerate().find(|(_, f)| f.len() != 4) {
            Some((face, f)) => Err(MeshError::NotQuad { face, n: f.len() }),
            None => Ok(()),
        }
    }

    /// Neighbours of every vertex in cyclic order around it (for interior vertices a closed
    /// cycle; for boundary vertices starting at a boundary neighbour). Assumes a valid
    /// oriented manifold mesh.
    pub fn vertex_rings(&self) -> Vec<Vec<usize>> {
        let n = self.vertices.len();
        let mut out_edges: Vec<Vec<(usize, usize)>> = vec![Vec::new(); n];
        for f in &self.faces {
            let m = f.len();
            for k in 0..m {
                let prev = f[(k + m - 1) % m];
                let v = f[k];
                let next = f[(k + 1) % m];
                // Going around v: from `next` to `prev` inside this face.
                out_edges[v].push((next, prev));
            }
        }
        let mut rings = Vec::with_capacity(n);
        for pairs in &out_edges {
            if pairs.is_empty() {
                rings.push(Vec::new());
                continue;
            }
            let succ: HashMap<usize, usize> = pairs.iter().copied().collect();
            let has_pred: std::collections::HashSet<usize> = pairs.iter().map(|p| p.1).collect();
            // Boundary vertex: start at a neighbour that is nobody's successor.
            let start = pairs
                .iter()
                .map(|p| p.0)
                .filter(|a| !has_pred.contains(a))
                .min()
                .unwrap_or(pairs[0].0);
            let mut ring = vec![start];
            let mut cur = start;
            while let Some(&nx) = succ.get(&cur) {
                if nx == start || ring.len() > pairs.len() {
                    break;
                }
                ring.push(nx);
                cur = nx;
            }
            rings.push(ring);
        }
        rings
    }

    /// Triples `(a, b, c)` of consecutive vertices on mesh polylines, one per polyline through
    /// each vertex `b`: at an interior vertex of valence 4 the two straight-through pairs, at a
    /// boundary vertex of valence 3 the pair of boundary neighbours. Used for fairness.
    pub fn polyline_triples(&self) -> Vec<[usize; 3]> {
        let boundary = self.boundary_vertices();
        let rings = self.vertex_rings();
        let mut t = Vec::new();
        for (b, ring) in rings.iter().enumerate() {
            if !boundary[b] && ring.len() == 4 {
                t.push([ring[0], b, ring[2]]);
                t.push([ring[1], b, ring[3]]);
            } else if boundary[b] && ring.len() == 3 {
                t.push([ring[0], b, ring[2]]);
            }
        }
        t
    }
}

impl PolyMesh {
    /// Merges vertices closer than `tolerance` (e.g. the seam of a closed surface's grid) and
    /// drops unused ones. Face order is kept; the grid structure is kept only if no vertex merged.
    pub fn weld(&self, tolerance: Real) -> PolyMesh {
        let cell = tolerance.max(Real::MIN_POSITIVE);
        let key = |p: &Vec3| {
            [
                (p.x / cell).floor() as i64,
                (p.y / cell).floor() as i64,
                (p.z / cell).floor() as i64,
            ]
        };
        let mut buckets: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
        let mut remap = vec![usize::MAX; self.vertices.len()];
        let mut vertices: Vec<Vec3> = Vec::with_capacity(self.vertices.len());
        let used: std::collections::HashSet<usize> = self.faces.iter().flatten().copied().collect();
        for (i, p) in self.vertices.iter().enumerate() {
            if !used.contains(&i) {
                continue;
            }
            let k = key(p);
            let mut found = None;
            'search: for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some(list) = buckets.get(&[k[0] + dx, k[1] + dy, k[2] + dz])
                            && let Some(&j) = list
                                .iter()
                                .find(|&&j| (vertices[j] - p).norm() <= tolerance)
                        {
                            found = Some(j);
                            break 'search;
                        }
                    }
                }
            }
            remap[i] = found.unwrap_or_else(|| {
                vertices.push(*p);
                buckets.entry(k).or_default().push(vertices.len() - 1);
                vertices.len() - 1
            });
        }
        let faces = self
            .faces
            .iter()
            .map(|f| f.iter().map(|&v| remap[v]).collect())
            .collect();
        let grid = if vertices.len() == self.vertices.len() {
            self.grid
        } else {
            None
        };
        PolyMesh {
            vertices,
            faces,
            grid,
        }
    }
}

/// Vector area of a polygon (half the sum of cross products); its norm is the area of a planar polygon.
pub fn vector_area(pts: &[Vec3]) -> Vec3 {
    let n = pts.len();
    let mut a = Vec3::zeros();
    for k in 0..n {
        a += pts[k].cross(&pts[(k + 1) % n]);
    }
    a * 0.5
}

/// Area-weighted vertex normals: per vertex the sum of the vector areas of its faces,
/// normalised (so faces wound counter-clockwise seen from a normal's tip give normals on that
/// side). A vertex without faces, or whose vector areas cancel, gets `+z`.
pub fn area_weighted_normals(mesh: &PolyMesh) -> Vec<Vec3> {
    let mut sum = vec![Vec3::zeros(); mesh.vertices.len()];
    for f in 0..mesh.faces.len() {
        let a = vector_area(&mesh.face_points(f));
        for &v in &mesh.faces[f] {
            sum[v] += a;
        }
    }
    sum.into_iter()
        .map(|s| {
            let l = s.norm();
            if l.is_finite() && l > 0.0 {
                s / l
            } else {
                Vec3::z()
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn grid(rows: usize, cols: usize) -> PolyMesh {
        PolyMesh::from_grid(rows, cols, |r, c| Vec3::new(c as f64, r as f64, 0.0))
    }

    #[test]
    fn grid_polylines() {
        let m = grid(3, 3);
        m.validate_quads().unwrap();
        let t = m.polyline_triples();
        // 4 interior vertices x 2 + 8 boundary non-corner vertices x 1
        assert_eq!(t.len(), 16);
        for [a, b, c] in t {
            let d = m.vertices[a] - 2.0 * m.vertices[b] + m.vertices[c];
            assert!(d.norm() < 1e-12);
        }
    }

    #[test]
    fn weld_merges_a_seam() {
        let mut m = grid(1, 2);
        // Move the last column onto the first: a closed band.
        m.vertices[2] = m.vertices[0];
        m.vertices[5] = m.vertices[3];
        let w = m.weld(1e-9);
        assert_eq!(w.vertices.len(), 4);
        assert_eq!(w.faces[1][1], w.faces[0][0]);
        assert_eq!(w.grid, None);
        assert_eq!(grid(2, 2).weld(1e-9), grid(2, 2));
    }

    #[test]
    fn non_manifold_detected() {
        let mut m = grid(1, 2);
        m.faces.push(vec![1, 4, 6]);
        m.vertices.push(Vec3::new(1.0, 0.5, 1.0));
        assert!(matches!(
            m.validate(),
            Err(MeshError::NonManifoldEdge { .. })
        ));
    }
}
