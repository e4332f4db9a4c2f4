//! The Matroska structure of a file, without k4a meaning: EBML header check, Segment Info, Tracks,
//! Attachments, Tags and the positions of the Clusters (their contents are read later, one at a time).

use std::ops::Range;

use log::warn;
use vfa_backend::{BackendError, ErrorKind};

use super::ebml::{self, Children, EbmlError, Element};

/// Matroska element ids (with marker bits, as the Matroska specification writes them).
pub mod id {
    pub const EBML: u32 = 0x1A45_DFA3;
    pub const DOC_TYPE: u32 = 0x4282;
    pub const SEGMENT: u32 = 0x1853_8067;
    pub const SEEK_HEAD: u32 = 0x114D_9B74;
    pub const INFO: u32 = 0x1549_A966;
    pub const TIMECODE_SCALE: u32 = 0x2A_D7B1;
    pub const DURATION: u32 = 0x4489;
    pub const MUXING_APP: u32 = 0x4D80;
    pub const WRITING_APP: u32 = 0x5741;
    pub const TITLE: u32 = 0x7BA9;
    pub const TRACKS: u32 = 0x1654_AE6B;
    pub const TRACK_ENTRY: u32 = 0xAE;
    pub const TRACK_NUMBER: u32 = 0xD7;
    pub const TRACK_UID: u32 = 0x73C5;
    pub const TRACK_TYPE: u32 = 0x83;
    pub const CODEC_ID: u32 = 0x86;
    pub const CODEC_PRIVATE: u32 = 0x63A2;
    pub const DEFAULT_DURATION: u32 = 0x23_E383;
    pub const NAME: u32 = 0x536E;
    pub const VIDEO: u32 = 0xE0;
    pub const PIXEL_WIDTH: u32 = 0xB0;
    pub const PIXEL_HEIGHT: u32 = 0xBA;
    pub const ATTACHMENTS: u32 = 0x1941_A469;
    pub const ATTACHED_FILE: u32 = 0x61A7;
    pub const FILE_NAME: u32 = 0x466E;
    pub const FILE_MIME_TYPE: u32 = 0x4660;
    pub const FILE_DATA: u32 = 0x465C;
    pub const FILE_UID: u32 = 0x46AE;
    pub const TAGS: u32 = 0x1254_C367;
    pub const TAG: u32 = 0x7373;
    pub const TARGETS: u32 = 0x63C0;
    pub const TARGET_TYPE: u32 = 0x63CA;
    pub const TAG_TRACK_UID: u32 = 0x63C5;
    pub const TAG_ATTACHMENT_UID: u32 = 0x63C6;
    pub const SIMPLE_TAG: u32 = 0x67C8;
    pub const TAG_NAME: u32 = 0x45A3;
    pub const TAG_STRING: u32 = 0x4487;
    pub const CLUSTER: u32 = 0x1F43_B675;
    pub const TIMECODE: u32 = 0xE7;
    pub const SIMPLE_BLOCK: u32 = 0xA3;
    pub const BLOCK_GROUP: u32 = 0xA0;
    pub const BLOCK: u32 = 0xA1;
    pub const CUES: u32 = 0x1C53_BB6B;
    pub const CHAPTERS: u32 = 0x1043_A770;
    pub const CRC32: u32 = 0xBF;
    pub const VOID: u32 = 0xEC;
}

/// Ids that start a new top-level element of a Segment: an unknown-size Cluster ends where one begins.
const LEVEL1_IDS: &[u32] = &[
    id::CLUSTER,
    id::CUES,
    id::TAGS,
    id::ATTACHMENTS,
    id::CHAPTERS,
    id::INFO,
    id::TRACKS,
    id::SEEK_HEAD,
    id::EBML,
    id::SEGMENT,
];

/// Segment Info.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentInfo {
    /// Nanoseconds per timecode tick (Matroska default 1,000,000; k4arecorder writes 1000).
    pub timecode_scale_ns: u64,
    /// Duration in ticks, where written.
    pub duration_ticks: Option<f64>,
    pub muxing_app: Option<String>,
    pub writing_app: Option<String>,
    pub title: Option<String>,
}

