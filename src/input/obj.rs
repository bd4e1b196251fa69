//! Wavefront OBJ: `v` and `f` statements; texture, normal, group and material statements are
//! accepted and ignored.

use super::text::{excerpt, lines, strip_bom};
use super::{InputError, ParsedMesh, point};
use crate::mesh::PolyMesh;
use std::path::Path;

/// Parses OBJ text; `file` is only used in error messages. A leading byte order mark is
/// skipped, and lines may end with `\n`, `\r\n` or `\r`.
pub fn parse_obj(text: &str, file: &Path) -> Result<ParsedMesh, InputError> {
    let text = strip_bom(text);
    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    let mut face_lines = Vec::new();
    for (k, raw) in lines(text).enumerate() {
        let line = k + 1;
        let syntax = |message: String| InputError::Syntax {
            file: file.to_path_buf(),
            line,
            message,
        };
        let content = raw.split('#').next().unwrap_or("").trim();
        let mut tokens = content.split_whitespace();
        let Some(keyword) = tokens.next() else {
            continue;
        };
        match keyword {
            "v" => vertices.push(point(&mut tokens, file, line, "vertex")?),
            "f" => {
                let mut face = Vec::new();
                for t in tokens {
                    let index_text = t.split('/').next().unwrap_or("");
                    let i: i64 = index_text.parse().map_err(|_| {
                        syntax(format!(
                            "face corner '{}' is not a vertex index",
                            excerpt(t)
                        ))
                    })?;
                    let n = vertices.len() as i64;
                    let resolved = match i {
                        0 => {
                            return Err(syntax(
                                "face uses vertex index 0; OBJ indices start at 1".into(),
                            ));
                        }
                        i if i > 0 => i - 1,
                        i => n + i,
                    };
                    if resolved < 0 || resolved >= n {
                        return Err(syntax(format!(
                            "face uses vertex {i}, but only {n} vertices are defined before this line"
                        )));
                    }
                    face.push(resolved as usize);
                }
                if face.len() < 3 {
                    return Err(syntax(format!(
                        "face has {} corners; a face needs at least 3",
                        face.len()
                    )));
                }
                faces.push(face);
                face_lines.push(line);
            }
            "vt" | "vn" | "vp" | "g" | "o" | "s" | "usemtl" | "mtllib" | "l" | "p" => {}
            other => {
                return Err(syntax(format!(
                    "unknown statement '{}'; expected v, f, vt, vn, g, o, s, usemtl or mtllib",
                    excerpt(other)
                )));
            }
        }
    }
    if faces.is_empty() {
        return Err(InputError::Syntax {
            file: file.to_path_buf(),
            line: lines(text).count().max(1),
            message: "the file defines no faces".into(),
        });
    }
    Ok(ParsedMesh {
        mesh: PolyMesh::new(vertices, faces),
        face_lines,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<ParsedMesh, InputError> {
        parse_obj(s, Path::new("t.obj"))
    }

    #[test]
    fn reads_quads_with_slashes_and_negative_indices() {
        let p =
            parse("# c\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1 -1\n").unwrap();
        assert_eq!(p.mesh.faces, vec![vec![0, 1, 2, 3]]);
        assert_eq!(p.face_lines, vec![7]);
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse("v 0 0 0\nv 1 0 0\nv 1 1 nan\nf 1 2 3\n")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.obj:3:"), "{e}");
        let e = parse("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.obj:4:") && e.contains("index 0"), "{e}");
        let e = parse("v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 9\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.obj:4:") && e.contains("vertex 9"), "{e}");
        let e = parse("v 0 0\n").unwrap_err().to_string();
        assert!(e.contains("t.obj:1:"), "{e}");
        let e = parse("vx 0 0 0\n").unwrap_err().to_string();
        assert!(e.contains("unknown statement"), "{e}");
    }

    #[test]
    fn bom_and_any_line_ending() {
        let body = "v 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\n";
        for text in [
            format!("\u{feff}{body}"),
            body.replace('\n', "\r"),
            body.replace('\n', "\r\n"),
        ] {
            let p = parse(&text).unwrap();
            assert_eq!(p.mesh.faces, vec![vec![0, 1, 2]], "{text:?}");
            assert_eq!(p.face_lines, vec![4], "{text:?}");
        }
        let e = parse("v 0 0 0\rv 1 0 0\rv 1 x 0\r")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.obj:3:"), "{e}");
    }

    #[test]
    fn messages_quote_short_printable_excerpts() {
        let junk = format!("\u{1}{}", "A".repeat(5000));
        let e = parse(&junk).unwrap_err().to_string();
        assert!(e.len() < 200, "{e}");
        assert!(!e.chars().any(char::is_control), "{e}");
        let e = parse(&format!("v 0 0 0\nf 1 {}\n", "9".repeat(300)))
            .unwrap_err()
            .to_string();
        assert!(e.len() < 200, "{e}");
    }

    #[test]
    fn triangles_rejected_for_quads_with_line() {
        let p =
            parse("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv -1 0.5 0\nf 1 2 3 4\nf 1 4 5\n").unwrap();
        let e = p
            .validated(Path::new("t.obj"), true)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("t.obj:7:") && e.contains("quadrilaterals"),
            "{e}"
        );
    }
}
