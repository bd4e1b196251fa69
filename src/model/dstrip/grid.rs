//! The rows of a given quad mesh as the curves of a D-strip model (the paper's Figure 11: a PQ
//! mesh is a discrete D-strip model). Any quad mesh whose quads can be labelled `(i, j)` by
//! walking across edges qualifies, in any vertex and face order, with a ragged boundary too:
//! face 0 fixes the labels (its first corner is `(0, 0)`, its first edge runs along a row, its
//! last corner is `(0, 1)`), and every quad across an edge continues the grid. A row is the
//! vertices of equal `j` in order of `i`, a column those of equal `i`.

use super::init::{StripInitError, fit_curve, fit_curve_over};
use super::{MIN_CONTROL_POINTS, Strip, StripModel};
use crate::math::Real;
use crate::mesh::PolyMesh;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, VecDeque};

/// Which family of a quad mesh's lines become the curves of the strips.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Along {
    /// The lines through face 0's first edge and the ones parallel to it.
    #[default]
    Rows,
    /// The lines across them.
    Columns,
}

/// How much of a quad mesh the strips start on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Cover {
    /// Its largest block of whole quads, every strip over the whole parameter range
    /// ([`from_block`]).
    #[default]
    Block,
    /// Every quad: each unbroken run of quads between two lines is a strip over its own
    /// parameter range ([`from_runs`]).
    All,
}

/// Grid label `(i, j)` of every vertex of a quad mesh (`None` for a vertex no face uses), found by walking from face 0 across
/// shared edges. Fails, naming the face and vertex, where the quads are no grid: a face that is
/// not a quad, an inner vertex not met by four quads, a vertex that the walk reaches at two
/// different labels (a closed band, or a singular vertex), two vertices at one label (the mesh
/// overlaps itself), or a face that no walk from face 0 reaches.
pub fn label_quads(mesh: &PolyMesh) -> Result<Vec<Option<[i64; 2]>>, StripInitError> {
    let bad = |m: String| Err(StripInitError::Grid(m));
    if mesh.faces.is_empty() {
        return bad("the quad mesh has no faces".into());
    }
    if let Some((f, face)) = mesh.faces.iter().enumerate().find(|(_, f)| f.len() != 4) {
        return bad(format!(
            "face {f} has {} vertices; only quads can be labelled as a grid of rows",
            face.len()
        ));
    }
    let edges = mesh.edge_faces();
    let boundary = mesh.boundary_vertices();
    let mut faces_at = vec![0usize; mesh.vertices.len()];
    for f in &mesh.faces {
        for &v in f {
            faces_at[v] += 1;
        }
    }
    if let Some(v) =
        (0..mesh.vertices.len()).find(|&v| !boundary[v] && faces_at[v] != 4 && faces_at[v] > 0)
    {
        return bad(format!(
            "vertex {v} is an inner vertex met by {} quads, not 4: the rows of the mesh end or \
             branch there, so they cannot become strip curves; remesh it as one grid of quads",
            faces_at[v]
        ));
    }
    if let Some(v) = (0..mesh.vertices.len()).find(|&v| boundary[v] && faces_at[v] > 3) {
        return bad(format!(
            "vertex {v} on the boundary is met by {} quads (at most 3 in a grid): the rows of the \
             mesh branch there; remesh it as one grid of quads",
            faces_at[v]
        ));
    }
    let mut label: Vec<Option<[i64; 2]>> = vec![None; mesh.vertices.len()];
    let f0 = &mesh.faces[0];
    for (v, l) in f0.iter().zip([[0, 0], [1, 0], [1, 1], [0, 1]]) {
        label[*v] = Some(l);
    }
    let mut done = vec![false; mesh.faces.len()];
    done[0] = true;
    let mut queue = VecDeque::from([0usize]);
    while let Some(f) = queue.pop_front() {
        let face = &mesh.faces[f];
        for k in 0..4 {
            let (a, b) = (face[k], face[(k + 1) % 4]);
            // The corner of `f` next to `a` across the face: the step away from it crosses
            // the edge `a b`.
            let d = face[(k + 3) % 4];
            let key = (a.min(b), a.max(b));
            for &g in edges.get(&key).map_or(&[][..], Vec::as_slice) {
                if done[g] {
                    continue;
                }
                let gf = &mesh.faces[g];
                let Some(m) = gf.iter().position(|&x| x == b) else {
                    continue;
                };
                let (la, lb, ld) = (
                    label[a].expect("labelled"),
                    label[b].expect("labelled"),
                    label[d].expect("labelled"),
                );
                let step = [la[0] - ld[0], la[1] - ld[1]];
                // `g` runs b → a → (next to a) → (next to b), the edge reversed.
                let next = [
                    (gf[(m + 2) % 4], [la[0] + step[0], la[1] + step[1]]),
                    (gf[(m + 3) % 4], [lb[0] + step[0], lb[1] + step[1]]),
                ];
                for (v, l) in next {
                    match label[v] {
                        None => label[v] = Some(l),
                        Some(old) if old != l => {
                            return bad(format!(
                                "walking across the edges from face 0, vertex {v} of face {g} is \
                                 reached both at grid position ({}, {}) and at ({}, {}): the quads \
                                 close into a band or meet at an irregular vertex, so they are no \
                                 grid of rows; cut the mesh open there",
                                old[0], old[1], l[0], l[1]
                            ));
                        }
                        Some(_) => {}
                    }
                }
                done[g] = true;
                queue.push_back(g);
            }
        }
    }
    if let Some(f) = done.iter().position(|d| !d) {
        return bad(format!(
            "face {f} is not connected to face 0 across shared edges; give one connected grid of quads"
        ));
    }
    let mut at: HashMap<[i64; 2], usize> = HashMap::new();
    for (v, l) in label.iter().enumerate() {
        let Some(l) = *l else { continue };
        if let Some(w) = at.insert(l, v) {
            return bad(format!(
                "vertices {w} and {v} both sit at grid position ({}, {}): the quads overlap \
                 themselves when laid out as a grid (a spiral or a wrapped sheet)",
                l[0], l[1]
            ));
        }
    }
    Ok(label)
}