impl Default for SegmentInfo {
    fn default() -> Self {
        SegmentInfo {
            timecode_scale_ns: 1_000_000,
            duration_ticks: None,
            muxing_app: None,
            writing_app: None,
            title: None,
        }
    }
}

/// One TrackEntry.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TrackEntry {
    /// Offset of the TrackEntry element, for error messages.
    pub offset: usize,
    pub number: u64,
    pub uid: u64,
    pub track_type: u64,
    pub codec_id: String,
    /// CodecPrivate body range in the file.
    pub codec_private: Option<Range<usize>>,
    pub default_duration_ns: Option<u64>,
    pub name: String,
    pub pixel_width: Option<u64>,
    pub pixel_height: Option<u64>,
}

/// One AttachedFile.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AttachedFile {
    pub offset: usize,
    pub name: String,
    pub mime_type: String,
    pub uid: u64,
    /// FileData body range in the file.
    pub data: Range<usize>,
}

/// What a Tag applies to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TagTarget {
    Segment,
    Track(u64),
    Attachment(u64),
}

/// One SimpleTag with its Tag's target.
#[derive(Debug, Clone, PartialEq)]
pub struct SimpleTag {
    pub offset: usize,
    pub target: TagTarget,
    pub name: String,
    pub value: String,
}

/// Everything a reader needs from the Segment before it reads blocks.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SegmentLayout {
    pub info: SegmentInfo,
    pub tracks: Vec<TrackEntry>,
    pub attachments: Vec<AttachedFile>,
    pub tags: Vec<SimpleTag>,
    /// The Clusters in file order (header positions and body ranges; bodies are not read yet).
    pub clusters: Vec<Element>,
}

/// Checks the EBML header and reads the first Segment's metadata and cluster index.
///
/// A file that does not start with an EBML header, or whose DocType is not `matroska`, is "not mine"
/// (kind `NotMine`), so automatic backend selection can try another reader.
pub fn read_layout(buf: &[u8]) -> Result<SegmentLayout, BackendError> {
    if buf.is_empty() {
        return Err(BackendError::bad_data(
            "at byte 0: file is empty, expected an EBML header (1A 45 DF A3)",
        ));
    }
    let magic = id::EBML.to_be_bytes();
    let head_len = buf.len().min(4);
    if buf.get(..head_len) != magic.get(..head_len) {
        return Err(BackendError::new(
            ErrorKind::NotMine,
            format!("at byte 0: not a Matroska file (expected the EBML header 1A 45 DF A3, found {:02X?})", &buf[..head_len]),
        ));
    }
    let first = Children::new(buf, 0..buf.len()).next();
    let header = first.unwrap_or_else(|| Err(EbmlError::new(0, "expected an EBML header")))?;
    check_doc_type(buf, &header)?;
    let segment = find_segment(buf, header.body_end)?;
    read_segment(buf, &segment)
}

fn check_doc_type(buf: &[u8], header: &Element) -> Result<(), BackendError> {
    let mut doc_type = None;
    for child in Children::new(buf, header.body()) {
        let child = child?;
        if child.id == id::DOC_TYPE {
            doc_type = Some(ebml::read_string(buf, &child)?);
        }
    }
    match doc_type.as_deref() {
        Some("matroska") => Ok(()),
        Some(other) => Err(BackendError::new(
            ErrorKind::NotMine,
            format!(
                "at byte {}: EBML DocType {other:?}, expected \"matroska\"",
                header.offset
            ),
        )),
        None => Err(BackendError::new(
            ErrorKind::NotMine,
            format!(
                "at byte {}: EBML header has no DocType, expected \"matroska\"",
                header.offset
            ),
        )),
    }
}

