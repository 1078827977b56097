//! The cycle's whole state as words, for keyframes (docs/DESIGN.md, "Replay"): every stateful
//! part writes what it remembers and reads it back, in the same order, so `frictiond replay` can
//! start a recording at any keyframe with the state the daemon had there. What the parameters
//! determine (gains, filter coefficients, window lengths) is not saved: the part is rebuilt
//! from the configuration first and then loaded.
//!
//! Words are `u64`: integers as they are, `f64` by their bits, so a state reloads bit for bit.
//! Loading takes words from another process (a recording): a wrong count, a bool that is not
//! 0 or 1, an out-of-range index or an unknown code is an error, never a panic.
//!
//! ```
//! use frictiond::snapshot::{Reader, Snapshot, Writer};
//! let mut words = [0u64; 4];
//! let mut w = Writer::new(&mut words);
//! (1.5f64, Some(7u64)).save(&mut w);
//! let n = w.finish().unwrap();
//! let mut back = (0.0f64, None::<u64>);
//! let mut r = Reader::new(&words[..n]);
//! back.load(&mut r).unwrap();
//! r.finish().unwrap();
//! assert_eq!(back, (1.5, Some(7)));
//! ```

use frictiond_contract::fields::{values, Field, Fields, Value, ValueMut};
use frictiond_contract::Telemetry;
use frictiond_model::dynamics::V7;

/// Why a state could not be saved or loaded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SnapshotError {
    /// The state needs more words than the keyframe holds.
    #[error("the state needs more than the {0} words a keyframe holds")]
    Full(usize),
    /// The words ended before the state did.
    #[error("the keyframe ends after {0} words, before the state does")]
    Short(usize),
    /// Words were left over: the keyframe is of another configuration or build.
    #[error("{0} words are left over: the keyframe was written by another configuration or build")]
    Long(usize),
    /// A word is not a valid value of its part.
    #[error("word {at}: {what}")]
    Invalid {
        /// Index of the word.
        at: usize,
        /// What it should have been.
        what: &'static str,
    },
}

/// Writes words into a fixed buffer; running out is remembered and reported by
/// [`Writer::finish`], so saving never allocates and never panics.
pub struct Writer<'a> {
    words: &'a mut [u64],
    at: usize,
    full: bool,
}

impl<'a> Writer<'a> {
    /// A writer into `words`.
    pub fn new(words: &'a mut [u64]) -> Self {
        Self {
            words,
            at: 0,
            full: false,
        }
    }

    /// Appends one word.
    pub fn word(&mut self, w: u64) {
        match self.words.get_mut(self.at) {
            Some(slot) => {
                *slot = w;
                self.at += 1;
            }
            None => self.full = true,
        }
    }

    /// The number of words written, or why the state did not fit.
    pub fn finish(self) -> Result<usize, SnapshotError> {
        if self.full {
            Err(SnapshotError::Full(self.words.len()))
        } else {
            Ok(self.at)
        }
    }
}

/// Reads words back in the order they were written.
pub struct Reader<'a> {
    words: &'a [u64],
    at: usize,
}

impl<'a> Reader<'a> {
    /// A reader of `words`.
    pub fn new(words: &'a [u64]) -> Self {
        Self { words, at: 0 }
    }

    /// The next word.
    pub fn word(&mut self) -> Result<u64, SnapshotError> {
        let w = self
            .words
            .get(self.at)
            .copied()
            .ok_or(SnapshotError::Short(self.words.len()))?;
        self.at += 1;
        Ok(w)
    }

    /// An error about the word just read.
    pub fn invalid(&self, what: &'static str) -> SnapshotError {
        SnapshotError::Invalid {
            at: self.at.saturating_sub(1),
            what,
        }
    }

    /// Checks that every word was used.
    pub fn finish(self) -> Result<(), SnapshotError> {
        match self.words.len() - self.at {
            0 => Ok(()),
            n => Err(SnapshotError::Long(n)),
        }
    }
}

