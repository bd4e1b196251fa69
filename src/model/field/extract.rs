//! The net read off the position field: vertices whose lattice points coincide are one net
//! vertex (at the mean of their points), neighbours one lattice step apart give a net edge, and
//! the faces are the loops of the net graph around each vertex's edges in their turning order
//! on the surface. Loops of three to six edges that turn with the surface become faces; the
//! others are the open border of the net (outside the grown surface) and are left out.

use super::Prepared;
use super::position::{agreeing_points, turned_towards};
use crate::math::{Real, Vec3};
use crate::mesh::{PolyMesh, vector_area};
use std::collections::{BTreeSet, HashMap, HashSet};

/// Least area of a face, in panel areas: a smaller loop is two lattice points met in one
/// place, not a panel.
const MIN_AREA: Real = 1e-3;

/// Longest face loop kept as one face: irregular faces beside singularities have up to six
/// sides.
const MAX_SIDES: usize = 6;
/// Longest loop kept at all: a loop of seven to this many sides is a hole the lattice left
/// where the field turns sharply; it is filled with a fan of triangles about its centre, so
/// the net covers it.
const MAX_HOLE: usize = 16;

fn find(parent: &mut [usize], mut v: usize) -> usize {
    while parent[v] != v {
        parent[v] = parent[parent[v]];
        v = parent[v];
    }
    v
}

/// The quad-dominant net of a position field `o` at spacing `h` over `mesh`, with the cross
/// field `cross`.
pub fn extract(mesh: &Prepared, cross: &[Vec3], o: &[Vec3], h: Real) -> PolyMesh {
    let n = mesh.points.len();
    let mut parent: Vec<usize> = (0..n).collect();
    let mut steps: Vec<(usize, usize)> = Vec::new();
    for i in 0..n {
        for &j in &mesh.neighbours[i] {
            if j <= i {
                continue;
            }
            let qj = turned_towards(&cross[j], &mesh.normals[j], &cross[i]);
            let (a, b, si, sj) = agreeing_points(
                &mesh.points[i],
                &mesh.normals[i],
                &cross[i],
                &o[i],
                &mesh.points[j],
                &mesh.normals[j],
                &qj,
                &o[j],
                h,
            );
            if (a - b).norm() > 0.3 * h {
                continue;
            }
            let d = [si[0] - sj[0], si[1] - sj[1]];
            match d[0].abs() + d[1].abs() {
                0 => {
                    let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
                    if ri != rj {
                        parent[ri.max(rj)] = ri.min(rj);
                    }
                }
                1 => steps.push((i, j)),
                _ => {}
            }
        }
    }
    // Net vertices: one per cluster, numbered in order of their smallest member.
    let mut index = vec![usize::MAX; n];
    let mut sum: Vec<Vec3> = Vec::new();
    let mut normal: Vec<Vec3> = Vec::new();
    let mut count: Vec<Real> = Vec::new();
    let mut cluster = vec![0usize; n];
    for v in 0..n {
        let r = find(&mut parent, v);
        if index[r] == usize::MAX {
            index[r] = sum.len();
            sum.push(Vec3::zeros());
            normal.push(Vec3::zeros());
            count.push(0.0);
        }
        let c = index[r];
        cluster[v] = c;
        sum[c] += o[v];
        normal[c] += mesh.normals[v];
        count[c] += 1.0;
    }
    let mut points: Vec<Vec3> = sum.iter().zip(&count).map(|(s, c)| s / *c).collect();
    let mut normals: Vec<Vec3> = normal.iter().map(|v| v.normalize()).collect();
    let m = points.len();
    let mut adjacency: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); m];
    for &(i, j) in &steps {
        let (a, b) = (cluster[i], cluster[j]);
        if a != b {
            adjacency[a].insert(b);
            adjacency[b].insert(a);
        }
    }
    // Neighbours of each net vertex in counter-clockwise order about its normal.
    let rotation: Vec<Vec<usize>> = (0..m)
        .map(|c| {
            let nrm = normals[c];
            let t = super::curvature::tangent_of(&nrm);
            let b = nrm.cross(&t);
            let mut around: Vec<(Real, usize)> = adjacency[c]
                .iter()
                .map(|&d| {
                    let e = points[d] - points[c];
                    (e.dot(&b).atan2(e.dot(&t)), d)
                })
                .collect();
            around.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            around.into_iter().map(|(_, d)| d).collect()
        })
        .collect();
    let position: Vec<HashMap<usize, usize>> = rotation
        .iter()
        .map(|r| r.iter().enumerate().map(|(k, &d)| (d, k)).collect())
        .collect();
    let mut used: HashMap<(usize, usize), bool> = HashMap::new();
    let mut faces: Vec<Vec<usize>> = Vec::new();
    for a in 0..m {
        for &b in &rotation[a] {
            if used.contains_key(&(a, b)) {
                continue;
            }
            // Walk the loop left of a → b: at each vertex turn to the neighbour just
            // clockwise of the one arrived from.
            let mut face = vec![a];
            let (mut from, mut at) = (a, b);
            let mut closed = false;
            for _ in 0..=MAX_HOLE {
                used.insert((from, at), true);
                if at == a {
                    closed = true;
                    break;
                }
                face.push(at);
                let ring = &rotation[at];
                let k = position[at][&from];
                let next = ring[(k + ring.len() - 1) % ring.len()];
                from = at;
                at = next;
            }
            if !closed || face.len() < 3 || face.len() > MAX_HOLE {
                continue;
            }
            let distinct: BTreeSet<usize> = face.iter().copied().collect();
            if distinct.len() != face.len() {
                continue;
            }
            let pts: Vec<Vec3> = face.iter().map(|&v| points[v]).collect();
            let up: Vec3 = face.iter().map(|&v| normals[v]).sum();
            // Turned against the surface, or of no area (two lattice points met in one place).
            if vector_area(&pts).dot(&up.normalize()) <= MIN_AREA * h * h {
                continue;
            }
            if face.len() <= MAX_SIDES {
                if convex(&pts, &up) {
                    faces.push(face);
                } else {
                    // A corner turned inward (a lattice point pulled across its neighbours'
                    // edge): such a panel folds when it is made planar, its triangles do not.
                    faces.extend(
                        ears(&pts, &up)
                            .into_iter()
                            .map(|t| t.map(|k| face[k]).to_vec()),
                    );
                }
            } else {
                // A fan of triangles about the hole's centre: planar whatever the hole's shape.
                let centre = pts.iter().sum::<Vec3>() / pts.len() as Real;
                points.push(centre);
                normals.push(up.normalize());
                let c = points.len() - 1;
                for k in 0..face.len() {
                    faces.push(vec![c, face[k], face[(k + 1) % face.len()]]);
                }
            }
        }
    }
    compact(points, manifold(faces))
}

