//! Object File Format: `OFF`, counts, vertex lines, face lines `n i0 i1 ...` (0-based).

use super::text::{excerpt, lines, strip_bom};
use super::{InputError, ParsedMesh, coordinate};
use crate::math::Vec3;
use crate::mesh::PolyMesh;
use std::path::Path;

/// Fewest bytes a vertex takes in OFF text (`0 0 0` and a separator): bounds how much is
/// reserved for an announced vertex count before the vertices are actually there.
const MIN_VERTEX_BYTES: usize = 6;
/// Fewest bytes a face takes (`3 0 1 2` and a separator), for the same reason.
const MIN_FACE_BYTES: usize = 8;

/// Parses OFF text; `file` is only used in error messages. OFF is a stream of
/// whitespace-separated tokens, so a face may span several lines (as real files do). The
/// vertex and face counts of the header must match the content: a file that ends early or
/// goes on after the last announced face is an error (the edge count is ignored: real files
/// often give 0). A leading byte order mark is skipped; lines may end with `\n`, `\r\n`
/// or `\r`.
pub fn parse_off(text: &str, file: &Path) -> Result<ParsedMesh, InputError> {
    let text = strip_bom(text);
    let err = |line: usize, message: String| InputError::Syntax {
        file: file.to_path_buf(),
        line,
        message,
    };
    let mut tokens = lines(text)
        .enumerate()
        .flat_map(|(k, l)| {
            l.split('#')
                .next()
                .unwrap_or("")
                .split_whitespace()
                .map(move |t| (k + 1, t))
        })
        .peekable();
    let last_line = lines(text).count().max(1);
    let (hl, header) = tokens
        .next()
        .ok_or_else(|| err(1, "empty file; expected the OFF header".into()))?;
    if header != "OFF" {
        return Err(err(
            hl,
            format!("first token must be 'OFF', found '{}'", excerpt(header)),
        ));
    }
    let mut count = |what: &str| -> Result<(usize, usize), InputError> {
        let (l, t) = tokens
            .next()
            .ok_or_else(|| err(last_line, format!("file ends before the {what}")))?;
        let n = t.parse().map_err(|_| {
            err(
                l,
                format!("{what} '{}' is not a non-negative integer", excerpt(t)),
            )
        })?;
        Ok((l, n))
    };
    let (count_line, nv) = count("vertex count")?;
    let (_, nf) = count("face count")?;
    let _edges = count("edge count")?;
    let mut vertices = Vec::with_capacity(nv.min(text.len() / MIN_VERTEX_BYTES));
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
    let reserve = nf.min(text.len() / MIN_FACE_BYTES);
    let mut faces = Vec::with_capacity(reserve);
    let mut face_lines = Vec::with_capacity(reserve);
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
                format!(
                    "face must start with its vertex count, found '{}'",
                    excerpt(t)
                ),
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
                    format!(
                        "vertex index '{}' is not a non-negative integer",
                        excerpt(tok)
                    ),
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
    if let Some((l, t)) = tokens.next() {
        return Err(err(
            l,
            format!(
                "'{}' follows the last of the {nf} faces announced on line {count_line}; \
                 fix the counts or remove the extra lines",
                excerpt(t)
            ),
        ));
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
    fn counts_must_match_the_content() {
        let body = "0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n3 0 1 2\n";
        // One face too few announced: the second face is left over.
        let e = parse_off(&format!("OFF\n4 1 0\n{body}"), Path::new("a.off"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("a.off:8:") && e.contains("line 2"), "{e}");
        // One face too many announced: the file ends early.
        let e = parse_off(&format!("OFF\n4 3 0\n{body}"), Path::new("a.off"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("2 of 3 faces"), "{e}");
        assert!(parse_off(&format!("OFF\n4 2 0\n{body}"), Path::new("a.off")).is_ok());
        // A huge announced count reserves nothing before the vertices are there.
        let e = parse_off("OFF\n99999999999 1 0\n0 0 0\n", Path::new("a.off"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("of 99999999999 vertices"), "{e}");
    }

    #[test]
    fn bom_cr_endings_and_short_excerpts() {
        let body = "OFF\n3 1 0\n0 0 0\n1 0 0\n1 1 0\n3 0 1 2\n";
        for text in [format!("\u{feff}{body}"), body.replace('\n', "\r")] {
            let p = parse_off(&text, Path::new("a.off")).unwrap();
            assert_eq!(p.face_lines, vec![6], "{text:?}");
        }
        let e = parse_off(&"\u{2}".repeat(10_000), Path::new("a.off"))
            .unwrap_err()
            .to_string();
        assert!(e.len() < 200 && !e.chars().any(char::is_control), "{e}");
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
