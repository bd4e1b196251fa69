//! PNG previews: the model coloured by a quality figure, and the nested stock sheets.
//!
//! Functions return PNG bytes so the caller can write them atomically. The same input always
//! gives the same bytes. tiny-skia has no text, so labels use a small single-stroke font.

use crate::math::{Real, Vec2, Vec3};
use crate::mesh::PolyMesh;
use tiny_skia::{
    Color, FillRule, LineCap, LineJoin, Paint, PathBuilder, Pixmap, Rect, Stroke, Transform,
};

/// Largest image side accepted; keeps a bad size from allocating gigabytes.
pub const MAX_SIDE: u32 = 8192;

/// Errors of the PNG exporter.
#[derive(Debug, thiserror::Error)]
pub enum PngError {
    /// The requested image size is zero or too large.
    #[error("image size {width}×{height} is not allowed (each side 1..={max})", max = MAX_SIDE)]
    InvalidSize {
        /// Requested width in pixels.
        width: u32,
        /// Requested height in pixels.
        height: u32,
    },
    /// The PNG encoder failed.
    #[error("PNG encoding failed: {0}")]
    Encode(String),
}

/// How face values map to colours.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ColorScale {
    /// Logarithmic between two positive bounds; for figures spanning decades, like planarity.
    Log {
        /// Value at the bottom of the colour bar.
        min: Real,
        /// Value at the top of the colour bar.
        max: Real,
    },
    /// Linear between two bounds.
    Linear {
        /// Value at the bottom of the colour bar.
        min: Real,
        /// Value at the top of the colour bar.
        max: Real,
    },
}

impl ColorScale {
    /// Fixed decades 1e-8…1e-2 so planarity previews of different runs and of the initial and
    /// final mesh compare at a glance.
    pub const PLANARITY: ColorScale = ColorScale::Log {
        min: 1e-8,
        max: 1e-2,
    };

    /// Position of `v` on the bar in 0..=1 (clamped); `None` for NaN, which is drawn grey.
    pub fn position(&self, v: Real) -> Option<Real> {
        if v.is_nan() {
            return None;
        }
        let t = match *self {
            ColorScale::Log { min, max } => {
                let (lo, hi) = log_bounds(min, max);
                if v <= 0.0 {
                    0.0
                } else {
                    (v.log10() - lo) / (hi - lo)
                }
            }
            ColorScale::Linear { min, max } => {
                let (lo, hi) = linear_bounds(min, max);
                (v - lo) / (hi - lo)
            }
        };
        Some(if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) })
    }

    /// Tick values and positions (0..=1) for the colour bar.
    fn ticks(&self) -> Vec<(Real, Real)> {
        match *self {
            ColorScale::Log { min, max } => {
                let (lo, hi) = log_bounds(min, max);
                let first = lo.ceil() as i32;
                let last = hi.floor() as i32;
                let count = (last - first + 1).max(1);
                let step = (count + 7) / 8; // at most about 8 labels
                (first..=last)
                    .step_by(step.max(1) as usize)
                    .map(|e| (10f64.powi(e), (e as Real - lo) / (hi - lo)))
                    .collect()
            }
            ColorScale::Linear { min, max } => {
                let (lo, hi) = linear_bounds(min, max);
                (0..=4)
                    .map(|k| (lo + (hi - lo) * k as Real / 4.0, k as Real / 4.0))
                    .collect()
            }
        }
    }
}

/// Log10 bounds, repaired so they are finite and span at least one decade.
fn log_bounds(min: Real, max: Real) -> (Real, Real) {
    let lo = if min > 0.0 && min.is_finite() {
        min.log10()
    } else {
        -8.0
    };
    let hi = if max > 0.0 && max.is_finite() {
        max.log10()
    } else {
        lo + 6.0
    };
    if hi > lo { (lo, hi) } else { (lo, lo + 1.0) }
}

/// Linear bounds, repaired so they are finite and not equal.
fn linear_bounds(min: Real, max: Real) -> (Real, Real) {
    let lo = if min.is_finite() { min } else { 0.0 };
    let hi = if max.is_finite() { max } else { lo + 1.0 };
    if hi > lo { (lo, hi) } else { (lo, lo + 1.0) }
}

/// Colour for values that are NaN or missing.
pub const NO_VALUE_RGB: [u8; 3] = [160, 160, 160];

/// Viridis sampled at nine points: perceptually even and readable in greyscale and by most
/// colour-blind readers.
const VIRIDIS: [[u8; 3]; 9] = [
    [0x44, 0x01, 0x54],
    [0x47, 0x2d, 0x7b],
    [0x3b, 0x52, 0x8b],
    [0x2c, 0x72, 0x8e],
    [0x21, 0x91, 0x8c],
    [0x28, 0xae, 0x80],
    [0x5e, 0xc9, 0x62],
    [0xad, 0xdc, 0x30],
    [0xfd, 0xe7, 0x25],
];

/// Colormap colour at `t` in 0..=1 (clamped); NaN gives [`NO_VALUE_RGB`].
pub fn colormap(t: Real) -> [u8; 3] {
    if t.is_nan() {
        return NO_VALUE_RGB;
    }
    let x = t.clamp(0.0, 1.0) * (VIRIDIS.len() - 1) as Real;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - i as Real;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |k: usize| (a[k] as Real + (b[k] as Real - a[k] as Real) * f).round() as u8;
    [mix(0), mix(1), mix(2)]
}

/// Colour of one face value under `scale`.
pub fn value_color(scale: &ColorScale, v: Real) -> [u8; 3] {
    scale.position(v).map_or(NO_VALUE_RGB, colormap)
}

/// Options of [`mesh_preview`].
#[derive(Debug, Clone, PartialEq)]
pub struct MeshPreviewOptions {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Title drawn top left (upper case letters, digits and `-+.:=/%()_` are drawn).
    pub title: String,
    /// Camera azimuth in degrees, counter-clockwise from +x (the camera sits on that side).
    pub azimuth_deg: Real,
    /// Camera elevation above the horizon in degrees.
    pub elevation_deg: Real,
    /// Segments of the design surface's outline, drawn over the mesh so that area the
    /// mesh leaves uncovered shows.
    pub outline: Vec<[Vec3; 2]>,
}

impl Default for MeshPreviewOptions {
    fn default() -> Self {
        MeshPreviewOptions {
            width: 1200,
            height: 800,
            title: String::new(),
            azimuth_deg: -60.0,
            elevation_deg: 35.0,
            outline: Vec::new(),
        }
    }
}

/// Colour of the design outline on mesh previews: magenta, apart from every colour scale.
const OUTLINE: [u8; 3] = [200, 0, 160];

/// Width of the colour-bar column at the right of a mesh preview.
const BAR_COLUMN: f32 = 170.0;
/// Blank border around drawings.
const MARGIN: f32 = 24.0;
/// Height reserved for the title.
const TITLE_BAND: f32 = 44.0;

