//! Regrouping a recording's per-track blocks into captures, the way libk4a playback does.
//!
//! k4arecorder writes each image as its own block, sorted by time across clusters, and IMU samples in
//! their own blocks. A capture is rebuilt as:
//!
//! 1. Look at the next unread block of each video stream (COLOR, DEPTH, IR). Their times are compared after
//!    shifting by the depth delay (K4A_DEPTH_DELAY_NS = depth time − colour time; like libk4a, the stream
//!    that runs early is shifted forward by |delay| so no time goes below zero).
//! 2. The capture takes every head whose shifted time lies less than half a frame period after the
//!    earliest shifted head. A stream whose frame was dropped is simply absent from that capture.
//! 3. The capture's IMU samples are those not yet delivered whose accelerometer timestamp is ≤ the latest
//!    image timestamp in the capture. Samples after the last image come as one final IMU-only capture.
//!    A recording without video tracks gives one capture per IMU block.
//!
//! Read-ahead is bounded: blocks are pulled until every video stream has a head, or until a block more
//! than one frame period (plus |delay|) past the earliest head has been read, so a stream that stopped
//! early does not make the reader scan the whole file.

use std::collections::VecDeque;
use std::ops::Range;

use vfa_backend::{BackendError, ImuSample};

use super::k4a::Role;

/// Grouping window when the tracks give no DefaultDuration: half of 30 fps, the fastest Azure Kinect rate.
const FALLBACK_FRAME_PERIOD_NS: u64 = 33_333_333;

/// A video block waiting to be put in a capture.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TimedBlock {
    pub role: Role,
    pub device_ns: u64,
    /// Offset of the block element, for error messages.
    pub offset: usize,
    pub frames: Vec<Range<usize>>,
}

/// What the block source hands the grouper.
#[derive(Debug, Clone, PartialEq)]
pub enum Pulled {
    Video(TimedBlock),
    /// The samples of one IMU block and the block's own time.
    Imu {
        device_ns: u64,
        samples: Vec<ImuSample>,
    },
}

/// The blocks of one capture, not yet decoded.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Group {
    pub color: Option<TimedBlock>,
    pub depth: Option<TimedBlock>,
    pub ir: Option<TimedBlock>,
    pub imu: Vec<ImuSample>,
}

/// Index of a video role in the per-stream arrays.
fn slot(role: Role) -> Option<usize> {
    match role {
        Role::Color => Some(0),
        Role::Depth => Some(1),
        Role::Ir => Some(2),
        Role::Imu => None,
    }
}

/// The regrouping state between captures.
#[derive(Debug, Clone)]
pub struct Grouper {
    /// Which of COLOR, DEPTH, IR the recording has.
    present: [bool; 3],
    frame_period_ns: u64,
    /// Added to each stream's time before comparing (the depth-delay alignment).
    shift_ns: [u64; 3],
    queues: [VecDeque<TimedBlock>; 3],
    imu: Vec<ImuSample>,
    latest_read_ns: Option<u64>,
    exhausted: bool,
}

impl Grouper {
    /// `present`: which of COLOR, DEPTH, IR exist; `frame_period_ns`: DefaultDuration (None: unknown);
    /// `depth_delay_ns`: K4A_DEPTH_DELAY_NS.
    pub fn new(present: [bool; 3], frame_period_ns: Option<u64>, depth_delay_ns: i64) -> Grouper {
        let delay = depth_delay_ns.unsigned_abs();
        // Depth after colour (delay > 0): colour times move forward to meet depth, and vice versa.
        let shift_ns = if depth_delay_ns > 0 {
            [delay, 0, 0]
        } else {
            [0, delay, delay]
        };
        Grouper {
            present,
            frame_period_ns: frame_period_ns
                .filter(|p| *p > 0)
                .unwrap_or(FALLBACK_FRAME_PERIOD_NS),
            shift_ns,
            queues: Default::default(),
            imu: Vec::new(),
            latest_read_ns: None,
            exhausted: false,
        }
    }

    /// Forgets everything read (for rewind).
    pub fn reset(&mut self) {
        self.queues.iter_mut().for_each(VecDeque::clear);
        self.imu.clear();
        self.latest_read_ns = None;
        self.exhausted = false;
    }

    fn shifted(&self, i: usize, block: &TimedBlock) -> u128 {
        u128::from(block.device_ns) + u128::from(self.shift_ns[i])
    }

    fn earliest_head(&self) -> Option<u128> {
        (0..3)
            .filter_map(|i| self.queues[i].front().map(|b| self.shifted(i, b)))
            .min()
    }

