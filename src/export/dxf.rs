//! Panel cut sheets as DXF, drawn 1:1, parts seen from their outer side.
//!
//! Written as group codes directly rather than through a DXF library, so that every handle,
//! owner and subclass marker is under our control: the file is byte-identical for the same
//! input and passes a strict reader's audit without repairs.

use crate::export::{marking, stroke_font};
use crate::fabricate::geometry::{
    bounds, centroid, cross, point_in_polygon, rotate, segment_distance, segments_intersect,
    signed_area,
};
use crate::fabricate::{
    CutProcess, EngravePosition, FabricationSettings, Material, PanelLayout, Sheet, SheetSide,
};
use crate::math::{Real, Vec2};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::collections::HashSet;
use std::fmt::Display;
use std::io::Write;
use std::path::{Path, PathBuf};

/// DXF file version.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum DxfVersion {
    /// AutoCAD 2000 (AC1015) with LWPOLYLINE.
    #[default]
    R2000,
    /// AutoCAD R12 (AC1009) with POLYLINE/VERTEX, for old controllers. R12 defines no unit
    /// variable: the file carries `$INSUNITS` and `$MEASUREMENT` all the same, which readers
    /// that know them (ezdxf, LibreCAD, later AutoCAD releases) take and older ones skip as
    /// unknown header variables.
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
    /// False when the run is not for fabrication: the file then has the layer
    /// [`marking::DXF_LAYER`] with the warning above the drawing and across every sheet.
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
pub const LAYERS: [(&str, u8); 6] = [
    // Closed part outlines.
    ("CUT", 1),
    // Alignment and match marks.
    ("MARK", 5),
    // Part IDs as single-stroke polylines.
    ("ENGRAVE", 3),
    // Part IDs as TEXT.
    ("LABEL", 6),
    // Stock sheet outline and origin.
    ("SHEET", 8),
    // The sheet title: job, material, thickness, sheet, parts, revision, process.
    ("TITLE", 7),
];

/// The tool path of a thermal process, outside the part by half the kerf ([`THERMAL_LAYERS`]).
pub const KERF_LAYER: (&str, u8) = ("KERF", 2);
/// The lead-in from the pierce point in the scrap to the tool path.
pub const LEAD_LAYER: (&str, u8) = ("LEAD", 4);

/// [`LAYERS`] and the layers of a process that burns a kerf.
pub const THERMAL_LAYERS: [(&str, u8); 8] = [
    LAYERS[0], LAYERS[1], LAYERS[2], LAYERS[3], LAYERS[4], LAYERS[5], KERF_LAYER, LEAD_LAYER,
];

/// What every sheet title of a cut file states besides the sheet's own numbers and size.
#[derive(Debug, Clone, PartialEq)]
pub struct SheetTitle {
    /// The job name, one line ([`marking::job_line`]).
    pub job: String,
    /// What the parts are, in the title (`PANELS`, `STRIPS`, `WEB PLATES`).
    pub parts: &'static str,
    /// The stock material.
    pub material: String,
    /// Stock thickness (mm); `None`: not given.
    pub thickness: Option<Real>,
    /// Drawing revision.
    pub revision: String,
    /// How the parts are cut.
    pub process: CutProcess,
    /// Kerf width (mm), 0 for the nominal process.
    pub kerf: Real,
    /// Lead-in length (mm), 0 for the nominal process.
    pub lead_in: Real,
}

impl SheetTitle {
    /// The title of cut sheets of `parts` cut as `settings` say, for job `job`.
    pub fn of(
        job: &str,
        parts: &'static str,
        settings: &FabricationSettings,
        revision: &str,
    ) -> Self {
        let thermal = settings.process != CutProcess::Nominal;
        SheetTitle {
            job: marking::job_line(job),
            parts,
            material: match settings.material {
                Material::Glass => "GLASS",
                Material::Metal => "METAL",
            }
            .to_string(),
            thickness: settings.thickness,
            revision: marking::header_text(revision, 40),
            process: settings.process,
            kerf: if thermal { settings.kerf() } else { 0.0 },
            lead_in: if thermal { settings.lead_in() } else { 0.0 },
        }
    }

    /// Whether the files carry a tool path and lead-ins.
    pub fn thermal(&self) -> bool {
        self.process != CutProcess::Nominal && (self.kerf > 0.0 || self.lead_in > 0.0)
    }

    /// The title's lines for sheet `number` of `count`, `w` × `h`, holding `parts` parts of
    /// which `used` is the share of its area.
    pub fn lines(
        &self,
        number: usize,
        count: usize,
        w: Real,
        h: Real,
        parts: usize,
        used: Real,
    ) -> [String; 3] {
        let mm = crate::model::number_text;
        let thickness = match self.thickness {
            Some(t) => format!("{} MM THICK", mm(t)),
            None => "THICKNESS NOT GIVEN".to_string(),
        };
        let process = if self.process == CutProcess::Nominal {
            "PROCESS NOMINAL: CUT ON THE CUT OUTLINE, NO KERF, NO LEAD-IN".to_string()
        } else {
            format!(
                "PROCESS {}: KERF {} MM, TOOL PATH {} MM OUTSIDE ON LAYER KERF, LEAD-IN {} MM ON LAYER LEAD",
                self.process.name().to_uppercase(),
                mm(self.kerf),
                mm(0.5 * self.kerf),
                mm(self.lead_in)
            )
        };
        let job = if self.job.is_empty() {
            String::new()
        } else {
            format!("{}  ", self.job)
        };
        [
            format!(
                "{job}REV {}  {}  SHEET {number} OF {count}",
                self.revision, self.parts
            ),
            format!(
                "{}  {thickness}  SHEET {} X {} MM  {parts} {}  {:.0}% USED",
                self.material,
                mm(w),
                mm(h),
                if parts == 1 { "PART" } else { "PARTS" },
                100.0 * used
            ),
            process,
        ]
    }
}

impl Default for SheetTitle {
    fn default() -> Self {
        SheetTitle::of("", "PANELS", &FabricationSettings::default(), "A")
    }
}

/// The tool path of a part with the closed `outline` cut with `kerf`: every edge moved
/// outward by half of it, convex corners rounded on tangent lines (so the beam never comes
/// nearer the part than half the kerf, nor far off it), starting at the middle of the longest edge, where the lead-in joins it. Also
/// returns the lead-in, from the pierce point `lead_in` beyond the start along the outward
/// normal to the start. `None` for fewer than three corners or a zero-area outline.
pub fn kerf_path(outline: &[Vec2], kerf: Real, lead_in: Real) -> Option<(Vec<Vec2>, [Vec2; 2])> {
    let n = outline.len();
    let area = signed_area(outline);
    if n < 3 || area == 0.0 || !area.is_finite() {
        return None;
    }
    // Outward is right of a counter-clockwise edge.
    let side = if area > 0.0 { 1.0 } else { -1.0 };
    let d = 0.5 * kerf;
    let normal = |a: Vec2, b: Vec2| -> Option<Vec2> {
        let e = (b - a).try_normalize(1e-12)?;
        Some(Vec2::new(e.y, -e.x) * side)
    };
    let mut path = Vec::with_capacity(n + 2);
    // Where each corner's points begin in `path`.
    let mut first = Vec::with_capacity(n);
    for k in 0..n {
        first.push(path.len());
        let (p, c, q) = (outline[(k + n - 1) % n], outline[k], outline[(k + 1) % n]);
        let (Some(n0), Some(n1)) = (normal(p, c), normal(c, q)) else {
            continue;
        };
        let m = n0 + n1;
        let cos_half = (0.5 * m.norm()).min(1.0);
        let convex = cross(&(c - p), &(q - c)) * side >= 0.0;
        if d == 0.0 || cos_half >= 1.0 - 1e-12 {
            path.push(c + n0 * d);
        } else if convex {
            // Around the corner on lines tangent to the circle of radius d about it, each
            // turning at most 90°: never nearer the part than d, at most 1.42 d from it.
            let turn = 2.0 * cos_half.acos();
            let k = (turn / std::f64::consts::FRAC_PI_2).ceil().max(1.0);
            let step = turn / k;
            let a0 = n0.y.atan2(n0.x);
            let reach = d / (0.5 * step).cos();
            path.push(c + n0 * d);
            for i in 0..k as usize {
                let a = a0 + side * (i as Real + 0.5) * step;
                path.push(c + Vec2::new(a.cos(), a.sin()) * reach);
            }
            path.push(c + n1 * d);
        } else if cos_half > 1e-3 {
            // Reflex corner: where the two offset edges meet.
            path.push(c + m.normalize() * (d / cos_half));
        } else {
            path.push(c + n0 * d);
            path.push(c + n1 * d);
        }
    }
    // Start at the middle of the longest edge of the outline, offset with it.
    let longest = (0..n).max_by(|&a, &b| {
        let la = (outline[(a + 1) % n] - outline[a]).norm();
        let lb = (outline[(b + 1) % n] - outline[b]).norm();
        la.total_cmp(&lb).then(b.cmp(&a))
    })?;
    let (a, b) = (outline[longest], outline[(longest + 1) % n]);
    let nrm = normal(a, b)?;
    let start = 0.5 * (a + b) + nrm * d;
    // The path's points from the corner that ends that edge on.
    let after = first[(longest + 1) % n] % path.len().max(1);
    let mut ordered = Vec::with_capacity(path.len() + 1);
    ordered.push(start);
    ordered.extend(path[after..].iter().chain(&path[..after]).copied());
    Some((ordered, [start + nrm * lead_in, start]))
}

