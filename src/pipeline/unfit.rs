//! Panels the run's net leaves unfit to cut: the run still writes its report and its outputs,
//! marked not for fabrication, instead of stopping before them.
//!
//! Three things no panel outline survives: a face whose flat outline crosses itself (its
//! corners turn against its normal: the net folded there), a face with an edge shorter than
//! the joint, which the joint inset collapses, and a part larger than the stock sheet. They
//! are outcomes of the design with its fabrication settings, not input that cannot be run, so
//! they end like any other missed tolerance, for every model kind: exit 1, a `MISSED` line and
//! a miss in the report naming the parts and the keys, a warning saying what to do.

use crate::fabricate::nesting::{self, Oversize};
use crate::fabricate::panels::{FlattenFailure, PartKind, flatten_part_as};
use crate::fabricate::{self, FabricationError, FabricationSettings, Panel, PanelLayout};
use crate::math::{Real, Vec3};
use crate::mesh::PolyMesh;
use crate::report::Miss;

/// Faces whose panels could only be drawn in a fallback form.
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct Unfit {
    /// Faces whose flat outline crosses itself: drawn with their corners in convex order.
    pub folded: Vec<usize>,
    /// Faces the joint inset collapses: drawn without the inset.
    pub collapsed: Vec<usize>,
    /// Parts that fit no sheet, largest first: each drawn alone on a sheet of its own size.
    pub oversize: Vec<Oversize>,
}

/// How many parts a warning or a miss names one by one.
const NAMED: usize = 5;

/// Names the first [`NAMED`] of `list` by ID.
fn named(list: impl Iterator<Item = usize>, ids: &[String]) -> String {
    let list: Vec<usize> = list.collect();
    let shown: Vec<&str> = list.iter().take(NAMED).map(|&f| ids[f].as_str()).collect();
    let more = if list.len() > NAMED { ", …" } else { "" };
    format!("{}{more}", shown.join(", "))
}

impl Unfit {
    /// Whether every panel was made as usual.
    pub fn is_empty(&self) -> bool {
        self.folded.is_empty() && self.collapsed.is_empty() && self.oversize.is_empty()
    }

    /// One warning per kind of unfit panel for the report and the terminal: which panels, why
    /// and what to do; `ids` names the faces, `optimised`: the net is the optimisation's
    /// result (else the layout as given).
    pub fn warnings(
        &self,
        ids: &[String],
        faces: usize,
        settings: &FabricationSettings,
        optimised: bool,
    ) -> Vec<String> {
        let joint_gap = settings.joint_gap();
        let name = |list: &[usize]| {
            format!(
                "{} of {faces} panels ({})",
                list.len(),
                named(list.iter().copied(), ids)
            )
        };
        let when = if optimised {
            "after optimisation"
        } else {
            "as laid out"
        };
        let mut out = Vec::new();
        if !self.folded.is_empty() {
            out.push(format!(
                "{} are self-intersecting when laid flat {when}: the net folded \
                 there (corners turn against the panel's normal), so they are drawn with their \
                 corners in convex order and cannot be cut as designed. See the diagnosis: \
                 start from a layout along a conjugate network (`model.layout = \"principal\"`, \
                 or a grid turned off the asymptotic directions)",
                name(&self.folded)
            ));
        }
        if !self.collapsed.is_empty() {
            let edge = if optimised {
                "an edge of the optimised net"
            } else {
                "an edge of the layout"
            };
            out.push(format!(
                "{} collapse when their edges are moved in by half the joint gap ({joint_gap} / 2) \
                 {when}: {edge} is shorter than the joint, so \
                 they are drawn without the inset; give a smaller fabrication.joint_gap or a \
                 larger model.panel_size, or start from a layout along a conjugate network",
                name(&self.collapsed)
            ));
        }
        if let Some(largest) = self.oversize.first() {
            let (w, h) = sheet_needed(&self.oversize, settings);
            out.push(format!(
                "{} of {faces} parts fit no sheet of fabrication.sheet_width × sheet_height = {} × \
                 {} with margin {} ({}); the largest, {}, needs {:.1} × {:.1}: each is drawn alone \
                 on a sheet of its own size, which is not the stock; give fabrication.sheet_width \
                 ≥ {w:.0} and fabrication.sheet_height ≥ {h:.0}, or a smaller model.panel_size",
                self.oversize.len(),
                settings.sheet_width,
                settings.sheet_height,
                settings.margin,
                named(self.oversize.iter().map(|o| o.panel), ids),
                ids[largest.panel],
                largest.width,
                largest.height,
            ));
        }
        out
    }