/// Whether the polygon `pts` turns left at every corner about `up`.
fn convex(pts: &[Vec3], up: &Vec3) -> bool {
    let n = pts.len();
    (0..n).all(|k| turn(&pts[(k + n - 1) % n], &pts[k], &pts[(k + 1) % n], up) > 0.0)
}

/// How far the path `a → b → c` turns left about `up` (twice the signed triangle area).
fn turn(a: &Vec3, b: &Vec3, c: &Vec3, up: &Vec3) -> Real {
    (b - a).cross(&(c - b)).dot(up)
}

/// The polygon `pts` (turning left about `up` as a whole) cut into triangles by ear clipping,
/// as corner indices; none where no ear is left (a polygon that crosses itself).
fn ears(pts: &[Vec3], up: &Vec3) -> Vec<[usize; 3]> {
    let mut left: Vec<usize> = (0..pts.len()).collect();
    let mut out = Vec::new();
    while left.len() > 3 {
        let m = left.len();
        let ear = (0..m).find(|&k| {
            let (a, b, c) = (left[(k + m - 1) % m], left[k], left[(k + 1) % m]);
            turn(&pts[a], &pts[b], &pts[c], up) > 0.0
                && left.iter().all(|&v| {
                    v == a
                        || v == b
                        || v == c
                        || turn(&pts[a], &pts[b], &pts[v], up) < 0.0
                        || turn(&pts[b], &pts[c], &pts[v], up) < 0.0
                        || turn(&pts[c], &pts[a], &pts[v], up) < 0.0
                })
        });
        let Some(k) = ear else {
            return Vec::new();
        };
        out.push([left[(k + m - 1) % m], left[k], left[(k + 1) % m]]);
        left.remove(k);
    }
    out.push([left[0], left[1], left[2]]);
    out
}

/// `faces` without any face that would make an edge border a third face or a second face in
/// the same direction (where the lattice met itself inconsistently), first come first kept.
fn manifold(faces: Vec<Vec<usize>>) -> Vec<Vec<usize>> {
    let mut directed: HashSet<(usize, usize)> = HashSet::new();
    let mut kept = Vec::with_capacity(faces.len());
    for f in faces {
        let edges: Vec<(usize, usize)> =
            (0..f.len()).map(|k| (f[k], f[(k + 1) % f.len()])).collect();
        // An edge met once in each direction borders two faces: a repeat in one direction is
        // the only way to a third.
        if edges.iter().any(|e| directed.contains(e)) {
            continue;
        }
        for e in edges {
            directed.insert(e);
        }
        kept.push(f);
    }
    kept
}

/// The mesh of `faces` over only the points they use, numbered in order of first use.
pub fn compact(points: Vec<Vec3>, faces: Vec<Vec<usize>>) -> PolyMesh {
    let mut map = vec![usize::MAX; points.len()];
    let mut vertices = Vec::new();
    let faces = faces
        .into_iter()
        .map(|f| {
            f.into_iter()
                .map(|v| {
                    if map[v] == usize::MAX {
                        map[v] = vertices.len();
                        vertices.push(points[v]);
                    }
                    map[v]
                })
                .collect()
        })
        .collect();
    PolyMesh::new(vertices, faces)
}