/// A part of the state that can be saved to words and loaded back.
pub trait Snapshot {
    /// Appends the state.
    fn save(&self, w: &mut Writer);
    /// Reads the state back (written by [`Snapshot::save`] of a part built alike).
    fn load(&mut self, r: &mut Reader) -> Result<(), SnapshotError>;
}

impl Snapshot for u64 {
    fn save(&self, w: &mut Writer) {
        w.word(*self);
    }
    fn load(&mut self, r: &mut Reader) -> Result<(), SnapshotError> {
        *self = r.word()?;
        Ok(())
    }
}

impl Snapshot for u32 {
    fn save(&self, w: &mut Writer) {
        w.word(u64::from(*self));
    }
    fn load(&mut self, r: &mut Reader) -> Result<(), SnapshotError> {
        *self = u32::try_from(r.word()?).map_err(|_| r.invalid("a u32"))?;
        Ok(())
    }
}

impl Snapshot for usize {
    fn save(&self, w: &mut Writer) {
        w.word(*self as u64);
    }
    fn load(&mut self, r: &mut Reader) -> Result<(), SnapshotError> {
        *self = usize::try_from(r.word()?).map_err(|_| r.invalid("an index"))?;
        Ok(())
    }
}

impl Snapshot for u128 {
    fn save(&self, w: &mut Writer) {
        w.word(*self as u64);
        w.word((*self >> 64) as u64);
    }
    fn load(&mut self, r: &mut Reader) -> Result<(), SnapshotError> {
        let lo = r.word()?;
        *self = u128::from(lo) | u128::from(r.word()?) << 64;
        Ok(())
    }
}

impl Snapshot for i64 {
    fn save(&self, w: &mut Writer) {
        w.word(*self as u64);
    }
    fn load(&mut self, r: &mut Reader) -> Result<(), SnapshotError> {
        *self = r.word()? as i64;
        Ok(())
    }
}

impl Snapshot for i32 {
    fn save(&self, w: &mut Writer) {
        w.word(i64::from(*self) as u64);
    }
    fn load(&mut self, r: &mut Reader) -> Result<(), SnapshotError> {
        *self = i32::try_from(r.word()? as i64).map_err(|_| r.invalid("an i32"))?;
        Ok(())
    }
}

impl Snapshot for f64 {
    fn save(&self, w: &mut Writer) {
        w.word(self.to_bits());
    }
    fn load(&mut self, r: &mut Reader) -> Result<(), SnapshotError> {
        *self = f64::from_bits(r.word()?);
        Ok(())
    }
}

impl Snapshot for bool {
    fn save(&self, w: &mut Writer) {
        w.word(u64::from(*self));
    }
    fn load(&mut self, r: &mut Reader) -> Result<(), SnapshotError> {
        *self = match r.word()? {
            0 => false,
            1 => true,
            _ => return Err(r.invalid("0 or 1")),
        };
        Ok(())
    }
}

impl Snapshot for V7 {
    fn save(&self, w: &mut Writer) {
        self.iter().for_each(|x| x.save(w));
    }
    fn load(&mut self, r: &mut Reader) -> Result<(), SnapshotError> {
        self.iter_mut().try_for_each(|x| x.load(r))
    }
}

impl<T: Snapshot, const N: usize> Snapshot for [T; N] {
    fn save(&self, w: &mut Writer) {
        self.iter().for_each(|x| x.save(w));
    }
    fn load(&mut self, r: &mut Reader) -> Result<(), SnapshotError> {
        self.iter_mut().try_for_each(|x| x.load(r))
    }
}

/// A tag word (0 none, 1 some), then the value when there is one.
impl<T: Snapshot + Default> Snapshot for Option<T> {
    fn save(&self, w: &mut Writer) {
        match self {
            None => w.word(0),
            Some(v) => {
                w.word(1);
                v.save(w);
            }
        }
    }
    fn load(&mut self, r: &mut Reader) -> Result<(), SnapshotError> {
        *self = match r.word()? {
            0 => None,
            1 => {
                let mut v = T::default();
                v.load(r)?;
                Some(v)
            }
            _ => return Err(r.invalid("an option tag, 0 or 1")),
        };
        Ok(())
    }
}

