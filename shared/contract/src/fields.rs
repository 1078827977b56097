//! The table of every payload: one [`Table`] per struct, derived from the struct itself
//! (`#[derive(Table)]`, crate `frictiond-contract-derive`), with each field's name, element type,
//! length, whether it is per joint, offset, unit and description. Everything that lists the
//! fields of a payload (the JSON encoder, schema and decoder of recordings, the replay comparer,
//! the monitor's counters, the Python mirror, the C header's checks) walks this table, so a new
//! field is written once: in the struct, with its doc comment ending in its unit.
//!
//! ```
//! use frictiond_contract::fields::{Described, Fields, Value};
//! use frictiond_contract::SensorSample;
//! let t = SensorSample::TABLE;
//! let (i, theta_m) = t.field("theta_m").unwrap();
//! assert!(theta_m.per_joint);
//! assert_eq!((theta_m.offset, theta_m.unit), (32, "rad"));
//! let mut s = SensorSample::zeroed();
//! s.theta_m[2] = 0.5;
//! let Some(Value::F64(v)) = s.value(i) else { panic!() };
//! assert_eq!(v[2], 0.5);
//! ```

/// The element type of a field.
#[derive(Debug, Clone, Copy)]
pub enum Elem {
    /// `u8`: the bytes of a NUL-padded UTF-8 text.
    U8,
    /// `u32`.
    U32,
    /// `i32`.
    I32,
    /// `u64`.
    U64,
    /// `i64`.
    I64,
    /// `f64`.
    F64,
    /// A struct of the contract, with its own table.
    Table(&'static Table),
}

impl Elem {
    /// Size of one element [bytes].
    pub const fn size(self) -> usize {
        match self {
            Elem::U8 => 1,
            Elem::U32 | Elem::I32 => 4,
            Elem::U64 | Elem::I64 | Elem::F64 => 8,
            Elem::Table(t) => t.size,
        }
    }

    /// The Rust name of the element type (`u32`, `f64`, `Histogram`).
    pub const fn name(self) -> &'static str {
        match self {
            Elem::U8 => "u8",
            Elem::U32 => "u32",
            Elem::I32 => "i32",
            Elem::U64 => "u64",
            Elem::I64 => "i64",
            Elem::F64 => "f64",
            Elem::Table(t) => t.name,
        }
    }
}

/// What a counter counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Counter {
    /// Normal events (cycles, streams): any value is fine.
    Normal,
    /// Anomalies (overruns, errors, rejected samples): a non-zero value is worth a look.
    Anomaly,
}

/// One field of a payload.
#[derive(Debug, Clone, Copy)]
pub struct Field {
    /// Name, as in Rust, C, Python and JSON.
    pub name: &'static str,
    /// Element type.
    pub elem: Elem,
    /// Array length; 0 for a scalar.
    pub len: usize,
    /// One entry per joint (an array of `MAX_JOINTS`).
    pub per_joint: bool,
    /// Offset in the payload [bytes].
    pub offset: usize,
    /// Unit (`rad`, `Nm`, `ns`), "" for none.
    pub unit: &'static str,
    /// What it means, from the doc comment.
    pub doc: &'static str,
    /// A `LoopStats` counter (cumulative since the loop started, shown by the monitor), and
    /// which kind.
    pub counter: Option<Counter>,
    /// Names of the array's entries (the reject reasons of `LoopStats::rejected`).
    pub names: Option<&'static [&'static str]>,
}

impl Field {
    /// Elements: the array length, 1 for a scalar.
    pub const fn count(&self) -> usize {
        if self.len == 0 {
            1
        } else {
            self.len
        }
    }

    /// Size [bytes].
    pub const fn size(&self) -> usize {
        self.count() * self.elem.size()
    }

    /// A text: an array of bytes holding NUL-padded UTF-8.
    pub const fn is_text(&self) -> bool {
        matches!(self.elem, Elem::U8)
    }

    /// The name of entry `i` of an array: from [`Field::names`], else `slot<i>`.
    pub fn entry_name(&self, i: usize) -> std::borrow::Cow<'static, str> {
        match self.names.and_then(|n| n.get(i)) {
            Some(n) => (*n).into(),
            None => format!("slot{i}").into(),
        }
    }
}

