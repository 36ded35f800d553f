//! Batches of columns (a filter's sigma points) split over two threads.
//!
//! A six-axis UKF propagates 2·24 + 1 = 49 sigma points per sample through four RK4
//! stages each (61 for the augmented UKF), and measures them: some 250 evaluations of
//! $f$, independent of one another. For robots of at least [`MIN_STATES`] states the
//! workspaces carry a second workspace, and a batch of at least [`MIN_COLUMNS`] columns
//! evaluated **on a rayon worker thread** runs as two halves under [`rayon::join`]:
//! the other half goes to the worker's own queue, an idle worker steals it, and if
//! none does the caller runs both. Nothing allocates. Off a rayon pool (a plain
//! thread, a controller's real-time loop that did not enter one) batches run on the
//! calling thread alone; [`on_pool`] enters the global pool for a whole batch of work
//! (a filter run over a log), `ThreadPool::install` a chosen pool. Every column is
//! computed as it would be alone, so results do not depend on the split.
//! `RAYON_NUM_THREADS=1` keeps everything on one thread.

use crate::error::Result;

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
/// `ny`) of `y`, in column order on the calling thread, or with the second half on a
/// second worker with `helper` when there is one, the batch is large enough and the
/// caller is a worker of a pool of several threads. The first error (of the first
/// half, then of the second) is returned.
pub(crate) fn for_each_column<D: Send>(
    d: &mut D, helper: Option<&mut D>, x: &[f64], nx: usize, y: &mut [f64], ny: usize,
    each: impl Fn(&mut D, &[f64], &mut [f64]) -> Result<()> + Sync,
) -> Result<()> {
    let run = |d: &mut D, x: &[f64], y: &mut [f64]| -> Result<()> {
        for (xc, yc) in x.chunks_exact(nx).zip(y.chunks_exact_mut(ny)) {
            each(d, xc, yc)?;
        }
        Ok(())
    };
    let m = x.len() / nx;
    // a worker thread of a pool of several (asking off a pool would start the global
    // pool, which allocates)
    let on_a_pool = rayon::current_thread_index().is_some() && rayon::current_num_threads() > 1;
    match helper {
        Some(h) if m >= MIN_COLUMNS && on_a_pool => {
            // the caller keeps the larger half: it starts at once, the other half only
            // when a worker has stolen it
            let half = m - m / 2;
            let (x0, x1) = x.split_at(half * nx);
            let (y0, y1) = y.split_at_mut(half * ny);
            let (r0, r1) = rayon::join(|| run(d, x0, y0), || run(h, x1, y1));
            r0.and(r1)
        }
        _ => run(d, x, y),
    }
}
