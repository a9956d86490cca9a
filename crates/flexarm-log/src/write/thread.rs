//! The log writer on its own thread (`flexarm run`'s), so that the simulation loop
//! never encodes, compresses or writes: every so often ([`HandOver`]) the loop swaps
//! the simulator's log rows for an empty log and hands them over (a swap of
//! vectors and a channel send), and this thread writes them to the MCAP file
//! ([`LogWriter::write_new_rows`]), flushes it every so often, and gives the
//! emptied row buffers back for reuse.
//!
//! Hand-overs are few: each wakes the writer thread (a futex wake, a context
//! switch, the channel's lock), which cost as much as writing the batch of 25 rows
//! handed over each time before (docs/performance.md, "The log"). Every 20 ms of
//! wall time or 256 rows, it is about 30 a run of the paper case instead of 300.
//!
//! The channel is bounded: a writer that falls behind (a slow disk) holds the
//! simulation back instead of letting memory grow. Everything handed over is
//! written before [`LogThread::finish`] returns, also after an interruption;
//! dropping a `LogThread` (a panic's unwind) waits for the writer and leaves the
//! file finished, as the writer's own `Drop` does on one thread.

use super::{LogCounts, LogWriter};
use flexarm_core::sim::{Log, Simulator};
use flexarm_core::Model;
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Batches of rows in flight between the loop and the writer at most.
const IN_FLIGHT: usize = 4;

/// When the simulation loop hands its rows to the writer.
#[derive(Clone, Copy, Debug)]
pub struct HandOver {
    /// At the first chance once this much wall time has passed since the last
    /// hand-over (zero: at every chance, e.g. each control period of a live run).
    pub every: Duration,
    /// ... or once the simulator's log holds this many rows (>= 1), which bounds
    /// the memory in flight: `IN_FLIGHT` (4) + 1 batches of at most this many rows.
    pub max_rows: usize,
}

impl Default for HandOver {
    /// Every 20 ms of wall time or 256 rows (about 80 kB of rows with two modes),
    /// whichever comes first: the buffers stay small enough to be reused warm
    /// from the cache (with 4096 rows the simulation thread spent about 1 ms more
    /// on the paper case, growing and faulting in fresh ones).
    fn default() -> Self {
        Self { every: Duration::from_millis(20), max_rows: 256 }
    }
}

/// What the writer thread returns: the finished log (or the first error) and its
/// times.
type Outcome<W> = (std::io::Result<(W, LogCounts)>, WriterTimes);

/// Times of the writer thread.
#[derive(Clone, Copy, Debug, Default)]
pub struct WriterTimes {
    /// Wall time spent writing (messages, flushes, the summary section).
    pub busy: Duration,
    /// The thread's CPU time over its life (None where the platform has no
    /// per-thread CPU clock): the cost of the log, whatever the machine's load.
    pub cpu: Option<Duration>,
}

/// CPU time of the calling thread.
#[cfg(unix)]
fn thread_cpu_time() -> Option<Duration> {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes the timespec it is given and nothing else.
    let ok = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) } == 0;
    ok.then(|| Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32))
}

#[cfg(not(unix))]
fn thread_cpu_time() -> Option<Duration> {
    None
}

/// Metadata records to write once the rows are (name, record).
type Closing = Arc<Mutex<Vec<(String, BTreeMap<String, String>)>>>;

/// A [`LogWriter`] running on its own thread.
pub struct LogThread<W: Write + Send + 'static> {
    /// When rows are handed over.
    hand_over: HandOver,
    /// The last hand-over (or the start).
    last: Instant,
    rows: Option<SyncSender<Log>>,
    spare: Receiver<Log>,
    failed: Arc<AtomicBool>,
    /// Metadata records written after the last rows, before the summary section.
    closing: Closing,
    handle: Option<JoinHandle<Outcome<W>>>,
}