/// Block names for part IDs: the ID where it is a valid DXF name (letters, digits, `-` and
/// `_`, at most 255 characters), else with every other character written as `_`; a name
/// already taken (names compare without case, and `taken` holds the ID engraving blocks)
/// gets `_2`, `_3`, ... until it is free.
pub fn part_block_names<'i>(
    ids: impl IntoIterator<Item = &'i str>,
    taken: &[String],
) -> Vec<String> {
    let mut used: HashSet<String> = taken.iter().map(|t| t.to_ascii_uppercase()).collect();
    ids.into_iter()
        .map(|id| {
            let mut base: String = id
                .chars()
                .take(240)
                .map(|c| {
                    if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                        c
                    } else {
                        '_'
                    }
                })
                .collect();
            if base.is_empty() || base.starts_with('*') {
                base = "PART".to_string();
            }
            let mut name = base.clone();
            let mut k = 2;
            while !used.insert(name.to_ascii_uppercase()) {
                name = format!("{base}_{k}");
                k += 1;
            }
            name
        })
        .collect()
}

/// The sheets a drawing holds (every sheet side by side, or the one numbered `only`), the
/// shift that puts that one sheet at the origin, and the parts on them in sheet order.
pub fn sheets_drawn(sheets: &[Sheet], only: Option<usize>) -> (Vec<&Sheet>, Vec2, Vec<usize>) {
    let drawn: Vec<&Sheet> = sheets
        .iter()
        .filter(|s| only.is_none_or(|n| s.number == n))
        .collect();
    let shift = match (only, drawn.first()) {
        (Some(_), Some(s)) => -s.origin,
        _ => Vec2::zeros(),
    };
    let parts = drawn.iter().flat_map(|s| s.parts.iter().copied()).collect();
    (drawn, shift, parts)
}

/// Text as DXF TEXT holds it: ASCII as is, any other character as `\U+XXXX`, which AutoCAD,
/// ezdxf and LibreCAD decode. Where the text holds `%%`, the start of a control code (`%%c`
/// draws ⌀), every `%` is written `%%%`, the code for a plain percent sign, so a job named
/// `roof %%c` reads as typed.
fn dxf_text(text: &str) -> Cow<'_, str> {
    if text.contains("%%") {
        return Cow::Owned(dxf_text(&text.replace('%', "\u{1}")).replace('\u{1}', "%%%"));
    }
    if text.is_ascii() {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len() + 8);
    for c in text.chars() {
        if c.is_ascii() {
            out.push(c);
        } else if (c as u32) <= 0xFFFF {
            let _ = std::fmt::Write::write_fmt(&mut out, format_args!("\\U+{:04X}", c as u32));
        } else {
            out.push('?');
        }
    }
    Cow::Owned(out)
}

/// Warning put on every sheet of a drawing that must not be cut.
pub const NOT_FOR_FABRICATION: &str = marking::NOT_FOR_FABRICATION;

/// Length of the origin cross arms as a fraction of the smaller sheet side.
const ORIGIN_MARK_FRACTION: Real = 0.03;
/// Sheet-number text height as a multiple of the largest label height.
const SHEET_TEXT_FACTOR: Real = 2.0;
/// Largest share of a part's width the engraved ID may take.
const LABEL_WIDTH_SHARE: Real = 0.6;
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

/// Writes the layout's cut sheets, every sheet, to `path` (the caller takes care of atomic
/// renaming). The file is streamed, never held in memory whole.
pub fn write_panels_dxf(
    layout: &PanelLayout,
    options: &DxfOptions,
    path: &Path,
) -> Result<(), DxfError> {
    let io = |source| DxfError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(io)?;
    let mut w = std::io::BufWriter::with_capacity(1 << 20, file);
    let title = SheetTitle::of("", "PANELS", &layout.settings, crate::job::DEFAULT_REVISION);
    CutSheets::new(layout).write(options, None, &title, &mut w)?;
    w.flush().map_err(io)
}

/// The DXF text of the layout's cut sheets, every sheet side by side.
pub fn panels_dxf_string(layout: &PanelLayout, options: &DxfOptions) -> Result<String, DxfError> {
    let title = SheetTitle::of("", "PANELS", &layout.settings, crate::job::DEFAULT_REVISION);
    sheets_dxf_string(&CutSheets::new(layout), options, None, &title)
}

/// The DXF text of `sheets`: all of them (`sheet` None) or the one numbered `sheet`.
pub fn sheets_dxf_string(
    sheets: &CutSheets,
    options: &DxfOptions,
    sheet: Option<usize>,
    title: &SheetTitle,
) -> Result<String, DxfError> {
    let mut out = Vec::new();
    sheets.write(options, sheet, title, &mut out)?;
    Ok(String::from_utf8(out).unwrap_or_default())
}

/// Where a part's ID is engraved: the strokes of `id` with capital height `height` and their
/// lower-left corner at `at`; the LABEL text sits one and a half heights below.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdPlacement {
    /// Capital height of the engraving and the label.
    pub height: Real,
    /// Lower-left corner of the engraved ID.
    pub at: Vec2,
}

impl IdPlacement {
    /// Lower-left corner of the LABEL text.
    pub fn label_at(&self) -> Vec2 {
        self.at - Vec2::new(0.0, (1.0 + LINE_GAP) * self.height)
    }

    /// The rectangle the engraving and the label take, as (lower-left, upper-right).
    pub fn block(&self, id: &str) -> (Vec2, Vec2) {
        let w = stroke_font::text_width(id, self.height);
        (self.label_at(), self.at + Vec2::new(w, self.height))
    }
}

/// Height of the engraving plus the label under it, in letter heights.
const BLOCK_HEIGHTS: Real = 2.0 + LINE_GAP;
/// Each step shrinks the ID by a fifth, down to [`MIN_ID_HEIGHT`].
const ID_SHRINK: Real = 0.8;
/// Smallest letter height (mm) an ID is engraved with: a part that cannot hold the ID at this
/// height with the set clearance from every cut line is not engraved (its row in `panels.csv`
/// says so), rather than engraved closer to the cut. A job whose `label_height` is smaller
/// uses that.
pub const MIN_ID_HEIGHT: Real = 5.0;
/// Positions tried along a ray on outlines that are not convex.
const RAY_STEPS: usize = 32;

/// Where the ID of a part with the placed (counter-clockwise) `outline` goes: as large as
/// `max_height` allows, inside the outline with at least `clearance` between the block of
/// engraving and label and every cut line, placed by `position`; on a convex part where the
/// ray from the chosen start to the centroid holds no such place, the place nearest the start
/// wherever it is. The letters shrink by a fifth at a time down to [`MIN_ID_HEIGHT`] (or
/// `max_height`, if smaller); `None` when even that does not fit: the clearance is never
/// given up. `first_edge` is the index of the outline corner that ends the face's first edge
/// (1, or the last corner when mirrored).
pub fn place_id(
    id: &str,
    outline: &[Vec2],
    first_edge: usize,
    max_height: Real,
    clearance: Real,
    position: EngravePosition,
) -> Option<IdPlacement> {
    let (lo, hi) = bounds(outline)?;
    let size = hi - lo;
    let per_height = stroke_font::text_width(id, 1.0).max(Real::EPSILON);
    let min_height = MIN_ID_HEIGHT.min(max_height);
    let mut h = max_height
        .min(LABEL_WIDTH_SHARE * size.x / per_height)
        .min(size.y / BLOCK_HEIGHTS);
    if !h.is_finite() || outline.len() < 3 {
        return None;
    }
    let c = centroid(outline);
    let n = outline.len();
    let convex = (0..n).all(|k| {
        let (a, b, d) = (outline[k], outline[(k + 1) % n], outline[(k + 2) % n]);
        cross(&(b - a), &(d - b)) >= 0.0
    });
    let starts: Vec<Vec2> = match position {
        EngravePosition::Corner => outline.to_vec(),
        EngravePosition::Edge => vec![0.5 * (outline[0] + outline[first_edge.min(n - 1)])],
        EngravePosition::Centre => vec![c],
    };
    // A part too narrow for the widest ID at the clearance still gets the smallest letters.
    if h < min_height {
        h = min_height;
    }
    loop {
        let half = Vec2::new(0.5 * per_height * h, 0.5 * BLOCK_HEIGHTS * h);
        let nearest = |fit: &dyn Fn(Vec2) -> Option<Vec2>| {
            let mut best: Option<(Real, Vec2)> = None;
            for &v in &starts {
                if let Some(q) = fit(v) {
                    let d = (q - v).norm();
                    if best.is_none_or(|b| d < b.0 - 1e-9) {
                        best = Some((d, q));
                    }
                }
            }
            best.map(|b| b.1)
        };
        let found = if convex {
            nearest(&|v| ray_fit_convex(outline, v, c, half, clearance))
                .or_else(|| nearest(&|v| nearest_fit_convex(outline, v, half, clearance)))
        } else {
            nearest(&|v| ray_fit_exact(outline, v, c, half, clearance))
        };
        if let Some(q) = found {
            // Block centre to the engraving's lower-left corner.
            let at = q + Vec2::new(-half.x, half.y - h);
            return Some(IdPlacement { height: h, at });
        }
        if h <= min_height {
            return None;
        }
        h = (h * ID_SHRINK).max(min_height);
    }
}

