//! The joint-space vectors and matrices every part of the model computes with: fixed-size
//! nalgebra types on the stack, so nothing allocates.
//!
//! ```
//! use frictiond_model::vector::{M7, N, V7};
//! let q = V7::repeat(0.5);
//! assert_eq!((M7::identity() * q)[N - 1], 0.5);
//! ```

use nalgebra::{SMatrix, SVector};

/// Number of joints.
pub const N: usize = 7;
/// A joint-space vector (q \[rad\], q' [rad/s], q'' [rad/s^2], tau \[Nm\]).
pub type V7 = SVector<f64, N>;
/// A joint-space matrix (M [kg m^2], C [kg m^2/s], ...).
pub type M7 = SMatrix<f64, N, N>;
