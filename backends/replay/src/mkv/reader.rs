//! `MkvReader`: plays a k4arecorder `.mkv` file as a [`RecordingReader`].
//!
//! The file is held in memory. Opening reads the header elements and the positions of the Clusters;
//! blocks are parsed one Cluster at a time as captures are asked for, and image payloads are copied (and
//! depth/IR byte-swapped) only for the capture being returned.

use std::collections::VecDeque;
use std::path::Path;

use vfa_backend::{
    BackendError, Calibration, Capture, DeviceInfo, Image, ImuSample, PixelFormat, Timestamp,
};

use super::block::{read_cluster, RawBlock};
use super::ebml::Element;
use super::group::{Group, Grouper, Pulled, TimedBlock};
use super::k4a::{self, K4aLayout, Role};
use super::segment::read_layout;
use crate::file_bytes::RecordingBytes;
use crate::source::RecordingReader;

/// A k4arecorder recording opened for reading.
pub struct MkvReader {
    name: String,
    bytes: RecordingBytes,
    clusters: Vec<Element>,
    k4a: K4aLayout,
    info: DeviceInfo,
    calibration: Calibration,
    source: BlockSource,
    grouper: Grouper,
}

impl std::fmt::Debug for MkvReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MkvReader")
            .field("name", &self.name)
            .field("bytes", &self.bytes.len())
            .finish_non_exhaustive()
    }
}

impl MkvReader {
    /// Opens a recording file. Errors name the file; a file that is not Matroska at all has kind `NotMine`.
    pub fn open(path: &Path) -> Result<MkvReader, BackendError> {
        let bytes = RecordingBytes::map(path)?;
        let name = path.file_name().map_or_else(
            || path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        MkvReader::parse(&name, bytes).map_err(|e| e.context(path.display()))
    }

    /// Reads a recording from memory; `name` is what [`DeviceInfo::name`] reports and errors start with.
    pub fn from_bytes(name: &str, bytes: Vec<u8>) -> Result<MkvReader, BackendError> {
        MkvReader::parse(name, bytes.into()).map_err(|e| e.context(name))
    }

    fn parse(name: &str, bytes: RecordingBytes) -> Result<MkvReader, BackendError> {
        let layout = read_layout(&bytes)?;
        let k4a = k4a::interpret(&bytes, &layout)?;
        let info = k4a::device_info(name, &k4a, &layout);
        let json = bytes.get(k4a.calibration_json.clone()).unwrap_or_default();
        let calibration =
            Calibration::from_factory_json(json, k4a.depth_mode, k4a.color_resolution).map_err(
                |e| {
                    BackendError::bad_data(format!(
                        "at byte {}: calibration attachment ({} bytes): {e}",
                        k4a.calibration_offset,
                        json.len()
                    ))
                },
            )?;
        let grouper = Grouper::new(
            [k4a.color.is_some(), k4a.depth.is_some(), k4a.ir.is_some()],
            k4a.frame_period_ns(),
            k4a.depth_delay_ns,
        );
        log::debug!(
            "{name}: {} clusters, {} tracks",
            layout.clusters.len(),
            layout.tracks.len()
        );
        Ok(MkvReader {
            name: name.to_string(),
            bytes,
            clusters: layout.clusters,
            k4a,
            info,
            calibration,
            source: BlockSource::default(),
            grouper,
        })
    }

    fn assemble(&self, group: Group) -> Result<Capture, BackendError> {
        let image = |block: Option<TimedBlock>| {
            block
                .map(|b| decode_image(&self.bytes, &self.k4a, &b))
                .transpose()
        };
        Ok(Capture {
            color: image(group.color)?,
            depth: image(group.depth)?,
            ir: image(group.ir)?,
            imu: group.imu,
        })
    }
}

impl RecordingReader for MkvReader {
    fn info(&self) -> &DeviceInfo {
        &self.info
    }

    fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    /// Unknown without reading every block: k4arecorder's Cues index only the colour track, ≥ 1 s apart.
    fn capture_count(&self) -> Option<u64> {
        None
    }

    fn next_capture(&mut self) -> Result<Option<Capture>, BackendError> {
        let (bytes, clusters, k4a, source) =
            (&self.bytes, &self.clusters, &self.k4a, &mut self.source);
        let mut pull = || source.next(bytes, clusters, k4a);
        let group = self
            .grouper
            .next_group(&mut pull)
            .map_err(|e| e.context(&self.name))?;
        match group {
            None => Ok(None),
            Some(group) => self
                .assemble(group)
                .map(Some)
                .map_err(|e| e.context(&self.name)),
        }
    }

