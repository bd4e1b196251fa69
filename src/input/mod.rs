//! Reading meshes from files: OBJ and OFF, with errors that name the file and line.

mod obj;
mod off;
pub mod text;

use crate::math::{Real, Vec3};
use crate::mesh::{MeshError, PolyMesh};
use std::path::{Path, PathBuf};

pub use obj::parse_obj;
pub use off::parse_off;
pub use text::{ReadError, excerpt};

/// Largest mesh file read, in bytes (1 GiB): an OBJ of about ten million triangles with
/// normals and texture coordinates, far beyond any panel layout the solver can optimise
/// (`model::MAX_LAYOUT_FACES`), while the whole text still fits in memory next to the mesh.
pub const MAX_MESH_BYTES: u64 = 1 << 30;

/// Least width of a design surface or layout, mm: the smaller of the two largest sides of
/// its bounding box. A building surface is metres across; a mesh a millimetre wide is one in
/// another unit (or a drawing error), and below it the size-relative tolerances (vertices
/// closer than 1e-9 of the size are one vertex) stop telling its vertices apart.
pub const MIN_MESH_MM: Real = 1.0;

/// Largest side of a design surface or layout, mm (100 km).
pub const MAX_MESH_MM: Real = 1e8;

/// Farthest a designer's layout may lie from its design surface, as a fraction of the
/// surface's bounding-box diagonal (the gap between the two bounding boxes): a layout drawn
/// on the surface lies on it, give or take its facets.
pub const MAX_LAYOUT_GAP: Real = 0.1;

/// Refuses a mesh that is no building surface in the job's unit: narrower than
/// [`MIN_MESH_MM`] or larger than [`MAX_MESH_MM`] (after `surface.unit`, named `unit`).
pub fn check_building_size(file: &Path, mesh: &PolyMesh, unit: &str) -> Result<(), InputError> {
    let Some(b) = crate::math::Aabb::from_points(&mesh.vertices) else {
        return Ok(());
    };
    let d = b.max - b.min;
    let mut sides = [d.x, d.y, d.z];
    sides.sort_by(Real::total_cmp);
    let size = format!("{} × {} × {} mm", mm_text(d.x), mm_text(d.y), mm_text(d.z));
    let what = if sides[1] < MIN_MESH_MM {
        format!(
            "too small to be a building surface (its two largest sides must be at least {MIN_MESH_MM} mm)"
        )
    } else if sides[2] > MAX_MESH_MM {
        format!(
            "too large to be a building surface (at most {} km across)",
            MAX_MESH_MM / 1e6
        )
    } else {
        return Ok(());
    };
    Err(InputError::Placement {
        file: file.to_path_buf(),
        message: format!(
            "the mesh is {size} with surface.unit = \"{unit}\": {what}; check its coordinates, or give the unit they are in as surface.unit (mm, cm, m, in, ft)"
        ),
    })
}

/// Refuses a designer's layout that lies far from its design surface (bounding box
/// `surface`): the gap between the two boxes over [`MAX_LAYOUT_GAP`] of the surface's
/// diagonal.
pub fn check_layout_placement(
    file: &Path,
    layout: &PolyMesh,
    surface: &crate::math::Aabb,
    unit: &str,
) -> Result<(), InputError> {
    let Some(b) = crate::math::Aabb::from_points(&layout.vertices) else {
        return Ok(());
    };
    let gap = (0..3)
        .map(|k| {
            (b.min[k] - surface.max[k])
                .max(surface.min[k] - b.max[k])
                .max(0.0)
        })
        .map(|g| g * g)
        .sum::<Real>()
        .sqrt();
    let diag = surface.diagonal();
    if gap <= MAX_LAYOUT_GAP * diag {
        return Ok(());
    }
    let centre = |a: &crate::math::Aabb| (a.min + a.max) * 0.5;
    let (c, s) = (centre(&b), centre(surface));
    Err(InputError::Placement {
        file: file.to_path_buf(),
        message: format!(
            "the layout lies {} mm from the design surface (the gap between their bounding boxes; \
             the surface is {} mm across, centred at ({}, {}, {}) mm, the layout at ({}, {}, {}) \
             mm, with surface.unit = \"{unit}\"); a designer's layout must be drawn on the surface: \
             move it there, or check that both are in the same coordinates and unit",
            mm_text(gap),
            mm_text(diag),
            mm_text(s.x),
            mm_text(s.y),
            mm_text(s.z),
            mm_text(c.x),
            mm_text(c.y),
            mm_text(c.z),
        ),
    })
}

