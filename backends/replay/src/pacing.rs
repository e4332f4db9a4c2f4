//! Pacing of replayed captures: as fast as possible, or at the speed they were recorded.

use std::time::{Duration, Instant};

/// How fast a recording plays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Speed {
    /// As recorded: each capture is released when its device timestamp, relative to the first, has elapsed
    /// (scaled by the factor: 2.0 plays twice as fast).
    Realtime(f64),
    /// No waiting at all (offline processing, CI).
    Max,
}

impl Speed {
    /// Parses `realtime`, `max`, or a factor such as `0.5` / `2x`.
    pub fn parse(text: &str) -> Option<Speed> {
        match text {
            "realtime" | "1" | "1x" => Some(Speed::Realtime(1.0)),
            "max" => Some(Speed::Max),
            other => {
                let factor: f64 = other.strip_suffix('x').unwrap_or(other).parse().ok()?;
                (factor.is_finite() && factor > 0.0).then_some(Speed::Realtime(factor))
            }
        }
    }
}

/// Maps device timestamps to wall-clock release times. Restarted on every loop of the recording, so a
/// looped take does not wait for the jump back in device time.
#[derive(Debug)]
pub struct Pacer {
    speed: Speed,
    origin: Option<(Instant, u64)>,
}

impl Pacer {
    pub fn new(speed: Speed) -> Pacer {
        Pacer { speed, origin: None }
    }

    /// Forgets the time origin; the next capture plays at once.
    pub fn restart(&mut self) {
        self.origin = None;
    }

    /// How long to wait before releasing a capture with this device timestamp.
    pub fn delay_for(&mut self, device_ns: u64, now: Instant) -> Duration {
        let Speed::Realtime(factor) = self.speed else {
            return Duration::ZERO;
        };
        let (start, first_ns) = *self.origin.get_or_insert((now, device_ns));
        // A timestamp before the first one (out-of-order capture) plays immediately.
        let offset_ns = device_ns.saturating_sub(first_ns) as f64 / factor;
        let due = start + Duration::from_nanos(offset_ns as u64);
        due.saturating_duration_since(now)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_speeds() {
        assert_eq!(Speed::parse("max"), Some(Speed::Max));
        assert_eq!(Speed::parse("realtime"), Some(Speed::Realtime(1.0)));
        assert_eq!(Speed::parse("2x"), Some(Speed::Realtime(2.0)));
        assert_eq!(Speed::parse("0"), None);
        assert_eq!(Speed::parse("fast"), None);
    }

    #[test]
    fn realtime_waits_for_device_time() {
        let mut pacer = Pacer::new(Speed::Realtime(1.0));
        let t0 = Instant::now();
        assert_eq!(pacer.delay_for(1_000_000_000, t0), Duration::ZERO);
        assert_eq!(pacer.delay_for(1_033_000_000, t0), Duration::from_millis(33));
        // 10 ms later, 23 ms remain.
        assert_eq!(pacer.delay_for(1_033_000_000, t0 + Duration::from_millis(10)), Duration::from_millis(23));
        let mut fast = Pacer::new(Speed::Realtime(2.0));
        fast.delay_for(0, t0);
        assert_eq!(fast.delay_for(100_000_000, t0), Duration::from_millis(50));
    }

    #[test]
    fn max_never_waits_and_restart_resets_origin() {
        let mut pacer = Pacer::new(Speed::Max);
        assert_eq!(pacer.delay_for(5_000_000_000, Instant::now()), Duration::ZERO);
        let mut rt = Pacer::new(Speed::Realtime(1.0));
        let t0 = Instant::now();
        rt.delay_for(10_000_000_000, t0);
        rt.restart();
        assert_eq!(rt.delay_for(0, t0), Duration::ZERO);
    }
}
