//! The installation plan: where every part goes on the building. A plan view (from above)
//! and an elevation view (from the front, looking along +y) of the model, each part's
//! outline with its ID at the part's 3D centroid projected, a scale bar and axes; written as
//! `installation.dxf` and drawn as `previews/installation.png`.

use crate::export::dxf::Shape;
use crate::export::stroke_font;
use crate::fabricate::PanelLayout;
use crate::math::{Real, Vec2, Vec3};
use crate::mesh::PolyMesh;

/// Layers of `installation.dxf` and their colours.
pub const LAYERS: [(&str, u8); 4] = [
    // Part outlines (the 3D faces projected).
    ("OUTLINE", 8),
    // Part IDs, centred on each part's centroid.
    ("ID", 5),
    // Scale bars and axes.
    ("SCALE", 7),
    // View titles.
    ("TITLE", 7),
];

/// Gap between the plan and the elevation view, as a fraction of the plan's width.
pub const VIEW_GAP: Real = 0.2;

/// How a view maps model coordinates into the drawing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Model direction drawn along the drawing's x.
    pub right: Vec3,
    /// Model direction drawn along the drawing's y.
    pub up: Vec3,
    /// Drawing position of the model's origin.
    pub offset: Vec2,
}

impl View {
    /// Drawing position of a model point.
    pub fn map(&self, p: &Vec3) -> Vec2 {
        Vec2::new(p.dot(&self.right), p.dot(&self.up)) + self.offset
    }
}

/// The plan view (x right, y up, lower-left corner of the model's box at the origin) and the
/// elevation view (x right, z up) to its right, `VIEW_GAP` plan widths apart.
pub fn views(mesh: &PolyMesh) -> [View; 2] {
    let (mut lo, mut hi) = (
        Vec3::repeat(Real::INFINITY),
        Vec3::repeat(Real::NEG_INFINITY),
    );
    for v in mesh
        .vertices
        .iter()
        .filter(|v| v.iter().all(|c| c.is_finite()))
    {
        lo = lo.inf(v);
        hi = hi.sup(v);
    }
    if !lo.x.is_finite() {
        lo = Vec3::zeros();
        hi = Vec3::zeros();
    }
    let width = hi.x - lo.x;
    [
        View {
            right: Vec3::x(),
            up: Vec3::y(),
            offset: Vec2::new(-lo.x, -lo.y),
        },
        View {
            right: Vec3::x(),
            up: Vec3::z(),
            offset: Vec2::new(-lo.x + (1.0 + VIEW_GAP) * width, -lo.z),
        },
    ]
}

/// A round length near `target`: 1, 2 or 5 times a power of ten.
fn round_length(target: Real) -> Real {
    if !(target.is_finite() && target > 0.0) {
        return 1.0;
    }
    let p = (10.0 as Real).powf(target.log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|m| m * p)
        .find(|&l| l <= target)
        .unwrap_or(p)
}

/// Everything on the installation plan, in a fixed order.
pub fn installation_shapes(layout: &PanelLayout, mesh: &PolyMesh) -> Vec<Shape> {
    let mut shapes = Vec::new();
    let vs = views(mesh);
    let names = [
        "PLAN, SEEN FROM ABOVE (X RIGHT, Y UP)",
        "ELEVATION, SEEN FROM THE FRONT (X RIGHT, Z UP)",
    ];
    for (view, name) in vs.iter().zip(names) {
        let pts: Vec<Vec2> = mesh.vertices.iter().map(|v| view.map(v)).collect();
        let (lo, hi) =
            crate::fabricate::geometry::bounds(&pts).unwrap_or((Vec2::zeros(), Vec2::zeros()));
        let width = (hi.x - lo.x).max(1.0);
        let text = 0.015 * width;
        for panel in &layout.panels {
            let Some(face) = mesh.faces.get(panel.face) else {
                continue;
            };
            let outline: Vec<Vec2> = face
                .iter()
                .filter_map(|&i| mesh.vertices.get(i))
                .map(|v| view.map(v))
                .collect();
            let area = crate::fabricate::geometry::signed_area(&outline).abs();
            shapes.push(Shape::Line {
                layer: "OUTLINE",
                points: outline,
                closed: true,
            });
            // As large as fits the part's projected size, never larger than the view's text.
            let per = stroke_font::text_width(&panel.id, 1.0).max(Real::EPSILON);
            let h = (0.7 * area.sqrt() / per).min(text).max(0.1 * text);
            shapes.push(Shape::Centred {
                layer: "ID",
                at: view.map(&panel.centroid),
                height: h,
                text: panel.id.clone(),
            });
        }
        // The title fits the view's width (in the DXF's letters and the preview's wider ones).
        let title = (2.0 * text).min(0.8 * width / stroke_font::text_width(name, 1.0));
        shapes.push(Shape::Text {
            layer: "TITLE",
            at: Vec2::new(lo.x, hi.y + 2.0 * text),
            height: title,
            text: name.to_string(),
        });
        // Scale bar under the view: a round length near a fifth of its width, in metres.
        let len = round_length(0.2 * width);
        let y = lo.y - 4.0 * text;
        let a = Vec2::new(lo.x, y);
        let b = a + Vec2::new(len, 0.0);
        shapes.push(Shape::Line {
            layer: "SCALE",
            points: vec![a + Vec2::new(0.0, text), a, b, b + Vec2::new(0.0, text)],
            closed: false,
        });
        shapes.push(Shape::Text {
            layer: "SCALE",
            at: a - Vec2::new(0.0, 2.0 * text),
            height: text,
            text: "0".into(),
        });
        shapes.push(Shape::Text {
            layer: "SCALE",
            at: b - Vec2::new(0.0, 2.0 * text),
            height: text,
            text: format!("{} M", len / 1000.0),
        });
        // Axes: arrows from the scale bar's right, along the view's two directions.
        // Short enough to stay below the view.
        let o = b + Vec2::new(0.1 * width, 0.0);
        let arm = 3.0 * text;
        let axis_names = if view.up == Vec3::z() {
            ["X", "Z"]
        } else {
            ["X", "Y"]
        };
        for (d, label) in [Vec2::x(), Vec2::y()].into_iter().zip(axis_names) {
            let tip = o + d * arm;
            let side = Vec2::new(-d.y, d.x) * (0.3 * text);
            shapes.push(Shape::Line {
                layer: "SCALE",
                points: vec![o, tip, tip - d * text + side, tip, tip - d * text - side],
                closed: false,
            });
            shapes.push(Shape::Text {
                layer: "SCALE",
                at: tip + d * (0.5 * text) - Vec2::new(0.0, 0.5 * text),
                height: text,
                text: label.into(),
            });
        }
    }
    shapes
}
