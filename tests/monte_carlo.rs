//! Monte Carlo campaigns split into shards: any split and thread count flies the same runs, and
//! `mavid merge` of the shards prints what the whole campaign prints, byte for byte; progress
//! goes to stderr as plain lines when it is not a terminal, and nowhere with `--quiet`.

mod common;

use common::{run_mavid, stderr_of};
use std::process::{Command, Output};

const RUNS: &str = "8";

fn campaign(extra: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = [
        "fly",
        "models/avcaaf.toml",
        "--mission",
        "missions/avcaaf_triangle.toml",
        "--gains",
        "gains/avcaaf.toml",
        "--monte-carlo",
        RUNS,
        "--seed",
        "7",
        "--json",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

/// mavid with `args` on `threads` worker threads.
fn mavid_on(threads: &str, args: &[String]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mavid"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .env("RAYON_NUM_THREADS", threads)
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn four_shards_merged_print_the_whole_campaign_bit_for_bit() {
    let whole = mavid_on("2", &campaign(&[]));
    let dir = tempfile::tempdir().unwrap();
    let mut paths = Vec::new();
    // Uneven thread counts per shard, and the shards given to merge out of order.
    for (k, threads) in [(1, "1"), (2, "2"), (3, "1"), (4, "2")] {
        let shard = format!("{k}/4");
        let o = mavid_on(threads, &campaign(&["--shard", &shard]));
        assert!(o.status.code().unwrap() <= 1, "{}", stderr_of(&o));
        let p = dir.path().join(format!("shard{k}.json"));
        std::fs::write(&p, &o.stdout).unwrap();
        paths.push(p.display().to_string());
    }
    paths.reverse();
    let mut args = vec!["merge"];
    args.extend(paths.iter().map(|s| s.as_str()));
    args.push("--json");
    let merged = run_mavid(&args);
    assert_eq!(whole.status.code(), merged.status.code());
    let (w, m) = (
        String::from_utf8(whole.stdout.clone()).unwrap(),
        String::from_utf8(merged.stdout).unwrap(),
    );
    println!("{w}");
    assert_eq!(w, m);
    let v: serde_json::Value = serde_json::from_str(&w).unwrap();
    assert_eq!(v["runs"], 8);
    assert!(v["miss_distance"]["n"].as_u64().unwrap() > 8 * 3);
    // Progress went to stderr as plain lines (stderr is a pipe here), never as \r frames.
    assert!(!stderr_of(&whole).contains('\r'));

    // A shard missing, a shard twice, a shard of another campaign: refused, naming it.
    let (a, b) = (paths[0].as_str(), paths[1].as_str());
    let o = run_mavid(&["merge", a, b]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr_of(&o).contains("missing"), "{}", stderr_of(&o));
    let o = run_mavid(&["merge", a, a, b]);
    assert!(stderr_of(&o).contains("is also in"), "{}", stderr_of(&o));
    let mut other = campaign(&["--shard", "1/4"]);
    other[9] = "8".into(); // another master seed
    let o = mavid_on("2", &other);
    let p = dir.path().join("other.json");
    std::fs::write(&p, &o.stdout).unwrap();
    let mut args = vec!["merge", p.to_str().unwrap()];
    args.extend(paths.iter().skip(1).map(|s| s.as_str()).take(3));
    let o = run_mavid(&args);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr_of(&o).contains("another campaign"),
        "{}",
        stderr_of(&o)
    );
}

#[test]
fn quiet_leaves_stderr_without_progress() {
    let mut args = campaign(&["--shard", "1/4", "--quiet"]);
    args[7] = "4".into(); // one run in this slice
    let o = mavid_on("1", &args);
    assert!(o.status.code().unwrap() <= 1);
    assert_eq!(stderr_of(&o), "");
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["format"], "mavid-fly-shard");
    assert_eq!(v["runs"].as_array().unwrap().len(), 1);
}
