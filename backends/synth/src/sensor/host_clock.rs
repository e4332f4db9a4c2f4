//! Host timestamps: `CLOCK_MONOTONIC` in nanoseconds, as the Azure Kinect SDK stamps arriving images.

use rustix::time::{clock_gettime, ClockId};

/// The host's monotonic clock now, in nanoseconds.
pub fn host_now_ns() -> u64 {
    let now = clock_gettime(ClockId::Monotonic);
    // tv_sec and tv_nsec are non-negative for the monotonic clock.
    (now.tv_sec.max(0) as u64)
        .saturating_mul(1_000_000_000)
        .saturating_add(now.tv_nsec.max(0) as u64)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_and_comparable_with_std() {
        let a = host_now_ns();
        let start = std::time::Instant::now();
        std::thread::sleep(std::time::Duration::from_millis(5));
        let b = host_now_ns();
        let elapsed = start.elapsed().as_nanos() as u64;
        assert!(
            b > a && b - a >= 5_000_000 && b - a <= elapsed + 1_000_000,
            "{a} {b} {elapsed}"
        );
    }
}
