//! The files under deploy/ against the real binaries: every `--flag` passed to grainfrac-server
//! or grainfrac-worker and every `GRAINFRAC_*` variable they set exists in that binary's
//! `--help`; plus the structural promises (multi-stage non-root image, one Recreate server
//! replica on a PVC, KEDA on the queue depth, Kustomize lists every manifest, the sbatch
//! pre-timeout signal).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::Command;

use grainfrac_tests::{bin, repo};

const SERVER: &str = "grainfrac-server";
const WORKER: &str = "grainfrac-worker";
/// Variables read by the deploy scripts themselves, not by a binary.
const SCRIPT_VARS: &[&str] = &["GRAINFRAC_WORKER_BIN"];

fn help(name: &str) -> String {
    let o = Command::new(bin(name)).arg("--help").output().unwrap();
    assert!(o.status.success(), "{name} --help");
    String::from_utf8(o.stdout).unwrap()
}

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_none_or(|x| x != "md") {
            out.push(p);
        }
    }
}

/// Logical lines: comments dropped, shell `\` continuations joined.
fn logical_lines(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    for raw in text.lines() {
        let t = raw.trim();
        if t.starts_with('#') && cur.is_empty() {
            continue;
        }
        if let Some(head) = t.strip_suffix('\\') {
            cur.push_str(head);
            cur.push(' ');
        } else {
            cur.push_str(t);
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Which binary a token names (`/usr/local/bin/grainfrac-worker`, `"grainfrac-server",`,
/// the sbatch script's `"$worker_bin"`).
fn binary_of(token: &str) -> Option<&'static str> {
    let t = token.trim_matches(|c: char| "[]\"',".contains(c));
    let base = t.rsplit('/').next().unwrap_or(t);
    match base {
        SERVER => Some(SERVER),
        WORKER | "$worker_bin" => Some(WORKER),
        _ => None,
    }
}

/// (binary, flag) for every flag given to a binary in `text`.
fn invocations(text: &str) -> Vec<(&'static str, String)> {
    let mut out = Vec::new();
    for line in logical_lines(text) {
        let tokens: Vec<&str> = line.split_whitespace().collect();
        let Some(start) = tokens.iter().position(|t| binary_of(t).is_some()) else {
            continue;
        };
        let b = binary_of(tokens[start]).unwrap();
        for t in &tokens[start + 1..] {
            let t = t.trim_matches(|c: char| "[]\"',".contains(c));
            if t.starts_with("--") && t.len() > 2 {
                out.push((b, t.split('=').next().unwrap().to_string()));
            }
            if t.ends_with(']') || t == "&" || t == "|" {
                break;
            }
        }
    }
    out
}

fn env_vars(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for line in logical_lines(text) {
        let mut rest = line.as_str();
        while let Some(i) = rest.find("GRAINFRAC_") {
            let tail = &rest[i..];
            let end = tail
                .find(|c: char| !(c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_'))
                .unwrap_or(tail.len());
            out.insert(tail[..end].to_string());
            rest = &tail[end..];
        }
    }
    out
}

fn has_flag(help: &str, flag: &str) -> bool {
    help.match_indices(flag).any(|(i, _)| {
        help[i + flag.len()..]
            .chars()
            .next()
            .is_none_or(|c| !(c.is_ascii_alphanumeric() || c == '-'))
    })
}

#[test]
fn every_flag_and_variable_in_deploy_exists_in_the_binaries() {
    let server_help = help(SERVER);
    let worker_help = help(WORKER);
    let mut all = Vec::new();
    files(&repo().join("deploy"), &mut all);
    assert!(all.len() >= 10, "deploy files: {all:?}");
    let mut checked_flags = 0;
    let mut problems = Vec::new();
    for f in &all {
        let text = std::fs::read_to_string(f).unwrap();
        for (b, flag) in invocations(&text) {
            let h = if b == SERVER {
                &server_help
            } else {
                &worker_help
            };
            checked_flags += 1;
            if !has_flag(h, &flag) {
                problems.push(format!("{}: {b} has no {flag}", f.display()));
            }
        }
        for v in env_vars(&text) {
            // clap prints `[env: NAME=value]`, or `[env: NAME]` with hidden values.
            let reads =
                |h: &str| h.contains(&format!("env: {v}=")) || h.contains(&format!("env: {v}]"));
            let known =
                SCRIPT_VARS.contains(&v.as_str()) || reads(&server_help) || reads(&worker_help);
            if !known {
                problems.push(format!("{}: no binary reads {v}", f.display()));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n"));
    assert!(
        checked_flags >= 15,
        "only {checked_flags} flags found: is the parser blind?"
    );
}

#[test]
fn the_flag_checker_catches_a_made_up_flag_and_variable() {
    let text = "ExecStart=/usr/local/bin/grainfrac-worker --log-format json --no-such-flag\n\
                command: [\"grainfrac-server\", \"--db\", \"x\"]\n\
                Environment=GRAINFRAC_NO_SUCH_THING=1\n";
    let inv = invocations(text);
    assert!(
        inv.contains(&(WORKER, "--no-such-flag".to_string())),
        "{inv:?}"
    );
    assert!(inv.contains(&(SERVER, "--db".to_string())), "{inv:?}");
    let worker_help = help(WORKER);
    assert!(has_flag(&worker_help, "--log-format"));
    assert!(!has_flag(&worker_help, "--no-such-flag"));
    assert!(
        !has_flag(&worker_help, "--log"),
        "prefix of a real flag is not a flag"
    );
    assert!(env_vars(text).contains("GRAINFRAC_NO_SUCH_THING"));
}

fn read(rel: &str) -> String {
    std::fs::read_to_string(repo().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

#[test]
fn deploy_files_keep_their_structural_promises() {
    // Docker: multi-stage, runtime runs as a non-root user, binaries copied from the build.
    let d = read("deploy/docker/Dockerfile");
    assert!(
        d.matches("\nFROM ").count() + usize::from(d.starts_with("FROM ")) >= 2,
        "multi-stage"
    );
    let user = d
        .lines()
        .rfind(|l| l.starts_with("USER "))
        .expect("USER in the runtime stage");
    assert!(!user.contains("root") && !user.contains(" 0"), "{user}");
    assert!(d.contains("COPY --from=build"));
    let compose = read("deploy/docker/compose.yaml");
    assert!(
        compose.contains("server:") && compose.contains("worker:") && compose.contains("replicas:")
    );

    // Kubernetes: one server replica, Recreate, PVC; KEDA on grainfrac_jobs; kustomize lists all.
    let server = read("deploy/k8s/server.yaml");
    assert!(server.contains("replicas: 1"));
    assert!(server.contains("type: Recreate"));
    assert!(
        server.contains("kind: PersistentVolumeClaim")
            && server.contains("claimName: grainfrac-db")
    );
    let keda = read("deploy/k8s/keda-scaledobject.yaml");
    assert!(keda.contains("kind: ScaledObject") && keda.contains("grainfrac_jobs"));
    assert!(keda.contains("name: grainfrac-worker"));
    // The metric KEDA reads is one the server exports.
    let ops = read("server/src/routes/ops.rs");
    assert!(
        ops.contains("grainfrac_jobs{{state="),
        "server exports grainfrac_jobs{{state}}"
    );
    let kustomization = read("deploy/k8s/kustomization.yaml");
    for e in std::fs::read_dir(repo().join("deploy/k8s")).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        if name.ends_with(".yaml") && name != "kustomization.yaml" {
            assert!(
                kustomization.contains(&format!("- {name}")),
                "kustomization misses {name}"
            );
        }
    }

    // Slurm: array, pre-timeout TERM to the batch shell, until-empty workers.
    let sb = read("deploy/slurm/grainfrac-workers.sbatch");
    assert!(sb.contains("#SBATCH --signal=B:TERM@120"));
    assert!(sb.contains("#SBATCH --array="));
    assert!(sb.contains("--until-empty"));
    assert!(sb.contains("trap "), "forwards the signal to the worker");

    // systemd: both units, stop timeout above the worker's grace.
    let w = read("deploy/systemd/grainfrac-worker.service");
    assert!(w.contains("KillSignal=SIGTERM") && w.contains("TimeoutStopSec=90"));
    assert!(
        read("deploy/systemd/grainfrac-server.service")
            .contains("ExecStart=/usr/local/bin/grainfrac-server")
    );
}
