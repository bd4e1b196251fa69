//! Initial layout for a design surface given only as a mesh: a regular grid over the plan
//! (the xy bounding box) lifted vertically onto the surface, as for a roof seen from above.
//! Cells whose four corners do not all land on the surface are dropped.

use super::init::MAX_LEVELS;
use super::{InitError, check_panel_layout, finest_faces};
use crate::math::{Real, Vec3};
use crate::mesh::{Grid, PolyMesh};

/// Triangles bucketed by plan position so each vertical query tests only a few.
struct PlanIndex<'a> {
    mesh: &'a PolyMesh,
    tris: Vec<[usize; 3]>,
    min: [Real; 2],
    cell: Real,
    nx: usize,
    ny: usize,
    buckets: Vec<Vec<u32>>,
}

impl<'a> PlanIndex<'a> {
    fn new(mesh: &'a PolyMesh) -> Self {
        let tris: Vec<[usize; 3]> = mesh
            .faces
            .iter()
            .flat_map(|f| (1..f.len() - 1).map(move |k| [f[0], f[k], f[k + 1]]))
            .collect();
        let b = mesh.bbox();
        let (w, h) = ((b.max.x - b.min.x).max(1e-9), (b.max.y - b.min.y).max(1e-9));
        let n = (tris.len() as Real).sqrt().ceil().max(1.0);
        let cell = (w * h / (n * n)).sqrt().max(w.max(h) / 4096.0);
        let nx = ((w / cell).ceil() as usize).max(1);
        let ny = ((h / cell).ceil() as usize).max(1);
        let mut buckets = vec![Vec::new(); nx * ny];
        let min = [b.min.x, b.min.y];
        for (t, tri) in tris.iter().enumerate() {
            let p = tri.map(|i| mesh.vertices[i]);
            let (x0, x1) = (
                p.iter().map(|q| q.x).fold(Real::INFINITY, Real::min),
                p.iter().map(|q| q.x).fold(Real::NEG_INFINITY, Real::max),
            );
            let (y0, y1) = (
                p.iter().map(|q| q.y).fold(Real::INFINITY, Real::min),
                p.iter().map(|q| q.y).fold(Real::NEG_INFINITY, Real::max),
            );
            let cx = |x: Real| (((x - min[0]) / cell).floor().max(0.0) as usize).min(nx - 1);
            let cy = |y: Real| (((y - min[1]) / cell).floor().max(0.0) as usize).min(ny - 1);
            for j in cy(y0)..=cy(y1) {
                for i in cx(x0)..=cx(x1) {
                    buckets[j * nx + i].push(t as u32);
                }
            }
        }
        PlanIndex {
            mesh,
            tris,
            min,
            cell,
            nx,
            ny,
            buckets,
        }
    }

    /// Highest point of the surface above plan position (x, y), if any.
    fn lift(&self, x: Real, y: Real) -> Option<Vec3> {
        let i = ((x - self.min[0]) / self.cell).floor();
        let j = ((y - self.min[1]) / self.cell).floor();
        if i < 0.0 || j < 0.0 || i as usize >= self.nx || j as usize >= self.ny {
            return None;
        }
        let mut best: Option<Real> = None;
        for &t in &self.buckets[j as usize * self.nx + i as usize] {
            let [a, b, c] = self.tris[t as usize].map(|k| self.mesh.vertices[k]);
            let det = (b.x - a.x) * (c.y - a.y) - (c.x - a.x) * (b.y - a.y);
            if det.abs() < 1e-12 {
                continue;
            }
            let l1 = ((x - a.x) * (c.y - a.y) - (c.x - a.x) * (y - a.y)) / det;
            let l2 = ((b.x - a.x) * (y - a.y) - (x - a.x) * (b.y - a.y)) / det;
            let tol = 1e-9;
            if l1 >= -tol && l2 >= -tol && l1 + l2 <= 1.0 + tol {
                let z = a.z + l1 * (b.z - a.z) + l2 * (c.z - a.z);
                best = Some(best.map_or(z, |bz: Real| bz.max(z)));
            }
        }
        best.map(|z| Vec3::new(x, y, z))
    }
}

