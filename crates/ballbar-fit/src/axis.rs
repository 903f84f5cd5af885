//! The model's axes and reversal ends: [`Axis`], [`End`], and the arrays
//! kept per axis ([`PerAxis`]) and per reversal ([`PerReversal`]).
//!
//! They live in the fitter, not beside `Direction` in the data model: a
//! test's data names its axes only as the plane's two names, while the
//! reversals, their angles and the terms per axis are the error model's.
//! In the report an axis is `"a"` or `"b"` and an end `"+"` or `"-"`.

use std::ops::{Index, IndexMut};

use serde::{Deserialize, Serialize};

/// One of the plane's two axes: A at θ = 0°, B at θ = 90°.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Axis {
    /// The first axis (θ = 0° points along +A).
    A,
    /// The second axis (θ = 90°).
    B,
}

/// The end of an axis's travel where it reverses: + where its coordinate
/// is largest (A at 0°, B at 90°), − opposite.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum End {
    /// The + end.
    #[serde(rename = "+")]
    Plus,
    /// The − end.
    #[serde(rename = "-")]
    Minus,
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
    fn the_report_names_axes_and_ends_and_nothing_else() {
        let json = serde_json::to_string(&(Axis::A, Axis::B, End::Plus, End::Minus)).unwrap();
        assert_eq!(json, r#"["a","b","+","-"]"#);
        assert_eq!(
            serde_json::from_str::<(Axis, End)>(r#"["b","-"]"#).unwrap(),
            (Axis::B, End::Minus)
        );
        for bad in [r#"[0,"+"]"#, r#"["c","+"]"#, r#"["a",1]"#, r#"["a","−"]"#] {
            assert!(serde_json::from_str::<(Axis, End)>(bad).is_err(), "{bad} was read");
        }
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
