use super::init::{RuledInit, RuledInitError, initial_model};
use super::*;
use crate::solver::engine::jacobian_fd_error;
use crate::surfaces::{Analytic, Dome, DomeParams, Hypar, HyparParams, ParametricSurface};

fn hypar() -> Hypar {
    Hypar::new(HyparParams {
        span_x: 800.0,
        span_y: 700.0,
        rise: 120.0,
        height: 300.0,
    })
    .unwrap()
}

/// The saddle roof sample's surface: `z = x y / 3000 + 3e-7 x³ + η(x) y³`,
/// `η = 1e-8 (1 − (2x / 700)²)`: both asymptotic families curved, the side edges `x = ±350`
/// straight asymptotic lines, `K < 0` on the domain.
struct Saddle;

fn eta(x: Real) -> [Real; 3] {
    let w = 700.0;
    [
        1e-8 * (1.0 - (2.0 * x / w).powi(2)),
        -8e-8 * x / (w * w),
        -8e-8 / (w * w),
    ]
}
impl ParametricSurface for Saddle {
    fn domain(&self) -> ([Real; 2], [Real; 2]) {
        ([-350.0, 350.0], [-1200.0, 1200.0])
    }
    fn eval(&self, u: Real, v: Real) -> Vec3 {
        let [e, _, _] = eta(u);
        Vec3::new(u, v, u * v / 3000.0 + 3e-7 * u.powi(3) + e * v.powi(3))
    }
    fn du(&self, u: Real, v: Real) -> Vec3 {
        let [_, e1, _] = eta(u);
        Vec3::new(1.0, 0.0, v / 3000.0 + 9e-7 * u * u + e1 * v.powi(3))
    }
    fn dv(&self, u: Real, v: Real) -> Vec3 {
        let [e, _, _] = eta(u);
        Vec3::new(0.0, 1.0, u / 3000.0 + 3.0 * e * v * v)
    }
    fn duu(&self, u: Real, v: Real) -> Vec3 {
        let [_, _, e2] = eta(u);
        Vec3::new(0.0, 0.0, 1.8e-6 * u + e2 * v.powi(3))
    }
    fn duv(&self, u: Real, v: Real) -> Vec3 {
        let [_, e1, _] = eta(u);
        Vec3::new(0.0, 0.0, 1.0 / 3000.0 + 3.0 * e1 * v * v)
    }
    fn dvv(&self, u: Real, v: Real) -> Vec3 {
        let [e, _, _] = eta(u);
        Vec3::new(0.0, 0.0, 6.0 * e * v)
    }
}

#[test]
fn hypar_is_one_patch_of_its_true_rulings() {
    let s = hypar();
    let (m, a) = initial_model(&s, &RuledInit::default()).unwrap();
    assert_eq!(a.strips, 1);
    assert!(a.lower_bound < 1e-3, "{}", a.lower_bound);
    let surface = Analytic::new(hypar());
    let us: Vec<Real> = (0..=20).map(|k| k as Real / 20.0).collect();
    for r in rulings(&m, 0, &us) {
        // A true ruling of z = k x y keeps x or y constant.
        let d = r[1] - r[0];
        assert!(d.x.abs().min(d.y.abs()) < 1e-9 * d.norm(), "{r:?}");
        assert!(ruling_deviation_mm(&surface, &r, 32) < 1e-9);
    }
}

#[test]
fn saddle_strip_count_follows_the_tolerance_and_the_solve_removes_kinks() {
    let s = Saddle;
    let (m, a) = initial_model(&s, &RuledInit::default()).unwrap();
    assert!(a.lower_bound > 2.0, "{}", a.lower_bound);
    assert_eq!(a.strips, a.envelope_bound.ceil() as usize);
    assert!(
        a.strips as Real <= 1.2 * a.lower_bound,
        "{} {}",
        a.strips,
        a.lower_bound
    );
    // The rulings run along y (the less curved family).
    let d = m.curves[1][5] - m.curves[0][5];
    assert!(d.y.abs() > 3.0 * d.x.abs(), "{d:?}");
    let surface = Analytic::new(Saddle);
    let us = m.sample_parameters(3);
    let dev0 = (0..m.strips())
        .flat_map(|k| rulings(&m, k, &us))
        .map(|r| ruling_deviation_mm(&surface, &r, 16))
        .fold(0.0, Real::max);
    let out = solve(&m, &surface, &RuledSettings::default()).unwrap();
    assert!(dev0 <= 0.1, "{dev0}");
    let kink = kink_deg(&out.model, &us);
    assert!(max_of(&kink) <= 0.01, "{}", max_of(&kink));
    let dev = (0..out.model.strips())
        .flat_map(|k| rulings(&out.model, k, &us))
        .map(|r| ruling_deviation_mm(&surface, &r, 16))
        .fold(0.0, Real::max);
    assert!(dev <= 1.0, "{dev}");
}

