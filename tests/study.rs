//! Studies: the Table 3-1 sensitivity pattern, the occlusion comparison and the determinism of
//! a Monte-Carlo study.

use ibvs::study::sensitivity::{Axis, SensitivityConfig, measure};

/// Thesis Table 3-1 / section 3.2.2: `sx` responds to rotation about x and `sy` about y, with a
/// sign that follows the rotation's sign; Chaumette's `Px` does not change sign.
#[test]
fn table_3_1_sx_follows_x_and_sy_follows_y() {
    let r = measure(&SensitivityConfig::default(), "test").unwrap();
    for row in &r.rows {
        eprintln!(
            "{:?} {:>6.1}: e_sx {:+.6} e_sy {:+.6} e_Px {:+.6} e_Py {:+.6}",
            row.axis, row.angle_deg, row.errors.sx, row.errors.sy, row.errors.px, row.errors.py
        );
    }
    let p = r.pattern;
    assert!(p.sx_follows_x, "sx does not follow rotation about x: {p:?}");
    assert!(p.sy_follows_y, "sy does not follow rotation about y: {p:?}");
    // The pattern is a property of the errors, checked here directly too.
    let e = |axis: Axis, angle: f64| {
        r.rows
            .iter()
            .find(|row| row.axis == axis && row.angle_deg == angle)
            .unwrap()
            .errors
    };
    for a in [10.0, 20.0, 30.0] {
        assert!(
            e(Axis::X, a).sx * e(Axis::X, -a).sx < 0.0,
            "e_sx about x, +-{a} deg"
        );
        assert!(
            e(Axis::Y, a).sy * e(Axis::Y, -a).sy < 0.0,
            "e_sy about y, +-{a} deg"
        );
        assert!(e(Axis::X, a).sy.abs() <= 0.1 * e(Axis::X, a).sx.abs());
        assert!(e(Axis::Y, a).sx.abs() <= 0.1 * e(Axis::Y, a).sy.abs());
        // Px is even in the rotation: same sign both ways (or zero).
        assert!(
            e(Axis::X, a).px * e(Axis::X, -a).px >= 0.0,
            "e_Px about x, +-{a} deg"
        );
    }
}

use ibvs::backend::BackendKind;
use ibvs::control::Method;
use ibvs::study::Envelope;
use ibvs::study::compare::compare;
use ibvs::study::montecarlo::{StudyConfig, run_study};
use ibvs::study::simulated::{SimOcclusion, SimRunner};

/// Thesis Table 5-4: with one corner hidden the point-based method finds a different number of
/// corners and cannot start; the moment-based method keeps servoing.
#[test]
fn occlusion_stops_points_and_not_moments() {
    // Full runs (about 70 iterations each): Table 5-4 is about how they end.
    let bench = SimOcclusion::new("occlusion", BackendKind::Cpu, None, Some(2.5)).unwrap();
    let r = compare(&bench, &[Method::Thesis, Method::Points], "test").unwrap();
    let taught = r.desired.corners.as_ref().unwrap().len();
    assert_eq!(
        taught, 4,
        "the taught rectangle has 4 corners: {:?}",
        r.desired.corners
    );
    assert_eq!(r.regular.corners.as_ref().unwrap().len(), 4);
    assert!(r.regular_corner_errors.is_ok());
    // The card cuts one corner off: a pentagon.
    assert_eq!(r.occluded.corners.as_ref().unwrap().len(), 5);
    let e2 = r.occluded_corner_errors.as_ref().unwrap_err();
    assert!(e2.contains("do not match"), "{e2}");
    let run = |m: Method, occluded: bool| {
        &r.runs
            .iter()
            .find(|x| x.method == m && x.occluded == occluded)
            .unwrap()
            .outcome
    };
    let points = run(Method::Points, true);
    assert_eq!(
        points.category,
        ibvs::study::Category::Stop(ibvs::StopCause::CornerCount),
        "{points:?}"
    );
    assert_eq!(points.iterations, 0);
    for occluded in [false, true] {
        let moments = run(Method::Thesis, occluded);
        assert!(moments.converged, "occluded {occluded}: {moments:?}");
    }
    let points_regular = run(Method::Points, false);
    assert!(points_regular.converged, "{points_regular:?}");
}

/// The same seed gives the same study, byte for byte.
#[test]
fn a_study_is_deterministic_for_a_seed() {
    let config = StudyConfig {
        trials: 2,
        seed: 42,
        methods: vec![Method::Thesis, Method::Points],
        shapes: vec!["rectangle".into(), "star".into()],
        envelope: Envelope::default(),
        accurate_translation_m: 0.005,
        accurate_rotation_deg: 1.0,
    };
    let shapes = config.shapes.clone();
    let runner = SimRunner::new(&shapes, BackendKind::Cpu, Some(10), Some(2.5)).unwrap();
    let a = run_study(&config, &runner, "test", &|| {}).unwrap();
    let b = run_study(&config, &runner, "test", &|| {}).unwrap();
    let (ja, jb) = (
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap(),
    );
    assert_eq!(ja, jb);
    assert_eq!(a.trials.len(), 2);
    assert!(a.trials.iter().all(|t| t.outcomes.len() == 2));
    // Every run really ran the loop (or says why it could not).
    for t in &a.trials {
        for o in &t.outcomes {
            assert!(
                o.outcome.iterations > 0 || !o.outcome.reason.is_empty(),
                "{o:?}"
            );
        }
    }
    // Another seed gives other starts.
    let c = run_study(&StudyConfig { seed: 43, ..config }, &runner, "test", &|| {}).unwrap();
    assert_ne!(a.trials[0].start, c.trials[0].start);
}
