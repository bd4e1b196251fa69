//! Initial meshes along principal curvature lines: their quads are nearly planar from the
//! start, because a principal net is a conjugate net (the paper's section on PQ meshes).

use super::init::{MAX_LEVELS, grid_faces, grid_size_for_panel, param_grid, surface_area};
use super::{InitError, MAX_LAYOUT_FACES, check_panel_layout, finest_faces};
use crate::math::{Real, Vec3};
use crate::mesh::{Grid, PolyMesh};
use crate::surfaces::ParametricSurface;
use std::collections::HashMap;

/// Settings of [`principal_grid`].
#[derive(Debug, Clone, PartialEq)]
pub struct PrincipalOptions {
    /// Target edge length, mm: spacing of the traced lines along each other.
    pub edge_length: Real,
    /// Parameters `(u, v)` of the seed point; `None` = the domain centre.
    pub seed: Option<(Real, Real)>,
    /// A point counts as umbilic when `|k1 - k2| / (|k1| + |k2|)` is below this; principal
    /// directions there are undefined or unreliable.
    pub umbilic_tolerance: Real,
    /// Integration steps per target edge length.
    pub steps_per_edge: usize,
    /// Largest number of faces accepted at the finest level.
    pub max_faces: usize,
    /// Faces of the finest level per face of this net: 4^(levels − 1) when the net is the
    /// coarsest level of a coarse-to-fine run.
    pub finest_factor: usize,
}

impl Default for PrincipalOptions {
    fn default() -> Self {
        PrincipalOptions {
            edge_length: 1500.0,
            seed: None,
            umbilic_tolerance: 1e-3,
            steps_per_edge: 16,
            max_faces: MAX_LAYOUT_FACES,
            finest_factor: 1,
        }
    }
}

/// Result of [`principal_grid`].
#[derive(Debug, Clone, PartialEq)]
pub struct PrincipalInit {
    /// The mesh. It carries a [`Grid`] when every net vertex of the index rectangle exists;
    /// where the principal lines leave the domain obliquely only complete quads are kept.
    pub mesh: PolyMesh,
    /// Why the parameter grid was used instead (totally umbilic surface), if it was.
    pub fallback: Option<String>,
    /// Seed actually used (moved off an umbilic if needed).
    pub seed: (Real, Real),
    /// Remarks for the report, e.g. that the seed was moved.
    pub notes: Vec<String>,
}

/// Re-exported: the principal frame lives with the rest of the curvature analysis.
pub use crate::surfaces::curvature::{PrincipalFrame, principal_frame};

/// Which of the two principal families a line follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Family {
    First,
    Second,
}

/// The traced lines' shared context.
struct Tracer<'a> {
    s: &'a dyn ParametricSurface,
    dom: ([Real; 2], [Real; 2]),
    tol: Real,
    step: Real,
    max_steps: usize,
}

/// A traced principal line: parameter points and 3D arc length from the seed (negative behind).
struct Line {
    uv: Vec<[Real; 2]>,
    arc: Vec<Real>,
}

