//! Blocks of one Cluster: SimpleBlock and BlockGroup/Block headers, the Cluster Timecode, and the three
//! lacing schemes (Xiph, EBML, fixed) that k4arecorder uses to pack several IMU samples into one Block.

use std::ops::Range;

use super::ebml::{self, Children, EbmlError, Element};
use super::segment::id;

/// One block of a cluster: which track, when (in ticks, cluster timecode + relative timecode) and where its
/// frames lie in the file (one range per laced frame; one for an unlaced block).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawBlock {
    /// Offset of the SimpleBlock or Block element, for error messages.
    pub offset: usize,
    pub track: u64,
    pub time_ticks: i64,
    pub frames: Vec<Range<usize>>,
}

/// Reads the blocks of one Cluster in file order. The Cluster must have a Timecode; CRC-32, Void and
/// unknown children are skipped.
pub fn read_cluster(buf: &[u8], cluster: &Element) -> Result<Vec<RawBlock>, EbmlError> {
    let mut timecode: Option<u64> = None;
    // Blocks hold times relative to the Timecode, which Matroska puts first but does not require to.
    let mut blocks: Vec<(RawBlock, i16)> = Vec::new();
    for child in Children::new(buf, cluster.body()) {
        let child = child?;
        match child.id {
            id::TIMECODE => timecode = Some(ebml::read_uint(buf, &child)?),
            id::SIMPLE_BLOCK => blocks.push(read_block(buf, &child)?),
            id::BLOCK_GROUP => {
                let mut block = None;
                for g in Children::new(buf, child.body()) {
                    let g = g?;
                    if g.id == id::BLOCK && block.is_none() {
                        block = Some(read_block(buf, &g)?);
                    }
                }
                blocks.push(block.ok_or_else(|| {
                    EbmlError::new(child.offset, "BlockGroup without a Block (A1)")
                })?);
            }
            _ => {}
        }
    }
    if blocks.is_empty() {
        return Ok(Vec::new());
    }
    let timecode = timecode.ok_or_else(|| {
        EbmlError::new(cluster.offset, "Cluster with blocks but no Timecode (E7)")
    })?;
    let timecode = i64::try_from(timecode).map_err(|_| {
        EbmlError::new(
            cluster.offset,
            format!("Cluster Timecode {timecode} is larger than 2^63 ticks"),
        )
    })?;
    blocks
        .into_iter()
        .map(|(mut block, relative)| {
            block.time_ticks = timecode.checked_add(i64::from(relative)).ok_or_else(|| {
                EbmlError::new(
                    block.offset,
                    format!("block time {timecode} + {relative} ticks overflows"),
                )
            })?;
            Ok(block)
        })
        .collect()
}

/// Parses a SimpleBlock or Block body: track number (vint), relative timecode (i16 BE), flags, lacing.
fn read_block(buf: &[u8], el: &Element) -> Result<(RawBlock, i16), EbmlError> {
    let end = el.body_end;
    let (track, track_len) = ebml::read_vint(buf, el.body_start, "the block's track number")?;
    let track = track.ok_or_else(|| {
        EbmlError::new(
            el.body_start,
            "block track number is the reserved all-ones value",
        )
    })?;
    let pos = el.body_start + track_len;
    let header = buf
        .get(pos..pos + 3)
        .filter(|_| pos + 3 <= end)
        .ok_or_else(|| {
            EbmlError::new(
                pos,
                "expected the block's 2-byte relative timecode and flags byte",
            )
        })?;
    let relative = i16::from_be_bytes([header[0], header[1]]);
    let flags = header[2];
    let data_start = pos + 3;
    let frames = match (flags >> 1) & 0b11 {
        0 => std::iter::once(data_start..end).collect(),
        lacing => read_laces(buf, data_start, end, lacing)?,
    };
    Ok((
        RawBlock {
            offset: el.offset,
            track,
            time_ticks: 0,
            frames,
        },
        relative,
    ))
}

fn read_laces(
    buf: &[u8],
    lace_start: usize,
    end: usize,
    lacing: u8,
) -> Result<Vec<Range<usize>>, EbmlError> {
    let count_byte = *buf
        .get(lace_start)
        .filter(|_| lace_start < end)
        .ok_or_else(|| EbmlError::new(lace_start, "expected the lace count byte"))?;
    let count = usize::from(count_byte) + 1;
    let mut pos = lace_start + 1;
    let mut sizes: Vec<usize> = Vec::with_capacity(count);
    match lacing {
        // Xiph: each size but the last is a run of 255s plus a final byte below 255.
        0b01 => {
            for _ in 1..count {
                let mut size = 0usize;
                loop {
                    let b = *buf
                        .get(pos)
                        .filter(|_| pos < end)
                        .ok_or_else(|| EbmlError::new(pos, "expected a Xiph lace size byte"))?;
                    pos += 1;
                    size += usize::from(b);
                    if b != 255 {
                        break;
                    }
                }
                sizes.push(size);
            }
        }
        // EBML: first size as an unsigned vint, then signed differences to the previous size.
        0b11 => {
            if count > 1 {
                let (first, len) = ebml::read_vint(buf, pos, "the first EBML lace size")?;
                let first = first.ok_or_else(|| {
                    EbmlError::new(pos, "EBML lace size is the reserved all-ones value")
                })?;
                pos += len;
                let mut previous = i64::try_from(first)
                    .map_err(|_| EbmlError::new(pos, "EBML lace size too large"))?;
                sizes.push(lace_size(previous, pos)?);
                for _ in 2..count {
                    let at = pos;
                    let (delta, len) = ebml::read_svint(buf, pos, "an EBML lace size difference")?;
                    pos += len;
                    previous =
                        previous
                            .checked_add(delta)
                            .filter(|s| *s >= 0)
                            .ok_or_else(|| {
                                EbmlError::new(
                                    at,
                                    format!(
                                    "EBML lace size difference {delta} gives a negative frame size"
                                ),
                                )
                            })?;
                    sizes.push(lace_size(previous, at)?);
                }
            }
        }
        // Fixed: all frames the same size.
        _ => {
            let total = end.saturating_sub(pos);
            if total % count != 0 {
                return Err(EbmlError::new(
                    lace_start,
                    format!("fixed lacing of {count} frames over {total} bytes, expected a multiple of {count}"),
                ));
            }
            sizes = vec![total / count; count - 1];
        }
    }
    if pos > end {
        return Err(EbmlError::new(
            lace_start,
            "lace sizes run past the end of the block",
        ));
    }
    let mut frames = Vec::with_capacity(count);
    for size in sizes {
        let frame_end = pos.checked_add(size).filter(|e| *e <= end).ok_or_else(|| {
            EbmlError::new(lace_start, format!("laced frame of {size} bytes at byte {pos} runs past the end of the block at byte {end}"))
        })?;
        frames.push(pos..frame_end);
        pos = frame_end;
    }
    frames.push(pos..end);
    Ok(frames)
}

