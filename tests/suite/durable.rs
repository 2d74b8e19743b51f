//! Nothing lost when the recorder or the disk fails, each through a real `acrl run`: a recorder
//! killed at random moments leaves segments that the official Python reader opens, holding
//! every tick exactly once; `acrl recover` finishes a cut recording; a resumed run appends a
//! segment; a full disk stops the run with one message; a killed `acrl run` leaves no partial
//! JSON; a role that fails the same way is given up.

use crate::common;

use acrl_reward::RewardSource;
use acrl_shared::Config;
use common::{
    Lcg, PROGRESS_LIMIT, Progress, acrl, fail, isolated, kill9, leftovers, python, repo, role_processes,
    scratch, start_run, status_tick, stderr, summary, wait_for, wait_past, wait_status, with_longer_runs,
};
use serde_json::Value;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The learner digest of an uninterrupted lockstep run of the default condition.
fn uninterrupted_digest(seed: u64, steps: u64) -> String {
    common::in_process_outcome(&Config::paper(), RewardSource::FixedPlusHuman, seed, steps).learner_digest
}

/// What the official Python reader finds in `segments` (see `tests/python/segments.py`).
fn read_with_python(segments: &[PathBuf]) -> Value {
    let o = Command::new(python())
        .arg(repo().join("tests").join("python").join("segments.py"))
        .args(segments)
        .output()
        .unwrap();
    let out = common::succeeded(&o, "segments.py");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{e}: {out}"))
}

/// The segment files `summary.json` lists, in order.
fn listed_segments(s: &Value) -> Vec<PathBuf> {
    s["recording"]["segments"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| PathBuf::from(g["path"].as_str().unwrap()))
        .collect()
}

/// Asserts that the Python reader finds every tick of a lockstep run of `steps` ticks exactly
/// once across the segments: each data topic's samples once, the joint states with the end
/// mark, the EMG samples and the feedback without a gap.
fn assert_every_tick_once(found: &Value, steps: u64) {
    for segment in found["segments"].as_array().unwrap() {
        assert_eq!(segment["summary"], true, "{segment}: the reader finds its summary");
    }
    let t = &found["topics"];
    assert_eq!(t["joint_state"]["count"], steps + 1, "every tick and the end mark: {t}");
    assert_eq!(t["joint_state"]["distinct"], steps + 1, "{t}");
    assert_eq!(t["joint_state"]["max"], steps, "{t}");
    for topic in ["features", "reward", "action"] {
        assert_eq!(t[topic]["count"], steps, "{topic}: {t}");
        assert_eq!(t[topic]["distinct"], steps, "{topic}: {t}");
        assert_eq!(
            (t[topic]["min"].as_u64(), t[topic]["max"].as_u64()),
            (Some(0), Some(steps - 1)),
            "{topic}"
        );
    }
    for topic in ["emg", "feedback"] {
        let n = t[topic]["count"].as_u64().unwrap();
        assert!(n > steps, "{topic}: {t}");
        assert_eq!(t[topic]["distinct"], n, "{topic}: no sample twice: {t}");
        assert_eq!(t[topic]["max"], n - 1, "{topic}: none missing: {t}");
    }
    // The segments follow each other: each starts at the tick after the last one's end.
    let mut next = 0;
    for segment in found["segments"].as_array().unwrap() {
        if let Some(first) = segment["first_tick"].as_u64() {
            assert_eq!(first, next, "{segment}");
            next = segment["last_tick"].as_u64().unwrap() + 1;
        }
    }
}

