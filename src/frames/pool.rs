//! Frames in parallel: [`FramePool`], the pooled counterpart of
//! [`FrameProcessor`](super::FrameProcessor). Worker threads, each with its own front end, process
//! frames concurrently; the observations come back to the caller in frame order. Frames are read
//! either by the caller ([`FramePool::run`]) or by the workers themselves, each into its own
//! buffer, so that a frame is processed on the core that wrote it: one at a time, in order
//! ([`FramePool::run_in_workers`], for a stream), or all at once by index
//! ([`FramePool::run_indexed`], for a file).
//!
//! Memory is bounded: the pool owns `2 x threads` frame buffers and a ring of `2 x threads`
//! results, so at most that many frames are read ahead of the oldest result not yet handed out.
//! After set-up nothing is allocated per frame on the calling thread, and the workers allocate
//! what their front end (and, when they read, the reader) allocates: nothing, for the fast CPU
//! path, [`FrameReader`](super::FrameReader) and [`FrameFile`](super::FrameFile). Frame buffers
//! and results move through pre-sized channels and results wait in a fixed ring until their turn.

use crate::features::ThesisFeatures;
use crate::vision::{BackendFailure, FeatureExtractor, FrameResult, VisionError, check_size};
use image::GrayImage;
use std::any::Any;
use std::num::NonZeroUsize;
use std::panic::{self, AssertUnwindSafe};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, sync_channel};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;

use super::FrameRecord;

/// The most worker threads a pool starts.
pub const MAX_THREADS: usize = 256;

/// What a frame's worker found, or the panic of its front end or reader.
type Outcome = Result<Result<FrameResult, VisionError>, Box<dyn Any + Send>>;

/// Work for a worker.
enum Job {
    /// A frame the caller read.
    Frame { index: u64, frame: GrayImage },
    /// Read frames from a shared reader into `frame` and process them until the reading ends.
    Read {
        reading: Arc<dyn SharedRead>,
        frame: GrayImage,
    },
}

/// A message from a worker.
// Results travel by value through the pre-sized channel: boxing them would allocate per frame.
#[allow(clippy::large_enum_variant)]
enum Done {
    /// A frame's outcome; `frame` is the caller's buffer, given back ([`Job::Frame`]).
    Frame {
        index: u64,
        frame: Option<GrayImage>,
        result: Outcome,
    },
    /// A worker is done with a [`Job::Read`] and gives its buffer back; it follows the
    /// worker's last frame.
    Finished(GrayImage),
}

/// A reader shared by the workers, behind the type of its closure and error.
trait SharedRead: Send + Sync {
    /// Reads the next frame into `frame` once it fits in the ring: `Ok(Some(index))`,
    /// `Ok(None)` when the reading has ended (input over, a read error, or a stop), `Err` with
    /// the reader's panic.
    fn next(&self, frame: &mut [u8]) -> Result<Option<u64>, Box<dyn Any + Send>>;
}

/// A shared reader as the calling thread sees it.
trait Source<E>: SharedRead {
    /// The ring's gate.
    fn room(&self) -> &Room;
    /// The read error that ended the input, once the workers are done.
    fn take_failure(&self) -> Option<E>;
}

/// The ring's gate: frame `i` is read only once frame `i - slots` is emitted.
struct Room {
    gate: Mutex<Gate>,
    room: Condvar,
    slots: u64,
}

struct Gate {
    /// Frames emitted so far.
    emitted: u64,
    /// The caller stops: no more reads.
    stop: bool,
    /// Workers waiting for room.
    waiting: usize,
}

impl Room {
    fn new(slots: u64) -> Self {
        Self {
            gate: Mutex::new(Gate {
                emitted: 0,
                stop: false,
                waiting: 0,
            }),
            room: Condvar::new(),
            slots,
        }
    }

    /// Waits until frame `index` fits in the ring; false when the run stops first or
    /// `ended(index)` says the input ends before it.
    fn wait(&self, index: u64, ended: impl Fn(u64) -> bool) -> bool {
        let mut gate = lock(&self.gate);
        loop {
            if gate.stop || ended(index) {
                return false;
            }
            if index - gate.emitted < self.slots {
                return true;
            }
            gate.waiting += 1;
            gate = self.room.wait(gate).unwrap_or_else(PoisonError::into_inner);
            gate.waiting -= 1;
        }
    }