/// The centre nearest to `v` where a box of half size `half` keeps `clearance` from every edge
/// line of the convex `outline`: the outline's edges moved in by what the box needs clip a
/// region, and the point of that region nearest to `v` is taken. `None` when the region is
/// empty.
fn nearest_fit_convex(outline: &[Vec2], v: Vec2, half: Vec2, clearance: Real) -> Option<Vec2> {
    let n = outline.len();
    let (lo, hi) = bounds(outline)?;
    let mut region = vec![lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)];
    for k in 0..n {
        let (a, b) = (outline[k], outline[(k + 1) % n]);
        let e = b - a;
        let len = e.norm();
        if len <= 0.0 {
            continue;
        }
        let nrm = Vec2::new(-e.y, e.x) / len;
        let need = clearance + half.x * nrm.x.abs() + half.y * nrm.y.abs();
        // Keep the points p with nrm · (p - a) >= need.
        let side = |p: &Vec2| nrm.dot(&(p - a)) - need;
        let mut clipped = Vec::with_capacity(region.len() + 1);
        for i in 0..region.len() {
            let (p, q) = (region[i], region[(i + 1) % region.len()]);
            let (sp, sq) = (side(&p), side(&q));
            if sp >= 0.0 {
                clipped.push(p);
            }
            if (sp >= 0.0) != (sq >= 0.0) {
                clipped.push(p + (q - p) * (sp / (sp - sq)));
            }
        }
        if clipped.is_empty() {
            return None;
        }
        region = clipped;
    }
    if region.len() < 3 {
        return region.first().copied();
    }
    if point_in_polygon(&v, &region) {
        return Some(v);
    }
    // Nearest point of the region's boundary, moved a hair inward against rounding.
    let inner = centroid(&region);
    let m = region.len();
    let mut best: Option<(Real, Vec2)> = None;
    for i in 0..m {
        let (a, b) = (region[i], region[(i + 1) % m]);
        let e = b - a;
        let t = if e.norm_squared() > 0.0 {
            ((v - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let p = a + e * t;
        let d = (p - v).norm();
        if best.is_none_or(|b| d < b.0) {
            best = Some((d, p));
        }
    }
    best.map(|(_, p)| p + (inner - p) * 1e-9)
}

/// First centre on the ray from `v` to `c` (a fraction of the way in [0, 1]) where a box of
/// half size `half` keeps `clearance` from every edge line of the convex `outline`.
fn ray_fit_convex(outline: &[Vec2], v: Vec2, c: Vec2, half: Vec2, clearance: Real) -> Option<Vec2> {
    let n = outline.len();
    let u = c - v;
    let (mut t0, mut t1): (Real, Real) = (0.0, 1.0);
    for k in 0..n {
        let (a, b) = (outline[k], outline[(k + 1) % n]);
        let e = b - a;
        let len = e.norm();
        if len <= 0.0 {
            continue;
        }
        let nrm = Vec2::new(-e.y, e.x) / len;
        let need = clearance + half.x * nrm.x.abs() + half.y * nrm.y.abs();
        let base = nrm.dot(&(v - a));
        let slope = nrm.dot(&u);
        if slope.abs() <= 1e-12 * len {
            if base < need {
                return None;
            }
        } else if slope > 0.0 {
            t0 = t0.max((need - base) / slope);
        } else {
            t1 = t1.min((need - base) / slope);
        }
    }
    (t0 <= t1).then(|| v + u * t0)
}

/// [`ray_fit_convex`] for any simple outline: positions along the ray checked exactly.
fn ray_fit_exact(outline: &[Vec2], v: Vec2, c: Vec2, half: Vec2, clearance: Real) -> Option<Vec2> {
    (0..=RAY_STEPS)
        .map(|k| v + (c - v) * (k as Real / RAY_STEPS as Real))
        .find(|&q| box_clear(outline, q - half, q + half, clearance))
}

/// True when the rectangle `lo..hi` lies inside `outline` with at least `clearance` between
/// it and every edge of the outline.
pub fn box_clear(outline: &[Vec2], lo: Vec2, hi: Vec2, clearance: Real) -> bool {
    let corners = [lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)];
    if !corners.iter().all(|p| point_in_polygon(p, outline)) {
        return false;
    }
    let n = outline.len();
    (0..4).all(|i| {
        let (p, q) = (corners[i], corners[(i + 1) % 4]);
        (0..n).all(|k| {
            let (a, b) = (outline[k], outline[(k + 1) % n]);
            !segments_intersect(&p, &q, &a, &b) && segment_distance(&p, &q, &a, &b) >= clearance
        })
    })
}

/// The ID split into the two pieces engraved as blocks: the part up to its last `-` and the
/// rest when that rest is short (`P-12-` and `7`), else all but the last three characters and
/// those (`P-120` and `345`). Row and column blocks repeat over a grid, so a file defines a
/// few thousand blocks at most and each part inserts two.
fn split_id(id: &str) -> (&str, &str) {
    let n = id.len();
    if !id.is_ascii() || n <= 3 {
        return (id, "");
    }
    let at = match id.rfind('-') {
        Some(k) if n - (k + 1) <= 4 && k + 1 < n => k + 1,
        _ => n - 3,
    };
    (&id[..at], &id[at..])
}

/// Block name of an engraved piece of ID: `ID_` and the piece, with every character other
/// than an upper-case letter, digit or `-` written as `_` and its hex code (names are
/// compared without case in DXF).
fn block_name(token: &str) -> String {
    let mut s = Vec::with_capacity(3 + token.len());
    push_block_name(&mut s, token);
    String::from_utf8(s).unwrap_or_default()
}

/// Appends [`block_name`] of `token` (without building a string per reference).
fn push_block_name(buf: &mut Vec<u8>, token: &str) {
    buf.extend_from_slice(b"ID_");
    for c in token.chars() {
        if c.is_ascii_uppercase() || c.is_ascii_digit() || c == '-' {
            buf.push(c as u8);
        } else {
            let _ = write!(buf, "_{:X}", c as u32);
        }
    }
}

/// The cut sheets of a layout, with every part's ID placed: written whole or one sheet at a time.
pub struct CutSheets<'a> {
    layout: &'a PanelLayout,
    ids: Vec<Option<IdPlacement>>,
    /// Per panel, where its ID splits into its two engraved pieces (see [`split_id`]).
    splits: Vec<usize>,
}

/// One entity to write.
enum Item<'a> {
    Poly {
        layer: &'static str,
        points: Cow<'a, [Vec2]>,
        closed: bool,
        /// A linetype of its own (`None`: BYLAYER).
        linetype: Option<&'static str>,
    },
    /// Left-aligned TEXT, turned by `rotation` degrees about `at`.
    Text {
        layer: &'static str,
        at: Vec2,
        height: Real,
        text: Cow<'a, str>,
        rotation: Real,
    },
    /// TEXT centred on `at` (horizontally centred, vertically middle).
    Centred {
        layer: &'static str,
        at: Vec2,
        height: Real,
        text: Cow<'a, str>,
    },
    /// An engraved piece of ID: its block at `at`, scaled to capital height `height` and
    /// turned by `rotation` degrees.
    Insert {
        token: &'a str,
        at: Vec2,
        height: Real,
        rotation: Real,
    },
    /// A part: its block `name` (outline, engraving, marks in the part's own frame) placed at
    /// `at` and turned by `rotation` degrees; `extent` is what it covers on the sheet.
    Part {
        name: &'a str,
        at: Vec2,
        rotation: Real,
        extent: (Vec2, Vec2),
    },
}

