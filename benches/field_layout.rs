//! Field layouts (`model.layout = "field"`) on a 200,000-triangle design mesh: a doubly curved
//! roof 100 × 100 m (a translational wave, no height-field chart used) laid at 1 m panels, about
//! 10,000 of them. Prints the mesh size, the net (faces by sides), the share of the mesh it
//! covers after trimming, the time of the layout (field, parametrisation, extraction) and of
//! the trim, and peak memory. The bar: the layout in under 3 s.

mod common;
use common::peak_memory_mb;
use panelize::math::{Real, Vec3};
use panelize::mesh::PolyMesh;
use panelize::model::field::{boundary_curtain, field_layout};
use panelize::model::trim::trim;
use panelize::surfaces::MeshSurface;
use std::collections::BTreeMap;
use std::time::Instant;

fn roof(n: usize, span: Real) -> PolyMesh {
    let h = span / n as Real;
    let z = |x: Real, y: Real| {
        4000.0 * (x / 40_000.0).sin() + 2500.0 * (y / 30_000.0 + 0.4).cos() + 1e-5 * x * y
    };
    let mut v = Vec::with_capacity((n + 1) * (n + 1));
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as Real * h, j as Real * h);
            v.push(Vec3::new(x, y, z(x, y)));
        }
    }
    let mut f = Vec::with_capacity(2 * n * n);
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            f.push(vec![a, a + 1, a + n + 2]);
            f.push(vec![a, a + n + 2, a + n + 1]);
        }
    }
    PolyMesh::new(v, f)
}

fn main() {
    let mesh = roof(317, 100_000.0);
    let surface = MeshSurface::new(&mesh).expect("mesh surface");
    let panel = 1000.0;
    let t = Instant::now();
    let layout = field_layout(&mesh, panel).expect("field layout");
    let laid = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let net = trim(&layout.net, &boundary_curtain(&surface), 0.0).mesh;
    let trimmed = t.elapsed().as_secs_f64();
    let mut sides = BTreeMap::new();
    for f in &net.faces {
        *sides.entry(f.len()).or_insert(0usize) += 1;
    }
    println!(
        "field layout: mesh {} triangles, panel {panel} mm: net {} faces {:?}, covers {:.2} % \
         of the mesh; layout {laid:.2} s, trim {trimmed:.2} s, peak memory {:.0} MB",
        mesh.faces.len(),
        net.faces.len(),
        sides,
        100.0 * net.area() / mesh.area(),
        peak_memory_mb()
    );
}
