//! Flat triangles over everything a trimmed net leaves bare inside a height field's plan
//! rectangle: corner pockets and whole bays alike.
//!
//! A principal-line net on a freeform canopy can stop far short of the outline (lines that
//! circle a bump, lines that fan out), so the bare region is not a ragged strip along the
//! boundary but any set of regions between the net's outline and the rectangle. That region
//! is triangulated in plan by a constrained Delaunay triangulation: its constraints are the
//! net's boundary edges and the rectangle's sides (split at the net's curtain points and at
//! most `spacing` apart), with extra points on a `spacing` grid in the bare region away from
//! the net, every new point lifted onto the surface. Triangles are always flat, they use the
//! net's own boundary vertices (the mesh stays watertight), and the sides of the rectangle are
//! covered to the curtain.

use super::fill::Filled;
use crate::math::{Real, Vec3};
use crate::mesh::{PolyMesh, vector_area};
use spade::{ConstrainedDelaunayTriangulation, HasPosition, Point2, Triangulation};
use std::collections::HashMap;

/// Points within this fraction of the rectangle's extent from a side count as on it.
pub const ON_SIDE: Real = 1e-7;
/// Grid points closer than this many `spacing`s to the net's outline or a side are left out,
/// so that no triangle is much thinner than the net's own boundary edges allow.
const CLEARANCE: Real = 0.5;

#[derive(Debug, Clone, Copy)]
struct Node {
    at: Point2<Real>,
    id: usize,
}

impl HasPosition for Node {
    type Scalar = Real;
    fn position(&self) -> Point2<Real> {
        self.at
    }
}