impl Item<'_> {
    fn poly(layer: &'static str, points: Vec<Vec2>, closed: bool) -> Item<'static> {
        Item::Poly {
            layer,
            points: Cow::Owned(points),
            closed,
            linetype: None,
        }
    }

    #[cfg(test)]
    fn text(layer: &'static str, at: Vec2, height: Real, text: String) -> Item<'static> {
        Item::Text {
            layer,
            at,
            height,
            text: Cow::Owned(text),
            rotation: 0.0,
        }
    }

    /// Corners of what it draws, for the drawing extents.
    fn extent(&self) -> Option<(Vec2, Vec2)> {
        let turned = |at: Vec2, rotation: Real, w: Real, h: Real| {
            let (sin, cos) = rotation.to_radians().sin_cos();
            let turn = |x: Real, y: Real| at + Vec2::new(cos * x - sin * y, sin * x + cos * y);
            bounds(&[turn(0.0, 0.0), turn(w, 0.0), turn(w, h), turn(0.0, h)])
        };
        match self {
            Item::Poly { points, .. } => bounds(points),
            Item::Text {
                at,
                height,
                text,
                rotation,
                ..
            } => turned(
                *at,
                *rotation,
                stroke_font::text_width(text, *height),
                *height,
            ),
            Item::Insert {
                token,
                at,
                height,
                rotation,
            } => turned(
                *at,
                *rotation,
                stroke_font::text_width(token, *height),
                *height,
            ),
            Item::Centred {
                at, height, text, ..
            } => {
                let half = Vec2::new(0.5 * stroke_font::text_width(text, *height), 0.5 * height);
                Some((at - half, at + half))
            }
            Item::Part { extent, .. } => Some(*extent),
        }
    }

    fn describe(&self) -> String {
        match self {
            Item::Poly { layer, .. } => format!("polyline on layer {layer}"),
            Item::Text { layer, text, .. } | Item::Centred { layer, text, .. } => {
                format!("{text} on layer {layer}")
            }
            Item::Insert { token, .. } => format!("engraved {token} on layer ENGRAVE"),
            Item::Part { name, .. } => format!("part {name}"),
        }
    }
}

/// What emits a block's entities, each to the callback it is given.
type BlockItems<'e> = dyn FnMut(&mut dyn FnMut(Item<'_>)) + 'e;

/// Extent and finiteness of the items of one drawing, gathered in the dry run.
#[derive(Default)]
struct Extents {
    ext: Option<(Vec2, Vec2)>,
    bad: Option<String>,
}

impl Extents {
    fn add(&mut self, it: &Item) {
        if let Some((lo, hi)) = it.extent() {
            if !(lo.x.is_finite() && lo.y.is_finite() && hi.x.is_finite() && hi.y.is_finite()) {
                self.bad.get_or_insert_with(|| it.describe());
            }
            self.ext = Some(match self.ext {
                Some((a, b)) => (a.inf(&lo), b.sup(&hi)),
                None => (lo, hi),
            });
        }
        if let Item::Text { height, .. } | Item::Insert { height, .. } = it
            && !height.is_finite()
        {
            self.bad.get_or_insert_with(|| it.describe());
        }
    }
}

impl<'a> CutSheets<'a> {
    /// Places every part's ID (see [`place_id`]) by the layout's settings.
    pub fn new(layout: &'a PanelLayout) -> CutSheets<'a> {
        let st = &layout.settings;
        let ids = layout
            .placements
            .iter()
            .map(|place| {
                let panel = layout.panels.get(place.panel)?;
                let n = place.outline.len();
                let first = if panel.mirrored {
                    n.saturating_sub(1)
                } else {
                    1
                };
                place_id(
                    &panel.id,
                    &place.outline,
                    first,
                    st.label_height,
                    st.engrave_clearance,
                    st.engrave_at,
                )
            })
            .collect();
        let splits = layout
            .panels
            .iter()
            .map(|p| split_id(&p.id).0.len())
            .collect();
        CutSheets {
            layout,
            ids,
            splits,
        }
    }

    /// The two engraved pieces of panel `i`'s ID ([`split_id`]).
    fn pieces(&self, i: usize) -> Option<(&'a str, &'a str)> {
        let id = self.layout.panels.get(i)?.id.as_str();
        let at = *self.splits.get(i)?;
        Some((id.get(..at)?, id.get(at..)?))
    }

    /// Where each part's ID is engraved (same order as the layout's placements); `None` where
    /// the part is too small for it.
    pub fn id_placements(&self) -> &[Option<IdPlacement>] {
        &self.ids
    }

    /// Writes every sheet side by side (`sheet` None), or the one sheet with that 1-based
    /// number moved to the origin, to `w` as a complete DXF file titled by `title`. Every
    /// part is a block named by its ID ([`part_block_names`]), inserted at its place.
    pub fn write(
        &self,
        options: &DxfOptions,
        sheet: Option<usize>,
        title: &SheetTitle,
        w: &mut dyn Write,
    ) -> Result<(), DxfError> {
        let (sheets, shift, parts) = sheets_drawn(&self.layout.sheets, sheet);
        // A dry run counts the handles ($HANDSEED comes first), finds the extents and the
        // blocks: the engraved pieces of ID on these sheets, sorted, each defined once, and
        // one block per part. Sheet by sheet, so that a sheet's parts are read while they are
        // still in the cache.
        let mut tokens = HashSet::new();
        for &i in &parts {
            if let (Some(Some(_)), Some((a, b))) = (self.ids.get(i), self.pieces(i)) {
                tokens.insert(a);
                if !b.is_empty() {
                    tokens.insert(b);
                }
            }
        }
        let mut tokens: Vec<&str> = tokens.into_iter().collect();
        tokens.sort_unstable();
        let token_names: Vec<String> = tokens.iter().map(|t| block_name(t)).collect();
        let part_names = part_block_names(
            parts
                .iter()
                .map(|&i| self.layout.panels.get(i).map_or("PART", |p| p.id.as_str())),
            &token_names,
        );
        let layers: &'static [(&'static str, u8)] = if title.thermal() {
            &THERMAL_LAYERS
        } else {
            &LAYERS
        };
        let mut dry = DxfWriter::new(options);
        dry.layers = layers;
        let mut ext = Extents::default();
        let mut k = 0;
        for s in &sheets {
            self.sheet_items(s, shift, options, title, &part_names[k..], &mut |it| {
                ext.add(&it);
                dry.count(&it);
            });
            k += s.parts.len();
        }
        let banner = banner(options, ext.ext);
        for sh in &banner {
            let it = sh.item();
            ext.add(&it);
            dry.count(&it);
        }
        let mut o = Out::counting();
        let names: Vec<&str> = token_names
            .iter()
            .chain(&part_names)
            .map(String::as_str)
            .collect();
        dry.tables(&mut o, (Vec2::zeros(), Vec2::zeros()), &names);
        dry.blocks(&mut o, &tokens);
        for (k, &i) in parts.iter().enumerate() {
            dry.part_block(&mut o, &part_names[k], tokens.len() + k, &mut |emit| {
                self.part_items(i, title, emit)
            });
        }
        if let Some(what) = ext.bad {
            return Err(DxfError::NonFinite { what });
        }
        let seed = dry.next;
        let ext = ext.ext.unwrap_or((Vec2::zeros(), Vec2::zeros()));