impl<A: Snapshot, B: Snapshot> Snapshot for (A, B) {
    fn save(&self, w: &mut Writer) {
        self.0.save(w);
        self.1.save(w);
    }
    fn load(&mut self, r: &mut Reader) -> Result<(), SnapshotError> {
        self.0.load(r)?;
        self.1.load(r)
    }
}

/// Implements [`Snapshot`] for a struct from the list of its fields that hold state (the others
/// follow from its parameters), optionally with a check of the loaded values:
/// `snapshot!(Type { a, b } check |s| s.a < 8, "a below 8");`.
#[macro_export]
macro_rules! snapshot {
    ($t:ty { $($f:ident),* $(,)? } $(check |$s:ident| $cond:expr, $what:literal)?) => {
        impl $crate::snapshot::Snapshot for $t {
            fn save(&self, w: &mut $crate::snapshot::Writer) {
                $($crate::snapshot::Snapshot::save(&self.$f, w);)*
            }
            fn load(
                &mut self,
                r: &mut $crate::snapshot::Reader,
            ) -> Result<(), $crate::snapshot::SnapshotError> {
                $($crate::snapshot::Snapshot::load(&mut self.$f, r)?;)*
                $(
                    let $s = &*self;
                    if !$cond {
                        return Err(r.invalid($what));
                    }
                )?
                Ok(())
            }
        }
    };
}

/// Every field of a contract struct, in table order ([`frictiond_contract::fields`]); `keep`
/// chooses which.
pub fn save_fields(p: &dyn Fields, keep: &dyn Fn(&Field) -> bool, w: &mut Writer) {
    for (_, v) in values(p).filter(|(f, _)| keep(f)) {
        match v {
            Value::U8(x) => x.iter().for_each(|b| w.word(u64::from(*b))),
            Value::U32(x) => x.iter().for_each(|v| v.save(w)),
            Value::I32(x) => x.iter().for_each(|v| v.save(w)),
            Value::U64(x) => x.iter().for_each(|v| v.save(w)),
            Value::I64(x) => x.iter().for_each(|v| v.save(w)),
            Value::F64(x) => x.iter().for_each(|v| v.save(w)),
            Value::Table(t) => save_fields(t, &|_| true, w),
        }
    }
}

/// Reads back what [`save_fields`] wrote with the same `keep`.
pub fn load_fields(
    p: &mut dyn Fields,
    keep: &dyn Fn(&Field) -> bool,
    r: &mut Reader,
) -> Result<(), SnapshotError> {
    let table = p.table();
    for (i, f) in table.fields.iter().enumerate() {
        if !keep(f) {
            continue;
        }
        match p.value_mut(i) {
            Some(ValueMut::U8(x)) => {
                for b in x {
                    *b = u8::try_from(r.word()?).map_err(|_| r.invalid("a byte"))?;
                }
            }
            Some(ValueMut::U32(x)) => x.iter_mut().try_for_each(|v| v.load(r))?,
            Some(ValueMut::I32(x)) => x.iter_mut().try_for_each(|v| v.load(r))?,
            Some(ValueMut::U64(x)) => x.iter_mut().try_for_each(|v| v.load(r))?,
            Some(ValueMut::I64(x)) => x.iter_mut().try_for_each(|v| v.load(r))?,
            Some(ValueMut::F64(x)) => x.iter_mut().try_for_each(|v| v.load(r))?,
            Some(ValueMut::Table(t)) => load_fields(t, &|_| true, r)?,
            None => {}
        }
    }
    Ok(())
}

impl Snapshot for Telemetry {
    fn save(&self, w: &mut Writer) {
        save_fields(self, &|_| true, w);
    }
    fn load(&mut self, r: &mut Reader) -> Result<(), SnapshotError> {
        load_fields(self, &|_| true, r)
    }
}
