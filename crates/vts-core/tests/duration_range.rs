//! Property tests of `DurationRange`: the map from a policy's [-1, 1] onto the range, its
//! inverse, the clamp, and that no way of building one skips its check.

use proptest::prelude::*;
use vts_core::DurationRange;

/// Any valid range: 0 < min <= max, from a hundredth of a millisecond to minutes.
fn range() -> impl Strategy<Value = DurationRange> {
    (1e-5..10.0_f64, prop_oneof![Just(0.0), 0.0..100.0_f64])
        .prop_map(|(min, width)| DurationRange::new(min, min + width).unwrap())
}

proptest! {
    #[test]
    fn from_unit_lands_in_the_range_and_keeps_the_order(r in range(), a in -3.0..3.0_f64, b in -3.0..3.0_f64) {
        let (da, db) = (r.from_unit(a), r.from_unit(b));
        for d in [da, db] {
            prop_assert!(r.min() <= d && d <= r.max(), "{d} outside [{}, {}]", r.min(), r.max());
        }
        if a <= b {
            prop_assert!(da <= db, "{a} -> {da}, {b} -> {db}");
        }
        prop_assert_eq!(r.from_unit(-1.0), r.min());
        prop_assert!((r.from_unit(1.0) - r.max()).abs() <= 1e-12 * r.max());
    }

    #[test]
    fn to_unit_inverts_from_unit(r in range(), u in -1.0..1.0_f64) {
        let back = r.to_unit(r.from_unit(u));
        prop_assert!((-1.0..=1.0).contains(&back));
        if r.max() > r.min() {
            // Rounding of min + (u + 1) / 2 * width, relative to the width.
            let tolerance = 1e-9 * (1.0 + r.max() / (r.max() - r.min()));
            prop_assert!((back - u).abs() <= tolerance, "{u} -> {back}");
        } else {
            prop_assert_eq!(back, 0.0);
        }
    }

    #[test]
    fn clamp_lands_in_the_range_and_keeps_what_is_inside(r in range(), d in -10.0..200.0_f64) {
        let c = r.clamp(d);
        prop_assert!(r.min() <= c && c <= r.max());
        if r.min() <= d && d <= r.max() {
            prop_assert_eq!(c, d);
        }
        prop_assert!(r.to_unit(d).abs() <= 1.0);
    }

    #[test]
    fn a_deserialised_range_is_checked_as_new_checks_it(min in -1.0..2.0_f64, max in -1.0..2.0_f64) {
        let json = format!(r#"{{"min":{min},"max":{max}}}"#);
        let parsed = serde_json::from_str::<DurationRange>(&json);
        match DurationRange::new(min, max) {
            Ok(r) => prop_assert_eq!(parsed.unwrap(), r),
            Err(e) => {
                let err = parsed.unwrap_err().to_string();
                prop_assert!(err.contains(&e.to_string()), "{err} vs {e}");
            }
        }
    }
}

#[test]
fn a_range_serialises_as_its_two_bounds_and_refuses_others() {
    let r = DurationRange::new(0.01, 1.0).unwrap();
    assert_eq!(
        serde_json::to_string(&r).unwrap(),
        r#"{"min":0.01,"max":1.0}"#
    );
    let err = serde_json::from_str::<DurationRange>(r#"{"min":0.5,"max":0.1}"#)
        .unwrap_err()
        .to_string();
    assert!(err.contains("t_min <= t_max"), "{err}");
    assert!(serde_json::from_str::<DurationRange>(r#"{"min":0.01,"max":1.0,"mid":0.5}"#).is_err());
}
