//! Strip cutting patterns: `strips.dxf`, `strips.csv` and sheet previews of the pieces that
//! [`fabricate_strips`](crate::fabricate::unroll::fabricate_strips) developed and nested.
//!
//! Formatting only: every length and angle comes from the fabrication stage. The DXF follows
//! the conventions of `panels.dxf` (same layers, colours, handles and subclass markers, R2000
//! or R12) and adds the DASHED linetype for the bend lines. Drawn 1:1, pieces seen from the
//! side their development is drawn from (see [`UnrolledStrip::fold_deg`]).
//!
//! ```no_run
//! use panelize::export::dxf::DxfOptions;
//! use panelize::export::strips::{write_strips_csv, write_strips_dxf, write_strip_previews};
//! # use panelize::fabricate::unroll::{StripInput, StripSettings, fabricate_strips};
//! # fn strips() -> Vec<StripInput> { Vec::new() }
//! let fab = fabricate_strips(&strips(), &StripSettings::default()).unwrap();
//! let dir = std::path::Path::new("out");
//! write_strips_dxf(&fab, &DxfOptions::default(), &dir.join("strips.dxf")).unwrap();
//! write_strips_csv(&fab, true, &dir.join("strips.csv")).unwrap();
//! write_strip_previews(&fab, 1600, &dir.join("previews")).unwrap();
//! ```

use crate::export::csv::NOT_FOR_FABRICATION as CSV_NOT_FOR_FABRICATION;
use crate::export::dxf::{DxfError, DxfOptions, DxfUnits, DxfVersion, LAYERS, NOT_FOR_FABRICATION};
use crate::export::png::{PngError, StripPreviewPart, strip_sheet_preview};
use crate::export::stroke_font;
use crate::fabricate::geometry::{bounds, point_in_polygon, segments_intersect};
use crate::fabricate::unroll::{MarkKind, StripFabrication, StripPiece, UnrolledStrip};
use crate::fabricate::{Panel, Placement};
use crate::math::{Real, Vec2};
use std::fmt::{Display, Write as _};
use std::path::{Path, PathBuf};

/// Columns of `strips.csv` (design reference section 7 first).
pub const STRIP_COLUMNS: [&str; 17] = [
    "id",
    "length_mm",
    "area_mm2",
    "developability_max_deg",
    "unroll_distortion_max",
    "development_mismatch_mm",
    "pieces",
    "sheet",
    "length_a_mm",
    "length_b_mm",
    "width_min_mm",
    "width_max_mm",
    "rulings",
    "piece_ids",
    "piece_rulings",
    "bend_rulings",
    "bend_deg",
];

/// Name of the linetype of the bend lines.
pub const DASHED: &str = "DASHED";
/// Dash and gap of [`DASHED`], drawing units.
const DASH_MM: Real = 12.0;
const GAP_MM: Real = 6.0;
/// Origin cross arms as a fraction of the smaller sheet side.
const ORIGIN_MARK_FRACTION: Real = 0.03;
/// Sheet-number text height as a multiple of the label height.
const SHEET_TEXT_FACTOR: Real = 2.0;
/// Warning text height as a fraction of the sheet height, and its largest share of the width.
const WARNING_HEIGHT_FRACTION: Real = 0.05;
const WARNING_WIDTH_SHARE: Real = 0.8;
/// Space between the engraved ID and the label, as a fraction of the letter height.
const LINE_GAP: Real = 0.5;
/// Largest share of the local strip width one line of ID may take.
const LABEL_WIDTH_SHARE: Real = 0.25;
/// Room left around the label block for readers whose TEXT font is wider than the stroke font.
const TEXT_ROOM: Real = 1.3;
/// Times the ID is shrunk by a quarter at one place before the next place is tried.
const LABEL_SHRINK_STEPS: usize = 8;
/// ACI colour value meaning "use the layer's colour".
const BYLAYER: i32 = 256;

