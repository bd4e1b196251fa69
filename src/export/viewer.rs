//! The report's 3D viewer: the parts of a mesh model as a [`glb::Model`], and the files that
//! carry it (`model.glb`, and `model.js` for the page when the model is small enough to open
//! offline). Other model kinds (strips, ruled strips) feed the same viewer by building a
//! [`glb::Model`] of their own parts.

use crate::export::glb::{self, Figure, Model, Part};
use crate::fabricate::{BeamLayout, PanelLayout};
use crate::math::{Real, Vec2, Vec3};
use crate::mesh::PolyMesh;

/// Largest `model.glb` that is also written as `model.js` for the report's viewer: above it
/// the page says the model is too large to show and names `model.glb`.
pub const MAX_INLINE_GLB_BYTES: usize = 24 << 20;

/// Triangles of a simple polygon by ear clipping in the plane of its area normal: a fan for a
/// convex polygon, and correct for a non-convex one (a trimmed boundary panel). Falls back to
/// a fan when the polygon is degenerate or not simple.
pub fn triangulate(points: &[Vec3]) -> Vec<[Vec3; 3]> {
    let n = points.len();
    if n < 3 {
        return Vec::new();
    }
    let fan = || -> Vec<[Vec3; 3]> {
        (1..n - 1)
            .map(|k| [points[0], points[k], points[k + 1]])
            .collect()
    };
    if n == 3 {
        return fan();
    }
    // Newell normal, then a frame in its plane.
    let mut normal = Vec3::zeros();
    for k in 0..n {
        normal += points[k].cross(&points[(k + 1) % n]);
    }
    let len = normal.norm();
    if !(len > 0.0 && len.is_finite()) {
        return fan();
    }
    let normal = normal / len;
    let helper = if normal.x.abs() < 0.9 {
        Vec3::x()
    } else {
        Vec3::y()
    };
    let u = normal.cross(&helper).normalize();
    let v = normal.cross(&u);
    let flat: Vec<Vec2> = points
        .iter()
        .map(|p| Vec2::new(p.dot(&u), p.dot(&v)))
        .collect();
    let cross = |a: Vec2, b: Vec2, c: Vec2| (b - a).perp(&(c - a));
    let mut left: Vec<usize> = (0..n).collect();
    let mut out = Vec::with_capacity(n - 2);
    // The frame is right-handed about the normal, so the polygon runs counter-clockwise.
    let mut guard = 0;
    while left.len() > 3 && guard < n * n {
        guard += 1;
        let m = left.len();
        let ear = (0..m).find(|&k| {
            let (a, b, c) = (left[(k + m - 1) % m], left[k], left[(k + 1) % m]);
            let (pa, pb, pc) = (flat[a], flat[b], flat[c]);
            if cross(pa, pb, pc) <= 0.0 {
                return false;
            }
            !left.iter().any(|&q| {
                q != a
                    && q != b
                    && q != c
                    && cross(pa, pb, flat[q]) >= 0.0
                    && cross(pb, pc, flat[q]) >= 0.0
                    && cross(pc, pa, flat[q]) >= 0.0
            })
        });
        let Some(k) = ear else {
            return fan();
        };
        let (a, b, c) = (left[(k + m - 1) % m], left[k], left[(k + 1) % m]);
        out.push([points[a], points[b], points[c]]);
        left.remove(k);
    }
    if left.len() == 3 {
        out.push([points[left[0]], points[left[1]], points[left[2]]]);
    }
    out
}

/// Largest twist (degrees) of the beams along each face's edges: 0 for a face without beams.
pub fn largest_beam_twist(mesh: &PolyMesh, beams: &BeamLayout) -> Vec<Real> {
    let twist: std::collections::HashMap<(usize, usize), Real> = beams
        .beams
        .iter()
        .map(|b| ((b.start, b.end), b.twist.to_degrees()))
        .collect();
    mesh.faces
        .iter()
        .map(|face| {
            (0..face.len())
                .filter_map(|k| {
                    let (a, b) = (face[k], face[(k + 1) % face.len()]);
                    twist.get(&(a.min(b), a.max(b))).copied()
                })
                .fold(0.0, Real::max)
        })
        .collect()
}