/// Finds the Segment after the EBML header. Its size may be unknown (live recordings), and a declared size
/// that runs past the end of the file is clamped to the file (a truncated recording: what is there is
/// still read, and a cut-off Cluster is reported where it is cut).
fn find_segment(buf: &[u8], mut pos: usize) -> Result<Element, BackendError> {
    while pos < buf.len() {
        let (el_id, id_len) = ebml::read_id(buf, pos)?;
        let (size, size_len) = ebml::read_vint(
            buf,
            pos + id_len,
            &format!("the size of element 0x{el_id:X}"),
        )?;
        let body_start = pos + id_len + size_len;
        let declared_end = size
            .and_then(|s| usize::try_from(s).ok())
            .and_then(|s| body_start.checked_add(s));
        let body_end = match declared_end {
            Some(end) if end <= buf.len() => end,
            Some(_) if el_id == id::SEGMENT => {
                warn!("Segment at byte {pos} declares more bytes than the file has: the file is truncated");
                buf.len()
            }
            None if el_id == id::SEGMENT => buf.len(),
            _ => {
                return Err(EbmlError::new(
                    pos,
                    format!(
                        "element 0x{el_id:X} runs past the end of the file ({} bytes)",
                        buf.len()
                    ),
                )
                .into())
            }
        };
        if body_start > body_end {
            return Err(EbmlError::new(pos, "element header runs past the end of the file").into());
        }
        if el_id == id::SEGMENT {
            return Ok(Element {
                id: el_id,
                offset: pos,
                body_start,
                body_end,
            });
        }
        pos = body_end;
    }
    Err(EbmlError::new(
        pos,
        "expected a Segment (18 53 80 67) after the EBML header, found end of file",
    )
    .into())
}

fn read_segment(buf: &[u8], segment: &Element) -> Result<SegmentLayout, BackendError> {
    let mut layout = SegmentLayout::default();
    let mut seen_info = false;
    let mut seen_tracks = false;
    for child in Children::with_unknown_sizes(buf, segment.body(), &[id::CLUSTER], LEVEL1_IDS) {
        let child = child?;
        match child.id {
            id::INFO if !seen_info => {
                layout.info = read_info(buf, &child)?;
                seen_info = true;
            }
            id::TRACKS if !seen_tracks => {
                layout.tracks = read_tracks(buf, &child)?;
                seen_tracks = true;
            }
            id::ATTACHMENTS => layout.attachments.extend(read_attachments(buf, &child)?),
            id::TAGS => layout.tags.extend(read_tags(buf, &child)?),
            id::CLUSTER => layout.clusters.push(child),
            // Integrity and padding elements k4arecorder writes: nothing to check or keep.
            id::CRC32 | id::VOID => {}
            // SeekHead, Cues, Chapters and anything unknown: not needed to play the file in order.
            _ => {}
        }
    }
    if !seen_tracks {
        return Err(EbmlError::new(
            segment.offset,
            "Segment has no Tracks element (16 54 AE 6B)",
        )
        .into());
    }
    Ok(layout)
}

fn read_info(buf: &[u8], info: &Element) -> Result<SegmentInfo, EbmlError> {
    let mut out = SegmentInfo::default();
    for child in Children::new(buf, info.body()) {
        let child = child?;
        match child.id {
            id::TIMECODE_SCALE => {
                out.timecode_scale_ns = ebml::read_uint(buf, &child)?;
                if out.timecode_scale_ns == 0 {
                    return Err(EbmlError::new(
                        child.offset,
                        "TimecodeScale 0, expected a positive number of ns per tick",
                    ));
                }
            }
            id::DURATION => out.duration_ticks = Some(ebml::read_float(buf, &child)?),
            id::MUXING_APP => out.muxing_app = Some(ebml::read_string(buf, &child)?),
            id::WRITING_APP => out.writing_app = Some(ebml::read_string(buf, &child)?),
            id::TITLE => out.title = Some(ebml::read_string(buf, &child)?),
            _ => {}
        }
    }
    Ok(out)
}

fn read_tracks(buf: &[u8], tracks: &Element) -> Result<Vec<TrackEntry>, EbmlError> {
    let mut out = Vec::new();
    for child in Children::new(buf, tracks.body()) {
        let child = child?;
        if child.id == id::TRACK_ENTRY {
            out.push(read_track_entry(buf, &child)?);
        }
    }
    Ok(out)
}

