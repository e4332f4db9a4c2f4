//! A small EBML reader over an in-memory byte slice: element headers (variable-length ids and sizes,
//! unknown sizes), child iteration bounded by the parent, and typed values.
//!
//! Every failure is an [`EbmlError`] that names the absolute byte offset and what was expected there, so
//! a message about a damaged recording points at the damage. Nothing here indexes a slice without a
//! bounds check: bad bytes give errors, never panics.

use std::ops::Range;

use vfa_backend::BackendError;

/// A malformed EBML structure at a byte offset of the file.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("at byte {offset}: {expected}")]
pub struct EbmlError {
    /// Absolute offset in the file of the byte that broke the rule.
    pub offset: usize,
    /// What the format required there (and what was found, where useful).
    pub expected: String,
}

impl EbmlError {
    pub fn new(offset: usize, expected: impl Into<String>) -> EbmlError {
        EbmlError {
            offset,
            expected: expected.into(),
        }
    }
}

impl From<EbmlError> for BackendError {
    fn from(e: EbmlError) -> BackendError {
        BackendError::bad_data(e.to_string())
    }
}

/// One element: its id and where its header and body lie in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Element {
    /// The id with its length marker bits kept, as Matroska specs write them (e.g. 0x1A45DFA3).
    pub id: u32,
    /// Offset of the first id byte.
    pub offset: usize,
    /// Offset of the first body byte.
    pub body_start: usize,
    /// Offset one past the last body byte (for unknown-size elements: where the next sibling starts).
    pub body_end: usize,
}

impl Element {
    pub fn body(&self) -> Range<usize> {
        self.body_start..self.body_end
    }

    pub fn body_len(&self) -> usize {
        self.body_end - self.body_start
    }
}

fn byte_at(buf: &[u8], pos: usize, what: &str) -> Result<u8, EbmlError> {
    buf.get(pos)
        .copied()
        .ok_or_else(|| EbmlError::new(pos, format!("{what}, found end of file")))
}

/// Length in bytes of a variable-length integer from its first byte (1..=8), `None` for a zero byte.
fn vint_len(first: u8) -> Option<usize> {
    if first == 0 {
        None
    } else {
        Some(first.leading_zeros() as usize + 1)
    }
}

/// Reads an element id at `pos` (1 to 4 bytes, marker kept). Returns the id and its length.
pub fn read_id(buf: &[u8], pos: usize) -> Result<(u32, usize), EbmlError> {
    let first = byte_at(buf, pos, "expected an element id")?;
    let len = match vint_len(first) {
        Some(len) if len <= 4 => len,
        _ => {
            return Err(EbmlError::new(
                pos,
                format!("expected an element id of 1 to 4 bytes, found byte 0x{first:02X}"),
            ))
        }
    };
    let mut id = u32::from(first);
    for i in 1..len {
        id = (id << 8) | u32::from(byte_at(buf, pos + i, "expected the rest of an element id")?);
    }
    Ok((id, len))
}

/// Reads an unsigned variable-length integer (marker stripped) at `pos`. Returns `None` as the value for
/// the reserved all-ones pattern ("unknown size"), and the length in bytes.
pub fn read_vint(buf: &[u8], pos: usize, what: &str) -> Result<(Option<u64>, usize), EbmlError> {
    let first = byte_at(buf, pos, &format!("expected {what}"))?;
    let len = vint_len(first).ok_or_else(|| {
        EbmlError::new(
            pos,
            format!("expected {what} (a variable-length integer), found byte 0x00"),
        )
    })?;
    let mut value = u64::from(first) & (0xFF >> len);
    let mut all_ones = value == (0xFF >> len);
    for i in 1..len {
        let b = byte_at(buf, pos + i, &format!("expected the rest of {what}"))?;
        all_ones &= b == 0xFF;
        value = (value << 8) | u64::from(b);
    }
    Ok((if all_ones { None } else { Some(value) }, len))
}

/// Reads a signed variable-length integer (EBML lacing size differences): the unsigned value minus the
/// midpoint 2^(7·len−1) − 1.
pub fn read_svint(buf: &[u8], pos: usize, what: &str) -> Result<(i64, usize), EbmlError> {
    let (value, len) = read_vint(buf, pos, what)?;
    let value = value.ok_or_else(|| {
        EbmlError::new(
            pos,
            format!("expected {what}, found the reserved all-ones value"),
        )
    })?;
    let bias = (1i64 << (7 * len - 1)) - 1;
    // value < 2^56 for any length, so it fits an i64.
    Ok((value as i64 - bias, len))
}