#[test]
fn a_recorder_killed_at_twenty_random_moments_leaves_every_tick_in_exactly_one_readable_segment() {
    let _venv = python();
    let _g = isolated();
    let (name, seed) = ("recorder-kills", 11u64);
    let dir = scratch(name);
    // Long enough, as a rule, for twenty kills of the recorder, which the loop waits for.
    let (kills, steps) = with_longer_runs(20_000, |steps| {
        let _ = std::fs::remove_dir_all(&dir);
        let started = Instant::now();
        let steps_arg = steps.to_string();
        let mut run = start_run(name, &dir, &["--mode", "lockstep", "--steps", &steps_arg, "--seed", "11"]);
        let supervisor = run.id();
        let recorder = || role_processes(supervisor).into_iter().find(|(r, _)| r == "record").map(|(_, p)| p);
        let mut rng = Lcg(26);
        let mut killed = std::collections::BTreeSet::new();
        // Start-up: four kills at random moments of the first second (the recorder is the first
        // role started: it may be opening its state, subscribing, creating its segment).
        let mut moments: Vec<u64> = (0..4).map(|_| rng.next(1000)).collect();
        moments.sort_unstable();
        for at in moments {
            std::thread::sleep(
                (started + Duration::from_millis(at)).saturating_duration_since(Instant::now()),
            );
            let mut pid = None;
            // (As soon as there is one on a loaded machine.)
            wait_for(Duration::from_secs(10), || {
                pid = recorder().filter(|p| !killed.contains(p));
                pid.is_some()
            });
            if let Some(pid) = pid {
                kill9(pid);
                killed.insert(pid);
            }
        }
        // Then one kill in four while a restarted recorder starts (finishing its predecessor's
        // segment, subscribing), three while it records: at a random moment after its segment
        // appears.
        while killed.len() < 20 && run.try_wait().unwrap().is_none() {
            let while_starting = rng.next(4) == 0;
            let before = acrl::record::segments(&dir).len();
            let mut pid = None;
            let found = wait_for(Duration::from_secs(20), || {
                pid = recorder().filter(|p| !killed.contains(p));
                pid.is_some() && (while_starting || acrl::record::segments(&dir).len() > before)
            });
            if !found {
                break;
            }
            std::thread::sleep(Duration::from_millis(rng.next(if while_starting { 20 } else { 80 })));
            let pid = pid.expect("found above");
            kill9(pid);
            killed.insert(pid);
        }
        let kills = killed.len();
        let out = run.wait_with_output().unwrap();
        assert!(out.status.success(), "{}", stderr(&out));
        (kills >= 20).then_some((kills, steps))
    });
    let s = summary(&dir);
    let record = s["processes"].as_array().unwrap().iter().find(|p| p["role"] == "record").unwrap().clone();
    assert!(record["restarts"].as_u64().unwrap() >= kills as u64, "{kills} kills: {record}");
    assert_eq!(s["recording"]["dropped"], 0, "nothing lost: {}", s["recording"]);
    assert_eq!(s["learner_digest"], uninterrupted_digest(seed, steps), "the loop waited for its recorder");
    let segments = listed_segments(&s);
    assert_eq!(segments, acrl::record::segments(&dir), "the summary lists every segment once, in order");
    assert!(segments.len() > 2, "{segments:?}");
    eprintln!("{kills} kills, {} segments", segments.len());
    let incomplete = s["recording"]["segments"].as_array().unwrap().iter().filter(|g| g["complete"] == false);
    assert!(incomplete.count() > 0, "the killed recorders' segments were finished by their successors");
    assert_every_tick_once(&read_with_python(&segments), steps);
    assert_eq!(leftovers(), Vec::<String>::new());
}

/// The messages per topic of the chunks of `path` that end at or before each offset of `cuts`,
/// read by the `mcap` crate from the file's chunk indexes.
fn messages_before(path: &Path, cuts: &[u64]) -> Vec<BTreeMap<String, u64>> {
    let buf = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&buf).unwrap().unwrap();
    let chunks: Vec<(u64, BTreeMap<String, u64>)> = summary
        .chunk_indexes
        .iter()
        .map(|index| {
            let mut counts = BTreeMap::new();
            for m in summary.stream_chunk(&buf, index).unwrap() {
                *counts.entry(m.unwrap().channel.topic.clone()).or_insert(0) += 1;
            }
            (index.chunk_start_offset + index.chunk_length, counts)
        })
        .collect();
    cuts.iter()
        .map(|&cut| {
            let mut total = BTreeMap::new();
            for (_, counts) in chunks.iter().filter(|(end, _)| *end <= cut) {
                for (topic, n) in counts {
                    *total.entry(topic.clone()).or_insert(0) += n;
                }
            }
            total
        })
        .collect()
}

