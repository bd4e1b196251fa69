//! The OBJ reader on arbitrary bytes: decoding, parsing, validation and, for meshes that pass,
//! the design-surface index built on them. Any panic is a bug; errors are fine.
#![no_main]

use libfuzzer_sys::fuzz_target;
use panelize::input::{MeshFormat, text};
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let file = Path::new("fuzz.obj");
    let Ok(text) = text::decode(data.to_vec()) else {
        return;
    };
    if let Ok(parsed) = MeshFormat::Obj.parse(&text, file)
        && let Ok(mesh) = parsed.validated(file, false)
    {
        let _ = panelize::surfaces::MeshSurface::new(&mesh);
    }
});
