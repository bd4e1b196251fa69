//! `report.html`: the run report for people, opening offline (inline CSS and SVG only).
//!
//! The page comes from `templates/report.html` rendered with minijinja, which escapes every
//! value. All numbers are formatted here, so the template only lays them out.

use crate::math::Real;
use crate::report::{Level, PanelSummary, Report};
use minijinja::{Environment, value::Serde};
use serde::Serialize;
use std::collections::BTreeSet;

/// The page template, compiled into the binary so a run needs no files besides its inputs.
const TEMPLATE: &str = include_str!("../../templates/report.html");

/// Panels listed in the page; the rest are in `panels.csv`.
pub const MAX_PANEL_ROWS: usize = 100;

/// Errors of the HTML exporter.
#[derive(Debug, thiserror::Error)]
pub enum HtmlError {
    /// The template failed to compile or render.
    #[error("report template: {0}")]
    Template(#[from] minijinja::Error),
}

/// Renders the report page.
pub fn render_report_html(report: &Report) -> Result<String, HtmlError> {
    let mut env = Environment::new();
    // The `.html` name turns on HTML auto-escaping.
    env.add_template("report.html", TEMPLATE)?;
    let page = Page::of(report);
    Ok(env.get_template("report.html")?.render(Serde(&page))?)
}

/// Scientific with three significant digits (`3.20e-4`); non-finite values as in [`fmt_num`].
pub fn fmt_sci(v: Real) -> String {
    if v.is_finite() && v != 0.0 {
        format!("{v:.2e}")
    } else {
        fmt_num(v)
    }
}

/// Number for a single value: scientific for small or large magnitudes, else 4 significant digits.
pub fn fmt_num(v: Real) -> String {
    if v.is_nan() {
        return "NaN".into();
    }
    if v.is_infinite() {
        return if v > 0.0 {
            "∞".into()
        } else {
            "−∞".into()
        };
    }
    let a = v.abs();
    if a == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e6).contains(&a) {
        let s = format!("{v:.2e}");
        // `1.00e-5` reads better as `1e-5`; other mantissas keep their digits.
        return s.replace(".00e", "e");
    }
    let decimals = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Numbers of one table column or row in one style, so they line up and compare: scientific
/// with three significant digits when any is small or large, else a shared number of decimals.
pub fn fmt_column(values: &[Real]) -> Vec<String> {
    let mags: Vec<Real> = values
        .iter()
        .map(|v| v.abs())
        .filter(|a| a.is_finite() && *a > 0.0)
        .collect();
    let Some(max) = mags.iter().copied().reduce(Real::max) else {
        return values.iter().map(|&v| fmt_num(v)).collect();
    };
    let min = mags.iter().copied().fold(max, Real::min);
    let sci = min < 1e-3 || max >= 1e6;
    let decimals = (2 - max.log10().floor() as i32)
        .max(-(min.log10().floor() as i32))
        .clamp(0, 6) as usize;
    values
        .iter()
        .map(|&v| {
            if !v.is_finite() {
                fmt_num(v)
            } else if v == 0.0 {
                "0".into()
            } else if sci {
                format!("{v:.2e}")
            } else {
                format!("{v:.decimals$}")
            }
        })
        .collect()
}

/// Everything the template shows, already formatted.
#[derive(Serialize)]
struct Page {
    title: String,
    tool: String,
    job: String,
    model: String,
    units: String,
    surface: String,
    vertices: usize,
    faces: usize,
    fabrication_ok: bool,
    misses: Vec<MissRow>,
    figures: Vec<FigureRow>,
    levels: Vec<LevelView>,
    previews: Vec<Preview>,
    sheets: Vec<SheetRow>,
    total_parts: usize,
    utilisation: String,
    panel_area_unit: String,
    panels: Vec<PanelRow>,
    panels_total: usize,
    panels_truncated: bool,
    files: Vec<FileRow>,
    timings: Vec<(String, String)>,
    total_seconds: String,
}

#[derive(Serialize)]
struct MissRow {
    figure: String,
    statistic: String,
    value: String,
    tolerance: String,
    factor: String,
}

#[derive(Serialize)]
struct FigureRow {
    name: String,
    initial: Option<[String; 3]>,
    final_: Option<[String; 3]>,
    tolerance: String,
    /// `pass`, `fail` or `none` (no tolerance set).
    status: &'static str,
}

#[derive(Serialize)]
struct LevelView {
    level: usize,
    faces: usize,
    iterations: usize,
    termination: String,
    final_planarity: String,
    seconds: String,
    plot: Option<Plot>,
}

#[derive(Serialize)]
struct Preview {
    src: Option<String>,
    name: String,
}

#[derive(Serialize)]
struct SheetRow {
    sheet: usize,
    size: String,
    parts: usize,
    utilisation: String,
}

#[derive(Serialize)]
struct PanelRow {
    id: String,
    face: usize,
    area: String,
    planarity: String,
    flatten_deviation: String,
    sheet: usize,
    fail: bool,
}

#[derive(Serialize)]
struct FileRow {
    name: String,
    href: Option<String>,
}

impl Page {
    fn of(r: &Report) -> Page {
        let fabrication_ok = r.ok && r.for_fabrication && r.misses.is_empty();
        let misses = r
            .misses
            .iter()
            .map(|m| MissRow {
                figure: m.figure.clone(),
                statistic: m.statistic.clone(),
                value: fmt_num(m.value),
                tolerance: fmt_num(m.tolerance),
                factor: miss_factor(m.value, m.tolerance),
            })
            .collect();
        let planarity_tol = r.tolerances.get("planarity").copied();
        let levels = r
            .levels
            .iter()
            .map(|l| LevelView::of(l, planarity_tol))
            .collect();
        let (area_unit, area_factor) = area_unit(&r.units);
        let mut order: Vec<usize> = (0..r.panels.len()).collect();
        // Worst first; NaN counts as worst. Ties keep the panel order.
        order.sort_by(|&a, &b| {
            let (x, y) = (r.panels[a].planarity, r.panels[b].planarity);
            y.is_nan()
                .cmp(&x.is_nan())
                .then(y.total_cmp(&x))
                .then(a.cmp(&b))
        });
        let shown: Vec<&PanelSummary> = order
            .iter()
            .take(MAX_PANEL_ROWS)
            .map(|&i| &r.panels[i])
            .collect();
        let areas = fmt_column(
            &shown
                .iter()
                .map(|p| p.area * area_factor)
                .collect::<Vec<_>>(),
        );
        // Planarity always scientific: it spans decades.
        let planarities: Vec<String> = shown.iter().map(|p| fmt_sci(p.planarity)).collect();
        let deviations = fmt_column(
            &shown
                .iter()
                .map(|p| p.flatten_deviation)
                .collect::<Vec<_>>(),
        );
        let panels = shown
            .iter()
            .zip(areas)
            .zip(planarities)
            .zip(deviations)
            .map(|(((p, area), planarity), flatten_deviation)| PanelRow {
                id: p.id.clone(),
                face: p.face,
                area,
                planarity,
                flatten_deviation,
                sheet: p.sheet,
                fail: planarity_tol.is_some_and(|t| exceeds(p.planarity, t)),
            })
            .collect();
        let timings: Vec<(String, String)> = r
            .timings
            .iter()
            .map(|(k, v)| (k.clone(), format!("{} s", fmt_seconds(*v))))
            .collect();
        let total: Real = r.timings.values().filter(|v| v.is_finite()).sum();
        let job = if r.job.is_empty() {
            "unnamed job".to_string()
        } else {
            r.job.clone()
        };
        Page {
            title: format!("{job} — {} report", r.model),
            tool: r.tool.clone(),
            job,
            model: r.model.clone(),
            units: r.units.clone(),
            surface: r.surface.clone(),
            vertices: r.vertices,
            faces: r.faces,
            fabrication_ok,
            misses,
            figures: figure_rows(r),
            levels,
            previews: r
                .previews
                .iter()
                .map(|p| Preview {
                    src: is_local_relative(p).then(|| p.clone()),
                    name: file_stem(p),
                })
                .collect(),
            sheets: r
                .sheets
                .iter()
                .map(|s| SheetRow {
                    sheet: s.sheet,
                    size: format!("{} × {} {}", fmt_num(s.width), fmt_num(s.height), r.units),
                    parts: s.parts,
                    utilisation: fmt_percent(s.utilisation),
                })
                .collect(),
            total_parts: r.sheets.iter().map(|s| s.parts).sum(),
            utilisation: fmt_percent(r.utilisation),
            panel_area_unit: area_unit,
            panels,
            panels_total: r.panels.len(),
            panels_truncated: r.panels.len() > MAX_PANEL_ROWS,
            files: r
                .files
                .iter()
                .map(|f| FileRow {
                    name: f.clone(),
                    href: is_local_relative(f).then(|| f.clone()),
                })
                .collect(),
            timings,
            total_seconds: format!("{} s", fmt_seconds(total)),
        }
    }
}

/// True when `v` is over the tolerance or not a number (a NaN figure never passes).
fn exceeds(v: Real, tol: Real) -> bool {
    !matches!(
        v.partial_cmp(&tol),
        Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal)
    )
}

