//! The first field in which two payloads differ, walking their field table: numbers bit for
//! bit, except that two non-finite values are equal (JSON cannot tell them apart). The replay
//! comparer of `frictiond replay`.
//!
//! ```
//! use frictiond_contract::Telemetry;
//! use frictiond_record::compare::first_difference;
//! let a = Telemetry::zeroed();
//! let mut b = a;
//! b.tau_f_hat[3] = f64::from_bits(1);
//! let d = first_difference(&a, &b, &[]).unwrap();
//! assert_eq!(d.field, "tau_f_hat[3]");
//! assert_eq!((d.recorded.as_str(), d.replayed.as_str()), ("0e0", "5e-324"));
//! ```

use frictiond_contract::fields::{values, Fields, Value};

/// Where two payloads differ.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Difference {
    /// The field's path, `u_m[2]` or `wake_latency.count`.
    pub field: String,
    /// The first payload's value.
    pub recorded: String,
    /// The second payload's value.
    pub replayed: String,
}

/// Equal bit for bit, or both non-finite.
fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (!a.is_finite() && !b.is_finite())
}

fn entries<T>(
    name: &str,
    array: bool,
    a: &[T],
    b: &[T],
    eq: impl Fn(&T, &T) -> bool,
    show: impl Fn(&T) -> String,
) -> Option<Difference> {
    a.iter()
        .zip(b)
        .enumerate()
        .find(|(_, (x, y))| !eq(x, y))
        .map(|(i, (x, y))| Difference {
            field: if array {
                format!("{name}[{i}]")
            } else {
                name.to_string()
            },
            recorded: show(x),
            replayed: show(y),
        })
}

/// The first field of `a` and `b` (of the same table) that differs, in table order; fields named
/// in `skip` are not compared.
pub fn first_difference(a: &dyn Fields, b: &dyn Fields, skip: &[&str]) -> Option<Difference> {
    for ((f, x), (_, y)) in values(a).zip(values(b)) {
        if skip.contains(&f.name) {
            continue;
        }
        let arr = f.len > 0;
        let d = match (x, y) {
            (Value::U8(x), Value::U8(y)) => {
                entries(f.name, arr, x, y, |a, b| a == b, u8::to_string)
            }
            (Value::U32(x), Value::U32(y)) => {
                entries(f.name, arr, x, y, |a, b| a == b, u32::to_string)
            }
            (Value::I32(x), Value::I32(y)) => {
                entries(f.name, arr, x, y, |a, b| a == b, i32::to_string)
            }
            (Value::U64(x), Value::U64(y)) => {
                entries(f.name, arr, x, y, |a, b| a == b, u64::to_string)
            }
            (Value::I64(x), Value::I64(y)) => {
                entries(f.name, arr, x, y, |a, b| a == b, i64::to_string)
            }
            (Value::F64(x), Value::F64(y)) => {
                entries(f.name, arr, x, y, |a, b| same(*a, *b), |v| format!("{v:e}"))
            }
            (Value::Table(x), Value::Table(y)) => first_difference(x, y, &[]).map(|d| Difference {
                field: format!("{}.{}", f.name, d.field),
                ..d
            }),
            _ => Some(Difference {
                field: f.name.to_string(),
                recorded: "a value".into(),
                replayed: "another type".into(),
            }),
        };
        if d.is_some() {
            return d;
        }
    }
    None
}