        let mut wr = DxfWriter::new(options);
        wr.layers = layers;
        let mut o = Out::new(w);
        wr.header(&mut o, ext, seed);
        if wr.r2000 {
            o.g(0, "SECTION");
            o.g(2, "CLASSES");
            o.g(0, "ENDSEC");
        }
        wr.tables(&mut o, ext, &names);
        wr.blocks_open(&mut o, &tokens);
        for (k, &i) in parts.iter().enumerate() {
            wr.part_block(&mut o, &part_names[k], tokens.len() + k, &mut |emit| {
                self.part_items(i, title, emit)
            });
        }
        o.g(0, "ENDSEC");
        o.g(0, "SECTION");
        o.g(2, "ENTITIES");
        for sh in &banner {
            wr.entity(&mut o, &sh.item());
        }
        let mut k = 0;
        for s in &sheets {
            self.sheet_items(s, shift, options, title, &part_names[k..], &mut |it| {
                wr.entity(&mut o, &it)
            });
            k += s.parts.len();
        }
        o.g(0, "ENDSEC");
        if wr.r2000 {
            wr.objects(&mut o);
        }
        o.g(0, "EOF");
        o.finish().map_err(|source| DxfError::Io {
            path: PathBuf::from("DXF output"),
            source,
        })
    }

    /// Everything on one sheet, in a fixed order: its outline and title, then one INSERT per
    /// part (`names`: the parts' block names, from this sheet's first part on).
    fn sheet_items(
        &self,
        sheet: &Sheet,
        shift: Vec2,
        options: &DxfOptions,
        title: &SheetTitle,
        names: &[String],
        emit: &mut dyn FnMut(Item<'_>),
    ) {
        let layout = self.layout;
        let st = &layout.settings;
        let (o, w, h) = (sheet.origin + shift, sheet.width, sheet.height);
        let th = SHEET_TEXT_FACTOR * st.label_height;
        let side = match st.sheet_side {
            SheetSide::Front => "SEEN FROM FRONT",
            SheetSide::Back => "SEEN FROM BACK, MIRRORED",
        };
        let mut lines = title.lines(
            sheet.number,
            layout.sheets.len(),
            w,
            h,
            sheet.parts.len(),
            sheet.utilisation,
        );
        lines[1] = format!("{}  {side}", lines[1]);
        sheet_frame(o, w, h, th, &lines, options, &mut |sh| emit(sh.item()));
        let pad = 0.5 * title.kerf + title.lead_in;
        for (&i, name) in sheet.parts.iter().zip(names) {
            let Some(place) = layout.placements.get(i) else {
                continue;
            };
            let Some((lo, hi)) = bounds(&place.outline) else {
                continue;
            };
            emit(Item::Part {
                name,
                at: place.translation + shift,
                rotation: place.rotation.to_degrees(),
                extent: (
                    lo + shift - Vec2::repeat(pad),
                    hi + shift + Vec2::repeat(pad),
                ),
            });
        }
    }

    /// The contents of part `i`'s block, in the panel's own frame (its cut outline as it is
    /// in [`crate::fabricate::Panel::cut`]): the CUT outline, with a thermal process the tool
    /// path (KERF) and lead-in (LEAD), the engraved ID (ENGRAVE), its label (LABEL) and the
    /// match mark on the first edge (MARK). The engraving was placed on the sheet, upright:
    /// it is turned back by the part's rotation here, so that it stands upright once more
    /// when the part is inserted.
    fn part_items(&self, i: usize, title: &SheetTitle, emit: &mut dyn FnMut(Item<'_>)) {
        let layout = self.layout;
        let (Some(panel), Some(place)) = (layout.panels.get(i), layout.placements.get(i)) else {
            return;
        };
        let local = |p: Vec2| rotate(&(p - place.translation), -place.rotation);
        let turn = -place.rotation.to_degrees();
        emit(Item::Poly {
            layer: "CUT",
            points: Cow::Borrowed(&panel.cut),
            closed: true,
            linetype: None,
        });
        if title.thermal()
            && let Some((path, lead)) = kerf_path(&panel.cut, title.kerf, title.lead_in)
        {
            emit(Item::poly(KERF_LAYER.0, path, true));
            if title.lead_in > 0.0 {
                emit(Item::poly(LEAD_LAYER.0, lead.to_vec(), false));
            }
        }
        let Some(Some(id)) = self.ids.get(i) else {
            return;
        };
        let (a, b) = self.pieces(i).unwrap_or((&panel.id, ""));
        emit(Item::Insert {
            token: a,
            at: local(id.at),
            height: id.height,
            rotation: turn,
        });
        if !b.is_empty() {
            let dx =
                a.chars().count() as Real * stroke_font::ADVANCE_UNITS / stroke_font::CAP_UNITS;
            emit(Item::Insert {
                token: b,
                at: local(id.at + Vec2::new(dx * id.height, 0.0)),
                height: id.height,
                rotation: turn,
            });
        }
        emit(Item::Text {
            layer: "LABEL",
            at: local(id.label_at()),
            height: id.height,
            text: Cow::Borrowed(&panel.id),
            rotation: turn,
        });
        // Tick from the middle of the face's first edge towards the inside: the panel's
        // x axis edge, from its first corner to its second.
        let cut = &panel.cut;
        let n = cut.len();
        let second = if panel.mirrored { n - 1 } else { 1 };
        let (p, q) = (cut[0], cut[second % n]);
        let e = if panel.mirrored { p - q } else { q - p };
        if e.norm() > 0.0 {
            // Inward on the sheet is inward in the part's frame: the placement is rigid.
            let inward = Vec2::new(-e.y, e.x).normalize();
            let m = 0.5 * (p + q);
            emit(Item::poly(
                "MARK",
                vec![m, m + inward * (MATCH_MARK_FACTOR * id.height)],
                false,
            ));
        }
    }
}

/// The outline, origin cross and title of one stock sheet (lower-left corner `o`, `w` × `h`):
/// the title's `lines` on layer TITLE above the sheet, first line on top, in letters `th`
/// high; when the run is not for fabrication, the warning across the sheet.
pub fn sheet_frame(
    o: Vec2,
    w: Real,
    h: Real,
    th: Real,
    lines: &[String],
    options: &DxfOptions,
    emit: &mut dyn FnMut(Shape),
) {
    let corners = vec![
        o,
        o + Vec2::new(w, 0.0),
        o + Vec2::new(w, h),
        o + Vec2::new(0.0, h),
    ];
    emit(Shape::Line {
        layer: "SHEET",
        points: corners,
        closed: true,
    });
    let arm = ORIGIN_MARK_FRACTION * w.min(h);
    emit(Shape::Line {
        layer: "SHEET",
        points: vec![o - Vec2::new(arm, 0.0), o + Vec2::new(arm, 0.0)],
        closed: false,
    });
    emit(Shape::Line {
        layer: "SHEET",
        points: vec![o - Vec2::new(0.0, arm), o + Vec2::new(0.0, arm)],
        closed: false,
    });
    let step = (1.0 + LINE_GAP) * th;
    for (k, line) in lines.iter().enumerate() {
        let row = (lines.len() - 1 - k) as Real;
        emit(Shape::Text {
            layer: "TITLE",
            at: o + Vec2::new(0.0, h + LINE_GAP * th + row * step),
            height: th,
            text: line.clone(),
        });
    }
    if !options.for_fabrication {
        for shape in sheet_warning(o, w, h, th, lines.len()) {
            emit(shape);
        }
    }
}

/// The warning above a drawing with extents `ext` when the run is not for fabrication.
fn banner(options: &DxfOptions, ext: Option<(Vec2, Vec2)>) -> Vec<Shape> {
    if options.for_fabrication {
        Vec::new()
    } else {
        drawing_warning(ext.unwrap_or((Vec2::zeros(), Vec2::zeros())))
    }
}

/// The warning across one stock sheet (lower-left corner `o`, `w` × `h`) of a drawing that
/// is not for fabrication, on the layer [`marking::DXF_LAYER`]: both diagonals of the sheet,
/// the warning at its centre as TEXT and as single-stroke polylines (for machines that ignore
/// text), and as TEXT above the sheet's title (`title_lines` lines of letter height
/// `title_height`).
pub fn sheet_warning(
    o: Vec2,
    w: Real,
    h: Real,
    title_height: Real,
    title_lines: usize,
) -> Vec<Shape> {
    let layer = marking::DXF_LAYER.0;
    let corners = [
        o,
        o + Vec2::new(w, 0.0),
        o + Vec2::new(w, h),
        o + Vec2::new(0.0, h),
    ];
    let line = |points: Vec<Vec2>| Shape::Line {
        layer,
        points,
        closed: false,
    };
    let wh = (WARNING_HEIGHT_FRACTION * h)
        .min(WARNING_WIDTH_SHARE * w / stroke_font::text_width(NOT_FOR_FABRICATION, 1.0));
    let at = o + Vec2::new(0.5 * w, 0.5 * h)
        - Vec2::new(
            0.5 * stroke_font::text_width(NOT_FOR_FABRICATION, wh),
            0.5 * wh,
        );
    let mut shapes = vec![
        line(vec![corners[0], corners[2]]),
        line(vec![corners[1], corners[3]]),
        Shape::Text {
            layer,
            at,
            height: wh,
            text: NOT_FOR_FABRICATION.into(),
        },
    ];
    shapes.extend(
        stroke_font::text_strokes(
            NOT_FOR_FABRICATION,
            at - Vec2::new(0.0, (1.0 + 2.0 * LINE_GAP) * wh),
            wh,
        )
        .into_iter()
        .map(line),
    );
    shapes.push(Shape::Text {
        layer,
        at: o + Vec2::new(
            0.0,
            h + (1.0 + 2.0 * LINE_GAP) * title_height
                + title_lines.saturating_sub(1) as Real * (1.0 + LINE_GAP) * title_height,
        ),
        height: title_height,
        text: NOT_FOR_FABRICATION.into(),
    });
    shapes
}

/// Letter height of the warning above a whole drawing, as a fraction of the drawing's larger
/// side: it reads when the whole drawing is in view.
const BANNER_HEIGHT_FRACTION: Real = 0.025;

/// The warning above a whole drawing that is not for fabrication and whose entities span
/// `ext`, on the layer [`marking::DXF_LAYER`]: [`NOT_FOR_FABRICATION`] in single-stroke
/// polylines and, below it, the warning with its reason ([`marking::WARNING`]) as TEXT, both
/// left-aligned above the drawing's upper-left corner.
fn drawing_warning(ext: (Vec2, Vec2)) -> Vec<Shape> {
    let layer = marking::DXF_LAYER.0;
    let size = ext.1 - ext.0;
    let h = (BANNER_HEIGHT_FRACTION * size.x.max(size.y)).max(1.0);
    let text_at = Vec2::new(ext.0.x, ext.1.y + h);
    let strokes_at = text_at + Vec2::new(0.0, (1.0 + 2.0 * LINE_GAP) * h);
    let mut shapes: Vec<Shape> = stroke_font::text_strokes(NOT_FOR_FABRICATION, strokes_at, h)
        .into_iter()
        .map(|points| Shape::Line {
            layer,
            points,
            closed: false,
        })
        .collect();
    shapes.push(Shape::Text {
        layer,
        at: text_at,
        height: h,
        text: marking::WARNING.into(),
    });
    shapes
}

/// One entity of a plain drawing (see [`write_drawing`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A polyline.
    Line {
        layer: &'static str,
        points: Vec<Vec2>,
        closed: bool,
    },
    /// Left-aligned TEXT with its lower-left corner at `at`.
    Text {
        layer: &'static str,
        at: Vec2,
        height: Real,
        text: String,
    },
    /// TEXT centred on `at`.
    Centred {
        layer: &'static str,
        at: Vec2,
        height: Real,
        text: String,
    },
    /// A polyline in a linetype of its own, one of the drawing's [`Linetype`]s.
    Patterned {
        layer: &'static str,
        points: Vec<Vec2>,
        closed: bool,
        linetype: &'static str,
    },
    /// Left-aligned TEXT turned by `degrees` (counter-clockwise) about its lower-left corner.
    Turned {
        layer: &'static str,
        at: Vec2,
        height: Real,
        text: String,
        degrees: Real,
    },
    /// The drawing's block `name` (see [`write_drawing_blocks`]) at `at`, turned by `degrees`;
    /// `extent` is what it covers.
    Insert {
        name: String,
        at: Vec2,
        degrees: Real,
        extent: (Vec2, Vec2),
    },
}

