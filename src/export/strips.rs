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

use crate::export::dxf::{
    DxfError, DxfOptions, KERF_LAYER, LAYERS, LEAD_LAYER, Linetype, MIN_ID_HEIGHT, Shape,
    SheetTitle, kerf_path, part_block_names, sheet_frame, sheets_drawn, write_drawing_blocks,
};
use crate::export::marking::Marking;
use crate::export::png::{PngError, StripPreviewPart, strip_sheet_preview};
use crate::export::stroke_font;
use crate::fabricate::Panel;
use crate::fabricate::geometry::bounds;
use crate::fabricate::geometry::{point_in_polygon, point_segment_distance, segments_intersect};
use crate::fabricate::unroll::{MarkKind, StripFabrication, StripPiece, UnrolledStrip};
use crate::math::{Real, Vec2};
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
/// Sheet-number text height as a multiple of the label height.
const SHEET_TEXT_FACTOR: Real = 2.0;
/// Space between the engraved ID and the label, as a fraction of the letter height.
const LINE_GAP: Real = 0.5;
/// Largest share of the local strip width one line of ID may take.
const LABEL_WIDTH_SHARE: Real = 0.25;
/// Room left around the label block for readers whose TEXT font is wider than the stroke font.
const TEXT_ROOM: Real = 1.3;
/// Times the ID is shrunk by a quarter at one place before the next place is tried.
const LABEL_SHRINK_STEPS: usize = 8;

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
/// the outline, crosses none of its edges and keeps `clearance` from every one of them (the
/// engraving's distance from the cut, `fabrication.engrave_clearance`). `None` when no place
/// is found.
pub fn place_label(
    strip: &UnrolledStrip,
    piece: &StripPiece,
    outline: &[Vec2],
    max_height: Real,
    clearance: Real,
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
        // Shrunk down to the least legible height, as panel IDs are.
        let floor = MIN_ID_HEIGHT.min(max_height);
        let mut h = max_height
            .min(LABEL_WIDTH_SHARE * width)
            .min(0.8 * run / (unit * TEXT_ROOM))
            .max(floor);
        for _ in 0..LABEL_SHRINK_STEPS {
            if !(h.is_finite() && h > 0.0) {
                break;
            }
            let w = stroke_font::text_width(&piece.id, h);
            let (hu, hv) = (0.5 * TEXT_ROOM * w, (1.0 + 0.5 * LINE_GAP) * h * 1.1);
            let block =
                [(-hu, -hv), (hu, -hv), (hu, hv), (-hu, hv)].map(|(u, v)| c + t * u + nrm * v);
            let inside = block.iter().all(|p| point_in_polygon(p, outline))
                && (0..4).all(|k| !crosses(&block[k], &block[(k + 1) % 4]))
                && clear_of(&block, outline, clearance);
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
            if h <= floor {
                break;
            }
            h = (0.75 * h).max(floor);
        }
    }
    None
}

impl LabelPlace {
    /// The same place written the other way round when the piece, turned by `turn` radians
    /// on its sheet, would show `id` upside down: the writing then runs at most 90° from the
    /// sheet's x axis, so a person reads every label without turning the sheet. The block is
    /// symmetric about its centre, so the turned label stays inside it.
    pub fn upright(&self, id: &str, turn: Real) -> LabelPlace {
        let on_sheet = (self.angle + turn).sin_cos();
        // Upright when the writing points right on the sheet, or straight up.
        if on_sheet.1 > 1e-9 || (on_sheet.1 >= -1e-9 && on_sheet.0 > 0.0) {
            return *self;
        }
        let angle = self.angle + std::f64::consts::PI;
        let (sa, ca) = angle.sin_cos();
        let (t, nrm) = (Vec2::new(ca, sa), Vec2::new(-sa, ca));
        let c = 0.25 * (self.block[0] + self.block[1] + self.block[2] + self.block[3]);
        let h = self.height;
        let left = c - t * (0.5 * stroke_font::text_width(id, h));
        LabelPlace {
            engrave_at: left + nrm * (0.5 * LINE_GAP * h),
            text_at: left - nrm * ((1.0 + 0.5 * LINE_GAP) * h),
            angle,
            height: h,
            block: self.block,
        }
    }
}

/// Whether the boundaries of `block` and `outline`, which do not cross, are at least
/// `clearance` apart: the least distance of either's corners from the other's edges.
fn clear_of(block: &[Vec2; 4], outline: &[Vec2], clearance: Real) -> bool {
    let n = outline.len();
    let corner_clear = block.iter().all(|p| {
        (0..n).all(|k| point_segment_distance(p, &outline[k], &outline[(k + 1) % n]) >= clearance)
    });
    corner_clear
        && outline.iter().all(|p| {
            (0..4).all(|k| point_segment_distance(p, &block[k], &block[(k + 1) % 4]) >= clearance)
        })
}

