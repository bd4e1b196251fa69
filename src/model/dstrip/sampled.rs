//! A strip model sampled for its outputs: strip `k` at the parameters of
//! [`StripModel::grid`] over its range (the samples `g / count` of `[0, 1]` inside it, and its
//! ends), both curves at the same ones; every curve at the union of its strips' samples,
//! shared by the strips on either side; and the match marks of every curve, shared by the
//! strips on either side of it.

use super::StripModel;
use crate::math::{Real, Vec3};
use crate::mesh::PolyMesh;

/// Parameters closer than this are one sample.
const SAME: Real = 1e-12;

/// Per active curve: its sample parameters (ascending), the union of its strips'.
fn curve_samples(model: &StripModel, count: usize) -> Vec<Vec<Real>> {
    let mut out: Vec<Vec<Real>> = vec![Vec::new(); model.curves.len()];
    for s in &model.strips {
        let us = model.grid(s.range, count);
        out[s.a].extend(&us);
        out[s.b].extend(&us);
    }
    for us in &mut out {
        us.sort_by(Real::total_cmp);
        us.dedup_by(|x, y| (*x - *y).abs() <= SAME);
    }
    out
}

/// Index of `u` in the ascending `us` (which holds it).
fn index_of(us: &[Real], u: Real) -> usize {
    let i = us.partition_point(|&x| x < u - SAME);
    i.min(us.len() - 1)
}

/// The sampled model as quads: the vertices of every active curve, then per strip its quads
/// (ruling `s` to ruling `s + 1`) in order along it. Returns the mesh and each strip's faces.
pub fn strip_mesh(model: &StripModel, count: usize) -> (PolyMesh, Vec<Vec<usize>>) {
    let samples = curve_samples(model, count);
    let mut mesh = PolyMesh::default();
    let mut base = vec![0; model.curves.len()];
    for (i, us) in samples.iter().enumerate() {
        base[i] = mesh.vertices.len();
        mesh.vertices.extend(model.polyline(i, us));
    }
    let vertex = |i: usize, u: Real| base[i] + index_of(&samples[i], u);
    let mut faces = Vec::with_capacity(model.strips());
    for s in &model.strips {
        let us = model.grid(s.range, count);
        let mut mine = Vec::with_capacity(us.len() - 1);
        for w in us.windows(2) {
            mine.push(mesh.faces.len());
            mesh.faces.push(vec![
                vertex(s.a, w[0]),
                vertex(s.a, w[1]),
                vertex(s.b, w[1]),
                vertex(s.b, w[0]),
            ]);
        }
        faces.push(mine);
    }
    (mesh, faces)
}

/// Cumulative length along a polyline.
fn cumulative(p: &[Vec3]) -> Vec<Real> {
    let mut arc = vec![0.0];
    for w in p.windows(2) {
        arc.push(arc[arc.len() - 1] + (w[1] - w[0]).norm());
    }
    arc
}