/// The coarsest level of a `levels`-level plan grid (`1 ≤ levels ≤` [`MAX_LEVELS`]) with cells
/// of roughly `panel_size` at the finest level, lifted onto `surface`. Keeps the grid
/// structure when every corner lands on the surface; otherwise drops the cells that do not.
/// A finest level over [`MAX_LAYOUT_FACES`](super::MAX_LAYOUT_FACES) is refused before
/// anything is built, naming `model.panel_size`.
pub fn plan_grid(
    surface: &PolyMesh,
    panel_size: Real,
    levels: usize,
) -> Result<PolyMesh, InitError> {
    if !(panel_size.is_finite() && panel_size > 0.0) {
        return Err(InitError::BadLength {
            param: "panel_size",
            value: panel_size,
        });
    }
    let b = surface.bbox();
    let (w, h) = (b.max.x - b.min.x, b.max.y - b.min.y);
    if !(w > 0.0 && h > 0.0) {
        return Err(InitError::NoPlanExtent);
    }
    let levels = levels.clamp(1, MAX_LEVELS);
    let coarsen = (1usize << (levels - 1)) as Real;
    let count_at = |l: Real, p: Real| (l / (p * coarsen)).round().max(1.0);
    check_panel_layout(panel_size, &|p| {
        finest_faces(count_at(w, p) * count_at(h, p), levels)
    })?;
    let count = |l: Real| count_at(l, panel_size);
    let (cols, rows) = (count(w) as usize, count(h) as usize);
    let index = PlanIndex::new(surface);
    // Pull sample points a hair inside the plan box so boundary rows still hit.
    let inset = 1e-7 * (w + h);
    let mut lifted = Vec::with_capacity((rows + 1) * (cols + 1));
    for r in 0..=rows {
        for c in 0..=cols {
            let x =
                (b.min.x + w * c as Real / cols as Real).clamp(b.min.x + inset, b.max.x - inset);
            let y =
                (b.min.y + h * r as Real / rows as Real).clamp(b.min.y + inset, b.max.y - inset);
            lifted.push(index.lift(x, y));
        }
    }
    let id = |r: usize, c: usize| r * (cols + 1) + c;
    let mut faces = Vec::new();
    for r in 0..rows {
        for c in 0..cols {
            let f = [id(r, c), id(r, c + 1), id(r + 1, c + 1), id(r + 1, c)];
            if f.iter().all(|&v| lifted[v].is_some()) {
                faces.push(f.to_vec());
            }
        }
    }
    if faces.is_empty() {
        return Err(InitError::PlanMissesSurface);
    }
    if faces.len() == rows * cols {
        let vertices = lifted
            .into_iter()
            .map(|p| p.expect("all corners lifted"))
            .collect();
        return Ok(PolyMesh {
            vertices,
            faces,
            grid: Some(Grid { rows, cols }),
        });
    }
    // Compact away unused vertices.
    let mut remap = vec![usize::MAX; lifted.len()];
    let mut vertices = Vec::new();
    for f in &mut faces {
        for v in f.iter_mut() {
            if remap[*v] == usize::MAX {
                remap[*v] = vertices.len();
                vertices.push(lifted[*v].expect("kept corners lifted"));
            }
            *v = remap[*v];
        }
    }
    Ok(PolyMesh::new(vertices, faces))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lifts_onto_a_tilted_plane() {
        let v = vec![
            Vec3::new(0., 0., 0.),
            Vec3::new(10., 0., 5.),
            Vec3::new(10., 10., 5.),
            Vec3::new(0., 10., 0.),
        ];
        let m = PolyMesh::new(v, vec![vec![0, 1, 2], vec![0, 2, 3]]);
        let g = plan_grid(&m, 2.5, 1).unwrap();
        assert_eq!(g.grid, Some(Grid { rows: 4, cols: 4 }));
        for p in &g.vertices {
            assert!((p.z - 0.5 * p.x).abs() < 1e-6);
        }
        // Two levels: built at twice the cell size.
        let g = plan_grid(&m, 2.5, 2).unwrap();
        assert_eq!(g.grid, Some(Grid { rows: 2, cols: 2 }));
    }

    #[test]
    fn size_is_bounded_before_anything_is_built() {
        let m = PolyMesh::new(
            vec![
                Vec3::new(0., 0., 0.),
                Vec3::new(30000., 0., 0.),
                Vec3::new(0., 20000., 0.),
            ],
            vec![vec![0, 1, 2]],
        );
        for (size, levels) in [(1e-3, 2), (1e-300, 1), (10.0, 6)] {
            let e = plan_grid(&m, size, levels).unwrap_err().to_string();
            assert!(
                e.starts_with("model.panel_size:") && e.contains("at least"),
                "{e}"
            );
        }
        assert!(plan_grid(&m, 1000.0, 2).is_ok());
    }
}