/// The table of one struct of the contract.
#[derive(Debug)]
pub struct Table {
    /// Rust name (`SensorSample`).
    pub name: &'static str,
    /// iceoryx2 type name (`frictiond::SensorSample`), "" for a struct that is only a part.
    pub type_name: &'static str,
    /// What it is, from the doc comment.
    pub doc: &'static str,
    /// Size [bytes].
    pub size: usize,
    /// Alignment [bytes].
    pub align: usize,
    /// Every field, in layout order.
    pub fields: &'static [Field],
}

impl Table {
    /// The field named `name` and its index.
    pub fn field(&self, name: &str) -> Option<(usize, &'static Field)> {
        self.fields.iter().enumerate().find(|(_, f)| f.name == name)
    }
}

/// A field's value, as a slice (one element for a scalar).
#[derive(Clone, Copy)]
pub enum Value<'a> {
    /// `u8` bytes.
    U8(&'a [u8]),
    /// `u32`.
    U32(&'a [u32]),
    /// `i32`.
    I32(&'a [i32]),
    /// `u64`.
    U64(&'a [u64]),
    /// `i64`.
    I64(&'a [i64]),
    /// `f64`.
    F64(&'a [f64]),
    /// A struct.
    Table(&'a dyn Fields),
}

/// A field's value, writable.
pub enum ValueMut<'a> {
    /// `u8` bytes.
    U8(&'a mut [u8]),
    /// `u32`.
    U32(&'a mut [u32]),
    /// `i32`.
    I32(&'a mut [i32]),
    /// `u64`.
    U64(&'a mut [u64]),
    /// `i64`.
    I64(&'a mut [i64]),
    /// `f64`.
    F64(&'a mut [f64]),
    /// A struct.
    Table(&'a mut dyn Fields),
}

/// A struct's fields by index, in table order (object safe).
pub trait Fields {
    /// The struct's table.
    fn table(&self) -> &'static Table;
    /// The struct itself, to downcast to its type.
    fn as_any(&self) -> &dyn core::any::Any;
    /// Field `i`'s value.
    fn value(&self, i: usize) -> Option<Value<'_>>;
    /// Field `i`'s value, writable.
    fn value_mut(&mut self, i: usize) -> Option<ValueMut<'_>>;
}

/// The table of a struct, known without a value.
pub trait Described: Fields {
    /// The table.
    const TABLE: &'static Table;
}

/// Every field of `p` with its value.
pub fn values(p: &dyn Fields) -> impl Iterator<Item = (&'static Field, Value<'_>)> {
    p.table()
        .fields
        .iter()
        .enumerate()
        .filter_map(move |(i, f)| p.value(i).map(|v| (f, v)))
}

/// The bytes of `p` as the contract lays them out (little-endian, field by field at its
/// offset), for checks against what travels in shared memory.
pub fn to_le_bytes(p: &dyn Fields) -> Vec<u8> {
    let mut out = vec![0u8; p.table().size];
    write_le(p, &mut out, 0);
    out
}

fn write_le(p: &dyn Fields, out: &mut [u8], base: usize) {
    fn put<const N: usize>(out: &mut [u8], at: usize, bytes: impl Iterator<Item = [u8; N]>) {
        for (k, b) in bytes.enumerate() {
            out[at + k * N..at + (k + 1) * N].copy_from_slice(&b);
        }
    }
    for (f, v) in values(p) {
        let at = base + f.offset;
        match v {
            Value::U8(x) => out[at..at + x.len()].copy_from_slice(x),
            Value::U32(x) => put(out, at, x.iter().map(|v| v.to_le_bytes())),
            Value::I32(x) => put(out, at, x.iter().map(|v| v.to_le_bytes())),
            Value::U64(x) => put(out, at, x.iter().map(|v| v.to_le_bytes())),
            Value::I64(x) => put(out, at, x.iter().map(|v| v.to_le_bytes())),
            Value::F64(x) => put(out, at, x.iter().map(|v| v.to_le_bytes())),
            Value::Table(t) => write_le(t, out, at),
        }
    }
}