/// Per strip, the arc lengths (mm, from the strip's own start along its boundary polyline of
/// [`StripModel::strip_boundaries`]) of its match marks on curves `a` and `b`. On every
/// curve the marks are laid once: at every end of a strip on it, and in equal steps of at
/// most `spacing` between two such ends, by arc length along the curve's samples; each strip
/// takes those within its range (scaled onto its own polyline, whose samples may be fewer:
/// the two lengths differ by the sampling accuracy). So both strips on a shared curve have
/// their marks at the same points of it, at both ends of each and at most `spacing` apart.
pub fn match_marks(model: &StripModel, count: usize, spacing: Real) -> Vec<[Vec<Real>; 2]> {
    let samples = curve_samples(model, count);
    let arcs: Vec<Vec<Real>> = samples
        .iter()
        .enumerate()
        .map(|(i, us)| cumulative(&model.polyline(i, us)))
        .collect();
    let marks: Vec<Vec<Real>> = (0..model.curves.len())
        .map(|i| {
            if samples[i].is_empty() {
                return Vec::new();
            }
            let mut ends: Vec<usize> = model
                .strips
                .iter()
                .filter(|s| s.a == i || s.b == i)
                .flat_map(|s| s.range)
                .map(|u| index_of(&samples[i], u))
                .collect();
            ends.sort_unstable();
            ends.dedup();
            let arc = &arcs[i];
            let mut m = vec![arc[ends[0]]];
            for w in ends.windows(2) {
                let (x, y) = (arc[w[0]], arc[w[1]]);
                let steps = ((y - x) / spacing).ceil().max(1.0) as usize;
                m.extend((1..=steps).map(|t| x + (y - x) * t as Real / steps as Real));
            }
            m
        })
        .collect();
    model
        .strips
        .iter()
        .enumerate()
        .map(|(k, s)| {
            let (pa, pb) = model.strip_boundaries(k, count);
            let own = [pa, pb].map(|p| *cumulative(&p).last().expect("two samples"));
            let mut side = 0;
            [s.a, s.b].map(|i| {
                let arc = &arcs[i];
                let x = arc[index_of(&samples[i], s.range[0])];
                let y = arc[index_of(&samples[i], s.range[1])];
                let scale = own[side] / (y - x).max(Real::MIN_POSITIVE);
                side += 1;
                let tol = 1e-9 * y.max(1.0);
                marks[i]
                    .iter()
                    .filter(|&&m| m >= x - tol && m <= y + tol)
                    .map(|m| ((m - x) * scale).clamp(0.0, own[side - 1]))
                    .collect()
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::dstrip::Strip;

    /// Three curves on a cylinder of radius 4 m (rows around its axis), the lower strip over
    /// `[0.1, 0.7]`, the upper over `[0.3, 1.0]`.
    fn staggered() -> StripModel {
        let n = 10;
        let curve = |x: Real| -> Vec<Vec3> {
            (0..n)
                .map(|j| {
                    let t = 0.15 * (j as Real - 1.0);
                    Vec3::new(x, 4000.0 * t.sin(), 4000.0 * t.cos())
                })
                .collect()
        };
        StripModel {
            curves: vec![curve(0.0), curve(800.0), curve(1500.0)],
            strips: vec![
                Strip {
                    a: 0,
                    b: 1,
                    range: [0.1, 0.7],
                },
                Strip {
                    a: 1,
                    b: 2,
                    range: [0.3, 1.0],
                },
            ],
        }
    }

    /// The 3D point at arc length `s` along a polyline.
    fn at_arc(p: &[Vec3], s: Real) -> Vec3 {
        let arc = cumulative(p);
        let k = arc.partition_point(|&a| a < s).clamp(1, p.len() - 1);
        let t = ((s - arc[k - 1]) / (arc[k] - arc[k - 1])).clamp(0.0, 1.0);
        p[k - 1] + (p[k] - p[k - 1]) * t
    }

    #[test]
    fn both_strips_on_a_shared_curve_have_their_marks_at_the_same_points() {
        let m = staggered();
        let count = m.fabrication_samples(1e-6);
        let marks = match_marks(&m, count, 500.0);
        let (_, upper_a) = m.strip_boundaries(0, count);
        let (lower_b, _) = m.strip_boundaries(1, count);
        let on = |p: &[Vec3], arcs: &[Real]| -> Vec<Vec3> {
            arcs.iter().map(|&s| at_arc(p, s)).collect()
        };
        // Curve 1 is side b of strip 0 and side a of strip 1.
        let below = on(&upper_a, &marks[0][1]);
        let above = on(&lower_b, &marks[1][0]);
        // Strip 0's marks from u = 0.3 on, and strip 1's up to u = 0.7, are the same points.
        let overlap = |p: &Vec3| {
            let y0 = m.eval(1, 0.3).0.y - 0.01;
            let y1 = m.eval(1, 0.7).0.y + 0.01;
            (y0..=y1).contains(&p.y)
        };
        let a: Vec<&Vec3> = below.iter().filter(|p| overlap(p)).collect();
        let b: Vec<&Vec3> = above.iter().filter(|p| overlap(p)).collect();
        assert!(a.len() >= 3, "{a:?}");
        assert_eq!(a.len(), b.len());
        for (p, q) in a.iter().zip(&b) {
            assert!((*p - *q).norm() < 1e-3, "{p} vs {q}");
        }
        // Every strip has a mark at both ends of both sides and none more than 500 mm apart.
        for (k, sides) in marks.iter().enumerate() {
            let (pa, pb) = m.strip_boundaries(k, count);
            for (p, arcs) in [(pa, &sides[0]), (pb, &sides[1])] {
                let total = *cumulative(&p).last().unwrap();
                assert!(arcs[0].abs() < 1e-9 && (arcs[arcs.len() - 1] - total).abs() < 1e-9);
                assert!(
                    arcs.windows(2).all(|w| w[1] - w[0] <= 500.0 + 1e-6),
                    "{arcs:?}"
                );
            }
        }
        // The sampled mesh: each strip's quads between its own curves' shared vertices.
        let (mesh, faces) = strip_mesh(&m, count);
        assert_eq!(faces.len(), 2);
        let f0 = &mesh.faces[faces[0][0]];
        assert!((mesh.vertices[f0[0]] - m.eval(0, 0.1).0).norm() < 1e-9);
        let f1 = &mesh.faces[faces[1][0]];
        assert!((mesh.vertices[f1[0]] - m.eval(1, 0.3).0).norm() < 1e-9);
    }

    #[test]
    fn a_staggered_model_solves_and_subdivides_per_strip() {
        let m = staggered();
        // Held: the control points of curve 0 beyond its strip's range.
        let held = m.inactive_controls();
        assert!(held[9] && !held[1 + 10]);
        let (fine, moved) = m.subdivide_map();
        assert_eq!(moved, vec![0, 2, 4]);
        assert_eq!((fine.curves.len(), fine.strips()), (5, 4));
        assert_eq!(fine.strips[1].range, [0.1, 0.7]);
        // The old curves keep their shape.
        for u in [0.35, 0.5, 0.65] {
            assert!((fine.eval(2, u).0 - m.eval(1, u).0).norm() < 1e-9);
        }
        // The inserted curve of strip 0 runs halfway between its curves over its range.
        let mid = fine.eval(1, 0.4).0;
        let half = (m.eval(0, 0.4).0 + m.eval(1, 0.4).0) * 0.5;
        assert!((mid - half).norm() < 1e-6, "{mid} vs {half}");
    }
}