    /// One miss per kind of unfit panel (statistic `count`, tolerance 0), each naming the
    /// parts and the keys, for the report and the command line's `MISSED` lines.
    pub fn misses(
        &self,
        ids: &[String],
        faces: usize,
        settings: &FabricationSettings,
    ) -> Vec<Miss> {
        let miss = |figure: &str, list: &[usize], detail: String| Miss {
            figure: figure.into(),
            statistic: "count".into(),
            value: list.len() as Real,
            tolerance: 0.0,
            detail: Some(format!(
                "{} of {faces} panels ({}) {detail}",
                list.len(),
                named(list.iter().copied(), ids)
            )),
        };
        let mut out = Vec::new();
        if !self.folded.is_empty() {
            out.push(miss(
                "panels_folded",
                &self.folded,
                "self-intersecting when laid flat: start from a layout along a conjugate \
                 network (model.layout, model.init)"
                    .into(),
            ));
        }
        if !self.collapsed.is_empty() {
            out.push(miss(
                "panels_too_small_for_joint",
                &self.collapsed,
                format!(
                    "collapse under the joint inset of fabrication.joint_gap = {}: give a \
                     smaller fabrication.joint_gap or a larger model.panel_size",
                    settings.joint_gap()
                ),
            ));
        }
        if let Some(largest) = self.oversize.first() {
            let list: Vec<usize> = self.oversize.iter().map(|o| o.panel).collect();
            let (w, h) = sheet_needed(&self.oversize, settings);
            out.push(miss(
                "parts_too_large_for_sheet",
                &list,
                format!(
                    "fit no sheet of fabrication.sheet_width × sheet_height = {} × {}; the \
                     largest, {}, needs {:.1} × {:.1}: give fabrication.sheet_width ≥ {w:.0} and \
                     fabrication.sheet_height ≥ {h:.0}",
                    settings.sheet_width,
                    settings.sheet_height,
                    ids[largest.panel],
                    largest.width,
                    largest.height,
                ),
            ));
        }
        out
    }
}

/// The sheet that holds every one of `parts` ([`nesting::sheet_holding`]): one rule for
/// panels, web plates and strip pieces.
pub(super) fn sheet_needed(parts: &[Oversize], settings: &FabricationSettings) -> (Real, Real) {
    nesting::sheet_holding(parts, settings)
}

/// The panels of `mesh` laid out on sheets, each face's panel made as usual where it can be,
/// else in its fallback form (see [`Unfit`]); an error only for a face that cannot be drawn
/// at all (too few corners, a zero-length edge) or settings out of range.
pub(super) fn layout_despite(
    mesh: &PolyMesh,
    ids: Vec<String>,
    settings: &FabricationSettings,
) -> Result<(PanelLayout, Unfit), FabricationError> {
    settings.validate()?;
    let mut unfit = Unfit::default();
    let mut panels = Vec::with_capacity(mesh.faces.len());
    let inset = 0.5 * settings.joint_gap();
    let side = settings.sheet_side;
    for (face, id) in ids.into_iter().enumerate() {
        let pts = mesh.face_points(face);
        let bad = |reason, id: String| FabricationError::BadFace { id, face, reason };
        let panel: Panel =
            match flatten_part_as(&pts, id.clone(), face, inset, PartKind::Panel, side) {
                Ok(p) => p,
                Err(FlattenFailure::Bad(reason)) => return Err(bad(reason, id)),
                Err(FlattenFailure::InsetCollapsed) => {
                    unfit.collapsed.push(face);
                    flatten_part_as(&pts, id.clone(), face, 0.0, PartKind::Panel, side)
                        .map_err(|_| FabricationError::SelfIntersecting { id, face })?
                }
                Err(FlattenFailure::SelfIntersecting) => {
                    unfit.folded.push(face);
                    flatten_part_as(
                        &convex_order(&pts),
                        id.clone(),
                        face,
                        0.0,
                        PartKind::Panel,
                        side,
                    )
                    .map_err(|_| FabricationError::SelfIntersecting { id, face })?
                }
            };
        panels.push(panel);
    }
    let (layout, oversize) = fabricate::nesting::nest_panels_oversize(panels, settings)?;
    unfit.oversize = oversize;
    Ok((layout, unfit))
}