/// A length in mm for a message: whole millimetres in the range people read, else three
/// significant digits in scientific notation.
fn mm_text(x: Real) -> String {
    if x == 0.0 || (1.0..1e7).contains(&x.abs()) {
        format!("{x:.0}")
    } else {
        format!("{x:.2e}")
    }
}

/// A problem with an input file, located as precisely as possible.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file could not be read: missing, not a regular file, too large or not text.
    #[error("{file}: {source}")]
    Read {
        /// File path as given.
        file: PathBuf,
        /// What went wrong.
        source: ReadError,
    },
    /// A line could not be parsed.
    #[error("{file}:{line}: {message}")]
    Syntax {
        /// File path as given.
        file: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong and what to do.
        message: String,
    },
    /// The mesh parsed but is structurally unusable.
    #[error("{file}{}: {source}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Mesh {
        /// File path as given.
        file: PathBuf,
        /// Line of the offending face, when known.
        line: Option<usize>,
        /// The structural problem.
        source: MeshError,
    },
    /// The mesh is too small or too large to be a building surface in the job's unit, or
    /// lies far from the design surface it is a layout of.
    #[error("{file}: {message}")]
    Placement {
        /// File path as given.
        file: PathBuf,
        /// What is wrong, in lengths, and what to check.
        message: String,
    },
    /// The extension is neither `.obj` nor `.off`.
    #[error("{file}: unknown mesh format; use a .obj or .off file")]
    UnknownFormat {
        /// File path as given.
        file: PathBuf,
    },
}

/// A parsed mesh plus the source line of every face, so later checks can point at the line.
#[derive(Debug, Clone)]
pub struct ParsedMesh {
    /// The mesh (0-based indices).
    pub mesh: PolyMesh,
    /// 1-based source line of each face.
    pub face_lines: Vec<usize>,
}

impl ParsedMesh {
    /// Validates the mesh (quads only when `quads`), turning a problem into an error that names
    /// the file and, for face problems, the line.
    pub fn validated(self, file: &Path, quads: bool) -> Result<PolyMesh, InputError> {
        self.check(file, quads).map(|()| self.mesh)
    }

    /// The check of [`ParsedMesh::validated`], leaving the mesh in place.
    pub fn check(&self, file: &Path, quads: bool) -> Result<(), InputError> {
        let check = if quads {
            self.mesh.validate_quads()
        } else {
            self.mesh.validate()
        };
        match check {
            Ok(()) => Ok(()),
            Err(source) => {
                let face = match &source {
                    MeshError::TooFewVertices { face, .. }
                    | MeshError::IndexOutOfRange { face, .. }
                    | MeshError::RepeatedVertex { face, .. }
                    | MeshError::Degenerate { face }
                    | MeshError::NotQuad { face, .. } => Some(*face),
                    MeshError::NonManifoldEdge { faces, .. } => faces.last().copied(),
                    _ => None,
                };
                let line = face.and_then(|f| self.face_lines.get(f).copied());
                Err(InputError::Mesh {
                    file: file.to_path_buf(),
                    line,
                    source,
                })
            }
        }
    }
}

/// Mesh file formats, chosen by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshFormat {
    /// Wavefront OBJ (`.obj`).
    Obj,
    /// Object File Format (`.off`).
    Off,
}