/// "12.3× the tolerance" style factor; tolerances of zero or less have no factor.
fn miss_factor(value: Real, tol: Real) -> String {
    if value.is_nan() {
        return "not measurable".into();
    }
    if tol > 0.0 && tol.is_finite() {
        let f = value / tol;
        if f.is_finite() {
            let digits = if f < 10.0 {
                2
            } else if f < 100.0 {
                1
            } else {
                0
            };
            return format!("{f:.digits$}× the tolerance");
        }
    }
    format!("over by {}", fmt_num(value - tol))
}

/// Rows for the union of initial and final figures and the figures with a tolerance.
fn figure_rows(r: &Report) -> Vec<FigureRow> {
    let known: BTreeSet<&str> = r
        .figures
        .keys()
        .chain(r.initial_figures.keys())
        .map(String::as_str)
        .collect();
    let mut names: BTreeSet<String> = known.iter().map(|s| s.to_string()).collect();
    let mut max_tol = std::collections::BTreeMap::new();
    let mut mean_tol = std::collections::BTreeMap::new();
    for (k, &v) in &r.tolerances {
        match k.strip_suffix("_mean") {
            Some(base) if known.contains(base) || !known.contains(k.as_str()) => {
                mean_tol.insert(base.to_string(), v);
                names.insert(base.to_string());
            }
            _ => {
                max_tol.insert(k.clone(), v);
                names.insert(k.clone());
            }
        }
    }
    names
        .into_iter()
        .map(|name| {
            let ini = r.initial_figures.get(&name);
            let fin = r.figures.get(&name);
            // One style per row, so initial and final values compare at a glance.
            let row: Vec<Real> = ini
                .into_iter()
                .chain(fin)
                .flat_map(|s| [s.max, s.mean, s.p95])
                .collect();
            let mut cells = fmt_column(&row).into_iter();
            let mut take3 = || -> [String; 3] { [(); 3].map(|_| cells.next().unwrap_or_default()) };
            let initial = ini.map(|_| take3());
            let final_ = fin.map(|_| take3());
            let tmax = max_tol.get(&name).copied();
            let tmean = mean_tol.get(&name).copied();
            let mut tol = Vec::new();
            if let Some(t) = tmax {
                tol.push(format!("max ≤ {}", fmt_num(t)));
            }
            if let Some(t) = tmean {
                tol.push(format!("mean ≤ {}", fmt_num(t)));
            }
            let missed = r.misses.iter().any(|m| m.figure == name);
            let over = |v: Option<Real>, t: Option<Real>| match (v, t) {
                (_, None) => false,
                (Some(v), Some(t)) => exceeds(v, t),
                (None, Some(_)) => true, // a tolerance on a figure that was not measured
            };
            let status =
                if missed || over(fin.map(|s| s.max), tmax) || over(fin.map(|s| s.mean), tmean) {
                    "fail"
                } else if tmax.is_some() || tmean.is_some() {
                    "pass"
                } else {
                    "none"
                };
            FigureRow {
                initial,
                final_,
                tolerance: if tol.is_empty() {
                    "—".into()
                } else {
                    tol.join(", ")
                },
                status,
                name,
            }
        })
        .collect()
}