/// The header of the element at `pos` inside a parent that ends at `parent_end`: id, and body range if the
/// size is known (`None` for the unknown-size marker). Checks that a known body ends inside the parent.
pub fn read_header(
    buf: &[u8],
    pos: usize,
    parent_end: usize,
) -> Result<(u32, usize, Option<usize>), EbmlError> {
    let (id, id_len) = read_id(buf, pos)?;
    let size_pos = pos + id_len;
    let (size, size_len) = read_vint(buf, size_pos, &format!("the size of element 0x{id:X}"))?;
    let body_start = size_pos + size_len;
    if body_start > parent_end {
        return Err(EbmlError::new(
            pos,
            format!("element 0x{id:X} header runs past the end of its parent at byte {parent_end}"),
        ));
    }
    let body_end = match size {
        None => None,
        Some(size) => {
            let end = usize::try_from(size)
                .ok()
                .and_then(|s| body_start.checked_add(s));
            match end {
                Some(end) if end <= parent_end => Some(end),
                _ => {
                    return Err(EbmlError::new(
                        pos,
                        format!(
                            "element 0x{id:X} of {size} bytes (body at byte {body_start}) runs past the end of its \
                             parent at byte {parent_end}"
                        ),
                    ))
                }
            }
        }
    };
    Ok((id, body_start, body_end))
}

/// Iterates the child elements of a body range. Unknown-size children are allowed only for ids in
/// `unknown_size_ok`; their end is found by [`find_unknown_end`] with `terminators`. Stops at the first
/// error (returns it once, then `None`).
pub struct Children<'a> {
    buf: &'a [u8],
    pos: usize,
    end: usize,
    unknown_size_ok: &'a [u32],
    terminators: &'a [u32],
    failed: bool,
}

impl<'a> Children<'a> {
    /// Children of `body`, with no unknown-size children allowed.
    pub fn new(buf: &'a [u8], body: Range<usize>) -> Children<'a> {
        Children::with_unknown_sizes(buf, body, &[], &[])
    }

    /// Children of `body`, where elements with an id in `unknown_size_ok` may have an unknown size; such an
    /// element ends where an element with an id in `terminators` starts, or at the end of `body`.
    pub fn with_unknown_sizes(
        buf: &'a [u8],
        body: Range<usize>,
        unknown_size_ok: &'a [u32],
        terminators: &'a [u32],
    ) -> Children<'a> {
        Children {
            buf,
            pos: body.start,
            end: body.end,
            unknown_size_ok,
            terminators,
            failed: false,
        }
    }

    fn next_element(&mut self) -> Result<Element, EbmlError> {
        let offset = self.pos;
        let (id, body_start, body_end) = read_header(self.buf, offset, self.end)?;
        let body_end = match body_end {
            Some(end) => end,
            None if self.unknown_size_ok.contains(&id) => {
                find_unknown_end(self.buf, body_start, self.end, self.terminators)?
            }
            None => {
                return Err(EbmlError::new(
                    offset,
                    format!(
                    "element 0x{id:X} has an unknown size, which only Segment and Cluster may have"
                ),
                ))
            }
        };
        self.pos = body_end;
        Ok(Element {
            id,
            offset,
            body_start,
            body_end,
        })
    }
}

impl Iterator for Children<'_> {
    type Item = Result<Element, EbmlError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed || self.pos >= self.end {
            return None;
        }
        let item = self.next_element();
        self.failed = item.is_err();
        Some(item)
    }
}

/// Where an unknown-size element whose body starts at `body_start` ends: at the first child position that
/// holds an element whose id is in `terminators` (a sibling, e.g. the next Cluster), or at `parent_end`.
/// The children in between must have known sizes.
pub fn find_unknown_end(
    buf: &[u8],
    body_start: usize,
    parent_end: usize,
    terminators: &[u32],
) -> Result<usize, EbmlError> {
    let mut pos = body_start;
    while pos < parent_end {
        let (id, _) = read_id(buf, pos)?;
        if terminators.contains(&id) {
            return Ok(pos);
        }
        match read_header(buf, pos, parent_end)? {
            (_, _, Some(end)) => pos = end,
            (id, _, None) => {
                return Err(EbmlError::new(
                    pos,
                    format!("element 0x{id:X} of unknown size inside an unknown-size element"),
                ))
            }
        }
    }
    Ok(parent_end)
}

