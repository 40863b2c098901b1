//! Interaction matrices against central finite differences of features computed from exact
//! polygon moments (Green's theorem) of a projected 3-D polygon, fronto-parallel and tilted.
//!
//! The camera moves by a small screw `h (v, w)` (camera frame): a fixed point goes to
//! `R(h w)^T (P - h v)`, whose derivative at 0 is `-v - w x P` (docs/reference.md section 1).
//! Each row must agree to a relative error <= 1e-6 (error over the row's largest entry).

use ibvs::features::interaction::{self, NormalizedMoments};
use ibvs::features::{
    ChaumettePxPy, FeatureError, Plane, TahriFeatures, TahriPair, TahriReference, ThesisFeatures,
    polygon,
};
use ibvs::vision::{CentralMoments, RawMoments};
use nalgebra::{DMatrix, Rotation3, Vector3};
use std::f64::consts::PI;

const H: f64 = 1e-4;
const TOL: f64 = 1e-6;
const FOCAL: f64 = 800.0;
const U0: f64 = 319.5;
const V0: f64 = 239.5;

/// ViSP's `manServoMomentsSimple.cpp` polygon, divided by 20 (not symmetric).
fn visp_polygon() -> Vec<(f64, f64)> {
    [
        (1.0, 0.0),
        (3.0, 1.0),
        (4.0, 4.0),
        (-1.0, 4.0),
        (-3.0, -2.0),
        (-2.0, -2.0),
        (-1.0, 1.0),
    ]
    .iter()
    .map(|&(x, y)| (x / 20.0, y / 20.0))
    .collect()
}

fn rectangle() -> Vec<(f64, f64)> {
    vec![(-0.12, -0.05), (0.12, -0.05), (0.12, 0.05), (-0.12, 0.05)]
}

fn pentagon() -> Vec<(f64, f64)> {
    vec![
        (-0.1, -0.06),
        (0.09, -0.08),
        (0.13, 0.04),
        (0.02, 0.11),
        (-0.08, 0.05),
    ]
}

/// An object polygon (in its own z = 0 plane) seen from `cMo = (t, theta-u in degrees)`.
struct Scene {
    points: Vec<Vector3<f64>>,
}

impl Scene {
    fn new(poly: &[(f64, f64)], t: [f64; 3], tu_deg: [f64; 3]) -> Self {
        let r = Rotation3::new(Vector3::from(tu_deg.map(f64::to_radians)));
        let t = Vector3::from(t);
        let points = poly
            .iter()
            .map(|&(x, y)| r * Vector3::new(x, y, 0.0) + t)
            .collect();
        Self { points }
    }

    fn moved(&self, screw: &[f64; 6], h: f64) -> Self {
        let v = Vector3::new(screw[0], screw[1], screw[2]) * h;
        let w = Vector3::new(screw[3], screw[4], screw[5]) * h;
        let r = Rotation3::new(w).inverse();
        Self {
            points: self.points.iter().map(|p| r * (p - v)).collect(),
        }
    }

    fn plane(&self) -> Plane {
        let (p0, p1, p2) = (self.points[0], self.points[1], self.points[2]);
        let n = (p1 - p0).cross(&(p2 - p0));
        Plane::from_normal_offset([n.x, n.y, n.z], n.dot(&p0)).unwrap()
    }

    fn normalized_polygon(&self) -> Vec<(f64, f64)> {
        self.points.iter().map(|p| (p.x / p.z, p.y / p.z)).collect()
    }

    fn normalized(&self) -> NormalizedMoments {
        NormalizedMoments::from_normalized(
            &polygon::central_moments(&self.normalized_polygon()).unwrap(),
        )
        .unwrap()
    }

    fn pixel_moments(&self) -> CentralMoments {
        let px: Vec<(f64, f64)> = self
            .normalized_polygon()
            .iter()
            .map(|&(x, y)| (FOCAL * x + U0, FOCAL * y + V0))
            .collect();
        polygon::central_moments(&px).unwrap()
    }
}

