//! The rows of a [`crate::NeighborList`] as gap-encoded bytes.
//!
//! A row is a sorted list of distinct particle indices. It is stored as the gaps between
//! consecutive indices (the first index as its gap from 0), each gap as an unsigned LEB128
//! varint: seven bits per byte, low bits first, the high bit set on every byte but a gap's
//! last. Over a Morton-ordered particle set most of a row's neighbours lie in runs of nearby
//! indices, so most gaps are below 128 and take one byte instead of the four of a `u32`. In a
//! perturbed 3D lattice at 174 listed candidates per particle, 5.5 gaps per row are 128 or more
//! (1.5 of them 2^15 or more) at 1e6 particles, so a row takes about 1.04 bytes per entry
//! (`docs/performance.md`, section "Gap-encoded lists"). The encoding is canonical: equal rows
//! are equal bytes. Reading a row is sequential (each index is the previous plus a gap).

/// The number of bytes of `gap` as a LEB128 varint (1 to 5).
#[inline]
pub(crate) fn varint_len(gap: u32) -> usize {
    1 + usize::from(gap >= 1 << 7)
        + usize::from(gap >= 1 << 14)
        + usize::from(gap >= 1 << 21)
        + usize::from(gap >= 1 << 28)
}

/// Appends `gap` as a LEB128 varint.
#[inline]
fn push_varint(mut gap: u32, out: &mut Vec<u8>) {
    while gap >= 0x80 {
        out.push((gap & 0x7f) as u8 | 0x80);
        gap >>= 7;
    }
    out.push(gap as u8);
}

/// Appends the encoding of `row` (sorted ascending, no repeats) to `out`.
pub(crate) fn encode(row: &[u32], out: &mut Vec<u8>) {
    let mut prev = 0u32;
    for (k, &b) in row.iter().enumerate() {
        debug_assert!(k == 0 || b > prev, "rows are sorted without repeats");
        push_varint(b - prev, out);
        prev = b;
    }
}

/// The number of bytes [`encode`] writes for `row`.
pub(crate) fn encoded_len(row: &[u32]) -> usize {
    let mut prev = 0u32;
    let mut len = 0;
    for &b in row {
        len += varint_len(b - prev);
        prev = b;
    }
    len
}

/// One particle's neighbours: sorted ascending, without repeats. Iterate it (`for b in row`)
/// for the indices; [`Row::to_vec`] gives them as a vector.
#[derive(Clone, Copy)]
pub struct Row<'a> {
    pub(crate) bytes: &'a [u8],
}

impl<'a> Row<'a> {
    /// The indices in ascending order.
    #[inline]
    pub fn iter(&self) -> RowIter<'a> {
        RowIter {
            bytes: self.bytes,
            prev: 0,
        }
    }

    /// The number of neighbours (one per byte without the high bit: each gap's last byte).
    pub fn len(&self) -> usize {
        self.bytes.iter().filter(|&&b| b < 0x80).count()
    }

    /// True if the row is empty.
    pub fn is_empty(&self) -> bool {
        self.bytes.is_empty()
    }

    /// The indices as a vector.
    pub fn to_vec(&self) -> Vec<u32> {
        self.iter().collect()
    }

    /// Whether `b` is in the row (reads the row up to `b`).
    pub fn contains(&self, b: u32) -> bool {
        self.iter().take_while(|&x| x <= b).any(|x| x == b)
    }

    /// The bytes the row takes.
    pub fn encoded_bytes(&self) -> usize {
        self.bytes.len()
    }
}

impl core::fmt::Debug for Row<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

impl<'a> IntoIterator for Row<'a> {
    type Item = u32;
    type IntoIter = RowIter<'a>;
    #[inline]
    fn into_iter(self) -> RowIter<'a> {
        self.iter()
    }
}

impl PartialEq<[u32]> for Row<'_> {
    fn eq(&self, other: &[u32]) -> bool {
        self.iter().eq(other.iter().copied())
    }
}

impl<const N: usize> PartialEq<[u32; N]> for Row<'_> {
    fn eq(&self, other: &[u32; N]) -> bool {
        self.iter().eq(other.iter().copied())
    }
}

impl PartialEq<&[u32]> for Row<'_> {
    fn eq(&self, other: &&[u32]) -> bool {
        self.iter().eq(other.iter().copied())
    }
}

impl<const N: usize> PartialEq<&[u32; N]> for Row<'_> {
    fn eq(&self, other: &&[u32; N]) -> bool {
        self.iter().eq(other.iter().copied())
    }
}

/// The indices of a [`Row`], decoded as they are read.
#[derive(Clone, Debug)]
pub struct RowIter<'a> {
    bytes: &'a [u8],
    prev: u32,
}

impl RowIter<'_> {
    /// A gap of two bytes or more whose first byte is `first` (then up to four more).
    #[inline(never)]
    fn long_gap(&mut self, first: u8) -> u32 {
        let mut gap = u32::from(first & 0x7f);
        let mut shift = 7;
        while let Some((&b, rest)) = self.bytes.split_first() {
            self.bytes = rest;
            gap |= u32::from(b & 0x7f) << shift;
            if b < 0x80 || shift == 28 {
                break;
            }
            shift += 7;
        }
        gap
    }
}

impl Iterator for RowIter<'_> {
    type Item = u32;

    #[inline]
    fn next(&mut self) -> Option<u32> {
        let (&first, rest) = self.bytes.split_first()?;
        self.bytes = rest;
        let gap = if first < 0x80 {
            u32::from(first)
        } else {
            self.long_gap(first)
        };
        // Wrapping: the lists this crate writes never overflow (every index fits a u32).
        self.prev = self.prev.wrapping_add(gap);
        Some(self.prev)
    }

    #[inline]
    fn size_hint(&self) -> (usize, Option<usize>) {
        (self.bytes.len().div_ceil(5), Some(self.bytes.len()))
    }
}

impl core::iter::FusedIterator for RowIter<'_> {}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rows with gaps at every varint length boundary decode to themselves, take the bytes
    /// `encoded_len` says, and count their entries.
    #[test]
    fn rows_round_trip_at_every_gap_length() {
        let mut row = vec![0u32];
        for bits in [7u32, 14, 21, 28] {
            let last = *row.last().unwrap();
            row.push(last + (1 << bits) - 1);
            let last = *row.last().unwrap();
            row.push(last + (1 << bits));
            row.push(last + (1 << bits) + 1);
        }
        row.push(u32::MAX);
        let mut bytes = Vec::new();
        encode(&row, &mut bytes);
        assert_eq!(bytes.len(), encoded_len(&row));
        let r = Row { bytes: &bytes };
        assert_eq!(r.to_vec(), row);
        assert_eq!(r.len(), row.len());
        assert!(r.contains(u32::MAX) && r.contains(0) && !r.contains(1));
        // One byte per gap below 128, five for a gap of 2^28 or more.
        assert_eq!(encoded_len(&[0, 127, 254]), 3);
        assert_eq!(encoded_len(&[128]), 2);
        assert_eq!(encoded_len(&[1 << 28]), 5);
        let empty = Row { bytes: &[] };
        assert_eq!(empty.len(), 0, "an empty row counts no entries");
        assert!(empty.is_empty() && empty.to_vec().is_empty());
    }
}