    /// Pulls one item; false once the source is exhausted.
    fn pull_one(
        &mut self,
        pull: &mut dyn FnMut() -> Result<Option<Pulled>, BackendError>,
    ) -> Result<bool, BackendError> {
        if self.exhausted {
            return Ok(false);
        }
        let time_ns = match pull()? {
            None => {
                self.exhausted = true;
                return Ok(false);
            }
            Some(Pulled::Video(block)) => {
                let t = block.device_ns;
                if let Some(i) = slot(block.role) {
                    self.queues[i].push_back(block);
                }
                t
            }
            Some(Pulled::Imu { device_ns, samples }) => {
                self.imu.extend(samples);
                device_ns
            }
        };
        self.latest_read_ns = Some(self.latest_read_ns.map_or(time_ns, |l| l.max(time_ns)));
        Ok(true)
    }

    /// The next capture's blocks, or `None` at the end of the recording.
    pub fn next_group(
        &mut self,
        pull: &mut dyn FnMut() -> Result<Option<Pulled>, BackendError>,
    ) -> Result<Option<Group>, BackendError> {
        let any_video = self.present.iter().any(|p| *p);
        let horizon_ns = u128::from(self.frame_period_ns)
            + u128::from(self.shift_ns.iter().copied().max().unwrap_or(0));
        loop {
            // Vacuously true without video tracks: then there are no heads to wait for.
            let all_heads = (0..3).all(|i| !self.present[i] || !self.queues[i].is_empty());
            if all_heads {
                break;
            }
            if let (Some(earliest), Some(latest)) = (self.earliest_head(), self.latest_read_ns) {
                if u128::from(latest) > earliest + horizon_ns {
                    break;
                }
            }
            if !self.pull_one(pull)? {
                break;
            }
        }
        let Some(earliest) = self.earliest_head() else {
            // No video left (or none in the recording): what remains is IMU.
            while !any_video && self.imu.is_empty() && self.pull_one(pull)? {}
            if self.imu.is_empty() {
                return Ok(None);
            }
            return Ok(Some(Group {
                imu: std::mem::take(&mut self.imu),
                ..Group::default()
            }));
        };
        let window_ns = u128::from(self.frame_period_ns / 2);
        let mut taken: [Option<TimedBlock>; 3] = [None, None, None];
        for (i, taken) in taken.iter_mut().enumerate() {
            let in_window = self.queues[i]
                .front()
                .is_some_and(|b| self.shifted(i, b) < earliest + window_ns.max(1));
            if in_window {
                *taken = self.queues[i].pop_front();
            }
        }
        let latest_image_ns = taken
            .iter()
            .flatten()
            .map(|b| b.device_ns)
            .max()
            .unwrap_or(0);
        // IMU samples up to the capture time may sit in blocks after the images: read until past it.
        while self.latest_read_ns.is_none_or(|l| l <= latest_image_ns) && self.pull_one(pull)? {}
        let (imu, later): (Vec<ImuSample>, Vec<ImuSample>) = self
            .imu
            .drain(..)
            .partition(|s| s.accel_timestamp_ns <= latest_image_ns);
        self.imu = later;
        let [color, depth, ir] = taken;
        Ok(Some(Group {
            color,
            depth,
            ir,
            imu,
        }))
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // tests may abort
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn video(role: Role, ms: u64) -> Pulled {
        Pulled::Video(TimedBlock {
            role,
            device_ns: ms * MS,
            offset: 0,
            frames: vec![],
        })
    }

    fn imu(ms: u64) -> Pulled {
        let sample = ImuSample {
            temperature_c: f32::NAN,
            accel_m_per_s2: [0.0; 3],
            accel_timestamp_ns: ms * MS,
            gyro_rad_per_s: [0.0; 3],
            gyro_timestamp_ns: ms * MS,
        };
        Pulled::Imu {
            device_ns: ms * MS,
            samples: vec![sample],
        }
    }

    /// Runs the grouper over `items`; returns per capture (colour ms, depth ms, ir ms, imu ms list).
    #[allow(clippy::type_complexity)]
    fn run(
        grouper: &mut Grouper,
        items: Vec<Pulled>,
    ) -> Vec<(Option<u64>, Option<u64>, Option<u64>, Vec<u64>)> {
        let mut items: VecDeque<Pulled> = items.into();
        let mut pull = move || Ok(items.pop_front());
        let mut out = Vec::new();
        while let Some(g) = grouper.next_group(&mut pull).unwrap() {
            let ms = |b: &Option<TimedBlock>| b.as_ref().map(|b| b.device_ns / MS);
            out.push((
                ms(&g.color),
                ms(&g.depth),
                ms(&g.ir),
                g.imu.iter().map(|s| s.accel_timestamp_ns / MS).collect(),
            ));
        }
        out
    }

    #[test]
    fn equal_times_group_and_imu_goes_to_the_next_capture_at_or_after_it() {
        let mut g = Grouper::new([true, true, true], Some(200 * MS), 0);
        let items = vec![
            imu(0),
            video(Role::Color, 0),
            video(Role::Depth, 0),
            video(Role::Ir, 0),
            imu(100),
            video(Role::Color, 200),
            video(Role::Depth, 200),
            video(Role::Ir, 200),
            imu(300),
            imu(450),
        ];
        let caps = run(&mut g, items);
        assert_eq!(
            caps,
            vec![
                (Some(0), Some(0), Some(0), vec![0]),
                (Some(200), Some(200), Some(200), vec![100]),
                (None, None, None, vec![300, 450]),
            ]
        );
    }

    #[test]
    fn a_dropped_frame_leaves_its_stream_out_instead_of_pairing_a_later_one() {
        let mut g = Grouper::new([true, true, false], Some(200 * MS), 0);
        let items = vec![
            video(Role::Color, 0),
            video(Role::Depth, 0),
            video(Role::Color, 200),
            // depth at 200 dropped
            video(Role::Color, 400),
            video(Role::Depth, 401),
        ];
        let caps = run(&mut g, items);
        assert_eq!(
            caps,
            vec![
                (Some(0), Some(0), None, vec![]),
                (Some(200), None, None, vec![]),
                (Some(400), Some(401), None, vec![])
            ]
        );
    }

    #[test]
    fn depth_delay_aligns_depth_with_the_colour_it_belongs_to() {
        // Depth runs 150 ms after colour at 5 fps: without the delay, colour 200 and depth 150 would be
        // nearer each other than colour 0 and depth 150.
        let items = || {
            vec![
                video(Role::Color, 0),
                video(Role::Depth, 150),
                video(Role::Color, 200),
                video(Role::Depth, 350),
            ]
        };
        let mut g = Grouper::new([true, true, false], Some(200 * MS), 150 * MS as i64);
        assert_eq!(
            run(&mut g, items()),
            vec![
                (Some(0), Some(150), None, vec![]),
                (Some(200), Some(350), None, vec![])
            ]
        );
        let mut undelayed = Grouper::new([true, true, false], Some(200 * MS), 0);
        assert_eq!(
            run(&mut undelayed, items()),
            vec![
                (Some(0), None, None, vec![]),
                (Some(200), Some(150), None, vec![]),
                (None, Some(350), None, vec![])
            ]
        );
        // A negative delay (depth first) shifts depth instead.
        let mut g = Grouper::new([true, true, false], Some(200 * MS), -150 * MS as i64);
        let items = vec![
            video(Role::Depth, 0),
            video(Role::Color, 150),
            video(Role::Depth, 200),
            video(Role::Color, 350),
        ];
        assert_eq!(
            run(&mut g, items),
            vec![
                (Some(150), Some(0), None, vec![]),
                (Some(350), Some(200), None, vec![])
            ]
        );
    }

    #[test]
    fn read_ahead_stops_one_period_past_the_earliest_head() {
        // IR is declared but never written: the grouper must not read the whole file to look for it.
        let mut g = Grouper::new([true, true, true], Some(200 * MS), 0);
        let mut items: VecDeque<Pulled> = (0..100)
            .flat_map(|k| [video(Role::Color, k * 200), video(Role::Depth, k * 200)])
            .collect();
        let mut pulls = 0;
        let mut pull = || {
            pulls += 1;
            Ok(items.pop_front())
        };
        let first = g.next_group(&mut pull).unwrap().unwrap();
        assert_eq!(first.color.unwrap().device_ns, 0);
        assert_eq!(first.depth.unwrap().device_ns, 0);
        assert!(first.ir.is_none());
        // Reads colour/depth at 0, 200 and the first block past 0 + 200 ms (colour 400).
        assert_eq!(pulls, 5);
    }

    #[test]
    fn imu_only_recordings_give_one_capture_per_block() {
        let mut g = Grouper::new([false, false, false], None, 0);
        assert_eq!(
            run(&mut g, vec![imu(1), imu(2)]),
            vec![(None, None, None, vec![1]), (None, None, None, vec![2])]
        );
    }

    #[test]
    fn errors_from_the_source_pass_through() {
        let mut g = Grouper::new([true, false, false], None, 0);
        let mut pull = || Err(BackendError::bad_data("at byte 7: broken"));
        assert!(g
            .next_group(&mut pull)
            .unwrap_err()
            .to_string()
            .contains("at byte 7"));
    }
}
