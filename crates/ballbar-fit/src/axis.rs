//! The model's axes and reversal ends: [`Axis`], [`End`], and the arrays
//! kept per axis ([`PerAxis`]) and per reversal ([`PerReversal`]).
//!
//! They live in the fitter, not beside `Direction` in the data model: a
//! test's data names its axes only as the plane's two names, while the
//! reversals, their angles and the terms per axis are the error model's.
//! On the wire an axis is `0` (A) or `1` (B) and an end `1` (+) or `−1`
//! (−), and nothing else is read as one.

use std::ops::{Index, IndexMut};

use serde::{Deserialize, Serialize};

/// One of the plane's two axes: A at θ = 0°, B at θ = 90°.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(into = "u8", try_from = "u8")]
pub enum Axis {
    /// The first axis (θ = 0° points along +A).
    A,
    /// The second axis (θ = 90°).
    B,
}

/// The end of an axis's travel where it reverses: + where its coordinate
/// is largest (A at 0°, B at 90°), − opposite.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(into = "i8", try_from = "i8")]
pub enum End {
    /// The + end.
    Plus,
    /// The − end.
    Minus,
}

/// A number that names no axis or no end.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum NotAValue {
    /// An axis other than 0 (A) or 1 (B).
    #[error("axis {0} is neither 0 (A) nor 1 (B)")]
    Axis(u8),
    /// An end other than 1 (+) or −1 (−).
    #[error("end {0} is neither 1 (+) nor -1 (−)")]
    End(i8),
}

impl Axis {
    /// Both axes, A first.
    pub const ALL: [Axis; 2] = [Axis::A, Axis::B];

    /// 0 for A, 1 for B: the position in a [`PerAxis`].
    #[inline]
    pub fn index(self) -> usize {
        self as usize
    }

    /// The other axis.
    pub fn other(self) -> Axis {
        match self {
            Axis::A => Axis::B,
            Axis::B => Axis::A,
        }
    }

    /// The angle (rad) of the reversal of this axis at `end`: A at 0°
    /// (+) and 180°, B at 90° (+) and 270°.
    pub fn reversal_rad(self, end: End) -> f64 {
        match (self, end) {
            (Axis::A, End::Plus) => 0.0,
            (Axis::A, End::Minus) => std::f64::consts::PI,
            (Axis::B, End::Plus) => std::f64::consts::FRAC_PI_2,
            (Axis::B, End::Minus) => 1.5 * std::f64::consts::PI,
        }
    }
}

impl End {
    /// Both ends, + first.
    pub const ALL: [End; 2] = [End::Plus, End::Minus];

    /// `+1.0` at the + end, `−1.0` at the − end.
    #[inline]
    pub fn sign(self) -> f64 {
        match self {
            End::Plus => 1.0,
            End::Minus => -1.0,
        }
    }

    /// 0 for +, 1 for −: the position in a [`PerReversal`].
    #[inline]
    pub fn index(self) -> usize {
        self as usize
    }
}

impl From<Axis> for u8 {
    fn from(axis: Axis) -> u8 {
        axis as u8
    }
}

impl TryFrom<u8> for Axis {
    type Error = NotAValue;

    fn try_from(v: u8) -> Result<Axis, NotAValue> {
        match v {
            0 => Ok(Axis::A),
            1 => Ok(Axis::B),
            _ => Err(NotAValue::Axis(v)),
        }
    }
}

impl From<End> for i8 {
    fn from(end: End) -> i8 {
        match end {
            End::Plus => 1,
            End::Minus => -1,
        }
    }
}

impl TryFrom<i8> for End {
    type Error = NotAValue;

    fn try_from(v: i8) -> Result<End, NotAValue> {
        match v {
            1 => Ok(End::Plus),
            -1 => Ok(End::Minus),
            _ => Err(NotAValue::End(v)),
        }
    }
}

/// One value per axis, read by [`Axis`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub(crate) struct PerAxis<T>([T; 2]);

impl<T> PerAxis<T> {
    /// From the values of A and B.
    #[cfg(test)]
    pub(crate) const fn new(a: T, b: T) -> PerAxis<T> {
        PerAxis([a, b])
    }

    /// The values of A and B, in that order.
    pub(crate) fn into_array(self) -> [T; 2] {
        self.0
    }
}

impl<T: Copy> PerAxis<T> {
    /// The same value for both axes.
    pub(crate) const fn both(v: T) -> PerAxis<T> {
        PerAxis([v; 2])
    }
}

impl<T> Index<Axis> for PerAxis<T> {
    type Output = T;

    #[inline]
    fn index(&self, axis: Axis) -> &T {
        &self.0[axis.index()]
    }
}

impl<T> IndexMut<Axis> for PerAxis<T> {
    #[inline]
    fn index_mut(&mut self, axis: Axis) -> &mut T {
        &mut self.0[axis.index()]
    }
}

/// One value per reversal, read by ([`Axis`], [`End`]).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub(crate) struct PerReversal<T>(PerAxis<[T; 2]>);

impl<T: Copy> PerReversal<T> {
    /// The same value at every reversal.
    pub(crate) const fn all(v: T) -> PerReversal<T> {
        PerReversal(PerAxis::both([v; 2]))
    }

    /// From `[[A+, A−], [B+, B−]]`.
    #[cfg(test)]
    pub(crate) const fn new(v: [[T; 2]; 2]) -> PerReversal<T> {
        PerReversal(PerAxis(v))
    }

    /// Every value, A+ A− B+ B−.
    pub(crate) fn values(&self) -> impl Iterator<Item = T> + '_ {
        self.0.0.iter().flatten().copied()
    }
}

impl<T> Index<(Axis, End)> for PerReversal<T> {
    type Output = T;

    #[inline]
    fn index(&self, (axis, end): (Axis, End)) -> &T {
        &self.0[axis][end.index()]
    }
}

impl<T> IndexMut<(Axis, End)> for PerReversal<T> {
    #[inline]
    fn index_mut(&mut self, (axis, end): (Axis, End)) -> &mut T {
        &mut self.0[axis][end.index()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wire_numbers_round_trip_and_nothing_else_is_read() {
        for axis in Axis::ALL {
            assert_eq!(Axis::try_from(u8::from(axis)), Ok(axis));
        }
        for end in End::ALL {
            assert_eq!(End::try_from(i8::from(end)), Ok(end));
        }
        assert_eq!(Axis::try_from(2), Err(NotAValue::Axis(2)));
        assert_eq!(End::try_from(0), Err(NotAValue::End(0)));
    }

    #[test]
    fn per_reversal_reads_what_was_written_where() {
        let mut v = PerReversal::new([[1, 2], [3, 4]]);
        assert_eq!(v[(Axis::A, End::Minus)], 2);
        assert_eq!(v[(Axis::B, End::Plus)], 3);
        v[(Axis::B, End::Minus)] = 5;
        assert_eq!(v.values().collect::<Vec<_>>(), [1, 2, 3, 5]);
        let mut w = PerAxis::both(0);
        w[Axis::B] = 7;
        assert_eq!((w[Axis::A], w[Axis::B], w.into_array()), (0, 7, [0, 7]));
        assert_eq!((Axis::A.other(), Axis::B.other()), (Axis::B, Axis::A));
    }
}