/// Where a piece's ID goes, in the piece's panel coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LabelPlace {
    /// Lower-left corner of the engraved ID.
    pub engrave_at: Vec2,
    /// Insertion point (lower left) of the TEXT below it.
    pub text_at: Vec2,
    /// Direction of the writing, radians from the x axis.
    pub angle: Real,
    /// Letter height.
    pub height: Real,
    /// The block holding both lines (with room for wider fonts), counter-clockwise.
    pub block: [Vec2; 4],
}

/// Finds a place for `id` inside `outline` (counter-clockwise): along the strip at one of its
/// quads, middle first, as large as `max_height` allows, such that the whole block lies inside
/// the outline and crosses none of its edges. `None` when no place is found.
pub fn place_label(
    strip: &UnrolledStrip,
    piece: &StripPiece,
    outline: &[Vec2],
    max_height: Real,
) -> Option<LabelPlace> {
    let unit = stroke_font::text_width(&piece.id, 1.0).max(Real::EPSILON);
    let (s, e) = (piece.start, piece.end);
    let mid = (s + e - 1) / 2;
    let mut order: Vec<usize> = (s..e).collect();
    order.sort_by_key(|&j| (j as i64 - mid as i64).unsigned_abs());
    let n = outline.len();
    let crosses = |p: &Vec2, q: &Vec2| {
        (0..n).any(|k| segments_intersect(p, q, &outline[k], &outline[(k + 1) % n]))
    };
    for j in order {
        let (a0, a1, b0, b1) = (
            strip.flat_a[j],
            strip.flat_a[j + 1],
            strip.flat_b[j],
            strip.flat_b[j + 1],
        );
        let c = 0.25 * (a0 + a1 + b0 + b1);
        let Some(t) = ((a1 - a0) + (b1 - b0)).try_normalize(1e-12) else {
            continue;
        };
        let nrm = Vec2::new(-t.y, t.x);
        let width = 0.5 * ((b0 - a0).norm() + (b1 - a1).norm());
        let run =
            0.5 * ((strip.arc_a[e] - strip.arc_a[s]) + (strip.arc_b[e] - strip.arc_b[s])).max(1e-9);
        let mut h = max_height
            .min(LABEL_WIDTH_SHARE * width)
            .min(0.8 * run / (unit * TEXT_ROOM));
        for _ in 0..LABEL_SHRINK_STEPS {
            if !(h.is_finite() && h > 0.0) {
                break;
            }
            let w = stroke_font::text_width(&piece.id, h);
            let (hu, hv) = (0.5 * TEXT_ROOM * w, (1.0 + 0.5 * LINE_GAP) * h * 1.1);
            let block =
                [(-hu, -hv), (hu, -hv), (hu, hv), (-hu, hv)].map(|(u, v)| c + t * u + nrm * v);
            let inside = block.iter().all(|p| point_in_polygon(p, outline))
                && (0..4).all(|k| !crosses(&block[k], &block[(k + 1) % 4]));
            if inside {
                let left = c - t * (0.5 * w);
                return Some(LabelPlace {
                    engrave_at: left + nrm * (0.5 * LINE_GAP * h),
                    text_at: left - nrm * ((1.0 + 0.5 * LINE_GAP) * h),
                    angle: t.y.atan2(t.x),
                    height: h,
                    block,
                });
            }
            h *= 0.75;
        }
    }
    None
}

/// The engraved strokes of a label, in panel coordinates.
pub fn label_strokes(id: &str, place: &LabelPlace) -> Vec<Vec<Vec2>> {
    let (sa, ca) = place.angle.sin_cos();
    let (t, nrm) = (Vec2::new(ca, sa), Vec2::new(-sa, ca));
    stroke_font::text_strokes(id, Vec2::zeros(), place.height)
        .into_iter()
        .map(|s| {
            s.iter()
                .map(|p| place.engrave_at + t * p.x + nrm * p.y)
                .collect()
        })
        .collect()
}

/// One entity to write: a polyline (`text` None) or a TEXT at `points[0]`.
struct Item {
    layer: &'static str,
    points: Vec<Vec2>,
    closed: bool,
    text: Option<String>,
    height: Real,
    /// TEXT rotation, degrees.
    rotation: Real,
    linetype: Option<&'static str>,
}

