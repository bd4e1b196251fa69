//! Unrolling developable strips with a certificate, and cutting them into pieces that can be
//! cut from stock sheets.
//!
//! A strip is given by its two boundary polylines `a` and `b`, sampled at the same curve
//! parameters: ruling `i` joins `a[i]` to `b[i]`. Between consecutive rulings the strip is a
//! quad `(a[i], a[i+1], b[i+1], b[i])`; the strip is developed as a chain of triangles with the
//! 3D edge lengths (the polylines' segment lengths are taken as the arc lengths of the curves:
//! they are dense samples of them).
//!
//! **Certificate.** The strip is developed twice, with the two triangulations of every quad:
//! development A splits quad `i` along the diagonal `a[i] b[i+1]` (it starts on curve a),
//! development B along `b[i] a[i+1]` (it starts on curve b). Both start with ruling 0 on the
//! flat y axis (`a[0]` at the origin) and curve a leaving along +x. On an exactly developable
//! strip every quad is planar and both give the same flat strip; otherwise they drift apart,
//! and the largest distance between corresponding ruling end points is the **development
//! mismatch** (mm). The flat strip that is cut is the mean of the two; its **unroll
//! distortion** (DESIGN section 4) is the largest `|L_flat - L_3d| / L_3d` over every curve
//! segment, ruling and both diagonals of every quad.
//!
//! **Developability** at ruling `i` (DESIGN section 4, with the curve tangents taken as the
//! forward differences of the polylines): the angle between `r × (a[i+1]-a[i])` and
//! `r × (b[i+1]-b[i])`, `r = b[i] - a[i]`. It is the fold angle of quad `i` and vanishes
//! exactly when the quad is planar.
//!
//! **Overlap and splitting.** The flat outline (curve a, the last ruling, curve b backwards,
//! the first ruling) is triangulated with `spade`'s constrained Delaunay triangulation, the
//! outline edges as constraints. Every developed triangle is placed counter-clockwise, so the
//! development covers a point as often as its outline winds around it: it overlaps itself
//! exactly when the outline is not simple, which the constrained triangulation detects
//! (crossing, touching or overlapping outline edges). A development that overlaps itself, or
//! does not fit the usable sheet (turned to its smallest bounding rectangle, as nesting turns
//! it), is split at rulings into the fewest pieces that do: greedy along the ruling order,
//! each piece as long as it can be. Both conditions hold for every part of a piece that
//! satisfies them, so greedy is minimal.
//!
//! ```
//! use panelize::fabricate::unroll::{StripInput, StripSettings, fabricate_strips};
//! use panelize::math::Vec3;
//! // A quarter of a cylinder of radius 1000 mm, 400 mm high, with 101 rulings.
//! let n = 100;
//! let at = |i: usize, z: f64| {
//!     let t = std::f64::consts::FRAC_PI_2 * i as f64 / n as f64;
//!     Vec3::new(1000.0 * t.cos(), 1000.0 * t.sin(), z)
//! };
//! let strip = StripInput {
//!     id: "S-0".into(),
//!     a: (0..=n).map(|i| at(i, 0.0)).collect(),
//!     b: (0..=n).map(|i| at(i, 400.0)).collect(),
//!     marks: None,
//! };
//! let fab = fabricate_strips(&[strip], &StripSettings::default()).unwrap();
//! let s = &fab.strips[0];
//! assert!(s.unroll_distortion_max < 1e-9);
//! assert_eq!(s.pieces.len(), 1);
//! assert!((s.area - 400.0 * s.length_a).abs() < 1e-6 * s.area);
//! ```

use super::geometry::{self, bounds, min_area_rect_angle, rotate};
use super::nesting::{
    Oversize, PanelLayout, needed_size, nest_panels, nest_panels_oversize, sheet_holding,
    verify_layout,
};
use super::panels::{FabricationError, FabricationSettings, Panel, PartKind};
use crate::math::{Real, Vec2, Vec3};
use serde::{Deserialize, Serialize};
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};
use std::f64::consts::FRAC_PI_2;

/// One strip as the model gives it: two boundary polylines sampled at the same parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct StripInput {
    /// `S-<k>`.
    pub id: String,
    /// Boundary curve a, one point per ruling.
    pub a: Vec<Vec3>,
    /// Boundary curve b, one point per ruling (`b[i]` is the other end of ruling `i`).
    pub b: Vec<Vec3>,
    /// Where the match marks go on curves a and b: arc lengths (mm) from the curve's start,
    /// ascending, given by whoever knows the neighbouring strips (so that both strips on a
    /// shared curve get them at the same places). `None`: both ends and equal steps of at most
    /// [`StripSettings::match_spacing`] between them.
    pub marks: Option<[Vec<Real>; 2]>,
}

/// Settings of the strip cutting patterns (lengths in mm).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct StripSettings {
    /// The stock sheets of the strip material, spacing, margin and label height.
    pub sheet: FabricationSettings,
    /// Every `mark_every`-th ruling is drawn as a bend line (ruling index a multiple of it).
    pub mark_every: usize,
    /// Largest distance between match marks along a boundary curve (there is one at each end).
    pub match_spacing: Real,
    /// Length of a match mark, measured into the part.
    pub match_mark_length: Real,
    /// Material added around the development (the cut outline is offset outward by it).
    pub seam_allowance: Real,
}

impl Default for StripSettings {
    /// Sheet-metal coils cut to 4000 × 1500 mm, a bend line every 10th ruling, match marks at
    /// most 500 mm apart, no seam allowance.
    fn default() -> Self {
        StripSettings {
            sheet: FabricationSettings {
                sheet_width: 4000.0,
                sheet_height: 1500.0,
                spacing: 10.0,
                margin: 10.0,
                sheet_gap: 500.0,
                label_height: 30.0,
                joint_gap: Some(0.0),
                ..FabricationSettings::default()
            },
            mark_every: 10,
            match_spacing: 500.0,
            match_mark_length: 15.0,
            seam_allowance: 0.0,
        }
    }
}