/// The mesh in a fixed oblique view (z up, seen from above at an angle), faces coloured by
/// `face_values` under `scale`, with a colour bar. Faces without a finite value are grey;
/// faces with bad indices or non-finite vertices are skipped.
pub fn mesh_preview(
    mesh: &PolyMesh,
    face_values: &[Real],
    scale: ColorScale,
    options: &MeshPreviewOptions,
) -> Result<Vec<u8>, PngError> {
    let (w, h) = (options.width, options.height);
    let mut pixmap = new_pixmap(w, h)?;
    let (az, el) = (
        options.azimuth_deg.to_radians(),
        options.elevation_deg.to_radians(),
    );
    let view = Vec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin());
    let right = Vec3::new(-az.sin(), az.cos(), 0.0);
    let up = view.cross(&right);

    // Project every face that can be drawn: screen polygon (y up), depth toward the camera.
    // The polygons' points are kept in one buffer (`Projected`), not a vector per face.
    let mut polys: Vec<Projected> = Vec::with_capacity(mesh.faces.len());
    let mut points: Vec<[Real; 2]> = Vec::new();
    for (fi, face) in mesh.faces.iter().enumerate() {
        if face.len() < 3 {
            continue;
        }
        let start = points.len();
        let mut depth = 0.0;
        let mut ok = true;
        for &vi in face {
            match mesh.vertices.get(vi) {
                Some(p) if p.iter().all(|c| c.is_finite()) => {
                    points.push([p.dot(&right), p.dot(&up)]);
                    depth += p.dot(&view);
                }
                _ => ok = false,
            }
        }
        if ok {
            polys.push(Projected {
                depth: depth / face.len() as Real,
                face: fi,
                start,
                end: points.len(),
            });
        } else {
            points.truncate(start);
        }
    }
    // Painter's algorithm: farthest first; ties broken by face index for stable output.
    polys.sort_unstable_by(|a, b| a.depth.total_cmp(&b.depth).then(a.face.cmp(&b.face)));

    let title_band = if options.title.is_empty() {
        0.0
    } else {
        TITLE_BAND
    };
    let area = Rect::from_ltrb(
        MARGIN,
        MARGIN + title_band,
        (w as f32 - BAR_COLUMN - MARGIN).max(MARGIN + 1.0),
        (h as f32 - MARGIN).max(MARGIN + title_band + 1.0),
    );
    let outline: Vec<[Real; 2]> = options
        .outline
        .iter()
        .flatten()
        .filter(|p| p.iter().all(|c| c.is_finite()))
        .map(|p| [p.dot(&right), p.dot(&up)])
        .collect();
    let fit = Fit::of(points.iter().chain(outline.iter()));
    if let (Some(area), Some(fit)) = (area, fit) {
        let fit = fit.into_rect(area);
        // Edges would blacken dense meshes: thin them out with the on-screen face size.
        let mean_side = fit.scale * mean_projected_edge(&polys, &points);
        let edge_alpha = ((mean_side - 3.0) / 9.0).clamp(0.0, 1.0);
        let edge_width = (mean_side / 30.0).clamp(0.5, 1.2) as f32;
        let mut fill = Paint {
            anti_alias: true,
            ..Paint::default()
        };
        let mut edge = Paint {
            anti_alias: true,
            ..Paint::default()
        };
        let [er, eg, eb] = MESH_EDGE;
        edge.set_color_rgba8(er, eg, eb, (Real::from(EDGE_ALPHA) * edge_alpha) as u8);
        let stroke = Stroke {
            width: edge_width,
            line_join: LineJoin::Round,
            ..Stroke::default()
        };
        let seam = Stroke {
            width: 0.8,
            line_join: LineJoin::Round,
            ..Stroke::default()
        };
        let mut screen = Vec::new();
        for poly in &polys {
            let pts = &points[poly.start..poly.end];
            let v = face_values.get(poly.face).copied().unwrap_or(Real::NAN);
            let [r, g, b] = value_color(&scale, v);
            screen.clear();
            screen.extend(pts.iter().map(|p| fit.map(p)));
            // Faces a few pixels across are filled pixel by pixel: anti-aliasing would not
            // show, and a path per face made large meshes the slowest output.
            let (mut lo, mut hi) = ((f32::MAX, f32::MAX), (f32::MIN, f32::MIN));
            for &(x, y) in &screen {
                lo = (lo.0.min(x), lo.1.min(y));
                hi = (hi.0.max(x), hi.1.max(y));
            }
            if hi.0 - lo.0 < SMALL_FACE_PX && hi.1 - lo.1 < SMALL_FACE_PX {
                fill_small_polygon(&mut pixmap, &screen, [r, g, b]);
                // Their edges as hairlines, in painter's order like the faces.
                if edge_alpha > 0.0 {
                    for k in 0..screen.len() {
                        let (a, b) = (screen[k], screen[(k + 1) % screen.len()]);
                        let opacity = (Real::from(EDGE_ALPHA) / 255.0 * edge_alpha) as f32;
                        hairline(&mut pixmap, a, b, MESH_EDGE, opacity);
                    }
                }
                continue;
            }
            let mut pb = PathBuilder::new();
            for (k, &(x, y)) in screen.iter().enumerate() {
                if k == 0 {
                    pb.move_to(x, y)
                } else {
                    pb.line_to(x, y)
                }
            }
            pb.close();
            let Some(path) = pb.finish() else { continue };
            fill.set_color_rgba8(r, g, b, 255);
            pixmap.fill_path(&path, &fill, FillRule::Winding, Transform::identity(), None);
            // Anti-aliased neighbours leave hairline seams; a thin stroke in the face's own
            // colour closes them.
            pixmap.stroke_path(&path, &fill, &seam, Transform::identity(), None);
            if edge_alpha > 0.0 {
                pixmap.stroke_path(&path, &edge, &stroke, Transform::identity(), None);
            }
        }
        let mut pb = PathBuilder::new();
        for seg in outline.chunks_exact(2) {
            let (a, b) = (fit.map(&seg[0]), fit.map(&seg[1]));
            pb.move_to(a.0, a.1);
            pb.line_to(b.0, b.1);
        }
        if let Some(path) = pb.finish() {
            let mut paint = Paint {
                anti_alias: true,
                ..Paint::default()
            };
            paint.set_color_rgba8(OUTLINE[0], OUTLINE[1], OUTLINE[2], 255);
            let line = Stroke {
                width: 1.6,
                line_cap: tiny_skia::LineCap::Round,
                ..Stroke::default()
            };
            pixmap.stroke_path(&path, &paint, &line, Transform::identity(), None);
        }
    }
    if !options.title.is_empty() {
        let room = w as f32 - BAR_COLUMN - 2.0 * MARGIN;
        draw_text(
            &mut pixmap,
            &options.title,
            MARGIN,
            MARGIN,
            title_size(&options.title, room),
            DARK,
        );
    }
    // The "no value" swatch only when some face has none.
    let missing = (0..mesh.faces.len()).any(|f| face_values.get(f).is_none_or(|v| v.is_nan()));
    draw_color_bar(&mut pixmap, &scale, missing);
    encode(&pixmap)
}

/// A face of a mesh preview on screen: its depth toward the camera, its index, and its
/// points `start..end` in the shared point buffer.
struct Projected {
    depth: Real,
    face: usize,
    start: usize,
    end: usize,
}

/// Mean length of projected face edges in model units.
fn mean_projected_edge(polys: &[Projected], points: &[[Real; 2]]) -> Real {
    let (mut sum, mut n) = (0.0, 0usize);
    for poly in polys {
        let pts = &points[poly.start..poly.end];
        for k in 0..pts.len() {
            let (a, b) = (pts[k], pts[(k + 1) % pts.len()]);
            sum += ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            n += 1;
        }
    }
    if n == 0 { 0.0 } else { sum / n as Real }
}

/// Colour bar in the right column, with tick labels.
fn draw_color_bar(pixmap: &mut Pixmap, scale: &ColorScale, missing: bool) {
    let (w, h) = (pixmap.width() as f32, pixmap.height() as f32);
    let x0 = w - BAR_COLUMN + 30.0;
    let bar_w = 26.0;
    let top = MARGIN + 30.0;
    let bottom = (h - MARGIN - 60.0).max(top + 10.0);
    // One pixel row per band, without anti-aliasing, so the bar has no seams.
    let mut paint = Paint {
        anti_alias: false,
        ..Paint::default()
    };
    let (row0, row1) = (top.floor() as i32, bottom.ceil() as i32);
    for row in row0..row1 {
        let t = (bottom - (row as f32 + 0.5)) / (bottom - top);
        let [r, g, b] = colormap(t as Real);
        paint.set_color_rgba8(r, g, b, 255);
        if let Some(rect) = Rect::from_xywh(x0, row as f32, bar_w, 1.0) {
            pixmap.fill_rect(rect, &paint, Transform::identity(), None);
        }
    }
    stroke_polyline(
        pixmap,
        &[
            (x0, top),
            (x0 + bar_w, top),
            (x0 + bar_w, bottom),
            (x0, bottom),
        ],
        true,
        1.0,
        DARK,
    );
    for (value, t) in scale.ticks() {
        let y = bottom - (bottom - top) * t as f32;
        stroke_polyline(
            pixmap,
            &[(x0 + bar_w, y), (x0 + bar_w + 6.0, y)],
            false,
            1.0,
            DARK,
        );
        draw_text(
            pixmap,
            &tick_label(value, scale),
            x0 + bar_w + 10.0,
            y - 6.0,
            12.0,
            DARK,
        );
    }
    // Swatch for faces without a value.
    let sy = bottom + 24.0;
    if missing && sy + 14.0 < h {
        let [r, g, b] = NO_VALUE_RGB;
        paint.set_color_rgba8(r, g, b, 255);
        if let Some(rect) = Rect::from_xywh(x0, sy, bar_w, 14.0) {
            pixmap.fill_rect(rect, &paint, Transform::identity(), None);
        }
        draw_text(pixmap, "NAN", x0 + bar_w + 10.0, sy + 1.0, 12.0, DARK);
    }
}

