//! [`Trace`]: the predicate signals of one trajectory, predicate-major.

use std::collections::BTreeMap;

use super::error::{Result, StlError};
use super::real::Real;

/// Predicate values `h_p(t)` of one trajectory: `n_predicates` signals of `len`
/// samples each, stored predicate-major (`values[p * len + t]`).
///
/// The predicate order is the one of the monitor that reads it
/// ([`super::Monitor::predicates`]: sorted names).
#[derive(Clone, Debug, PartialEq)]
pub struct Trace<T> {
    len: usize,
    values: Vec<T>,
}

impl<T: Real> Trace<T> {
    /// A trace from predicate-major values; `values.len()` must be a multiple of
    /// `len` (one block of `len` samples per predicate).
    pub fn new(len: usize, values: Vec<T>) -> Result<Self> {
        if len == 0 {
            return Err(StlError::EmptyTrace);
        }
        if !values.len().is_multiple_of(len) {
            return Err(StlError::BadTraceShape {
                values: values.len(),
                len,
            });
        }
        Ok(Trace { len, values })
    }

    /// A trace of `n_predicates` signals of `len` samples, all zero (for gradients).
    pub fn zeros(n_predicates: usize, len: usize) -> Self {
        Trace {
            len,
            values: vec![T::zero(); n_predicates * len],
        }
    }

    /// Builds a trace for `names` (in that order) from named columns. Columns the
    /// names do not mention are ignored.
    pub fn from_columns(names: &[String], columns: &BTreeMap<String, Vec<T>>) -> Result<Self> {
        let available = || columns.keys().cloned().collect::<Vec<_>>().join(", ");
        let Some((first, first_col)) = columns.iter().next() else {
            return if names.is_empty() {
                // A formula without predicates still needs a length; one sample.
                Ok(Trace {
                    len: 1,
                    values: Vec::new(),
                })
            } else {
                Err(StlError::UnknownPredicate {
                    name: names[0].clone(),
                    available: available(),
                })
            };
        };
        let len = first_col.len();
        if len == 0 {
            return Err(StlError::EmptyTrace);
        }
        for (name, col) in columns {
            if col.len() != len {
                return Err(StlError::LengthMismatch {
                    name: name.clone(),
                    got: col.len(),
                    first: first.clone(),
                    expected: len,
                });
            }
        }
        let mut values = Vec::with_capacity(names.len() * len);
        for name in names {
            let col = columns
                .get(name)
                .ok_or_else(|| StlError::UnknownPredicate {
                    name: name.clone(),
                    available: available(),
                })?;
            if let Some(step) = col.iter().position(|v| v.is_nan()) {
                return Err(StlError::NotANumber {
                    name: name.clone(),
                    step,
                });
            }
            values.extend_from_slice(col);
        }
        Ok(Trace { len, values })
    }

    /// Number of samples per signal.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the trace has no samples (never true for a constructed trace).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of predicate signals.
    pub fn n_predicates(&self) -> usize {
        self.values.len() / self.len
    }

    /// Signal of predicate `p`.
    pub fn column(&self, p: usize) -> &[T] {
        &self.values[p * self.len..(p + 1) * self.len]
    }

    /// Mutable signal of predicate `p`.
    pub fn column_mut(&mut self, p: usize) -> &mut [T] {
        &mut self.values[p * self.len..(p + 1) * self.len]
    }

    /// All values, predicate-major.
    pub fn values(&self) -> &[T] {
        &self.values
    }

    /// All values, predicate-major, mutable.
    pub fn values_mut(&mut self) -> &mut [T] {
        &mut self.values
    }
}