#[test]
fn kink_jacobian_matches_differences() {
    // Curves in one plane: every kink residual is zero, so the frozen normalisation does not
    // enter the derivative and the Jacobian is exact.
    let curves: Vec<Vec<Vec3>> = (0..4)
        .map(|i| {
            (0..6)
                .map(|j| {
                    let (x, y) = (
                        j as Real + 0.1 * (i * j) as Real,
                        i as Real + 0.05 * (j * j) as Real,
                    );
                    Vec3::new(x, y, 0.3 * x - 0.2 * y)
                })
                .collect()
        })
        .collect();
    let m = StripModel::full(curves);
    let us = m.sample_parameters(2);
    let fam = Kink::new(m.basis(), m.curves.len(), m.control_count(), &us);
    let vars = crate::solver::engine::Vars {
        pos: m.curves.iter().flatten().copied().collect(),
        aux: Vec::new(),
    };
    let e = jacobian_fd_error(&fam, &vars, 1e-6);
    assert!(e < 1e-6, "{e}");
}

#[test]
fn a_dome_is_a_positively_curved_region() {
    let s = Dome::new(DomeParams::default()).unwrap();
    match initial_model(&s, &RuledInit::default()) {
        Err(RuledInitError::Positive { count, share, .. }) => {
            assert_eq!(count, 1);
            assert!(share > 50.0);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn single_patch_is_refused_where_the_curves_bend() {
    let settings = RuledInit {
        single_patch: true,
        ..Default::default()
    };
    let e = initial_model(&Saddle, &settings).unwrap_err();
    assert!(e.to_string().contains("single_patch"), "{e}");
}

/// The value a refusal suggests for `key`: the number after "give `key` = ".
fn suggested(message: &str, key: &str) -> Real {
    let at = message
        .find(&format!("give `{key}` = "))
        .unwrap_or_else(|| panic!("no value for {key} in: {message}"));
    let rest = &message[at + key.len() + 10..];
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(rest.len());
    rest[..end]
        .parse()
        .unwrap_or_else(|_| panic!("{rest:?} in: {message}"))
}

#[test]
fn a_tolerance_needing_too_many_strips_names_the_key_and_a_tolerance_that_works() {
    for tol in [1e-300, 1e-9, 1e-6] {
        let settings = RuledInit {
            tolerance_mm: tol,
            ..Default::default()
        };
        let e = initial_model(&Saddle, &settings).unwrap_err().to_string();
        assert!(!e.contains("18446744073709551615"), "{e}");
        assert!(e.contains("tolerances.ruling_deviation_mm"), "{e}");
        let works = suggested(&e, "tolerances.ruling_deviation_mm");
        assert!(works > tol && works.is_finite(), "{tol}: {e}");
        let (_, a) = initial_model(
            &Saddle,
            &RuledInit {
                tolerance_mm: works,
                ..Default::default()
            },
        )
        .unwrap_or_else(|e| panic!("{tol}: the suggested {works} mm fails: {e}"));
        // Close to the limit, not a tolerance far coarser than needed.
        assert!(
            a.strips <= init::MAX_STRIPS && a.strips >= init::MAX_STRIPS * 9 / 10,
            "{tol}: {works} mm gives {} strips",
            a.strips
        );
    }
}

#[test]
fn single_patch_suggests_a_tolerance_that_makes_one_patch() {
    let settings = RuledInit {
        single_patch: true,
        ..Default::default()
    };
    let e = initial_model(&Saddle, &settings).unwrap_err().to_string();
    let works = suggested(&e, "tolerances.ruling_deviation_mm");
    initial_model(
        &Saddle,
        &RuledInit {
            tolerance_mm: works,
            ..settings
        },
    )
    .unwrap_or_else(|e| panic!("the suggested {works} mm fails: {e}"));
}
