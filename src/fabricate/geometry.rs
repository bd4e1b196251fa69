//! Exact-enough 2D polygon tools for cut outlines: area, insets, hulls, intersection tests.
//!
//! Polygons are closed loops of points without a repeated last point.

use crate::math::{Real, Vec2};

/// z component of the cross product `a × b`.
pub fn cross(a: &Vec2, b: &Vec2) -> Real {
    a.x * b.y - a.y * b.x
}

/// Signed area (positive when counter-clockwise).
pub fn signed_area(poly: &[Vec2]) -> Real {
    let n = poly.len();
    (0..n)
        .map(|k| cross(&poly[k], &poly[(k + 1) % n]))
        .sum::<Real>()
        * 0.5
}

/// Area centroid of a polygon (its vertex mean when the area vanishes).
pub fn centroid(poly: &[Vec2]) -> Vec2 {
    let a = signed_area(poly);
    let n = poly.len();
    if a.abs() <= Real::EPSILON || n == 0 {
        return poly.iter().sum::<Vec2>() / n.max(1) as Real;
    }
    let mut c = Vec2::zeros();
    for k in 0..n {
        let (p, q) = (poly[k], poly[(k + 1) % n]);
        c += (p + q) * (p.x * q.y - q.x * p.y);
    }
    c / (6.0 * a)
}

/// Sum of edge lengths of the closed loop.
pub fn perimeter(poly: &[Vec2]) -> Real {
    let n = poly.len();
    (0..n).map(|k| (poly[(k + 1) % n] - poly[k]).norm()).sum()
}

/// Edge lengths of the closed loop, edge `k` from point `k` to `k + 1`.
pub fn edge_lengths(poly: &[Vec2]) -> Vec<Real> {
    let n = poly.len();
    (0..n)
        .map(|k| (poly[(k + 1) % n] - poly[k]).norm())
        .collect()
}

/// Orientation of `c` relative to the directed line `a → b`: +1 left, -1 right, 0 on it.
fn orient(a: &Vec2, b: &Vec2, c: &Vec2) -> i8 {
    let v = cross(&(b - a), &(c - a));
    if v > 0.0 {
        1
    } else if v < 0.0 {
        -1
    } else {
        0
    }
}

/// True when `c` (known collinear with `a`, `b`) lies within the segment's box.
fn on_segment(a: &Vec2, b: &Vec2, c: &Vec2) -> bool {
    c.x >= a.x.min(b.x) && c.x <= a.x.max(b.x) && c.y >= a.y.min(b.y) && c.y <= a.y.max(b.y)
}

/// True when the closed segments `ab` and `cd` share at least one point.
pub fn segments_intersect(a: &Vec2, b: &Vec2, c: &Vec2, d: &Vec2) -> bool {
    let (o1, o2, o3, o4) = (
        orient(a, b, c),
        orient(a, b, d),
        orient(c, d, a),
        orient(c, d, b),
    );
    if o1 != o2 && o3 != o4 {
        return true;
    }
    (o1 == 0 && on_segment(a, b, c))
        || (o2 == 0 && on_segment(a, b, d))
        || (o3 == 0 && on_segment(c, d, a))
        || (o4 == 0 && on_segment(c, d, b))
}

/// Distance from point `p` to segment `ab`.
pub fn point_segment_distance(p: &Vec2, a: &Vec2, b: &Vec2) -> Real {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p - (a + ab * t)).norm()
}

/// Distance between segments `ab` and `cd` (zero when they touch).
pub fn segment_distance(a: &Vec2, b: &Vec2, c: &Vec2, d: &Vec2) -> Real {
    if segments_intersect(a, b, c, d) {
        return 0.0;
    }
    point_segment_distance(a, c, d)
        .min(point_segment_distance(b, c, d))
        .min(point_segment_distance(c, a, b))
        .min(point_segment_distance(d, a, b))
}

