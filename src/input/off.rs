//! Object File Format: `OFF`, counts, vertex lines, face lines `n i0 i1 ...` (0-based).

use super::{InputError, ParsedMesh, point};
use crate::mesh::PolyMesh;
use std::path::Path;

/// Parses OFF text; `file` is only used in error messages.
pub fn parse_off(text: &str, file: &Path) -> Result<ParsedMesh, InputError> {
    let err = |line: usize, message: String| InputError::Syntax { file: file.to_path_buf(), line, message };
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(k, l)| (k + 1, l.split('#').next().unwrap_or("").trim()))
        .filter(|(_, l)| !l.is_empty());
    let (hl, header) = lines.next().ok_or_else(|| err(1, "empty file; expected the OFF header".into()))?;
    let mut rest = header.strip_prefix("OFF").ok_or_else(|| err(hl, "first line must be 'OFF'".into()))?.trim().to_string();
    let mut count_line = hl;
    if rest.is_empty() {
        let (l, text) = lines.next().ok_or_else(|| err(hl, "missing vertex and face counts".into()))?;
        rest = text.to_string();
        count_line = l;
    }
    let counts: Vec<usize> = rest
        .split_whitespace()
        .map(|t| t.parse().map_err(|_| err(count_line, format!("count '{t}' is not a non-negative integer"))))
        .collect::<Result<_, _>>()?;
    if counts.len() < 2 {
        return Err(err(count_line, "expected vertex, face and edge counts".into()));
    }
    let (nv, nf) = (counts[0], counts[1]);
    let mut vertices = Vec::with_capacity(nv.min(1 << 24));
    for k in 0..nv {
        let (l, t) = lines.next().ok_or_else(|| err(count_line, format!("file ends after {k} of {nv} vertices")))?;
        vertices.push(point(&mut t.split_whitespace(), file, l, "vertex")?);
    }
    let mut faces = Vec::with_capacity(nf.min(1 << 24));
    let mut face_lines = Vec::with_capacity(nf.min(1 << 24));
    for k in 0..nf {
        let (l, t) = lines.next().ok_or_else(|| err(count_line, format!("file ends after {k} of {nf} faces")))?;
        let mut tokens = t.split_whitespace();
        let n: usize = tokens.next().and_then(|s| s.parse().ok()).ok_or_else(|| err(l, "face line must start with its vertex count".into()))?;
        let mut face = Vec::with_capacity(n.min(64));
        for _ in 0..n {
            let tok = tokens.next().ok_or_else(|| err(l, format!("face announces {n} vertices but lists fewer")))?;
            let i: usize = tok.parse().map_err(|_| err(l, format!("vertex index '{tok}' is not a non-negative integer")))?;
            if i >= nv {
                return Err(err(l, format!("face uses vertex {i}, but the file has {nv} vertices (OFF indices start at 0)")));
            }
            face.push(i);
        }
        if n < 3 {
            return Err(err(l, format!("face has {n} corners; a face needs at least 3")));
        }
        faces.push(face);
        face_lines.push(l);
    }
    Ok(ParsedMesh { mesh: PolyMesh::new(vertices, faces), face_lines })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_small_off() {
        let p = parse_off("OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n", Path::new("a.off")).unwrap();
        assert_eq!(p.mesh.faces, vec![vec![0, 1, 2, 3]]);
        assert_eq!(p.face_lines, vec![7]);
    }

    #[test]
    fn bad_index_names_line() {
        let e = parse_off("OFF\n3 1 0\n0 0 0\n1 0 0\n1 1 0\n3 0 1 5\n", Path::new("a.off")).unwrap_err().to_string();
        assert!(e.starts_with("a.off:6:"), "{e}");
    }
}