/// The body bytes of an element.
pub fn body<'a>(buf: &'a [u8], el: &Element) -> Result<&'a [u8], EbmlError> {
    buf.get(el.body()).ok_or_else(|| {
        EbmlError::new(
            el.offset,
            format!("element 0x{:X} body lies outside the file", el.id),
        )
    })
}

/// An unsigned integer element (0 to 8 bytes, big-endian).
pub fn read_uint(buf: &[u8], el: &Element) -> Result<u64, EbmlError> {
    let bytes = body(buf, el)?;
    if bytes.len() > 8 {
        return Err(EbmlError::new(
            el.offset,
            format!(
                "element 0x{:X}: expected an unsigned integer of at most 8 bytes, found {}",
                el.id,
                bytes.len()
            ),
        ));
    }
    Ok(bytes.iter().fold(0u64, |acc, &b| (acc << 8) | u64::from(b)))
}

/// A signed integer element (0 to 8 bytes, big-endian two's complement).
pub fn read_int(buf: &[u8], el: &Element) -> Result<i64, EbmlError> {
    let bytes = body(buf, el)?;
    if bytes.len() > 8 {
        return Err(EbmlError::new(
            el.offset,
            format!(
                "element 0x{:X}: expected a signed integer of at most 8 bytes, found {}",
                el.id,
                bytes.len()
            ),
        ));
    }
    let Some(&first) = bytes.first() else {
        return Ok(0);
    };
    let init: i64 = if first & 0x80 != 0 { -1 } else { 0 };
    Ok(bytes.iter().fold(init, |acc, &b| (acc << 8) | i64::from(b)))
}

/// A float element (0, 4 or 8 bytes, big-endian IEEE 754).
pub fn read_float(buf: &[u8], el: &Element) -> Result<f64, EbmlError> {
    let bytes = body(buf, el)?;
    match bytes.len() {
        0 => Ok(0.0),
        4 => Ok(f64::from(f32::from_be_bytes([
            bytes[0], bytes[1], bytes[2], bytes[3],
        ]))),
        8 => {
            let mut b = [0u8; 8];
            b.copy_from_slice(bytes);
            Ok(f64::from_be_bytes(b))
        }
        n => Err(EbmlError::new(
            el.offset,
            format!(
                "element 0x{:X}: expected a float of 0, 4 or 8 bytes, found {n}",
                el.id
            ),
        )),
    }
}

