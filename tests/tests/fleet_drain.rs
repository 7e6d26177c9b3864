//! A fleet of `--until-empty` workers drains the queue even when one of them dies holding a
//! lease: the survivor waits for the dead worker's lease to expire, re-runs the requeued job,
//! and exits 0 only once nothing is queued, backing off or leased (issue 17).

use std::time::{Duration, Instant};

use grainfrac_tests::{Api, Server, one_at_a_time, scene, sweep_of, worker};

const JOBS: u64 = 4;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn until_empty_workers_wait_out_a_dead_workers_lease_and_finish_the_sweep() {
    let _serial = one_at_a_time().await;
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(
        dir.path(),
        &[
            "--lease-s",
            "3",
            "--reap-interval-s",
            "0.2",
            "--backoff-s",
            "0",
        ],
    )
    .await;
    // From here on (Server::start may have built the binaries first).
    let t0 = Instant::now();
    let api = Api::new(&server.url);
    let id = api
        .submit(&sweep_of(scene("tiny-ucs.json"), JOBS as u32))
        .await;
    let args = [
        "--concurrency",
        "1",
        "--until-empty",
        "--empty-wait-s",
        "1",
        "--poll-s",
        "0.2",
    ];
    let mut a = worker(dir.path(), "a", &server.url, &args);
    let mut b = worker(dir.path(), "b", &server.url, &args);

    // Near the end: nothing left in the queue, and `a` is solving one of the last jobs.
    let limit = Duration::from_secs(40);
    loop {
        let c = api.counts(id).await;
        let holding = a.log_lines("job leased").len() > a.log_lines("result delivered").len();
        if c["queued"] == 0 && c["running"].as_u64() >= Some(1) && holding {
            break;
        }
        assert!(
            c["succeeded"].as_u64() < Some(JOBS) && t0.elapsed() < limit,
            "a never held one of the last leases: {c}\n{}",
            a.log_text()
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    a.kill9();
    let held = api
        .jobs(id)
        .await
        .into_iter()
        .find(|j| j["state"] == "running" && j["worker"].as_str().unwrap_or("").starts_with("a/"))
        .expect("the dead worker's lease is still held");
    let held_job = held["job"].as_i64().unwrap();

    // `b` finishes what it has, finds nothing to lease while the dead lease is still held, and
    // stays instead of exiting after --empty-wait-s.
    b.wait_log(
        "waiting for jobs still leased or backing off",
        1,
        Duration::from_secs(30),
    );
    assert!(b.running(), "b stayed for the leased job\n{}", b.log_text());
    api.wait_count(id, "succeeded", JOBS, Duration::from_secs(40))
        .await;
    assert_eq!(
        b.wait_exit(Duration::from_secs(20)),
        Some(0),
        "{}",
        b.log_text()
    );
    assert_eq!(b.log_lines("queue stayed empty: slot done").len(), 1);
    assert!(b.log_lines("idle limit reached").is_empty());

    let counts = api.counts(id).await;
    assert_eq!(counts["failed"], 0, "{counts}");
    let rows = api.get(&format!("/sweeps/{id}/results")).await;
    let rows = rows.as_array().unwrap();
    let mut jobs: Vec<i64> = rows.iter().map(|r| r["job"].as_i64().unwrap()).collect();
    jobs.sort();
    jobs.dedup();
    assert_eq!(
        (rows.len(), jobs.len()),
        (JOBS as usize, JOBS as usize),
        "every job stored exactly once"
    );
    let rerun = rows
        .iter()
        .find(|r| r["job"] == held_job)
        .expect("the dead worker's job has a result");
    assert!(
        rerun["worker"].as_str().unwrap().starts_with("b/"),
        "{rerun}"
    );
    assert_eq!(
        rerun["attempt"], 2,
        "re-run after the lease expired: {rerun}"
    );
    eprintln!("drained in {:.1} s", t0.elapsed().as_secs_f64());
    assert!(t0.elapsed() < Duration::from_secs(60), "{:?}", t0.elapsed());
}
