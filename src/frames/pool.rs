//! Frames in parallel: [`FramePool`], the pooled counterpart of
//! [`FrameProcessor`](super::FrameProcessor). Worker threads, each with its own front end, process
//! frames concurrently; the caller reads frames in and gets the observations back in frame order.
//!
//! Memory is bounded: the pool owns `2 x threads` frame buffers, so at most that many frames are
//! read ahead of the oldest result not yet handed out. After set-up nothing is allocated per
//! frame on the calling thread, and the workers allocate what their front end allocates (nothing,
//! for the fast CPU path): frame buffers move through pre-sized channels and results wait in a
//! fixed ring until their turn.

use crate::features::ThesisFeatures;
use crate::vision::{BackendFailure, FeatureExtractor, FrameResult, VisionError, check_size};
use image::GrayImage;
use std::any::Any;
use std::num::NonZeroUsize;
use std::panic::{self, AssertUnwindSafe};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use super::Observation;

/// The most worker threads a pool starts.
pub const MAX_THREADS: usize = 256;

/// A frame on its way to a worker.
struct Job {
    index: u64,
    frame: GrayImage,
}

/// A frame on its way back, with what its worker found (or the worker's panic).
struct Done {
    index: u64,
    frame: GrayImage,
    result: Result<Result<FrameResult, VisionError>, Box<dyn Any + Send>>,
}

/// Processes `width x height` frames on several threads, with results in frame order.
///
/// Each worker thread makes its own [`FeatureExtractor`] with the factory given to
/// [`FramePool::new`] (so the extractor need not be `Send`). [`FramePool::run`] reads frames
/// into free buffers, hands them to the workers and passes each frame's [`Observation`] to the
/// caller in the order the frames were read. The principal point defaults to the image centre,
/// as [`FrameProcessor`](super::FrameProcessor)'s.
///
/// ```
/// use ibvs::fast::FastExtractor;
/// use ibvs::frames::FramePool;
/// use ibvs::vision::{FeatureExtractor, Params, VisionError};
/// use std::num::NonZeroUsize;
///
/// let (w, h) = (80u32, 60u32);
/// let params = Params { radius: 0, speckle_radius: 0, ..Params::default() };
/// let make = move || -> Result<Box<dyn FeatureExtractor>, VisionError> {
///     Ok(Box::new(FastExtractor::new(w, h, params)))
/// };
/// let mut pool = FramePool::new(NonZeroUsize::new(2).unwrap(), w, h, make).unwrap();
/// // Five frames: a dark 10 x (k + 1) rectangle on a bright background.
/// let mut k = 0u32;
/// let mut areas = Vec::new();
/// let n = pool
///     .run(
///         |frame| {
///             if k == 5 {
///                 return Ok(false);
///             }
///             for (i, px) in frame.iter_mut().enumerate() {
///                 let (u, v) = (i as u32 % w, i as u32 / w);
///                 *px = if u < 10 && v <= k { 20 } else { 200 };
///             }
///             k += 1;
///             Ok(true)
///         },
///         |index, obs| -> Result<bool, VisionError> {
///             areas.push((index, obs?.moments.area()));
///             Ok(true)
///         },
///     )
///     .unwrap();
/// assert_eq!(n, 5);
/// assert_eq!(areas, [(0, 10), (1, 20), (2, 30), (3, 40), (4, 50)]);
/// ```
pub struct FramePool {
    width: u32,
    height: u32,
    principal: (f64, f64),
    backend: String,
    /// `None` only while dropping (closing it stops the workers).
    jobs: Option<SyncSender<Job>>,
    done: Receiver<Done>,
    /// Frame buffers not in flight.
    free: Vec<GrayImage>,
    /// Results that came back before their turn, at `index % ring.len()`.
    ring: Vec<Option<Result<FrameResult, VisionError>>>,
    workers: Vec<JoinHandle<()>>,
}