fn read_track_entry(buf: &[u8], entry: &Element) -> Result<TrackEntry, EbmlError> {
    let mut t = TrackEntry {
        offset: entry.offset,
        ..TrackEntry::default()
    };
    for child in Children::new(buf, entry.body()) {
        let child = child?;
        match child.id {
            id::TRACK_NUMBER => t.number = ebml::read_uint(buf, &child)?,
            id::TRACK_UID => t.uid = ebml::read_uint(buf, &child)?,
            id::TRACK_TYPE => t.track_type = ebml::read_uint(buf, &child)?,
            id::CODEC_ID => t.codec_id = ebml::read_string(buf, &child)?,
            id::CODEC_PRIVATE => t.codec_private = Some(child.body()),
            id::DEFAULT_DURATION => t.default_duration_ns = Some(ebml::read_uint(buf, &child)?),
            id::NAME => t.name = ebml::read_string(buf, &child)?,
            id::VIDEO => {
                for v in Children::new(buf, child.body()) {
                    let v = v?;
                    match v.id {
                        id::PIXEL_WIDTH => t.pixel_width = Some(ebml::read_uint(buf, &v)?),
                        id::PIXEL_HEIGHT => t.pixel_height = Some(ebml::read_uint(buf, &v)?),
                        _ => {}
                    }
                }
            }
            _ => {}
        }
    }
    if t.number == 0 {
        return Err(EbmlError::new(
            entry.offset,
            "TrackEntry without a TrackNumber (D7), expected a number ≥ 1",
        ));
    }
    Ok(t)
}

fn read_attachments(buf: &[u8], attachments: &Element) -> Result<Vec<AttachedFile>, EbmlError> {
    let mut out = Vec::new();
    for child in Children::new(buf, attachments.body()) {
        let child = child?;
        if child.id != id::ATTACHED_FILE {
            continue;
        }
        let mut file = AttachedFile {
            offset: child.offset,
            ..AttachedFile::default()
        };
        let mut has_data = false;
        for field in Children::new(buf, child.body()) {
            let field = field?;
            match field.id {
                id::FILE_NAME => file.name = ebml::read_string(buf, &field)?,
                id::FILE_MIME_TYPE => file.mime_type = ebml::read_string(buf, &field)?,
                id::FILE_UID => file.uid = ebml::read_uint(buf, &field)?,
                id::FILE_DATA => {
                    file.data = field.body();
                    has_data = true;
                }
                _ => {}
            }
        }
        if !has_data {
            return Err(EbmlError::new(
                child.offset,
                "AttachedFile without FileData (46 5C)",
            ));
        }
        out.push(file);
    }
    Ok(out)
}

fn read_tags(buf: &[u8], tags: &Element) -> Result<Vec<SimpleTag>, EbmlError> {
    let mut out = Vec::new();
    for tag in Children::new(buf, tags.body()) {
        let tag = tag?;
        if tag.id != id::TAG {
            continue;
        }
        let mut target = TagTarget::Segment;
        let mut simple = Vec::new();
        for child in Children::new(buf, tag.body()) {
            let child = child?;
            match child.id {
                id::TARGETS => target = read_targets(buf, &child)?,
                id::SIMPLE_TAG => simple.push(child),
                _ => {}
            }
        }
        for st in simple {
            let mut name = None;
            let mut value = String::new();
            for field in Children::new(buf, st.body()) {
                let field = field?;
                match field.id {
                    id::TAG_NAME => name = Some(ebml::read_string(buf, &field)?),
                    id::TAG_STRING => value = ebml::read_string(buf, &field)?,
                    _ => {}
                }
            }
            let name = name
                .ok_or_else(|| EbmlError::new(st.offset, "SimpleTag without a TagName (45 A3)"))?;
            out.push(SimpleTag {
                offset: st.offset,
                target,
                name,
                value,
            });
        }
    }
    Ok(out)
}

fn read_targets(buf: &[u8], targets: &Element) -> Result<TagTarget, EbmlError> {
    let mut target = TagTarget::Segment;
    for child in Children::new(buf, targets.body()) {
        let child = child?;
        match child.id {
            id::TAG_TRACK_UID => target = TagTarget::Track(ebml::read_uint(buf, &child)?),
            id::TAG_ATTACHMENT_UID => target = TagTarget::Attachment(ebml::read_uint(buf, &child)?),
            // TargetType ("TRACK"/"ATTACHMENT") only names what the UID already says.
            id::TARGET_TYPE => {}
            _ => {}
        }
    }
    Ok(target)
}