/// Short label for a colour-bar tick: `1E-5` on log scales, at most 3 significant digits else.
fn tick_label(v: Real, scale: &ColorScale) -> String {
    match scale {
        ColorScale::Log { .. } => format!("1E{}", v.log10().round() as i32),
        ColorScale::Linear { .. } => {
            let a = v.abs();
            if a == 0.0 {
                "0".into()
            } else if !(1e-3..1e5).contains(&a) {
                format!("{v:.1E}")
            } else {
                let decimals = (2 - a.log10().floor() as i32).clamp(0, 4) as usize;
                let s = format!("{v:.decimals$}");
                if s.contains('.') {
                    s.trim_end_matches('0').trim_end_matches('.').to_string()
                } else {
                    s
                }
            }
        }
    }
}

/// Options of [`sheet_preview`].
#[derive(Debug, Clone, PartialEq)]
pub struct SheetPreviewOptions {
    /// Image width in pixels; the height follows the sheet's aspect ratio.
    pub width: u32,
    /// Title drawn above the sheet.
    pub title: String,
}

impl Default for SheetPreviewOptions {
    fn default() -> Self {
        SheetPreviewOptions {
            width: 1600,
            title: String::new(),
        }
    }
}

/// A stock sheet of `width` × `height` (origin bottom left, y up) with part outlines in sheet
/// coordinates, filled light and labelled at their centres when the label fits.
pub fn sheet_preview(
    width: Real,
    height: Real,
    parts: &[Vec<Vec2>],
    labels: &[&str],
    options: &SheetPreviewOptions,
) -> Result<Vec<u8>, PngError> {
    let img_w = options.width;
    let (sw, sh) = if width.is_finite() && height.is_finite() && width > 0.0 && height > 0.0 {
        (width, height)
    } else {
        (1.0, 1.0)
    };
    let title_band = if options.title.is_empty() {
        0.0
    } else {
        TITLE_BAND
    };
    let inner_w = (img_w as Real - 2.0 * MARGIN as Real).max(1.0);
    let img_h_real = inner_w * sh / sw + 2.0 * MARGIN as Real + title_band as Real;
    let img_h = img_h_real.clamp(1.0, MAX_SIDE as Real).round() as u32;
    let mut pixmap = new_pixmap(img_w, img_h)?;
    let area = Rect::from_ltrb(
        MARGIN,
        MARGIN + title_band,
        (img_w as f32 - MARGIN).max(MARGIN + 1.0),
        (img_h as f32 - MARGIN).max(MARGIN + title_band + 1.0),
    );
    let Some(area) = area else {
        return encode(&pixmap);
    };
    let Some(fit) = Fit::of([[0.0, 0.0], [sw, sh]].iter()).map(|f| f.into_rect(area)) else {
        return encode(&pixmap);
    };

    let sheet = [(0.0, 0.0), (sw, 0.0), (sw, sh), (0.0, sh)].map(|(x, y)| fit.map(&[x, y]));
    fill_polygon(&mut pixmap, &sheet, [246, 246, 242]);
    stroke_polyline(&mut pixmap, &sheet, true, 2.0, DARK);

    // Every part in one path: the parts do not overlap, and one path per part made sheets
    // with thousands of parts slow.
    let screen: Vec<Vec<(f32, f32)>> = parts
        .iter()
        .map(|part| {
            part.iter()
                .filter(|p| p.x.is_finite() && p.y.is_finite())
                .map(|p| fit.map(&[p.x, p.y]))
                .collect()
        })
        .collect();
    let (mut side_sum, mut sides) = (0.0, 0usize);
    for pts in screen.iter().filter(|p| p.len() >= 3) {
        // Filled pixel by pixel (the outline stroke covers the edges).
        fill_small_polygon(&mut pixmap, pts, [200, 222, 240]);
        for k in 1..pts.len() {
            let ((x, y), (px, py)) = (pts[k], pts[k - 1]);
            side_sum += (x - px).hypot(y - py);
            sides += 1;
        }
    }
    // Parts a few pixels across get anti-aliased hairlines, drawn straight into the pixels
    // (through a path, thousands of parts per sheet were most of the sheet previews' time).
    let small = side_sum < SMALL_PART_PX * sides as f32;
    if small {
        for pts in screen.iter().filter(|p| p.len() >= 3) {
            for k in 0..pts.len() {
                hairline(
                    &mut pixmap,
                    pts[k],
                    pts[(k + 1) % pts.len()],
                    PART_EDGE,
                    1.0,
                );
            }
        }
    } else if let Some(path) = {
        let mut pb = PathBuilder::new();
        for pts in screen.iter().filter(|p| p.len() >= 3) {
            pb.move_to(pts[0].0, pts[0].1);
            for &(x, y) in &pts[1..] {
                pb.line_to(x, y);
            }
            pb.close();
        }
        pb.finish()
    } {
        let mut paint = Paint {
            anti_alias: true,
            ..Paint::default()
        };
        let [r, g, b] = PART_EDGE;
        paint.set_color_rgba8(r, g, b, 255);
        let stroke = Stroke {
            width: 1.2,
            line_cap: LineCap::Round,
            line_join: LineJoin::Round,
            ..Stroke::default()
        };
        pixmap.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
    }
    let mut labels_drawn = TextBatch::default();
    for (i, pts) in screen.iter().enumerate() {
        if pts.len() < 3 {
            continue;
        }
        let Some(&label) = labels.get(i).filter(|l| !l.is_empty()) else {
            continue;
        };
        // Label at the vertex mean, sized to the part's box and shrunk until it lies inside
        // the part itself (nested triangles reach into each other's boxes).
        let (mut lo, mut hi) = ((f32::MAX, f32::MAX), (f32::MIN, f32::MIN));
        for &(x, y) in pts.iter() {
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        }
        let (bw, bh) = (hi.0 - lo.0, hi.1 - lo.1);
        if 0.3 * bh < 7.0 {
            // Too low for the smallest label (see `size` below), whatever its width.
            continue;
        }
        let unit_w = text_width(label, 1.0);
        let mut size = (0.3 * bh).min(0.8 * bw / unit_w.max(1e-3)).min(28.0);
        if size < 7.0 {
            // Too small to be read, whatever its place.
            continue;
        }
        let n = pts.len() as f32;
        let (cx, cy) = (
            pts.iter().map(|p| p.0).sum::<f32>() / n,
            pts.iter().map(|p| p.1).sum::<f32>() / n,
        );
        let poly: Vec<crate::math::Vec2> = pts
            .iter()
            .map(|p| crate::math::Vec2::new(p.0 as Real, p.1 as Real))
            .collect();
        let inside = |size: f32| {
            let tw = text_width(label, size);
            [(-0.5, -0.5), (0.5, -0.5), (-0.5, 0.5), (0.5, 0.5)]
                .iter()
                .all(|&(fx, fy)| {
                    let p =
                        crate::math::Vec2::new((cx + fx * tw) as Real, (cy + fy * size) as Real);
                    crate::fabricate::geometry::point_in_polygon(&p, &poly)
                })
        };
        while size >= 7.0 && !inside(size) {
            size *= 0.85;
        }
        if size >= 7.0 {
            let tw = text_width(label, size);
            labels_drawn.add(label, cx - tw / 2.0, cy - size / 2.0, size);
        }
    }
    labels_drawn.draw(&mut pixmap, [20, 40, 80]);
    if !options.title.is_empty() {
        let room = img_w as f32 - 2.0 * MARGIN;
        draw_text(
            &mut pixmap,
            &options.title,
            MARGIN,
            MARGIN,
            title_size(&options.title, room),
            DARK,
        );
    }
    encode(&pixmap)
}

