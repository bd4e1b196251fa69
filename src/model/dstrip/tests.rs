use super::init::{fit_curve, from_grid_rows, from_sections};
use super::*;
use crate::mesh::PolyMesh;
use crate::surfaces::{Analytic, Builtin, BuiltinParams, ParametricSurface, RevolutionParams};

fn revolution(profile: Vec<[Real; 2]>, azimuth_deg: Real) -> Analytic<Builtin> {
    let params = BuiltinParams {
        revolution: RevolutionParams {
            profile,
            azimuth_min_deg: 0.0,
            azimuth_max_deg: azimuth_deg,
        },
        ..Default::default()
    };
    Analytic::new(Builtin::from_name("revolution", &params).unwrap())
}

fn max_dev(m: &StripModel) -> Real {
    m.developability_deg(&m.sample_parameters(5))
        .concat()
        .into_iter()
        .fold(0.0, Real::max)
}

fn jitter(m: &mut StripModel, amount: Real, seed: u64) {
    let mut rng = crate::solver::testing::Rng::new(seed);
    for c in &mut m.curves {
        for p in c.iter_mut() {
            *p += rng.vec() * amount;
        }
    }
}

#[test]
fn refinement_keeps_the_curve() {
    let c: Vec<Vec3> = (0..7)
        .map(|j| Vec3::new(j as Real, (j as Real).sin(), (0.3 * j as Real).cos()))
        .collect();
    let r = refine_curve(&c);
    assert_eq!(r.len(), 11);
    let (b0, b1) = (
        UniformCubic::new(0.0, 1.0, 4),
        UniformCubic::new(0.0, 1.0, 8),
    );
    for k in 0..=20 {
        let u = k as Real / 20.0;
        let (p, _) = eval_curve(&b0, &c, u);
        let (q, _) = eval_curve(&b1, &r, u);
        assert!((p - q).norm() < 1e-12, "{u}: {p} vs {q}");
    }
}

#[test]
fn fit_reproduces_a_spline() {
    let c: Vec<Vec3> = (0..8)
        .map(|j| Vec3::new(j as Real, (j as Real).cos(), 0.1 * j as Real))
        .collect();
    let b = UniformCubic::new(0.0, 1.0, 5);
    let ts: Vec<Real> = (0..=60).map(|s| s as Real / 60.0).collect();
    let pts: Vec<Vec3> = ts.iter().map(|&t| eval_curve(&b, &c, t).0).collect();
    let f = fit_curve(&pts, &ts, 8);
    for (a, b) in f.iter().zip(&c) {
        assert!((a - b).norm() < 1e-5, "{a} vs {b}");
    }
}

#[test]
fn cylinder_sections_are_developable_and_stay_so_after_jitter() {
    let s = revolution(vec![[5000.0, 0.0], [5000.0, 9000.0]], 120.0);
    let heights: Vec<Real> = (0..5).map(|k| 1000.0 + 1500.0 * k as Real).collect();
    let (m, planes) = from_sections(s.parametric(), Vec3::z(), &heights, 10).unwrap();
    assert!(max_dev(&m) < 1e-6, "{}", max_dev(&m));
    let mut j = m.clone();
    jitter(&mut j, 30.0, 5);
    assert!(max_dev(&j) > 0.1);
    let out = solve(&j, &s, &planes, &StripSettings::default()).unwrap();
    let d = max_dev(&out.model);
    assert!(out.converged && d <= 1e-3, "{d} {:?}", out.history);
    let diag = s.bbox().diagonal();
    let us = out.model.sample_parameters(5);
    let c = Stats::of(&out.model.closeness(&s, &us));
    assert!(c.mean <= 1e-3, "{c:?} of {diag}");
    for p in &planes {
        for b in &out.model.curves[p.curve] {
            assert!((b.z - p.offset).abs() < 1e-6, "{}", b.z - p.offset);
        }
    }
}

#[test]
fn jittered_cone_converges_to_developable_strips() {
    let s = revolution(vec![[9000.0, 0.0], [3000.0, 9000.0]], 150.0);
    let heights: Vec<Real> = (0..6).map(|k| 500.0 + 1500.0 * k as Real).collect();
    let (m, _) = from_sections(s.parametric(), Vec3::z(), &heights, 12).unwrap();
    assert!(max_dev(&m) < 1e-5, "{}", max_dev(&m));
    let mut j = m.clone();
    jitter(&mut j, 40.0, 9);
    let out = solve(&j, &s, &[], &StripSettings::default()).unwrap();
    let d = max_dev(&out.model);
    assert!(out.converged && d <= 1e-3, "{d} {:?}", out.history);
    let c = Stats::of(&out.model.closeness(&s, &out.model.sample_parameters(5)));
    assert!(c.mean <= 1e-3, "{c:?}");
}

#[test]
fn grid_rows_start_a_model_and_subdivision_refines_it() {
    let s = revolution(
        vec![[12000.0, 0.0], [9000.0, 6000.0], [10000.0, 12000.0]],
        140.0,
    );
    let p = s.parametric();
    let ([u0, u1], [v0, v1]) = p.domain();
    let mesh = PolyMesh::from_grid(6, 16, |r, c| {
        p.eval(
            u0 + (u1 - u0) * c as Real / 16.0,
            v0 + (v1 - v0) * r as Real / 6.0,
        )
    });
    let m = from_grid_rows(&mesh, 10).unwrap();
    assert_eq!((m.curves.len(), m.control_count()), (7, 10));
    let levels = design_by_subdivision(&m, &s, &[], &StripSettings::default(), 2).unwrap();
    let fine = &levels[1].model;
    assert_eq!((fine.curves.len(), fine.control_count()), (13, 17));
    assert!(
        levels.iter().all(|l| l.converged),
        "{:?}",
        levels
            .iter()
            .map(|l| l.history.last().cloned())
            .collect::<Vec<_>>()
    );
    assert!(max_dev(fine) <= 1e-3, "{}", max_dev(fine));
    let c = Stats::of(&fine.closeness(&s, &fine.sample_parameters(5)));
    assert!(c.mean <= 1e-3, "{c:?}");
}

#[test]
fn fabrication_samples_reach_the_length_accuracy() {
    let s = revolution(vec![[5000.0, 0.0], [5000.0, 9000.0]], 120.0);
    let (m, _) = from_sections(s.parametric(), Vec3::z(), &[1000.0, 4000.0], 8).unwrap();
    let count = m.fabrication_samples(1e-4);
    let (a, b) = m.strip_boundaries(0, count);
    assert_eq!(a.len(), b.len());
    let len: Real = a.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    // The arc of a 5 m radius over 120°, to the fit's own accuracy.
    let exact = 5000.0 * 120f64.to_radians();
    assert!((len - exact).abs() / exact < 1e-3, "{len} vs {exact}");
}

#[test]
fn bad_models_are_errors() {
    let s = revolution(vec![[5000.0, 0.0], [5000.0, 9000.0]], 120.0);
    let one = StripModel::full(vec![vec![Vec3::zeros(); 5]]);
    assert!(solve(&one, &s, &[], &StripSettings::default()).is_err());
    assert!(from_sections(s.parametric(), Vec3::z(), &[1000.0, 20000.0], 8).is_err());
}