/// Fills the bare parts of the plan rectangle `rect` around `mesh` (already trimmed to it)
/// with triangles; `plan(p)` gives a point's plan coordinates, `lift(u, v)` the surface point
/// over them, `spacing` the target edge length, `min_area` the smallest triangle kept.
/// Returns `None` when the net's outline crosses itself in plan (the triangulation would not
/// be valid), so the caller can keep the net as it is.
pub fn fill_bays(
    mesh: &PolyMesh,
    rect: ([Real; 2], [Real; 2]),
    plan: &dyn Fn(&Vec3) -> [Real; 2],
    lift: &dyn Fn(Real, Real) -> Vec3,
    spacing: Real,
    min_area: Real,
) -> Option<(Filled, Vec<usize>)> {
    let ([u0, u1], [v0, v1]) = rect;
    let (w, h) = (u1 - u0, v1 - v0);
    if !(w > 0.0 && h > 0.0 && spacing > 0.0) {
        return None;
    }
    let eps = ON_SIDE * w.max(h);
    let q: Vec<[Real; 2]> = mesh.vertices.iter().map(plan).collect();
    // A net that overlaps itself in plan (lines circling a bump) keeps one layer: faces
    // nearest the middle first, every face overlapping a kept one left out (its area is
    // filled with triangles instead).
    let kept = plan_once(mesh, &q, [(u0 + u1) / 2.0, (v0 + v1) / 2.0]);
    let net = PolyMesh::new(
        mesh.vertices.clone(),
        kept.iter().map(|&f| mesh.faces[f].clone()).collect(),
    );
    let mesh = &net;
    // Boundary edges in their faces' direction.
    let mut directed: HashMap<(usize, usize), usize> = HashMap::new();
    for f in &mesh.faces {
        for k in 0..f.len() {
            *directed.entry((f[k], f[(k + 1) % f.len()])).or_default() += 1;
        }
    }
    let mut boundary: Vec<(usize, usize)> = directed
        .keys()
        .filter(|&&(a, b)| !directed.contains_key(&(b, a)))
        .copied()
        .collect();
    boundary.sort_unstable();
    // Orientation of the faces in plan: triangles are made the same way round.
    let up: Real = mesh
        .faces
        .iter()
        .map(|f| {
            let n = f.len();
            (0..n)
                .map(|k| {
                    let (a, b) = (q[f[k]], q[f[(k + 1) % n]]);
                    a[0] * b[1] - b[0] * a[1]
                })
                .sum::<Real>()
        })
        .sum();
    let up = if up >= 0.0 { 1.0 } else { -1.0 };

    let mut out = mesh.clone();
    out.grid = None;
    let mut nodes: Vec<Node> = Vec::new();
    let mut node_of: HashMap<usize, usize> = HashMap::new();
    let mut add_vertex = |v: usize, nodes: &mut Vec<Node>| -> usize {
        *node_of.entry(v).or_insert_with(|| {
            nodes.push(Node {
                at: Point2::new(q[v][0], q[v][1]),
                id: v,
            });
            nodes.len() - 1
        })
    };
    let mut edges: Vec<[usize; 2]> = Vec::new();
    for &(a, b) in &boundary {
        let (na, nb) = (add_vertex(a, &mut nodes), add_vertex(b, &mut nodes));
        edges.push([na, nb]);
    }
    // The rectangle's sides: its corners, the net's points on them, and points between at
    // most `spacing` apart; consecutive points are joined by constraints.
    let perimeter = 2.0 * (w + h);
    let t_of = |p: [Real; 2]| -> Option<Real> {
        if (p[1] - v0).abs() <= eps {
            Some((p[0] - u0).clamp(0.0, w))
        } else if (p[0] - u1).abs() <= eps {
            Some(w + (p[1] - v0).clamp(0.0, h))
        } else if (p[1] - v1).abs() <= eps {
            Some(w + h + (u1 - p[0]).clamp(0.0, w))
        } else if (p[0] - u0).abs() <= eps {
            Some(2.0 * w + h + (v1 - p[1]).clamp(0.0, h))
        } else {
            None
        }
    };
    let at_t = |t: Real| -> [Real; 2] {
        let t = t.clamp(0.0, perimeter);
        if t <= w {
            [u0 + t, v0]
        } else if t <= w + h {
            [u1, v0 + t - w]
        } else if t <= 2.0 * w + h {
            [u1 - (t - w - h), v1]
        } else {
            [u0, v1 - (t - 2.0 * w - h)]
        }
    };
    // (perimeter position, node) of every point on the sides.
    let mut on_sides: Vec<(Real, usize)> = node_of
        .iter()
        .filter_map(|(&v, &n)| t_of(q[v]).map(|t| (t, n)))
        .collect();
    let mut new_points: Vec<[Real; 2]> = Vec::new();
    for t in [0.0, w, w + h, 2.0 * w + h] {
        if !on_sides.iter().any(|&(s, _)| (s - t).abs() <= eps) {
            let p = at_t(t);
            nodes.push(Node {
                at: Point2::new(p[0], p[1]),
                id: usize::MAX - new_points.len(),
            });
            new_points.push(p);
            on_sides.push((t, nodes.len() - 1));
        }
    }
    on_sides.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    on_sides.dedup_by(|b, a| (a.0 - b.0).abs() <= eps);
    let net_edges: std::collections::HashSet<(usize, usize)> =
        edges.iter().map(|&[a, b]| (a.min(b), a.max(b))).collect();
    let m = on_sides.len();
    for k in 0..m {
        let (ta, na) = on_sides[k];
        let (tb, nb) = on_sides[(k + 1) % m];
        let tb = if k + 1 == m { tb + perimeter } else { tb };
        // A net edge along the side is its own constraint and gets no points.
        let steps = if net_edges.contains(&(na.min(nb), na.max(nb))) {
            1
        } else {
            ((tb - ta) / spacing).ceil().max(1.0) as usize
        };
        let mut prev = na;
        for s in 1..steps {
            let p = at_t((ta + (tb - ta) * s as Real / steps as Real).rem_euclid(perimeter));
            nodes.push(Node {
                at: Point2::new(p[0], p[1]),
                id: usize::MAX - new_points.len(),
            });
            new_points.push(p);
            edges.push([prev, nodes.len() - 1]);
            prev = nodes.len() - 1;
        }
        edges.push([prev, nb]);
    }
    // Inside the net's outline (even-odd over its boundary edges).
    let segs: Vec<([Real; 2], [Real; 2])> = boundary.iter().map(|&(a, b)| (q[a], q[b])).collect();
    let inside_net = |p: [Real; 2]| {
        let mut inside = false;
        for &(a, b) in &segs {
            if (a[1] > p[1]) != (b[1] > p[1]) {
                let x = a[0] + (p[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                if x > p[0] {
                    inside = !inside;
                }
            }
        }
        inside
    };
    let near_net = |p: [Real; 2], d: Real| {
        segs.iter().any(|&(a, b)| {
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let l2 = ex * ex + ey * ey;
            let t = if l2 > 0.0 {
                (((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / l2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let (dx, dy) = (a[0] + t * ex - p[0], a[1] + t * ey - p[1]);
            dx * dx + dy * dy < d * d
        })
    };
    let (nu, nv) = (
        (w / spacing).round().max(1.0) as usize,
        (h / spacing).round().max(1.0) as usize,
    );
    let clearance = CLEARANCE * spacing;
    for i in 1..nu {
        for j in 1..nv {
            let p = [
                u0 + w * i as Real / nu as Real,
                v0 + h * j as Real / nv as Real,
            ];
            let side = (p[0] - u0).min(u1 - p[0]).min(p[1] - v0).min(v1 - p[1]);
            if side < clearance || inside_net(p) || near_net(p, clearance) {
                continue;
            }
            nodes.push(Node {
                at: Point2::new(p[0], p[1]),
                id: usize::MAX - new_points.len(),
            });
            new_points.push(p);
        }
    }
    let n_nodes = nodes.len();
    let n_edges = {
        let mut e: Vec<[usize; 2]> = edges.iter().map(|&[a, b]| [a.min(b), a.max(b)]).collect();
        e.sort_unstable();
        e.dedup();
        e.len()
    };
    let mut conflicts = 0usize;
    let cdt: ConstrainedDelaunayTriangulation<Node> =
        ConstrainedDelaunayTriangulation::try_bulk_load_cdt(nodes, edges, |_| conflicts += 1)
            .ok()?;
    if conflicts > 0 || cdt.num_vertices() != n_nodes || cdt.num_constraints() != n_edges {
        return None;
    }
    // New points become vertices as triangles use them.
    let mut new_vertex: HashMap<usize, usize> = HashMap::new();
    let mut tris: Vec<[usize; 3]> = Vec::new();
    for f in cdt.inner_faces() {
        let [a, b, c] = f.vertices().map(|v| v.data().id);
        let pos = f.positions();
        let centroid = [
            (pos[0].x + pos[1].x + pos[2].x) / 3.0,
            (pos[0].y + pos[1].y + pos[2].y) / 3.0,
        ];
        if inside_net(centroid) {
            continue;
        }
        let area2 = (pos[1].x - pos[0].x) * (pos[2].y - pos[0].y)
            - (pos[2].x - pos[0].x) * (pos[1].y - pos[0].y);
        if area2.abs() <= eps * eps {
            continue;
        }
        tris.push(if area2 * up > 0.0 {
            [a, b, c]
        } else {
            [a, c, b]
        });
    }
    let mut filled = Filled {
        mesh: PolyMesh::default(),
        triangles: 0,
        area: 0.0,
    };
    for tri in tris {
        let idx = tri.map(|id| {
            if id < mesh.vertices.len() {
                id
            } else {
                *new_vertex.entry(id).or_insert_with(|| {
                    let p = new_points[usize::MAX - id];
                    out.vertices.push(lift(p[0], p[1]));
                    out.vertices.len() - 1
                })
            }
        });
        let area = vector_area(&idx.map(|i| out.vertices[i])).norm();
        if area >= min_area {
            out.faces.push(idx.to_vec());
            filled.triangles += 1;
            filled.area += area;
        }
    }
    // Drop lifted points no kept triangle uses.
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
    Some((filled, kept))
}

/// Faces of `mesh` kept so that no two overlap in plan (`q`: plan coordinates of the
/// vertices), nearest `centre` first; in index order.
fn plan_once(mesh: &PolyMesh, q: &[[Real; 2]], centre: [Real; 2]) -> Vec<usize> {
    let polys: Vec<Vec<[Real; 2]>> = mesh
        .faces
        .iter()
        .map(|f| f.iter().map(|&i| q[i]).collect())
        .collect();
    let bbox = |p: &[[Real; 2]]| {
        let mut lo = [Real::INFINITY; 2];
        let mut hi = [Real::NEG_INFINITY; 2];
        for x in p {
            for k in 0..2 {
                lo[k] = lo[k].min(x[k]);
                hi[k] = hi[k].max(x[k]);
            }
        }
        (lo, hi)
    };
    let boxes: Vec<([Real; 2], [Real; 2])> = polys.iter().map(|p| bbox(p)).collect();
    let cell = boxes
        .iter()
        .map(|(lo, hi)| (hi[0] - lo[0]).max(hi[1] - lo[1]))
        .filter(|s| s.is_finite() && *s > 0.0)
        .sum::<Real>()
        / boxes.len().max(1) as Real;
    if cell.is_nan() || cell <= 0.0 {
        return (0..mesh.faces.len()).collect();
    }
    let key = |x: Real, y: Real| ((x / cell).floor() as i64, (y / cell).floor() as i64);
    let mut order: Vec<usize> = (0..mesh.faces.len()).collect();
    let dist = |f: usize| {
        let (lo, hi) = boxes[f];
        ((lo[0] + hi[0]) / 2.0 - centre[0]).hypot((lo[1] + hi[1]) / 2.0 - centre[1])
    };
    order.sort_by(|&a, &b| dist(a).total_cmp(&dist(b)).then(a.cmp(&b)));
    let mut buckets: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    let mut kept = Vec::new();
    for f in order {
        let (lo, hi) = boxes[f];
        let (k0, k1) = (key(lo[0], lo[1]), key(hi[0], hi[1]));
        let mut clash = false;
        'search: for i in k0.0..=k1.0 {
            for j in k0.1..=k1.1 {
                for &g in buckets.get(&(i, j)).map_or(&[][..], |v| &v[..]) {
                    let (glo, ghi) = boxes[g];
                    if glo[0] > hi[0] || ghi[0] < lo[0] || glo[1] > hi[1] || ghi[1] < lo[1] {
                        continue;
                    }
                    if overlap(&mesh.faces[f], &polys[f], &mesh.faces[g], &polys[g]) {
                        clash = true;
                        break 'search;
                    }
                }
            }
        }
        if clash {
            continue;
        }
        for i in k0.0..=k1.0 {
            for j in k0.1..=k1.1 {
                buckets.entry((i, j)).or_default().push(f);
            }
        }
        kept.push(f);
    }
    kept.sort_unstable();
    kept
}

/// Whether two faces' plan polygons overlap: an edge of one properly crosses an edge of the
/// other (edges sharing a vertex excepted), or a vertex of one not in the other lies inside it.
fn overlap(fa: &[usize], pa: &[[Real; 2]], fb: &[usize], pb: &[[Real; 2]]) -> bool {
    let cross = |o: [Real; 2], a: [Real; 2], b: [Real; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let (na, nb) = (pa.len(), pb.len());
    for i in 0..na {
        let (a0, a1) = (fa[i], fa[(i + 1) % na]);
        for j in 0..nb {
            let (b0, b1) = (fb[j], fb[(j + 1) % nb]);
            if a0 == b0 || a0 == b1 || a1 == b0 || a1 == b1 {
                continue;
            }
            let (p, p2, r, r2) = (pa[i], pa[(i + 1) % na], pb[j], pb[(j + 1) % nb]);
            let (d1, d2) = (cross(r, r2, p), cross(r, r2, p2));
            let (d3, d4) = (cross(p, p2, r), cross(p, p2, r2));
            if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
                return true;
            }
        }
    }
    let inside = |x: [Real; 2], poly: &[[Real; 2]]| {
        let mut c = false;
        for k in 0..poly.len() {
            let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
            if (a[1] > x[1]) != (b[1] > x[1]) {
                let t = a[0] + (x[1] - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                if t > x[0] {
                    c = !c;
                }
            }
        }
        c
    };
    fa.iter()
        .zip(pa)
        .any(|(v, &x)| !fb.contains(v) && inside(x, pb))
        || fb
            .iter()
            .zip(pb)
            .any(|(v, &x)| !fa.contains(v) && inside(x, pa))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(p: &Vec3) -> [Real; 2] {
        [p.x, p.y]
    }

    #[test]
    fn a_net_far_from_the_outline_is_surrounded_by_triangles_covering_the_rectangle() {
        // A 2 × 2 net in the middle of a 10 × 6 rectangle, on a tilted plane.
        let lift = |x: Real, y: Real| Vec3::new(x, y, 0.1 * x + 0.2 * y);
        let m = PolyMesh::from_grid(2, 2, |r, c| lift(4.0 + c as Real, 2.0 + r as Real));
        let (f, kept) = fill_bays(&m, ([0.0, 10.0], [0.0, 6.0]), &plan, &lift, 1.0, 1e-9).unwrap();
        assert_eq!(kept, vec![0, 1, 2, 3]);
        f.mesh.validate().unwrap();
        let plan_area: Real = (0..f.mesh.faces.len())
            .map(|k| vector_area(&f.mesh.face_points(k)).z)
            .sum();
        assert!((plan_area - 60.0).abs() < 1e-9, "{plan_area}");
        // Every face the same way round, the net's faces kept first and as they were.
        assert_eq!(&f.mesh.faces[..4], &m.faces[..]);
        for k in 0..f.mesh.faces.len() {
            assert!(vector_area(&f.mesh.face_points(k)).z > 0.0);
        }
        // Watertight: edges used once lie on the rectangle.
        for ((a, b), fs) in f.mesh.edge_faces() {
            if fs.len() == 1 {
                let on = |p: Vec3| {
                    p.x.abs() < 1e-9
                        || (p.x - 10.0).abs() < 1e-9
                        || p.y.abs() < 1e-9
                        || (p.y - 6.0).abs() < 1e-9
                };
                assert!(on(f.mesh.vertices[a]) && on(f.mesh.vertices[b]));
            }
        }
        // Triangles stay near the spacing.
        for k in 4..f.mesh.faces.len() {
            let p = f.mesh.face_points(k);
            for i in 0..3 {
                assert!((p[i] - p[(i + 1) % 3]).norm() < 2.0);
            }
        }
    }

    #[test]
    fn a_net_reaching_a_side_shares_its_curtain_points() {
        // A 2 × 3 net touching the bottom side y = 0.
        let lift = |x: Real, y: Real| Vec3::new(x, y, 0.0);
        let m = PolyMesh::from_grid(2, 3, |r, c| lift(1.0 + c as Real, r as Real));
        let (f, _) = fill_bays(&m, ([0.0, 6.0], [0.0, 5.0]), &plan, &lift, 1.0, 1e-9).unwrap();
        f.mesh.validate().unwrap();
        let plan_area: Real = (0..f.mesh.faces.len())
            .map(|k| vector_area(&f.mesh.face_points(k)).z)
            .sum();
        assert!((plan_area - 30.0).abs() < 1e-9, "{plan_area}");
        for ((a, b), fs) in f.mesh.edge_faces() {
            if fs.len() == 1 {
                let (p, q) = (f.mesh.vertices[a], f.mesh.vertices[b]);
                let on = |p: Vec3| {
                    p.x.abs() < 1e-9
                        || (p.x - 6.0).abs() < 1e-9
                        || p.y.abs() < 1e-9
                        || (p.y - 5.0).abs() < 1e-9
                };
                assert!(on(p) && on(q), "{p:?} {q:?}");
            }
        }
    }
}
