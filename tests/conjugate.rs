//! Known answer: a quad grid sampled along a conjugate network (the x/y lines of a translational
//! surface z = g(x) + h(y)) and perturbed by 1 % of the edge length becomes planar to 1e-5.

mod common;
use common::*;
use std::fmt::Write;

fn z(x: f64, y: f64) -> f64 {
    4200.0 * (1.0 - (x / 15000.0).powi(2))
        + 900.0 * (2.0 * std::f64::consts::PI * (y + 2500.0) / 22000.0).sin()
}

/// Small deterministic generator so the test needs no extra crate.
struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

fn jittered_layout(rows: usize, cols: usize, jitter: f64, seed: u64) -> String {
    let (w, h) = (26000.0, 16000.0);
    let edge = (w / cols as f64).min(h / rows as f64);
    let mut rng = Lcg(seed);
    let mut s = String::new();
    for r in 0..=rows {
        for c in 0..=cols {
            let x = -w / 2.0 + w * c as f64 / cols as f64;
            let y = -h / 2.0 + h * r as f64 / rows as f64;
            let (jx, jy, jz) = (
                rng.uniform() * jitter * edge,
                rng.uniform() * jitter * edge,
                rng.uniform() * jitter * edge,
            );
            let _ = writeln!(s, "v {:.4} {:.4} {:.4}", x + jx, y + jy, z(x, y) + jz);
        }
    }
    let id = |r: usize, c: usize| r * (cols + 1) + c + 1;
    for r in 0..rows {
        for c in 0..cols {
            let _ = writeln!(
                s,
                "f {} {} {} {}",
                id(r, c),
                id(r, c + 1),
                id(r + 1, c + 1),
                id(r + 1, c)
            );
        }
    }
    s
}

#[test]
fn jittered_conjugate_grids_become_planar() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(root().join("samples/roof.obj"), dir.path().join("roof.obj")).unwrap();
    for (seed, rows, cols) in [(1, 11, 17), (2, 20, 30), (3, 8, 13)] {
        std::fs::write(
            dir.path().join("layout.obj"),
            jittered_layout(rows, cols, 0.01, seed),
        )
        .unwrap();
        let before = panelize::quality::Stats::of(&panelize::quality::planarity(&read_obj(
            &dir.path().join("layout.obj"),
        )));
        assert!(
            before.max > 1e-4,
            "the perturbation must matter: {:.2e}",
            before.max
        );
        std::fs::write(
            dir.path().join("job.toml"),
            "[surface]\nmesh = \"roof.obj\"\n[model]\ninit = \"layout.obj\"\n",
        )
        .unwrap();
        let o = panelize(dir.path(), &["run", "job.toml", "--out", "out", "--quiet"]);
        assert_eq!(code(&o), 0, "seed {seed}: {}", text(&o));
        let model = read_obj(&dir.path().join("out/model.obj"));
        let after = panelize::quality::Stats::of(&panelize::quality::planarity(&model));
        assert!(
            after.max <= 1e-5,
            "seed {seed}: max planarity {:.3e} (from {:.3e})",
            after.max,
            before.max
        );
    }
}
