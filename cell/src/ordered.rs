//! An ordered parallel map for batch commands ([`ordered_map`]).
//!
//! Items are worked on by several threads and their results handed to one sink, on the
//! calling thread, in the items' order: each as soon as it and every item before it are done.
//! A worker takes the next item not yet taken, but never more than `window` items ahead of
//! the sink, so memory stays bounded however long one item takes; no worker waits for the
//! others at any batch boundary. A panic while working on an item becomes that item's
//! outcome (`Err` with the panic's message), so every item gets exactly one outcome.

use std::collections::VecDeque;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Condvar, Mutex, MutexGuard, PoisonError};

/// One item's result, or the message of a panic while working on it.
pub type Outcome<R> = Result<R, String>;

/// What the workers and the sink share, under one lock.
struct Progress<R> {
    /// The next item not yet taken.
    next: usize,
    /// Items handed to the sink so far.
    delivered: usize,
    /// The outcomes of items `delivered..next`, in order (`None`: still being worked on).
    pending: VecDeque<Option<Outcome<R>>>,
    /// Workers waiting for the window to open.
    waiting: usize,
    /// The sink failed: no more items are taken.
    stopped: bool,
}

/// Works `work(state, item)` on every item on `workers` threads (each with its own `init()`
/// state, such as a reused buffer) and calls `sink(item, outcome)` for every item in order.
/// Stops taking items at the first sink error and returns it.
pub fn ordered_map<T: Sync, S, R: Send, E>(
    items: &[T],
    workers: usize,
    window: usize,
    init: impl Fn() -> S + Sync,
    work: impl Fn(&mut S, &T) -> R + Sync,
    mut sink: impl FnMut(&T, Outcome<R>) -> Result<(), E>,
) -> Result<(), E> {
    let window = window.max(1);
    let shared = Mutex::new(Progress {
        next: 0,
        delivered: 0,
        pending: VecDeque::new(),
        waiting: 0,
        stopped: false,
    });
    // The sink waits for the front item; workers wait for the window. Each is woken only
    // when its wait may be over (a wake-up per item costs a context switch).
    let (front_done, window_open) = (Condvar::new(), Condvar::new());
    // No code panics while holding the lock, so a poisoned lock still holds whole state.
    let lock = || shared.lock().unwrap_or_else(PoisonError::into_inner);
    let worker = || {
        let mut state = init();
        loop {
            let index = {
                let mut p = lock();
                while !p.stopped && p.next < items.len() && p.next >= p.delivered + window {
                    p.waiting += 1;
                    p = wait(&window_open, p);
                    p.waiting -= 1;
                }
                if p.stopped || p.next >= items.len() {
                    return;
                }
                p.pending.push_back(None);
                p.next += 1;
                p.next - 1
            };
            let outcome = catch_unwind(AssertUnwindSafe(|| work(&mut state, &items[index])))
                .map_err(|panic| panic_message(panic.as_ref()));
            let mut p = lock();
            let slot = index - p.delivered;
            p.pending[slot] = Some(outcome);
            if slot == 0 {
                front_done.notify_one();
            }
        }
    };
    std::thread::scope(|scope| {
        for _ in 0..workers.clamp(1, items.len().max(1)) {
            scope.spawn(worker);
        }
        let mut delivered = 0;
        while delivered < items.len() {
            let ready: Vec<Outcome<R>> = {
                let mut p = lock();
                while !matches!(p.pending.front(), Some(Some(_))) {
                    p = wait(&front_done, p);
                }
                let mut ready = Vec::new();
                while let Some(Some(_)) = p.pending.front() {
                    if let Some(Some(outcome)) = p.pending.pop_front() {
                        ready.push(outcome);
                    }
                }
                p.delivered += ready.len();
                if p.waiting > 0 {
                    window_open.notify_all();
                }
                ready
            };
            for outcome in ready {
                let stop = || {
                    lock().stopped = true;
                    window_open.notify_all();
                };
                // A panicking sink must still release the workers waiting on the window.
                match catch_unwind(AssertUnwindSafe(|| sink(&items[delivered], outcome))) {
                    Ok(Ok(())) => delivered += 1,
                    Ok(Err(e)) => {
                        stop();
                        return Err(e);
                    }
                    Err(panic) => {
                        stop();
                        std::panic::resume_unwind(panic);
                    }
                }
            }
        }
        Ok(())
    })
}

/// Waits on `condvar` with the progress lock.
fn wait<'a, R>(
    condvar: &Condvar,
    guard: MutexGuard<'a, Progress<R>>,
) -> MutexGuard<'a, Progress<R>> {
    condvar.wait(guard).unwrap_or_else(PoisonError::into_inner)
}