/// Draws a plain drawing (the installation plan): lines as hairlines, texts with the
/// single-stroke font (centred texts on their point), fitted into an image `width` pixels wide.
pub fn drawing_preview(
    shapes: &[crate::export::dxf::Shape],
    width: u32,
) -> Result<Vec<u8>, PngError> {
    use crate::export::dxf::Shape;
    let pts: Vec<[Real; 2]> = shapes
        .iter()
        .flat_map(|s| match s {
            Shape::Line { points, .. } | Shape::Patterned { points, .. } => {
                points.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>()
            }
            Shape::Insert { extent, .. } => {
                vec![[extent.0.x, extent.0.y], [extent.1.x, extent.1.y]]
            }
            Shape::Text {
                at, height, text, ..
            }
            | Shape::Turned {
                at, height, text, ..
            } => {
                // This preview's letters (wider than the DXF's stroke font), so titles fit.
                let w = Real::from(text_width(text, *height as f32));
                vec![[at.x, at.y], [at.x + w, at.y + height]]
            }
            Shape::Centred { at, .. } => vec![[at.x, at.y]],
        })
        .filter(|p| p[0].is_finite() && p[1].is_finite())
        .collect();
    let Some(fit) = Fit::of(pts.iter()) else {
        return encode(&new_pixmap(width.max(1), 1)?);
    };
    let inner = (width as Real - 2.0 * MARGIN as Real).max(1.0);
    let aspect = (fit.hi[1] - fit.lo[1]) / (fit.hi[0] - fit.lo[0]).max(Real::EPSILON);
    let height = (inner * aspect + 2.0 * MARGIN as Real).clamp(1.0, MAX_SIDE as Real) as u32;
    let mut pixmap = new_pixmap(width, height)?;
    let Some(area) = Rect::from_ltrb(
        MARGIN,
        MARGIN,
        (width as f32 - MARGIN).max(MARGIN + 1.0),
        (height as f32 - MARGIN).max(MARGIN + 1.0),
    ) else {
        return encode(&pixmap);
    };
    let fit = fit.into_rect(area);
    let mut lines: [PathBuilder; 2] = [PathBuilder::new(), PathBuilder::new()];
    for s in shapes {
        if let Shape::Line {
            layer,
            points,
            closed,
        }
        | Shape::Patterned {
            layer,
            points,
            closed,
            ..
        } = s
        {
            let pb = &mut lines[usize::from(*layer != "OUTLINE")];
            for (k, p) in points.iter().enumerate() {
                let (x, y) = fit.map(&[p.x, p.y]);
                if k == 0 {
                    pb.move_to(x, y)
                } else {
                    pb.line_to(x, y)
                }
            }
            if *closed {
                pb.close();
            }
        }
    }
    for (pb, rgb) in lines.into_iter().zip([[150, 150, 160], DARK]) {
        if let Some(path) = pb.finish() {
            let mut paint = Paint {
                anti_alias: true,
                ..Paint::default()
            };
            paint.set_color_rgba8(rgb[0], rgb[1], rgb[2], 255);
            let stroke = Stroke {
                width: 0.0,
                ..Stroke::default()
            };
            pixmap.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
        }
    }
    // Centred labels (part IDs) that would overlap one already drawn are left out, the
    // largest first, so that small boundary parts do not blot out their neighbours.
    let hidden = overlapping_labels(shapes, &fit);
    for (k, s) in shapes.iter().enumerate() {
        if hidden.get(k).copied().unwrap_or(false) {
            continue;
        }
        let (at, height, text, centred, rgb) = match s {
            Shape::Text {
                at, height, text, ..
            }
            | Shape::Turned {
                at, height, text, ..
            } => (at, height, text, false, DARK),
            Shape::Centred {
                at, height, text, ..
            } => (at, height, text, true, [20, 60, 160]),
            Shape::Line { .. } | Shape::Patterned { .. } | Shape::Insert { .. } => continue,
        };
        let size = (height * fit.scale) as f32;
        if size < 5.0 {
            continue;
        }
        let (x, y) = fit.map(&[at.x, at.y]);
        let (x, y) = if centred {
            (x - 0.5 * text_width(text, size), y - 0.5 * size)
        } else {
            (x, y - size)
        };
        draw_text(&mut pixmap, text, x, y, size, rgb);
    }
    encode(&pixmap)
}

/// Which shapes of a drawing preview are centred labels left out because their box (in
/// pixels, with a pixel of space) would overlap that of a label drawn before them; labels are
/// taken largest first, then in drawing order. Labels too small to draw are not counted.
fn overlapping_labels(shapes: &[crate::export::dxf::Shape], fit: &Fit) -> Vec<bool> {
    use crate::export::dxf::Shape;
    let mut labels: Vec<(usize, [f32; 4])> = shapes
        .iter()
        .enumerate()
        .filter_map(|(k, s)| match s {
            Shape::Centred {
                at, height, text, ..
            } => {
                let size = (height * fit.scale) as f32;
                let (x, y) = fit.map(&[at.x, at.y]);
                let w = text_width(text, size);
                (size >= 5.0 && x.is_finite() && y.is_finite()).then_some({
                    (
                        k,
                        [
                            x - 0.5 * w - 1.0,
                            y - 0.5 * size - 1.0,
                            x + 0.5 * w + 1.0,
                            y + 0.5 * size + 1.0,
                        ],
                    )
                })
            }
            _ => None,
        })
        .collect();
    labels.sort_by(|a, b| {
        let h = |r: &[f32; 4]| r[3] - r[1];
        h(&b.1).total_cmp(&h(&a.1)).then(a.0.cmp(&b.0))
    });
    // A grid of buckets as large as the largest label: a box meets only boxes in the 3 × 3
    // buckets around its corner.
    let cell = labels
        .iter()
        .map(|(_, r)| (r[2] - r[0]).max(r[3] - r[1]))
        .fold(1.0f32, f32::max);
    let key = |x: f32, y: f32| ((x / cell).floor() as i64, (y / cell).floor() as i64);
    let mut grid: std::collections::HashMap<(i64, i64), Vec<[f32; 4]>> =
        std::collections::HashMap::new();
    let mut hidden = vec![false; shapes.len()];
    for (k, r) in labels {
        let (cx, cy) = key(r[0], r[1]);
        let meets = (cx - 1..=cx + 1).any(|i| {
            (cy - 1..=cy + 1).any(|j| {
                grid.get(&(i, j)).is_some_and(|boxes| {
                    boxes
                        .iter()
                        .any(|b| r[0] < b[2] && b[0] < r[2] && r[1] < b[3] && b[1] < r[3])
                })
            })
        });
        if meets {
            hidden[k] = true;
        } else {
            grid.entry((cx, cy)).or_default().push(r);
        }
    }
    hidden
}

/// Uniform scale and offset that fits model points (y up) into a pixel rectangle (y down).
#[derive(Debug, Clone, Copy)]
struct Fit {
    lo: [Real; 2],
    hi: [Real; 2],
    scale: Real,
    offset: [Real; 2],
}

impl Fit {
    /// Bounds of the points; `None` when there are none.
    fn of<'a>(pts: impl Iterator<Item = &'a [Real; 2]>) -> Option<Fit> {
        let mut lo = [Real::INFINITY; 2];
        let mut hi = [Real::NEG_INFINITY; 2];
        for p in pts {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (lo[0] <= hi[0] && lo[1] <= hi[1]).then_some(Fit {
            lo,
            hi,
            scale: 1.0,
            offset: [0.0; 2],
        })
    }

    /// Centres the bounds in `r` at the largest uniform scale.
    fn into_rect(mut self, r: Rect) -> Fit {
        let (ew, eh) = (self.hi[0] - self.lo[0], self.hi[1] - self.lo[1]);
        let sx = if ew > 0.0 {
            r.width() as Real / ew
        } else {
            Real::INFINITY
        };
        let sy = if eh > 0.0 {
            r.height() as Real / eh
        } else {
            Real::INFINITY
        };
        let s = sx.min(sy);
        self.scale = if s.is_finite() { s } else { 1.0 };
        let (cx, cy) = (
            (self.lo[0] + self.hi[0]) / 2.0,
            (self.lo[1] + self.hi[1]) / 2.0,
        );
        let (rx, ry) = (
            (r.left() + r.right()) as Real / 2.0,
            (r.top() + r.bottom()) as Real / 2.0,
        );
        self.offset = [rx - cx * self.scale, ry + cy * self.scale];
        self
    }

    fn map(&self, p: &[Real; 2]) -> (f32, f32) {
        (
            (self.offset[0] + p[0] * self.scale) as f32,
            (self.offset[1] - p[1] * self.scale) as f32,
        )
    }
}

/// Text and outline colour.
const DARK: [u8; 3] = [34, 34, 44];

pub(crate) fn new_pixmap(width: u32, height: u32) -> Result<Pixmap, PngError> {
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(PngError::InvalidSize { width, height });
    }
    let mut p = Pixmap::new(width, height).ok_or(PngError::InvalidSize { width, height })?;
    p.fill(Color::WHITE);
    Ok(p)
}

/// Encodes as opaque 8-bit RGB with the PNG encoder's fast mode: previews are drawn on an
/// opaque background, and the default compression made encoding most of a run's output time.
pub(crate) fn encode(pixmap: &Pixmap) -> Result<Vec<u8>, PngError> {
    let pixels = pixmap.pixels();
    let mut rgb = vec![0u8; pixels.len() * 3];
    for (out, p) in rgb.chunks_exact_mut(3).zip(pixels) {
        // Opaque pixels (all of a preview's, drawn on white) need no demultiplying.
        if p.alpha() == 255 {
            out.copy_from_slice(&[p.red(), p.green(), p.blue()]);
        } else {
            let c = p.demultiply();
            out.copy_from_slice(&[c.red(), c.green(), c.blue()]);
        }
    }
    let mut out = Vec::new();
    {
        let mut encoder = png::Encoder::new(&mut out, pixmap.width(), pixmap.height());
        encoder.set_color(png::ColorType::Rgb);
        encoder.set_depth(png::BitDepth::Eight);
        encoder.set_compression(png::Compression::Fast);
        let mut writer = encoder
            .write_header()
            .map_err(|e| PngError::Encode(e.to_string()))?;
        writer
            .write_image_data(&rgb)
            .map_err(|e| PngError::Encode(e.to_string()))?;
    }
    Ok(out)
}