/// Errors of the strip stage: bad input names the strip and the ruling.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UnrollError {
    /// A strip cannot be developed.
    #[error("strip {strip}{}: {reason}", ruling.map(|r| format!(", ruling {r}")).unwrap_or_default())]
    BadStrip {
        strip: String,
        ruling: Option<usize>,
        reason: String,
    },
    /// A setting is out of range.
    #[error("strip setting {key} = {value}: {reason}")]
    InvalidSetting {
        key: &'static str,
        value: Real,
        reason: &'static str,
    },
    /// A single quad between two rulings is larger than the usable sheet.
    #[error(
        "strip {strip}: the part between rulings {ruling} and {} does not fit the sheet {sheet_width} × {sheet_height} with margin {margin}",
        ruling + 1
    )]
    QuadTooLarge {
        strip: String,
        ruling: usize,
        sheet_width: Real,
        sheet_height: Real,
        margin: Real,
    },
    /// Nesting failed.
    #[error(transparent)]
    Fabrication(#[from] FabricationError),
}

/// Which boundary curve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Curve a (the bottom edge of the development).
    A,
    /// Curve b (the top edge).
    B,
}

/// What a mark line on a piece means.
#[derive(Debug, Clone, PartialEq)]
pub enum MarkKind {
    /// A bend line along ruling `ruling`; bend the sheet there by `bend_deg` (see
    /// [`UnrolledStrip::bend_deg`]).
    Ruling { ruling: usize, bend_deg: Real },
    /// A match mark on a boundary curve at arc length `arc_mm` from its start; the neighbouring
    /// strip has one at the same arc length of the same curve, at the 3D point `at`.
    Match { side: Side, arc_mm: Real, at: Vec3 },
    /// A match mark on a cut between two pieces, at `fraction` of the ruling from curve a.
    Cut { ruling: usize, fraction: Real },
}

/// A line drawn on a piece (on layer MARK), in the piece's panel coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct Mark {
    /// What it is.
    pub kind: MarkKind,
    /// Start and end; match and cut marks start on the outline and point into the piece.
    pub points: [Vec2; 2],
}

/// One piece of a strip: the rulings `start..=end` of its development.
#[derive(Debug, Clone, PartialEq)]
pub struct StripPiece {
    /// `S-<k>` when the strip is one piece, else `S-<k>-<j>` with `j` from 1 (the engraving font has no full stop).
    pub id: String,
    /// Index into [`StripFabrication::strips`].
    pub strip: usize,
    /// First ruling.
    pub start: usize,
    /// Last ruling.
    pub end: usize,
    /// Mark lines (bend lines, match marks, cut marks), in panel coordinates.
    pub marks: Vec<Mark>,
    /// The constrained Delaunay triangulation of the nominal outline (for previews).
    pub triangles: Vec<[Vec2; 3]>,
}

/// One developed strip and its figures.
#[derive(Debug, Clone, PartialEq)]
pub struct UnrolledStrip {
    /// `S-<k>`.
    pub id: String,
    /// The flat ends of every ruling on curve a (the mean of developments A and B).
    pub flat_a: Vec<Vec2>,
    /// The flat ends of every ruling on curve b.
    pub flat_b: Vec<Vec2>,
    /// Length of curve a (sum of its segments), mm.
    pub length_a: Real,
    /// Length of curve b, mm.
    pub length_b: Real,
    /// Strip length: the mean of the two boundary lengths, mm.
    pub length: Real,
    /// Area of the development (its constrained triangulation, summed over pieces), mm².
    pub area: Real,
    /// Shortest and longest ruling, mm.
    pub width_min: Real,
    /// Longest ruling, mm.
    pub width_max: Real,
    /// Developability at every quad (one per ruling but the last), degrees.
    pub developability_deg: Vec<Real>,
    /// Largest developability, degrees.
    pub developability_max_deg: Real,
    /// Largest unroll distortion over all segments.
    pub unroll_distortion_max: Real,
    /// Mean unroll distortion over all segments.
    pub unroll_distortion_mean: Real,
    /// Largest distance between developments A and B at a ruling end, mm.
    pub development_mismatch: Real,
    /// Fold angle at every ruling (0 at the two end rulings), degrees: the signed angle between
    /// the planes of the quads on both sides, positive when the strip, seen from the side the
    /// development is drawn from (where `(a[i+1]-a[i]) × (b[i]-a[i])` points), bends away
    /// from the viewer on both sides of the ruling (a ridge).
    pub fold_deg: Vec<Real>,
    /// Cumulative arc length of curve a at every ruling, mm.
    pub arc_a: Vec<Real>,
    /// Cumulative arc length of curve b at every ruling, mm.
    pub arc_b: Vec<Real>,
    /// Indices into [`StripFabrication::pieces`], in ruling order.
    pub pieces: Vec<usize>,
}

impl UnrolledStrip {
    /// Flat outline of rulings `start..=end`: curve a forward, curve b backward
    /// (counter-clockwise).
    pub fn outline(&self, start: usize, end: usize) -> Vec<Vec2> {
        let mut o: Vec<Vec2> = self.flat_a[start..=end].to_vec();
        o.extend(self.flat_b[start..=end].iter().rev());
        o
    }
}

