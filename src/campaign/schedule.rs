//! A small list scheduler for the campaign's fits: `jobs` worker threads, each taking the ready
//! task of highest priority; a task may make others ready as it finishes (a group fit becomes
//! ready when its members' single fits are done). Greedy list scheduling with the longest tasks
//! first keeps every worker busy while there is work (Graham, "Bounds on multiprocessing timing
//! anomalies", SIAM J. Appl. Math. 17, 1969: within 4/3 − 1/(3m) of the optimum for independent
//! tasks), which a fork–join split of a short list (rayon's `par_iter` over 5 groups) does not.
//!
//! The order in which tasks run changes nothing but the wall time: every task is a deterministic
//! computation of its inputs and writes its result into its own slot.

use std::sync::{Condvar, Mutex, MutexGuard, OnceLock, PoisonError};

/// The ready tasks and the count of running ones.
struct Board<P, T> {
    /// Ready tasks with their priority and a sequence number (ties: first pushed, first run).
    ready: Vec<(P, u64, T)>,
    /// Sequence number of the next push.
    next: u64,
    /// Tasks taken and not yet finished.
    running: usize,
}

/// Where a running task pushes the tasks it makes ready.
pub struct Queue<P, T> {
    board: Mutex<Board<P, T>>,
    wake: Condvar,
}

impl<P: Ord, T> Queue<P, T> {
    fn lock(&self) -> MutexGuard<'_, Board<P, T>> {
        // A panicking task holds no lock while it runs; the board stays consistent.
        self.board.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Make `task` ready with `priority` (higher runs first).
    pub fn push(&self, priority: P, task: T) {
        let mut b = self.lock();
        let seq = b.next;
        b.next += 1;
        b.ready.push((priority, seq, task));
        drop(b);
        self.wake.notify_one();
    }

    /// The ready task of highest priority (earliest pushed among equals), waiting while others
    /// run; `None` when nothing is ready and nothing runs (all done).
    fn take(&self) -> Option<T> {
        let mut b = self.lock();
        loop {
            let best = b
                .ready
                .iter()
                .enumerate()
                .max_by(|(_, x), (_, y)| x.0.cmp(&y.0).then(y.1.cmp(&x.1)))
                .map(|(i, _)| i);
            if let Some(i) = best {
                b.running += 1;
                return Some(b.ready.swap_remove(i).2);
            }
            if b.running == 0 {
                return None;
            }
            b = self.wake.wait(b).unwrap_or_else(PoisonError::into_inner);
        }
    }

    /// One task finished (its follow-ups, if any, already pushed).
    fn finish(&self) {
        let mut b = self.lock();
        b.running -= 1;
        let all_done = b.running == 0 && b.ready.is_empty();
        drop(b);
        if all_done {
            self.wake.notify_all();
        }
    }
}

/// Marks a taken task finished when dropped, also when the task panics (so the other workers do
/// not wait for it forever; the panic then reaches the caller when the threads are joined).
struct Finished<'q, P: Ord, T>(&'q Queue<P, T>);

impl<P: Ord, T> Drop for Finished<'_, P, T> {
    fn drop(&mut self) {
        self.0.finish();
    }
}

/// Run `initial` and every task they make ready on `jobs` threads named `name-<i>`: `work(i,
/// task, queue)` runs one task on worker `i` (0..jobs) and pushes the tasks it makes ready into
/// `queue` before it returns.
/// Returns when no task is ready or running; `Err` when a thread could not be started.
pub fn run_tasks<P, T, F>(
    jobs: usize,
    name: &str,
    initial: Vec<(P, T)>,
    work: F,
) -> std::io::Result<()>
where
    P: Ord + Send,
    T: Send,
    F: Fn(usize, T, &Queue<P, T>) + Sync,
{
    let queue = Queue {
        board: Mutex::new(Board {
            ready: Vec::new(),
            next: 0,
            running: 0,
        }),
        wake: Condvar::new(),
    };
    for (p, t) in initial {
        queue.push(p, t);
    }
    std::thread::scope(|s| {
        let (queue, work) = (&queue, &work);
        let mut started = Vec::new();
        for i in 0..jobs.max(1) {
            let worker = move || {
                while let Some(task) = queue.take() {
                    let _done = Finished(queue);
                    work(i, task, queue);
                }
            };
            let t = std::thread::Builder::new()
                .name(format!("{name}-{i}"))
                .spawn_scoped(s, worker)?;
            started.push(t);
        }
        for t in started {
            if let Err(panic) = t.join() {
                std::panic::resume_unwind(panic);
            }
        }
        Ok(())
    })
}

/// `f` of every item on `jobs` threads, results in item order.
pub fn map_in_order<I, R, F>(jobs: usize, name: &str, items: &[I], f: F) -> std::io::Result<Vec<R>>
where
    I: Sync,
    R: Send + Sync,
    F: Fn(&I) -> R + Sync,
{
    let out: Vec<OnceLock<R>> = items.iter().map(|_| OnceLock::new()).collect();
    // Items in order, one task each, equal priority: first come, first run.
    run_tasks(
        jobs.min(items.len()),
        name,
        (0..items.len()).map(|i| ((), i)).collect(),
        |_, i, _| {
            let _ = out[i].set(f(&items[i]));
        },
    )?;
    Ok(out
        .into_iter()
        .map(|c| c.into_inner().expect("every item is mapped"))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn follow_ups_run_and_all_finish() {
        // Tasks 0..10 each push task i + 10 once; 20 tasks run in all.
        let ran = AtomicUsize::new(0);
        run_tasks(2, "test", (0..10).map(|i| (0, i)).collect(), |_, i, q| {
            ran.fetch_add(1, Ordering::Relaxed);
            if i < 10 {
                q.push(1, i + 10);
            }
        })
        .unwrap();
        assert_eq!(ran.load(Ordering::Relaxed), 20);
    }

    #[test]
    fn one_worker_runs_by_priority_then_push_order() {
        let order = Mutex::new(vec![]);
        run_tasks(
            1,
            "test",
            vec![(0, 'a'), (2, 'b'), (1, 'c'), (2, 'd')],
            |_, t, q| {
                order.lock().unwrap().push(t);
                if t == 'c' {
                    q.push(5, 'e');
                }
            },
        )
        .unwrap();
        assert_eq!(*order.lock().unwrap(), vec!['b', 'd', 'c', 'e', 'a']);
    }

    #[test]
    fn map_keeps_item_order() {
        let v: Vec<usize> = (0..50).collect();
        let sq = map_in_order(3, "test", &v, |x| x * x).unwrap();
        assert_eq!(sq, v.iter().map(|x| x * x).collect::<Vec<_>>());
        assert!(map_in_order(2, "test", &[] as &[usize], |x| *x)
            .unwrap()
            .is_empty());
    }

    #[test]
    fn a_panicking_task_reaches_the_caller() {
        let r = std::panic::catch_unwind(|| {
            run_tasks(2, "test", (0..4).map(|i| (0, i)).collect(), |_, i, _| {
                assert!(i != 2, "task 2 fails");
            })
        });
        assert!(r.is_err());
    }
}
