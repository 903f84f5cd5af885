//! Work on many items in parallel, the results taken in the items' order as
//! soon as each is next: a reorder buffer with a bound. A worker does not
//! start an item more than `window` places past the first result not yet
//! taken, so at most `window` results wait, however many items there are.

use std::collections::BTreeMap;
use std::sync::mpsc;
use std::sync::{Condvar, Mutex};

/// Where the workers stand.
struct State {
    /// The next item to start.
    next: usize,
    /// The number of results taken, in order.
    taken: usize,
    /// The taker stopped (it failed): start nothing more.
    stopped: bool,
}

/// Runs `work` on every item on `jobs` threads and gives each result to
/// `take` in the items' order, as soon as it and all before it are done.
/// `take` runs on the calling thread; its first error stops the work (the
/// items already started are finished and dropped) and is returned. One
/// job runs on the calling thread itself, item after item: no thread to
/// hand each result over from.
pub(crate) fn for_each_ordered<T, R, E>(
    items: &[T],
    jobs: usize,
    window: usize,
    work: impl Fn(&T) -> R + Sync,
    mut take: impl FnMut(usize, R) -> Result<(), E>,
) -> Result<(), E>
where
    T: Sync,
    R: Send,
{
    if jobs <= 1 {
        return items.iter().enumerate().try_for_each(|(i, item)| take(i, work(item)));
    }
    let window = window.max(1);
    let state = Mutex::new(State { next: 0, taken: 0, stopped: false });
    let turn = Condvar::new();
    let (tx, rx) = mpsc::channel::<(usize, R)>();
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1) {
            let tx = tx.clone();
            let (state, turn, work) = (&state, &turn, &work);
            s.spawn(move || {
                loop {
                    let i = {
                        let mut st = state.lock().unwrap_or_else(|p| p.into_inner());
                        while !st.stopped && st.next < items.len() && st.next >= st.taken + window {
                            st = turn.wait(st).unwrap_or_else(|p| p.into_inner());
                        }
                        if st.stopped || st.next >= items.len() {
                            return;
                        }
                        st.next += 1;
                        st.next - 1
                    };
                    if tx.send((i, work(&items[i]))).is_err() {
                        return;
                    }
                }
            });
        }
        drop(tx);
        let mut waiting = BTreeMap::new();
        let mut taken = 0;
        let result = (|| {
            for (i, r) in &rx {
                waiting.insert(i, r);
                while let Some(r) = waiting.remove(&taken) {
                    take(taken, r)?;
                    taken += 1;
                    state.lock().unwrap_or_else(|p| p.into_inner()).taken = taken;
                    turn.notify_all();
                }
            }
            Ok(())
        })();
        if result.is_err() {
            state.lock().unwrap_or_else(|p| p.into_inner()).stopped = true;
            turn.notify_all();
        }
        drop(rx);
        result
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn results_come_in_order_and_no_more_than_the_window_wait() {
        let items: Vec<usize> = (0..200).collect();
        let running = AtomicUsize::new(0);
        let most = AtomicUsize::new(0);
        let mut seen = Vec::new();
        let taken = AtomicUsize::new(0);
        for_each_ordered(
            &items,
            4,
            8,
            |&i| {
                // Later items finish first, so the buffer fills.
                std::thread::sleep(std::time::Duration::from_micros(((200 - i) % 7) as u64 * 50));
                let ahead = i - taken.load(Ordering::SeqCst);
                most.fetch_max(ahead, Ordering::SeqCst);
                running.fetch_add(1, Ordering::SeqCst);
                i * 3
            },
            |k, r| {
                seen.push((k, r));
                taken.store(k + 1, Ordering::SeqCst);
                Ok::<(), ()>(())
            },
        )
        .unwrap();
        assert_eq!(seen, (0..200).map(|i| (i, i * 3)).collect::<Vec<_>>());
        assert_eq!(running.load(Ordering::SeqCst), 200);
        assert!(most.load(Ordering::SeqCst) < 8, "{}", most.load(Ordering::SeqCst));
    }

    #[test]
    fn the_first_error_of_the_taker_stops_the_work() {
        let items: Vec<usize> = (0..10_000).collect();
        for (jobs, most) in [(2, 10 + 4 + 2), (1, 11)] {
            let done = AtomicUsize::new(0);
            let r = for_each_ordered(
                &items,
                jobs,
                4,
                |&i| {
                    done.fetch_add(1, Ordering::SeqCst);
                    i
                },
                |k, _| if k == 10 { Err(k) } else { Ok(()) },
            );
            assert_eq!(r, Err(10));
            assert!(done.load(Ordering::SeqCst) <= most, "{jobs}: {}", done.load(Ordering::SeqCst));
        }
    }

    #[test]
    fn one_job_works_on_the_calling_thread_in_order() {
        let items: Vec<usize> = (0..50).collect();
        let caller = std::thread::current().id();
        let mut seen = Vec::new();
        for_each_ordered(
            &items,
            1,
            8,
            |&i| (i * 3, std::thread::current().id() == caller),
            |k, r| {
                seen.push((k, r));
                Ok::<(), ()>(())
            },
        )
        .unwrap();
        assert_eq!(seen, (0..50).map(|i| (i, (i * 3, true))).collect::<Vec<_>>());
    }
}
