//! Coarse-to-fine for a designer's own grid: coarser nets taken from the designer's own lines.
//!
//! A grid that is not conjugate must slide along the surface as a whole to become planar; local
//! Gauss-Newton steps on the fine grid do that slowly, or fold panels on the way. Solving on
//! every 2nd, 4th, … line first makes the global move with few unknowns, and each finer level
//! starts from the coarse solution, its vertices placed on a smooth (cubic) net through the
//! solved coarse vertices, so it only needs local corrections.

use crate::math::{Real, Vec3};
use crate::mesh::PolyMesh;

/// Coarsening stops before a level would have fewer face rows or columns than this: coarser
/// nets no longer describe the surface.
pub const MIN_COARSE_CELLS: usize = 8;

/// Shares of the coarse solution tried, largest first, when the smooth finer net folds
/// panels ([`Hierarchy::refine_unfolded`]); past the last, the designer's own positions.
pub const UNFOLD_BLEND: [Real; 4] = [1.0, 0.5, 0.25, 0.125];

/// Row and column of every vertex of a quad mesh whose faces form one rectangular grid.
#[derive(Debug, Clone, PartialEq)]
pub struct GridIndex {
    /// Face rows.
    pub rows: usize,
    /// Face columns.
    pub cols: usize,
    /// Vertex index at `(r, c)`, row-major, `(rows + 1) × (cols + 1)`.
    pub vertex: Vec<usize>,
    /// Whether faces run `(r,c) → (r,c+1) → (r+1,c+1)` (true) or the other way round.
    pub forward: bool,
}

impl GridIndex {
    /// Recovers the grid structure of a quad mesh in any vertex and face order; `None` unless
    /// the mesh is one rectangular grid of quads (four corners of valence 2, every face a cell).
    pub fn of(mesh: &PolyMesh) -> Option<GridIndex> {
        if mesh.faces.is_empty() || !mesh.is_quad() {
            return None;
        }
        let rings = mesh.vertex_rings();
        let boundary = mesh.boundary_vertices();
        let neighbours = |v: usize| -> &[usize] { &rings[v] };
        let corner = (0..mesh.vertices.len()).find(|&v| boundary[v] && rings[v].len() == 2)?;
        // Row 0 runs from the corner along one boundary neighbour to the next corner.
        let walk = |start: usize, next: usize| -> Option<Vec<usize>> {
            let mut line = vec![start, next];
            while rings[*line.last()?].len() != 2 {
                let (prev, here) = (line[line.len() - 2], *line.last()?);
                let step = neighbours(here)
                    .iter()
                    .copied()
                    .find(|&n| n != prev && boundary[n] && !line.contains(&n))?;
                line.push(step);
                if line.len() > mesh.vertices.len() {
                    return None;
                }
            }
            Some(line)
        };
        let (a, b) = (rings[corner][0], rings[corner][1]);
        let row0 = walk(corner, a)?;
        let col0 = walk(corner, b)?;
        let (cols, rows) = (row0.len() - 1, col0.len() - 1);
        if (rows + 1) * (cols + 1) != mesh.vertices.len() || rows * cols != mesh.faces.len() {
            return None;
        }
        let mut vertex = Vec::with_capacity((rows + 1) * (cols + 1));
        vertex.extend_from_slice(&row0);
        for r in 1..=rows {
            for c in 0..=cols {
                let up = vertex[(r - 1) * (cols + 1) + c];
                let known = |n: usize| {
                    (r >= 2 && n == vertex[(r - 2) * (cols + 1) + c])
                        || (c >= 1 && n == vertex[(r - 1) * (cols + 1) + c - 1])
                        || (c < cols && n == vertex[(r - 1) * (cols + 1) + c + 1])
                };
                let next = if c == 0 {
                    col0[r]
                } else {
                    // The neighbour of `up` that also neighbours the vertex left of it.
                    let left = vertex[r * (cols + 1) + c - 1];
                    neighbours(up)
                        .iter()
                        .copied()
                        .find(|&n| !known(n) && n != left && neighbours(left).contains(&n))?
                };
                vertex.push(next);
            }
        }
        let at = |r: usize, c: usize| vertex[r * (cols + 1) + c];
        // Every face must be a cell, all in one orientation.
        let mut seen = std::collections::HashMap::with_capacity(mesh.faces.len());
        for (fi, f) in mesh.faces.iter().enumerate() {
            let mut key = f.clone();
            key.sort_unstable();
            seen.insert(key, fi);
        }
        let mut forward = None;
        for r in 0..rows {
            for c in 0..cols {
                let loop_ = [at(r, c), at(r, c + 1), at(r + 1, c + 1), at(r + 1, c)];
                let mut key = loop_.to_vec();
                key.sort_unstable();
                let &fi = seen.get(&key)?;
                let f = &mesh.faces[fi];
                let start = f.iter().position(|&v| v == loop_[0])?;
                let fwd = f[(start + 1) % 4] == loop_[1];
                if forward.is_some_and(|d| d != fwd) {
                    return None;
                }
                forward = Some(fwd);
            }
        }
        Some(GridIndex {
            rows,
            cols,
            vertex,
            forward: forward?,
        })
    }
}

