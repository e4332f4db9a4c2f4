//! A capture: the images and IMU samples that belong to one moment.

use serde::{Deserialize, Serialize};

use crate::image::Image;
use crate::imu::ImuSample;

/// When an image was taken: on the device's clock and on the host's.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Timestamp {
    /// Device clock in nanoseconds (Azure Kinect: centre of exposure, 90 kHz ticks converted).
    pub device_ns: u64,
    /// Host `CLOCK_MONOTONIC` in nanoseconds when the image arrived; 0 where unknown (recordings).
    pub host_ns: u64,
}

/// Colour, depth and IR images of one moment, plus the IMU samples that arrived since the previous capture.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Capture {
    pub color: Option<Image>,
    pub depth: Option<Image>,
    pub ir: Option<Image>,
    pub imu: Vec<ImuSample>,
}

impl Capture {
    /// The device timestamp that represents the capture: depth's if present (the depth camera is the
    /// world frame), else colour's, else IR's, else the first IMU sample's.
    pub fn device_timestamp_ns(&self) -> Option<u64> {
        [&self.depth, &self.color, &self.ir]
            .into_iter()
            .flatten()
            .map(|img| img.timestamp.device_ns)
            .next()
            .or_else(|| self.imu.first().map(|s| s.accel_timestamp_ns))
    }

    pub fn is_empty(&self) -> bool {
        self.color.is_none() && self.depth.is_none() && self.ir.is_none() && self.imu.is_empty()
    }
}
