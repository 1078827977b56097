//! The JSON writer of the encoder: an object into a reused String, numbers by itoa and ryu,
//! a payload's fields walked by its table.

use frictiond_contract::fields::{values, Fields, Value};

/// A JSON object being written.
pub(crate) struct Obj<'a> {
    out: &'a mut String,
    first: bool,
}

impl<'a> Obj<'a> {
    pub(crate) fn new(out: &'a mut String) -> Self {
        out.push('{');
        Self { out, first: true }
    }

    fn key(&mut self, k: &str) {
        if !self.first {
            self.out.push(',');
        }
        self.first = false;
        push_str(self.out, k);
        self.out.push(':');
    }

    pub(crate) fn u64(&mut self, k: &str, v: u64) {
        self.key(k);
        self.out.push_str(itoa::Buffer::new().format(v));
    }

    pub(crate) fn opt_u64(&mut self, k: &str, v: Option<u64>) {
        self.key(k);
        match v {
            Some(v) => self.out.push_str(itoa::Buffer::new().format(v)),
            None => self.out.push_str("null"),
        }
    }

    pub(crate) fn opt_f64(&mut self, k: &str, v: Option<f64>) {
        self.key(k);
        push_f64(self.out, v.unwrap_or(f64::NAN));
    }

    pub(crate) fn str(&mut self, k: &str, v: &str) {
        self.key(k);
        push_str(self.out, v);
    }

    pub(crate) fn obj(&mut self, k: &str, body: impl FnOnce(&mut Obj)) {
        self.key(k);
        let mut o = Obj::new(self.out);
        body(&mut o);
        o.end();
    }

    pub(crate) fn bool(&mut self, k: &str, v: bool) {
        self.key(k);
        self.out.push_str(if v { "true" } else { "false" });
    }

    pub(crate) fn null(&mut self, k: &str) {
        self.key(k);
        self.out.push_str("null");
    }

    pub(crate) fn end(self) {
        self.out.push('}');
    }

    /// Every field of `p` in table order, then what `extra` adds to each object (`path` is ""
    /// for the payload, the field name for a nested struct).
    pub(crate) fn fields(&mut self, p: &dyn Fields, path: &str, extra: &Extra<'_>) {
        for (f, v) in values(p) {
            self.key(f.name);
            match v {
                Value::U8(x) => push_text(self.out, x),
                Value::U32(x) => self.numbers(x, f.len > 0, push_int),
                Value::I32(x) => self.numbers(x, f.len > 0, push_int),
                Value::U64(x) => self.numbers(x, f.len > 0, push_int),
                Value::I64(x) => self.numbers(x, f.len > 0, push_int),
                Value::F64(x) => self.numbers(x, f.len > 0, |o, v| push_f64(o, *v)),
                Value::Table(t) => {
                    let mut o = Obj::new(self.out);
                    o.fields(t, f.name, extra);
                    o.end();
                }
            }
        }
        extra(path, p, self);
    }

    fn numbers<T>(&mut self, x: &[T], array: bool, mut one: impl FnMut(&mut String, &T)) {
        if !array {
            if let Some(v) = x.first() {
                one(self.out, v);
            }
            return;
        }
        self.out.push('[');
        for (i, v) in x.iter().enumerate() {
            if i > 0 {
                self.out.push(',');
            }
            one(self.out, v);
        }
        self.out.push(']');
    }
}

/// Adds derived keys to an object of a payload: `(path, the struct, the object)`.
pub(crate) type Extra<'a> = dyn Fn(&str, &dyn Fields, &mut Obj) + 'a;

fn push_int<T: itoa::Integer + Copy>(out: &mut String, v: &T) {
    out.push_str(itoa::Buffer::new().format(*v));
}

fn push_f64(out: &mut String, v: f64) {
    if v.is_finite() {
        out.push_str(ryu::Buffer::new().format_finite(v));
    } else {
        out.push_str("null");
    }
}

/// A JSON string, escaped.
fn push_str(out: &mut String, s: &str) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 => {
                out.push_str(&format!("\\u{:04x}", c as u32));
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

/// A text field: its bytes up to the first NUL, as UTF-8 (invalid sequences replaced).
fn push_text(out: &mut String, bytes: &[u8]) {
    let end = bytes.iter().position(|b| *b == 0).unwrap_or(bytes.len());
    push_str(out, &String::from_utf8_lossy(&bytes[..end]));
}
