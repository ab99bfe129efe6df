//! `mavid merge SHARD.json... [--json]`: the shards of a Monte Carlo campaign pooled into the
//! summary `mavid fly --monte-carlo N` prints for the whole campaign, figure for figure.

use super::{unusable, Status};
use clap::Args;
use mavid::closed_loop::{merge, ShardFile};
use std::path::PathBuf;

/// Merge the shard files of `mavid fly --monte-carlo N --shard K/M --json` into the whole
/// campaign's summary (the same keys and figures as `fly --monte-carlo N --json`). Exit 0 when
/// every run succeeded, 1 otherwise, 2 when the shards are unusable (missing, repeated, of
/// different campaigns).
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shard files (JSON), every slice 1..M once, in any order.
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: &MergeArgs) -> Status {
    let mut files = Vec::with_capacity(a.shards.len());
    for p in &a.shards {
        let name = p.display().to_string();
        let parsed = std::fs::read_to_string(p)
            .map_err(|e| e.to_string())
            .and_then(|t| serde_json::from_str::<ShardFile>(&t).map_err(|e| e.to_string()));
        match parsed {
            Ok(f) => files.push((name, f)),
            Err(e) => return unusable(format!("{name}: {e}")),
        }
    }
    match merge(&files) {
        Ok(c) => super::fly::print_campaign(&c, a.json),
        Err(e) => unusable(e),
    }
}
