//! A vector whose first elements can be replaced by a different number of new ones
//! without moving the rest: the storage of a stored path's cells and samples
//! ([`crate::pathset::CandidatePath`]). The switch (paper step 9) joins a stored path
//! from the vehicle's cell, which replaces the path's first part by the short
//! connection from the vehicle; kept in a plain vector, every remaining sample would
//! move (about 10 kB at 200 x 200, half the switch's cache misses). Here the live
//! elements start at an offset into the buffer, and a shorter replacement only moves
//! that offset.
//!
//! It reads as a slice (`Deref<Target = [T]>`), compares, prints and serialises as
//! one (a JSON array, as a `Vec` does).

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// See the module documentation.
pub struct FrontVec<T> {
    buf: Vec<T>,
    /// Index in `buf` of the first live element.
    start: usize,
}

impl<T> FrontVec<T> {
    /// The live elements as a slice.
    #[inline]
    pub fn as_slice(&self) -> &[T] {
        &self.buf[self.start..]
    }
}

impl<T: Copy> FrontVec<T> {
    /// Replaces the elements `..=upto` by `new(0) .. new(h - 1)`; the elements after
    /// `upto` stay where they are unless `h` exceeds `upto + 1` by more than the room
    /// in front of them (then the whole vector moves once, keeping room in front).
    pub(crate) fn replace_prefix(&mut self, upto: usize, h: usize, new: impl Fn(usize) -> T) {
        let old = upto + 1;
        assert!(old <= self.len(), "replace_prefix beyond the end");
        if h <= old {
            self.start += old - h;
        } else if self.start >= h - old {
            self.start -= h - old;
        } else if h > 0 {
            // Room for this head and as much again in front of the kept part.
            let kept = &self.buf[self.start + old..];
            let room = h;
            let mut buf = Vec::with_capacity(room + h + kept.len());
            buf.resize(room + h, new(0));
            buf.extend_from_slice(kept);
            self.buf = buf;
            self.start = room;
        }
        for (k, x) in self.buf[self.start..self.start + h].iter_mut().enumerate() {
            *x = new(k);
        }
    }
}

impl<T> std::ops::Deref for FrontVec<T> {
    type Target = [T];
    #[inline]
    fn deref(&self) -> &[T] {
        self.as_slice()
    }
}

impl<T> From<Vec<T>> for FrontVec<T> {
    fn from(buf: Vec<T>) -> Self {
        FrontVec { buf, start: 0 }
    }
}

impl<T: Clone> From<FrontVec<T>> for Vec<T> {
    fn from(v: FrontVec<T>) -> Self {
        let mut buf = v.buf;
        buf.drain(..v.start);
        buf
    }
}

impl<T: Clone> Clone for FrontVec<T> {
    /// A copy of the live elements only.
    fn clone(&self) -> Self {
        FrontVec {
            buf: self.as_slice().to_vec(),
            start: 0,
        }
    }
}

impl<T: std::fmt::Debug> std::fmt::Debug for FrontVec<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.as_slice().fmt(f)
    }
}

impl<T: PartialEq> PartialEq for FrontVec<T> {
    fn eq(&self, other: &Self) -> bool {
        self.as_slice() == other.as_slice()
    }
}

impl<T: PartialEq> PartialEq<Vec<T>> for FrontVec<T> {
    fn eq(&self, other: &Vec<T>) -> bool {
        self.as_slice() == other.as_slice()
    }
}

impl<T: PartialEq> PartialEq<FrontVec<T>> for Vec<T> {
    fn eq(&self, other: &FrontVec<T>) -> bool {
        self.as_slice() == other.as_slice()
    }
}

impl<T: PartialEq> PartialEq<[T]> for FrontVec<T> {
    fn eq(&self, other: &[T]) -> bool {
        self.as_slice() == other
    }
}

impl<'a, T> IntoIterator for &'a FrontVec<T> {
    type Item = &'a T;
    type IntoIter = std::slice::Iter<'a, T>;
    fn into_iter(self) -> Self::IntoIter {
        self.as_slice().iter()
    }
}

impl<T: Serialize> Serialize for FrontVec<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.as_slice().serialize(s)
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for FrontVec<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Vec::<T>::deserialize(d).map(FrontVec::from)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// What `replace_prefix` must give: the plain vector's splice.
    fn spliced(v: &[u32], upto: usize, head: &[u32]) -> Vec<u32> {
        head.iter().chain(&v[upto + 1..]).copied().collect()
    }

    #[test]
    fn shorter_head_moves_only_the_offset() {
        let mut v = FrontVec::from(vec![1u32, 2, 3, 4, 5, 6]);
        let tail = &v[3] as *const u32;
        v.replace_prefix(2, 1, |_| 9);
        assert_eq!(v, vec![9, 4, 5, 6]);
        assert_eq!(&v[1] as *const u32, tail, "the kept part did not move");
    }

    #[test]
    fn longer_head_reuses_the_room_in_front() {
        let mut v = FrontVec::from(vec![1u32, 2, 3, 4, 5, 6]);
        v.replace_prefix(3, 1, |_| 0);
        assert_eq!(v, vec![0, 5, 6]);
        v.replace_prefix(0, 3, |k| 10 + k as u32);
        assert_eq!(v, vec![10, 11, 12, 5, 6]);
        v.replace_prefix(1, 6, |k| 20 + k as u32);
        assert_eq!(v, vec![20, 21, 22, 23, 24, 25, 12, 5, 6]);
        assert_eq!(Vec::from(v.clone()), vec![20, 21, 22, 23, 24, 25, 12, 5, 6]);
        assert_eq!(
            serde_json::to_string(&v).unwrap(),
            "[20,21,22,23,24,25,12,5,6]"
        );
    }

    proptest! {
        #[test]
        fn replace_prefix_is_the_splice(
            start in proptest::collection::vec(0u32..100, 1..40),
            ops in proptest::collection::vec((0usize..40, 0usize..12, 0u32..100), 1..20),
        ) {
            let mut v = FrontVec::from(start.clone());
            let mut r = start;
            for (upto, h, base) in ops {
                if r.is_empty() {
                    break;
                }
                let upto = upto % r.len();
                let head: Vec<u32> = (0..h).map(|k| base + k as u32).collect();
                r = spliced(&r, upto, &head);
                v.replace_prefix(upto, h, |k| head[k]);
                prop_assert_eq!(v.as_slice(), r.as_slice());
                let back: FrontVec<u32> =
                    serde_json::from_str(&serde_json::to_string(&v).unwrap()).unwrap();
                prop_assert_eq!(&back, &v);
            }
        }
    }
}