/// Area unit for the panel table: m² for metric lengths, else the job's unit squared.
fn area_unit(units: &str) -> (String, Real) {
    match units {
        "mm" => ("m²".into(), 1e-6),
        "cm" => ("m²".into(), 1e-4),
        "m" => ("m²".into(), 1.0),
        "" => ("unit²".into(), 1.0),
        u => (format!("{u}²"), 1.0),
    }
}

fn fmt_percent(v: Real) -> String {
    if v.is_finite() {
        format!("{:.1} %", v * 100.0)
    } else {
        "—".into()
    }
}

fn fmt_seconds(v: Real) -> String {
    if !v.is_finite() {
        "—".into()
    } else if v < 10.0 {
        format!("{v:.3}")
    } else {
        format!("{v:.1}")
    }
}

/// True for a path inside the output folder: no scheme, not absolute, no `..`.
fn is_local_relative(p: &str) -> bool {
    !p.is_empty()
        && !p.contains(':')
        && !p.starts_with('/')
        && !p.starts_with('\\')
        && !p.split(['/', '\\']).any(|c| c == "..")
}

fn file_stem(p: &str) -> String {
    let name = p.rsplit(['/', '\\']).next().unwrap_or(p);
    name.rsplit_once('.')
        .map_or(name, |(s, _)| s)
        .replace(['-', '_'], " ")
}