impl Item {
    fn poly(layer: &'static str, points: Vec<Vec2>, closed: bool) -> Item {
        Item {
            layer,
            points,
            closed,
            text: None,
            height: 0.0,
            rotation: 0.0,
            linetype: None,
        }
    }

    fn text(layer: &'static str, at: Vec2, height: Real, rotation: Real, text: &str) -> Item {
        Item {
            layer,
            points: vec![at],
            closed: false,
            text: Some(text.to_string()),
            height,
            rotation,
            linetype: None,
        }
    }
}

/// Every sheet's outline and title, then its pieces: CUT outline, the nominal outline on MARK
/// when there is a seam allowance, bend lines (MARK, DASHED), match and cut marks (MARK), the
/// engraved ID (ENGRAVE) and the ID as TEXT (LABEL).
fn build_drawing(fab: &StripFabrication, options: &DxfOptions) -> Vec<Item> {
    let layout = &fab.layout;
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
            "STRIPS SHEET {} OF {}  {} PIECES  {:.0}% USED",
            sheet.number,
            n_sheets,
            sheet.parts.len(),
            100.0 * sheet.utilisation
        );
        items.push(Item::text(
            "SHEET",
            o + Vec2::new(0.0, h + LINE_GAP * th),
            th,
            0.0,
            &title,
        ));
        if !options.for_fabrication {
            items.push(Item::poly("SHEET", vec![corners[0], corners[2]], false));
            items.push(Item::poly("SHEET", vec![corners[1], corners[3]], false));
            let wh = (WARNING_HEIGHT_FRACTION * h)
                .min(WARNING_WIDTH_SHARE * w / stroke_font::text_width(NOT_FOR_FABRICATION, 1.0));
            let at = o + Vec2::new(0.5 * w, 0.5 * h)
                - Vec2::new(
                    0.5 * stroke_font::text_width(NOT_FOR_FABRICATION, wh),
                    0.5 * wh,
                );
            items.push(Item::text("SHEET", at, wh, 0.0, NOT_FOR_FABRICATION));
            items.push(Item::text(
                "SHEET",
                o + Vec2::new(0.0, h + (1.0 + 2.0 * LINE_GAP) * th),
                th,
                0.0,
                NOT_FOR_FABRICATION,
            ));
        }
        for &i in &sheet.parts {
            let (Some(panel), Some(place), Some(piece)) = (
                layout.panels.get(i),
                layout.placements.get(i),
                fab.pieces.get(i),
            ) else {
                continue;
            };
            piece_items(&mut items, fab, panel, place, piece, st.label_height);
        }
    }
    items
}

fn piece_items(
    items: &mut Vec<Item>,
    fab: &StripFabrication,
    panel: &Panel,
    place: &Placement,
    piece: &StripPiece,
    max_height: Real,
) {
    let map = |pts: &[Vec2]| -> Vec<Vec2> { pts.iter().map(|p| place.apply(p)).collect() };
    items.push(Item::poly("CUT", place.outline.clone(), true));
    if fab.settings.seam_allowance > 0.0 {
        items.push(Item::poly("MARK", map(&panel.outline), true));
    }
    for m in &piece.marks {
        let mut it = Item::poly("MARK", map(&m.points), false);
        if matches!(m.kind, MarkKind::Ruling { .. }) {
            it.linetype = Some(DASHED);
        }
        items.push(it);
    }
    let Some(strip) = fab.strips.get(piece.strip) else {
        return;
    };
    if let Some(lp) = place_label(strip, piece, &panel.outline, max_height) {
        for s in label_strokes(&piece.id, &lp) {
            items.push(Item::poly("ENGRAVE", map(&s), false));
        }
        items.push(Item::text(
            "LABEL",
            place.apply(&lp.text_at),
            lp.height,
            (lp.angle + place.rotation).to_degrees(),
            &piece.id,
        ));
    }
}