/// A string element (ASCII or UTF-8), with the zero padding EBML allows at the end removed.
pub fn read_string(buf: &[u8], el: &Element) -> Result<String, EbmlError> {
    let bytes = body(buf, el)?;
    let end = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
    let text = bytes.get(..end).unwrap_or(bytes);
    String::from_utf8(text.to_vec()).map_err(|e| {
        EbmlError::new(
            el.body_start + e.utf8_error().valid_up_to(),
            format!("element 0x{:X}: expected UTF-8 text", el.id),
        )
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort
mod tests {
    use super::*;

    #[test]
    fn vints_of_every_length_decode() {
        assert_eq!(read_vint(&[0x81], 0, "x").unwrap(), (Some(1), 1));
        assert_eq!(read_vint(&[0x40, 0x02], 0, "x").unwrap(), (Some(2), 2));
        // The real file's Segment size: 8-byte vint 01 00 00 00 00 19 ED 8C = 1,699,212.
        assert_eq!(
            read_vint(&[0x01, 0, 0, 0, 0, 0x19, 0xED, 0x8C], 0, "x").unwrap(),
            (Some(1_699_212), 8)
        );
        assert_eq!(read_vint(&[0xFF], 0, "x").unwrap(), (None, 1));
        assert_eq!(
            read_vint(&[0x01, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF], 0, "x").unwrap(),
            (None, 8)
        );
        // 0x7F opens a 2-byte vint whose value bits are not all ones.
        assert_eq!(read_vint(&[0x7F, 0xFE], 0, "x").unwrap(), (Some(0x3FFE), 2));
        let err = read_vint(&[0x00], 0, "a size").unwrap_err();
        assert_eq!(err.offset, 0);
        let err = read_vint(&[0x81, 0x40], 1, "a size").unwrap_err();
        assert_eq!(
            err,
            EbmlError::new(2, "expected the rest of a size, found end of file")
        );
    }

    #[test]
    fn signed_vints_subtract_the_midpoint() {
        // 1-byte: bias 63. 0x80|64 = 1; 0x80|62 = -1.
        assert_eq!(read_svint(&[0x80 | 64], 0, "d").unwrap(), (1, 1));
        assert_eq!(read_svint(&[0x80 | 62], 0, "d").unwrap(), (-1, 1));
        // 2-byte: bias 8191. 0x4000 + 8191 + 100 → 100.
        let v: u16 = 0x4000 + 8191 + 100;
        assert_eq!(read_svint(&v.to_be_bytes(), 0, "d").unwrap(), (100, 2));
    }

    #[test]
    fn ids_keep_their_marker() {
        assert_eq!(
            read_id(&[0x1A, 0x45, 0xDF, 0xA3], 0).unwrap(),
            (0x1A45_DFA3, 4)
        );
        assert_eq!(read_id(&[0xEC], 0).unwrap(), (0xEC, 1));
        assert!(read_id(&[0x08, 0, 0, 0, 0], 0)
            .unwrap_err()
            .to_string()
            .contains("at byte 0: expected an element id"));
    }

    #[test]
    fn children_stop_at_the_parent_end_and_reject_overruns() {
        // Two children: 0xEC (Void) of 2 bytes, 0xE7 of 1 byte; then a child that claims 5 bytes in a 3-byte rest.
        let buf = [0xEC, 0x82, 0, 0, 0xE7, 0x81, 7, 0xE7, 0x85, 1, 2];
        let kids: Vec<_> = Children::new(&buf, 0..7).collect::<Result<_, _>>().unwrap();
        assert_eq!(kids.len(), 2);
        assert_eq!(read_uint(&buf, &kids[1]).unwrap(), 7);
        let mut all = Children::new(&buf, 0..buf.len());
        assert!(all.next().unwrap().is_ok());
        assert!(all.next().unwrap().is_ok());
        let err = all.next().unwrap().unwrap_err();
        assert_eq!(err.offset, 7);
        assert!(
            err.expected
                .contains("runs past the end of its parent at byte 11"),
            "{err}"
        );
        assert!(all.next().is_none());
    }

    #[test]
    fn unknown_sizes_end_at_a_terminator() {
        // Cluster 0x1F43B675 of unknown size with one Timecode child, then another Cluster of known size.
        let mut buf = vec![0x1F, 0x43, 0xB6, 0x75, 0xFF, 0xE7, 0x81, 5];
        buf.extend_from_slice(&[0x1F, 0x43, 0xB6, 0x75, 0x83, 0xE7, 0x81, 6]);
        let ids = [0x1F43_B675];
        let kids: Vec<_> = Children::with_unknown_sizes(&buf, 0..buf.len(), &ids, &ids)
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(kids.len(), 2);
        assert_eq!(kids[0].body(), 5..8);
        assert_eq!(kids[1].body(), 13..16);
        // Not allowed elsewhere.
        let err = Children::new(&buf, 0..buf.len())
            .next()
            .unwrap()
            .unwrap_err();
        assert!(err.expected.contains("unknown size"), "{err}");
    }

    #[test]
    fn typed_values_decode() {
        let el = |len: usize| Element {
            id: 0x80,
            offset: 0,
            body_start: 0,
            body_end: len,
        };
        assert_eq!(read_int(&[0xFF, 0xFE], &el(2)).unwrap(), -2);
        assert_eq!(read_int(&[0x01, 0x00], &el(2)).unwrap(), 256);
        assert_eq!(read_uint(&[0x03, 0xE8], &el(2)).unwrap(), 1000);
        // The real file's Duration: 48 E2 89 20 = 463945.0 (f32).
        assert_eq!(
            read_float(&[0x48, 0xE2, 0x89, 0x20], &el(4)).unwrap(),
            463_945.0
        );
        assert!(read_float(&[0; 3], &el(3)).is_err());
        assert_eq!(read_string(b"ON\0\0", &el(4)).unwrap(), "ON");
        assert!(read_uint(&[0; 9], &el(9)).is_err());
    }
}