/// The text of a panic's payload (`panic!` gives a `&str` or a `String`).
fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "panic with a non-text payload".to_string())
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::time::Duration;

    /// A few microseconds of work that varies from item to item, so that items finish out of
    /// order.
    fn uneven(i: usize) -> usize {
        std::thread::sleep(Duration::from_micros((i * 7919 % 13) as u64 * 20));
        i * i
    }

    #[test]
    fn outcomes_arrive_in_order_for_any_worker_count_and_window() {
        let items: Vec<usize> = (0..200).collect();
        for (workers, window) in [(1, 1), (2, 1), (3, 4), (8, 16), (4, 1000)] {
            let mut seen = Vec::new();
            let result: Result<(), ()> = ordered_map(
                &items,
                workers,
                window,
                || (),
                |_, &i| uneven(i),
                |&i, outcome| {
                    seen.push((i, outcome.unwrap()));
                    Ok(())
                },
            );
            assert!(result.is_ok());
            let want: Vec<(usize, usize)> = items.iter().map(|&i| (i, i * i)).collect();
            assert_eq!(seen, want, "{workers} workers, window {window}");
        }
    }

    #[test]
    fn workers_stay_within_the_window_of_the_sink() {
        let items: Vec<usize> = (0..300).collect();
        let sunk = AtomicUsize::new(0);
        let window = 8;
        let farthest = AtomicUsize::new(0);
        let result: Result<(), ()> = ordered_map(
            &items,
            4,
            window,
            || (),
            |_, &i| {
                // Items taken but not yet sunk: at most the window plus one batch handed over.
                let ahead = i + 1 - sunk.load(Ordering::SeqCst);
                farthest.fetch_max(ahead, Ordering::SeqCst);
                uneven(i)
            },
            |_, _| {
                sunk.fetch_add(1, Ordering::SeqCst);
                Ok(())
            },
        );
        assert!(result.is_ok());
        let farthest = farthest.load(Ordering::SeqCst);
        assert!(farthest <= 2 * window, "{farthest} items ahead");
        assert!(farthest > 1, "the workers never ran ahead: {farthest}");
    }

    #[test]
    fn a_panic_is_that_items_outcome_and_the_rest_go_on() {
        let items: Vec<usize> = (0..20).collect();
        let mut outcomes = Vec::new();
        let result: Result<(), ()> = ordered_map(
            &items,
            3,
            4,
            || (),
            |_, &i| {
                assert!(i != 7, "item seven is bad");
                i
            },
            |&i, outcome| {
                outcomes.push((i, outcome));
                Ok(())
            },
        );
        assert!(result.is_ok());
        assert_eq!(outcomes.len(), 20);
        for (i, outcome) in outcomes {
            match outcome {
                Err(message) => {
                    assert_eq!(i, 7);
                    assert!(message.contains("item seven is bad"), "{message}");
                }
                Ok(v) => assert_eq!(v, i),
            }
        }
    }

    #[test]
    fn a_failing_sink_stops_the_batch() {
        let items: Vec<usize> = (0..10_000).collect();
        let worked = AtomicUsize::new(0);
        let window = 16;
        let result = ordered_map(
            &items,
            4,
            window,
            || (),
            |_, &i| {
                worked.fetch_add(1, Ordering::SeqCst);
                i
            },
            |&i, _| if i == 5 { Err("disk full") } else { Ok(()) },
        );
        assert_eq!(result, Err("disk full"));
        let worked = worked.load(Ordering::SeqCst);
        assert!(
            worked <= 6 + 2 * window,
            "{worked} items worked after the sink failed"
        );
    }

    #[test]
    fn no_items_no_calls() {
        let items: Vec<usize> = Vec::new();
        let result: Result<(), ()> = ordered_map(
            &items,
            4,
            4,
            || (),
            |_, _| unreachable!(),
            |_, _| unreachable!(),
        );
        assert!(result.is_ok());
    }

    #[test]
    fn each_worker_keeps_its_own_state() {
        let items: Vec<usize> = (0..100).collect();
        let inits = AtomicUsize::new(0);
        let result: Result<(), ()> = ordered_map(
            &items,
            3,
            8,
            || {
                inits.fetch_add(1, Ordering::SeqCst);
                Vec::<usize>::new()
            },
            |seen, &i| {
                seen.push(i);
                // The state saw only this worker's items, in increasing order.
                seen.windows(2).all(|w| w[0] < w[1])
            },
            |_, outcome| {
                assert!(outcome.unwrap());
                Ok(())
            },
        );
        assert!(result.is_ok());
        assert!((1..=3).contains(&inits.load(Ordering::SeqCst)));
    }
}