/// Central differences of `feature` along the 6 unit screws, Richardson-extrapolated
/// (`(4 D(h/2) - D(h)) / 3`, error O(h^4)): an `n x 6` matrix. Rows listed in `angles` are
/// unwrapped modulo pi.
fn finite_differences(
    scene: &Scene,
    n: usize,
    angles: &[usize],
    feature: impl Fn(&Scene) -> Vec<f64>,
) -> DMatrix<f64> {
    let central = |h: f64| {
        let mut out = DMatrix::zeros(n, 6);
        for k in 0..6 {
            let mut e = [0.0; 6];
            e[k] = 1.0;
            let (a, b) = (feature(&scene.moved(&e, h)), feature(&scene.moved(&e, -h)));
            for r in 0..n {
                let mut d = a[r] - b[r];
                if angles.contains(&r) {
                    d -= PI * (d / PI).round();
                }
                out[(r, k)] = d / (2.0 * h);
            }
        }
        out
    };
    (central(H / 2.0) * 4.0 - central(H)) / 3.0
}

/// Worst relative row error of `l` against `fd`, asserting each row within `TOL`.
fn assert_rows(what: &str, names: &[&str], l: &DMatrix<f64>, fd: &DMatrix<f64>) -> f64 {
    let mut worst = 0f64;
    assert_eq!(names.len(), l.nrows());
    for (r, name) in names.iter().enumerate() {
        let scale = fd.row(r).amax().max(l.row(r).amax());
        let err = (l.row(r) - fd.row(r)).amax() / scale;
        assert!(scale > 0.0, "{what}: row {name} is zero");
        assert!(
            err <= TOL,
            "{what}: row {} relative error {err:.3e}\n  analytic {}\n  numeric  {}",
            name,
            l.row(r),
            fd.row(r)
        );
        worst = worst.max(err);
    }
    worst
}

fn scenes() -> Vec<(&'static str, Scene)> {
    vec![
        (
            "visp polygon, fronto-parallel",
            Scene::new(&visp_polygon(), [0.05, -0.03, 0.8], [0.0, 0.0, 30.0]),
        ),
        (
            "visp polygon, visp pose",
            Scene::new(&visp_polygon(), [-0.1, -0.1, 1.5], [-20.0, -20.0, -30.0]),
        ),
        (
            "pentagon, tilted",
            Scene::new(&pentagon(), [0.1, 0.05, 1.0], [25.0, -10.0, 60.0]),
        ),
        (
            "rectangle, fronto-parallel",
            Scene::new(&rectangle(), [-0.08, 0.06, 0.7], [0.0, 0.0, 20.0]),
        ),
        (
            "rectangle, tilted",
            Scene::new(&rectangle(), [0.02, -0.04, 0.9], [-30.0, 15.0, 40.0]),
        ),
    ]
}

#[test]
fn raw_moment_rows_match_finite_differences_chaumette_2004_eq_15() {
    for (name, scene) in scenes() {
        let m = scene.normalized();
        let plane = scene.plane();
        for order in 0..=5 {
            for i in 0..=order {
                let j = order - i;
                let l = interaction::raw_moment(&m, i, j, &plane).unwrap();
                let fd = finite_differences(&scene, 1, &[], |s| {
                    vec![polygon::raw_moments(&s.normalized_polygon())[i][j]]
                });
                let l = DMatrix::from_row_slice(1, 6, l.as_slice());
                assert_rows(&format!("{name}: m{i}{j}"), &["m_ij"], &l, &fd);
            }
        }
    }
}

#[test]
fn central_moment_rows_match_finite_differences_chaumette_2004_not_thesis_eq_3_39() {
    for (name, scene) in scenes() {
        let m = scene.normalized();
        let plane = scene.plane();
        for order in 0..=5 {
            for i in 0..=order {
                let j = order - i;
                if order == 1 {
                    continue; // mu10 = mu01 = 0 identically
                }
                let l = interaction::central_moment(&m, i, j, &plane).unwrap();
                let fd = finite_differences(&scene, 1, &[], |s| vec![s.normalized().mu[i][j]]);
                let l = DMatrix::from_row_slice(1, 6, l.as_slice());
                assert_rows(&format!("{name}: mu{i}{j}"), &["mu_ij"], &l, &fd);
            }
        }
    }
}

const THESIS_ROWS: [&str; 6] = [
    "xg (eq. 3.35)",
    "yg (eq. 3.35)",
    "a (eq. 3.32)",
    "alpha (eq. 3.43)",
    "sx (eq. 3.6, chain rule)",
    "sy (eq. 3.6, chain rule)",
];