/// The vertex lines of `along` of a labelled quad mesh, in order across them: each a list of
/// vertex indices in order along it. Every line must be one unbroken run of mesh edges.
pub fn lines(
    mesh: &PolyMesh,
    labels: &[Option<[i64; 2]>],
    along: Along,
) -> Result<Vec<Vec<usize>>, StripInitError> {
    let (pos, line) = match along {
        Along::Rows => (0, 1),
        Along::Columns => (1, 0),
    };
    let mut by_line: std::collections::BTreeMap<i64, Vec<(i64, usize)>> = Default::default();
    for (v, l) in labels.iter().enumerate() {
        let Some(l) = l else { continue };
        by_line.entry(l[line]).or_default().push((l[pos], v));
    }
    let edges = mesh.edge_faces();
    let name = match along {
        Along::Rows => "row",
        Along::Columns => "column",
    };
    let mut out = Vec::with_capacity(by_line.len());
    for (k, (_, mut vs)) in by_line.into_iter().enumerate() {
        vs.sort_unstable();
        for w in vs.windows(2) {
            let ((p, a), (q, b)) = (w[0], w[1]);
            if q != p + 1 || !edges.contains_key(&(a.min(b), a.max(b))) {
                return Err(StripInitError::Grid(format!(
                    "{name} {k} of the quad mesh breaks between vertex {a} and vertex {b} (no \
                     edge joins them: a hole or a notch in the boundary), so it cannot become one \
                     strip curve; fill the gap or cut the mesh there"
                )));
            }
        }
        if vs.len() < 2 {
            return Err(StripInitError::Grid(format!(
                "{name} {k} of the quad mesh has a single vertex"
            )));
        }
        out.push(vs.into_iter().map(|(_, v)| v).collect());
    }
    if out.len() < 2 {
        return Err(StripInitError::Size(format!(
            "the quad mesh has a single {name}; a strip needs two curves"
        )));
    }
    Ok(out)
}

/// The part of a labelled quad mesh that becomes strips: lines `first..=last` of the family
/// `along` (in order across them), each between positions `from..=to` along it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Block {
    /// First and last line.
    pub lines: [usize; 2],
    /// First and last position along the lines (grid label).
    pub span: [i64; 2],
}