/// Outline colour of the parts on sheet previews.
const PART_EDGE: [u8; 3] = [20, 60, 120];

/// Draws an anti-aliased one-pixel line from `a` to `b` onto an opaque pixmap (Xiaolin Wu's
/// algorithm: along the major axis, each step covers the two pixels nearest the line in
/// proportion to their distance), blending `rgb` at `opacity` over what is there.
fn hairline(pixmap: &mut Pixmap, a: (f32, f32), b: (f32, f32), rgb: [u8; 3], opacity: f32) {
    if !(a.0.is_finite() && a.1.is_finite() && b.0.is_finite() && b.1.is_finite()) {
        return;
    }
    let (w, h) = (pixmap.width() as i64, pixmap.height() as i64);
    // Premultiplied RGBA bytes; every pixel is opaque, so its colour bytes are the colour.
    let data = pixmap.data_mut();
    // Pixel centres at integers.
    let (mut x0, mut y0, mut x1, mut y1) = (a.0 - 0.5, a.1 - 0.5, b.0 - 0.5, b.1 - 0.5);
    let steep = (y1 - y0).abs() > (x1 - x0).abs();
    if steep {
        std::mem::swap(&mut x0, &mut y0);
        std::mem::swap(&mut x1, &mut y1);
    }
    if x0 > x1 {
        std::mem::swap(&mut x0, &mut x1);
        std::mem::swap(&mut y0, &mut y1);
    }
    let mut plot = |major: i64, minor: i64, coverage: f32| {
        let (x, y) = if steep {
            (minor, major)
        } else {
            (major, minor)
        };
        if x < 0 || y < 0 || x >= w || y >= h || coverage <= 0.0 {
            return;
        }
        let alpha = (coverage.min(1.0) * opacity * 255.0 + 0.5) as u32;
        let at = 4 * (y * w + x) as usize;
        if let Some(p) = data.get_mut(at..at + 4)
            && p[3] == 255
        {
            for (dst, src) in p.iter_mut().zip(rgb) {
                *dst =
                    ((u32::from(src) * alpha + u32::from(*dst) * (255 - alpha) + 127) / 255) as u8;
            }
        }
    };
    let dx = x1 - x0;
    let gradient = if dx > 0.0 { (y1 - y0) / dx } else { 0.0 };
    let first = x0.ceil() as i64;
    let last = x1.floor() as i64;
    if first > last {
        // Shorter than a pixel along its major axis: one dot, as dark as the line is long.
        let (mx, my) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        plot(mx.round() as i64, my.round() as i64, dx.hypot(y1 - y0));
        return;
    }
    for major in first..=last {
        let y = y0 + gradient * (major as f32 - x0);
        // Floor by truncation (a library call otherwise), one less below zero.
        let mut low = y as i64;
        if (low as f32) > y {
            low -= 1;
        }
        let f = y - low as f32;
        plot(major, low, 1.0 - f);
        plot(major, low + 1, f);
    }
}

/// Sheet parts whose mean side is shorter than this (pixels) are outlined with hairlines.
const SMALL_PART_PX: f32 = 20.0;

/// Colour and full alpha of the edges of a mesh preview (thinned out on dense meshes).
const MESH_EDGE: [u8; 3] = [30, 30, 40];
const EDGE_ALPHA: u8 = 200;

/// Faces whose screen box is smaller than this (pixels) are filled without anti-aliasing,
/// and their edges drawn as hairlines.
const SMALL_FACE_PX: f32 = 6.0;

/// Fills a polygon with an opaque colour, pixel by pixel (a pixel is inside when its centre
/// is, by the even-odd rule), without anti-aliasing.
fn fill_small_polygon(pixmap: &mut Pixmap, pts: &[(f32, f32)], rgb: [u8; 3]) {
    let (w, h) = (pixmap.width() as i64, pixmap.height() as i64);
    let (mut y0, mut y1) = (f32::MAX, f32::MIN);
    for &(_, y) in pts {
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !(y0.is_finite() && y1.is_finite()) {
        return;
    }
    let Some(color) = tiny_skia::PremultipliedColorU8::from_rgba(rgb[0], rgb[1], rgb[2], 255)
    else {
        return;
    };
    let pixels = pixmap.pixels_mut();
    let n = pts.len();
    // Crossings of a row: on the stack for the faces of a mesh (called once per face).
    let mut stack = [0f32; 16];
    let mut heap = Vec::new();
    let xs: &mut [f32] = if n <= stack.len() {
        &mut stack[..n]
    } else {
        heap.resize(n, 0.0);
        &mut heap
    };
    let first = ((y0 - 0.5).ceil() as i64).max(0);
    let last = ((y1 - 0.5).floor() as i64).min(h - 1);
    for row in first..=last {
        let yc = row as f32 + 0.5;
        let mut m = 0;
        for k in 0..n {
            let (a, b) = (pts[k], pts[(k + 1) % n]);
            if (a.1 <= yc) != (b.1 <= yc) {
                xs[m] = a.0 + (yc - a.1) / (b.1 - a.1) * (b.0 - a.0);
                m += 1;
            }
        }
        let xs = &mut xs[..m];
        xs.sort_unstable_by(|p, q| p.total_cmp(q));
        for pair in xs.chunks_exact(2) {
            let from = ((pair[0] - 0.5).ceil() as i64).max(0);
            let to = ((pair[1] - 0.5).floor() as i64).min(w - 1);
            for x in from..=to {
                pixels[(row * w + x) as usize] = color;
            }
        }
    }
}

fn fill_polygon(pixmap: &mut Pixmap, pts: &[(f32, f32)], rgb: [u8; 3]) {
    let mut pb = PathBuilder::new();
    for (k, &(x, y)) in pts.iter().enumerate() {
        if k == 0 {
            pb.move_to(x, y)
        } else {
            pb.line_to(x, y)
        }
    }
    pb.close();
    if let Some(path) = pb.finish() {
        let mut paint = Paint {
            anti_alias: true,
            ..Paint::default()
        };
        paint.set_color_rgba8(rgb[0], rgb[1], rgb[2], 255);
        pixmap.fill_path(
            &path,
            &paint,
            FillRule::EvenOdd,
            Transform::identity(),
            None,
        );
    }
}

pub(crate) fn stroke_polyline(
    pixmap: &mut Pixmap,
    pts: &[(f32, f32)],
    closed: bool,
    width: f32,
    rgb: [u8; 3],
) {
    let mut pb = PathBuilder::new();
    for (k, &(x, y)) in pts.iter().enumerate() {
        if k == 0 {
            pb.move_to(x, y)
        } else {
            pb.line_to(x, y)
        }
    }
    if closed {
        pb.close();
    }
    if let Some(path) = pb.finish() {
        let mut paint = Paint {
            anti_alias: true,
            ..Paint::default()
        };
        paint.set_color_rgba8(rgb[0], rgb[1], rgb[2], 255);
        let stroke = Stroke {
            width,
            line_cap: LineCap::Round,
            line_join: LineJoin::Round,
            ..Stroke::default()
        };
        pixmap.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
    }
}

/// Single-stroke glyphs on a 4×6 grid (y down): polylines separated by `;`, points as `x y`.
fn glyph(c: char) -> Option<&'static str> {
    Some(match c.to_ascii_uppercase() {
        '0' => "0 0 4 0 4 6 0 6 0 0;4 0 0 6",
        '1' => "1 1 2 0 2 6;1 6 3 6",
        '2' => "0 0 4 0 4 3 0 3 0 6 4 6",
        '3' => "0 0 4 0 4 6 0 6;1 3 4 3",
        '4' => "3 6 3 0 0 4 4 4",
        '5' => "4 0 0 0 0 3 4 3 4 6 0 6",
        '6' => "4 0 0 0 0 6 4 6 4 3 0 3",
        '7' => "0 0 4 0 1 6",
        '8' => "0 0 4 0 4 6 0 6 0 0;0 3 4 3",
        '9' => "4 3 0 3 0 0 4 0 4 6 0 6",
        'A' => "0 6 0 1 1 0 3 0 4 1 4 6;0 3 4 3",
        'B' => "0 3 0 0 3 0 4 1 4 2 3 3 0 3 0 6 3 6 4 5 4 4 3 3",
        'C' => "4 0 0 0 0 6 4 6",
        'D' => "0 0 0 6 2 6 4 4 4 2 2 0 0 0",
        'E' => "4 0 0 0 0 6 4 6;0 3 3 3",
        'F' => "4 0 0 0 0 6;0 3 3 3",
        'G' => "4 0 0 0 0 6 4 6 4 3 2 3",
        'H' => "0 0 0 6;4 0 4 6;0 3 4 3",
        'I' => "1 0 3 0;2 0 2 6;1 6 3 6",
        'J' => "4 0 4 6 0 6 0 4",
        'K' => "0 0 0 6;4 0 0 3 4 6",
        'L' => "0 0 0 6 4 6",
        'M' => "0 6 0 0 2 3 4 0 4 6",
        'N' => "0 6 0 0 4 6 4 0",
        'O' => "0 0 4 0 4 6 0 6 0 0",
        'P' => "0 6 0 0 4 0 4 3 0 3",
        'Q' => "0 0 4 0 4 6 0 6 0 0;2 4 4 6",
        'R' => "0 6 0 0 4 0 4 3 0 3;1 3 4 6",
        'S' => "4 1 3 0 1 0 0 1 0 2 1 3 3 3 4 4 4 5 3 6 1 6 0 5",
        'T' => "0 0 4 0;2 0 2 6",
        'U' => "0 0 0 6 4 6 4 0",
        'V' => "0 0 2 6 4 0",
        'W' => "0 0 1 6 2 3 3 6 4 0",
        'X' => "0 0 4 6;4 0 0 6",
        'Y' => "0 0 2 3 4 0;2 3 2 6",
        'Z' => "0 0 4 0 0 6 4 6",
        '-' => "1 3 3 3",
        '+' => "1 3 3 3;2 2 2 4",
        '.' => "2 5.7 2 6",
        ',' => "2 5.5 1.5 7",
        ':' => "2 1.7 2 2;2 5.7 2 6",
        '=' => "1 2 3 2;1 4 3 4",
        '/' => "0 6 4 0",
        '%' => "0 6 4 0;0 0 1 0 1 1 0 1 0 0;3 5 4 5 4 6 3 6 3 5",
        '(' => "3 0 2 1 2 5 3 6",
        ')' => "1 0 2 1 2 5 1 6",
        '_' => "0 6 4 6",
        _ => return None,
    })
}