    fn rewind(&mut self) -> Result<(), BackendError> {
        self.source = BlockSource::default();
        self.grouper.reset();
        Ok(())
    }
}

/// Walks the clusters in order and hands out their blocks, decoding IMU payloads on the way.
#[derive(Debug, Default)]
struct BlockSource {
    next_cluster: usize,
    pending: VecDeque<RawBlock>,
}

impl BlockSource {
    fn next(
        &mut self,
        buf: &[u8],
        clusters: &[Element],
        k4a: &K4aLayout,
    ) -> Result<Option<Pulled>, BackendError> {
        loop {
            if let Some(raw) = self.pending.pop_front() {
                // Custom tracks (K4A_CUSTOM_TRACK_*) and unknown tracks are not part of a capture.
                let Some(role) = k4a.role_of(raw.track) else {
                    continue;
                };
                let device_ns = device_time_ns(raw.time_ticks, k4a).ok_or_else(|| {
                    bad_at(
                        raw.offset,
                        format!(
                            "block time {} ticks maps outside the device clock (0..2^64 ns)",
                            raw.time_ticks
                        ),
                    )
                })?;
                return Ok(Some(match role {
                    Role::Imu => Pulled::Imu {
                        device_ns,
                        samples: imu_samples(buf, &raw)?,
                    },
                    video => Pulled::Video(TimedBlock {
                        role: video,
                        device_ns,
                        offset: raw.offset,
                        frames: raw.frames,
                    }),
                }));
            }
            let Some(cluster) = clusters.get(self.next_cluster) else {
                return Ok(None);
            };
            // Advance first, so a caller that goes on after an error continues with the next cluster.
            self.next_cluster += 1;
            self.pending = read_cluster(buf, cluster)?.into();
        }
    }
}

fn bad_at(offset: usize, message: impl std::fmt::Display) -> BackendError {
    BackendError::bad_data(format!("at byte {offset}: {message}"))
}

/// Device ns = block ticks · TimecodeScale + K4A_START_OFFSET_NS; `None` if that is outside u64.
fn device_time_ns(ticks: i64, k4a: &K4aLayout) -> Option<u64> {
    let ns = i128::from(ticks)
        .checked_mul(i128::from(k4a.timecode_scale_ns))?
        .checked_add(i128::from(k4a.start_offset_ns))?;
    u64::try_from(ns).ok()
}

fn imu_samples(buf: &[u8], raw: &RawBlock) -> Result<Vec<ImuSample>, BackendError> {
    let mut samples = Vec::new();
    for frame in &raw.frames {
        let bytes = buf.get(frame.clone()).unwrap_or_default();
        if bytes.is_empty() || bytes.len() % ImuSample::K4A_RECORD_BYTES != 0 {
            return Err(bad_at(
                frame.start,
                format!(
                    "IMU frame of {} bytes, expected a multiple of {} (packed k4a IMU samples)",
                    bytes.len(),
                    ImuSample::K4A_RECORD_BYTES
                ),
            ));
        }
        samples.extend(
            bytes
                .chunks_exact(ImuSample::K4A_RECORD_BYTES)
                .filter_map(ImuSample::from_k4a_bytes),
        );
    }
    Ok(samples)
}

/// Turns a video block into an Image; 16-bit depth and IR go from the file's big-endian to little-endian.
fn decode_image(buf: &[u8], k4a: &K4aLayout, block: &TimedBlock) -> Result<Image, BackendError> {
    let track = k4a
        .video(block.role)
        .ok_or_else(|| bad_at(block.offset, "block of a track that is not a video track"))?;
    let [frame] = block.frames.as_slice() else {
        return Err(bad_at(
            block.offset,
            format!(
                "{} block with {} laced frames, expected one image per block",
                track.name,
                block.frames.len()
            ),
        ));
    };
    let data = buf.get(frame.clone()).unwrap_or_default();
    let timestamp = Timestamp {
        device_ns: block.device_ns,
        host_ns: 0,
    };
    let (width, height) = (track.width, track.height);
    match track.format {
        PixelFormat::Depth16 | PixelFormat::Ir16 => {
            let expected = width as usize * height as usize * 2;
            if data.len() != expected {
                return Err(bad_at(
                    frame.start,
                    format!(
                        "{} image of {} bytes, expected {width}·{height}·2 = {expected} (b16g)",
                        track.name,
                        data.len()
                    ),
                ));
            }
            Image::new(track.format, width, height, swap_u16_bytes(data), timestamp)
        }
        format => Image::new(format, width, height, data.to_vec(), timestamp),
    }
    .map_err(|e| {
        bad_at(
            frame.start,
            format!("{} image: {}", track.name, e.message()),
        )
    })
}

/// Big-endian u16 pixels → little-endian. Works on 8-byte words (four pixels at a time) so that even an
/// unoptimised build swaps a depth image in a few milliseconds.
fn swap_u16_bytes(big_endian: &[u8]) -> Vec<u8> {
    const LOW_BYTES: u64 = 0x00FF_00FF_00FF_00FF;
    let mut out = big_endian.to_vec();
    let mut words = out.chunks_exact_mut(8);
    for word in &mut words {
        let mut w = [0u8; 8];
        w.copy_from_slice(word);
        let x = u64::from_ne_bytes(w);
        word.copy_from_slice(&(((x & LOW_BYTES) << 8) | ((x >> 8) & LOW_BYTES)).to_ne_bytes());
    }
    for pair in words.into_remainder().chunks_exact_mut(2) {
        pair.swap(0, 1);
    }
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort
mod tests {
    use super::swap_u16_bytes;

    #[test]
    fn u16_byte_swap_handles_words_and_the_tail() {
        let be: Vec<u8> = (0u16..7).flat_map(|v| (1939 + v).to_be_bytes()).collect();
        let le: Vec<u8> = (0u16..7).flat_map(|v| (1939 + v).to_le_bytes()).collect();
        assert_eq!(swap_u16_bytes(&be), le);
        assert_eq!(swap_u16_bytes(&[]), Vec::<u8>::new());
    }
}