/// A dashed linetype a drawing defines in its LTYPE table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Linetype {
    /// Name entities refer to.
    pub name: &'static str,
    /// What a CAD program shows for it.
    pub description: &'static str,
    /// Dash lengths (positive) and gaps (negative), drawing units.
    pub pattern: &'static [Real],
}

impl Shape {
    fn item(&self) -> Item<'_> {
        match self {
            Shape::Insert {
                name,
                at,
                degrees,
                extent,
            } => Item::Part {
                name,
                at: *at,
                rotation: *degrees,
                extent: *extent,
            },
            Shape::Line {
                layer,
                points,
                closed,
            } => Item::Poly {
                layer,
                points: Cow::Borrowed(points),
                closed: *closed,
                linetype: None,
            },
            Shape::Patterned {
                layer,
                points,
                closed,
                linetype,
            } => Item::Poly {
                layer,
                points: Cow::Borrowed(points),
                closed: *closed,
                linetype: Some(linetype),
            },
            Shape::Turned {
                layer,
                at,
                height,
                text,
                degrees,
            } => Item::Text {
                layer,
                at: *at,
                height: *height,
                text: Cow::Borrowed(text),
                rotation: *degrees,
            },
            Shape::Text {
                layer,
                at,
                height,
                text,
            } => Item::Text {
                layer,
                at: *at,
                height: *height,
                text: Cow::Borrowed(text),
                rotation: 0.0,
            },
            Shape::Centred {
                layer,
                at,
                height,
                text,
            } => Item::Centred {
                layer,
                at: *at,
                height: *height,
                text: Cow::Borrowed(text),
            },
        }
    }
}

/// Writes a plain drawing (no blocks) with the given layers and linetypes, same conventions as
/// the cut sheets: fixed handles, BYLAYER colours, byte-identical for the same input.
pub fn write_drawing(
    layers: &'static [(&'static str, u8)],
    linetypes: &'static [Linetype],
    shapes: &[Shape],
    options: &DxfOptions,
    w: &mut dyn Write,
) -> Result<(), DxfError> {
    write_drawing_blocks(layers, linetypes, &[], shapes, options, w)
}

/// [`write_drawing`] with `blocks`, each a name (a valid DXF name, unique without case, see
/// [`part_block_names`]) and its shapes in the block's own frame, which [`Shape::Insert`]s
/// among `shapes` place.
pub fn write_drawing_blocks(
    layers: &'static [(&'static str, u8)],
    linetypes: &'static [Linetype],
    blocks: &[(String, Vec<Shape>)],
    shapes: &[Shape],
    options: &DxfOptions,
    w: &mut dyn Write,
) -> Result<(), DxfError> {
    let names: Vec<&str> = blocks.iter().map(|(n, _)| n.as_str()).collect();
    let mut dry = DxfWriter::new(options);
    dry.layers = layers;
    dry.linetypes = linetypes;
    let mut o = Out::counting();
    let mut ext = Extents::default();
    dry.tables(&mut o, (Vec2::zeros(), Vec2::zeros()), &names);
    dry.blocks(&mut o, &[]);
    for (k, (name, inside)) in blocks.iter().enumerate() {
        for sh in inside {
            let mut probe = Extents::default();
            probe.add(&sh.item());
            if let Some(what) = probe.bad {
                return Err(DxfError::NonFinite { what });
            }
        }
        dry.part_block(&mut o, name, k, &mut |emit| {
            inside.iter().for_each(|sh| emit(sh.item()))
        });
    }
    for sh in shapes {
        let it = sh.item();
        ext.add(&it);
        dry.count(&it);
    }
    if let Some(what) = ext.bad {
        return Err(DxfError::NonFinite { what });
    }
    let banner = banner(options, ext.ext);
    for sh in &banner {
        let it = sh.item();
        ext.add(&it);
        dry.count(&it);
    }
    let ext = ext.ext.unwrap_or((Vec2::zeros(), Vec2::zeros()));
    let mut wr = DxfWriter::new(options);
    wr.layers = layers;
    wr.linetypes = linetypes;
    let mut o = Out::new(w);
    wr.header(&mut o, ext, dry.next);
    if wr.r2000 {
        o.g(0, "SECTION");
        o.g(2, "CLASSES");
        o.g(0, "ENDSEC");
    }
    wr.tables(&mut o, ext, &names);
    wr.blocks_open(&mut o, &[]);
    for (k, (name, inside)) in blocks.iter().enumerate() {
        wr.part_block(&mut o, name, k, &mut |emit| {
            inside.iter().for_each(|sh| emit(sh.item()))
        });
    }
    o.g(0, "ENDSEC");
    o.g(0, "SECTION");
    o.g(2, "ENTITIES");
    for sh in banner.iter().chain(shapes) {
        wr.entity(&mut o, &sh.item());
    }
    o.g(0, "ENDSEC");
    if wr.r2000 {
        wr.objects(&mut o);
    }
    o.g(0, "EOF");
    o.finish().map_err(|source| DxfError::Io {
        path: PathBuf::from("DXF output"),
        source,
    })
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
    /// Not for fabrication: the layer table has [`marking::DXF_LAYER`] too.
    marked: bool,
    next: u64,
    fixed: Fixed,
    /// Handles of the ID blocks' BLOCK_RECORD entries, in block order.
    block_records: Vec<u64>,
    /// Layers and their colours (after layer 0).
    layers: &'static [(&'static str, u8)],
    /// Linetypes besides Continuous.
    linetypes: &'static [Linetype],
}

/// Decimals of a coordinate: 1e-4 of the unit.
const DECIMALS: i64 = 10_000;

/// Appends a coordinate rounded to 1e-4 of the unit, with no negative zero and always a
/// decimal point (`1000.0`, `1.25`, `-0.0001`).
fn push_num(buf: &mut Vec<u8>, v: Real) {
    let t = v * DECIMALS as Real;
    if !t.is_finite() || t.abs() >= 9.0e15 {
        let _ = write!(buf, "{v:?}");
        return;
    }
    // Rounded half away from zero, as `round` does, without the library call: `a - trunc(a)`
    // is exact below 2^53.
    let a = t.abs();
    let whole = a as u64;
    let rounded = whole + u64::from(a - whole as Real >= 0.5);
    let i = if t < 0.0 {
        -(rounded as i64)
    } else {
        rounded as i64
    };
    if i == 0 {
        buf.extend_from_slice(b"0.0");
        return;
    }
    // Written right to left into a stack buffer and appended in one copy.
    let mut tmp = [0u8; 24];
    let mut k = tmp.len();
    let a = i.unsigned_abs();
    let mut frac = a % DECIMALS as u64;
    if frac == 0 {
        k -= 1;
        tmp[k] = b'0';
    } else {
        let mut digits = 4;
        while frac.is_multiple_of(10) {
            frac /= 10;
            digits -= 1;
        }
        for _ in 0..digits {
            k -= 1;
            tmp[k] = b'0' + (frac % 10) as u8;
            frac /= 10;
        }
    }
    k -= 1;
    tmp[k] = b'.';
    let mut whole = a / DECIMALS as u64;
    loop {
        k -= 1;
        tmp[k] = b'0' + (whole % 10) as u8;
        whole /= 10;
        if whole == 0 {
            break;
        }
    }
    if i < 0 {
        k -= 1;
        tmp[k] = b'-';
    }
    buf.extend_from_slice(&tmp[k..]);
}

fn push_uint(buf: &mut Vec<u8>, mut v: u64) {
    let mut tmp = [0u8; 20];
    let mut k = tmp.len();
    loop {
        k -= 1;
        tmp[k] = b'0' + (v % 10) as u8;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    buf.extend_from_slice(&tmp[k..]);
}

/// Formats a coordinate (see [`push_num`]).
#[cfg(test)]
fn num(v: Real) -> String {
    let mut b = Vec::new();
    push_num(&mut b, v);
    String::from_utf8(b).unwrap_or_default()
}

/// Group-code output, buffered and streamed to its sink; a counting run writes nothing.
struct Out<'w> {
    buf: Vec<u8>,
    sink: Option<&'w mut dyn Write>,
    error: Option<std::io::Error>,
}

/// Bytes gathered before they go to the sink.
const CHUNK: usize = 1 << 20;

impl<'w> Out<'w> {
    fn new(sink: &'w mut dyn Write) -> Out<'w> {
        Out {
            buf: Vec::with_capacity(CHUNK + 4096),
            sink: Some(sink),
            error: None,
        }
    }

    fn counting() -> Out<'static> {
        Out {
            buf: Vec::new(),
            sink: None,
            error: None,
        }
    }