    /// `emitted` frames are out: room for the workers.
    fn advance(&self, emitted: u64) {
        let mut gate = lock(&self.gate);
        gate.emitted = emitted;
        if gate.waiting > 0 {
            self.room.notify_all();
        }
    }

    /// Wakes the waiting workers to look again (the input ended).
    fn wake(&self) {
        let _gate = lock(&self.gate);
        self.room.notify_all();
    }

    /// No more reads; waiting workers give up.
    fn stop(&self) {
        lock(&self.gate).stop = true;
        self.room.notify_all();
    }
}

/// The reader of [`FramePool::run_in_workers`] and its state.
struct Reading<R, E> {
    /// Locked for each read, so that frames are read one at a time in index order.
    input: Mutex<Input<R, E>>,
    room: Room,
}

struct Input<R, E> {
    read: R,
    /// The index of the next frame read.
    next: u64,
    /// False once the input ended, failed or panicked.
    open: bool,
    failure: Option<E>,
}

/// Locks `m`, also after a panic elsewhere (every holder leaves the state consistent).
fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

impl<R, E> SharedRead for Reading<R, E>
where
    R: FnMut(&mut [u8]) -> Result<bool, E> + Send,
    E: Send,
{
    fn next(&self, frame: &mut [u8]) -> Result<Option<u64>, Box<dyn Any + Send>> {
        let mut input = lock(&self.input);
        if !input.open {
            return Ok(None);
        }
        let index = input.next;
        if !self.room.wait(index, |_| false) {
            return Ok(None);
        }
        let input = &mut *input;
        match panic::catch_unwind(AssertUnwindSafe(|| (input.read)(frame))) {
            Ok(Ok(true)) => {
                input.next += 1;
                Ok(Some(index))
            }
            Ok(Ok(false)) => {
                input.open = false;
                Ok(None)
            }
            Ok(Err(e)) => {
                input.open = false;
                input.failure = Some(e);
                Ok(None)
            }
            Err(p) => {
                input.open = false;
                Err(p)
            }
        }
    }
}

impl<R, E> Source<E> for Reading<R, E>
where
    R: FnMut(&mut [u8]) -> Result<bool, E> + Send,
    E: Send,
{
    fn room(&self) -> &Room {
        &self.room
    }

    fn take_failure(&self) -> Option<E> {
        lock(&self.input).failure.take()
    }
}

/// The reader of [`FramePool::run_indexed`]: frames claimed by index, read concurrently.
struct Indexed<R, E> {
    read: R,
    /// The next index a worker claims.
    next: AtomicU64,
    /// The first index without a frame (the input ended or failed there); `u64::MAX` while
    /// none is known. Lowered only under `failure`'s lock.
    end: AtomicU64,
    /// The read error at `end`, if the input failed there rather than ended.
    failure: Mutex<Option<E>>,
    room: Room,
}

impl<R, E> Indexed<R, E> {
    /// The input has no frame `index` (`failure` says why, `None` for its end): frames from
    /// `index` on are neither read nor emitted, and only the first such index counts.
    fn end_at(&self, index: u64, failure: Option<E>) {
        {
            let mut f = lock(&self.failure);
            if index >= self.end.load(Ordering::Acquire) {
                return;
            }
            self.end.store(index, Ordering::Release);
            *f = failure;
        }
        self.room.wake();
    }
}

impl<R, E> SharedRead for Indexed<R, E>
where
    R: Fn(u64, &mut [u8]) -> Result<bool, E> + Send + Sync,
    E: Send,
{
    fn next(&self, frame: &mut [u8]) -> Result<Option<u64>, Box<dyn Any + Send>> {
        let index = self.next.fetch_add(1, Ordering::Relaxed);
        let ended = |i: u64| i >= self.end.load(Ordering::Acquire);
        if !self.room.wait(index, ended) {
            return Ok(None);
        }
        match panic::catch_unwind(AssertUnwindSafe(|| (self.read)(index, frame))) {
            Ok(Ok(true)) => Ok(Some(index)),
            Ok(Ok(false)) => {
                self.end_at(index, None);
                Ok(None)
            }
            Ok(Err(e)) => {
                self.end_at(index, Some(e));
                Ok(None)
            }
            Err(p) => {
                self.end_at(index, None);
                Err(p)
            }
        }
    }
}

