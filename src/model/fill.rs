//! Triangles over what a trimmed net leaves bare inside a height field's plan rectangle.
//!
//! A principal-line net cannot be regular around an umbilic (on the default wave canopy
//! three lie on the boundary), so even a net laid past the boundary and trimmed leaves
//! pockets there. Each pocket is bounded by a ragged chain of the mesh boundary between two
//! points on the curtain and by the stretch of the plan rectangle between them; it is cut
//! into triangles (always flat, so always a panel) whose corners are the chain's vertices
//! and points of the boundary curve at most a panel apart, lifted onto the surface. The
//! triangles share the chain's vertices, so the mesh stays watertight.

use crate::math::{Real, Vec3};
use crate::mesh::{PolyMesh, vector_area};
use std::collections::HashMap;

/// Points within this fraction of the rectangle's extent from a side count as on it; the
/// trimmed mesh puts its curtain points on the sides to round-off.
pub const ON_SIDE: Real = 1e-7;

/// Result of [`fill_pockets`].
#[derive(Debug, Clone, PartialEq)]
pub struct Filled {
    /// The mesh with the triangles appended after its faces.
    pub mesh: PolyMesh,
    /// Triangles added.
    pub triangles: usize,
    /// Their total area, mm².
    pub area: Real,
}

/// Fills the pockets between the boundary of `mesh` (already trimmed to the plan rectangle
/// `rect`) and the rectangle with triangles; `lift(x, y)` is the surface point over a plan
/// point, `spacing` the longest step along the rectangle, `min_area` the smallest triangle
/// kept.
pub fn fill_pockets(
    mesh: &PolyMesh,
    rect: ([Real; 2], [Real; 2]),
    lift: &dyn Fn(Real, Real) -> Vec3,
    spacing: Real,
    min_area: Real,
) -> Filled {
    let ([x0, x1], [y0, y1]) = rect;
    let eps = ON_SIDE * (x1 - x0).max(y1 - y0);
    let mut out = mesh.clone();
    out.grid = None;
    let mut filled = Filled {
        mesh: PolyMesh::default(),
        triangles: 0,
        area: 0.0,
    };
    // Orientation of the faces seen from above: triangles are made the same way round.
    let up: Real = (0..mesh.faces.len())
        .map(|f| vector_area(&mesh.face_points(f)).z)
        .sum();
    let up = if up >= 0.0 { 1.0 } else { -1.0 };
    let side_of = |p: &Vec3| -> Option<usize> {
        [
            (p.y - y0).abs(),
            (p.x - x1).abs(),
            (p.y - y1).abs(),
            (p.x - x0).abs(),
        ]
        .iter()
        .position(|&d| d <= eps)
    };
    let on_side = |p: &Vec3, s: usize| match s {
        0 => (p.y - y0).abs() <= eps,
        1 => (p.x - x1).abs() <= eps,
        2 => (p.y - y1).abs() <= eps,
        _ => (p.x - x0).abs() <= eps,
    };
    // Perimeter coordinate counter-clockwise from (x0, y0).
    let (w, h) = (x1 - x0, y1 - y0);
    let perimeter = 2.0 * (w + h);
    let t_of = |p: &Vec3| -> Real {
        if (p.y - y0).abs() <= eps {
            (p.x - x0).clamp(0.0, w)
        } else if (p.x - x1).abs() <= eps {
            w + (p.y - y0).clamp(0.0, h)
        } else if (p.y - y1).abs() <= eps {
            w + h + (x1 - p.x).clamp(0.0, w)
        } else {
            2.0 * w + h + (y1 - p.y).clamp(0.0, h)
        }
    };
    let at_t = |t: Real| -> (Real, Real) {
        let t = t.rem_euclid(perimeter);
        if t <= w {
            (x0 + t, y0)
        } else if t <= w + h {
            (x1, y0 + t - w)
        } else if t <= 2.0 * w + h {
            (x1 - (t - w - h), y1)
        } else {
            (x0, y1 - (t - 2.0 * w - h))
        }
    };
    let corners = [0.0, w, w + h, 2.0 * w + h];

    for loop_ in boundary_loops(mesh) {
        let curtain: Vec<bool> = loop_
            .iter()
            .map(|&v| side_of(&mesh.vertices[v]).is_some())
            .collect();
        let n = loop_.len();
        let Some(start) = curtain.iter().position(|&c| c) else {
            continue;
        };
        // Runs from one curtain vertex to the next that are not a curtain edge.
        let mut k = start;
        loop {
            let a = loop_[k];
            let mut chain = vec![a];
            let mut j = (k + 1) % n;
            while !curtain[j] {
                chain.push(loop_[j]);
                j = (j + 1) % n;
            }
            let b = loop_[j];
            let (pa, pb) = (mesh.vertices[a], mesh.vertices[b]);
            let along_side = chain.len() == 1 && (0..4).any(|s| on_side(&pa, s) && on_side(&pb, s));
            if !along_side && a != b {
                chain.push(b);
                // Back from b to a along the rectangle, against the mesh's own direction.
                let (ta, tb) = (t_of(&pa), t_of(&pb));
                let back = (up * (tb - ta)).rem_euclid(perimeter);
                let mut stops: Vec<Real> = corners
                    .iter()
                    .map(|&c| (up * (tb - c)).rem_euclid(perimeter))
                    .filter(|&d| d > eps && d < back - eps)
                    .collect();
                stops.push(back);
                stops.sort_by(|p, q| p.total_cmp(q));
                let mut polygon: Vec<usize> = chain.clone();
                let mut done = 0.0;
                for &stop in &stops {
                    let steps = ((stop - done) / spacing).ceil().max(1.0) as usize;
                    for s in 1..=steps {
                        let d = done + (stop - done) * s as Real / steps as Real;
                        if d >= back - eps {
                            break;
                        }
                        let (x, y) = at_t(tb - up * d);
                        out.vertices.push(lift(x, y));
                        polygon.push(out.vertices.len() - 1);
                    }
                    done = stop;
                }
                for tri in ear_clip(&out.vertices, &polygon, up) {
                    let area = vector_area(&tri.map(|i| out.vertices[i])).norm();
                    if area >= min_area {
                        out.faces.push(tri.to_vec());
                        filled.triangles += 1;
                        filled.area += area;
                    }
                }
            }
            k = j;
            if k == start {
                break;
            }
        }
    }
    split_long_edges(&mut out, mesh.faces.len(), lift, MAX_FILL_EDGE * spacing);
    let first = mesh.faces.len();
    let kept: Vec<Vec<usize>> = out.faces[first..]
        .iter()
        .filter(|f| {
            let p: Vec<Vec3> = f.iter().map(|&i| out.vertices[i]).collect();
            vector_area(&p).norm() >= min_area
        })
        .cloned()
        .collect();
    out.faces.truncate(first);
    out.faces.extend(kept);
    filled.triangles = out.faces.len() - mesh.faces.len();
    filled.area = (mesh.faces.len()..out.faces.len())
        .map(|f| vector_area(&out.face_points(f)).norm())
        .sum();
    // Drop lifted points no triangle kept.
    let used: std::collections::HashSet<usize> = out.faces.iter().flatten().copied().collect();
    let mut remap = vec![usize::MAX; out.vertices.len()];
    let mut vertices = Vec::new();
    for (i, p) in out.vertices.iter().enumerate() {
        if i < mesh.vertices.len() || used.contains(&i) {
            remap[i] = vertices.len();
            vertices.push(*p);
        }
    }
    for f in &mut out.faces {
        for i in f.iter_mut() {
            *i = remap[*i];
        }
    }
    out.vertices = vertices;
    filled.mesh = out;
    filled
}