impl Tracer<'_> {
    fn inside(&self, p: [Real; 2]) -> bool {
        let ([u0, u1], [v0, v1]) = self.dom;
        p[0] >= u0 && p[0] <= u1 && p[1] >= v0 && p[1] <= v1
    }

    /// Unit principal direction at `p` of the family closest to `prev` (continuity beats the
    /// k1/k2 label, which swaps across umbilic curves), signed to agree with `prev`.
    fn direction(&self, p: [Real; 2], prev: [Real; 2]) -> Option<[Real; 2]> {
        let fr = principal_frame(self.s, p[0], p[1])?;
        if fr.anisotropy() < self.tol {
            return None;
        }
        let [fu, fv] = fr.tangents;
        let tangent = |w: [Real; 2]| fu * w[0] + fv * w[1];
        let tp = tangent(prev);
        let (c1, c2) = (tangent(fr.d1).dot(&tp), tangent(fr.d2).dot(&tp));
        let (w, c) = if c1.abs() >= c2.abs() {
            (fr.d1, c1)
        } else {
            (fr.d2, c2)
        };
        Some(if c < 0.0 { [-w[0], -w[1]] } else { w })
    }

    /// Traces one way from `start` with RK4 until the line leaves the domain, meets an umbilic
    /// or closes on itself; the last point is clipped onto the domain boundary.
    fn trace_half(&self, start: [Real; 2], dir0: [Real; 2]) -> Vec<[Real; 2]> {
        let h = self.step;
        let mut pts = vec![start];
        let mut p = start;
        let mut prev = dir0;
        let add = |p: [Real; 2], k: [Real; 2], t: Real| [p[0] + t * k[0], p[1] + t * k[1]];
        let mut away = false;
        let start_point = self.s.eval(start[0], start[1]);
        for _ in 0..self.max_steps {
            let Some(k1) = self.direction(p, prev) else {
                break;
            };
            let Some(k2) = self.direction(add(p, k1, 0.5 * h), k1) else {
                break;
            };
            let Some(k3) = self.direction(add(p, k2, 0.5 * h), k1) else {
                break;
            };
            let Some(k4) = self.direction(add(p, k3, h), k1) else {
                break;
            };
            let d = [
                (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]) / 6.0,
                (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]) / 6.0,
            ];
            let next = add(p, d, h);
            if !self.inside(next) {
                pts.push(self.clip(p, next));
                break;
            }
            // A closed line (e.g. a full parallel) stops when it gets back to its start.
            let back = (self.s.eval(next[0], next[1]) - start_point).norm();
            if back > 2.0 * h {
                away = true;
            } else if away && back < 0.5 * h {
                break;
            }
            pts.push(next);
            prev = k1;
            p = next;
        }
        pts
    }

    /// Point where the segment `a → b` (with `a` inside) leaves the domain.
    fn clip(&self, a: [Real; 2], b: [Real; 2]) -> [Real; 2] {
        let ([u0, u1], [v0, v1]) = self.dom;
        let mut t: Real = 1.0;
        for k in 0..2 {
            let (lo, hi) = if k == 0 { (u0, u1) } else { (v0, v1) };
            let d = b[k] - a[k];
            if b[k] > hi && d > 0.0 {
                t = t.min((hi - a[k]) / d);
            }
            if b[k] < lo && d < 0.0 {
                t = t.min((lo - a[k]) / d);
            }
        }
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    }

    /// The whole line of `family` through `seed`, both ways, with arc length from the seed.
    fn trace(&self, seed: [Real; 2], family: Family) -> Option<Line> {
        let fr = principal_frame(self.s, seed[0], seed[1])?;
        if fr.anisotropy() < self.tol {
            return None;
        }
        let d = match family {
            Family::First => fr.d1,
            Family::Second => fr.d2,
        };
        let fwd = self.trace_half(seed, d);
        let bwd = self.trace_half(seed, [-d[0], -d[1]]);
        let mut uv: Vec<[Real; 2]> = bwd.into_iter().rev().collect();
        let origin = uv.len() - 1;
        uv.extend(fwd.into_iter().skip(1));
        let pts: Vec<Vec3> = uv.iter().map(|p| self.s.eval(p[0], p[1])).collect();
        let mut arc = vec![0.0; uv.len()];
        for i in (0..origin).rev() {
            arc[i] = arc[i + 1] - (pts[i + 1] - pts[i]).norm();
        }
        for i in origin + 1..uv.len() {
            arc[i] = arc[i - 1] + (pts[i] - pts[i - 1]).norm();
        }
        Some(Line { uv, arc })
    }
}

impl Line {
    /// Point at arc length `s` (clamped to the line).
    fn at_arc(&self, s: Real) -> [Real; 2] {
        let i = self
            .arc
            .partition_point(|&a| a <= s)
            .clamp(1, self.arc.len() - 1)
            - 1;
        let (a, b) = (self.arc[i], self.arc[i + 1]);
        let t = if b > a {
            ((s - a) / (b - a)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (p, q) = (self.uv[i], self.uv[i + 1]);
        [p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])]
    }

    /// Stations `(index, arc length, point)`: at arc length `k · spacing` for every integer
    /// `k` the line reaches, plus one at each end point that `on_edge` accepts when more than
    /// [`END_STATION_MIN`] of a spacing is left there, so the net reaches the domain's edge
    /// with a narrower last strip instead of stopping short of it.
    fn stations(
        &self,
        spacing: Real,
        on_edge: impl Fn([Real; 2]) -> bool,
    ) -> Vec<(i64, Real, [Real; 2])> {
        if self.arc.len() < 2 {
            return self.uv.first().map(|&p| (0, 0.0, p)).into_iter().collect();
        }
        let (lo, hi) = (self.arc[0], self.arc[self.arc.len() - 1]);
        let k0 = (lo / spacing).ceil() as i64;
        let k1 = (hi / spacing).floor() as i64;
        let mut st: Vec<(i64, Real, [Real; 2])> = (k0..=k1)
            .map(|k| {
                let s = k as Real * spacing;
                (k, s, self.at_arc(s))
            })
            .collect();
        // Just inside the end, so a line traced from it along a straight domain edge does
        // not step out at once.
        let inset = END_STATION_INSET * spacing;
        if hi - k1 as Real * spacing > END_STATION_MIN * spacing
            && on_edge(self.uv[self.uv.len() - 1])
        {
            st.push((k1 + 1, hi - inset, self.at_arc(hi - inset)));
        }
        if k0 as Real * spacing - lo > END_STATION_MIN * spacing && on_edge(self.uv[0]) {
            st.insert(0, (k0 - 1, lo + inset, self.at_arc(lo + inset)));
        }
        st
    }
}

