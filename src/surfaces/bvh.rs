//! Bounding-volume hierarchy over axis-aligned boxes, for nearest-primitive queries.

use crate::math::{Real, Vec3};

/// Primitives per leaf; small leaves keep exact distance tests few.
const LEAF_SIZE: usize = 4;
/// Traversal stack depth; the median split keeps the tree depth near log2(n).
const STACK: usize = 96;

#[derive(Debug, Clone, Copy)]
struct Node {
    min: [Real; 3],
    max: [Real; 3],
    /// Leaf: first index into `order`; inner: index of the right child (left is `self + 1`).
    start: u32,
    /// Leaf: number of primitives; inner: 0.
    count: u32,
}

/// Tree over primitive boxes; primitives are referred to by their index in the build input.
#[derive(Debug, Clone, Default)]
pub(crate) struct Bvh {
    nodes: Vec<Node>,
    order: Vec<u32>,
}

fn box_dist2(n: &Node, p: &Vec3) -> Real {
    let mut d = 0.0;
    for k in 0..3 {
        let e = (n.min[k] - p[k]).max(p[k] - n.max[k]).max(0.0);
        d += e * e;
    }
    d
}

impl Bvh {
    /// Builds the tree over boxes `(min, max)` by median splits on the widest centroid axis.
    pub(crate) fn build(boxes: &[(Vec3, Vec3)]) -> Bvh {
        let mut order: Vec<u32> = (0..boxes.len() as u32).collect();
        let centroids: Vec<Vec3> = boxes.iter().map(|(a, b)| 0.5 * (a + b)).collect();
        let mut nodes = Vec::with_capacity(2 * boxes.len() / LEAF_SIZE + 1);
        if !boxes.is_empty() {
            build_rec(boxes, &centroids, &mut order, 0, &mut nodes);
        }
        Bvh { nodes, order }
    }

    /// Primitive nearest to `p` under `dist2` (a squared distance that the primitive's box
    /// bounds from below), with its squared distance; `None` for an empty tree.
    pub(crate) fn nearest(
        &self,
        p: &Vec3,
        mut dist2: impl FnMut(usize) -> Real,
    ) -> Option<(usize, Real)> {
        if self.nodes.is_empty() {
            return None;
        }
        let mut best = (usize::MAX, Real::INFINITY);
        let mut stack = [(0u32, 0.0 as Real); STACK];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (ni, bd) = stack[top];
            if bd >= best.1 {
                continue;
            }
            let n = &self.nodes[ni as usize];
            if n.count > 0 {
                for &prim in &self.order[n.start as usize..(n.start + n.count) as usize] {
                    let d = dist2(prim as usize);
                    if d < best.1 {
                        best = (prim as usize, d);
                    }
                }
                continue;
            }
            let (l, r) = (ni + 1, n.start);
            let dl = box_dist2(&self.nodes[l as usize], p);
            let dr = box_dist2(&self.nodes[r as usize], p);
            // Push the farther child first so the nearer one is searched first.
            let (first, second) = if dl <= dr {
                ((r, dr), (l, dl))
            } else {
                ((l, dl), (r, dr))
            };
            for c in [first, second] {
                if c.1 < best.1 && top < STACK {
                    stack[top] = c;
                    top += 1;
                }
            }
        }
        (best.0 != usize::MAX).then_some(best)
    }
}

fn build_rec(
    boxes: &[(Vec3, Vec3)],
    cent: &[Vec3],
    order: &mut [u32],
    offset: usize,
    nodes: &mut Vec<Node>,
) {
    let mut min = [Real::INFINITY; 3];
    let mut max = [Real::NEG_INFINITY; 3];
    let mut cmin = [Real::INFINITY; 3];
    let mut cmax = [Real::NEG_INFINITY; 3];
    for &i in order.iter() {
        let (a, b) = &boxes[i as usize];
        let c = &cent[i as usize];
        for k in 0..3 {
            min[k] = min[k].min(a[k]);
            max[k] = max[k].max(b[k]);
            cmin[k] = cmin[k].min(c[k]);
            cmax[k] = cmax[k].max(c[k]);
        }
    }
    let me = nodes.len();
    nodes.push(Node {
        min,
        max,
        start: offset as u32,
        count: order.len() as u32,
    });
    if order.len() <= LEAF_SIZE {
        return;
    }
    let axis = (0..3)
        .max_by(|&a, &b| (cmax[a] - cmin[a]).total_cmp(&(cmax[b] - cmin[b])))
        .unwrap_or(0);
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&a, &b| {
        cent[a as usize][axis].total_cmp(&cent[b as usize][axis])
    });
    let (left, right) = order.split_at_mut(mid);
    build_rec(boxes, cent, left, offset, nodes);
    let r = nodes.len();
    build_rec(boxes, cent, right, offset + mid, nodes);
    nodes[me].start = r as u32;
    nodes[me].count = 0;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_point_matches_brute_force() {
        let mut seed = 12345u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as Real / (1u64 << 53) as Real
        };
        let pts: Vec<Vec3> = (0..2000).map(|_| Vec3::new(rnd(), rnd(), rnd())).collect();
        let bvh = Bvh::build(&pts.iter().map(|p| (*p, *p)).collect::<Vec<_>>());
        for _ in 0..200 {
            let q = Vec3::new(rnd() * 1.4 - 0.2, rnd(), rnd());
            let (i, d) = bvh.nearest(&q, |k| (pts[k] - q).norm_squared()).unwrap();
            let brute = pts
                .iter()
                .map(|p| (p - q).norm_squared())
                .fold(Real::INFINITY, Real::min);
            assert_eq!(d, brute);
            assert_eq!((pts[i] - q).norm_squared(), d);
        }
    }
}
