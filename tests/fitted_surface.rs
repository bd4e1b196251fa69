//! Design meshes become smooth surfaces: fits of irregular (jittered, randomly triangulated)
//! tessellations of the built-ins reproduce their curvature and their principal-line layouts,
//! noise is smoothed, and a triangle canopy mesh runs end to end with the default layout.

mod common;
use common::*;
use panelize::math::{Real, Vec3};
use panelize::mesh::PolyMesh;
use panelize::model::{PrincipalOptions, principal_grid};
use panelize::quality::{self, Stats};
use panelize::surfaces::{
    self, Builtin, BuiltinParams, FitOptions, FittedSurface, MeshSurface, ParametricSurface,
    Surface, curvature,
};

fn rnd(seed: &mut u64) -> Real {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*seed >> 11) as Real / (1u64 << 53) as Real
}

/// Largest jitter of a grid point, in cells: below 1/4 neither diagonal of a cell can flip a
/// triangle.
const JITTER: Real = 0.2;

/// An irregular triangle mesh of `s`: an `n × m` grid of parameter points, every interior
/// point jittered by up to `jitter` of a cell in both directions, each cell split along a
/// random diagonal. Not the project's own tessellation.
fn irregular(s: &dyn ParametricSurface, n: usize, m: usize, jitter: Real, seed: u64) -> PolyMesh {
    let mut seed = seed;
    let ([u0, u1], [v0, v1]) = s.domain();
    let mut vertices = Vec::with_capacity((n + 1) * (m + 1));
    for j in 0..=m {
        for i in 0..=n {
            let mut a = i as Real;
            let mut b = j as Real;
            if i > 0 && i < n {
                a += jitter * (2.0 * rnd(&mut seed) - 1.0);
            }
            if j > 0 && j < m {
                b += jitter * (2.0 * rnd(&mut seed) - 1.0);
            }
            let u = u0 + (u1 - u0) * a / n as Real;
            let v = v0 + (v1 - v0) * b / m as Real;
            vertices.push(s.eval(u, v));
        }
    }
    let id = |i: usize, j: usize| j * (n + 1) + i;
    let mut faces = Vec::with_capacity(2 * n * m);
    for j in 0..m {
        for i in 0..n {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            if rnd(&mut seed) < 0.5 {
                faces.push(vec![a, b, c]);
                faces.push(vec![a, c, d]);
            } else {
                faces.push(vec![a, b, d]);
                faces.push(vec![b, c, d]);
            }
        }
    }
    PolyMesh::new(vertices, faces)
}

fn builtin(name: &str) -> Builtin {
    Builtin::from_name(name, &BuiltinParams::default()).unwrap()
}

/// Angle in degrees between two lines.
fn line_angle_deg(a: Vec3, b: Vec3) -> Real {
    a.normalize()
        .dot(&b.normalize())
        .abs()
        .min(1.0)
        .acos()
        .to_degrees()
}

/// Curvature of the fit against the true surface at random interior points (`inset` of each
/// side left out): worst principal-direction angle where the principal curvatures differ by
/// more than 10 %, and worst Gaussian-curvature error over the Gaussian curvature's range.
fn curvature_errors(
    truth: &dyn ParametricSurface,
    fit: &FittedSurface,
    inset: Real,
) -> (Real, Real) {
    let ([u0, u1], [v0, v1]) = truth.domain();
    let mut seed = 17;
    let mut pairs = Vec::new();
    for _ in 0..3000 {
        let u = u0 + (u1 - u0) * (inset + (1.0 - 2.0 * inset) * rnd(&mut seed));
        let v = v0 + (v1 - v0) * (inset + (1.0 - 2.0 * inset) * rnd(&mut seed));
        let t = curvature::at(truth, u, v).unwrap();
        let (fu, fv) = fit.uv_of(&t.point);
        let f = curvature::at(fit, fu, fv).unwrap();
        pairs.push((t, f));
    }
    let kmin = pairs
        .iter()
        .map(|p| p.0.gaussian)
        .fold(Real::INFINITY, Real::min);
    let kmax = pairs
        .iter()
        .map(|p| p.0.gaussian)
        .fold(Real::NEG_INFINITY, Real::max);
    let range = (kmax - kmin).max(1e-300);
    let mut worst_angle: Real = 0.0;
    let mut worst_k: Real = 0.0;
    for (t, f) in &pairs {
        worst_k = worst_k.max((t.gaussian - f.gaussian).abs() / range);
        // With opposite normals the labels of k1 and k2 swap.
        let flipped = t.normal.dot(&f.normal) < 0.0;
        let fd = if flipped {
            f.principal[1]
        } else {
            f.principal[0]
        };
        if (t.k1 - t.k2).abs() > 0.1 * t.k1.abs().max(t.k2.abs()) {
            worst_angle = worst_angle.max(line_angle_deg(t.principal[0], fd));
        }
    }
    (worst_angle, worst_k)
}