/// IDs of the pieces with no room for their ID at the engraving clearance (cut without one).
pub fn unlabelled_pieces(fab: &StripFabrication) -> Vec<String> {
    let st = &fab.layout.settings;
    fab.pieces
        .iter()
        .zip(&fab.layout.panels)
        .filter(|(piece, panel)| {
            fab.strips.get(piece.strip).is_none_or(|strip| {
                place_label(
                    strip,
                    piece,
                    &panel.outline,
                    st.label_height,
                    st.engrave_clearance,
                )
                .is_none()
            })
        })
        .map(|(piece, _)| piece.id.clone())
        .collect()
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

fn line(layer: &'static str, points: Vec<Vec2>, closed: bool) -> Shape {
    Shape::Line {
        layer,
        points,
        closed,
    }
}

/// Left-aligned TEXT at `at`, turned by `degrees`.
fn text(layer: &'static str, at: Vec2, height: Real, degrees: Real, text: &str) -> Shape {
    Shape::Turned {
        layer,
        at,
        height,
        text: text.to_string(),
        degrees,
    }
}

/// The layers of the panel cut sheets and `BEND`, the bend lines on a layer of their own
/// (cyan), so a CAM import can route them to a press brake or a scoring tool apart from the
/// marks.
const STRIP_LAYERS: [(&str, u8); 7] = [
    LAYERS[0],
    LAYERS[1],
    LAYERS[2],
    LAYERS[3],
    LAYERS[4],
    LAYERS[5],
    ("BEND", 4),
];

/// [`STRIP_LAYERS`] and the tool path and lead-in layers of a thermal process.
const THERMAL_STRIP_LAYERS: [(&str, u8); 9] = [
    LAYERS[0],
    LAYERS[1],
    LAYERS[2],
    LAYERS[3],
    LAYERS[4],
    LAYERS[5],
    ("BEND", 4),
    KERF_LAYER,
    LEAD_LAYER,
];

/// The linetype of the bend lines.
const LINETYPES: [Linetype; 1] = [Linetype {
    name: DASHED,
    description: "Dashed __ __ __",
    pattern: &[DASH_MM, -GAP_MM],
}];

/// The sheets (all side by side, or the one numbered `only` at the origin): each sheet's
/// outline and title, then one INSERT per piece; and the pieces' blocks, in the pieces' own
/// frame: CUT outline, the nominal outline on MARK when there is a seam allowance, with a
/// thermal process the tool path (KERF) and lead-in (LEAD), bend lines (BEND, DASHED), match
/// and cut marks (MARK), the engraved ID (ENGRAVE) and the ID as TEXT (LABEL).
fn build_drawing(
    fab: &StripFabrication,
    options: &DxfOptions,
    title: &SheetTitle,
    only: Option<usize>,
) -> (Vec<(String, Vec<Shape>)>, Vec<Shape>) {
    let layout = &fab.layout;
    let st = &layout.settings;
    let mut items = Vec::new();
    let n_sheets = layout.sheets.len();
    let (sheets, shift, parts) = sheets_drawn(&layout.sheets, only);
    let names = part_block_names(
        parts
            .iter()
            .map(|&i| fab.pieces.get(i).map_or("PIECE", |p| p.id.as_str())),
        &[],
    );
    let mut blocks = Vec::with_capacity(parts.len());
    let mut k = 0;
    let pad = 0.5 * title.kerf + title.lead_in;
    for sheet in sheets {
        let (o, w, h) = (sheet.origin + shift, sheet.width, sheet.height);
        let th = SHEET_TEXT_FACTOR * st.label_height;
        let lines = title.lines(
            sheet.number,
            n_sheets,
            w,
            h,
            sheet.parts.len(),
            sheet.utilisation,
        );
        sheet_frame(o, w, h, th, &lines, options, &mut |sh| items.push(sh));
        for &i in &sheet.parts {
            let name = names[k].clone();
            k += 1;
            let (Some(panel), Some(place), Some(piece)) = (
                layout.panels.get(i),
                layout.placements.get(i),
                fab.pieces.get(i),
            ) else {
                continue;
            };
            let Some((lo, hi)) = bounds(&place.outline) else {
                continue;
            };
            let mut inside = Vec::new();
            piece_items(
                &mut inside,
                fab,
                panel,
                piece,
                st.label_height,
                place.rotation,
                title,
            );
            blocks.push((name.clone(), inside));
            items.push(Shape::Insert {
                name,
                at: place.translation + shift,
                degrees: place.rotation.to_degrees(),
                extent: (
                    lo + shift - Vec2::repeat(pad),
                    hi + shift + Vec2::repeat(pad),
                ),
            });
        }
    }
    (blocks, items)
}

/// One piece's block contents, in the piece's own frame (its panel coordinates); the piece
/// is turned by `turn` radians on its sheet, so its ID is written to read upright there.
fn piece_items(
    items: &mut Vec<Shape>,
    fab: &StripFabrication,
    panel: &Panel,
    piece: &StripPiece,
    max_height: Real,
    turn: Real,
    title: &SheetTitle,
) {
    items.push(line("CUT", panel.cut.clone(), true));
    if title.thermal()
        && let Some((path, lead)) = kerf_path(&panel.cut, title.kerf, title.lead_in)
    {
        items.push(line(KERF_LAYER.0, path, true));
        if title.lead_in > 0.0 {
            items.push(line(LEAD_LAYER.0, lead.to_vec(), false));
        }
    }
    if fab.settings.seam_allowance > 0.0 {
        items.push(line("MARK", panel.outline.clone(), true));
    }
    for m in &piece.marks {
        let points = m.points.to_vec();
        items.push(if matches!(m.kind, MarkKind::Ruling { .. }) {
            Shape::Patterned {
                layer: "BEND",
                points,
                closed: false,
                linetype: DASHED,
            }
        } else {
            line("MARK", points, false)
        });
    }
    let Some(strip) = fab.strips.get(piece.strip) else {
        return;
    };
    let clearance = fab.layout.settings.engrave_clearance;
    if let Some(lp) = place_label(strip, piece, &panel.outline, max_height, clearance) {
        let lp = lp.upright(&piece.id, turn);
        for s in label_strokes(&piece.id, &lp) {
            items.push(line("ENGRAVE", s, false));
        }
        items.push(text(
            "LABEL",
            lp.text_at,
            lp.height,
            lp.angle.to_degrees(),
            &piece.id,
        ));
    }
}

/// The DXF text of the strip cutting patterns, every sheet side by side, titled by `title`.
pub fn strips_dxf_string(fab: &StripFabrication, options: &DxfOptions) -> Result<String, DxfError> {
    let title = SheetTitle::of(
        "",
        "STRIPS",
        &fab.layout.settings,
        crate::job::DEFAULT_REVISION,
    );
    strips_dxf_sheet(fab, options, &title, None)
}

/// The DXF text of the strip cutting patterns: every sheet side by side (`sheet` None) or
/// the one numbered `sheet` at the origin, titled by `title`; each piece a block named by its
/// ID.
pub fn strips_dxf_sheet(
    fab: &StripFabrication,
    options: &DxfOptions,
    title: &SheetTitle,
    sheet: Option<usize>,
) -> Result<String, DxfError> {
    let mut bytes = Vec::new();
    let layers: &'static [(&'static str, u8)] = if title.thermal() {
        &THERMAL_STRIP_LAYERS
    } else {
        &STRIP_LAYERS
    };
    let (blocks, shapes) = build_drawing(fab, options, title, sheet);
    write_drawing_blocks(layers, &LINETYPES, &blocks, &shapes, options, &mut bytes)?;
    Ok(String::from_utf8(bytes).expect("the DXF writer writes ASCII"))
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
    let mut w = csv::Writer::from_writer(Vec::new());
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
                    bend_deg.push(shop_deg(b));
                }
            }
        }
        let _ = w.write_record([
            s.id.clone(),
            shop_mm(s.length),
            shop_mm(s.area),
            shop_deg(s.developability_max_deg),
            format!("{:.3e}", s.unroll_distortion_max),
            shop_mm(s.development_mismatch),
            pieces.len().to_string(),
            join(sheets),
            shop_mm(s.length_a),
            shop_mm(s.length_b),
            shop_mm(s.width_min),
            shop_mm(s.width_max),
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
    Marking::of(for_fabrication).csv(w.into_inner().unwrap_or_default())
}

/// A length (mm) or area (mm²) at shop precision: 0.01 mm (mm²).
fn shop_mm(v: Real) -> String {
    format!("{:.2}", v + 0.0)
}

/// An angle (degrees) at shop precision: 0.001°.
fn shop_deg(v: Real) -> String {
    format!("{:.3}", v + 0.0)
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
            "strips: sheet {} of {}, {} {}, {:.0}% used",
            sheet.number,
            layout.sheets.len(),
            sheet.parts.len(),
            if sheet.parts.len() == 1 {
                "piece"
            } else {
                "pieces"
            },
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
