//! The runner: the only place that creates threads and queues. It reads like the picture in DESIGN.md,
//! one line per stage; today the stages are capture → capture facts.
//!
//! Queue policy: replay blocks the capture thread when the queue is full (nothing is lost); live capture
//! keeps latency bounded by having the processing side skip to the newest queued capture, counting what it
//! skipped, and by dropping new captures only if the queue is full anyway.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread;
use std::time::{Duration, Instant};

use ringbuf::traits::{Consumer, Observer, Producer, Split};
use ringbuf::HeapRb;
use vfa_backend::{Backend, BackendError, Capture, DEFAULT_CAPTURE_TIMEOUT};

use crate::capture_facts::{CaptureFacts, CaptureFactsStage};
use crate::color::RgbImage;

#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Live sources drop old captures instead of queueing latency; replay loses nothing.
    pub live: bool,
    pub queue_capacity: usize,
    /// Stop after this many captures.
    pub max_captures: Option<u64>,
    /// Set from outside (signal handler) to stop cleanly.
    pub shutdown: Arc<AtomicBool>,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions { live: false, queue_capacity: 4, max_captures: None, shutdown: Arc::new(AtomicBool::new(false)) }
    }
}

/// Counters of a finished run.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct RunSummary {
    pub captures_processed: u64,
    pub captures_dropped: u64,
    /// Transient backend errors (timeouts) that were retried.
    pub retried_errors: u64,
    /// Device-time span from the first to the last processed capture.
    pub device_duration_ns: u64,
    pub wall_seconds: f64,
    pub mean_process_ms: f64,
    /// Why the stream ended early, if a fatal error ended it.
    pub stopped_by_error: Option<String>,
}

enum CaptureEvent {
    Capture(Box<Capture>),
    Retried,
}

/// Runs the pipeline to the end of the stream (or `max_captures`, or shutdown), calling `on_facts` on the
/// calling thread for each processed capture.
pub fn run(
    mut backend: Box<dyn Backend>,
    options: &RunOptions,
    mut on_facts: impl FnMut(&CaptureFacts, &Capture, Option<&RgbImage>),
) -> Result<RunSummary, BackendError> {
    let started = Instant::now();
    backend.start()?;
    let (mut producer, mut consumer) = HeapRb::<CaptureEvent>::new(options.queue_capacity.max(1)).split();
    let capture_done = Arc::new(AtomicBool::new(false));
    let stop = Arc::new(AtomicBool::new(false));
    let mut summary = RunSummary::default();
    let mut stage = CaptureFactsStage::default();
    let main_thread = thread::current();

    let result = thread::scope(|scope| {
        let capture_thread = {
            let (done, stop, shutdown, live) = (capture_done.clone(), stop.clone(), options.shutdown.clone(), options.live);
            let main_thread = main_thread.clone();
            thread::Builder::new()
                .name("capture".into())
                .spawn_scoped(scope, move || {
                    let mut dropped = 0u64;
                    let outcome = loop {
                        if stop.load(Ordering::Relaxed) || shutdown.load(Ordering::Relaxed) {
                            break Ok(());
                        }
                        let mut event = match backend.next_capture(DEFAULT_CAPTURE_TIMEOUT) {
                            Ok(Some(capture)) => CaptureEvent::Capture(Box::new(capture)),
                            Ok(None) => break Ok(()),
                            Err(e) if e.retryable() => CaptureEvent::Retried,
                            Err(e) => break Err(e),
                        };
                        loop {
                            match producer.try_push(event) {
                                Ok(()) => break,
                                Err(back) if live => {
                                    drop(back);
                                    dropped += 1;
                                    break;
                                }
                                Err(back) => {
                                    event = back;
                                    if stop.load(Ordering::Relaxed) {
                                        break;
                                    }
                                    thread::park_timeout(Duration::from_millis(5));
                                }
                            }
                        }
                        main_thread.unpark();
                    };
                    let _ = backend.stop();
                    done.store(true, Ordering::Release);
                    main_thread.unpark();
                    (outcome, dropped)
                })
        };
        let capture_thread = match capture_thread {
            Ok(handle) => handle,
            Err(e) => return Err(BackendError::new(vfa_backend::ErrorKind::Io, format!("cannot start capture thread: {e}"))),
        };

        let mut first_ns = None;
        let mut last_ns = 0u64;
        let mut process_ms_total = 0.0;
        loop {
            let event = match consumer.try_pop() {
                Some(event) => event,
                None if capture_done.load(Ordering::Acquire) && consumer.is_empty() => break,
                None => {
                    thread::park_timeout(Duration::from_millis(5));
                    continue;
                }
            };
            capture_thread.thread().unpark();
            let capture = match event {
                CaptureEvent::Retried => {
                    summary.retried_errors += 1;
                    continue;
                }
                CaptureEvent::Capture(capture) => capture,
            };
            // Live: skip to the newest queued capture.
            let mut capture = capture;
            if options.live {
                while let Some(newer) = consumer.try_pop() {
                    match newer {
                        CaptureEvent::Capture(newer) => {
                            capture = newer;
                            summary.captures_dropped += 1;
                        }
                        // Retries queued behind the skipped captures still count.
                        CaptureEvent::Retried => summary.retried_errors += 1,
                    }
                }
            }
            let facts = stage.process(summary.captures_processed, &capture);
            if let Some(ts) = facts.device_timestamp_ns {
                first_ns.get_or_insert(ts);
                last_ns = last_ns.max(ts);
            }
            process_ms_total += facts.process_ms;
            summary.captures_processed += 1;
            on_facts(&facts, &capture, stage.decoded_color(&facts));
            if options.max_captures.is_some_and(|max| summary.captures_processed >= max) {
                break;
            }
        }
        stop.store(true, Ordering::Relaxed);
        capture_thread.thread().unpark();
        // Drain so a blocked producer can finish.
        while consumer.try_pop().is_some() {}
        let (outcome, dropped) = match capture_thread.join() {
            Ok(result) => result,
            Err(_) => (Err(BackendError::new(vfa_backend::ErrorKind::Io, "capture thread panicked")), 0),
        };
        summary.captures_dropped += dropped;
        summary.device_duration_ns = first_ns.map_or(0, |first| last_ns - first);
        summary.mean_process_ms =
            if summary.captures_processed > 0 { process_ms_total / summary.captures_processed as f64 } else { 0.0 };
        if let Err(e) = outcome {
            summary.stopped_by_error = Some(e.to_string());
        }
        Ok(())
    });
    result?;
    summary.wall_seconds = started.elapsed().as_secs_f64();
    Ok(summary)
}