fn max_planarity(m: &PolyMesh) -> Real {
    Stats::of(&quality::planarity(m)).max
}

/// Bars of one built-in: largest principal-direction angle (degrees), largest Gaussian
/// curvature error over its range, and the planarity bar of the fit's principal net before
/// optimisation: a factor over the built-in's own, or (where the built-in's own net is exact,
/// 1e-15) an absolute value.
#[derive(Clone, Copy)]
struct Bars {
    angle_deg: Real,
    gaussian: Real,
    planarity: PlanarityBar,
}

#[derive(Clone, Copy)]
enum PlanarityBar {
    Factor(Real),
    Absolute(Real),
}

/// Fits irregular tessellations of the built-ins and checks them. The issue's bars (vertex
/// deviation ≤ 1e-4 of the diagonal, principal directions within 1° where the principal
/// curvatures differ by more than 10 %, Gaussian curvature within 1 % of its range) hold for
/// every built-in: the height fields (wave, hypar), the torus patch and the surface of
/// revolution fitted over their conformal parametrisations, and the dome (cut open along its
/// seam) over its conformal map with the rows evened out half-way (0.8 %; 2.5 % over the
/// conformal map itself, within a row of its opening, where that map has about one row of
/// vertices per control span). The surface of revolution's natural C2 profile spline has a
/// kink of curvature at each of its knots (Gaussian curvature continuous, its slope not);
/// over uniform knots the fit rounded it off to 1.09 % of the range, and the fit now moves
/// its nearest breakpoint onto it (0.21 %).
///
/// Planarity of the fit's principal net before optimisation: within the issue's factor 2 of
/// the built-in's own net for the wave and the hypar, whose own nets are only approximately
/// planar (1.0e-3 and 4.6e-8; the fits' 9.9e-4 and 5.0e-8). The torus, the surface of
/// revolution and the dome have exact principal nets, meridians and parallels whose quads are
/// planar trapezoids (1.3e-15, 6.6e-16, 6.2e-16: round-off), so the factor bar would ask
/// 2.5e-15 of a fit, and no fitted surface can give that: a polynomial spline is no surface
/// of revolution (it matches these meshes to 3e-7 to 1.3e-6 of the diagonal and their
/// principal directions to 0.02° to 0.44°), and the quads of a principal net on a surface
/// that is not exactly rotational are planar only to the order of that deviation (measured
/// 2.7e-6, 5.3e-6 and 1.2e-4, nine to eleven orders above). Those three get absolute bars at
/// about twice their measured planarity instead; the dome's is the largest because its fit
/// has the largest direction error (near its opening, on its coarsest control grid).
/// Checked outside a 2 % margin along the edges.
#[test]
fn fits_of_builtins_reproduce_their_curvature_and_principal_nets() {
    use PlanarityBar::*;
    let issue = Bars {
        angle_deg: 1.0,
        gaussian: 0.01,
        planarity: Factor(2.0),
    };
    // (name, grid size, edge length of the principal nets, bars)
    let cases = [
        ("wave", (150, 100), 1500.0, issue),
        (
            "hypar",
            (120, 120),
            1500.0,
            Bars {
                planarity: Factor(2.0),
                ..issue
            },
        ),
        (
            "torus",
            (120, 120),
            1500.0,
            Bars {
                planarity: Absolute(6e-6),
                ..issue
            },
        ),
        (
            "revolution",
            (120, 120),
            1500.0,
            Bars {
                planarity: Absolute(1e-5),
                ..issue
            },
        ),
        (
            "dome",
            (60, 240),
            1800.0,
            Bars {
                planarity: Absolute(2.5e-4),
                ..issue
            },
        ),
    ];
    for (name, (n, m), edge, bars) in cases {
        let truth = builtin(name);
        let mesh = irregular(&truth, n, m, JITTER, 5);
        let fit = FittedSurface::fit(&mesh, &FitOptions::default()).unwrap();
        let s = fit.summary();
        let (angle, dk) = curvature_errors(&truth, &fit, 0.02);
        let opts = PrincipalOptions {
            edge_length: edge,
            ..Default::default()
        };
        let own = principal_grid(&truth, &opts).unwrap().mesh;
        let on_mesh = PrincipalOptions {
            seed: Some(fit.seed()),
            ..opts.clone()
        };
        let fitted = fit.trim(&principal_grid(&fit, &on_mesh).unwrap().mesh);
        let (p_own, p_fit) = (max_planarity(&own), max_planarity(&fitted));
        eprintln!(
            "{name}: {} triangles, fit over its {} with {}x{} spans, deviation max {:.2e} mean \
             {:.2e} of the diagonal; principal directions within {angle:.3}°, Gaussian \
             curvature within {:.3} % of its range; principal net planarity before \
             optimisation {p_fit:.2e} ({} faces) vs the built-in's {p_own:.2e} ({} faces)",
            mesh.faces.len(),
            s.projection,
            s.spans[0],
            s.spans[1],
            s.max_relative(),
            s.mean_relative(),
            100.0 * dk,
            fitted.faces.len(),
            own.faces.len()
        );
        assert!(s.miss.is_none(), "{name}: {:?}", s.miss);
        assert!(s.max_relative() <= 1e-4, "{name}");
        assert!(
            angle <= bars.angle_deg,
            "{name}: principal directions off by {angle}°"
        );
        assert!(
            dk <= bars.gaussian,
            "{name}: Gaussian curvature off by {dk} of its range"
        );
        let bar = match bars.planarity {
            Factor(f) => f * p_own,
            Absolute(a) => a,
        };
        assert!(p_fit <= bar, "{name}: {p_fit:e} vs {p_own:e}");
        assert!(
            fitted.faces.len() as Real >= 0.6 * own.faces.len() as Real,
            "{name}"
        );
    }
}

