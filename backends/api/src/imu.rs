//! One IMU sample: an accelerometer and a gyroscope reading with their device timestamps.

use serde::{Deserialize, Serialize};

/// One paired accelerometer + gyroscope sample, as the Azure Kinect SDK reports it (calibrated values).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ImuSample {
    /// Sensor temperature in °C; NaN where the source does not store it (k4arecorder files).
    pub temperature_c: f32,
    pub accel_m_per_s2: [f32; 3],
    pub accel_timestamp_ns: u64,
    pub gyro_rad_per_s: [f32; 3],
    pub gyro_timestamp_ns: u64,
}

impl ImuSample {
    /// Size of [`ImuSample::to_k4a_bytes`]: the 40-byte packed layout k4arecorder uses.
    pub const K4A_RECORD_BYTES: usize = 40;

    /// Parses k4arecorder's 40-byte packed sample: u64 acc ts ns, f32[3] acc, u64 gyro ts ns, f32[3] gyro,
    /// all little-endian. Temperature is not stored there, so it is NaN.
    pub fn from_k4a_bytes(bytes: &[u8]) -> Option<ImuSample> {
        if bytes.len() != Self::K4A_RECORD_BYTES {
            return None;
        }
        let u64_at = |o: usize| u64::from_le_bytes(bytes[o..o + 8].try_into().unwrap_or([0; 8]));
        let f32_at = |o: usize| f32::from_le_bytes(bytes[o..o + 4].try_into().unwrap_or([0; 4]));
        Some(ImuSample {
            temperature_c: f32::NAN,
            accel_timestamp_ns: u64_at(0),
            accel_m_per_s2: [f32_at(8), f32_at(12), f32_at(16)],
            gyro_timestamp_ns: u64_at(20),
            gyro_rad_per_s: [f32_at(28), f32_at(32), f32_at(36)],
        })
    }

    /// The inverse of [`ImuSample::from_k4a_bytes`] (temperature is dropped).
    pub fn to_k4a_bytes(&self) -> [u8; 40] {
        let mut out = [0u8; 40];
        out[0..8].copy_from_slice(&self.accel_timestamp_ns.to_le_bytes());
        for (i, v) in self.accel_m_per_s2.iter().enumerate() {
            out[8 + 4 * i..12 + 4 * i].copy_from_slice(&v.to_le_bytes());
        }
        out[20..28].copy_from_slice(&self.gyro_timestamp_ns.to_le_bytes());
        for (i, v) in self.gyro_rad_per_s.iter().enumerate() {
            out[28 + 4 * i..32 + 4 * i].copy_from_slice(&v.to_le_bytes());
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn k4a_bytes_round_trip() {
        let s = ImuSample {
            temperature_c: f32::NAN,
            accel_m_per_s2: [-2.888193, -0.193805, -9.437137],
            accel_timestamp_ns: 336_277_000,
            gyro_rad_per_s: [-0.0010146, -0.0019478, 0.0060235],
            gyro_timestamp_ns: 336_277_001,
        };
        let back = ImuSample::from_k4a_bytes(&s.to_k4a_bytes()).expect("40 bytes");
        assert_eq!(back.accel_m_per_s2, s.accel_m_per_s2);
        assert_eq!(back.gyro_timestamp_ns, 336_277_001);
        assert!(ImuSample::from_k4a_bytes(&[0u8; 39]).is_none());
    }
}
