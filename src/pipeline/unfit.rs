//! Panels an optimised net left unfit to cut: the run still writes its report and its outputs,
//! marked not for fabrication, instead of stopping before them.
//!
//! Two things the optimisation can leave that no panel outline survives: a face whose flat
//! outline crosses itself (its corners turn against its normal: the net folded there), and a
//! face with an edge shorter than the joint, which the joint inset collapses. Both are the
//! result's doing, not bad input, so they end like any other missed tolerance: exit 1, the
//! report naming the panels, the cause and what to do.

use crate::fabricate::panels::{FlattenFailure, PartKind, flatten_part_as};
use crate::fabricate::{self, FabricationError, FabricationSettings, Panel, PanelLayout};
use crate::math::{Real, Vec3};
use crate::mesh::PolyMesh;

/// Faces whose panels could only be drawn in a fallback form.
#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct Unfit {
    /// Faces whose flat outline crosses itself: drawn with their corners in convex order.
    pub folded: Vec<usize>,
    /// Faces the joint inset collapses: drawn without the inset.
    pub collapsed: Vec<usize>,
}

impl Unfit {
    /// Whether every panel was made as usual.
    pub fn is_empty(&self) -> bool {
        self.folded.is_empty() && self.collapsed.is_empty()
    }

    /// One warning per kind of unfit panel for the report and the terminal: which panels, why
    /// and what to do; `ids` names the faces.
    pub fn warnings(&self, ids: &[String], faces: usize, joint_gap: Real) -> Vec<String> {
        let name = |list: &[usize]| {
            let shown: Vec<&str> = list.iter().take(5).map(|&f| ids[f].as_str()).collect();
            let more = if list.len() > 5 { ", …" } else { "" };
            format!(
                "{} of {faces} panels ({}{more})",
                list.len(),
                shown.join(", ")
            )
        };
        let mut out = Vec::new();
        if !self.folded.is_empty() {
            out.push(format!(
                "{} are self-intersecting when laid flat after optimisation: the net folded \
                 there (corners turn against the panel's normal), so they are drawn with their \
                 corners in convex order and cannot be cut as designed. See the diagnosis: \
                 start from a layout along a conjugate network (`model.layout = \"principal\"`, \
                 or a grid turned off the asymptotic directions)",
                name(&self.folded)
            ));
        }
        if !self.collapsed.is_empty() {
            out.push(format!(
                "{} collapse when their edges are moved in by half the joint gap ({joint_gap} / 2) \
                 after optimisation: an edge of the optimised net is shorter than the joint, so \
                 they are drawn without the inset; give a smaller fabrication.joint_gap or a \
                 larger model.panel_size, or start from a layout along a conjugate network",
                name(&self.collapsed)
            ));
        }
        out
    }
}

/// The panels of `mesh` laid out on sheets, each face's panel made as usual where it can be,
/// else in its fallback form (see [`Unfit`]); an error only for a face that cannot be drawn
/// at all (too few corners, a zero-length edge).
pub(super) fn layout_despite(
    mesh: &PolyMesh,
    ids: Vec<String>,
    settings: &FabricationSettings,
) -> Result<(PanelLayout, Unfit), FabricationError> {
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
    let layout = fabricate::nest_panels(panels, settings)?;
    Ok((layout, unfit))
}

/// The corners of a polygon sorted by their angle about its centre in its least-squares plane:
/// a folded (self-intersecting) outline becomes a simple one through the same corners.
fn convex_order(pts: &[Vec3]) -> Vec<Vec3> {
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
        let w = unfit.warnings(&ids, 3, 12.0);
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
}