/// The messages per topic of a finished file, read strictly (magic at both ends, the summary).
fn messages_of(path: &Path) -> BTreeMap<String, u64> {
    let buf = std::fs::read(path).unwrap();
    assert!(mcap::Summary::read(&buf).unwrap().is_some(), "{}: a summary", path.display());
    let mut counts = BTreeMap::new();
    for m in mcap::MessageStream::new(&buf).unwrap() {
        *counts.entry(m.unwrap().channel.topic.clone()).or_insert(0) += 1;
    }
    counts
}

#[test]
fn acrl_recover_keeps_every_chunk_before_a_cut_at_fifty_random_offsets() {
    let _venv = python();
    let _g = isolated();
    let dir = scratch("recover");
    let o =
        start_run("recover", &dir, &["--mode", "lockstep", "--steps", "3000"]).wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let original = dir.join("recording.mcap");
    let bytes = std::fs::read(&original).unwrap();
    let len = bytes.len() as u64;
    let mut rng = Lcg(50);
    let cuts: Vec<u64> = (0..50).map(|_| rng.next(len)).collect();
    let expected = messages_before(&original, &cuts);
    // Where the first record after the magic, the header, ends: a cut before is no MCAP file.
    let header_end = 8 + 9 + u64::from_le_bytes(bytes[9..17].try_into().unwrap());
    let mut recovered = Vec::new();
    for (i, &cut) in cuts.iter().enumerate() {
        let copy = dir.join(format!("cut-{i}.mcap"));
        std::fs::write(&copy, &bytes[..cut as usize]).unwrap();
        let o = acrl(&["recover", copy.to_str().unwrap()]).output().unwrap();
        if cut < header_end {
            assert_eq!(o.status.code(), Some(1), "cut at {cut}: {}", stderr(&o));
            assert!(stderr(&o).contains("not an MCAP recording"), "{}", stderr(&o));
            continue;
        }
        let said = common::succeeded(&o, &format!("acrl recover of a copy cut at {cut}"));
        let kept: u64 = expected[i].values().sum();
        assert!(said.contains(&format!("kept {kept} messages")), "cut at {cut}: {said}");
        assert_eq!(messages_of(&copy), expected[i], "cut at {cut} of {len}");
        recovered.push((copy, i));
    }
    assert!(recovered.len() >= 45, "{} of 50 cuts after the header", recovered.len());
    // A file that is whole is left alone; the official reader opens the recovered ones.
    let o = acrl(&["recover", original.to_str().unwrap()]).output().unwrap();
    assert!(common::succeeded(&o, "acrl recover of a whole file").contains("already finished"));
    assert_eq!(std::fs::read(&original).unwrap(), bytes);
    recovered.sort_by_key(|(_, i)| cuts[*i]);
    for (copy, i) in [&recovered[0], &recovered[recovered.len() / 2], &recovered[recovered.len() - 1]] {
        let found = read_with_python(std::slice::from_ref(copy));
        assert_eq!(found["segments"][0]["summary"], true);
        for (topic, t) in found["topics"].as_object().unwrap() {
            let want = expected[*i].get(&format!("/{topic}")).copied().unwrap_or(0);
            assert_eq!(t["count"], want, "/{topic} of the copy cut at {}", cuts[*i]);
        }
    }
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_resumed_run_appends_a_segment_and_its_segments_hold_every_tick_once() {
    let _venv = python();
    let _g = isolated();
    let (name, seed) = ("resumed", 5u64);
    let dir = scratch(name);
    let (roles, steps) = with_longer_runs(20_000, |steps| {
        let _ = std::fs::remove_dir_all(&dir);
        let steps_arg = steps.to_string();
        let mut run = start_run(name, &dir, &["--mode", "lockstep", "--steps", &steps_arg, "--seed", "5"]);
        match wait_past(&mut run, name, 3000) {
            Progress::Past => {}
            Progress::Ended => return None,
            Progress::Late => fail(run, &dir, "the run did not tick"),
        }
        let roles = role_processes(run.id());
        // `acrl run` alone is killed: its roles finish as at the run's end.
        kill9(run.id());
        let _ = run.wait();
        Some((roles, steps))
    });
    let steps_arg = steps.to_string();
    let args = ["--mode", "lockstep", "--steps", &steps_arg, "--seed", "5"];
    assert!(wait_for(Duration::from_secs(10), || roles.iter().all(|(_, p)| common::reaped(*p))));
    let first = acrl::record::read_segment(&dir.join("recording.mcap")).unwrap();
    let stopped_at = first.ticks().unwrap().1;
    assert!(stopped_at < steps - 1, "stopped at tick {stopped_at}");
    let o = start_run(name, &dir, &args).wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("resuming from the state files"), "{}", stderr(&o));
    let s = summary(&dir);
    assert_eq!(s["learner_digest"], uninterrupted_digest(seed, steps));
    let segments = listed_segments(&s);
    assert_eq!(segments.len(), 2, "the earlier segment kept, one appended: {}", s["recording"]);
    assert_eq!(segments[0], dir.join("recording.mcap"));
    let listed = &s["recording"]["segments"];
    assert_eq!(listed[0]["last_tick"], stopped_at);
    assert_eq!(listed[1]["first_tick"], stopped_at + 1);
    assert_eq!(s["recording"]["dropped"], 0);
    assert_eq!(s["recording"]["messages"]["action"], steps);
    let found = read_with_python(&segments);
    // Each run of the two closed with an end mark; every tick is in one segment.
    let t = &found["topics"]["joint_state"];
    assert_eq!((t["count"].as_u64(), t["distinct"].as_u64()), (Some(steps + 2), Some(steps + 1)), "{t}");
    for topic in ["features", "reward", "action"] {
        assert_eq!(found["topics"][topic]["distinct"], steps, "{topic}");
        assert_eq!(found["topics"][topic]["count"], steps, "{topic}");
    }
    // The two segments read as one recording: `acrl report` draws the whole run, and its EMG
    // replayed with its seed gives the run again, to the bit (from the first segment alone the
    // replay would run out of EMG).
    let o = acrl(&["report", dir.to_str().unwrap()]).output().unwrap();
    assert!(common::succeeded(&o, "acrl report").contains("learning.png"));
    let replayed = scratch("resumed-replay");
    let emg = format!("replay:{}", dir.join("recording.mcap").display());
    let o = start_run("resumed-replay", &replayed, &[&args[..], &["--emg", &emg]].concat())
        .wait_with_output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(summary(&replayed)["learner_digest"], uninterrupted_digest(seed, steps), "the replayed run");
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn every_process_killed_at_once_leaves_segments_a_resumed_run_finishes_without_a_tick_twice() {
    let _venv = python();
    let _g = isolated();
    let seed = 5u64;
    // The resumed run finishes the segment nobody finished, and what no process lived to make
    // durable is counted as missing, not recorded twice.
    let dir = scratch("resumed-all");
    let steps = with_longer_runs(20_000, |steps| {
        use std::os::unix::process::CommandExt;
        let _ = std::fs::remove_dir_all(&dir);
        let steps_arg = steps.to_string();
        let mut all = vec!["run", "--quiet", "--name", "resumed-all", "--out", dir.to_str().unwrap()];
        all.extend_from_slice(&["--mode", "lockstep", "--steps", &steps_arg, "--seed", "5"]);
        let mut run =
            acrl(&all).process_group(0).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
        match wait_past(&mut run, "resumed-all", 3000) {
            Progress::Past => {}
            Progress::Ended => return None,
            Progress::Late => fail(run, &dir, "the run did not tick"),
        }
        common::kill_run_group(&mut run);
        Some(steps)
    });
    let steps_arg = steps.to_string();
    let args = ["--mode", "lockstep", "--steps", &steps_arg, "--seed", "5"];
    assert!(acrl::record::read_segment(&dir.join("recording.mcap")).is_err(), "left unfinished");
    let o = start_run("resumed-all", &dir, &args).wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let s = summary(&dir);
    assert_eq!(s["learner_digest"], uninterrupted_digest(seed, steps), "the state files were whole");
    let found = read_with_python(&listed_segments(&s));
    let dropped = s["recording"]["dropped"].as_u64().unwrap();
    for topic in ["features", "reward", "action"] {
        let t = &found["topics"][topic];
        assert_eq!(t["count"], t["distinct"], "{topic}: no tick twice");
        let missing = steps - t["count"].as_u64().unwrap();
        assert!(
            missing <= acrl::pipeline::pace::record_window(&Config::paper()),
            "{topic}: {missing} missing"
        );
        assert!(dropped >= missing, "{topic}: {missing} missing, {dropped} counted");
    }
    assert_eq!(leftovers(), Vec::<String>::new());
}

/// A tmpfs of `size` mounted on a fresh folder while it lives; `None` (and the test says why)
/// where this machine does not let the test mount one.
struct SmallDisk {
    dir: PathBuf,
}

impl SmallDisk {
    fn mount(name: &str, options: &str) -> Option<Self> {
        let dir = scratch(name);
        std::fs::create_dir_all(&dir).unwrap();
        let o = Command::new("mount").args(["-t", "tmpfs", "-o", options, "tmpfs"]).arg(&dir).output();
        match o {
            Ok(o) if o.status.success() => Some(Self { dir }),
            Ok(o) => {
                eprintln!("skipped: cannot mount a tmpfs here (needs root): {}", stderr(&o).trim());
                None
            }
            Err(e) => {
                eprintln!("skipped: cannot run mount: {e}");
                None
            }
        }
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.dir).status();
    }
}