impl MeshFormat {
    /// The format of `path` by its extension (any case).
    pub fn of(path: &Path) -> Result<MeshFormat, InputError> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("obj") => Ok(MeshFormat::Obj),
            Some("off") => Ok(MeshFormat::Off),
            _ => Err(InputError::UnknownFormat {
                file: path.to_path_buf(),
            }),
        }
    }

    /// Parses mesh text of this format; `file` is only used in messages.
    pub fn parse(self, text: &str, file: &Path) -> Result<ParsedMesh, InputError> {
        match self {
            MeshFormat::Obj => parse_obj(text, file),
            MeshFormat::Off => parse_off(text, file),
        }
    }
}

/// Reads an OBJ or OFF mesh (by extension), scaling coordinates by `scale`, and validates it.
/// Only regular files of at most [`MAX_MESH_BYTES`] are read.
pub fn read_mesh(path: &Path, scale: Real, quads: bool) -> Result<PolyMesh, InputError> {
    read_mesh_with(path, scale, quads, |_| ()).map(|(mesh, ())| mesh)
}

/// As [`read_mesh`], running `then` on the parsed mesh on a second thread while it is
/// validated (building a large design mesh's search structure takes as long as checking it).
/// `then` must not assume the mesh valid; its result is returned only when the mesh is.
pub fn read_mesh_with<T: Send>(
    path: &Path,
    scale: Real,
    quads: bool,
    then: impl FnOnce(&PolyMesh) -> T + Send,
) -> Result<(PolyMesh, T), InputError> {
    let parsed = parse_mesh_file(path, scale)?;
    let (checked, made) = std::thread::scope(|scope| {
        let made = scope.spawn(|| then(&parsed.mesh));
        (parsed.check(path, quads), made.join())
    });
    checked?;
    // A panic in `then` is its own, not the input's: raised again here.
    let made = made.unwrap_or_else(|e| std::panic::resume_unwind(e));
    Ok((parsed.mesh, made))
}

/// The mesh of `path` parsed and scaled, not yet validated.
fn parse_mesh_file(path: &Path, scale: Real) -> Result<ParsedMesh, InputError> {
    let format = MeshFormat::of(path)?;
    let text = text::read_text_file(
        path,
        MAX_MESH_BYTES,
        "a mesh file",
        "simplify or split the mesh",
    )
    .map_err(|source| InputError::Read {
        file: path.to_path_buf(),
        source,
    })?;
    let mut parsed = format.parse(&text, path)?;
    for v in &mut parsed.mesh.vertices {
        *v *= scale;
    }
    Ok(parsed)
}

/// Parses one coordinate, rejecting NaN and infinities.
fn coordinate(
    token: Option<&str>,
    file: &Path,
    line: usize,
    what: &str,
) -> Result<Real, InputError> {
    let syntax = |message: String| InputError::Syntax {
        file: file.to_path_buf(),
        line,
        message,
    };
    let t =
        token.ok_or_else(|| syntax(format!("{what} has too few coordinates; expected x y z")))?;
    let x: Real = t
        .parse()
        .map_err(|_| syntax(format!("{what}: '{}' is not a number", excerpt(t))))?;
    if !x.is_finite() {
        return Err(syntax(format!(
            "{what}: coordinate '{}' is not finite; every coordinate must be a real number",
            excerpt(t)
        )));
    }
    Ok(x)
}

/// Parses `x y z` from the tokens.
fn point<'a>(
    tokens: &mut impl Iterator<Item = &'a str>,
    file: &Path,
    line: usize,
    what: &str,
) -> Result<Vec3, InputError> {
    Ok(Vec3::new(
        coordinate(tokens.next(), file, line, what)?,
        coordinate(tokens.next(), file, line, what)?,
        coordinate(tokens.next(), file, line, what)?,
    ))
}