/// The largest block of whole quads (most faces) in a labelled quad mesh: where the lines differ
/// in extent (a ragged boundary) every strip of the block still runs across the mesh's own quads
/// from end to end, its rulings on the mesh's cross edges, as a D-strip model needs (all strips
/// share the curves' parameter range). Lines cover contiguous ranges ([`lines`]); a quad
/// missing inside the block (a hole) is an error naming its grid position.
pub fn largest_block(
    mesh: &PolyMesh,
    labels: &[Option<[i64; 2]>],
    along: Along,
    rows: &[Vec<usize>],
) -> Result<Block, StripInitError> {
    let pos = match along {
        Along::Rows => 0,
        Along::Columns => 1,
    };
    let range: Vec<[i64; 2]> = rows
        .iter()
        .map(|r| {
            let at = |v: usize| labels[v].expect("on a line")[pos];
            [at(r[0]), at(r[r.len() - 1])]
        })
        .collect();
    let mut best: Option<(i64, Block)> = None;
    for first in 0..range.len() {
        let (mut lo, mut hi) = (range[first][0], range[first][1]);
        for (last, r) in range.iter().enumerate().skip(first + 1) {
            lo = lo.max(r[0]);
            hi = hi.min(r[1]);
            if hi <= lo {
                break;
            }
            let faces = (last - first) as i64 * (hi - lo);
            if best.is_none_or(|(b, _)| faces > b) {
                best = Some((
                    faces,
                    Block {
                        lines: [first, last],
                        span: [lo, hi],
                    },
                ));
            }
        }
    }
    let Some((_, block)) = best else {
        return Err(StripInitError::Grid(
            "no two neighbouring lines of the quad mesh overlap, so no strip runs between them"
                .into(),
        ));
    };
    // Every quad of the block is there (a hole keeps its corner lines whole).
    let mut cells = std::collections::HashSet::new();
    for f in &mesh.faces {
        let l: Vec<[i64; 2]> = f.iter().filter_map(|&v| labels[v]).collect();
        let lo = [
            l.iter().map(|x| x[0]).min().unwrap_or(0),
            l.iter().map(|x| x[1]).min().unwrap_or(0),
        ];
        cells.insert(lo);
    }
    let line_label = |k: usize| labels[rows[k][0]].expect("on a line")[1 - pos];
    for k in block.lines[0]..block.lines[1] {
        let across = line_label(k).min(line_label(k + 1));
        for at in block.span[0]..block.span[1] {
            let mut cell = [0; 2];
            cell[pos] = at;
            cell[1 - pos] = across;
            if !cells.contains(&cell) {
                return Err(StripInitError::Grid(format!(
                    "the quad at grid position ({}, {}) is missing between lines {k} and {} (a \
                     hole in the mesh), so the strip there has no quads to start from; fill the hole",
                    cell[0],
                    cell[1],
                    k + 1
                )));
            }
        }
    }
    Ok(block)
}

/// One curve of a quad mesh's strips: an unbroken run of a vertex line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LineRun {
    /// Grid label across the lines.
    pub line: i64,
    /// Grid positions along the line of the run's first and last vertex.
    pub span: [i64; 2],
    /// The vertices in order along it.
    pub vertices: Vec<usize>,
}

/// One strip of a quad mesh: an unbroken run of quads between two neighbouring lines.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct QuadRun {
    /// The runs (indices into the [`LineRun`] list) of its two lines, the lower label first.
    pub runs: [usize; 2],
    /// Grid positions along the lines of its first and last ruling (quads `from..to`).
    pub span: [i64; 2],
}