/// Everything the strip cutting patterns need.
#[derive(Debug, Clone, PartialEq)]
pub struct StripFabrication {
    /// The strips in input order.
    pub strips: Vec<UnrolledStrip>,
    /// Every piece; `layout.panels[k]` is piece `k` as a flat part.
    pub pieces: Vec<StripPiece>,
    /// The pieces nested on the strip material's sheets (checked by [`verify_layout`]).
    pub layout: PanelLayout,
    /// Settings used.
    pub settings: StripSettings,
    /// Pieces that fit no stock sheet, largest first (`panel` is the piece's index), each
    /// drawn alone after the nested sheets on a sheet of its own size (only from
    /// [`fabricate_strips_leaving_out`]; empty when every piece fits).
    pub oversize: Vec<Oversize>,
    /// With [`oversize`](Self::oversize): the sheet (width, height) that holds every piece
    /// drawn and every part between two rulings of their strips, so a run on it splits and
    /// nests every strip on stock.
    pub sheet_needed: Option<(Real, Real)>,
}

/// Relative size under which a length, area or distance counts as zero.
const DEGENERATE: Real = 1e-9;

fn bad(strip: &str, ruling: Option<usize>, reason: impl Into<String>) -> UnrollError {
    UnrollError::BadStrip {
        strip: strip.to_string(),
        ruling,
        reason: reason.into(),
    }
}

impl StripSettings {
    /// Rejects out-of-range values, naming the key.
    pub fn validate(&self) -> Result<(), UnrollError> {
        self.sheet.validate()?;
        let err = |key, value, reason| Err(UnrollError::InvalidSetting { key, value, reason });
        if self.mark_every == 0 {
            return err("mark_every", 0.0, "must be at least 1");
        }
        if !self.match_spacing.is_finite() || self.match_spacing <= 0.0 {
            return err("match_spacing", self.match_spacing, "must be positive");
        }
        if !self.match_mark_length.is_finite() || self.match_mark_length <= 0.0 {
            return err(
                "match_mark_length",
                self.match_mark_length,
                "must be positive",
            );
        }
        if !self.seam_allowance.is_finite() || self.seam_allowance < 0.0 {
            return err(
                "seam_allowance",
                self.seam_allowance,
                "must be zero or positive",
            );
        }
        Ok(())
    }
}

