//! Reading MCAP records and the summary out of bytes held in memory, without panicking on bad bytes.
//!
//! The `mcap` crate's sans-io readers do the parsing; this module feeds them from a slice, bounds every
//! buffer it hands them by the bytes that exist, and screens the one record layout (attachments) whose
//! parser slices without checking.

use std::io::{Cursor, Read, Seek};

use ::mcap::records::{op, Record};
use ::mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions, SummaryReadEvent, SummaryReader, SummaryReaderOptions};
use ::mcap::{McapError, McapResult, Summary};

/// Largest record (or decompressed chunk) accepted: far above any capture vfad writes, far below what a
/// corrupt length field could make us allocate.
pub const RECORD_LIMIT_BYTES: usize = 256 << 20;

/// Walks the records of `bytes[start..end]` one at a time.
pub struct RecordCursor {
    reader: LinearReader,
    /// Next byte of the slice to hand to the reader.
    pos: usize,
    end: usize,
}

impl RecordCursor {
    /// Records of a whole file: start magic checked, chunks decompressed and CRC-checked before any
    /// record inside them is yielded, so a damaged or truncated chunk yields nothing.
    pub fn whole_file(len: usize) -> RecordCursor {
        RecordCursor::new(0, len, base_options().with_prevalidate_chunk_crcs(true))
    }

    /// Top-level records of a whole file; chunks are yielded whole, undecoded.
    pub fn top_level(len: usize) -> RecordCursor {
        RecordCursor::new(0, len, base_options().with_emit_chunks(true))
    }

    /// Records of `bytes[start..end]`, which holds whole records and no magic (a slice an index points at).
    pub fn span(start: usize, end: usize) -> RecordCursor {
        RecordCursor::new(
            start,
            end,
            base_options().with_skip_start_magic(true).with_prevalidate_chunk_crcs(true),
        )
    }

    fn new(start: usize, end: usize, options: LinearReaderOptions) -> RecordCursor {
        RecordCursor { reader: LinearReader::new_with_options(options), pos: start, end }
    }

    /// Bytes of the file handed to the parser so far: the offset an error is at or just before.
    pub fn offset(&self) -> usize {
        self.pos
    }

    /// The next record, `None` at the end. `bytes` must be the same slice every call.
    pub fn next_record(&mut self, bytes: &[u8]) -> Option<McapResult<Record<'static>>> {
        loop {
            match self.reader.next_event()? {
                Err(e) => return Some(Err(e)),
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let end = self.end.min(bytes.len());
                    let n = need.min(end.saturating_sub(self.pos));
                    let src = bytes.get(self.pos..self.pos + n).unwrap_or_default();
                    self.reader.insert(src.len()).copy_from_slice(src);
                    // Zero bytes tells the reader it is at the end of the input.
                    self.reader.notify_read(src.len());
                    self.pos += src.len();
                }
                Ok(LinearReadEvent::Record { opcode, data }) => {
                    return Some(parse_checked(opcode, data).map(Record::into_owned));
                }
            }
        }
    }
}

fn base_options() -> LinearReaderOptions {
    LinearReaderOptions::default().with_skip_end_magic(true).with_record_length_limit(RECORD_LIMIT_BYTES)
}

/// `mcap::parse_record`, after checking that an attachment's header fits its record (the parser
/// would slice past the end otherwise).
pub fn parse_checked(opcode: u8, body: &[u8]) -> McapResult<Record<'_>> {
    if opcode == op::ATTACHMENT {
        if let Some(header_len) = attachment_header_len(body) {
            if header_len.saturating_add(4) > body.len() {
                return Err(McapError::BadAttachmentLength {
                    header: header_len as u64,
                    available: body.len() as u64,
                });
            }
        }
        // A header that cannot be measured is short; the parser reports that as an error itself.
    }
    ::mcap::parse_record(opcode, body)
}

/// Length of an attachment record's fields before its data: log_time, create_time, name, media_type,
/// data length.
fn attachment_header_len(body: &[u8]) -> Option<usize> {
    let u32_at = |at: usize| -> Option<usize> {
        let b: [u8; 4] = body.get(at..at.checked_add(4)?)?.try_into().ok()?;
        usize::try_from(u32::from_le_bytes(b)).ok()
    };
    let mut at = 16usize;
    for _string in 0..2 {
        let len = u32_at(at)?;
        at = at.checked_add(4)?.checked_add(len)?;
    }
    at.checked_add(8)
}

/// The summary section, `Ok(None)` when the file has none (not finished). Reads are bounded by the file.
pub fn read_summary(bytes: &[u8]) -> McapResult<Option<Summary>> {
    let mut cursor = Cursor::new(bytes);
    let mut reader = SummaryReader::new_with_options(
        SummaryReaderOptions::default().with_file_size(bytes.len() as u64).with_record_length_limit(bytes.len()),
    );
    while let Some(event) = reader.next_event() {
        match event? {
            SummaryReadEvent::ReadRequest(need) => {
                let remaining = bytes.len().saturating_sub(usize::try_from(cursor.position()).unwrap_or(usize::MAX));
                let n = cursor.read(reader.insert(need.min(remaining)))?;
                reader.notify_read(n);
            }
            SummaryReadEvent::SeekRequest(to) => {
                let pos = cursor.seek(to)?;
                reader.notify_seeked(pos);
            }
        }
    }
    Ok(reader.finish())
}

/// The byte range an index entry points at, if it lies inside the file.
pub fn span_in(len: usize, offset: u64, length: u64) -> Option<(usize, usize)> {
    let start = usize::try_from(offset).ok()?;
    let end = start.checked_add(usize::try_from(length).ok()?)?;
    (end <= len).then_some((start, end))
}