/// Fills the filesystem of `dir` with one file until it takes no more.
fn fill(dir: &Path) -> PathBuf {
    use std::io::Write;
    let path = dir.join("filler");
    let mut f = std::fs::File::create(&path).unwrap();
    let block = vec![0u8; 64 * 1024];
    loop {
        match f.write(&block) {
            Ok(0) | Err(_) => break,
            Ok(_) => {}
        }
    }
    // The last few bytes a smaller write still takes.
    while f.write(&block[..512]).is_ok_and(|n| n > 0) {}
    path
}

#[test]
fn a_run_on_a_full_disk_stops_with_one_message_and_keeps_its_state() {
    let _g = isolated();
    let Some(disk) = SmallDisk::mount("small-disk", "size=12m") else { return };
    let out = disk.dir.join("run");
    // Too big a run for the disk is refused before anything starts.
    let o =
        acrl(&["run", "--quiet", "--name", "too-big", "--steps", "40000", "--out", out.to_str().unwrap()])
            .output()
            .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains(&out.display().to_string()) && err.contains("free there") && err.contains("40000 ticks"),
        "{err}"
    );
    assert!(!out.join("state").exists() && !out.join("logs").exists(), "nothing started");

    // A run that fits, until the disk fills while it runs (another program takes the rest).
    let name = "full-disk";
    let args = ["--mode", "realtime", "--rate", "100", "--steps", "600"];
    let run = start_run(name, &out, &args);
    let mut before = 0;
    if !wait_status(PROGRESS_LIMIT, || status_tick(name).inspect(|t| before = *t).is_some_and(|t| t > 50)) {
        fail(run, &out, "the run did not tick");
    }
    let filler = fill(&disk.dir);
    let filled = Instant::now();
    let o = run.wait_with_output().unwrap();
    let took = filled.elapsed();
    let err = stderr(&o);
    eprintln!("the run stopped {} ms after the disk filled", took.as_millis());
    assert_eq!(o.status.code(), Some(1), "{err}");
    // It stops by itself, promptly (a recorder on a full disk waits 1 s for the loop): a
    // bound, not a measurement, so a loaded machine passes.
    assert!(took < Duration::from_secs(10), "stopped {took:?} after the disk filled: {err}");
    let message: Vec<&str> = err.lines().filter(|l| l.starts_with("acrl: ")).collect();
    assert_eq!(message.len(), 1, "one message: {err}");
    assert!(message[0].contains("no space left on device") && message[0].contains("free there"), "{err}");
    assert!(message[0].contains(&out.display().to_string()), "it names the file: {err}");
    assert!(!err.contains("restart"), "no restart: {err}");
    // The state files are whole: with the space back, the run resumes from them and ends, its
    // unfinished segment finished and the earlier part of the recording kept.
    std::fs::remove_file(filler).unwrap();
    let o = start_run(name, &out, &args).wait_with_output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("resuming from the state files"), "{}", stderr(&o));
    let s = summary(&out);
    assert_eq!(s["steps"], 600);
    let segments = listed_segments(&s);
    assert_eq!(segments.len(), 2, "{}", s["recording"]);
    // The recorder finished its segment in the room it had kept, with every tick up to the stop.
    let first = &s["recording"]["segments"][0];
    assert_eq!(first["complete"], true, "{}", s["recording"]);
    assert_eq!(first["first_tick"], 0);
    assert!(first["last_tick"].as_u64().unwrap() >= before, "tick {before} was done: {}", s["recording"]);
    drop(disk);
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_read_only_folder_is_refused_before_anything_starts() {
    let _g = isolated();
    let Some(disk) = SmallDisk::mount("read-only", "ro,size=1m") else { return };
    let out = disk.dir.join("run");
    let o =
        acrl(&["run", "--quiet", "--name", "read-only", "--steps", "100", "--out", out.to_str().unwrap()])
            .output()
            .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(err.contains(&out.display().to_string()) && err.contains("cannot be written"), "{err}");
    assert!(!err.contains("started"), "no process started: {err}");
    drop(disk);
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_role_that_fails_the_same_way_again_and_again_is_given_up_with_its_cause() {
    let _g = isolated();
    let dir = scratch("same-failure");
    // A reward program that dies of SIGBUS each time it starts, as a role whose memory-mapped
    // file could not grow did.
    let started = Instant::now();
    let o = start_run("same-failure", &dir, &["--steps", "1000", "--reward", "exec:sh -c 'kill -BUS $$'"])
        .wait_with_output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("failed the same way 3 times in a row") && err.contains("SIGBUS"), "{err}");
    assert_eq!(err.matches("restart ").count(), 2, "two restarts, then the cause: {err}");
    assert!(started.elapsed() < Duration::from_secs(20), "{:?}", started.elapsed());
    assert_eq!(leftovers(), Vec::<String>::new());
}