fn lace_size(size: i64, at: usize) -> Result<usize, EbmlError> {
    usize::try_from(size).map_err(|_| {
        EbmlError::new(
            at,
            format!("lace size {size}, expected a non-negative size"),
        )
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort
mod tests {
    use super::*;

    fn block_el(buf: &[u8]) -> Element {
        Element {
            id: id::SIMPLE_BLOCK,
            offset: 0,
            body_start: 0,
            body_end: buf.len(),
        }
    }

    #[test]
    fn unlaced_block_has_one_frame_and_signed_time() {
        // track 1, relative timecode -2, keyframe flag.
        let buf = [0x81, 0xFF, 0xFE, 0x80, 9, 9, 9];
        let (b, rel) = read_block(&buf, &block_el(&buf)).unwrap();
        assert_eq!(b.track, 1);
        assert_eq!(rel, -2);
        assert_eq!(b.frames, vec![4..7]);
    }

    #[test]
    fn xiph_lacing_splits_frames() {
        // track 4, tc 0, flags Xiph (0x02), 3 frames: sizes 300 (255+45), 2, rest 1.
        let mut buf = vec![0x84, 0, 0, 0x02, 2, 255, 45, 2];
        let data_start = buf.len();
        buf.extend(std::iter::repeat_n(7u8, 303));
        let (b, _) = read_block(&buf, &block_el(&buf)).unwrap();
        assert_eq!(
            b.frames,
            vec![
                data_start..data_start + 300,
                data_start + 300..data_start + 302,
                data_start + 302..data_start + 303
            ]
        );
    }

    #[test]
    fn ebml_lacing_uses_signed_differences() {
        // 3 frames: 40, 40 + (−1) = 39, rest. First size vint 0x80|40, difference −1 = 0x80|62.
        let mut buf = vec![0x84, 0, 0, 0x06, 2, 0x80 | 40, 0x80 | 62];
        let s = buf.len();
        buf.extend(std::iter::repeat_n(1u8, 40 + 39 + 5));
        let (b, _) = read_block(&buf, &block_el(&buf)).unwrap();
        assert_eq!(b.frames, vec![s..s + 40, s + 40..s + 79, s + 79..s + 84]);
    }

    #[test]
    fn fixed_lacing_divides_evenly_or_fails() {
        let mut buf = vec![0x84, 0, 0, 0x04, 1];
        let s = buf.len();
        buf.extend([0u8; 80]);
        let (b, _) = read_block(&buf, &block_el(&buf)).unwrap();
        assert_eq!(b.frames, vec![s..s + 40, s + 40..s + 80]);
        buf.push(0);
        let err = read_block(&buf, &block_el(&buf)).unwrap_err();
        assert!(
            err.to_string()
                .contains("at byte 4: fixed lacing of 2 frames over 81 bytes"),
            "{err}"
        );
    }

    #[test]
    fn lace_sizes_past_the_block_are_errors() {
        let buf = [0x84, 0, 0, 0x02, 1, 200, 1, 2];
        let err = read_block(&buf, &block_el(&buf)).unwrap_err();
        assert!(
            err.to_string().contains("runs past the end of the block"),
            "{err}"
        );
        let short = [0x84, 0];
        assert!(read_block(&short, &block_el(&short))
            .unwrap_err()
            .to_string()
            .contains("at byte 1"));
    }

    #[test]
    fn cluster_time_adds_relative_timecode() {
        // Cluster { Void, Timecode 1000, SimpleBlock(track 2, rel +5) , BlockGroup { Block(track 4, rel -1) } }
        let mut body = vec![0xEC, 0x81, 0, 0xE7, 0x82, 0x03, 0xE8];
        body.extend([0xA3, 0x85, 0x82, 0x00, 0x05, 0x80, 0xAA]);
        body.extend([0xA0, 0x87, 0xA1, 0x85, 0x84, 0xFF, 0xFF, 0x00, 0xBB]);
        let mut buf = vec![0x1F, 0x43, 0xB6, 0x75, 0x80 | body.len() as u8];
        buf.extend(&body);
        let cluster = Element {
            id: id::CLUSTER,
            offset: 0,
            body_start: 5,
            body_end: buf.len(),
        };
        let blocks = read_cluster(&buf, &cluster).unwrap();
        assert_eq!(blocks.len(), 2);
        assert_eq!((blocks[0].track, blocks[0].time_ticks), (2, 1005));
        assert_eq!((blocks[1].track, blocks[1].time_ticks), (4, 999));
        assert_eq!(&buf[blocks[1].frames[0].clone()], &[0xBB]);
    }
}