    fn code(&mut self, code: i32) {
        let b = &mut self.buf;
        if (0..1000).contains(&code) {
            // Right-aligned in three columns: always four bytes with the line end.
            let c = code as u32;
            let digit = |d: u32| b'0' + (d % 10) as u8;
            b.extend_from_slice(&[
                if c >= 100 { digit(c / 100) } else { b' ' },
                if c >= 10 { digit(c / 10) } else { b' ' },
                digit(c),
                b'\n',
            ]);
            return;
        }
        push_uint(b, code.unsigned_abs() as u64);
        b.push(b'\n');
    }

    fn end_value(&mut self) {
        self.buf.push(b'\n');
        if self.buf.len() >= CHUNK {
            self.flush();
        }
    }

    fn flush(&mut self) {
        if let Some(sink) = self.sink.as_mut()
            && self.error.is_none()
            && let Err(e) = sink.write_all(&self.buf)
        {
            self.error = Some(e);
        }
        self.buf.clear();
    }

    fn g(&mut self, code: i32, value: impl Display) {
        if self.sink.is_none() {
            return;
        }
        self.code(code);
        let _ = write!(self.buf, "{value}");
        self.end_value();
    }

    fn s(&mut self, code: i32, value: &str) {
        if self.sink.is_none() {
            return;
        }
        self.code(code);
        self.buf.extend_from_slice(value.as_bytes());
        self.end_value();
    }

    /// The name of the ID block of `token` (see [`block_name`]).
    fn block_name(&mut self, code: i32, token: &str) {
        if self.sink.is_none() {
            return;
        }
        self.code(code);
        push_block_name(&mut self.buf, token);
        self.end_value();
    }

    fn i(&mut self, code: i32, value: i64) {
        if self.sink.is_none() {
            return;
        }
        self.code(code);
        if value < 0 {
            self.buf.push(b'-');
        }
        push_uint(&mut self.buf, value.unsigned_abs());
        self.end_value();
    }

    fn f(&mut self, code: i32, v: Real) {
        if self.sink.is_none() {
            return;
        }
        self.code(code);
        push_num(&mut self.buf, v);
        self.end_value();
    }

    /// An angle in degrees, written only when it is not zero, to 1e-9 degrees: a part's turn
    /// rounded to the coordinates' 1e-4 would move the far corner of a 6 m part by 0.01 mm.
    fn angle(&mut self, code: i32, degrees: Real) {
        let d = if degrees.abs() < 5e-10 { 0.0 } else { degrees };
        if d == 0.0 || self.sink.is_none() {
            return;
        }
        self.code(code);
        let _ = write!(self.buf, "{d:.9}");
        while self.buf.last() == Some(&b'0') {
            self.buf.pop();
        }
        if self.buf.last() == Some(&b'.') {
            self.buf.push(b'0');
        }
        self.end_value();
    }

    fn h(&mut self, code: i32, handle: u64) {
        if self.sink.is_none() {
            return;
        }
        self.code(code);
        let mut tmp = [0u8; 16];
        let mut k = tmp.len();
        let mut v = handle;
        loop {
            k -= 1;
            tmp[k] = b"0123456789ABCDEF"[(v & 15) as usize];
            v >>= 4;
            if v == 0 {
                break;
            }
        }
        self.buf.extend_from_slice(&tmp[k..]);
        self.end_value();
    }

    fn finish(mut self) -> std::io::Result<()> {
        self.flush();
        match self.error.take() {
            Some(e) => Err(e),
            None => match self.sink.as_mut() {
                Some(s) => s.flush(),
                None => Ok(()),
            },
        }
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
            marked: !options.for_fabrication,
            next,
            fixed,
            block_records: Vec::new(),
            layers: &LAYERS,
            linetypes: &[],
        }
    }

    fn handle(&mut self) -> u64 {
        let h = self.next;
        self.next += 1;
        h
    }

    /// Entity head: type, handle, owner, layer, colour BYLAYER.
    fn entity_head(&mut self, o: &mut Out, kind: &str, layer: &str, owner: u64) {
        let h = self.handle();
        o.s(0, kind);
        o.h(5, h);
        if self.r2000 {
            o.h(330, owner);
            o.s(100, "AcDbEntity");
        }
        o.s(8, layer);
        o.i(62, BYLAYER as i64);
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

    fn header(&self, o: &mut Out, ext: (Vec2, Vec2), seed: u64) {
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
        // Written in R12 too, which defines neither (see [`DxfVersion::R12`]).
        o.g(9, "$INSUNITS");
        o.g(70, self.units.insunits());
        o.g(9, "$MEASUREMENT");
        o.g(70, self.units.measurement());
        if !self.r2000 {
            o.g(9, "$HANDLING");
            o.g(70, 1);
        }
        o.g(9, "$HANDSEED");
        o.h(5, seed);
        o.g(0, "ENDSEC");
    }

    fn tables(&mut self, o: &mut Out, ext: (Vec2, Vec2), blocks: &[&str]) {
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
        self.table_head(o, 1, 3 + self.linetypes.len());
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
        for lt in self.linetypes {
            self.record_head(o, "LTYPE", 1, "AcDbLinetypeTableRecord");
            o.g(2, lt.name);
            o.g(70, 0);
            o.g(3, lt.description);
            o.g(72, 65);
            o.g(73, lt.pattern.len());
            o.f(40, lt.pattern.iter().map(|d| d.abs()).sum::<Real>());
            for &element in lt.pattern {
                o.f(49, element);
                if self.r2000 {
                    o.g(74, 0);
                }
            }
        }
        o.g(0, "ENDTAB");
        // LAYER
        let mark = self.marked.then_some(&marking::DXF_LAYER);
        self.table_head(o, 2, self.layers.len() + 1 + usize::from(self.marked));
        for &(name, colour) in std::iter::once(&("0", 7)).chain(self.layers).chain(mark) {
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
            self.table_head(o, 8, 2 + blocks.len());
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
            self.block_records.clear();
            for token in blocks {
                let h = self.handle();
                self.block_records.push(h);
                o.g(0, "BLOCK_RECORD");
                o.h(5, h);
                o.h(330, self.fixed.tables[8]);
                o.g(100, "AcDbSymbolTableRecord");
                o.g(100, "AcDbBlockTableRecord");
                o.g(2, token);
                o.h(340, 0);
            }
            o.g(0, "ENDTAB");
        }
        o.g(0, "ENDSEC");
    }

    /// Block head (BLOCK), named `name`, owned by the block record `owner` (R2000).
    fn block_begin(&mut self, o: &mut Out, name: &str, owner: u64, handle: u64) {
        o.g(0, "BLOCK");
        o.h(5, handle);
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
    }

    fn block_end(&mut self, o: &mut Out, owner: u64, handle: u64) {
        o.g(0, "ENDBLK");
        o.h(5, handle);
        if self.r2000 {
            o.h(330, owner);
            o.g(100, "AcDbEntity");
        }
        o.g(8, "0");
        if self.r2000 {
            o.g(100, "AcDbBlockEnd");
        }
    }

    /// The model and paper space blocks, then one block per engraved piece of ID: its
    /// strokes on layer ENGRAVE in font units (capital height [`stroke_font::CAP_UNITS`]).
    fn blocks(&mut self, o: &mut Out, blocks: &[&str]) {
        self.blocks_open(o, blocks);
        o.g(0, "ENDSEC");
    }

    /// [`DxfWriter::blocks`] without the section's end: more blocks follow.
    fn blocks_open(&mut self, o: &mut Out, blocks: &[&str]) {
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
            self.block_begin(o, name, owner, begin);
            self.block_end(o, owner, end);
        }
        for (k, token) in blocks.iter().enumerate() {
            let owner = self.block_records.get(k).copied().unwrap_or(0);
            let name = block_name(token);
            let begin = self.handle();
            self.block_begin(o, &name, owner, begin);
            for s in stroke_font::text_strokes(token, Vec2::zeros(), stroke_font::CAP_UNITS) {
                self.polyline(o, "ENGRAVE", &s, false, None, owner);
            }
            let end = self.handle();
            self.block_end(o, owner, end);
        }
    }

    fn polyline(
        &mut self,
        o: &mut Out,
        layer: &str,
        points: &[Vec2],
        closed: bool,
        linetype: Option<&str>,
        owner: u64,
    ) {
        if self.r2000 {
            self.entity_head(o, "LWPOLYLINE", layer, owner);
            if let Some(lt) = linetype {
                o.s(6, lt);
            }
            o.s(100, "AcDbPolyline");
            o.i(90, points.len() as i64);
            o.i(70, i64::from(closed));
            for p in points {
                o.f(10, p.x);
                o.f(20, p.y);
            }
        } else {
            self.entity_head(o, "POLYLINE", layer, owner);
            if let Some(lt) = linetype {
                o.s(6, lt);
            }
            o.i(66, 1);
            for code in [10, 20, 30] {
                o.f(code, 0.0);
            }
            o.i(70, i64::from(closed));
            for p in points {
                self.entity_head(o, "VERTEX", layer, owner);
                o.f(10, p.x);
                o.f(20, p.y);
                o.f(30, 0.0);
                o.i(70, 0);
            }
            self.entity_head(o, "SEQEND", layer, owner);
        }
    }

    /// Takes the handles [`DxfWriter::entity`] takes for `it`, without formatting it: the
    /// dry run of a large drawing only needs the count.
    fn count(&mut self, it: &Item) {
        self.next += match it {
            // R12: the POLYLINE, a VERTEX per point and the SEQEND.
            Item::Poly { points, .. } if !self.r2000 => points.len() as u64 + 2,
            Item::Poly { .. }
            | Item::Text { .. }
            | Item::Centred { .. }
            | Item::Insert { .. }
            | Item::Part { .. } => 1,
        };
    }

    /// Writes `it` into model space.
    fn entity(&mut self, o: &mut Out, it: &Item) {
        let owner = self.fixed.model_br;
        self.entity_owned(o, it, owner);
    }

    /// Writes `it` into the block (or space) whose block record is `owner`.
    fn entity_owned(&mut self, o: &mut Out, it: &Item, owner: u64) {
        match it {
            Item::Poly {
                layer,
                points,
                closed,
                linetype,
            } => self.polyline(o, layer, points, *closed, *linetype, owner),
            Item::Text {
                layer,
                at,
                height,
                text,
                rotation,
            } => {
                // Left-aligned single-line TEXT (no justification, so every reader places it alike).
                self.entity_head(o, "TEXT", layer, owner);
                if self.r2000 {
                    o.s(100, "AcDbText");
                }
                o.f(10, at.x);
                o.f(20, at.y);
                o.f(30, 0.0);
                o.f(40, *height);
                o.s(1, &dxf_text(text));
                if *rotation != 0.0 {
                    o.f(50, *rotation);
                }
                o.s(7, "Standard");
                if self.r2000 {
                    o.s(100, "AcDbText");
                }
            }
            Item::Centred {
                layer,
                at,
                height,
                text,
            } => {
                self.entity_head(o, "TEXT", layer, owner);
                if self.r2000 {
                    o.s(100, "AcDbText");
                }
                o.f(10, at.x);
                o.f(20, at.y);
                o.f(30, 0.0);
                o.f(40, *height);
                o.s(1, text);
                o.s(7, "Standard");
                o.i(72, 1);
                o.f(11, at.x);
                o.f(21, at.y);
                o.f(31, 0.0);
                if self.r2000 {
                    o.s(100, "AcDbText");
                }
                o.i(73, 2);
            }
            Item::Insert {
                token,
                at,
                height,
                rotation,
            } => {
                self.entity_head(o, "INSERT", "ENGRAVE", owner);
                if self.r2000 {
                    o.s(100, "AcDbBlockReference");
                }
                o.block_name(2, token);
                o.f(10, at.x);
                o.f(20, at.y);
                o.f(30, 0.0);
                let scale = height / stroke_font::CAP_UNITS;
                o.f(41, scale);
                o.f(42, scale);
                o.f(43, 1.0);
                o.angle(50, *rotation);
            }
            Item::Part {
                name, at, rotation, ..
            } => {
                self.entity_head(o, "INSERT", "0", owner);
                if self.r2000 {
                    o.s(100, "AcDbBlockReference");
                }
                o.s(2, name);
                o.f(10, at.x);
                o.f(20, at.y);
                o.f(30, 0.0);
                o.angle(50, *rotation);
            }
        }
    }

    /// One part's block: its record is the `record`-th block record after the two spaces
    /// (see [`DxfWriter::tables`]); `items` emits its entities.
    fn part_block(&mut self, o: &mut Out, name: &str, record: usize, items: &mut BlockItems<'_>) {
        let owner = self.block_records.get(record).copied().unwrap_or(0);
        let begin = self.handle();
        self.block_begin(o, name, owner, begin);
        items(&mut |it| self.entity_owned(o, &it, owner));
        let end = self.handle();
        self.block_end(o, owner, end);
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
}