#[test]
fn a_killed_acrl_run_leaves_no_partial_json() {
    let _g = isolated();
    let mut rng = Lcg(9);
    let mut seen = 0;
    for i in 0..8 {
        let name = format!("json-{i}");
        let dir = scratch(&name);
        let started = Instant::now();
        let mut run = start_run(&name, &dir, &["--mode", "lockstep", "--steps", "3000"]);
        // Somewhere between the roles' start and the summary's writing. (A supervisor killed
        // before it started any role leaves its own files to the next run's start to clean.)
        let pid = run.id();
        let started_roles = wait_for(Duration::from_secs(10), || !role_processes(pid).is_empty());
        assert!(started_roles || run.try_wait().unwrap().is_some(), "no role started");
        let at = Duration::from_millis(rng.next(1200));
        let ended = wait_for(at, || run.try_wait().unwrap().is_some());
        let roles = if ended { Vec::new() } else { common::kill9_supervisor(run.id()) };
        let _ = run.wait();
        // The roles finish as at a run's end and write their results.
        assert!(wait_for(Duration::from_secs(10), || roles.iter().all(|(_, p)| common::reaped(*p))));
        for file in [dir.join("summary.json")]
            .into_iter()
            .chain(std::fs::read_dir(dir.join("results")).into_iter().flatten().flatten().map(|e| e.path()))
        {
            if !file.exists() {
                continue;
            }
            let text = std::fs::read_to_string(&file).unwrap();
            let parsed: Result<Value, _> = serde_json::from_str(&text);
            assert!(parsed.is_ok(), "{} after a kill at {:?}: {text:?}", file.display(), started.elapsed());
            seen += 1;
        }
    }
    assert!(seen > 8, "{seen} JSON files looked at");
    assert_eq!(leftovers(), Vec::<String>::new());
}