/// Shortest remnant, as a fraction of the spacing, that gets an end station (a narrower
/// boundary strip); shorter remnants are left bare rather than cut as slivers, which cost as
/// much handling as a full panel (and, on conical meshes, pull the boundary off the surface).
const END_STATION_MIN: Real = 0.5;
/// Sine of the largest angle between a domain edge and a principal direction for the edge to
/// count as a principal line (end stations go only there).
const EDGE_PRINCIPAL_SIN: Real = 1e-6;
/// How far inside a line's end its end station sits, as a fraction of the spacing.
const END_STATION_INSET: Real = 1e-7;

/// Intersection of segments `p → p2` and `q → q2` in the parameter plane: the parameters along
/// each, if they cross.
fn segment_cross(p: [Real; 2], p2: [Real; 2], q: [Real; 2], q2: [Real; 2]) -> Option<(Real, Real)> {
    let r = [p2[0] - p[0], p2[1] - p[1]];
    let s = [q2[0] - q[0], q2[1] - q[1]];
    let den = r[0] * s[1] - r[1] * s[0];
    if den == 0.0 {
        return None;
    }
    let w = [q[0] - p[0], q[1] - p[1]];
    let t = (w[0] * s[1] - w[1] * s[0]) / den;
    let u = (w[0] * r[1] - w[1] * r[0]) / den;
    ((0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u)).then_some((t, u))
}

/// Net quads with an edge outside `[MIN_EDGE_RATIO, MAX_EDGE_RATIO]` times the target length,
/// or an area below `MIN_AREA_RATIO` times its square, are dropped as broken.
const MIN_EDGE_RATIO: Real = 0.1;
/// See [`MIN_EDGE_RATIO`].
const MAX_EDGE_RATIO: Real = 2.0;
/// See [`MIN_EDGE_RATIO`].
const MIN_AREA_RATIO: Real = 0.02;
/// Net quads with a corner angle outside 60°..120° (|cos| above this) are dropped.
const MAX_CORNER_COS: Real = 0.5;

/// Umbilic test grid per direction, for the totally-umbilic check and the seed search.
const UMBILIC_SAMPLES: usize = 12;

/// Finest-level faces of a principal net over `area` mm² at any panel size: the area over
/// the panel's square (the size check of [`principal_layout`]).
pub fn principal_faces(area: Real) -> impl Fn(Real) -> Real {
    move |panel_size| area / (panel_size * panel_size)
}

/// The coarsest level of a `levels`-level layout along principal curvature lines with panels
/// of about `panel_size` at the finest level (`1 ≤ levels ≤` [`MAX_LEVELS`]). The surface's
/// area bounds the size before any line is traced: a finest level over [`MAX_LAYOUT_FACES`]
/// is refused, naming `model.panel_size`.
pub fn principal_layout(
    surface: &dyn ParametricSurface,
    panel_size: Real,
    levels: usize,
    seed: Option<(Real, Real)>,
) -> Result<PrincipalInit, InitError> {
    if !(panel_size.is_finite() && panel_size > 0.0) {
        return Err(InitError::BadLength {
            param: "panel_size",
            value: panel_size,
        });
    }
    let levels = levels.clamp(1, MAX_LEVELS);
    check_panel_layout(panel_size, &principal_faces(surface_area(surface)))?;
    let coarsen = (1usize << (levels - 1)) as Real;
    let opts = PrincipalOptions {
        edge_length: panel_size * coarsen,
        finest_factor: finest_faces(1.0, levels) as usize,
        seed,
        ..Default::default()
    };
    principal_grid(surface, &opts)
}