/// The designer's grid `mesh` (structure `grid`) extended by `lines` face rows and columns on
/// every side, for a net to be trimmed to the design boundary: every grid line is continued
/// by its last spacing (a new vertex is the line's last one plus its last edge), and each new
/// vertex is placed by `place` (the closest point on the design surface grown past its
/// boundary) before the next one is extrapolated from it. Rows are continued first, then the
/// columns of the widened grid, which fills the corners. The result is a row-major grid
/// (`PolyMesh::grid` set, so its panels are `P-<row>-<col>` of the extended grid); a grid whose
/// faces turn the other way is mirrored column-wise, so the faces keep their orientation.
pub fn extend(
    mesh: &PolyMesh,
    grid: &GridIndex,
    lines: usize,
    place: impl Fn(&Vec3) -> Vec3,
) -> PolyMesh {
    let (rows, cols) = (grid.rows, grid.cols);
    let (nr, nc) = (rows + 2 * lines, cols + 2 * lines);
    let id = |r: usize, c: usize| r * (nc + 1) + c;
    let mut p = vec![Vec3::zeros(); (nr + 1) * (nc + 1)];
    for r in 0..=rows {
        for c in 0..=cols {
            let c0 = if grid.forward { c } else { cols - c };
            p[id(r + lines, c + lines)] = mesh.vertices[grid.vertex[r * (cols + 1) + c0]];
        }
    }
    // Continue every row of the designer's grid past both ends.
    for r in lines..=lines + rows {
        for s in 1..=lines {
            let (a, b) = (p[id(r, lines - s + 1)], p[id(r, (lines - s + 2).min(nc))]);
            p[id(r, lines - s)] = place(&(a * 2.0 - b));
            let (a, b) = (
                p[id(r, lines + cols + s - 1)],
                p[id(r, lines + cols + s - 2)],
            );
            p[id(r, lines + cols + s)] = place(&(a * 2.0 - b));
        }
    }
    // Then every column of the widened grid, corners included.
    for c in 0..=nc {
        for s in 1..=lines {
            let (a, b) = (p[id(lines - s + 1, c)], p[id(lines - s + 2, c)]);
            p[id(lines - s, c)] = place(&(a * 2.0 - b));
            let (a, b) = (
                p[id(lines + rows + s - 1, c)],
                p[id(lines + rows + s - 2, c)],
            );
            p[id(lines + rows + s, c)] = place(&(a * 2.0 - b));
        }
    }
    PolyMesh::from_grid(nr, nc, |r, c| p[id(r, c)])
}

/// One net of the hierarchy: the designer's lines `row_lines × col_lines` (indices into the
/// full grid).
#[derive(Debug, Clone, PartialEq)]
struct Level {
    row_lines: Vec<usize>,
    col_lines: Vec<usize>,
}

/// Every 2nd line of `lines`, keeping the last.
fn halve(lines: &[usize]) -> Vec<usize> {
    let mut out: Vec<usize> = lines.iter().copied().step_by(2).collect();
    if out.last() != lines.last() {
        out.push(*lines.last().expect("a level has lines"));
    }
    out
}

/// A designer's grid with its coarser nets, coarsest first.
#[derive(Debug, Clone)]
pub struct Hierarchy {
    grid: GridIndex,
    /// The designer's mesh as given (the finest level).
    fine: PolyMesh,
    levels: Vec<Level>,
}

impl Hierarchy {
    /// The hierarchy of `mesh`, or `None` when it is not one rectangular grid (it is then
    /// optimised in one level).
    pub fn new(mesh: &PolyMesh) -> Option<Hierarchy> {
        let grid = GridIndex::of(mesh)?;
        let mut levels = vec![Level {
            row_lines: (0..=grid.rows).collect(),
            col_lines: (0..=grid.cols).collect(),
        }];
        loop {
            let last = levels.last().expect("one level at least");
            let (rows, cols) = (halve(&last.row_lines), halve(&last.col_lines));
            if rows.len() - 1 < MIN_COARSE_CELLS || cols.len() - 1 < MIN_COARSE_CELLS {
                break;
            }
            levels.push(Level {
                row_lines: rows,
                col_lines: cols,
            });
        }
        levels.reverse();
        Some(Hierarchy {
            grid,
            fine: mesh.clone(),
            levels,
        })
    }