#[test]
fn thesis_set_rows_match_finite_differences_in_pixels() {
    let mut worst = 0f64;
    for (name, scene) in scenes() {
        let mu = scene.pixel_moments();
        let l = ThesisFeatures::interaction(&mu, U0, V0, FOCAL, &scene.plane()).unwrap();
        let fd = finite_differences(&scene, 6, &[3], |s| {
            ThesisFeatures::from_central(&s.pixel_moments(), U0, V0)
                .unwrap()
                .to_array()
                .to_vec()
        });
        let l = DMatrix::from_row_slice(6, 6, l.transpose().as_slice());
        worst = worst.max(assert_rows(name, &THESIS_ROWS, &l, &fd));
    }
    println!("thesis set: worst relative row error {worst:.2e}");
}

#[test]
fn thesis_rotation_about_the_optical_axis_moves_sx_sy_as_reference_section_3_says() {
    // d sx / d wz = sy and d sy / d wz = -(sx - 0.1).
    for (name, scene) in scenes() {
        let mu = scene.pixel_moments();
        let s = ThesisFeatures::from_central(&mu, U0, V0).unwrap();
        let l = ThesisFeatures::interaction(&mu, U0, V0, FOCAL, &scene.plane()).unwrap();
        let scale = l.row(4).amax().max(l.row(5).amax());
        assert!((l[(4, 5)] - s.sy).abs() <= 1e-9 * scale, "{name}");
        assert!((l[(5, 5)] + (s.sx - 0.1)).abs() <= 1e-9 * scale, "{name}");
    }
}

const TAHRI_ROWS: [&str; 6] = ["xn", "yn", "an", "alpha", "r1 (Sx or C4)", "r2 (Sy or C6)"];

#[test]
fn tahri_set_rows_match_finite_differences_both_pairs() {
    let mut worst = 0f64;
    for (name, scene) in scenes() {
        let desired = Scene::new(&visp_polygon(), [0.0, 0.0, 0.9], [0.0, 0.0, 10.0]).normalized();
        for threshold in [1e-6, 1e-15, 1.0] {
            let mut r = TahriReference::of_desired(&desired, 0.9).unwrap();
            r.symmetry_threshold = threshold;
            let m = scene.normalized();
            let feature = |s: &Scene| TahriFeatures::from_moments(&s.normalized(), &r);
            let f0 = match feature(&scene) {
                Ok(f) => f,
                // C4, C6 of a centrally symmetric object are undefined; checked elsewhere.
                Err(FeatureError::InvariantUndefined) if name.starts_with("rectangle, fronto") => {
                    continue;
                }
                Err(e) => panic!("{name}: {e}"),
            };
            let l = TahriFeatures::interaction(&m, &r, &scene.plane()).unwrap();
            let fd =
                finite_differences(&scene, 6, &[3], |s| feature(s).unwrap().to_array().to_vec());
            let l = DMatrix::from_row_slice(6, 6, l.transpose().as_slice());
            let what = format!("{name} ({:?})", f0.pair);
            worst = worst.max(assert_rows(&what, &TAHRI_ROWS, &l, &fd));
        }
    }
    println!("Tahri set: worst relative row error {worst:.2e}");
}

#[test]
fn tahri_xn_row_is_the_chain_rule_not_visps_dense_formula() {
    // ViSP's dense Xnvx = -An C - A Xn - B Yn; the chain rule (and the numbers) give
    // -An C - A Xn / 2 - B Yn (docs/reference.md section 3).
    let scene = Scene::new(&visp_polygon(), [-0.1, -0.1, 1.5], [-20.0, -20.0, -30.0]);
    let m = scene.normalized();
    let p = scene.plane();
    let r = TahriReference::new(m.m00 * 1.3, 1.2).unwrap();
    let f = TahriFeatures::from_moments(&m, &r).unwrap();
    let l = TahriFeatures::interaction(&m, &r, &p).unwrap();
    let fixed = -f.an * p.c - 0.5 * p.a * f.xn - p.b * f.yn;
    let visp = -f.an * p.c - p.a * f.xn - p.b * f.yn;
    assert!((l[(0, 0)] - fixed).abs() <= 1e-12 * fixed.abs());
    assert!((l[(0, 0)] - visp).abs() > 1e-6 * fixed.abs());
}

