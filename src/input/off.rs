//! Object File Format: `OFF`, counts, vertex lines, face lines `n i0 i1 ...` (0-based).

use super::{InputError, ParsedMesh, coordinate};
use crate::math::Vec3;
use crate::mesh::PolyMesh;
use std::path::Path;

/// Parses OFF text; `file` is only used in error messages. OFF is a stream of
/// whitespace-separated tokens, so a face may span several lines (as real files do).
pub fn parse_off(text: &str, file: &Path) -> Result<ParsedMesh, InputError> {
    let err = |line: usize, message: String| InputError::Syntax {
        file: file.to_path_buf(),
        line,
        message,
    };
    let mut tokens = text
        .lines()
        .enumerate()
        .flat_map(|(k, l)| {
            l.split('#')
                .next()
                .unwrap_or("")
                .split_whitespace()
                .map(move |t| (k + 1, t))
        })
        .peekable();
    let last_line = text.lines().count().max(1);
    let (hl, header) = tokens
        .next()
        .ok_or_else(|| err(1, "empty file; expected the OFF header".into()))?;
    if header != "OFF" {
        return Err(err(
            hl,
            format!("first token must be 'OFF', found '{header}'"),
        ));
    }
    let mut count = |what: &str| -> Result<(usize, usize), InputError> {
        let (l, t) = tokens
            .next()
            .ok_or_else(|| err(last_line, format!("file ends before the {what}")))?;
        let n = t
            .parse()
            .map_err(|_| err(l, format!("{what} '{t}' is not a non-negative integer")))?;
        Ok((l, n))
    };
    let (count_line, nv) = count("vertex count")?;
    let (_, nf) = count("face count")?;
    let _edges = count("edge count")?;
    let mut vertices = Vec::with_capacity(nv.min(1 << 24));
    for k in 0..nv {
        let line = tokens.peek().map(|t| t.0).ok_or_else(|| {
            err(
                last_line,
                format!("file ends after {k} of {nv} vertices (counts on line {count_line})"),
            )
        })?;
        let mut xyz = (0..3).map(|_| tokens.next().map(|t| t.1));
        vertices.push(Vec3::new(
            coordinate(xyz.next().flatten(), file, line, "vertex")?,
            coordinate(xyz.next().flatten(), file, line, "vertex")?,
            coordinate(xyz.next().flatten(), file, line, "vertex")?,
        ));
    }
    let mut faces = Vec::with_capacity(nf.min(1 << 24));
    let mut face_lines = Vec::with_capacity(nf.min(1 << 24));
    for k in 0..nf {
        let (l, t) = tokens.next().ok_or_else(|| {
            err(
                last_line,
                format!("file ends after {k} of {nf} faces (counts on line {count_line})"),
            )
        })?;
        let n: usize = t.parse().map_err(|_| {
            err(
                l,
                format!("face must start with its vertex count, found '{t}'"),
            )
        })?;
        if n < 3 {
            return Err(err(
                l,
                format!("face has {n} corners; a face needs at least 3"),
            ));
        }
        let mut face = Vec::with_capacity(n.min(64));
        for _ in 0..n {
            let (tl, tok) = tokens
                .next()
                .ok_or_else(|| err(l, format!("face announces {n} vertices but the file ends")))?;
            let i: usize = tok.parse().map_err(|_| {
                err(
                    tl,
                    format!("vertex index '{tok}' is not a non-negative integer"),
                )
            })?;
            if i >= nv {
                return Err(err(
                    tl,
                    format!(
                        "face uses vertex {i}, but the file has {nv} vertices (OFF indices start at 0)"
                    ),
                ));
            }
            face.push(i);
        }
        faces.push(face);
        face_lines.push(l);
    }
    Ok(ParsedMesh {
        mesh: PolyMesh::new(vertices, faces),
        face_lines,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_small_off() {
        let p = parse_off(
            "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n",
            Path::new("a.off"),
        )
        .unwrap();
        assert_eq!(p.mesh.faces, vec![vec![0, 1, 2, 3]]);
        assert_eq!(p.face_lines, vec![7]);
        let p = parse_off(
            "OFF 4 1 0\n0 0 0 1 0 0\n1 1 0\n0 1 0\n4 0\n1\n2 3\n",
            Path::new("a.off"),
        )
        .unwrap();
        assert_eq!(p.mesh.faces, vec![vec![0, 1, 2, 3]]);
    }

    #[test]
    fn bad_index_names_line() {
        let e = parse_off(
            "OFF\n3 1 0\n0 0 0\n1 0 0\n1 1 0\n3 0 1 5\n",
            Path::new("a.off"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.starts_with("a.off:6:"), "{e}");
    }
}