/// Noise of 5e-4 of the diagonal on every vertex: the fit does not follow it (it stays closer
/// to the true surface than the noise, also between vertices), and it reports that it misses
/// the default tolerance with the cause.
#[test]
fn noisy_mesh_is_smoothed_and_the_miss_is_reported() {
    let truth = builtin("wave");
    let mut mesh = irregular(&truth, 150, 100, JITTER, 9);
    let diag = mesh.bbox().diagonal();
    let noise = 5e-4 * diag;
    let mut seed = 3;
    for p in &mut mesh.vertices {
        p.z += noise * (2.0 * rnd(&mut seed) - 1.0);
    }
    let fit = FittedSurface::fit(&mesh, &FitOptions::default()).unwrap();
    let s = fit.summary();
    let miss = s.miss.clone().expect("noise above the tolerance is a miss");
    assert!(miss.contains("noisy"), "{miss}");
    // Against the noise-free surface, at points between the vertices.
    let exact = surfaces::Analytic::new(truth.clone());
    let ([u0, u1], [v0, v1]) = truth.domain();
    let mut worst: Real = 0.0;
    let mut sum = 0.0;
    let k = 4000;
    for _ in 0..k {
        let u = u0 + (u1 - u0) * (0.02 + 0.96 * rnd(&mut seed));
        let v = v0 + (v1 - v0) * (0.02 + 0.96 * rnd(&mut seed));
        let p = truth.eval(u, v);
        let (a, b) = fit.uv_of(&p);
        let d = (exact.closest_point(&fit.eval(a, b)).point - fit.eval(a, b)).norm();
        worst = worst.max(d);
        sum += d;
    }
    eprintln!(
        "noisy wave: noise ±{noise:.1} mm, fit {}x{} spans, vertex deviation max {:.1} mm; \
         fit vs true surface max {worst:.2} mm, mean {:.2} mm",
        s.spans[0],
        s.spans[1],
        s.max_mm,
        sum / k as Real
    );
    assert!(
        worst < 0.5 * noise,
        "fit follows the noise: {worst} vs {noise}"
    );
    assert!(sum / (k as Real) < 0.2 * noise);
}