#[cfg(test)]
mod tests {
    #[test]
    fn percent_codes_in_text_are_written_as_plain_percent_signs() {
        assert_eq!(super::dxf_text("roof 50%"), "roof 50%");
        assert_eq!(super::dxf_text("a %%c b"), "a %%%%%%c b");
        assert_eq!(super::dxf_text("%%ü"), "%%%%%%\\U+00FC");
    }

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
    fn part_block_names_are_valid_and_unique() {
        let names = part_block_names(
            ["P-1", "p-1", "A B/1", "", "ID_X", "S-3a"],
            &["ID_X".to_string()],
        );
        assert_eq!(names, ["P-1", "p-1_2", "A_B_1", "PART", "ID_X_2", "S-3a"]);
    }

    #[test]
    fn kerf_path_runs_half_a_kerf_outside_and_starts_at_the_lead_in() {
        // A clockwise square: outward is found from the winding, not assumed.
        let square = [
            Vec2::new(0.0, 0.0),
            Vec2::new(0.0, 100.0),
            Vec2::new(200.0, 100.0),
            Vec2::new(200.0, 0.0),
        ];
        let (path, lead) = kerf_path(&square, 2.0, 5.0).unwrap();
        let (lo, hi) = bounds(&path).unwrap();
        assert!((lo - Vec2::new(-1.0, -1.0)).norm() < 1e-12);
        assert!((hi - Vec2::new(201.0, 101.0)).norm() < 1e-12);
        // Starts at the middle of a longest edge, the lead-in 5 beyond it.
        assert_eq!(path[0], lead[1]);
        assert!((lead[0] - lead[1]).norm() - 5.0 < 1e-12);
        assert!(lead[0].x == 100.0 && (lead[0].y == 106.0 || lead[0].y == -6.0));
        // Each corner: the two tangent points and the mitre between them, never nearer the
        // square than the half kerf.
        assert_eq!(path.len(), 13);
        for p in &path {
            let inside = Vec2::new(p.x.clamp(0.0, 200.0), p.y.clamp(0.0, 100.0));
            assert!((p - inside).norm() >= 1.0 - 1e-12, "{p:?}");
        }
        assert!(kerf_path(&square[..2], 2.0, 5.0).is_none());
    }

    #[test]
    fn sheet_titles_say_one_part_and_many_parts() {
        let t = SheetTitle::default();
        assert!(t.lines(1, 2, 6000.0, 3210.0, 1, 0.5)[1].contains(" 1 PART "));
        assert!(t.lines(2, 2, 6000.0, 3210.0, 3, 0.5)[1].contains(" 3 PARTS "));
        assert!(t.lines(2, 2, 6000.0, 3210.0, 3, 0.5)[0].contains("REV A  PANELS  SHEET 2 OF 2"));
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

    /// The dry run's handle count ([`DxfWriter::count`]) is what writing the entity takes,
    /// for every kind of entity in both versions: `$HANDSEED` stays above every handle.
    #[test]
    fn handle_count_matches_the_entities_written() {
        let pts = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 1.0),
        ];
        let items = [
            Item::poly("CUT", pts.clone(), true),
            Item::Poly {
                layer: "SHEET",
                points: Cow::Owned(pts),
                closed: false,
                linetype: Some("DASHED"),
            },
            Item::text("LABEL", Vec2::new(1.0, 2.0), 5.0, "P-1".into()),
            Item::Centred {
                layer: "LABEL",
                at: Vec2::zeros(),
                height: 3.0,
                text: Cow::Borrowed("A"),
            },
            Item::Insert {
                token: "P-1-",
                at: Vec2::zeros(),
                height: 5.0,
                rotation: 30.0,
            },
            Item::Part {
                name: "P-1",
                at: Vec2::zeros(),
                rotation: 12.5,
                extent: (Vec2::zeros(), Vec2::zeros()),
            },
        ];
        for version in [DxfVersion::R2000, DxfVersion::R12] {
            let options = DxfOptions {
                version,
                ..Default::default()
            };
            for it in &items {
                let (mut a, mut b) = (DxfWriter::new(&options), DxfWriter::new(&options));
                let mut sink = Vec::new();
                let mut o = Out::new(&mut sink);
                a.entity(&mut o, it);
                b.count(it);
                assert_eq!(a.next, b.next, "{} in {version:?}", it.describe());
            }
        }
    }

    #[test]
    fn numbers_are_stable() {
        // As rounding the value scaled to 1e-4 with `round` would write it.
        let reference = |v: Real| {
            let s = (v * DECIMALS as Real).round() / DECIMALS as Real;
            if s == 0.0 {
                "0.0".to_string()
            } else {
                format!("{s:?}")
            }
        };
        for v in [
            0.00005,
            -0.00005,
            0.00015,
            2.5e-5,
            1234.56785,
            -1234.56785,
            0.49999,
            1e11,
            -7.25,
        ] {
            let (a, b) = (num(v), reference(v));
            assert!(
                a == b || a.parse::<Real>().ok() == b.parse::<Real>().ok(),
                "{v}: {a} vs {b}"
            );
        }
        assert_eq!(num(-0.0000001), "0.0");
        assert_eq!(num(1000.0), "1000.0");
        assert_eq!(num(1.25), "1.25");
    }
}