/// Quad mesh along the principal curvature lines of `surface` with edges of about
/// `opts.edge_length`: lines of the second family are traced through the seed, lines of the
/// first family through stations spaced along it (and vice versa), and the net's vertices are
/// their crossings. Falls back to the parameter grid on a totally umbilic surface.
pub fn principal_grid(
    surface: &dyn ParametricSurface,
    opts: &PrincipalOptions,
) -> Result<PrincipalInit, InitError> {
    let h = opts.edge_length;
    if !(h.is_finite() && h > 0.0) {
        return Err(InitError::BadLength {
            param: "edge_length",
            value: h,
        });
    }
    let dom = surface.domain();
    let ([u0, u1], [v0, v1]) = dom;
    let mut seed = opts.seed.unwrap_or((0.5 * (u0 + u1), 0.5 * (v0 + v1)));
    if !(seed.0 >= u0 && seed.0 <= u1 && seed.1 >= v0 && seed.1 <= v1) {
        return Err(InitError::SeedOutsideDomain {
            u: seed.0,
            v: seed.1,
            u0,
            u1,
            v0,
            v1,
        });
    }
    let tol = opts.umbilic_tolerance;
    let aniso = |u: Real, v: Real| principal_frame(surface, u, v).map_or(0.0, |f| f.anisotropy());
    let mut notes = Vec::new();

    // Totally umbilic (sphere, plane): every direction is principal, the parameter grid is as
    // good as any.
    let n = UMBILIC_SAMPLES;
    let grid_pts: Vec<(Real, Real)> = (0..n * n)
        .map(|k| {
            let (i, j) = (k % n, k / n);
            (
                u0 + (u1 - u0) * (i as Real + 0.5) / n as Real,
                v0 + (v1 - v0) * (j as Real + 0.5) / n as Real,
            )
        })
        .collect();
    if grid_pts.iter().all(|&(u, v)| aniso(u, v) < tol) {
        let (rows, cols) = grid_size_for_panel(surface, h)?;
        return Ok(PrincipalInit {
            mesh: param_grid(surface, rows, cols),
            fallback: Some(
                "the surface is umbilic everywhere (sphere or plane): every direction is principal, \
                 so the parameter grid was used"
                    .to_string(),
            ),
            seed,
            notes,
        });
    }
    if aniso(seed.0, seed.1) < tol {
        let best = grid_pts
            .iter()
            .copied()
            .filter(|&(u, v)| aniso(u, v) >= tol)
            .min_by(|a, b| {
                let d = |p: &(Real, Real)| {
                    ((p.0 - seed.0) / (u1 - u0)).powi(2) + ((p.1 - seed.1) / (v1 - v0)).powi(2)
                };
                d(a).total_cmp(&d(b))
            });
        if let Some(b) = best {
            notes.push(format!(
                "seed ({}, {}) is an umbilic; moved to ({}, {})",
                seed.0, seed.1, b.0, b.1
            ));
            seed = b;
        }
    }

    let tracer = Tracer {
        s: surface,
        dom,
        tol,
        step: h / opts.steps_per_edge.max(2) as Real,
        max_steps: 200_000,
    };
    let s0 = [seed.0, seed.1];
    let no_faces = |reason: &str| InitError::NoFaces {
        reason: reason.to_string(),
    };
    let c1 = tracer
        .trace(s0, Family::First)
        .ok_or_else(|| no_faces("the seed is umbilic"))?;
    let c2 = tracer
        .trace(s0, Family::Second)
        .ok_or_else(|| no_faces("the seed is umbilic"))?;
    // A seed line that ends on an edge of the domain along which the other family runs (a
    // principal line: the rim of a dome, the end meridian of a surface of revolution) gets
    // an end station there, so the net reaches that edge. Elsewhere the edge cuts across the
    // net and a partial row would only leave notches in the boundary.
    let edge_tol = 1e-9 * ((u1 - u0).abs() + (v1 - v0).abs());
    let edge_follows = |family: Family| {
        move |p: [Real; 2]| {
            let along = if (p[0] - u0).abs() <= edge_tol || (p[0] - u1).abs() <= edge_tol {
                [0.0, 1.0]
            } else if (p[1] - v0).abs() <= edge_tol || (p[1] - v1).abs() <= edge_tol {
                [1.0, 0.0]
            } else {
                return false;
            };
            let Some(fr) = principal_frame(surface, p[0], p[1]) else {
                return false;
            };
            let d = match family {
                Family::First => fr.d1,
                Family::Second => fr.d2,
            };
            let [fu, fv] = fr.tangents;
            let (a, b) = (fu * d[0] + fv * d[1], fu * along[0] + fv * along[1]);
            a.cross(&b).norm() <= EDGE_PRINCIPAL_SIN * a.norm() * b.norm()
        }
    };
    // Rows are first-family lines through stations on the second-family seed line.
    let rows_st = c2.stations(h, edge_follows(Family::First));
    let cols_st = c1.stations(h, edge_follows(Family::Second));
    // The stations along the seed lines bound the net; the area check of
    // `principal_layout` usually refuses an oversized one before any tracing.
    let estimate = (rows_st.len() * cols_st.len()) as Real * opts.finest_factor.max(1) as Real;
    if estimate > opts.max_faces as Real {
        return Err(InitError::TooLarge {
            what: "model.panel_size".into(),
            faces: estimate,
            advice: "give a larger model.panel_size".into(),
        });
    }
    // Row lines (fixed k) follow the first family, column lines (fixed m) the second.
    // Each with its index and its station's arc length along the seed line it crosses.
    // The two families are traced on two threads.
    let trace_all = |stations: &[(i64, Real, [Real; 2])], family: Family| {
        stations
            .iter()
            .filter_map(|&(k, a, p)| tracer.trace(p, family).map(|l| (k, a, l)))
            .collect::<Vec<(i64, Real, Line)>>()
    };
    let (row_lines, col_lines) = std::thread::scope(|scope| {
        let rows = scope.spawn(|| trace_all(&rows_st, Family::First));
        let cols = trace_all(&cols_st, Family::Second);
        (rows.join(), cols)
    });
    let row_lines = row_lines.map_err(|_| no_faces("a tracing thread failed"))?;

    // Bucket the column-line segments over the domain, then cross every row-line segment
    // with the segments in its cells.
    let total: usize = col_lines.iter().map(|(_, _, l)| l.uv.len()).sum();
    let b = ((total as Real).sqrt() as usize).clamp(8, 1024);
    let cell = |p: [Real; 2]| {
        let cu = (((p[0] - u0) / (u1 - u0)) * b as Real)
            .floor()
            .clamp(0.0, (b - 1) as Real) as usize;
        let cv = (((p[1] - v0) / (v1 - v0)) * b as Real)
            .floor()
            .clamp(0.0, (b - 1) as Real) as usize;
        (cu, cv)
    };
    let mut buckets: Vec<Vec<(u32, u32)>> = vec![Vec::new(); b * b];
    for (li, (_, _, l)) in col_lines.iter().enumerate() {
        for si in 0..l.uv.len().saturating_sub(1) {
            let (ca, cb) = (cell(l.uv[si]), cell(l.uv[si + 1]));
            for cu in ca.0.min(cb.0)..=ca.0.max(cb.0) {
                for cv in ca.1.min(cb.1)..=ca.1.max(cb.1) {
                    buckets[cv * b + cu].push((li as u32, si as u32));
                }
            }
        }
    }
    // Crossing of (row k, column m): keep the one nearest both lines' stations.
    let mut cross: HashMap<(i64, i64), ([Real; 2], Real)> = HashMap::new();
    for (k, row_arc, l) in &row_lines {
        for si in 0..l.uv.len().saturating_sub(1) {
            let (p, p2) = (l.uv[si], l.uv[si + 1]);
            let (ca, cb) = (cell(p), cell(p2));
            for cu in ca.0.min(cb.0)..=ca.0.max(cb.0) {
                for cv in ca.1.min(cb.1)..=ca.1.max(cb.1) {
                    for &(li, sj) in &buckets[cv * b + cu] {
                        let (m, col_arc, lc) = &col_lines[li as usize];
                        let (q, q2) = (lc.uv[sj as usize], lc.uv[sj as usize + 1]);
                        if let Some((t, w)) = segment_cross(p, p2, q, q2) {
                            let a1 = l.arc[si] + t * (l.arc[si + 1] - l.arc[si]);
                            let a2 = lc.arc[sj as usize]
                                + w * (lc.arc[sj as usize + 1] - lc.arc[sj as usize]);
                            let score = (a1 - col_arc).abs() + (a2 - row_arc).abs();
                            let at = [p[0] + t * (p2[0] - p[0]), p[1] + t * (p2[1] - p[1])];
                            let e = cross.entry((*k, *m)).or_insert((at, score));
                            if score < e.1 {
                                *e = (at, score);
                            }
                        }
                    }
                }
            }
        }
    }
    if cross.is_empty() {
        return Err(no_faces("no two principal lines cross inside the domain"));
    }
    let kmin = cross.keys().map(|k| k.0).min().unwrap_or(0);
    let kmax = cross.keys().map(|k| k.0).max().unwrap_or(0);
    let mmin = cross.keys().map(|k| k.1).min().unwrap_or(0);
    let mmax = cross.keys().map(|k| k.1).max().unwrap_or(0);
    let (rows, cols) = ((kmax - kmin) as usize, (mmax - mmin) as usize);

    // Orientation: the first family runs along a row; flip the column order if that makes the
    // faces disagree with du × dv.
    let fr =
        principal_frame(surface, seed.0, seed.1).ok_or_else(|| no_faces("the seed is singular"))?;
    let (fu, fv) = (surface.du(seed.0, seed.1), surface.dv(seed.0, seed.1));
    let t1 = fu * fr.d1[0] + fv * fr.d1[1];
    let t2 = fu * fr.d2[0] + fv * fr.d2[1];
    let flip = t1.cross(&t2).dot(&fu.cross(&fv)) < 0.0;
    let col_of = |m: i64| {
        if flip {
            (mmax - m) as usize
        } else {
            (m - mmin) as usize
        }
    };

    // A quad is kept when its four crossings exist and it is a sane panel: edges near the
    // target length and the right way round (a wrong pick among repeated crossings shows up
    // as a long or flipped edge).
    let quad_of = |k: i64, m: i64| {
        let (ma, mb) = if flip { (m, m - 1) } else { (m, m + 1) };
        [(k, ma), (k, mb), (k + 1, mb), (k + 1, ma)]
    };
    let good = |quad: &[(i64, i64); 4]| {
        let Some(uv) = quad
            .iter()
            .map(|q| cross.get(q).map(|c| c.0))
            .collect::<Option<Vec<_>>>()
        else {
            return false;
        };
        let p: Vec<Vec3> = uv.iter().map(|w| surface.eval(w[0], w[1])).collect();
        let edges_ok = (0..4).all(|i| {
            let l = (p[(i + 1) % 4] - p[i]).norm();
            l >= MIN_EDGE_RATIO * h && l <= MAX_EDGE_RATIO * h
        });
        // Principal directions are orthogonal, so a sound net quad is nearly a rectangle;
        // skewed ones come from the singular net around an umbilic.
        let corners_ok = (0..4).all(|i| {
            let (a, b) = (p[(i + 1) % 4] - p[i], p[(i + 3) % 4] - p[i]);
            a.dot(&b).abs() <= MAX_CORNER_COS * a.norm() * b.norm()
        });
        let n = surface
            .du(uv[0][0], uv[0][1])
            .cross(&surface.dv(uv[0][0], uv[0][1]));
        let area = crate::mesh::vector_area(&p);
        edges_ok && corners_ok && area.dot(&n) > MIN_AREA_RATIO * h * h * n.norm()
    };
    let all_good =
        (kmin..kmax).all(|k| (mmin..mmax).all(|m| good(&quad_of(k, if flip { m + 1 } else { m }))));
    let complete = rows > 0 && cols > 0 && cross.len() == (rows + 1) * (cols + 1) && all_good;
    let mesh = if complete {
        let mut vertices = vec![Vec3::zeros(); (rows + 1) * (cols + 1)];
        for (&(k, m), &(p, _)) in &cross {
            vertices[(k - kmin) as usize * (cols + 1) + col_of(m)] = surface.eval(p[0], p[1]);
        }
        PolyMesh {
            vertices,
            faces: grid_faces(rows, cols),
            grid: Some(Grid { rows, cols }),
        }
    } else {
        // Keep only complete, sane quads; number vertices in row-major order of net index.
        let mut keys: Vec<(i64, i64)> = cross.keys().copied().collect();
        keys.sort_unstable_by_key(|&(k, m)| (k, col_of(m)));
        let mut faces = Vec::new();
        let mut used: HashMap<(i64, i64), usize> = HashMap::new();
        let mut vertices = Vec::new();
        for &(k, m) in &keys {
            let quad = quad_of(k, m);
            if good(&quad) {
                let f = quad
                    .iter()
                    .map(|q| {
                        *used.entry(*q).or_insert_with(|| {
                            let p = cross[q].0;
                            vertices.push(surface.eval(p[0], p[1]));
                            vertices.len() - 1
                        })
                    })
                    .collect();
                faces.push(f);
            }
        }
        PolyMesh::new(vertices, faces)
    };
    if mesh.faces.is_empty() {
        return Err(no_faces("the lines cross too rarely for a quad"));
    }
    if !complete {
        notes.push(format!(
            "principal lines leave the domain obliquely: {} complete quads kept, no grid structure",
            mesh.faces.len()
        ));
    }
    Ok(PrincipalInit {
        mesh,
        fallback: None,
        seed,
        notes,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quality::{planarity, polygon_planarity};
    use crate::surfaces::*;

    fn max_planarity(m: &PolyMesh) -> Real {
        planarity(m).into_iter().fold(0.0, Real::max)
    }

    #[test]
    fn revolution_net_is_meridians_and_parallels() {
        let s = Revolution::new(RevolutionParams::default()).unwrap();
        let r = principal_grid(
            &s,
            &PrincipalOptions {
                edge_length: 2000.0,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(r.fallback.is_none());
        let m = &r.mesh;
        m.validate_quads().unwrap();
        let g = m.grid.expect("a full grid on a surface of revolution");
        assert!(g.rows >= 5 && g.cols >= 5, "{g:?}");
        let p = max_planarity(m);
        eprintln!(
            "revolution principal net {}x{}: max planarity {p:e}",
            g.rows, g.cols
        );
        assert!(p < 1e-10);
        // One edge family lies in meridian planes (constant azimuth), the other in parallels
        // (constant z).
        let id = |r: usize, c: usize| r * (g.cols + 1) + c;
        let az = |p: Vec3| p.y.atan2(p.x);
        let (mut meridian_rows, mut parallel_rows) = (true, true);
        for r in 0..=g.rows {
            for c in 0..g.cols {
                let (a, b) = (m.vertices[id(r, c)], m.vertices[id(r, c + 1)]);
                meridian_rows &= (az(a) - az(b)).abs() < 1e-9;
                parallel_rows &= (a.z - b.z).abs() < 1e-6;
            }
        }
        assert!(meridian_rows ^ parallel_rows);
        // Meridians and parallels make a conical mesh where a vertex's neighbours are evenly
        // spaced (mirror symmetry about its meridian plane gives ω1 = ω4 and ω2 = ω3): the
        // known answer of the conical model. The narrower strips along the domain's edges
        // break the symmetry for the row and column next to them.
        let conical = crate::quality::conical_defects(m);
        assert!(conical.len() >= (g.rows - 1) * (g.cols - 1));
        let even = |v: usize| {
            let (r, c) = (v / (g.cols + 1), v % (g.cols + 1));
            (2..=g.rows - 2).contains(&r) && (2..=g.cols - 2).contains(&c)
        };
        let worst = conical
            .iter()
            .filter(|d| even(d.0))
            .map(|d| d.1)
            .fold(0.0, Real::max);
        eprintln!("revolution principal net: max conical defect {worst:e}");
        assert!(worst < 1e-8, "{worst}");
        // Same resolution parameter grid is also planar here; it is a principal net too.
        assert!(max_planarity(&param_grid(&s, g.rows, g.cols)) < 1e-10);
    }

    /// Net area over the area of a fine parameter grid of the whole domain.
    fn coverage(s: &dyn ParametricSurface, m: &PolyMesh) -> Real {
        m.area() / param_grid(s, 300, 300).area()
    }

    #[test]
    fn nets_reach_the_domain_edges() {
        // The boundary of a surface of revolution's domain is made of principal lines, so the
        // net reaches it all round, with narrower strips along the edges.
        let s = Revolution::new(RevolutionParams::default()).unwrap();
        let opts = PrincipalOptions {
            edge_length: 2000.0,
            ..Default::default()
        };
        let m = principal_grid(&s, &opts).unwrap().mesh;
        let c = coverage(&s, &m);
        eprintln!("revolution net covers {:.1} %", 100.0 * c);
        assert!(c > 0.99, "{c}");
        // The default canopy: its y = 0 edge is a line of mirror symmetry, so a principal
        // line, and the net gets an end strip along it (61 % of the plan without it). Its
        // other edges cut across the net and stay ragged.
        let s = Wave::new(WaveParams {
            amplitude: 2500.0,
            wavelength_x: 40000.0,
            wavelength_y: 80000.0,
            ..Default::default()
        })
        .unwrap();
        let opts = PrincipalOptions {
            edge_length: 1500.0,
            ..Default::default()
        };
        let m = principal_grid(&s, &opts).unwrap().mesh;
        let c = coverage(&s, &m);
        eprintln!("default canopy net covers {:.1} %", 100.0 * c);
        assert!(c > 0.7, "{c}");
    }

    #[test]
    fn cylinder_net_is_rulings_and_circles() {
        let p = RevolutionParams {
            profile: vec![[10000.0, 0.0], [10000.0, 12000.0]],
            azimuth_min_deg: 0.0,
            azimuth_max_deg: 120.0,
        };
        let s = Revolution::new(p).unwrap();
        let r = principal_grid(
            &s,
            &PrincipalOptions {
                edge_length: 1500.0,
                ..Default::default()
            },
        )
        .unwrap();
        let m = &r.mesh;
        m.validate_quads().unwrap();
        assert!(m.grid.is_some() && r.fallback.is_none());
        assert!(max_planarity(m) < 1e-10);
        // Every vertex on the cylinder, every face a rectangle.
        assert!(
            m.vertices
                .iter()
                .all(|v| (v.x.hypot(v.y) - 10000.0).abs() < 1e-6)
        );
        assert!(
            crate::quality::angle_defects(m)
                .into_iter()
                .fold(0.0, Real::max)
                < 1e-9
        );
    }

    #[test]
    fn torus_net_is_planar_and_oriented() {
        let s = Torus::new(TorusParams::default()).unwrap();
        let r = principal_grid(
            &s,
            &PrincipalOptions {
                edge_length: 2500.0,
                ..Default::default()
            },
        )
        .unwrap();
        let m = &r.mesh;
        m.validate_quads().unwrap();
        assert!(m.grid.is_some());
        let p = max_planarity(m);
        eprintln!("torus principal net {:?}: max planarity {p:e}", m.grid);
        assert!(p < 1e-10);
        // Faces agree with du × dv (outward).
        for f in 0..m.faces.len() {
            let q = m.face_points(f);
            let c = q.iter().sum::<Vec3>() / 4.0;
            let axis_pt = Vec3::new(c.x, c.y, 0.0).normalize() * 20000.0;
            assert!(crate::mesh::vector_area(&q).dot(&(c - axis_pt)) > 0.0);
        }
        // Edge lengths near the target.
        let l = m.mean_edge_length();
        assert!(l > 1500.0 && l < 3000.0, "{l}");
    }

    #[test]
    fn hypar_net_beats_parameter_grid() {
        let s = Hypar::new(HyparParams::default()).unwrap();
        let edge = 1500.0;
        let r = principal_grid(
            &s,
            &PrincipalOptions {
                edge_length: edge,
                ..Default::default()
            },
        )
        .unwrap();
        let m = &r.mesh;
        m.validate_quads().unwrap();
        let (rows, cols) = grid_size_for_panel(&s, edge).unwrap();
        let pg = param_grid(&s, rows, cols);
        let (pp, pq) = (max_planarity(m), max_planarity(&pg));
        let mean = |m: &PolyMesh| planarity(m).iter().sum::<Real>() / m.faces.len() as Real;
        eprintln!(
            "hypar: principal net {} quads, max planarity {pp:e} (mean {:e}); parameter grid {rows}x{cols} max {pq:e} (mean {:e}); ratio {:.0}",
            m.faces.len(),
            mean(m),
            mean(&pg),
            pq / pp
        );
        assert!(m.faces.len() > 100);
        assert!(pq / pp > 20.0, "ratio {}", pq / pp);
        // Edges are roughly the target length.
        let l = m.mean_edge_length();
        assert!(l > 0.6 * edge && l < 1.6 * edge, "{l}");
    }

    #[test]
    fn wave_net_is_nearly_planar() {
        let s = Wave::new(WaveParams::default()).unwrap();
        let r = principal_grid(
            &s,
            &PrincipalOptions {
                edge_length: 1500.0,
                ..Default::default()
            },
        )
        .unwrap();
        r.mesh.validate_quads().unwrap();
        let p: Vec<Real> = (0..r.mesh.faces.len())
            .map(|f| polygon_planarity(&r.mesh.face_points(f)))
            .collect();
        let mean = p.iter().sum::<Real>() / p.len() as Real;
        let pg = param_grid(&s, 14, 20);
        let mean_pg = planarity(&pg).iter().sum::<Real>() / pg.faces.len() as Real;
        eprintln!(
            "wave: principal net {} quads, mean planarity {mean:e}; parameter grid mean {mean_pg:e}",
            p.len()
        );
        assert!(mean_pg / mean > 20.0, "ratio {}", mean_pg / mean);
    }

    #[test]
    fn sphere_falls_back_and_bad_input_is_an_error() {
        let p = DomeParams {
            semi_axis_x: 15000.0,
            semi_axis_y: 15000.0,
            semi_axis_z: 15000.0,
            ..Default::default()
        };
        let s = Dome::new(p).unwrap();
        let r = principal_grid(
            &s,
            &PrincipalOptions {
                edge_length: 3000.0,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(r.fallback.is_some());
        assert!(r.mesh.grid.is_some());
        let h = Hypar::new(HyparParams::default()).unwrap();
        let bad = PrincipalOptions {
            seed: Some((1e6, 0.0)),
            ..Default::default()
        };
        assert!(matches!(
            principal_grid(&h, &bad),
            Err(InitError::SeedOutsideDomain { .. })
        ));
        let bad = PrincipalOptions {
            edge_length: -1.0,
            ..Default::default()
        };
        assert!(matches!(
            principal_grid(&h, &bad),
            Err(InitError::BadLength { .. })
        ));
    }

    #[test]
    fn oblate_dome_uses_principal_lines() {
        let s = Dome::new(DomeParams::default()).unwrap();
        let r = principal_grid(
            &s,
            &PrincipalOptions {
                edge_length: 2500.0,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(r.fallback.is_none());
        let p = max_planarity(&r.mesh);
        eprintln!(
            "oblate dome principal net: {} quads, max planarity {p:e}",
            r.mesh.faces.len()
        );
        assert!(p < 1e-9);
    }
}