/// Steep design meshes with four corners (the torus patch stands vertical at its outer
/// equator) are fitted over a harmonic parametrisation; a steep annulus (a dome with its
/// opening, welded along the seam) has no such parametrisation and misses the tolerance as a
/// height field, naming the slope.
#[test]
fn steep_meshes_are_parametrised_or_report_their_miss() {
    let torus = irregular(&builtin("torus"), 120, 120, JITTER, 5);
    let fit = FittedSurface::fit(&torus, &FitOptions::default()).unwrap();
    assert_eq!(fit.summary().projection, "harmonic parametrisation");
    let dome = irregular(&builtin("dome"), 30, 120, JITTER, 5);
    let dome = dome.weld(1e-6);
    let fit = FittedSurface::fit(&dome, &FitOptions::default()).unwrap();
    let s = fit.summary();
    eprintln!(
        "welded dome: fit over its {} with {}x{} spans, deviation max {:.2e}: {:?}",
        s.projection,
        s.spans[0],
        s.spans[1],
        s.max_relative(),
        s.miss
    );
    assert_eq!(s.projection, "plan");
    let miss = s.miss.clone().expect("a miss");
    assert!(miss.contains("steep"), "{miss}");
}

/// A mesh that folds over itself seen from every plane and is no disc (a closed tube) is
/// refused with the triangle named and what to do. (Cut open along a line it would be a disc
/// with four corners, and fitted over its harmonic parametrisation.)
#[test]
fn non_height_field_is_refused_with_advice() {
    let tube = PolyMesh::from_grid(8, 24, |r, c| {
        let a = std::f64::consts::TAU * c as Real / 24.0;
        Vec3::new(5000.0 * a.cos(), 5000.0 * a.sin(), 1000.0 * r as Real)
    })
    .weld(1e-6);
    let e = FittedSurface::fit(&tube, &FitOptions::default()).unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("triangle") && text.contains("model.init"),
        "{text}"
    );
}

/// A freeform canopy with bumps and saddles (mixed curvature) given as an irregular triangle
/// mesh, nothing but the mesh in the job: exit 0, planar, unfolded, close to the given mesh.
#[test]
fn canopy_mesh_with_default_layout_meets_the_bars() {
    struct Canopy;
    impl ParametricSurface for Canopy {
        fn domain(&self) -> ([Real; 2], [Real; 2]) {
            ([0.0, 28000.0], [0.0, 18000.0])
        }
        fn eval(&self, x: Real, y: Real) -> Vec3 {
            let bump = 1800.0 * (-((x - 9000.0).powi(2) + (y - 9000.0).powi(2)) / 4.0e7).exp();
            let saddle = 1.2e-5 * (x - 19000.0) * (y - 9000.0) * 0.5;
            let wave = 600.0 * (x / 7000.0).sin() * (y / 9000.0).cos();
            Vec3::new(x, y, 5000.0 + bump + saddle + wave)
        }
        fn du(&self, _: Real, _: Real) -> Vec3 {
            unimplemented!("only sampled")
        }
        fn dv(&self, _: Real, _: Real) -> Vec3 {
            unimplemented!("only sampled")
        }
        fn duu(&self, _: Real, _: Real) -> Vec3 {
            unimplemented!("only sampled")
        }
        fn duv(&self, _: Real, _: Real) -> Vec3 {
            unimplemented!("only sampled")
        }
        fn dvv(&self, _: Real, _: Real) -> Vec3 {
            unimplemented!("only sampled")
        }
    }
    let mesh = irregular(&Canopy, 140, 90, JITTER, 21);
    run_default_layout(&mesh, "canopy");
}

/// A torus-patch facade (vertical at its outer equator) as an irregular triangle mesh, nothing
/// but the mesh in the job: fitted over its harmonic parametrisation, principal lines traced
/// on the fit grown past the mesh's outline and boundary panels trimmed to it, exit 0 with
/// the bars met against the given mesh and coverage checked by default.
#[test]
fn steep_facade_mesh_with_default_layout_meets_the_bars() {
    let mesh = irregular(&builtin("torus"), 120, 120, JITTER, 23);
    let report = run_default_layout(&mesh, "facade");
    let surface = report["surface"].as_str().unwrap();
    assert!(surface.contains("harmonic parametrisation"), "{surface}");
    assert!(report["trim"]["cut"].as_u64().unwrap() > 0);
    assert_eq!(report["tolerances"]["coverage"].as_f64(), Some(0.995));
    assert!(report["coverage"].as_f64().unwrap() >= 0.995);
}