impl<W: Write + Send + 'static> LogThread<W> {
    /// Starts the thread writing with `writer`; `model` draws the scene; the file
    /// is flushed (its chunk closed) when `flush_every` of wall time has passed
    /// since the last flush, so that a kill loses at most that much wall time of
    /// writing; rows go over as `hand_over` says.
    pub fn spawn(
        mut writer: LogWriter<W>,
        model: Model,
        flush_every: Duration,
        hand_over: HandOver,
    ) -> std::io::Result<Self> {
        let (rows, incoming) = mpsc::sync_channel::<Log>(IN_FLIGHT);
        let (give_back, spare) = mpsc::channel::<Log>();
        let failed = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&failed);
        let closing: Closing = Arc::new(Mutex::new(Vec::new()));
        let closing_records = Arc::clone(&closing);
        let handle = std::thread::Builder::new().name("flexarm-log".into()).spawn(move || {
            let cpu0 = thread_cpu_time();
            let mut busy = Duration::ZERO;
            let mut last_flush = Instant::now();
            let mut error = None;
            for mut log in incoming {
                if error.is_none() {
                    let t0 = Instant::now();
                    let written = writer.write_new_rows(&model, &log).and_then(|()| {
                        writer.log_cleared();
                        if t0.duration_since(last_flush) >= flush_every {
                            last_flush = t0;
                            writer.flush()
                        } else {
                            Ok(())
                        }
                    });
                    busy += t0.elapsed();
                    if let Err(e) = written {
                        error = Some(e);
                        flag.store(true, Ordering::Release);
                    }
                }
                log.clear();
                // The loop may have stopped taking spares (it is finishing).
                let _ = give_back.send(log);
            }
            let t0 = Instant::now();
            let records = std::mem::take(&mut *closing_records.lock().unwrap_or_else(|p| p.into_inner()));
            let finished = match error {
                Some(e) => Err(e),
                None => records
                    .iter()
                    .try_for_each(|(name, meta): &(String, BTreeMap<String, String>)| writer.write_metadata(name, meta))
                    .and_then(|()| writer.finish()),
            };
            busy += t0.elapsed();
            let cpu = thread_cpu_time().zip(cpu0).map(|(end, start)| end.saturating_sub(start));
            (finished, WriterTimes { busy, cpu })
        })?;
        let hand_over = HandOver { max_rows: hand_over.max_rows.max(1), ..hand_over };
        Ok(Self { hand_over, last: Instant::now(), rows: Some(rows), spare, failed, closing, handle: Some(handle) })
    }

    /// Whether `sim`'s rows are due to be handed over at wall time `now`.
    pub fn batch_ready(&self, sim: &Simulator, now: Instant) -> bool {
        let rows = sim.log().len();
        rows >= self.hand_over.max_rows || (rows > 0 && now.saturating_duration_since(self.last) >= self.hand_over.every)
    }

    /// Hands every row `sim` logged since the last hand-over to the writer, and
    /// leaves `sim` logging into an emptied buffer given back by the writer (a new
    /// one while none is back yet). Blocks while `IN_FLIGHT` (4) batches wait.
    pub fn send_all(&mut self, sim: &mut Simulator) {
        if sim.log().is_empty() {
            return;
        }
        let mut empty = self.spare.try_recv().unwrap_or_else(|_| Log { modes: sim.log().modes, ..Default::default() });
        sim.swap_log(&mut empty);
        self.last = Instant::now();
        if let Some(rows) = &self.rows {
            // A send fails only if the thread is gone (it panicked): `finish` says so.
            let _ = rows.send(empty);
        }
    }

    /// Whether writing has failed (the run should stop; [`LogThread::finish`]
    /// returns the error).
    pub fn failed(&self) -> bool {
        self.failed.load(Ordering::Acquire)
    }

    /// Has the metadata record `name` written after the last rows, when the file
    /// is finished ([`LogThread::finish`], or a drop).
    pub fn add_closing_metadata(&self, name: &str, metadata: BTreeMap<String, String>) {
        self.closing.lock().unwrap_or_else(|p| p.into_inner()).push((name.to_string(), metadata));
    }

    /// Waits until everything handed over is written and the file finished; the
    /// underlying writer and the message counts, or the first error, and the
    /// writer thread's times.
    pub fn finish(mut self) -> Outcome<W> {
        self.rows = None;
        match self.handle.take().map(JoinHandle::join) {
            Some(Ok(outcome)) => outcome,
            _ => (
                Err(std::io::Error::other("the log writer thread panicked")),
                WriterTimes::default(),
            ),
        }
    }
}

impl<W: Write + Send + 'static> Drop for LogThread<W> {
    /// Without [`LogThread::finish`] (an early return, a panic's unwind): the
    /// writer still writes what it has and finishes the file.
    fn drop(&mut self) {
        self.rows = None;
        if let Some(handle) = self.handle.take() {
            let _ = handle.join();
        }
    }
}