#[test]
fn chaumette_px_py_rows_match_finite_differences() {
    for (name, scene) in scenes() {
        let m = scene.normalized();
        let l = ChaumettePxPy::interaction(&m, &scene.plane()).unwrap();
        let fd = finite_differences(&scene, 2, &[], |s| {
            let p = ChaumettePxPy::from_moments(&s.normalized()).unwrap();
            vec![p.px, p.py]
        });
        let l = DMatrix::from_row_slice(2, 6, l.transpose().as_slice());
        if name.starts_with("rectangle, fronto") {
            // Py = 0 with a zero row there (third-order moments vanish to second order).
            assert!(l.row(1).amax() < 1e-9);
            continue;
        }
        assert_rows(name, &["Px", "Py"], &l, &fd);
    }
}

#[test]
fn visp_reference_case_of_reference_section_3() {
    let scene = Scene::new(&visp_polygon(), [-0.1, -0.1, 1.5], [-20.0, -20.0, -30.0]);
    let p = scene.plane();
    let m = scene.normalized();
    let close = |got: f64, want: f64, what: &str| {
        assert!(
            (got - want).abs() <= 1e-8 * want.abs(),
            "{what}: {got:.10e} vs {want:.10e}"
        );
    };
    close(p.a, -0.1775935783, "A");
    close(p.b, 0.3114526258, "B");
    close(p.c, 0.6755906032, "C");
    close(m.m00, 0.01982646515, "m00");
    close(m.mu[1][1], 1.102374518e-05, "mu11");
    close(m.mu[2][0], 8.083975353e-05, "mu20");
    close(m.mu[0][2], 2.079452533e-05, "mu02");
    let l = interaction::central_moment(&m, 1, 1, &p).unwrap();
    let want = [
        -2.56101681e-06,
        7.489872329e-06,
        3.049545104e-05,
        -3.496845047e-06,
        1.01039576e-05,
        -6.004522821e-05,
    ];
    for k in 0..6 {
        assert!(
            (l[k] - want[k]).abs() <= 1e-7 * want[k].abs(),
            "L_mu11[{k}]: {} vs {}",
            l[k],
            want[k]
        );
    }
}

fn mask(w: u32, h: u32, inside: impl Fn(u32, u32) -> bool) -> RawMoments {
    let img = image::GrayImage::from_fn(w, h, |u, v| {
        image::Luma([if inside(u, v) { 255 } else { 0 }])
    });
    RawMoments::of_mask(&img)
}

#[test]
fn degenerate_alpha_undefined_square_and_five_point_star() {
    let plane = Plane::fronto_parallel(1.0).unwrap();
    // A square mask: mu11 = 0 and mu20 = mu02 exactly.
    let sq = mask(20, 20, |u, v| (4..12).contains(&u) && (6..14).contains(&v));
    assert_eq!(
        ThesisFeatures::from_raw(&sq, 9.5, 9.5),
        Err(FeatureError::AlphaUndefined)
    );
    assert_eq!(
        ThesisFeatures::interaction_from_raw(&sq, 9.5, 9.5, FOCAL, &plane),
        Err(FeatureError::AlphaUndefined)
    );
    let n = NormalizedMoments::from_pixels(&sq.central().unwrap(), 9.5, 9.5, FOCAL).unwrap();
    let r = TahriReference::new(n.m00, 1.0).unwrap();
    assert_eq!(
        TahriFeatures::from_moments(&n, &r),
        Err(FeatureError::AlphaUndefined)
    );
    // A regular 5-point star polygon (5-fold symmetry: isotropic second-order moments).
    let star: Vec<(f64, f64)> = (0..10)
        .map(|k| {
            let rad = if k % 2 == 0 { 100.0 } else { 40.0 };
            let t = PI / 5.0 * k as f64 + 0.3;
            (300.0 + rad * t.cos(), 200.0 + rad * t.sin())
        })
        .collect();
    let mu = polygon::central_moments(&star).unwrap();
    assert_eq!(
        ThesisFeatures::from_central(&mu, U0, V0),
        Err(FeatureError::AlphaUndefined)
    );
    assert_eq!(
        ThesisFeatures::interaction(&mu, U0, V0, FOCAL, &plane),
        Err(FeatureError::AlphaUndefined)
    );
    let n = NormalizedMoments::from_pixels(&mu, U0, V0, FOCAL).unwrap();
    assert_eq!(
        TahriFeatures::interaction(&n, &r, &plane),
        Err(FeatureError::AlphaUndefined)
    );
}

