use super::*;
use crate::exec::ExecutionOutcome;
use crate::experiment::record::PlanningRecord;
use crate::robot::Contact;

fn record(planner: usize, seed: u64, run: u32, x: f64) -> Logged {
    let mut execution = ExecutionOutcome::not_run(FailureReason::Collision(Collision {
        time_s: x,
        robot: 0,
        with: Contact::Static(Cell::new(3, 4)),
    }));
    execution.mean_deviation_m = Some(x);
    execution.min_clearance_m = Some(-x);
    execution.trajectory_m = vec![[x, -x], [0.1, 1e-300]];
    let record = RunRecord {
        planner,
        seed,
        run,
        learning_seed: u64::MAX,
        episode_steps: vec![3, 1, u32::MAX],
        planning: PlanningRecord {
            success: true,
            path_length: Some(x * 3.0),
            planning_time_s: 1e-300,
            decision_time_s: None,
            episodes: 7,
            turns: Some(2),
            collisions: 0,
            failure: Some("a \"quoted\" reason".into()),
        },
        execution: Some(execution),
        path: vec![Cell::new(0, 0), Cell::new(1, 1)],
        learned: vec![Cell::new(0, 0), Cell::new(1, 0), Cell::new(1, 1)],
    };
    Logged { variant: 1, record }
}

fn header() -> Header {
    Header {
        amrlab_run_log: FORMAT,
        experiment: "x".into(),
        fingerprint: "0".into(),
        seeds: vec![1, 2],
        per_seed: true,
        runs: 2,
        planners: vec!["QL".into(), "A*".into()],
        shard: None,
        grid: Vec::new(),
    }
}

#[test]
fn records_read_back_exactly_failures_and_floats_included() {
    let dir = tempfile::tempdir().unwrap();
    let records = vec![
        record(1, 2, 2, 0.010122636208248879),
        record(0, 1, 1, 1.0 / 3.0),
    ];
    std::fs::write(
        dir.path().join(RUN_LOG),
        encode(&header(), &records).unwrap(),
    )
    .unwrap();
    let c = read(dir.path()).unwrap();
    assert_eq!(c.header, header());
    assert_eq!(c.records, records);
}

#[test]
fn appends_survive_a_torn_line_and_duplicates_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let log = RunLog::create(dir.path(), &header()).unwrap();
    log.append(&record(0, 1, 1, 0.5)).unwrap();
    let path = dir.path().join(RUN_LOG);
    let whole = std::fs::metadata(&path).unwrap().len();
    // A crash in the middle of the second append.
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(&path)
        .unwrap();
    f.write_all(b"{\"sum\":\"0123").unwrap();
    let c = read(dir.path()).unwrap();
    assert_eq!((c.records.len(), c.valid_len), (1, whole));
    let log = RunLog::append_to(dir.path(), &c.header, c.valid_len).unwrap();
    log.append(&record(0, 1, 2, 0.5)).unwrap();
    assert_eq!(read(dir.path()).unwrap().records.len(), 2);
    log.append(&record(0, 1, 2, 0.5)).unwrap();
    let e = read(dir.path()).unwrap_err().to_string();
    assert!(e.contains(":4:") && e.contains("logged twice"), "{e}");
}

/// The log of `records` with line `n` (1-based) changed by `edit`.
fn tampered(records: &[Logged], n: usize, edit: impl Fn(&str) -> String) -> String {
    let text = String::from_utf8(encode(&header(), records).unwrap()).unwrap();
    text.lines()
        .enumerate()
        .map(|(i, l)| {
            let l = if i + 1 == n { edit(l) } else { l.to_string() };
            l + "\n"
        })
        .collect()
}

/// A line of a record in a proper envelope, its sum right: only the header check can
/// refuse it.
fn resealed(l: &str, edit: impl Fn(&str) -> String) -> String {
    let (_, inner) = open_envelope(l).unwrap();
    envelope("run", &edit(inner)).trim_end().to_string()
}

#[test]
fn tampered_records_are_refused_with_their_line() {
    let dir = tempfile::tempdir().unwrap();
    let records = vec![record(0, 1, 1, 0.5), record(1, 1, 1, 0.5)];
    let refused = |text: String, want: &str| {
        std::fs::write(dir.path().join(RUN_LOG), text).unwrap();
        let e = read(dir.path()).unwrap_err().to_string();
        assert!(e.contains(want), "{e}");
        e
    };
    // An edited path length, its sum left as it was.
    let e = refused(
        tampered(&records, 3, |l| {
            l.replace("\"path_length\":1.5", "\"path_length\":0.1")
        }),
        "checksum does not match",
    );
    assert!(e.contains(":3:"), "{e}");
    // Sums made right again: run 99 of 2, a seed outside the sweep, an unknown planner,
    // a variant of no grid.
    refused(
        tampered(&records, 2, |l| {
            resealed(l, |i| i.replace("\"run\":1", "\"run\":99"))
        }),
        "run 99 of seed 1 (variant 1) is not of this sweep",
    );
    refused(
        tampered(&records, 2, |l| {
            resealed(l, |i| i.replace("\"seed\":1", "\"seed\":7"))
        }),
        "is not of this sweep",
    );
    refused(
        tampered(&records, 3, |l| {
            resealed(l, |i| i.replace("\"A*\"", "\"B\""))
        }),
        "no planner `B`",
    );
    refused(
        tampered(&records, 2, |l| {
            resealed(l, |i| i.replace("\"variant\":1", "\"variant\":2"))
        }),
        "variant 2",
    );
    refused(
        tampered(&records, 2, |_| "{}".into()),
        "not a line of an amrlab run log",
    );
    // A record of another shard.
    let mut h = header();
    h.shard = Some(Shard { index: 2, count: 2 });
    std::fs::write(
        dir.path().join(RUN_LOG),
        encode(&h, &[record(0, 1, 1, 0.5)]).unwrap(),
    )
    .unwrap();
    let e = read(dir.path()).unwrap_err().to_string();
    assert!(e.contains("not of shard 2/2"), "{e}");
    std::fs::write(
        dir.path().join(RUN_LOG),
        encode(&h, &[record(0, 1, 2, 0.5)]).unwrap(),
    )
    .unwrap();
    assert_eq!(read(dir.path()).unwrap().records.len(), 1);
}

#[cfg(unix)]
#[test]
fn a_link_at_the_log_is_not_followed() {
    let dir = tempfile::tempdir().unwrap();
    let victim = dir.path().join("victim");
    std::fs::write(&victim, "keep").unwrap();
    std::os::unix::fs::symlink(&victim, dir.path().join(RUN_LOG)).unwrap();
    assert!(read(dir.path()).is_err());
    let log = RunLog::create(dir.path(), &header()).unwrap();
    log.append(&record(0, 1, 1, 0.5)).unwrap();
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "keep");
}