/// Checks one strip's input: equal lengths, at least 2 rulings, finite points, no zero-length
/// ruling, curve segment or quad triangle.
fn validate_strip(s: &StripInput) -> Result<(), UnrollError> {
    let id = s.id.as_str();
    if s.a.len() != s.b.len() {
        return Err(bad(
            id,
            None,
            format!(
                "curve a has {} points but curve b has {}: both need one per ruling",
                s.a.len(),
                s.b.len()
            ),
        ));
    }
    if s.a.len() < 2 {
        return Err(bad(
            id,
            None,
            format!("{} rulings; a strip needs at least 2", s.a.len()),
        ));
    }
    for (i, (p, q)) in s.a.iter().zip(&s.b).enumerate() {
        if !p.iter().chain(q.iter()).all(|c| c.is_finite()) {
            return Err(bad(id, Some(i), "a ruling end point is not finite"));
        }
    }
    let scale =
        s.a.iter()
            .chain(&s.b)
            .map(|p| p.amax())
            .fold(0.0, Real::max)
            .max(1.0);
    if !(scale * scale).is_finite() {
        return Err(bad(id, None, "coordinates too large to compute with"));
    }
    let tiny = DEGENERATE * scale;
    if let Some(i) = (0..s.a.len()).find(|&i| (s.b[i] - s.a[i]).norm() <= tiny) {
        return Err(bad(id, Some(i), "the ruling has zero length"));
    }
    for i in 0..s.a.len() {
        if i + 1 < s.a.len() {
            for (side, c) in [("a", &s.a), ("b", &s.b)] {
                if (c[i + 1] - c[i]).norm() <= tiny {
                    return Err(bad(
                        id,
                        Some(i),
                        format!(
                            "curve {side} has a segment of zero length between rulings {i} and {}",
                            i + 1
                        ),
                    ));
                }
            }
            let (a0, a1, b0, b1) = (s.a[i], s.a[i + 1], s.b[i], s.b[i + 1]);
            for (p, q, r) in [(a0, a1, b1), (a0, b1, b0), (a0, a1, b0), (a1, b1, b0)] {
                let area = (q - p).cross(&(r - p)).norm();
                if area <= tiny * (q - p).norm().max((r - p).norm()) {
                    return Err(bad(
                        id,
                        Some(i),
                        format!(
                            "the quad between rulings {i} and {} is degenerate (a triangle of it has no area)",
                            i + 1
                        ),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Places the third corner of a triangle with side lengths `|PX| = d1`, `|QX| = d2` to the left
/// of `P → Q`; `None` when the lengths break the triangle inequality beyond rounding.
///
/// The height comes from the area by Kahan's stable form of Heron's formula and the foot from
/// `((d1 - d2)(d1 + d2) + L²) / 2L`: strip triangles are needles (a short curve segment against
/// a long ruling), where `sqrt(d1² - t²)` would lose most of its digits.
fn place(p: Vec2, q: Vec2, d1: Real, d2: Real) -> Option<Vec2> {
    let e = q - p;
    let l = e.norm();
    if l <= 0.0 {
        return None;
    }
    let u = e / l;
    let t = ((d1 - d2) * (d1 + d2) + l * l) / (2.0 * l);
    let mut s = [l, d1, d2];
    s.sort_by(|x, y| y.total_cmp(x));
    let [a, b, c] = s;
    let f = (a + (b + c)) * (c - (a - b)) * (c + (a - b)) * (a + (b - c));
    if f < -1e-9 * a.powi(4) {
        return None;
    }
    let h = 0.5 * f.max(0.0).sqrt() / l;
    Some(p + u * t + Vec2::new(-u.y, u.x) * h)
}

/// Develops the strip with one diagonal per quad: `from_a` uses `a[i] b[i+1]`, else `b[i] a[i+1]`.
fn develop(s: &StripInput, from_a: bool) -> Result<(Vec<Vec2>, Vec<Vec2>), UnrollError> {
    let n = s.a.len();
    let (mut fa, mut fb) = (Vec::with_capacity(n), Vec::with_capacity(n));
    fa.push(Vec2::zeros());
    fb.push(Vec2::new(0.0, (s.b[0] - s.a[0]).norm()));
    let d = |p: &Vec3, q: &Vec3| (p - q).norm();
    for i in 0..n - 1 {
        let (a0, a1, b0, b1) = (&s.a[i], &s.a[i + 1], &s.b[i], &s.b[i + 1]);
        let (pa, pb) = (fa[i], fb[i]);
        let placed = if from_a {
            // Triangles (a0, b1, b0) then (a0, a1, b1).
            place(pb, pa, d(b0, b1), d(a0, b1))
                .and_then(|qb| place(qb, pa, d(b1, a1), d(a0, a1)).map(|qa| (qa, qb)))
        } else {
            // Triangles (a0, a1, b0) then (a1, b1, b0).
            place(pb, pa, d(b0, a1), d(a0, a1))
                .and_then(|qa| place(pb, qa, d(b0, b1), d(a1, b1)).map(|qb| (qa, qb)))
        };
        let Some((qa, qb)) = placed else {
            return Err(bad(
                &s.id,
                Some(i),
                "a triangle of the quad cannot be laid flat",
            ));
        };
        fa.push(qa);
        fb.push(qb);
    }
    Ok((fa, fb))
}

/// Signed angle from `n0` to `n1` around `axis` (unit), radians.
fn signed_angle(n0: &Vec3, n1: &Vec3, axis: &Vec3) -> Real {
    n0.cross(n1).dot(axis).atan2(n0.dot(n1))
}

/// Develops one strip and measures it (pieces are filled in later).
fn unroll(s: &StripInput) -> Result<UnrolledStrip, UnrollError> {
    validate_strip(s)?;
    let n = s.a.len();
    let (aa, ab) = develop(s, true)?;
    let (ba, bb) = develop(s, false)?;
    let mut mismatch: Real = 0.0;
    for i in 0..n {
        mismatch = mismatch
            .max((aa[i] - ba[i]).norm())
            .max((ab[i] - bb[i]).norm());
    }
    let flat_a: Vec<Vec2> = aa.iter().zip(&ba).map(|(p, q)| 0.5 * (p + q)).collect();
    let flat_b: Vec<Vec2> = ab.iter().zip(&bb).map(|(p, q)| 0.5 * (p + q)).collect();

    // Distortion over every curve segment, ruling and both diagonals.
    let (mut dmax, mut dsum, mut count) = (0.0 as Real, 0.0, 0usize);
    let mut measure = |p3: &Vec3, q3: &Vec3, p2: &Vec2, q2: &Vec2| {
        let l3 = (p3 - q3).norm();
        let r = ((p2 - q2).norm() - l3).abs() / l3;
        dmax = dmax.max(r);
        dsum += r;
        count += 1;
    };
    for i in 0..n {
        measure(&s.a[i], &s.b[i], &flat_a[i], &flat_b[i]);
        if i + 1 < n {
            measure(&s.a[i], &s.a[i + 1], &flat_a[i], &flat_a[i + 1]);
            measure(&s.b[i], &s.b[i + 1], &flat_b[i], &flat_b[i + 1]);
            measure(&s.a[i], &s.b[i + 1], &flat_a[i], &flat_b[i + 1]);
            measure(&s.b[i], &s.a[i + 1], &flat_b[i], &flat_a[i + 1]);
        }
    }

    let mut developability_deg = Vec::with_capacity(n - 1);
    let mut normals = Vec::with_capacity(n - 1);
    for i in 0..n - 1 {
        let r = s.b[i] - s.a[i];
        let na = r.cross(&(s.a[i + 1] - s.a[i]));
        let nb = r.cross(&(s.b[i + 1] - s.b[i]));
        developability_deg.push(na.cross(&nb).norm().atan2(na.dot(&nb)).to_degrees());
        // Quad normal: along the strip × across it (the side the development is seen from).
        let along = (s.a[i + 1] - s.a[i]) + (s.b[i + 1] - s.b[i]);
        let across = (s.b[i] - s.a[i]) + (s.b[i + 1] - s.a[i + 1]);
        normals.push(along.cross(&across).normalize());
    }
    let mut fold_deg = vec![0.0; n];
    for i in 1..n - 1 {
        let axis = (s.b[i] - s.a[i]).normalize();
        fold_deg[i] = signed_angle(&normals[i - 1], &normals[i], &axis).to_degrees();
    }
    let cumulative = |c: &[Vec3]| {
        let mut out = Vec::with_capacity(c.len());
        let mut acc = 0.0;
        out.push(0.0);
        for w in c.windows(2) {
            acc += (w[1] - w[0]).norm();
            out.push(acc);
        }
        out
    };
    let (arc_a, arc_b) = (cumulative(&s.a), cumulative(&s.b));
    let widths = s.a.iter().zip(&s.b).map(|(p, q)| (q - p).norm());
    let (length_a, length_b) = (arc_a[n - 1], arc_b[n - 1]);
    Ok(UnrolledStrip {
        id: s.id.clone(),
        flat_a,
        flat_b,
        length_a,
        length_b,
        length: 0.5 * (length_a + length_b),
        area: 0.0,
        width_min: widths.clone().fold(Real::INFINITY, Real::min),
        width_max: widths.fold(0.0, Real::max),
        developability_max_deg: developability_deg.iter().copied().fold(0.0, Real::max),
        developability_deg,
        unroll_distortion_max: dmax,
        unroll_distortion_mean: dsum / count.max(1) as Real,
        development_mismatch: mismatch,
        fold_deg,
        arc_a,
        arc_b,
        pieces: Vec::new(),
    })
}

/// Constrained Delaunay triangulation of a closed outline (its edges as constraints): the
/// triangles inside it, or `None` when the outline is not simple (edges cross, overlap or
/// touch, or two corners coincide).
pub fn triangulate_outline(outline: &[Vec2]) -> Option<Vec<[Vec2; 3]>> {
    let n = outline.len();
    if n < 3 {
        return None;
    }
    let vertices: Vec<Point2<Real>> = outline.iter().map(|p| Point2::new(p.x, p.y)).collect();
    let edges: Vec<[usize; 2]> = (0..n).map(|k| [k, (k + 1) % n]).collect();
    let mut conflicts = 0usize;
    let cdt: ConstrainedDelaunayTriangulation<Point2<Real>> =
        ConstrainedDelaunayTriangulation::try_bulk_load_cdt(vertices, edges, |_| conflicts += 1)
            .ok()?;
    if conflicts > 0 || cdt.num_vertices() != n || cdt.num_constraints() != n {
        return None;
    }
    // Faces reached from the outer face without crossing a constraint lie outside.
    let mut outside = vec![false; cdt.num_all_faces()];
    let mut stack = Vec::new();
    let enter = |e: spade::handles::DirectedEdgeHandle<'_, _, _, _, _>,
                 outside: &mut Vec<bool>,
                 stack: &mut Vec<_>| {
        if cdt.is_constraint_edge(e.as_undirected().fix()) {
            return;
        }
        for f in [e.face(), e.rev().face()] {
            if let Some(inner) = f.as_inner() {
                let k = inner.fix();
                if !outside[k.index()] {
                    outside[k.index()] = true;
                    stack.push(k);
                }
            }
        }
    };
    for e in cdt.convex_hull() {
        enter(e, &mut outside, &mut stack);
    }
    while let Some(f) = stack.pop() {
        for e in cdt.face(f).adjacent_edges() {
            enter(e, &mut outside, &mut stack);
        }
    }
    let tris: Vec<[Vec2; 3]> = cdt
        .inner_faces()
        .filter(|f| !outside[f.fix().index()])
        .map(|f| f.positions().map(|p| Vec2::new(p.x, p.y)))
        .collect();
    Some(tris)
}

/// Area of a triangle list.
fn area_of(tris: &[[Vec2; 3]]) -> Real {
    tris.iter()
        .map(|t| 0.5 * geometry::cross(&(t[1] - t[0]), &(t[2] - t[0])))
        .sum()
}

/// Rotation nesting gives an outline (its smallest bounding rectangle, long side along x,
/// turned a quarter when only that fits) and whether it fits the usable sheet.
fn fits_sheet(cut: &[Vec2], st: &FabricationSettings) -> bool {
    let (uw, uh) = (
        st.sheet_width - 2.0 * st.margin,
        st.sheet_height - 2.0 * st.margin,
    );
    let size = |r: Real| {
        let pts: Vec<Vec2> = cut.iter().map(|p| rotate(p, r)).collect();
        bounds(&pts).map_or((0.0, 0.0), |(lo, hi)| (hi.x - lo.x, hi.y - lo.y))
    };
    let mut r = min_area_rect_angle(cut);
    let (w, h) = size(r);
    if w < h {
        r += FRAC_PI_2;
    }
    let (w, h) = size(r);
    (w <= uw && h <= uh) || (h <= uw && w <= uh)
}

/// The cut outline of a nominal outline: offset outward by the seam allowance.
fn cut_outline(outline: &[Vec2], seam: Real) -> Option<Vec<Vec2>> {
    if seam == 0.0 {
        return Some(outline.to_vec());
    }
    geometry::inset_polygon(outline, -seam).ok()
}

/// Whether rulings `start..=end` make a piece: a simple outline whose cut outline is simple and
/// fits the sheet. Returns the nominal triangulation when it does.
fn piece_ok(
    strip: &UnrolledStrip,
    start: usize,
    end: usize,
    settings: &StripSettings,
) -> Option<(Vec<[Vec2; 3]>, Vec<Vec2>)> {
    let outline = strip.outline(start, end);
    let cut = cut_outline(&outline, settings.seam_allowance)?;
    if !fits_sheet(&cut, &settings.sheet) {
        return None;
    }
    let tris = triangulate_outline(&outline)?;
    if settings.seam_allowance > 0.0 {
        triangulate_outline(&cut)?;
    }
    Some((tris, cut))
}

/// A piece found by [`split`]: first and last ruling, nominal triangulation, cut outline.
type SplitPiece = (usize, usize, Vec<[Vec2; 3]>, Vec<Vec2>);

/// Greedy split along the ruling order: each piece as many rulings as it can take.
fn split(strip: &UnrolledStrip, settings: &StripSettings) -> Result<Vec<SplitPiece>, UnrollError> {
    let last = strip.flat_a.len() - 1;
    let mut out = Vec::new();
    let mut start = 0;
    while start < last {
        if let Some((t, c)) = piece_ok(strip, start, last, settings) {
            out.push((start, last, t, c));
            break;
        }
        // Largest valid end by bisection: every part of a valid piece is valid.
        let Some(first) = piece_ok(strip, start, start + 1, settings) else {
            return Err(UnrollError::QuadTooLarge {
                strip: strip.id.clone(),
                ruling: start,
                sheet_width: settings.sheet.sheet_width,
                sheet_height: settings.sheet.sheet_height,
                margin: settings.sheet.margin,
            });
        };
        let (mut lo, mut hi) = (start + 1, last);
        let mut best = first;
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            match piece_ok(strip, start, mid, settings) {
                Some(p) => {
                    lo = mid;
                    best = p;
                }
                None => hi = mid,
            }
        }
        out.push((start, lo, best.0, best.1));
        start = lo;
    }
    Ok(out)
}

/// Point at arc length `s` of a flat polyline with 3D cumulative arc lengths `arc`, the index
/// of the segment it is on, and its 3D point.
fn at_arc(flat: &[Vec2], c3: &[Vec3], arc: &[Real], s: Real) -> (Vec2, usize, Vec3) {
    let n = arc.len();
    let k = arc.partition_point(|&x| x <= s).clamp(1, n - 1) - 1;
    let len = arc[k + 1] - arc[k];
    let t = ((s - arc[k]) / len).clamp(0.0, 1.0);
    (
        flat[k] + (flat[k + 1] - flat[k]) * t,
        k,
        c3[k] + (c3[k + 1] - c3[k]) * t,
    )
}

/// Match marks, bend lines and cut marks of one piece.
fn piece_marks(
    strip: &UnrolledStrip,
    input: &StripInput,
    start: usize,
    end: usize,
    settings: &StripSettings,
) -> Vec<Mark> {
    let mut marks = Vec::new();
    let k = settings.mark_every;
    // Bend lines: interior rulings that are multiples of k; a piece without one gets its middle
    // ruling. Each marked ruling carries the folds of the rulings nearest to it.
    let mut marked: Vec<usize> = ((start + 1)..end).filter(|i| i.is_multiple_of(k)).collect();
    if marked.is_empty() && end > start + 1 {
        marked.push((start + end) / 2);
    }
    let mut bends = vec![0.0; marked.len()];
    for i in (start + 1)..end {
        let j = marked.partition_point(|&m| m < i);
        let nearest = match (j.checked_sub(1), marked.get(j)) {
            (Some(p), Some(&q)) => {
                if i - marked[p] <= q - i {
                    p
                } else {
                    j
                }
            }
            (Some(p), None) => p,
            (None, _) => j,
        };
        if let Some(b) = bends.get_mut(nearest) {
            *b += strip.fold_deg[i];
        }
    }
    for (&m, &bend_deg) in marked.iter().zip(&bends) {
        marks.push(Mark {
            kind: MarkKind::Ruling {
                ruling: m,
                bend_deg,
            },
            points: [strip.flat_a[m], strip.flat_b[m]],
        });
    }
    // Match marks along both curves, shared with the neighbouring strip.
    for side in [Side::A, Side::B] {
        let (flat, c3, arc) = match side {
            Side::A => (&strip.flat_a, &input.a, &strip.arc_a),
            Side::B => (&strip.flat_b, &input.b, &strip.arc_b),
        };
        let total = arc[arc.len() - 1];
        let at_arcs: Vec<Real> = match &input.marks {
            Some(m) => m[side as usize].clone(),
            None => {
                let count = (total / settings.match_spacing).ceil().max(1.0) as usize;
                (0..=count)
                    .map(|j| total * j as Real / count as Real)
                    .collect()
            }
        };
        let (s0, s1) = (arc[start], arc[end]);
        for s in at_arcs {
            if s < s0 - 1e-9 * total || s > s1 + 1e-9 * total {
                continue;
            }
            let s = s.clamp(0.0, total);
            let (p, seg, at) = at_arc(flat, c3, arc, s);
            let seg = seg.clamp(start, end - 1);
            let d = (flat[seg + 1] - flat[seg]).normalize();
            let inward = match side {
                Side::A => Vec2::new(-d.y, d.x),
                Side::B => Vec2::new(d.y, -d.x),
            };
            let width = (strip.flat_b[seg] - strip.flat_a[seg]).norm();
            let len = settings.match_mark_length.min(0.3 * width);
            marks.push(Mark {
                kind: MarkKind::Match {
                    side,
                    arc_mm: s,
                    at,
                },
                points: [p, p + inward * len],
            });
        }
    }
    // Cut marks on rulings shared with the previous or next piece: two ticks (a quarter and
    // half way from curve a), so the pieces cannot be joined the wrong way round.
    let last = strip.flat_a.len() - 1;
    for (ruling, toward) in [(start, start + 1), (end, end - 1)] {
        if ruling == 0 || ruling == last {
            continue;
        }
        let (pa, pb) = (strip.flat_a[ruling], strip.flat_b[ruling]);
        let d = (pb - pa).normalize();
        let mut inward = Vec2::new(-d.y, d.x);
        let mid_next = 0.5 * (strip.flat_a[toward] + strip.flat_b[toward]);
        if inward.dot(&(mid_next - 0.5 * (pa + pb))) < 0.0 {
            inward = -inward;
        }
        let width = (pb - pa).norm();
        let run = (strip.flat_a[toward] - pa)
            .norm()
            .min((strip.flat_b[toward] - pb).norm());
        let len = settings.match_mark_length.min(0.3 * width).min(0.8 * run);
        for fraction in [0.25, 0.5] {
            let p = pa + (pb - pa) * fraction;
            marks.push(Mark {
                kind: MarkKind::Cut { ruling, fraction },
                points: [p, p + inward * len],
            });
        }
    }
    marks
}

/// Develops every strip, certifies it, splits it into pieces that do not overlap themselves and
/// fit the sheet, and nests the pieces on the strip material's sheets.
///
/// Piece `k` is `layout.panels[k]`: its outline is the nominal development, its cut outline
/// that offset by the seam allowance, its `face` the strip's index, its 3D frame the first
/// ruling's (`origin` at `a[start]`, `x_axis` along curve a, `normal` the quad normal); a bent
/// strip has no single plane, so `planarity` and `flatten_deviation` are 0.
pub fn fabricate_strips(
    strips: &[StripInput],
    settings: &StripSettings,
) -> Result<StripFabrication, UnrollError> {
    fabricate(strips, settings, false).map(|(fabricated, _)| fabricated)
}

/// [`fabricate_strips`], leaving out every strip that cannot be developed, returned with why,
/// and not stopped by stock too small: a strip with a part between two rulings larger than
/// the sheet is split as on the sheet that holds every such part
/// ([`StripFabrication::sheet_needed`]), and each piece that fits no stock sheet is drawn
/// alone on a sheet of its own size ([`nest_panels_oversize`], as panels are). Fails with the
/// first error only when no strip is left. Pieces keep their strip's index in `strips` as
/// `face`.
pub fn fabricate_strips_leaving_out(
    strips: &[StripInput],
    settings: &StripSettings,
) -> Result<(StripFabrication, Vec<UnrollError>), UnrollError> {
    fabricate(strips, settings, true)
}

/// The parts between two rulings of `strip` whose cut outline fits no sheet of `settings`,
/// each as the rectangle it needs (`panel` is `strip_index`).
fn oversize_quads(
    strip: &UnrolledStrip,
    strip_index: usize,
    settings: &StripSettings,
) -> Vec<Oversize> {
    (0..strip.flat_a.len().saturating_sub(1))
        .filter_map(|r| cut_outline(&strip.outline(r, r + 1), settings.seam_allowance))
        .filter(|cut| !fits_sheet(cut, &settings.sheet))
        .map(|cut| {
            let (width, height) = needed_size(&cut);
            Oversize {
                panel: strip_index,
                width,
                height,
            }
        })
        .collect()
}

/// A strip developed, with its pieces when it was split on the stock (`None`: a part between
/// two rulings is too large for it).
type Developed = (UnrolledStrip, Option<Vec<SplitPiece>>);

fn fabricate(
    strips: &[StripInput],
    settings: &StripSettings,
    leave_out: bool,
) -> Result<(StripFabrication, Vec<UnrollError>), UnrollError> {
    settings.validate()?;
    let mut left_out = Vec::new();
    // Developed and split on the stock; strips with a part too large for it wait (`None`).
    let mut developed: Vec<Option<Developed>> = Vec::with_capacity(strips.len());
    let mut wide = Vec::new();
    for (k, input) in strips.iter().enumerate() {
        let done = unroll(input).and_then(|strip| match split(&strip, settings) {
            Ok(parts) => Ok((strip, Some(parts))),
            Err(UnrollError::QuadTooLarge { .. }) if leave_out => {
                wide.extend(oversize_quads(&strip, k, settings));
                Ok((strip, None))
            }
            Err(e) => Err(e),
        });
        match done {
            Ok(d) => developed.push(Some(d)),
            Err(e @ UnrollError::BadStrip { .. }) if leave_out => {
                left_out.push(e);
                developed.push(None);
            }
            Err(e) => return Err(e),
        }
    }
    // The sheet that holds every part between two rulings: the wide strips are split on it,
    // as a run with that sheet would split them.
    let grown = (!wide.is_empty()).then(|| {
        let (sheet_width, sheet_height) = sheet_holding(&wide, &settings.sheet);
        StripSettings {
            sheet: FabricationSettings {
                sheet_width,
                sheet_height,
                ..settings.sheet.clone()
            },
            ..settings.clone()
        }
    });
    let mut unrolled = Vec::with_capacity(strips.len());
    let mut pieces = Vec::new();
    let mut panels = Vec::new();
    for (k, d) in developed.into_iter().enumerate() {
        let Some((mut strip, parts)) = d else {
            continue;
        };
        let input = &strips[k];
        let parts = match (parts, &grown) {
            (Some(parts), _) => parts,
            (None, Some(grown)) => match split(&strip, grown) {
                Ok(parts) => parts,
                Err(e) => {
                    left_out.push(e);
                    continue;
                }
            },
            (None, None) => continue,
        };
        let many = parts.len() > 1;
        for (j, (start, end, tris, cut)) in parts.into_iter().enumerate() {
            let id = if many {
                format!("{}-{}", strip.id, j + 1)
            } else {
                strip.id.clone()
            };
            let area = area_of(&tris);
            strip.area += area;
            let outline = strip.outline(start, end);
            let cut_area = if settings.seam_allowance > 0.0 {
                triangulate_outline(&cut).map_or(area, |t| area_of(&t))
            } else {
                area
            };
            let x_axis = (input.a[start + 1] - input.a[start]).normalize();
            let across = input.b[start] - input.a[start];
            let normal = x_axis.cross(&across).normalize();
            let samples = &input.a[start..=end];
            let centroid = samples.iter().chain(&input.b[start..=end]).sum::<Vec3>()
                / (2 * samples.len()) as Real;
            panels.push(Panel {
                id: id.clone(),
                kind: PartKind::StripPiece,
                mirrored: false,
                centroid,
                face: k,
                origin: input.a[start],
                x_axis,
                y_axis: normal.cross(&x_axis),
                normal,
                outline,
                perimeter: geometry::perimeter(&cut),
                area: cut_area,
                cut,
                planarity: 0.0,
                flatten_deviation: 0.0,
            });
            strip.pieces.push(pieces.len());
            pieces.push(StripPiece {
                id,
                strip: k,
                start,
                end,
                marks: piece_marks(&strip, input, start, end, settings),
                triangles: tris,
            });
        }
        unrolled.push(strip);
    }
    if unrolled.is_empty() && !left_out.is_empty() {
        return Err(left_out.swap_remove(0));
    }
    let (layout, oversize) = if leave_out {
        nest_panels_oversize(panels, &settings.sheet)?
    } else {
        (nest_panels(panels, &settings.sheet)?, Vec::new())
    };
    verify_layout(&layout)?;
    let sheet_needed = (!oversize.is_empty()).then(|| {
        let mut parts = wide;
        parts.extend(oversize.iter().cloned());
        sheet_holding(&parts, &settings.sheet)
    });
    let fabricated = StripFabrication {
        strips: unrolled,
        pieces,
        layout,
        settings: settings.clone(),
        oversize,
        sheet_needed,
    };
    Ok((fabricated, left_out))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cylinder(n: usize, radius: Real, angle: Real, height: Real) -> StripInput {
        let at = |i: usize, z: Real| {
            let t = angle * i as Real / n as Real;
            Vec3::new(radius * t.cos(), radius * t.sin(), z)
        };
        StripInput {
            id: "S-0".into(),
            a: (0..=n).map(|i| at(i, 0.0)).collect(),
            b: (0..=n).map(|i| at(i, height)).collect(),
            marks: None,
        }
    }

    #[test]
    fn cylinder_is_a_rectangle() {
        let s = cylinder(200, 1500.0, 1.2, 600.0);
        let u = unroll(&s).unwrap();
        assert!(
            u.unroll_distortion_max < 1e-12,
            "{}",
            u.unroll_distortion_max
        );
        assert!(u.development_mismatch < 1e-9);
        assert!(u.developability_max_deg < 1e-9);
        let n = s.a.len() - 1;
        assert!((u.flat_a[n].x - u.length_a).abs() < 1e-9 * u.length_a);
        assert!(u.flat_a.iter().all(|p| p.y.abs() < 1e-9));
        assert!(u.flat_b.iter().all(|p| (p.y - 600.0).abs() < 1e-9));
        // Every inner fold is the angle step, positive (a ridge seen from outside).
        for f in &u.fold_deg[1..n] {
            assert!((f - (1.2 / n as Real).to_degrees()).abs() < 1e-9, "{f}");
        }
    }

    #[test]
    fn twisted_quad_shows_mismatch_and_distortion() {
        let mut s = cylinder(20, 1000.0, 0.5, 300.0);
        s.b[10].z += 5.0;
        s.b[10].x += 8.0;
        let u = unroll(&s).unwrap();
        assert!(u.development_mismatch > 0.1, "{}", u.development_mismatch);
        assert!(u.unroll_distortion_max > 1e-5);
        assert!(u.developability_max_deg > 0.1);
    }

    #[test]
    fn spade_detects_non_simple_outlines() {
        let sq = [(0., 0.), (1., 0.), (1., 1.), (0., 1.)].map(|(x, y)| Vec2::new(x, y));
        let t = triangulate_outline(&sq).unwrap();
        assert_eq!(t.len(), 2);
        assert!((area_of(&t) - 1.0).abs() < 1e-12);
        let bow = [(0., 0.), (1., 1.), (1., 0.), (0., 1.)].map(|(x, y)| Vec2::new(x, y));
        assert!(triangulate_outline(&bow).is_none());
        // A concave outline: only the inside triangles count.
        let l = [(0., 0.), (2., 0.), (2., 1.), (1., 1.), (1., 2.), (0., 2.)]
            .map(|(x, y)| Vec2::new(x, y));
        assert!((area_of(&triangulate_outline(&l).unwrap()) - 3.0).abs() < 1e-12);
        // Touching at a corner.
        let touch = [(0., 0.), (2., 0.), (1., 1.), (2., 2.), (0., 2.), (1., 1.)]
            .map(|(x, y)| Vec2::new(x, y));
        assert!(triangulate_outline(&touch).is_none());
        // A corner on another edge.
        let t_on_edge =
            [(0., 0.), (4., 0.), (4., 2.), (2., 0.0), (0., 2.)].map(|(x, y)| Vec2::new(x, y));
        assert!(triangulate_outline(&t_on_edge).is_none());
    }

    #[test]
    fn bad_input_names_strip_and_ruling() {
        let good = cylinder(10, 1000.0, 0.5, 300.0);
        let check = |s: StripInput, want: &str| {
            let e = fabricate_strips(&[s], &StripSettings::default()).unwrap_err();
            let msg = e.to_string();
            assert!(msg.contains(want), "{msg}");
            assert!(msg.contains("S-0"), "{msg}");
        };
        let mut s = good.clone();
        s.a[3].y = Real::NAN;
        check(s, "ruling 3");
        let mut s = good.clone();
        s.b.pop();
        check(s, "11 points but curve b has 10");
        let mut s = good.clone();
        s.a.truncate(1);
        s.b.truncate(1);
        check(s, "at least 2");
        let mut s = good.clone();
        s.b[4] = s.a[4];
        check(s, "ruling 4: the ruling has zero length");
        let mut s = good.clone();
        s.a[6] = s.a[5];
        check(s, "ruling 5");
        let mut s = good.clone();
        s.a[2].x = Real::INFINITY;
        check(s, "ruling 2");
        let s = StripInput {
            id: "S-0".into(),
            a: vec![],
            b: vec![],
            marks: None,
        };
        check(s, "0 rulings");
    }

    #[test]
    fn long_strip_is_split_to_fit_the_sheet() {
        // 10 m of flat strip on a 4 m sheet: 3 pieces, cut marks on both sides of each cut.
        let s = cylinder(100, 1e5, 0.1, 300.0);
        let f = fabricate_strips(&[s], &StripSettings::default()).unwrap();
        assert_eq!(f.pieces.len(), 3);
        assert_eq!(f.strips[0].pieces, vec![0, 1, 2]);
        assert_eq!(f.pieces[1].id, "S-0-2");
        for (p, q) in f.pieces.iter().zip(&f.pieces[1..]) {
            assert_eq!(p.end, q.start);
            let cuts = |x: &StripPiece| {
                x.marks
                    .iter()
                    .filter(|m| matches!(m.kind, MarkKind::Cut { ruling, .. } if ruling == p.end))
                    .count()
            };
            assert_eq!((cuts(p), cuts(q)), (2, 2));
        }
    }
}