/// Inline SVG convergence plot: max planarity (log y, left) and energy (right) per iteration.
#[derive(Serialize)]
struct Plot {
    width: f64,
    height: f64,
    left: f64,
    right: f64,
    top: f64,
    bottom: f64,
    x_ticks: Vec<Tick>,
    y_ticks: Vec<Tick>,
    y2_ticks: Vec<Tick>,
    planarity_path: String,
    planarity_points: Vec<[f64; 2]>,
    energy_path: String,
    tolerance_y: Option<f64>,
    tolerance_label: String,
    energy_log: bool,
}

#[derive(Serialize)]
struct Tick {
    pos: f64,
    label: String,
}

impl LevelView {
    fn of(l: &Level, planarity_tol: Option<Real>) -> LevelView {
        let last = l.history.last();
        LevelView {
            level: l.level,
            faces: l.faces,
            iterations: l.history.len(),
            termination: l.termination.replace('_', " "),
            final_planarity: last.map_or("—".into(), |h| fmt_num(h.max_planarity)),
            seconds: fmt_seconds(
                l.history
                    .iter()
                    .map(|h| h.seconds)
                    .filter(|s| s.is_finite())
                    .sum(),
            ),
            plot: Plot::of(l, planarity_tol),
        }
    }
}

/// One axis mapping values to pixels; log axes work in decades.
struct Axis {
    log: bool,
    lo: f64,
    hi: f64,
    p0: f64,
    p1: f64,
}

impl Axis {
    /// Axis over the finite (and, for log, positive) values; `None` when there are none.
    fn fit(
        values: impl Iterator<Item = f64> + Clone,
        prefer_log: bool,
        p0: f64,
        p1: f64,
    ) -> Option<Axis> {
        let log = prefer_log && values.clone().filter(|v| v.is_finite()).all(|v| v > 0.0);
        let t: Vec<f64> = values
            .filter(|v| v.is_finite() && (!log || *v > 0.0))
            .map(|v| if log { v.log10() } else { v })
            .collect();
        if t.is_empty() {
            return None;
        }
        let (mut lo, mut hi) = t
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        if log {
            lo = lo.floor();
            hi = hi.ceil();
            if hi <= lo {
                hi = lo + 1.0;
            }
        } else {
            let (nlo, nhi, _) = nice_range(lo, hi);
            lo = nlo;
            hi = nhi;
        }
        Some(Axis {
            log,
            lo,
            hi,
            p0,
            p1,
        })
    }