/// The strips of a labelled quad mesh along `along`: every unbroken run of each vertex line
/// (a line broken by a notch or a hole is two runs), and every unbroken run of quads between
/// two neighbouring lines, which lies within one run of each. Every quad of the mesh is in
/// exactly one quad run.
pub fn runs(
    mesh: &PolyMesh,
    labels: &[Option<[i64; 2]>],
    along: Along,
) -> Result<(Vec<LineRun>, Vec<QuadRun>), StripInitError> {
    let (pos, line) = match along {
        Along::Rows => (0, 1),
        Along::Columns => (1, 0),
    };
    let edges = mesh.edge_faces();
    let mut by_line: std::collections::BTreeMap<i64, Vec<(i64, usize)>> = Default::default();
    for (v, l) in labels.iter().enumerate() {
        let Some(l) = l else { continue };
        by_line.entry(l[line]).or_default().push((l[pos], v));
    }
    let mut line_runs: Vec<LineRun> = Vec::new();
    for (&label, vs) in by_line.iter_mut() {
        vs.sort_unstable();
        let mut start = 0;
        for k in 1..=vs.len() {
            let broken = k == vs.len() || {
                let ((p, a), (q, b)) = (vs[k - 1], vs[k]);
                q != p + 1 || !edges.contains_key(&(a.min(b), a.max(b)))
            };
            if broken {
                if k - start >= 2 {
                    line_runs.push(LineRun {
                        line: label,
                        span: [vs[start].0, vs[k - 1].0],
                        vertices: vs[start..k].iter().map(|&(_, v)| v).collect(),
                    });
                }
                start = k;
            }
        }
    }
    // The quads by their lower corner's label: (across, along) → present.
    let mut cells: std::collections::BTreeMap<i64, Vec<i64>> = Default::default();
    for f in &mesh.faces {
        let l: Vec<[i64; 2]> = f.iter().filter_map(|&v| labels[v]).collect();
        let lo = |c: usize| l.iter().map(|x| x[c]).min().unwrap_or(0);
        cells.entry(lo(line)).or_default().push(lo(pos));
    }
    let run_at = |label: i64, p: i64| {
        line_runs
            .iter()
            .position(|r| r.line == label && r.span[0] <= p && p <= r.span[1])
    };
    let mut quad_runs = Vec::new();
    for (&across, ps) in cells.iter_mut() {
        ps.sort_unstable();
        ps.dedup();
        let mut start = 0;
        for k in 1..=ps.len() {
            if k < ps.len() && ps[k] == ps[k - 1] + 1 {
                continue;
            }
            let span = [ps[start], ps[k - 1] + 1];
            let found = [across, across + 1]
                .map(|l| run_at(l, span[0]).filter(|&r| line_runs[r].span[1] >= span[1]));
            let [Some(a), Some(b)] = found else {
                return Err(StripInitError::Grid(format!(
                    "the quads at grid positions {}..{} between lines {across} and {} have no \
                     unbroken mesh edges along one of their sides; the mesh is no grid of quads \
                     there",
                    span[0],
                    span[1],
                    across + 1
                )));
            };
            quad_runs.push(QuadRun { runs: [a, b], span });
            start = k;
        }
    }
    if quad_runs.is_empty() {
        return Err(StripInitError::Grid(
            "no two neighbouring lines of the quad mesh share a quad, so no strip runs between them"
                .into(),
        ));
    }
    Ok((line_runs, quad_runs))
}

/// An initial strip model from a quad mesh and how much of it the strips cover.
#[derive(Debug, Clone)]
pub struct QuadStart {
    /// The curves.
    pub model: StripModel,
    /// Quads of the mesh the strips start on, and all quads.
    pub quads: [usize; 2],
}

/// The initial strip model of a quad mesh: every unbroken run of a line of `along`
/// ([`runs`]) is a curve, every unbroken run of quads between two lines a strip over its own
/// range, so the strips start on every quad of the mesh. All curves share one uniform basis
/// over the mesh's whole extent along the lines, with `control` control points, grid position
/// `p` at parameter `(p − p_min) / (p_max − p_min)` (the mesh's cross lines are the rulings of
/// the initial strips). Each run is fitted over its own range; control points whose support
/// misses it are copies of the nearest fitted one (they take no part in the model).
pub fn from_runs(
    mesh: &PolyMesh,
    along: Along,
    control: usize,
) -> Result<QuadStart, StripInitError> {
    let labels = label_quads(mesh)?;
    let (line_runs, quad_runs) = runs(mesh, &labels, along)?;
    let pos = match along {
        Along::Rows => 0,
        Along::Columns => 1,
    };
    let p0 = line_runs.iter().map(|r| r.span[0]).min().unwrap_or(0);
    let p1 = line_runs.iter().map(|r| r.span[1]).max().unwrap_or(1);
    let width = (p1 - p0).max(1) as Real;
    let at = |p: i64| (p - p0) as Real / width;
    let control = control.max(MIN_CONTROL_POINTS);
    // Only runs that bound a strip become curves.
    let mut curve_of = vec![None; line_runs.len()];
    let mut curves = Vec::new();
    for (r, run) in line_runs.iter().enumerate() {
        if !quad_runs.iter().any(|q| q.runs.contains(&r)) {
            continue;
        }
        let (pts, ts): (Vec<_>, Vec<Real>) = run
            .vertices
            .iter()
            .map(|&v| (mesh.vertices[v], at(labels[v].expect("on a line")[pos])))
            .unzip();
        curve_of[r] = Some(curves.len());
        curves.push(fit_curve_over(
            &pts,
            &ts,
            control,
            [at(run.span[0]), at(run.span[1])],
        ));
    }
    let strips = quad_runs
        .iter()
        .map(|q| Strip {
            a: curve_of[q.runs[0]].expect("a strip's run"),
            b: curve_of[q.runs[1]].expect("a strip's run"),
            range: [at(q.span[0]), at(q.span[1])],
        })
        .collect();
    let quads = quad_runs
        .iter()
        .map(|q| (q.span[1] - q.span[0]) as usize)
        .sum();
    Ok(QuadStart {
        model: StripModel { curves, strips },
        quads: [quads, mesh.faces.len()],
    })
}

