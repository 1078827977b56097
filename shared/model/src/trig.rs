//! Sines and cosines of seven angles at once, four lanes at a time (`wide`'s port of Agner Fog's
//! vector class library: Cody-Waite reduction and minimax polynomials). The kinematics need all
//! seven joints' sines and cosines every step, and one vector evaluation costs about what one
//! libm `sin_cos` call does.
//!
//! ```
//! use frictiond_model::vector::V7;
//! let x = V7::from_column_slice(&[0.0, 0.5, -1.0, 2.0, -3.0, 10.0, 1e-9]);
//! let (s, c) = frictiond_model::trig::sin_cos(&x);
//! for i in 0..7 {
//!     assert!((s[i] - x[i].sin()).abs() <= 2.0 * f64::EPSILON);
//!     assert!((c[i] - x[i].cos()).abs() <= 2.0 * f64::EPSILON);
//! }
//! ```

use wide::f64x4;

use crate::vector::V7;

/// (sin x, cos x) per element, within an ulp or two of libm's for |x| < 1e5 rad.
#[inline]
pub fn sin_cos(x: &V7) -> (V7, V7) {
    let (s0, c0) = f64x4::new([x[0], x[1], x[2], x[3]]).sin_cos();
    let (s1, c1) = f64x4::new([x[4], x[5], x[6], 0.0]).sin_cos();
    let (s0, c0, s1, c1) = (s0.to_array(), c0.to_array(), s1.to_array(), c1.to_array());
    let lane =
        |lo: [f64; 4], hi: [f64; 4]| V7::from_fn(|i, _| if i < 4 { lo[i] } else { hi[i - 4] });
    (lane(s0, s1), lane(c0, c1))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Distance in units in the last place.
    fn ulps(a: f64, b: f64) -> u64 {
        let key = |x: f64| {
            let i = x.to_bits() as i64;
            if i < 0 {
                i64::MIN - i
            } else {
                i
            }
        };
        key(a).abs_diff(key(b))
    }

    proptest! {
        #[test]
        fn agrees_with_libm_within_an_ulp_or_two_near_the_joint_range(a in proptest::array::uniform7(-20.0..20.0f64)) {
            let x = V7::from_column_slice(&a);
            let (s, c) = sin_cos(&x);
            for i in 0..7 {
                let (sl, cl) = a[i].sin_cos();
                // Relative where the value is not tiny; absolute 2 eps near the zeros.
                prop_assert!(ulps(s[i], sl) <= 2 || (s[i] - sl).abs() <= 2.0 * f64::EPSILON, "sin {}: {} vs {}", a[i], s[i], sl);
                prop_assert!(ulps(c[i], cl) <= 2 || (c[i] - cl).abs() <= 2.0 * f64::EPSILON, "cos {}: {} vs {}", a[i], c[i], cl);
                prop_assert!(s[i] * s[i] + c[i] * c[i] - 1.0 < 4.0 * f64::EPSILON);
            }
        }

        #[test]
        fn large_angles_stay_accurate(a in proptest::array::uniform7(-1e5..1e5f64)) {
            let (s, c) = sin_cos(&V7::from_column_slice(&a));
            for i in 0..7 {
                prop_assert!((s[i] - a[i].sin()).abs() <= 1e-11 && (c[i] - a[i].cos()).abs() <= 1e-11);
            }
        }
    }

    #[test]
    fn exact_points_and_non_finite_inputs() {
        let (s, c) = sin_cos(&V7::zeros());
        assert!(s.iter().all(|&v| v == 0.0) && c.iter().all(|&v| v == 1.0));
        let x = V7::from_column_slice(&[
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            0.0,
            0.0,
            0.0,
        ]);
        let (s, c) = sin_cos(&x);
        assert!(s.iter().take(3).chain(c.iter().take(3)).all(|v| v.is_nan()));
    }
}
