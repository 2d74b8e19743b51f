//! Independent jobs spread over worker threads, their results kept in the jobs' order: trials
//! share nothing, so a study of many runs as fast as the cores allow and still reproduces to the bit.

use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

/// `f` of every job, on `workers` threads, in the jobs' order.
pub fn map<J: Sync, R: Send>(jobs: &[J], workers: usize, f: impl Fn(&J) -> R + Sync) -> Vec<R> {
    let results: Mutex<Vec<Option<R>>> = Mutex::new((0..jobs.len()).map(|_| None).collect());
    let next = AtomicUsize::new(0);
    std::thread::scope(|scope| {
        for _ in 0..workers.clamp(1, jobs.len().max(1)) {
            scope.spawn(|| {
                loop {
                    let j = next.fetch_add(1, Ordering::Relaxed);
                    let Some(job) = jobs.get(j) else { break };
                    let r = f(job);
                    results.lock().unwrap_or_else(|e| e.into_inner())[j] = Some(r);
                }
            });
        }
    });
    let results = results.into_inner().unwrap_or_else(|e| e.into_inner());
    results.into_iter().map(|r| r.unwrap_or_else(|| unreachable!("every job ran"))).collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn results_in_the_jobs_order_whatever_the_workers() {
        let jobs: Vec<u64> = (0..100).collect();
        for workers in [1, 3, 8] {
            assert_eq!(super::map(&jobs, workers, |j| j * j), jobs.iter().map(|j| j * j).collect::<Vec<_>>());
        }
        assert!(super::map(&Vec::<u64>::new(), 2, |j| *j).is_empty());
    }
}