/// The panels of a mesh model as viewer parts, with the figures the run has per panel:
/// planarity, angle-sum defect, flatten deviation and area always; the largest beam twist
/// around the panel with beams; the mean curvature from the offset on conical models.
pub fn mesh_model(
    mesh: &PolyMesh,
    layout: &PanelLayout,
    angle_defects: &[Real],
    beams: Option<&BeamLayout>,
    curvature: Option<&[(Real, Real)]>,
) -> Model {
    let fig = |name: &str, unit: &str| Figure {
        name: name.into(),
        unit: unit.into(),
    };
    let mut figures = vec![
        fig("planarity", ""),
        fig("angle_sum_defect", "rad"),
        fig("flatten_deviation_mm", "mm"),
        fig("area_mm2", "mm²"),
    ];
    let twist = beams.map(|b| largest_beam_twist(mesh, b));
    if twist.is_some() {
        figures.push(fig("beam_twist_deg", "°"));
    }
    if curvature.is_some() {
        figures.push(fig("mean_curvature_per_m", "1/m"));
    }
    let parts = layout
        .panels
        .iter()
        .enumerate()
        .filter_map(|(k, panel)| {
            let face = mesh.faces.get(panel.face)?;
            let points: Vec<Vec3> = face
                .iter()
                .filter_map(|&i| mesh.vertices.get(i).copied())
                .collect();
            let mut values = vec![
                panel.planarity,
                angle_defects.get(k).copied().unwrap_or(Real::NAN),
                panel.flatten_deviation,
                panel.area,
            ];
            if let Some(t) = &twist {
                values.push(t.get(panel.face).copied().unwrap_or(Real::NAN));
            }
            if let Some(c) = curvature {
                values.push(c.get(panel.face).map_or(Real::NAN, |c| c.0 * 1000.0));
            }
            Some(Part {
                id: panel.id.clone(),
                triangles: triangulate(&points),
                figures: values,
            })
        })
        .collect();
    Model {
        figures,
        parts,
        ..Model::default()
    }
}

/// `model.glb`, and `model.js` when the GLB is at most [`MAX_INLINE_GLB_BYTES`].
pub fn viewer_files(model: &Model) -> Vec<(String, Vec<u8>)> {
    let bytes = glb::glb(model);
    let mut files = Vec::with_capacity(2);
    if bytes.len() <= MAX_INLINE_GLB_BYTES {
        files.push(("model.js".to_string(), glb::model_js(&bytes).into_bytes()));
    }
    files.push(("model.glb".to_string(), bytes));
    files
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(tris: &[[Vec3; 3]]) -> Real {
        tris.iter()
            .map(|[a, b, c]| 0.5 * (b - a).cross(&(c - a)).norm())
            .sum()
    }

    #[test]
    fn non_convex_polygon_is_covered_exactly() {
        // An L shape (area 3) in a tilted plane, both windings.
        let l = [
            (0.0, 0.0),
            (2.0, 0.0),
            (2.0, 1.0),
            (1.0, 1.0),
            (1.0, 2.0),
            (0.0, 2.0),
        ];
        let to3 = |(x, y): (Real, Real)| Vec3::new(x, y * 0.6, y * 0.8);
        let mut pts: Vec<Vec3> = l.iter().copied().map(to3).collect();
        for _ in 0..2 {
            let tris = triangulate(&pts);
            assert_eq!(tris.len(), 4);
            assert!((area(&tris) - 3.0).abs() < 1e-12, "{}", area(&tris));
            pts.reverse();
        }
    }

    #[test]
    fn degenerate_input_does_not_panic() {
        assert!(triangulate(&[Vec3::zeros(); 2]).is_empty());
        assert_eq!(triangulate(&[Vec3::zeros(); 5]).len(), 3);
    }
}