impl<R, E> Source<E> for Indexed<R, E>
where
    R: Fn(u64, &mut [u8]) -> Result<bool, E> + Send + Sync,
    E: Send,
{
    fn room(&self) -> &Room {
        &self.room
    }

    fn take_failure(&self) -> Option<E> {
        lock(&self.failure).take()
    }
}

/// Ends a run whose workers read, also when it unwinds: stops the reading and waits until
/// every worker is done with it and has given its buffer back.
struct Finish<'a> {
    room: &'a Room,
    done: &'a Receiver<Done>,
    free: &'a mut Vec<GrayImage>,
    /// Workers still in the run.
    busy: usize,
}

impl Finish<'_> {
    /// The next message of a worker in the run; `None` when all are done.
    fn recv(&mut self) -> Option<(u64, Outcome)> {
        while self.busy > 0 {
            match self
                .done
                .recv()
                .expect("the frame workers outlive the pool")
            {
                Done::Frame { index, result, .. } => return Some((index, result)),
                Done::Finished(frame) => {
                    self.free.push(frame);
                    self.busy -= 1;
                }
            }
        }
        None
    }
}

impl Drop for Finish<'_> {
    fn drop(&mut self) {
        self.room.stop();
        while self.recv().is_some() {}
    }
}

/// Processes `width x height` frames on several threads, with results in frame order.
///
/// Each worker thread makes its own [`FeatureExtractor`] with the factory given to
/// [`FramePool::new`] (so the extractor need not be `Send`). [`FramePool::run`] reads frames
/// into free buffers, hands them to the workers and passes each frame's [`FrameRecord`] to the
/// caller in the order the frames were read; [`FramePool::run_in_workers`] has the workers read
/// the frames. The principal point defaults to the image centre, as
/// [`FrameProcessor`](super::FrameProcessor)'s.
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
        // Room for every result in flight and every worker's end of a run: no worker ever waits
        // to send.
        let (done_tx, done) = sync_channel::<Done>(slots + threads);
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
        mut emit: impl FnMut(u64, Result<FrameRecord, VisionError>) -> Result<bool, E>,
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
                        let job = Job::Frame {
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
            let Done::Frame {
                index,
                frame: Some(frame),
                result,
            } = self
                .done
                .recv()
                .expect("the frame workers outlive the pool")
            else {
                unreachable!("only frames of this run are in flight")
            };
            in_flight -= 1;
            self.free.push(frame);
            let result = result.unwrap_or_else(|p| panic::resume_unwind(p));
            if !emitting {
                continue;
            }
            self.ring[(index % slots) as usize] = Some(result);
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

    /// Processes frames as [`FramePool::run`] does, but the workers call `read` themselves:
    /// each worker in turn takes `read` under a lock, reads the next frame into its own buffer
    /// and processes it on its own thread, so a frame stays in the cache of the core that read
    /// it and only the small result goes back to the calling thread, which passes it to `emit`.
    ///
    /// `read` is therefore `Send + 'static` and is called on the worker threads, one call at a
    /// time, in frame order; it is dropped when the run ends. `emit` runs on the calling thread,
    /// with the frames in order and the same contract as [`FramePool::run`]'s: `Ok(false)`
    /// stops early, an error of either stops the run (after a failed read, every frame read
    /// before it is still emitted) and is returned, an error of `emit` before one of `read`;
    /// a panic of the front end or of `read` is resumed on the calling thread once every worker
    /// has left the run. No frame is read more than `2 x threads` ahead of the oldest not yet
    /// emitted, and the pool stays usable.
    ///
    /// ```
    /// use ibvs::fast::FastExtractor;
    /// use ibvs::frames::{FramePool, FrameReader, StreamFormat};
    /// use ibvs::vision::{FeatureExtractor, Params, VisionError};
    /// use std::num::NonZeroUsize;
    ///
    /// let (w, h) = (80u32, 60u32);
    /// let params = Params { radius: 0, speckle_radius: 0, ..Params::default() };
    /// let make = move || -> Result<Box<dyn FeatureExtractor>, VisionError> {
    ///     Ok(Box::new(FastExtractor::new(w, h, params)))
    /// };
    /// let mut pool = FramePool::new(NonZeroUsize::new(3).unwrap(), w, h, make).unwrap();
    /// // Six raw frames: a dark 10 x (k + 1) rectangle on a bright background.
    /// let mut data = Vec::new();
    /// for k in 0..6 {
    ///     data.extend((0..w * h).map(|i| if i % w < 10 && i / w <= k { 20u8 } else { 200 }));
    /// }
    /// let mut reader = FrameReader::new(std::io::Cursor::new(data), StreamFormat::Gray8, w, h, "data");
    /// let mut areas = Vec::new();
    /// let n = pool
    ///     .run_in_workers(
    ///         move |frame| reader.read_into(frame).map_err(|e| e.to_string()),
    ///         |index, obs| {
    ///             areas.push((index, obs.map_err(|e| e.to_string())?.moments.area()));
    ///             Ok(true)
    ///         },
    ///     )
    ///     .unwrap();
    /// assert_eq!(n, 6);
    /// assert_eq!(areas, [(0, 10), (1, 20), (2, 30), (3, 40), (4, 50), (5, 60)]);
    /// ```
    pub fn run_in_workers<R, E>(
        &mut self,
        read: R,
        emit: impl FnMut(u64, Result<FrameRecord, VisionError>) -> Result<bool, E>,
    ) -> Result<u64, E>
    where
        R: FnMut(&mut [u8]) -> Result<bool, E> + Send + 'static,
        E: Send + 'static,
    {
        let reading = Reading {
            input: Mutex::new(Input {
                read,
                next: 0,
                open: true,
                failure: None,
            }),
            room: Room::new(self.ring.len() as u64),
        };
        self.run_shared(Arc::new(reading), emit)
    }

    /// Processes frames as [`FramePool::run_in_workers`] does, but with a reader of frames by
    /// index, which the workers call concurrently: each worker claims the next index and calls
    /// `read(index, frame)`, which fills `frame` with frame `index` and returns `Ok(true)`, or
    /// `Ok(false)` when the input has no such frame. No read waits for another, so the frames
    /// of a file are read by every core at once (see [`FrameFile`](super::FrameFile)).
    ///
    /// The input ends at the first index without a frame: frames from there on are neither
    /// read nor emitted (a read of a later index may already be under way and is dropped).
    /// `emit` runs on the calling thread with the frames in order, and errors, stops, panics
    /// and the bound on frames read ahead are as with [`FramePool::run_in_workers`]; the error
    /// of a failed read is returned once every frame before it is emitted.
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
    /// let mut pool = FramePool::new(NonZeroUsize::new(3).unwrap(), w, h, make).unwrap();
    /// // Seven frames, made on demand: a dark 10 x (k + 1) rectangle on a bright background.
    /// let read = move |k: u64, frame: &mut [u8]| -> Result<bool, VisionError> {
    ///     for (i, px) in frame.iter_mut().enumerate() {
    ///         let (u, v) = (i as u64 % u64::from(w), i as u64 / u64::from(w));
    ///         *px = if u < 10 && v <= k { 20 } else { 200 };
    ///     }
    ///     Ok(k < 7)
    /// };
    /// let mut areas = Vec::new();
    /// let n = pool
    ///     .run_indexed(read, |index, obs| {
    ///         areas.push((index, obs?.moments.area()));
    ///         Ok(true)
    ///     })
    ///     .unwrap();
    /// assert_eq!(n, 7);
    /// assert_eq!(areas, (0..7).map(|k| (k, 10 * (k + 1))).collect::<Vec<_>>());
    /// ```
    pub fn run_indexed<R, E>(
        &mut self,
        read: R,
        emit: impl FnMut(u64, Result<FrameRecord, VisionError>) -> Result<bool, E>,
    ) -> Result<u64, E>
    where
        R: Fn(u64, &mut [u8]) -> Result<bool, E> + Send + Sync + 'static,
        E: Send + 'static,
    {
        let reading = Indexed {
            read,
            next: AtomicU64::new(0),
            end: AtomicU64::new(u64::MAX),
            failure: Mutex::new(None),
            room: Room::new(self.ring.len() as u64),
        };
        self.run_shared(Arc::new(reading), emit)
    }

    /// A run whose workers read from `reading`: hands it to every worker, then orders and
    /// emits their results.
    fn run_shared<S, E>(
        &mut self,
        reading: Arc<S>,
        mut emit: impl FnMut(u64, Result<FrameRecord, VisionError>) -> Result<bool, E>,
    ) -> Result<u64, E>
    where
        S: Source<E> + 'static,
    {
        let slots = self.ring.len() as u64;
        // A run that unwound (a panic resumed here) may have left results behind.
        self.ring.iter_mut().for_each(|r| *r = None);
        let threads = self.workers.len();
        let jobs = self
            .jobs
            .as_ref()
            .expect("the frame workers outlive the pool");
        for _ in 0..threads {
            let frame = self.free.pop().expect("a free buffer for each worker");
            let reading = reading.clone() as Arc<dyn SharedRead>;
            jobs.send(Job::Read { reading, frame })
                .expect("the frame workers outlive the pool");
        }
        let (principal, ring) = (self.principal, &mut self.ring);
        let room = reading.room();
        let mut finish = Finish {
            room,
            done: &self.done,
            free: &mut self.free,
            busy: threads,
        };
        let mut next_emit = 0u64;
        let mut failure = None;
        while let Some((index, result)) = finish.recv() {
            let result = result.unwrap_or_else(|p| panic::resume_unwind(p));
            if failure.is_some() {
                continue;
            }
            ring[(index % slots) as usize] = Some(result);
            let before = next_emit;
            while let Some(r) = ring[(next_emit % slots) as usize].take() {
                let obs = r.map(|r| observation(principal, r));
                match emit(next_emit, obs) {
                    Ok(true) => next_emit += 1,
                    stop => {
                        room.stop();
                        ring.iter_mut().for_each(|r| *r = None);
                        match stop {
                            Err(e) => failure = Some(Err(e)),
                            _ => {
                                next_emit += 1;
                                failure = Some(Ok(()));
                            }
                        }
                        break;
                    }
                }
            }
            if next_emit != before && failure.is_none() {
                room.advance(next_emit);
            }
        }
        drop(finish);
        // Results of frames past the end of the input (read before the end was known) stay
        // behind; the next run clears them.
        match failure {
            Some(Err(e)) => Err(e),
            Some(Ok(())) => Ok(next_emit),
            None => match reading.take_failure() {
                Some(e) => Err(e),
                None => Ok(next_emit),
            },
        }
    }

    fn observation(&self, r: FrameResult) -> FrameRecord {
        observation(self.principal, r)
    }
}

