//! Panel cut sheets as DXF, drawn 1:1, parts seen from their outer side.
//!
//! Written as group codes directly rather than through a DXF library, so that every handle,
//! owner and subclass marker is under our control: the file is byte-identical for the same
//! input and passes a strict reader's audit without repairs.

use crate::export::stroke_font;
use crate::fabricate::geometry::{bounds, point_in_polygon, signed_area};
use crate::fabricate::{PanelLayout, Placement};
use crate::math::{Real, Vec2};
use serde::{Deserialize, Serialize};
use std::fmt::{Display, Write as _};
use std::path::{Path, PathBuf};

/// DXF file version.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DxfVersion {
    /// AutoCAD 2000 (AC1015) with LWPOLYLINE.
    #[default]
    R2000,
    /// AutoCAD R12 (AC1009) with POLYLINE/VERTEX, for old controllers. R12 has no unit header.
    R12,
}

/// Drawing unit written to `$INSUNITS` (the coordinates are already in this unit).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DxfUnits {
    /// Millimetres (`$INSUNITS` 4).
    #[default]
    Mm,
    /// Centimetres (`$INSUNITS` 5).
    Cm,
    /// Metres (`$INSUNITS` 6).
    M,
    /// Inches (`$INSUNITS` 1).
    In,
}

impl DxfUnits {
    /// `$INSUNITS` code.
    pub fn insunits(self) -> i32 {
        match self {
            DxfUnits::Mm => 4,
            DxfUnits::Cm => 5,
            DxfUnits::M => 6,
            DxfUnits::In => 1,
        }
    }

    /// `$MEASUREMENT`: 1 metric, 0 imperial.
    pub fn measurement(self) -> i32 {
        if self == DxfUnits::In { 0 } else { 1 }
    }
}

/// How to write the cut sheets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(default, deny_unknown_fields)]
pub struct DxfOptions {
    /// File version.
    pub version: DxfVersion,
    /// Unit of the coordinates.
    pub units: DxfUnits,
    /// False when the run missed a tolerance: every sheet then carries "NOT FOR FABRICATION".
    pub for_fabrication: bool,
}

impl Default for DxfOptions {
    fn default() -> Self {
        DxfOptions {
            version: DxfVersion::R2000,
            units: DxfUnits::Mm,
            for_fabrication: true,
        }
    }
}

/// Errors writing a DXF file.
#[derive(Debug, thiserror::Error)]
pub enum DxfError {
    /// The file could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A coordinate is NaN or infinite.
    #[error("cannot write a DXF with a non-finite coordinate ({what})")]
    NonFinite { what: String },
}

/// Layers, their ACI colours and what they carry.
pub const LAYERS: [(&str, u8); 5] = [
    // Closed part outlines.
    ("CUT", 1),
    // Alignment and match marks.
    ("MARK", 5),
    // Part IDs as single-stroke polylines.
    ("ENGRAVE", 3),
    // Part IDs as TEXT.
    ("LABEL", 6),
    // Stock sheet outline, origin and sheet number.
    ("SHEET", 8),
];

/// Warning put on every sheet of a drawing that must not be cut.
pub const NOT_FOR_FABRICATION: &str = "NOT FOR FABRICATION";

/// Length of the origin cross arms as a fraction of the smaller sheet side.
const ORIGIN_MARK_FRACTION: Real = 0.03;
/// Sheet-number text height as a multiple of the largest label height.
const SHEET_TEXT_FACTOR: Real = 2.0;
/// Largest share of a part's width the engraved ID may take.
const LABEL_WIDTH_SHARE: Real = 0.6;
/// Largest share of a part's height one line of ID may take (engraving plus label below it).
const LABEL_HEIGHT_SHARE: Real = 0.2;
/// Times the ID is shrunk by a quarter to fit inside its part before it is left out.
const LABEL_SHRINK_STEPS: usize = 8;
/// Match mark on the first edge, as a multiple of the label height.
const MATCH_MARK_FACTOR: Real = 0.8;
/// Warning text height as a fraction of the sheet height.
const WARNING_HEIGHT_FRACTION: Real = 0.05;
/// Largest share of the sheet width the warning may take.
const WARNING_WIDTH_SHARE: Real = 0.8;
/// Space between lines of text, as a fraction of the letter height.
const LINE_GAP: Real = 0.5;
/// ACI colour value meaning "use the layer's colour".
const BYLAYER: i32 = 256;