/// The DXF text of the strip cutting patterns.
pub fn strips_dxf_string(fab: &StripFabrication, options: &DxfOptions) -> Result<String, DxfError> {
    let drawing = build_drawing(fab, options);
    for e in &drawing {
        if e.points
            .iter()
            .any(|p| !p.x.is_finite() || !p.y.is_finite())
            || !e.height.is_finite()
            || !e.rotation.is_finite()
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

/// Writes `strips.dxf` to `path` (the caller takes care of atomic renaming).
pub fn write_strips_dxf(
    fab: &StripFabrication,
    options: &DxfOptions,
    path: &Path,
) -> Result<(), DxfError> {
    let text = strips_dxf_string(fab, options)?;
    std::fs::write(path, text).map_err(|source| DxfError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// The strip schedule: one row per strip, columns [`STRIP_COLUMNS`]. Numbers are written with
/// full precision; lists (`sheet`, `piece_ids`, `piece_rulings`, `bend_rulings`, `bend_deg`)
/// are separated by `;` in piece or ruling order; `piece_rulings` gives each piece's first and
/// last ruling as `start-end`; `bend_deg[j]` is the bend at ruling `bend_rulings[j]` (the sum
/// of the folds of the rulings nearest to that bend line, signed as
/// [`UnrolledStrip::fold_deg`]).
pub fn strips_csv(fab: &StripFabrication, for_fabrication: bool) -> Vec<u8> {
    let mut out = Vec::new();
    if !for_fabrication {
        out.extend_from_slice(CSV_NOT_FOR_FABRICATION.as_bytes());
        out.push(b'\n');
    }
    let mut w = csv::Writer::from_writer(out);
    // Writing into a Vec cannot fail.
    let _ = w.write_record(STRIP_COLUMNS);
    let join = |v: Vec<String>| v.join(";");
    for s in &fab.strips {
        let pieces: Vec<&StripPiece> = s.pieces.iter().filter_map(|&k| fab.pieces.get(k)).collect();
        let sheets: Vec<String> = s
            .pieces
            .iter()
            .filter_map(|&k| fab.layout.placements.get(k))
            .map(|p| p.sheet.to_string())
            .collect();
        let mut bend_rulings = Vec::new();
        let mut bend_deg = Vec::new();
        for p in &pieces {
            for m in &p.marks {
                if let MarkKind::Ruling {
                    ruling,
                    bend_deg: b,
                } = m.kind
                {
                    bend_rulings.push(ruling.to_string());
                    bend_deg.push(b.to_string());
                }
            }
        }
        let _ = w.write_record([
            s.id.clone(),
            s.length.to_string(),
            s.area.to_string(),
            s.developability_max_deg.to_string(),
            s.unroll_distortion_max.to_string(),
            s.development_mismatch.to_string(),
            pieces.len().to_string(),
            join(sheets),
            s.length_a.to_string(),
            s.length_b.to_string(),
            s.width_min.to_string(),
            s.width_max.to_string(),
            s.flat_a.len().to_string(),
            join(pieces.iter().map(|p| p.id.clone()).collect()),
            join(
                pieces
                    .iter()
                    .map(|p| format!("{}-{}", p.start, p.end))
                    .collect(),
            ),
            join(bend_rulings),
            join(bend_deg),
        ]);
    }
    w.into_inner().unwrap_or_default()
}

/// Writes `strips.csv` to `path`.
pub fn write_strips_csv(
    fab: &StripFabrication,
    for_fabrication: bool,
    path: &Path,
) -> Result<(), std::io::Error> {
    std::fs::write(path, strips_csv(fab, for_fabrication))
}

/// One PNG per sheet (`strip-sheet-<n>.png`, 1-based), `width` pixels wide: every piece
/// filled with its constrained Delaunay triangles, its cut outline, mark lines and ID.
pub fn strip_sheet_previews(
    fab: &StripFabrication,
    width: u32,
) -> Result<Vec<(String, Vec<u8>)>, PngError> {
    let layout = &fab.layout;
    let mut out = Vec::new();
    for sheet in &layout.sheets {
        let parts: Vec<StripPreviewPart> = sheet
            .parts
            .iter()
            .filter_map(|&i| {
                let (pl, piece) = (layout.placements.get(i)?, fab.pieces.get(i)?);
                let local = |p: &Vec2| pl.apply(p) - sheet.origin;
                Some(StripPreviewPart {
                    outline: pl.outline.iter().map(|p| p - sheet.origin).collect(),
                    triangles: piece
                        .triangles
                        .iter()
                        .map(|t| t.map(|p| local(&p)))
                        .collect(),
                    lines: piece
                        .marks
                        .iter()
                        .map(|m| {
                            (
                                m.points.map(|p| local(&p)),
                                matches!(m.kind, MarkKind::Ruling { .. }),
                            )
                        })
                        .collect(),
                    label: piece.id.clone(),
                })
            })
            .collect();
        let title = format!(
            "strips: sheet {} of {}, {} pieces, {:.0}% used",
            sheet.number,
            layout.sheets.len(),
            sheet.parts.len(),
            100.0 * sheet.utilisation
        );
        let png = strip_sheet_preview(sheet.width, sheet.height, &parts, width, &title)?;
        out.push((format!("strip-sheet-{}.png", sheet.number), png));
    }
    Ok(out)
}

/// Errors writing the previews.
#[derive(Debug, thiserror::Error)]
pub enum PreviewError {
    /// An image could not be drawn.
    #[error(transparent)]
    Png(#[from] PngError),
    /// A file could not be written.
    #[error("cannot write {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Writes [`strip_sheet_previews`] into the folder `dir` (which must exist).
pub fn write_strip_previews(
    fab: &StripFabrication,
    width: u32,
    dir: &Path,
) -> Result<Vec<PathBuf>, PreviewError> {
    let mut paths = Vec::new();
    for (name, png) in strip_sheet_previews(fab, width)? {
        let path = dir.join(name);
        std::fs::write(&path, png).map_err(|source| PreviewError::Io {
            path: path.clone(),
            source,
        })?;
        paths.push(path);
    }
    Ok(paths)
}

// The writer below follows `export::dxf` (same handles, tables and objects), with the DASHED
// linetype, an entity linetype and rotated TEXT added.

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
    fn entity_head(&mut self, o: &mut Out, kind: &str, layer: &str, linetype: Option<&str>) {
        let h = self.handle();
        o.g(0, kind);
        o.h(5, h);
        if self.r2000 {
            o.h(330, self.fixed.model_br);
            o.g(100, "AcDbEntity");
        }
        o.g(8, layer);
        if let Some(lt) = linetype {
            o.g(6, lt);
        }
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
        // LTYPE, with the dashed line of the bend lines.
        self.table_head(o, 1, 4);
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
        self.record_head(o, "LTYPE", 1, "AcDbLinetypeTableRecord");
        o.g(2, DASHED);
        o.g(70, 0);
        o.g(3, "Dashed __ __ __");
        o.g(72, 65);
        o.g(73, 2);
        o.f(40, DASH_MM + GAP_MM);
        for element in [DASH_MM, -GAP_MM] {
            o.f(49, element);
            if self.r2000 {
                o.g(74, 0);
            }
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
                    self.entity_head(o, "LWPOLYLINE", it.layer, it.linetype);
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
                    self.entity_head(o, "POLYLINE", it.layer, it.linetype);
                    o.g(66, 1);
                    for code in [10, 20, 30] {
                        o.f(code, 0.0);
                    }
                    o.g(70, u8::from(it.closed));
                    for p in &it.points {
                        self.entity_head(o, "VERTEX", it.layer, it.linetype);
                        o.f(10, p.x);
                        o.f(20, p.y);
                        o.f(30, 0.0);
                        o.g(70, 0);
                    }
                    self.entity_head(o, "SEQEND", it.layer, None);
                }
            }
        }
        o.g(0, "ENDSEC");
    }

    /// Left-aligned single-line TEXT (no justification, so every reader places it alike).
    fn text(&mut self, o: &mut Out, it: &Item, t: &str) {
        self.entity_head(o, "TEXT", it.layer, None);
        if self.r2000 {
            o.g(100, "AcDbText");
        }
        let p = it.points.first().copied().unwrap_or_else(Vec2::zeros);
        o.f(10, p.x);
        o.f(20, p.y);
        o.f(30, 0.0);
        o.f(40, it.height);
        o.g(1, t);
        if it.rotation != 0.0 {
            o.f(50, it.rotation);
        }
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