/// Writes `mesh` as `<name>.obj`, runs a job naming only it, checks exit 0, planarity, no
/// folded panel and closeness to the given mesh; returns the report.
fn run_default_layout(mesh: &PolyMesh, name: &str) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let mut obj = format!("# {name}: irregular triangles\n");
    for p in &mesh.vertices {
        obj.push_str(&format!("v {:.4} {:.4} {:.4}\n", p.x, p.y, p.z));
    }
    for f in &mesh.faces {
        obj.push_str(&format!("f {} {} {}\n", f[0] + 1, f[1] + 1, f[2] + 1));
    }
    std::fs::write(dir.path().join(format!("{name}.obj")), obj).unwrap();
    let job = dir.path().join(format!("{name}.toml"));
    std::fs::write(&job, format!("[surface]\nmesh = \"{name}.obj\"\n")).unwrap();
    let out = dir.path().join("out");
    let o = run_job(dir.path(), &job, &out);
    assert_eq!(code(&o), 0, "{}", text(&o));
    let report = read_report(&out);
    let model = read_obj(&out.join("model.obj"));
    let planarity = Stats::of(&quality::planarity(&model));
    let folded = Stats::of(&quality::angle_defects(&model));
    let given = MeshSurface::new(mesh).unwrap();
    let closeness = Stats::of(&quality::closeness(&model, &given));
    eprintln!(
        "{name}: {} faces, coverage {:.2}, planarity {:.2e}, angle-sum defect {:.2e}, closeness \
         to the given mesh mean {:.2e} max {:.2e}; {}",
        model.faces.len(),
        report["coverage"].as_f64().unwrap(),
        planarity.max,
        folded.max,
        closeness.mean,
        closeness.max,
        report["surface"]
    );
    let surface = report["surface"].as_str().unwrap();
    assert!(
        surface.contains(&format!("fitted to {name}.obj")),
        "{surface}"
    );
    assert!(report["figures"]["fit_deviation"]["max"].as_f64().unwrap() <= 1e-4);
    assert!(planarity.max <= 1e-5);
    assert!(folded.max <= 1e-2, "a folded panel");
    assert!(closeness.mean <= 1e-3 && closeness.max <= 5e-3);
    report
}

/// Meshes not made by the project's surface code: the sample roof (a triangulated
/// translational surface) and the real architectural quad mesh of a freeform roof, each
/// fitted as a height field over its plan.
#[test]
fn sample_meshes_fit_within_tolerance() {
    for (file, unit) in [
        ("samples/roof.obj", 1.0),
        ("samples/inspired-roof.off", 1000.0),
    ] {
        let mesh = panelize::input::read_mesh(&root().join(file), unit, false).unwrap();
        let fit = FittedSurface::fit(&mesh, &FitOptions::default()).unwrap();
        let s = fit.summary();
        eprintln!(
            "{file}: {} vertices, fit over its {} with {}x{} spans, deviation max {:.3} mm \
             ({:.2e}) mean {:.3} mm ({:.2e}); {:?}",
            mesh.vertices.len(),
            s.projection,
            s.spans[0],
            s.spans[1],
            s.max_mm,
            s.max_relative(),
            s.mean_mm,
            s.mean_relative(),
            s.miss
        );
        if file.ends_with("roof.obj") {
            assert!(s.miss.is_none() && s.max_relative() <= 1e-4);
        } else {
            // 1,749 vertices 0.75 m apart: the finest grid the vertices support leaves 8 mm
            // (1.7e-4 of the diagonal), reported as a miss with its cause; the mean is far
            // below the tolerance, so the fit is not wild anywhere.
            let miss = s.miss.clone().expect("coarse mesh");
            assert!(miss.contains("too coarse"), "{miss}");
            assert!(s.max_relative() < 5e-4 && s.mean_relative() < 1e-4);
        }
    }
}