    /// Number of levels, the finest (the designer's mesh itself) last.
    pub fn len(&self) -> usize {
        self.levels.len()
    }

    /// Always false: a hierarchy has its finest level.
    pub fn is_empty(&self) -> bool {
        self.levels.is_empty()
    }

    fn full_vertex(&self, r: usize, c: usize) -> usize {
        self.grid.vertex[r * (self.grid.cols + 1) + c]
    }

    /// The net of level `k` at positions `pos(full_vertex)`; the finest level is the designer's
    /// mesh with its own vertex and face order.
    fn net(&self, k: usize, pos: impl Fn(usize) -> Vec3) -> PolyMesh {
        if k + 1 == self.levels.len() {
            let mut mesh = self.fine.clone();
            for (v, p) in mesh.vertices.iter_mut().enumerate() {
                *p = pos(v);
            }
            return mesh;
        }
        let l = &self.levels[k];
        let (rows, cols) = (l.row_lines.len() - 1, l.col_lines.len() - 1);
        let mut mesh = PolyMesh::from_grid(rows, cols, |r, c| {
            pos(self.full_vertex(l.row_lines[r], l.col_lines[c]))
        });
        if !self.grid.forward {
            for f in &mut mesh.faces {
                f.reverse();
            }
        }
        mesh.grid = None;
        mesh
    }

    /// The coarsest net, at the designer's positions.
    pub fn coarsest(&self) -> PolyMesh {
        self.net(0, |v| self.fine.vertices[v])
    }

    /// The net of level `k + 1` started from the solved net of level `k`: every finer vertex
    /// placed on the tensor-product cubic through the solved coarse vertices of the four
    /// nearest coarse lines each way (Lagrange, at the line indices; three or two lines where
    /// the coarse net has fewer), so it lies on a smooth net through the solved one. Bilinear
    /// points in the solved coarse cells sit on their chords, a sagitta off the surface: once
    /// projected onto it, the finest level of a 200 × 200 grid over a spherical cap started at
    /// planarity 6.4e-4. (Moved instead by the coarse displacement, the designer's own finer
    /// points keep the local twist of a non-conjugate grid, planarity 2e-3 there.)
    pub fn refine(&self, k: usize, solved: &PolyMesh) -> PolyMesh {
        let l = &self.levels[k];
        let cc = l.col_lines.len();
        let at = |i: usize, j: usize| solved.vertices[i * cc + j];
        let rows: Vec<Stencil> = (0..=self.grid.rows)
            .map(|r| stencil(&l.row_lines, r))
            .collect();
        let cols: Vec<Stencil> = (0..=self.grid.cols)
            .map(|c| stencil(&l.col_lines, c))
            .collect();
        let mut position = vec![Vec3::zeros(); self.fine.vertices.len()];
        for (r, (i0, wr)) in rows.iter().enumerate() {
            for (c, (j0, wc)) in cols.iter().enumerate() {
                let mut p = Vec3::zeros();
                for (a, &wa) in wr.iter().enumerate() {
                    for (b, &wb) in wc.iter().enumerate() {
                        if wa * wb != 0.0 {
                            p += at(i0 + a, j0 + b) * (wa * wb);
                        }
                    }
                }
                position[self.full_vertex(r, c)] = p;
            }
        }
        self.net(k + 1, |v| position[v])
    }

    /// The net of level `k` at the designer's own positions.
    pub fn designer_net(&self, k: usize) -> PolyMesh {
        self.net(k, |v| self.fine.vertices[v])
    }

    /// The start of level `k + 1` from the solved net of level `k` that folds no more panels
    /// than the designer's own net of that level: [`Hierarchy::refine`]'s smooth net, or, where
    /// that folds panels (on a net along asymptotic directions the cubic through a coarse
    /// solution overshoots, and once on the surface its finer panels turn against their
    /// normals: 14, 44 and 83 folded panels at the starts of the finer levels of a 100 × 100
    /// grid over an egg-crate surface, which no later step unfolds), the same net moved
    /// [`UNFOLD_BLEND`] of the way back toward the designer's positions, down to those positions
    /// themselves. `settle` puts a net on the surface; `folded` counts its folded panels.
    /// Returns the net and the share of the coarse solution it keeps (1 = the smooth net).
    pub fn refine_unfolded(
        &self,
        k: usize,
        solved: &PolyMesh,
        settle: impl Fn(PolyMesh) -> PolyMesh,
        folded: impl Fn(&PolyMesh) -> usize,
    ) -> (PolyMesh, Real) {
        let smooth = self.refine(k, solved);
        let own = self.designer_net(k + 1);
        let limit = folded(&own);
        for &t in &UNFOLD_BLEND {
            let mut mesh = smooth.clone();
            for (p, q) in mesh.vertices.iter_mut().zip(&own.vertices) {
                *p = q + (*p - q) * t;
            }
            let mesh = settle(mesh);
            if folded(&mesh) <= limit {
                return (mesh, t);
            }
        }
        (settle(own), 0.0)
    }
}

