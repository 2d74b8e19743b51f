//! The one clock every process stamps samples with: CLOCK_MONOTONIC in nanoseconds, the same
//! across processes on one machine.

use rustix::time::{ClockId, Timespec, clock_gettime};

/// Now, CLOCK_MONOTONIC ns.
pub fn now_ns() -> u64 {
    let t = clock_gettime(ClockId::Monotonic);
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

/// The wall-clock time of the CLOCK_MONOTONIC instant `t_ns` (by the offset between the two
/// clocks now), for files read on other machines, which know nothing of this one's boot.
pub fn wall_time_of(t_ns: u64) -> std::time::SystemTime {
    let (wall, mono) = (std::time::SystemTime::now(), now_ns());
    if t_ns <= mono {
        wall - std::time::Duration::from_nanos(mono - t_ns)
    } else {
        wall + std::time::Duration::from_nanos(t_ns - mono)
    }
}

/// The CLOCK_MONOTONIC instant of the wall-clock time `wall` (the inverse of
/// [`wall_time_of`]), for a time read from a file, such as a log line's stamp; 0 for a time
/// before this machine's boot.
pub fn monotonic_of(wall: std::time::SystemTime) -> u64 {
    let (now, mono) = (std::time::SystemTime::now(), now_ns());
    match now.duration_since(wall) {
        Ok(ago) => mono.saturating_sub(ago.as_nanos() as u64),
        Err(ahead) => mono + ahead.duration().as_nanos() as u64,
    }
}

/// Sleeps until CLOCK_MONOTONIC reaches `t_ns` (an absolute deadline, so periodic loops do not
/// drift); returns at once if it has passed.
pub fn sleep_until_ns(t_ns: u64) {
    let ts = Timespec { tv_sec: (t_ns / 1_000_000_000) as i64, tv_nsec: (t_ns % 1_000_000_000) as i64 };
    loop {
        match rustix::thread::clock_nanosleep_absolute(rustix::thread::ClockId::Monotonic, &ts) {
            Err(rustix::io::Errno::INTR) => continue,
            _ => return,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn monotonic_and_sleeps_to_the_deadline() {
        let a = now_ns();
        sleep_until_ns(a + 2_000_000);
        let b = now_ns();
        assert!(b >= a + 2_000_000);
        sleep_until_ns(a);
        assert!(now_ns() >= b);
    }

    #[test]
    fn wall_time_follows_the_monotonic_clock() {
        let now = std::time::SystemTime::now();
        let mono = now_ns();
        let ago = wall_time_of(mono - 5_000_000_000);
        let ahead = wall_time_of(mono + 5_000_000_000);
        let off = |t: std::time::SystemTime, s: f64| {
            let d = t.duration_since(std::time::UNIX_EPOCH).unwrap().as_secs_f64()
                - now.duration_since(std::time::UNIX_EPOCH).unwrap().as_secs_f64();
            (d - s).abs()
        };
        // Within the time the calls took (and any step of the wall clock meanwhile).
        assert!(off(ago, -5.0) < 0.5 && off(ahead, 5.0) < 0.5);
        // And back.
        let back = |t: std::time::SystemTime, want: u64| (monotonic_of(t) as f64 - want as f64).abs() / 1e9;
        assert!(back(ago, mono - 5_000_000_000) < 0.5 && back(ahead, mono + 5_000_000_000) < 0.5);
    }
}