/// `[surface.fit]` keys: read with their defaults, checked, and only for design meshes.
#[test]
fn fit_keys_are_read_and_checked() {
    use panelize::job::Job;
    use std::path::Path;
    let parse = |t: &str| Job::parse(t, Path::new("j.toml"), Path::new("."));
    let job = parse("[surface]\nmesh = \"m.obj\"\n[surface.fit]\ntolerance = 2e-4\n").unwrap();
    let fit = job.surface.fit.unwrap();
    assert_eq!(fit.tolerance, 2e-4);
    assert_eq!(fit.fairness, FitOptions::default().fairness);
    for (text, key) in [
        (
            "[surface]\nmesh = \"m.obj\"\n[surface.fit]\ntolerance = 0.0\n",
            "surface.fit.tolerance",
        ),
        (
            "[surface]\nmesh = \"m.obj\"\n[surface.fit]\nfairness = -1.0\n",
            "surface.fit.fairness",
        ),
        (
            "[surface]\nmesh = \"m.obj\"\n[surface.fit]\nmax_control_points = 10\n",
            "surface.fit.max_control_points",
        ),
        (
            "[surface]\nbuiltin = \"wave\"\n[surface.fit]\n",
            "surface.fit",
        ),
    ] {
        let e = parse(text).unwrap_err().to_string();
        assert!(e.contains(key), "{e}");
    }
    let e = parse("[surface]\nmesh = \"m.obj\"\n[surface.fit]\nsmoothness = 1.0\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("smoothness"), "{e}");
}

/// Meshes with holes or openings have no parametrisation onto a rectangle, and the run says
/// so, naming the mesh, the cause (how many boundary loops) and what to do. A steep facade
/// with a window cut out is still a height field over its mean plane: fitted as one, it
/// misses the tolerance near vertical (exit 1, the miss in the report names the loops). A
/// vertical tube is neither: exit 2, nothing written.
#[test]
fn meshes_with_holes_are_reported_naming_the_cause() {
    let write = |dir: &std::path::Path, name: &str, mesh: &PolyMesh| {
        let mut obj = format!("# {name}\n");
        for p in &mesh.vertices {
            obj.push_str(&format!("v {:.4} {:.4} {:.4}\n", p.x, p.y, p.z));
        }
        for f in &mesh.faces {
            let ids: Vec<String> = f.iter().map(|v| (v + 1).to_string()).collect();
            obj.push_str(&format!("f {}\n", ids.join(" ")));
        }
        std::fs::write(dir.join(format!("{name}.obj")), obj).unwrap();
        let job = dir.join(format!("{name}.toml"));
        std::fs::write(&job, format!("[surface]\nmesh = \"{name}.obj\"\n")).unwrap();
        job
    };
    let (n, m) = (60, 60);
    let mut facade = irregular(&builtin("torus"), n, m, JITTER, 31);
    // Two triangles per cell, cells row by row: drop a 10 × 10 block of cells in the middle.
    let window = |f: usize| {
        let (i, j) = ((f / 2) % n, (f / 2) / n);
        (25..35).contains(&i) && (25..35).contains(&j)
    };
    facade.faces = facade
        .faces
        .iter()
        .enumerate()
        .filter(|(f, _)| !window(*f))
        .map(|(_, f)| f.clone())
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let job = write(dir.path(), "window", &facade);
    let out = dir.path().join("out-window");
    let o = run_job(dir.path(), &job, &out);
    assert_eq!(code(&o), 1, "{}", text(&o));
    let report = std::fs::read_to_string(out.join("report.json")).unwrap();
    for needle in ["steep", "2 loops", "holes"] {
        assert!(report.contains(needle), "{needle}: {report}");
    }
    let mut tube = PolyMesh::from_grid(8, 24, |r, c| {
        let a = std::f64::consts::TAU * c as Real / 24.0;
        Vec3::new(5000.0 * a.cos(), 5000.0 * a.sin(), 1000.0 * r as Real)
    })
    .weld(1e-6);
    // Triangles: a quad design mesh would be its own layout.
    tube.faces = tube
        .faces
        .iter()
        .flat_map(|f| [vec![f[0], f[1], f[2]], vec![f[0], f[2], f[3]]])
        .collect();
    tube.grid = None;
    let job = write(dir.path(), "tube", &tube);
    let out = dir.path().join("out-tube");
    let o = run_job(dir.path(), &job, &out);
    let t = text(&o);
    assert_eq!(code(&o), 2, "{t}");
    for needle in ["tube.obj", "2 loops", "holes or openings", "model.init"] {
        assert!(t.contains(needle), "{needle}: {t}");
    }
    assert!(!out.exists());
}