/// Horizontal advance per character in grid units (4 for the glyph, 2 for the gap).
const ADVANCE: f32 = 6.0;

/// Title height: 22 px, smaller when the title would not fit in `room` pixels.
fn title_size(title: &str, room: f32) -> f32 {
    let unit = text_width(title, 1.0).max(1e-3);
    (room / unit).clamp(4.0, 22.0)
}

/// Width of `text` drawn `size` pixels high.
fn text_width(text: &str, size: f32) -> f32 {
    let n = text.chars().count() as f32;
    if n == 0.0 {
        0.0
    } else {
        (n * ADVANCE - 2.0) * size / 6.0
    }
}

/// Draws `text` with its top-left corner at (`x`, `y`), `size` pixels high.
pub(crate) fn draw_text(pixmap: &mut Pixmap, text: &str, x: f32, y: f32, size: f32, rgb: [u8; 3]) {
    let mut pb = PathBuilder::new();
    text_path(&mut pb, text, x, y, size);
    stroke_text(pixmap, pb, size, rgb);
}

/// Adds the strokes of `text` (top-left corner at (`x`, `y`), `size` pixels high) to `pb`.
fn text_path(pb: &mut PathBuilder, text: &str, x: f32, y: f32, size: f32) {
    let u = size / 6.0;
    for (i, c) in text.chars().enumerate() {
        let gx = x + i as f32 * ADVANCE * u;
        for line in glyph_lines(c) {
            for (k, p) in line.iter().enumerate() {
                let (px, py) = (gx + p[0] * u, y + p[1] * u);
                if k == 0 {
                    pb.move_to(px, py)
                } else {
                    pb.line_to(px, py)
                }
            }
        }
    }
}

/// Strokes text paths made by [`text_path`] at the line width of letters `size` pixels high.
fn stroke_text(pixmap: &mut Pixmap, pb: PathBuilder, size: f32, rgb: [u8; 3]) {
    if let Some(path) = pb.finish() {
        let mut paint = Paint {
            anti_alias: true,
            ..Paint::default()
        };
        paint.set_color_rgba8(rgb[0], rgb[1], rgb[2], 255);
        let stroke = Stroke {
            width: (size / 9.0).max(1.0),
            line_cap: LineCap::Round,
            line_join: LineJoin::Round,
            ..Stroke::default()
        };
        pixmap.stroke_path(&path, &paint, &stroke, Transform::identity(), None);
    }
}

/// The polylines of `c`'s glyph in font units, parsed once: sheets label thousands of parts.
fn glyph_lines(c: char) -> &'static [Vec<[f32; 2]>] {
    static PARSED: std::sync::OnceLock<Vec<Vec<Vec<[f32; 2]>>>> = std::sync::OnceLock::new();
    let table = PARSED.get_or_init(|| {
        (0..128u8)
            .map(|b| {
                glyph(char::from(b))
                    .map(|g| {
                        g.split(';')
                            .map(|line| {
                                let nums: Vec<f32> = line
                                    .split_whitespace()
                                    .filter_map(|s| s.parse().ok())
                                    .collect();
                                nums.chunks_exact(2).map(|p| [p[0], p[1]]).collect()
                            })
                            .collect()
                    })
                    .unwrap_or_default()
            })
            .collect()
    });
    match u8::try_from(c) {
        Ok(b) if b < 128 => &table[usize::from(b)],
        _ => &[],
    }
}

/// Labels drawn in one stroke per line width (one per label made the labels of sheets with
/// thousands of parts most of their previews' time); widths within 1/16 pixel share one.
#[derive(Default)]
struct TextBatch {
    paths: Vec<(f32, PathBuilder)>,
}

impl TextBatch {
    fn add(&mut self, text: &str, x: f32, y: f32, size: f32) {
        // The size whose line width (size / 9, at least 1) is this one's, to 1/16 pixel.
        let width = ((size / 9.0).max(1.0) * 16.0).round() / 16.0;
        let at = match self.paths.iter().position(|(w, _)| *w == width) {
            Some(k) => k,
            None => {
                self.paths.push((width, PathBuilder::new()));
                self.paths.len() - 1
            }
        };
        text_path(&mut self.paths[at].1, text, x, y, size);
    }