/// Longest edge of a fill triangle, in panel sizes (`spacing`), unless it is an edge of the
/// net itself: longer edges are split at their midpoint lifted onto the surface, so the
/// triangles stay sheet-sized and follow the surface.
pub const MAX_FILL_EDGE: Real = 1.2;

/// Splits the longest edge of a fill triangle (faces from `first` on) while it is longer
/// than `limit`, in every fill triangle that uses it; edges of the net's own faces are left
/// whole, so the mesh stays watertight.
fn split_long_edges(
    mesh: &mut PolyMesh,
    first: usize,
    lift: &dyn Fn(Real, Real) -> Vec3,
    limit: Real,
) {
    let net: std::collections::HashSet<(usize, usize)> = mesh.faces[..first]
        .iter()
        .flat_map(|f| {
            (0..f.len()).map(move |k| {
                (
                    f[k].min(f[(k + 1) % f.len()]),
                    f[k].max(f[(k + 1) % f.len()]),
                )
            })
        })
        .collect();
    // Each pass splits every terminal edge that is too long and shares no triangle with an
    // edge split before it in the pass (longest first), so a pass is one sweep over the
    // triangles and the number of passes grows only with the log of the size ratio; the cap
    // bounds a run on bad input.
    for _ in 0..MAX_SPLIT_PASSES {
        // Only an edge that is the longest of every triangle using it is split (a terminal
        // edge of longest-edge bisection), so the splits end and shapes do not degrade; a
        // triangle whose longest edge belongs to the net stays.
        let mut owners: HashMap<(usize, usize), (Vec<usize>, usize, Real)> = HashMap::new();
        for (fi, f) in mesh.faces.iter().enumerate().skip(first) {
            let edges: Vec<((usize, usize), Real)> = (0..3)
                .map(|k| {
                    let (a, b) = (f[k], f[(k + 1) % 3]);
                    (
                        (a.min(b), a.max(b)),
                        (mesh.vertices[a] - mesh.vertices[b]).norm(),
                    )
                })
                .collect();
            let top = edges.iter().map(|e| e.1).fold(0.0, Real::max);
            for (e, l) in edges {
                let o = owners.entry(e).or_insert((Vec::new(), 0, l));
                o.0.push(fi);
                if l >= top {
                    o.1 += 1;
                }
            }
        }
        let mut candidates: Vec<((usize, usize), Vec<usize>, Real)> = owners
            .into_iter()
            .filter(|(e, (users, longest_for, l))| {
                users.len() == *longest_for && *l > limit && !net.contains(e)
            })
            .map(|(e, (users, _, l))| (e, users, l))
            .collect();
        if candidates.is_empty() {
            return;
        }
        candidates.sort_unstable_by(|a, b| b.2.total_cmp(&a.2).then(a.0.cmp(&b.0)));
        let mut touched = vec![false; mesh.faces.len()];
        let mut added = Vec::new();
        for ((a, b), users, _) in candidates {
            if users.iter().any(|&fi| touched[fi]) {
                continue;
            }
            let mid = 0.5 * (mesh.vertices[a] + mesh.vertices[b]);
            mesh.vertices.push(lift(mid.x, mid.y));
            let m = mesh.vertices.len() - 1;
            for fi in users {
                touched[fi] = true;
                let f = &mut mesh.faces[fi];
                let Some(k) = (0..3).find(|&k| {
                    let (p, q) = (f[k], f[(k + 1) % 3]);
                    (p, q) == (a, b) || (p, q) == (b, a)
                }) else {
                    continue;
                };
                let (p, q, r) = (f[k], f[(k + 1) % 3], f[(k + 2) % 3]);
                *f = vec![p, m, r];
                added.push(vec![m, q, r]);
            }
        }
        mesh.faces.extend(added);
    }
}