/// The corners of a polygon sorted by their angle about its centre in its least-squares plane:
/// a folded (self-intersecting) outline becomes a simple one through the same corners.
pub(super) fn convex_order(pts: &[Vec3]) -> Vec<Vec3> {
    let (centre, normal) = crate::quality::fit_plane(pts);
    let x = (pts[0] - centre).normalize();
    let y = normal.cross(&x);
    let angle = |p: &Vec3| {
        let d = p - centre;
        let a = d.dot(&y).atan2(d.dot(&x));
        if a < 0.0 {
            a + std::f64::consts::TAU
        } else {
            a
        }
    };
    let mut out = pts.to_vec();
    out.sort_by(|a, b| angle(a).total_cmp(&angle(b)));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(joint_gap: Real) -> FabricationSettings {
        FabricationSettings {
            joint_gap: Some(joint_gap),
            ..FabricationSettings::default()
        }
    }

    #[test]
    fn a_bow_tie_and_a_hair_panel_are_drawn_and_named() {
        // Face 0: a square; face 1: a bow tie (corners 2 and 3 swapped); face 2: 5 mm wide.
        let v = |x: Real, y: Real| Vec3::new(x, y, 0.0);
        let mesh = PolyMesh::new(
            vec![
                v(0.0, 0.0),
                v(100.0, 0.0),
                v(100.0, 100.0),
                v(0.0, 100.0),
                v(200.0, 0.0),
                v(300.0, 0.0),
                v(300.0, 100.0),
                v(200.0, 100.0),
                v(400.0, 0.0),
                v(405.0, 0.0),
                v(405.0, 100.0),
                v(400.0, 100.0),
            ],
            vec![vec![0, 1, 2, 3], vec![4, 5, 7, 6], vec![8, 9, 10, 11]],
        );
        let ids: Vec<String> = (0..3).map(|f| format!("P-{f}")).collect();
        let s = settings(12.0);
        assert!(fabricate::nesting::layout_panels_with_ids(&mesh, ids.clone(), &s).is_err());
        let (layout, unfit) = layout_despite(&mesh, ids.clone(), &s).unwrap();
        assert_eq!(layout.panels.len(), 3);
        assert_eq!(unfit.folded, [1]);
        assert_eq!(unfit.collapsed, [2]);
        // The bow tie is drawn as the square through its corners.
        let area = |p: &Panel| {
            let c = &p.cut;
            (0..c.len())
                .map(|k| {
                    let (a, b) = (c[k], c[(k + 1) % c.len()]);
                    a.x * b.y - b.x * a.y
                })
                .sum::<Real>()
                .abs()
                * 0.5
        };
        assert!((area(&layout.panels[1]) - 1e4).abs() < 1e-6);
        let w = unfit.warnings(&ids, 3, &s, true);
        assert_eq!(w.len(), 2);
        assert!(
            w[0].contains("P-1") && w[0].contains("self-intersecting"),
            "{}",
            w[0]
        );
        assert!(
            w[1].contains("P-2") && w[1].contains("joint_gap"),
            "{}",
            w[1]
        );
        // A fit net is laid out as usual.
        let (_, none) = layout_despite(&mesh, ids, &settings(0.0)).unwrap();
        assert_eq!(none.folded, [1]);
        assert!(none.collapsed.is_empty());
    }

    #[test]
    fn parts_larger_than_the_sheet_are_drawn_alone_and_the_sheet_asked_for_holds_all() {
        // Face 0 fits; face 1 is long and narrow; face 2 the largest by area but shorter.
        let v = |x: Real, y: Real| Vec3::new(x, y, 0.0);
        let rect = |x: Real, w: Real, h: Real| [v(x, 0.0), v(x + w, 0.0), v(x + w, h), v(x, h)];
        let mut vertices = Vec::new();
        for (x, w, h) in [
            (0.0, 500.0, 400.0),
            (1000.0, 3000.0, 100.0),
            (5000.0, 2000.0, 1500.0),
        ] {
            vertices.extend(rect(x, w, h));
        }
        let mesh = PolyMesh::new(
            vertices,
            vec![vec![0, 1, 2, 3], vec![4, 5, 6, 7], vec![8, 9, 10, 11]],
        );
        let ids: Vec<String> = (0..3).map(|f| format!("P-{f}")).collect();
        let s = FabricationSettings {
            sheet_width: 1000.0,
            sheet_height: 1000.0,
            ..settings(0.0)
        };
        let (layout, unfit) = layout_despite(&mesh, ids.clone(), &s).unwrap();
        let order: Vec<usize> = unfit.oversize.iter().map(|o| o.panel).collect();
        assert_eq!(order, [2, 1], "largest first");
        // Every part placed, each oversize one alone on a sheet it fits.
        assert_eq!(layout.placements.len(), 3);
        assert_eq!(layout.sheets.len(), 3);
        for p in &layout.placements {
            let sheet = &layout.sheets[p.sheet - 1];
            let (lo, hi) = fabricate::geometry::bounds(&p.outline).unwrap();
            assert!(lo.x >= sheet.origin.x + s.margin - 1e-6, "{p:?}");
            assert!(
                hi.x <= sheet.origin.x + sheet.width - s.margin + 1e-6,
                "{p:?}"
            );
            assert!(lo.y >= sheet.origin.y + s.margin - 1e-6, "{p:?}");
            assert!(
                hi.y <= sheet.origin.y + sheet.height - s.margin + 1e-6,
                "{p:?}"
            );
        }
        // The sheet asked for holds the longest (face 1) and the widest (face 2).
        assert_eq!(sheet_needed(&unfit.oversize, &s), (3041.0, 1541.0));
        let misses = unfit.misses(&ids, 3, &s);
        assert_eq!(misses.len(), 1);
        let detail = misses[0].detail.as_deref().unwrap();
        assert!(
            detail.contains("the largest, P-2, needs 2000.0 × 1500.0"),
            "{detail}"
        );
        assert!(
            detail.contains("fabrication.sheet_width ≥ 3041")
                && detail.contains("fabrication.sheet_height ≥ 1541"),
            "{detail}"
        );
    }
}
