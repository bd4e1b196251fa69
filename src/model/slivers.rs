//! Slivers of a trimmed layout: cut pieces and fill triangles too small or too thin to be a
//! panel of their own.
//!
//! A piece is a sliver when its area is below the minimum (`model.min_panel_fraction` of
//! `panel_size²`) or its width `2·area / perimeter` (the inradius of a triangle; about the
//! width of a thin strip) is below the minimum width (twice the joint gap, so the joint inset
//! of half the gap from every edge cannot collapse it). The rule:
//!
//! 1. A sliver merges into a neighbour across one of its edges when the two lie in one plane:
//!    the merged polygon (the neighbour with the shared edge replaced by the sliver's other
//!    edges) must meet the planarity tolerance by the n-gon definition and be convex (angle
//!    sum `(n − 2)π`). No vertex moves, so every other panel is untouched and the mesh stays
//!    watertight. The neighbour with the longest shared edge is tried first.
//! 2. A sliver no neighbour shares a plane with is left out, and counted with its area.
//!
//! Any cut piece or fill triangle that could not be laid flat with its joint inset (a piece
//! with an edge shorter than the inset can take, where the curtain passes a net vertex at a
//! hair's breadth) counts as a sliver too, whatever its size.
//!
//! Either way no sliver reaches fabrication, where the joint inset would collapse it.

use crate::math::{Real, Vec3};
use crate::mesh::{PolyMesh, vector_area};
use crate::quality::{angle_sum_defect, polygon_planarity};
use std::collections::HashMap;

/// Largest angle-sum defect (radians) of a merged polygon: convex to round-off.
const CONVEX: Real = 1e-9;

/// Result of [`resolve`].
#[derive(Debug, Clone, PartialEq)]
pub struct Resolved {
    /// The mesh without slivers.
    pub mesh: PolyMesh,
    /// For each face, the face of the input it is (a merged face keeps its neighbour's).
    pub source: Vec<usize>,
    /// Slivers merged into a neighbour.
    pub merged: usize,
    /// Slivers left out.
    pub left_out: usize,
    /// Their total area, mm².
    pub left_out_area: Real,
}

/// Whether a polygon is a sliver: area below `min_area` or width below `min_width`.
pub fn is_sliver(pts: &[Vec3], min_area: Real, min_width: Real) -> bool {
    let area = vector_area(pts).norm();
    let n = pts.len();
    let perimeter: Real = (0..n).map(|k| (pts[(k + 1) % n] - pts[k]).norm()).sum();
    area < min_area || perimeter <= 0.0 || 2.0 * area / perimeter < min_width
}