/// The initial strip model of a quad mesh's lines `along`, covering `cover` of it.
pub fn from_quad_lines(
    mesh: &PolyMesh,
    along: Along,
    control: usize,
    cover: Cover,
) -> Result<QuadStart, StripInitError> {
    match cover {
        Cover::Block => from_block(mesh, along, control),
        Cover::All => from_runs(mesh, along, control),
    }
}

/// The initial strip model of a quad mesh: the lines of `along` of its largest block of whole
/// quads ([`largest_block`]), each fitted with `control` control points, the vertex at position
/// `p` of the block's span `[p0, p1]` at parameter `(p − p0) / (p1 − p0)`: the mesh's cross
/// lines are the rulings of the initial strips.
pub fn from_block(
    mesh: &PolyMesh,
    along: Along,
    control: usize,
) -> Result<QuadStart, StripInitError> {
    let labels = label_quads(mesh)?;
    let rows = lines(mesh, &labels, along)?;
    let block = largest_block(mesh, &labels, along, &rows)?;
    let pos = match along {
        Along::Rows => 0,
        Along::Columns => 1,
    };
    let [p0, p1] = block.span;
    let curves = rows[block.lines[0]..=block.lines[1]]
        .iter()
        .map(|row| {
            let (pts, ts): (Vec<_>, Vec<Real>) = row
                .iter()
                .filter_map(|&v| {
                    let p = labels[v].expect("on a line")[pos];
                    (p0..=p1)
                        .contains(&p)
                        .then(|| (mesh.vertices[v], (p - p0) as Real / (p1 - p0) as Real))
                })
                .unzip();
            fit_curve(&pts, &ts, control.max(MIN_CONTROL_POINTS))
        })
        .collect();
    let quads = (block.lines[1] - block.lines[0]) * (p1 - p0) as usize;
    Ok(QuadStart {
        model: StripModel::full(curves),
        quads: [quads, mesh.faces.len()],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Vec3;

    /// A grid of `rows × cols` quads with faces in a shuffled order and vertex order reversed,
    /// minus the faces `skip` (row, column).
    fn grid(rows: usize, cols: usize, skip: &[(usize, usize)]) -> PolyMesh {
        let mut m = PolyMesh::from_grid(rows, cols, |r, c| {
            Vec3::new(c as Real, r as Real, 0.1 * (c * r) as Real)
        });
        m.grid = None;
        let keep: Vec<Vec<usize>> = (0..rows)
            .flat_map(|r| (0..cols).map(move |c| (r, c)))
            .filter(|rc| !skip.contains(rc))
            .map(|(r, c)| m.faces[r * cols + c].clone())
            .collect();
        m.faces = keep.into_iter().rev().collect();
        m
    }

    #[test]
    fn a_shuffled_grid_is_labelled_and_its_rows_found() {
        let m = grid(3, 5, &[]);
        let labels = label_quads(&m).unwrap();
        let rows = lines(&m, &labels, Along::Rows).unwrap();
        let cols = lines(&m, &labels, Along::Columns).unwrap();
        // Face 0 is the last grid face; its first edge runs along the grid's rows.
        assert_eq!(rows.len(), 4);
        assert_eq!(cols.len(), 6);
        for r in &rows {
            assert_eq!(r.len(), 6);
            let y = m.vertices[r[0]].y;
            assert!(r.iter().all(|&v| m.vertices[v].y == y));
        }
        let s = from_block(&m, Along::Columns, 6).unwrap();
        assert_eq!(s.model.curves.len(), 6);
        assert_eq!(s.model.control_count(), 6);
        assert_eq!(s.quads, [15, 15]);
    }

    #[test]
    fn a_ragged_boundary_gives_rows_of_different_lengths() {
        // Staircase corners: the first row lacks its first two quads, the last its last one.
        let m = grid(3, 5, &[(0, 0), (0, 1), (2, 4)]);
        let labels = label_quads(&m).unwrap();
        let mut lens: Vec<usize> = lines(&m, &labels, Along::Rows)
            .unwrap()
            .iter()
            .map(Vec::len)
            .collect();
        lens.sort_unstable();
        assert_eq!(lens, vec![4, 5, 6, 6]);
        // The largest block of whole quads: vertex rows 1..=3 over columns 0..=4 (8 quads;
        // rows 0..=2 over columns 2..=5 have 6).
        let s = from_block(&m, Along::Rows, 4).unwrap();
        assert_eq!(s.quads, [8, 12]);
        assert_eq!(s.model.curves.len(), 3);
    }

    #[test]
    fn where_the_quads_are_no_grid_the_error_names_it() {
        // A notch in the middle of a row.
        let m = grid(1, 5, &[(0, 2)]);
        let e = from_block(&m, Along::Rows, 4).unwrap_err().to_string();
        assert!(e.contains("not connected to face 0"), "{e}");
        let m = grid(2, 5, &[(0, 2)]);
        let e = from_block(&m, Along::Rows, 4).unwrap_err().to_string();
        assert!(e.contains("breaks between vertex"), "{e}");
        // A hole of one quad keeps its lines whole.
        let m = grid(3, 3, &[(1, 1)]);
        let e = from_block(&m, Along::Rows, 4).unwrap_err().to_string();
        assert!(e.contains("is missing between lines"), "{e}");
        // A triangle.
        let mut m = grid(2, 2, &[]);
        m.faces[1].pop();
        let e = label_quads(&m).unwrap_err().to_string();
        assert!(e.contains("face 1 has 3 vertices"), "{e}");
        // A closed band: the last column's vertices welded to the first.
        let mut m = grid(2, 4, &[]);
        for f in &mut m.faces {
            for v in f.iter_mut() {
                if *v % 5 == 4 {
                    *v -= 4;
                }
            }
        }
        let e = label_quads(&m).unwrap_err().to_string();
        assert!(e.contains("reached both at grid position"), "{e}");
    }

    #[test]
    fn runs_cover_every_quad_each_strip_over_its_own_range() {
        // The staircase: rows of 3, 5 and 4 quads (columns 2..5, 0..5, 0..4).
        let m = grid(3, 5, &[(0, 0), (0, 1), (2, 4)]);
        let s = from_quad_lines(&m, Along::Rows, 8, Cover::All).unwrap();
        assert_eq!(s.quads, [12, 12]);
        let model = &s.model;
        assert_eq!((model.curves.len(), model.strips()), (4, 3));
        let mut ranges: Vec<[Real; 2]> = model.strips.iter().map(|t| t.range).collect();
        ranges.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        assert_eq!(ranges, vec![[0.0, 0.8], [0.0, 1.0], [0.4, 1.0]]);
        // The curves pass through the mesh's vertices at their grid parameters.
        for t in &model.strips {
            for u in [t.range[0], t.range[1]] {
                let (a, b) = (model.eval(t.a, u).0, model.eval(t.b, u).0);
                let x = 5.0 * u;
                assert!(
                    (a.x - x).abs() < 1e-6 && (b.x - x).abs() < 1e-6,
                    "{a} {b} at {u}"
                );
                assert!(((b - a).norm() - (1.0 + (0.1 * x).powi(2)).sqrt()).abs() < 1e-6);
            }
        }
        // A hole: the row pair around it is two strips; a notch: the row is two curves.
        let s = from_quad_lines(&grid(3, 3, &[(1, 1)]), Along::Rows, 6, Cover::All).unwrap();
        assert_eq!(
            (s.quads, s.model.strips(), s.model.curves.len()),
            ([8, 8], 4, 4)
        );
        let s = from_quad_lines(&grid(2, 5, &[(0, 2)]), Along::Rows, 6, Cover::All).unwrap();
        assert_eq!(
            (s.quads, s.model.strips(), s.model.curves.len()),
            ([9, 9], 3, 4)
        );
        s.model.check_strips().unwrap();
        // A mesh whose strips all run over the whole range gives the plain model.
        let full = from_quad_lines(&grid(3, 5, &[]), Along::Rows, 8, Cover::All).unwrap();
        let block = from_quad_lines(&grid(3, 5, &[]), Along::Rows, 8, Cover::Block).unwrap();
        assert_eq!(full.model, block.model);
    }
}
