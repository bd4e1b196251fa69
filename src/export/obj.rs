//! OBJ writer: vertices with fixed precision so files are byte-identical for the same input.

use crate::export::fmt;
use crate::export::marking::header_text;
use crate::mesh::PolyMesh;
use std::io::Write;

/// Decimal places written for coordinates (1e-6 of the unit: far below any tolerance).
pub const OBJ_DECIMALS: usize = 6;

/// One named group of faces in an OBJ file.
pub struct ObjGroup<'a> {
    /// Group name (`g` statement), e.g. a strip ID.
    pub name: &'a str,
    /// Face indices of the mesh in this group.
    pub faces: &'a [usize],
}

/// Formats a mesh as OBJ text; `header` lines become comments, each kept to one line
/// ([`header_text`]: a line break in a job name cannot start a statement). With `groups`,
/// faces are written group by group under `g` statements, otherwise in mesh order (so face k
/// is OBJ face k+1).
pub fn mesh_to_obj(mesh: &PolyMesh, header: &[String], groups: Option<&[ObjGroup]>) -> String {
    let mut s: Vec<u8> = Vec::with_capacity(mesh.vertices.len() * 40 + mesh.faces.len() * 24);
    for h in header {
        let _ = writeln!(s, "# {}", header_text(h, usize::MAX));
    }
    for v in &mesh.vertices {
        // As `{:.6}` would write each coordinate (see `export::fmt`).
        s.push(b'v');
        for c in [v.x, v.y, v.z] {
            s.push(b' ');
            fmt::push_fixed(&mut s, clean(c), OBJ_DECIMALS);
        }
        s.push(b'\n');
    }
    let write_face = |s: &mut Vec<u8>, f: &[usize]| {
        s.push(b'f');
        for i in f {
            s.push(b' ');
            fmt::push_uint(s, *i as u64 + 1);
        }
        s.push(b'\n');
    };
    match groups {
        Some(groups) => {
            for g in groups {
                let _ = writeln!(s, "g {}", g.name);
                for &f in g.faces {
                    write_face(&mut s, &mesh.faces[f]);
                }
            }
        }
        None => {
            for f in &mesh.faces {
                write_face(&mut s, f);
            }
        }
    }
    // Only the header and group names are not ASCII, and they were written from strings.
    String::from_utf8(s).unwrap_or_else(|e| String::from_utf8_lossy(e.as_bytes()).into_owned())
}

/// Avoids writing `-0.000000`.
fn clean(x: f64) -> f64 {
    if x == 0.0 { 0.0 } else { x }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::parse_obj;
    use crate::math::Vec3;

    #[test]
    fn round_trip() {
        let m = PolyMesh::new(
            vec![
                Vec3::new(0.0, -0.0, 1.5),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 1e-7),
            ],
            vec![vec![0, 1, 2, 3]],
        );
        let text = mesh_to_obj(&m, &["panelize test\nv 1 2 3\r# x".into()], None);
        assert!(!text.contains("-0.000000"));
        assert!(text.starts_with("# panelize test v 1 2 3 # x\nv "));
        let back = parse_obj(&text, std::path::Path::new("x.obj"))
            .unwrap()
            .mesh;
        assert_eq!(back.faces, m.faces);
        for (a, b) in back.vertices.iter().zip(&m.vertices) {
            assert!((a - b).norm() < 1e-6);
        }
    }
}