/// Even-odd point-in-polygon test (points on the boundary may go either way).
pub fn point_in_polygon(p: &Vec2, poly: &[Vec2]) -> bool {
    let n = poly.len();
    let mut inside = false;
    for k in 0..n {
        let (a, b) = (&poly[k], &poly[(k + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if p.x < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// True when no two non-adjacent edges touch and adjacent edges meet only at their shared corner.
pub fn is_simple(poly: &[Vec2]) -> bool {
    let n = poly.len();
    if n < 3 {
        return false;
    }
    for i in 0..n {
        let (a, b) = (&poly[i], &poly[(i + 1) % n]);
        if a == b {
            return false;
        }
        for j in (i + 1)..n {
            let (c, d) = (&poly[j], &poly[(j + 1) % n]);
            let adjacent = j == i + 1 || (i == 0 && j == n - 1);
            if adjacent {
                // Adjacent edges may only fold back onto each other when collinear and reversed.
                let (shared, other_i, other_j) = if j == i + 1 { (b, a, d) } else { (a, b, c) };
                let u = other_i - shared;
                let v = other_j - shared;
                if cross(&u, &v) == 0.0 && u.dot(&v) > 0.0 {
                    return false;
                }
                continue;
            }
            if segments_intersect(a, b, c, d) {
                return false;
            }
        }
    }
    true
}

/// Why an inset failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InsetFailure {
    /// The offset lines no longer form a polygon of the same shape (an edge vanished or flipped).
    Collapsed,
    /// The offset outline crosses itself.
    SelfIntersecting,
}

/// Offsets every edge of a counter-clockwise polygon inward by `d` and intersects consecutive
/// offset lines. Collinear neighbours keep the shifted shared corner.
pub fn inset_polygon(poly: &[Vec2], d: Real) -> Result<Vec<Vec2>, InsetFailure> {
    let n = poly.len();
    if d == 0.0 {
        return Ok(poly.to_vec());
    }
    // Relative size of a cross product under which two edge directions count as parallel.
    const PARALLEL_SINE: Real = 1e-12;
    let dirs: Vec<Vec2> = (0..n)
        .map(|k| (poly[(k + 1) % n] - poly[k]).normalize())
        .collect();
    let inward = |k: usize| Vec2::new(-dirs[k].y, dirs[k].x);
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let prev = (k + n - 1) % n;
        // Line prev: poly[prev] + inward(prev)*d + s*dirs[prev]; line k: poly[k] + inward(k)*d + t*dirs[k].
        let p = poly[prev] + inward(prev) * d;
        let q = poly[k] + inward(k) * d;
        let denom = cross(&dirs[prev], &dirs[k]);
        if denom.abs() <= PARALLEL_SINE {
            if dirs[prev].dot(&dirs[k]) < 0.0 {
                return Err(InsetFailure::Collapsed);
            }
            out.push(q);
        } else {
            let s = cross(&(q - p), &dirs[k]) / denom;
            out.push(p + dirs[prev] * s);
        }
    }
    if out.iter().any(|p| !p.x.is_finite() || !p.y.is_finite()) {
        return Err(InsetFailure::Collapsed);
    }
    for k in 0..n {
        let e = out[(k + 1) % n] - out[k];
        if e.dot(&dirs[k]) <= 0.0 {
            return Err(InsetFailure::Collapsed);
        }
    }
    if signed_area(&out) <= 0.0 {
        return Err(InsetFailure::Collapsed);
    }
    if !is_simple(&out) {
        return Err(InsetFailure::SelfIntersecting);
    }
    Ok(out)
}

/// Convex hull, counter-clockwise, starting at the lowest-leftmost point (monotone chain).
pub fn convex_hull(points: &[Vec2]) -> Vec<Vec2> {
    let mut p: Vec<Vec2> = points.to_vec();
    p.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let mut lower: Vec<Vec2> = Vec::new();
    for q in &p {
        while lower.len() >= 2
            && cross(
                &(lower[lower.len() - 1] - lower[lower.len() - 2]),
                &(q - lower[lower.len() - 2]),
            ) <= 0.0
        {
            lower.pop();
        }
        lower.push(*q);
    }
    let mut upper: Vec<Vec2> = Vec::new();
    for q in p.iter().rev() {
        while upper.len() >= 2
            && cross(
                &(upper[upper.len() - 1] - upper[upper.len() - 2]),
                &(q - upper[upper.len() - 2]),
            ) <= 0.0
        {
            upper.pop();
        }
        upper.push(*q);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// Rotates `p` by `angle` radians about the origin.
pub fn rotate(p: &Vec2, angle: Real) -> Vec2 {
    let (s, c) = angle.sin_cos();
    Vec2::new(c * p.x - s * p.y, s * p.x + c * p.y)
}

/// Axis-aligned bounds `(min, max)` of a point set; `None` when empty.
pub fn bounds(points: &[Vec2]) -> Option<(Vec2, Vec2)> {
    let first = *points.first()?;
    Some(
        points
            .iter()
            .fold((first, first), |(lo, hi), p| (lo.inf(p), hi.sup(p))),
    )
}

/// Rotation angle that turns the polygon's minimum-area bounding rectangle axis-aligned
/// (rotating calipers over the convex hull: the optimum has a side on a hull edge).
pub fn min_area_rect_angle(points: &[Vec2]) -> Real {
    let hull = convex_hull(points);
    let n = hull.len();
    if n < 3 {
        return 0.0;
    }
    // Areas closer than this fraction count as equal, so the smallest angle wins deterministically.
    const AREA_TIE: Real = 1e-9;
    let mut best: Option<(Real, Real)> = None;
    for k in 0..n {
        let e = hull[(k + 1) % n] - hull[k];
        let angle = normalise_angle(-e.y.atan2(e.x));
        let rotated: Vec<Vec2> = hull.iter().map(|p| rotate(p, angle)).collect();
        let Some((lo, hi)) = bounds(&rotated) else {
            continue;
        };
        let area = (hi.x - lo.x) * (hi.y - lo.y);
        let better = match best {
            None => true,
            Some((a, ang)) => {
                area < a * (1.0 - AREA_TIE) || (area <= a * (1.0 + AREA_TIE) && angle < ang)
            }
        };
        if better {
            best = Some((area, angle));
        }
    }
    best.map_or(0.0, |(_, a)| a)
}

/// Angle folded into `[0, π/2)`: every rectangle orientation is represented once.
fn normalise_angle(a: Real) -> Real {
    let q = std::f64::consts::FRAC_PI_2;
    let r = a.rem_euclid(q);
    if (q - r).abs() < 1e-12 { 0.0 } else { r }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(w: Real, h: Real) -> Vec<Vec2> {
        vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(w, 0.0),
            Vec2::new(w, h),
            Vec2::new(0.0, h),
        ]
    }

    #[test]
    fn inset_rectangle_known_answer() {
        let r = inset_polygon(&rect(100.0, 40.0), 2.5).unwrap();
        let (lo, hi) = bounds(&r).unwrap();
        assert!(((hi.x - lo.x) - 95.0).abs() < 1e-12);
        assert!(((hi.y - lo.y) - 35.0).abs() < 1e-12);
        assert!((signed_area(&r) - 95.0 * 35.0).abs() < 1e-9);
    }

    #[test]
    fn inset_collapse_detected() {
        assert!(inset_polygon(&rect(10.0, 4.0), 2.0).is_err());
        assert!(inset_polygon(&rect(10.0, 4.0), 1.9).is_ok());
    }

    #[test]
    fn bow_tie_not_simple() {
        let p = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 1.0),
        ];
        assert!(!is_simple(&p));
        assert!(is_simple(&rect(1.0, 1.0)));
    }

    #[test]
    fn min_rect_of_rotated_rectangle() {
        let a = 0.3;
        let pts: Vec<Vec2> = rect(5.0, 2.0).iter().map(|p| rotate(p, a)).collect();
        let ang = min_area_rect_angle(&pts);
        let r: Vec<Vec2> = pts.iter().map(|p| rotate(p, ang)).collect();
        let (lo, hi) = bounds(&r).unwrap();
        assert!(((hi.x - lo.x) * (hi.y - lo.y) - 10.0).abs() < 1e-9);
    }

    #[test]
    fn segments() {
        let p = |x, y| Vec2::new(x, y);
        assert!(segments_intersect(
            &p(0., 0.),
            &p(2., 2.),
            &p(0., 2.),
            &p(2., 0.)
        ));
        assert!(!segments_intersect(
            &p(0., 0.),
            &p(1., 0.),
            &p(0., 1.),
            &p(1., 1.)
        ));
        assert!(segments_intersect(
            &p(0., 0.),
            &p(2., 0.),
            &p(1., 0.),
            &p(3., 0.)
        ));
        assert!(
            (segment_distance(&p(0., 0.), &p(1., 0.), &p(0., 1.), &p(1., 1.)) - 1.0).abs() < 1e-15
        );
    }
}