#[test]
fn degenerate_m1_zero_single_pixel_and_few_pixel_objects() {
    let plane = Plane::fronto_parallel(0.5).unwrap();
    // One pixel: M1 = mu20 + mu02 = 0.
    let one = mask(8, 8, |u, v| u == 3 && v == 4);
    assert_eq!(
        ThesisFeatures::from_raw(&one, 3.5, 3.5),
        Err(FeatureError::ZeroSpread)
    );
    assert_eq!(
        ThesisFeatures::interaction_from_raw(&one, 3.5, 3.5, FOCAL, &plane),
        Err(FeatureError::ZeroSpread)
    );
    let n = NormalizedMoments::from_pixels(&one.central().unwrap(), 3.5, 3.5, FOCAL).unwrap();
    let r = TahriReference::new(n.m00, 0.5).unwrap();
    assert_eq!(
        TahriFeatures::from_moments(&n, &r),
        Err(FeatureError::ZeroSpread)
    );
    assert_eq!(
        ChaumettePxPy::from_moments(&n),
        Err(FeatureError::ZeroSpread)
    );
    // Two, three and four pixels: defined, finite (or an error value), never NaN.
    let shapes: [&dyn Fn(u32, u32) -> bool; 3] = [
        &|u, v| v == 2 && (2..4).contains(&u),
        &|u, v| [(2, 2), (3, 2), (2, 3)].contains(&(u, v)),
        &|u, v| [(1, 1), (2, 1), (2, 2), (4, 3)].contains(&(u, v)),
    ];
    for (k, shape) in shapes.iter().enumerate() {
        let m = mask(8, 8, shape);
        let s = ThesisFeatures::from_raw(&m, 3.5, 3.5).unwrap();
        assert!(s.to_array().iter().all(|v| v.is_finite()), "shape {k}");
        let l = ThesisFeatures::interaction_from_raw(&m, 3.5, 3.5, FOCAL, &plane).unwrap();
        assert!(l.iter().all(|v| v.is_finite()), "shape {k}");
        let n = NormalizedMoments::from_pixels(&m.central().unwrap(), 3.5, 3.5, FOCAL).unwrap();
        match TahriFeatures::interaction(&n, &TahriReference::new(n.m00, 0.5).unwrap(), &plane) {
            Ok(l) => assert!(l.iter().all(|v| v.is_finite()), "shape {k}"),
            Err(e) => assert!(
                matches!(e, FeatureError::InvariantUndefined),
                "shape {k}: {e}"
            ),
        }
    }
    // An empty mask has no features.
    let none = mask(8, 8, |_, _| false);
    assert_eq!(
        ThesisFeatures::from_raw(&none, 3.5, 3.5),
        Err(FeatureError::NoObject)
    );
}

#[test]
fn degenerate_symmetric_objects_in_the_tahri_set() {
    // A centrally symmetric object: mu3 = 0 exactly (integer rectangle mask), so the ViSP
    // symmetry test picks Sx, Sy (both 0 here), and C4, C6 are an error value when forced.
    let m = mask(40, 30, |u, v| (5..25).contains(&u) && (8..18).contains(&v));
    let n = NormalizedMoments::from_pixels(&m.central().unwrap(), 19.5, 14.5, FOCAL).unwrap();
    let plane = Plane::new(0.05, -0.1, 1.0).unwrap();
    let r = TahriReference::of_desired(&n, 1.0).unwrap();
    let f = TahriFeatures::from_moments(&n, &r).unwrap();
    assert_eq!(f.pair, TahriPair::SxSy);
    assert_eq!((f.r1, f.r2), (0.0, 0.0));
    assert!((f.an - 1.0).abs() < 1e-15, "an = Z* at the reference area");
    let l = TahriFeatures::interaction(&n, &r, &plane).unwrap();
    assert!(l.iter().all(|v| v.is_finite()));
    let forced = TahriReference {
        orientation: Some(([1.0; 4], 0.0)),
        ..r
    };
    assert_eq!(
        TahriFeatures::from_moments(&n, &forced),
        Err(FeatureError::InvariantUndefined)
    );
    // Invalid references and planes are errors, not NaN.
    assert!(matches!(
        TahriReference::new(-1.0, 1.0),
        Err(FeatureError::InvalidReference { name: "area", .. })
    ));
    assert!(matches!(
        TahriReference::new(1.0, f64::NAN),
        Err(FeatureError::InvalidReference { name: "depth", .. })
    ));
    let behind = Plane::new(0.0, 0.0, -1.0).unwrap();
    assert!(matches!(
        TahriFeatures::interaction(&n, &r, &behind),
        Err(FeatureError::BehindCamera(_))
    ));
    assert!(matches!(
        Plane::new(f64::INFINITY, 0.0, 1.0),
        Err(FeatureError::InvalidPlane { .. })
    ));
}