    fn map(&self, v: f64) -> Option<f64> {
        if !v.is_finite() || (self.log && v <= 0.0) {
            return None;
        }
        let t = if self.log { v.log10() } else { v };
        Some(self.p0 + (self.p1 - self.p0) * (t - self.lo) / (self.hi - self.lo))
    }

    fn ticks(&self) -> Vec<Tick> {
        if self.log {
            let n = (self.hi - self.lo).round() as i64;
            let step = ((n + 5) / 6).max(1);
            (0..=n)
                .step_by(step as usize)
                .map(|k| {
                    let e = self.lo as i64 + k;
                    Tick {
                        pos: round1(self.map(10f64.powi(e as i32)).unwrap_or(self.p0)),
                        label: format!("1e{e}"),
                    }
                })
                .collect()
        } else {
            let (lo, hi, step) = nice_range(self.lo, self.hi);
            let n = ((hi - lo) / step).round() as i64;
            (0..=n)
                .map(|k| {
                    let v = lo + step * k as f64;
                    Tick {
                        pos: round1(self.map(v).unwrap_or(self.p0)),
                        label: fmt_num(v),
                    }
                })
                .collect()
        }
    }
}

/// Range rounded out to a 1-2-5 step with about 5 intervals, and the step.
fn nice_range(lo: f64, hi: f64) -> (f64, f64, f64) {
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5 * lo.abs().max(1.0), hi + 0.5 * hi.abs().max(1.0))
    };
    let raw = (hi - lo) / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    ((lo / step).floor() * step, (hi / step).ceil() * step, step)
}

fn round1(v: f64) -> f64 {
    (v * 10.0).round() / 10.0
}

/// SVG path through the mapped points, broken where a value cannot be drawn.
fn svg_path(points: &[Option<[f64; 2]>]) -> String {
    let mut d = String::new();
    let mut pen_down = false;
    for p in points {
        match p {
            Some([x, y]) => {
                d.push_str(&format!(
                    "{}{:.1} {:.1} ",
                    if pen_down { "L" } else { "M" },
                    x,
                    y
                ));
                pen_down = true;
            }
            None => pen_down = false,
        }
    }
    d.trim_end().to_string()
}

impl Plot {
    const W: f64 = 640.0;
    const H: f64 = 280.0;
    const LEFT: f64 = 64.0;
    const RIGHT: f64 = 576.0;
    const TOP: f64 = 16.0;
    const BOTTOM: f64 = 240.0;

