//! Reading meshes from files: OBJ and OFF, with errors that name the file and line.

mod obj;
mod off;

use crate::math::{Real, Vec3};
use crate::mesh::{MeshError, PolyMesh};
use std::path::{Path, PathBuf};

pub use obj::parse_obj;
pub use off::parse_off;

/// A problem with an input file, located as precisely as possible.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// File path as given.
        file: PathBuf,
        /// Underlying error.
        source: std::io::Error,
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
        let check = if quads {
            self.mesh.validate_quads()
        } else {
            self.mesh.validate()
        };
        match check {
            Ok(()) => Ok(self.mesh),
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

/// Reads an OBJ or OFF mesh (by extension), scaling coordinates by `scale`, and validates it.
pub fn read_mesh(path: &Path, scale: Real, quads: bool) -> Result<PolyMesh, InputError> {
    let text = std::fs::read_to_string(path).map_err(|source| InputError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    let mut parsed = match ext.as_deref() {
        Some("obj") => parse_obj(&text, path)?,
        Some("off") => parse_off(&text, path)?,
        _ => {
            return Err(InputError::UnknownFormat {
                file: path.to_path_buf(),
            });
        }
    };
    for v in &mut parsed.mesh.vertices {
        *v *= scale;
    }
    parsed.validated(path, quads)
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
        .map_err(|_| syntax(format!("{what}: '{t}' is not a number")))?;
    if !x.is_finite() {
        return Err(syntax(format!(
            "{what}: coordinate '{t}' is not finite; every coordinate must be a real number"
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