    fn draw(self, pixmap: &mut Pixmap, rgb: [u8; 3]) {
        for (width, pb) in self.paths {
            stroke_text(pixmap, pb, 9.0 * width, rgb);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn batched_labels_draw_what_single_labels_draw() {
        let white = || {
            let mut p = new_pixmap(200, 80).unwrap();
            p.fill(tiny_skia::Color::WHITE);
            p
        };
        let labels = [
            ("P-12", 10.0, 10.0, 14.0),
            ("A7", 120.0, 40.0, 14.2),
            ("Q", 60.0, 50.0, 9.0),
        ];
        let mut single = white();
        for (t, x, y, size) in labels {
            draw_text(&mut single, t, x, y, size, [20, 40, 80]);
        }
        let mut batch = TextBatch::default();
        for (t, x, y, size) in labels {
            batch.add(t, x, y, size);
        }
        let mut batched = white();
        batch.draw(&mut batched, [20, 40, 80]);
        // 14 and 14.2 px letters share one line width (1.5625 px, to 1/16 px).
        let inked = |p: &Pixmap| p.pixels().iter().filter(|c| c.red() < 250).count();
        assert!(inked(&single) > 100);
        let differ = single
            .pixels()
            .iter()
            .zip(batched.pixels())
            .filter(|(a, b)| a.red().abs_diff(b.red()) > 40)
            .count();
        assert!(
            differ * 50 < inked(&single),
            "{differ} of {}",
            inked(&single)
        );
    }

    #[test]
    fn overlapping_part_labels_are_left_out_largest_kept() {
        use crate::export::dxf::Shape;
        use crate::math::Vec2;
        let label = |x: Real, h: Real, t: &str| Shape::Centred {
            layer: "ID",
            at: Vec2::new(x, 0.0),
            height: h,
            text: t.into(),
        };
        let shapes = vec![
            label(0.0, 1.0, "P-1"),
            label(0.5, 2.0, "P-2"),
            label(50.0, 1.0, "P-3"),
            label(100.0, 1.0, "P-4"),
        ];
        let fit = Fit {
            lo: [0.0, 0.0],
            hi: [100.0, 1.0],
            scale: 10.0,
            offset: [0.0, 0.0],
        };
        // P-1 lies under the larger P-2 and is left out; the others are clear.
        assert_eq!(
            overlapping_labels(&shapes, &fit),
            vec![true, false, false, false]
        );
    }

    fn flat_grid(rows: usize, cols: usize) -> PolyMesh {
        PolyMesh::from_grid(rows, cols, |r, c| Vec3::new(c as f64, r as f64, 0.0))
    }

    fn rgb_at(p: &Pixmap, x: u32, y: u32) -> [u8; 3] {
        let c = p.pixel(x, y).unwrap().demultiply();
        [c.red(), c.green(), c.blue()]
    }

    /// Pixel counts of exactly `rgb` inside the drawing area (left of the colour bar).
    fn count_in_area(p: &Pixmap, rgb: [u8; 3]) -> usize {
        let limit = p.width() - BAR_COLUMN as u32;
        (0..p.height())
            .flat_map(|y| (0..limit).map(move |x| (x, y)))
            .filter(|&(x, y)| rgb_at(p, x, y) == rgb)
            .count()
    }

    #[test]
    fn uniform_value_fills_faces_with_its_colour() {
        let mesh = flat_grid(2, 2);
        let values = vec![1e-5; 4];
        let opts = MeshPreviewOptions {
            width: 600,
            height: 400,
            ..Default::default()
        };
        let png = mesh_preview(&mesh, &values, ColorScale::PLANARITY, &opts).unwrap();
        let p = Pixmap::decode_png(&png).unwrap();
        assert_eq!((p.width(), p.height()), (600, 400));
        assert_eq!(rgb_at(&p, 2, 2), [255, 255, 255], "background is white");
        // 1e-5 is half way up the 1e-8..1e-2 bar.
        let expect = colormap(0.5);
        assert_eq!(value_color(&ColorScale::PLANARITY, 1e-5), expect);
        assert!(
            count_in_area(&p, expect) > 20_000,
            "faces carry the value's colour"
        );
    }

    #[test]
    fn design_outline_shows_beyond_the_mesh() {
        // A 1 x 1 mesh inside a 3 x 3 outline: the outline is drawn, also where no face is.
        let mesh = flat_grid(1, 1);
        let corners = [(0.0, 0.0), (3.0, 0.0), (3.0, 3.0), (0.0, 3.0)];
        let outline = (0..4)
            .map(|k| {
                let (a, b) = (corners[k], corners[(k + 1) % 4]);
                [Vec3::new(a.0, a.1, 0.0), Vec3::new(b.0, b.1, 0.0)]
            })
            .collect();
        let opts = MeshPreviewOptions {
            width: 600,
            height: 400,
            outline,
            ..Default::default()
        };
        let png = mesh_preview(&mesh, &[1e-5], ColorScale::PLANARITY, &opts).unwrap();
        let p = Pixmap::decode_png(&png).unwrap();
        assert!(count_in_area(&p, OUTLINE) > 500, "outline pixels");
        let without = MeshPreviewOptions {
            outline: Vec::new(),
            ..opts
        };
        let png = mesh_preview(&mesh, &[1e-5], ColorScale::PLANARITY, &without).unwrap();
        let p = Pixmap::decode_png(&png).unwrap();
        assert_eq!(count_in_area(&p, OUTLINE), 0);
    }

    #[test]
    fn nan_values_are_grey_and_missing_values_too() {
        let mesh = flat_grid(2, 2);
        let opts = MeshPreviewOptions {
            width: 400,
            height: 300,
            ..Default::default()
        };
        let png = mesh_preview(&mesh, &[Real::NAN], ColorScale::PLANARITY, &opts).unwrap();
        let p = Pixmap::decode_png(&png).unwrap();
        assert!(count_in_area(&p, NO_VALUE_RGB) > 5_000);
    }

    #[test]
    fn output_is_deterministic() {
        let mesh = flat_grid(3, 4);
        let values: Vec<Real> = (0..12).map(|i| 10f64.powi(-(i % 7))).collect();
        let o = MeshPreviewOptions {
            width: 300,
            height: 200,
            title: "PLANARITY".into(),
            ..Default::default()
        };
        let a = mesh_preview(&mesh, &values, ColorScale::PLANARITY, &o).unwrap();
        let b = mesh_preview(&mesh, &values, ColorScale::PLANARITY, &o).unwrap();
        assert_eq!(a, b);
    }

    #[test]
    fn bad_meshes_do_not_panic() {
        let o = MeshPreviewOptions {
            width: 200,
            height: 150,
            ..Default::default()
        };
        let empty = PolyMesh::default();
        let p = Pixmap::decode_png(&mesh_preview(&empty, &[], ColorScale::PLANARITY, &o).unwrap())
            .unwrap();
        assert_eq!(rgb_at(&p, 10, 100), [255, 255, 255]);
        let bad = PolyMesh::new(
            vec![
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(Real::NAN, 0.0, 0.0),
                Vec3::new(1.0, 1.0, 1.0),
            ],
            vec![vec![0, 1, 2], vec![0, 2, 9], vec![0], vec![0, 0, 0]],
        );
        mesh_preview(&bad, &[1.0], ColorScale::Linear { min: 1.0, max: 1.0 }, &o).unwrap();
        mesh_preview(
            &bad,
            &[1.0],
            ColorScale::Log {
                min: -1.0,
                max: Real::NAN,
            },
            &o,
        )
        .unwrap();
        assert!(matches!(
            mesh_preview(
                &empty,
                &[],
                ColorScale::PLANARITY,
                &MeshPreviewOptions { width: 0, ..o }
            ),
            Err(PngError::InvalidSize { .. })
        ));
    }

    #[test]
    fn color_scale_positions() {
        let s = ColorScale::PLANARITY;
        assert_eq!(s.position(1e-8), Some(0.0));
        assert_eq!(s.position(1e-2), Some(1.0));
        assert_eq!(s.position(0.0), Some(0.0));
        assert_eq!(s.position(1.0), Some(1.0));
        assert_eq!(s.position(Real::NAN), None);
        assert!((s.position(1e-5).unwrap() - 0.5).abs() < 1e-12);
        let lin = ColorScale::Linear { min: 0.0, max: 2.0 };
        assert_eq!(lin.position(1.0), Some(0.5));
        assert_eq!(colormap(0.0), VIRIDIS[0]);
        assert_eq!(colormap(1.0), VIRIDIS[8]);
        let labels: Vec<String> = s.ticks().iter().map(|t| tick_label(t.0, &s)).collect();
        assert_eq!(
            labels,
            ["1E-8", "1E-7", "1E-6", "1E-5", "1E-4", "1E-3", "1E-2"]
        );
    }

    #[test]
    fn sheet_preview_draws_sheet_and_parts() {
        let part = vec![
            Vec2::new(100.0, 100.0),
            Vec2::new(900.0, 100.0),
            Vec2::new(900.0, 500.0),
            Vec2::new(100.0, 500.0),
        ];
        let png = sheet_preview(
            2000.0,
            1000.0,
            &[part],
            &["P-0-1"],
            &SheetPreviewOptions::default(),
        )
        .unwrap();
        let p = Pixmap::decode_png(&png).unwrap();
        assert_eq!(p.width(), 1600);
        // 2:1 sheet in the area inside the margins.
        assert_eq!(p.height(), ((1600.0 - 48.0) / 2.0 + 48.0) as u32);
        assert_eq!(rgb_at(&p, 5, 5), [255, 255, 255]);
        // Sheet point (200, 150) lies in the part, 0.776 px per unit from the bottom left (y up).
        let (x, y) = (24 + 155, p.height() - 24 - 116);
        assert_eq!(rgb_at(&p, x, y), [200, 222, 240]);
        // Sheet background at the top right.
        assert_eq!(rgb_at(&p, 1500, 60), [246, 246, 242]);
    }

    #[test]
    fn sheet_preview_survives_bad_input() {
        let o = SheetPreviewOptions {
            width: 300,
            title: "SHEET 1".into(),
        };
        let parts = vec![
            vec![],
            vec![Vec2::new(Real::NAN, 0.0); 4],
            vec![Vec2::new(0.0, 0.0); 3],
        ];
        sheet_preview(0.0, Real::NAN, &parts, &[], &o).unwrap();
        sheet_preview(1e9, 1.0, &parts, &["X"], &o).unwrap();
        sheet_preview(1.0, 1e9, &[], &[], &o).unwrap();
    }
}

/// One strip piece on a sheet preview, in sheet coordinates (see [`strip_sheet_preview`]).
#[derive(Debug, Clone, PartialEq)]
pub struct StripPreviewPart {
    /// Cut outline.
    pub outline: Vec<Vec2>,
    /// Triangles filling the development (its constrained Delaunay triangulation).
    pub triangles: Vec<[Vec2; 3]>,
    /// Mark lines; `true` for bend lines (drawn dashed).
    pub lines: Vec<([Vec2; 2], bool)>,
    /// Piece ID, drawn at the piece's widest triangle when it fits.
    pub label: String,
}

/// A stock sheet of `width` × `height` (origin bottom left, y up) with strip pieces: each
/// filled with its triangles in two alternating shades (so the triangulation shows), its cut
/// outline, its mark lines and its ID. `img_width` pixels wide; the height follows the sheet.
pub fn strip_sheet_preview(
    width: Real,
    height: Real,
    parts: &[StripPreviewPart],
    img_width: u32,
    title: &str,
) -> Result<Vec<u8>, PngError> {
    let (sw, sh) = if width.is_finite() && height.is_finite() && width > 0.0 && height > 0.0 {
        (width, height)
    } else {
        (1.0, 1.0)
    };
    let title_band = if title.is_empty() { 0.0 } else { TITLE_BAND };
    let inner_w = (img_width as Real - 2.0 * MARGIN as Real).max(1.0);
    let img_h_real = inner_w * sh / sw + 2.0 * MARGIN as Real + title_band as Real;
    let img_h = img_h_real.clamp(1.0, MAX_SIDE as Real).round() as u32;
    let mut pixmap = new_pixmap(img_width, img_h)?;
    let area = Rect::from_ltrb(
        MARGIN,
        MARGIN + title_band,
        (img_width as f32 - MARGIN).max(MARGIN + 1.0),
        (img_h as f32 - MARGIN).max(MARGIN + title_band + 1.0),
    );
    let Some(area) = area else {
        return encode(&pixmap);
    };
    let Some(fit) = Fit::of([[0.0, 0.0], [sw, sh]].iter()).map(|f| f.into_rect(area)) else {
        return encode(&pixmap);
    };
    let px = |p: &Vec2| fit.map(&[p.x, p.y]);
    let sheet = [(0.0, 0.0), (sw, 0.0), (sw, sh), (0.0, sh)].map(|(x, y)| fit.map(&[x, y]));
    fill_polygon(&mut pixmap, &sheet, [246, 246, 242]);
    stroke_polyline(&mut pixmap, &sheet, true, 2.0, DARK);
    for part in parts {
        if part
            .outline
            .iter()
            .chain(part.triangles.iter().flatten())
            .any(|p| !p.x.is_finite() || !p.y.is_finite())
        {
            continue;
        }
        for (k, t) in part.triangles.iter().enumerate() {
            let shade = if k % 2 == 0 {
                [200, 222, 240]
            } else {
                [186, 210, 232]
            };
            fill_polygon(&mut pixmap, &t.iter().map(px).collect::<Vec<_>>(), shade);
        }
        let outline: Vec<(f32, f32)> = part.outline.iter().map(px).collect();
        stroke_polyline(&mut pixmap, &outline, true, 1.2, [200, 30, 30]);
        for (line, dashed) in &part.lines {
            let (p, q) = (px(&line[0]), px(&line[1]));
            if *dashed {
                // Dashes of about 6 px with 4 px gaps.
                let len = ((q.0 - p.0).powi(2) + (q.1 - p.1).powi(2)).sqrt();
                let steps = (len / 10.0).ceil().max(1.0) as usize;
                for s in 0..steps {
                    let (t0, t1) = (s as f32 / steps as f32, (s as f32 + 0.6) / steps as f32);
                    let at = |t: f32| (p.0 + (q.0 - p.0) * t, p.1 + (q.1 - p.1) * t);
                    stroke_polyline(&mut pixmap, &[at(t0), at(t1)], false, 1.0, [40, 60, 200]);
                }
            } else {
                stroke_polyline(&mut pixmap, &[p, q], false, 1.0, [40, 60, 200]);
            }
        }
        // The ID centred on the triangle with the largest inscribed size, when it fits there.
        let best = part.triangles.iter().max_by(|a, b| {
            let r = |t: &[Vec2; 3]| {
                let (l0, l1, l2) = (
                    (t[1] - t[0]).norm(),
                    (t[2] - t[1]).norm(),
                    (t[0] - t[2]).norm(),
                );
                let a2 = ((t[1] - t[0]).perp(&(t[2] - t[0]))).abs();
                a2 / (l0 + l1 + l2).max(Real::MIN_POSITIVE)
            };
            r(a).total_cmp(&r(b))
        });
        if let (Some(t), false) = (best, part.label.is_empty()) {
            let c = (t[0] + t[1] + t[2]) / 3.0;
            let (l0, l1, l2) = (
                (t[1] - t[0]).norm(),
                (t[2] - t[1]).norm(),
                (t[0] - t[2]).norm(),
            );
            let inradius = ((t[1] - t[0]).perp(&(t[2] - t[0]))).abs() / (l0 + l1 + l2);
            let size = (inradius * fit.scale) as f32;
            let size = size.min(28.0);
            if size >= 7.0 {
                let (cx, cy) = px(&c);
                let tw = text_width(&part.label, size);
                draw_text(
                    &mut pixmap,
                    &part.label,
                    cx - tw / 2.0,
                    cy - size / 2.0,
                    size,
                    [20, 40, 80],
                );
            }
        }
    }
    if !title.is_empty() {
        let room = img_width as f32 - 2.0 * MARGIN;
        draw_text(
            &mut pixmap,
            title,
            MARGIN,
            MARGIN,
            title_size(title, room),
            DARK,
        );
    }
    encode(&pixmap)
}

/// Both tower paths of a hot-wire mould in one view (machine x to the right, y up): the two
/// envelopes (grey), the foam block's section (shaded), the first tower's path red and the
/// second's blue. Envelopes and block are `[x0, y0, x1, y1]`.
pub fn tower_paths_preview(
    first: &[Vec2],
    second: &[Vec2],
    first_envelope: [Real; 4],
    second_envelope: [Real; 4],
    block: [Real; 4],
    img_width: u32,
    title: &str,
) -> Result<Vec<u8>, PngError> {
    let rect = |r: [Real; 4]| [[r[0], r[1]], [r[2], r[1]], [r[2], r[3]], [r[0], r[3]]];
    let boxes = [rect(first_envelope), rect(second_envelope), rect(block)];
    let finite = |r: &[[Real; 2]; 4]| r.iter().flatten().all(|v| v.is_finite());
    let mut all: Vec<[Real; 2]> = boxes
        .iter()
        .filter(|b| finite(b))
        .flatten()
        .copied()
        .collect();
    all.extend(
        first
            .iter()
            .chain(second)
            .filter(|p| p.x.is_finite() && p.y.is_finite())
            .map(|p| [p.x, p.y]),
    );
    let title_band = if title.is_empty() { 0.0 } else { TITLE_BAND };
    let img_h = ((img_width as f32 * 0.6) + title_band).clamp(1.0, MAX_SIDE as f32) as u32;
    let mut pixmap = new_pixmap(img_width, img_h)?;
    let area = Rect::from_ltrb(
        MARGIN,
        MARGIN + title_band,
        (img_width as f32 - MARGIN).max(MARGIN + 1.0),
        (img_h as f32 - MARGIN).max(MARGIN + title_band + 1.0),
    );
    let (Some(area), Some(fit)) = (area, Fit::of(all.iter())) else {
        return encode(&pixmap);
    };
    let fit = fit.into_rect(area);
    for (k, b) in boxes.iter().enumerate() {
        if !finite(b) {
            continue;
        }
        let pts: Vec<(f32, f32)> = b.iter().map(|p| fit.map(p)).collect();
        if k == 2 {
            fill_polygon(&mut pixmap, &pts, [238, 228, 200]);
        }
        stroke_polyline(&mut pixmap, &pts, true, 1.0, [150, 150, 150]);
    }
    for (path, rgb) in [(first, [200, 30, 30]), (second, [30, 60, 200])] {
        let pts: Vec<(f32, f32)> = path
            .iter()
            .filter(|p| p.x.is_finite() && p.y.is_finite())
            .map(|p| fit.map(&[p.x, p.y]))
            .collect();
        stroke_polyline(&mut pixmap, &pts, false, 1.5, rgb);
    }
    if !title.is_empty() {
        let room = img_width as f32 - 2.0 * MARGIN;
        draw_text(
            &mut pixmap,
            title,
            MARGIN,
            MARGIN,
            title_size(title, room),
            DARK,
        );
    }
    encode(&pixmap)
}