/// Writes the layout's cut sheets to `path` (the caller takes care of atomic renaming).
pub fn write_panels_dxf(
    layout: &PanelLayout,
    options: &DxfOptions,
    path: &Path,
) -> Result<(), DxfError> {
    let text = panels_dxf_string(layout, options)?;
    std::fs::write(path, text).map_err(|source| DxfError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// The DXF text of the layout's cut sheets.
pub fn panels_dxf_string(layout: &PanelLayout, options: &DxfOptions) -> Result<String, DxfError> {
    let drawing = build_drawing(layout, options);
    for e in &drawing {
        if e.points
            .iter()
            .any(|p| !p.x.is_finite() || !p.y.is_finite())
            || !e.height.is_finite()
        {
            return Err(DxfError::NonFinite {
                what: format!(
                    "{} on layer {}",
                    e.text.as_deref().unwrap_or("polyline"),
                    e.layer
                ),
            });
        }
    }
    Ok(DxfWriter::new(options).finish(&drawing))
}

/// One entity to write: a polyline (`text` None) or a TEXT at `points[0]`.
struct Item {
    layer: &'static str,
    points: Vec<Vec2>,
    closed: bool,
    text: Option<String>,
    height: Real,
}

impl Item {
    fn poly(layer: &'static str, points: Vec<Vec2>, closed: bool) -> Item {
        Item {
            layer,
            points,
            closed,
            text: None,
            height: 0.0,
        }
    }

    fn text(layer: &'static str, at: Vec2, height: Real, text: &str) -> Item {
        Item {
            layer,
            points: vec![at],
            closed: false,
            text: Some(text.to_string()),
            height,
        }
    }
}

/// Area centroid of a polygon (its vertex mean when the area vanishes).
fn centroid(poly: &[Vec2]) -> Vec2 {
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

/// Everything on the drawing, in a fixed order: per sheet its outline and labels, then its parts.
fn build_drawing(layout: &PanelLayout, options: &DxfOptions) -> Vec<Item> {
    let st = &layout.settings;
    let mut items = Vec::new();
    let n_sheets = layout.sheets.len();
    for sheet in &layout.sheets {
        let (o, w, h) = (sheet.origin, sheet.width, sheet.height);
        let corners = vec![
            o,
            o + Vec2::new(w, 0.0),
            o + Vec2::new(w, h),
            o + Vec2::new(0.0, h),
        ];
        items.push(Item::poly("SHEET", corners.clone(), true));
        let arm = ORIGIN_MARK_FRACTION * w.min(h);
        items.push(Item::poly(
            "SHEET",
            vec![o - Vec2::new(arm, 0.0), o + Vec2::new(arm, 0.0)],
            false,
        ));
        items.push(Item::poly(
            "SHEET",
            vec![o - Vec2::new(0.0, arm), o + Vec2::new(0.0, arm)],
            false,
        ));
        let th = SHEET_TEXT_FACTOR * st.label_height;
        let title = format!(
            "SHEET {} OF {}  {} PARTS  {:.0}% USED",
            sheet.number,
            n_sheets,
            sheet.parts.len(),
            100.0 * sheet.utilisation
        );
        items.push(Item::text(
            "SHEET",
            o + Vec2::new(0.0, h + LINE_GAP * th),
            th,
            &title,
        ));
        if !options.for_fabrication {
            items.push(Item::poly("SHEET", vec![corners[0], corners[2]], false));
            items.push(Item::poly("SHEET", vec![corners[1], corners[3]], false));
            let wh = (WARNING_HEIGHT_FRACTION * h)
                .min(WARNING_WIDTH_SHARE * w / stroke_font::text_width(NOT_FOR_FABRICATION, 1.0));
            let centre = o + Vec2::new(0.5 * w, 0.5 * h);
            let at = centre
                - Vec2::new(
                    0.5 * stroke_font::text_width(NOT_FOR_FABRICATION, wh),
                    0.5 * wh,
                );
            items.push(Item::text("SHEET", at, wh, NOT_FOR_FABRICATION));
            for s in stroke_font::text_strokes(
                NOT_FOR_FABRICATION,
                at - Vec2::new(0.0, (1.0 + 2.0 * LINE_GAP) * wh),
                wh,
            ) {
                items.push(Item::poly("SHEET", s, false));
            }
            items.push(Item::text(
                "SHEET",
                o + Vec2::new(0.0, h + (1.0 + 2.0 * LINE_GAP) * th),
                th,
                NOT_FOR_FABRICATION,
            ));
        }
        for &i in &sheet.parts {
            let (Some(panel), Some(place)) = (layout.panels.get(i), layout.placements.get(i))
            else {
                continue;
            };
            items.push(Item::poly("CUT", place.outline.clone(), true));
            part_marks(&mut items, &panel.id, place, st.label_height);
        }
    }
    items
}

/// Engraved and written ID in the middle of a part, and a match mark on its first edge.
fn part_marks(items: &mut Vec<Item>, id: &str, place: &Placement, max_height: Real) {
    let Some((lo, hi)) = bounds(&place.outline) else {
        return;
    };
    let size = hi - lo;
    let per_height = stroke_font::text_width(id, 1.0).max(Real::EPSILON);
    let mut h = max_height
        .min(LABEL_WIDTH_SHARE * size.x / per_height)
        .min(LABEL_HEIGHT_SHARE * size.y);
    if h.is_nan() || h <= 0.0 {
        return;
    }
    let c = centroid(&place.outline);
    // The engraved ID and the label under it must lie inside their own part: on nested
    // triangles a neighbour can sit inside this part's bounding box.
    let block = |h: Real| {
        let w = stroke_font::text_width(id, h);
        let at = c - Vec2::new(0.5 * w, 0.0);
        let bottom = at.y - (1.0 + LINE_GAP) * h;
        (
            at,
            [
                (at.x, bottom),
                (at.x + w, bottom),
                (at.x, at.y + h),
                (at.x + w, at.y + h),
            ],
        )
    };
    let mut fits = false;
    for _ in 0..LABEL_SHRINK_STEPS {
        let (_, corners) = block(h);
        if corners
            .iter()
            .all(|&(x, y)| point_in_polygon(&Vec2::new(x, y), &place.outline))
        {
            fits = true;
            break;
        }
        h *= 0.75;
    }
    if !fits {
        return;
    }
    let (at, _) = block(h);
    for s in stroke_font::text_strokes(id, at, h) {
        items.push(Item::poly("ENGRAVE", s, false));
    }
    items.push(Item::text(
        "LABEL",
        at - Vec2::new(0.0, (1.0 + LINE_GAP) * h),
        h,
        id,
    ));
    // Tick from the middle of the first edge towards the inside: shows the panel's x axis edge.
    let (a, b) = (place.outline[0], place.outline[1 % place.outline.len()]);
    let e = b - a;
    if e.norm() > 0.0 {
        let inward = Vec2::new(-e.y, e.x).normalize();
        let m = 0.5 * (a + b);
        items.push(Item::poly(
            "MARK",
            vec![m, m + inward * (MATCH_MARK_FACTOR * h)],
            false,
        ));
    }
}

/// Handles of the fixed objects every file has, allocated before the entities.
struct Fixed {
    tables: [u64; 9],
    model_br: u64,
    paper_br: u64,
    model_block: [u64; 2],
    paper_block: [u64; 2],
    root: u64,
    groups: u64,
    layouts: u64,
    plotstyles: u64,
    placeholder: u64,
    model_layout: u64,
    paper_layout: u64,
}

/// Table names in file order.
const TABLES: [&str; 9] = [
    "VPORT",
    "LTYPE",
    "LAYER",
    "STYLE",
    "VIEW",
    "UCS",
    "APPID",
    "DIMSTYLE",
    "BLOCK_RECORD",
];

struct DxfWriter {
    r2000: bool,
    units: DxfUnits,
    next: u64,
    fixed: Fixed,
}

/// Formats a coordinate: rounded to 1e-6 of the unit, no negative zero, always with a decimal point.
fn num(v: Real) -> String {
    const DECIMALS: Real = 1e6;
    let mut r = (v * DECIMALS).round() / DECIMALS;
    if r == 0.0 {
        r = 0.0;
    }
    let s = format!("{r}");
    if s.contains('.') { s } else { s + ".0" }
}

/// Group-code output buffer.
struct Out(String);

impl Out {
    fn g(&mut self, code: i32, value: impl Display) {
        let _ = write!(self.0, "{code:>3}\n{value}\n");
    }
    fn f(&mut self, code: i32, v: Real) {
        self.g(code, num(v));
    }
    fn h(&mut self, code: i32, handle: u64) {
        self.g(code, format!("{handle:X}"));
    }
}

impl DxfWriter {
    fn new(options: &DxfOptions) -> DxfWriter {
        let mut next = 1;
        let mut take = || {
            let h = next;
            next += 1;
            h
        };
        let fixed = Fixed {
            tables: std::array::from_fn(|_| take()),
            model_br: take(),
            paper_br: take(),
            model_block: [take(), take()],
            paper_block: [take(), take()],
            root: take(),
            groups: take(),
            layouts: take(),
            plotstyles: take(),
            placeholder: take(),
            model_layout: take(),
            paper_layout: take(),
        };
        DxfWriter {
            r2000: options.version == DxfVersion::R2000,
            units: options.units,
            next,
            fixed,
        }
    }

    fn handle(&mut self) -> u64 {
        let h = self.next;
        self.next += 1;
        h
    }

    /// Entity head: type, handle, owner, layer, colour BYLAYER.
    fn entity_head(&mut self, o: &mut Out, kind: &str, layer: &str) {
        let h = self.handle();
        o.g(0, kind);
        o.h(5, h);
        if self.r2000 {
            o.h(330, self.fixed.model_br);
            o.g(100, "AcDbEntity");
        }
        o.g(8, layer);
        o.g(62, BYLAYER);
    }

    /// Symbol-table record head (the DIMSTYLE record keeps its handle under code 105).
    fn record_head(&mut self, o: &mut Out, kind: &str, table: usize, subclass: &str) {
        let h = self.handle();
        o.g(0, kind);
        o.h(if kind == "DIMSTYLE" { 105 } else { 5 }, h);
        if self.r2000 {
            o.h(330, self.fixed.tables[table]);
            o.g(100, "AcDbSymbolTableRecord");
            o.g(100, subclass);
        }
    }

    fn table_head(&self, o: &mut Out, table: usize, count: usize) {
        o.g(0, "TABLE");
        o.g(2, TABLES[table]);
        if self.r2000 {
            o.h(5, self.fixed.tables[table]);
            o.h(330, 0);
            o.g(100, "AcDbSymbolTable");
        }
        o.g(70, count);
        if self.r2000 && TABLES[table] == "DIMSTYLE" {
            o.g(100, "AcDbDimStyleTable");
        }
    }

    fn tables(&mut self, o: &mut Out, ext: (Vec2, Vec2)) {
        o.g(0, "SECTION");
        o.g(2, "TABLES");
        // VPORT: the active view frames the whole drawing.
        self.table_head(o, 0, 1);
        self.record_head(o, "VPORT", 0, "AcDbViewportTableRecord");
        let (centre, size) = (0.5 * (ext.0 + ext.1), ext.1 - ext.0);
        o.g(2, "*Active");
        o.g(70, 0);
        for (code, v) in [(10, 0.0), (20, 0.0), (11, 1.0), (21, 1.0)] {
            o.f(code, v);
        }
        o.f(12, centre.x);
        o.f(22, centre.y);
        for (code, v) in [
            (13, 0.0),
            (23, 0.0),
            (14, 10.0),
            (24, 10.0),
            (15, 10.0),
            (25, 10.0),
            (16, 0.0),
            (26, 0.0),
            (36, 1.0),
            (17, 0.0),
            (27, 0.0),
            (37, 0.0),
        ] {
            o.f(code, v);
        }
        // View height with a little room around, and the aspect ratio of a wide screen.
        const VIEW_ASPECT: Real = 1.6;
        const VIEW_ROOM: Real = 1.1;
        o.f(40, VIEW_ROOM * size.y.max(size.x / VIEW_ASPECT).max(1.0));
        o.f(41, VIEW_ASPECT);
        for (code, v) in [(42, 50.0), (43, 0.0), (44, 0.0), (50, 0.0), (51, 0.0)] {
            o.f(code, v);
        }
        for (code, v) in [
            (71, 0),
            (72, 1000),
            (73, 1),
            (74, 3),
            (75, 0),
            (76, 0),
            (77, 0),
            (78, 0),
        ] {
            o.g(code, v);
        }
        o.g(0, "ENDTAB");
        // LTYPE
        self.table_head(o, 1, 3);
        for (name, descr) in [
            ("ByBlock", ""),
            ("ByLayer", ""),
            ("Continuous", "Solid line"),
        ] {
            self.record_head(o, "LTYPE", 1, "AcDbLinetypeTableRecord");
            o.g(2, name);
            o.g(70, 0);
            o.g(3, descr);
            o.g(72, 65);
            o.g(73, 0);
            o.f(40, 0.0);
        }
        o.g(0, "ENDTAB");
        // LAYER
        self.table_head(o, 2, LAYERS.len() + 1);
        for (name, colour) in std::iter::once(("0", 7)).chain(LAYERS) {
            self.record_head(o, "LAYER", 2, "AcDbLayerTableRecord");
            o.g(2, name);
            o.g(70, 0);
            o.g(62, colour);
            o.g(6, "Continuous");
            if self.r2000 {
                o.g(370, -3);
                o.h(390, self.fixed.placeholder);
            }
        }
        o.g(0, "ENDTAB");
        // STYLE
        self.table_head(o, 3, 1);
        self.record_head(o, "STYLE", 3, "AcDbTextStyleTableRecord");
        o.g(2, "Standard");
        o.g(70, 0);
        o.f(40, 0.0);
        o.f(41, 1.0);
        o.f(50, 0.0);
        o.g(71, 0);
        o.f(42, 2.5);
        o.g(3, "txt");
        o.g(4, "");
        o.g(0, "ENDTAB");
        // VIEW, UCS: empty.
        for t in [4, 5] {
            self.table_head(o, t, 0);
            o.g(0, "ENDTAB");
        }
        // APPID
        self.table_head(o, 6, 1);
        self.record_head(o, "APPID", 6, "AcDbRegAppTableRecord");
        o.g(2, "ACAD");
        o.g(70, 0);
        o.g(0, "ENDTAB");
        // DIMSTYLE
        self.table_head(o, 7, 1);
        self.record_head(o, "DIMSTYLE", 7, "AcDbDimStyleTableRecord");
        o.g(2, "Standard");
        o.g(70, 0);
        o.g(0, "ENDTAB");
        // BLOCK_RECORD (R2000 only)
        if self.r2000 {
            self.table_head(o, 8, 2);
            for (h, name, lay) in [
                (self.fixed.model_br, "*Model_Space", self.fixed.model_layout),
                (self.fixed.paper_br, "*Paper_Space", self.fixed.paper_layout),
            ] {
                o.g(0, "BLOCK_RECORD");
                o.h(5, h);
                o.h(330, self.fixed.tables[8]);
                o.g(100, "AcDbSymbolTableRecord");
                o.g(100, "AcDbBlockTableRecord");
                o.g(2, name);
                o.h(340, lay);
            }
            o.g(0, "ENDTAB");
        }
        o.g(0, "ENDSEC");
    }

    fn blocks(&self, o: &mut Out) {
        o.g(0, "SECTION");
        o.g(2, "BLOCKS");
        let spaces = if self.r2000 {
            [
                ("*Model_Space", self.fixed.model_br, self.fixed.model_block),
                ("*Paper_Space", self.fixed.paper_br, self.fixed.paper_block),
            ]
        } else {
            [
                ("$MODEL_SPACE", 0, self.fixed.model_block),
                ("$PAPER_SPACE", 0, self.fixed.paper_block),
            ]
        };
        for (name, owner, [begin, end]) in spaces {
            o.g(0, "BLOCK");
            o.h(5, begin);
            if self.r2000 {
                o.h(330, owner);
                o.g(100, "AcDbEntity");
            }
            o.g(8, "0");
            if self.r2000 {
                o.g(100, "AcDbBlockBegin");
            }
            o.g(2, name);
            o.g(70, 0);
            for code in [10, 20, 30] {
                o.f(code, 0.0);
            }
            o.g(3, name);
            o.g(1, "");
            o.g(0, "ENDBLK");
            o.h(5, end);
            if self.r2000 {
                o.h(330, owner);
                o.g(100, "AcDbEntity");
            }
            o.g(8, "0");
            if self.r2000 {
                o.g(100, "AcDbBlockEnd");
            }
        }
        o.g(0, "ENDSEC");
    }

    fn entities(&mut self, o: &mut Out, items: &[Item]) {
        o.g(0, "SECTION");
        o.g(2, "ENTITIES");
        for it in items {
            match &it.text {
                Some(t) => self.text(o, it, t),
                None if self.r2000 => {
                    self.entity_head(o, "LWPOLYLINE", it.layer);
                    o.g(100, "AcDbPolyline");
                    o.g(90, it.points.len());
                    o.g(70, u8::from(it.closed));
                    o.f(43, 0.0);
                    for p in &it.points {
                        o.f(10, p.x);
                        o.f(20, p.y);
                    }
                }
                None => {
                    self.entity_head(o, "POLYLINE", it.layer);
                    o.g(66, 1);
                    for code in [10, 20, 30] {
                        o.f(code, 0.0);
                    }
                    o.g(70, u8::from(it.closed));
                    for p in &it.points {
                        self.entity_head(o, "VERTEX", it.layer);
                        o.f(10, p.x);
                        o.f(20, p.y);
                        o.f(30, 0.0);
                        o.g(70, 0);
                    }
                    self.entity_head(o, "SEQEND", it.layer);
                }
            }
        }
        o.g(0, "ENDSEC");
    }

    /// Left-aligned single-line TEXT (no justification, so every reader places it alike).
    fn text(&mut self, o: &mut Out, it: &Item, t: &str) {
        self.entity_head(o, "TEXT", it.layer);
        if self.r2000 {
            o.g(100, "AcDbText");
        }
        let p = it.points.first().copied().unwrap_or_else(Vec2::zeros);
        o.f(10, p.x);
        o.f(20, p.y);
        o.f(30, 0.0);
        o.f(40, it.height);
        o.g(1, t);
        o.g(7, "Standard");
        if self.r2000 {
            o.g(100, "AcDbText");
        }
    }

    fn objects(&self, o: &mut Out) {
        let f = &self.fixed;
        o.g(0, "SECTION");
        o.g(2, "OBJECTS");
        let dict = |o: &mut Out, h: u64, owner: u64, entries: &[(&str, u64)]| {
            o.g(0, "DICTIONARY");
            o.h(5, h);
            o.h(330, owner);
            o.g(100, "AcDbDictionary");
            o.g(281, 1);
            for (k, v) in entries {
                o.g(3, k);
                o.h(350, *v);
            }
        };
        dict(
            o,
            f.root,
            0,
            &[
                ("ACAD_GROUP", f.groups),
                ("ACAD_LAYOUT", f.layouts),
                ("ACAD_PLOTSTYLENAME", f.plotstyles),
            ],
        );
        dict(o, f.groups, f.root, &[]);
        dict(
            o,
            f.layouts,
            f.root,
            &[("Layout1", f.paper_layout), ("Model", f.model_layout)],
        );
        o.g(0, "ACDBDICTIONARYWDFLT");
        o.h(5, f.plotstyles);
        o.h(330, f.root);
        o.g(100, "AcDbDictionary");
        o.g(281, 1);
        o.g(3, "Normal");
        o.h(350, f.placeholder);
        o.g(100, "AcDbDictionaryWithDefault");
        o.h(340, f.placeholder);
        o.g(0, "ACDBPLACEHOLDER");
        o.h(5, f.placeholder);
        o.h(330, f.plotstyles);
        for (h, name, flag, order, br) in [
            (f.model_layout, "Model", 1, 0, f.model_br),
            (f.paper_layout, "Layout1", 1, 1, f.paper_br),
        ] {
            o.g(0, "LAYOUT");
            o.h(5, h);
            o.h(330, f.layouts);
            o.g(100, "AcDbPlotSettings");
            o.g(1, "");
            o.g(4, "A3");
            o.g(6, "");
            for (code, v) in [
                (40, 7.5),
                (41, 20.0),
                (42, 7.5),
                (43, 20.0),
                (44, 420.0),
                (45, 297.0),
                (46, 0.0),
                (47, 0.0),
                (48, 0.0),
                (49, 0.0),
                (140, 0.0),
                (141, 0.0),
                (142, 1.0),
                (143, 1.0),
            ] {
                o.f(code, v);
            }
            o.g(70, if name == "Model" { 1024 } else { 0 });
            o.g(72, 1);
            o.g(73, 0);
            o.g(74, 5);
            o.g(7, "");
            o.g(75, 16);
            o.g(76, 0);
            o.g(77, 2);
            o.g(78, 300);
            for (code, v) in [(147, 1.0), (148, 0.0), (149, 0.0)] {
                o.f(code, v);
            }
            o.g(100, "AcDbLayout");
            o.g(1, name);
            o.g(70, flag);
            o.g(71, order);
            for (code, v) in [
                (10, 0.0),
                (20, 0.0),
                (11, 420.0),
                (21, 297.0),
                (12, 0.0),
                (22, 0.0),
                (32, 0.0),
            ] {
                o.f(code, v);
            }
            for (code, v) in [
                (14, 1e20),
                (24, 1e20),
                (34, 1e20),
                (15, -1e20),
                (25, -1e20),
                (35, -1e20),
            ] {
                o.g(code, if v > 0.0 { "1e+20" } else { "-1e+20" });
            }
            for (code, v) in [
                (146, 0.0),
                (13, 0.0),
                (23, 0.0),
                (33, 0.0),
                (16, 1.0),
                (26, 0.0),
                (36, 0.0),
                (17, 0.0),
                (27, 1.0),
                (37, 0.0),
            ] {
                o.f(code, v);
            }
            o.g(76, 1);
            o.h(330, br);
        }
        o.g(0, "ENDSEC");
    }

    fn finish(mut self, items: &[Item]) -> String {
        let all: Vec<Vec2> = items
            .iter()
            .flat_map(|i| i.points.iter().copied())
            .collect();
        let ext = bounds(&all).unwrap_or((Vec2::zeros(), Vec2::zeros()));
        let mut body = Out(String::new());
        if self.r2000 {
            body.g(0, "SECTION");
            body.g(2, "CLASSES");
            body.g(0, "ENDSEC");
        }
        self.tables(&mut body, ext);
        self.blocks(&mut body);
        self.entities(&mut body, items);
        if self.r2000 {
            self.objects(&mut body);
        }
        body.g(0, "EOF");

        let mut o = Out(String::new());
        o.g(0, "SECTION");
        o.g(2, "HEADER");
        o.g(9, "$ACADVER");
        o.g(1, if self.r2000 { "AC1015" } else { "AC1009" });
        o.g(9, "$DWGCODEPAGE");
        o.g(3, "ANSI_1252");
        o.g(9, "$INSBASE");
        for code in [10, 20, 30] {
            o.f(code, 0.0);
        }
        for (name, p) in [("$EXTMIN", ext.0), ("$EXTMAX", ext.1)] {
            o.g(9, name);
            o.f(10, p.x);
            o.f(20, p.y);
            o.f(30, 0.0);
        }
        if self.r2000 {
            o.g(9, "$INSUNITS");
            o.g(70, self.units.insunits());
            o.g(9, "$MEASUREMENT");
            o.g(70, self.units.measurement());
        } else {
            o.g(9, "$HANDLING");
            o.g(70, 1);
        }
        o.g(9, "$HANDSEED");
        o.h(5, self.next);
        o.g(0, "ENDSEC");
        o.0 + &body.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fabricate::{FabricationSettings, layout_panels};
    use crate::math::Vec3;
    use crate::mesh::{Grid, PolyMesh};

    fn layout() -> PanelLayout {
        let v = (0..3)
            .flat_map(|r| {
                (0..3).map(move |c| {
                    Vec3::new(c as Real * 900.0, r as Real * 700.0, (r * c) as Real * 10.0)
                })
            })
            .collect();
        let f = (0..2)
            .flat_map(|r| {
                (0..2).map(move |c| vec![r * 3 + c, r * 3 + c + 1, r * 3 + c + 4, r * 3 + c + 3])
            })
            .collect();
        let m = PolyMesh {
            vertices: v,
            faces: f,
            grid: Some(Grid { rows: 2, cols: 2 }),
        };
        layout_panels(&m, &FabricationSettings::default()).unwrap()
    }

    #[test]
    fn deterministic_and_layered() {
        let l = layout();
        let a = panels_dxf_string(&l, &DxfOptions::default()).unwrap();
        assert_eq!(a, panels_dxf_string(&l, &DxfOptions::default()).unwrap());
        assert!(
            a.contains("LWPOLYLINE")
                && a.contains("$INSUNITS")
                && !a.contains("NOT FOR FABRICATION")
        );
        for bad in ["SPLINE", "ELLIPSE", "MTEXT"] {
            assert!(!a.contains(&format!("\n{bad}\n")));
        }
        let r12 = panels_dxf_string(
            &l,
            &DxfOptions {
                version: DxfVersion::R12,
                for_fabrication: false,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(
            r12.contains("AC1009")
                && r12.contains("\nVERTEX\n")
                && !r12.contains("LWPOLYLINE")
                && r12.contains(NOT_FOR_FABRICATION)
        );
    }

    #[test]
    fn empty_layout_still_writes() {
        let mut l = layout();
        l.panels.clear();
        l.placements.clear();
        l.sheets.clear();
        let t = panels_dxf_string(&l, &DxfOptions::default()).unwrap();
        assert!(t.ends_with("EOF\n"));
    }

    #[test]
    fn numbers_are_stable() {
        assert_eq!(num(-0.0000001), "0.0");
        assert_eq!(num(1000.0), "1000.0");
        assert_eq!(num(1.25), "1.25");
    }
}