/// Passes of [`split_long_edges`] at most: each halves the longest fill edges, so 64 passes
/// cover any size ratio a layout can have.
const MAX_SPLIT_PASSES: usize = 64;

/// Boundary loops of `mesh`, each in the direction of its faces.
fn boundary_loops(mesh: &PolyMesh) -> Vec<Vec<usize>> {
    let mut directed: HashMap<(usize, usize), usize> = HashMap::new();
    for f in &mesh.faces {
        for k in 0..f.len() {
            *directed.entry((f[k], f[(k + 1) % f.len()])).or_default() += 1;
        }
    }
    let mut next: HashMap<usize, Vec<usize>> = HashMap::new();
    let mut edges: Vec<(usize, usize)> = directed
        .keys()
        .filter(|&&(a, b)| !directed.contains_key(&(b, a)))
        .copied()
        .collect();
    edges.sort_unstable();
    for &(a, b) in &edges {
        next.entry(a).or_default().push(b);
    }
    let mut loops = Vec::new();
    for &(a, _) in &edges {
        if next.get(&a).is_none_or(|n| n.is_empty()) {
            continue;
        }
        let mut lp = vec![a];
        let mut v = a;
        while let Some(b) = next.get_mut(&v).and_then(|n| n.pop()) {
            if b == a {
                break;
            }
            lp.push(b);
            v = b;
            if lp.len() > edges.len() {
                break;
            }
        }
        if lp.len() >= 2 {
            loops.push(lp);
        }
    }
    loops
}

