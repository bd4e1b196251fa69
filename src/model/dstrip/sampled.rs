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