    fn of(l: &Level, planarity_tol: Option<Real>) -> Option<Plot> {
        let h = &l.history;
        if h.is_empty() {
            return None;
        }
        let it_max = h.iter().map(|r| r.iteration).max().unwrap_or(1).max(1) as f64;
        let x = Axis {
            log: false,
            lo: 0.0,
            hi: it_max,
            p0: Self::LEFT,
            p1: Self::RIGHT,
        };
        let tol = planarity_tol.filter(|t| t.is_finite() && *t > 0.0);
        let y = Axis::fit(
            h.iter().map(|r| r.max_planarity).chain(tol),
            true,
            Self::BOTTOM,
            Self::TOP,
        );
        let y2 = Axis::fit(h.iter().map(|r| r.energy), true, Self::BOTTOM, Self::TOP);
        let pt = |ax: &Option<Axis>, i: usize, v: f64| -> Option<[f64; 2]> {
            Some([x.map(i as f64)?, ax.as_ref()?.map(v)?])
        };
        let pl: Vec<Option<[f64; 2]>> = h
            .iter()
            .map(|r| pt(&y, r.iteration, r.max_planarity))
            .collect();
        let en: Vec<Option<[f64; 2]>> = h.iter().map(|r| pt(&y2, r.iteration, r.energy)).collect();
        let (_, _, xstep) = nice_range(0.0, it_max);
        let xstep = xstep.max(1.0);
        let x_ticks = (0..=(it_max / xstep).floor() as usize)
            .map(|k| Tick {
                pos: round1(x.map(k as f64 * xstep).unwrap_or(Self::LEFT)),
                label: fmt_num(k as f64 * xstep),
            })
            .collect();
        Some(Plot {
            width: Self::W,
            height: Self::H,
            left: Self::LEFT,
            right: Self::RIGHT,
            top: Self::TOP,
            bottom: Self::BOTTOM,
            x_ticks,
            y_ticks: y.as_ref().map_or_else(Vec::new, Axis::ticks),
            y2_ticks: y2.as_ref().map_or_else(Vec::new, Axis::ticks),
            planarity_path: svg_path(&pl),
            planarity_points: pl
                .iter()
                .flatten()
                .map(|p| [round1(p[0]), round1(p[1])])
                .collect(),
            energy_path: svg_path(&en),
            tolerance_y: tol.and_then(|t| y.as_ref()?.map(t)).map(round1),
            tolerance_label: tol.map_or(String::new(), |t| format!("tolerance {}", fmt_num(t))),
            energy_log: y2.as_ref().is_some_and(|a| a.log),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quality::Stats;
    use crate::report::{Miss, PanelSummary, SheetSummary};
    use crate::solver::IterationRecord;

    fn history(n: usize, from: f64, to: f64) -> Vec<IterationRecord> {
        (1..=n)
            .map(|i| {
                let t = i as f64 / n as f64;
                let p = 10f64.powf(from.log10() + (to.log10() - from.log10()) * t);
                IterationRecord {
                    iteration: i,
                    max_planarity: p,
                    max_conical: None,
                    energy: 50.0 * p.sqrt(),
                    seconds: 0.04,
                }
            })
            .collect()
    }

    fn sample(ok: bool) -> Report {
        let st = |max: f64| Stats {
            max,
            mean: max / 4.0,
            p95: max / 2.0,
        };
        let mut r = Report {
            tool: "panelize 0.1.0".into(),
            job: "canopy".into(),
            model: "pq".into(),
            units: "mm".into(),
            surface: "builtin wave 12000 × 8000 mm".into(),
            vertices: 441,
            faces: 400,
            ok,
            for_fabrication: ok,
            utilisation: 0.71,
            ..Default::default()
        };
        r.figures
            .insert("planarity".into(), st(if ok { 8e-7 } else { 3.2e-4 }));
        r.initial_figures.insert("planarity".into(), st(1.2e-2));
        r.figures.insert("closeness".into(), st(4e-4));
        r.tolerances.insert("planarity".into(), 1e-5);
        r.tolerances.insert("closeness_mean".into(), 1e-3);
        if !ok {
            r.misses.push(Miss {
                figure: "planarity".into(),
                statistic: "max".into(),
                value: 3.2e-4,
                tolerance: 1e-5,
            });
        }
        r.levels.push(Level {
            level: 0,
            faces: 100,
            history: history(15, 1e-2, 1e-4),
            termination: "max_iterations".into(),
        });
        r.levels.push(Level {
            level: 1,
            faces: 400,
            history: history(15, 2e-3, 8e-7),
            termination: "converged".into(),
        });
        r.sheets.push(SheetSummary {
            sheet: 1,
            width: 3210.0,
            height: 2250.0,
            parts: 20,
            utilisation: 0.8,
        });
        for i in 0..150 {
            r.panels.push(PanelSummary {
                id: format!("P-{}-{}", i / 10, i % 10),
                face: i,
                area: 9.0e5 + i as f64,
                planarity: 1e-7 * (1 + i % 13) as f64,
                flatten_deviation: 0.01,
                sheet: 1,
            });
        }
        r.files = vec!["report.json".into(), "panels.csv".into()];
        r.previews = vec!["previews/model-planarity.png".into()];
        r.timings.insert("solve".into(), 1.25);
        r
    }

    #[test]
    fn failed_run_names_the_missed_figure() {
        let html = render_report_html(&sample(false)).unwrap();
        assert!(html.contains("NOT FOR FABRICATION"));
        assert!(html.contains("tolerances missed"));
        assert!(html.contains("planarity"));
        assert!(html.contains("3.20e-4"), "measured value shown");
        assert!(html.contains("32.0× the tolerance"), "factor shown");
        assert!(!html.contains("class=\"banner ok\""));
    }

    #[test]
    fn good_run_shows_ok_and_lists_worst_panels() {
        let html = render_report_html(&sample(true)).unwrap();
        assert!(html.contains("class=\"banner ok\""));
        assert!(!html.contains("NOT FOR FABRICATION"));
        assert!(html.contains("worst 100 of 150"));
        assert!(html.contains("panels.csv"));
        assert_eq!(html.matches("<tr class=\"panel").count(), 100);
        assert!(html.contains("<svg"));
    }

    #[test]
    fn no_sheets_and_empty_history_render() {
        let mut r = sample(true);
        r.sheets.clear();
        r.panels.clear();
        for l in &mut r.levels {
            l.history.clear();
        }
        r.timings.clear();
        let html = render_report_html(&r).unwrap();
        assert!(html.contains("No stock sheets"));
        assert!(html.contains("No iterations recorded"));
        assert!(!html.contains("<path d="));
        render_report_html(&Report::default()).unwrap();
    }

    #[test]
    fn page_is_offline_and_escaped() {
        let mut r = sample(false);
        r.job = "<script>alert(1)</script>".into();
        r.previews.push("https://example.com/x.png".into());
        r.files.push("http://example.com/y".into());
        r.levels[0].history[3].max_planarity = f64::NAN;
        r.levels[1].history[2].energy = -1.0;
        let html = render_report_html(&r).unwrap();
        assert!(!html.contains("http://") && !html.contains("https://"));
        assert!(!html.contains("<script>alert"));
        assert!(!html.contains("<link") && !html.contains("src=\"http"));
    }

    #[test]
    fn same_report_same_page_and_nan_panels_first() {
        let mut r = sample(true);
        r.panels[77].planarity = f64::NAN;
        let a = render_report_html(&r).unwrap();
        assert_eq!(a, render_report_html(&r).unwrap());
        let first_row = a.split("<tr class=\"panel").nth(1).unwrap();
        assert!(
            first_row.starts_with(" fail"),
            "a NaN panel fails the tolerance"
        );
        assert!(first_row.contains("P-7-7") && first_row.contains("NaN"));
    }

    #[test]
    fn numbers_read_well() {
        assert_eq!(fmt_num(1e-5), "1e-5");
        assert_eq!(fmt_num(3.2e-4), "3.20e-4");
        assert_eq!(fmt_num(0.0123), "0.0123");
        assert_eq!(fmt_num(1234.56), "1235");
        assert_eq!(fmt_num(0.5), "0.5");
        assert_eq!(fmt_num(0.0), "0");
        assert_eq!(fmt_num(f64::NAN), "NaN");
        assert_eq!(fmt_num(2.5e7), "2.50e7");
        assert_eq!(
            fmt_column(&[0.0052, 0.004, f64::NAN]),
            ["0.00520", "0.00400", "NaN"]
        );
        assert_eq!(
            fmt_column(&[0.039, 3.9e-6, 0.0]),
            ["3.90e-2", "3.90e-6", "0"]
        );
        assert_eq!(fmt_column(&[0.389, 0.38]), ["0.389", "0.380"]);
        assert_eq!(fmt_column(&[3210.0, 2250.0]), ["3210", "2250"]);
        assert_eq!(miss_factor(2e-5, 1e-5), "2.00× the tolerance");
        assert_eq!(miss_factor(1.0, 0.0), "over by 1");
    }
}