impl FramePool {
    /// A pool of `threads` workers for `width x height` frames; each worker calls `make` once,
    /// on its own thread, for its front end. Fails with the size error (both sides positive
    /// and at most [`crate::vision::MAX_SIDE`]) or the first error of `make`.
    pub fn new<E, F>(threads: NonZeroUsize, width: u32, height: u32, make: F) -> Result<Self, E>
    where
        E: From<VisionError> + Send + 'static,
        F: Fn() -> Result<Box<dyn FeatureExtractor>, E> + Send + Sync + 'static,
    {
        check_size(width, height)?;
        let threads = threads.get();
        if threads > MAX_THREADS {
            return Err(VisionError::BadParameter {
                name: "number of threads",
                value: u32::try_from(threads).unwrap_or(u32::MAX),
                max: MAX_THREADS as u32,
                unit: "",
            }
            .into());
        }
        let slots = 2 * threads;
        let (jobs, job_rx) = sync_channel::<Job>(slots);
        let (done_tx, done) = sync_channel::<Done>(slots);
        let (ready_tx, ready) = sync_channel::<Result<String, E>>(threads);
        let job_rx = Arc::new(Mutex::new(job_rx));
        let make = Arc::new(make);
        let workers = (0..threads)
            .map(|_| {
                let (job_rx, done_tx, ready_tx, make) = (
                    job_rx.clone(),
                    done_tx.clone(),
                    ready_tx.clone(),
                    make.clone(),
                );
                std::thread::Builder::new().spawn(move || {
                    let mut extractor = match make() {
                        Ok(x) => x,
                        Err(e) => {
                            let _ = ready_tx.send(Err(e));
                            return;
                        }
                    };
                    let _ = ready_tx.send(Ok(extractor.name().to_string()));
                    drop(ready_tx);
                    work(&mut *extractor, &job_rx, &done_tx);
                })
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| {
                VisionError::Backend(BackendFailure::message(format!(
                    "cannot start a worker thread: {e}"
                )))
            })?;
        drop(ready_tx);
        let mut pool = Self {
            width,
            height,
            principal: (f64::from(width - 1) / 2.0, f64::from(height - 1) / 2.0),
            backend: String::new(),
            jobs: Some(jobs),
            done,
            free: (0..slots).map(|_| GrayImage::new(width, height)).collect(),
            ring: (0..slots).map(|_| None).collect(),
            workers,
        };
        for _ in 0..threads {
            // A worker that panicked in `make` drops its sender without a message.
            match ready.recv() {
                Ok(Ok(name)) => pool.backend = name,
                Ok(Err(e)) => return Err(e),
                Err(_) => panic!("a frame worker panicked while making its front end"),
            }
        }
        Ok(pool)
    }

    /// Uses the principal point `(u0, v0)` (pixels) for the features.
    pub fn with_principal_point(mut self, u0: f64, v0: f64) -> Self {
        self.principal = (u0, v0);
        self
    }

    /// The number of worker threads.
    pub fn threads(&self) -> usize {
        self.workers.len()
    }

    /// The workers' backend name.
    pub fn backend(&self) -> &str {
        &self.backend
    }

    /// Frame size `(width, height)`.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Processes frames until `read` says there are no more, and returns how many frames were
    /// passed to `emit`.
    ///
    /// `read` fills the next frame (row-major gray8, `width * height` bytes) and returns
    /// `Ok(true)`, or `Ok(false)` at the end of the input. `emit` gets each frame's index (from 0
    /// in each call) and observation in frame order; it returns `Ok(false)` to stop early. Both
    /// run on the calling thread. An error of either stops the run after the frames already read
    /// are back (the frames before a failed read are still emitted) and is returned; the pool
    /// stays usable.
    pub fn run<E>(
        &mut self,
        mut read: impl FnMut(&mut [u8]) -> Result<bool, E>,
        mut emit: impl FnMut(u64, Result<Observation, VisionError>) -> Result<bool, E>,
    ) -> Result<u64, E> {
        let slots = self.ring.len() as u64;
        let (mut next_read, mut next_emit, mut in_flight) = (0u64, 0u64, 0usize);
        let (mut reading, mut emitting) = (true, true);
        let mut failure = None;
        loop {
            // At most `slots` frames between the oldest not yet emitted and the next one read,
            // so that each has its own ring entry.
            while reading
                && next_read - next_emit < slots
                && let Some(mut frame) = self.free.pop()
            {
                match read(&mut frame) {
                    Ok(true) => {
                        let job = Job {
                            index: next_read,
                            frame,
                        };
                        self.jobs
                            .as_ref()
                            .and_then(|j| j.send(job).ok())
                            .expect("the frame workers outlive the pool");
                        next_read += 1;
                        in_flight += 1;
                    }
                    Ok(false) => {
                        self.free.push(frame);
                        reading = false;
                    }
                    Err(e) => {
                        self.free.push(frame);
                        reading = false;
                        failure = Some(e);
                    }
                }
            }
            if in_flight == 0 {
                break;
            }
            let done = self
                .done
                .recv()
                .expect("the frame workers outlive the pool");
            in_flight -= 1;
            self.free.push(done.frame);
            let result = done.result.unwrap_or_else(|p| panic::resume_unwind(p));
            if !emitting {
                continue;
            }
            self.ring[(done.index % slots) as usize] = Some(result);
            while let Some(r) = self.ring[(next_emit % slots) as usize].take() {
                let obs = r.map(|r| self.observation(r));
                match emit(next_emit, obs) {
                    Ok(true) => next_emit += 1,
                    stop => {
                        // Stop reading, take back the frames in flight and drop their results.
                        (reading, emitting) = (false, false);
                        self.ring.iter_mut().for_each(|r| *r = None);
                        if let Err(e) = stop {
                            failure = Some(e);
                        } else {
                            next_emit += 1;
                        }
                        break;
                    }
                }
            }
        }
        match failure {
            Some(e) => Err(e),
            None => Ok(next_emit),
        }
    }

    fn observation(&self, r: FrameResult) -> Observation {
        let features = ThesisFeatures::from_raw(&r.moments, self.principal.0, self.principal.1);
        Observation {
            sum: r.sum,
            threshold: r.threshold,
            moments: r.moments,
            features,
        }
    }
}

/// A worker's loop: takes frames until the pool closes its channel.
fn work(
    extractor: &mut dyn FeatureExtractor,
    jobs: &Mutex<Receiver<Job>>,
    done: &SyncSender<Done>,
) {
    loop {
        let job = {
            let Ok(rx) = jobs.lock() else { return };
            rx.recv()
        };
        let Ok(Job { index, frame }) = job else {
            return;
        };
        let result = panic::catch_unwind(AssertUnwindSafe(|| extractor.extract(&frame)));
        let panicked = result.is_err();
        if done
            .send(Done {
                index,
                frame,
                result,
            })
            .is_err()
            || panicked
        {
            return;
        }
    }
}

impl Drop for FramePool {
    fn drop(&mut self) {
        drop(self.jobs.take());
        for w in self.workers.drain(..) {
            let _ = w.join();
        }
    }
}
