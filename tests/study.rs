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
        assert!(e(Axis::X, a).sx * e(Axis::X, -a).sx < 0.0, "e_sx about x, +-{a} deg");
        assert!(e(Axis::Y, a).sy * e(Axis::Y, -a).sy < 0.0, "e_sy about y, +-{a} deg");
        assert!(e(Axis::X, a).sy.abs() <= 0.1 * e(Axis::X, a).sx.abs());
        assert!(e(Axis::Y, a).sx.abs() <= 0.1 * e(Axis::Y, a).sy.abs());
        // Px is even in the rotation: same sign both ways (or zero).
        assert!(e(Axis::X, a).px * e(Axis::X, -a).px >= 0.0, "e_Px about x, +-{a} deg");
    }
}