#[test]
fn tahri_alpha_is_disambiguated_by_third_order_moments_as_visp_does() {
    // The non-symmetric polygon turned by 150 deg about the optical axis: 0.5 atan2 gives
    // 150 - 180 = -30 deg plus the polygon's own angle; ViSP's test moves it back by pi.
    let desired = Scene::new(&visp_polygon(), [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]).normalized();
    let mut r = TahriReference::of_desired(&desired, 1.0).unwrap();
    r.symmetry_threshold = 1e-12;
    let a0 = TahriFeatures::from_moments(&desired, &r).unwrap().alpha;
    for turn in [20.0f64, 150.0, -150.0] {
        let m = Scene::new(&visp_polygon(), [0.0, 0.0, 1.0], [0.0, 0.0, turn]).normalized();
        let f = TahriFeatures::from_moments(&m, &r).unwrap();
        assert_eq!(f.pair, TahriPair::C4C6);
        let mut d = f.alpha - a0 - turn.to_radians();
        d -= 2.0 * PI * (d / (2.0 * PI)).round();
        assert!(
            d.abs() < 1e-9,
            "turn {turn}: alpha {} vs {}",
            f.alpha,
            a0 + turn.to_radians()
        );
    }
}

#[test]
fn thesis_eq_3_39_wy_column_fails_the_same_finite_differences() {
    // The thesis' eq. 3.39 (fronto-parallel, normalized: lambda = 1) writes the wy entry as
    // -(i+j+3) mu_{i+1,j} - i yg mu_{i+1,j-1} + (2i+j+3) xg mu_ij + 4i n20 mu_{i-1,j} + 4j n11 mu_{i,j-1}.
    // The same differences that pass the corrected rows must reject it.
    let scene = Scene::new(&visp_polygon(), [0.05, -0.03, 0.8], [0.0, 0.0, 30.0]);
    let m = scene.normalized();
    let plane = scene.plane();
    let u = |i: isize, j: isize| m.mu(i, j);
    let (n20, n11) = (m.mu[2][0] / m.m00, m.mu[1][1] / m.m00);
    let mut worst = 0f64;
    for (i, j) in [(2usize, 0usize), (1, 1), (0, 2), (2, 1), (1, 2), (3, 0)] {
        let (ii, jj, fi, fj) = (i as isize, j as isize, i as f64, j as f64);
        let thesis_wy = -((i + j + 3) as f64) * u(ii + 1, jj) - fi * m.yg * u(ii + 1, jj - 1)
            + (2 * i + j + 3) as f64 * m.xg * u(ii, jj)
            + 4.0 * fi * n20 * u(ii - 1, jj)
            + 4.0 * fj * n11 * u(ii, jj - 1);
        let fd = finite_differences(&scene, 1, &[], |s| vec![s.normalized().mu[i][j]]);
        let fixed = interaction::central_moment(&m, i, j, &plane).unwrap()[4];
        let scale = fd.row(0).amax();
        assert!(
            (fixed - fd[(0, 4)]).abs() <= TOL * scale,
            "corrected mu{i}{j}"
        );
        worst = worst.max((thesis_wy - fd[(0, 4)]).abs() / scale);
    }
    assert!(
        worst > 1e-2,
        "eq. 3.39 should be visibly wrong, worst error {worst:.2e}"
    );
    println!("eq. 3.39 wy entry: worst relative error {worst:.2e}");
}