/// The observation of a frame result, with the features about `principal`.
fn observation(principal: (f64, f64), r: FrameResult) -> FrameRecord {
    let features = ThesisFeatures::from_raw(&r.moments, principal.0, principal.1);
    FrameRecord {
        sum: r.sum,
        threshold: r.threshold,
        moments: r.moments,
        features,
    }
}

/// A worker's loop: takes work until the pool closes its channel, or its front end panics.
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
        let alive = match job {
            Err(_) => return,
            Ok(Job::Frame { index, frame }) => {
                let result = panic::catch_unwind(AssertUnwindSafe(|| extractor.extract(&frame)));
                let panicked = result.is_err();
                let frame = Some(frame);
                let sent = done.send(Done::Frame {
                    index,
                    frame,
                    result,
                });
                sent.is_ok() && !panicked
            }
            Ok(Job::Read { reading, mut frame }) => {
                let alive = read_and_extract(extractor, &*reading, &mut frame, done);
                drop(reading);
                done.send(Done::Finished(frame)).is_ok() && alive
            }
        };
        if !alive {
            return;
        }
    }
}

/// Reads frames from `reading` into `frame` and processes them until the reading ends; false
/// after a panic of the front end or when the pool is gone.
fn read_and_extract(
    extractor: &mut dyn FeatureExtractor,
    reading: &dyn SharedRead,
    frame: &mut GrayImage,
    done: &SyncSender<Done>,
) -> bool {
    loop {
        let (index, result) = match reading.next(frame) {
            Ok(None) => return true,
            Ok(Some(index)) => (
                index,
                panic::catch_unwind(AssertUnwindSafe(|| extractor.extract(frame))),
            ),
            // The reader panicked: the caller resumes it, and this front end is still sound.
            Err(p) => {
                let sent = done.send(Done::Frame {
                    index: 0,
                    frame: None,
                    result: Err(p),
                });
                return sent.is_ok();
            }
        };
        let panicked = result.is_err();
        let sent = done.send(Done::Frame {
            index,
            frame: None,
            result,
        });
        if sent.is_err() || panicked {
            return false;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vision::Stages;

    /// Emitted frames: `(index, sum, threshold)`.
    type Seen = Vec<(u64, u64, u8)>;

    const W: u32 = 16;
    const H: u32 = 4;

    /// Frame `k`: its index in the first 8 bytes, then bytes derived from it.
    fn fill(k: u64, frame: &mut [u8]) {
        frame[..8].copy_from_slice(&k.to_le_bytes());
        for (i, px) in frame[8..].iter_mut().enumerate() {
            *px = (k as usize * 7 + i * 13) as u8;
        }
    }

    /// Frame `k`'s sum, as [`Probe`] finds it.
    fn sum_of(k: u64) -> u64 {
        let mut frame = vec![0u8; (W * H) as usize];
        fill(k, &mut frame);
        frame.iter().map(|&p| u64::from(p)).sum()
    }

    /// A front end that sums the pixels, takes a frame-dependent while (so that frames finish
    /// out of order) and panics on the frame `panic_at`.
    struct Probe {
        panic_at: Option<u64>,
    }

    impl FeatureExtractor for Probe {
        fn name(&self) -> &str {
            "probe"
        }
        fn extract(&mut self, frame: &GrayImage) -> Result<FrameResult, VisionError> {
            let k = u64::from_le_bytes(frame.as_raw()[..8].try_into().unwrap());
            if Some(k) == self.panic_at {
                panic!("probe panics on frame {k}");
            }
            std::thread::sleep(std::time::Duration::from_micros((k * 37) % 5 * 50));
            Ok(FrameResult {
                sum: frame.as_raw().iter().map(|&p| u64::from(p)).sum(),
                threshold: (k % 7) as u8,
                moments: Default::default(),
            })
        }
        /// The probe keeps no stage images: the pool never asks for them.
        fn stages(&mut self, _: &GrayImage) -> Result<Stages, VisionError> {
            Err(VisionError::Backend(BackendFailure::message(
                "the probe front end keeps no stage images",
            )))
        }
    }

    fn pool(threads: usize, panic_at: Option<u64>) -> FramePool {
        let make = move || -> Result<Box<dyn FeatureExtractor>, VisionError> {
            Ok(Box::new(Probe { panic_at }))
        };
        FramePool::new(NonZeroUsize::new(threads).unwrap(), W, H, make).unwrap()
    }

    /// A reader of `n` frames that fails at frame `fail_at` and checks that no frame is read
    /// more than the ring's size ahead of the frames emitted.
    fn reader(
        n: u64,
        fail_at: Option<u64>,
        slots: u64,
        emitted: Arc<AtomicU64>,
    ) -> impl FnMut(&mut [u8]) -> Result<bool, String> + Send + 'static {
        let mut k = 0u64;
        move |frame| {
            assert!(
                k - emitted.load(Ordering::SeqCst) < slots,
                "frame {k} read too far ahead"
            );
            if Some(k) == fail_at {
                return Err(format!("read error at {k}"));
            }
            if k == n {
                return Ok(false);
            }
            fill(k, frame);
            k += 1;
            Ok(true)
        }
    }

    /// A reader by index of `n` frames that fails at frame `fail_at` (and, as a file cannot,
    /// past its end), and checks that no frame is read more than the ring's size ahead of the
    /// frames emitted.
    fn indexed_reader(
        n: u64,
        fail_at: Option<u64>,
        slots: u64,
        emitted: Arc<AtomicU64>,
    ) -> impl Fn(u64, &mut [u8]) -> Result<bool, String> + Send + Sync + 'static {
        move |k, frame| {
            assert!(
                k - emitted.load(Ordering::SeqCst) < slots,
                "frame {k} read too far ahead"
            );
            // Frames finish reading out of order.
            std::thread::sleep(std::time::Duration::from_micros((k * 53) % 3 * 40));
            if Some(k) == fail_at {
                return Err(format!("read error at {k}"));
            }
            if k > n {
                return Err(format!("read past the end at {k}"));
            }
            if k == n {
                return Ok(false);
            }
            fill(k, frame);
            Ok(true)
        }
    }

    /// How the workers read.
    #[derive(Debug, Clone, Copy)]
    enum Mode {
        /// `run_in_workers`: one at a time, in order.
        InTurn,
        /// `run_indexed`: all at once, by index.
        Indexed,
    }

    const MODES: [Mode; 2] = [Mode::InTurn, Mode::Indexed];

    /// Every thread count the tests use, with every mode.
    fn cases() -> impl Iterator<Item = (usize, Mode)> {
        [1, 2, 3, 8].into_iter().flat_map(|t| MODES.map(|m| (t, m)))
    }

    /// A run over `n` frames whose workers read as `mode` says; the emitted `(index, sum,
    /// threshold)` and the outcome.
    fn run_workers(
        pool: &mut FramePool,
        mode: Mode,
        n: u64,
        fail_at: Option<u64>,
        stop_at: Option<u64>,
        emit_fails_at: Option<u64>,
    ) -> (Seen, Result<u64, String>) {
        let emitted = Arc::new(AtomicU64::new(0));
        let slots = 2 * pool.threads() as u64;
        let mut seen = Vec::new();
        let emit = |i, obs: Result<FrameRecord, VisionError>| {
            if Some(i) == emit_fails_at {
                return Err(format!("emit error at {i}"));
            }
            let o = obs.map_err(|e| e.to_string())?;
            seen.push((i, o.sum, o.threshold));
            emitted.fetch_add(1, Ordering::SeqCst);
            if i % 5 == 0 {
                std::thread::sleep(std::time::Duration::from_micros(300));
            }
            Ok(Some(i) != stop_at)
        };
        let r = match mode {
            Mode::InTurn => pool.run_in_workers(reader(n, fail_at, slots, emitted.clone()), emit),
            Mode::Indexed => {
                pool.run_indexed(indexed_reader(n, fail_at, slots, emitted.clone()), emit)
            }
        };
        (seen, r)
    }

    fn expected(n: u64) -> Seen {
        (0..n).map(|k| (k, sum_of(k), (k % 7) as u8)).collect()
    }

    #[test]
    fn workers_that_read_give_every_frame_in_order() {
        for threads in [1, 2, 3, 8] {
            let mut pool = pool(threads, None);
            for n in [0, 1, 5, 40] {
                for mode in MODES {
                    let (seen, r) = run_workers(&mut pool, mode, n, None, None, None);
                    assert_eq!(r, Ok(n), "{threads} threads, {n} frames, {mode:?}");
                    assert_eq!(seen, expected(n), "{threads} threads, {n} frames, {mode:?}");
                }
            }
            // The caller-read path on the same pool gives the same.
            let mut k = 0u64;
            let mut seen = Vec::new();
            let r = pool.run(
                |frame| {
                    if k == 40 {
                        return Ok::<_, ()>(false);
                    }
                    fill(k, frame);
                    k += 1;
                    Ok(true)
                },
                |i, obs| {
                    let o = obs.unwrap();
                    seen.push((i, o.sum, o.threshold));
                    Ok(true)
                },
            );
            assert_eq!(r, Ok(40));
            assert_eq!(seen, expected(40), "{threads} threads, caller reads");
        }
    }

    #[test]
    fn a_read_error_comes_after_every_frame_before_it() {
        for (threads, mode) in cases() {
            let mut pool = pool(threads, None);
            // By index, frames after the failed one read well, and are not emitted.
            let (seen, r) = run_workers(&mut pool, mode, 40, Some(17), None, None);
            assert_eq!(
                r,
                Err("read error at 17".to_string()),
                "{threads} threads, {mode:?}"
            );
            assert_eq!(seen, expected(17), "{threads} threads, {mode:?}");
            // The pool stays usable.
            let (seen, r) = run_workers(&mut pool, mode, 9, None, None, None);
            assert_eq!(
                (seen, r),
                (expected(9), Ok(9)),
                "{threads} threads, {mode:?}, again"
            );
        }
    }

    #[test]
    fn emit_stops_early_or_fails_and_the_pool_stays_usable() {
        for (threads, mode) in cases() {
            let mut pool = pool(threads, None);
            let (seen, r) = run_workers(&mut pool, mode, 40, None, Some(11), None);
            assert_eq!(r, Ok(12), "{threads} threads, {mode:?}");
            assert_eq!(seen, expected(12), "{threads} threads, {mode:?}");
            // An emit error wins over a later read error.
            let (seen, r) = run_workers(&mut pool, mode, 40, Some(30), None, Some(6));
            assert_eq!(
                r,
                Err("emit error at 6".to_string()),
                "{threads} threads, {mode:?}"
            );
            assert_eq!(seen, expected(6), "{threads} threads, {mode:?}");
            let (seen, r) = run_workers(&mut pool, mode, 13, None, None, None);
            assert_eq!(
                (seen, r),
                (expected(13), Ok(13)),
                "{threads} threads, {mode:?}, again"
            );
        }
    }

    #[test]
    fn a_panic_of_a_worker_or_of_the_reader_reaches_the_caller() {
        for threads in [1, 2, 3] {
            let mut p = pool(threads, Some(9));
            let caught = panic::catch_unwind(AssertUnwindSafe(|| {
                run_workers(&mut p, Mode::InTurn, 40, None, None, None)
            }));
            let message = caught.unwrap_err();
            assert_eq!(
                message.downcast_ref::<String>().map(String::as_str),
                Some("probe panics on frame 9")
            );
            drop(p);

            let mut p = pool(threads, None);
            let mut k = 0u64;
            let caught = panic::catch_unwind(AssertUnwindSafe(|| {
                p.run_in_workers(
                    move |frame| {
                        assert!(k < 5, "reader panics on frame {k}");
                        fill(k, frame);
                        k += 1;
                        Ok::<_, String>(true)
                    },
                    |_, _| Ok(true),
                )
            }));
            assert!(caught.is_err());
            // The same by index, and a front end's panic there.
            let caught = panic::catch_unwind(AssertUnwindSafe(|| {
                p.run_indexed(
                    |k, frame| {
                        // Frames after it may read well before it panics.
                        assert!(k != 5, "reader panics on frame {k}");
                        fill(k, frame);
                        Ok::<_, String>(true)
                    },
                    |_, _| Ok(true),
                )
            }));
            let message = caught.unwrap_err();
            assert_eq!(
                message.downcast_ref::<String>().map(String::as_str),
                Some("reader panics on frame 5")
            );
            // The reader's panic left every worker sound.
            for mode in MODES {
                let (seen, r) = run_workers(&mut p, mode, 20, None, None, None);
                assert_eq!(
                    (seen, r),
                    (expected(20), Ok(20)),
                    "{threads} threads, {mode:?}, again"
                );
            }
            let mut p = pool(threads, Some(9));
            let caught = panic::catch_unwind(AssertUnwindSafe(|| {
                run_workers(&mut p, Mode::Indexed, 40, None, None, None)
            }));
            let message = caught.unwrap_err();
            assert_eq!(
                message.downcast_ref::<String>().map(String::as_str),
                Some("probe panics on frame 9")
            );
        }
    }
}
