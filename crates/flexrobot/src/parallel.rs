//! Batches of columns (a filter's sigma points) split over two threads.
//!
//! A six-axis UKF propagates 2·24 + 1 = 49 sigma points per sample through four RK4
//! stages each (2·36 + 1 = 73 for the augmented UKF, whose 12 torque noises join the
//! state), and measures them: some 250 evaluations of
//! $f$, independent of one another. For robots of at least [`MIN_STATES`] states the
//! workspaces carry a second workspace, and a batch of at least [`MIN_COLUMNS`] columns
//! evaluated **on a rayon worker thread** runs on two threads under [`rayon::join`],
//! each taking the next column left: the caller starts at once, the second task goes
//! to the worker's own queue, an idle worker steals it and takes columns from then on,
//! and if none does the caller takes them all. Nothing allocates (on Linux and Windows;
//! see `for_each_column`). Off a rayon pool (a plain
//! thread, a controller's real-time loop that did not enter one) batches run on the
//! calling thread alone; [`on_pool`] enters the global pool for a whole batch of work
//! (a filter run over a log), `ThreadPool::install` a chosen pool. Every column is
//! computed as it would be alone, so results do not depend on the split.
//! `RAYON_NUM_THREADS=1` keeps everything on one thread.

use crate::error::{Error, Result};
use std::sync::Mutex;

/// Robots with fewer states than this evaluate their batches on one thread (the
/// two-axis robot's eight states are cheaper than the threads' hand-over).
pub const MIN_STATES: usize = 16;

/// Batches with fewer columns than this stay on one thread.
pub const MIN_COLUMNS: usize = 16;

/// Run `f` on a worker of rayon's global pool (the calling thread waits), so that the
/// batches inside it may split: for work that is long against the hand-over, such as a
/// filter over a whole log.
pub fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    if rayon::current_thread_index().is_some() {
        f()
    } else {
        rayon::scope(|_| f())
    }
}

/// A workspace that may carry a second one of its own kind for the other half of a batch.
pub(crate) trait WithHelper: Sized + Send {
    /// The second workspace (`None` for robots under [`MIN_STATES`] states).
    fn helper(&mut self) -> &mut Option<Box<Self>>;
}

/// [`for_each_column`] with `d`'s own helper workspace, which it lends for the batch.
pub(crate) fn for_each_column_of<D: WithHelper>(
    d: &mut D, x: &[f64], nx: usize, y: &mut [f64], ny: usize,
    each: impl Fn(&mut D, &[f64], &mut [f64]) -> Result<()> + Sync,
) -> Result<()> {
    let mut helper = d.helper().take();
    let done = for_each_column(d, helper.as_deref_mut(), x, nx, y, ny, each);
    *d.helper() = helper;
    done
}

/// `each(d, x_j, y_j)` for the columns $x_j$ (length `nx`) of `x` and $y_j$ (length
/// `ny`) of `y`: in column order on the calling thread, or, when there is a `helper`,
/// the batch is large enough and the caller is a worker of a pool of several threads,
/// on two threads that each take the next column not yet taken until none is left (the
/// caller begins at once; the other thread joins in once it has stolen its task, however
/// late, and neither waits on a fixed half of the other's). The error of the first
/// failing column is returned: each thread takes its columns in order and stops at its
/// first failure, so every column before that one was evaluated.
pub(crate) fn for_each_column<D: Send>(
    d: &mut D, helper: Option<&mut D>, x: &[f64], nx: usize, y: &mut [f64], ny: usize,
    each: impl Fn(&mut D, &[f64], &mut [f64]) -> Result<()> + Sync,
) -> Result<()> {
    let m = x.len() / nx;
    // a worker thread of a pool of several (asking off a pool would start the global
    // pool, which allocates)
    let on_a_pool = rayon::current_thread_index().is_some() && rayon::current_num_threads() > 1;
    match helper {
        Some(h) if m >= MIN_COLUMNS && on_a_pool => {
            // the columns not yet taken (std's lock is a futex on Linux and an SRW lock
            // on Windows: nothing allocates; on Apple targets std boxes its pthread
            // mutex, one allocation per batch)
            let columns = Mutex::new(x.chunks_exact(nx).zip(y.chunks_exact_mut(ny)).enumerate());
            let take = |d: &mut D| -> Option<(usize, Error)> {
                loop {
                    let next = columns.lock().unwrap_or_else(|e| e.into_inner()).next();
                    let (j, (xc, yc)) = next?;
                    if let Err(e) = each(d, xc, yc) {
                        return Some((j, e));
                    }
                }
            };
            match rayon::join(|| take(d), || take(h)) {
                (None, None) => Ok(()),
                (Some((_, e)), None) | (None, Some((_, e))) => Err(e),
                (Some((j0, e0)), Some((j1, e1))) => Err(if j0 < j1 { e0 } else { e1 }),
            }
        }
        _ => {
            for (xc, yc) in x.chunks_exact(nx).zip(y.chunks_exact_mut(ny)) {
                each(d, xc, yc)?;
            }
            Ok(())
        }
    }
}