/// Merges or leaves out the slivers among the faces `candidate` marks (see the module
/// documentation; `forced` marks candidates that are slivers whatever their size, such as
/// pieces the joint inset would collapse); `planarity` is the tolerance a merged polygon must
/// meet.
pub fn resolve(
    mesh: &PolyMesh,
    candidate: &[bool],
    forced: &[bool],
    min_area: Real,
    min_width: Real,
    planarity: Real,
) -> Resolved {
    let mut faces: Vec<Option<Vec<usize>>> = mesh.faces.iter().cloned().map(Some).collect();
    let sliver: Vec<bool> = (0..mesh.faces.len())
        .map(|f| {
            candidate.get(f).copied().unwrap_or(false)
                && (forced.get(f).copied().unwrap_or(false)
                    || is_sliver(&mesh.face_points(f), min_area, min_width))
        })
        .collect();
    let mut owners: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
    for (f, face) in mesh.faces.iter().enumerate() {
        for k in 0..face.len() {
            let (a, b) = (face[k], face[(k + 1) % face.len()]);
            owners.entry((a.min(b), a.max(b))).or_default().push(f);
        }
    }
    let mut out = Resolved {
        mesh: PolyMesh::default(),
        source: Vec::new(),
        merged: 0,
        left_out: 0,
        left_out_area: 0.0,
    };
    let pts_of = |f: &[usize]| -> Vec<Vec3> { f.iter().map(|&i| mesh.vertices[i]).collect() };
    for s in 0..mesh.faces.len() {
        if !sliver[s] {
            continue;
        }
        let Some(sf) = faces[s].clone() else { continue };
        let m = sf.len();
        // Neighbours across each edge, longest edge first.
        let mut tries: Vec<(Real, usize, usize)> = (0..m)
            .filter_map(|k| {
                let (a, b) = (sf[k], sf[(k + 1) % m]);
                let n = owners
                    .get(&(a.min(b), a.max(b)))?
                    .iter()
                    .copied()
                    .find(|&g| g != s && faces[g].is_some() && !sliver[g])?;
                Some(((mesh.vertices[a] - mesh.vertices[b]).norm(), k, n))
            })
            .collect();
        tries.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
        let mut done = false;
        for (_, k, n) in tries {
            let (a, b) = (sf[k], sf[(k + 1) % m]);
            let nf = faces[n].as_ref().expect("a live neighbour");
            // The neighbour runs b → a; between them go the sliver's other vertices.
            let Some(j) = (0..nf.len()).find(|&j| nf[j] == b && nf[(j + 1) % nf.len()] == a) else {
                continue;
            };
            let mut merged = Vec::with_capacity(nf.len() + m - 2);
            for (i, &v) in nf.iter().enumerate() {
                merged.push(v);
                if i == j {
                    merged.extend((2..m).map(|d| sf[(k + d) % m]));
                }
            }
            let mut distinct = merged.clone();
            distinct.sort_unstable();
            distinct.dedup();
            if distinct.len() != merged.len() {
                continue;
            }
            let p = pts_of(&merged);
            let size = vector_area(&p).norm().sqrt();
            let shortest = (0..p.len())
                .map(|i| (p[(i + 1) % p.len()] - p[i]).norm())
                .fold(Real::INFINITY, Real::min);
            if polygon_planarity(&p) > planarity
                || angle_sum_defect(&p) > CONVEX
                || shortest.is_nan()
                || shortest <= 1e-6 * size
            {
                continue;
            }
            for d in 0..m {
                let (x, y) = (sf[d], sf[(d + 1) % m]);
                if let Some(o) = owners.get_mut(&(x.min(y), x.max(y))) {
                    o.retain(|&g| g != s);
                    if d != k {
                        o.push(n);
                    }
                }
            }
            faces[n] = Some(merged);
            faces[s] = None;
            out.merged += 1;
            done = true;
            break;
        }
        if !done {
            out.left_out += 1;
            out.left_out_area += vector_area(&pts_of(&sf)).norm();
            for d in 0..m {
                let (x, y) = (sf[d], sf[(d + 1) % m]);
                if let Some(o) = owners.get_mut(&(x.min(y), x.max(y))) {
                    o.retain(|&g| g != s);
                }
            }
            faces[s] = None;
        }
    }
    // Keep only the vertices the faces use, in order.
    let kept: Vec<(usize, Vec<usize>)> = faces
        .into_iter()
        .enumerate()
        .filter_map(|(f, face)| face.map(|x| (f, x)))
        .collect();
    let mut remap = vec![usize::MAX; mesh.vertices.len()];
    for (_, face) in &kept {
        for &v in face {
            remap[v] = 0;
        }
    }
    let mut vertices = Vec::new();
    for (i, p) in mesh.vertices.iter().enumerate() {
        if remap[i] == 0 {
            remap[i] = vertices.len();
            vertices.push(*p);
        }
    }
    let mut new_faces = Vec::with_capacity(kept.len());
    for (f, face) in kept {
        out.source.push(f);
        new_faces.push(face.iter().map(|&v| remap[v]).collect());
    }
    out.mesh = PolyMesh::new(vertices, new_faces);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_thin_piece_in_its_neighbours_plane_merges_and_one_out_of_it_is_left_out() {
        // Two unit squares side by side and a 0.01 wide strip beyond the second, all in z = 0.
        let v = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(2.01, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(2.0, 1.0, 0.0),
            Vec3::new(2.01, 1.0, 0.0),
        ];
        let faces = vec![vec![0, 1, 5, 4], vec![1, 2, 6, 5], vec![2, 3, 7, 6]];
        let m = PolyMesh::new(v.clone(), faces.clone());
        let r = resolve(&m, &[false, true, true], &[], 0.0, 0.05, 1e-5);
        assert_eq!((r.merged, r.left_out), (1, 0));
        assert_eq!(r.source, vec![0, 1]);
        assert_eq!(r.mesh.faces[1].len(), 6);
        r.mesh.validate().unwrap();
        let total: Real = (0..2)
            .map(|f| vector_area(&r.mesh.face_points(f)).norm())
            .sum();
        assert!((total - 2.01).abs() < 1e-12);
        // The strip bent out of the plane: no neighbour shares its plane, it is left out.
        let mut bent = v;
        bent[3].z = 0.01;
        bent[7].z = 0.01;
        let m = PolyMesh::new(bent, faces);
        let r = resolve(&m, &[false, true, true], &[], 0.0, 0.05, 1e-5);
        assert_eq!((r.merged, r.left_out), (0, 1));
        // The bent strip is 1 long and 0.01·√2 wide.
        assert!((r.left_out_area - 0.01 * std::f64::consts::SQRT_2).abs() < 1e-9);
        assert_eq!(r.source, vec![0, 1]);
        r.mesh.validate().unwrap();
    }

    #[test]
    fn width_and_area_make_a_sliver() {
        let strip = [
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1000.0, 0.0, 0.0),
            Vec3::new(1000.0, 10.0, 0.0),
            Vec3::new(0.0, 10.0, 0.0),
        ];
        assert!(is_sliver(&strip, 100.0, 24.0));
        assert!(!is_sliver(&strip, 100.0, 5.0));
        assert!(is_sliver(&strip, 20000.0, 5.0));
    }
}
