//! Many local runs at once (`study`, `soak`): `jobs` runner threads take the next index from a
//! shared queue, each running its work inside its own rayon pool of `threads` solver threads.
//! Every run is deterministic on its own, so results do not depend on `jobs` (wall times do,
//! when jobs × threads exceeds the cores).

use std::sync::Mutex;

/// `work(i)` for every i in `0..n`, on `jobs` runner threads of `threads` solver threads each;
/// the results in index order. Errors only when a thread pool cannot be built.
pub fn run_parallel<T: Send>(
    n: usize,
    jobs: usize,
    threads: usize,
    work: impl Fn(usize) -> T + Sync,
) -> Result<Vec<T>, String> {
    let next = Mutex::new(0usize);
    let results: Vec<Mutex<Option<T>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let error = Mutex::new(None::<String>);
    std::thread::scope(|scope| {
        for _ in 0..jobs.max(1) {
            scope.spawn(|| {
                let pool = match rayon::ThreadPoolBuilder::new()
                    .num_threads(threads.max(1))
                    .build()
                {
                    Ok(p) => p,
                    Err(e) => {
                        *error.lock().unwrap() = Some(format!("thread pool: {e}"));
                        return;
                    }
                };
                loop {
                    let i = {
                        let mut k = next.lock().unwrap();
                        let i = *k;
                        *k += 1;
                        i
                    };
                    if i >= n {
                        break;
                    }
                    let r = pool.install(|| work(i));
                    *results[i].lock().unwrap() = Some(r);
                }
            });
        }
    });
    if let Some(e) = error.into_inner().unwrap() {
        return Err(e);
    }
    Ok(results
        .into_iter()
        .map(|r| r.into_inner().unwrap().expect("every index ran"))
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_index_runs_once_and_results_keep_their_order() {
        let count = std::sync::atomic::AtomicUsize::new(0);
        let out = run_parallel(37, 3, 1, |i| {
            count.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
            i * i
        })
        .unwrap();
        assert_eq!(count.into_inner(), 37);
        assert_eq!(out, (0..37).map(|i| i * i).collect::<Vec<_>>());
        assert!(run_parallel(0, 2, 1, |i| i).unwrap().is_empty());
    }
}
