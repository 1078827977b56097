//! Model-based friction compensation for comparison (paper Sec. VI): the Coulomb and viscous
//! model of eq. (4) with the nominal Table I values, tau_fm = f_c sgn(theta_m') + f_v theta_m'.
//!
//! ```
//! use frictiond::friction::model_friction;
//! use frictiond_model::dynamics::V7;
//! let f_c = V7::repeat(2.0);
//! let f_v = V7::repeat(10.0);
//! let v = V7::from_column_slice(&[0.1, -0.1, 0.0, 1e-4, 0.0, 0.0, 0.0]);
//! let tau = model_friction(&f_c, &f_v, &v, 1e-3);
//! assert_eq!(tau[0], 2.0 + 1.0);
//! assert_eq!(tau[1], -3.0);
//! assert!((tau[3] - 1e-3).abs() < 1e-15); // inside the dead band only the viscous part
//! ```

use frictiond_model::dynamics::V7;

/// sgn with sgn(0) = 0 (`f64::signum` gives 1 for +0), the sgn of eq. (4).
pub fn sgn(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Model friction per motor [Nm], eq. (4); sgn(v) is taken as 0 for |v| below `deadband`
/// [rad/s] so that encoder noise at standstill does not chatter f_c back and forth.
pub fn model_friction(f_c: &V7, f_v: &V7, v: &V7, deadband: f64) -> V7 {
    V7::from_fn(|i, _| {
        let sgn = if v[i] > deadband {
            1.0
        } else if v[i] < -deadband {
            -1.0
        } else {
            0.0
        };
        f_c[i] * sgn + f_v[i] * v[i]
    })
}