/// Ears whose doubled area is below this times their perimeter squared are collinear.
const COLLINEAR: Real = 1e-9;

/// Triangles of the simple plan polygon `poly` (any orientation), each turning the way
/// `up` says seen from above; collinear runs are cut off last.
fn ear_clip(points: &[Vec3], poly: &[usize], up: Real) -> Vec<[usize; 3]> {
    let mut idx: Vec<usize> = poly.to_vec();
    let p2 = |i: usize| (points[i].x, points[i].y);
    let signed: Real = (0..idx.len())
        .map(|k| {
            let (a, b) = (p2(idx[k]), p2(idx[(k + 1) % idx.len()]));
            a.0 * b.1 - b.0 * a.1
        })
        .sum();
    if signed < 0.0 {
        idx.reverse();
    }
    let cross = |a: (Real, Real), b: (Real, Real), c: (Real, Real)| {
        (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0)
    };
    let perimeter2 = |a: usize, b: usize, c: usize| {
        let l = |p: usize, q: usize| (points[p] - points[q]).xy().norm();
        (l(a, b) + l(b, c) + l(c, a)).powi(2)
    };
    let mut tris = Vec::new();
    while idx.len() > 3 {
        let m = idx.len();
        let mut best: Option<(usize, Real)> = None;
        for k in 0..m {
            let (a, b, c) = (idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]);
            let (pa, pb, pc) = (p2(a), p2(b), p2(c));
            let area = cross(pa, pb, pc);
            let l = |p: (Real, Real), q: (Real, Real)| (p.0 - q.0).hypot(p.1 - q.1);
            let round = l(pa, pb) + l(pb, pc) + l(pc, pa);
            if area <= COLLINEAR * round * round {
                continue;
            }
            let blocked = idx.iter().any(|&q| {
                if q == a || q == b || q == c {
                    return false;
                }
                let pq = p2(q);
                // Points on an edge block it too: a chord through a chain vertex would
                // leave a T-junction.
                let tol = -COLLINEAR * round * round;
                cross(pa, pb, pq) >= tol && cross(pb, pc, pq) >= tol && cross(pc, pa, pq) >= tol
            });
            if blocked {
                continue;
            }
            // The fattest ear first: fewer slivers.
            let quality = area / (round * round);
            if best.is_none_or(|(_, q)| quality > q) {
                best = Some((k, quality));
            }
        }
        let Some((k, _)) = best else {
            break;
        };
        let m = idx.len();
        tris.push([idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]]);
        idx.remove(k);
    }
    if idx.len() == 3
        && cross(p2(idx[0]), p2(idx[1]), p2(idx[2]))
            > COLLINEAR * perimeter2(idx[0], idx[1], idx[2])
    {
        tris.push([idx[0], idx[1], idx[2]]);
    }
    if up < 0.0 {
        for t in &mut tris {
            t.swap(1, 2);
        }
    }
    tris
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_notch_in_a_grid_is_filled_watertight() {
        // A 4 × 2 grid over [0, 4] × [0, 2] with its corner cell and one edge cell missing.
        let mut m = PolyMesh::from_grid(2, 4, |r, c| Vec3::new(c as Real, r as Real, 0.0));
        m.faces.remove(7);
        m.faces.remove(1);
        m.grid = None;
        let f = fill_pockets(
            &m,
            ([0.0, 4.0], [0.0, 2.0]),
            &|x, y| Vec3::new(x, y, 0.0),
            0.5,
            1e-9,
        );
        let area: Real = (0..f.mesh.faces.len())
            .map(|k| vector_area(&f.mesh.face_points(k)).z)
            .sum();
        assert!((area - 8.0).abs() < 1e-9, "plan area {area}");
        assert!(f.triangles >= 4);
        f.mesh.validate().unwrap();
    }
}