/// First coarse line and the weights of it and the next three (zero past the last line).
type Stencil = (usize, [Real; 4]);

/// Lagrange weights at full-grid line `x` over the (up to) four coarse `lines` nearest it:
/// exact at a coarse line, and reproducing every cubic in the line index.
fn stencil(lines: &[usize], x: usize) -> Stencil {
    let n = lines.len();
    let i = lines.partition_point(|&y| y <= x).clamp(1, n - 1) - 1;
    let m = n.min(4);
    let start = i.saturating_sub(1).min(n - m);
    let xs: Vec<Real> = lines[start..start + m].iter().map(|&y| y as Real).collect();
    let x = x as Real;
    let mut w = [0.0; 4];
    for (a, wa) in w.iter_mut().enumerate().take(m) {
        *wa = (0..m)
            .filter(|&b| b != a)
            .map(|b| (x - xs[b]) / (xs[a] - xs[b]))
            .product();
    }
    (start, w)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid in shuffled vertex and face order.
    fn shuffled_grid(rows: usize, cols: usize) -> PolyMesh {
        let g = PolyMesh::from_grid(rows, cols, |r, c| Vec3::new(c as Real, r as Real, 0.0));
        let n = g.vertices.len();
        let perm: Vec<usize> = (0..n).map(|i| (i * 7919 + 3) % n).collect();
        let mut inv = vec![0; n];
        for (new, &old) in perm.iter().enumerate() {
            inv[old] = new;
        }
        let vertices = perm.iter().map(|&old| g.vertices[old]).collect();
        let mut faces: Vec<Vec<usize>> = g
            .faces
            .iter()
            .map(|f| f.iter().map(|&v| inv[v]).collect())
            .collect();
        faces.reverse();
        PolyMesh::new(vertices, faces)
    }

    #[test]
    fn grid_structure_is_recovered_in_any_order() {
        for (rows, cols) in [(3, 5), (40, 40), (17, 9)] {
            let m = shuffled_grid(rows, cols);
            let g = GridIndex::of(&m).expect("a grid");
            assert_eq!((g.rows * g.cols), rows * cols);
            for r in 0..g.rows {
                for c in 0..g.cols {
                    let (a, b) = (
                        g.vertex[r * (g.cols + 1) + c],
                        g.vertex[r * (g.cols + 1) + c + 1],
                    );
                    assert!(((m.vertices[a] - m.vertices[b]).norm() - 1.0).abs() < 1e-12);
                }
            }
        }
        // Not a grid: a triangle, or an L-shaped quad mesh.
        let tri = PolyMesh::new(
            vec![Vec3::zeros(), Vec3::x(), Vec3::y()],
            vec![vec![0, 1, 2]],
        );
        assert!(GridIndex::of(&tri).is_none());
        let mut l = PolyMesh::from_grid(4, 4, |r, c| Vec3::new(c as Real, r as Real, 0.0));
        l.faces.truncate(14);
        assert!(GridIndex::of(&l).is_none());
    }

    #[test]
    fn refinement_weights_are_exact_on_coarse_lines_and_reproduce_cubics() {
        // 25 lines halved: every 2nd and the last, so the last interval is one line wide.
        let lines = halve(&(0..=25).collect::<Vec<_>>());
        let cubic = |x: Real| 0.3 * x * x * x - 2.0 * x * x + x - 7.0;
        for x in 0..=25 {
            let (start, w) = stencil(&lines, x);
            let got: Real = (0..4)
                .filter(|&a| start + a < lines.len())
                .map(|a| w[a] * cubic(lines[start + a] as Real))
                .sum();
            assert!((got - cubic(x as Real)).abs() < 1e-9, "{x}: {got}");
            if let Ok(k) = lines.binary_search(&x) {
                assert!((w[k - start] - 1.0).abs() < 1e-12 && w.iter().sum::<Real>() - 1.0 < 1e-12);
            }
        }
        // Two lines only: linear.
        let (start, w) = stencil(&[0, 4], 1);
        assert_eq!(start, 0);
        assert!((w[0] - 0.75).abs() < 1e-12 && (w[1] - 0.25).abs() < 1e-12);
    }

    #[test]
    fn levels_halve_down_to_the_coarsest_and_refine_moves_with_the_solution() {
        let m = shuffled_grid(40, 25);
        let h = Hierarchy::new(&m).unwrap();
        assert_eq!(h.len(), 2, "40 × 25 → 20 × 13 (next would have 7 columns)");
        let coarse = h.coarsest();
        assert_eq!(coarse.faces.len(), 20 * 13);
        // A rigid shift of the coarse net shifts the whole fine grid.
        let shift = Vec3::new(0.5, -0.25, 2.0);
        let mut solved = coarse.clone();
        solved.vertices.iter_mut().for_each(|p| *p += shift);
        let fine = h.refine(0, &solved);
        assert_eq!(fine.faces, m.faces);
        for (a, b) in fine.vertices.iter().zip(&m.vertices) {
            assert!((a - b - shift).norm() < 1e-12);
        }
        // Orientation follows the designer's faces: same normals as the given grid.
        let n = |m: &PolyMesh| {
            let f = &m.faces[0];
            let (a, b, c) = (m.vertices[f[0]], m.vertices[f[1]], m.vertices[f[2]]);
            (b - a).cross(&(c - a)).z.signum()
        };
        let given = PolyMesh::from_grid(40, 25, |r, c| Vec3::new(c as Real, r as Real, 0.0));
        assert_eq!(n(&Hierarchy::new(&given).unwrap().coarsest()), n(&given));
    }

    #[test]
    fn refinement_that_would_fold_panels_falls_back_toward_the_designer_lines() {
        let plane = PolyMesh::from_grid(16, 16, |r, c| Vec3::new(c as Real, r as Real, 0.0));
        let h = Hierarchy::new(&plane).unwrap();
        assert_eq!(h.len(), 2);
        let folded = |m: &PolyMesh| crate::solver::convexity::folded_faces(&m.faces, &m.vertices);
        let settle = |m: PolyMesh| m;
        // A rigid shift folds nothing: the smooth net is kept whole.
        let mut solved = h.coarsest();
        solved.vertices.iter_mut().for_each(|p| p.x += 0.3);
        let (fine, kept) = h.refine_unfolded(0, &solved, settle, folded);
        assert_eq!((kept, folded(&fine)), (1.0, 0));
        // One coarse vertex dragged across three of its neighbours: the cubic net through it
        // folds fine panels, so a share of it is taken that folds none.
        let mut solved = h.coarsest();
        solved.vertices[4 * 9 + 4].x += 6.0;
        assert!(folded(&h.refine(0, &solved)) > 0);
        let (fine, kept) = h.refine_unfolded(0, &solved, settle, folded);
        assert!(kept < 1.0, "{kept}");
        assert_eq!(folded(&fine), 0);
        assert_eq!(fine.faces, plane.faces);
    }

    #[test]
    fn a_grid_extends_by_its_last_spacing_in_either_orientation() {
        // On a plane, continued by the last spacing: the regular grid two lines wider each way.
        for flip in [false, true] {
            let mut m = shuffled_grid(6, 9);
            if flip {
                m.faces.iter_mut().for_each(|f| f.reverse());
            }
            let g = GridIndex::of(&m).unwrap();
            let e = extend(&m, &g, 2, |p| *p);
            let dims = e.grid.map(|g| (g.rows.min(g.cols), g.rows.max(g.cols)));
            assert_eq!(dims, Some((10, 13)));
            assert_eq!(e.faces.len(), 130);
            let mut got: Vec<(i64, i64)> = e
                .vertices
                .iter()
                .map(|p| (p.x.round() as i64, p.y.round() as i64))
                .collect();
            assert!(e.vertices.iter().all(|p| (p.x - p.x.round()).abs() < 1e-12));
            got.sort_unstable();
            let want: Vec<(i64, i64)> = (-2..=11)
                .flat_map(|x| (-2..=8).map(move |y| (x, y)))
                .collect();
            assert_eq!(got, want);
            // Every face turns the way the designer's faces do.
            let turn = |m: &PolyMesh, f: usize| {
                let f = &m.faces[f];
                let (a, b, c) = (m.vertices[f[0]], m.vertices[f[1]], m.vertices[f[2]]);
                (b - a).cross(&(c - a)).z.signum()
            };
            let t = turn(&m, 0);
            assert!((0..e.faces.len()).all(|f| turn(&e, f) == t), "flip {flip}");
        }
    }
}
