//! Workers launched by Slurm: `deploy/slurm/grainfrac-workers.sbatch` submitted as a 2-task
//! array against a running server completes a real sweep and every task exits 0.
//!
//! Needs a running Slurm cluster: `sudo bash deploy/slurm/ci-cluster.sh` brings up a single-node
//! one. Without it this test skips, saying so, unless `GRAINFRAC_REQUIRE_ALL=1` (CI), where it
//! fails.

use std::process::Command;
use std::time::{Duration, Instant};

use grainfrac_tests::{Api, Server, bin, needs, repo, sweep};

fn slurm_is_up() -> Result<(), String> {
    let ping = Command::new("scontrol")
        .arg("ping")
        .output()
        .map_err(|e| format!("scontrol: {e}"))?;
    let text = String::from_utf8_lossy(&ping.stdout).to_string();
    if !text.contains("UP") {
        return Err(format!("scontrol ping: {}", text.trim()));
    }
    let sinfo = Command::new("sinfo")
        .args(["-h", "-N", "-o", "%T"])
        .output()
        .map_err(|e| format!("sinfo: {e}"))?;
    let state = String::from_utf8_lossy(&sinfo.stdout).to_string();
    if !["idle", "mixed", "allocated", "completing"]
        .iter()
        .any(|s| state.contains(s))
    {
        return Err(format!("no usable node (sinfo: {})", state.trim()));
    }
    Ok(())
}

/// scancel on drop, so a failed test leaves no array running.
struct SlurmJob(String);

impl Drop for SlurmJob {
    fn drop(&mut self) {
        let _ = Command::new("scancel").arg(&self.0).status();
    }
}

fn queued(job: &str) -> bool {
    let o = Command::new("squeue")
        .args(["-h", "-j", job, "-o", "%i"])
        .output()
        .unwrap();
    !String::from_utf8_lossy(&o.stdout).trim().is_empty()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_slurm_job_array_of_workers_completes_a_sweep() {
    let up = slurm_is_up().map_err(|why| {
        format!(
            "Slurm is not up ({why}); bring up the single-node cluster first: \
             `sudo bash deploy/slurm/ci-cluster.sh`"
        )
    });
    if needs("a_slurm_job_array_of_workers_completes_a_sweep", up).is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(dir.path(), &["--lease-s", "20"]).await;
    let api = Api::new(&server.url);
    let mut body = sweep("tiny-sweep.json");
    body["realizations"] = 4.into(); // 2 points × 4 = 8 jobs
    let id = api.submit(&body).await;

    let script = repo().join("deploy/slurm/grainfrac-workers.sbatch");
    let worker = bin("grainfrac-worker");
    let out = Command::new("sbatch")
        .current_dir(dir.path())
        .arg("--parsable")
        .arg("--array=0-1")
        .arg("--time=00:10:00")
        .arg(format!("--output={}/slurm-%A_%a.out", dir.path().display()))
        .arg(format!(
            "--export=ALL,GRAINFRAC_SERVER={},GRAINFRAC_WORKER_BIN={}",
            server.url,
            worker.display()
        ))
        .arg(&script)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "sbatch: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let job = String::from_utf8_lossy(&out.stdout)
        .trim()
        .split(';')
        .next()
        .unwrap()
        .to_string();
    let _cancel = SlurmJob(job.clone());

    api.wait_count(id, "succeeded", 8, Duration::from_secs(300))
        .await;
    let t = Instant::now();
    while queued(&job) {
        assert!(
            t.elapsed() < Duration::from_secs(120),
            "array {job} still queued 120 s after the sweep finished"
        );
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    for task in 0..2 {
        let log = std::fs::read_to_string(dir.path().join(format!("slurm-{job}_{task}.out")))
            .unwrap_or_else(|e| panic!("task {task} output: {e}"));
        assert!(
            log.contains("exited with 0"),
            "task {task} did not exit 0:\n{log}"
        );
    }
    let rows = api.get(&format!("/sweeps/{id}/results")).await;
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 8);
    for r in rows {
        let w = r["worker"].as_str().unwrap_or("");
        assert!(w.starts_with(&format!("slurm-{job}-")), "ran by {w}");
    }
}
